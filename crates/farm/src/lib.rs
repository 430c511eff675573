//! The FTW farm (DESIGN.md section 5): a coordinator that runs each design
//! job's GA loop and leases fitness tasks to stateless workers over gRPC, the
//! workers, and the client side of the API in `proto/ftw/v1/farm.proto`.
//!
//! # How the pieces fit
//!
//! A small tokio service, one concept per file:
//!
//! - `store/` holds every job, its spec, every finished generation (an
//!   exact [`ftw_designer::GenerationState`]), every evaluation result and
//!   the result files, behind the `JobStore` trait: SQLite in WAL mode
//!   (`store/sqlite/`, with the repair tools [`check_store`] and
//!   [`recover_store`] beside it) or memory ([`Storage::Memory`], for a farm
//!   in one process). It is the only state that survives a restart.
//! - `job_state.rs` draws the life of a job (queued, running, succeeded,
//!   failed, cancelled) and its rule: a final state is final.
//! - `dispatch/` holds the tasks that are queued or leased and the
//!   connected workers: the life of a task (queued, leased, done, expired)
//!   and the rule for duplicates in its module doc, the task state as an
//!   enum, the job queue policy behind a trait (round robin), the workers'
//!   windows (slow start, lease-ahead) and the stragglers' backups.
//!   `audit.rs` recomputes a sample of every worker's results, and
//!   `evaluation.rs` is the one evaluation of a task both it and the workers
//!   run.
//! - `job/` drives one job on a thread of its own: the design run of
//!   `ftw-designer` ([`ftw_designer::Designer::run`]) with an evaluator that
//!   answers from the store first and sends the rest to the dispatcher,
//!   retrying until every chromosome has a permanent result, and an
//!   observer that stores each finished generation, in order, once the
//!   workers' answers it used are confirmed (`job/confirm.rs`);
//!   after a restart, every unfinished job resumes from its last stored
//!   generation. Because the GA's random streams depend only on the job seed
//!   and the generation, and the estimator is deterministic, the result is
//!   bit-for-bit that of `ftw design` however many workers join, leave or
//!   die.
//! - `state.rs` is what the services share (the store, the dispatcher, the
//!   running jobs); `job_service.rs` serves clients, `worker_service.rs` one
//!   session per worker, `housekeeping.rs` the lease clock and the gauges,
//!   and `coordinator.rs` puts them behind one listener ([`serve`]) with
//!   health, reflection, the token check, metrics and the dashboard.
//! - `shutdown.rs` is the one shutdown every task listens to; SIGTERM
//!   ([`terminate`]) stops a coordinator cleanly and drains a worker.
//! - `worker.rs` is the worker loop ([`run_worker`]); `client/` is the typed
//!   client ([`FarmClient`]) that the `ftw` client commands, the Python
//!   package, the tests and the benchmarks call: only this crate speaks
//!   gRPC. `proto.rs` is the generated wire code, `protocol.rs` what both
//!   ends agree on besides it (the version, the limits).
//!
//! Errors are typed ([`ClientError`], [`ServeError`], [`WorkerError`]);
//! their messages are the ones the `ftw` binary prints, and name the setting
//! or field to fix.
#![deny(missing_docs)]

mod audit;
mod auth;
mod client;
mod config;
mod convert;
mod coordinator;
mod dashboard;
mod digest;
mod dispatch;
mod evaluate_call;
mod evaluation;
mod grpc_incoming;
mod housekeeping;
mod http_thread;
mod job;
mod job_service;
mod job_state;
mod metrics_http;
mod peer_text;
pub mod proto;
mod protocol;
mod shutdown;
mod state;
mod status_map;
mod store;
mod worker;
mod worker_service;

pub use audit::{AUDIT_FRACTION, PROBATION, RECHECK_MAX_RUNNING};
pub use auth::{read_credentials, AddToken, TokenError};
pub use client::{
    ClientConfig, ClientError, Evaluated, FarmClient, JobClient, JobEvent, JobResult, JobStatus,
    ResultFile, Watch, DEFAULT_COORDINATOR,
};
pub use config::{CoordinatorConfig, Lead, Storage};
pub use coordinator::{serve, ServeError, MIN_TOKEN_CHARS};
pub use dispatch::{SESSION_BURST, SESSION_REFILL};
pub use evaluate_call::{EVALUATE_MAX_WAIT, EVALUATE_MAX_WAITING};
pub use grpc_incoming::{GRPC_MAX_CONNECTIONS, GRPC_PREFACE_TIMEOUT};
pub use http_thread::{HTTP_HEADER_TIMEOUT, HTTP_MAX_CONNECTIONS};
pub use job_state::JobState;
pub use peer_text::printable;
pub use protocol::{
    MAX_HEARTBEAT_IDS, MAX_JOBS_PAGE, MAX_JOB_ID_CHARS, MAX_MESSAGE_BYTES, MAX_NAME_CHARS,
    MAX_SPEC_BYTES, SERVICE_LOG, VERSION,
};
pub use shutdown::terminate;
pub use store::postgres::lead::take_lead;
pub use store::postgres::testing as test_postgres;
pub use store::{
    check_store, migrate_store, recover_store, MigrateReport, RecoverReport, StoreError,
    StoreReport,
};
pub use worker::{run as run_worker, WorkerConfig, WorkerError};

/// The coordinator's insides, for the farm benchmarks (feature
/// `internals`): start a coordinator in process and feed its dispatcher
/// directly. Not a stable API.
#[cfg(feature = "internals")]
pub mod internals {
    pub use crate::convert::{robot_to_proto, settings_to_proto};
    pub use crate::coordinator::serve_started;
    pub use crate::dispatch::{DispatchStats, Dispatcher, Reply, TaskSpec};
    pub use crate::evaluation::evaluate_task;
    pub use crate::state::Coordinator;
}
