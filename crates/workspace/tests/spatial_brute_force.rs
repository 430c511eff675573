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

mod common;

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

/// `theta mod 2 pi` in `(-pi, pi]`.
fn wrap(t: f64) -> f64 {
    let w = t.rem_euclid(TAU);
    if w > PI {
        w - TAU
    } else {
        w
    }
}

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
#[derive(Debug, Clone, Copy)]
enum Param {
    /// `theta = u`: the joint is free over the full circle.
    Free,
    /// `theta = q`: the joint is locked (a failed joint or a zero-width limit).
    Fixed(f64),
    /// `theta = mid + half sin(u)`: the joint stays inside `[mid - half, mid + half]`.
    Within { mid: f64, half: f64 },
}

impl Param {
    /// The parametrisation that keeps a joint inside its limit arc.
    fn inside(limit: Arc) -> Param {
        if limit.is_full() {
            Param::Free
        } else if limit.width() == 0.0 {
            Param::Fixed(limit.start())
        } else {
            Param::Within {
                mid: limit.start() + 0.5 * limit.width(),
                half: 0.5 * limit.width(),
            }
        }
    }

    fn theta(self, u: f64) -> f64 {
        match self {
            Param::Free => u,
            Param::Fixed(q) => q,
            Param::Within { mid, half } => mid + half * u.sin(),
        }
    }

    fn dtheta(self, u: f64) -> f64 {
        match self {
            Param::Free => 1.0,
            Param::Fixed(_) => 0.0,
            Param::Within { half, .. } => half * u.cos(),
        }
    }

