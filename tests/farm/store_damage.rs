//! The store against a damaged disk and a hand that edits it while the
//! coordinator is down (issue 37, items 3 and 4): `ftw store recover` gives
//! back what the pages hold and says what it lost, with its exit status.

use super::*;

/// `ftw store SUBCOMMAND DIR`: exit code and stdout.
fn store(farm: &Farm, action: &str, data: &Path) -> (Option<i32>, String) {
    let out = farm
        .command(&["store", action, data.to_str().unwrap()])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

/// A farm whose store holds three jobs (no worker: they stay unfinished),
/// the coordinator stopped, the store folded into its one file.
fn farm_with_three_jobs() -> (Farm, PathBuf) {
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    for _ in 0..3 {
        farm.submit(&quick_job_file());
    }
    farm.kill_coordinator();
    let data = farm.dir.path().join("data");
    // A sound store is rebuilt whole, and that is exit 0.
    let (code, out) = store(&farm, "recover", &data);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("kept 3 of 3 jobs"), "{out}");
    (farm, data)
}

/// Found by the issue-37 client: a store that lost its last page was
/// rebuilt empty, recover exited 0, and the next job was job-1 again.
#[test]
fn recover_of_a_cut_store_says_what_it_lost_and_exits_1() {
    let _serial = serial();
    let (mut farm, data) = farm_with_three_jobs();
    let file = data.join("ftw.sqlite3");
    let bytes = std::fs::read(&file).unwrap();
    std::fs::write(&file, &bytes[..bytes.len() - 4096]).unwrap();
    let (code, out) = store(&farm, "check", &data);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("the file holds"), "{out}");
    let (code, out) = store(&farm, "recover", &data);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("lost: file: 1 of the"), "{out}");
    assert!(out.contains("kept less than it found"), "{out}");
    // What it kept serves, and ids go on after the highest ever given.
    farm.start_coordinator();
    let jobs = farm.call(|c| async move { c.jobs().await }).unwrap();
    let kept: usize = out
        .split("kept ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap();
    assert_eq!(jobs.len(), kept, "{out}");
    let id = farm.submit(&quick_job_file());
    assert_eq!(id, "job-4", "{out}");
}

/// Found by the issue-37 client: a seed flipped in a stored job while the
/// coordinator was down; `ftw store check` said sound and the job resumed
/// to a result matching neither seed.
#[test]
fn a_seed_edited_while_the_coordinator_is_down_is_found_and_refused_naming_the_job() {
    let _serial = serial();
    let (farm, data) = farm_with_three_jobs();
    let edited = rusqlite::Connection::open(data.join("ftw.sqlite3"))
        .unwrap()
        .execute(
            "UPDATE jobs SET spec = replace(spec, 'seed = 1', 'seed = 2'), seed = 2
             WHERE id = 'job-2'",
            [],
        )
        .unwrap();
    assert_eq!(edited, 1);
    let (code, out) = store(&farm, "check", &data);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("damaged: job job-2: its row"), "{out}");
    // The coordinator does not resume it: it refuses to start, naming it.
    let out = farm
        .command(&[
            "coordinator",
            "--listen",
            &format!("127.0.0.1:{}", farm.port),
            "--data",
            data.to_str().unwrap(),
        ])
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    let error = stderr
        .lines()
        .find(|l| l.starts_with("error: "))
        .unwrap_or("");
    assert!(
        error.contains("job job-2")
            && error.contains("damaged")
            && error.contains("ftw store check"),
        "{stderr}"
    );
}
