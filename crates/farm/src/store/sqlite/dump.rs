//! The SQLite store's side of `ftw store migrate` (`store/migrate.rs`):
//! every record read out with its digest checked, and written into an
//! empty store as it was (job numbers, times, digests, the id counter).

use super::super::record::{check_digest, checked_row, Dump};
use super::{read_checked, write_row, SqliteStore};
use crate::digest::sha256_hex;
use crate::store::StoreError;
use rusqlite::{params, OptionalExtension};

impl SqliteStore {
    /// Every record, each checked against its digest (a row written before
    /// digests were kept gets the digest of what it holds).
    pub(crate) fn dump(&self) -> Result<Dump, StoreError> {
        let conn = self.conn();
        let mut dump = Dump {
            last_job: conn
                .query_row(
                    "SELECT seq FROM sqlite_sequence WHERE name = 'jobs'",
                    [],
                    |r| r.get(0),
                )
                .optional()?
                .unwrap_or(0),
            ..Dump::default()
        };
        let sql = format!(
            "SELECT seq, {}, digest FROM jobs ORDER BY seq",
            SqliteStore::COLUMNS
        );
        let mut stmt = conn.prepare(&sql)?;
        let rows = stmt.query_map([], |r| {
            Ok((
                r.get::<_, i64>(0)?,
                SqliteStore::row_at(r, 1)?,
                r.get::<_, Option<String>>(16)?,
            ))
        })?;
        for row in rows {
            let (seq, row, digest) = row?;
            let row = checked_row(row, digest)?;
            let digest = super::job_digest(&row);
            dump.last_job = dump.last_job.max(seq);
            dump.jobs.push((seq, row, digest));
        }
        let mut stmt = conn.prepare(
            "SELECT job_id, generation, state, digest FROM generations ORDER BY job_id, generation",
        )?;
        let rows = stmt.query_map([], |r| {
            Ok((
                r.get::<_, String>(0)?,
                r.get::<_, i64>(1)?,
                r.get::<_, String>(2)?,
                r.get::<_, Option<String>>(3)?,
            ))
        })?;
        for row in rows {
            let (job, generation, text, digest) = row?;
            check_digest(
                text.as_bytes(),
                digest.as_deref(),
                || format!("generation {generation}"),
                &job,
            )?;
            let digest = digest.unwrap_or_else(|| sha256_hex(text.as_bytes()));
            dump.generations.push((job, generation, text, digest));
        }
        let mut stmt = conn
            .prepare("SELECT job_id, key, result, digest FROM evaluations ORDER BY job_id, key")?;
        let rows = stmt.query_map([], |r| {
            Ok((
                r.get::<_, String>(0)?,
                r.get::<_, String>(1)?,
                r.get::<_, String>(2)?,
                r.get::<_, Option<String>>(3)?,
            ))
        })?;
        for row in rows {
            let (job, key, text, digest) = row?;
            check_digest(
                text.as_bytes(),
                digest.as_deref(),
                || format!("evaluation {key}"),
                &job,
            )?;
            let digest = digest.unwrap_or_else(|| sha256_hex(text.as_bytes()));
            dump.evaluations.push((job, key, text, digest));
        }
        let mut stmt = conn
            .prepare("SELECT job_id, name, content, digest FROM results ORDER BY job_id, rowid")?;
        let rows = stmt.query_map([], |r| {
            Ok((
                r.get::<_, String>(0)?,
                r.get::<_, String>(1)?,
                r.get::<_, Vec<u8>>(2)?,
                r.get::<_, Option<String>>(3)?,
            ))
        })?;
        for row in rows {
            let (job, name, content, digest) = row?;
            check_digest(
                &content,
                digest.as_deref(),
                || format!("result file {name}"),
                &job,
            )?;
            let digest = digest.unwrap_or_else(|| sha256_hex(&content));
            dump.results.push((job, name, content, digest));
        }
        Ok(dump)
    }

    /// Writes `dump` into this store, which must be empty, in one
    /// transaction.
    pub(crate) fn load(&self, dump: &Dump) -> Result<(), StoreError> {
        let conn = self.conn();
        let tx = conn.unchecked_transaction()?;
        for (seq, row, _) in &dump.jobs {
            SqliteStore::insert_row(&tx, *seq, row)?;
            // The digest of the whole row, the one it came with (checked
            // on the way out of the source).
            write_row(&tx, row)?;
            if read_checked(&tx, &row.id)?.as_ref() != Some(row) {
                return Err(StoreError::Corrupt {
                    what: "migrated job",
                    reason: format!("{} does not read back as written", row.id),
                });
            }
        }
        for (job, generation, text, digest) in &dump.generations {
            tx.execute(
                "INSERT INTO generations (job_id, generation, state, digest) VALUES (?1, ?2, ?3, ?4)",
                params![job, generation, text, digest],
            )?;
        }
        for (job, key, text, digest) in &dump.evaluations {
            tx.execute(
                "INSERT INTO evaluations (job_id, key, result, digest) VALUES (?1, ?2, ?3, ?4)",
                params![job, key, text, digest],
            )?;
        }
        for (job, name, content, digest) in &dump.results {
            tx.execute(
                "INSERT INTO results (job_id, name, content, digest) VALUES (?1, ?2, ?3, ?4)",
                params![job, name, content, digest],
            )?;
        }
        // The counter: `seq` is AUTOINCREMENT, and the next id follows the
        // highest ever given, deleted jobs' included.
        tx.execute(
            "UPDATE sqlite_sequence SET seq = MAX(seq, ?1) WHERE name = 'jobs'",
            params![dump.last_job],
        )?;
        if tx.changes() == 0 && dump.last_job > 0 {
            tx.execute(
                "INSERT INTO sqlite_sequence (name, seq) VALUES ('jobs', ?1)",
                params![dump.last_job],
            )?;
        }
        tx.commit()?;
        Ok(())
    }
}
