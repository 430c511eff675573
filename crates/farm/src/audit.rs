//! Results are not taken on faith: they are audited. Every one of a
//! worker session's first [`PROBATION`] results is recomputed on the
//! coordinator exactly as a worker computes it (`evaluation.rs`) and
//! compared bit for bit before it is used; so is each later answer of an
//! `Evaluate` call with probability [`AUDIT_FRACTION`] drawn from a secret
//! random stream (the thread's ChaCha generator, seeded by the operating
//! system: a worker cannot tell which of its answers will be checked). A
//! job's later answers are not sampled as they arrive ([`Sampling::Held`]):
//! the job holds them unconfirmed and its draws at the end of each
//! generation, from the same secret stream, confirm them (below), so an
//! audit on arrival would only repeat a draw's work. A mismatch quarantines the
//! worker's identity (`dispatch/identity.rs`), not only the session, and
//! every answer of that identity that a job has not yet confirmed is thrown
//! away and computed again (`job/confirm.rs`). Honest workers give
//! identical bits, so an audit never changes a result.
//!
//! A job also confirms what it used: at the end of each generation one
//! answer drawn at random from each identity's unconfirmed answers of the
//! job is rechecked ([`recheck`]), a clean one confirming that identity's
//! set, and a job writes its result only when every answer is confirmed
//! and its final sizes are computed here ([`compute_here`]).
//!
//! A recomputation costs the coordinator what the task cost the worker, and
//! a liar chooses both the tasks (heavy `Evaluate` calls) and the answers
//! (garbage, so every one is rechecked). Rechecks therefore have a bound of
//! their own: at most [`RECHECK_MAX_RUNNING`] run at once in the process,
//! those of jobs and those of `Evaluate` calls alike. `Evaluate`'s and the
//! jobs' confirmations run on [`RECHECK_MAX_RUNNING`] recheck threads made
//! once ([`on_recheck_thread`]), the others wait in their queue without a
//! thread (an `Evaluate` call waits on the runtime, still holding its call
//! slot, so [`crate::EVALUATE_MAX_WAITING`] bounds the waiting ones too);
//! a job's own audits of a batch run on its thread under the same permits.

use crate::convert::evaluation_of;
use crate::dispatch::{Delivery, Dispatcher};
use crate::evaluation::evaluate_task;
use crate::proto;
use ftw_designer::Evaluation;
use std::future::Future;
use std::sync::{Arc, OnceLock};
use std::task::{Context, Poll, Wake};
use tokio::sync::Semaphore;

/// Results a new worker session must have audited on arrival before its
/// results are only sampled (`Evaluate`) or held for a job's draws: every
/// one of its first [`PROBATION`] results.
pub const PROBATION: u64 = 4;
/// After probation, each answer of an `Evaluate` call is audited with this
/// probability, drawn in secret (2%). A job's answers are confirmed by its
/// draws instead ([`Sampling::Held`]).
pub const AUDIT_FRACTION: f64 = 0.02;

/// Most rechecks computing at once in a coordinator process (two cores'
/// worth, however many answers wait to be checked).
pub const RECHECK_MAX_RUNNING: usize = 2;

/// The permits of the running rechecks.
static RECHECKS: Semaphore = Semaphore::const_new(RECHECK_MAX_RUNNING);

/// What the audit made of a delivery.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Verdict {
    /// Recomputed here and equal: the answer is confirmed.
    Confirmed,
    /// Not sampled: the answer is used unconfirmed until its job confirms
    /// it (`job/confirm.rs`).
    Unchecked,
    /// Recomputed here and different: the worker's identity is quarantined
    /// and the answer must not be used.
    Lie,
}

/// How the answers of a kind of call are sampled for an audit on arrival.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Sampling {
    /// A job's answers: held unconfirmed until the job's draws at the end
    /// of the generation confirm them (`job/confirm.rs`), so only a
    /// session's first [`PROBATION`] are audited on arrival.
    Held,
    /// `Evaluate` answers, which reach the caller as the worker gave them:
    /// a session's first [`PROBATION`] and each later one with probability
    /// [`AUDIT_FRACTION`].
    Passed,
}

/// True when the delivery is to be audited before its answer is used: its
/// session's first [`PROBATION`] results, and under [`Sampling::Passed`]
/// each later one with probability [`AUDIT_FRACTION`] from a secret stream.
fn is_sampled(delivery: &Delivery, sampling: Sampling) -> bool {
    use rand::Rng;
    delivery.accepted <= PROBATION
        || (sampling == Sampling::Passed && rand::thread_rng().gen_bool(AUDIT_FRACTION))
}

