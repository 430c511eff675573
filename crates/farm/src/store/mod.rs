//! The coordinator's durable record ([`JobStore`]): every job (its spec,
//! state and progress), every finished generation of every job (an exact
//! [`GenerationState`]), every permanent evaluation result (by
//! [`EvaluationKey`], so that a resumed job re-evaluates nothing) and the
//! result files of a succeeded job. It is the only state that survives a
//! restart.
//!
//! The key decision: a trait, as TiKV's engine traits are; the job threads,
//! the services, housekeeping and the dashboard name only [`JobStore`], and
//! the rules every store keeps are written here and in `job_state.rs` (a
//! final state is final). Two implementations: [`SqliteStore`] (`sqlite/`:
//! WAL, synchronous writes, a SHA-256 with every record and job row, and
//! the operator's repair tools beside it), [`PostgresStore`] (`postgres/`:
//! the same tables and digests in a PostgreSQL database, so the store can
//! live on another host), and [`MemoryStore`] (nothing survives the
//! process: for in-process farms, such as the farm's own tests).

mod key;
mod memory;
mod migrate;
pub mod postgres;
mod record;
mod sqlite;

pub(crate) use key::EvaluationKey;
use memory::MemoryStore;
pub use migrate::{migrate_store, MigrateReport};
use postgres::PostgresStore;
pub use sqlite::recover::{recover_store, RecoverReport};
pub use sqlite::repair::{check_store, StoreReport};
use sqlite::SqliteStore;

use crate::config::Storage;
use crate::job_state::JobState;
use ftw_designer::{Evaluation, GenerationState};
use ftw_spec::Format;
use std::collections::HashMap;
use std::sync::Arc;
use thiserror::Error;

/// A job to store.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NewJob<'a> {
    /// The job's name (from its spec), or empty.
    pub(crate) name: &'a str,
    /// The spec text as submitted.
    pub(crate) spec: &'a str,
    /// Its syntax.
    pub(crate) format: Format,
    /// The job seed.
    pub(crate) seed: u64,
    /// The configured maximum number of generations.
    pub(crate) max_generations: u64,
}

/// The design's ratio of a succeeded job, as its result files give it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Verified {
    /// The ratio at the verification fidelity (result.json `ratio`).
    pub(crate) ratio: f64,
    /// That fidelity as text (`grid 0.025`).
    pub(crate) fidelity: String,
}

/// One stored job.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct JobRow {
    /// The job id (`job-N`).
    pub(crate) id: String,
    /// The job's name (from its spec), or empty.
    pub(crate) name: String,
    /// The spec text as submitted.
    pub(crate) spec: String,
    /// Its syntax.
    pub(crate) format: Format,
    /// Its state.
    pub(crate) state: JobState,
    /// The job seed.
    pub(crate) seed: u64,
    /// Finished generations.
    pub(crate) generations_done: u64,
    /// The configured maximum number of generations.
    pub(crate) max_generations: u64,
    /// Best fitness so far.
    pub(crate) best_fitness: f64,
    /// The design's ratio once the job succeeded (`None` for a job finished
    /// by a coordinator that did not store it).
    pub(crate) verified: Option<Verified>,
    /// The running job's phase (`screening`, `search`, `re-ranking`,
    /// `refinement`, `verification`); empty otherwise.
    pub(crate) phase: String,
    /// The error of a failed job.
    pub(crate) error: String,
    /// Unix seconds.
    pub(crate) created: i64,
    /// Unix seconds.
    pub(crate) updated: i64,
}

/// A stored result file with its SHA-256 (hex).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct ResultFile {
    /// The file name.
    pub(crate) name: String,
    /// Its bytes.
    pub(crate) content: Vec<u8>,
    /// The SHA-256 of `content`, lower-case hex.
    pub(crate) sha256: String,
}

