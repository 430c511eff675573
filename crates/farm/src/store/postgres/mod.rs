//! [`PostgresStore`]: the job store in a PostgreSQL database
//! (`ftw coordinator --store postgres://...`), with the SQLite store's
//! tables and guarantees:
//! - every job row, generation record, evaluation and result file is
//!   stored with its SHA-256 (the same digests as in SQLite, `record.rs`)
//!   and checked on every read; a mismatch is [`StoreError::DataLoss`];
//! - every write that touches more than one row is one transaction, and a
//!   job row is read `FOR UPDATE` inside the transaction that rewrites it;
//!   the writes that move a job on add `state NOT IN (final states)` to
//!   their `UPDATE`, so a final state is never overwritten;
//! - job ids `job-N` come from a counter row (`ftw_meta`) raised in the
//!   inserting transaction: never given twice, also after a delete;
//! - a server that cannot be reached (stopped, restarting, the network
//!   gone) answers [`StoreError::Unavailable`], and a full disk
//!   [`StoreError::DiskFull`]: the coordinator pauses its jobs on both and
//!   goes on when the database is back (`connection.rs`).
//!
//! The schema is made on open where the database has none; a database
//! with a `jobs` table but no `ftw_meta` is not an FTW store and is refused.
//!
//! Several coordinators may share one database: one leads, the others
//! stand by (`lead.rs`); the leader's store is opened with its fencing
//! token ([`PostgresStore::open_leading`]) and every writing transaction
//! checks it first, so a coordinator that lost the lead writes nothing.

mod connection;
mod dump;
pub(crate) mod lead;
pub mod testing;

use super::record::{
    check_digest, checked_row, format_name, format_of, job_digest, state_code, state_of_code,
};
use super::{
    is_kept, now, EvaluationKey, JobRow, JobStore, NewJob, ResultFile, StoreError, Verified,
};
use crate::digest::sha256_hex;
use crate::job_state::JobState;
use connection::Connection;
use ftw_designer::{Evaluation, GenerationState};
use postgres::{GenericClient, Row};
use std::collections::{HashMap, HashSet};

/// The schema; `IF NOT EXISTS` throughout, run under an advisory lock so
/// that two coordinators opening one empty database do not race.
const SCHEMA: &str = "
    CREATE TABLE IF NOT EXISTS ftw_meta (
        key TEXT PRIMARY KEY,
        value BIGINT NOT NULL
    );
    INSERT INTO ftw_meta (key, value) VALUES ('last_job', 0) ON CONFLICT DO NOTHING;
    CREATE TABLE IF NOT EXISTS jobs (
        seq BIGINT PRIMARY KEY,
        id TEXT NOT NULL UNIQUE,
        name TEXT NOT NULL,
        spec TEXT NOT NULL,
        format TEXT NOT NULL,
        state BIGINT NOT NULL,
        seed BIGINT NOT NULL,
        generations_done BIGINT NOT NULL,
        max_generations BIGINT NOT NULL,
        best_fitness DOUBLE PRECISION NOT NULL,
        error TEXT NOT NULL,
        created BIGINT NOT NULL,
        updated BIGINT NOT NULL,
        ratio DOUBLE PRECISION,
        verification TEXT,
        phase TEXT NOT NULL,
        digest TEXT NOT NULL
    );
    CREATE TABLE IF NOT EXISTS generations (
        job_id TEXT NOT NULL,
        generation BIGINT NOT NULL,
        state TEXT NOT NULL,
        digest TEXT NOT NULL,
        PRIMARY KEY (job_id, generation)
    );
    CREATE TABLE IF NOT EXISTS evaluations (
        job_id TEXT NOT NULL,
        key TEXT NOT NULL,
        result TEXT NOT NULL,
        digest TEXT NOT NULL,
        PRIMARY KEY (job_id, key)
    );
    CREATE TABLE IF NOT EXISTS results (
        job_id TEXT NOT NULL,
        position BIGINT NOT NULL,
        name TEXT NOT NULL,
        content BYTEA NOT NULL,
        digest TEXT NOT NULL,
        PRIMARY KEY (job_id, name)
    );";

/// The advisory lock key of the schema's creation ("ftw" in ASCII).
const SCHEMA_LOCK: i64 = 0x667477;

/// The job columns in [`job_of`]'s order, then the digest.
const COLUMNS: &str = "id, name, spec, format, state, seed, generations_done, max_generations, \
     best_fitness, error, created, updated, ratio, verification, phase, digest";

