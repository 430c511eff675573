//! `ftw store check DIR` ([`check_store`]): the operator's audit of a
//! SQLite store the coordinator refused (or one to trust): the file's
//! length against its header's page count, SQLite's full
//! `integrity_check`, and the SHA-256 of every job row, generation record,
//! evaluation and result file. Its tests also cover `ftw store recover`
//! (`recover.rs`), which rebuilds what `check` finds damaged.

use super::salvage::{page_problems, pages};
use super::{job_columns, job_digest, SqliteStore, STORE_FILE};
use crate::digest::sha256_hex;
use crate::store::StoreError;
use rusqlite::{Connection, OpenFlags};
use std::path::{Path, PathBuf};

/// What [`check_store`] found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StoreReport {
    /// The store file.
    pub file: PathBuf,
    /// Jobs in the store (0 when the table cannot be read).
    pub jobs: usize,
    /// Records whose digest was verified.
    pub verified: usize,
    /// Every problem, one line each; empty for a sound store.
    pub problems: Vec<String>,
}

impl StoreReport {
    /// True when nothing is wrong.
    pub fn is_sound(&self) -> bool {
        self.problems.is_empty()
    }
}

fn open_read_only(path: &Path) -> Result<Connection, StoreError> {
    if !path.is_file() {
        return Err(StoreError::Corrupt {
            what: "store file",
            reason: format!("{}: no such file", path.display()),
        });
    }
    Ok(Connection::open_with_flags(
        path,
        OpenFlags::SQLITE_OPEN_READ_ONLY,
    )?)
}

