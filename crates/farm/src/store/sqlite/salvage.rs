//! Reading what a damaged store file still holds, for `ftw store recover`.
//!
//! SQLite refuses a whole file whose header counts more pages than the
//! file holds (a file that lost its last pages, or a wrong count), and a
//! table scan stops at the first page that does not read back. So
//! [`open_copy`] reads a copy whose header's page count is set to the pages
//! the file holds (the original is never written), and [`salvage_rows`]
//! reads a table by rowid ranges around what does not read back: a lost
//! page loses the rows on it, not the rest of the table.

use crate::store::StoreError;
use rusqlite::{Connection, Row};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

/// Bytes of SQLite's file header, which begins with this magic.
const HEADER: usize = 100;
const MAGIC: &[u8] = b"SQLite format 3\0";

/// The page size and the page count a file's header gives, and the pages
/// its length holds (`None` when it is not an SQLite file).
pub(super) struct Pages {
    /// The page size in bytes.
    pub(super) size: u64,
    /// The page count in the header.
    pub(super) header: u64,
    /// Whole pages in the file.
    pub(super) held: u64,
    /// Bytes after the last whole page.
    pub(super) partial: u64,
}

/// The page counts of the SQLite file at `path`.
pub(super) fn pages(path: &Path) -> std::io::Result<Option<Pages>> {
    let mut f = std::fs::File::open(path)?;
    let len = f.metadata()?.len();
    let mut head = [0u8; HEADER];
    if len < HEADER as u64 {
        return Ok(None);
    }
    f.read_exact(&mut head)?;
    if &head[..MAGIC.len()] != MAGIC {
        return Ok(None);
    }
    let size = match u16::from_be_bytes([head[16], head[17]]) {
        1 => 65536,
        s => u64::from(s),
    };
    if size < 512 || !size.is_power_of_two() {
        return Ok(None);
    }
    Ok(Some(Pages {
        size,
        header: u64::from(u32::from_be_bytes([head[28], head[29], head[30], head[31]])),
        held: len / size,
        partial: len % size,
    }))
}

/// What is wrong with the file's length, one line each (empty when the
/// header's page count is the file's).
pub(super) fn page_problems(p: &Pages) -> Vec<String> {
    let mut out = Vec::new();
    if p.header != p.held {
        out.push(format!(
            "the header counts {} pages of {} bytes, the file holds {}{}",
            p.header,
            p.size,
            p.held,
            if p.header > p.held {
                " (it lost its last pages)"
            } else {
                ""
            }
        ));
    }
    if p.partial > 0 {
        out.push(format!(
            "the file ends in a partial page ({} bytes)",
            p.partial
        ));
    }
    out
}

fn io(e: std::io::Error) -> StoreError {
    StoreError::Corrupt {
        what: "store file",
        reason: e.to_string(),
    }
}

/// A copy of the store file `file` (and its write-ahead log) at `copy`,
/// cut to whole pages, with its header's page count set to the pages it
/// holds, opened; and the pages the original has.
pub(super) fn open_copy(file: &Path, copy: &Path) -> Result<(Connection, Pages), StoreError> {
    if !file.is_file() {
        return Err(StoreError::Corrupt {
            what: "store file",
            reason: format!("{}: no such file", file.display()),
        });
    }
    let Some(p) = pages(file).map_err(io)? else {
        return Err(StoreError::Corrupt {
            what: "store file",
            reason: format!(
                "{}: not an SQLite file (its header is gone): nothing can be read from it",
                file.display()
            ),
        });
    };
    std::fs::copy(file, copy).map_err(io)?;
    let wal = |p: &Path| {
        let mut s = p.as_os_str().to_owned();
        s.push("-wal");
        std::path::PathBuf::from(s)
    };
    if wal(file).is_file() {
        std::fs::copy(wal(file), wal(copy)).map_err(io)?;
    }
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(copy)
        .map_err(io)?;
    f.set_len(p.held * p.size).map_err(io)?;
    f.seek(SeekFrom::Start(28)).map_err(io)?;
    f.write_all(&(p.held as u32).to_be_bytes()).map_err(io)?;
    f.sync_all().map_err(io)?;
    drop(f);
    let conn = Connection::open(copy)?;
    // A table whose root page is gone makes SQLite refuse the whole schema;
    // with this it refuses only that table.
    conn.pragma_update(None, "writable_schema", "ON")?;
    Ok((conn, p))
}

/// The rows of a table that read back, with their rowids in order, and the
/// rowid ranges that did not, one line each.
pub(super) struct Salvaged<T> {
    /// (rowid, row), rowids ascending.
    pub(super) rows: Vec<(i64, T)>,
    /// Where reading stopped and where it went on.
    pub(super) gaps: Vec<Gap>,
}

