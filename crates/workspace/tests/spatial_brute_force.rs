//! An independent brute-force oracle for the spatial-position pre-images of
//! `spatial.rs` and for membership in `W_F` of spatial robots (DESIGN.md
//! sections 2 and 3), and its comparison with the estimator.
//!
//! The oracle knows nothing of the solver's rows, its quartic or its graph. It
//! works on the forward kinematics of `ftw_kinematics` alone:
//!
//! - pre-images (`DOR = 1`): numerical inverse kinematics (Levenberg-Marquardt)
//!   from many random starts finds points of `f^-1(x)`; each point not on a
//!   curve found before is traced by predictor-corrector continuation along the
//!   null vector of the position Jacobian until the curve closes. Each traced
//!   curve is one self-motion manifold; the range of joint `i` over it is the
//!   extent of the unwrapped angle (the full circle if the curve winds around
//!   joint `i`), with every extreme refined by bisection on the curve to the
//!   critical point `n_i = 0` (DESIGN.md section 2);
//! - membership (any `DOR`): C1 by a solve in which every limited joint is
//!   parametrised inside its arc, `theta = mid + half sin(u)`; C2 by locking
//!   each joint at densely sampled values of `A_i`, ends included, and solving
//!   for the others, continued from the previous value and restarted at random
//!   where the continuation fails (the approach of `tests/brute_force.rs`).
//!
//! A found configuration is a certificate; the oracle can only miss things (a
//! manifold none of its starts lands on, a gap in a locked projection narrower
//! than its step). Wherever its quick pass disagrees with the estimator a
//! thorough pass (ten times the starts, finer steps) decides.
//!
//! What is compared: for 1,000 random 4-joint robots and reachable points, the
//! number of self-motion manifolds (one estimator component per oracle curve)
//! and every projection `P_i` (symmetric difference at most 0.02 rad, and the
//! estimator's inside the oracle's widened by 1e-6 rad); membership in `W_F`
//! on 500 points each for T1 (DOR 1) and a 5-joint arm (DOR 2), the DOR-2
//! misses classified by re-running the estimator's own solver with extra
//! samples of its sampled joint; the rotation about joint 1; and that every
//! vertex is a point of the pre-image. The last section holds reproducers of
//! the estimator defects the comparisons found, ignored until fixed.

mod common;

use common::{wrap, Param};

use ftw_kinematics::{null_space_basis, DhJoint, DhRobot, TaskKind};
use ftw_workspace::spatial::{Joints, SpatialError, SpatialSolver};
use ftw_workspace::{beta_set, workspace_map, Arc, ArcSet, EstimatorSettings, Robot, TaskPreimage};
use nalgebra::{Isometry3, Matrix3, SMatrix, Vector3, Vector4};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::time::Instant;

/// Most joints handled here (the solver's [`ftw_workspace::spatial::MAX_JOINTS`]).
const MAX_N: usize = ftw_workspace::spatial::MAX_JOINTS;
/// Residual (metres) below which the Levenberg-Marquardt iteration stops.
const IK_TOL: f64 = 1e-11;
/// Residual (metres) below which a task point counts as reached.
const REACH_TOL: f64 = 1e-8;
/// Iteration cap of one Levenberg-Marquardt solve.
const MAX_ITERS: usize = 300;
/// Residual (metres) of a point on a traced curve after correction.
const CURVE_TOL: f64 = 1e-12;

// ---------------------------------------------------------------------------
// Kinematics: position and position Jacobian without allocation.

/// The position chain of a DH robot, evaluated with fixed-size types (the
/// oracle calls it millions of times). Built on [`DhJoint::transform`] and
/// checked against [`DhRobot::forward`] and [`DhRobot::task_jacobian`] in
/// [`fixed_size_kinematics_match_dh_robot`].
struct Arm {
    joints: Vec<DhJoint>,
}

impl Arm {
    fn new(kin: &DhRobot) -> Arm {
        assert!(kin.dof() <= MAX_N);
        Arm {
            joints: kin.joints().to_vec(),
        }
    }

    fn n(&self) -> usize {
        self.joints.len()
    }

    /// Origin of frame `n` in frame 0.
    fn position(&self, theta: &[f64]) -> Vector3<f64> {
        let mut t = Isometry3::identity();
        for (j, &q) in self.joints.iter().zip(theta) {
            t *= j.transform(q);
        }
        t.translation.vector
    }

    /// Origin of frame `n` and the position Jacobian (columns past `n` zero):
    /// column `i` is `z_{i-1} x (p_n - p_{i-1})`.
    fn jacobian(&self, theta: &[f64]) -> (Vector3<f64>, SMatrix<f64, 3, MAX_N>) {
        let n = self.n();
        let mut t = Isometry3::identity();
        let mut axes = [Vector3::zeros(); MAX_N];
        let mut origins = [Vector3::zeros(); MAX_N];
        for i in 0..n {
            axes[i] = t.rotation * Vector3::z();
            origins[i] = t.translation.vector;
            t *= self.joints[i].transform(theta[i]);
        }
        let p = t.translation.vector;
        let mut jac = SMatrix::<f64, 3, MAX_N>::zeros();
        for i in 0..n {
            jac.set_column(i, &axes[i].cross(&(p - origins[i])));
        }
        (p, jac)
    }
}

// ---------------------------------------------------------------------------
// Numerical inverse kinematics from many starts (as in tests/brute_force.rs).

/// How one joint angle is parametrised by an unconstrained variable `u`.
/// Numerical inverse kinematics towards one position.
struct Ik<'a> {
    arm: &'a Arm,
    target: Vector3<f64>,
}

