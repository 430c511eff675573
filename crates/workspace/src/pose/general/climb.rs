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
use crate::arc::Arc;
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
    let mut g = SVector::<f64, K>::zeros();
    g[i] = sign;
    project_onto_tangent(consts, x, target, g)
}

/// `g - J^T (J J^T)^{-1} J g`: `g` projected onto the tangent plane of the
/// pre-image at `x`; `None` where `J J^T` is singular.
fn project_onto_tangent<const K: usize>(
    consts: &[Isometry3<f64>; K],
    x: &Joints,
    target: &Isometry3<f64>,
    g: SVector<f64, K>,
) -> Option<SVector<f64, K>> {
    let (_, j) = error_and_jacobian(consts, x, target);
    let jjt: Matrix6<f64> = j * j.transpose();
    let y = jjt.lu().solve(&(j * g))?;
    Some(g - j.transpose() * y)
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

/// The derivative of `limit.margin(theta)` in `theta`: `+1` in the half of
/// the arc nearer its start and beyond its end towards the start, `-1`
/// otherwise ([`Arc::margin`]).
fn margin_slope(limit: &Arc, theta: f64) -> f64 {
    let d = (theta - limit.start()).rem_euclid(TAU);
    let w = limit.width();
    if d <= w {
        if d < 0.5 * w {
            1.0
        } else {
            -1.0
        }
    } else if d - w < TAU - d {
        -1.0
    } else {
        1.0
    }
}

/// The smallest margin `m(theta) = min_j A_j.margin(theta_j)` over `joints`
/// (full circles left out; `+infinity` if all are).
pub fn smallest_margin(limits: &[Arc], joints: &[usize], theta: &Joints) -> f64 {
    joints
        .iter()
        .map(|&j| limits[j].margin(theta[j]))
        .fold(f64::INFINITY, f64::min)
}

/// Climbs the smallest limit margin `m` over `joints` on the pre-image of
/// `target` of the chain `consts` from the exact point `start`, until a
/// point with `m >= 0` (every one of those joints inside its limit): the
/// direction is the tangent-plane projection of the sum of the margin
/// gradients `slope_j e_j` of the joints within [`NEAR_ACTIVE`] of the
/// smallest (so that two limits that meet do not make the climb zigzag),
/// each step Newton-corrected and kept, as in [`climb`], only where it
/// raises `m`. `None` where it stops below 0 (a local maximum of `m` on the
/// surface, or the step limit).
pub fn climb_into_limits<const K: usize>(
    consts: &[Isometry3<f64>; K],
    target: &Isometry3<f64>,
    start: &Joints,
    limits: &[Arc],
    joints: &[usize],
) -> Option<Joints> {
    let mut x = *start;
    let mut m = smallest_margin(limits, joints, &x);
    let mut step = FIRST_CLIMB_STEP;
    for _ in 0..CLIMB_STEPS {
        if m >= 0.0 {
            return Some(x);
        }
        let mut g = SVector::<f64, K>::zeros();
        for &j in joints {
            if limits[j].margin(x[j]) <= m + NEAR_ACTIVE {
                g[j] += margin_slope(&limits[j], x[j]);
            }
        }
        let d = project_onto_tangent(consts, &x, target, g)?;
        let norm = d.norm();
        if norm < 1e-9 {
            return None;
        }
        let mut trial = x;
        for k in 0..K {
            trial[k] += step * d[k] / norm;
        }
        let moved = correct(consts, trial, target)
            .filter(|c| {
                let off = (0..K)
                    .map(|k| (c[k] - trial[k]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                off <= 0.5 * step
            })
            .map(|c| (smallest_margin(limits, joints, &c), c))
            .filter(|(mc, _)| *mc > m);
        match moved {
            Some((mc, c)) => {
                (m, x) = (mc, c);
                step = (1.5 * step).min(MAX_CLIMB_STEP);
            }
            None => {
                step *= 0.5;
                if step < MIN_CLIMB_STEP {
                    return None;
                }
            }
        }
    }
    (m >= 0.0).then_some(x)
}

/// Margins within this (radians) of the smallest count as active in
/// [`climb_into_limits`].
pub const NEAR_ACTIVE: f64 = 0.02;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::MAX_JOINTS;

    /// The 8R rows of the sampled route's tests.
    fn consts() -> [Isometry3<f64>; 8] {
        let robot = crate::pose::test_arms::general_arm8(vec![crate::arc::Arc::FULL; 8]);
        std::array::from_fn(|i| robot.kinematics().joints()[i].transform(0.0))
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

    #[test]
    fn a_margin_climb_enters_limits_that_a_configuration_satisfies() {
        let c = consts();
        let mut start = [0.0; MAX_JOINTS];
        for (k, s) in start.iter_mut().enumerate() {
            *s = 1.1 * (0.7 * k as f64 + 0.5).cos();
        }
        let target = (0..8).fold(Isometry3::identity(), |t, k| {
            t * Isometry3::rotation(nalgebra::Vector3::z() * start[k]) * c[k]
        });
        // Limits of width 0.4 rad around the generating configuration: a
        // point with every joint inside exists (the generating one).
        let limits: Vec<Arc> = (0..8)
            .map(|k| Arc::new(start[k] - 0.2, start[k] + 0.2))
            .collect();
        let joints: Vec<usize> = (1..8).collect();
        // Start nearby on the surface, outside the limits: joints 4 and 6
        // moved by 0.8 rad and corrected back onto the pre-image.
        let mut moved = start;
        moved[3] += 0.8;
        moved[5] -= 0.8;
        let away = correct(&c, moved, &target).expect("on the pre-image");
        let m0 = smallest_margin(&limits, &joints, &away);
        assert!(m0 < 0.0, "{m0}");
        let inside = climb_into_limits(&c, &target, &away, &limits, &joints).expect("inside");
        assert!(smallest_margin(&limits, &joints, &inside) >= 0.0);
        let (e, _) = error_and_jacobian(&c, &inside, &target);
        assert!(e.norm() < CLIMB_TOL);
        // The slope of the margin: +1 towards the middle from the start and
        // from beyond the end's far side, -1 otherwise.
        assert_eq!(margin_slope(&Arc::new(0.0, 1.0), 0.2), 1.0);
        assert_eq!(margin_slope(&Arc::new(0.0, 1.0), 0.8), -1.0);
        assert_eq!(margin_slope(&Arc::new(0.0, 1.0), 1.5), -1.0);
        assert_eq!(margin_slope(&Arc::new(0.0, 1.0), -0.5), 1.0);
    }
}
