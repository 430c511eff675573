//! The coordinator's durable store: SQLite (bundled) in WAL mode with
//! `synchronous = FULL`, so a write that returned survives a SIGKILL or a
//! power cut.
//!
//! Tables:
//! - `jobs`: one row per submitted job (its spec text, state, progress);
//! - `generations`: every finished generation of every job, as the exact
//!   JSON of a [`GenerationState`] (shortest round-trip floats);
//! - `evaluations`: every permanent evaluation result of a job, keyed by the
//!   chromosome's exact gene bits, so that a resumed job re-evaluates nothing;
//! - `results`: the files of a succeeded job.
//!
//! Nothing damaged is served or silently replaced: every generation record,
//! evaluation and result file is stored with the SHA-256 of its bytes and
//! checked on every read (a mismatch is [`StoreError::DataLoss`], the gRPC
//! `DATA_LOSS`); an existing file that is empty, not a database, or fails
//! SQLite's `quick_check` is refused at start, naming the file (a fresh store
//! is made only where no file exists). `ftw store check|recover DIR`
//! (`store_repair.rs`) checks a store to the last byte and rebuilds a damaged
//! one from what is intact.

use crate::job_state::JobState;
use ftw_designer::{Evaluation, GenerationState};
use rusqlite::{params, Connection, OptionalExtension};
use std::path::Path;
use std::sync::Mutex;
use thiserror::Error;

/// A state's number in the `jobs` table.
fn state_code(state: JobState) -> i64 {
    match state {
        JobState::Queued => 1,
        JobState::Running => 2,
        JobState::Succeeded => 3,
        JobState::Failed => 4,
        JobState::Cancelled => 5,
    }
}

/// The state of a number in the `jobs` table.
fn state_of_code(c: i64) -> JobState {
    match c {
        1 => JobState::Queued,
        2 => JobState::Running,
        3 => JobState::Succeeded,
        5 => JobState::Cancelled,
        _ => JobState::Failed,
    }
}

/// One job's row.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct JobRow {
    /// The job id (`job-N`).
    pub(crate) id: String,
    /// The job's name (from its spec), or empty.
    pub(crate) name: String,
    /// The spec text as submitted.
    pub(crate) spec: String,
    /// `toml` or `json`.
    pub(crate) format: String,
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
    /// The design's ratio at the verification fidelity, and that fidelity
    /// as text, once the job succeeded (`None` for a job finished by a
    /// coordinator that did not store it).
    pub(crate) ratio: Option<(f64, String)>,
    /// The running job's phase (`search`, `re-ranking`, `refinement`,
    /// `verification`); empty otherwise.
    pub(crate) phase: String,
    /// The error of a failed job.
    pub(crate) error: String,
    /// Unix seconds.
    pub(crate) created: i64,
    /// Unix seconds.
    pub(crate) updated: i64,
}

