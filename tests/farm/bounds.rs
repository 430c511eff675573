//! What a peer can make the coordinator hold, compute or write (issue 37,
//! items 7 and 8): each bound shown against the abuse that found it.

use super::abuse::{thread_names, threads_of};
use super::liars::{fake_peer, lie, Peer, Reply};
use super::*;

use ftw_farm::{
    proto, HTTP_HEADER_TIMEOUT, HTTP_MAX_CONNECTIONS, MAX_HEARTBEAT_IDS, MAX_JOB_ID_CHARS,
    MAX_NAME_CHARS, RECHECK_MAX_RUNNING,
};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Eight heavy `Evaluate` calls answered with garbage (by eight sessions, so
/// that every answer is rechecked) made the coordinator recompute all eight
/// at once: 20 CPU s in 13 s. The rechecks run at most
/// [`RECHECK_MAX_RUNNING`] at a time, on that many recheck threads made
/// once (tokio's blocking pool made up to 5 more, the answer to a recheck
/// finishing while the next began), so the coordinator's threads show how
/// many run; every liar is still caught.
/// The eight are eight identities (credentials of their own): sessions of
/// one identity would all be closed by the first caught, and the other
/// calls would wait for a worker.
#[test]
fn rechecks_of_garbage_answers_run_at_most_the_bound_at_once() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    let credentials: Vec<(String, String)> = (0..8)
        .map(|i| (format!("liar-{i}"), format!("liar-credential-{i:04}-0123")))
        .collect();
    let pairs: Vec<(&str, &str)> = credentials
        .iter()
        .map(|(i, t)| (i.as_str(), t.as_str()))
        .collect();
    farm.with_worker_credentials(&pairs);
    farm.start_coordinator();
    let pid = farm.coordinator.as_ref().unwrap().child.id();
    let spec = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/p4.toml"),
    )
    .unwrap();
    let liars = 8;
    let stop = Arc::new(AtomicBool::new(false));
    let workers: Vec<_> = credentials
        .iter()
        .take(liars)
        .map(|(_, token)| {
            let peer = Peer {
                token: Some(token.clone()),
                ..Peer::of(1)
            };
            fake_peer(
                &farm,
                peer,
                |t, _| Reply::Answer(lie(t).unwrap()),
                stop.clone(),
            )
        })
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
    let mut at_peak = thread_names(pid);
    while !calls.is_finished() {
        let now = threads_of(pid);
        if now > peak {
            peak = now;
            at_peak = thread_names(pid);
        }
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
         (at most {RECHECK_MAX_RUNNING} at once): {at_peak:?}"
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

/// A worker session over the real protocol: a `Hello` named `name`, then
/// `then`; the status the session ends with (refused at once, or ending
/// its stream), or Ok when it is still open after `wait`.
fn worker_session(
    farm: &Farm,
    name: String,
    then: Vec<proto::WorkerMessage>,
    wait: Duration,
) -> Result<(), tonic::Status> {
    use ftw_farm::proto::worker_message::Message as In;
    use ftw_farm::proto::worker_service_client::WorkerServiceClient;
    let config = farm.client();
    rt().block_on(async move {
        let channel = config.channel().await.unwrap();
        let mut client =
            WorkerServiceClient::with_interceptor(channel, config.interceptor().unwrap());
        let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
        tx.send(proto::WorkerMessage {
            message: Some(In::Hello(proto::Hello {
                capacity: 2,
                version: env!("CARGO_PKG_VERSION").into(),
                name,
                lease_ahead: false,
            })),
        })
        .unwrap();
        for m in then {
            tx.send(m).unwrap();
        }
        let mut inbound = client
            .session(tokio_stream::wrappers::UnboundedReceiverStream::new(rx))
            .await?
            .into_inner();
        let end = async {
            loop {
                if inbound.message().await?.is_none() {
                    return Err(tonic::Status::ok("the stream ended"));
                }
            }
        };
        match tokio::time::timeout(wait, end).await {
            Ok(r) => r,
            Err(_) => Ok(()),
        }
    })
}

fn assert_invalid(status: tonic::Status, words: &[&str]) {
    assert_eq!(status.code(), tonic::Code::InvalidArgument, "{status:?}");
    for w in words {
        assert!(
            status.message().contains(w),
            "{w:?} not in {:?}",
            status.message()
        );
    }
}

/// The coordinator's log so far, in bytes.
fn log_bytes(farm: &Farm) -> u64 {
    std::fs::metadata(
        farm.dir
            .path()
            .join(format!("coordinator-{}.log", farm.starts)),
    )
    .map_or(0, |m| m.len())
}

/// A 1 MiB worker name and stray results wrote 22 MB of log; heartbeats
/// naming 2 M ids grew the coordinator by 60 MB; twenty jobs with
/// 900,000-character names made the job list exceed the message limit;
/// a 100,000-character id was looked up; every extra Hello was a log line. Each is refused with
/// INVALID_ARGUMENT naming the field and the maximum, and what a session
/// makes the coordinator log stays a few lines.
#[test]
fn names_ids_and_heartbeats_are_bounded_and_a_peer_cannot_fill_the_log() {
    use ftw_farm::proto::worker_message::Message as In;
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    let logged = log_bytes(&farm);
    // A worker's name.
    let e = worker_session(&farm, "w".repeat(1 << 20), vec![], Duration::from_secs(5)).unwrap_err();
    assert_invalid(
        e,
        &["name", &format!("at most {MAX_NAME_CHARS} characters")],
    );
    // A heartbeat naming 2 M ids ends its session.
    let beat = proto::WorkerMessage {
        message: Some(In::Heartbeat(proto::Heartbeat {
            task_ids: (0..2_000_000).collect(),
        })),
    };
    let e = worker_session(&farm, "beat".into(), vec![beat], Duration::from_secs(10)).unwrap_err();
    assert_invalid(
        e,
        &[
            "heartbeat.task_ids",
            &format!("at most {MAX_HEARTBEAT_IDS} ids"),
        ],
    );
    // 20,000 stray results (tasks the session does not hold), each rejected.
    let stray = |from: u64| proto::WorkerMessage {
        message: Some(In::Results(proto::TaskResults {
            results: (from..from + 1000)
                .map(|task_id| proto::TaskResult {
                    task_id,
                    outcome: Some(proto::task_result::Outcome::Sizes(proto::Sizes {
                        s_f: 0.5,
                        s_0max: 1.0,
                        ratio: 0.5,
                    })),
                    seconds: 0.0,
                    held_seconds: 0.0,
                })
                .collect(),
        })),
    };
    let name = "\u{1b}[2J".to_string() + &"n".repeat(MAX_NAME_CHARS - 4);
    // And 5,000 Hellos after the first, each dropped.
    let hello = || proto::WorkerMessage {
        message: Some(In::Hello(proto::Hello {
            capacity: 1,
            version: String::new(),
            name: String::new(),
            lease_ahead: false,
        })),
    };
    let open = worker_session(
        &farm,
        name,
        (0..20)
            .map(|i| stray(1_000_000 + i * 1000))
            .chain((0..5000).map(|_| hello()))
            .collect(),
        Duration::from_secs(3),
    );
    assert!(open.is_ok(), "{open:?}");
    assert_eq!(
        farm.metric("ftw_task_results_rejected_total"),
        Some(20_000.0)
    );
    let grown = log_bytes(&farm) - logged;
    assert!(grown < 16 << 10, "the log grew by {grown} bytes");
    let log = std::fs::read(farm.dir.path().join("coordinator-1.log")).unwrap();
    assert!(!log.contains(&0x1b), "an escape character reached the log");
    // A job's name, and a job id.
    let spec = std::fs::read_to_string(quick_job_file()).unwrap();
    let named = spec.replacen(
        "name = \"planar3-limits\"",
        &format!("name = \"{}\"", "j".repeat(900_000)),
        1,
    );
    let e = farm
        .call(|c| async move { c.submit(&named, Format::Toml).await })
        .unwrap_err();
    assert_eq!(e.code(), "INVALID_ARGUMENT", "{e:?}");
    assert!(
        e.message()
            .contains(&format!("name: at most {MAX_NAME_CHARS} characters")),
        "{}",
        e.message()
    );
    let id = "x".repeat(100_000);
    let e = farm.call(|c| async move { c.job(&id).await }).unwrap_err();
    assert_eq!(e.code(), "INVALID_ARGUMENT", "{e:?}");
    assert!(
        e.message()
            .contains(&format!("id: at most {MAX_JOB_ID_CHARS} characters")),
        "{}",
        e.message()
    );
}

/// A job named with escape sequences cleared the terminal of whoever ran
/// `ftw jobs`: the name is printed with its control characters replaced.
#[test]
fn ftw_jobs_prints_names_without_their_escape_sequences() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    let spec = std::fs::read_to_string(quick_job_file()).unwrap();
    let named = spec.replacen(
        "name = \"planar3-limits\"",
        "name = \"evil\\u001b[2J\\u0007\\u009b31m\"",
        1,
    );
    farm.call(|c| async move { c.submit(&named, Format::Toml).await })
        .unwrap();
    let out = farm
        .command(&["jobs", "--coordinator", &farm.url()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        !text.chars().any(|c| c.is_control() && c != '\n'),
        "control characters printed: {text:?}"
    );
    assert!(
        text.contains("evil\u{fffd}[2J\u{fffd}\u{fffd}31m"),
        "{text:?}"
    );
}

/// `ftw ARGS --coordinator URL`: exit status, stdout and stderr.
fn ftw_at(farm: &Farm, args: &[&str]) -> (bool, String, String) {
    let url = farm.url();
    let mut all: Vec<&str> = args.to_vec();
    all.extend(["--coordinator", &url]);
    let out = farm.command(&all).stdin(Stdio::null()).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// No job could be deleted, so twenty jobs with huge names filled
/// `ftw jobs` and the dashboard for good. `ftw delete` removes a job that
/// ended, with its generations, evaluations and result files, for good
/// (also after a restart, and the store stays sound); a job still queued
/// or running is refused, and no id is given twice.
#[test]
fn an_ended_job_is_deleted_with_its_files_and_a_running_one_is_refused() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    farm.start_worker(2);
    let done = farm.submit(&quick_job_file());
    farm.wait_succeeded(&done, 120);
    farm.workers.clear();
    let waiting = farm.submit(&quick_job_file());
    let (ok, _, err) = ftw_at(&farm, &["delete", &waiting]);
    assert!(!ok && err.contains("has not ended"), "{err}");
    let (ok, out, err) = ftw_at(&farm, &["delete", &done]);
    assert!(ok, "{out}{err}");
    assert!(
        out.contains(&format!("{done} deleted (succeeded)")),
        "{out}"
    );
    let gone = |farm: &Farm, id: &str| {
        let id1 = id.to_string();
        let e = farm.call(|c| async move { c.job(&id1).await }).unwrap_err();
        assert_eq!(e.code(), "NOT_FOUND", "{e:?}");
        let id2 = id.to_string();
        let e = farm
            .call(|c| async move { c.fetch_result(&id2).await })
            .unwrap_err();
        assert_eq!(e.code(), "NOT_FOUND", "{e:?}");
        let (_, list, _) = ftw_at(farm, &["jobs"]);
        assert!(!list.contains(&format!("{id} ")), "{list}");
    };
    gone(&farm, &done);
    // Deleting it again: not found.
    let (ok, _, err) = ftw_at(&farm, &["delete", &done]);
    assert!(!ok && err.contains("no job"), "{err}");
    // A cancelled job can be deleted too.
    let (ok, _, err) = ftw_at(&farm, &["cancel", &waiting]);
    assert!(ok, "{err}");
    let (ok, _, err) = ftw_at(&farm, &["delete", &waiting]);
    assert!(ok, "{err}");
    farm.kill_coordinator();
    let data = farm.dir.path().join("data");
    let check = farm
        .command(&["store", "check", data.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(check.status.success(), "{check:?}");
    farm.start_coordinator();
    gone(&farm, &done);
    gone(&farm, &waiting);
    let next = farm.submit(&quick_job_file());
    assert_eq!(next, "job-3", "a deleted id is given again");
}

/// `GET path` on 127.0.0.1:`port` (HTTP/1.0): the whole answer.
fn get(port: u16, path: &str) -> String {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    write!(s, "GET {path} HTTP/1.0\r\nHost: 127.0.0.1:{port}\r\n\r\n").unwrap();
    let mut text = String::new();
    s.read_to_string(&mut text).unwrap();
    text
}

/// Twenty jobs with 900,000-character names made the one-message job list
/// exceed the gRPC limit for everyone, and the dashboard page 18 MB. The
/// list comes in pages (size and token), `ftw jobs` pages through them all,
/// and the dashboard's table shows the newest 100.
#[test]
fn the_job_list_comes_in_pages_that_ftw_jobs_pages_through_and_the_dashboard_cuts() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    let http = free_port();
    farm.start_coordinator_with(&["--max-jobs", "1", "--http", &format!("127.0.0.1:{http}")]);
    let spec = std::fs::read_to_string(quick_job_file()).unwrap();
    let total = ftw_farm::MAX_JOBS_PAGE + 5;
    farm.call(|c| async move {
        for _ in 0..total {
            c.submit(&spec, Format::Toml).await?;
        }
        Ok::<_, ftw_farm::ClientError>(())
    })
    .unwrap();
    // Pages of 400: newest first, each id once, the last page without a token.
    let mut ids = Vec::new();
    let mut token = String::new();
    let mut sizes = Vec::new();
    loop {
        let t = token.clone();
        let (page, next) = farm
            .call(|c| async move { c.jobs_page(400, &t).await })
            .unwrap();
        sizes.push(page.len());
        ids.extend(page.into_iter().map(|j| j.id));
        if next.is_empty() {
            break;
        }
        token = next;
    }
    assert_eq!(sizes, [400, 400, total - 800]);
    let expected: Vec<String> = (1..=total).rev().map(|n| format!("job-{n}")).collect();
    assert_eq!(ids, expected);
    // The default page, and the bounds.
    let (page, next) = farm
        .call(|c| async move { c.jobs_page(0, "").await })
        .unwrap();
    assert_eq!(page.len(), ftw_farm::MAX_JOBS_PAGE);
    assert_eq!(next, format!("job-{}", total - ftw_farm::MAX_JOBS_PAGE + 1));
    let over = ftw_farm::MAX_JOBS_PAGE as u32 + 1;
    let e = farm
        .call(|c| async move { c.jobs_page(over, "").await })
        .unwrap_err();
    assert_eq!(e.code(), "INVALID_ARGUMENT", "{e:?}");
    assert!(
        e.message().contains("page_size: at most 1000"),
        "{}",
        e.message()
    );
    let e = farm
        .call(|c| async move { c.jobs_page(10, "bogus").await })
        .unwrap_err();
    assert_eq!(e.code(), "INVALID_ARGUMENT", "{e:?}");
    assert!(e.message().contains("page_token"), "{}", e.message());
    // `ftw jobs`: a header and every job.
    let (ok, out, err) = ftw_at(&farm, &["jobs"]);
    assert!(ok, "{err}");
    assert_eq!(out.lines().count(), 1 + total, "{err}");
    assert!(out
        .lines()
        .nth(1)
        .unwrap()
        .starts_with(&format!("job-{total} ")));
    assert!(out.lines().last().unwrap().starts_with("job-1 "));
    // The dashboard's table: the newest 100.
    let page = get(http, "/");
    assert!(
        page.starts_with("HTTP/1.0 200") || page.starts_with("HTTP/1.1 200"),
        "{}",
        &page[..200.min(page.len())]
    );
    assert_eq!(
        page.matches("<tr><td data-label=\"job\"><a href=\"/jobs/")
            .count(),
        100
    );
    assert!(
        page.contains(&format!("The newest 100 of {total} jobs")),
        "no note"
    );
}

/// Half-sent connections to the gRPC port (no HTTP/2 preface) were held
/// for ever, a descriptor each. Now at most the limit are held, one more
/// is closed at once, the others at the preface timeout, and clients are
/// served again.
#[test]
fn half_sent_grpc_connections_hold_at_most_the_limit_and_are_closed_at_the_preface_timeout() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    let pid = farm.coordinator.as_ref().unwrap().child.id();
    let before = open_fds(pid);
    let n = ftw_farm::GRPC_MAX_CONNECTIONS + 76;
    let started = Instant::now();
    let mut held: Vec<TcpStream> = (0..n)
        .map(|_| {
            let mut s = TcpStream::connect(("127.0.0.1", farm.port)).unwrap();
            // Half the preface.
            s.write_all(b"PRI * HTTP/2.0\r\n").unwrap();
            s
        })
        .collect();
    std::thread::sleep(Duration::from_millis(500));
    let during = open_fds(pid);
    assert!(
        during <= before + ftw_farm::GRPC_MAX_CONNECTIONS + 16,
        "descriptors grew from {before} to {during} with {n} half-sent connections"
    );
    assert!(
        closed_by_server(&mut held[n - 1], Duration::from_secs(2)),
        "over the limit"
    );
    let wait = ftw_farm::GRPC_PREFACE_TIMEOUT + Duration::from_secs(5);
    assert!(
        closed_by_server(&mut held[0], wait),
        "a half-sent connection"
    );
    assert!(
        started.elapsed() >= ftw_farm::GRPC_PREFACE_TIMEOUT - Duration::from_millis(500),
        "closed before the timeout: {:?}",
        started.elapsed()
    );
    drop(held);
    let listed = farm.call(|c| async move { c.jobs().await });
    assert!(listed.is_ok(), "{listed:?}");
}
