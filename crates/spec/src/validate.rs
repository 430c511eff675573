//! From the file's fields to the estimator's input: ranges, consistency, units.

use crate::convention::{to_standard, Convention, TableRow};
use crate::error::SpecError;
use crate::file::{EstimatorEntry, JointEntry, RobotFile};
use ftw_kinematics::{DhRobot, TaskKind};
use ftw_workspace::estimator::{SettingsRangeError, GRID_RANGE, ORIENTATION_RANGE};
use ftw_workspace::{Arc, EstimatorSettings, Robot};
use nalgebra::Isometry3;

/// Allowed link lengths `l_i` (modified convention: `a_{i-1}`), metres. A
/// negative length is what some published tables use (the Franka Panda).
pub const L_RANGE: (f64, f64) = (-10.0, 10.0);
/// Allowed joint angle offsets, degrees.
pub const OFFSET_RANGE: (f64, f64) = (-360.0, 360.0);
/// Allowed link offsets `d_i`, metres.
pub const D_RANGE: (f64, f64) = (-10.0, 10.0);
/// Allowed link twists `alpha_i`, degrees.
pub const ALPHA_RANGE: (f64, f64) = (-180.0, 180.0);
/// Allowed limit end points `lo_i`, `hi_i`, degrees (the physical range
/// `[-2 pi, 2 pi]` of DESIGN.md section 1).
pub const LIMIT_RANGE: (f64, f64) = (-360.0, 360.0);
/// Allowed limit widths `hi_i - lo_i`, degrees; 360 is unrestricted.
pub const LIMIT_WIDTH: (f64, f64) = (0.0, 360.0);
/// The most joints a robot file may have.
pub const MAX_JOINTS: usize = 32;

/// A validated robot file: what the estimator needs, plus the labels.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSpec {
    /// The file's `name`.
    pub name: Option<String>,
    /// The file's `description`.
    pub description: Option<String>,
    /// Kinematics (radians), task, limit arcs, failure-prone joints (0-based).
    pub robot: Robot,
    /// The `[estimator]` table over the task's defaults.
    pub settings: EstimatorSettings,
    /// The table's convention as written.
    pub convention: Convention,
    /// The rigid motion in front of joint 1 that a modified table's first
    /// row holds (identity otherwise): the table's forward kinematics is
    /// `base * robot's` ([`crate::to_standard`]). Volumes do not depend on it.
    pub base: Isometry3<f64>,
}

impl RobotSpec {
    /// The name, or `fallback` when the file has none.
    pub fn name_or<'a>(&'a self, fallback: &'a str) -> &'a str {
        self.name.as_deref().unwrap_or(fallback)
    }
}

impl RobotFile {
    /// Checks every value against its range and builds the estimator input:
    /// degrees become radians, limits become arcs, joint numbers become
    /// 0-based indices. The first problem found is returned, naming its field.
    pub fn validate(&self) -> Result<RobotSpec, SpecError> {
        let task: TaskKind = self
            .task
            .parse()
            .map_err(|e| SpecError::field("task", format!("{e}")))?;
        let n = self.joint.len();
        let min = task.dimension() + 1;
        if n < min {
            return Err(SpecError::field(
                "joint",
                format!(
                    "a {task} robot needs at least {min} joints (task dimension {m} plus at least one degree of redundancy), got {n}",
                    m = task.dimension()
                ),
            ));
        }
        if n > MAX_JOINTS {
            return Err(SpecError::field(
                "joint",
                format!("at most {MAX_JOINTS} joints are supported, got {n}"),
            ));
        }
        let convention: Convention = match &self.convention {
            None => Convention::Standard,
            Some(name) => name
                .parse()
                .map_err(|e: String| SpecError::field("convention", e))?,
        };
        let mut table = Vec::with_capacity(n);
        let mut limits = Vec::with_capacity(n);
        for (i, j) in self.joint.iter().enumerate() {
            let (row, limit) = joint(i + 1, j, task)?;
            table.push(row);
            limits.push(limit);
        }
        let mut standard = to_standard(&table, convention);
        let mut shifts: Vec<f64> = table.iter().map(|r| r.offset).collect();
        if task.is_planar() {
            flip_negative_lengths(task, &mut standard.rows, &mut shifts)?;
        }
        for (limit, shift) in limits.iter_mut().zip(&shifts) {
            if *shift != 0.0 && !limit.is_full() {
                *limit = Arc::from_start_width(limit.start() + shift, limit.width());
            }
        }
        let kinematics = DhRobot::new(standard.rows);
        if kinematics.reach() <= 0.0 {
            return Err(SpecError::field(
                "joint",
                "the reach sum_i sqrt(l_i^2 + d_i^2) must be positive, got 0 (every l and d is 0)",
            ));
        }
        let failure_prone = failure_prone(self.failure_prone.as_deref(), n)?;
        let settings = settings(task, self.estimator.as_ref())?;
        let robot = Robot::new(kinematics, task, limits, failure_prone)
            .map_err(|e| SpecError::field("robot", e.to_string()))?;
        Ok(RobotSpec {
            name: self.name.clone(),
            description: self.description.clone(),
            robot,
            settings,
            convention,
            base: standard.base,
        })
    }
}