impl Ik<'_> {
    fn thetas(params: &[Param], u: &[f64]) -> Joints {
        let mut theta = [0.0; MAX_N];
        for (k, (p, &v)) in params.iter().zip(u).enumerate() {
            theta[k] = p.theta(v);
        }
        theta
    }

    /// Levenberg-Marquardt from `u` (updated in place); returns the final
    /// residual norm.
    fn solve(&self, params: &[Param], u: &mut [f64]) -> f64 {
        let n = u.len();
        let mut theta = Self::thetas(params, u);
        let mut e = self.arm.position(&theta[..n]) - self.target;
        let mut cost = e.norm_squared();
        let mut lambda = 1e-6;
        let mut cost_at_check = cost;
        for it in 0..MAX_ITERS {
            if cost.sqrt() < IK_TOL {
                break;
            }
            // Stalled: 30 iterations without a tenfold drop (a local minimum).
            if it % 30 == 29 {
                if cost > 0.1 * cost_at_check {
                    break;
                }
                cost_at_check = cost;
            }
            let (_, mut j) = self.arm.jacobian(&theta[..n]);
            for k in 0..n {
                let s = params[k].dtheta(u[k]);
                j.column_mut(k).scale_mut(s);
            }
            let jjt = j * j.transpose();
            let mut accepted = false;
            while lambda < 1e6 {
                let a = jjt + Matrix3::identity() * lambda;
                let Some(inv) = a.try_inverse() else {
                    lambda *= 10.0;
                    continue;
                };
                let du = j.transpose() * (inv * e);
                let mut u_new = [0.0; MAX_N];
                for k in 0..n {
                    u_new[k] = u[k] - du[k];
                }
                let theta_new = Self::thetas(params, &u_new[..n]);
                let e_new = self.arm.position(&theta_new[..n]) - self.target;
                let c_new = e_new.norm_squared();
                if c_new < cost {
                    u.copy_from_slice(&u_new[..n]);
                    theta = theta_new;
                    e = e_new;
                    cost = c_new;
                    lambda = (lambda * 0.2).max(1e-12);
                    accepted = true;
                    break;
                }
                lambda *= 8.0;
            }
            if !accepted {
                break;
            }
        }
        cost.sqrt()
    }

    /// A configuration reaching the target with joint `k` given by `params[k]`,
    /// from `starts` random starts (after the optional warm start), or `None`.
    fn find(
        &self,
        params: &[Param],
        warm: Option<&Joints>,
        starts: usize,
        rng: &mut ChaCha8Rng,
    ) -> Option<Joints> {
        let n = params.len();
        if let Some(theta) = warm {
            let mut u = [0.0; MAX_N];
            for k in 0..n {
                u[k] = params[k].variable_for(theta[k]);
            }
            if self.solve(params, &mut u[..n]) < REACH_TOL {
                return Some(Ik::thetas(params, &u[..n]));
            }
        }
        for _ in 0..starts {
            let mut u = [0.0; MAX_N];
            for v in &mut u[..n] {
                *v = rng.gen_range(-PI..PI);
            }
            if self.solve(params, &mut u[..n]) < REACH_TOL {
                return Some(Ik::thetas(params, &u[..n]));
            }
        }
        None
    }
}

// ---------------------------------------------------------------------------
// DOR 1: self-motion manifolds by continuation.

/// A configuration of a 4-joint arm.
type Q4 = Vector4<f64>;

/// One self-motion manifold found by the oracle: a closed curve in joint space.
#[derive(Debug, Clone)]
struct Curve {
    /// Points on the curve, in order, with continuous (unwrapped) angles; the
    /// last lies just past the first (modulo `2 pi` per joint).
    points: Vec<Q4>,
    /// Range of each joint over the curve (extremes refined to the critical
    /// points), the full circle where the curve winds around the joint.
    ranges: [Arc; 4],
    /// Smallest singular value of the position Jacobian at the points.
    min_sigma: f64,
}

impl Curve {
    /// Distance (joint space, radians) from `q` to the polyline of the curve.
    fn distance(&self, q: &Q4) -> f64 {
        let mut best = f64::INFINITY;
        for w in self.points.windows(2) {
            let a = (q - w[0]).map(wrap);
            let seg = w[1] - w[0];
            let tau = (a.dot(&seg) / seg.norm_squared().max(1e-300)).clamp(0.0, 1.0);
            best = best.min((a - seg * tau).norm());
        }
        best
    }

    /// Joint-space length of the polyline.
    fn length(&self) -> f64 {
        self.points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
    }
}

/// How hard the oracle tries to find every manifold.
#[derive(Debug, Clone, Copy)]
struct TraceEffort {
    /// Random starts of the inverse kinematics.
    starts: usize,
    /// Largest continuation step (joint space, radians).
    h_max: f64,
}

/// The oracle's first pass.
const QUICK_TRACE: TraceEffort = TraceEffort {
    starts: 200,
    h_max: 0.1,
};

/// The pass that settles a disagreement: ten times the starts, a fifth of the
/// step. More starts can only add manifolds; a finer step only separates
/// curves the quick pass may have joined.
const THOROUGH_TRACE: TraceEffort = TraceEffort {
    starts: 2000,
    h_max: 0.02,
};

/// An IK solution closer than this (radians) to a traced curve is on it.
const ON_CURVE: f64 = 0.01;

/// Continuation on the pre-image `f^-1(x)` of a 4-joint arm.
struct Tracer<'a> {
    arm: &'a Arm,
    target: Vector3<f64>,
}

