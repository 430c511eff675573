//! Which queued task goes next: the job queue policy, behind a small trait
//! ([`JobQueues`]) so that a new scheduling policy is one new
//! implementation. Today's is [`RoundRobin`]: jobs share the workers one
//! task at a time, in the order of their ids, each job's tasks first in,
//! first out (a task taken back goes first).

use std::collections::{BTreeMap, VecDeque};

/// The queued tasks, by job, and the order they are leased in.
pub(super) trait JobQueues: Send {
    /// A new task of `job`, after that job's others.
    fn push_back(&mut self, job: &str, task: u64);
    /// A task of `job` taken back (expired, its worker gone), before that
    /// job's others.
    fn push_front(&mut self, job: &str, task: u64);
    /// The next task to lease, if any is queued.
    fn pop(&mut self) -> Option<u64>;
    /// Withdraws every queued task of `job`.
    fn remove_job(&mut self, job: &str);
    /// True when no task is queued.
    fn is_empty(&self) -> bool;
}

/// Round robin over the jobs with queued tasks, one task at a time.
#[derive(Debug, Default)]
pub(super) struct RoundRobin {
    queues: BTreeMap<String, VecDeque<u64>>,
    /// The job that got the last task.
    cursor: Option<String>,
}

impl JobQueues for RoundRobin {
    fn push_back(&mut self, job: &str, task: u64) {
        self.queues
            .entry(job.to_string())
            .or_default()
            .push_back(task);
    }

    fn push_front(&mut self, job: &str, task: u64) {
        self.queues
            .entry(job.to_string())
            .or_default()
            .push_front(task);
    }

    fn pop(&mut self) -> Option<u64> {
        // The first job after the cursor, else the first job.
        let after = self.cursor.as_ref();
        let pick = {
            let mut later = self
                .queues
                .iter()
                .filter(|(j, q)| !q.is_empty() && after.is_none_or(|a| *j > a));
            let mut any = self.queues.iter().filter(|(_, q)| !q.is_empty());
            later.next().or_else(|| any.next()).map(|(j, _)| j.clone())
        }?;
        let id = self.queues.get_mut(&pick)?.pop_front();
        if self.queues.get(&pick).is_some_and(|q| q.is_empty()) {
            self.queues.remove(&pick);
        }
        self.cursor = Some(pick);
        id
    }

    fn remove_job(&mut self, job: &str) {
        self.queues.remove(job);
    }

    fn is_empty(&self) -> bool {
        self.queues.values().all(|q| q.is_empty())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jobs_take_turns_and_a_task_taken_back_goes_first() {
        let mut q = RoundRobin::default();
        for t in 1..=3 {
            q.push_back("job-1", t);
        }
        for t in 11..=12 {
            q.push_back("job-2", t);
        }
        assert_eq!(q.pop(), Some(1));
        assert_eq!(q.pop(), Some(11));
        q.push_front("job-1", 1);
        assert_eq!(q.pop(), Some(1));
        assert_eq!(q.pop(), Some(12));
        q.remove_job("job-1");
        assert!(q.is_empty());
        assert_eq!(q.pop(), None);
    }
}
