//! What a peer can make the coordinator hold, compute or write (issue 37,
//! items 7 and 8): each bound shown against the abuse that found it.

use super::abuse::{fake_worker, lie, threads_of};
use super::*;

use ftw_farm::{proto, HTTP_HEADER_TIMEOUT, HTTP_MAX_CONNECTIONS, RECHECK_MAX_RUNNING};
use std::io::{Read, Write};
use std::net::TcpStream;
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

/// The descriptors the process `pid` holds open.
fn open_fds(pid: u32) -> usize {
    std::fs::read_dir(format!("/proc/{pid}/fd")).map_or(0, |d| d.count())
}

/// Opens `n` connections to `port`, each sending half a request head.
fn half_sent(port: u16, n: usize) -> Vec<TcpStream> {
    (0..n)
        .filter_map(|_| {
            let mut s = TcpStream::connect(("127.0.0.1", port)).ok()?;
            s.write_all(b"GET /metrics HTTP/1.1\r\nHost: x\r\n").ok()?;
            Some(s)
        })
        .collect()
}

/// True when the server has closed `s` (a read ends, or fails with a reset,
/// within `wait`).
fn closed_by_server(s: &mut TcpStream, wait: Duration) -> bool {
    s.set_read_timeout(Some(wait)).unwrap();
    let mut buf = [0u8; 512];
    loop {
        match s.read(&mut buf) {
            Ok(0) => return true,
            Ok(_) => continue,
            Err(e) => {
                return !matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                )
            }
        }
    }
}

/// 1,100 half-sent requests to either HTTP port took 1,100 descriptors (no
/// header timeout, no connection limit), and gRPC clients timed out until
/// they went. Now each listener holds at most its limit, the gRPC side
/// answers meanwhile, a half-sent (or idle kept-alive) connection is closed
/// at the header timeout, and the ports answer again.
#[test]
fn half_sent_requests_hold_at_most_the_limit_and_are_closed_at_the_header_timeout() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    let dashboard = free_port();
    farm.start_coordinator_with(&["--http", &format!("127.0.0.1:{dashboard}")]);
    let pid = farm.coordinator.as_ref().unwrap().child.id();
    let before = open_fds(pid);
    // An idle kept-alive connection after one whole request.
    let mut idle = TcpStream::connect(("127.0.0.1", farm.metrics)).unwrap();
    idle.write_all(b"GET /metrics HTTP/1.1\r\nHost: x\r\n\r\n")
        .unwrap();
    let started = Instant::now();
    let mut metrics = half_sent(farm.metrics, 1100);
    let mut pages = half_sent(dashboard, 1100);
    std::thread::sleep(Duration::from_millis(500));
    let during = open_fds(pid);
    assert!(
        during <= before + 2 * HTTP_MAX_CONNECTIONS + 16,
        "descriptors grew from {before} to {during} with 2,200 half-sent requests"
    );
    // The gRPC side answers meanwhile.
    let listed = farm.call(|c| async move { c.jobs().await });
    assert!(listed.is_ok(), "{listed:?}");
    // The connections over the limit were closed at once, the others at
    // the header timeout, the idle one too.
    assert!(closed_by_server(&mut metrics[1099], Duration::from_secs(2)));
    assert!(closed_by_server(&mut pages[1099], Duration::from_secs(2)));
    let wait = HTTP_HEADER_TIMEOUT + Duration::from_secs(5);
    assert!(
        closed_by_server(&mut metrics[0], wait),
        "a half-sent metrics request"
    );
    assert!(
        closed_by_server(&mut pages[0], wait),
        "a half-sent dashboard request"
    );
    assert!(
        closed_by_server(&mut idle, wait),
        "an idle kept-alive connection"
    );
    assert!(
        started.elapsed() >= HTTP_HEADER_TIMEOUT - Duration::from_millis(500),
        "closed before the timeout: {:?}",
        started.elapsed()
    );
    drop(metrics);
    drop(pages);
    assert!(
        farm.metric("ftw_tasks_queued").is_some(),
        "the metrics port answers again"
    );
}