/// A store failure (disk, corruption): the coordinator cannot go on safely.
///
/// The variants that carry another error print it in their message and do
/// not report it as their source, so a chain printed with `{:#}` names it
/// once.
#[derive(Debug, Error)]
pub enum StoreError {
    /// The store's backend failed (SQLite: its message).
    #[error("job store: {0}")]
    Backend(String),
    /// The store could not be written for lack of space.
    #[error("job store: {0}")]
    DiskFull(String),
    /// The store's server cannot be reached now (PostgreSQL stopped,
    /// restarting, or the network to it gone); a later call may work.
    #[error("job store: {0}")]
    Unavailable(String),
    /// This coordinator lost the lead of its PostgreSQL database to
    /// another (its fencing token is old): it writes nothing more.
    #[error("job store: {0}")]
    Fenced(String),
    /// A stored value does not parse.
    #[error("job store: corrupt {what}: {reason}")]
    Corrupt {
        /// What was being read.
        what: &'static str,
        /// Why it does not parse.
        reason: String,
    },
    /// A stored value's bytes do not match the digest stored with them.
    #[error("job store: {what} of job {job} is damaged (its SHA-256 does not match the one stored with it; `ftw store check DIR` lists the damage)")]
    DataLoss {
        /// What was read (`result file best.toml`, `generation 3`, ...).
        what: String,
        /// The job.
        job: String,
    },
    /// The store file exists but cannot be used: refused rather than
    /// replaced.
    #[error("job store {}: {reason}; it is left as it is: `ftw store check {}` tells more, `ftw store recover {}` rebuilds it from what is intact, and moving the file away starts an empty store", .path.display(), .dir.display(), .dir.display())]
    Unusable {
        /// The file.
        path: std::path::PathBuf,
        /// Its directory (the coordinator's `--data`).
        dir: std::path::PathBuf,
        /// What is wrong with it.
        reason: String,
    },
}

impl StoreError {
    /// True when the store could not be written for lack of space.
    pub(crate) fn is_disk_full(&self) -> bool {
        matches!(self, StoreError::DiskFull(_))
    }

    /// True for the errors that pause the jobs rather than fail them: a
    /// full disk, an unreachable database (both pass by themselves), a lead
    /// lost to another coordinator (which goes on with the jobs; this one
    /// ends as soon as its lease thread sees it, `postgres/lead.rs`).
    pub(crate) fn pauses_jobs(&self) -> bool {
        matches!(
            self,
            StoreError::DiskFull(_) | StoreError::Unavailable(_) | StoreError::Fenced(_)
        )
    }
}

/// True for the results a store keeps: everything but a transient error
/// (a lost worker, a cancel), which is not a result.
pub(crate) fn is_kept(e: &Evaluation) -> bool {
    e.as_ref().err().is_none_or(|e| e.is_permanent())
}

