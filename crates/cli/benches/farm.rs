//! Farm benchmarks (results in BENCHMARKS.md):
//!
//! ```sh
//! cargo bench -p ftw --bench farm                 # all four
//! cargo bench -p ftw --bench farm -- overhead     # farm with 1 worker vs embedded
//! cargo bench -p ftw --bench farm -- scaling      # 1 vs 2 one-core workers
//! cargo bench -p ftw --bench farm -- round-trips  # coordinator task rate, 8 workers
//! cargo bench -p ftw --bench farm -- remote       # a worker behind a delaying proxy
//! cargo bench -p ftw --bench farm -- stores       # the overhead on SQLite vs PostgreSQL
//!                                                 # (FTW_TEST_POSTGRES_URL: README "Set-up")
//! FTW_BENCH_BIN=/path/to/ftw cargo bench ...       # the same, another build
//! FTW_BENCH_RUNS=1 cargo bench ... -- remote      # fewer runs (default 5)
//! cargo bench -p ftw --bench farm -- remote-islands  # case 2's island job, direct and
//!                                                 # at 50 ms, against embedded (only when
//!                                                 # named; FTW_BENCH_JOB another job)
//! ```
//!
//! Real processes (`ftw design`, `ftw coordinator`, `ftw worker`) on
//! 127.0.0.1; the round-trip benchmark runs the coordinator in this process
//! so that it can feed the dispatcher directly, with 8 `ftw worker`
//! processes evaluating trivial tasks (a planar 3R at the coarsest grid).

#[path = "../../../tests/farm/delay_proxy.rs"]
mod delay_proxy;
#[path = "../../../tests/farm/support.rs"]
#[allow(dead_code)] // `design`: the bench runs `bin()` instead
mod support;

use delay_proxy::DelayProxy;
use ftw_farm::internals::{Coordinator, TaskSpec};
use ftw_farm::{proto, ClientConfig, FarmClient, JobState};
use ftw_spec::Format;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use support::{free_port, FTW};