/// A number that must be finite and inside `[lo, hi]`.
fn in_range(field: String, value: f64, (lo, hi): (f64, f64), unit: &str) -> Result<f64, SpecError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(value)
    } else {
        Err(SpecError::field(
            field,
            format!("must be a finite number in [{lo}, {hi}] {unit}, got {value}"),
        ))
    }
}

/// One `[[joint]]` table (1-based number `k`) as a table row (radians) and
/// the limit arc in the joint's own angle (the offset is applied by the caller).
fn joint(k: usize, j: &JointEntry, task: TaskKind) -> Result<(TableRow, Arc), SpecError> {
    let path = |field: &str| format!("joint[{k}].{field}");
    let alpha = in_range(
        path("alpha"),
        j.alpha.unwrap_or(0.0),
        ALPHA_RANGE,
        "degrees",
    )?;
    let l = in_range(path("l"), j.l, L_RANGE, "m")?;
    let d = in_range(path("d"), j.d.unwrap_or(0.0), D_RANGE, "m")?;
    let offset = in_range(
        path("offset"),
        j.offset.unwrap_or(0.0),
        OFFSET_RANGE,
        "degrees",
    )?
    .to_radians();
    if task.is_planar() {
        for (field, value) in [("alpha", alpha), ("d", d)] {
            if value != 0.0 {
                return Err(SpecError::field(
                    path(field),
                    format!("a {task} robot must have {field} = 0 (omit alpha and d), got {value}"),
                ));
            }
        }
    }
    let limit = match j.limits {
        None => Arc::FULL,
        Some(range) => limit_arc(&path("limits"), range)?,
    };
    let row = TableRow {
        alpha: alpha.to_radians(),
        a: l,
        d,
        offset,
    };
    Ok((row, limit))
}

/// Planar rows with a negative link length, made positive: the planar
/// pre-image is written for `l >= 0`, and `Rz(theta_k) Tx(-l) =
/// Rz(theta_k + pi) Tx(l) Rz(-pi)`, so joint `k`'s angle shifts by `pi` and
/// joint `k + 1`'s by `-pi` (the limits with them). The last link of a
/// planar-pose arm has no next joint to take the `-pi`: the heading would
/// turn by `pi`, so it must be written non-negative.
fn flip_negative_lengths(
    task: TaskKind,
    rows: &mut [ftw_kinematics::DhJoint],
    shifts: &mut [f64],
) -> Result<(), SpecError> {
    let n = rows.len();
    for k in 0..n {
        if rows[k].l >= 0.0 {
            continue;
        }
        if k + 1 == n && task == TaskKind::PlanarPose {
            return Err(SpecError::field(
                format!("joint[{}].l", k + 1),
                format!(
                    "the last link of a {task} robot must be >= 0 m (its direction is the end effector's heading), got {}",
                    rows[k].l
                ),
            ));
        }
        rows[k].l = -rows[k].l;
        shifts[k] += std::f64::consts::PI;
        if k + 1 < n {
            shifts[k + 1] -= std::f64::consts::PI;
        }
    }
    Ok(())
}

