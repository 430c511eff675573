//! The general spatial-pose route ([`ftw_workspace::pose_general`]: a swept
//! joint and a 6R row solver, for 7R arms without a spherical wrist) against
//! a brute-force oracle that knows nothing of the rows: many-start numerical
//! inverse kinematics on the full 7-joint pose map, then continuation along
//! the one-dimensional null space of the 6x7 Jacobian until each self-motion
//! manifold closes (the oracle of `tests/pose_brute_force.rs`).
//!
//! For every (arm, pose) pair the estimator and the oracle are compared on
//! the manifold count, every joint's projection `P_i` (symmetric difference),
//! condition C2 joint by joint (`A_i subset of P_i`) and condition C1 at the
//! pose itself (some configuration inside every limit). The suite runs 3 arms
//! x 3 poses; the 3 x 110 run is
//! `cargo test --release -p ftw-workspace --test pose_general_brute_force -- --ignored --nocapture`.
//! Also: the general route on spherical-wrist arms against the wrist route
//! (beta sets), and `S_0max` against a Monte-Carlo estimate.

mod common;

use common::wrap;
use ftw_kinematics::{DhJoint, DhRobot, SixRChain, TaskKind};
use ftw_workspace::pose_general::GeneralPoseSolver;
use ftw_workspace::{beta_set, Arc, ArcSet, PoseSolver, Robot, TaskPreimage};
use nalgebra::{Isometry3, Matrix6, SMatrix, UnitQuaternion, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{PI, TAU};

/// Joints of the arms tested.
const N: usize = 7;
/// A configuration.
type Q = [f64; N];
/// Pose residual below which the iteration counts as converged.
const IK_TOL: f64 = 1e-11;
/// Continuation step (radians, joint-space Euclidean norm) of the quick pass;
/// the thorough pass takes a fifth of it.
const STEP: f64 = 0.01;
/// An IK solution closer than this (radians) to a traced curve is on it.
const ON_CURVE: f64 = 0.05;
/// Projections agree when their symmetric difference is below this (radians).
const MEASURE_TOL: f64 = 0.02;

/// The general route on the closed-form 6R row solver.
type Solver = GeneralPoseSolver<SixRChain>;

/// The pose of frame 7 (built on [`DhJoint::transform`], independent of the
/// estimator's decomposition).
fn forward(rows: &[DhJoint], q: &Q) -> Isometry3<f64> {
    rows.iter()
        .zip(q)
        .fold(Isometry3::identity(), |t, (j, &a)| t * j.transform(a))
}

/// Pose error `(p* - p, log(R* R^T))` and the geometric Jacobian (columns
/// `(z_{i-1} x (p - o_{i-1}), z_{i-1})`).
fn error_and_jacobian(
    rows: &[DhJoint],
    q: &Q,
    target: &Isometry3<f64>,
) -> (Vector6<f64>, SMatrix<f64, 6, N>) {
    let mut frames = [Isometry3::identity(); N + 1];
    for i in 0..N {
        frames[i + 1] = frames[i] * rows[i].transform(q[i]);
    }
    let p = frames[N].translation.vector;
    let mut j = SMatrix::<f64, 6, N>::zeros();
    for i in 0..N {
        let z = frames[i].rotation * Vector3::z();
        let o = frames[i].translation.vector;
        let v = z.cross(&(p - o));
        for k in 0..3 {
            j[(k, i)] = v[k];
            j[(k + 3, i)] = z[k];
        }
    }
    let dp = target.translation.vector - p;
    let dr = (target.rotation * frames[N].rotation.inverse()).scaled_axis();
    (Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z), j)
}