/// The evaluation of `robot` under `settings`, as a worker computes it.
fn recompute(robot: &proto::Robot, settings: proto::EstimatorSettings) -> Evaluation {
    tracing::debug!(
        grid = settings.grid,
        orientations = settings.orientations,
        "recomputing an evaluation on the coordinator"
    );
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

/// Audits a job's delivery if the sampling rule picks it
/// ([`Sampling::Held`]), waiting (blocking this thread) for a recheck
/// permit; on a mismatch quarantines its worker's identity.
pub(crate) fn accept(
    dispatcher: &Dispatcher,
    delivery: &Delivery,
    robot: &proto::Robot,
    settings: proto::EstimatorSettings,
) -> Verdict {
    if !is_sampled(delivery, Sampling::Held) {
        return Verdict::Unchecked;
    }
    // The semaphore is never closed.
    let _permit = block_on(RECHECKS.acquire()).ok();
    check(dispatcher, delivery, robot, settings)
}

/// A recheck whose thread ended before it answered (a bug: the
/// recomputation panicked).
#[derive(Debug, thiserror::Error)]
#[error("the coordinator's recheck of a worker's answer was lost")]
pub(crate) struct RecheckLost;

/// A recheck waiting for a recheck thread.
type RecheckWork = Box<dyn FnOnce() + Send>;

/// The queue of the threads that rechecks of `Evaluate` calls and of jobs'
/// confirmations run on: [`RECHECK_MAX_RUNNING`] plain threads named
/// `ftw-recheck-N`, made at the first recheck, each taking the next recheck
/// from the queue. A recheck waits in the queue, not on a thread of its
/// own, however many are asked for. (Not a rayon pool: a rayon thread
/// waiting in a join of the estimator's own parallel loops may take the
/// next queued recheck, which then waits for a permit its own thread holds.)
/// None when no thread could be made.
fn recheck_queue() -> Option<&'static std::sync::Mutex<std::sync::mpsc::Sender<RecheckWork>>> {
    static QUEUE: OnceLock<Option<std::sync::Mutex<std::sync::mpsc::Sender<RecheckWork>>>> =
        OnceLock::new();
    QUEUE
        .get_or_init(|| {
            let (tx, rx) = std::sync::mpsc::channel::<RecheckWork>();
            let rx = Arc::new(std::sync::Mutex::new(rx));
            let mut made = 0;
            for i in 0..RECHECK_MAX_RUNNING {
                let rx = rx.clone();
                let spawned = std::thread::Builder::new()
                    .name(format!("ftw-recheck-{i}"))
                    .spawn(move || loop {
                        // The lock is held only to take the next one.
                        let next = rx.lock().unwrap_or_else(|p| p.into_inner()).recv();
                        match next {
                            Ok(work) => work(),
                            Err(_) => return,
                        }
                    });
                match spawned {
                    Ok(_) => made += 1,
                    Err(e) => tracing::error!(error = %e, "a recheck thread could not start"),
                }
            }
            (made > 0).then(|| std::sync::Mutex::new(tx))
        })
        .as_ref()
}

/// Runs `work` on a recheck thread, under a recheck permit (a thread of
/// its own when no recheck thread could be made).
pub(crate) fn on_recheck_thread(work: impl FnOnce() + Send + 'static) {
    let work = move || {
        let _permit = block_on(RECHECKS.acquire()).ok();
        // A panic ends this recheck only: its answer channel closes, which
        // the caller reads as a lost recheck.
        if std::panic::catch_unwind(std::panic::AssertUnwindSafe(work)).is_err() {
            tracing::error!("a recheck panicked");
        }
    };
    let work: RecheckWork = Box::new(work);
    let Some(queue) = recheck_queue() else {
        return spawn_alone(work);
    };
    let sent = queue.lock().unwrap_or_else(|p| p.into_inner()).send(work);
    if let Err(std::sync::mpsc::SendError(work)) = sent {
        spawn_alone(work);
    }
}

/// A recheck on a thread of its own (when the recheck threads are gone).
fn spawn_alone(work: RecheckWork) {
    if let Err(e) = std::thread::Builder::new()
        .name("ftw-recheck".into())
        .spawn(work)
    {
        tracing::error!(error = %e, "a recheck could not start");
    }
}

