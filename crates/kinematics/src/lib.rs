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
//!   vector (degree of redundancy 1) and a null-space basis (any degree).
//!
//! It knows nothing of joint limits or failures: those belong to `ftw-workspace`.
//! Everything here is a pure function of plain data.
#![deny(missing_docs)]

mod dh;
mod task;

pub use dh::{DhJoint, DhRobot};
pub use task::TaskKind;
