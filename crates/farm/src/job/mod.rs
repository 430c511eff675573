//! One design job on the farm: the design run of `ftw-designer` (the one
//! `ftw design` drives), fitness from the workers, every finished
//! generation in the store.
//!
//! - [`run`]: the driver, on one of at most `max_running_jobs` job threads
//!   ([`spawn_job`]; the other jobs wait, QUEUED, in submission order): the
//!   run's observer (each generation stored, each phase announced) and the
//!   measure of its files;
//! - [`farm_evaluator`]: the run's evaluator at every fidelity, which sends
//!   the chromosomes the store has no result for to the dispatcher and waits
//!   for them;
//! - [`events`]: a job's wire form and the events `WatchJob` streams.
//!
//! The key decision: a job is a plain thread, not a tokio task. The GA and
//! the report are synchronous code that blocks for as long as a generation
//! takes; the thread talks to the async side only through the dispatcher
//! (a mutex) and its [`JobHandle`].

mod confirm;
mod events;
mod farm_evaluator;
mod run;

pub(crate) use events::{history_events, job_message, job_to_proto};

/// The wire form of an estimate of the time left.
pub(crate) fn time_left_proto(eta: ftw_report::Eta) -> proto::TimeLeft {
    proto::TimeLeft {
        at_least_seconds: eta.at_least,
        at_most_seconds: eta.at_most,
    }
}
use run::run_job;

use crate::dispatch::Dispatcher;
use crate::proto;
use crate::store::{JobRow, JobStore, StoreError};
use ftw_designer::DesignError;
use ftw_report::ReportError;
use ftw_spec::{DesignJob, Format, SpecError};
use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use thiserror::Error;
use tokio::sync::broadcast;

/// Why a job failed; its message is the job's stored `error`, which
/// `ftw watch` prints.
#[derive(Debug, Error)]
pub(crate) enum JobError {
    /// The stored spec does not parse (it did when it was submitted).
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// The GA refused its settings or the stored generation.
    #[error(transparent)]
    Design(#[from] DesignError),
    /// The store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The result files cannot be rendered.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// A bug: the job's thread panicked.
    #[error("internal error: {0}")]
    Panic(String),
}

/// What the job threads share with the services.
pub(crate) struct JobContext {
    /// The job store.
    pub(crate) store: Arc<dyn JobStore>,
    /// The task dispatcher.
    pub(crate) dispatcher: Arc<Dispatcher>,
    /// The job threads: how many run, and the jobs waiting for one.
    pub(crate) slots: Mutex<JobSlots>,
    /// The controls of every job queued or running in this process (for
    /// `CancelJob` and `WatchJob`); a job's entry goes when its thread is
    /// done with it, so a coordinator that has run any number of jobs
    /// holds only the live ones.
    pub(crate) handles: Mutex<HashMap<String, Arc<JobHandle>>>,
}

impl JobContext {
    /// The controls of a queued or running job.
    pub(crate) fn handle(&self, id: &str) -> Option<Arc<JobHandle>> {
        self.handles
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(id)
            .cloned()
    }
}

/// The bounded pool of job threads.
pub(crate) struct JobSlots {
    /// Most job threads at once (`--max-jobs`).
    pub(crate) max: usize,
    /// Threads running now.
    pub(crate) running: usize,
    /// Jobs waiting for a thread, oldest first.
    pub(crate) waiting: VecDeque<(Arc<JobHandle>, JobRow)>,
}

impl JobSlots {
    /// An empty pool of at most `max` threads (at least 1).
    pub(crate) fn new(max: usize) -> JobSlots {
        JobSlots {
            max: max.max(1),
            running: 0,
            waiting: VecDeque::new(),
        }
    }
}

/// Events a watcher may fall behind by before it skips ahead (a watcher
/// that lags skips generation events; the final one it reads from the
/// store). Small, since every live job holds a buffer of this many.
const EVENT_BUFFER: usize = 64;

/// A running job's controls: its cancel flag and its event channel (for
/// `WatchJob`).
pub(crate) struct JobHandle {
    /// Set by `CancelJob`, and only by it: shutdown does not cancel a job
    /// (it must resume after a restart, see `shutdown.rs`). Shared with the
    /// job's seeder, which stops its manifold search on it.
    cancel: Arc<AtomicBool>,
    /// Per-generation and final events.
    pub(crate) events: broadcast::Sender<proto::JobEvent>,
    /// The job's time left as last estimated, and when
    /// ([`ftw_report::JobClock`], on the job's thread).
    time_left: std::sync::Mutex<Option<(ftw_report::Eta, std::time::Instant)>>,
}

impl JobHandle {
    /// A handle with no watchers yet.
    pub(crate) fn new() -> JobHandle {
        JobHandle {
            cancel: Arc::new(AtomicBool::new(false)),
            events: broadcast::channel(EVENT_BUFFER).0,
            time_left: std::sync::Mutex::new(None),
        }
    }

    /// Records the job's time left as estimated now.
    pub(crate) fn set_time_left(&self, eta: Option<ftw_report::Eta>) {
        let mut t = self.time_left.lock().unwrap_or_else(|p| p.into_inner());
        *t = eta.map(|e| (e, std::time::Instant::now()));
    }

