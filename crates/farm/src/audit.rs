//! Results are not taken on faith: they are audited. A worker session's
//! first [`PROBATION`] results and every [`AUDIT_EVERY`]-th after them (the
//! sampling rule, [`is_audited`]) are recomputed on the coordinator exactly
//! as a worker computes them (`evaluation.rs`) and compared bit for bit
//! before they are used; a mismatch quarantines the session (its stream is
//! closed, its results of the batch are thrown away and evaluated again
//! elsewhere). Honest workers give identical bits, so an audit never
//! changes a result.
//!
//! A recomputation costs the coordinator what the task cost the worker, and
//! a liar chooses both the tasks (heavy `Evaluate` calls) and the answers
//! (garbage, so every one is rechecked). Rechecks therefore have a bound of
//! their own: at most [`RECHECK_MAX_RUNNING`] run at once in the process,
//! those of jobs and those of `Evaluate` calls alike; the others wait for a
//! permit without a thread (an `Evaluate` call waits on the runtime, still
//! holding its call slot, so [`crate::EVALUATE_MAX_WAITING`] bounds the
//! waiting ones too).

use crate::convert::evaluation_of;
use crate::dispatch::{Delivery, Dispatcher};
use crate::evaluation::evaluate_task;
use crate::proto;
use ftw_designer::Evaluation;
use std::future::Future;
use std::sync::Arc;
use std::task::{Context, Poll, Wake};
use tokio::sync::Semaphore;

/// Results a new worker session must have audited before its results are
/// only sampled: every one of its first [`PROBATION`] results.
pub const PROBATION: u64 = 4;
/// After probation, every [`AUDIT_EVERY`]-th result of a worker session is
/// audited (2%).
pub const AUDIT_EVERY: u64 = 50;

/// Most rechecks computing at once in a coordinator process (two cores'
/// worth, however many answers wait to be checked).
pub const RECHECK_MAX_RUNNING: usize = 2;

/// The permits of the running rechecks.
static RECHECKS: Semaphore = Semaphore::const_new(RECHECK_MAX_RUNNING);

/// True when the delivery is to be audited before its answer is used: its
/// session's first [`PROBATION`] results and every [`AUDIT_EVERY`]-th.
pub(crate) fn is_audited(delivery: &Delivery) -> bool {
    let n = delivery.accepted;
    // `checked_rem`, not `is_multiple_of`: that needs Rust 1.87, FTW 1.85.
    n <= PROBATION || n.checked_rem(AUDIT_EVERY) == Some(0)
}

/// The evaluation of `robot` under `settings`, as a worker computes it.
fn recompute(robot: &proto::Robot, settings: proto::EstimatorSettings) -> Evaluation {
    let task = proto::Task {
        task_id: 0,
        job_id: String::new(),
        generation: 0,
        robot: Some(robot.clone()),
        settings: Some(settings),
    };
    evaluation_of(evaluate_task(&task))
}

/// True when two evaluations are the same to the last bit.
fn same_bits(a: &Evaluation, b: &Evaluation) -> bool {
    match (a, b) {
        (Ok(x), Ok(y)) => {
            x.s_f.to_bits() == y.s_f.to_bits()
                && x.s_0max.to_bits() == y.s_0max.to_bits()
                && x.ratio.to_bits() == y.ratio.to_bits()
        }
        (Err(x), Err(y)) => x == y,
        _ => false,
    }
}

/// Wakes the thread that waits in [`block_on`].
struct Unpark(std::thread::Thread);

impl Wake for Unpark {
    fn wake(self: Arc<Self>) {
        self.0.unpark();
    }
}

/// Runs `future` to its end on this thread (a job thread, outside any
/// runtime), parked while it is pending.
fn block_on<F: Future>(future: F) -> F::Output {
    let mut future = std::pin::pin!(future);
    let waker = Arc::new(Unpark(std::thread::current())).into();
    let mut cx = Context::from_waker(&waker);
    loop {
        if let Poll::Ready(v) = future.as_mut().poll(&mut cx) {
            return v;
        }
        // A spurious unpark only polls again.
        std::thread::park();
    }
}

/// Audits a delivery if the sampling rule picks it, waiting (blocking this
/// thread) for a recheck permit; on a mismatch quarantines its worker and
/// returns false (the answer must not be used).
pub(crate) fn accept(
    dispatcher: &Dispatcher,
    delivery: &Delivery,
    robot: &proto::Robot,
    settings: proto::EstimatorSettings,
) -> bool {
    if !is_audited(delivery) {
        return true;
    }
    // The semaphore is never closed.
    let _permit = block_on(RECHECKS.acquire()).ok();
    check(dispatcher, delivery, robot, settings)
}

/// [`accept`] from async code: the permit is awaited on the runtime and the
/// recomputation runs on a blocking thread.
pub(crate) async fn accept_async(
    dispatcher: Arc<Dispatcher>,
    delivery: Delivery,
    robot: proto::Robot,
    settings: proto::EstimatorSettings,
) -> Result<(bool, Delivery), tokio::task::JoinError> {
    if !is_audited(&delivery) {
        return Ok((true, delivery));
    }
    let permit = RECHECKS.acquire().await.ok();
    tokio::task::spawn_blocking(move || {
        let _permit = permit;
        let fine = check(&dispatcher, &delivery, &robot, settings);
        (fine, delivery)
    })
    .await
}

/// Recomputes the delivery's answer and compares; quarantines on a mismatch.
fn check(
    dispatcher: &Dispatcher,
    delivery: &Delivery,
    robot: &proto::Robot,
    settings: proto::EstimatorSettings,
) -> bool {
    let truth = recompute(robot, settings);
    if same_bits(&truth, &delivery.evaluation) {
        return true;
    }
    metrics::counter!("ftw_workers_quarantined_total").increment(1);
    dispatcher.quarantine(
        delivery.worker,
        &format!(
            "its answer {:?} differs from the coordinator's audit {:?}",
            delivery.evaluation, truth
        ),
    );
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probation_then_a_two_percent_sample_is_audited() {
        let marks: Vec<bool> = (1..=200)
            .map(|accepted| {
                is_audited(&Delivery {
                    tag: 0,
                    evaluation: Err(ftw_designer::EvalError::Estimate(String::new())),
                    worker: 1,
                    accepted,
                })
            })
            .collect();
        assert!(marks[..PROBATION as usize].iter().all(|&v| v), "probation");
        let sampled = marks[PROBATION as usize..].iter().filter(|&&v| v).count();
        assert_eq!(sampled, 4, "every 50th of results 5..=200");
    }
}
