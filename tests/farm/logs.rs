//! What the farm's processes say at their default log level, and a worker
//! whose token is refused (issue 38): the coordinator said nothing about
//! where it listens, a worker nothing about connecting, a healthy run
//! logged a WARN, and a worker with a wrong token retried forever.

use super::*;

/// The lines of `log` at `level` (`INFO`, `WARN`), as the fmt layer writes them.
fn at_level<'a>(log: &'a str, level: &str) -> Vec<&'a str> {
    let mark = format!(" {level} ");
    log.lines().filter(|l| l.contains(&mark)).collect()
}

/// At the default level a coordinator writes one INFO line, with where it
/// listens (gRPC, metrics, dashboard), each worker one when it connects,
/// and a healthy run (two workers, so backups of stragglers can race) no
/// WARN anywhere.
#[test]
fn a_healthy_run_at_the_default_log_level_says_where_and_who_and_warns_nothing() {
    let _serial = serial();
    let mut farm = Farm::new(Some("logs-secret-long-enough"));
    farm.default_logs = true;
    let http = free_port();
    farm.start_coordinator_with(&["--http", &format!("127.0.0.1:{http}")]);
    farm.start_worker(1);
    farm.start_worker(2);
    let id = farm.submit(&quick_job_file());
    farm.wait_succeeded(&id, 120);
    let read = |name: &str| std::fs::read_to_string(farm.dir.path().join(name)).unwrap();
    let log = read("coordinator-1.log");
    let info = at_level(&log, "INFO");
    assert_eq!(info.len(), 1, "{log}");
    for place in [
        format!("gRPC http://127.0.0.1:{}", farm.port),
        format!("metrics http://127.0.0.1:{}/metrics", farm.metrics),
        format!("dashboard http://127.0.0.1:{http}/"),
    ] {
        assert!(info[0].contains(&place), "{place} not in {}", info[0]);
    }
    assert_eq!(at_level(&log, "WARN"), Vec::<&str>::new(), "{log}");
    for n in 0..2 {
        let log = read(&format!("worker-{n}.log"));
        let info = at_level(&log, "INFO");
        assert_eq!(info.len(), 1, "{log}");
        assert!(
            info[0].contains("worker connected to the coordinator")
                && info[0].contains(&farm.url()),
            "{log}"
        );
        assert_eq!(at_level(&log, "WARN"), Vec::<&str>::new(), "{log}");
    }
}

/// A worker whose token the coordinator refuses (here: the client token,
/// not the worker token) exits with status 2 and the reason, at once,
/// instead of retrying forever; so does one with no token at all.
#[test]
fn a_worker_with_a_wrong_token_exits_with_the_reason() {
    let _serial = serial();
    let mut farm = Farm::new(Some("right-secret-long-enough"));
    farm.start_coordinator();
    for (token, reason) in [
        (
            Some("right-secret-long-enough"),
            "UNAUTHENTICATED: wrong token (FTW_WORKER_TOKEN)",
        ),
        (
            None,
            "UNAUTHENTICATED: this service requires a token: set FTW_WORKER_TOKEN",
        ),
    ] {
        let mut command = farm.command(&["worker", "--coordinator", &farm.url()]);
        match token {
            Some(t) => command.env("FTW_WORKER_TOKEN", t),
            None => command.env_remove("FTW_WORKER_TOKEN"),
        };
        let child = command
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut worker = Proc {
            child,
            what: "worker".into(),
        };
        let status = exited_within(&mut worker, 10).expect("a refused worker exits");
        assert_eq!(status.code(), Some(2));
        let mut err = String::new();
        use std::io::Read;
        worker
            .child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        let lines: Vec<&str> = err.lines().collect();
        assert_eq!(lines.len(), 1, "one line: {err}");
        let prefix = format!(
            "error: the coordinator at {} refused this worker: ",
            farm.url()
        );
        assert!(lines[0].starts_with(&prefix), "{err}");
        assert!(lines[0][prefix.len()..].starts_with(reason), "{err}");
    }
}
