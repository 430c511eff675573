//! Stragglers' backups, as MapReduce does them: with nothing queued, an
//! idle worker gets a second copy of a task held for over [`BACKUP_FACTOR`]
//! times the mean task time (and at least [`BACKUP_MIN`]); the first result
//! counts, the other holder is told to drop it, and a holder beaten by its
//! backup gets its window halved. So a worker that heartbeats forever and
//! never answers stalls nothing.

use super::task::{TaskEntry, TaskState};
use std::collections::HashMap;
use std::time::{Duration, Instant};

/// A task held for longer than this many times the mean task time (and at
/// least [`BACKUP_MIN`]) while a worker has nothing else to do is leased a
/// second time, to that worker.
pub const BACKUP_FACTOR: f64 = 4.0;
/// The least time in flight before a task gets a backup.
pub const BACKUP_MIN: Duration = Duration::from_secs(1);

/// The straggler that the idle `worker` backs up, if any: the task held
/// longest by another worker, without a backup, for at least the backup
/// time at a mean task time of `mean_task` seconds (the lowest id among
/// equals).
pub(super) fn straggler(
    tasks: &HashMap<u64, TaskEntry>,
    worker: u64,
    mean_task: f64,
    now: Instant,
) -> Option<u64> {
    let after = (BACKUP_FACTOR * mean_task).max(BACKUP_MIN.as_secs_f64());
    tasks
        .iter()
        .filter_map(|(&id, e)| match e.state {
            TaskState::Leased {
                holder,
                since,
                backup: None,
            } if holder.worker != worker && now.duration_since(since).as_secs_f64() >= after => {
                Some((since, id))
            }
            _ => None,
        })
        .min()
        .map(|(_, id)| id)
}
