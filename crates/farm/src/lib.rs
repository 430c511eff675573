//! The FTW farm (DESIGN.md section 5): a coordinator that runs each design
//! job's GA loop and leases fitness tasks to stateless workers over gRPC, the
//! workers, and the client side of the API in `proto/ftw/v1/farm.proto`.
//!
//! # How the pieces fit
//!
//! - [`store::Store`] (SQLite in WAL mode) holds every job, its spec, every
//!   finished generation (an exact [`ftw_designer::GenerationState`]), every
//!   evaluation result and the result files. It is the only state that
//!   survives a restart.
//! - [`dispatch::Dispatcher`] holds the tasks that are queued or leased and
//!   the connected workers: fair round-robin across jobs, at most `capacity`
//!   tasks in flight per worker, leases renewed by heartbeats and taken back
//!   when they expire or the worker's stream ends, results accepted only from
//!   the worker that holds the task (a duplicate or stray one is dropped and
//!   logged).
//! - [`job::run_job`] drives one job on a thread of its own: the GA of
//!   `ftw-designer` with a [`job::FarmEvaluator`] that answers from the store
//!   first and sends the rest to the dispatcher, retrying until every
//!   chromosome has a permanent result. Each finished generation is stored
//!   before the next starts; after a restart, every unfinished job resumes
//!   from its last stored generation. Because the GA's random streams depend
//!   only on the job seed and the generation, and the estimator is
//!   deterministic, the result is bit-for-bit that of `ftw design` however
//!   many workers join, leave or die.
//! - [`coordinator`] serves the `JobService` (clients), the `WorkerService`
//!   ([`worker_stream`], one session per worker), gRPC health and
//!   reflection, Prometheus metrics, and a clean shutdown on SIGTERM.
//! - [`worker`] is the worker loop; [`client`] is what the `ftw` client
//!   commands call.
#![deny(missing_docs)]

pub mod auth;
pub mod client;
pub mod convert;
pub mod coordinator;
pub mod dispatch;
pub mod job;
pub mod store;
pub mod worker;
pub mod worker_stream;

/// The generated protobuf and gRPC code of package `ftw.v1`.
#[allow(missing_docs, clippy::all)]
pub mod proto {
    tonic::include_proto!("ftw.v1");

    /// The encoded file descriptor set of `ftw.v1`, served by gRPC reflection.
    pub const FILE_DESCRIPTOR_SET: &[u8] =
        include_bytes!(concat!(env!("OUT_DIR"), "/ftw_v1_descriptor.bin"));
}

/// The FTW version; workers of another version are refused (results must be
/// bit-identical).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The largest spec (job or robot file) a client may submit, in bytes.
pub const MAX_SPEC_BYTES: usize = 1 << 20;

/// The largest gRPC message either side decodes, in bytes.
pub const MAX_MESSAGE_BYTES: usize = 16 << 20;