/// Damped least squares towards `target` from `q`; `Some` if it converges.
fn solve_ik(rows: &[DhJoint], mut q: Q, target: &Isometry3<f64>) -> Option<Q> {
    let mut lambda = 0.1;
    let (mut e, mut j) = error_and_jacobian(rows, &q, target);
    for _ in 0..400 {
        if e.norm() < IK_TOL {
            return Some(q);
        }
        let a = j * j.transpose() + Matrix6::identity() * (lambda * lambda);
        let step = j.transpose() * a.lu().solve(&e)?;
        let mut trial = q;
        for i in 0..N {
            trial[i] += step[i];
        }
        let (e2, j2) = error_and_jacobian(rows, &trial, target);
        if e2.norm() < e.norm() {
            q = trial;
            e = e2;
            j = j2;
            lambda = (lambda * 0.3).max(1e-12);
        } else {
            lambda = (lambda * 4.0).min(1e3);
        }
    }
    None
}

/// Newton correction back onto the pre-image (minimum-norm steps).
fn correct(rows: &[DhJoint], mut q: Q, target: &Isometry3<f64>) -> Option<Q> {
    for _ in 0..20 {
        let (e, j) = error_and_jacobian(rows, &q, target);
        if e.norm() < 1e-12 {
            return Some(q);
        }
        let step = j.transpose() * (j * j.transpose()).lu().solve(&e)?;
        for i in 0..N {
            q[i] += step[i];
        }
    }
    None
}

/// The null vector of a 6x7 Jacobian by cofactors: `n_k = (-1)^k det(J
/// without column k)`, continuous along the curve.
fn null_vector(j: &SMatrix<f64, 6, N>) -> [f64; N] {
    let mut n = [0.0; N];
    for (k, nk) in n.iter_mut().enumerate() {
        let mut m = Matrix6::zeros();
        for (c, col) in (0..N).filter(|&c| c != k).enumerate() {
            m.set_column(c, &j.column(col));
        }
        *nk = if k & 1 == 0 { 1.0 } else { -1.0 } * m.determinant();
    }
    n
}

/// Euclidean joint-space distance with every difference wrapped.
fn dist(a: &Q, b: &Q) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| wrap(x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The self-motion manifold through `start`: predictor along the null
/// vector, corrector by Newton steps, until the curve closes. `None` if the
/// continuation fails (a singular point) or does not close.
fn trace(rows: &[DhJoint], start: Q, target: &Isometry3<f64>, step: f64) -> Option<Vec<Q>> {
    let mut pts = vec![start];
    let mut q = start;
    let mut prev_dir: Option<[f64; N]> = None;
    let mut left = false;
    for _ in 0..1_000_000 {
        let (_, j) = error_and_jacobian(rows, &q, target);
        let mut n = null_vector(&j);
        let norm = n.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm < 1e-12 {
            return None;
        }
        let dot: f64 = prev_dir.map_or(1.0, |p| p.iter().zip(&n).map(|(a, b)| a * b).sum());
        let sign = if dot < 0.0 { -1.0 } else { 1.0 };
        for x in &mut n {
            *x *= sign / norm;
        }
        let mut next = q;
        for i in 0..N {
            next[i] += step * n[i];
        }
        q = correct(rows, next, target)?;
        prev_dir = Some(n);
        let d = dist(&q, &start);
        if d > 5.0 * step {
            left = true;
        }
        if left && d < 1.5 * step {
            return Some(pts);
        }
        pts.push(q);
    }
    None
}

/// The oracle's pre-image: every closed curve found from `starts` random IK
/// starts, and whether every trace closed.
fn oracle(
    rows: &[DhJoint],
    target: &Isometry3<f64>,
    starts: usize,
    step: f64,
    seed: u64,
) -> (Vec<Vec<Q>>, bool) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut curves: Vec<Vec<Q>> = Vec::new();
    let mut ok = true;
    for _ in 0..starts {
        let q0: Q = std::array::from_fn(|_| rng.gen_range(-PI..PI));
        let Some(q) = solve_ik(rows, q0, target) else {
            continue;
        };
        if curves
            .iter()
            .any(|c| c.iter().any(|p| dist(p, &q) < ON_CURVE))
        {
            continue;
        }
        match trace(rows, q, target, step) {
            Some(c) => curves.push(c),
            None => ok = false,
        }
    }
    (curves, ok)
}

