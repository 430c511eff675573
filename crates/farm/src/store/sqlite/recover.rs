//! `ftw store recover DIR` ([`recover_store`]): a new store from every row
//! of a damaged one that reads back and verifies, and an account of what
//! was kept and what was lost.
//!
//! It reads a copy of the damaged file (`salvage.rs`: the header's page
//! count set to the pages the file holds, every table read around the pages
//! that do not read back), so a store that lost its last pages gives back
//! every job, generation and result file on the pages it still has. The
//! damaged file is moved aside (`ftw.sqlite3.damaged-UNIX`, kept for
//! forensics) and the rebuilt one put in its place.
//!
//! What is found is what reads back plus what is known to be missing: every
//! job id up to the highest ever given (ids are never reused, and the
//! rebuilt store goes on after it), every generation a kept job counts as
//! done, a result file of a succeeded job that has none; and, where a
//! table's key index reads back whole (it lives on pages of its own), every
//! row it lists. A part of a table that does not read back is reported as
//! lost. A job whose result files did not all survive becomes FAILED with
//! the reason; an unfinished job that lost generation records resumes from
//! its last intact one (the GA continues from any stored generation exactly
//! as it would have); rows of a job whose own row is lost are left behind
//! (without its spec nothing can be run or shown).

use super::salvage::{open_copy, salvage_rows, Gap};
use super::{job_columns, job_digest, read_checked, write_row, SqliteStore, STORE_FILE};
use crate::digest::sha256_hex;
use crate::job_state::JobState;
use crate::store::{JobRow, StoreError};
use rusqlite::{params, Connection};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// What [`recover_store`] did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecoverReport {
    /// The rebuilt store (in place of the damaged one).
    pub file: PathBuf,
    /// Where the damaged file was moved.
    pub damaged: PathBuf,
    /// Rows found per table (jobs, generations, evaluations, result files):
    /// those that read back and those known to be missing (see the module
    /// docs); a lower bound when a part of a table does not read back.
    pub found: [usize; 4],
    /// Rows copied into the rebuilt store per table.
    pub copied: [usize; 4],
    /// What was set right to read the file at all (its header's page count),
    /// one line each.
    pub repaired: Vec<String>,
    /// What was left behind or did not read back, one line each.
    pub lost: Vec<String>,
}

impl RecoverReport {
    /// True when everything found was kept and nothing was lost.
    pub fn is_complete(&self) -> bool {
        self.lost.is_empty() && self.found == self.copied
    }
}

/// The job number of a `job-N` id.
fn job_number(id: &str) -> Option<i64> {
    id.strip_prefix("job-")?.parse().ok()
}

/// Runs of sorted numbers, each with `prefix`: `job-3, job-5 to job-9`.
fn ranges(numbers: &[i64], prefix: &str) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < numbers.len() {
        let mut j = i;
        while j + 1 < numbers.len() && numbers[j + 1] == numbers[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            format!("{prefix}{}", numbers[i])
        } else {
            format!("{prefix}{} to {prefix}{}", numbers[i], numbers[j])
        });
        i = j + 1;
    }
    out.join(", ")
}

/// A stored record of a job: its job, its key (generation number,
/// evaluation key or file name), its bytes and digest.
struct Record {
    rowid: i64,
    job: String,
    key: String,
    bytes: Vec<u8>,
    digest: Option<String>,
}

/// The records of one table that read back, and its gaps.
fn read_records(old: &Connection, table: &str, key: &str, value: &str) -> (Vec<Record>, Vec<Gap>) {
    let s = salvage_rows(
        old,
        table,
        &format!("job_id, CAST({key} AS TEXT), CAST({value} AS BLOB), digest"),
        |r| {
            Ok((
                r.get::<_, String>(1)?,
                r.get::<_, String>(2)?,
                r.get::<_, Vec<u8>>(3)?,
                r.get::<_, Option<String>>(4)?,
            ))
        },
    );
    let records = s
        .rows
        .into_iter()
        .map(|(rowid, (job, key, bytes, digest))| Record {
            rowid,
            job,
            key,
            bytes,
            digest,
        })
        .collect();
    (records, s.gaps)
}

