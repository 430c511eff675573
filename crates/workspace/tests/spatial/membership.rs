//! Membership in `W_F` of spatial-position robots against the oracle
//! ([`crate::oracle::spatial::oracle`]): 500 points each for T1 (DOR 1) and a
//! 5-joint arm (DOR 2), the DOR-2 misses classified by re-running the
//! estimator's own solver with extra samples of its sampled joint; and the
//! invariants the comparison rests on (shifting `A_1` shifts `B`; reachability
//! ignores the limits; the sampled joint moves). The last section holds the
//! regression cases of the defects found.

use super::cases::{dor2_arm, ray_frame, rotated_target, smm_robot, CONTAIN_TOL};
use crate::oracle::arcs::{distance_outside, symmetric_difference};
use crate::oracle::ik::ManyStartIk;
use crate::oracle::membership::Verdict;
use crate::oracle::param::{wrap, Param};
use crate::oracle::spatial::{oracle, Arm, Ik};
use crate::oracle::tally::{assert_agreement, c2_per_joint, Tally};
use crate::robots;
use ftw_workspace::spatial::{Joints, SpatialSolver};
use ftw_workspace::{beta_set, workspace_map, Arc, ArcSet, EstimatorSettings, Robot, TaskPreimage};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::time::Instant;

/// The estimator's verdict: `beta in B` of the ray-frame point `(r, z)`.
fn estimator_member(robot: &Robot, solver: &SpatialSolver, r: f64, z: f64, beta: f64) -> bool {
    beta_set(&solver.at(r, z), robot.limits(), robot.failure_prone()).contains(beta)
}

/// A test point in the ray frame: `(r, z)` and the base rotation `beta`.
#[derive(Debug, Clone, Copy)]
struct TestPoint {
    r: f64,
    z: f64,
    beta: f64,
}

/// The ray-frame coordinates of the position `f(theta)`.
fn point_of(arm: &Arm, theta: &[f64]) -> TestPoint {
    let (r, z, beta) = ray_frame(&arm.position(theta));
    TestPoint { r, z, beta }
}

/// A point uniform over the reach ball's enclosing cylinder and the rotations.
fn uniform_point(robot: &Robot, rng: &mut ChaCha8Rng) -> TestPoint {
    let reach = robot.reach();
    TestPoint {
        r: reach * rng.gen::<f64>().sqrt(),
        z: reach * rng.gen_range(-1.0..1.0),
        beta: rng.gen_range(-PI..PI),
    }
}

