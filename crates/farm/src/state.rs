//! The coordinator's shared state: what the job service, the worker
//! service, housekeeping and the job threads all see. One [`Coordinator`]
//! per process, behind an `Arc`.
//!
//! It holds the job store and the dispatcher (as the [`JobContext`] the
//! job threads get a clone of), the handles of the jobs started in this
//! process (for `CancelJob` and `WatchJob`), and the heartbeat period the
//! worker sessions announce. The services only call its methods; none of
//! them reaches into another's fields.

use crate::config::CoordinatorConfig;
use crate::dispatch::Dispatcher;
use crate::evaluate_call::EvaluateSlots;
use crate::job::{resume_unfinished, start_job, JobContext, JobHandle, JobSlots};
use crate::store::{JobRow, JobStore, StoreError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The started coordinator: the store, the dispatcher and the running jobs.
pub struct Coordinator {
    /// The store, the dispatcher and the live jobs' handles, shared with
    /// the job threads.
    ctx: Arc<JobContext>,
    /// How often workers are asked to send heartbeats.
    heartbeat: Duration,
    /// Permits of the `Evaluate` calls waiting at once.
    evaluate_slots: EvaluateSlots,
}

impl Coordinator {
    /// Opens the store, resumes every unfinished job, and returns the state
    /// the services share.
    /// With a lead (a PostgreSQL store shared by several coordinators) the
    /// store checks its fencing token in every write, and the lease is
    /// renewed from here on.
    pub fn start(config: &CoordinatorConfig) -> Result<Arc<Coordinator>, StoreError> {
        let store = crate::store::open(&config.storage, config.lead.as_ref())?;
        if let Some(lead) = &config.lead {
            lead.keep();
        }
        Coordinator::with_store(store, config)
    }

    /// As [`Coordinator::start`], on an opened store (the storage of
    /// `config` is not read).
    pub(crate) fn with_store(
        store: Arc<dyn JobStore>,
        config: &CoordinatorConfig,
    ) -> Result<Arc<Coordinator>, StoreError> {
        let dispatcher = Arc::new(Dispatcher::new(config.lease));
        let ctx = Arc::new(JobContext {
            store,
            dispatcher,
            slots: Mutex::new(JobSlots::new(config.max_running_jobs)),
            handles: Mutex::new(Default::default()),
        });
        let resumed = resume_unfinished(&ctx)?;
        if resumed > 0 {
            tracing::info!(jobs = resumed, "resumed unfinished jobs");
        }
        Ok(Arc::new(Coordinator {
            ctx,
            heartbeat: config.heartbeat,
            evaluate_slots: EvaluateSlots::new(),
        }))
    }

    /// The dispatcher.
    pub fn dispatcher(&self) -> &Arc<Dispatcher> {
        &self.ctx.dispatcher
    }

    /// The store.
    pub(crate) fn store(&self) -> &dyn JobStore {
        self.ctx.store.as_ref()
    }

    /// The permits of waiting `Evaluate` calls.
    pub(crate) fn evaluate_slots(&self) -> &EvaluateSlots {
        &self.evaluate_slots
    }

    /// The heartbeat period announced to workers.
    pub(crate) fn heartbeat(&self) -> Duration {
        self.heartbeat
    }

    /// The controls of a job queued or running in this process.
    pub(crate) fn handle(&self, id: &str) -> Option<Arc<JobHandle>> {
        self.ctx.handle(id)
    }

    /// Registers a newly stored job and starts its thread.
    pub(crate) fn run(&self, row: JobRow) {
        start_job(&self.ctx, row);
    }
}
