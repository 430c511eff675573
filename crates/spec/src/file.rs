//! The robot file as written (DESIGN.md section 7): degrees, metres, 1-based
//! joint numbers, optional fields as `Option`.

use crate::shape::{FileShape, Table, ESTIMATOR, JOINTS, TASK_HINT};
use serde::{Deserialize, Serialize};

/// A robot file, field for field. Deserializing checks only the shape (known
/// fields, types); [`RobotFile::validate`](crate::RobotFile::validate) checks the
/// values and builds the estimator input.
///
/// ```toml
/// name = "P3b"
/// task = "planar-position"
/// [[joint]]
/// l = 0.5
/// [[joint]]
/// l = 1.25
/// limits = [-53.1301, 126.8699]
/// [[joint]]
/// l = 1.25
/// limits = [106.2602, 106.2602]
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// A short name for titles and tables.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Free text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// `planar-position`, `planar-pose`, `spatial-position` or `spatial-pose`.
    pub task: String,
    /// `standard` (the default) or `modified` (Craig): how the `[[joint]]`
    /// rows are to be read (see [`Convention`](crate::Convention)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub convention: Option<String>,
    /// Joints that may fail, 1-based; omitted: every joint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure_prone: Option<Vec<usize>>,
    /// One entry per joint, base first (`[[joint]]` tables).
    pub joint: Vec<JointEntry>,
    /// Estimator settings; omitted fields take the task's defaults.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator: Option<EstimatorEntry>,
}

/// One `[[joint]]` table: a DH row and the joint's artificial limits.
///
/// In the standard convention the row is `(alpha_i, l_i, d_i)`; in the
/// modified one `(alpha_{i-1}, a_{i-1}, d_i)`, with `a_{i-1}` written as `l`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointEntry {
    /// Link twist `alpha_i`, degrees; omitted: 0 (planar robots omit it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    /// Link length `l_i` (modified: `a_{i-1}`), metres, either sign.
    pub l: f64,
    /// Link offset `d_i`, metres; omitted: 0 (planar robots omit it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub d: Option<f64>,
    /// Joint angle offset, degrees, added to the joint angle in the
    /// transform (`Rz(theta + offset)`); `limits` stay in the joint's own
    /// angle `theta`. Omitted: 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
    /// Artificial limits `[lo, hi]`, degrees, `lo <= hi`; omitted: unrestricted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<[f64; 2]>,
}

/// The `[estimator]` table.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorEntry {
    /// Cell side as a fraction of the reach (default 0.04).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid: Option<f64>,
    /// Orientation samples per cell for pose tasks (default 25 planar, 200 spatial).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientations: Option<usize>,
    /// Seed of the orientation samples (default 0): spatial-pose samples are
    /// drawn from it, planar-pose ones turned by a fraction of their step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation_seed: Option<u64>,
}

impl JointEntry {
    /// A planar joint: link length `l` and optional limits (degrees).
    pub fn planar(l: f64, limits: Option<[f64; 2]>) -> JointEntry {
        JointEntry {
            alpha: None,
            l,
            d: None,
            offset: None,
            limits,
        }
    }
}

impl FileShape for RobotFile {
    const WHAT: &'static str = "a robot file";
    const KIND: crate::kind::Kind = crate::kind::Kind::Robot;
    const TABLES: &'static [Table] = &[JOINTS, ESTIMATOR];
    const TYPES: &'static [(&'static str, &'static str)] = &[
        ("struct RobotFile", "a table of robot-file fields"),
        ("struct JointEntry", "a [[joint]] table"),
        ("struct EstimatorEntry", "an [estimator] table"),
    ];

    fn required_hint(field: &str) -> Option<&'static str> {
        match field {
            "task" => Some(TASK_HINT),
            "joint" => Some("one [[joint]] table per joint, base first"),
            "l" => Some("the link length in metres"),
            _ => None,
        }
    }
}
