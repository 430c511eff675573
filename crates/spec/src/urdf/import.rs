//! A URDF serial chain to a robot: the rows read exactly when the URDF is
//! in DH form, by the common-normal construction (`dh.rs`) otherwise.

use super::chain::{read_chain, Chain, Step, StepKind};
use super::dh::{base_frame, next_frame, residual, row_between, tool_row, Frame, Line, Row, EPS};
use crate::error::SpecError;
use crate::file::{JointEntry, RobotFile};
use crate::validate::{RobotSpec, D_RANGE, L_RANGE, MAX_JOINTS};
use crate::write::{degrees, limits_degrees};
use crate::Convention;
use ftw_kinematics::{DhJoint, DhRobot, TaskKind};
use ftw_workspace::{Arc, EstimatorSettings, Robot};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::f64::consts::TAU;
use std::path::Path;

/// A robot read from a URDF.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfRobot {
    /// The estimator input: standard DH rows, limit arcs in the model's
    /// angles, every joint failure-prone, the task's default settings, and
    /// in `base` the URDF base frame from DH frame 0 (URDF forward
    /// kinematics = `base *` the rows' at `q + offsets`).
    pub spec: RobotSpec,
    /// The same table as a robot file (degrees, `offset`, limits in the
    /// URDF's joint angles), for writing it as TOML.
    pub file: RobotFile,
    /// Per joint, radians: the model's angle is the URDF's plus this.
    pub offsets: Vec<f64>,
    /// The URDF's names of the revolute and continuous joints, base first.
    pub joints: Vec<String>,
}

/// True for a URDF: a `.urdf` name, or text that starts with `<` and has a
/// `<robot` element.
pub fn is_urdf(path: &Path, text: &str) -> bool {
    let ext = path.extension().and_then(|e| e.to_str());
    if ext.is_some_and(|e| e.eq_ignore_ascii_case("urdf")) {
        return true;
    }
    let body = text.trim_start_matches('\u{feff}').trim_start();
    body.starts_with('<') && body.contains("<robot")
}

/// Reads the URDF at `path` for a `task` (URDF names none); errors start
/// with the path.
pub fn load_urdf(path: &Path, task: TaskKind) -> Result<UrdfRobot, SpecError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| SpecError::Read {
        file: name.clone(),
        reason: e.to_string(),
    })?;
    from_urdf(&text, task).map_err(|e| e.in_file(&name))
}

/// Reads URDF text as a robot for `task` (see the module docs of
/// [`crate::urdf`]). Errors name the joint or link.
pub fn from_urdf(text: &str, task: TaskKind) -> Result<UrdfRobot, SpecError> {
    let chain = read_chain(text)?;
    let moving: Vec<&Step> = chain
        .steps
        .iter()
        .filter(|s| s.kind != StepKind::Fixed)
        .collect();
    let n = moving.len();
    let min = task.dimension() + 1;
    if n < min || n > MAX_JOINTS {
        return Err(SpecError::field(
            "urdf",
            format!(
                "a {task} robot needs {min} to {MAX_JOINTS} revolute or continuous joints (task dimension {} plus at least one degree of redundancy), the chain from \"{}\" has {n}",
                task.dimension(),
                chain.root
            ),
        ));
    }
    let (rows, offsets, base) = match exact_dh(&chain, task) {
        Some(exact) => exact,
        None => fitted(&chain, task)?,
    };
    for (row, step) in rows.iter().zip(&moving) {
        for (what, v, (lo, hi)) in [("l", row.l, L_RANGE), ("d", row.d, D_RANGE)] {
            if !(lo..=hi).contains(&v) {
                return Err(SpecError::field(
                    format!("joint \"{}\"", step.name),
                    format!("its DH row has {what} = {v} m, outside [{lo}, {hi}] m (axes nearly parallel but apart?)"),
                ));
            }
        }
    }
    let own: Vec<Arc> = moving.iter().map(|s| own_arc(s)).collect();
    let limits: Vec<Arc> = own
        .iter()
        .zip(&offsets)
        .map(|(a, &shift)| {
            if shift != 0.0 && !a.is_full() {
                Arc::from_start_width(a.start() + shift, a.width())
            } else {
                *a
            }
        })
        .collect();
    let kinematics = DhRobot::new(rows.clone());
    if kinematics.reach() <= 0.0 {
        return Err(SpecError::field(
            "urdf",
            "the reach sum_i sqrt(l_i^2 + d_i^2) is 0: every axis passes through one point and the tool is there",
        ));
    }
    let robot = Robot::new(kinematics, task, limits, Robot::all_joints(n))
        .map_err(|e| SpecError::field("urdf", e.to_string()))?;
    let planar = task.is_planar();
    let file = RobotFile {
        name: chain.name.clone(),
        description: None,
        task: task.name().to_string(),
        convention: None,
        failure_prone: None,
        joint: rows
            .iter()
            .zip(&offsets)
            .zip(&own)
            .map(|((r, &off), &arc)| JointEntry {
                alpha: (!planar).then(|| degrees(r.alpha)),
                l: r.l,
                d: (!planar).then_some(r.d),
                offset: (off != 0.0).then(|| degrees(off)),
                limits: limits_degrees(arc),
            })
            .collect(),
        estimator: None,
    };
    Ok(UrdfRobot {
        spec: RobotSpec {
            name: chain.name.clone(),
            description: None,
            robot,
            settings: EstimatorSettings::for_task(task),
            convention: Convention::Standard,
            base,
        },
        file,
        offsets,
        joints: moving.iter().map(|s| s.name.clone()).collect(),
    })
}

