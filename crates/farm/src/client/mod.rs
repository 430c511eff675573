//! The client side of the farm: [`ClientConfig`] (where the coordinator is:
//! address, token, TLS) and [`FarmClient`], the typed client that the `ftw`
//! client commands, the Python package, the tests and the benchmarks call
//! (`submit`, `job`, `jobs`, `cancel`, a [`Watch`] of a job's events,
//! `fetch_result`, `evaluate`).
//!
//! The key decision: only this crate speaks gRPC. The front ends see typed
//! values ([`JobStatus`], [`JobEvent`], [`JobResult`]) and one error type
//! ([`ClientError`], whose message names the setting to fix, and whose
//! [`ClientError::code`] is the gRPC status name), and the protocol's
//! checks of what arrives (a result file's name and SHA-256) are made here,
//! once.

mod config;
mod error;
mod farm_client;
mod status;

pub use config::{ClientConfig, JobClient, DEFAULT_COORDINATOR};
pub use error::ClientError;
pub use farm_client::{FarmClient, Watch};
pub use status::{Evaluated, JobEvent, JobResult, JobStatus, ResultFile};
