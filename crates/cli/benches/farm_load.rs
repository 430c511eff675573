//! The coordinator under load (issue 15's abuse suite; figures in
//! docs/farm.md): real `ftw coordinator` and `ftw worker` processes on
//! 127.0.0.1, then
//!
//! - 50 concurrent `SubmitJob` calls (latency p50/p99; every job must
//!   succeed: jobs lost 0);
//! - 200 `WatchJob` streams open on those jobs at once (each must end with
//!   its job's final event);
//! - 500 concurrent `Evaluate` calls (p50/p99 of the answered ones, and how
//!   many were refused past the bound of waiting calls);
//! - the coordinator's threads and resident memory before, at the peak and
//!   after (`/proc`), and whether it is still alive.
//!
//! The whole load runs in rounds on the same coordinator (3 unless a number
//! is given), so that memory that grows round after round shows. Then, with
//! the rounds' jobs stored and 20 workers connected, the dashboard's pages
//! are timed (`GET /`, `GET /api/jobs`, a job's page, `/workers`).
//!
//! ```sh
//! cargo bench -p ftw --bench farm_load          # 3 rounds
//! cargo bench -p ftw --bench farm_load -- 5     # 5 rounds
//! FTW_BENCH_STORE=postgres cargo bench -p ftw --bench farm_load -- 1
//!     # the job store in a fresh database on the FTW_TEST_POSTGRES_URL server
//! ```

#[path = "../../../tests/farm/support.rs"]
#[allow(dead_code)] // shared with the farm tests; `design` is theirs
mod support;

use ftw_farm::{ClientConfig, FarmClient, JobEvent, JobState};
use ftw_spec::Format;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use support::{free_port, FTW};