    /// The job's time left now: the last estimate, less the time since.
    pub(crate) fn time_left(&self) -> Option<proto::TimeLeft> {
        let t = self.time_left.lock().unwrap_or_else(|p| p.into_inner());
        t.map(|(eta, at)| time_left_proto(eta.later(at.elapsed().as_secs_f64())))
    }

    /// Tells the job's thread to stop (`CancelJob`).
    pub(crate) fn cancel(&self) {
        self.cancel.store(true, Ordering::SeqCst);
    }

    /// True once the job was cancelled.
    pub(crate) fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::SeqCst)
    }

    /// The cancel flag, for the loops that must see it (the seeder).
    pub(crate) fn cancel_flag(&self) -> Arc<AtomicBool> {
        self.cancel.clone()
    }
}

impl Default for JobHandle {
    fn default() -> Self {
        JobHandle::new()
    }
}

/// Parses and validates a job spec as `ftw design` does; the error names the
/// field.
pub(crate) fn parse_job(spec: &str, format: Format) -> Result<DesignJob, SpecError> {
    ftw_spec::parse_job(spec, format).and_then(|j| j.validate())
}

/// Every job that was running when the coordinator stopped, resumed on
/// threads of their own; returns how many.
pub(crate) fn resume_unfinished(ctx: &Arc<JobContext>) -> Result<usize, StoreError> {
    let rows = ctx.store.unfinished_jobs()?;
    let n = rows.len();
    for row in rows {
        start_job(ctx, row);
    }
    Ok(n)
}

/// Registers a job's handle and runs it ([`spawn_job`]).
pub(crate) fn start_job(ctx: &Arc<JobContext>, row: JobRow) {
    let handle = Arc::new(JobHandle::new());
    ctx.handles
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .insert(row.id.clone(), handle.clone());
    spawn_job(ctx.clone(), handle, row);
}

/// Runs a job on a job thread: a new one while fewer than the pool's
/// bound run, else the job waits (QUEUED in the store) and the next thread
/// that finishes a job takes it. Threads are detached: nothing joins them,
/// not even shutdown (see `serve_started` in `coordinator.rs` for why that
/// is safe).
fn spawn_job(ctx: Arc<JobContext>, handle: Arc<JobHandle>, row: JobRow) {
    {
        let mut slots = ctx.slots.lock().unwrap_or_else(|p| p.into_inner());
        if slots.running >= slots.max {
            tracing::info!(job = %row.id, running = slots.running, "job waits for a job thread");
            slots.waiting.push_back((handle, row));
            return;
        }
        slots.running += 1;
    }
    static NEXT: AtomicU64 = AtomicU64::new(1);
    let name = format!("ftw-jobs-{}", NEXT.fetch_add(1, Ordering::Relaxed));
    let thread_ctx = ctx.clone();
    let spawned = std::thread::Builder::new().name(name).spawn(move || {
        let ctx = thread_ctx;
        let mut next = Some((handle, row));
        while let Some((handle, row)) = next.take() {
            run_job(&ctx, &handle, &row);
            // Its final event is sent and its state stored: a watcher from
            // now on reads the store.
            ctx.handles
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .remove(&row.id);
            drop(handle);
            let mut slots = ctx.slots.lock().unwrap_or_else(|p| p.into_inner());
            next = slots.waiting.pop_front();
            if next.is_none() {
                slots.running -= 1;
            }
        }
    });
    if let Err(e) = spawned {
        let mut slots = ctx.slots.lock().unwrap_or_else(|p| p.into_inner());
        slots.running -= 1;
        tracing::error!(error = %e, "cannot start a job thread");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    /// Every job kept its controls (and a buffer of events) for the life of
    /// the coordinator: memory grew by about 10 MiB per 50 jobs, for ever.
    #[test]
    fn a_finished_job_leaves_no_handle_behind() {
        let ctx = Arc::new(JobContext {
            store: crate::store::open(&crate::config::Storage::Memory, None).unwrap(),
            dispatcher: Arc::new(Dispatcher::new(Duration::from_secs(10))),
            slots: Mutex::new(JobSlots::new(2)),
            handles: Mutex::new(HashMap::new()),
        });
        // Specs that fail at once on their thread (no worker is needed).
        for i in 0..5 {
            let row = ctx
                .store
                .insert_job(crate::store::NewJob {
                    name: &format!("j{i}"),
                    spec: "not = [a valid job",
                    format: Format::Toml,
                    seed: 1,
                    max_generations: 1,
                })
                .unwrap();
            start_job(&ctx, row);
        }
        let deadline = Instant::now() + Duration::from_secs(20);
        while !ctx.handles.lock().unwrap().is_empty() {
            assert!(Instant::now() < deadline, "handles left behind");
            std::thread::sleep(Duration::from_millis(10));
        }
        let rows = ctx.store.jobs().unwrap();
        assert_eq!(rows.len(), 5);
        assert!(rows
            .iter()
            .all(|r| r.state == crate::job_state::JobState::Failed));
    }
}
