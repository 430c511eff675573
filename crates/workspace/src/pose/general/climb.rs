//! Climbing a joint's value on a two-dimensional pre-image: the extremes of
//! the sampled route's projections between the outer joint's samples.
//!
//! On the pre-image `f(theta) = x` of an 8R arm (a surface, DOR = 2) the
//! samples of the outer joint give curves; a joint's extreme over the surface
//! lies between them in general, so the union of the curves' projections
//! falls short of `P_i` by up to the change of the extreme over half a sample
//! step. From an exact point at the end of the union, the climb follows the
//! surface in the direction that raises `sign * theta_i` fastest: the
//! projection `d = g - J^T (J J^T)^{-1} J g` of `g = sign e_i` onto the
//! tangent plane (`J` the 6 x 8 Jacobian), a step along `d / |d|`, then a
//! minimum-norm Newton correction `theta += J^T (J J^T)^{-1} e` back onto the
//! surface. A step is taken only when the correction converges
//! ([`CLIMB_TOL`]) within half the step of the predicted point (another
//! sheet is not jumped to) and raises the value; otherwise it is halved. It
//! ends at a critical point of `theta_i` on the surface (`|d|` below
//! `1e-9`), when the step falls below [`MIN_CLIMB_STEP`], after a full turn
//! of the joint, or after `CLIMB_STEPS` steps.
//!
//! Every accepted point is an exact point of the pre-image and consecutive
//! points lie within [`MAX_CLIMB_STEP`] of each other, so the values between
//! the start and the end are taken on the surface as the graph's pieces are
//! (linear between exact points): the climbed arc is an inner bound of `P_i`,
//! like the rest of the projection.

use super::solver::error_and_jacobian;
use crate::curve::{signed_diff, Joints};
use nalgebra::{Isometry3, Matrix6, SVector};
use std::f64::consts::TAU;

/// Pose residual (metres and radians) a corrected point must reach.
pub const CLIMB_TOL: f64 = 1e-10;
/// The first and the largest step along the surface (radians, joint space).
pub const FIRST_CLIMB_STEP: f64 = 0.05;
/// The largest step along the surface (radians, joint space).
pub const MAX_CLIMB_STEP: f64 = 0.2;
/// The climb ends when its step falls below this (radians).
pub const MIN_CLIMB_STEP: f64 = 1e-4;
/// Steps of one climb, at most.
const CLIMB_STEPS: usize = 300;
/// Newton iterations of one correction.
const CORRECT_STEPS: usize = 12;

/// Minimum-norm Newton correction of `theta` onto the pre-image of `target`
/// of the chain `consts`; `None` unless the residual falls below
/// [`CLIMB_TOL`].
fn correct<const K: usize>(
    consts: &[Isometry3<f64>; K],
    mut theta: Joints,
    target: &Isometry3<f64>,
) -> Option<Joints> {
    for _ in 0..CORRECT_STEPS {
        let (e, j) = error_and_jacobian(consts, &theta, target);
        if e.norm() < CLIMB_TOL {
            return Some(theta);
        }
        let y = (j * j.transpose()).lu().solve(&e)?;
        let step = j.transpose() * y;
        for i in 0..K {
            theta[i] += step[i];
        }
    }
    let (e, _) = error_and_jacobian(consts, &theta, target);
    (e.norm() < CLIMB_TOL).then_some(theta)
}

/// The direction of fastest rise of `sign * theta_i` on the pre-image at
/// `x`: `d = g - J^T (J J^T)^{-1} J g`, `g = sign e_i`; `None` where `J J^T`
/// is singular.
fn tangent<const K: usize>(
    consts: &[Isometry3<f64>; K],
    x: &Joints,
    target: &Isometry3<f64>,
    i: usize,
    sign: f64,
) -> Option<SVector<f64, K>> {
    let (_, j) = error_and_jacobian(consts, x, target);
    let jjt: Matrix6<f64> = j * j.transpose();
    let y = jjt.lu().solve(&(j.column(i) * sign))?;
    let mut d: SVector<f64, K> = j.transpose() * y;
    d.neg_mut();
    d[i] += sign;
    Some(d)
}

