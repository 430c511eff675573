//! How a job row and a record are written down, the same in every durable
//! store (SQLite and PostgreSQL, and `ftw store migrate` between them): a
//! state's number, a format's name, the SHA-256 a job row is stored under
//! and the check of a record against the digest stored with it, and a
//! store's records as `ftw store migrate` moves them ([`Dump`]). A row
//! moved from one store to the other keeps its digest.

use super::{JobRow, StoreError};
use crate::digest::sha256_hex;
use crate::job_state::JobState;
use ftw_spec::Format;

/// A state's number in the `jobs` table.
pub(crate) fn state_code(state: JobState) -> i64 {
    match state {
        JobState::Queued => 1,
        JobState::Running => 2,
        JobState::Succeeded => 3,
        JobState::Failed => 4,
        JobState::Cancelled => 5,
    }
}

/// The state of a number in the `jobs` table.
pub(crate) fn state_of_code(c: i64) -> JobState {
    match c {
        1 => JobState::Queued,
        2 => JobState::Running,
        3 => JobState::Succeeded,
        5 => JobState::Cancelled,
        _ => JobState::Failed,
    }
}

/// A format's name in the `jobs` table.
pub(crate) fn format_name(format: Format) -> &'static str {
    match format {
        Format::Json => "json",
        Format::Toml => "toml",
    }
}

/// The format of a name in the `jobs` table.
pub(crate) fn format_of(name: &str) -> Format {
    if name == "json" {
        Format::Json
    } else {
        Format::Toml
    }
}

/// Checks `bytes` against the digest stored with them (`None`: a row
/// written before digests were stored, accepted as it is).
pub(crate) fn check_digest(
    bytes: &[u8],
    digest: Option<&str>,
    what: impl FnOnce() -> String,
    job: &str,
) -> Result<(), StoreError> {
    match digest {
        Some(d) if d != sha256_hex(bytes) => Err(StoreError::DataLoss {
            what: what(),
            job: job.to_string(),
        }),
        _ => Ok(()),
    }
}

/// The SHA-256 every job row is stored under: of all its fields, in
/// order, as JSON (so a seed or a spec edited in the file, or a state, is
/// found on the next read).
pub(crate) fn job_digest(row: &JobRow) -> String {
    let fields = serde_json::json!([
        row.id,
        row.name,
        row.spec,
        format_name(row.format),
        state_code(row.state),
        row.seed,
        row.generations_done,
        row.max_generations,
        row.best_fitness,
        row.error,
        row.created,
        row.updated,
        row.verified.as_ref().map(|v| v.ratio),
        row.verified.as_ref().map(|v| v.fidelity.as_str()),
        row.phase,
    ]);
    sha256_hex(fields.to_string().as_bytes())
}

/// `row` checked against the digest stored with it (`None`: a row written
/// before job digests were stored, accepted as it is).
pub(crate) fn checked_row(row: JobRow, digest: Option<String>) -> Result<JobRow, StoreError> {
    match digest {
        Some(d) if d != job_digest(&row) => Err(StoreError::DataLoss {
            what: "the stored row".to_string(),
            job: row.id,
        }),
        _ => Ok(row),
    }
}

/// Every record of a store, each with its SHA-256 (hex), in the store's
/// order.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct Dump {
    /// The highest job number ever given (deleted jobs' included).
    pub(crate) last_job: i64,
    /// (number, row, digest), oldest first.
    pub(crate) jobs: Vec<(i64, JobRow, String)>,
    /// (job, generation, JSON, digest).
    pub(crate) generations: Vec<(String, i64, String, String)>,
    /// (job, key text, JSON, digest).
    pub(crate) evaluations: Vec<(String, String, String, String)>,
    /// (job, file name, bytes, digest), in each job's order.
    pub(crate) results: Vec<(String, String, Vec<u8>, String)>,
}

impl Dump {
    /// True when the store holds nothing and has given no id.
    pub(crate) fn is_empty(&self) -> bool {
        self.last_job == 0
            && self.jobs.is_empty()
            && self.generations.is_empty()
            && self.evaluations.is_empty()
            && self.results.is_empty()
    }

    /// Sorted so that two stores' orders of equal keys compare equal
    /// (results keep their order within a job).
    pub(crate) fn sorted(mut self) -> Dump {
        self.jobs.sort_by_key(|j| j.0);
        self.generations
            .sort_by(|a, b| (&a.0, a.1).cmp(&(&b.0, b.1)));
        self.evaluations
            .sort_by(|a, b| (&a.0, &a.1).cmp(&(&b.0, &b.1)));
        self.results.sort_by(|a, b| a.0.cmp(&b.0));
        self
    }
}
