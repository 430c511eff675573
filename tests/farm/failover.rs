//! Two coordinators on one PostgreSQL database (issue 41): the first leads,
//! the second stands by without listening; the leader killed with SIGKILL
//! in the middle of a job, the standby takes the lead when the lease runs
//! out (3 s here), listens on the same address, resumes the job from its
//! last stored generation, and the job ends as the embedded run does, byte
//! for byte. (That a coordinator that lost the lead cannot write is shown
//! against the database itself, in the store's tests.)

use super::*;

fn log(farm: &Farm, n: usize) -> String {
    std::fs::read_to_string(farm.dir.path().join(format!("coordinator-{n}.log")))
        .unwrap_or_default()
}

#[test]
fn a_standby_takes_over_from_a_leader_killed_mid_job_to_the_identical_result() {
    let _serial = serial();
    // The PostgreSQL tests run unless this run leaves them out on purpose.
    if ftw_farm::test_postgres::server_url().is_none() {
        return;
    }
    let job = job_file();
    let reference = embedded(&job);
    let mut farm = Farm::on(Store::Postgres, None);
    farm.start_coordinator();
    // The same address: a standby listens only once it leads.
    let mut standby = farm.spawn_coordinator(&[]);
    farm.start_worker(2);
    let id = farm.submit(&job);
    farm.wait_for(&id, 120, "at generation 3", |j| j.generations_done >= 3);
    assert!(
        standby.child.try_wait().unwrap().is_none(),
        "the standby exited: {}",
        log(&farm, 2)
    );
    assert!(log(&farm, 2).contains("standing by"), "{}", log(&farm, 2));
    assert!(
        !log(&farm, 2).contains("took the lead"),
        "{}",
        log(&farm, 2)
    );
    let before = farm.job(&id).generations_done;
    eprintln!("killing the leader at generation {before} of {id}");
    farm.kill_coordinator();
    let killed = Instant::now();
    farm.wait_healthy(30);
    eprintln!(
        "the standby serves {:.1} s after the leader was killed",
        killed.elapsed().as_secs_f64()
    );
    farm.coordinator = Some(standby);
    let resumed = farm.job(&id);
    assert!(
        resumed.generations_done >= before,
        "a finished generation was lost: {before} before, {} after",
        resumed.generations_done
    );
    farm.wait_succeeded(&id, 240);
    farm.assert_result(&id, &reference, "result.json differs after a failover");
    let taken = log(&farm, 2);
    assert!(taken.contains("took the lead"), "{taken}");
    assert!(taken.contains("resuming job"), "{taken}");
}

#[test]
fn a_leader_stopped_by_sigterm_hands_over_before_its_lease_runs_out() {
    let _serial = serial();
    if ftw_farm::test_postgres::server_url().is_none() {
        return;
    }
    let mut farm = Farm::on(Store::Postgres, None);
    // A lease of 60 s: a takeover within 20 s is the release.
    farm.start_coordinator_with(&["--lead-seconds", "60"]);
    let standby = farm.spawn_coordinator(&["--lead-seconds", "60"]);
    std::thread::sleep(Duration::from_secs(1));
    let leader = farm.coordinator.as_mut().unwrap();
    sigterm(leader);
    let st = exited_within(leader, 20).expect("the leader exits on SIGTERM");
    assert!(st.success(), "the leader exited with {st}");
    let stopped = Instant::now();
    farm.coordinator = Some(standby);
    farm.wait_healthy(20);
    let took = stopped.elapsed();
    eprintln!(
        "the standby serves {:.1} s after the leader stopped",
        took.as_secs_f64()
    );
    assert!(
        log(&farm, 1).contains("gave up the lead"),
        "{}",
        log(&farm, 1)
    );
    assert!(log(&farm, 2).contains("took the lead"), "{}", log(&farm, 2));
    let quick = quick_job_file();
    farm.start_worker(2);
    let id = farm.submit(&quick);
    farm.wait_succeeded(&id, 120);
    farm.assert_result(
        &id,
        &embedded(&quick),
        "result.json differs on the new leader",
    );
}

/// Seconds since midnight UTC of a log line's timestamp
/// (`2026-12-24T15:23:06.371261Z ...`).
fn log_time(line: &str) -> Option<f64> {
    let t = line.split_whitespace().next()?.split('T').nth(1)?;
    let t = t.trim_end_matches('Z');
    let mut parts = t.split(':');
    let h: f64 = parts.next()?.parse().ok()?;
    let m: f64 = parts.next()?.parse().ok()?;
    let s: f64 = parts.next()?.parse().ok()?;
    Some(h * 3600.0 + m * 60.0 + s)
}

/// Seconds since midnight UTC now.
fn now_of_day() -> f64 {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    t % 86_400.0
}

