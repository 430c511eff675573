//! Task dispatch: the queue of fitness tasks, the connected workers, leases.
//!
//! The rules (DESIGN.md section 5):
//! - a task is leased to one worker at a time, with a deadline that the
//!   worker's heartbeats renew; on an expired lease or a lost stream it goes
//!   back to the front of its job's queue;
//! - a worker holds at most its announced capacity; a worker that announced
//!   `lease_ahead` (it queues tasks and evaluates `capacity` at once) holds
//!   up to `capacity` more in its queue, as many as cover one round trip,
//!   leased to it in one `TaskBatch`; a draining worker is leased nothing
//!   new (`window.rs`);
//! - which job's task goes next is the queue policy's (`queue.rs`): today
//!   jobs share the workers round-robin, one task at a time;
//! - a result is accepted only from a worker that holds the task (its
//!   holder, or the backup of a straggler); any other (a duplicate after a
//!   re-lease, a stray or malformed result) is dropped and counted, never
//!   delivered twice;
//! - a new worker session holds at most `SLOW_START` tasks, one more per
//!   result up to its capacity, half as many per expired lease or per task
//!   its backup finished first (none, if it never returned a result), and
//!   a lease-ahead worker no more than it drains in `AHEAD_DRAIN_MAX` at
//!   the speed the coordinator has seen (`window.rs`); a window of 0 opens
//!   to one when work is queued and no worker holds any;
//! - a session that has returned a result (proven) is leased to first, and
//!   a proven worker's free slot backs up a task another worker has held
//!   for over `BACKUP_FACTOR` times the proven worker's own task time,
//!   before queued work (a backup, `backup.rs`);
//! - cancelling a job withdraws its queued tasks and tells the workers that
//!   hold its leased ones to drop them;
//! - each delivery says how many results its worker session has had
//!   accepted and who the worker is, so that the submitter can audit a
//!   sample (`audit.rs`); an identity caught lying is quarantined with
//!   every session it has, and new sessions are rate limited
//!   (`identity.rs`).
//!
//! The life of a task, in one place ([`task::TaskState`]; the life of a job
//! is in `job_state.rs`). A task is QUEUED or LEASED, and a lease can
//! expire:
//!
//! - QUEUED: in its job's queue, held by no worker;
//! - LEASED(holder, deadline[, backup]): sent to one worker, which holds it
//!   until it answers; every heartbeat that names the task moves the
//!   deadline on; a straggler may have a second holder, its backup;
//! - EXPIRED: the deadline passed (`expire`, from housekeeping) or the
//!   holder's stream ended (`remove_worker`, `disconnect_all`). This is a
//!   step, not a resting state: the holder is told to drop the task, its
//!   backup (if any) becomes the holder, else the task goes back to the
//!   front of its job's queue, QUEUED again;
//! - DONE: the result of a holder was delivered to the job, once; the task
//!   is forgotten.
//!
//! The rule for duplicates: a result counts only if it comes from a current
//! holder of a LEASED task. A result for a task that is DONE or withdrawn
//! (`UnknownTask`), from a worker that no longer holds it after an expiry
//! and a re-lease (`NotHolder`), or with no outcome (`Malformed`) is
//! rejected and counted, so a task is delivered at most once, and exactly
//! once as long as some worker finishes it. A result from a worker that was
//! told to drop the task (`Withdrawn`: its result crossed the cancel on the
//! wire, as when a straggler's backup finishes first) is rejected the same
//! way but is no fault, and logged as none.
//!
//! ```text
//!            submit                 lease (pump: a worker with a free slot,
//!   ─────────────────▶ QUEUED ─────────▶ LEASED(worker, deadline)   the queue policy's task)
//!                        ▲                 │   │  │
//!                        │  deadline passed│   │  │ heartbeat naming the task:
//!                        │  or stream lost │   │  └──▶ deadline = now + lease
//!                        └─────────────────┘   │
//!                           (holder is told    │ result from a holder
//!                            to drop it)       ▼
//!                                            DONE: delivered once to the job;
//!   cancel_job: QUEUED or LEASED ──▶ gone    any later result for the task
//!   (the holder is told to drop it)          (duplicate, late, stray) is rejected
//! ```
//!
//! The dispatcher is synchronous (one mutex) so that both the job threads
//! and the async gRPC handlers can call it; sending to a worker is a
//! non-blocking push onto the worker's outbound channel.

mod backup;
mod delivery;
mod dispatcher;
mod identity;
mod queue;
mod task;
mod window;
mod workers;

pub use delivery::Delivery;
pub use dispatcher::{Dispatcher, Rejection};
pub use identity::{address_identity, Refusal, SESSION_BURST, SESSION_REFILL};
pub use task::TaskSpec;
pub use workers::{WorkerHello, WorkerStatus};
/// What the farm benchmarks name besides (feature `internals`).
#[cfg(feature = "internals")]
pub use {delivery::Reply, dispatcher::DispatchStats};
