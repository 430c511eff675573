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
