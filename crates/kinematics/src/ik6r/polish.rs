//! Polishing and verification of a back-substituted candidate: damped Newton steps on
//! the 6D residual (position, rotation vector), a Levenberg-Marquardt step near a
//! singularity, and forward kinematics as the final judge.
//!
//! Key decision: a candidate is accepted only if forward kinematics reproduces the
//! target within `1e-9` (scaled position and radians), whatever the elimination said;
//! spurious candidates (structural roots, rounding) are rejected early by their
//! starting residual or by a slow start, so they cost a few Newton steps at most.

use nalgebra::{Isometry3, Matrix6, Vector6};

use super::product_form::{fk_jacobian, forward_links};
use crate::angle::wrap_to_pi;

/// Relative tolerance of the verification, on position (times scale) and rotation (rad).
const VERIFY_TOL: f64 = 1e-9;
/// Newton iterations at most per candidate.
const MAX_NEWTON: usize = 24;
/// A back-substituted candidate whose residual (scaled position plus rotation) is
/// larger than this is spurious: a root's back substitution is accurate to the root's
/// error times the chain's lever arms (at most the scale, 1 after scaling).
const MAX_START_RESIDUAL: f64 = 0.5;
/// Newton iterations after which a candidate with a residual above
/// [`ABANDON_RESIDUAL`] is given up.
const ABANDON_AFTER: usize = 6;
/// See [`ABANDON_AFTER`].
const ABANDON_RESIDUAL: f64 = 1e-3;

/// The 6D residual `[p_t - p; rotation vector of R_t R^T]`.
fn residual(target: &Isometry3<f64>, pose: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - pose.translation.vector;
    let dw = (target.rotation * pose.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dw.x, dw.y, dw.z)
}

/// Damped Newton on the 6D residual; the polished angles if they verify.
pub(super) fn polish(
    links: &[Isometry3<f64>; 7],
    target: &Isometry3<f64>,
    mut theta: [f64; 6],
) -> Option<[f64; 6]> {
    let mut converged = false;
    for iteration in 0..MAX_NEWTON {
        let (pose, jac) = fk_jacobian(links, &theta);
        let r = residual(target, &pose);
        let (ep, ew) = (r.fixed_rows::<3>(0).norm(), r.fixed_rows::<3>(3).norm());
        if !(ep.is_finite() && ew.is_finite()) || (iteration == 0 && ep + ew > MAX_START_RESIDUAL) {
            return None;
        }
        if ep <= 1e-13 && ew <= 1e-13 {
            converged = true;
            break;
        }
        // Newton converges quadratically from a root's back substitution; a
        // candidate still far after a few steps is spurious.
        if iteration >= ABANDON_AFTER && ep + ew > ABANDON_RESIDUAL {
            return None;
        }
        let step = match jac.lu().solve(&r) {
            Some(s) if s.iter().all(|v| v.is_finite()) && s.norm() < 1.0 => s,
            _ => {
                // Levenberg-Marquardt step near a singularity, at most 0.5 rad.
                let jt = jac.transpose();
                let lambda = 1e-6 * (1.0 + r.norm());
                let a = jt * jac + Matrix6::identity() * lambda;
                let s = a.cholesky()?.solve(&(jt * r));
                let n = s.norm();
                if n > 0.5 {
                    s * (0.5 / n)
                } else {
                    s
                }
            }
        };
        for i in 0..6 {
            theta[i] += step[i];
        }
    }
    if !converged {
        let r = residual(target, &forward_links(links, &theta));
        if r.fixed_rows::<3>(0).norm() > VERIFY_TOL || r.fixed_rows::<3>(3).norm() > VERIFY_TOL {
            return None;
        }
    }
    Some(theta.map(wrap_to_pi))
}
