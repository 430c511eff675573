//! How a job row and a record are written down, the same in every durable
//! store (SQLite and PostgreSQL, and `ftw store migrate` between them): a
//! state's number, a format's name, the SHA-256 a job row is stored under
//! and the check of a record against the digest stored with it. A row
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