/// The arc a joint sweeps between two close curve points.
fn piece(a: f64, b: f64) -> Arc {
    let d = wrap(b - a);
    if d >= 0.0 {
        Arc::from_start_width(a, d)
    } else {
        Arc::from_start_width(b, -d)
    }
}

/// The oracle's projection onto joint `i`: the union of the curve pieces.
fn projection(curves: &[Vec<Q>], i: usize) -> ArcSet {
    ArcSet::from_arcs(
        curves
            .iter()
            .flat_map(|c| (0..c.len()).map(move |k| piece(c[k][i], c[(k + 1) % c.len()][i]))),
    )
}

/// Measure of the symmetric difference of two arc sets.
fn symmetric_difference(a: &ArcSet, b: &ArcSet) -> f64 {
    a.measure() + b.measure() - 2.0 * a.intersection(b).measure()
}

/// A random general 7R arm: every `|alpha|` in `[15, 90]` degrees, `l` in
/// `[0.05, 0.8]`, `d` in `[-0.5, 0.5]`, so no three consecutive axes meet
/// (no spherical wrist). Limits: random arcs of width 120-330 degrees.
fn random_general_arm(seed: u64) -> Robot {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rows: Vec<DhJoint> = (0..N)
        .map(|_| {
            let sign = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            DhJoint {
                alpha: sign * rng.gen_range(15f64..90.0).to_radians(),
                l: rng.gen_range(0.05..0.8),
                d: rng.gen_range(-0.5..0.5),
            }
        })
        .collect();
    let limits = (0..N)
        .map(|_| {
            let w = rng.gen_range(120f64..330.0).to_radians();
            let c = rng.gen_range(-PI..PI);
            Arc::new(c - 0.5 * w, c + 0.5 * w)
        })
        .collect();
    Robot::new(
        DhRobot::new(rows),
        TaskKind::SpatialPose,
        limits,
        Robot::all_joints(N),
    )
    .expect("valid arm")
}

/// A random 7R arm with an orthogonal spherical wrist (the arms of
/// `tests/pose_brute_force.rs`).
fn random_spherical_arm(seed: u64) -> Robot {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rows = Vec::new();
    for _ in 0..4 {
        let sign = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        rows.push(DhJoint {
            alpha: sign * rng.gen_range(20f64..90.0).to_radians(),
            l: rng.gen_range(0.1..1.0),
            d: rng.gen_range(-0.5..0.5),
        });
    }
    let s5 = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
    let s6 = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
    rows.push(DhJoint {
        alpha: s5 * PI / 2.0,
        l: 0.0,
        d: rng.gen_range(-0.5..0.5),
    });
    rows.push(DhJoint {
        alpha: s6 * PI / 2.0,
        l: 0.0,
        d: 0.0,
    });
    rows.push(DhJoint {
        alpha: rng.gen_range(-PI / 2.0..PI / 2.0),
        l: rng.gen_range(0.0..0.2),
        d: rng.gen_range(0.0..0.3),
    });
    let limits = (0..N)
        .map(|i| {
            if i == 5 {
                let lo = rng.gen_range(5f64..40.0).to_radians();
                let hi = rng.gen_range(100f64..175.0).to_radians();
                Arc::new(lo, hi)
            } else {
                let w = rng.gen_range(120f64..330.0).to_radians();
                let c = rng.gen_range(-PI..PI);
                Arc::new(c - 0.5 * w, c + 0.5 * w)
            }
        })
        .collect();
    Robot::new(
        DhRobot::new(rows),
        TaskKind::SpatialPose,
        limits,
        Robot::all_joints(N),
    )
    .expect("valid arm")
}

/// The outcome of one comparison.
#[derive(Debug, Default, Clone, Copy)]
struct Outcome {
    count: bool,
    projections: bool,
    c2: bool,
    c1: bool,
}

