//! [`MemoryStore`]: the job store in memory. Nothing survives the process,
//! so it serves farms that live in one process (the farm's in-process
//! tests, trials); it keeps every rule of the store (`mod.rs`) as the
//! SQLite store does, with no digests (nothing damages it on the way).

use super::{
    is_kept, now, EvaluationKey, JobRow, JobStore, NewJob, ResultFile, StoreError, Verified,
};
use crate::digest::sha256_hex;
use crate::job_state::JobState;
use ftw_designer::{Evaluation, GenerationState};
use std::collections::{BTreeMap, HashMap};
use std::sync::{Mutex, MutexGuard};

/// One job and what is stored with it.
struct Record {
    row: JobRow,
    last: Option<GenerationState>,
    evaluations: HashMap<EvaluationKey, Evaluation>,
    results: Vec<ResultFile>,
}

/// The store in memory.
#[derive(Default)]
pub(crate) struct MemoryStore {
    /// Every job by its sequence number (the `N` of `job-N`).
    jobs: Mutex<BTreeMap<u64, Record>>,
    /// The highest sequence number given (deleted jobs' ids are not reused).
    last: std::sync::atomic::AtomicU64,
}

/// The sequence number of an id (`job-12` -> 12).
fn seq(id: &str) -> Option<u64> {
    id.strip_prefix("job-")?.parse().ok()
}

impl MemoryStore {
    /// An empty store.
    pub(crate) fn new() -> MemoryStore {
        MemoryStore::default()
    }

    fn lock(&self) -> MutexGuard<'_, BTreeMap<u64, Record>> {
        // Every write below leaves the map consistent, so a poisoned lock
        // is usable.
        self.jobs.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Runs `f` on the job's record, if there is one.
    fn with<T>(&self, id: &str, f: impl FnOnce(&mut Record) -> T) -> Option<T> {
        let mut jobs = self.lock();
        seq(id).and_then(|n| jobs.get_mut(&n)).map(f)
    }
}

impl JobStore for MemoryStore {
    fn insert_job(&self, job: NewJob<'_>) -> Result<JobRow, StoreError> {
        let mut jobs = self.lock();
        // Under the lock: no two inserts take the same number.
        let n = self.last.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        let t = now();
        let row = JobRow {
            id: format!("job-{n}"),
            name: job.name.to_string(),
            spec: job.spec.to_string(),
            format: job.format,
            state: JobState::Queued,
            seed: job.seed,
            generations_done: 0,
            max_generations: job.max_generations,
            best_fitness: 0.0,
            verified: None,
            phase: String::new(),
            error: String::new(),
            created: t,
            updated: t,
        };
        jobs.insert(
            n,
            Record {
                row: row.clone(),
                last: None,
                evaluations: HashMap::new(),
                results: Vec::new(),
            },
        );
        Ok(row)
    }

    fn job(&self, id: &str) -> Result<Option<JobRow>, StoreError> {
        Ok(self.with(id, |r| r.row.clone()))
    }

    fn jobs(&self) -> Result<Vec<JobRow>, StoreError> {
        Ok(self.lock().values().rev().map(|r| r.row.clone()).collect())
    }

    fn set_state(&self, id: &str, state: JobState, error: &str) -> Result<bool, StoreError> {
        Ok(self
            .with(id, |r| {
                if r.row.state.is_final() {
                    return false;
                }
                r.row.state = state;
                r.row.error = error.to_string();
                r.row.updated = now();
                true
            })
            .unwrap_or(false))
    }

    fn set_phase(&self, id: &str, phase: &str) -> Result<(), StoreError> {
        self.with(id, |r| r.row.phase = phase.to_string());
        Ok(())
    }

    fn save_generation(&self, id: &str, state: &GenerationState) -> Result<(), StoreError> {
        self.with(id, |r| {
            if r.last
                .as_ref()
                .is_none_or(|l| l.generation <= state.generation)
            {
                r.last = Some(state.clone());
            }
            if !r.row.state.is_final() {
                r.row.state = JobState::Running;
                r.row.generations_done = state.generation + 1;
                r.row.best_fitness = state.best.fitness;
                r.row.updated = now();
            }
        });
        Ok(())
    }

    fn last_generation(&self, id: &str) -> Result<Option<GenerationState>, StoreError> {
        Ok(self.with(id, |r| r.last.clone()).flatten())
    }

    fn save_evaluations(
        &self,
        id: &str,
        results: &[(EvaluationKey, Evaluation)],
    ) -> Result<(), StoreError> {
        self.with(id, |r| {
            for (key, e) in results.iter().filter(|(_, e)| is_kept(e)) {
                r.evaluations
                    .entry(key.clone())
                    .or_insert_with(|| e.clone());
            }
        });
        Ok(())
    }

    fn evaluations(&self, id: &str) -> Result<HashMap<EvaluationKey, Evaluation>, StoreError> {
        Ok(self.with(id, |r| r.evaluations.clone()).unwrap_or_default())
    }

    fn evaluation_count(&self, id: &str) -> Result<u64, StoreError> {
        Ok(self.with(id, |r| r.evaluations.len() as u64).unwrap_or(0))
    }

    fn finish_job(
        &self,
        id: &str,
        files: &[(String, String)],
        verified: &Verified,
    ) -> Result<bool, StoreError> {
        Ok(self
            .with(id, |r| {
                if r.row.state.is_final() {
                    return false;
                }
                for (name, content) in files {
                    r.results.retain(|f| f.name != *name);
                    r.results.push(ResultFile {
                        name: name.clone(),
                        content: content.as_bytes().to_vec(),
                        sha256: sha256_hex(content.as_bytes()),
                    });
                }
                r.row.state = JobState::Succeeded;
                r.row.verified = Some(verified.clone());
                r.row.updated = now();
                true
            })
            .unwrap_or(false))
    }

    fn results(&self, id: &str) -> Result<Vec<ResultFile>, StoreError> {
        Ok(self.with(id, |r| r.results.clone()).unwrap_or_default())
    }

    fn delete_job(&self, id: &str) -> Result<bool, StoreError> {
        let mut jobs = self.lock();
        let Some(n) = seq(id) else { return Ok(false) };
        if !jobs.get(&n).is_some_and(|r| r.row.state.is_final()) {
            return Ok(false);
        }
        jobs.remove(&n);
        Ok(true)
    }
}
