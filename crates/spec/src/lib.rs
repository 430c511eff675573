//! FTW's file formats: the robot file of DESIGN.md section 7, read from TOML or
//! JSON, validated, and turned into the estimator's input; and written back.
//!
//! ```toml
//! name = "P3b"
//! task = "planar-position"   # planar-position | planar-pose | spatial-position | spatial-pose
//! failure_prone = [1, 2, 3]  # optional, 1-based; default: every joint
//! convention = "standard"    # optional: standard (default) or modified (Craig)
//! [[joint]]                  # one table per joint, base first
//! l = 0.5                    # metres (either sign); alpha (degrees), d (metres) and
//!                            # offset (degrees, added to the joint angle) default to 0
//! [[joint]]
//! l = 1.25
//! limits = [-53.1301, 126.8699]  # degrees; omitted = unrestricted
//! [[joint]]
//! l = 1.25
//! limits = [106.2602, 106.2602]
//! [estimator]                # optional: grid, orientations, orientation_seed
//! grid = 0.04
//! ```
//!
//! Provided: [`RobotFile`] (the fields as written), [`load`] / [`parse_str`]
//! (text to fields), [`RobotFile::validate`] (fields to a [`RobotSpec`]: an
//! [`ftw_workspace::Robot`] and [`ftw_workspace::EstimatorSettings`]),
//! [`RobotFile::from_robot`] and [`RobotFile::to_toml`] (the way back);
//! [`to_urdf`] and [`from_urdf`] (a robot as a URDF serial chain and back,
//! exact for what [`to_urdf`] writes; module `urdf`).
//! Not provided: any computation on the robot (that is `ftw-workspace`), job
//! files for the designer, or printing.
//!
//! # The key decision: the file type mirrors the file, validation is separate
//!
//! [`RobotFile`] holds exactly what a user writes (degrees, metres, 1-based joint
//! numbers, omitted fields as `None`) and serde checks only its shape, with
//! unknown fields rejected. A separate [`RobotFile::validate`] checks the values
//! and converts units. So a validated robot can be written back to the same
//! form it was read in (a designer's `best.toml`), and every error, from the
//! parser or from validation, names the field as the user wrote it
//! (`joint[2].limits`, counting from 1) in one line, with the allowed range:
//!
//! ```
//! let text = "task = \"planar-position\"\n\
//!             [[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n\
//!             [[joint]]\nl = 1.0\nlimits = [-200.0, 200.0]\n";
//! let err = ftw_spec::parse_str(text, ftw_spec::Format::Toml)
//!     .unwrap()
//!     .validate()
//!     .unwrap_err();
//! assert_eq!(
//!     err.to_string(),
//!     "joint[3].limits: hi - lo must be in [0, 360] degrees, got 400 \
//!      (limits [-200, 200]; the arc runs counter-clockwise from lo to hi)"
//! );
//! ```
#![deny(missing_docs)]

mod convention;
mod cost;
mod error;
mod file;
mod format;
mod ga_entry;
mod job;
mod kind;
mod read;
mod shape;
mod syntax;
mod urdf;
mod validate;
mod write;

pub use convention::{table_forward, to_standard, Convention, StandardTable, TableRow};
pub use cost::{
    check_evaluation_cost, check_ga_cost, CostBound, EvaluationCost, BYTES_PER_TASK_POINT,
    EVALUATIONS_MAX, EVALUATION_TASK_POINTS_MAX, GENERATIONS_MAX, JOB_TASK_POINTS_MAX,
    ORIENTATIONS_MAX, POPULATION_MAX, REFINE_MAX,
};
pub use error::SpecError;
pub use file::{EstimatorEntry, JointEntry, RobotFile};
pub use ga_entry::GaEntry;
pub use job::{DesignJob, JobFile, JobJoint, Param};
pub use read::{load_job, parse_job, parse_str};
pub use syntax::Format;
pub use urdf::{
    from_urdf, is_urdf, load_urdf, to_urdf, to_urdf_spec, to_urdf_with_base, UrdfRobot,
};
pub use validate::{
    check_settings, RobotSpec, ALPHA_RANGE, D_RANGE, LIMIT_RANGE, LIMIT_WIDTH, L_RANGE, MAX_JOINTS,
    OFFSET_RANGE,
};

use std::path::Path;

/// Reads, parses and validates the robot file at `path` (TOML, or JSON by
/// extension or content). Every error is one line that starts with the path.
pub fn load(path: &Path) -> Result<RobotSpec, SpecError> {
    load_file(path)?
        .validate()
        .map_err(|e| e.in_file(&path.display().to_string()))
}

/// Reads and parses the robot file at `path` without validating its values.
pub fn load_file(path: &Path) -> Result<RobotFile, SpecError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| SpecError::Read {
        file: name.clone(),
        reason: e.to_string(),
    })?;
    parse_str(&text, Format::detect(path, &text)).map_err(|e| e.in_file(&name))
}

/// Parses and validates robot-file text.
pub fn parse_spec(text: &str, format: Format) -> Result<RobotSpec, SpecError> {
    parse_str(text, format)?.validate()
}
