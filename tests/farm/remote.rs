//! Workers on other machines (issue 15 item 7): a worker behind a TCP proxy
//! that delays each direction by 25 ms, a 50 ms round trip. A worker that
//! held only its capacity waited a round trip for every task; leased ahead,
//! it stays busy, and the result stays byte-identical.

use super::delay_proxy::DelayProxy;
use super::*;

/// The one-way delay of the proxy: a 50 ms round trip.
const ONE_WAY: Duration = Duration::from_millis(25);

/// Waits until the coordinator counts `n` connected workers.
fn wait_workers(farm: &Farm, n: f64) {
    let deadline = Instant::now() + Duration::from_secs(20);
    while farm.metric("ftw_workers") != Some(n) {
        assert!(
            Instant::now() < deadline,
            "{n} workers not connected in 20 s"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A worker of capacity 2 that holds only its capacity pays a round trip
/// per task, so `E` evaluations take at least `E / 2` round trips. Leased
/// ahead, the job finishes in well under half that floor, and its result is
/// the embedded run's byte for byte. (The speed against a local worker is
/// measured by `cargo bench -p ftw --bench farm -- remote`.)
#[test]
fn a_worker_behind_a_50_ms_round_trip_is_kept_busy_and_changes_nothing() {
    let _serial = serial();
    let job = quick_job_file();
    let reference = embedded(&job);
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    let proxy = DelayProxy::start(farm.port, ONE_WAY);
    farm.start_worker_at(2, &format!("http://127.0.0.1:{}", proxy.port));
    wait_workers(&farm, 1.0);
    let t = Instant::now();
    let id = farm.submit(&job);
    farm.wait_succeeded(&id, 180);
    let took = t.elapsed().as_secs_f64();
    let evaluations = farm.metric("ftw_task_results_total").unwrap();
    let floor = evaluations / 2.0 * 2.0 * ONE_WAY.as_secs_f64();
    eprintln!(
        "{evaluations} evaluations through a 50 ms round trip: {took:.2} s \
         (a round trip per task: at least {floor:.2} s)"
    );
    assert!(
        evaluations > 200.0,
        "the job ran {evaluations} evaluations on the worker"
    );
    assert!(
        took < floor / 2.0,
        "{evaluations} evaluations through a 50 ms round trip took {took:.2} s; \
         a round trip per task would take at least {floor:.2} s"
    );
    farm.assert_result(&id, &reference, "through the delaying proxy");
}

/// The far worker holds a queue of leased tasks when it is killed: they go
/// back to the queue with the rest of its leases and the result is
/// unchanged.
#[test]
fn a_far_worker_killed_with_a_full_queue_changes_nothing() {
    let _serial = serial();
    let job = job_file();
    let reference = embedded(&job);
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    let proxy = DelayProxy::start(farm.port, ONE_WAY);
    let far = farm.start_worker_at(2, &format!("http://127.0.0.1:{}", proxy.port));
    wait_workers(&farm, 1.0);
    let id = farm.submit(&job);
    farm.wait_for(&id, 120, "in generation 3", |j| j.generations_done >= 3);
    let started = farm.metric("ftw_tasks_reissued_total").unwrap_or(0.0);
    farm.workers[far].kill();
    farm.start_worker(2);
    farm.wait_succeeded(&id, 300);
    assert!(
        farm.metric("ftw_tasks_reissued_total").unwrap_or(0.0) > started,
        "the killed worker's leases were taken back"
    );
    farm.assert_result(&id, &reference, "after the far worker was killed");
}