/// The `ftw` binary the benchmark runs: this build's, or `FTW_BENCH_BIN`
/// (to measure another build with the same harness, e.g. a before/after).
fn bin() -> String {
    std::env::var("FTW_BENCH_BIN").unwrap_or_else(|_| FTW.to_string())
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

struct Proc(Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn rt() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap()
}

fn embedded_seconds(job: &Path) -> f64 {
    embedded_run(job).0
}

/// `ftw design` of `job`: its seconds and its result.json.
fn embedded_run(job: &Path) -> (f64, Vec<u8>) {
    let dir = tempfile::tempdir().unwrap();
    let t = Instant::now();
    let st = Command::new(bin())
        .args(["design", job.to_str().unwrap(), "--out"])
        .arg(dir.path())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    let seconds = t.elapsed().as_secs_f64();
    (
        seconds,
        std::fs::read(dir.path().join("result.json")).unwrap(),
    )
}

fn wait_healthy(url: &str) {
    for _ in 0..200 {
        let ok = Command::new(bin())
            .args(["health", "--coordinator", url])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .unwrap()
            .success();
        if ok {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    panic!("coordinator at {url} not healthy");
}

/// Seconds from submission to success of `job` on a fresh farm with the
/// given workers (`(capacity, rayon threads)` each).
fn farm_seconds(job: &Path, workers: &[(usize, Option<usize>)]) -> f64 {
    farm_seconds_via(job, workers, None)
}

/// Where a benchmark's coordinator keeps its jobs.
#[derive(Clone, Copy, PartialEq)]
enum BenchStore {
    /// SQLite in a fresh directory (`--data`).
    Sqlite,
    /// A fresh database on the `FTW_TEST_POSTGRES_URL` server (`--store`).
    Postgres,
}

thread_local! {
    static STORE: std::cell::Cell<BenchStore> = const { std::cell::Cell::new(BenchStore::Sqlite) };
}

/// As [`farm_seconds`], the workers reaching the coordinator through a
/// proxy that delays each direction by `one_way` (when given).
fn farm_seconds_via(
    job: &Path,
    workers: &[(usize, Option<usize>)],
    one_way: Option<Duration>,
) -> f64 {
    farm_run_via(job, workers, one_way).0
}

/// As [`farm_seconds_via`], with the job's result.json (fetched after the
/// clock stopped).
fn farm_run_via(
    job: &Path,
    workers: &[(usize, Option<usize>)],
    one_way: Option<Duration>,
) -> (f64, Vec<u8>) {
    let dir = tempfile::tempdir().unwrap();
    let port = free_port();
    let url = format!("http://127.0.0.1:{port}");
    let store: Vec<String> = match STORE.with(|s| s.get()) {
        BenchStore::Sqlite => vec!["--data".into(), dir.path().display().to_string()],
        BenchStore::Postgres => vec![
            "--store".into(),
            ftw_farm::test_postgres::fresh_database("bench")
                .expect("FTW_TEST_POSTGRES_URL names the server"),
        ],
    };
    let _coordinator = Proc(
        Command::new(bin())
            .args(["coordinator", "--listen", &format!("127.0.0.1:{port}")])
            .args(&store)
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    wait_healthy(&url);
    let proxy = one_way.map(|d| DelayProxy::start(port, d));
    let worker_url = proxy
        .as_ref()
        .map_or(url.clone(), |p| format!("http://127.0.0.1:{}", p.port));
    let _workers: Vec<Proc> = workers
        .iter()
        .map(|&(capacity, threads)| {
            let mut c = Command::new(bin());
            c.args([
                "worker",
                "--coordinator",
                &worker_url,
                "--capacity",
                &capacity.to_string(),
            ])
            .stderr(Stdio::null());
            if let Some(t) = threads {
                c.env("RAYON_NUM_THREADS", t.to_string());
            }
            Proc(c.spawn().unwrap())
        })
        .collect();
    // Let the workers connect before the clock starts.
    std::thread::sleep(Duration::from_millis(500));
    let config = ClientConfig {
        coordinator: url,
        token: None,
        tls_ca: None,
    };
    let spec = std::fs::read_to_string(job).unwrap();
    rt().block_on(async {
        let client = FarmClient::connect(config).await.unwrap();
        let t = Instant::now();
        let id = client.submit(&spec, Format::Toml).await.unwrap().id;
        loop {
            let j = client.job(&id).await.unwrap();
            if j.state == Some(JobState::Succeeded) {
                let seconds = t.elapsed().as_secs_f64();
                let files = client.fetch_result(&id).await.unwrap().files;
                let result = files
                    .into_iter()
                    .find(|f| f.name == "result.json")
                    .expect("a result.json")
                    .content;
                return (seconds, result);
            }
            assert!(!j.is_final(), "job ended {j:?}");
            // A poll every 1% of the time so far, 5 ms to 100 ms apart:
            // the clock's error stays under 1%, and a long job is not
            // slowed by 200 status calls a second on its coordinator.
            let pause =
                (t.elapsed() / 100).clamp(Duration::from_millis(5), Duration::from_millis(100));
            tokio::time::sleep(pause).await;
        }
    })
}

fn overhead() {
    let job = root().join("crates/cli/benches/jobs/overhead.toml");
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let runs = 5;
    // Interleaved, so that a drift of the machine's load hits both alike.
    let mut embedded = Vec::new();
    let mut farm = Vec::new();
    for _ in 0..runs {
        embedded.push(embedded_seconds(&job));
        farm.push(farm_seconds(&job, &[(cores, None)]));
    }
    let (e, f) = (median(embedded.clone()), median(farm.clone()));
    println!("overhead: job crates/cli/benches/jobs/overhead.toml, {runs} runs each, interleaved");
    println!("  embedded `ftw design`: median {e:.2} s {embedded:.2?}");
    println!("  farm, 1 worker (capacity {cores}): median {f:.2} s {farm:.2?}");
    println!(
        "  farm / embedded = {:.3} ({:+.1}%)",
        f / e,
        100.0 * (f / e - 1.0)
    );
}

/// The overhead benchmark's job on the farm with its store in SQLite and in
/// PostgreSQL, against the embedded run, interleaved.
fn stores() {
    let job = root().join("crates/cli/benches/jobs/overhead.toml");
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let runs = bench_runs(5);
    let (mut embedded, mut sqlite, mut postgres) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..runs {
        embedded.push(embedded_seconds(&job));
        STORE.with(|s| s.set(BenchStore::Sqlite));
        sqlite.push(farm_seconds(&job, &[(cores, None)]));
        STORE.with(|s| s.set(BenchStore::Postgres));
        postgres.push(farm_seconds(&job, &[(cores, None)]));
    }
    STORE.with(|s| s.set(BenchStore::Sqlite));
    let (e, q, p) = (
        median(embedded.clone()),
        median(sqlite.clone()),
        median(postgres.clone()),
    );
    println!("stores: job crates/cli/benches/jobs/overhead.toml, {runs} runs each, interleaved");
    println!("  embedded `ftw design`: median {e:.2} s {embedded:.2?}");
    println!("  farm on SQLite, 1 worker (capacity {cores}): median {q:.2} s {sqlite:.2?} ({:+.1}% of embedded)", 100.0 * (q / e - 1.0));
    println!("  farm on PostgreSQL, 1 worker (capacity {cores}): median {p:.2} s {postgres:.2?} ({:+.1}% of embedded)", 100.0 * (p / e - 1.0));
    println!("  PostgreSQL / SQLite = {:.3}", p / q);
}

/// An in-process coordinator on a free port; returns it, its URL and the
/// runtime that serves it.
fn in_process_coordinator(
    dir: &Path,
) -> (std::sync::Arc<Coordinator>, String, tokio::runtime::Runtime) {
    let rt = rt();
    let port = free_port();
    let url = format!("http://127.0.0.1:{port}");
    let config = ftw_farm::CoordinatorConfig::new(dir.to_path_buf());
    let coordinator = Coordinator::start(&config).unwrap();
    let serving = coordinator.clone();
    rt.spawn(async move {
        let listener = tokio::net::TcpListener::bind(("127.0.0.1", port))
            .await
            .unwrap();
        ftw_farm::internals::serve_started(serving, config, listener, std::future::pending())
            .await
            .unwrap();
    });
    wait_healthy(&url);
    (coordinator, url, rt)
}

/// Starts `n` worker processes and waits until they are connected.
fn workers(coordinator: &Coordinator, url: &str, n: usize, capacity: usize) -> Vec<Proc> {
    let procs = (0..n)
        .map(|_| {
            Proc(
                Command::new(bin())
                    .args([
                        "worker",
                        "--coordinator",
                        url,
                        "--capacity",
                        &capacity.to_string(),
                    ])
                    .env("RAYON_NUM_THREADS", "1")
                    .stderr(Stdio::null())
                    .spawn()
                    .unwrap(),
            )
        })
        .collect();
    let deadline = Instant::now() + Duration::from_secs(30);
    while coordinator.dispatcher().stats().workers < n {
        assert!(Instant::now() < deadline, "workers did not connect");
        std::thread::sleep(Duration::from_millis(20));
    }
    procs
}

/// Seconds for `tasks` evaluations of `robot` through the coordinator.
fn batch_seconds(
    coordinator: &Coordinator,
    robot: &proto::Robot,
    settings: proto::EstimatorSettings,
    tasks: usize,
) -> f64 {
    let dispatcher = coordinator.dispatcher();
    let (tx, rx) = std::sync::mpsc::channel();
    let t = Instant::now();
    let specs = (0..tasks)
        .map(|tag| TaskSpec {
            tag,
            robot: robot.clone(),
        })
        .collect();
    dispatcher.submit("bench", 0, settings, specs, tx);
    for _ in 0..tasks {
        let d = rx.recv_timeout(Duration::from_secs(600)).unwrap();
        assert!(d.evaluation.is_ok(), "{:?}", d.evaluation);
    }
    t.elapsed().as_secs_f64()
}

fn scaling() {
    // Task throughput: T1 at grid 0.04 (about 80 ms per evaluation on one
    // core), workers of capacity 1 on one rayon thread each.
    let spec = ftw_spec::load(&root().join("examples/t1.toml")).unwrap();
    let robot = ftw_farm::internals::robot_to_proto(&spec.robot);
    let settings = ftw_farm::internals::settings_to_proto(&spec.settings);
    let tasks = 60;
    let runs = 3;
    let mut rows = Vec::new();
    for n in [1, 2] {
        let dir = tempfile::tempdir().unwrap();
        let (coordinator, url, _rt) = in_process_coordinator(dir.path());
        let _w = workers(&coordinator, &url, n, 1);
        let t: Vec<f64> = (0..runs)
            .map(|_| batch_seconds(&coordinator, &robot, settings, tasks))
            .collect();
        rows.push(t);
    }
    let (a, b) = (median(rows[0].clone()), median(rows[1].clone()));
    println!(
        "scaling, tasks: {tasks} evaluations of examples/t1.toml (grid 0.04) through the coordinator, workers of capacity 1 on one rayon thread each, {runs} runs"
    );
    println!(
        "  1 worker: median {a:.2} s {:.2?} ({:.1} evaluations/s)",
        rows[0],
        tasks as f64 / a
    );
    println!(
        "  2 workers: median {b:.2} s {:.2?} ({:.1} evaluations/s)",
        rows[1],
        tasks as f64 / b
    );
    println!("  speed-up {:.2}x", a / b);

    // A whole job, which also has serial parts on the coordinator (the
    // seeded initial population, the final estimates of the best design).
    let job = root().join("crates/cli/benches/jobs/scaling.toml");
    let one: Vec<f64> = (0..runs)
        .map(|_| farm_seconds(&job, &[(1, Some(1))]))
        .collect();
    let two: Vec<f64> = (0..runs)
        .map(|_| farm_seconds(&job, &[(1, Some(1)), (1, Some(1))]))
        .collect();
    let (a, b) = (median(one.clone()), median(two.clone()));
    println!("scaling, whole job: crates/cli/benches/jobs/scaling.toml, same workers, {runs} runs");
    println!("  1 worker: median {a:.2} s {one:.2?}");
    println!("  2 workers: median {b:.2} s {two:.2?}");
    println!("  speed-up {:.2}x", a / b);
}

fn trivial_robot() -> proto::Robot {
    let spec = ftw_spec::parse_spec(
        "task = \"planar-position\"\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n",
        ftw_spec::Format::Toml,
    )
    .unwrap();
    ftw_farm::internals::robot_to_proto(&spec.robot)
}

fn round_trips() {
    let tasks = 200_000usize;
    let n = 8;
    let dir = tempfile::tempdir().unwrap();
    let (coordinator, url, _rt) = in_process_coordinator(dir.path());
    let _workers = workers(&coordinator, &url, n, 64);
    let dispatcher = coordinator.dispatcher().clone();
    let settings = proto::EstimatorSettings {
        grid: 0.5,
        orientations: 1,
        orientation_seed: 0,
        ..Default::default()
    };
    let robot = trivial_robot();
    let (tx, rx) = std::sync::mpsc::channel();
    let t = Instant::now();
    let batch = 2_000;
    for b in 0..tasks / batch {
        let specs = (0..batch)
            .map(|i| TaskSpec {
                tag: b * batch + i,
                robot: robot.clone(),
            })
            .collect();
        dispatcher.submit("bench", 0, settings, specs, tx.clone());
    }
    drop(tx);
    let mut got = 0usize;
    let mut errors = 0usize;
    while let Ok(d) = rx.recv_timeout(Duration::from_secs(60)) {
        got += 1;
        errors += usize::from(d.evaluation.is_err());
        if got == tasks {
            break;
        }
    }
    let s = t.elapsed().as_secs_f64();
    assert_eq!(got, tasks, "not every task came back");
    assert_eq!(errors, 0);
    let stats = dispatcher.stats();
    println!(
        "round trips: {tasks} trivial tasks (planar 3R, grid 0.5) through one coordinator to {n} workers (capacity 64, 1 rayon thread each)"
    );
    println!(
        "  {s:.2} s: {:.0} task round trips per second (rejected {}, re-leased {})",
        tasks as f64 / s,
        stats.rejected,
        stats.reissued
    );
}

/// `FTW_BENCH_RUNS`, else `default`.
fn bench_runs(default: usize) -> usize {
    std::env::var("FTW_BENCH_RUNS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(default)
}

/// Each link's median seconds and runs, the first link's median the base.
fn print_against_direct(links: &[(&str, Option<Duration>)], times: &[Vec<f64>]) {
    let direct = median(times[0].clone());
    for (i, (name, _)) in links.iter().enumerate() {
        let m = median(times[i].clone());
        println!(
            "  {name:>17}: median {m:.2} s {:.2?} ({:+.1}% against direct)",
            times[i],
            100.0 * (m / direct - 1.0)
        );
    }
}

/// One worker of capacity 2 on this host, reaching the coordinator directly,
/// through the proxy with no delay, and through it at 10 ms and 50 ms round
/// trips; runs interleaved so that a drift of the machine's load hits all
/// alike.
fn remote() {
    let job = root().join("crates/cli/benches/jobs/remote.toml");
    let runs = bench_runs(5);
    let links: [(&str, Option<Duration>); 4] = [
        ("direct", None),
        ("proxy, no delay", Some(Duration::ZERO)),
        ("10 ms round trip", Some(Duration::from_millis(5))),
        ("50 ms round trip", Some(Duration::from_millis(25))),
    ];
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); links.len()];
    for _ in 0..runs {
        for (i, (_, one_way)) in links.iter().enumerate() {
            times[i].push(farm_seconds_via(&job, &[(2, None)], *one_way));
        }
    }
    println!(
        "remote: job crates/cli/benches/jobs/remote.toml, 1 worker of capacity 2, {runs} runs each, interleaved"
    );
    print_against_direct(&links, &times);
}

/// An island job (by default case 2's, `examples/jobs/case2-spatial4-islands.toml`;
/// `FTW_BENCH_JOB` another) on one worker of capacity 2, reaching the
/// coordinator directly and through the proxy at a 50 ms round trip,
/// interleaved (`FTW_BENCH_RUNS`, default 1), against the embedded run
/// once (or the result.json `FTW_BENCH_REFERENCE` names, written by an
/// earlier `ftw design` of the job): every run's result.json must be the
/// embedded one's byte for byte (the islands advance on their own on the
/// farm, one batch at a time embedded).
fn remote_islands() {
    let job = std::env::var("FTW_BENCH_JOB").map_or_else(
        |_| root().join("examples/jobs/case2-spatial4-islands.toml"),
        PathBuf::from,
    );
    let runs = bench_runs(1);
    // The embedded run's result.json: `FTW_BENCH_REFERENCE` (a file an
    // earlier `ftw design` of the job wrote, of any build), else this
    // build's run now.
    let (reference, embedded) = match std::env::var("FTW_BENCH_REFERENCE") {
        Ok(path) => (std::fs::read(&path).unwrap(), format!("reference {path}")),
        Err(_) => {
            let (seconds, reference) = embedded_run(&job);
            (reference, format!("embedded {seconds:.2} s"))
        }
    };
    let links: [(&str, Option<Duration>); 2] = [
        ("direct", None),
        ("50 ms round trip", Some(Duration::from_millis(25))),
    ];
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); links.len()];
    let mut same = true;
    for _ in 0..runs {
        for (i, (_, one_way)) in links.iter().enumerate() {
            let (seconds, result) = farm_run_via(&job, &[(2, None)], *one_way);
            same &= result == reference;
            times[i].push(seconds);
        }
    }
    println!(
        "remote-islands: job {}, 1 worker of capacity 2, {runs} runs each, interleaved; {embedded}",
        job.display()
    );
    print_against_direct(&links, &times);
    println!(
        "  result.json of every farm run the embedded one byte for byte: {}",
        if same { "yes" } else { "NO" }
    );
    assert!(same, "a farm run's result.json is not the embedded run's");
}

fn main() {
    // `cargo bench` passes `--bench`; the first other argument picks one.
    let which: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let run = |name: &str| which.is_empty() || which.iter().any(|w| w == name);
    if run("overhead") {
        overhead();
    }
    if run("scaling") {
        scaling();
    }
    if run("round-trips") {
        round_trips();
    }
    if run("remote") {
        remote();
    }
    // Only when asked: a run of case 2's island job takes about ten minutes.
    if which.iter().any(|w| w == "remote-islands") {
        remote_islands();
    }
    // Only when asked: it needs a PostgreSQL server.
    if which.iter().any(|w| w == "stores") {
        stores();
    }
}