impl Outcome {
    fn all(&self) -> bool {
        self.count && self.projections && self.c2 && self.c1
    }
}

/// Compares estimator and oracle at the ray-frame pose `target`
/// (`(r, 0, z)`, rotation).
fn compare(
    robot: &Robot,
    solver: &Solver,
    target: &Isometry3<f64>,
    starts: usize,
    step: f64,
    seed: u64,
) -> (Outcome, String) {
    let rows = robot.kinematics().joints();
    let p = target.translation.vector;
    assert!(p.y.abs() < 1e-12, "ray frame");
    let pre = solver.at(p.x, p.z, &target.rotation);
    let (curves, closed) = oracle(rows, target, starts, step, seed);
    let mut o = Outcome {
        count: pre.manifold_count() == curves.len(),
        projections: true,
        c2: true,
        c1: true,
    };
    let mut report = format!(
        "manifolds {} (oracle {}, traces closed {closed})",
        pre.manifold_count(),
        curves.len()
    );
    for i in 0..N {
        let (e, b) = (pre.refined_projection(i), projection(&curves, i));
        let sd = symmetric_difference(&e, &b);
        if sd > MEASURE_TOL {
            o.projections = false;
            report += &format!("; P_{} differs by {sd:.4}", i + 1);
        }
        // C2 as the estimator decides it (refinement where it matters).
        let e = pre.projection(i);
        let a = robot.limits()[i];
        if e.contains_arc(a) != b.contains_arc(a) {
            o.c2 = false;
            report += &format!(
                "; C2 joint {}: {} vs {}",
                i + 1,
                e.contains_arc(a),
                b.contains_arc(a)
            );
        }
    }
    let a1 = robot.limits()[0];
    let est_c1 = !pre
        .base_angles_within_limits(true)
        .intersection(&ArcSet::from_arc(a1))
        .is_empty();
    let brute_c1 = curves
        .iter()
        .flatten()
        .any(|q| q.iter().zip(robot.limits()).all(|(&t, a)| a.contains(t)));
    if est_c1 != brute_c1 {
        o.c1 = false;
        report += &format!("; C1 {est_c1} vs {brute_c1}");
    }
    (o, report)
}

/// A reachable ray-frame pose: `f(theta)` for a random `theta` (inside the
/// limit box for every other pose, so that C1 is decided both ways), rotated
/// about joint 1 into the half-plane.
fn random_pose(robot: &Robot, rng: &mut ChaCha8Rng, k: usize) -> Isometry3<f64> {
    let q: Q = std::array::from_fn(|i| {
        let a = robot.limits()[i];
        if k & 1 == 0 {
            a.start() + rng.gen_range(0.0..=1.0) * a.width()
        } else {
            rng.gen_range(-PI..PI)
        }
    });
    let t = forward(robot.kinematics().joints(), &q);
    ray_frame(&t)
}

/// A pose rotated about joint 1 into the half-plane `y = 0, x >= 0`.
fn ray_frame(t: &Isometry3<f64>) -> Isometry3<f64> {
    let beta = t.translation.y.atan2(t.translation.x);
    let back = Isometry3::from_parts(
        Default::default(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -beta),
    );
    let mut t = back * t;
    t.translation.y = 0.0;
    t
}

