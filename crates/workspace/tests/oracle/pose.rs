//! The brute-force oracle of the spatial-pose tests (`pose::brute_force`,
//! `pose::general_brute_force`): many-start numerical inverse kinematics
//! on the full 7-joint pose map, then continuation along the one-dimensional
//! null space of the 6x7 Jacobian until each self-motion manifold closes; and
//! the comparison of its manifolds, projections, C2 and C1 with the estimator.
//!
//! It knows nothing of the wrist decomposition or of the general route's rows,
//! so the one oracle checks both routes. Its damped least squares works on
//! the whole pose error (position and `log(R* R^T)`) with a fixed-size 6x7
//! Jacobian; the planar and spatial oracles' iterations differ from it and
//! from each other, so it keeps its own.

use super::param::wrap;
use ftw_kinematics::DhJoint;
use ftw_workspace::{Arc, ArcSet, PoseSolver, Robot, TaskPreimage};
use nalgebra::{Isometry3, Matrix6, SMatrix, UnitQuaternion, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Joints of the arms tested.
pub(crate) const N: usize = 7;
/// A configuration.
pub(crate) type Q = [f64; N];
/// Pose residual below which the iteration counts as converged.
pub(crate) const IK_TOL: f64 = 1e-11;
/// Continuation step (radians, joint-space Euclidean norm) of the quick pass;
/// the thorough pass takes a fifth of it.
pub(crate) const STEP: f64 = 0.01;
/// An IK solution closer than this (radians) to a traced curve is on it.
pub(crate) const ON_CURVE: f64 = 0.05;
/// Projections agree when their symmetric difference is below this (radians).
pub(crate) const MEASURE_TOL: f64 = 0.02;

/// The pose of frame 7 (built on [`DhJoint::transform`], independent of the
/// estimator's decomposition).
pub(crate) fn forward(rows: &[DhJoint], q: &Q) -> Isometry3<f64> {
    rows.iter()
        .zip(q)
        .fold(Isometry3::identity(), |t, (j, &a)| t * j.transform(a))
}

/// Pose error `(p* - p, log(R* R^T))` and the geometric Jacobian (columns
/// `(z_{i-1} x (p - o_{i-1}), z_{i-1})`).
pub(crate) fn error_and_jacobian(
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
pub(crate) fn solve_ik(rows: &[DhJoint], mut q: Q, target: &Isometry3<f64>) -> Option<Q> {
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
pub(crate) fn correct(rows: &[DhJoint], mut q: Q, target: &Isometry3<f64>) -> Option<Q> {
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
pub(crate) fn null_vector(j: &SMatrix<f64, 6, N>) -> [f64; N] {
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
pub(crate) fn dist(a: &Q, b: &Q) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| wrap(x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The self-motion manifold through `start`: predictor along the null
/// vector, corrector by Newton steps, until the curve closes. `None` if the
/// continuation fails (a singular point) or does not close.
pub(crate) fn trace(
    rows: &[DhJoint],
    start: Q,
    target: &Isometry3<f64>,
    step: f64,
) -> Option<Vec<Q>> {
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
pub(crate) fn oracle(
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
pub(crate) fn piece(a: f64, b: f64) -> Arc {
    let d = wrap(b - a);
    if d >= 0.0 {
        Arc::from_start_width(a, d)
    } else {
        Arc::from_start_width(b, -d)
    }
}

/// The oracle's projection onto joint `i`: the union of the curve pieces.
pub(crate) fn projection(curves: &[Vec<Q>], i: usize) -> ArcSet {
    ArcSet::from_arcs(
        curves
            .iter()
            .flat_map(|c| (0..c.len()).map(move |k| piece(c[k][i], c[(k + 1) % c.len()][i]))),
    )
}

/// Measure of the symmetric difference of two arc sets, as
/// `|a| + |b| - 2 |a n b|`. Not the spatial tests'
/// [`crate::oracle::arcs::symmetric_difference`] (`|a u b| - |a n b|`, clamped at
/// 0): the two round differently, so each comparison keeps its own.
pub(crate) fn symmetric_difference(a: &ArcSet, b: &ArcSet) -> f64 {
    a.measure() + b.measure() - 2.0 * a.intersection(b).measure()
}

/// The outcome of one comparison.
#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct Outcome {
    pub(crate) count: bool,
    pub(crate) projections: bool,
    pub(crate) c2: bool,
    pub(crate) c1: bool,
}

impl Outcome {
    pub(crate) fn all(&self) -> bool {
        self.count && self.projections && self.c2 && self.c1
    }
}

/// Compares estimator and oracle at the ray-frame pose `target`
/// (`(r, 0, z)`, rotation).
pub(crate) fn compare(
    robot: &Robot,
    solver: &PoseSolver,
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

/// The agreement of estimator and oracle over many poses, by kind of check.
#[derive(Debug, Default)]
pub(crate) struct Agreement {
    pub(crate) agree: usize,
    pub(crate) total: usize,
    /// Agreements on the manifold count, the projections, C2 and C1.
    pub(crate) by_kind: [usize; 4],
}

impl Agreement {
    /// Compares estimator and oracle at `target` (30 starts, [`STEP`]) and
    /// counts the outcome; the report of a disagreement is returned.
    pub(crate) fn add(
        &mut self,
        robot: &Robot,
        solver: &PoseSolver,
        target: &Isometry3<f64>,
        seed: u64,
    ) -> Option<String> {
        let (mut o, mut report) = compare(robot, solver, target, 30, STEP, seed);
        if !o.all() {
            // Settle with ten times the starts and a fifth of the step:
            // more starts only add curves, a finer step only finds the
            // narrow windows (of C1, of a projection's end) the quick
            // pass stepped over.
            (o, report) = compare(robot, solver, target, 300, STEP / 5.0, seed + 1);
        }
        self.total += 1;
        for (n, ok) in [o.count, o.projections, o.c2, o.c1].into_iter().enumerate() {
            self.by_kind[n] += usize::from(ok);
        }
        if o.all() {
            self.agree += 1;
            None
        } else {
            Some(report)
        }
    }

    /// Prints the totals.
    pub(crate) fn print(&self) {
        println!(
            "agreement {}/{}; count {}, projections {}, C2 {}, C1 {}",
            self.agree,
            self.total,
            self.by_kind[0],
            self.by_kind[1],
            self.by_kind[2],
            self.by_kind[3]
        );
    }
}

/// A reachable ray-frame pose: `f(theta)` for a random `theta` (inside the
/// limit box for every other pose, so that C1 is decided both ways), rotated
/// about joint 1 into the half-plane.
pub(crate) fn random_pose(robot: &Robot, rng: &mut ChaCha8Rng, k: usize) -> Isometry3<f64> {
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
pub(crate) fn ray_frame(t: &Isometry3<f64>) -> Isometry3<f64> {
    let (mut t, _) = into_ray_frame(t);
    t.translation.y = 0.0;
    t
}

/// The pose `f(theta)` of `robot` in the ray frame, and the rotation `beta`
/// that took it there.
pub(crate) fn ray_pose_of(robot: &Robot, theta: &[f64]) -> (Isometry3<f64>, f64) {
    into_ray_frame(&robot.kinematics().forward(theta))
}

/// The pose `t` rotated about joint 1 by `-beta` into the half-plane
/// `y = 0, x >= 0` (`y` to rounding), and `beta`.
fn into_ray_frame(t: &Isometry3<f64>) -> (Isometry3<f64>, f64) {
    let beta = t.translation.y.atan2(t.translation.x);
    let back = Isometry3::from_parts(
        Default::default(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -beta),
    );
    (back * t, beta)
}