    /// A variable for the joint angle `theta` (inverse of [`Param::theta`],
    /// clamped onto the arc).
    fn variable_for(self, theta: f64) -> f64 {
        match self {
            Param::Free => theta,
            Param::Fixed(_) => 0.0,
            Param::Within { mid, half } => (wrap(theta - mid) / half).clamp(-1.0, 1.0).asin(),
        }
    }
}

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
            && self.vertex_residual < REACH_TOL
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
        for i in 0..4 {
            worst_coarse[i] = worst_coarse[i].max(out.coarse_symdiff[i]);
        }
        if out.agree() {
            if std::env::var("SHOW").is_ok() && out.uncovered.iter().any(|&u| u > 1e-4) {
                println!(
                    "imprecise pair {k}: uncovered {} sigma {:.1e}",
                    sci(&out.uncovered),
                    out.min_sigma
                );
            }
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
         projection on {within:?} pairs (worst {} rad); unrefined projections: worst symmetric difference {} rad; {:.1} s",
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

/// Compares oracle and estimator membership on `count` sampled points.
fn compare_membership(
    label: &str,
    robot: &Robot,
    star: Option<&[f64]>,
    count: usize,
    seed: u64,
) -> Tally {
    let started = Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let solver = SpatialSolver::new(robot).expect("well-posed robot");
    let arm = Arm::new(robot.kinematics());
    let mut tally = Tally::default();
    for p in sample_points(robot, star, count, &mut rng) {
        let exact = estimator_member(robot, &solver, p.r, p.z, p.beta);
        let target = rotated_target(p.r, p.z, p.beta);
        let (verdict, thorough) = oracle(robot, &arm, target, exact, &mut rng);
        tally.add(exact, &verdict, thorough);
        if verdict.member() != exact {
            report_disagreement(label, robot, &solver, p, exact, &verdict);
        }
    }
    tally.summary(label, started.elapsed().as_secs_f64());
    tally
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
    let t = compare_membership("T1 (DOR 1)", &common::t1(), None, 500, 401);
    assert_agreement(&t, 500, 0.99, 0.2);
}

#[test]
#[ignore]
fn probe_dor2() {
    for seed in 0..8u64 {
        let (robot, star) = smm_robot(5, seed);
        let solver = match SpatialSolver::new(&robot) {
            Ok(s) => s,
            Err(e) => {
                println!("seed {seed}: {e}");
                continue;
            }
        };
        let settings = EstimatorSettings {
            grid: 0.04,
            ..EstimatorSettings::for_task(robot.task())
        };
        let t = Instant::now();
        let map = workspace_map(&robot, &settings).unwrap();
        let free = robot.unrestricted();
        let map0 = workspace_map(&free, &settings).unwrap();
        let arm = Arm::new(robot.kinematics());
        let p = arm.position(&star);
        let (r, z, beta) = ray_frame(&p);
        let pre = solver.at(r, z);
        let ms = pre.manifolds();
        let constant: Vec<bool> = (1..5)
            .map(|j| {
                ms.iter().all(|m| {
                    m.points
                        .iter()
                        .all(|q| (q[j] - m.points[0][j]).abs() < 1e-12)
                })
            })
            .collect();
        println!("seed {seed}: S_F {:.4} S_0max {:.4} (unrestricted robot {:.4}) {:.2}s; limits {:?}; at theta*: member {} manifolds {} constant-joint {constant:?} projections {:?}",
            map.estimate.s_f, map.estimate.s_0max, map0.estimate.s_0max, t.elapsed().as_secs_f64(),
            robot.limits().iter().map(|a| (a.start(), a.width())).collect::<Vec<_>>(),
            estimator_member(&robot, &solver, r, z, beta), ms.len(),
            (0..5).map(|i| (pre.projection(i).measure(), pre.projection(i).arcs().len())).collect::<Vec<_>>());
    }
}

#[test]
#[ignore]
fn debug_pair() {
    let k: u64 = std::env::var("PAIR").unwrap().parse().unwrap();
    let (robot, r, z) = dor1_pair(k);
    let solver = SpatialSolver::new(&robot).unwrap();
    let arm = Arm::new(robot.kinematics());
    let mut rng = ChaCha8Rng::seed_from_u64(k);
    let (curves, fails) = brute_preimage(&arm, r, z, THOROUGH_TRACE, &mut rng);
    println!("r {r} z {z} dh {:?}", robot.kinematics().joints());
    println!("oracle: {} curves, {fails} failures", curves.len());
    for c in &curves {
        println!(
            "  len {:.3} sigma {:.3} pts {} ranges {:?}",
            c.length(),
            c.min_sigma,
            c.points.len(),
            c.ranges
        );
    }
    let pre = solver.at(r, z);
    let ms = pre.manifolds();
    println!("estimator: {} manifolds", ms.len());
    for m in &ms {
        let mut big = 0.0f64;
        for &(a, b) in &m.edges {
            let d = (0..4)
                .map(|i| wrap(m.points[a][i] - m.points[b][i]).abs())
                .fold(0.0, f64::max);
            big = big.max(d);
        }
        let deg: Vec<usize> = (0..m.points.len())
            .map(|v| m.edges.iter().filter(|e| e.0 == v || e.1 == v).count())
            .collect();
        let odd = deg.iter().filter(|&&d| d != 2).count();
        println!("  pts {} edges {} largest edge move {big:.3} vertices of degree != 2: {odd} ranges {:?}", m.points.len(), m.edges.len(), m.ranges.iter().map(|a| a.arcs()).collect::<Vec<_>>());
        for (v, &d) in deg.iter().enumerate() {
            if d != 2 {
                let q = Q4::new(
                    m.points[v][0],
                    m.points[v][1],
                    m.points[v][2],
                    m.points[v][3],
                );
                let dist: Vec<f64> = curves.iter().map(|c| c.distance(&q)).collect();
                println!(
                    "    degree {d} vertex {:?} oracle distances {dist:?}",
                    &m.points[v][..4]
                );
            }
        }
    }
    for i in 0..4 {
        let brute = ArcSet::from_arcs(curves.iter().map(|c| c.ranges[i]));
        println!(
            "joint {i}: est {:?}\n         brute {:?}",
            pre.projection(i).arcs(),
            brute.arcs()
        );
    }
}

#[test]
#[ignore]
fn debug_t1_point() {
    let v: Vec<f64> = std::env::var("PT").unwrap().split(',').map(|x| x.parse().unwrap()).collect();
    let (r, z, beta) = (v[0], v[1], v[2]);
    let robot = common::t1();
    let solver = SpatialSolver::new(&robot).unwrap();
    let arm = Arm::new(robot.kinematics());
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (curves, fails) = brute_preimage(&arm, r, z, THOROUGH_TRACE, &mut rng);
    println!("oracle: {} curves, {fails} failures", curves.len());
    for c in &curves {
        println!("  len {:.3} sigma {:.3} pts {} ranges {:?}", c.length(), c.min_sigma, c.points.len(), c.ranges);
    }
    let pre = solver.at(r, z);
    let ms = pre.manifolds();
    println!("estimator: {} manifolds", ms.len());
    for m in &ms {
        println!("  pts {} edges {} ranges {:?}", m.points.len(), m.edges.len(), m.ranges.iter().map(|a| a.arcs()).collect::<Vec<_>>());
    }
    for i in 0..4 {
        let brute = ArcSet::from_arcs(curves.iter().map(|c| c.ranges[i]));
        println!("joint {i}: est {:?}\n         brute {:?}", pre.projection(i).arcs(), brute.arcs());
    }
    println!("T = {:?}", pre.base_angles_within_limits(true).arcs());
    println!("B = {:?}", beta_set(&pre, robot.limits(), robot.failure_prone()).arcs());
    let v = brute_member(&robot, &arm, rotated_target(r, z, beta), THOROUGH, true, &mut rng);
    if let Some(th) = v.c1_theta {
        println!("certificate {:?}, theta_1 - beta = {}, margins {:?}", &th[..4], wrap(th[0] - beta),
            (0..4).map(|i| robot.limits()[i].margin(th[i])).collect::<Vec<_>>());
    }
    println!("c2 failure {:?}", v.c2_failure);
    for c in &curves {
        let m: Vec<f64> = c.points.iter().map(|q| (1..4).map(|i| robot.limits()[i].margin(q[i])).fold(f64::INFINITY, f64::min)).collect();
        let best = m.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let k = m.iter().position(|&x| x == best).unwrap();
        println!("curve: {} of {} points feasible, best margin {best:.3e} at theta {:?}", m.iter().filter(|&&x| x >= 0.0).count(), m.len(), c.points[k]);
    }
}
