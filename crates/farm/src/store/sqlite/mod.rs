//! [`SqliteStore`]: the job store in SQLite (bundled), in WAL mode with
//! `synchronous = FULL`, so a write that returned survives a SIGKILL or a
//! power cut.
//!
//! Tables:
//! - `jobs`: one row per submitted job (its spec text, state, progress),
//!   under the SHA-256 of all its fields ([`job_digest`]), rewritten with
//!   every change inside the transaction that makes it;
//! - `generations`: every finished generation of every job, as the exact
//!   JSON of a [`GenerationState`] (shortest round-trip floats);
//! - `evaluations`: every permanent evaluation result of a job, keyed by
//!   the text form of its [`EvaluationKey`];
//! - `results`: the files of a succeeded job.
//!
//! Nothing damaged is served or silently replaced: every job row,
//! generation record, evaluation and result file is stored with its SHA-256
//! and checked on every read (a mismatch is [`StoreError::DataLoss`], the
//! gRPC `DATA_LOSS`, naming the job); an existing file that is empty, not a
//! database, or fails SQLite's `quick_check` is refused at start, naming the
//! file (a fresh store is made only where no file exists). `ftw store check
//! DIR` ([`repair`]) checks a store to the last byte; `ftw store recover
//! DIR` ([`recover`], reading damaged pages through `salvage.rs`) rebuilds a
//! damaged one from what is intact and says what it lost.

mod dump;
pub(crate) mod recover;
pub(crate) mod repair;
mod salvage;

pub(super) use super::record::job_digest;
use super::record::{check_digest, checked_row, format_name, format_of, state_code, state_of_code};
use super::{
    is_kept, now, EvaluationKey, JobRow, JobStore, NewJob, ResultFile, StoreError, Verified,
};
use crate::digest::sha256_hex;
use crate::job_state::JobState;
use ftw_designer::{Evaluation, GenerationState};
use rusqlite::{params, Connection, OptionalExtension, Transaction};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Mutex;

/// The file name of the store inside the data directory.
pub(crate) const STORE_FILE: &str = "ftw.sqlite3";

