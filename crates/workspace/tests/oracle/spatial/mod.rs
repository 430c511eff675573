//! The spatial-position oracle: pre-images and membership in `W_F` of spatial
//! robots (DESIGN.md sections 2 and 3) on the forward kinematics of
//! `ftw_kinematics` alone; it knows nothing of the solver's rows, its quartic
//! or its graph.
//!
//! - [`arm`]: the position chain with fixed-size types;
//! - [`ik`]: numerical inverse kinematics towards one position;
//! - [`trace`]: the self-motion manifolds of a 4-joint arm by continuation;
//! - membership (any `DOR`): [`oracle`], the shared method of
//!   [`crate::oracle::membership`] on this solver.

mod arm;
mod ik;
mod trace;

pub(crate) use arm::Arm;
pub(crate) use ik::Ik;
pub(crate) use trace::{brute_preimage, TraceEffort, ON_CURVE, Q4, QUICK_TRACE, THOROUGH_TRACE};

use super::membership::{self, Verdict};
use ftw_workspace::spatial::Joints;
use ftw_workspace::Robot;
use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;

/// The oracle's verdict on membership of the base-frame position `target`
/// in `W_F`: a quick pass, settled by a thorough one where it
/// disagrees with `expected` (the estimator). Returns the final verdict and
/// whether the thorough pass was needed.
pub(crate) fn oracle(
    robot: &Robot,
    arm: &Arm,
    target: Vector3<f64>,
    expected: bool,
    rng: &mut ChaCha8Rng,
) -> (Verdict<Joints>, bool) {
    membership::oracle(robot, &Ik { arm, target }, expected, rng)
}
