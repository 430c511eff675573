//! The `Evaluate` call: one robot's sizes from the workers, awaited on the
//! runtime (no thread per waiting call), with at most
//! [`EVALUATE_MAX_WAITING`] calls waiting at once, and withdrawn from the
//! workers when the call ends without its answer: the server drops the call
//! at the client's deadline (`grpc-timeout`) or when the client goes away,
//! and the drop takes the task back from the queue, or from the worker that
//! holds it (who is told to drop it).

use crate::audit;
use crate::convert::{robot_to_proto, settings_to_proto};
use crate::dispatch::{Dispatcher, TaskSpec};
use ftw_designer::Evaluation;
use ftw_workspace::{EstimatorSettings, Robot};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tonic::Status;

/// Most `Evaluate` calls waiting at once; more answer `RESOURCE_EXHAUSTED`.
pub const EVALUATE_MAX_WAITING: usize = 256;
/// Longest wait of one `Evaluate` call, whatever the client's deadline.
pub const EVALUATE_MAX_WAIT: Duration = Duration::from_secs(600);

/// The permits of the waiting calls, one per call.
pub(crate) struct EvaluateSlots(Arc<tokio::sync::Semaphore>);

impl EvaluateSlots {
    /// [`EVALUATE_MAX_WAITING`] permits.
    pub(crate) fn new() -> EvaluateSlots {
        EvaluateSlots(Arc::new(tokio::sync::Semaphore::new(EVALUATE_MAX_WAITING)))
    }
}

/// Takes the call's task back from the dispatcher when the call ends.
struct Withdraw {
    dispatcher: Arc<Dispatcher>,
    id: String,
}

impl Drop for Withdraw {
    fn drop(&mut self) {
        let withdrawn = self.dispatcher.cancel_job(&self.id);
        if withdrawn > 0 {
            tracing::info!(call = %self.id, "Evaluate abandoned: its task withdrawn");
        }
    }
}

/// The evaluation of `robot` under `settings` on the workers.
pub(crate) async fn evaluate_call(
    dispatcher: &Arc<Dispatcher>,
    slots: &EvaluateSlots,
    robot: &Robot,
    settings: &EstimatorSettings,
) -> Result<Evaluation, Status> {
    let _slot = slots.0.clone().try_acquire_owned().map_err(|_| {
        Status::resource_exhausted(format!(
            "Evaluate: {EVALUATE_MAX_WAITING} calls are waiting already; retry later"
        ))
    })?;
    static NEXT: AtomicU64 = AtomicU64::new(1);
    let id = format!("evaluate-{}", NEXT.fetch_add(1, Ordering::Relaxed));
    let _withdraw = Withdraw {
        dispatcher: dispatcher.clone(),
        id: id.clone(),
    };
    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
    let wire_robot = robot_to_proto(robot);
    let wire_settings = settings_to_proto(settings);
    dispatcher.submit(
        &id,
        0,
        wire_settings,
        vec![TaskSpec {
            tag: 0,
            robot: wire_robot.clone(),
        }],
        tx,
    );
    match tokio::time::timeout(EVALUATE_MAX_WAIT, rx.recv()).await {
        Ok(Some(d)) => {
            let (verdict, d) =
                audit::accept_async(dispatcher.clone(), d, wire_robot, wire_settings)
                    .await
                    .map_err(|e| Status::internal(e.to_string()))?;
            let checked = (verdict != audit::Verdict::Lie).then_some(d.evaluation);
            checked.ok_or_else(|| {
                Status::unavailable(
                    "Evaluate: the worker's answer failed the coordinator's check (the worker is \
                     quarantined); call again",
                )
            })
        }
        Ok(None) => Err(Status::unavailable(
            "Evaluate: the task was withdrawn (the coordinator is shutting down)",
        )),
        Err(_) => Err(Status::deadline_exceeded(format!(
            "no worker answered within {} s (are workers connected?)",
            EVALUATE_MAX_WAIT.as_secs()
        ))),
    }
}