impl Tracer<'_> {
    fn slice(q: &Q4) -> [f64; 4] {
        [q[0], q[1], q[2], q[3]]
    }

    /// Newton's method with minimum-norm steps onto the pre-image; returns the
    /// iterations used, or `None` if it does not converge in 8.
    fn correct(&self, q: &mut Q4) -> Option<usize> {
        for it in 0..8 {
            let (p, j) = self.arm.jacobian(&Self::slice(q));
            let e = p - self.target;
            if e.norm() < CURVE_TOL {
                return Some(it);
            }
            let j4 = j.fixed_columns::<4>(0).into_owned();
            let inv = (j4 * j4.transpose()).try_inverse()?;
            *q -= j4.transpose() * (inv * e);
        }
        let e = self.arm.position(&Self::slice(q)) - self.target;
        (e.norm() < 1e-10).then_some(8)
    }

    /// The unit null vector of the position Jacobian (generalised cross
    /// product of its rows), and the Jacobian's smallest singular value.
    fn null(&self, q: &Q4) -> (Q4, f64) {
        let (_, j) = self.arm.jacobian(&Self::slice(q));
        let j4 = j.fixed_columns::<4>(0).into_owned();
        let minor = |skip: usize| {
            let cols: Vec<usize> = (0..4).filter(|&c| c != skip).collect();
            Matrix3::from_fn(|r, c| j4[(r, cols[c])]).determinant()
        };
        let v = Q4::new(minor(0), -minor(1), minor(2), -minor(3));
        let sigma = j4.singular_values().min();
        (v / v.norm().max(1e-300), sigma)
    }

    /// The curve through the pre-image point `start`, traced until it closes;
    /// `None` if the continuation stalls or runs too long.
    fn trace(&self, start: &Q4, h_max: f64) -> Option<Curve> {
        let mut q = *start;
        self.correct(&mut q)?;
        let q0 = q;
        let (t0, s0) = self.null(&q0);
        let mut dir = t0;
        let mut points = vec![q0];
        let mut dirs = vec![t0];
        let mut min_sigma = s0;
        let mut h = 0.5 * h_max;
        let mut length = 0.0;
        let max_steps = (400.0 / h_max) as usize;
        loop {
            if points.len() > max_steps {
                return None;
            }
            let predicted = q + dir * h;
            let mut cand = predicted;
            let ok = match self.correct(&mut cand) {
                Some(it) if it <= 5 && (cand - predicted).norm() <= 0.3 * h => Some(it),
                _ => None,
            };
            let Some(it) = ok else {
                h *= 0.5;
                if h < 1e-7 {
                    return None;
                }
                continue;
            };
            let (mut t, sigma) = self.null(&cand);
            if t.dot(&dir) < 0.0 {
                t = -t;
            }
            if t.dot(&dir) < 0.25f64.cos() {
                h *= 0.5;
                if h < 1e-7 {
                    return None;
                }
                continue;
            }
            // Closed: the step passes the start, heading the same way.
            let a = (q0 - q).map(wrap);
            let seg = cand - q;
            let tau = a.dot(&seg) / seg.norm_squared();
            let closes = points.len() >= 4
                && (-0.05..=1.05).contains(&tau)
                && (a - seg * tau).norm() <= 0.1 * seg.norm()
                && t.dot(&t0) > 0.9;
            length += seg.norm();
            q = cand;
            dir = t;
            points.push(q);
            dirs.push(t);
            min_sigma = min_sigma.min(sigma);
            if closes && length > 2.0 * seg.norm() {
                break;
            }
            if it <= 2 {
                h = (1.5 * h).min(h_max);
            }
        }
        let last = points[points.len() - 1];
        let mut ranges = [Arc::FULL; 4];
        for (i, range) in ranges.iter_mut().enumerate() {
            let winding = ((last[i] - q0[i]) / TAU).round();
            if winding != 0.0 {
                continue;
            }
            let mut lo = points.iter().map(|p| p[i]).fold(f64::INFINITY, f64::min);
            let mut hi = points
                .iter()
                .map(|p| p[i])
                .fold(f64::NEG_INFINITY, f64::max);
            for k in 0..points.len() - 1 {
                if dirs[k][i].signum() != dirs[k + 1][i].signum() {
                    if let Some(v) = self.extreme(&points[k], &points[k + 1], dirs[k][i], i) {
                        lo = lo.min(v);
                        hi = hi.max(v);
                    }
                }
            }
            if hi - lo < TAU {
                *range = Arc::new(lo, hi);
            }
        }
        Some(Curve {
            points,
            ranges,
            min_sigma,
        })
    }

    /// The critical value of joint `i` between the neighbouring curve points
    /// `a` and `b` (its null-vector component changes sign from `sign_a`):
    /// bisection on the curve, each midpoint corrected onto it.
    fn extreme(&self, a: &Q4, b: &Q4, sign_a: f64, i: usize) -> Option<f64> {
        let (mut a, mut b) = (*a, *b);
        for _ in 0..60 {
            if (b - a).norm() < 1e-13 {
                break;
            }
            let mut m = 0.5 * (a + b);
            self.correct(&mut m)?;
            let (mut t, _) = self.null(&m);
            if t.dot(&(b - a)) < 0.0 {
                t = -t;
            }
            if t[i].signum() == sign_a.signum() {
                a = m;
            } else {
                b = m;
            }
        }
        Some(0.5 * (a[i] + b[i]))
    }
}

/// The oracle's pre-image of the ray-frame point `(r, 0, z)`: every curve
/// found from `effort.starts` random starts, and how many traces failed.
fn brute_preimage(
    arm: &Arm,
    r: f64,
    z: f64,
    effort: TraceEffort,
    rng: &mut ChaCha8Rng,
) -> (Vec<Curve>, usize) {
    let target = Vector3::new(r, 0.0, z);
    let ik = Ik { arm, target };
    let tracer = Tracer { arm, target };
    let free = [Param::Free; 4];
    let mut curves: Vec<Curve> = Vec::new();
    let mut failures = 0;
    for _ in 0..effort.starts {
        let mut u: [f64; 4] = std::array::from_fn(|_| rng.gen_range(-PI..PI));
        if ik.solve(&free, &mut u) > REACH_TOL {
            continue;
        }
        let q = Q4::from_iterator(u.iter().map(|&t| wrap(t)));
        if curves.iter().any(|c| c.distance(&q) < ON_CURVE) {
            continue;
        }
        match tracer.trace(&q, effort.h_max) {
            Some(c) => curves.push(c),
            None => failures += 1,
        }
    }
    (curves, failures)
}

// ---------------------------------------------------------------------------
// Random spatial robots and arc-set helpers.

/// A random spatial DH robot: `|alpha|` in `[10, 90]` degrees (away from
/// parallel axes), `l` in `[0.1, 1]`, `d` in `[-1, 1]`.
fn random_kinematics(n: usize, rng: &mut ChaCha8Rng) -> DhRobot {
    DhRobot::new(
        (0..n)
            .map(|_| {
                let sign = if rng.gen::<bool>() { 1.0 } else { -1.0 };
                DhJoint {
                    alpha: sign * rng.gen_range(10f64.to_radians()..=FRAC_PI_2),
                    l: rng.gen_range(0.1..=1.0),
                    d: rng.gen_range(-1.0..=1.0),
                }
            })
            .collect(),
    )
}

/// A spatial-position robot with every joint failure prone.
fn spatial_robot(kin: DhRobot, limits: Vec<Arc>) -> Robot {
    let n = kin.dof();
    Robot::new(kin, TaskKind::SpatialPosition, limits, Robot::all_joints(n)).expect("valid robot")
}

/// Four values in scientific notation, for reports.
fn sci(v: &[f64; 4]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.2e}")).collect();
    format!("[{}]", parts.join(", "))
}

