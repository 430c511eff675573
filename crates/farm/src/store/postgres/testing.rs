//! Fresh databases for the tests that run against the PostgreSQL store
//! (this crate's store tests, its in-process farm tests and the workspace's
//! end-to-end farm tests), on the server `FTW_TEST_POSTGRES_URL` names.
//!
//! Every test gets a database of its own, so they run in parallel. The
//! variable is required: without it the tests fail, saying how to start a
//! throwaway server (`tests/farm/postgres.sh`), unless `FTW_TEST_POSTGRES=skip`
//! says that this run leaves PostgreSQL out on purpose.

use std::sync::atomic::{AtomicU64, Ordering};

/// The variable with the test server's URL.
pub const URL_VAR: &str = "FTW_TEST_POSTGRES_URL";

/// The variable that, set to `skip`, leaves the PostgreSQL tests out.
pub const SKIP_VAR: &str = "FTW_TEST_POSTGRES";

/// The URL of the test server, `None` when `FTW_TEST_POSTGRES=skip`.
///
/// # Panics
/// When neither variable is set: the PostgreSQL tests do not pass by not
/// running.
pub fn server_url() -> Option<String> {
    if let Ok(url) = std::env::var(URL_VAR) {
        if !url.is_empty() {
            return Some(url);
        }
    }
    if std::env::var(SKIP_VAR).is_ok_and(|v| v == "skip") {
        eprintln!("{SKIP_VAR}=skip: the PostgreSQL store is not tested in this run");
        return None;
    }
    panic!(
        "{URL_VAR} is not set: the PostgreSQL store's tests need a server. Start a throwaway \
         one with `export {URL_VAR}=$(tests/farm/postgres.sh start /tmp/ftw-pg)` (Debian: \
         apt-get install postgresql), or set {SKIP_VAR}=skip to leave them out of this run \
         (README \"Set-up\")"
    )
}

/// The URL `server` with its database replaced by `database`.
fn with_database(server: &str, database: &str) -> String {
    let (base, query) = match server.split_once('?') {
        Some((b, q)) => (b, Some(q)),
        None => (server, None),
    };
    // After the scheme's `//`, the first `/` starts the database name.
    let start = base.find("//").map_or(0, |i| i + 2);
    let host_end = base[start..].find('/').map_or(base.len(), |i| start + i);
    let mut url = format!("{}/{database}", &base[..host_end]);
    if let Some(q) = query {
        url = format!("{url}?{q}");
    }
    url
}

/// A new, empty database on the test server, named after `label`; its
/// URL. `None` when `FTW_TEST_POSTGRES=skip`.
///
/// # Panics
/// As [`server_url`], and when the server refuses to make the database.
pub fn fresh_database(label: &str) -> Option<String> {
    static COUNT: AtomicU64 = AtomicU64::new(0);
    let server = server_url()?;
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    let clean: String = label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .take(30)
        .collect();
    let name = format!(
        "ftw_{clean}_{}_{}_{nanos}",
        std::process::id(),
        COUNT.fetch_add(1, Ordering::Relaxed)
    );
    // The synchronous client runs a runtime of its own, which panics inside
    // an async test's: it runs on a thread of its own.
    let url = server.clone();
    let create = name.clone();
    std::thread::spawn(move || {
        let mut c = postgres::Client::connect(&url, postgres::NoTls)
            .unwrap_or_else(|e| panic!("cannot reach the test server {url}: {e}"));
        c.batch_execute(&format!("CREATE DATABASE {create}"))
            .unwrap_or_else(|e| panic!("cannot make database {create} on {url}: {e}"));
    })
    .join()
    .unwrap_or_else(|p| std::panic::resume_unwind(p));
    Some(with_database(&server, &name))
}

#[cfg(test)]
mod tests {
    use super::with_database;

    #[test]
    fn the_database_of_a_url_is_replaced_and_its_options_kept() {
        assert_eq!(
            with_database("postgres://u@127.0.0.1:5/postgres", "t"),
            "postgres://u@127.0.0.1:5/t"
        );
        assert_eq!(
            with_database("postgresql://u:p@h?sslmode=disable", "t"),
            "postgresql://u:p@h/t?sslmode=disable"
        );
    }
}