/// The final states' numbers, for the guards in SQL.
const FINAL: &str = "(3, 4, 5)";

/// The store; all methods are safe to call from any thread, async tasks
/// included.
pub(crate) struct PostgresStore {
    conn: Connection,
    /// The epoch this coordinator leads at, checked by every write
    /// (`None`: a store opened without the lead, by `ftw store migrate`
    /// and the tests).
    fence: Option<i64>,
}

/// Inside a writing transaction: the lead's fencing check, when the store
/// has a lead.
fn fenced(c: &mut impl GenericClient, fence: Option<i64>) -> Result<(), StoreError> {
    match fence {
        Some(epoch) => lead::check_fence(c, epoch),
        None => Ok(()),
    }
}

/// A job row of [`COLUMNS`], checked against its digest.
fn job_of(r: &Row) -> Result<JobRow, StoreError> {
    let row = JobRow {
        id: r.try_get(0)?,
        name: r.try_get(1)?,
        spec: r.try_get(2)?,
        format: format_of(r.try_get(3)?),
        state: state_of_code(r.try_get(4)?),
        seed: r.try_get::<_, i64>(5)? as u64,
        generations_done: r.try_get::<_, i64>(6)? as u64,
        max_generations: r.try_get::<_, i64>(7)? as u64,
        best_fitness: r.try_get(8)?,
        error: r.try_get(9)?,
        created: r.try_get(10)?,
        updated: r.try_get(11)?,
        verified: match r.try_get::<_, Option<f64>>(12)? {
            Some(ratio) => Some(Verified {
                ratio,
                fidelity: r.try_get::<_, Option<String>>(13)?.unwrap_or_default(),
            }),
            None => None,
        },
        phase: r.try_get(14)?,
    };
    checked_row(row, Some(r.try_get(15)?))
}

/// The job `id`, checked; `lock` reads it `FOR UPDATE` (inside a writing
/// transaction).
fn read_job(
    c: &mut impl GenericClient,
    id: &str,
    lock: bool,
) -> Result<Option<JobRow>, StoreError> {
    let sql = format!(
        "SELECT {COLUMNS} FROM jobs WHERE id = $1{}",
        if lock { " FOR UPDATE" } else { "" }
    );
    c.query_opt(sql.as_str(), &[&id])?
        .map(|r| job_of(&r))
        .transpose()
}

/// The job `id` if it exists and has not ended, locked for the
/// transaction that writes it.
fn open_job(c: &mut impl GenericClient, id: &str) -> Result<Option<JobRow>, StoreError> {
    Ok(read_job(c, id, true)?.filter(|r| !r.state.is_final()))
}

/// Writes the changing fields of `row` with the digest of the whole; with
/// `unless_final`, only over a row that has not ended (false when it had).
fn write_job(
    c: &mut impl GenericClient,
    row: &JobRow,
    unless_final: bool,
) -> Result<bool, StoreError> {
    let sql = format!(
        "UPDATE jobs SET state = $1, generations_done = $2, best_fitness = $3, error = $4,
             updated = $5, ratio = $6, verification = $7, phase = $8, digest = $9
         WHERE id = $10{}",
        if unless_final {
            format!(" AND state NOT IN {FINAL}")
        } else {
            String::new()
        }
    );
    let n = c.execute(
        sql.as_str(),
        &[
            &state_code(row.state),
            &(row.generations_done as i64),
            &row.best_fitness,
            &row.error,
            &row.updated,
            &row.verified.as_ref().map(|v| v.ratio),
            &row.verified.as_ref().map(|v| v.fidelity.clone()),
            &row.phase,
            &job_digest(row),
            &row.id,
        ],
    )?;
    Ok(n == 1)
}

/// A record's JSON, or the reason it cannot be written.
fn json(what: &'static str, value: &impl serde::Serialize) -> Result<String, StoreError> {
    serde_json::to_string(value).map_err(|e| StoreError::Corrupt {
        what,
        reason: e.to_string(),
    })
}

