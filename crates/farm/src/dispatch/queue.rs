//! Which queued task goes next: the job queue policy, behind a small trait
//! ([`JobQueues`]) so that a new scheduling policy is one new
//! implementation. Today's is [`RoundRobin`]: jobs share the workers one
//! task at a time, in the order of their ids; within a job, the tasks of
//! its earliest generation first, each generation's first in, first out (a
//! task taken back goes first). A job has tasks of two generations queued
//! when its islands advance on their own (`ftw_designer::island_pipeline`):
//! the generation every island must finish before the run goes on is then
//! served before the one islands ahead already work on.

use std::collections::{BTreeMap, VecDeque};

/// The queued tasks, by job, and the order they are leased in.
pub(super) trait JobQueues: Send {
    /// A new task of `job`'s generation `generation`, after that
    /// generation's others.
    fn push_back(&mut self, job: &str, generation: u64, task: u64);
    /// A task of `job`'s generation `generation` taken back (expired, its
    /// worker gone), before that generation's others.
    fn push_front(&mut self, job: &str, generation: u64, task: u64);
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
    /// Each job's queued tasks, by generation.
    queues: BTreeMap<String, BTreeMap<u64, VecDeque<u64>>>,
    /// The job that got the last task.
    cursor: Option<String>,
}

impl RoundRobin {
    fn generation(&mut self, job: &str, generation: u64) -> &mut VecDeque<u64> {
        self.queues
            .entry(job.to_string())
            .or_default()
            .entry(generation)
            .or_default()
    }
}

impl JobQueues for RoundRobin {
    fn push_back(&mut self, job: &str, generation: u64, task: u64) {
        self.generation(job, generation).push_back(task);
    }

    fn push_front(&mut self, job: &str, generation: u64, task: u64) {
        self.generation(job, generation).push_front(task);
    }

    fn pop(&mut self) -> Option<u64> {
        // The first job after the cursor, else the first job (a job with
        // nothing queued is removed at once).
        let after = self.cursor.as_ref();
        let pick = {
            let mut later = self.queues.keys().filter(|j| after.is_none_or(|a| *j > a));
            let mut any = self.queues.keys();
            later.next().or_else(|| any.next()).cloned()
        }?;
        let job = self.queues.get_mut(&pick)?;
        let mut earliest = job.first_entry()?;
        let id = earliest.get_mut().pop_front();
        if earliest.get().is_empty() {
            earliest.remove();
        }
        if job.is_empty() {
            self.queues.remove(&pick);
        }
        self.cursor = Some(pick);
        id
    }

    fn remove_job(&mut self, job: &str) {
        self.queues.remove(job);
    }

    fn is_empty(&self) -> bool {
        self.queues.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jobs_take_turns_and_a_task_taken_back_goes_first() {
        let mut q = RoundRobin::default();
        for t in 1..=3 {
            q.push_back("job-1", 0, t);
        }
        for t in 11..=12 {
            q.push_back("job-2", 0, t);
        }
        assert_eq!(q.pop(), Some(1));
        assert_eq!(q.pop(), Some(11));
        q.push_front("job-1", 0, 1);
        assert_eq!(q.pop(), Some(1));
        assert_eq!(q.pop(), Some(12));
        q.remove_job("job-1");
        assert!(q.is_empty());
        assert_eq!(q.pop(), None);
    }

    /// An island ahead queues generation 8 while generation 7 is still
    /// queued: 7 goes first, even when queued later, and a task of 7
    /// taken back goes before the rest of 7; the other job keeps its turn.
    #[test]
    fn a_jobs_earliest_generation_goes_first() {
        let mut q = RoundRobin::default();
        q.push_back("job-1", 8, 80);
        q.push_back("job-1", 8, 81);
        q.push_back("job-1", 7, 70);
        q.push_back("job-1", 7, 71);
        q.push_back("job-2", 3, 30);
        assert_eq!(q.pop(), Some(70));
        assert_eq!(q.pop(), Some(30));
        q.push_front("job-1", 7, 70);
        assert_eq!(q.pop(), Some(70));
        assert_eq!(q.pop(), Some(71));
        assert_eq!(q.pop(), Some(80));
        assert_eq!(q.pop(), Some(81));
        assert_eq!(q.pop(), None);
        assert!(q.is_empty());
    }
}