/// Test points, in turn: `f(theta)` with `theta` uniform in the limit box (C1
/// holds); `f(theta)` near `theta*` (or again in the box); uniform over the
/// cylinder of the reach; and, for half of all points, guided ones: a
/// ray-frame point jittered inside a random grid cell where the estimator's
/// `B` is not empty, with `beta` drawn from that cell's `B` widened by a fifth
/// of each arc's width on either side (inside `W_F` and across its boundary).
/// The oracle alone decides membership of every kind.
fn sample_points(
    robot: &Robot,
    star: Option<&[f64]>,
    count: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<TestPoint> {
    let arm = Arm::new(robot.kinematics());
    let n = robot.dof();
    let settings = EstimatorSettings {
        grid: 0.04,
        ..EstimatorSettings::for_task(robot.task())
    };
    let map = workspace_map(robot, &settings).expect("spatial map");
    let cell = map.estimate.cell_side;
    let occupied: Vec<_> = map.points.iter().filter(|p| !p.beta.is_empty()).collect();
    let in_box = |rng: &mut ChaCha8Rng| -> TestPoint {
        let theta: Vec<f64> = robot
            .limits()
            .iter()
            .map(|a| a.start() + a.width() * rng.gen::<f64>())
            .collect();
        point_of(&arm, &theta)
    };
    (0..count)
        .map(|k| match (k % 6, star) {
            (0, _) | (1, None) => in_box(rng),
            (1, Some(star)) => {
                let theta: Vec<f64> = (0..n)
                    .map(|i| star[i] + rng.gen_range(-0.15..0.15))
                    .collect();
                point_of(&arm, &theta)
            }
            (2, _) => uniform_point(robot, rng),
            _ if occupied.is_empty() => uniform_point(robot, rng),
            _ => {
                let c = occupied[rng.gen_range(0..occupied.len())];
                let arcs = c.beta.arcs();
                let a = arcs[rng.gen_range(0..arcs.len())];
                TestPoint {
                    r: (c.r + cell * rng.gen_range(-0.5..0.5)).max(0.0),
                    z: c.z + cell * rng.gen_range(-0.5..0.5),
                    beta: wrap(a.start() + a.width() * rng.gen_range(-0.2..1.2)),
                }
            }
        })
        .collect()
}

/// Prints one disagreement: the estimator's conditions and the oracle's
/// verdict, with the distance of `beta` to the nearest end of `B`.
fn report_disagreement(
    label: &str,
    robot: &Robot,
    solver: &SpatialSolver,
    p: TestPoint,
    exact: bool,
    v: &Verdict<Joints>,
) {
    let pre = solver.at(p.r, p.z);
    let limits = robot.limits();
    let c2 = c2_per_joint(&pre, limits, p.beta);
    let t = pre.base_angles_within_limits(true);
    let b = beta_set(&pre, limits, robot.failure_prone());
    let d_beta = b
        .arcs()
        .iter()
        .map(|a| a.margin(p.beta).abs())
        .fold(f64::INFINITY, f64::min);
    let cert_in_t = v.c1_theta.map(|th| t.contains(th[0] - p.beta));
    println!(
        "{label}: disagreement at r = {}, z = {}, beta = {}: estimator {exact} (C2 per joint {c2:?}, \
         beta {d_beta:.2e} rad from an end of B), oracle C1 {} (certificate's theta_1 - beta in T: {cert_in_t:?}), \
         C2 failure {:?}",
        p.r,
        p.z,
        p.beta,
        v.c1(),
        v.c2_failure
    );
}

/// Compares oracle and estimator membership on `count` sampled points;
/// returns the tally and the points of disagreement with the oracle's verdict.
fn compare_membership(
    label: &str,
    robot: &Robot,
    star: Option<&[f64]>,
    count: usize,
    seed: u64,
) -> (Tally, Vec<(TestPoint, bool)>) {
    let started = Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let solver = SpatialSolver::new(robot).expect("well-posed robot");
    let arm = Arm::new(robot.kinematics());
    let mut tally = Tally::default();
    let mut disagreements = Vec::new();
    for p in sample_points(robot, star, count, &mut rng) {
        let exact = estimator_member(robot, &solver, p.r, p.z, p.beta);
        let target = rotated_target(p.r, p.z, p.beta);
        let (verdict, thorough) = oracle(robot, &arm, target, exact, &mut rng);
        tally.add(exact, &verdict, thorough);
        if verdict.member() != exact {
            report_disagreement(label, robot, &solver, p, exact, &verdict);
            disagreements.push((p, verdict.member()));
        }
    }
    tally.summary(label, started.elapsed().as_secs_f64());
    (tally, disagreements)
}

#[test]
fn t1_membership_matches_brute_force() {
    let (t, _) = compare_membership("T1 (DOR 1)", &robots::t1(), None, 500, 401);
    assert_agreement(&t, 500, 0.99, 0.2);
}

/// The joint a DOR-2 solver samples at `(r, z)`: the one (of joints 2..n)
/// constant on every manifold, if the pre-image is not empty.
fn sampled_joint(solver: &SpatialSolver, r: f64, z: f64, n: usize) -> Option<usize> {
    let manifolds = solver.at(r, z).manifolds();
    if manifolds.is_empty() {
        return None;
    }
    (1..n).find(|&j| {
        manifolds
            .iter()
            .all(|m| m.points.iter().all(|q| q[j] == m.points[0][j]))
    })
}

/// Up to three angles of `limit` outside `set`: the middles of the widest gaps.
fn uncovered_samples(limit: Arc, set: &ArcSet) -> Vec<f64> {
    let mut gaps = set
        .complement()
        .intersection(&ArcSet::from_arc(limit))
        .arcs();
    gaps.sort_by(|a, b| b.width().total_cmp(&a.width()));
    gaps.iter()
        .take(3)
        .map(|g| g.start() + 0.5 * g.width())
        .collect()
}

/// Why the estimator misses a point of `W_F` (DOR 2).
#[derive(Debug, Clone, PartialEq)]
enum Miss {
    /// Extra samples of the sampled joint settle it: the sampling's inner
    /// approximation.
    Sampling,
    /// The exact one-parameter slice through the oracle's C1 certificate
    /// `theta` (the sampled joint held at `theta_j`) does not contain its base
    /// angle, though every joint lies inside its limits: a defect of the base
    /// angles `T` on a swept manifold, not of the sampling.
    C1Slice(Joints),
    /// Neither.
    Unexplained,
}

/// Classifies a point the oracle puts inside `W_F` and the estimator outside.
/// The estimator's own solver is given extra samples of the sampled swept
/// joint `j` where the oracle's certificates have it (the robot with `A_j` a
/// single value, which the solver sweeps as its one exact sample in `A_j`).
/// In each round the condition that still fails is located (a gap of `A_i` in
/// `P_i`, or the missing base angle of C1), the oracle solves there, and joint
/// `j` of its configuration becomes a new sample; at most `rounds` rounds.
/// A point that stays missed is a [`Miss::C1Slice`] if some C1 certificate
/// was missed by its own exact slice.
fn classify_miss(
    robot: &Robot,
    solver: &SpatialSolver,
    j: usize,
    p: TestPoint,
    rounds: usize,
    rng: &mut ChaCha8Rng,
) -> Miss {
    let n = robot.dof();
    let limits = robot.limits();
    let fp = robot.failure_prone();
    let arm = Arm::new(robot.kinematics());
    let ik = Ik {
        arm: &arm,
        target: Vector3::new(p.r, 0.0, p.z),
    };
    let a1_ray = Arc::from_start_width(limits[0].start() - p.beta, limits[0].width());
    let pin = |v: f64| {
        let mut l = limits.to_vec();
        l[j] = Arc::point(v);
        let r = Robot::new(robot.kinematics().clone(), robot.task(), l, fp.to_vec())
            .expect("valid robot");
        SpatialSolver::new(&r).expect("well-posed robot")
    };
    let mut pinned: Vec<(f64, SpatialSolver)> = Vec::new();
    let mut slice_miss = None;
    for _ in 0..rounds {
        let base = solver.at(p.r, p.z);
        let extra: Vec<_> = pinned.iter().map(|(v, s)| (*v, s.at(p.r, p.z))).collect();
        let projection = |i: usize| {
            extra
                .iter()
                .filter(|(_, e)| e.reachable())
                .fold(base.projection(i), |acc, (_, e)| {
                    acc.union(&e.projection(i))
                })
        };
        // Base angles only from samples inside A_j (C1 needs theta_j in A_j).
        let t = extra
            .iter()
            .filter(|(v, e)| limits[j].contains(*v) && e.reachable())
            .fold(base.base_angles_within_limits(true), |acc, (_, e)| {
                acc.union(&e.base_angles_within_limits(true))
            });
        let mut values = Vec::new();
        let mut locked = |i: usize, qs: Vec<f64>, values: &mut Vec<f64>| {
            for q in qs {
                let mut params = vec![Param::Free; n];
                params[i] = Param::Fixed(q);
                if let Some(theta) = ik.find(&params, None, 100, rng) {
                    values.push(theta[j]);
                }
            }
        };
        let mut c2 = true;
        for &i in fp.iter().filter(|&&i| i != 0) {
            let pi = projection(i);
            if !pi.contains_arc(limits[i]) {
                c2 = false;
                locked(i, uncovered_samples(limits[i], &pi), &mut values);
            }
        }
        let p0 = projection(0);
        if fp.contains(&0) && !p0.contains_arc(a1_ray) {
            c2 = false;
            locked(0, uncovered_samples(a1_ray, &p0), &mut values);
        }
        let c1 =
            !t.is_empty() && (limits[0].is_full() || t.subtracted_from(limits[0]).contains(p.beta));
        if c1 && c2 {
            return Miss::Sampling;
        }
        if !c1 {
            let mut inside: Vec<Param> = limits.iter().map(|&a| Param::inside(a)).collect();
            inside[0] = Param::inside(a1_ray);
            if let Some(theta) = ik.find(&inside, None, 400, rng) {
                let slice = pin(theta[j]).at(p.r, p.z).base_angles_within_limits(true);
                if slice_miss.is_none() && distance_outside(&slice, theta[0]) > CONTAIN_TOL {
                    slice_miss = Some(theta);
                }
                values.push(theta[j]);
            }
        }
        if values.is_empty() {
            break;
        }
        pinned.extend(values.into_iter().map(|v| (v, pin(v))));
    }
    slice_miss.map_or(Miss::Unexplained, Miss::C1Slice)
}

/// One membership comparison with its disagreements classified.
#[derive(Debug)]
struct MembershipRun {
    tally: Tally,
    /// Each disagreement with its classification (`None`: the estimator
    /// says "in", the oracle "out").
    misses: Vec<(TestPoint, Option<Miss>)>,
}

/// The DOR-2 comparison, run once and shared by the tests that read it.
fn dor2_run() -> &'static MembershipRun {
    static RUN: std::sync::OnceLock<MembershipRun> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let (robot, star) = dor2_arm();
        let label = "DOR 2 spatial-position";
        let (tally, disagreements) = compare_membership(label, &robot, Some(&star), 500, 402);
        let started = Instant::now();
        let solver = SpatialSolver::new(&robot).expect("well-posed robot");
        let mut rng = ChaCha8Rng::seed_from_u64(404);
        let misses: Vec<(TestPoint, Option<Miss>)> = disagreements
            .iter()
            .map(|&(p, oracle_in)| {
                let miss = oracle_in.then(|| match sampled_joint(&solver, p.r, p.z, robot.dof()) {
                    Some(j) => classify_miss(&robot, &solver, j, p, 8, &mut rng),
                    None => Miss::Unexplained,
                });
                (p, miss)
            })
            .collect();
        let count = |m: &dyn Fn(&Miss) -> bool| misses.iter().filter(|(_, x)| x.as_ref().is_some_and(m)).count();
        println!(
            "{label}: of {} disagreements, {} are settled by extra samples of the sampled joint where the oracle's \
             certificates have it, {} are C1 misses on the exact slice through a certificate, {} unexplained \
             ({:.1} s); agreement with the sampling settled {:.2}%",
            misses.len(),
            count(&|m| *m == Miss::Sampling),
            count(&|m| matches!(m, Miss::C1Slice(_))),
            count(&|m| *m == Miss::Unexplained),
            started.elapsed().as_secs_f64(),
            100.0 * (tally.agree + count(&|m| *m == Miss::Sampling)) as f64 / tally.points as f64
        );
        for (p, m) in &misses {
            if let Some(Miss::C1Slice(theta)) = m {
                println!("{label}: C1 miss at {p:?}: certificate (ray frame) {:?}", &theta[..robot.dof()]);
            }
        }
        MembershipRun { tally, misses }
    })
}

