//! The spatial oracle's pre-images (`DOR = 1`): numerical inverse kinematics
//! from many random starts finds points of `f^-1(x)`; each point not on a
//! curve found before is traced by predictor-corrector continuation along the
//! null vector of the position Jacobian until the curve closes. Each traced
//! curve is one self-motion manifold; the range of joint `i` over it is the
//! extent of the unwrapped angle (the full circle if the curve winds around
//! joint `i`), with every extreme refined by bisection on the curve to the
//! critical point `n_i = 0` (DESIGN.md section 2).
//!
//! The oracle can only miss things (a manifold none of its starts lands on);
//! where its quick pass disagrees with the estimator, [`THOROUGH_TRACE`]
//! decides.

use super::arm::Arm;
use super::ik::Ik;
use crate::oracle::ik::{ManyStartIk, REACH_TOL};
use crate::oracle::param::{wrap, Param};
use ftw_workspace::Arc;
use nalgebra::{Matrix3, Vector3, Vector4};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{PI, TAU};

/// Residual (metres) of a point on a traced curve after correction.
const CURVE_TOL: f64 = 1e-12;

/// A configuration of a 4-joint arm.
pub(crate) type Q4 = Vector4<f64>;

/// One self-motion manifold found by the oracle: a closed curve in joint space.
#[derive(Debug, Clone)]
pub(crate) struct Curve {
    /// Points on the curve, in order, with continuous (unwrapped) angles; the
    /// last lies just past the first (modulo `2 pi` per joint).
    pub(crate) points: Vec<Q4>,
    /// Range of each joint over the curve (extremes refined to the critical
    /// points), the full circle where the curve winds around the joint.
    pub(crate) ranges: [Arc; 4],
    /// Smallest singular value of the position Jacobian at the points.
    pub(crate) min_sigma: f64,
}

impl Curve {
    /// Distance (joint space, radians) from `q` to the polyline of the curve.
    pub(crate) fn distance(&self, q: &Q4) -> f64 {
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
    pub(crate) fn length(&self) -> f64 {
        self.points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
    }
}

/// How hard the oracle tries to find every manifold.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TraceEffort {
    /// Random starts of the inverse kinematics.
    starts: usize,
    /// Largest continuation step (joint space, radians).
    h_max: f64,
}

/// The oracle's first pass.
pub(crate) const QUICK_TRACE: TraceEffort = TraceEffort {
    starts: 200,
    h_max: 0.1,
};

/// The pass that settles a disagreement: ten times the starts, a fifth of the
/// step. More starts can only add manifolds; a finer step only separates
/// curves the quick pass may have joined.
pub(crate) const THOROUGH_TRACE: TraceEffort = TraceEffort {
    starts: 2000,
    h_max: 0.02,
};

/// An IK solution closer than this (radians) to a traced curve is on it.
pub(crate) const ON_CURVE: f64 = 0.01;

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
pub(crate) fn brute_preimage(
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
