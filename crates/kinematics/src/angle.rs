//! Angles on the circle: [`wrap_to_pi`], the one representative in `(-pi, pi]` that
//! the crate reports (the planar heading of [`crate::TaskKind::PlanarPose`], the
//! joint angles of a 6R solution) and compares angles by.
//!
//! It lives apart from the modules that use it (the task map, the 6R solver, the
//! tests' oracles) so that none of them depends on another for it.

use std::f64::consts::PI;

/// The representative of `angle` (mod 2 pi) in `(-pi, pi]`.
pub(crate) fn wrap_to_pi(angle: f64) -> f64 {
    let wrapped = angle.rem_euclid(2.0 * PI);
    if wrapped > PI {
        wrapped - 2.0 * PI
    } else {
        wrapped
    }
}