/// Issue 41's failover run: two coordinators on one database, the leader
/// killed with SIGKILL every 10 s for a minute, the killed one started
/// again at once as the standby (so the two alternate); two design jobs
/// run through it. Each job ends byte-identical to its embedded run; the
/// time from each kill to the new leader's first leased task (its log's
/// `first tasks leased`) is printed, median and max, for BENCHMARKS.md.
/// About 3 minutes: `cargo test -p ftw --test farm leader_killed_every_10_s
/// -- --ignored --nocapture`.
#[test]
#[ignore = "a minute of kills and two long jobs; BENCHMARKS.md has its figures"]
fn a_leader_killed_every_10_s_for_a_minute_loses_nothing_and_its_standby_leases_within_seconds() {
    let _serial = serial();
    if ftw_farm::test_postgres::server_url().is_none() {
        return;
    }
    let long = |seed: u64| {
        let path =
            std::env::temp_dir().join(format!("ftw-failover-{seed}-{}.toml", std::process::id()));
        let spec = std::fs::read_to_string(job_file())
            .unwrap()
            .replace("seed = 42", &format!("seed = {seed}"))
            .replace("max_generations = 12", "max_generations = 60")
            .replace("grid = 0.08", "grid = 0.04");
        std::fs::write(&path, spec).unwrap();
        path
    };
    let jobs = [long(42), long(43)];
    let references: Vec<Vec<u8>> = jobs.iter().map(|j| embedded(j)).collect();
    let mut farm = Farm::on(Store::Postgres, None);
    farm.start_coordinator();
    let mut standby = farm.spawn_coordinator(&[]);
    let mut standby_log = farm.starts;
    farm.start_worker(1);
    farm.start_worker(1);
    let ids: Vec<String> = jobs.iter().map(|j| farm.submit(j)).collect();
    let start = Instant::now();
    let mut takeovers = Vec::new();
    for k in 1..=6u32 {
        let at = Duration::from_secs(10 * u64::from(k));
        if let Some(wait) = at.checked_sub(start.elapsed()) {
            std::thread::sleep(wait);
        }
        let running = ids.iter().filter(|id| !farm.job(id).is_final()).count();
        farm.kill_coordinator();
        let killed = now_of_day();
        // The standby takes the lead; only then does the killed one come
        // back, as the standby (so that the two alternate).
        let leader_log = standby_log;
        farm.coordinator = Some(standby);
        let line_of = |farm: &Farm, what: &str| {
            log(farm, leader_log)
                .lines()
                .find(|l| l.contains(what))
                .and_then(log_time)
        };
        let deadline = Instant::now() + Duration::from_secs(30);
        while line_of(&farm, "took the lead").is_none() {
            assert!(
                Instant::now() < deadline,
                "kill {k}: coordinator-{leader_log} did not take the lead in 30 s: {}",
                log(&farm, leader_log)
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        // Its first leased task (only while a job still has work).
        let took = loop {
            if let Some(t) = line_of(&farm, "first tasks leased") {
                break Some((t - killed).rem_euclid(86_400.0));
            }
            if running == 0 || Instant::now() > deadline {
                break None;
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        standby = farm.spawn_coordinator(&[]);
        standby_log = farm.starts;
        eprintln!(
            "kill {k}: {running} job(s) running; the new leader (coordinator-{leader_log}) leased its \
first task {}",
            took.map_or("- (nothing to lease)".to_string(), |t| format!("{t:.2} s after the kill"))
        );
        if let Some(t) = took {
            takeovers.push(t);
        }
    }
    farm.wait_healthy(30);
    for (id, reference) in ids.iter().zip(&references) {
        farm.wait_succeeded(id, 600);
        farm.assert_result(
            id,
            reference,
            &format!("{id}: result.json differs after the kills"),
        );
    }
    assert!(
        takeovers.len() >= 3,
        "at least three kills fell in the middle of a job: {takeovers:?}"
    );
    takeovers.sort_by(f64::total_cmp);
    let median = takeovers[takeovers.len() / 2];
    let max = takeovers[takeovers.len() - 1];
    eprintln!(
        "kill to first task leased by the new leader: median {median:.2} s, max {max:.2} s over {} takeovers ({takeovers:?})",
        takeovers.len()
    );
    drop(standby);
    for j in &jobs {
        let _ = std::fs::remove_file(j);
    }
}

/// Issue 41: workers and clients given several coordinator addresses
/// follow the one that listens (only a leader does): a dead address first,
/// the coordinator second, and a job submitted, evaluated and listed
/// through that list; a mistyped address in it is an error naming it.
#[test]
fn workers_and_clients_given_several_addresses_reach_the_one_that_listens() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    let dead = format!("http://127.0.0.1:{}", free_port());
    let both = format!("{dead},{}", farm.url());
    farm.start_worker_at(1, &both);
    let quick = quick_job_file();
    let out = farm
        .command(&["submit", quick.to_str().unwrap(), "--coordinator", &both])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let id = String::from_utf8(out.stdout).unwrap().trim().to_string();
    farm.wait_succeeded(&id, 120);
    farm.assert_result(&id, &embedded(&quick), "through two addresses");
    let jobs = farm
        .command(&["jobs", "--coordinator", &both])
        .output()
        .unwrap();
    assert!(jobs.status.success());
    assert!(String::from_utf8_lossy(&jobs.stdout).contains(&id));
    let mistyped = format!("{},ftp://127.0.0.1:1", farm.url());
    let o = farm
        .command(&["jobs", "--coordinator", &mistyped])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("ftp://127.0.0.1:1"),
        "{err}"
    );
}