struct Proc(Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Threads and resident memory (MiB) of process `pid`.
fn usage(pid: u32) -> (usize, f64) {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    let field = |k: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(k))
            .and_then(|v| v.split_whitespace().next()?.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    (field("Threads:") as usize, field("VmRSS:") / 1024.0)
}

/// A job (`tests/jobs/farm.toml`) watched at once over gRPC (`WatchJob`)
/// and by the dashboard's event stream: per generation, how much later the
/// dashboard's message arrived than the gRPC event, and how long the page's
/// refresh (`/jobs/ID/live`) then takes.
fn live_update_delay(config: &ClientConfig, http_port: u16) {
    use std::io::{BufRead, Write};
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let spec = std::fs::read_to_string(root().join("tests/jobs/farm.toml")).unwrap();
    let (id, grpc) = runtime.block_on(async {
        let client = FarmClient::connect(config.clone()).await.unwrap();
        let id = client.submit(&spec, Format::Toml).await.unwrap().id;
        let mut events = client.watch(&id).await.unwrap();
        let watcher = tokio::spawn(async move {
            let mut times = std::collections::BTreeMap::new();
            while let Ok(Some(e)) = events.next().await {
                match e {
                    JobEvent::Generation { generation, .. } => {
                        times.insert(generation, Instant::now());
                    }
                    JobEvent::Finished(_) => break,
                    _ => {}
                }
            }
            times
        });
        (id, watcher)
    });
    let mut s = std::net::TcpStream::connect(("127.0.0.1", http_port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
    write!(
        s,
        "GET /jobs/{id}/events HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut sse = std::collections::BTreeMap::new();
    let mut refresh = Vec::new();
    for line in std::io::BufReader::new(s).lines() {
        let Ok(line) = line else { break };
        if line.starts_with("event: finished") {
            break;
        }
        // Generation and phase messages carry JSON, `refining` and
        // `finished` the id; only the generations are timed.
        if let Some(data) = line.strip_prefix("data: ").filter(|d| d.starts_with('{')) {
            let at = Instant::now();
            let v: serde_json::Value = serde_json::from_str(data).unwrap();
            if let Some(g) = v["generation"].as_u64() {
                sse.insert(g, at);
                refresh.push(page_times(http_port, &format!("/jobs/{id}/live"), 1).0[0]);
            }
        }
    }
    let grpc = runtime.block_on(grpc).unwrap();
    let mut delays: Vec<f64> = sse
        .iter()
        .filter_map(|(g, t)| {
            grpc.get(g)
                .map(|w| t.saturating_duration_since(*w).as_secs_f64())
        })
        .collect();
    println!(
        "\nlive updates: {} generations of {id} (tests/jobs/farm.toml); the dashboard's message after the WatchJob event: median {:.2} ms, max {:.2} ms; the page's refresh then: median {:.2} ms, max {:.2} ms",
        delays.len(),
        1e3 * percentile(&mut delays, 0.5),
        1e3 * percentile(&mut delays, 1.0),
        1e3 * percentile(&mut refresh, 0.5),
        1e3 * percentile(&mut refresh, 1.0)
    );
}

/// Seconds of `n` loads of `path` from the dashboard (a connection each,
/// after one warm-up), and the size of the last answer.
fn page_times(port: u16, path: &str, n: usize) -> (Vec<f64>, usize) {
    use std::io::{Read, Write};
    let load = || {
        let t = Instant::now();
        let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
        write!(
            s,
            "GET {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n"
        )
        .unwrap();
        let mut body = Vec::new();
        s.read_to_end(&mut body).unwrap();
        assert!(body.starts_with(b"HTTP/1.1 200"), "{path}");
        (t.elapsed().as_secs_f64(), body.len())
    };
    load();
    let mut bytes = 0;
    let times = (0..n)
        .map(|_| {
            let (t, b) = load();
            bytes = b;
            t
        })
        .collect();
    (times, bytes)
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let http_port = free_port();
    let url = format!("http://127.0.0.1:{port}");
    let postgres = std::env::var("FTW_BENCH_STORE").is_ok_and(|s| s == "postgres");
    let store: Vec<String> = if postgres {
        vec![
            "--store".into(),
            ftw_farm::test_postgres::fresh_database("farm_load")
                .expect("FTW_TEST_POSTGRES_URL names the server"),
        ]
    } else {
        vec!["--data".into(), dir.path().display().to_string()]
    };
    let coordinator = Proc(
        Command::new(FTW)
            .args([
                "coordinator",
                "--listen",
                &format!("127.0.0.1:{port}"),
                "--http",
                &format!("127.0.0.1:{http_port}"),
            ])
            .args(&store)
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let pid = coordinator.0.id();
    for _ in 0..200 {
        let ok = Command::new(FTW)
            .args(["health", "--coordinator", &url])
            .stderr(Stdio::null())
            .status()
            .unwrap()
            .success();
        if ok {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let _worker = Proc(
        Command::new(FTW)
            .args(["worker", "--coordinator", &url, "--capacity", "2"])
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    std::thread::sleep(Duration::from_millis(500));
    let start = usage(pid);
    let config = ClientConfig {
        coordinator: url,
        token: None,
        tls_ca: None,
    };
    let rounds: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(3);
    let mut coordinator = coordinator;
    println!(
        "farm load: 1 coordinator ({} store), 1 worker (capacity 2), job planar3-limits, robot p4, {rounds} rounds\n",
        if postgres { "PostgreSQL" } else { "SQLite" }
    );
    println!(
        "coordinator at the start: {} threads, {:.1} MiB resident\n",
        start.0, start.1
    );
    for round in 1..=rounds {
        println!("round {round}:\n");
        load(&config, pid);
        let alive = coordinator.0.try_wait().unwrap().is_none();
        println!("| coordinator crashes | {} |\n", if alive { 0 } else { 1 });
        assert!(alive, "the coordinator died");
    }
    // 19 more workers (idle: nothing is queued), then the dashboard.
    let _more: Vec<Proc> = (0..19)
        .map(|_| {
            Proc(
                Command::new(FTW)
                    .args([
                        "worker",
                        "--coordinator",
                        &config.coordinator,
                        "--capacity",
                        "1",
                    ])
                    .stderr(Stdio::null())
                    .spawn()
                    .unwrap(),
            )
        })
        .collect();
    std::thread::sleep(Duration::from_secs(3));
    println!(
        "\ndashboard with {} jobs stored and 20 workers (20 loads each, after one warm-up):\n",
        rounds * 50
    );
    println!("| page | median | p99 | bytes |");
    println!("| --- | ---: | ---: | ---: |");
    for path in ["/", "/api/jobs", "/jobs/job-1", "/workers", "/api/workers"] {
        let (mut times, bytes) = page_times(http_port, path, 20);
        println!(
            "| `{path}` | {:.1} ms | {:.1} ms | {bytes} |",
            1e3 * percentile(&mut times, 0.5),
            1e3 * percentile(&mut times, 0.99)
        );
    }
    live_update_delay(&config, http_port);
    drop(_more);
    // The coordinator hands free memory back when idle (every 10 s).
    std::thread::sleep(Duration::from_secs(12));
    let idle = usage(pid);
    println!(
        "coordinator 12 s after the last round: {} threads, {:.1} MiB resident (start: {} / {:.1} MiB)",
        idle.0, idle.1, start.0, start.1
    );
}

/// One round: 50 submits, 200 watchers, 500 Evaluate calls; prints its
/// table.
fn load(config: &ClientConfig, pid: u32) {
    let start = usage(pid);
    let job = std::fs::read_to_string(root().join("examples/jobs/planar3-limits.toml")).unwrap();
    let robot = std::fs::read_to_string(root().join("examples/p4.toml")).unwrap();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let (submits, ids) = runtime.block_on(async {
        let client = FarmClient::connect(config.clone()).await.unwrap();
        let mut set = tokio::task::JoinSet::new();
        for _ in 0..50 {
            let c = client.clone();
            let spec = job.clone();
            set.spawn(async move {
                let t = Instant::now();
                let r = c.submit(&spec, Format::Toml).await;
                (t.elapsed().as_secs_f64(), r.map(|j| j.id))
            });
        }
        let mut lat = Vec::new();
        let mut ids = Vec::new();
        while let Some(r) = set.join_next().await {
            let (t, id) = r.unwrap();
            lat.push(t);
            ids.push(id.expect("a submit failed"));
        }
        (lat, ids)
    });
    // 200 watch streams, 4 per job, all open at once.
    let watchers = runtime.block_on(async {
        let client = FarmClient::connect(config.clone()).await.unwrap();
        let mut set = tokio::task::JoinSet::new();
        for id in ids.iter().cycle().take(200) {
            let c = client.clone();
            let id = id.clone();
            set.spawn(async move {
                let mut events = c.watch(&id).await.unwrap();
                let mut finished = None;
                while let Ok(Some(e)) = events.next().await {
                    if let JobEvent::Finished(j) = e {
                        finished = j.state;
                        break;
                    }
                }
                finished
            });
        }
        set
    });
    std::thread::sleep(Duration::from_secs(1));
    let with_watchers = usage(pid);
    let (evaluate, refused, other) = runtime.block_on(async {
        let client = FarmClient::connect(config.clone()).await.unwrap();
        let mut set = tokio::task::JoinSet::new();
        for _ in 0..500 {
            let c = client.clone();
            let spec = robot.clone();
            set.spawn(async move {
                let t = Instant::now();
                // A call not answered in 120 s is dropped (and so withdrawn).
                let r =
                    tokio::time::timeout(Duration::from_secs(120), c.evaluate(&spec, Format::Toml))
                        .await;
                let code = match r {
                    Ok(Ok(_)) => Ok(()),
                    Ok(Err(e)) => Err(e.code()),
                    Err(_) => Err("DEADLINE_EXCEEDED"),
                };
                (t.elapsed().as_secs_f64(), code)
            });
        }
        let (mut ok, mut refused, mut other) = (Vec::new(), 0, 0);
        while let Some(r) = set.join_next().await {
            match r.unwrap() {
                (t, Ok(())) => ok.push(t),
                (_, Err("RESOURCE_EXHAUSTED")) => refused += 1,
                (_, Err(_)) => other += 1,
            }
        }
        (ok, refused, other)
    });
    let peak = usage(pid);
    let finals = runtime.block_on(async {
        let mut watchers = watchers;
        let mut finals = Vec::new();
        while let Some(r) = watchers.join_next().await {
            finals.push(r.unwrap());
        }
        finals
    });
    let succeeded = finals
        .iter()
        .filter(|s| **s == Some(JobState::Succeeded))
        .count();
    std::thread::sleep(Duration::from_secs(3));
    let end = usage(pid);
    let mut submits = submits;
    let mut evaluate = evaluate;
    println!("| what | figure |");
    println!("| --- | --- |");
    println!(
        "| 50 concurrent SubmitJob | p50 {:.1} ms, p99 {:.1} ms; jobs lost {} |",
        1e3 * percentile(&mut submits, 0.5),
        1e3 * percentile(&mut submits, 0.99),
        50 - ids.len()
    );
    println!(
        "| 200 WatchJob streams | {} of 200 ended with their job's final event, {} of them SUCCEEDED |",
        finals.iter().filter(|s| s.is_some()).count(),
        succeeded
    );
    println!(
        "| 500 concurrent Evaluate | {} answered: p50 {:.2} s, p99 {:.2} s; {} refused (RESOURCE_EXHAUSTED); {} other errors |",
        evaluate.len(),
        percentile(&mut evaluate, 0.5),
        percentile(&mut evaluate, 0.99),
        refused,
        other
    );
    println!(
        "| coordinator threads / RSS | round start {} / {:.1} MiB, 200 watchers {} / {:.1} MiB, after the Evaluate burst {} / {:.1} MiB, 3 s after the end {} / {:.1} MiB |",
        start.0, start.1, with_watchers.0, with_watchers.1, peak.0, peak.1, end.0, end.1
    );
}