/// The ray-frame coordinates `(r, z, beta)` of a base-frame position.
fn ray_frame(p: &Vector3<f64>) -> (f64, f64, f64) {
    (p.x.hypot(p.y), p.z, p.y.atan2(p.x))
}

/// The set widened by `eps` on either side of every arc.
fn dilate(set: &ArcSet, eps: f64) -> ArcSet {
    ArcSet::from_arcs(set.arcs().into_iter().map(|a| {
        if a.is_full() {
            a
        } else {
            Arc::from_start_width(a.start() - eps, a.width() + 2.0 * eps)
        }
    }))
}

/// Measure of the symmetric difference of two arc sets.
fn symmetric_difference(a: &ArcSet, b: &ArcSet) -> f64 {
    (a.union(b).measure() - a.intersection(b).measure()).max(0.0)
}

/// How far (radians) `t` lies outside the set: 0 inside, `+inf` for the empty set.
fn distance_outside(set: &ArcSet, t: f64) -> f64 {
    set.arcs()
        .iter()
        .map(|a| (-a.margin(t)).max(0.0))
        .fold(f64::INFINITY, f64::min)
}

// ---------------------------------------------------------------------------
// DOR 1: comparison of the estimator's pre-image with the oracle's.

/// Projections of the estimator and the oracle agree when their symmetric
/// difference is below this (radians).
const MEASURE_TOL: f64 = 0.02;
/// Tolerance (radians) of "an oracle point lies in the estimator's projection".
const CONTAIN_TOL: f64 = 1e-6;

/// The comparison at one ray-frame point.
#[derive(Debug, Clone)]
struct Dor1Outcome {
    /// Manifolds: estimator, oracle.
    counts: (usize, usize),
    /// Every estimator manifold lies on exactly one oracle curve, and no two
    /// on the same one.
    bijection: bool,
    /// Estimator vertices farther than [`ON_CURVE`] from every oracle curve.
    stray_vertices: usize,
    /// Largest FK residual of an estimator vertex (metres).
    vertex_residual: f64,
    /// Per joint: symmetric difference (radians) of the estimator's
    /// projection, as it enters a decision, and the oracle's.
    symdiff: [f64; 4],
    /// Per joint: measure of the estimator's projection outside the oracle's
    /// widened by [`CONTAIN_TOL`] (the estimator claims what is not there).
    spill: [f64; 4],
    /// Per joint: the farthest an oracle curve point or range end lies
    /// outside the estimator's projection (radians).
    uncovered: [f64; 4],
    /// Per joint: symmetric difference of the coarse projection (the graph's
    /// inner bound, unrefined for joints 2..4 with full limits) and the oracle's.
    coarse_symdiff: [f64; 4],
    /// Smallest singular value of the Jacobian on the oracle's curves.
    min_sigma: f64,
    /// Joint-space length (radians) of the shortest oracle curve.
    shortest: f64,
    /// Traces that failed.
    trace_failures: usize,
}

impl Dor1Outcome {
    fn agree(&self) -> bool {
        self.counts.0 == self.counts.1
            && self.bijection
            && self.stray_vertices == 0
            && self.symdiff.iter().all(|&d| d <= MEASURE_TOL)
            && self.spill.iter().all(|&d| d <= 1e-9)
    }

    /// Why the comparison failed, in words (empty if it did not).
    fn reasons(&self) -> Vec<String> {
        let mut out = Vec::new();
        let (e, o) = self.counts;
        if e < o {
            out.push(format!("estimator misses {} manifold(s)", o - e));
        } else if e > o {
            out.push(format!("estimator splits: {e} components on {o} curves"));
        } else if !self.bijection {
            out.push("components and curves do not match one to one".to_string());
        }
        if self.stray_vertices > 0 {
            out.push(format!(
                "{} estimator vertices on no oracle curve",
                self.stray_vertices
            ));
        }
        for i in 0..4 {
            if self.spill[i] > 1e-9 {
                out.push(format!(
                    "P_{} claims {:.2e} rad the oracle does not reach",
                    i + 1,
                    self.spill[i]
                ));
            } else if self.symdiff[i] > MEASURE_TOL {
                out.push(format!("P_{} short by {:.2e} rad", i + 1, self.symdiff[i]));
            }
        }
        out
    }
}

/// A robot with the kinematics of `robot`, every limit full but `A_i = limit`.
fn with_limit(robot: &Robot, i: usize, limit: Arc) -> Robot {
    let mut limits = vec![Arc::FULL; robot.dof()];
    limits[i] = limit;
    spatial_robot(robot.kinematics().clone(), limits)
}

