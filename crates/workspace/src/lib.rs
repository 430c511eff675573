//! The failure-tolerant workspace `W_F` of a redundant serial robot and the
//! sizes `S_F` and `S_0max` (DESIGN.md sections 2 and 3).
//!
//! # The key decision: only the base rotation is swept
//!
//! Rotating a task point `x` about the axis of joint 1 by `beta` shifts `theta_1`
//! by `beta` in every configuration of the pre-image `f^-1(x)` and changes
//! nothing else. So the estimator computes pre-images only on a half-plane
//! (spatial) or a ray (planar) of cell centres `c`, and for each derives the
//! set `B(c)` of rotations `beta` for which the rotated point is in `W_F`:
//!
//! - condition C2 for every failure-prone joint `i >= 2` does not depend on
//!   `beta`: it holds for the whole ring of the cell or for none of it;
//! - condition C1 and C2 for joint 1 are arcs in `beta`, computed exactly as
//!   Minkowski differences of arc sets ([`ArcSet`]).
//!
//! A cell then contributes `r g^2 |B(c)|` (spatial) or `r g |B(c)|` (planar),
//! the exact volume of its ring. Membership decisions come from interval end
//! points, never from samples of the locked joint: closed-form projections for
//! planar arms ([`planar`]), bisection-refined events along the self-motion
//! manifolds ([`sweep`]) and refined critical points on the manifolds of
//! spatial arms ([`spatial`]).
//!
//! Where this is not exact, and by how much (measured in `tests/` and
//! docs/validation.md): for `DOR >= 2` the swept joints beyond the first are
//! sampled, so the base-angle set of C1 is an inner approximation (S_F low by
//! up to 0.7% at grid 0.1 on the planar test robots); spatial projections are
//! read off manifolds traced at 48 rows per turn, with the extremes refined
//! where a decision depends on them. Spatial pose ([`pose`]) is handled for
//! arms whose last three joints form an orthogonal spherical wrist (exact
//! split into the wrist centre's positioning problem and a two-solution
//! wrist), and for any other 7-joint arm by the general route
//! ([`pose::general`]: one swept joint, every row a general 6R inverse
//! kinematics), over `N_o` uniform random orientations per cell; other arms
//! are rejected.
//!
//! What this crate does not do: parse files, talk to a network, or pick designs.
#![deny(missing_docs)]

pub mod arc;
pub mod conditions;
mod curve;
pub mod estimator;
pub mod finite;
pub mod planar;
pub mod pose;
mod probes;
pub mod reduction;
pub mod refined;
pub mod robot;
pub mod spatial;
pub mod sweep;
pub mod trig;

pub use arc::{Arc, ArcSet};
pub use conditions::{beta_set, TaskPreimage};
pub use estimator::{
    estimate, task_point_count, workspace_map, workspace_map_until, workspace_map_watched,
    workspace_map_with_cost, CostBreakdown, CostByClass, EstimatorError, EstimatorSettings,
    PointResult, SettingsRangeError, TaskPointSolver, WorkspaceEstimate, WorkspaceMap,
    GRID_SHIFT_RANGE,
};
pub use planar::{PlanarManifold, PlanarPreimage, PlanarSolver};
pub use pose::{
    GeneralPosePreimage, GeneralPoseSolver, PoseError, PosePreimage, PoseSolver,
    SampledPosePreimage, SampledPoseSolver,
};
pub use reduction::{span, thin, Reduction, NEARLY_THIN};
pub use refined::{estimate_refined, RefinedEstimate};
pub use robot::{Robot, RobotError};