/// The (job, key) pairs the table's primary-key index lists, when the
/// whole index reads back. It lives on pages of its own, so it tells what
/// rows the lost pages of the table held.
fn index_keys(old: &Connection, table: &str, key: &str) -> Option<BTreeSet<(String, String)>> {
    let sql = format!(
        "SELECT job_id, CAST({key} AS TEXT) FROM {table} INDEXED BY sqlite_autoindex_{table}_1"
    );
    let mut stmt = old.prepare(&sql).ok()?;
    let rows = stmt
        .query_map([], |r| Ok((r.get::<_, String>(0)?, r.get::<_, String>(1)?)))
        .ok()?;
    rows.collect::<rusqlite::Result<BTreeSet<_>>>().ok()
}

/// What was left behind of a job whose own row is lost.
#[derive(Default)]
struct Orphan {
    rows: [usize; 4],
}

/// Rebuilds the store in `dir` from what is intact (see the module docs).
pub fn recover_store(dir: &Path) -> Result<RecoverReport, StoreError> {
    let file = dir.join(STORE_FILE);
    let staging = dir.join(format!("{STORE_FILE}.recovering"));
    let _ = std::fs::remove_dir_all(&staging);
    let io = |e: std::io::Error| StoreError::Corrupt {
        what: "store file",
        reason: e.to_string(),
    };
    std::fs::create_dir_all(&staging).map_err(io)?;
    let (old, pages) = open_copy(&file, &staging.join("damaged.sqlite3"))?;
    let new_dir = staging.join("new");
    drop(SqliteStore::open(&new_dir)?);
    let new = Connection::open(new_dir.join(STORE_FILE))?;
    let mut lost = Vec::new();
    let mut repaired = Vec::new();
    // Pages the header counts and the file does not hold are gone (what
    // they held is found missing below, as far as it can be told).
    if pages.header > pages.held {
        lost.push(format!(
            "file: {} of the {} pages its header counts are gone (it holds {})",
            pages.header - pages.held,
            pages.header,
            pages.held
        ));
    } else if pages.header < pages.held {
        repaired.push(format!(
            "file: its header counts {} pages, it holds {}: read as {}",
            pages.header, pages.held, pages.held
        ));
    }
    if pages.partial > 0 {
        lost.push(format!(
            "file: it ends in a partial page ({} bytes), left out",
            pages.partial
        ));
    }
    let mut found = [0usize; 4];
    let mut copied = [0usize; 4];

    // Jobs, by their number (the rowid).
    let jobs = salvage_rows(&old, "jobs", &job_columns(&old), |r| {
        Ok((SqliteStore::row_at(r, 1)?, r.get::<_, Option<String>>(16)?))
    });
    for g in &jobs.gaps {
        lost.push(format!("table jobs: {g}"));
    }
    let mut kept: BTreeMap<String, (i64, JobRow)> = BTreeMap::new();
    let mut rejected: BTreeSet<i64> = BTreeSet::new();
    for (seq, (row, digest)) in jobs.rows {
        if digest.is_some_and(|d| d != job_digest(&row)) {
            lost.push(format!(
                "job {}: its row does not match its SHA-256 (edited or damaged); left behind",
                row.id
            ));
            rejected.insert(seq);
            continue;
        }
        kept.insert(row.id.clone(), (seq, row));
    }
    let (generations, gen_gaps) = read_records(&old, "generations", "generation", "state");
    let (evaluations, eval_gaps) = read_records(&old, "evaluations", "key", "result");
    let (results, result_gaps) = read_records(&old, "results", "name", "content");
    let indexed = [
        index_keys(&old, "generations", "generation"),
        index_keys(&old, "evaluations", "key"),
        index_keys(&old, "results", "name"),
    ];
    for (slot, (keys, read)) in indexed
        .iter()
        .zip([generations.len(), evaluations.len(), results.len()])
        .enumerate()
    {
        if let Some(n) = keys.as_ref().map(BTreeSet::len).filter(|&n| n > read) {
            let table = ["generations", "evaluations", "results"][slot];
            lost.push(format!(
                "table {table}: {} of the {n} rows its key index lists do not read back",
                n - read
            ));
        }
    }
    let highest_given: Option<i64> = old
        .query_row(
            "SELECT seq FROM sqlite_sequence WHERE name = 'jobs'",
            [],
            |r| r.get(0),
        )
        .ok();
    let highest = kept
        .values()
        .map(|(seq, _)| *seq)
        .chain(highest_given)
        .chain(
            [&generations, &evaluations, &results]
                .into_iter()
                .flatten()
                .filter_map(|r| job_number(&r.job)),
        )
        .max()
        .unwrap_or(0);
    let numbers: BTreeSet<i64> = kept.values().map(|(seq, _)| *seq).collect();
    let missing: Vec<i64> = (1..=highest)
        .filter(|n| !numbers.contains(n) && !rejected.contains(n))
        .collect();
    found[0] = numbers.len() + rejected.len() + missing.len();
    if !missing.is_empty() {
        lost.push(format!(
            "{} of {} jobs do not read back: {}",
            missing.len(),
            found[0],
            ranges(&missing, "job-")
        ));
    }
    for (seq, row) in kept.values() {
        SqliteStore::insert_row(&new, *seq, row)?;
        copied[0] += 1;
    }
    new.execute(
        "UPDATE sqlite_sequence SET seq = MAX(seq, ?1) WHERE name = 'jobs'",
        params![highest],
    )?;
    if new.changes() == 0 {
        new.execute(
            "INSERT INTO sqlite_sequence (name, seq) VALUES ('jobs', ?1)",
            params![highest],
        )?;
    }

    let mut orphans: BTreeMap<String, Orphan> = BTreeMap::new();
    let mut generations_kept: BTreeMap<String, BTreeSet<i64>> = BTreeMap::new();
    let mut damaged_results: BTreeSet<String> = BTreeSet::new();
    let mut result_rows: BTreeMap<String, Vec<Record>> = BTreeMap::new();
    for (slot, records) in [(1, generations), (2, evaluations), (3, results)] {
        for rec in records {
            found[slot] += 1;
            if !kept.contains_key(&rec.job) {
                orphans.entry(rec.job).or_default().rows[slot] += 1;
                continue;
            }
            if rec
                .digest
                .as_deref()
                .is_some_and(|d| d != sha256_hex(&rec.bytes))
            {
                let what = ["", "generation", "evaluation", "result file"][slot];
                lost.push(format!(
                    "job {}: {what} {}: SHA-256 does not match; left behind",
                    rec.job, rec.key
                ));
                if slot == 3 {
                    damaged_results.insert(rec.job);
                }
                continue;
            }
            let digest = rec.digest.clone().unwrap_or_else(|| sha256_hex(&rec.bytes));
            match slot {
                1 => {
                    let generation: i64 = rec.key.parse().unwrap_or(-1);
                    let text = String::from_utf8_lossy(&rec.bytes).into_owned();
                    new.execute(
                        "INSERT INTO generations (job_id, generation, state, digest)
                         VALUES (?1, ?2, ?3, ?4)",
                        params![rec.job, generation, text, digest],
                    )?;
                    generations_kept
                        .entry(rec.job)
                        .or_default()
                        .insert(generation);
                    copied[1] += 1;
                }
                2 => {
                    let text = String::from_utf8_lossy(&rec.bytes).into_owned();
                    new.execute(
                        "INSERT INTO evaluations (job_id, key, result, digest)
                         VALUES (?1, ?2, ?3, ?4)",
                        params![rec.job, rec.key, text, digest],
                    )?;
                    copied[2] += 1;
                }
                _ => result_rows.entry(rec.job.clone()).or_default().push(rec),
            }
        }
    }
    if !orphans.is_empty() {
        let mut numbers: Vec<i64> = orphans.keys().filter_map(|j| job_number(j)).collect();
        numbers.sort_unstable();
        let sum = |t: usize| orphans.values().map(|o| o.rows[t]).sum::<usize>();
        lost.push(format!(
            "{} jobs whose own row does not read back ({}) leave behind {} generations, \
             {} evaluations and {} result files",
            orphans.len(),
            ranges(&numbers, "job-"),
            sum(1),
            sum(2),
            sum(3)
        ));
    }
    for (slot, gaps) in [(1, &gen_gaps), (2, &eval_gaps), (3, &result_gaps)] {
        let table = ["", "generations", "evaluations", "results"][slot];
        for g in gaps.iter() {
            lost.push(format!("table {table}: {g}"));
        }
    }

    // Generations a kept job counts as done but that did not read back.
    let mut missing_generations = 0;
    for (id, (_, row)) in &kept {
        let have = generations_kept.get(id);
        let gone: Vec<i64> = (0..row.generations_done as i64)
            .filter(|g| !have.is_some_and(|h| h.contains(g)))
            .collect();
        if !gone.is_empty() {
            missing_generations += gone.len();
            let last = have.and_then(|h| h.last().copied());
            let next = if row.state.is_final() {
                String::new()
            } else {
                match last {
                    Some(l) => format!("; it resumes from generation {l}"),
                    None => "; it starts again from generation 0".to_string(),
                }
            };
            lost.push(format!(
                "job {id}: generations {} of {} do not read back{next}",
                ranges(&gone, ""),
                row.generations_done
            ));
        }
        if !row.state.is_final() {
            let done = have.and_then(|h| h.last()).map_or(0, |l| l + 1);
            new.execute(
                "UPDATE jobs SET generations_done = ?1 WHERE id = ?2",
                params![done, id],
            )?;
        }
    }
    found[1] += missing_generations;
    for (slot, keys) in indexed.iter().enumerate() {
        if let Some(keys) = keys {
            found[slot + 1] = found[slot + 1].max(keys.len());
        }
    }

    // Result files: a succeeded job keeps them all or none. Which files it
    // had, the results' key index says when it reads back; else its files,
    // written in one transaction, are rows in a run, and a gap next to one
    // of them may have held more.
    let next_to_gap = |rowid: i64| {
        result_gaps
            .iter()
            .any(|g| g.after == Some(rowid) || g.until == Some(rowid))
    };
    let all_there = |id: &str, files: &[Record]| match &indexed[2] {
        Some(keys) => {
            let listed: BTreeSet<&str> = keys
                .iter()
                .filter(|(job, _)| job == id)
                .map(|(_, name)| name.as_str())
                .collect();
            let read: BTreeSet<&str> = files.iter().map(|f| f.key.as_str()).collect();
            listed == read
        }
        None => !files.iter().any(|f| next_to_gap(f.rowid)),
    };
    for (id, (_, row)) in &kept {
        if row.state != JobState::Succeeded {
            continue;
        }
        let files = result_rows.remove(id).unwrap_or_default();
        let whole = !damaged_results.contains(id) && !files.is_empty() && all_there(id, &files);
        if whole {
            for f in files {
                let digest = f.digest.clone().unwrap_or_else(|| sha256_hex(&f.bytes));
                new.execute(
                    "INSERT INTO results (job_id, name, content, digest) VALUES (?1, ?2, ?3, ?4)",
                    params![f.job, f.key, f.bytes, digest],
                )?;
                copied[3] += 1;
            }
            continue;
        }
        if files.is_empty() && !damaged_results.contains(id) && indexed[2].is_none() {
            found[3] += 1;
        }
        let reason = if damaged_results.contains(id) {
            "a result file was damaged in the store"
        } else {
            "its result files did not all read back"
        };
        lost.push(format!(
            "job {id}: {reason}: it becomes FAILED ({} intact files left behind with it)",
            files.len()
        ));
        new.execute(
            "UPDATE jobs SET state = 4, error = ?1 WHERE id = ?2",
            params![
                format!("{reason} and left behind by `ftw store recover`; submit the job again"),
                id
            ],
        )?;
    }
    // Files of a job that has not succeeded are not results (none are stored).
    for (id, files) in result_rows {
        lost.push(format!(
            "job {id}: {} result files of a job that has not succeeded; left behind",
            files.len()
        ));
    }
    // Every kept row under the digest of what it now says.
    for id in kept.keys() {
        if let Some(row) = read_checked(&new, id)? {
            write_row(&new, &row)?;
        }
    }
    drop(new);
    drop(old);

    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let damaged = dir.join(format!("{STORE_FILE}.damaged-{stamp}"));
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
    std::fs::rename(new_dir.join(STORE_FILE), &file).map_err(io)?;
    let _ = std::fs::remove_dir_all(&staging);
    Ok(RecoverReport {
        file,
        damaged,
        found,
        copied,
        repaired,
        lost,
    })
}