/// Every row of `sql` that reads back, and the error that stopped the
/// reading, if any.
fn readable_rows<T>(
    conn: &Connection,
    sql: &str,
    map: impl Fn(&rusqlite::Row<'_>) -> rusqlite::Result<T>,
) -> (Vec<T>, Option<String>) {
    let mut out = Vec::new();
    let mut stmt = match conn.prepare(sql) {
        Ok(s) => s,
        Err(e) => return (out, Some(e.to_string())),
    };
    let rows = match stmt.query_map([], map) {
        Ok(r) => r,
        Err(e) => return (out, Some(e.to_string())),
    };
    for row in rows {
        match row {
            Ok(v) => out.push(v),
            Err(e) => return (out, Some(e.to_string())),
        }
    }
    (out, None)
}

/// A stored record: table, job, what, bytes, digest.
type Record = (&'static str, String, String, Vec<u8>, Option<String>);

fn records(conn: &Connection) -> (Vec<Record>, Vec<String>) {
    let mut all = Vec::new();
    let mut problems = Vec::new();
    let queries: [(&'static str, &str); 3] = [
        (
            "generations",
            "SELECT job_id, 'generation ' || generation, CAST(state AS BLOB), digest FROM generations",
        ),
        (
            "evaluations",
            "SELECT job_id, 'evaluation ' || key, CAST(result AS BLOB), digest FROM evaluations",
        ),
        (
            "results",
            "SELECT job_id, 'result file ' || name, content, digest FROM results",
        ),
    ];
    for (table, sql) in queries {
        let (rows, error) = readable_rows(conn, sql, |r| {
            Ok((
                table,
                r.get::<_, String>(0)?,
                r.get::<_, String>(1)?,
                r.get::<_, Vec<u8>>(2)?,
                r.get::<_, Option<String>>(3)?,
            ))
        });
        all.extend(rows);
        if let Some(e) = error {
            problems.push(format!("table {table}: reading stopped: {e}"));
        }
    }
    (all, problems)
}

/// Checks the store in `dir` to the last byte (see the module docs).
pub fn check_store(dir: &Path) -> Result<StoreReport, StoreError> {
    let file = dir.join(STORE_FILE);
    if std::fs::metadata(&file)
        .map(|m| m.len() == 0)
        .unwrap_or(false)
    {
        return Ok(StoreReport {
            file,
            jobs: 0,
            verified: 0,
            problems: vec!["the file is empty (0 bytes)".to_string()],
        });
    }
    let conn = open_read_only(&file)?;
    let mut problems: Vec<String> = match pages(&file) {
        Ok(Some(p)) => page_problems(&p),
        Ok(None) => vec!["not an SQLite file (its header is gone)".to_string()],
        Err(e) => vec![format!("cannot read the file: {e}")],
    };
    let (lines, error) = readable_rows(&conn, "PRAGMA integrity_check", |r| r.get::<_, String>(0));
    problems.extend(
        lines
            .into_iter()
            .filter(|l| l != "ok")
            .map(|l| format!("integrity_check: {l}")),
    );
    if let Some(e) = error {
        problems.push(format!("integrity_check: {e}"));
    }
    let (jobs, error) = readable_rows(
        &conn,
        &format!("SELECT {} FROM jobs", job_columns(&conn)),
        |r| Ok((SqliteStore::row(r)?, r.get::<_, Option<String>>(15)?)),
    );
    if let Some(e) = error {
        problems.push(format!("table jobs: {e}"));
    }
    let mut verified = 0;
    for (row, digest) in &jobs {
        match digest {
            Some(d) if *d != job_digest(row) => problems.push(format!(
                "job {}: its row (spec, seed, state, progress): SHA-256 does not match",
                row.id
            )),
            Some(_) => verified += 1,
            None => {}
        }
    }
    let (records, read_problems) = records(&conn);
    problems.extend(read_problems);
    for (_, job, what, bytes, digest) in &records {
        match digest {
            Some(d) if *d != sha256_hex(bytes) => {
                problems.push(format!("job {job}: {what}: SHA-256 does not match"))
            }
            Some(_) => verified += 1,
            None => {}
        }
    }
    Ok(StoreReport {
        file,
        jobs: jobs.len(),
        verified,
        problems,
    })
}

#[cfg(test)]
mod tests {
    use super::super::recover::recover_store;
    use super::*;
    use crate::job_state::JobState;
    use crate::store::{JobStore, NewJob, Verified};
    use ftw_spec::Format;

    fn new_job<'a>(name: &'a str, spec: &'a str, seed: u64) -> NewJob<'a> {
        NewJob {
            name,
            spec,
            format: Format::Toml,
            seed,
            max_generations: 10,
        }
    }

    /// A store with one succeeded job (two generations, a result file) and
    /// one queued job.
    fn store_with_jobs(dir: &Path) -> (String, String) {
        let store = SqliteStore::open(dir).unwrap();
        let done = store.insert_job(new_job("a", "seed = 1", 1)).unwrap();
        let state = |g: u64| {
            let text = format!(
                r#"{{"generation":{g},"population":[],"fitnesses":[],"best":{{"chromosome":{{"genes":[]}},"fitness":0.5,"record":null}},"stall":0,"history":[]}}"#
            );
            serde_json::from_str::<ftw_designer::GenerationState>(&text).unwrap()
        };
        store.save_generation(&done.id, &state(0)).unwrap();
        store.save_generation(&done.id, &state(1)).unwrap();
        assert!(store
            .finish_job(
                &done.id,
                &[("result.json".into(), "{\"ratio\": 0.5}\n".into())],
                &Verified {
                    ratio: 0.5,
                    fidelity: "grid 0.05".into(),
                },
            )
            .unwrap());
        let queued = store.insert_job(new_job("b", "seed = 2", 2)).unwrap();
        (done.id, queued.id)
    }

    fn flip_result_byte(dir: &Path) {
        let conn = Connection::open(dir.join(STORE_FILE)).unwrap();
        conn.execute(
            "UPDATE results SET content = CAST('{\"ratio\": 0.9}' || char(10) AS BLOB)",
            [],
        )
        .unwrap();
    }

    /// A byte changed inside a stored result was served as it was.
    #[test]
    fn a_changed_result_byte_is_data_loss_found_by_check_and_left_behind_by_recover() {
        let dir = tempfile::tempdir().unwrap();
        let (done, queued) = store_with_jobs(dir.path());
        assert!(check_store(dir.path()).unwrap().is_sound());
        flip_result_byte(dir.path());
        let store = SqliteStore::open(dir.path()).unwrap();
        let e = store.results(&done).unwrap_err();
        assert!(matches!(e, StoreError::DataLoss { .. }), "{e}");
        assert!(e.to_string().contains("result file result.json"), "{e}");
        drop(store);
        let report = check_store(dir.path()).unwrap();
        assert_eq!(report.problems.len(), 1, "{:?}", report.problems);
        assert!(report.problems[0].contains("result file result.json"));
        let rec = recover_store(dir.path()).unwrap();
        assert_eq!(rec.copied, [2, 2, 0, 0], "{rec:?}");
        assert!(rec.damaged.is_file(), "the damaged file is kept");
        let store = SqliteStore::open(dir.path()).unwrap();
        let job = store.job(&done).unwrap().unwrap();
        assert_eq!(job.state, JobState::Failed);
        assert!(job.error.contains("ftw store recover"), "{}", job.error);
        assert_eq!(store.job(&queued).unwrap().unwrap().state, JobState::Queued);
        assert_eq!(store.last_generation(&done).unwrap().unwrap().generation, 1);
        // Ids go on from the old ones, never reused.
        let next = store.insert_job(new_job("c", "seed = 3", 3)).unwrap();
        assert_eq!(next.id, "job-3");
        drop(store);
        assert!(check_store(dir.path()).unwrap().is_sound());
    }

    /// A 0-byte store started a fresh one silently: every job gone, ids
    /// reused from job-1.
    #[test]
    fn an_empty_or_foreign_store_file_is_refused_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(STORE_FILE), b"").unwrap();
        let e = SqliteStore::open(dir.path()).err().unwrap().to_string();
        assert!(
            e.contains(STORE_FILE) && e.contains("empty (0 bytes)"),
            "{e}"
        );
        assert!(e.contains("ftw store check"), "{e}");
        assert_eq!(
            std::fs::metadata(dir.path().join(STORE_FILE))
                .unwrap()
                .len(),
            0,
            "left as it is"
        );
        std::fs::write(
            dir.path().join(STORE_FILE),
            b"these are not the jobs you are looking for",
        )
        .unwrap();
        let e = SqliteStore::open(dir.path()).err().unwrap().to_string();
        assert!(
            e.contains(STORE_FILE) && e.contains("not a database"),
            "{e}"
        );
    }

    /// A store failing SQLite's integrity check opened and was written to.
    #[test]
    fn a_store_that_fails_quick_check_is_refused_and_recovered() {
        let dir = tempfile::tempdir().unwrap();
        {
            let store = SqliteStore::open(dir.path()).unwrap();
            for k in 0..400 {
                store
                    .insert_job(new_job(&format!("job {k}"), &"x".repeat(500), k))
                    .unwrap();
            }
        }
        // Overwrite a page in the middle of the file (a disk's bad sector).
        let path = dir.path().join(STORE_FILE);
        let mut bytes = std::fs::read(&path).unwrap();
        let page = 4096;
        let middle = (bytes.len() / page / 2) * page;
        for b in &mut bytes[middle + 8..middle + page] {
            *b = 0x5a;
        }
        std::fs::write(&path, &bytes).unwrap();
        let e = SqliteStore::open(dir.path()).err().unwrap().to_string();
        assert!(e.contains(STORE_FILE), "{e}");
        assert!(e.contains("quick_check") || e.contains("malformed"), "{e}");
        eprintln!("{e}");
        assert!(e.matches("malformed").count() <= 1, "the cause once: {e}");
        let report = check_store(dir.path()).unwrap();
        assert!(!report.is_sound());
        let rec = recover_store(dir.path()).unwrap();
        assert!(rec.copied[0] > 0, "{rec:?}");
        assert!(check_store(dir.path()).unwrap().is_sound());
        SqliteStore::open(dir.path()).unwrap();
    }

    /// A generation record of `fitness`, as the GA stores it.
    fn generation(g: u64, fitness: f64) -> ftw_designer::GenerationState {
        let text = format!(
            r#"{{"generation":{g},"population":[],"fitnesses":[],"best":{{"chromosome":{{"genes":[]}},"fitness":{fitness},"record":null}},"stall":0,"history":[]}}"#
        );
        serde_json::from_str(&text).unwrap()
    }

    /// Twenty jobs of ten generations each, the first ten succeeded with two
    /// result files each (written last, so they are at the end of the file).
    fn store_of_twenty(dir: &Path) {
        let store = SqliteStore::open(dir).unwrap();
        for k in 0..20u64 {
            let spec = format!("seed = {k}\n# {}\n", "x".repeat(300));
            let job = store
                .insert_job(new_job(&format!("j{k}"), &spec, k))
                .unwrap();
            for g in 0..10 {
                store
                    .save_generation(&job.id, &generation(g, 0.01 * g as f64))
                    .unwrap();
            }
        }
        for k in 1..=10 {
            let files = [
                (
                    "result.json".to_string(),
                    format!("{{\"k\": {k}}}\n{}", "r".repeat(1500)),
                ),
                (
                    "best.toml".to_string(),
                    format!("# {k}\n{}", "b".repeat(1500)),
                ),
            ];
            let v = Verified {
                ratio: 0.5,
                fidelity: "grid 0.05".into(),
            };
            assert!(store.finish_job(&format!("job-{k}"), &files, &v).unwrap());
        }
    }

    /// Found by the issue-37 client: a store cut anywhere (from losing its
    /// last page to one page left) was rebuilt with 0 jobs, recover said
    /// nothing was lost and exited 0, and the next job was job-1 again.
    /// Now what the remaining pages hold comes back, exactly, and the
    /// report says what was found and lost.
    #[test]
    fn a_cut_store_gives_back_what_its_pages_hold_and_says_what_it_lost() {
        let original = tempfile::tempdir().unwrap();
        store_of_twenty(original.path());
        let whole = std::fs::read(original.path().join(STORE_FILE)).unwrap();
        let page = 4096;
        let pages = whole.len() / page;
        assert!(pages > 12, "{pages} pages");
        let truth = SqliteStore::open(original.path()).unwrap();
        let mut kept_before = usize::MAX;
        for cut_pages in [1, 2, 3, pages / 4, pages / 2, pages - 1] {
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join(STORE_FILE);
            std::fs::write(&path, &whole[..(pages - cut_pages) * page]).unwrap();
            // Refused whole before: start and check say so.
            assert!(SqliteStore::open(dir.path()).is_err(), "cut {cut_pages}");
            let report = check_store(dir.path()).unwrap();
            assert!(
                report.problems.iter().any(|p| p.contains("the file holds")),
                "cut {cut_pages}: {:?}",
                report.problems
            );
            let rec = recover_store(dir.path()).unwrap();
            eprintln!("cut {cut_pages} of {pages} pages: {rec:#?}");
            assert!(!rec.is_complete(), "cut {cut_pages}: a loss is a loss");
            assert!(
                rec.lost
                    .iter()
                    .any(|l| l.contains("pages its header counts are gone")),
                "{rec:?}"
            );
            for t in 0..4 {
                assert!(rec.copied[t] <= rec.found[t], "{rec:?}");
            }
            let store = SqliteStore::open(dir.path()).unwrap();
            let jobs = store.jobs().unwrap();
            assert_eq!(jobs.len(), rec.copied[0]);
            // Everything kept is exactly what was stored.
            for job in &jobs {
                let was = truth.job(&job.id).unwrap().unwrap();
                let last = store.last_generation(&job.id).unwrap();
                if job.state == JobState::Succeeded {
                    assert_eq!(*job, was, "cut {cut_pages}");
                    assert_eq!(
                        store.results(&job.id).unwrap(),
                        truth.results(&job.id).unwrap()
                    );
                } else if job.state == JobState::Running {
                    let g = last.as_ref().map_or(0, |s| s.generation + 1);
                    assert_eq!(job.generations_done, g, "resumes from its last intact");
                }
                if let Some(s) = last {
                    assert_eq!(s, generation(s.generation, 0.01 * s.generation as f64));
                }
            }
            let missing = rec.found[0] - rec.copied[0];
            assert_eq!(
                rec.lost.iter().any(|l| l.contains("jobs do not read back")),
                missing > 0,
                "{rec:?}"
            );
            if cut_pages == 1 {
                // The last page held result files only: every job and
                // generation comes back; the results' key index (an early
                // page) says which files each job had, so only the job
                // whose files were on the lost page becomes failed.
                assert_eq!(rec.found, [20, 200, 0, 20], "{rec:?}");
                assert_eq!(rec.copied, [20, 200, 0, 18], "{rec:?}");
            }
            assert!(jobs.len() <= kept_before, "a deeper cut keeps no more");
            kept_before = jobs.len();
            // Ids go on after every id ever given that is known.
            let next = store.insert_job(new_job("next", "seed = 1", 1)).unwrap();
            let n: i64 = next.id.trim_start_matches("job-").parse().unwrap();
            assert_eq!(
                n,
                rec.found[0] as i64 + 1,
                "cut {cut_pages}: next id {}",
                next.id
            );
            if !jobs.is_empty() {
                assert!(n > 1, "ids do not restart at job-1");
            }
            drop(store);
            assert!(check_store(dir.path()).unwrap().is_sound());
        }
    }

    /// A header whose page count is wrong made SQLite refuse the whole
    /// file; the pages are all there, and all of it comes back.
    #[test]
    fn a_wrong_page_count_in_the_header_loses_nothing() {
        for (count, complete) in [(1000u32, false), (3, true)] {
            let dir = tempfile::tempdir().unwrap();
            store_of_twenty(dir.path());
            let path = dir.path().join(STORE_FILE);
            let mut bytes = std::fs::read(&path).unwrap();
            bytes[28..32].copy_from_slice(&count.to_be_bytes());
            std::fs::write(&path, &bytes).unwrap();
            assert!(SqliteStore::open(dir.path()).is_err(), "header {count}");
            let rec = recover_store(dir.path()).unwrap();
            assert_eq!(rec.copied, [20, 200, 0, 20], "header {count}: {rec:?}");
            assert_eq!(rec.found, rec.copied, "{rec:?}");
            // A count above the file's pages may be pages lost: said so.
            assert_eq!(rec.is_complete(), complete, "{rec:?}");
            let store = SqliteStore::open(dir.path()).unwrap();
            assert_eq!(
                store.insert_job(new_job("n", "seed = 1", 1)).unwrap().id,
                "job-21"
            );
        }
    }

    /// Found by the issue-37 client: a seed flipped in a stored job while
    /// the coordinator was down; `store check` said sound and the job
    /// resumed to a result matching neither seed.
    #[test]
    fn an_edited_job_row_is_data_loss_naming_the_job_found_by_check_and_left_behind() {
        let dir = tempfile::tempdir().unwrap();
        let (done, queued) = store_with_jobs(dir.path());
        assert_eq!(check_store(dir.path()).unwrap().verified, 2 + 2 + 1);
        for (sql, what) in [
            ("UPDATE jobs SET seed = 3 WHERE id = ?1", "seed"),
            ("UPDATE jobs SET spec = 'seed = 3' WHERE id = ?1", "spec"),
            ("UPDATE jobs SET state = 2 WHERE id = ?1", "state"),
        ] {
            let copy = tempfile::tempdir().unwrap();
            std::fs::copy(dir.path().join(STORE_FILE), copy.path().join(STORE_FILE)).unwrap();
            let edit = if what == "state" { &done } else { &queued };
            Connection::open(copy.path().join(STORE_FILE))
                .unwrap()
                .execute(sql, [edit])
                .unwrap();
            let store = SqliteStore::open(copy.path()).unwrap();
            let e = store.job(edit).unwrap_err();
            assert!(matches!(e, StoreError::DataLoss { .. }), "{what}: {e}");
            assert!(e.to_string().contains(&format!("row of job {edit}")), "{e}");
            // What start resumes from refuses it, naming the job.
            let e = store.unfinished_jobs().unwrap_err().to_string();
            assert!(
                e.contains(edit.as_str()) && e.contains("damaged"),
                "{what}: {e}"
            );
            assert!(
                store.set_state(edit, JobState::Running, "").is_err(),
                "{what}"
            );
            drop(store);
            let report = check_store(copy.path()).unwrap();
            assert_eq!(report.problems.len(), 1, "{what}: {:?}", report.problems);
            assert!(
                report.problems[0].contains(edit.as_str()),
                "{:?}",
                report.problems
            );
            let rec = recover_store(copy.path()).unwrap();
            assert!(!rec.is_complete(), "{rec:?}");
            assert_eq!(rec.found[0], 2, "{rec:?}");
            assert_eq!(rec.copied[0], 1, "{what}: left behind: {rec:?}");
            let store = SqliteStore::open(copy.path()).unwrap();
            assert!(store.job(edit).unwrap().is_none());
            assert_eq!(
                store.insert_job(new_job("c", "seed = 3", 3)).unwrap().id,
                "job-3"
            );
            drop(store);
            assert!(check_store(copy.path()).unwrap().is_sound());
        }
    }
}