/// The coordinator's store; every method is safe to call from any thread.
/// Every writer keeps the job lifecycle's rule: a final state is never
/// changed ([`JobState::is_final`]).
pub(crate) trait JobStore: Send + Sync {
    /// Stores a new job, QUEUED, with the next id (`job-N`, never reused);
    /// returns its row.
    fn insert_job(&self, job: NewJob<'_>) -> Result<JobRow, StoreError>;

    /// One job.
    fn job(&self, id: &str) -> Result<Option<JobRow>, StoreError>;

    /// Every job, newest first.
    fn jobs(&self) -> Result<Vec<JobRow>, StoreError>;

    /// Every job that has not ended, oldest first (resumed on start).
    fn unfinished_jobs(&self) -> Result<Vec<JobRow>, StoreError> {
        Ok(self
            .jobs()?
            .into_iter()
            .rev()
            .filter(|j| !j.state.is_final())
            .collect())
    }

    /// Sets a job's state (and error text) unless the job already ended;
    /// true when the state was set.
    fn set_state(&self, id: &str, state: JobState, error: &str) -> Result<bool, StoreError>;

    /// Records the running job's phase (shown while it runs).
    fn set_phase(&self, id: &str, phase: &str) -> Result<(), StoreError>;

    /// Stores a finished generation and, unless the job ended, its progress
    /// (RUNNING, generations done, best fitness), atomically.
    fn save_generation(&self, id: &str, state: &GenerationState) -> Result<(), StoreError>;

    /// The last finished generation of a job.
    fn last_generation(&self, id: &str) -> Result<Option<GenerationState>, StoreError>;

    /// Stores evaluation results of a job: those [`is_kept`], and for each
    /// key the first one stored (any answer for a key is the answer).
    fn save_evaluations(
        &self,
        id: &str,
        results: &[(EvaluationKey, Evaluation)],
    ) -> Result<(), StoreError>;

    /// Every stored evaluation of a job.
    fn evaluations(&self, id: &str) -> Result<HashMap<EvaluationKey, Evaluation>, StoreError>;

    /// The number of stored evaluations of a job.
    fn evaluation_count(&self, id: &str) -> Result<u64, StoreError>;

    /// The number of stored evaluations of every job that has one, in one
    /// read (the job lists: one query per job was a round trip each on
    /// PostgreSQL, 24 ms for a page of 50 jobs).
    fn evaluation_counts(&self) -> Result<HashMap<String, u64>, StoreError> {
        let mut counts = HashMap::new();
        for job in self.jobs()? {
            let n = self.evaluation_count(&job.id)?;
            if n > 0 {
                counts.insert(job.id, n);
            }
        }
        Ok(counts)
    }

    /// Stores the result files and the design's ratio and marks the job
    /// SUCCEEDED, atomically; nothing is stored, and false returned, when
    /// the job already ended (cancelled while it finished).
    fn finish_job(
        &self,
        id: &str,
        files: &[(String, String)],
        verified: &Verified,
    ) -> Result<bool, StoreError>;

    /// The result files of a job, in the order they were stored.
    fn results(&self, id: &str) -> Result<Vec<ResultFile>, StoreError>;

    /// Removes a job that ended and everything stored for it (generations,
    /// evaluations, result files), atomically; false, and nothing removed,
    /// when there is no such job or it has not ended. Its id is never given
    /// again.
    fn delete_job(&self, id: &str) -> Result<bool, StoreError>;
}

/// The store `storage` names, opened (the SQLite file checked, or a fresh
/// store made where there is none; the PostgreSQL database reached and its
/// tables made where it has none).
/// A PostgreSQL store opened with `lead` checks its fencing token in every
/// write.
pub(crate) fn open(
    storage: &Storage,
    lead: Option<&crate::config::Lead>,
) -> Result<Arc<dyn JobStore>, StoreError> {
    Ok(match storage {
        Storage::Sqlite(dir) => Arc::new(SqliteStore::open(dir)?),
        Storage::Postgres(url) => match lead {
            Some(lead) => Arc::new(PostgresStore::open_leading(url, lead)?),
            None => Arc::new(PostgresStore::open(url)?),
        },
        Storage::Memory => Arc::new(MemoryStore::new()),
    })
}

/// Unix seconds now, for the rows' times.
pub(crate) fn now() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_designer::{Chromosome, EvalError, FitnessRecord, GenerationStats, Scored};
    use ftw_workspace::EstimatorSettings;

    pub(crate) fn state(generation: u64) -> GenerationState {
        let c = Chromosome::new(vec![0.1 + 0.2, std::f64::consts::PI, -1e-300]);
        GenerationState {
            generation,
            population: vec![c.clone(), c.clone()],
            fitnesses: vec![1.0 / 3.0, 0.0],
            best: Scored {
                chromosome: c,
                fitness: 1.0 / 3.0,
                record: Some(FitnessRecord {
                    s_f: 3.0 * std::f64::consts::PI,
                    s_0max: 9.0 * std::f64::consts::PI,
                    ratio: 1.0 / 3.0,
                }),
            },
            stall: 0,
            history: (0..=generation)
                .map(|g| GenerationStats {
                    generation: g,
                    best: 1.0 / 3.0,
                    mean: 1.0 / 6.0,
                })
                .collect(),
            restarted_at: Vec::new(),
            archive: Vec::new(),
            archive_fitnesses: Vec::new(),
            island_restarts: Vec::new(),
        }
    }

