//! The PostgreSQL store's side of `ftw store migrate` (`store/migrate.rs`):
//! every record read out with its digest checked (in one repeatable-read
//! transaction, so the copy is of one moment), and written into an empty
//! store as it was, in one transaction.

use super::super::record::{check_digest, Dump};
use super::{insert_job_row, job_of, PostgresStore, COLUMNS};
use crate::store::StoreError;

impl PostgresStore {
    /// Every record, each checked against its digest.
    pub(crate) fn dump(&self) -> Result<Dump, StoreError> {
        self.conn.call(|c| {
            let mut tx = c
                .build_transaction()
                .isolation_level(postgres::IsolationLevel::RepeatableRead)
                .read_only(true)
                .start()?;
            let mut dump = Dump {
                last_job: tx
                    .query_one("SELECT value FROM ftw_meta WHERE key = 'last_job'", &[])?
                    .try_get(0)?,
                ..Dump::default()
            };
            for r in tx.query(
                &format!("SELECT {COLUMNS}, seq FROM jobs ORDER BY seq"),
                &[],
            )? {
                let row = job_of(&r)?;
                dump.jobs.push((r.try_get(16)?, row, r.try_get(15)?));
            }
            for r in tx.query(
                "SELECT job_id, generation, state, digest FROM generations
                 ORDER BY job_id, generation",
                &[],
            )? {
                let (job, generation, text, digest): (String, i64, String, String) =
                    (r.try_get(0)?, r.try_get(1)?, r.try_get(2)?, r.try_get(3)?);
                check_digest(
                    text.as_bytes(),
                    Some(&digest),
                    || format!("generation {generation}"),
                    &job,
                )?;
                dump.generations.push((job, generation, text, digest));
            }
            for r in tx.query(
                "SELECT job_id, key, result, digest FROM evaluations ORDER BY job_id, key",
                &[],
            )? {
                let (job, key, text, digest): (String, String, String, String) =
                    (r.try_get(0)?, r.try_get(1)?, r.try_get(2)?, r.try_get(3)?);
                check_digest(
                    text.as_bytes(),
                    Some(&digest),
                    || format!("evaluation {key}"),
                    &job,
                )?;
                dump.evaluations.push((job, key, text, digest));
            }
            for r in tx.query(
                "SELECT job_id, name, content, digest FROM results ORDER BY job_id, position",
                &[],
            )? {
                let (job, name, content, digest): (String, String, Vec<u8>, String) =
                    (r.try_get(0)?, r.try_get(1)?, r.try_get(2)?, r.try_get(3)?);
                check_digest(
                    &content,
                    Some(&digest),
                    || format!("result file {name}"),
                    &job,
                )?;
                dump.results.push((job, name, content, digest));
            }
            tx.commit()?;
            Ok(dump)
        })
    }

    /// Writes `dump` into this store, which must be empty, in one
    /// transaction.
    pub(crate) fn load(&self, dump: &Dump) -> Result<(), StoreError> {
        let dump = dump.clone();
        self.conn.call(move |c| {
            let mut tx = c.transaction()?;
            for (seq, row, digest) in &dump.jobs {
                insert_job_row(&mut tx, *seq, row, digest)?;
            }
            for (job, generation, text, digest) in &dump.generations {
                tx.execute(
                    "INSERT INTO generations (job_id, generation, state, digest)
                     VALUES ($1, $2, $3, $4)",
                    &[job, generation, text, digest],
                )?;
            }
            for (job, key, text, digest) in &dump.evaluations {
                tx.execute(
                    "INSERT INTO evaluations (job_id, key, result, digest) VALUES ($1, $2, $3, $4)",
                    &[job, key, text, digest],
                )?;
            }
            for (position, (job, name, content, digest)) in dump.results.iter().enumerate() {
                // Positions grow in the dump's order, which is each job's.
                tx.execute(
                    "INSERT INTO results (job_id, position, name, content, digest)
                     VALUES ($1, $2, $3, $4, $5)",
                    &[job, &(position as i64), name, content, digest],
                )?;
            }
            tx.execute(
                "UPDATE ftw_meta SET value = GREATEST(value, $1) WHERE key = 'last_job'",
                &[&dump.last_job],
            )?;
            tx.commit()?;
            Ok(())
        })
    }
}