/// The limit arc of a joint in its own (URDF) angle: `[lower, upper]`, the
/// full circle for a continuous joint or a range of `2 pi` or more.
fn own_arc(step: &Step) -> Arc {
    match step.limit {
        Some((lo, hi)) if hi - lo < TAU => Arc::new(lo, hi),
        _ => Arc::FULL,
    }
}

/// `origin` as a rigid motion: `Trans(xyz) Rz(yaw) Ry(pitch) Rx(roll)`.
fn origin(step: &Step) -> Isometry3<f64> {
    let [x, y, z] = step.xyz;
    let [r, p, w] = step.rpy;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, w),
    )
}

/// The rows, offsets and base read directly when the URDF is in DH form,
/// as `to_urdf` and `to_urdf_spec` write it: every axis `0 0 1`; each
/// joint's origin either holds the previous row (`xyz = (l, 0, d)`, `rpy =
/// (alpha, 0, 0)`; for joint 1 any base), or, after one fixed joint that
/// holds it, is `xyz = 0`, `rpy = (0, 0, offset)`: a turn of the joint's
/// frame, `Rz(offset) Rz(q) = Rz(q + offset)`, so the model's angle is the
/// URDF's plus `offset`; at most one fixed joint after the last joint (the
/// tool). Read exactly, so a robot exported and read back has the same rows
/// and limit arcs to the bit. Planar tasks also need `alpha = d = 0` and
/// `l >= 0`.
#[allow(clippy::type_complexity)]
fn exact_dh(chain: &Chain, task: TaskKind) -> Option<(Vec<DhJoint>, Vec<f64>, Isometry3<f64>)> {
    let dh_form = |s: &Step| s.xyz[1] == 0.0 && s.rpy[1] == 0.0 && s.rpy[2] == 0.0;
    let row = |s: &Step| DhJoint {
        alpha: s.rpy[0],
        l: s.xyz[0],
        d: s.xyz[2],
    };
    let mut rows = Vec::new();
    let mut offsets = Vec::new();
    let mut base = None;
    let mut mount: Option<&Step> = None;
    for s in &chain.steps {
        if s.kind == StepKind::Fixed {
            if mount.is_some() {
                return None;
            }
            mount = Some(s);
            continue;
        }
        if s.axis != [0.0, 0.0, 1.0] {
            return None;
        }
        // Where the previous row (or the base) is, and this joint's offset.
        let (holder, offset) = match mount.take() {
            Some(m) if s.xyz == [0.0; 3] && s.rpy[0] == 0.0 && s.rpy[1] == 0.0 => (m, s.rpy[2]),
            Some(_) => return None,
            None => (s, 0.0),
        };
        if base.is_none() {
            base = Some(origin(holder));
        } else if dh_form(holder) {
            rows.push(row(holder));
        } else {
            return None;
        }
        offsets.push(offset);
    }
    match mount {
        Some(tool) if dh_form(tool) => rows.push(row(tool)),
        Some(_) => return None,
        None => rows.push(DhJoint {
            alpha: 0.0,
            l: 0.0,
            d: 0.0,
        }),
    }
    // The planar estimator takes l >= 0 (a robot file's negative planar
    // length is turned around by validation; the construction gives l >= 0).
    if task.is_planar()
        && rows
            .iter()
            .any(|r| r.alpha != 0.0 || r.d != 0.0 || r.l < 0.0)
    {
        return None;
    }
    Some((rows, offsets, base?))
}