impl PostgresStore {
    /// Opens the store in the database `url` names (`postgres://...`),
    /// making its tables where there are none.
    pub(crate) fn open(url: &str) -> Result<PostgresStore, StoreError> {
        let config: postgres::Config = url.parse().map_err(|e| StoreError::Corrupt {
            what: "PostgreSQL URL",
            reason: format!("{e}"),
        })?;
        let store = PostgresStore {
            conn: Connection::start(config)?,
            fence: None,
        };
        store.conn.call(|c| {
            let mut tx = c.transaction()?;
            tx.execute("SELECT pg_advisory_xact_lock($1)", &[&SCHEMA_LOCK])?;
            let tables: Vec<String> = tx
                .query(
                    "SELECT table_name::text FROM information_schema.tables
                     WHERE table_schema = current_schema() AND table_name IN ('jobs', 'ftw_meta')",
                    &[],
                )?
                .iter()
                .map(|r| r.get(0))
                .collect();
            if tables.iter().any(|t| t == "jobs") && !tables.iter().any(|t| t == "ftw_meta") {
                return Err(StoreError::Corrupt {
                    what: "database",
                    reason: "it has a jobs table but no ftw_meta: not an ftw job store; \
                             it is left as it is"
                        .into(),
                });
            }
            if tables.is_empty() {
                tracing::info!("new job store in PostgreSQL");
            }
            tx.batch_execute(SCHEMA)?;
            tx.commit()?;
            Ok(())
        })?;
        Ok(store)
    }
}

impl PostgresStore {
    /// As [`PostgresStore::open`], for the coordinator that holds `lead`:
    /// every write checks its epoch.
    pub(crate) fn open_leading(
        url: &str,
        lead: &crate::config::Lead,
    ) -> Result<PostgresStore, StoreError> {
        let mut store = PostgresStore::open(url)?;
        store.fence = Some(lead.epoch());
        Ok(store)
    }
}

/// Writes every column of job row `row`, number `seq`, with its `digest`
/// (a new job's, and a migrated one's).
fn insert_job_row(
    tx: &mut postgres::Transaction<'_>,
    seq: i64,
    row: &JobRow,
    digest: &str,
) -> Result<(), postgres::Error> {
    tx.execute(
        &format!(
            "INSERT INTO jobs (seq, {COLUMNS})
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14, $15, $16, $17)"
        ),
        &[
            &seq,
            &row.id,
            &row.name,
            &row.spec,
            &format_name(row.format),
            &state_code(row.state),
            &(row.seed as i64),
            &(row.generations_done as i64),
            &(row.max_generations as i64),
            &row.best_fitness,
            &row.error,
            &row.created,
            &row.updated,
            &row.verified.as_ref().map(|v| v.ratio),
            &row.verified.as_ref().map(|v| v.fidelity.clone()),
            &row.phase,
            &digest,
        ],
    )?;
    Ok(())
}

impl JobStore for PostgresStore {
    fn insert_job(&self, job: NewJob<'_>) -> Result<JobRow, StoreError> {
        let (name, spec) = (job.name.to_string(), job.spec.to_string());
        let (format, seed, max) = (job.format, job.seed, job.max_generations);
        let fence = self.fence;
        self.conn.call(move |c| {
            let mut tx = c.transaction()?;
            fenced(&mut tx, fence)?;
            let seq: i64 = tx
                .query_one(
                    "UPDATE ftw_meta SET value = value + 1 WHERE key = 'last_job' RETURNING value",
                    &[],
                )?
                .get(0);
            let t = now();
            let row = JobRow {
                id: format!("job-{seq}"),
                name,
                spec,
                format,
                state: JobState::Queued,
                seed,
                generations_done: 0,
                max_generations: max,
                best_fitness: 0.0,
                verified: None,
                phase: String::new(),
                error: String::new(),
                created: t,
                updated: t,
            };
            insert_job_row(&mut tx, seq, &row, &job_digest(&row))?;
            tx.commit()?;
            Ok(row)
        })
    }

    fn job(&self, id: &str) -> Result<Option<JobRow>, StoreError> {
        let id = id.to_string();
        self.conn.call(move |c| read_job(c, &id, false))
    }

    fn jobs(&self) -> Result<Vec<JobRow>, StoreError> {
        self.conn.call(|c| {
            c.query(
                &format!("SELECT {COLUMNS} FROM jobs ORDER BY seq DESC"),
                &[],
            )?
            .iter()
            .map(job_of)
            .collect()
        })
    }

