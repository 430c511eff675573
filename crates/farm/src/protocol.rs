//! What both ends of the wire agree on besides the messages of
//! [`crate::proto`]: the FTW version a worker must run (results must be
//! bit-identical), the sizes either side accepts, and the log target of the
//! lines both write at the default log level.

/// The FTW version; workers of another version are refused (results must be
/// bit-identical).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The largest spec (job or robot file) a client may submit, in bytes.
pub const MAX_SPEC_BYTES: usize = 1 << 20;

/// The largest gRPC message either side decodes, in bytes.
pub const MAX_MESSAGE_BYTES: usize = 16 << 20;

/// The log target of the lines a farm process writes at the default log
/// level (`ftw` shows this target at INFO when `RUST_LOG` is unset): where
/// a coordinator listens, and that a worker connected.
pub const SERVICE_LOG: &str = "ftw::service";

/// The longest name a peer may give, in characters: a job's `name` and a
/// worker's `Hello.name` (longer ones are `INVALID_ARGUMENT`).
pub const MAX_NAME_CHARS: usize = 200;

/// The longest job id a client may send, in characters (the coordinator's
/// ids are `job-N`; longer ones are `INVALID_ARGUMENT`).
pub const MAX_JOB_ID_CHARS: usize = 64;

/// The most task ids one heartbeat may name: twice the most a worker can
/// hold (capacity 4096 and a lease-ahead window of 64); a longer heartbeat
/// ends the session with `INVALID_ARGUMENT`.
pub const MAX_HEARTBEAT_IDS: usize = 8192;

/// The most jobs one `ListJobs` page holds, and the size of a page when the
/// client names none.
pub const MAX_JOBS_PAGE: usize = 1000;
