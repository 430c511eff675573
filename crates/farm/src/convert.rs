//! Conversions between the estimator's types and their wire form. Every
//! `f64` crosses the wire as its exact bits, so a worker rebuilds the very
//! robot the coordinator decoded.

use crate::job_state::JobState;
use crate::proto;
use ftw_designer::{EvalError, Evaluation, FitnessRecord};
use ftw_kinematics::{DhJoint, DhRobot, TaskKind};
use ftw_workspace::{Arc, EstimatorSettings, Robot, RobotError, SettingsRangeError};
use thiserror::Error;

/// Why a wire robot or wire settings are not valid estimator input; every
/// message names the offending field. A worker sends it back to the
/// coordinator as the task's estimate error, so its text is part of the
/// wire behaviour.
#[derive(Debug, Clone, PartialEq, Error)]
pub(crate) enum WireError {
    /// A message field that must be present is not.
    #[error("task.{0}: missing")]
    Missing(&'static str),
    /// `robot.task` is not a task kind.
    #[error("robot.task: must be one of 1..=4 (a task kind), got {0}")]
    TaskKind(i32),
    /// A joint limit starts outside `[0, 2 pi)`.
    #[error("robot.joints[{joint}].limit_start: must be in [0, 2 pi), got {value}")]
    LimitStart {
        /// The 0-based joint index.
        joint: usize,
        /// The value sent.
        value: f64,
    },
    /// A joint limit's width is outside `[0, 2 pi]`.
    #[error("robot.joints[{joint}].limit_width: must be in [0, 2 pi], got {value}")]
    LimitWidth {
        /// The 0-based joint index.
        joint: usize,
        /// The value sent.
        value: f64,
    },
    /// The joints and limits do not make a robot.
    #[error("robot: {0}")]
    Robot(RobotError),
    /// More orientations than this machine can count.
    #[error("settings.orientations: too large: {0}")]
    Orientations(u64),
    /// The settings are out of range.
    #[error("settings: {0}")]
    Settings(SettingsRangeError),
}

/// A worker's outcome as the submitter's evaluation.
pub(crate) fn evaluation_of(outcome: proto::task_result::Outcome) -> Evaluation {
    match outcome {
        proto::task_result::Outcome::Sizes(z) => Ok(FitnessRecord {
            s_f: z.s_f,
            s_0max: z.s_0max,
            ratio: z.ratio,
        }),
        proto::task_result::Outcome::EstimateError(e) => Err(EvalError::Estimate(e)),
    }
}

/// The wire form of a job state.
pub(crate) fn job_state_to_proto(state: JobState) -> proto::JobState {
    match state {
        JobState::Queued => proto::JobState::Queued,
        JobState::Running => proto::JobState::Running,
        JobState::Succeeded => proto::JobState::Succeeded,
        JobState::Failed => proto::JobState::Failed,
        JobState::Cancelled => proto::JobState::Cancelled,
    }
}

/// The job state of its wire form (`None` for an unknown or unset value).
pub(crate) fn job_state_from_proto(value: i32) -> Option<JobState> {
    match proto::JobState::try_from(value).ok()? {
        proto::JobState::Queued => Some(JobState::Queued),
        proto::JobState::Running => Some(JobState::Running),
        proto::JobState::Succeeded => Some(JobState::Succeeded),
        proto::JobState::Failed => Some(JobState::Failed),
        proto::JobState::Cancelled => Some(JobState::Cancelled),
        proto::JobState::Unspecified => None,
    }
}

/// The wire form of a task kind.
pub(crate) fn task_to_proto(task: TaskKind) -> proto::TaskKind {
    match task {
        TaskKind::PlanarPosition => proto::TaskKind::PlanarPosition,
        TaskKind::PlanarPose => proto::TaskKind::PlanarPose,
        TaskKind::SpatialPosition => proto::TaskKind::SpatialPosition,
        TaskKind::SpatialPose => proto::TaskKind::SpatialPose,
    }
}

/// The task kind of its wire form (`None` for an unknown or unset value).
pub(crate) fn task_from_proto(value: i32) -> Option<TaskKind> {
    match proto::TaskKind::try_from(value).ok()? {
        proto::TaskKind::PlanarPosition => Some(TaskKind::PlanarPosition),
        proto::TaskKind::PlanarPose => Some(TaskKind::PlanarPose),
        proto::TaskKind::SpatialPosition => Some(TaskKind::SpatialPosition),
        proto::TaskKind::SpatialPose => Some(TaskKind::SpatialPose),
        proto::TaskKind::Unspecified => None,
    }
}

/// The wire form of a robot.
pub fn robot_to_proto(robot: &Robot) -> proto::Robot {
    let joints = robot
        .kinematics()
        .joints()
        .iter()
        .zip(robot.limits())
        .map(|(j, a)| proto::Joint {
            alpha: j.alpha,
            l: j.l,
            d: j.d,
            limit_start: a.start(),
            limit_width: a.width(),
        })
        .collect();
    proto::Robot {
        task: task_to_proto(robot.task()) as i32,
        joints,
        failure_prone: robot.failure_prone().iter().map(|&i| i as u32).collect(),
    }
}

/// The robot of its wire form; the error names the offending field.
pub(crate) fn robot_from_proto(robot: &proto::Robot) -> Result<Robot, WireError> {
    let task = task_from_proto(robot.task).ok_or(WireError::TaskKind(robot.task))?;
    let mut dh = Vec::with_capacity(robot.joints.len());
    let mut limits = Vec::with_capacity(robot.joints.len());
    for (i, j) in robot.joints.iter().enumerate() {
        let (s, w) = (j.limit_start, j.limit_width);
        if !(s.is_finite() && (0.0..std::f64::consts::TAU).contains(&s)) {
            return Err(WireError::LimitStart { joint: i, value: s });
        }
        if !(w.is_finite() && (0.0..=std::f64::consts::TAU).contains(&w)) {
            return Err(WireError::LimitWidth { joint: i, value: w });
        }
        dh.push(DhJoint {
            alpha: j.alpha,
            l: j.l,
            d: j.d,
        });
        limits.push(Arc::from_start_width(s, w));
    }
    let failure_prone = robot.failure_prone.iter().map(|&i| i as usize).collect();
    Robot::new(DhRobot::new(dh), task, limits, failure_prone).map_err(WireError::Robot)
}

/// The wire form of estimator settings.
pub fn settings_to_proto(s: &EstimatorSettings) -> proto::EstimatorSettings {
    proto::EstimatorSettings {
        grid: s.grid,
        orientations: s.orientations as u64,
        orientation_seed: s.orientation_seed,
        grid_shift_r: s.grid_shift[0],
        grid_shift_z: s.grid_shift[1],
    }
}

/// Estimator settings of their wire form, validated (the error names the field).
pub(crate) fn settings_from_proto(
    s: &proto::EstimatorSettings,
) -> Result<EstimatorSettings, WireError> {
    let settings = EstimatorSettings {
        grid: s.grid,
        orientations: usize::try_from(s.orientations)
            .map_err(|_| WireError::Orientations(s.orientations))?,
        orientation_seed: s.orientation_seed,
        grid_shift: [s.grid_shift_r, s.grid_shift_z],
    };
    settings.validate().map_err(WireError::Settings)?;
    Ok(settings)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn a_robot_survives_the_wire_bit_for_bit() {
        let dh = DhRobot::new(vec![
            DhJoint {
                alpha: 85f64.to_radians(),
                l: 0.5,
                d: -0.29,
            },
            DhJoint {
                alpha: -53f64.to_radians(),
                l: 0.48,
                d: 0.0,
            },
            DhJoint {
                alpha: -89f64.to_radians(),
                l: 0.76,
                d: 0.05,
            },
            DhJoint {
                alpha: 68f64.to_radians(),
                l: 0.95,
                d: 1.0,
            },
        ]);
        let limits = vec![
            Arc::new(-2.5, 2.5),
            Arc::new(-4.08, 0.17),
            Arc::FULL,
            Arc::new(0.3, 0.3),
        ];
        let robot = Robot::new(dh, TaskKind::SpatialPosition, limits, vec![1, 2]).unwrap();
        let back = robot_from_proto(&robot_to_proto(&robot)).unwrap();
        assert_eq!(back, robot);
        for (a, b) in back.limits().iter().zip(robot.limits()) {
            assert_eq!(a.start().to_bits(), b.start().to_bits());
            assert_eq!(a.width().to_bits(), b.width().to_bits());
        }
    }

    #[test]
    fn bad_wire_robots_name_the_field() {
        let mut r = proto::Robot {
            task: 0,
            joints: vec![],
            failure_prone: vec![],
        };
        assert!(robot_from_proto(&r)
            .unwrap_err()
            .to_string()
            .starts_with("robot.task"));
        r.task = proto::TaskKind::PlanarPosition as i32;
        r.joints = vec![
            proto::Joint {
                alpha: 0.0,
                l: 1.0,
                d: 0.0,
                limit_start: 0.0,
                limit_width: 7.0
            };
            3
        ];
        assert!(robot_from_proto(&r)
            .unwrap_err()
            .to_string()
            .starts_with("robot.joints[0].limit_width"));
        r.joints[0].limit_width = PI;
        r.joints[1].limit_width = PI;
        r.joints[2].limit_width = PI;
        assert!(robot_from_proto(&r).is_ok());
        r.failure_prone = vec![7];
        assert!(robot_from_proto(&r)
            .unwrap_err()
            .to_string()
            .contains("failure_prone"));
    }
}
