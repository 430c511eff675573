//! The life of a job, in one place (the life of a task is in `dispatch/`):
//!
//! ```text
//!   SubmitJob ──▶ QUEUED ──(a job thread takes it)──▶ RUNNING ──(files stored)──▶ SUCCEEDED
//!                   │                                  │
//!                   │                                  └──(an error, a panic)──▶ FAILED
//!                   │                                  │
//!                   └────────────── CancelJob ─────────┴────────────────────────▶ CANCELLED
//! ```
//!
//! - QUEUED: stored, waiting for one of the coordinator's job threads;
//! - RUNNING: its GA runs on a job thread; each finished generation is
//!   stored, in order, once the answers it used are confirmed. A
//!   coordinator that stops leaves it
//!   RUNNING, and the next start resumes it from its last stored generation
//!   (a QUEUED job starts from the beginning);
//! - SUCCEEDED, FAILED, CANCELLED are final: no writer ever changes a final
//!   state ([`JobState::is_final`], the rule every store keeps), so a cancel
//!   that lands while the job thread starts, stores a generation or finishes
//!   cannot be overwritten, nor overwrite a success.

/// The state of a job (the wire's `JobState`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JobState {
    /// Stored, not started.
    Queued,
    /// Its GA loop is running (or will resume after a restart).
    Running,
    /// Finished; its result files are stored.
    Succeeded,
    /// Ended with an error.
    Failed,
    /// Cancelled by a client.
    Cancelled,
}

impl JobState {
    /// Every state, in the order of the wire's numbers.
    pub const ALL: [JobState; 5] = [
        JobState::Queued,
        JobState::Running,
        JobState::Succeeded,
        JobState::Failed,
        JobState::Cancelled,
    ];

    /// True for the states a job never leaves.
    pub fn is_final(self) -> bool {
        matches!(
            self,
            JobState::Succeeded | JobState::Failed | JobState::Cancelled
        )
    }

    /// The name the clients print (`ftw jobs`, the Python client, the
    /// dashboard, the `ftw_jobs` gauge's label).
    pub fn name(self) -> &'static str {
        match self {
            JobState::Queued => "queued",
            JobState::Running => "running",
            JobState::Succeeded => "succeeded",
            JobState::Failed => "failed",
            JobState::Cancelled => "cancelled",
        }
    }
}

impl std::fmt::Display for JobState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