    fn set_state(&self, id: &str, state: JobState, error: &str) -> Result<bool, StoreError> {
        let (id, error) = (id.to_string(), error.to_string());
        let fence = self.fence;
        self.conn.call(move |c| {
            let mut tx = c.transaction()?;
            fenced(&mut tx, fence)?;
            let Some(mut row) = open_job(&mut tx, &id)? else {
                return Ok(false);
            };
            row.state = state;
            row.error = error;
            row.updated = now();
            let set = write_job(&mut tx, &row, true)?;
            tx.commit()?;
            Ok(set)
        })
    }

    fn set_phase(&self, id: &str, phase: &str) -> Result<(), StoreError> {
        let (id, phase) = (id.to_string(), phase.to_string());
        let fence = self.fence;
        self.conn.call(move |c| {
            let mut tx = c.transaction()?;
            fenced(&mut tx, fence)?;
            if let Some(mut row) = read_job(&mut tx, &id, true)? {
                row.phase = phase;
                write_job(&mut tx, &row, false)?;
            }
            tx.commit()?;
            Ok(())
        })
    }

    fn save_generation(&self, id: &str, state: &GenerationState) -> Result<(), StoreError> {
        let text = json("generation", state)?;
        let id = id.to_string();
        let (generation, best) = (state.generation, state.best.fitness);
        let fence = self.fence;
        self.conn.call(move |c| {
            let mut tx = c.transaction()?;
            fenced(&mut tx, fence)?;
            tx.execute(
                "INSERT INTO generations (job_id, generation, state, digest)
                 VALUES ($1, $2, $3, $4)
                 ON CONFLICT (job_id, generation)
                 DO UPDATE SET state = EXCLUDED.state, digest = EXCLUDED.digest",
                &[
                    &id,
                    &(generation as i64),
                    &text,
                    &sha256_hex(text.as_bytes()),
                ],
            )?;
            if let Some(mut row) = open_job(&mut tx, &id)? {
                row.state = JobState::Running;
                row.generations_done = generation + 1;
                row.best_fitness = best;
                row.updated = now();
                write_job(&mut tx, &row, true)?;
            }
            tx.commit()?;
            Ok(())
        })
    }

    fn last_generation(&self, id: &str) -> Result<Option<GenerationState>, StoreError> {
        let id = id.to_string();
        self.conn.call(move |c| {
            let Some(r) = c.query_opt(
                "SELECT generation, state, digest FROM generations WHERE job_id = $1
                 ORDER BY generation DESC LIMIT 1",
                &[&id],
            )?
            else {
                return Ok(None);
            };
            let (generation, text, digest): (i64, String, String) =
                (r.try_get(0)?, r.try_get(1)?, r.try_get(2)?);
            check_digest(
                text.as_bytes(),
                Some(&digest),
                || format!("generation {generation}"),
                &id,
            )?;
            serde_json::from_str(&text)
                .map(Some)
                .map_err(|e| StoreError::Corrupt {
                    what: "generation",
                    reason: e.to_string(),
                })
        })
    }

    fn save_evaluations(
        &self,
        id: &str,
        results: &[(EvaluationKey, Evaluation)],
    ) -> Result<(), StoreError> {
        // The first result per key, as the store keeps it.
        let mut seen = HashSet::new();
        let (mut keys, mut texts, mut digests) = (Vec::new(), Vec::new(), Vec::new());
        for (key, e) in results.iter().filter(|(_, e)| is_kept(e)) {
            let key = key.to_text();
            if seen.insert(key.clone()) {
                let text = json("evaluation", e)?;
                digests.push(sha256_hex(text.as_bytes()));
                texts.push(text);
                keys.push(key);
            }
        }
        if keys.is_empty() {
            return Ok(());
        }
        let id = id.to_string();
        let fence = self.fence;
        self.conn.call(move |c| {
            let mut tx = c.transaction()?;
            fenced(&mut tx, fence)?;
            tx.execute(
                "INSERT INTO evaluations (job_id, key, result, digest)
                 SELECT $1, k, r, d FROM unnest($2::text[], $3::text[], $4::text[]) AS t(k, r, d)
                 ON CONFLICT (job_id, key) DO NOTHING",
                &[&id, &keys, &texts, &digests],
            )?;
            tx.commit()?;
            Ok(())
        })
    }

