//! From the estimator's types back to a robot file (for `best.toml` and
//! result files).

use crate::file::{EstimatorEntry, JointEntry, RobotFile};
use crate::validate::RobotSpec;
use ftw_workspace::{Arc, EstimatorSettings, Robot};

impl RobotFile {
    /// The file that describes `robot`: degrees, 1-based joint numbers.
    ///
    /// Planar robots omit `alpha` and `d`; unrestricted joints omit `limits`;
    /// `failure_prone` is omitted when every joint may fail. A limit arc is
    /// written centred on its mid-angle wrapped to `[-180, 180)`, so symmetric
    /// limits stay symmetric and both ends stay in `[-360, 360]`. Angles are
    /// rounded to 14 significant digits, which removes the noise of the trip
    /// through radians.
    pub fn from_robot(robot: &Robot) -> RobotFile {
        let planar = robot.task().is_planar();
        let joint = robot
            .kinematics()
            .joints()
            .iter()
            .zip(robot.limits())
            .map(|(j, &arc)| JointEntry {
                alpha: (!planar).then(|| degrees(j.alpha)),
                l: j.l,
                d: (!planar).then_some(j.d),
                offset: None,
                limits: limits_degrees(arc),
            })
            .collect();
        let all = robot.failure_prone().len() == robot.dof();
        RobotFile {
            name: None,
            description: None,
            task: robot.task().name().to_string(),
            convention: None,
            failure_prone: (!all).then(|| robot.failure_prone().iter().map(|i| i + 1).collect()),
            joint,
            estimator: None,
        }
    }

    /// The file of a validated spec, with its labels and every estimator setting.
    pub fn from_spec(spec: &RobotSpec) -> RobotFile {
        RobotFile {
            name: spec.name.clone(),
            description: spec.description.clone(),
            ..RobotFile::from_robot(&spec.robot)
        }
        .with_estimator(&spec.settings)
    }

    /// The same file with an `[estimator]` table holding `settings`.
    pub fn with_estimator(self, settings: &EstimatorSettings) -> RobotFile {
        RobotFile {
            estimator: Some(EstimatorEntry::from(settings)),
            ..self
        }
    }

    /// The file as TOML text.
    pub fn to_toml(&self) -> String {
        // Only strings, finite numbers, arrays and tables: always serializable.
        toml::to_string(self).expect("a robot file serializes to TOML")
    }

    /// The file as pretty-printed JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a robot file serializes to JSON")
    }
}

impl From<&EstimatorSettings> for EstimatorEntry {
    /// The `[estimator]` table of `settings`, every field written (a grid
    /// shift is the designer's, never a file's).
    fn from(settings: &EstimatorSettings) -> EstimatorEntry {
        EstimatorEntry {
            grid: Some(settings.grid),
            orientations: Some(settings.orientations),
            orientation_seed: Some(settings.orientation_seed),
        }
    }
}

/// `[lo, hi]` in degrees around the arc's mid-angle, or `None` for the full circle.
pub(crate) fn limits_degrees(arc: Arc) -> Option<[f64; 2]> {
    // A width a rounding error short of 360 degrees could read back as wider
    // than the circle; it is the full circle for every practical purpose.
    if arc.is_full() || arc.width().to_degrees() >= 360.0 - 1e-6 {
        return None;
    }
    let half = arc.width().to_degrees() / 2.0;
    let mid = arc.start().to_degrees() + half;
    let mid = (mid + 180.0).rem_euclid(360.0) - 180.0;
    Some([round_degrees(mid - half), round_degrees(mid + half)])
}

/// Radians to degrees, see [`round_degrees`].
pub(crate) fn degrees(radians: f64) -> f64 {
    round_degrees(radians.to_degrees())
}

/// Degrees rounded to 14 significant digits: removes the noise of the trip
/// through radians (`-101` stays `-101`, not `-101.00000000000001`) and moves
/// an angle below 1000 degrees by at most `5e-11` degrees. Angles within
/// `1e-9` degrees of zero (the rounding noise of a computed zero) are zero.
fn round_degrees(deg: f64) -> f64 {
    if deg.abs() < 1e-9 {
        return 0.0;
    }
    format!("{deg:.13e}").parse().unwrap_or(deg)
}