/// Compares the estimator's pre-image of `(r, 0, z)` with the oracle's.
///
/// The estimator's projections are inner bounds from its graph, refined where
/// an end decides C2 (always for joint 1; for joint `i >= 2` when `A_i` is
/// nearly covered). So `P_i` is compared as it enters a decision: with `A_i`
/// set to the widest arc of the oracle's `P_i`, where that is not full. The
/// unrefined projection is compared too, for the report.
fn compare_preimage(
    robot: &Robot,
    solver: &SpatialSolver,
    r: f64,
    z: f64,
    effort: TraceEffort,
    rng: &mut ChaCha8Rng,
) -> Dor1Outcome {
    let arm = Arm::new(robot.kinematics());
    let target = Vector3::new(r, 0.0, z);
    let (curves, trace_failures) = brute_preimage(&arm, r, z, effort, rng);
    let pre = solver.at(r, z);
    let manifolds = pre.manifolds();
    // Every estimator vertex: its FK residual and its nearest oracle curve.
    let mut vertex_residual: f64 = 0.0;
    let mut stray_vertices = 0;
    let mut owner: Vec<Option<usize>> = Vec::new();
    let mut bijection = manifolds.len() == curves.len();
    for m in &manifolds {
        let mut mine: Option<usize> = None;
        for p in &m.points {
            vertex_residual = vertex_residual.max((arm.position(&p[..4]) - target).norm());
            let q = Q4::new(p[0], p[1], p[2], p[3]);
            let nearest = curves
                .iter()
                .enumerate()
                .map(|(k, c)| (k, c.distance(&q)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match nearest {
                Some((k, d)) if d < ON_CURVE => {
                    if mine.is_some_and(|c| c != k) {
                        bijection = false;
                    }
                    mine = Some(k);
                }
                _ => stray_vertices += 1,
            }
        }
        if mine.is_none() || owner.contains(&mine) {
            bijection = false;
        }
        owner.push(mine);
    }
    let mut symdiff = [0.0; 4];
    let mut coarse_symdiff = [0.0; 4];
    let mut spill = [0.0; 4];
    let mut uncovered = [0.0f64; 4];
    for i in 0..4 {
        let brute = ArcSet::from_arcs(curves.iter().map(|c| c.ranges[i]));
        let coarse = pre.projection(i);
        coarse_symdiff[i] = symmetric_difference(&coarse, &brute);
        let widest = brute
            .arcs()
            .into_iter()
            .max_by(|a, b| a.width().total_cmp(&b.width()));
        let est = match widest {
            Some(a) if i > 0 && !a.is_full() => {
                let limited = with_limit(robot, i, a);
                let s = SpatialSolver::new(&limited).expect("same kinematics");
                s.at(r, z).projection(i)
            }
            _ => coarse,
        };
        symdiff[i] = symmetric_difference(&est, &brute);
        spill[i] =
            (est.measure() - est.intersection(&dilate(&brute, CONTAIN_TOL)).measure()).max(0.0);
        for c in &curves {
            let ends = if c.ranges[i].is_full() {
                Vec::new()
            } else {
                vec![c.ranges[i].start(), c.ranges[i].end()]
            };
            for t in c.points.iter().map(|p| p[i]).chain(ends) {
                uncovered[i] = uncovered[i].max(distance_outside(&est, t));
            }
        }
    }
    Dor1Outcome {
        counts: (manifolds.len(), curves.len()),
        bijection,
        stray_vertices,
        vertex_residual,
        symdiff,
        spill,
        uncovered,
        coarse_symdiff,
        min_sigma: curves
            .iter()
            .map(|c| c.min_sigma)
            .fold(f64::INFINITY, f64::min),
        shortest: curves
            .iter()
            .map(|c| c.length())
            .fold(f64::INFINITY, f64::min),
        trace_failures,
    }
}

/// A random 4-joint robot with full limits and a reachable ray-frame point
/// `(r, z)`: the position of a random configuration.
fn random_dor1_case(rng: &mut ChaCha8Rng) -> (Robot, f64, f64) {
    let kin = random_kinematics(4, rng);
    let theta: Vec<f64> = (0..4).map(|_| rng.gen_range(-PI..PI)).collect();
    let p = kin.forward(&theta).translation.vector;
    let (r, z, _) = ray_frame(&p);
    (spatial_robot(kin, vec![Arc::FULL; 4]), r, z)
}

/// The `k`-th (robot, point) pair of the completeness comparison.
fn dor1_pair(k: u64) -> (Robot, f64, f64) {
    random_dor1_case(&mut ChaCha8Rng::seed_from_u64(300_000 + k))
}

#[test]
fn dor1_preimages_match_brute_force() {
    let started = Instant::now();
    let pairs = 1000u64;
    let (mut degenerate, mut compared, mut agree, mut settled) = (0, 0, 0, 0);
    let mut worst_symdiff = [0.0f64; 4];
    let mut worst_coarse = [0.0f64; 4];
    let mut worst_uncovered = [0.0f64; 4];
    let mut within = [0usize; 4];
    let mut manifolds = 0;
    let (mut worst_residual, mut inexact): (f64, usize) = (0.0, 0);
    for k in 0..pairs {
        let (robot, r, z) = dor1_pair(k);
        let solver = match SpatialSolver::new(&robot) {
            Ok(s) => s,
            Err(SpatialError::Degenerate) => {
                degenerate += 1;
                continue;
            }
            Err(e) => panic!("{e}"),
        };
        compared += 1;
        let mut rng = ChaCha8Rng::seed_from_u64(k);
        let mut out = compare_preimage(&robot, &solver, r, z, QUICK_TRACE, &mut rng);
        if !out.agree() {
            settled += 1;
            out = compare_preimage(&robot, &solver, r, z, THOROUGH_TRACE, &mut rng);
        }
        manifolds += out.counts.1;
        worst_residual = worst_residual.max(out.vertex_residual);
        inexact += usize::from(out.vertex_residual >= REACH_TOL);
        for (w, d) in worst_coarse.iter_mut().zip(&out.coarse_symdiff) {
            *w = w.max(*d);
        }
        if out.agree() {
            agree += 1;
            for i in 0..4 {
                worst_symdiff[i] = worst_symdiff[i].max(out.symdiff[i]);
                worst_uncovered[i] = worst_uncovered[i].max(out.uncovered[i]);
                within[i] += usize::from(out.uncovered[i] <= CONTAIN_TOL);
            }
        } else {
            println!(
                "pair {k} (r = {r}, z = {z}): {}; oracle: shortest curve {:.3} rad, smallest sigma {:.1e}, \
                 {} failed traces; {out:?}",
                out.reasons().join("; "),
                out.shortest,
                out.min_sigma,
                out.trace_failures
            );
        }
    }
    let rate = agree as f64 / compared as f64;
    println!(
        "DOR 1 pre-images: {agree}/{compared} pairs agree ({:.2}%), {degenerate} degenerate robots skipped, \
         {settled} settled by the thorough pass, {manifolds} oracle manifolds; on the agreeing pairs: worst \
         symmetric difference per joint {} rad, oracle points within {CONTAIN_TOL:.0e} of the estimator's \
         projection on {within:?} pairs (worst {} rad); unrefined projections: worst symmetric difference {} rad; \
         pairs with a vertex off the pre-image by {REACH_TOL:.0e} m or more: {inexact} (worst {worst_residual:.1e} m); {:.1} s",
        100.0 * rate,
        sci(&worst_symdiff),
        sci(&worst_uncovered),
        sci(&worst_coarse),
        started.elapsed().as_secs_f64()
    );
    assert!(rate >= 0.995, "agreement {rate:.4} < 0.995");
}

// ---------------------------------------------------------------------------
// Membership in W_F by brute force (any DOR), as in tests/brute_force.rs.

/// How hard the membership oracle tries before it declares a point unreached.
#[derive(Debug, Clone, Copy)]
struct Effort {
    /// Random starts of the constrained C1 solve.
    c1_starts: usize,
    /// Random restarts of a locked-joint solve whose continuation failed.
    c2_restarts: usize,
    /// Step of the locked joint value along `A_i` (radians).
    c2_step: f64,
}

/// The oracle's first pass: 40 C1 starts, 24 restarts, `q` every 0.5 degrees.
const QUICK: Effort = Effort {
    c1_starts: 40,
    c2_restarts: 24,
    c2_step: PI / 360.0,
};

/// The pass that settles a disagreement with the estimator: ten times the
/// starts, `q` every 0.1 degrees. A found configuration is a certificate, so
/// more effort can only turn a wrong "unreached" into "reached", and a finer
/// `q` step only finds a gap in a projection the quick pass stepped over.
const THOROUGH: Effort = Effort {
    c1_starts: 400,
    c2_restarts: 100,
    c2_step: PI / 1800.0,
};

/// The brute-force verdict at one task point.
#[derive(Debug, Clone)]
struct Verdict {
    /// A configuration with every joint inside its limits reaching the point
    /// (the certificate of C1), if one was found.
    c1_theta: Option<Joints>,
    /// The first joint and locked value found for which the point is not reached.
    c2_failure: Option<(usize, f64)>,
}

impl Verdict {
    fn c1(&self) -> bool {
        self.c1_theta.is_some()
    }

    fn member(&self) -> bool {
        self.c1() && self.c2_failure.is_none()
    }
}

/// Locked values `q` sampled over `A_i` every `step`, both ends included.
fn locked_samples(limit: Arc, step: f64) -> Vec<f64> {
    if limit.width() == 0.0 {
        return vec![limit.start()];
    }
    let steps = (limit.width() / step).ceil().max(1.0) as usize;
    let full = limit.is_full();
    (0..=steps)
        .filter(|&k| !(full && k == steps))
        .map(|k| limit.start() + limit.width() * k as f64 / steps as f64)
        .collect()
}

/// Brute-force membership of the base-frame position `target` in `W_F`. With
/// `complete` false it stops at the first failed condition.
fn brute_member(
    robot: &Robot,
    arm: &Arm,
    target: Vector3<f64>,
    effort: Effort,
    complete: bool,
    rng: &mut ChaCha8Rng,
) -> Verdict {
    let n = robot.dof();
    let ik = Ik { arm, target };
    // C1: a configuration with every joint inside its limits.
    let inside: Vec<Param> = robot.limits().iter().map(|&a| Param::inside(a)).collect();
    let c1_theta = ik.find(&inside, None, effort.c1_starts, rng);
    let mut verdict = Verdict {
        c1_theta,
        c2_failure: None,
    };
    if !verdict.c1() && !complete {
        return verdict;
    }
    // C2: every failure-prone joint locked anywhere in its limits.
    let mut warm = c1_theta;
    for &i in robot.failure_prone() {
        let mut params = vec![Param::Free; n];
        for q in locked_samples(robot.limits()[i], effort.c2_step) {
            params[i] = Param::Fixed(q);
            match ik.find(&params, warm.as_ref(), effort.c2_restarts, rng) {
                Some(theta) => warm = Some(theta),
                None => {
                    verdict.c2_failure = Some((i, q));
                    return verdict;
                }
            }
        }
    }
    verdict
}

/// The oracle's verdict: a quick pass, settled by a thorough one where it
/// disagrees with `expected` (the estimator). Returns the final verdict and
/// whether the thorough pass was needed.
fn oracle(
    robot: &Robot,
    arm: &Arm,
    target: Vector3<f64>,
    expected: bool,
    rng: &mut ChaCha8Rng,
) -> (Verdict, bool) {
    let quick = brute_member(robot, arm, target, QUICK, false, rng);
    if quick.member() == expected {
        return (quick, false);
    }
    (brute_member(robot, arm, target, THOROUGH, true, rng), true)
}

/// The base-frame position of the ray-frame point `(r, 0, z)` rotated by `beta`.
fn rotated_target(r: f64, z: f64, beta: f64) -> Vector3<f64> {
    let (s, c) = beta.sin_cos();
    Vector3::new(r * c, r * s, z)
}

/// The estimator's verdict: `beta in B` of the ray-frame point `(r, z)`.
fn estimator_member(robot: &Robot, solver: &SpatialSolver, r: f64, z: f64, beta: f64) -> bool {
    beta_set(&solver.at(r, z), robot.limits(), robot.failure_prone()).contains(beta)
}

/// A random spatial robot whose limits come from a self-motion manifold
/// through a random configuration `theta*` (the designer's seeding of
/// DESIGN.md section 4): a walk along the pre-image of `f(theta*)` by
/// null-space steps, each joint's range over the walk becoming its limit, cut
/// to `[60, 200]` degrees of width around `theta*_i`. Returns the robot and
/// `theta*`.
fn smm_robot(n: usize, seed: u64) -> (Robot, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let kin = random_kinematics(n, &mut rng);
    let arm = Arm::new(&kin);
    let task = TaskKind::SpatialPosition;
    let dor = n - task.dimension();
    let (min_w, max_w) = (60f64.to_radians(), 200f64.to_radians());
    let star: Vec<f64> = (0..n).map(|_| rng.gen_range(-PI..PI)).collect();
    let ik = Ik {
        arm: &arm,
        target: arm.position(&star),
    };
    let free = vec![Param::Free; n];
    let (mut lo, mut hi) = (star.clone(), star.clone());
    let mut theta = star.clone();
    let mut dir = nalgebra::DVector::<f64>::from_fn(n, |_, _| rng.gen_range(-1.0..1.0));
    // Walk until every joint has swept `min_w` (or for at most 1500 steps).
    let extra = rng.gen_range(0..60);
    let mut after = None;
    for step in 0..1500 {
        if after.is_none() && (0..n).all(|k| hi[k] - lo[k] >= min_w) {
            after = Some(step + extra);
        }
        if after == Some(step) {
            break;
        }
        let j = kin.task_jacobian(task, &theta);
        let basis = null_space_basis(&j, 1e-9);
        if basis.ncols() != dor {
            break;
        }
        // Keep heading the same way, with a little noise for DOR >= 2.
        let noise = nalgebra::DVector::<f64>::from_fn(n, |_, _| rng.gen_range(-0.3..0.3));
        let mut d = &basis * (basis.transpose() * (&dir + noise * (dor as f64 - 1.0)));
        if d.norm() < 1e-9 {
            break;
        }
        d.normalize_mut();
        let mut next: Vec<f64> = theta
            .iter()
            .zip(d.iter())
            .map(|(t, s)| t + 0.04 * s)
            .collect();
        if ik.solve(&free, &mut next) > REACH_TOL {
            break;
        }
        theta = next;
        dir = d;
        for k in 0..n {
            lo[k] = lo[k].min(theta[k]);
            hi[k] = hi[k].max(theta[k]);
        }
    }
    let limits = (0..n)
        .map(|k| {
            let (mut a, mut b) = (lo[k], hi[k]);
            if b - a > max_w {
                let start = (star[k] - 0.5 * max_w).clamp(a, b - max_w);
                a = start;
                b = start + max_w;
            }
            if b - a < min_w {
                let c = 0.5 * (a + b);
                a = c - 0.5 * min_w;
                b = c + 0.5 * min_w;
            }
            Arc::new(a, b)
        })
        .collect();
    (spatial_robot(kin, limits), star)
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

/// Agreement statistics of one membership comparison.
#[derive(Debug, Default)]
struct Tally {
    points: usize,
    agree: usize,
    /// Points the oracle puts inside `W_F`.
    inside: usize,
    /// Disagreements with the estimator saying "in", the oracle "out".
    estimator_only: usize,
    /// Disagreements with the oracle saying "in", the estimator "out".
    oracle_only: usize,
    /// Points where the quick pass disagreed and the thorough one was run.
    settled: usize,
}

impl Tally {
    fn add(&mut self, exact: bool, verdict: &Verdict, thorough: bool) {
        self.points += 1;
        self.inside += usize::from(verdict.member());
        self.settled += usize::from(thorough);
        match (exact, verdict.member()) {
            (true, false) => self.estimator_only += 1,
            (false, true) => self.oracle_only += 1,
            _ => self.agree += 1,
        }
    }

    fn rate(&self) -> f64 {
        self.agree as f64 / self.points.max(1) as f64
    }

    fn summary(&self, label: &str, seconds: f64) {
        println!(
            "{label}: {}/{} agree ({:.2}%): {} inside W_F, {} outside (oracle); disagreements: {} estimator-only, \
             {} oracle-only; {} settled by the thorough pass; {seconds:.1} s",
            self.agree,
            self.points,
            100.0 * self.rate(),
            self.inside,
            self.points - self.inside,
            self.estimator_only,
            self.oracle_only,
            self.settled,
        );
    }
}

/// Prints one disagreement: the estimator's conditions and the oracle's
/// verdict, with the distance of `beta` to the nearest end of `B`.
fn report_disagreement(
    label: &str,
    robot: &Robot,
    solver: &SpatialSolver,
    p: TestPoint,
    exact: bool,
    v: &Verdict,
) {
    let pre = solver.at(p.r, p.z);
    let limits = robot.limits();
    let c2: Vec<bool> = (0..robot.dof())
        .map(|i| {
            if i == 0 {
                pre.projection(0)
                    .shifts_containing(limits[0])
                    .contains(p.beta)
            } else {
                pre.projection(i).contains_arc(limits[i])
            }
        })
        .collect();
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

fn assert_agreement(t: &Tally, min_points: usize, min_rate: f64, min_inside: f64) {
    assert!(t.points >= min_points, "{} points < {min_points}", t.points);
    assert!(
        t.rate() >= min_rate,
        "agreement {:.4} < {min_rate}",
        t.rate()
    );
    let share = t.inside as f64 / t.points as f64;
    assert!(
        share >= min_inside,
        "only {share:.3} of the points are inside W_F"
    );
}

#[test]
fn t1_membership_matches_brute_force() {
    let (t, _) = compare_membership("T1 (DOR 1)", &common::t1(), None, 500, 401);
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

/// The DOR-2 test arm: five joints, limits from a self-motion manifold through
/// `theta*` (seed chosen so that the oracle puts `f(theta*)` inside `W_F`).
fn dor2_arm() -> (Robot, Vec<f64>) {
    smm_robot(5, 0)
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

/// Pins the position chain against `ftw_kinematics`: the oracle's fixed-size
/// kinematics equal [`DhRobot::forward`] and [`DhRobot::task_jacobian`].
#[test]
fn fixed_size_kinematics_match_dh_robot() {
    let mut rng = ChaCha8Rng::seed_from_u64(501);
    for _ in 0..200 {
        let n = rng.gen_range(4..=6);
        let kin = random_kinematics(n, &mut rng);
        let arm = Arm::new(&kin);
        let theta: Vec<f64> = (0..n).map(|_| rng.gen_range(-TAU..TAU)).collect();
        let p = kin.forward(&theta).translation.vector;
        let (q, jac) = arm.jacobian(&theta);
        assert!((arm.position(&theta) - p).norm() < 1e-12 && (q - p).norm() < 1e-12);
        let reference = kin.task_jacobian(TaskKind::SpatialPosition, &theta);
        for i in 0..n {
            for row in 0..3 {
                assert!((jac[(row, i)] - reference[(row, i)]).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn t1_manifold_vertices_reach_the_point() {
    // Every vertex of every self-motion manifold is an exact point of the
    // pre-image: f(theta) = (r, 0, z) to 1e-8 m, by DhRobot::forward.
    let robot = common::t1();
    let kin = robot.kinematics();
    let solver = SpatialSolver::new(&robot).expect("T1 is well posed");
    let reach = robot.reach();
    let mut rng = ChaCha8Rng::seed_from_u64(502);
    let (mut points, mut vertices, mut fk_points, mut fk_found) = (0, 0, 0, 0);
    let mut worst: f64 = 0.0;
    for k in 0..2000 {
        let (r, z) = if k % 2 == 0 {
            let theta: Vec<f64> = (0..4).map(|_| rng.gen_range(-PI..PI)).collect();
            let (r, z, _) = ray_frame(&kin.forward(&theta).translation.vector);
            (r, z)
        } else {
            (reach * rng.gen::<f64>(), reach * rng.gen_range(-1.0..1.0))
        };
        let pre = solver.at(r, z);
        let manifolds = pre.manifolds();
        assert_eq!(pre.reachable(), !manifolds.is_empty());
        if k % 2 == 0 {
            fk_points += 1;
            fk_found += usize::from(pre.reachable());
        }
        points += usize::from(pre.reachable());
        for m in &manifolds {
            assert!(m
                .edges
                .iter()
                .all(|&(a, b)| a < m.points.len() && b < m.points.len()));
            for theta in &m.points {
                let p = kin.forward(&theta[..4]).translation.vector;
                let residual = (p - Vector3::new(r, 0.0, z)).norm();
                worst = worst.max(residual);
                assert!(
                    residual < REACH_TOL,
                    "vertex {theta:?} misses ({r}, 0, {z}) by {residual:e} m"
                );
                vertices += 1;
            }
        }
    }
    println!(
        "T1: {vertices} vertices at {points} reachable points checked, worst residual {worst:.1e} m; \
         {fk_found} of {fk_points} positions of random configurations found reachable"
    );
    // A position of a configuration is reachable; the estimator may miss only
    // manifolds narrower than its row step (next to the workspace boundary).
    assert!(fk_found as f64 >= 0.995 * fk_points as f64);
}

#[test]
fn rotation_about_joint1_shifts_theta1() {
    // Rotating the task point about joint 1 by beta shifts theta_1 by beta:
    // every configuration of the pre-image with theta_1 + beta reaches the
    // rotated point, exactly as well as it reaches the ray-frame point.
    let mut rng = ChaCha8Rng::seed_from_u64(503);
    let mut robots: Vec<Robot> = (0..40).map(|k| dor1_pair(10_000 + k).0).collect();
    robots.push(common::t1());
    robots.push(dor2_arm().0);
    let (mut checked, mut exact) = (0, 0);
    for robot in &robots {
        let Ok(solver) = SpatialSolver::new(robot) else {
            continue;
        };
        let n = robot.dof();
        let kin = robot.kinematics();
        for _ in 0..3 {
            let theta: Vec<f64> = (0..n).map(|_| rng.gen_range(-PI..PI)).collect();
            let (r, z, _) = ray_frame(&kin.forward(&theta).translation.vector);
            let beta = rng.gen_range(-PI..PI);
            let target = rotated_target(r, z, beta);
            for m in solver.at(r, z).manifolds() {
                for q in &m.points {
                    let here =
                        (kin.forward(&q[..n]).translation.vector - Vector3::new(r, 0.0, z)).norm();
                    let mut shifted = q[..n].to_vec();
                    shifted[0] += beta;
                    let there = (kin.forward(&shifted).translation.vector - target).norm();
                    assert!(
                        (there - here).abs() < 1e-12,
                        "{q:?} shifted by {beta}: residual {there:e} m, {here:e} m before"
                    );
                    if here < REACH_TOL {
                        assert!(there < REACH_TOL);
                        exact += 1;
                    }
                    checked += 1;
                }
            }
        }
    }
    println!("{checked} rotated configurations checked ({exact} exact pre-image points)");
    assert!(exact > 10_000);
}

#[test]
fn shifting_a1_shifts_the_beta_set() {
    // beta in B for the robot with A_1 shifted by delta iff beta - delta in B
    // for the original: B' = B + delta (DESIGN.md section 3).
    let mut rng = ChaCha8Rng::seed_from_u64(504);
    let mut robots: Vec<(Robot, Vec<f64>)> = (0..30).map(|s| smm_robot(4, 600 + s)).collect();
    let t1 = common::t1();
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
// Reproducers of estimator defects found by the oracle.

#[test]
fn t1_thin_c1_window_is_found() {
    let robot = common::t1();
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

#[test]
fn t1_gap_in_the_theta1_projection_is_kept() {
    let robot = common::t1();
    let (r, z) = (1.4797651718373612, -0.3704386014340752);
    let arm = Arm::new(robot.kinematics());
    let mut rng = ChaCha8Rng::seed_from_u64(507);
    let (curves, failures) = brute_preimage(&arm, r, z, THOROUGH_TRACE, &mut rng);
    assert_eq!((curves.len(), failures), (1, 0));
    let truth = ArcSet::from_arcs(curves.iter().map(|c| c.ranges[0]));
    let gaps = truth.complement().arcs();
    assert_eq!(gaps.len(), 1, "oracle P_1 = {:?}", truth.arcs());
    let q = gaps[0].start() + 0.5 * gaps[0].width();
    // No configuration with theta_1 locked in the gap reaches the point.
    let ik = Ik {
        arm: &arm,
        target: Vector3::new(r, 0.0, z),
    };
    let mut params = vec![Param::Free; 4];
    params[0] = Param::Fixed(q);
    assert!(ik.find(&params, None, 1000, &mut rng).is_none());
    let solver = SpatialSolver::new(&robot).expect("T1 is well posed");
    let p = solver.at(r, z).projection(0);
    assert!(
        !p.contains(q),
        "P_1 = {:?} holds {q}, in the gap {:?} of the true projection",
        p.arcs(),
        gaps[0]
    );
}

#[test]
#[ignore = "estimator bug: a theta_1 extreme next to a turning point of the swept joint is not refined \
            to the critical point: the upper end of P_1 is short by 5.2e-3 rad"]
fn theta1_extreme_next_to_a_fold_of_the_swept_joint_is_refined() {
    let rows = [
        (1.085586873276504, 0.7509880642728084, -0.1609644784194646),
        (-0.1788305152481808, 0.7896881103049377, 0.02530245239253648),
        (0.9071326872274074, 0.4662106913824636, 0.6565237664277976),
        (1.0858433717055365, 0.8386628766167992, 0.8517105197744268),
    ];
    let (r, z) = (0.7400913808652473, 1.0918035462268645);
    let kin = DhRobot::new(
        rows.iter()
            .map(|&(alpha, l, d)| DhJoint { alpha, l, d })
            .collect(),
    );
    let robot = spatial_robot(kin, vec![Arc::FULL; 4]);
    let arm = Arm::new(robot.kinematics());
    let mut rng = ChaCha8Rng::seed_from_u64(508);
    let (curves, _) = brute_preimage(&arm, r, z, THOROUGH_TRACE, &mut rng);
    let truth = ArcSet::from_arcs(curves.iter().map(|c| c.ranges[0]));
    let solver = SpatialSolver::new(&robot).expect("well posed");
    let p = solver.at(r, z).projection(0);
    let d = symmetric_difference(&p, &truth);
    assert!(
        d < CONTAIN_TOL,
        "P_1 = {:?}, oracle {:?}: difference {d:e} rad",
        p.arcs(),
        truth.arcs()
    );
}