/// The audit of an `Evaluate` call's delivery ([`Sampling::Passed`]), from
/// async code: the recomputation runs on a recheck thread
/// ([`on_recheck_thread`]) while the caller awaits it.
pub(crate) async fn accept_async(
    dispatcher: Arc<Dispatcher>,
    delivery: Delivery,
    robot: proto::Robot,
    settings: proto::EstimatorSettings,
) -> Result<(Verdict, Delivery), RecheckLost> {
    if !is_sampled(&delivery, Sampling::Passed) {
        return Ok((Verdict::Unchecked, delivery));
    }
    let (tx, rx) = tokio::sync::oneshot::channel();
    on_recheck_thread(move || {
        let verdict = check(&dispatcher, &delivery, &robot, settings);
        let _ = tx.send((verdict, delivery));
    });
    rx.await.map_err(|_| RecheckLost)
}

/// Recomputes the delivery's answer and compares; quarantines on a mismatch.
fn check(
    dispatcher: &Dispatcher,
    delivery: &Delivery,
    robot: &proto::Robot,
    settings: proto::EstimatorSettings,
) -> Verdict {
    let truth = recompute(robot, settings);
    if same_bits(&truth, &delivery.evaluation) {
        return Verdict::Confirmed;
    }
    metrics::counter!("ftw_workers_quarantined_total").increment(1);
    // By the identity the delivery carries: its session may have ended.
    dispatcher.quarantine_identity(
        &delivery.identity,
        &format!(
            "its answer {:?} differs from the coordinator's audit {:?}",
            delivery.evaluation, truth
        ),
    );
    Verdict::Lie
}

/// True when `claimed` is what a worker computes for `robot` under
/// `settings`: the recomputation of a job's confirmation (`job/confirm.rs`,
/// run on a recheck thread, which holds the permit).
pub(crate) fn recheck(
    robot: &proto::Robot,
    settings: proto::EstimatorSettings,
    claimed: &Evaluation,
) -> bool {
    same_bits(&recompute(robot, settings), claimed)
}

/// The evaluation of `robot` computed here, under a recheck permit: the
/// sizes a job's result files state are the coordinator's own.
pub(crate) fn compute_here(robot: &proto::Robot, settings: proto::EstimatorSettings) -> Evaluation {
    let _permit = block_on(RECHECKS.acquire()).ok();
    recompute(robot, settings)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn delivery(accepted: u64) -> Delivery {
        Delivery {
            tag: 0,
            evaluation: Err(ftw_designer::EvalError::Estimate(String::new())),
            worker: 1,
            identity: Arc::from("w"),
            accepted,
        }
    }

    #[test]
    fn probation_then_a_secret_two_percent_sample_of_evaluate_answers_is_audited() {
        let passed = |n| is_sampled(&delivery(n), Sampling::Passed);
        assert!((1..=PROBATION).all(passed), "probation");
        // 100,000 draws: 2,000 expected, sd 44.
        let sampled = (0..100_000).filter(|i| passed(PROBATION + 1 + i)).count();
        assert!((1700..=2300).contains(&sampled), "{sampled} of 100,000");
        // Not a schedule: no fixed period.
        let marks: Vec<u64> = (PROBATION + 1..PROBATION + 5001)
            .filter(|&n| passed(n))
            .collect();
        let gaps: std::collections::HashSet<u64> = marks.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(gaps.len() > 5, "gaps {gaps:?}");
    }

    /// A job's answers after probation wait for the job's draws.
    #[test]
    fn a_jobs_answers_are_audited_on_arrival_only_in_probation() {
        let held = |n| is_sampled(&delivery(n), Sampling::Held);
        assert!((1..=PROBATION).all(held), "probation");
        assert!(!(PROBATION + 1..PROBATION + 10_001).any(held));
    }

    /// The quarantine went through the worker's session: a liar that sent
    /// its lie and hung up before the audit ended kept its identity clean.
    /// It goes by the identity the delivery carries.
    #[test]
    fn a_liar_that_hung_up_before_its_audit_is_quarantined_all_the_same() {
        let dispatcher = Dispatcher::new(std::time::Duration::from_secs(10));
        let robot = proto::Robot {
            task: proto::TaskKind::PlanarPosition as i32,
            joints: vec![],
            failure_prone: vec![],
        };
        let settings = proto::EstimatorSettings {
            grid: 0.1,
            orientations: 1,
            ..Default::default()
        };
        // Session 1 never joined this dispatcher (or left): only the
        // delivery knows who it was.
        let d = delivery(1);
        assert_eq!(accept(&dispatcher, &d, &robot, settings), Verdict::Lie);
        assert!(dispatcher.is_quarantined("w"));
        assert!(dispatcher.admit_session(&Arc::from("w")).is_err());
    }
}
