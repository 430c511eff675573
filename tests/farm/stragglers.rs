//! A slow or idle worker holds no job hostage (issue 37, item 5): a worker
//! with lease-ahead that holds each (honest) answer 0.9 s, one whose delay
//! ramps up to 10 s, and a crowd of sessions that never answer, each beside
//! one fast `ftw worker`. Each job must end in about the time the fast
//! worker alone needs, with the embedded run's result.json.

use super::liars::{fake_peer, Peer, Reply};
use super::*;

use ftw_farm::proto;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// How a fake peer answers: from the task and its place in the session.
type Answers = Box<dyn FnMut(&proto::Task, usize) -> Reply + Send>;

/// Seconds from submit to success of the quick job on a farm with one
/// `ftw worker` of capacity 2 and nothing else.
fn baseline() -> Duration {
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    farm.start_worker(2);
    let t = Instant::now();
    let id = farm.submit(&quick_job_file());
    farm.wait_succeeded(&id, 120);
    t.elapsed()
}

/// Runs the quick job with `peers` (started first) and one `ftw worker` of
/// capacity 2 presenting `token` (the shared worker token when None);
/// checks result.json and returns the wall time and the backups leased.
fn run_beside(
    farm: &mut Farm,
    token: Option<&str>,
    peers: Vec<(Peer, Answers)>,
) -> (Duration, f64) {
    let stop = Arc::new(AtomicBool::new(false));
    let handles: Vec<_> = peers
        .into_iter()
        .map(|(peer, mut reply)| {
            fake_peer(
                farm,
                peer,
                move |t, turn| reply(t, turn.answer),
                stop.clone(),
            )
        })
        .collect();
    std::thread::sleep(Duration::from_secs(1));
    match token {
        Some(t) => farm.start_worker_as(2, t),
        None => farm.start_worker(2),
    };
    let t = Instant::now();
    let id = farm.submit(&quick_job_file());
    farm.wait_succeeded(&id, 300);
    let took = t.elapsed();
    stop.store(true, Ordering::Relaxed);
    for h in handles {
        let _ = h.join();
    }
    farm.assert_result(
        &id,
        &embedded(&quick_job_file()),
        "a slow or idle worker changed result.json",
    );
    let backups = farm.metric("ftw_task_backups_total").unwrap_or(0.0);
    (took, backups)
}

fn honest(task: &proto::Task) -> proto::task_result::Outcome {
    ftw_farm::internals::evaluate_task(task)
}

/// A slow worker with lease-ahead, honest but holding each answer 0.9 s
/// and saying it took 1 ms: the job took 28.6 s instead of 1.1 s while the
/// fast worker sat idle (349 of 442 results went to the slow one). A delay
/// ramped to 10 s: 146 s, no backup issued. Now the slow worker holds no
/// more than it drains in 2 s at the speed it shows, the fast worker backs
/// up what it has held 4 times the fast worker's own task time (at least
/// 250 ms), and each beating halves the slow one's window.
#[test]
fn a_slow_worker_with_lease_ahead_holds_no_job_hostage() {
    let _serial = serial();
    let alone = baseline();
    let slow = || Peer {
        lease_ahead: true,
        ..Peer::of(2)
    };
    let fixed: Answers = Box::new(|t, _| Reply::AnswerAfter(honest(t), Duration::from_millis(900)));
    let ramp: Answers = Box::new(|t, n| {
        let d = Duration::from_millis(200 * (n as u64 + 1)).min(Duration::from_secs(10));
        Reply::AnswerAfter(honest(t), d)
    });
    for (what, reply) in [("0.9 s an answer", fixed), ("ramped to 10 s", ramp)] {
        let mut farm = Farm::new(None);
        farm.start_coordinator();
        let (took, backups) = run_beside(&mut farm, None, vec![(slow(), reply)]);
        eprintln!("{what}: {took:?} (the fast worker alone: {alone:?}), {backups} backups");
        assert!(backups >= 1.0, "{what}: no straggler was backed up");
        assert!(
            took < alone + Duration::from_secs(8),
            "{what}: the slow worker held the job {took:?} (alone {alone:?})"
        );
    }
}

/// 1,000 sessions that never answer: 52.8 s instead of 0.55 s. Now one
/// identity opens at most 32 at once and one a second after that (the
/// others are RESOURCE_EXHAUSTED and retry), a session that has returned
/// nothing is leased to after the proven ones and backs nothing up, and the
/// fast worker backs up what the idle ones hold.
#[test]
fn a_hundred_idle_sessions_stall_nothing() {
    let _serial = serial();
    let alone = baseline();
    let mut farm = Farm::new(Some("s3cret-s3cret-s3cret"));
    let fast = ("fast-1", "fast-worker-credential-0123");
    farm.with_worker_credentials(&[fast]);
    farm.start_coordinator();
    let idle: Vec<(Peer, Answers)> = (0..100)
        .map(|_| {
            let hold: Answers = Box::new(|_, _| Reply::Hold);
            (Peer::of(2), hold)
        })
        .collect();
    let (took, backups) = run_beside(&mut farm, Some(fast.1), idle);
    eprintln!("{took:?} (the fast worker alone: {alone:?}), {backups} backups");
    assert!(
        farm.metric("ftw_worker_sessions_refused_total")
            .unwrap_or(0.0)
            >= 1.0,
        "the idle crowd was not rate limited"
    );
    assert!(
        took < alone + Duration::from_secs(8),
        "the idle sessions held the job {took:?} (alone {alone:?})"
    );
}