/// Climbs `sign * theta_i` on the pre-image of `target` of the `K`-joint
/// chain `consts` from the exact point `start` (module notes); returns the
/// change of `theta_i` along the climb (unwrapped, `sign * change >= 0`,
/// `|change| >= 2 pi` after a full turn) and the point where it ended.
pub fn climb<const K: usize>(
    consts: &[Isometry3<f64>; K],
    target: &Isometry3<f64>,
    start: &Joints,
    i: usize,
    sign: f64,
) -> (f64, Joints) {
    let mut x = *start;
    let mut total = 0.0f64;
    let mut step = FIRST_CLIMB_STEP;
    let mut steps = 0;
    while total.abs() < TAU && steps < CLIMB_STEPS {
        steps += 1;
        let Some(d) = tangent(consts, &x, target, i, sign) else {
            break;
        };
        let norm = d.norm();
        if norm < 1e-9 {
            break;
        }
        let mut trial = x;
        for k in 0..K {
            trial[k] += step * d[k] / norm;
        }
        let moved = correct(consts, trial, target).filter(|c| {
            let off = (0..K)
                .map(|k| (c[k] - trial[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            off <= 0.5 * step && sign * signed_diff(x[i], c[i]) > 0.0
        });
        match moved {
            Some(c) => {
                total += signed_diff(x[i], c[i]);
                x = c;
                step = (1.5 * step).min(MAX_CLIMB_STEP);
            }
            None => {
                step *= 0.5;
                if step < MIN_CLIMB_STEP {
                    break;
                }
            }
        }
    }
    (total, x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::MAX_JOINTS;
    use ftw_kinematics::DhJoint;

    /// The 8R rows of the sampled route's tests.
    fn consts() -> [Isometry3<f64>; 8] {
        let rows = [
            (85.0f64, 0.50, -0.29),
            (-53.0, 0.48, 0.0),
            (70.0, 0.30, 0.1),
            (-89.0, 0.76, 0.05),
            (68.0, 0.55, 0.3),
            (75.0, 0.08, 0.4),
            (-60.0, 0.06, 0.1),
            (30.0, 0.05, 0.15),
        ];
        std::array::from_fn(|i| {
            DhJoint {
                alpha: rows[i].0.to_radians(),
                l: rows[i].1,
                d: rows[i].2,
            }
            .transform(0.0)
        })
    }

    #[test]
    fn a_climb_raises_the_joint_and_ends_at_a_critical_point() {
        let c = consts();
        let mut start = [0.0; MAX_JOINTS];
        for (k, s) in start.iter_mut().enumerate() {
            *s = 1.7 * (0.8 * k as f64 + 0.3).sin();
        }
        let target = (0..8).fold(Isometry3::identity(), |t, k| {
            t * Isometry3::rotation(nalgebra::Vector3::z() * start[k]) * c[k]
        });
        let mut outcomes = Vec::new();
        for (i, sign) in (1..8).flat_map(|i| [(i, 1.0), (i, -1.0)]) {
            let (up, end) = climb(&c, &target, &start, i, sign);
            assert!(sign * up > 0.01, "joint {i} sign {sign}: {up}");
            // The end is a point of the pre-image, at the change found.
            let (e, _) = error_and_jacobian(&c, &end, &target);
            assert!(e.norm() < CLIMB_TOL, "residual {}", e.norm());
            assert!(signed_diff(start[i] + up, end[i]).abs() < 1e-9);
            // Either a full turn, or a point where the value no longer rises
            // along the surface (a critical point of theta_i on it).
            let d = tangent(&c, &end, &target, i, sign).expect("regular");
            assert!(
                up.abs() >= TAU || d.norm() < 1e-2,
                "joint {i} sign {sign}: {up}, |d| = {}",
                d.norm()
            );
            outcomes.push(up.abs() >= TAU);
        }
        // Both ends of the climb occur: some joints turn fully, some stop.
        assert!(
            outcomes.contains(&true) && outcomes.contains(&false),
            "{outcomes:?}"
        );
    }
}
