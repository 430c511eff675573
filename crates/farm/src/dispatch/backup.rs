//! Stragglers' backups, as MapReduce does them: a worker with a free slot
//! gets a second copy of a task another worker has held for over
//! [`BACKUP_FACTOR`] times the time a task takes *this* worker (and at
//! least [`BACKUP_MIN`]); the first result counts, the other holder is told
//! to drop it, and a holder beaten by its backup gets its window halved. So
//! a worker that heartbeats forever and never answers, or one far slower
//! than the others, stalls nothing.
//!
//! Only a session that has returned a result as a holder backs anything
//! up: its speed is then known, by the coordinator's clock
//! ([`super::window::Window::service_seconds`]), and a crowd of sessions
//! that never answer cannot take the backups too. With nothing queued the
//! stragglers are looked for at every free slot; while work is queued they
//! are collected by the housekeeping tick ([`overdue`]) and go before the
//! queued work, since a job's generation waits for its last task.

use super::task::{TaskEntry, TaskState};
use std::collections::HashMap;
use std::time::{Duration, Instant};

/// A task held for longer than this many times the time a task takes the
/// backing worker (and at least [`BACKUP_MIN`]) is leased a second time.
pub const BACKUP_FACTOR: f64 = 4.0;
/// The least time in flight before a task gets a backup.
pub const BACKUP_MIN: Duration = Duration::from_millis(250);

/// How long a task must have been in flight before a worker that takes
/// `service` seconds a task (per slot, observed) backs it up:
/// `max(BACKUP_FACTOR * service, BACKUP_MIN)`; None for a worker whose
/// speed is not known yet (it backs nothing up).
pub(super) fn backup_after(service: Option<f64>) -> Option<f64> {
    service.map(|s| (BACKUP_FACTOR * s).max(BACKUP_MIN.as_secs_f64()))
}

/// Whether task `e` may be backed up at `now`, after `after` seconds in
/// flight, by `worker` (by any worker but its holder when None): leased to
/// another worker, without a backup yet, for that long.
fn is_straggler(e: &TaskEntry, worker: Option<u64>, after: f64, now: Instant) -> bool {
    matches!(e.state, TaskState::Leased { holder, since, backup: None }
        if Some(holder.worker) != worker && now.duration_since(since).as_secs_f64() >= after)
}

/// The straggler that `worker` backs up, if any: the task held longest by
/// another worker, without a backup, for at least `after` seconds (the
/// lowest id among equals).
pub(super) fn straggler(
    tasks: &HashMap<u64, TaskEntry>,
    worker: u64,
    after: f64,
    now: Instant,
) -> Option<u64> {
    tasks
        .iter()
        .filter(|(_, e)| is_straggler(e, Some(worker), after, now))
        .filter_map(|(&id, e)| match e.state {
            TaskState::Leased { since, .. } => Some((since, id)),
            TaskState::Queued => None,
        })
        .min()
        .map(|(_, id)| id)
}

/// The tasks in flight for at least `after` seconds without a backup,
/// oldest first: the candidates for backups while work is queued (each
/// checked again, against its worker, when it is taken: [`take_overdue`]).
pub(super) fn overdue(tasks: &HashMap<u64, TaskEntry>, after: f64, now: Instant) -> Vec<u64> {
    let mut late: Vec<(Instant, u64)> = tasks
        .iter()
        .filter(|(_, e)| is_straggler(e, None, after, now))
        .filter_map(|(&id, e)| match e.state {
            TaskState::Leased { since, .. } => Some((since, id)),
            TaskState::Queued => None,
        })
        .collect();
    late.sort_unstable();
    late.into_iter().map(|(_, id)| id).collect()
}

/// The first of `overdue` that `worker` may back up now (taken out of the
/// list); tasks that are no longer stragglers for anyone are dropped.
pub(super) fn take_overdue(
    overdue: &mut Vec<u64>,
    tasks: &HashMap<u64, TaskEntry>,
    worker: u64,
    after: f64,
    now: Instant,
) -> Option<u64> {
    overdue.retain(|id| {
        tasks
            .get(id)
            .is_some_and(|e| is_straggler(e, None, 0.0, now))
    });
    let i = overdue
        .iter()
        .position(|id| is_straggler(&tasks[id], Some(worker), after, now))?;
    Some(overdue.remove(i))
}
