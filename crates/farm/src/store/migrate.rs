//! `ftw store migrate --from A --to B`: every record of one durable store
//! copied into another, empty, one (SQLite to PostgreSQL or back), and the
//! copy checked by digest.
//!
//! The copy is of the stored records as they are, not of what the job
//! threads would write: job rows keep their numbers, times and digests,
//! every generation is copied (not only the last), and the id counter goes
//! over, so no id is given twice after the move. Every record's digest is
//! checked as it is read from the source (a damaged source is refused,
//! naming the record: `ftw store check` and `recover` are the tools for
//! it), and after the copy the target is read back, its digests checked
//! again, and compared with the source record by record.

use super::postgres::PostgresStore;
use super::record::Dump;
use super::sqlite::{SqliteStore, STORE_FILE};
use super::StoreError;
use crate::config::Storage;

/// What a migration copied and checked.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MigrateReport {
    /// Jobs, generations, evaluations and result files copied, each
    /// verified by digest in the target.
    pub copied: [usize; 4],
    /// The id counter carried over (the next job is `job-{last_job + 1}`).
    pub last_job: i64,
}

/// A durable store, opened for a migration.
enum Durable {
    Sqlite(SqliteStore),
    Postgres(PostgresStore),
}

impl Durable {
    /// The store of `storage`; with `must_exist`, a SQLite directory
    /// without a store file is refused instead of made.
    fn open(storage: &Storage, must_exist: bool) -> Result<Durable, StoreError> {
        match storage {
            Storage::Sqlite(dir) => {
                let file = dir.join(STORE_FILE);
                if must_exist && !file.exists() {
                    return Err(StoreError::Corrupt {
                        what: "source store",
                        reason: format!("{} does not exist", file.display()),
                    });
                }
                Ok(Durable::Sqlite(SqliteStore::open(dir)?))
            }
            Storage::Postgres(url) => Ok(Durable::Postgres(PostgresStore::open(url)?)),
            Storage::Memory => Err(StoreError::Corrupt {
                what: "store",
                reason: "the memory store holds nothing to migrate".into(),
            }),
        }
    }

    fn dump(&self) -> Result<Dump, StoreError> {
        match self {
            Durable::Sqlite(s) => s.dump(),
            Durable::Postgres(s) => s.dump(),
        }
    }

    fn load(&self, dump: &Dump) -> Result<(), StoreError> {
        match self {
            Durable::Sqlite(s) => s.load(dump),
            Durable::Postgres(s) => s.load(dump),
        }
    }
}

