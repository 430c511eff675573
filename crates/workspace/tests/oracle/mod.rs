//! The brute-force oracles: independent deciders of what the estimator
//! computes, each built on the forward kinematics of `ftw_kinematics` alone
//! (nothing of the closed forms, sweeps, rows, graphs or the beta
//! decomposition of `ftw_workspace`).
//!
//! - [`planar`]: membership in `W_F` of planar robots;
//! - [`spatial`]: pre-images (by continuation along self-motion manifolds) and
//!   membership of spatial-position robots;
//! - [`pose`]: pre-images of 7-joint spatial-pose arms, for the wrist route
//!   and the general route alike;
//! - [`pose_locked`]: membership of spatial-pose arms of any number of joints
//!   (8-joint arms) by the locked-joint method of [`membership`].
//!
//! The planar and the spatial membership oracles share one method
//! ([`membership`]: C1 by a solve inside the limits, C2 by locked sweeps) and
//! one many-start search ([`ik`]) over a joint parametrisation ([`param`]);
//! each brings its own Levenberg-Marquardt iteration, since they are not the
//! same arithmetic. [`self_motion`] draws test robots whose `W_F` is not empty;
//! [`tally`] and [`arcs`] serve the comparisons.
//!
//! The key decision: a configuration an oracle finds is a certificate, so an
//! oracle can only miss (a manifold none of its starts lands on, a gap in a
//! locked projection narrower than its step). Each comparison therefore runs
//! a quick pass and settles every disagreement with a thorough one.

pub(crate) mod arcs;
pub(crate) mod ik;
pub(crate) mod membership;
pub(crate) mod param;
pub(crate) mod planar;
pub(crate) mod pose;
pub(crate) mod pose_locked;
pub(crate) mod self_motion;
pub(crate) mod spatial;
pub(crate) mod tally;