/// Runs `poses` poses on each of `arms` general arms; returns (agreements,
/// total) and prints each disagreement.
fn run(arms: u64, poses: usize) -> (usize, usize) {
    let (mut agree, mut total) = (0, 0);
    let mut by_kind = [0usize; 4];
    for a in 0..arms {
        let robot = random_general_arm(300 + a);
        let solver = Solver::new(&robot).expect("general 7R");
        let mut rng = ChaCha8Rng::seed_from_u64(17 + a);
        for k in 0..poses {
            let target = random_pose(&robot, &mut rng, k);
            let seed = 1000 * a + k as u64;
            let (mut o, mut report) = compare(&robot, &solver, &target, 30, STEP, seed);
            if !o.all() {
                // Settle with ten times the starts and a fifth of the step:
                // more starts only add curves, a finer step only finds the
                // narrow windows the quick pass stepped over.
                (o, report) = compare(&robot, &solver, &target, 300, STEP / 5.0, seed + 1);
            }
            total += 1;
            for (n, ok) in [o.count, o.projections, o.c2, o.c1].into_iter().enumerate() {
                by_kind[n] += usize::from(ok);
            }
            if o.all() {
                agree += 1;
            } else {
                println!(
                    "arm {a} (swept joint {}) pose {k}: {report}",
                    solver.swept_joint() + 1
                );
            }
        }
    }
    println!(
        "agreement {agree}/{total}; count {}, projections {}, C2 {}, C1 {}",
        by_kind[0], by_kind[1], by_kind[2], by_kind[3]
    );
    (agree, total)
}

#[test]
fn general_preimages_match_brute_force() {
    let (agree, total) = run(3, 3);
    assert!(agree as f64 >= 0.99 * total as f64, "{agree}/{total}");
}

#[test]
#[ignore = "3 x 110 poses, release build"]
fn general_preimages_match_brute_force_330() {
    let (agree, total) = run(3, 110);
    assert!(total >= 300);
    assert!(agree as f64 >= 0.99 * total as f64, "{agree}/{total}");
}

/// The spherical-wrist route and the general route on spherical-wrist arms:
/// the same manifold count and the same `B(c)` (symmetric difference below
/// [`MEASURE_TOL`]) at poses `f(theta)`.
fn spherical_agreement(arms: u64, poses: usize) -> (usize, usize) {
    let (mut agree, mut total) = (0, 0);
    for a in 0..arms {
        let robot = random_spherical_arm(100 + a);
        let wrist = PoseSolver::new(&robot).expect("spherical wrist");
        let general = Solver::new(&robot).expect("general 7R");
        let mut rng = ChaCha8Rng::seed_from_u64(70 + a);
        for k in 0..poses {
            let t = random_pose(&robot, &mut rng, k);
            let (p, rot) = (t.translation.vector, t.rotation);
            let (w, g) = (wrist.at(p.x, p.z, &rot), general.at(p.x, p.z, &rot));
            let (bw, bg) = (
                beta_set(&w, robot.limits(), robot.failure_prone()),
                beta_set(&g, robot.limits(), robot.failure_prone()),
            );
            let sd = symmetric_difference(&bw, &bg);
            total += 1;
            if sd <= MEASURE_TOL && w.manifold_count() == g.manifold_count() {
                agree += 1;
            } else {
                println!(
                    "spherical arm {a} pose {k}: |B| {:.4} (wrist) vs {:.4} (general), symmetric difference {sd:.4}; manifolds {} vs {}",
                    bw.measure(),
                    bg.measure(),
                    w.manifold_count(),
                    g.manifold_count()
                );
            }
        }
    }
    println!("spherical arms: general route agrees with the wrist route at {agree}/{total} poses");
    (agree, total)
}

#[test]
fn general_route_matches_wrist_route_on_spherical_arms() {
    let (agree, total) = spherical_agreement(2, 3);
    assert_eq!(agree, total);
}

#[test]
#[ignore = "2 x 50 poses, release build"]
fn general_route_matches_wrist_route_on_spherical_arms_100() {
    let (agree, total) = spherical_agreement(2, 50);
    assert!(agree as f64 >= 0.98 * total as f64, "{agree}/{total}");
}

