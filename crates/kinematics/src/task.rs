//! The task spaces of DESIGN.md section 1: [`TaskKind`], what the end effector must
//! do, with its dimension `m`, its name in robot and job files (`FromStr` and
//! `Display` are inverse) and the units of a workspace size.
//!
//! The four kinds are a closed enum rather than a trait: the crates match on them
//! (rows of the Jacobian, the workspace estimator, the units of a size), and a new
//! kind must be seen by each of those matches.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// What the end effector must do: the map `x = f(theta)` whose pre-images define
/// the self-motion manifolds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TaskKind {
    /// `(x, y)` of a planar arm (`m = 2`).
    PlanarPosition,
    /// `(x, y, phi)` of a planar arm, `phi` the sum of the joint angles (`m = 3`).
    PlanarPose,
    /// `(x, y, z)` of a spatial arm (`m = 3`).
    SpatialPosition,
    /// Position and orientation in SE(3) (`m = 6`).
    SpatialPose,
}

impl TaskKind {
    /// Every task kind, in the order of DESIGN.md.
    pub const ALL: [TaskKind; 4] = [
        TaskKind::PlanarPosition,
        TaskKind::PlanarPose,
        TaskKind::SpatialPosition,
        TaskKind::SpatialPose,
    ];

    /// The task dimension `m`.
    pub fn dimension(self) -> usize {
        match self {
            TaskKind::PlanarPosition => 2,
            TaskKind::PlanarPose | TaskKind::SpatialPosition => 3,
            TaskKind::SpatialPose => 6,
        }
    }

    /// True for the planar kinds, whose robots have `alpha_i = d_i = 0`.
    pub fn is_planar(self) -> bool {
        matches!(self, TaskKind::PlanarPosition | TaskKind::PlanarPose)
    }

    /// True when the task includes the end-effector orientation.
    pub fn has_orientation(self) -> bool {
        matches!(self, TaskKind::PlanarPose | TaskKind::SpatialPose)
    }

    /// The name used in robot and job files.
    pub fn name(self) -> &'static str {
        match self {
            TaskKind::PlanarPosition => "planar-position",
            TaskKind::PlanarPose => "planar-pose",
            TaskKind::SpatialPosition => "spatial-position",
            TaskKind::SpatialPose => "spatial-pose",
        }
    }

    /// Units of the workspace size `S` for this task (DESIGN.md section 3).
    pub fn size_units(self) -> &'static str {
        match self {
            TaskKind::PlanarPosition => "m^2",
            TaskKind::PlanarPose => "m^2 rad",
            TaskKind::SpatialPosition => "m^3",
            TaskKind::SpatialPose => "m^3 rad^3",
        }
    }
}

impl fmt::Display for TaskKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Error of [`TaskKind::from_str`]: the name is not one of the four kinds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownTaskKind(pub String);

impl fmt::Display for UnknownTaskKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "unknown task kind {:?}; allowed: planar-position, planar-pose, spatial-position, spatial-pose",
            self.0
        )
    }
}

impl std::error::Error for UnknownTaskKind {}

impl FromStr for TaskKind {
    type Err = UnknownTaskKind;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        TaskKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownTaskKind(s.to_string()))
    }
}