/// Rows that did not read back: after rowid `after` (none: from the
/// start) up to before `until` (none: to the end of the table).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct Gap {
    /// The last rowid read before the gap.
    pub(super) after: Option<i64>,
    /// The first rowid read after it.
    pub(super) until: Option<i64>,
    /// What SQLite said.
    pub(super) error: String,
}

impl std::fmt::Display for Gap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.after, self.until) {
            (None, None) => write!(f, "no row reads back ({})", self.error),
            (Some(a), None) => write!(f, "rows after rowid {a} do not read back ({})", self.error),
            (None, Some(u)) => write!(f, "rows before rowid {u} do not read back ({})", self.error),
            (Some(a), Some(u)) => write!(
                f,
                "rows between rowid {a} and {u} do not read back ({})",
                self.error
            ),
        }
    }
}

/// How one scan from a rowid ended.
enum Scan {
    /// The end of the table.
    End,
    /// An error, after the rows read before it (possibly none).
    Stopped(String),
}

/// Reads rows of `table` with rowid >= `from` into `out` until the end or
/// an error.
fn scan<T>(
    conn: &Connection,
    sql: &str,
    from: i64,
    map: &impl Fn(&Row<'_>) -> rusqlite::Result<T>,
    out: &mut Vec<(i64, T)>,
) -> Scan {
    let mut stmt = match conn.prepare_cached(sql) {
        Ok(s) => s,
        Err(e) => return Scan::Stopped(e.to_string()),
    };
    let rows = stmt.query_map([from], |r| Ok((r.get::<_, i64>(0)?, map(r)?)));
    let rows = match rows {
        Ok(r) => r,
        Err(e) => return Scan::Stopped(e.to_string()),
    };
    for row in rows {
        match row {
            Ok(v) => out.push(v),
            Err(e) => return Scan::Stopped(e.to_string()),
        }
    }
    Scan::End
}

/// What reading from `from` gives: `Some(Some(rowid))` of the first row,
/// `Some(None)` when the table ends cleanly there, `None` when the damage
/// goes on.
fn first_from<T>(
    conn: &Connection,
    sql: &str,
    from: i64,
    map: &impl Fn(&Row<'_>) -> rusqlite::Result<T>,
) -> Option<Option<i64>> {
    let mut probe = Vec::new();
    let ended = matches!(
        scan(conn, &format!("{sql} LIMIT 1"), from, map, &mut probe),
        Scan::End
    );
    match probe.first() {
        Some((id, _)) => Some(Some(*id)),
        None if ended => Some(None),
        None => None,
    }
}

/// The farthest a probe looks past damage: rowids are job numbers and row
/// counts, far below this.
const PROBE_LIMIT: i64 = 1 << 40;

/// Every row of the rowid table `table` that reads back (`columns`, mapped
/// by `map` with the rowid as column 0 and the columns from 1), reading on
/// past every part that does not: after an error, probes at doubling
/// distances find rows that read again, and a bisection finds the first.
pub(super) fn salvage_rows<T>(
    conn: &Connection,
    table: &str,
    columns: &str,
    map: impl Fn(&Row<'_>) -> rusqlite::Result<T>,
) -> Salvaged<T> {
    let sql = format!("SELECT rowid, {columns} FROM {table} WHERE rowid >= ?1 ORDER BY rowid");
    let mut out = Salvaged {
        rows: Vec::new(),
        gaps: Vec::new(),
    };
    let mut from = i64::MIN;
    loop {
        let error = match scan(conn, &sql, from, &map, &mut out.rows) {
            Scan::End => return out,
            Scan::Stopped(e) => e,
        };
        let after = out.rows.last().map(|(id, _)| *id).filter(|&id| id >= from);
        // The first rowid that may lie past the damage.
        let failed = after.map_or(from.max(0), |a| a + 1);
        let mut step = 1i64;
        let found = loop {
            let probe = failed.saturating_add(step);
            if step > PROBE_LIMIT {
                break None;
            }
            if first_from(conn, &sql, probe, &map).is_some() {
                break Some(probe);
            }
            step *= 2;
        };
        let Some(mut good) = found else {
            out.gaps.push(Gap {
                after,
                until: None,
                error,
            });
            return out;
        };
        // The first rowid in (failed, good] from which reading works.
        let mut bad = failed;
        while good - bad > 1 {
            let mid = bad + (good - bad) / 2;
            if first_from(conn, &sql, mid, &map).is_some() {
                good = mid;
            } else {
                bad = mid;
            }
        }
        let until = first_from(conn, &sql, good, &map).flatten();
        out.gaps.push(Gap {
            after,
            until,
            error,
        });
        if until.is_none() {
            // Nothing reads after the damage: the table ends in it.
            return out;
        }
        from = good;
    }
}