/// The general arm of `examples/arm7-general.toml` (an offset, non-orthogonal
/// wrist), unrestricted joints for `S_0max`.
fn example_arm() -> Robot {
    let rows = [
        (85.0, 0.50, -0.29),
        (-53.0, 0.48, 0.0),
        (-89.0, 0.76, 0.05),
        (68.0, 0.55, 0.3),
        (75.0, 0.08, 0.4),
        (-60.0, 0.06, 0.1),
        (30.0, 0.05, 0.15),
    ];
    let limits = [
        (-146.0, 146.0),
        (-234.0, 10.0),
        (-115.0, 132.0),
        (-101.0, 118.0),
        (-150.0, 150.0),
        (-100.0, 100.0),
        (-170.0, 170.0),
    ];
    Robot::new(
        DhRobot::new(
            rows.iter()
                .map(|&(a, l, d): &(f64, f64, f64)| DhJoint {
                    alpha: a.to_radians(),
                    l,
                    d,
                })
                .collect(),
        ),
        TaskKind::SpatialPose,
        limits
            .iter()
            .map(|&(lo, hi): &(f64, f64)| Arc::new(lo.to_radians(), hi.to_radians()))
            .collect(),
        Robot::all_joints(N),
    )
    .expect("valid arm")
}

/// Whether the numerical oracle reaches `target` from one of `starts` starts.
fn reachable_by_ik(
    rows: &[DhJoint],
    target: &Isometry3<f64>,
    starts: usize,
    rng: &mut ChaCha8Rng,
) -> bool {
    (0..starts).any(|_| {
        let q0: Q = std::array::from_fn(|_| rng.gen_range(-PI..PI));
        solve_ik(rows, q0, target).is_some()
    })
}

#[test]
fn general_arm_estimate_has_s_f_within_s_0max() {
    let robot = example_arm();
    let settings = ftw_workspace::EstimatorSettings {
        grid: 0.25,
        orientations: 4,
        orientation_seed: 0,
    };
    let e = ftw_workspace::estimate(&robot, &settings).expect("general route");
    println!("grid 0.25, N_o 4: S_F {:.4}, S_0max {:.4}", e.s_f, e.s_0max);
    assert!(e.s_0max > 0.0);
    assert!(e.s_f >= 0.0 && e.s_f <= e.s_0max);
}

/// `S_0max` of the estimator (grid 0.08, `N_o` 25) against Monte Carlo over
/// the cylinder `r <= R, |z| <= R` (density `r`) times SO(3): `S_0max =
/// 2 pi (R^2 / 2) (2 R) pi^2 P(reachable)`, reachability by the numerical
/// oracle (40 starts).
#[test]
#[ignore = "about a minute in release"]
fn general_arm_s_0max_matches_monte_carlo() {
    let robot = example_arm().unrestricted();
    let settings = ftw_workspace::EstimatorSettings {
        grid: 0.08,
        orientations: 25,
        orientation_seed: 0,
    };
    let e = ftw_workspace::estimate(&robot, &settings).expect("general route");
    let reach = robot.reach();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let samples = 6000;
    let mut hits = 0usize;
    for _ in 0..samples {
        let r = reach * rng.gen_range(0.0f64..1.0).sqrt();
        let z = rng.gen_range(-reach..reach);
        let rot = ftw_workspace::pose::orientation_samples(rng.gen(), 0, 1)[0];
        let target = Isometry3::from_parts(Vector3::new(r, 0.0, z).into(), rot);
        if reachable_by_ik(robot.kinematics().joints(), &target, 40, &mut rng) {
            hits += 1;
        }
    }
    let p = hits as f64 / samples as f64;
    let volume = TAU * 0.5 * reach * reach * 2.0 * reach * PI * PI;
    let mc = volume * p;
    let se = volume * (p * (1.0 - p) / samples as f64).sqrt();
    println!(
        "S_0max: estimator {:.3} (grid 0.08, N_o 25), Monte Carlo {mc:.3} +- {se:.3} ({hits}/{samples}); relative difference {:.2}%",
        e.s_0max,
        100.0 * (e.s_0max - mc) / mc
    );
    assert!((e.s_0max - mc).abs() <= 0.05 * mc + 2.0 * se);
}
