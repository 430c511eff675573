//! `ftw store check DIR` and `ftw store recover DIR`: the operator's tools
//! for a SQLite store the coordinator refused (or one to audit).
//!
//! - [`check_store`] runs SQLite's full `integrity_check` and verifies the
//!   SHA-256 of every generation record, evaluation and result file.
//! - [`recover_store`] builds a new store from every row that reads back and
//!   verifies, moves the damaged file aside (`ftw.sqlite3.damaged-UNIX`,
//!   kept for forensics) and puts the rebuilt one in its place. A job whose
//!   result files did not all survive becomes FAILED with the reason; a job
//!   that lost generation records resumes from its last intact one (the GA
//!   continues from any stored generation exactly as it would have).

use super::{SqliteStore, STORE_FILE};
use crate::digest::sha256_hex;
use crate::store::StoreError;
use rusqlite::{params, Connection, OpenFlags};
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

/// What [`recover_store`] did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecoverReport {
    /// The rebuilt store (in place of the damaged one).
    pub file: PathBuf,
    /// Where the damaged file was moved.
    pub damaged: PathBuf,
    /// Rows copied per table: jobs, generations, evaluations, results.
    pub copied: [usize; 4],
    /// Rows left behind (unreadable or not matching their digest), one line each.
    pub lost: Vec<String>,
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
    let (lines, error) = readable_rows(&conn, "PRAGMA integrity_check", |r| r.get::<_, String>(0));
    let mut problems: Vec<String> = lines
        .into_iter()
        .filter(|l| l != "ok")
        .map(|l| format!("integrity_check: {l}"))
        .collect();
    if let Some(e) = error {
        problems.push(format!("integrity_check: {e}"));
    }
    let (jobs, error) = readable_rows(&conn, "SELECT id FROM jobs", |r| r.get::<_, String>(0));
    if let Some(e) = error {
        problems.push(format!("table jobs: {e}"));
    }
    let (records, read_problems) = records(&conn);
    problems.extend(read_problems);
    let mut verified = 0;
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

/// Rebuilds the store in `dir` from what is intact (see the module docs).
pub fn recover_store(dir: &Path) -> Result<RecoverReport, StoreError> {
    let file = dir.join(STORE_FILE);
    let old = open_read_only(&file)?;
    let staging = dir.join(format!("{STORE_FILE}.recovering"));
    let _ = std::fs::remove_dir_all(&staging);
    let fresh = SqliteStore::open(&staging)?;
    let new = Connection::open(staging.join(STORE_FILE))?;
    drop(fresh);
    let mut lost = Vec::new();
    let (jobs, error) = readable_rows(
        &old,
        "SELECT seq, id, name, spec, format, state, seed, generations_done, max_generations,
                best_fitness, error, created, updated FROM jobs ORDER BY seq",
        |r| {
            Ok((
                r.get::<_, i64>(0)?,
                r.get::<_, String>(1)?,
                r.get::<_, String>(2)?,
                r.get::<_, String>(3)?,
                r.get::<_, String>(4)?,
                r.get::<_, i64>(5)?,
                r.get::<_, i64>(6)?,
                r.get::<_, i64>(7)?,
                r.get::<_, i64>(8)?,
                r.get::<_, f64>(9)?,
                r.get::<_, String>(10)?,
                r.get::<_, i64>(11)?,
                r.get::<_, i64>(12)?,
            ))
        },
    );
    if let Some(e) = error {
        lost.push(format!(
            "table jobs: reading stopped after {} jobs: {e}",
            jobs.len()
        ));
    }
    for j in &jobs {
        new.execute(
            "INSERT INTO jobs (seq, id, name, spec, format, state, seed, generations_done,
                 max_generations, best_fitness, error, created, updated)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)",
            params![j.0, j.1, j.2, j.3, j.4, j.5, j.6, j.7, j.8, j.9, j.10, j.11, j.12],
        )?;
    }
    // The verified ratios, from a store that has their columns.
    let (ratios, _) = readable_rows(
        &old,
        "SELECT id, ratio, verification FROM jobs WHERE ratio IS NOT NULL",
        |r| {
            Ok((
                r.get::<_, String>(0)?,
                r.get::<_, f64>(1)?,
                r.get::<_, Option<String>>(2)?,
            ))
        },
    );
    for (id, ratio, verification) in &ratios {
        new.execute(
            "UPDATE jobs SET ratio = ?1, verification = ?2 WHERE id = ?3",
            params![ratio, verification, id],
        )?;
    }
    let (records, problems) = records(&old);
    lost.extend(problems);
    let mut copied = [jobs.len(), 0, 0, 0];
    let mut damaged_results: Vec<String> = Vec::new();
    for (table, job, what, bytes, digest) in records {
        if digest.as_deref().is_some_and(|d| d != sha256_hex(&bytes)) {
            lost.push(format!(
                "job {job}: {what}: SHA-256 does not match; left behind"
            ));
            if table == "results" {
                damaged_results.push(job);
            }
            continue;
        }
        let digest = digest.unwrap_or_else(|| sha256_hex(&bytes));
        let (slot, sql, key) = match table {
            "generations" => (
                1,
                "INSERT INTO generations (job_id, generation, state, digest) VALUES (?1, ?2, ?3, ?4)",
                what.trim_start_matches("generation ").to_string(),
            ),
            "evaluations" => (
                2,
                "INSERT INTO evaluations (job_id, key, result, digest) VALUES (?1, ?2, ?3, ?4)",
                what.trim_start_matches("evaluation ").to_string(),
            ),
            _ => (
                3,
                "INSERT INTO results (job_id, name, content, digest) VALUES (?1, ?2, ?3, ?4)",
                what.trim_start_matches("result file ").to_string(),
            ),
        };
        if slot == 3 {
            new.execute(sql, params![job, key, bytes, digest])?;
        } else {
            let text = String::from_utf8_lossy(&bytes).into_owned();
            if slot == 1 {
                let generation: i64 = key.parse().unwrap_or(-1);
                new.execute(sql, params![job, generation, text, digest])?;
            } else {
                new.execute(sql, params![job, key, text, digest])?;
            }
        }
        copied[slot] += 1;
    }
    for job in damaged_results {
        new.execute(
            "UPDATE jobs SET state = 4, error = ?1 WHERE id = ?2",
            params![
                "a result file was damaged in the store and left behind by `ftw store recover`; submit the job again",
                job
            ],
        )?;
        new.execute("DELETE FROM results WHERE job_id = ?1", params![job])?;
    }
    drop(new);
    drop(old);
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let damaged = dir.join(format!("{STORE_FILE}.damaged-{stamp}"));
    let io = |e: std::io::Error| StoreError::Corrupt {
        what: "store file",
        reason: e.to_string(),
    };
    std::fs::rename(&file, &damaged).map_err(io)?;
    for ext in ["-wal", "-shm"] {
        let side = dir.join(format!("{STORE_FILE}{ext}"));
        if side.exists() {
            let _ = std::fs::rename(
                &side,
                dir.join(format!("{STORE_FILE}.damaged-{stamp}{ext}")),
            );
        }
    }
    // The rebuilt store (its connections closed, so its log is folded into
    // the one file) takes the old one's place.
    std::fs::rename(staging.join(STORE_FILE), &file).map_err(io)?;
    let _ = std::fs::remove_dir_all(&staging);
    Ok(RecoverReport {
        file,
        damaged,
        copied,
        lost,
    })
}

#[cfg(test)]
mod tests {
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
}
