//! The FTW farm (DESIGN.md section 5): a coordinator that runs each design
//! job's GA loop and leases fitness tasks to stateless workers over gRPC, the
//! workers, and the client side of the API in `proto/ftw/v1/farm.proto`.
//!
//! # How the pieces fit
//!
//! A small tokio service, one concept per file:
//!
//! - `store.rs` (SQLite in WAL mode) holds every job, its spec, every
//!   finished generation (an exact [`ftw_designer::GenerationState`]), every
//!   evaluation result and the result files. It is the only state that
//!   survives a restart.
//! - `dispatch.rs` holds the tasks that are queued or leased and the
//!   connected workers: fair round-robin across jobs, at most `capacity`
//!   tasks in flight per worker, leases renewed by heartbeats and taken back
//!   when they expire or the worker's stream ends, results accepted only from
//!   the worker that holds the task (a duplicate or stray one is dropped and
//!   logged). The life of a task (queued, leased, done, expired) and the rule
//!   for duplicates are written down there, in one place.
//! - `job/` drives one job on a thread of its own: the GA of `ftw-designer`
//!   with an evaluator that answers from the store first and sends the rest
//!   to the dispatcher, retrying until every chromosome has a permanent
//!   result. Each finished generation is stored before the next starts;
//!   after a restart, every unfinished job resumes from its last stored
//!   generation. Because the GA's random streams depend only on the job seed
//!   and the generation, and the estimator is deterministic, the result is
//!   bit-for-bit that of `ftw design` however many workers join, leave or
//!   die.
//! - `state.rs` is what the services share (the store, the dispatcher, the
//!   running jobs); `job_service.rs` serves clients, `worker_service.rs` one
//!   session per worker, `housekeeping.rs` the lease clock and the gauges,
//!   and `coordinator.rs` puts them behind one listener ([`serve`]) with
//!   health, reflection, the token check and metrics.
//! - `shutdown.rs` is the one shutdown every task listens to; SIGTERM
//!   ([`terminate`]) stops a coordinator cleanly and drains a worker.
//! - `worker.rs` is the worker loop ([`run_worker`]); `client.rs`
//!   ([`ClientConfig`]) is what the `ftw` client commands call.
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
mod housekeeping;
mod http_thread;
mod job;
mod job_service;
mod job_state;
mod metrics_http;
pub mod proto;
mod protocol;
mod shutdown;
mod state;
mod status_map;
mod store;
mod worker;
mod worker_service;

pub use auth::{AddToken, TokenError};
pub use client::{ClientConfig, ClientError, JobClient, DEFAULT_COORDINATOR};
pub use config::{CoordinatorConfig, Storage};
pub use convert::job_state_name;
pub use coordinator::{serve, ServeError};
pub use digest::sha256_hex;
pub use evaluate_call::{EVALUATE_MAX_WAIT, EVALUATE_MAX_WAITING};
pub use job_state::JobState;
pub use protocol::{MAX_MESSAGE_BYTES, MAX_SPEC_BYTES, VERSION};
pub use shutdown::terminate;
pub use store::{check_store, recover_store, RecoverReport, StoreError, StoreReport};
pub use worker::{run as run_worker, WorkerConfig, WorkerError};

/// The coordinator's insides, for the farm benchmarks (feature
/// `internals`): start a coordinator in process and feed its dispatcher
/// directly. Not a stable API.
#[cfg(feature = "internals")]
pub mod internals {
    pub use crate::convert::{robot_to_proto, settings_to_proto};
    pub use crate::coordinator::serve_started;
    pub use crate::dispatch::{DispatchStats, Dispatcher, Reply, TaskSpec};
    pub use crate::state::Coordinator;
}