/// A store failure (disk, corruption): the coordinator cannot go on safely.
///
/// The variants that carry another error print it in their message and do
/// not report it as their source, so a chain printed with `{:#}` names it
/// once.
#[derive(Debug, Error)]
pub enum StoreError {
    /// SQLite failed.
    #[error("job store: {0}")]
    Sqlite(rusqlite::Error),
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

impl From<rusqlite::Error> for StoreError {
    fn from(e: rusqlite::Error) -> StoreError {
        StoreError::Sqlite(e)
    }
}

impl StoreError {
    /// True when the store could not be written for lack of space.
    pub(crate) fn is_disk_full(&self) -> bool {
        matches!(
            self,
            StoreError::Sqlite(rusqlite::Error::SqliteFailure(e, _))
                if e.code == rusqlite::ErrorCode::DiskFull
        )
    }
}

/// The file name of the store inside the data directory.
pub(crate) const STORE_FILE: &str = "ftw.sqlite3";

/// The SHA-256 of `bytes`, in lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    ring::digest::digest(&ring::digest::SHA256, bytes)
        .as_ref()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Checks `bytes` against the digest stored with them (`None`: a row
/// written before digests were stored, accepted as it is).
fn verify(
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

/// Why an existing store file cannot be used, if it cannot: not a
/// database, `quick_check` not clean, or no `jobs` table.
fn check_existing(conn: &Connection) -> Result<(), String> {
    let lines: Vec<String> = (|| {
        let mut stmt = conn.prepare("PRAGMA quick_check")?;
        let rows = stmt.query_map([], |r| r.get::<_, String>(0))?;
        rows.collect::<rusqlite::Result<Vec<String>>>()
    })()
    .map_err(|e| e.to_string())?;
    if lines != ["ok"] {
        let text = lines.join("\n");
        let text: Vec<&str> = text
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .collect();
        let shown = text.len().min(4);
        let more = match text.len() - shown {
            0 => String::new(),
            n => format!("; and {n} more lines"),
        };
        return Err(format!(
            "SQLite's quick_check fails: {}{more}",
            text[..shown].join("; ")
        ));
    }
    let is_store: bool = conn
        .query_row(
            "SELECT COUNT(*) > 0 FROM sqlite_master WHERE type = 'table' AND name = 'jobs'",
            [],
            |r| r.get(0),
        )
        .map_err(|e| e.to_string())?;
    if !is_store {
        return Err("a database without a jobs table: not an ftw job store".to_string());
    }
    Ok(())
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

/// The SQL condition of a job that has not ended (queued or running).
const OPEN: &str = "state IN (1, 2)";

/// The store; all methods are safe to call from any thread.
pub(crate) struct Store {
    conn: Mutex<Connection>,
}

fn now() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64)
}

/// The stable key of a chromosome inside a job: its genes' exact bits in hex.
pub(crate) fn gene_key(genes: &[f64]) -> String {
    genes
        .iter()
        .map(|g| format!("{:016x}", g.to_bits()))
        .collect()
}

impl Store {
    /// Opens the store in directory `dir`: a new one where no store file
    /// exists, else the existing one once it passed the checks (not empty, a
    /// database, SQLite's `quick_check` clean, an FTW store).
    pub(crate) fn open(dir: &Path) -> Result<Store, StoreError> {
        std::fs::create_dir_all(dir).map_err(|e| StoreError::Corrupt {
            what: "data directory",
            reason: format!("{}: {e}", dir.display()),
        })?;
        let path = dir.join(STORE_FILE);
        let unusable = |reason: String| StoreError::Unusable {
            path: path.clone(),
            dir: dir.to_path_buf(),
            reason,
        };
        let fresh =
            match std::fs::metadata(&path) {
                Ok(m) if m.len() == 0 => return Err(unusable(
                    "the file is empty (0 bytes): the jobs it held are gone, and a fresh store \
                     is not started over it"
                        .to_string(),
                )),
                Ok(_) => false,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
                Err(e) => return Err(unusable(format!("cannot read it: {e}"))),
            };
        let conn = Connection::open(&path).map_err(|e| unusable(e.to_string()))?;
        if fresh {
            tracing::info!(file = %path.display(), "new job store");
        } else {
            check_existing(&conn).map_err(unusable)?;
        }
        conn.pragma_update(None, "journal_mode", "WAL")
            .map_err(|e| unusable(e.to_string()))?;
        conn.pragma_update(None, "synchronous", "FULL")?;
        conn.busy_timeout(std::time::Duration::from_secs(10))?;
        conn.execute_batch(
            "CREATE TABLE IF NOT EXISTS jobs (
                 seq INTEGER PRIMARY KEY AUTOINCREMENT,
                 id TEXT NOT NULL UNIQUE,
                 name TEXT NOT NULL,
                 spec TEXT NOT NULL,
                 format TEXT NOT NULL,
                 state INTEGER NOT NULL,
                 seed INTEGER NOT NULL,
                 generations_done INTEGER NOT NULL DEFAULT 0,
                 max_generations INTEGER NOT NULL,
                 best_fitness REAL NOT NULL DEFAULT 0,
                 error TEXT NOT NULL DEFAULT '',
                 created INTEGER NOT NULL,
                 updated INTEGER NOT NULL
             );
             CREATE TABLE IF NOT EXISTS generations (
                 job_id TEXT NOT NULL,
                 generation INTEGER NOT NULL,
                 state TEXT NOT NULL,
                 digest TEXT,
                 PRIMARY KEY (job_id, generation)
             );
             CREATE TABLE IF NOT EXISTS evaluations (
                 job_id TEXT NOT NULL,
                 key TEXT NOT NULL,
                 result TEXT NOT NULL,
                 digest TEXT,
                 PRIMARY KEY (job_id, key)
             );
             CREATE TABLE IF NOT EXISTS results (
                 job_id TEXT NOT NULL,
                 name TEXT NOT NULL,
                 content BLOB NOT NULL,
                 digest TEXT,
                 PRIMARY KEY (job_id, name)
             );",
        )?;
        // Stores written before the verified ratio was kept get its
        // columns (their finished jobs show none).
        for (column, kind) in [
            ("ratio", "REAL"),
            ("verification", "TEXT"),
            ("phase", "TEXT"),
        ] {
            let has: bool = conn.query_row(
                "SELECT COUNT(*) > 0 FROM pragma_table_info('jobs') WHERE name = ?1",
                params![column],
                |r| r.get(0),
            )?;
            if !has {
                conn.execute_batch(&format!("ALTER TABLE jobs ADD COLUMN {column} {kind}"))?;
            }
        }
        // Stores written before digests were kept get the column (their
        // old rows stay unverified).
        for table in ["generations", "evaluations", "results"] {
            let has: bool = conn.query_row(
                &format!(
                    "SELECT COUNT(*) > 0 FROM pragma_table_info('{table}') WHERE name = 'digest'"
                ),
                [],
                |r| r.get(0),
            )?;
            if !has {
                conn.execute_batch(&format!("ALTER TABLE {table} ADD COLUMN digest TEXT"))?;
            }
        }
        Ok(Store {
            conn: Mutex::new(conn),
        })
    }

    fn conn(&self) -> std::sync::MutexGuard<'_, Connection> {
        // A panic while holding the lock leaves SQLite consistent (every write
        // is a statement or a transaction), so a poisoned lock is usable.
        self.conn.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Stores a new job and returns its row.
    pub(crate) fn insert_job(
        &self,
        name: &str,
        spec: &str,
        format: &str,
        seed: u64,
        max_generations: u64,
    ) -> Result<JobRow, StoreError> {
        let conn = self.conn();
        let t = now();
        let tx = conn.unchecked_transaction()?;
        tx.execute(
            "INSERT INTO jobs (id, name, spec, format, state, seed, max_generations, created, updated)
             VALUES ('', ?1, ?2, ?3, ?4, ?5, ?6, ?7, ?7)",
            params![name, spec, format, state_code(JobState::Queued), seed as i64, max_generations as i64, t],
        )?;
        let seq = tx.last_insert_rowid();
        let id = format!("job-{seq}");
        tx.execute("UPDATE jobs SET id = ?1 WHERE seq = ?2", params![id, seq])?;
        tx.commit()?;
        drop(conn);
        self.job(&id)?.ok_or(StoreError::Corrupt {
            what: "jobs",
            reason: "inserted job vanished".into(),
        })
    }

    fn row(r: &rusqlite::Row<'_>) -> rusqlite::Result<JobRow> {
        Ok(JobRow {
            id: r.get(0)?,
            name: r.get(1)?,
            spec: r.get(2)?,
            format: r.get(3)?,
            state: state_of_code(r.get(4)?),
            seed: r.get::<_, i64>(5)? as u64,
            generations_done: r.get::<_, i64>(6)? as u64,
            max_generations: r.get::<_, i64>(7)? as u64,
            best_fitness: r.get(8)?,
            error: r.get(9)?,
            created: r.get(10)?,
            updated: r.get(11)?,
            ratio: match (
                r.get::<_, Option<f64>>(12)?,
                r.get::<_, Option<String>>(13)?,
            ) {
                (Some(x), v) => Some((x, v.unwrap_or_default())),
                (None, _) => None,
            },
            phase: r.get::<_, Option<String>>(14)?.unwrap_or_default(),
        })
    }

    const COLUMNS: &'static str = "id, name, spec, format, state, seed, generations_done, \
         max_generations, best_fitness, error, created, updated, ratio, verification, phase";

    /// One job.
    pub(crate) fn job(&self, id: &str) -> Result<Option<JobRow>, StoreError> {
        let conn = self.conn();
        let sql = format!("SELECT {} FROM jobs WHERE id = ?1", Self::COLUMNS);
        Ok(conn.query_row(&sql, params![id], Self::row).optional()?)
    }

    /// Every job, newest first.
    pub(crate) fn jobs(&self) -> Result<Vec<JobRow>, StoreError> {
        let conn = self.conn();
        let sql = format!("SELECT {} FROM jobs ORDER BY seq DESC", Self::COLUMNS);
        let mut stmt = conn.prepare(&sql)?;
        let rows = stmt.query_map([], Self::row)?;
        Ok(rows.collect::<Result<_, _>>()?)
    }

    /// Every job that has not ended, oldest first (resumed on start).
    pub(crate) fn unfinished_jobs(&self) -> Result<Vec<JobRow>, StoreError> {
        Ok(self
            .jobs()?
            .into_iter()
            .rev()
            .filter(|j| !j.state.is_final())
            .collect())
    }

    /// Sets a job's state (and error text), unless the job already ended: a
    /// final state (succeeded, failed, cancelled) is never changed, so a
    /// cancel that lands while the job thread starts, stores a generation or
    /// finishes cannot be overwritten (nor overwrite a success). True when
    /// the state was set.
    pub(crate) fn set_state(
        &self,
        id: &str,
        state: JobState,
        error: &str,
    ) -> Result<bool, StoreError> {
        let changed = self.conn().execute(
            &format!(
                "UPDATE jobs SET state = ?1, error = ?2, updated = ?3 WHERE id = ?4 AND {OPEN}"
            ),
            params![state_code(state), error, now(), id],
        )?;
        Ok(changed > 0)
    }

    /// Stores a finished generation and the job's progress, atomically.
    pub(crate) fn save_generation(
        &self,
        id: &str,
        state: &GenerationState,
    ) -> Result<(), StoreError> {
        let text = serde_json::to_string(state).map_err(|e| StoreError::Corrupt {
            what: "generation",
            reason: e.to_string(),
        })?;
        let conn = self.conn();
        let tx = conn.unchecked_transaction()?;
        tx.execute(
            "INSERT OR REPLACE INTO generations (job_id, generation, state, digest)
             VALUES (?1, ?2, ?3, ?4)",
            params![
                id,
                state.generation as i64,
                text,
                sha256_hex(text.as_bytes())
            ],
        )?;
        tx.execute(
            &format!(
                "UPDATE jobs SET state = ?1, generations_done = ?2, best_fitness = ?3, updated = ?4
                 WHERE id = ?5 AND {OPEN}"
            ),
            params![
                state_code(JobState::Running),
                state.generation as i64 + 1,
                state.best.fitness,
                now(),
                id
            ],
        )?;
        tx.commit()?;
        Ok(())
    }

    /// The last finished generation of a job.
    pub(crate) fn last_generation(&self, id: &str) -> Result<Option<GenerationState>, StoreError> {
        let row: Option<(i64, String, Option<String>)> = self
            .conn()
            .query_row(
                "SELECT generation, state, digest FROM generations WHERE job_id = ?1
                 ORDER BY generation DESC LIMIT 1",
                params![id],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )
            .optional()?;
        row.map(|(generation, t, digest)| {
            verify(
                t.as_bytes(),
                digest.as_deref(),
                || format!("generation {generation}"),
                id,
            )?;
            serde_json::from_str(&t).map_err(|e| StoreError::Corrupt {
                what: "generation",
                reason: e.to_string(),
            })
        })
        .transpose()
    }

    /// Stores permanent evaluation results of a job (transient ones are not
    /// results and are skipped).
    pub(crate) fn save_evaluations(
        &self,
        id: &str,
        results: &[(String, Evaluation)],
    ) -> Result<(), StoreError> {
        let conn = self.conn();
        let tx = conn.unchecked_transaction()?;
        {
            let mut stmt = tx.prepare(
                "INSERT OR IGNORE INTO evaluations (job_id, key, result, digest)
                 VALUES (?1, ?2, ?3, ?4)",
            )?;
            for (key, e) in results {
                if e.as_ref().err().is_some_and(|e| !e.is_permanent()) {
                    continue;
                }
                let text = serde_json::to_string(e).map_err(|e| StoreError::Corrupt {
                    what: "evaluation",
                    reason: e.to_string(),
                })?;
                stmt.execute(params![id, key, text, sha256_hex(text.as_bytes())])?;
            }
        }
        tx.commit()?;
        Ok(())
    }

    /// Every stored evaluation of a job, by gene key.
    pub(crate) fn evaluations(
        &self,
        id: &str,
    ) -> Result<std::collections::HashMap<String, Evaluation>, StoreError> {
        let conn = self.conn();
        let mut stmt =
            conn.prepare("SELECT key, result, digest FROM evaluations WHERE job_id = ?1")?;
        let rows = stmt.query_map(params![id], |r| {
            Ok((
                r.get::<_, String>(0)?,
                r.get::<_, String>(1)?,
                r.get::<_, Option<String>>(2)?,
            ))
        })?;
        let mut out = std::collections::HashMap::new();
        for row in rows {
            let (k, t, digest) = row?;
            verify(
                t.as_bytes(),
                digest.as_deref(),
                || format!("evaluation {k}"),
                id,
            )?;
            let e: Evaluation = serde_json::from_str(&t).map_err(|e| StoreError::Corrupt {
                what: "evaluation",
                reason: e.to_string(),
            })?;
            out.insert(k, e);
        }
        Ok(out)
    }

    /// The number of stored evaluations of a job.
    pub(crate) fn evaluation_count(&self, id: &str) -> Result<u64, StoreError> {
        Ok(self.conn().query_row(
            "SELECT COUNT(*) FROM evaluations WHERE job_id = ?1",
            params![id],
            |r| r.get::<_, i64>(0),
        )? as u64)
    }

    /// Stores the result files and marks the job succeeded, atomically;
    /// nothing is stored, and false returned, when the job already ended
    /// (cancelled while it finished).
    pub(crate) fn finish_job(
        &self,
        id: &str,
        files: &[(String, String)],
        ratio: f64,
        verification: &str,
    ) -> Result<bool, StoreError> {
        let conn = self.conn();
        let tx = conn.unchecked_transaction()?;
        let open: bool = tx.query_row(
            &format!("SELECT COUNT(*) > 0 FROM jobs WHERE id = ?1 AND {OPEN}"),
            params![id],
            |r| r.get(0),
        )?;
        if !open {
            return Ok(false);
        }
        for (name, content) in files {
            tx.execute(
                "INSERT OR REPLACE INTO results (job_id, name, content, digest)
                 VALUES (?1, ?2, ?3, ?4)",
                params![id, name, content.as_bytes(), sha256_hex(content.as_bytes())],
            )?;
        }
        tx.execute(
            "UPDATE jobs SET state = ?1, updated = ?2, ratio = ?3, verification = ?4 WHERE id = ?5",
            params![
                state_code(JobState::Succeeded),
                now(),
                ratio,
                verification,
                id
            ],
        )?;
        tx.commit()?;
        Ok(true)
    }

    /// Records the running job's phase (shown while it runs).
    pub(crate) fn set_phase(&self, id: &str, phase: &str) -> Result<(), StoreError> {
        self.conn().execute(
            "UPDATE jobs SET phase = ?1 WHERE id = ?2",
            params![phase, id],
        )?;
        Ok(())
    }

    /// The result files of a job, in the order they were stored.
    /// Each checked against its stored SHA-256 ([`StoreError::DataLoss`]
    /// on a mismatch); returned with it.
    pub(crate) fn results(&self, id: &str) -> Result<Vec<ResultFile>, StoreError> {
        let conn = self.conn();
        let mut stmt = conn.prepare(
            "SELECT name, content, digest FROM results WHERE job_id = ?1 ORDER BY rowid",
        )?;
        let rows = stmt.query_map(params![id], |r| {
            Ok((
                r.get::<_, String>(0)?,
                r.get::<_, Vec<u8>>(1)?,
                r.get::<_, Option<String>>(2)?,
            ))
        })?;
        let mut out = Vec::new();
        for row in rows {
            let (name, content, digest) = row?;
            verify(
                &content,
                digest.as_deref(),
                || format!("result file {name}"),
                id,
            )?;
            let sha256 = digest.unwrap_or_else(|| sha256_hex(&content));
            out.push(ResultFile {
                name,
                content,
                sha256,
            });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_designer::{Chromosome, EvalError, FitnessRecord, GenerationStats, Scored};

    fn state(generation: u64) -> GenerationState {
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
        }
    }

    #[test]
    fn jobs_generations_and_evaluations_survive_reopening_exactly() {
        let dir = tempfile::tempdir().unwrap();
        let id = {
            let store = Store::open(dir.path()).unwrap();
            let job = store.insert_job("t", "seed = 1", "toml", 7, 10).unwrap();
            assert_eq!(job.state, JobState::Queued);
            store.save_generation(&job.id, &state(0)).unwrap();
            store.save_generation(&job.id, &state(1)).unwrap();
            let rec = Ok(FitnessRecord {
                s_f: 0.1,
                s_0max: 0.7,
                ratio: 0.1 / 0.7,
            });
            store
                .save_evaluations(
                    &job.id,
                    &[
                        ("a".into(), rec.clone()),
                        (
                            "a".into(),
                            Ok(FitnessRecord {
                                s_f: 9.0,
                                s_0max: 9.0,
                                ratio: 1.0,
                            }),
                        ),
                        ("b".into(), Err(EvalError::Unavailable("lost".into()))),
                        ("c".into(), Err(EvalError::Decode("bad".into()))),
                    ],
                )
                .unwrap();
            job.id
        };
        let store = Store::open(dir.path()).unwrap();
        let job = store.job(&id).unwrap().unwrap();
        assert_eq!(job.state, JobState::Running);
        assert_eq!(job.generations_done, 2);
        assert_eq!(store.last_generation(&id).unwrap().unwrap(), state(1));
        let evals = store.evaluations(&id).unwrap();
        assert_eq!(evals.len(), 2, "the transient error is not a result");
        assert_eq!(
            evals["a"].as_ref().unwrap().ratio,
            0.1 / 0.7,
            "first result kept"
        );
        assert_eq!(store.unfinished_jobs().unwrap().len(), 1);
        store
            .finish_job(
                &id,
                &[("result.json".into(), "{}\n".into())],
                0.25,
                "grid 0.05",
            )
            .unwrap();
        assert!(store.unfinished_jobs().unwrap().is_empty());
        assert_eq!(
            store.results(&id).unwrap(),
            vec![ResultFile {
                name: "result.json".into(),
                content: b"{}\n".to_vec(),
                sha256: sha256_hex(b"{}\n"),
            }]
        );
    }

    /// Found by the Python client's test: a cancel answered CANCELLED, then
    /// the job thread, starting, stored RUNNING over it. A final state is
    /// final for every writer: the start, a generation, the result files.
    #[test]
    fn a_final_state_is_never_overwritten() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).unwrap();
        let job = store.insert_job("t", "seed = 1", "toml", 7, 10).unwrap();
        assert!(store.set_state(&job.id, JobState::Cancelled, "").unwrap());
        assert!(!store.set_state(&job.id, JobState::Running, "").unwrap());
        store.save_generation(&job.id, &state(0)).unwrap();
        assert!(!store
            .finish_job(
                &job.id,
                &[("result.json".into(), "{}\n".into())],
                0.25,
                "grid 0.05"
            )
            .unwrap());
        assert!(!store.set_state(&job.id, JobState::Failed, "late").unwrap());
        let row = store.job(&job.id).unwrap().unwrap();
        assert_eq!(row.state, JobState::Cancelled);
        assert_eq!(row.error, "");
        assert!(
            store.results(&job.id).unwrap().is_empty(),
            "no files of a cancelled job"
        );

        let done = store.insert_job("u", "seed = 1", "toml", 7, 10).unwrap();
        assert!(store
            .finish_job(
                &done.id,
                &[("result.json".into(), "{}\n".into())],
                0.25,
                "grid 0.05"
            )
            .unwrap());
        assert!(
            !store.set_state(&done.id, JobState::Cancelled, "").unwrap(),
            "a cancel that lands after the success does not overwrite it"
        );
        assert_eq!(
            store.job(&done.id).unwrap().unwrap().state,
            JobState::Succeeded
        );
    }

    #[test]
    fn gene_keys_tell_apart_neighbouring_floats() {
        let a = 1.0f64;
        let b = f64::from_bits(a.to_bits() + 1);
        assert_ne!(gene_key(&[a]), gene_key(&[b]));
        assert_eq!(gene_key(&[a, b]).len(), 32);
    }
}
