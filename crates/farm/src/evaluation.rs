//! The one evaluation of a wire task ([`evaluate_task`]): what a worker
//! runs for every task it is leased, and what the coordinator's audit
//! recomputes (`audit.rs`) to check a worker's answer bit for bit. One
//! function for both, so that an honest worker always agrees.

use crate::convert::{robot_from_proto, settings_from_proto, WireError};
use crate::proto;
use thiserror::Error;

/// Why a task has no sizes; its text goes back to the coordinator as the
/// task's estimate error.
#[derive(Debug, Error)]
enum TaskError {
    /// The task is not valid input.
    #[error(transparent)]
    Wire(#[from] WireError),
    /// The estimator refused the robot (or panicked).
    #[error(transparent)]
    Estimate(#[from] ftw_designer::EvalError),
}

/// Evaluates one task exactly as the embedded designer would.
pub fn evaluate_task(task: &proto::Task) -> proto::task_result::Outcome {
    let robot = task.robot.as_ref().ok_or(WireError::Missing("robot"));
    let settings = task.settings.as_ref().ok_or(WireError::Missing("settings"));
    let outcome = robot
        .and_then(robot_from_proto)
        .map_err(TaskError::from)
        .and_then(|robot| {
            let settings = settings.and_then(settings_from_proto)?;
            Ok(ftw_designer::evaluate_robot(&robot, &settings)?)
        });
    match outcome {
        Ok(r) => proto::task_result::Outcome::Sizes(proto::Sizes {
            s_f: r.s_f,
            s_0max: r.s_0max,
            ratio: r.ratio,
        }),
        Err(e) => proto::task_result::Outcome::EstimateError(e.to_string()),
    }
}
