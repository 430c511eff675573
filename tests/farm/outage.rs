//! The PostgreSQL server stopped in the middle of a job (issue 41): the job
//! pauses (it neither fails nor loses a generation), calls that need the
//! store answer UNAVAILABLE meanwhile, and when the server is back the job
//! goes on by itself to the result of the embedded run, byte for byte.
//!
//! The test runs a server of its own (`tests/farm/postgres.sh`), so that it
//! can stop it without stopping the other tests' server. The default run
//! stops it for 5 s; the 30 s is the ignored test
//! `a_database_stopped_for_30_s_mid_job_pauses_it_and_it_goes_on`
//! (`cargo test -p ftw --test farm outage -- --ignored`).

use super::*;

/// A throwaway PostgreSQL server of this test's own, stopped when dropped.
struct Server {
    dir: tempfile::TempDir,
    url: String,
}

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/farm/postgres.sh")
}

impl Server {
    fn cluster(dir: &Path) -> PathBuf {
        dir.join("cluster")
    }

    fn run(args: &[&str]) -> String {
        let out = Command::new(script()).args(args).output().unwrap();
        assert!(
            out.status.success(),
            "tests/farm/postgres.sh {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap().trim().to_string()
    }

    fn start() -> Server {
        let dir = tempfile::tempdir().unwrap();
        // The server may run as user postgres (when the tests run as root).
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
        let cluster = Server::cluster(dir.path());
        let url = Server::run(&["start", cluster.to_str().unwrap(), &free_port().to_string()]);
        Server { dir, url }
    }

    fn stop(&self) {
        Server::run(&["stop", Server::cluster(self.dir.path()).to_str().unwrap()]);
    }

    fn restart(&self) {
        Server::run(&[
            "restart",
            Server::cluster(self.dir.path()).to_str().unwrap(),
        ]);
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = Command::new(script())
            .args(["stop", Server::cluster(self.dir.path()).to_str().unwrap()])
            .output();
    }
}

/// The coordinator's log of its first start.
fn coordinator_log(farm: &Farm) -> String {
    std::fs::read_to_string(farm.dir.path().join("coordinator-1.log")).unwrap_or_default()
}

/// Stops the database for `outage` in the middle of a job and checks the
/// job pauses, then goes on to the embedded run's result.
fn database_stopped_mid_job(outage: Duration) {
    let _serial = serial();
    // The PostgreSQL tests run unless this run leaves them out on purpose.
    if ftw_farm::test_postgres::server_url().is_none() {
        return;
    }
    let job = job_file();
    let reference = embedded(&job);
    let server = Server::start();
    let mut farm = Farm::new(None);
    farm.postgres = Some(server.url.clone());
    farm.start_coordinator();
    farm.start_worker(2);
    let id = farm.submit(&job);
    farm.wait_for(&id, 120, "at generation 2", |j| j.generations_done >= 2);
    let before = farm.job(&id).generations_done;
    eprintln!("stopping the database at generation {before} of {id} for {outage:?}");
    let stopped = Instant::now();
    server.stop();
    // The job reaches its next store call and pauses there.
    while !coordinator_log(&farm).contains("job paused until it is back") {
        assert!(
            stopped.elapsed() < outage + Duration::from_secs(120),
            "the job did not pause with the database stopped; logs in {}",
            farm.dir.path().display()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let paused_after = stopped.elapsed();
    // Meanwhile a call that reads the store says why it cannot answer.
    let request_id = id.clone();
    let e = farm
        .call(|c| async move { c.job(&request_id).await })
        .unwrap_err();
    assert_eq!(e.code(), "UNAVAILABLE", "{e:?}");
    assert!(e.message().contains("cannot reach its database"), "{e:?}");
    if let Some(rest) = outage.checked_sub(stopped.elapsed()) {
        std::thread::sleep(rest);
    }
    let down = stopped.elapsed();
    assert!(
        farm.coordinator
            .as_mut()
            .unwrap()
            .child
            .try_wait()
            .unwrap()
            .is_none(),
        "the coordinator exited with the database stopped"
    );
    server.restart();
    eprintln!(
        "database back after {:.1} s (the job paused {:.1} s after the stop)",
        down.as_secs_f64(),
        paused_after.as_secs_f64()
    );
    let after = farm.job(&id);
    assert_eq!(after.state, Some(JobState::Running), "{after:?}");
    assert!(after.generations_done >= before, "a generation was lost");
    farm.wait_succeeded(&id, 240);
    farm.assert_result(
        &id,
        &reference,
        "result.json differs after the database was stopped mid-job",
    );
    let log = coordinator_log(&farm);
    assert!(log.contains("the store is back: job goes on"), "{log}");
}

#[test]
fn a_database_stopped_for_5_s_mid_job_pauses_it_and_it_goes_on() {
    database_stopped_mid_job(Duration::from_secs(5));
}

/// The 30 s (README "The farm"): ignored in the default run.
#[test]
#[ignore]
fn a_database_stopped_for_30_s_mid_job_pauses_it_and_it_goes_on() {
    database_stopped_mid_job(Duration::from_secs(30));
}