/// Copies every record of the store `from` into the empty store `to`
/// (made where there is none) and checks the copy by digest; run it with
/// no coordinator on either. A target that holds a job, or has given an
/// id, is refused and left as it is.
pub fn migrate_store(from: &Storage, to: &Storage) -> Result<MigrateReport, StoreError> {
    if from == to {
        return Err(StoreError::Corrupt {
            what: "migration",
            reason: "--from and --to name the same store".into(),
        });
    }
    let source = Durable::open(from, true)?;
    let dump = source.dump()?;
    let target = Durable::open(to, false)?;
    if !target.dump()?.is_empty() {
        return Err(StoreError::Corrupt {
            what: "target store",
            reason: "it is not empty (it holds jobs, or has given job ids); nothing was copied"
                .into(),
        });
    }
    target.load(&dump)?;
    let copy = target.dump()?;
    if copy.clone().sorted() != dump.clone().sorted() {
        return Err(StoreError::Corrupt {
            what: "migrated store",
            reason: "the copy does not read back record for record as the source".into(),
        });
    }
    Ok(MigrateReport {
        copied: [
            copy.jobs.len(),
            copy.generations.len(),
            copy.evaluations.len(),
            copy.results.len(),
        ],
        last_job: copy.last_job,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job_state::JobState;
    use crate::store::postgres::testing;
    use crate::store::tests::{key, new_job, state};
    use crate::store::{JobStore, Verified};
    use ftw_designer::FitnessRecord;

    /// Three jobs: one succeeded with two generations, two evaluations and
    /// two result files; one cancelled and deleted (its id is spent); one
    /// running at generation 0.
    fn fill(store: &dyn JobStore) {
        let a = store.insert_job(new_job("a")).unwrap();
        store.save_generation(&a.id, &state(0)).unwrap();
        store.save_generation(&a.id, &state(1)).unwrap();
        let rec = |r: f64| {
            Ok(FitnessRecord {
                s_f: r,
                s_0max: 1.0,
                ratio: r,
            })
        };
        store
            .save_evaluations(&a.id, &[(key(1.0), rec(0.1)), (key(2.0), rec(1.0 / 3.0))])
            .unwrap();
        let files = [
            ("result.json".to_string(), "{\"ratio\":0.25}\n".to_string()),
            ("best.toml".to_string(), "seed = 7\n".to_string()),
        ];
        let verified = Verified {
            ratio: 0.25,
            fidelity: "grid 0.05".into(),
        };
        assert!(store.finish_job(&a.id, &files, &verified).unwrap());
        let b = store.insert_job(new_job("b")).unwrap();
        assert!(store.set_state(&b.id, JobState::Cancelled, "").unwrap());
        assert!(store.delete_job(&b.id).unwrap());
        let c = store.insert_job(new_job("c")).unwrap();
        store.save_generation(&c.id, &state(0)).unwrap();
        store.set_phase(&c.id, "search").unwrap();
    }

    #[test]
    fn a_store_goes_to_postgres_and_back_record_for_record() {
        let Some(url) = testing::fresh_database("migrate") else {
            return;
        };
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        fill(&SqliteStore::open(a.path()).unwrap());
        let sqlite = Storage::Sqlite(a.path().to_path_buf());
        let postgres = Storage::Postgres(url.clone());
        let there = migrate_store(&sqlite, &postgres).unwrap();
        assert_eq!(there.copied, [2, 3, 2, 2]);
        assert_eq!(there.last_job, 3);
        let back = Storage::Sqlite(b.path().to_path_buf());
        assert_eq!(migrate_store(&postgres, &back).unwrap(), there);
        let original = SqliteStore::open(a.path()).unwrap();
        let returned = SqliteStore::open(b.path()).unwrap();
        assert_eq!(
            returned.dump().unwrap().sorted(),
            original.dump().unwrap().sorted(),
            "SQLite, PostgreSQL and SQLite again hold the same records"
        );
        // Both copies go on as the original would: the same files, and
        // the next id after the deleted one.
        let moved = PostgresStore::open(&url).unwrap();
        assert_eq!(
            moved.results("job-1").unwrap(),
            original.results("job-1").unwrap()
        );
        assert_eq!(moved.last_generation("job-3").unwrap(), Some(state(0)));
        assert_eq!(moved.insert_job(new_job("d")).unwrap().id, "job-4");
        assert_eq!(returned.insert_job(new_job("d")).unwrap().id, "job-4");
        // A target that holds jobs is refused, and left as it is.
        let e = migrate_store(&sqlite, &postgres).unwrap_err();
        assert!(e.to_string().contains("not empty"), "{e}");
        assert_eq!(moved.jobs().unwrap().len(), 3);
    }

    #[test]
    fn a_damaged_source_is_refused_naming_the_record_and_nothing_is_copied() {
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        fill(&SqliteStore::open(a.path()).unwrap());
        let db = rusqlite::Connection::open(a.path().join(STORE_FILE)).unwrap();
        db.execute(
            "UPDATE results SET content = CAST('{\"ratio\":0.35}' || char(10) AS BLOB)
             WHERE name = 'result.json'",
            [],
        )
        .unwrap();
        drop(db);
        let to = Storage::Sqlite(b.path().to_path_buf());
        let e = migrate_store(&Storage::Sqlite(a.path().to_path_buf()), &to).unwrap_err();
        assert!(
            matches!(&e, StoreError::DataLoss { what, job } if what == "result file result.json" && job == "job-1"),
            "{e:?}"
        );
        assert!(SqliteStore::open(b.path())
            .unwrap()
            .dump()
            .unwrap()
            .is_empty());
        let missing = tempfile::tempdir().unwrap();
        let e = migrate_store(&Storage::Sqlite(missing.path().join("none")), &to).unwrap_err();
        assert!(e.to_string().contains("does not exist"), "{e}");
    }
}