/// The rows by the common-normal construction, with the offsets and the
/// base; errors for what the task cannot take.
#[allow(clippy::type_complexity)]
fn fitted(
    chain: &Chain,
    task: TaskKind,
) -> Result<(Vec<DhJoint>, Vec<f64>, Isometry3<f64>), SpecError> {
    let mut at = Isometry3::identity();
    let mut lines = Vec::new();
    let mut names = Vec::new();
    for s in &chain.steps {
        at *= origin(s);
        if s.kind == StepKind::Fixed {
            continue;
        }
        let axis = Vector3::from(s.axis);
        if axis.norm() < EPS {
            return Err(SpecError::field(
                format!("joint \"{}\"", s.name),
                "axis xyz is the zero vector",
            ));
        }
        lines.push(Line {
            p: at.translation.vector,
            u: at.rotation * axis.normalize(),
        });
        names.push(s.name.as_str());
    }
    let tool = at;
    let tool_link = chain.steps.last().map_or("", |s| s.child.as_str());
    if task.is_planar() {
        for (line, name) in lines.iter().zip(&names).skip(1) {
            if line.u.cross(&lines[0].u).norm() >= EPS || line.u.dot(&lines[0].u) < 0.0 {
                return Err(SpecError::field(
                    format!("joint \"{name}\""),
                    format!(
                        "a {task} robot's axes are all parallel and turn the same way; this axis is not parallel to joint \"{}\"'s, in the same sense",
                        names[0]
                    ),
                ));
            }
        }
    }
    let mut frames: Vec<Frame> = vec![base_frame(&lines[0])];
    let mut rows: Vec<Row> = Vec::new();
    for i in 1..lines.len() {
        let next = next_frame(&frames[i - 1], &lines[i - 1], &lines[i]);
        let row = row_between(&frames[i - 1], &next);
        debug_assert!(residual(&frames[i - 1], &next, &row) < 1e-9);
        rows.push(row);
        frames.push(next);
    }
    let prev = frames[frames.len() - 1];
    let (point, frame) = tool_row(&prev, &tool);
    let not_dh = || {
        SpecError::field(
            format!("link \"{tool_link}\""),
            format!(
                "the tool frame after joint \"{}\" is not a DH frame n, and a {task} task measures its orientation: its x axis must be perpendicular to that joint's axis and point along the normal from it to the tool point{}",
                names[names.len() - 1],
                if task.is_planar() {
                    ", with z along the axes and the tool point not behind the axis"
                } else {
                    ""
                }
            ),
        )
    };
    // Position tasks measure the tool point only: its orientation is kept
    // where a DH row can hold it (spatial) and dropped otherwise.
    let last = match task {
        TaskKind::PlanarPosition => point,
        TaskKind::SpatialPosition => frame.unwrap_or(point),
        TaskKind::SpatialPose => frame.ok_or_else(not_dh)?,
        TaskKind::PlanarPose => frame
            .filter(|r| r.alpha.abs() < EPS && r.l >= 0.0)
            .ok_or_else(not_dh)?,
    };
    rows.push(last);
    let planar = task.is_planar();
    let dh = rows
        .iter()
        .map(|r| DhJoint {
            alpha: if planar { 0.0 } else { r.alpha },
            l: r.l,
            d: if planar { 0.0 } else { r.d },
        })
        .collect();
    let offsets = rows.iter().map(|r| r.offset).collect();
    Ok((dh, offsets, frames[0].isometry()))
}
