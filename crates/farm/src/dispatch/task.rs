//! A task and its state ([`TaskState`]): QUEUED, or LEASED to a holder
//! (and, for a straggler, a backup), as the module doc of `dispatch/`
//! draws it. The enum leaves no room for the impossible combinations
//! (a backup without a holder, a lease without its start).

use super::delivery::Reply;
use crate::proto;
use std::time::Instant;

/// One task to evaluate: a robot under estimator settings.
#[derive(Debug, Clone)]
pub struct TaskSpec {
    /// The submitter's tag, returned with the result.
    pub tag: usize,
    /// The robot.
    pub robot: proto::Robot,
}

/// A worker's hold on a task until its deadline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Lease {
    /// The worker session.
    pub(super) worker: u64,
    /// When the lease lapses unless a heartbeat renews it.
    pub(super) deadline: Instant,
}

/// Where a task is in its life.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum TaskState {
    /// In its job's queue, held by no worker.
    Queued,
    /// Sent to `holder` at `since`; a straggler also to its `backup`.
    Leased {
        /// The worker that holds it.
        holder: Lease,
        /// When the holder got it (the task's time in flight).
        since: Instant,
        /// A second holder (see `backup.rs`).
        backup: Option<Lease>,
    },
}

/// What became of a task when a worker let go of it ([`TaskEntry::release`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Released {
    /// Still leased (the other holder goes on, or the worker held nothing).
    Held,
    /// QUEUED again: it goes back to the front of its job's queue.
    Requeued,
}

/// A task the dispatcher holds: what it is, whom to answer, where it is.
pub(super) struct TaskEntry {
    pub(super) job_id: String,
    pub(super) generation: u64,
    pub(super) tag: usize,
    pub(super) robot: proto::Robot,
    pub(super) settings: proto::EstimatorSettings,
    pub(super) reply: Reply,
    pub(super) state: TaskState,
}

impl TaskEntry {
    /// True when `worker` holds the task (as holder or backup).
    pub(super) fn held_by(&self, worker: u64) -> bool {
        self.holders().any(|w| w == worker)
    }

    /// The workers that hold it: the holder, then the backup.
    pub(super) fn holders(&self) -> impl Iterator<Item = u64> {
        self.leases().map(|l| l.worker)
    }

    /// Its leases: the holder's, then the backup's.
    pub(super) fn leases(&self) -> impl Iterator<Item = Lease> {
        let (holder, backup) = match self.state {
            TaskState::Queued => (None, None),
            TaskState::Leased { holder, backup, .. } => (Some(holder), backup),
        };
        holder.into_iter().chain(backup)
    }

    /// The holder (not the backup), if it is leased.
    pub(super) fn holder(&self) -> Option<u64> {
        match self.state {
            TaskState::Queued => None,
            TaskState::Leased { holder, .. } => Some(holder.worker),
        }
    }

    /// Leases a queued task to `worker` until `deadline`.
    pub(super) fn lease(&mut self, worker: u64, deadline: Instant) {
        self.state = TaskState::Leased {
            holder: Lease { worker, deadline },
            since: Instant::now(),
            backup: None,
        };
    }

    /// Moves the deadline of `worker`'s lease (holder or backup) on.
    pub(super) fn renew(&mut self, worker: u64, deadline: Instant) {
        if let TaskState::Leased { holder, backup, .. } = &mut self.state {
            for lease in std::iter::once(holder).chain(backup.as_mut()) {
                if lease.worker == worker {
                    lease.deadline = deadline;
                }
            }
        }
    }

    /// `worker` lets go of the task (an expiry, a lost stream, a
    /// quarantine): a backup is dropped; a holder's backup becomes the
    /// holder, else the task is queued again.
    pub(super) fn release(&mut self, worker: u64) -> Released {
        match self.state {
            TaskState::Leased {
                holder,
                since,
                backup: Some(b),
            } if b.worker == worker => {
                self.state = TaskState::Leased {
                    holder,
                    since,
                    backup: None,
                };
                Released::Held
            }
            TaskState::Leased { holder, backup, .. } if holder.worker == worker => match backup {
                Some(b) => {
                    self.state = TaskState::Leased {
                        holder: b,
                        since: Instant::now(),
                        backup: None,
                    };
                    Released::Held
                }
                None => {
                    self.state = TaskState::Queued;
                    Released::Requeued
                }
            },
            _ => Released::Held,
        }
    }

    /// The task as it goes to a worker, with its id.
    pub(super) fn message(&self, id: u64) -> proto::Task {
        proto::Task {
            task_id: id,
            job_id: self.job_id.clone(),
            generation: self.generation,
            robot: Some(self.robot.clone()),
            settings: Some(self.settings),
        }
    }
}