/// `[lo, hi]` in degrees as an arc: both ends in [`LIMIT_RANGE`], the width in
/// [`LIMIT_WIDTH`]. A zero width is legal (a joint held at one angle).
fn limit_arc(field: &str, [lo, hi]: [f64; 2]) -> Result<Arc, SpecError> {
    let (min, max) = LIMIT_RANGE;
    let ok = |v: f64| v.is_finite() && v >= min && v <= max;
    if !ok(lo) || !ok(hi) {
        return Err(SpecError::field(
            field,
            format!("lo and hi must be finite numbers in [{min}, {max}] degrees, got [{lo}, {hi}]"),
        ));
    }
    let width = hi - lo;
    let (wmin, wmax) = LIMIT_WIDTH;
    if !(wmin..=wmax).contains(&width) {
        return Err(SpecError::field(
            field,
            format!(
                "hi - lo must be in [{wmin}, {wmax}] degrees, got {width} (limits [{lo}, {hi}]; the arc runs counter-clockwise from lo to hi)"
            ),
        ));
    }
    Ok(Arc::new(lo.to_radians(), hi.to_radians()))
}

/// 1-based joint numbers to sorted 0-based indices; omitted means every joint.
fn failure_prone(list: Option<&[usize]>, n: usize) -> Result<Vec<usize>, SpecError> {
    let Some(list) = list else {
        return Ok(Robot::all_joints(n));
    };
    let mut seen = vec![false; n];
    for (pos, &k) in list.iter().enumerate() {
        let field = format!("failure_prone[{}]", pos + 1);
        if k < 1 || k > n {
            return Err(SpecError::field(
                field,
                format!("joint numbers are 1-based and must be in [1, {n}], got {k}"),
            ));
        }
        if std::mem::replace(&mut seen[k - 1], true) {
            return Err(SpecError::field(
                field,
                format!("joint {k} is listed twice"),
            ));
        }
    }
    let mut out: Vec<usize> = list.iter().map(|k| k - 1).collect();
    out.sort_unstable();
    Ok(out)
}

/// The task's default settings with the `[estimator]` table's values on top.
fn settings(
    task: TaskKind,
    entry: Option<&EstimatorEntry>,
) -> Result<EstimatorSettings, SpecError> {
    let mut s = EstimatorSettings::for_task(task);
    if let Some(e) = entry {
        s.grid = e.grid.unwrap_or(s.grid);
        s.orientations = e.orientations.unwrap_or(s.orientations);
        s.orientation_seed = e.orientation_seed.unwrap_or(s.orientation_seed);
    }
    check_settings(&s, "estimator.")?;
    Ok(s)
}

/// Checks estimator settings against their ranges; `prefix` goes before the
/// field name in the error (`estimator.` for a robot file, `--` for flags).
/// The check is the estimator's own ([`EstimatorSettings::validate`]); only
/// the message is a file's: it names the field as written and says what the
/// number means.
pub fn check_settings(settings: &EstimatorSettings, prefix: &str) -> Result<(), SpecError> {
    match settings.validate() {
        Ok(()) => Ok(()),
        Err(SettingsRangeError::Grid(g)) => {
            let (lo, hi) = GRID_RANGE;
            Err(SpecError::field(
                format!("{prefix}grid"),
                format!("must be a finite number in [{lo}, {hi}] (cell side as a fraction of the reach), got {g}"),
            ))
        }
        Err(SettingsRangeError::Orientations(o)) => {
            let (lo, hi) = ORIENTATION_RANGE;
            Err(SpecError::field(
                format!("{prefix}orientations"),
                format!("must be an integer in [{lo}, {hi}] (samples per cell), got {o}"),
            ))
        }
        // Files cannot set it (the GA does, `ga.shift_grid`); the message
        // is the estimator's.
        Err(e @ SettingsRangeError::GridShift(_)) => Err(SpecError::field(
            format!("{prefix}grid_shift"),
            e.to_string().trim_start_matches("grid_shift: ").to_string(),
        )),
    }
}
