//! One design job on the farm: the GA of `ftw-designer`, fitness from the
//! workers, every finished generation in the store.
//!
//! - [`run`]: the driver, on a thread of its own per job ([`spawn_job`]);
//! - [`farm_evaluator`]: the GA's evaluator, which sends the chromosomes the
//!   store has no result for to the dispatcher and waits for them;
//! - [`events`]: a job's wire form and the events `WatchJob` streams.
//!
//! The key decision: a job is a plain thread, not a tokio task. The GA and
//! the report are synchronous code that blocks for as long as a generation
//! takes; the thread talks to the async side only through the dispatcher
//! (a mutex) and its [`JobHandle`].

mod events;
mod farm_evaluator;
mod run;

pub(crate) use events::{history_events, job_to_proto};
use run::run_job;

use crate::dispatch::Dispatcher;
use crate::proto;
use crate::store::{JobRow, Store, StoreError};
use ftw_designer::DesignError;
use ftw_report::ReportError;
use ftw_spec::{DesignJob, Format, SpecError};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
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
    /// The durable store.
    pub(crate) store: Arc<Store>,
    /// The task dispatcher.
    pub(crate) dispatcher: Arc<Dispatcher>,
}

/// A running job's controls: its cancel flag and its event channel (for
/// `WatchJob`).
pub(crate) struct JobHandle {
    /// Set by `CancelJob`, and only by it: shutdown does not cancel a job
    /// (it must resume after a restart, see `shutdown.rs`).
    cancel: AtomicBool,
    /// Per-generation and final events.
    pub(crate) events: broadcast::Sender<proto::JobEvent>,
}

impl JobHandle {
    /// A handle with no watchers yet.
    pub(crate) fn new() -> JobHandle {
        JobHandle {
            cancel: AtomicBool::new(false),
            events: broadcast::channel(1024).0,
        }
    }

    /// Tells the job's thread to stop (`CancelJob`).
    pub(crate) fn cancel(&self) {
        self.cancel.store(true, Ordering::SeqCst);
    }

    /// True once the job was cancelled.
    pub(crate) fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::SeqCst)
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

/// The stored format name of a spec.
pub(crate) fn format_name(format: Format) -> &'static str {
    match format {
        Format::Json => "json",
        _ => "toml",
    }
}

/// The format of a stored format name.
pub(crate) fn format_of(name: &str) -> Format {
    if name == "json" {
        Format::Json
    } else {
        Format::Toml
    }
}

/// Every job that was running when the coordinator stopped, resumed on
/// threads of their own; returns their handles.
pub(crate) fn resume_unfinished(
    ctx: &Arc<JobContext>,
) -> Result<Vec<(String, Arc<JobHandle>)>, StoreError> {
    let mut out = Vec::new();
    for row in ctx.store.unfinished_jobs()? {
        let handle = Arc::new(JobHandle::new());
        spawn_job(ctx.clone(), handle.clone(), row.clone());
        out.push((row.id, handle));
    }
    Ok(out)
}

/// Runs a job on a thread of its own. The thread is detached: nothing joins
/// it, not even shutdown (see `serve_started` in `coordinator.rs` for why
/// that is safe).
pub(crate) fn spawn_job(ctx: Arc<JobContext>, handle: Arc<JobHandle>, row: JobRow) {
    let name = format!("ftw-{}", row.id);
    let spawned = std::thread::Builder::new()
        .name(name)
        .spawn(move || run_job(&ctx, &handle, &row));
    if let Err(e) = spawned {
        tracing::error!(error = %e, "cannot start a job thread");
    }
}