    fn evaluations(&self, id: &str) -> Result<HashMap<EvaluationKey, Evaluation>, StoreError> {
        let id = id.to_string();
        self.conn.call(move |c| {
            let mut out = HashMap::new();
            for r in c.query(
                "SELECT key, result, digest FROM evaluations WHERE job_id = $1",
                &[&id],
            )? {
                let (k, text, digest): (String, String, String) =
                    (r.try_get(0)?, r.try_get(1)?, r.try_get(2)?);
                check_digest(
                    text.as_bytes(),
                    Some(&digest),
                    || format!("evaluation {k}"),
                    &id,
                )?;
                let key = EvaluationKey::from_text(&k).ok_or_else(|| StoreError::Corrupt {
                    what: "evaluation key",
                    reason: format!("{k:?} is not a key"),
                })?;
                let e: Evaluation =
                    serde_json::from_str(&text).map_err(|e| StoreError::Corrupt {
                        what: "evaluation",
                        reason: e.to_string(),
                    })?;
                out.insert(key, e);
            }
            Ok(out)
        })
    }

    fn evaluation_count(&self, id: &str) -> Result<u64, StoreError> {
        let id = id.to_string();
        self.conn.call(move |c| {
            let n: i64 = c
                .query_one("SELECT COUNT(*) FROM evaluations WHERE job_id = $1", &[&id])?
                .try_get(0)?;
            Ok(n as u64)
        })
    }

    fn evaluation_counts(&self) -> Result<HashMap<String, u64>, StoreError> {
        self.conn.call(move |c| {
            let mut counts = HashMap::new();
            for row in c.query(
                "SELECT job_id, COUNT(*) FROM evaluations GROUP BY job_id",
                &[],
            )? {
                let id: String = row.try_get(0)?;
                let n: i64 = row.try_get(1)?;
                counts.insert(id, n as u64);
            }
            Ok(counts)
        })
    }

    fn finish_job(
        &self,
        id: &str,
        files: &[(String, String)],
        verified: &Verified,
    ) -> Result<bool, StoreError> {
        let (id, files, verified) = (id.to_string(), files.to_vec(), verified.clone());
        let fence = self.fence;
        self.conn.call(move |c| {
            let mut tx = c.transaction()?;
            fenced(&mut tx, fence)?;
            let Some(mut row) = open_job(&mut tx, &id)? else {
                return Ok(false);
            };
            for (position, (name, content)) in files.iter().enumerate() {
                tx.execute(
                    "INSERT INTO results (job_id, position, name, content, digest)
                     VALUES ($1, $2, $3, $4, $5)
                     ON CONFLICT (job_id, name) DO UPDATE SET position = EXCLUDED.position,
                         content = EXCLUDED.content, digest = EXCLUDED.digest",
                    &[
                        &id,
                        &(position as i64),
                        name,
                        &content.as_bytes(),
                        &sha256_hex(content.as_bytes()),
                    ],
                )?;
            }
            row.state = JobState::Succeeded;
            row.updated = now();
            row.verified = Some(verified);
            if !write_job(&mut tx, &row, true)? {
                return Ok(false);
            }
            tx.commit()?;
            Ok(true)
        })
    }

    fn results(&self, id: &str) -> Result<Vec<ResultFile>, StoreError> {
        let id = id.to_string();
        self.conn.call(move |c| {
            let mut out = Vec::new();
            for r in c.query(
                "SELECT name, content, digest FROM results WHERE job_id = $1 ORDER BY position",
                &[&id],
            )? {
                let (name, content, digest): (String, Vec<u8>, String) =
                    (r.try_get(0)?, r.try_get(1)?, r.try_get(2)?);
                check_digest(
                    &content,
                    Some(&digest),
                    || format!("result file {name}"),
                    &id,
                )?;
                out.push(ResultFile {
                    name,
                    content,
                    sha256: digest,
                });
            }
            Ok(out)
        })
    }

    fn delete_job(&self, id: &str) -> Result<bool, StoreError> {
        let id = id.to_string();
        let fence = self.fence;
        self.conn.call(move |c| {
            let mut tx = c.transaction()?;
            fenced(&mut tx, fence)?;
            // A damaged row is not removed (its error says so).
            match read_job(&mut tx, &id, true)? {
                Some(row) if row.state.is_final() => {}
                _ => return Ok(false),
            }
            for table in ["generations", "evaluations", "results", "jobs"] {
                let column = if table == "jobs" { "id" } else { "job_id" };
                tx.execute(&format!("DELETE FROM {table} WHERE {column} = $1"), &[&id])?;
            }
            // The counter in ftw_meta is not lowered: the id is not given again.
            tx.commit()?;
            Ok(true)
        })
    }
}

#[cfg(test)]
mod tests;
