//! The spatial-pose (6D) estimator (`ftw_workspace::pose`, both routes):
//!
//! - [`brute_force`] and [`general_brute_force`]: the wrist route and the
//!   general 7R route against the brute-force oracle of [`crate::oracle::pose`],
//!   on the random arms of [`arms`];
//! - [`sampled_brute_force`]: the sampled general route of 8R arms against
//!   the locked-joint oracle of [`crate::oracle::pose_locked`];
//! - [`properties`]: invariants of the pre-images (proptest);
//! - [`shortcuts`]: the general route's shortcuts change no answer;
//! - [`validation`]: estimates reduced to the validated T1 positioning arm;
//! - [`real_arms`]: the published arms of `examples/arms/` (S-R-S and
//!   others) against the oracle and a Monte-Carlo `S_0max`.

mod arms;
mod brute_force;
mod general_brute_force;
mod properties;
mod real_arms;
mod sampled_brute_force;
mod shortcuts;
mod validation;