impl From<rusqlite::Error> for StoreError {
    fn from(e: rusqlite::Error) -> StoreError {
        match &e {
            rusqlite::Error::SqliteFailure(f, _) if f.code == rusqlite::ErrorCode::DiskFull => {
                StoreError::DiskFull(e.to_string())
            }
            _ => StoreError::Backend(e.to_string()),
        }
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

/// The store; all methods are safe to call from any thread.
pub(crate) struct SqliteStore {
    conn: Mutex<Connection>,
}

/// The `jobs` columns of [`SqliteStore::COLUMNS`] and `digest` as a store
/// of any age has them (NULL for columns added since).
pub(super) fn job_columns(conn: &Connection) -> String {
    let has = |c: &str| -> bool {
        conn.query_row(
            "SELECT COUNT(*) > 0 FROM pragma_table_info('jobs') WHERE name = ?1",
            params![c],
            |r| r.get(0),
        )
        .unwrap_or(false)
    };
    (SqliteStore::COLUMNS.to_string() + ", digest")
        .split(',')
        .map(str::trim)
        .map(|c| {
            if ["ratio", "verification", "phase", "digest"].contains(&c) && !has(c) {
                "NULL".to_string()
            } else {
                c.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The job `id` as stored, checked against its digest.
pub(super) fn read_checked(conn: &Connection, id: &str) -> Result<Option<JobRow>, StoreError> {
    let sql = format!(
        "SELECT {}, digest FROM jobs WHERE id = ?1",
        SqliteStore::COLUMNS
    );
    let row = conn
        .query_row(&sql, params![id], |r| {
            Ok((SqliteStore::row(r)?, r.get::<_, Option<String>>(15)?))
        })
        .optional()?;
    row.map(|(row, digest)| checked_row(row, digest))
        .transpose()
}

/// The job `id` if it exists and has not ended (the lifecycle's rule, read
/// inside the transaction that writes), checked against its digest.
fn open_row(tx: &Transaction<'_>, id: &str) -> Result<Option<JobRow>, StoreError> {
    Ok(read_checked(tx, id)?.filter(|r| !r.state.is_final()))
}

/// Writes the changing fields of `row` (state, progress, error, times,
/// ratio, phase) over the stored row, with the digest of the whole.
pub(super) fn write_row(conn: &Connection, row: &JobRow) -> Result<(), StoreError> {
    conn.execute(
        "UPDATE jobs SET state = ?1, generations_done = ?2, best_fitness = ?3, error = ?4,
             updated = ?5, ratio = ?6, verification = ?7, phase = ?8, digest = ?9
         WHERE id = ?10",
        params![
            state_code(row.state),
            row.generations_done as i64,
            row.best_fitness,
            row.error,
            row.updated,
            row.verified.as_ref().map(|v| v.ratio),
            row.verified.as_ref().map(|v| v.fidelity.clone()),
            row.phase,
            job_digest(row),
            row.id
        ],
    )?;
    Ok(())
}

impl SqliteStore {
    /// Opens the store in directory `dir`: a new one where no store file
    /// exists, else the existing one once it passed the checks (not empty, a
    /// database, SQLite's `quick_check` clean, an FTW store).
    pub(crate) fn open(dir: &Path) -> Result<SqliteStore, StoreError> {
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
                 updated INTEGER NOT NULL,
                 digest TEXT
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
        for table in ["jobs", "generations", "evaluations", "results"] {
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
        Ok(SqliteStore {
            conn: Mutex::new(conn),
        })
    }

    fn conn(&self) -> std::sync::MutexGuard<'_, Connection> {
        // A panic while holding the lock leaves SQLite consistent (every write
        // is a statement or a transaction), so a poisoned lock is usable.
        self.conn.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn row(r: &rusqlite::Row<'_>) -> rusqlite::Result<JobRow> {
        Self::row_at(r, 0)
    }

    /// The job of a row whose [`Self::COLUMNS`] begin at column `at`.
    fn row_at(r: &rusqlite::Row<'_>, at: usize) -> rusqlite::Result<JobRow> {
        Ok(JobRow {
            id: r.get(at)?,
            name: r.get(at + 1)?,
            spec: r.get(at + 2)?,
            format: format_of(&r.get::<_, String>(at + 3)?),
            state: state_of_code(r.get(at + 4)?),
            seed: r.get::<_, i64>(at + 5)? as u64,
            generations_done: r.get::<_, i64>(at + 6)? as u64,
            max_generations: r.get::<_, i64>(at + 7)? as u64,
            best_fitness: r.get(at + 8)?,
            error: r.get(at + 9)?,
            created: r.get(at + 10)?,
            updated: r.get(at + 11)?,
            verified: match (
                r.get::<_, Option<f64>>(at + 12)?,
                r.get::<_, Option<String>>(at + 13)?,
            ) {
                (Some(ratio), fidelity) => Some(Verified {
                    ratio,
                    fidelity: fidelity.unwrap_or_default(),
                }),
                (None, _) => None,
            },
            phase: r.get::<_, Option<String>>(at + 14)?.unwrap_or_default(),
        })
    }

    const COLUMNS: &'static str = "id, name, spec, format, state, seed, generations_done, \
         max_generations, best_fitness, error, created, updated, ratio, verification, phase";

    /// Writes a job row as it is, with its number `seq` (`ftw store recover`).
    fn insert_row(conn: &Connection, seq: i64, row: &JobRow) -> rusqlite::Result<()> {
        conn.execute(
            "INSERT INTO jobs (seq, id, name, spec, format, state, seed, generations_done,
                 max_generations, best_fitness, error, created, updated, ratio, verification, phase)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16)",
            params![
                seq,
                row.id,
                row.name,
                row.spec,
                format_name(row.format),
                state_code(row.state),
                row.seed as i64,
                row.generations_done as i64,
                row.max_generations as i64,
                row.best_fitness,
                row.error,
                row.created,
                row.updated,
                row.verified.as_ref().map(|v| v.ratio),
                row.verified.as_ref().map(|v| v.fidelity.clone()),
                row.phase,
            ],
        )?;
        Ok(())
    }
}

impl JobStore for SqliteStore {
    fn insert_job(&self, job: NewJob<'_>) -> Result<JobRow, StoreError> {
        let conn = self.conn();
        let t = now();
        let tx = conn.unchecked_transaction()?;
        tx.execute(
            "INSERT INTO jobs (id, name, spec, format, state, seed, max_generations, created, updated)
             VALUES ('', ?1, ?2, ?3, ?4, ?5, ?6, ?7, ?7)",
            params![
                job.name,
                job.spec,
                format_name(job.format),
                state_code(JobState::Queued),
                job.seed as i64,
                job.max_generations as i64,
                t
            ],
        )?;
        let seq = tx.last_insert_rowid();
        let id = format!("job-{seq}");
        tx.execute("UPDATE jobs SET id = ?1 WHERE seq = ?2", params![id, seq])?;
        let row = read_checked(&tx, &id)?.ok_or(StoreError::Corrupt {
            what: "jobs",
            reason: "inserted job vanished".into(),
        })?;
        write_row(&tx, &row)?;
        tx.commit()?;
        Ok(row)
    }

    fn job(&self, id: &str) -> Result<Option<JobRow>, StoreError> {
        read_checked(&self.conn(), id)
    }

    fn jobs(&self) -> Result<Vec<JobRow>, StoreError> {
        let conn = self.conn();
        let sql = format!(
            "SELECT {}, digest FROM jobs ORDER BY seq DESC",
            Self::COLUMNS
        );
        let mut stmt = conn.prepare(&sql)?;
        let rows = stmt.query_map([], |r| Ok((Self::row(r)?, r.get::<_, Option<String>>(15)?)))?;
        let mut out = Vec::new();
        for row in rows {
            let (row, digest) = row?;
            out.push(checked_row(row, digest)?);
        }
        Ok(out)
    }

    fn set_state(&self, id: &str, state: JobState, error: &str) -> Result<bool, StoreError> {
        let conn = self.conn();
        let tx = conn.unchecked_transaction()?;
        let Some(mut row) = open_row(&tx, id)? else {
            return Ok(false);
        };
        row.state = state;
        row.error = error.to_string();
        row.updated = now();
        write_row(&tx, &row)?;
        tx.commit()?;
        Ok(true)
    }

    fn set_phase(&self, id: &str, phase: &str) -> Result<(), StoreError> {
        let conn = self.conn();
        let tx = conn.unchecked_transaction()?;
        if let Some(mut row) = read_checked(&tx, id)? {
            row.phase = phase.to_string();
            write_row(&tx, &row)?;
        }
        tx.commit()?;
        Ok(())
    }

    fn save_generation(&self, id: &str, state: &GenerationState) -> Result<(), StoreError> {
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
        if let Some(mut row) = open_row(&tx, id)? {
            row.state = JobState::Running;
            row.generations_done = state.generation + 1;
            row.best_fitness = state.best.fitness;
            row.updated = now();
            write_row(&tx, &row)?;
        }
        tx.commit()?;
        Ok(())
    }

    fn last_generation(&self, id: &str) -> Result<Option<GenerationState>, StoreError> {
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
            check_digest(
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

    fn save_evaluations(
        &self,
        id: &str,
        results: &[(EvaluationKey, Evaluation)],
    ) -> Result<(), StoreError> {
        let conn = self.conn();
        let tx = conn.unchecked_transaction()?;
        {
            let mut stmt = tx.prepare(
                "INSERT OR IGNORE INTO evaluations (job_id, key, result, digest)
                 VALUES (?1, ?2, ?3, ?4)",
            )?;
            for (key, e) in results.iter().filter(|(_, e)| is_kept(e)) {
                let text = serde_json::to_string(e).map_err(|e| StoreError::Corrupt {
                    what: "evaluation",
                    reason: e.to_string(),
                })?;
                stmt.execute(params![
                    id,
                    key.to_text(),
                    text,
                    sha256_hex(text.as_bytes())
                ])?;
            }
        }
        tx.commit()?;
        Ok(())
    }

    fn evaluations(&self, id: &str) -> Result<HashMap<EvaluationKey, Evaluation>, StoreError> {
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
        let mut out = HashMap::new();
        for row in rows {
            let (k, t, digest) = row?;
            check_digest(
                t.as_bytes(),
                digest.as_deref(),
                || format!("evaluation {k}"),
                id,
            )?;
            let key = EvaluationKey::from_text(&k).ok_or_else(|| StoreError::Corrupt {
                what: "evaluation key",
                reason: format!("{k:?} is not a key"),
            })?;
            let e: Evaluation = serde_json::from_str(&t).map_err(|e| StoreError::Corrupt {
                what: "evaluation",
                reason: e.to_string(),
            })?;
            out.insert(key, e);
        }
        Ok(out)
    }

    fn evaluation_count(&self, id: &str) -> Result<u64, StoreError> {
        Ok(self.conn().query_row(
            "SELECT COUNT(*) FROM evaluations WHERE job_id = ?1",
            params![id],
            |r| r.get::<_, i64>(0),
        )? as u64)
    }

    fn evaluation_counts(&self) -> Result<HashMap<String, u64>, StoreError> {
        let conn = self.conn();
        let mut q = conn.prepare("SELECT job_id, COUNT(*) FROM evaluations GROUP BY job_id")?;
        let rows = q.query_map([], |r| {
            Ok((r.get::<_, String>(0)?, r.get::<_, i64>(1)? as u64))
        })?;
        let mut counts = HashMap::new();
        for row in rows {
            let (id, n) = row?;
            counts.insert(id, n);
        }
        Ok(counts)
    }

    fn finish_job(
        &self,
        id: &str,
        files: &[(String, String)],
        verified: &Verified,
    ) -> Result<bool, StoreError> {
        let conn = self.conn();
        let tx = conn.unchecked_transaction()?;
        let Some(mut row) = open_row(&tx, id)? else {
            return Ok(false);
        };
        for (name, content) in files {
            tx.execute(
                "INSERT OR REPLACE INTO results (job_id, name, content, digest)
                 VALUES (?1, ?2, ?3, ?4)",
                params![id, name, content.as_bytes(), sha256_hex(content.as_bytes())],
            )?;
        }
        row.state = JobState::Succeeded;
        row.updated = now();
        row.verified = Some(verified.clone());
        write_row(&tx, &row)?;
        tx.commit()?;
        Ok(true)
    }

    fn delete_job(&self, id: &str) -> Result<bool, StoreError> {
        let conn = self.conn();
        let tx = conn.unchecked_transaction()?;
        // A damaged row is not removed (its error says so): `store check`
        // and `recover` are the tools for it.
        match read_checked(&tx, id)? {
            Some(row) if row.state.is_final() => {}
            _ => return Ok(false),
        }
        for table in ["generations", "evaluations", "results"] {
            tx.execute(
                &format!("DELETE FROM {table} WHERE job_id = ?1"),
                params![id],
            )?;
        }
        // `seq` is AUTOINCREMENT: `sqlite_sequence` keeps the highest, so
        // the id is not given again.
        tx.execute("DELETE FROM jobs WHERE id = ?1", params![id])?;
        tx.commit()?;
        Ok(true)
    }

    fn results(&self, id: &str) -> Result<Vec<ResultFile>, StoreError> {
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
            check_digest(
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
