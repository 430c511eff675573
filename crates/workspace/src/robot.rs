//! A robot as the estimator sees it: kinematics, task, artificial limits and
//! the joints that may fail.

use crate::arc::Arc;
use ftw_kinematics::{DhRobot, TaskKind};
use thiserror::Error;

/// A serial robot with artificial joint limits and a failure-prone set: the
/// input of every workspace computation.
///
/// Built through [`Robot::new`], which checks the invariants the estimator relies
/// on; joint indices are 0-based here (joint 1 of DESIGN.md is index 0).
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    kinematics: DhRobot,
    task: TaskKind,
    limits: Vec<Arc>,
    failure_prone: Vec<usize>,
}

/// Why a robot is not a valid estimator input. Every message names the field and
/// the allowed range.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RobotError {
    /// Fewer joints than the task dimension plus one.
    #[error("joint: a {task} robot needs at least {min} joints (task dimension {m} plus at least one degree of redundancy), got {got}")]
    TooFewJoints {
        /// The task kind.
        task: TaskKind,
        /// Task dimension `m`.
        m: usize,
        /// `m + 1`.
        min: usize,
        /// Joints given.
        got: usize,
    },
    /// `limits` does not have one arc per joint.
    #[error("limits: one limit arc per joint expected ({joints}), got {got}")]
    LimitCount {
        /// Joints of the robot.
        joints: usize,
        /// Limit arcs given.
        got: usize,
    },
    /// A failure-prone joint index out of range or repeated.
    #[error("failure_prone: joint {joint} is not in 1..={joints} or is listed twice")]
    FailureProne {
        /// The offending 1-based joint number.
        joint: usize,
        /// Joints of the robot.
        joints: usize,
    },
    /// A planar task with a twist or an offset.
    #[error("joint[{joint}]: a {task} robot must have alpha = 0 and d = 0")]
    NotPlanar {
        /// 1-based joint number.
        joint: usize,
        /// The task kind.
        task: TaskKind,
    },
    /// A DH parameter that is not a finite number.
    #[error("joint[{joint}].{field}: must be a finite number, got {value}")]
    NotFinite {
        /// 1-based joint number.
        joint: usize,
        /// `alpha`, `l` or `d`.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// A robot that cannot move its end effector (all lengths zero).
    #[error("joint: the reach sum_i sqrt(l_i^2 + d_i^2) must be positive, got {reach}")]
    ZeroReach {
        /// The reach.
        reach: f64,
    },
}

impl Robot {
    /// A robot from its parts. `failure_prone` holds 0-based joint indices; use
    /// [`Robot::all_joints`] for the default "every joint may fail".
    pub fn new(
        kinematics: DhRobot,
        task: TaskKind,
        limits: Vec<Arc>,
        failure_prone: Vec<usize>,
    ) -> Result<Robot, RobotError> {
        let n = kinematics.dof();
        let m = task.dimension();
        if n < m + 1 {
            return Err(RobotError::TooFewJoints {
                task,
                m,
                min: m + 1,
                got: n,
            });
        }
        if limits.len() != n {
            return Err(RobotError::LimitCount {
                joints: n,
                got: limits.len(),
            });
        }
        for (i, j) in kinematics.joints().iter().enumerate() {
            for (field, value) in [("alpha", j.alpha), ("l", j.l), ("d", j.d)] {
                if !value.is_finite() {
                    return Err(RobotError::NotFinite {
                        joint: i + 1,
                        field,
                        value,
                    });
                }
            }
            if task.is_planar() && (j.alpha != 0.0 || j.d != 0.0) {
                return Err(RobotError::NotPlanar { joint: i + 1, task });
            }
        }
        let mut seen = vec![false; n];
        for &i in &failure_prone {
            if i >= n || seen[i] {
                return Err(RobotError::FailureProne {
                    joint: i + 1,
                    joints: n,
                });
            }
            seen[i] = true;
        }
        let reach = kinematics.reach();
        if reach <= 0.0 {
            return Err(RobotError::ZeroReach { reach });
        }
        let mut failure_prone = failure_prone;
        failure_prone.sort_unstable();
        Ok(Robot {
            kinematics,
            task,
            limits,
            failure_prone,
        })
    }

    /// The arm a [`crate::reduction::Reduction`] leaves: the parts as they
    /// come, already checked on the original robot, whose degree of
    /// redundancy may be 0 or negative here (the estimator handles those
    /// arms apart, [`crate::finite`]).
    pub(crate) fn reduced(
        kinematics: DhRobot,
        task: TaskKind,
        limits: Vec<Arc>,
        failure_prone: Vec<usize>,
    ) -> Robot {
        Robot {
            kinematics,
            task,
            limits,
            failure_prone,
        }
    }

    /// `n - m`, which is negative for a reduced arm with fewer joints than
    /// the task's dimension ([`Robot::reduced`]).
    pub(crate) fn redundancy(&self) -> isize {
        self.dof() as isize - self.task.dimension() as isize
    }

    /// `0..n`: every joint is failure prone (the default of DESIGN.md section 2).
    pub fn all_joints(n: usize) -> Vec<usize> {
        (0..n).collect()
    }

    /// The same robot with every artificial limit removed (the full circle).
    pub fn unrestricted(&self) -> Robot {
        Robot {
            limits: vec![Arc::FULL; self.dof()],
            ..self.clone()
        }
    }

    /// The DH model.
    pub fn kinematics(&self) -> &DhRobot {
        &self.kinematics
    }

    /// The task kind.
    pub fn task(&self) -> TaskKind {
        self.task
    }

    /// Artificial limit arcs `A_i`, one per joint.
    pub fn limits(&self) -> &[Arc] {
        &self.limits
    }

    /// Failure-prone joints (0-based, sorted).
    pub fn failure_prone(&self) -> &[usize] {
        &self.failure_prone
    }

    /// Number of joints `n`.
    pub fn dof(&self) -> usize {
        self.kinematics.dof()
    }

    /// Degree of redundancy `n - m`.
    pub fn degree_of_redundancy(&self) -> usize {
        self.dof() - self.task.dimension()
    }

    /// Reach `R = sum_i sqrt(l_i^2 + d_i^2)`.
    pub fn reach(&self) -> f64 {
        self.kinematics.reach()
    }
}