#[test]
fn dor2_membership_matches_brute_force() {
    let run = dor2_run();
    assert_agreement(&run.tally, 500, 0.99, 0.2);
}

#[test]
fn dor2_misses_come_from_sampling_or_c1_slices() {
    // For DOR 2 the solver sweeps one joint exactly and samples the other
    // (spatial.rs), so its projections and base angles are inner
    // approximations: B can only be too small, and every point it misses must
    // be found once the sampled joint gets the oracle's values, unless the
    // exact slice itself misses the C1 certificate (the DOR-1 defect of
    // `t1_thin_c1_window_is_found`).
    let run = dor2_run();
    assert_eq!(run.tally.estimator_only, 0, "the estimator's B exceeds W_F");
    let unexplained: Vec<_> = run
        .misses
        .iter()
        .filter(|(_, m)| *m == Some(Miss::Unexplained))
        .collect();
    assert!(unexplained.is_empty(), "unexplained: {unexplained:?}");
}

#[test]
fn shifting_a1_shifts_the_beta_set() {
    // beta in B for the robot with A_1 shifted by delta iff beta - delta in B
    // for the original: B' = B + delta (DESIGN.md section 3).
    let mut rng = ChaCha8Rng::seed_from_u64(504);
    let mut robots: Vec<(Robot, Vec<f64>)> = (0..30).map(|s| smm_robot(4, 600 + s)).collect();
    let t1 = robots::t1();
    let t1_star: Vec<f64> = t1
        .limits()
        .iter()
        .map(|a| a.start() + 0.5 * a.width())
        .collect();
    robots.push((t1, t1_star));
    let (mut cases, mut non_empty) = (0, 0);
    for (robot, star) in &robots {
        let Ok(solver) = SpatialSolver::new(robot) else {
            continue;
        };
        let arm = Arm::new(robot.kinematics());
        for _ in 0..4 {
            let theta: Vec<f64> = star.iter().map(|t| t + rng.gen_range(-0.2..0.2)).collect();
            let p = point_of(&arm, &theta);
            let delta = rng.gen_range(-PI..PI);
            let mut limits = robot.limits().to_vec();
            limits[0] = Arc::from_start_width(limits[0].start() + delta, limits[0].width());
            let shifted = Robot::new(
                robot.kinematics().clone(),
                robot.task(),
                limits,
                robot.failure_prone().to_vec(),
            )
            .expect("valid robot");
            let shifted_solver = SpatialSolver::new(&shifted).expect("same kinematics");
            let b = beta_set(&solver.at(p.r, p.z), robot.limits(), robot.failure_prone());
            let b_shifted = beta_set(
                &shifted_solver.at(p.r, p.z),
                shifted.limits(),
                shifted.failure_prone(),
            );
            let d = symmetric_difference(&b_shifted, &b.rotated(delta));
            assert!(
                d < 1e-9 && b_shifted.arcs().len() == b.arcs().len(),
                "B {:?} shifted by {delta} != {:?} (difference {d:e})",
                b.arcs(),
                b_shifted.arcs()
            );
            cases += 1;
            non_empty += usize::from(!b.is_empty());
        }
    }
    println!("{cases} shifts of A_1 checked, {non_empty} with a non-empty B");
    assert!(non_empty >= 20, "only {non_empty} non-empty B");
}

