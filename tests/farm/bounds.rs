//! What a peer can make the coordinator hold, compute or write (issue 37,
//! items 7 and 8): each bound shown against the abuse that found it.

use super::abuse::{fake_worker, lie, threads_of};
use super::*;

use ftw_farm::{proto, RECHECK_MAX_RUNNING};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Eight heavy `Evaluate` calls answered with garbage (by eight sessions, so
/// that every answer is rechecked) made the coordinator recompute all eight
/// at once: 20 CPU s in 13 s. The rechecks run at most
/// [`RECHECK_MAX_RUNNING`] at a time, each on a thread of its own, so the
/// coordinator's threads show how many run; every liar is still caught.
#[test]
fn rechecks_of_garbage_answers_run_at_most_the_bound_at_once() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    let pid = farm.coordinator.as_ref().unwrap().child.id();
    let spec = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/p4.toml"),
    )
    .unwrap();
    let liars = 8;
    let stop = Arc::new(AtomicBool::new(false));
    let workers: Vec<_> = (0..liars)
        .map(|_| fake_worker(&farm, 1, lie, stop.clone()))
        .collect();
    std::thread::sleep(Duration::from_millis(500));
    let before = threads_of(pid);
    let config = farm.client();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let calls = runtime.spawn(async move {
        let jobs = config.jobs().await.unwrap();
        let mut set = tokio::task::JoinSet::new();
        for _ in 0..liars {
            let mut jobs = jobs.clone();
            let spec = spec.clone();
            set.spawn(async move {
                let request = proto::EvaluateRequest {
                    spec,
                    format: proto::SpecFormat::Toml as i32,
                };
                jobs.evaluate(request)
                    .await
                    .map(|_| ())
                    .map_err(|e| e.code())
            });
        }
        let mut codes = Vec::new();
        while let Some(r) = set.join_next().await {
            codes.push(r.unwrap());
        }
        codes
    });
    let mut peak = before;
    while !calls.is_finished() {
        peak = peak.max(threads_of(pid));
        std::thread::sleep(Duration::from_millis(20));
    }
    let codes = runtime.block_on(calls).unwrap();
    stop.store(true, Ordering::Relaxed);
    for w in workers {
        let _ = w.join();
    }
    assert!(
        codes.iter().all(|c| *c == Err(tonic::Code::Unavailable)),
        "every garbage answer is caught: {codes:?}"
    );
    assert_eq!(
        farm.metric("ftw_workers_quarantined_total"),
        Some(liars as f64)
    );
    assert!(
        peak <= before + RECHECK_MAX_RUNNING + 2,
        "threads grew from {before} to {peak} while {liars} answers were rechecked \
         (at most {RECHECK_MAX_RUNNING} at once)"
    );
}
