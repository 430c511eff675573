//! Serial robots described by standard Denavit-Hartenberg (DH) parameters.
//!
//! This crate provides the robot model and the differential kinematics that the
//! rest of FTW builds on:
//!
//! - [`DhJoint`] / [`DhRobot`]: one revolute joint per DH row, with the standard
//!   convention `T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(l_i) Rx(alpha_i)` (DESIGN.md section 1);
//! - [`TaskKind`]: the four task spaces (planar position, planar pose, spatial
//!   position, spatial pose) and their dimension `m`;
//! - forward kinematics, the geometric Jacobian, the task Jacobian, its null
//!   vector (degree of redundancy 1) and a null-space basis (any degree);
//! - [`SixRChain`]: every real inverse-kinematics solution (at most 16) of a general
//!   6R chain, by Raghavan-Roth / Manocha-Canny elimination (module `ik6r`).
//!
//! It knows nothing of joint limits or failures: those belong to `ftw-workspace`.
//! Everything here is a pure function of plain data.
//!
//! Key decision: every task Jacobian is a row selection of the one geometric
//! Jacobian `[v; omega]` ([`DhRobot::task_jacobian`]), so the orientation rows are
//! angular velocities rather than derivatives of an orientation parameterization.
//! A configuration change is then a self-motion exactly when it is in the null
//! space, with no singularities introduced by the parameterization (e.g. of the
//! rotation vector at angle pi). The cost: for spatial-pose the Jacobian is not the
//! derivative of [`DhRobot::task_point`]'s rotation vector.
#![deny(missing_docs)]

mod angle;
mod dh;
mod ik6r;
mod jacobian;
mod null_space;
mod origin_bound;
mod task;
#[cfg(test)]
mod test_support;

pub use dh::{DhJoint, DhRobot};
pub use ik6r::{SixRChain, SixRError};
pub use null_space::{
    is_singular, manipulability, null_space_basis, null_vector, unit_null_vector,
};
pub use origin_bound::{JointOriginBound, ORIGIN_BOUND_SAMPLES};
pub use task::TaskKind;