#[test]
fn dor2_reachability_does_not_depend_on_the_limits() {
    // S_0max counts the pre-image with every joint free, so the position of
    // any configuration is reachable, whatever the artificial limits.
    let (robot, _) = dor2_arm();
    let solver = SpatialSolver::new(&robot).expect("well-posed robot");
    let arm = Arm::new(robot.kinematics());
    let mut rng = ChaCha8Rng::seed_from_u64(505);
    let (mut outside, mut missed) = (0, Vec::new());
    for _ in 0..200 {
        let theta: Vec<f64> = (0..robot.dof()).map(|_| rng.gen_range(-PI..PI)).collect();
        outside += usize::from(
            robot
                .limits()
                .iter()
                .zip(&theta)
                .any(|(a, &t)| !a.contains(t)),
        );
        let p = point_of(&arm, &theta);
        if !solver.at(p.r, p.z).reachable() {
            missed.push((p, theta));
        }
    }
    println!("DOR 2: {} of 200 positions of random configurations ({outside} outside the limits) unreachable", missed.len());
    assert!(missed.len() <= 2, "unreachable: {missed:?}");
}

#[test]
fn dor2_projection_of_the_sampled_joint_is_an_arc() {
    // At a regular point of a two-dimensional pre-image every joint moves, the
    // sampled one included: P_j holds an arc around theta*_j, which the
    // oracle confirms joint by joint.
    let (robot, star) = dor2_arm();
    let solver = SpatialSolver::new(&robot).expect("well-posed robot");
    let arm = Arm::new(robot.kinematics());
    let p = point_of(&arm, &star);
    let j = sampled_joint(&solver, p.r, p.z, robot.dof()).expect("theta* is reachable");
    let ik = Ik {
        arm: &arm,
        target: Vector3::new(p.r, 0.0, p.z),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(506);
    let half = 0.05;
    for k in -5..=5 {
        let mut params = vec![Param::Free; robot.dof()];
        params[j] = Param::Fixed(star[j] + half * k as f64 / 5.0);
        assert!(
            ik.find(&params, None, 200, &mut rng).is_some(),
            "oracle: joint {j} locked at step {k}"
        );
    }
    let pj = solver.at(p.r, p.z).projection(j);
    assert!(
        pj.contains_arc(Arc::new(star[j] - half, star[j] + half)),
        "P_{} = {:?} misses theta*_j = {} +- {half}",
        j + 1,
        pj.arcs(),
        star[j]
    );
}

// ---------------------------------------------------------------------------
// Regressions: estimator defects the membership comparison found.

/// A C1 window of T1 on a manifold that falls between two graph vertices,
/// once missed (`base_angles_within_limits` interpolated the margin along an
/// edge only where it changes sign), so that `T` and `B` came out empty. Found
/// by the oracle's trace; [`dor2_misses_come_from_sampling_or_c1_slices`]
/// classifies the same kind of miss on the DOR-2 arm.
#[test]
fn t1_thin_c1_window_is_found() {
    let robot = robots::t1();
    let (r, z) = (0.9362013303040608, -0.9214665679959471);
    // A pre-image point (ray frame) from the oracle's trace, with joints 2..4
    // inside their limits by more than 9e-3 rad.
    let theta = [
        -2.868190063836405,
        2.2144475334984657,
        0.6475011871924493,
        -1.7532047552465428,
    ];
    let arm = Arm::new(robot.kinematics());
    assert!((arm.position(&theta) - Vector3::new(r, 0.0, z)).norm() < 1e-12);
    for (a, &t) in robot.limits().iter().zip(&theta).skip(1) {
        assert!(a.margin(t) > 9e-3);
    }
    let solver = SpatialSolver::new(&robot).expect("T1 is well posed");
    let t = solver.at(r, z).base_angles_within_limits(true);
    assert!(
        t.contains(theta[0]),
        "theta_1 = {} not in T = {:?}",
        theta[0],
        t.arcs()
    );
}

/// A cell of S5 (`examples/spatial5.toml`, grid 0.04) that the estimator
/// once left out of `W_F` for most rotations: a projection's extreme next to
/// a fold of the exactly swept joint was a sharp peak in the swept angle,
/// the parabolic search stepped past it and stopped short, and C2 failed.
/// The oracle finds every rotation tested of the recovered 5.1 rad in `W_F`.
/// S_F of S5 moved from 21.994 to 22.140 m^3 (+0.66%) with the fix, from
/// this cell alone.
#[test]
fn s5_extreme_next_to_a_fold_of_the_swept_joint_keeps_the_cell() {
    let robot = robots::s5();
    let (r, z) = (1.7297672378834514, -0.19219635976482774);
    let solver = SpatialSolver::new(&robot).expect("S5 is well posed");
    let b = beta_set(&solver.at(r, z), robot.limits(), robot.failure_prone());
    let arm = Arm::new(robot.kinematics());
    let mut rng = ChaCha8Rng::seed_from_u64(510);
    // The recovered rotations: [5.106, 5.106 + 5.133] rad.
    for k in 0..5 {
        let beta = 5.1063 + 5.1330 * (k as f64 + 0.5) / 5.0;
        let (verdict, _) = oracle(&robot, &arm, rotated_target(r, z, beta), true, &mut rng);
        assert!(verdict.member(), "oracle: beta = {beta} outside W_F");
        assert!(b.contains(beta), "B = {:?} misses beta = {beta}", b.arcs());
    }
}

/// Regression (issue 35, fixed by the DOR-1 C1 windows): the one
/// disagreement of [`t1_membership_matches_brute_force`] was conservative.
/// The curve dips into the limit box between two graph vertices, by 9.3e-4
/// rad in joint 4 and 1.5e-2 in joint 2, while the best vertex of either
/// manifold is 0.135 rad outside it. The estimator now searches the limit
/// margin between vertices for `DOR = 1` too, so `T` holds the oracle's
/// certificate below.
#[test]
fn t1_c1_window_without_a_feasible_vertex_is_found() {
    let robot = robots::t1();
    let (r, z, beta) = (0.8081702484364881, -1.0425585278306673, -2.899364250347009);
    // The oracle's certificate (rotated frame: theta_1 includes beta).
    let theta = [
        6.793146125376065,
        2.2145877398827243,
        7.078679610663669,
        4.521328942200172,
    ];
    let arm = Arm::new(robot.kinematics());
    assert!((arm.position(&theta) - rotated_target(r, z, beta)).norm() < 1e-9);
    for (a, &t) in robot.limits().iter().zip(&theta) {
        assert!(a.margin(t) > 9e-4);
    }
    let solver = SpatialSolver::new(&robot).expect("T1 is well posed");
    let t = solver.at(r, z).base_angles_within_limits(true);
    assert!(
        t.contains(theta[0] - beta),
        "theta_1 - beta = {} not in T = {:?}",
        theta[0] - beta,
        t.arcs()
    );
}
