//! URDF out and in: a robot as a chain of revolute joints ([`to_urdf`]),
//! and a URDF serial chain of revolute joints as a robot ([`from_urdf`]).
//!
//! Reading walks from the root link through `revolute` and `continuous`
//! joints, composing `fixed` ones into the next origin (`chain.rs`); a
//! prismatic, floating, planar or mimic joint, or a branch, is an error naming
//! the joint. The axes in the base frame give the standard DH table by the
//! common-normal construction (`dh.rs`), with a `theta` offset per joint
//! folded into its limits as a robot file's `offset` is. A URDF in the DH
//! form [`to_urdf`] and [`to_urdf_spec`] write is read exactly, without the
//! construction, so an export read back is the same robot to the bit (the
//! same `S_F` and `S_0max`).
//!
//! # The key decision: the base and the tool
//!
//! DH frame 0 has `z` along joint 1's axis, and a URDF's base frame need not.
//! The rigid motion between them is kept in [`RobotSpec::base`] (as for a
//! modified table) and nothing is refused for it: every task kind measures
//! volumes in frame 0, and a rigid motion of the whole workspace changes no
//! volume (planar tasks: the plane is the one normal to the parallel axes,
//! whatever its place in the base frame). The tool frame after the last
//! joint becomes the last row `(d_n, l_n, alpha_n)` with that joint's offset.
//! A tool point can always be placed so; a tool orientation only when the
//! tool frame is a DH frame (its `x` perpendicular to the last axis, along
//! the normal to the tool point). Position tasks take the point alone; pose
//! tasks, which measure the orientation, refuse another tool frame, naming
//! its link. Planar tasks need every axis parallel, in the same sense;
//! offsets along the axes (`d`) do not move the planar coordinates and are
//! dropped.
//!
//! # Why roxmltree and not urdf-rs
//!
//! `urdf-rs` (the usual URDF crate) gives a revolute joint without `<limit>`
//! the limits `[0, 0]`, a joint held at one angle, where FTW must say that
//! the limit is missing, and it brings three XML parsers. The URDF elements
//! FTW reads are few (`joint`: `type`, `parent`, `child`, `origin`, `axis`,
//! `limit`, `mimic`), so a small XML tree (`roxmltree`, no dependencies) is
//! read directly.
//!
//! [`RobotSpec::base`]: crate::RobotSpec

mod chain;
mod dh;
mod export;
mod import;

pub use export::{to_urdf, to_urdf_spec, to_urdf_with_base};
pub use import::{from_urdf, is_urdf, load_urdf, UrdfRobot};