    pub(crate) fn new_job(name: &str) -> NewJob<'_> {
        NewJob {
            name,
            spec: "seed = 1",
            format: Format::Toml,
            seed: 7,
            max_generations: 10,
        }
    }

    pub(crate) fn key(g: f64) -> EvaluationKey {
        let s = EstimatorSettings::for_task(ftw_kinematics::TaskKind::PlanarPosition);
        EvaluationKey::new(&[g], &s, &s)
    }

    fn files() -> Vec<(String, String)> {
        vec![("result.json".into(), "{}\n".into())]
    }

    fn verified() -> Verified {
        Verified {
            ratio: 0.25,
            fidelity: "grid 0.05".into(),
        }
    }

    /// Every store, fresh (PostgreSQL in a database of its own on the test
    /// server, `postgres/testing.rs`); `label` names the test.
    fn stores(dir: &std::path::Path, label: &str) -> Vec<(&'static str, Box<dyn JobStore>)> {
        let mut all: Vec<(&'static str, Box<dyn JobStore>)> = vec![
            ("sqlite", Box::new(SqliteStore::open(dir).unwrap())),
            ("memory", Box::new(MemoryStore::new())),
        ];
        if let Some(url) = postgres::testing::fresh_database(label) {
            all.push(("postgres", Box::new(PostgresStore::open(&url).unwrap())));
        }
        all
    }

    /// What every store keeps: ids in order, progress with each
    /// generation, the first result per key and no transient one, the
    /// result files in order, newest jobs first.
    #[test]
    fn every_store_keeps_jobs_generations_evaluations_and_files_alike() {
        let dir = tempfile::tempdir().unwrap();
        for (name, store) in stores(dir.path(), "keeps") {
            let job = store.insert_job(new_job("t")).unwrap();
            assert_eq!(
                (job.id.as_str(), job.state),
                ("job-1", JobState::Queued),
                "{name}"
            );
            store.save_generation(&job.id, &state(0)).unwrap();
            store.save_generation(&job.id, &state(1)).unwrap();
            let rec = |r: f64| {
                Ok(FitnessRecord {
                    s_f: r,
                    s_0max: 1.0,
                    ratio: r,
                })
            };
            store
                .save_evaluations(
                    &job.id,
                    &[
                        (key(1.0), rec(0.1)),
                        (key(1.0), rec(0.9)),
                        (key(2.0), Err(EvalError::Unavailable("lost".into()))),
                        (key(3.0), Err(EvalError::Decode("bad".into()))),
                    ],
                )
                .unwrap();
            let row = store.job(&job.id).unwrap().unwrap();
            assert_eq!(row.state, JobState::Running, "{name}");
            assert_eq!(row.generations_done, 2, "{name}");
            assert_eq!(row.best_fitness, 1.0 / 3.0, "{name}");
            assert_eq!(
                store.last_generation(&job.id).unwrap(),
                Some(state(1)),
                "{name}"
            );
            let evals = store.evaluations(&job.id).unwrap();
            assert_eq!(
                evals.len(),
                2,
                "{name}: the transient error is not a result"
            );
            assert_eq!(
                evals[&key(1.0)].as_ref().unwrap().ratio,
                0.1,
                "{name}: first kept"
            );
            assert_eq!(store.evaluation_count(&job.id).unwrap(), 2, "{name}");
            assert_eq!(
                store.evaluation_counts().unwrap(),
                HashMap::from([(job.id.clone(), 2)]),
                "{name}: every job's count in one read"
            );
            let other = store.insert_job(new_job("u")).unwrap();
            assert_eq!(other.id, "job-2", "{name}");
            let ids: Vec<String> = store.jobs().unwrap().into_iter().map(|j| j.id).collect();
            assert_eq!(ids, ["job-2", "job-1"], "{name}: newest first");
            let open: Vec<String> = store
                .unfinished_jobs()
                .unwrap()
                .into_iter()
                .map(|j| j.id)
                .collect();
            assert_eq!(open, ["job-1", "job-2"], "{name}: oldest first");
            assert!(store.finish_job(&job.id, &files(), &verified()).unwrap());
            let row = store.job(&job.id).unwrap().unwrap();
            assert_eq!(
                (row.state, row.verified),
                (JobState::Succeeded, Some(verified()))
            );
            assert_eq!(
                store.results(&job.id).unwrap(),
                vec![ResultFile {
                    name: "result.json".into(),
                    content: b"{}\n".to_vec(),
                    sha256: crate::digest::sha256_hex(b"{}\n"),
                }],
                "{name}"
            );
            store.set_phase(&other.id, "search").unwrap();
            assert_eq!(
                store.job(&other.id).unwrap().unwrap().phase,
                "search",
                "{name}"
            );
            assert!(store.job("job-99").unwrap().is_none(), "{name}");
        }
    }

    /// Found by the Python client's test: a cancel answered CANCELLED, then
    /// the job thread, starting, stored RUNNING over it. A final state is
    /// final for every writer of every store: the start, a generation, the
    /// result files.
    /// A job that ended is deleted with its generations, evaluations and
    /// files; one that has not ended is not; a deleted id is not given
    /// again, also after the SQLite store is reopened.
    #[test]
    fn an_ended_job_is_deleted_with_everything_stored_for_it_and_its_id_not_reused() {
        let dir = tempfile::tempdir().unwrap();
        for (name, store) in stores(dir.path(), "delete") {
            let running = store.insert_job(new_job("r")).unwrap();
            store.save_generation(&running.id, &state(0)).unwrap();
            assert!(!store.delete_job(&running.id).unwrap(), "{name}: running");
            assert!(store.job(&running.id).unwrap().is_some(), "{name}");
            let done = store.insert_job(new_job("d")).unwrap();
            store.save_generation(&done.id, &state(0)).unwrap();
            store
                .save_evaluations(
                    &done.id,
                    &[(
                        key(1.0),
                        Ok(FitnessRecord {
                            s_f: 0.5,
                            s_0max: 1.0,
                            ratio: 0.5,
                        }),
                    )],
                )
                .unwrap();
            assert_eq!(store.evaluation_count(&done.id).unwrap(), 1, "{name}");
            assert!(store.finish_job(&done.id, &files(), &verified()).unwrap());
            assert!(store.delete_job(&done.id).unwrap(), "{name}");
            assert!(store.job(&done.id).unwrap().is_none(), "{name}");
            assert!(store.last_generation(&done.id).unwrap().is_none(), "{name}");
            assert_eq!(store.evaluation_count(&done.id).unwrap(), 0, "{name}");
            assert!(store.results(&done.id).unwrap().is_empty(), "{name}");
            assert!(!store.delete_job(&done.id).unwrap(), "{name}: twice");
            assert!(!store.delete_job("job-99").unwrap(), "{name}: unknown");
            let next = store.insert_job(new_job("n")).unwrap();
            assert_eq!(next.id, "job-3", "{name}: the deleted id is not reused");
            assert!(store.set_state(&next.id, JobState::Cancelled, "").unwrap());
            assert!(store.delete_job(&next.id).unwrap(), "{name}: cancelled");
        }
        let reopened = SqliteStore::open(dir.path()).unwrap();
        let ids: Vec<String> = reopened.jobs().unwrap().into_iter().map(|j| j.id).collect();
        assert_eq!(ids, ["job-1"]);
        assert_eq!(reopened.insert_job(new_job("m")).unwrap().id, "job-4");
    }

    #[test]
    fn a_final_state_is_never_overwritten() {
        let dir = tempfile::tempdir().unwrap();
        for (name, store) in stores(dir.path(), "final") {
            let job = store.insert_job(new_job("t")).unwrap();
            assert!(store.set_state(&job.id, JobState::Cancelled, "").unwrap());
            assert!(!store.set_state(&job.id, JobState::Running, "").unwrap());
            store.save_generation(&job.id, &state(0)).unwrap();
            assert!(!store.finish_job(&job.id, &files(), &verified()).unwrap());
            assert!(!store.set_state(&job.id, JobState::Failed, "late").unwrap());
            let row = store.job(&job.id).unwrap().unwrap();
            assert_eq!(row.state, JobState::Cancelled, "{name}");
            assert_eq!(row.error, "", "{name}");
            assert!(
                store.results(&job.id).unwrap().is_empty(),
                "{name}: no files of a cancelled job"
            );

            let done = store.insert_job(new_job("u")).unwrap();
            assert!(store.finish_job(&done.id, &files(), &verified()).unwrap());
            assert!(
                !store.set_state(&done.id, JobState::Cancelled, "").unwrap(),
                "{name}: a cancel that lands after the success does not overwrite it"
            );
            assert_eq!(
                store.job(&done.id).unwrap().unwrap().state,
                JobState::Succeeded,
                "{name}"
            );
            assert!(!store.set_state("job-99", JobState::Failed, "").unwrap());
        }
    }

    #[test]
    fn the_sqlite_store_survives_reopening_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let id = {
            let store = SqliteStore::open(dir.path()).unwrap();
            let job = store.insert_job(new_job("t")).unwrap();
            store.save_generation(&job.id, &state(1)).unwrap();
            let rec = Ok(FitnessRecord {
                s_f: 0.1,
                s_0max: 0.7,
                ratio: 0.1 / 0.7,
            });
            store.save_evaluations(&job.id, &[(key(1.0), rec)]).unwrap();
            job.id
        };
        let store = SqliteStore::open(dir.path()).unwrap();
        assert_eq!(store.job(&id).unwrap().unwrap().generations_done, 2);
        assert_eq!(store.last_generation(&id).unwrap().unwrap(), state(1));
        let evals = store.evaluations(&id).unwrap();
        assert_eq!(evals[&key(1.0)].as_ref().unwrap().ratio, 0.1 / 0.7);
    }
}
