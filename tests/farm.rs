//! End-to-end tests of the farm: real `ftw coordinator` and `ftw worker`
//! processes on 127.0.0.1, driven by the `ftw` client and by gRPC. Every wait
//! is bounded; every process is killed when its guard drops (also when a
//! test fails). The tests take a lock so that their timings do not compete
//! for the machine's cores.
//!
//! What they show (issue: the farm):
//! - the same job gives a byte-identical result.json embedded, on 1 worker
//!   and on 3 workers;
//! - a worker killed with SIGKILL in the middle of a generation changes
//!   nothing (its leases are taken back and re-leased);
//! - the coordinator killed with SIGKILL in the middle of a job and restarted
//!   on the same data directory resumes the job to the identical result, and
//!   a job queued before the kill is not lost;
//! - two jobs progress at once; a cancelled job stops and the worker goes
//!   back to the other; a wrong token is refused with UNAUTHENTICATED and a
//!   bad spec with INVALID_ARGUMENT naming the field;
//! - all of the above with the job store in SQLite (`--data`) and in
//!   PostgreSQL (`--store`, a database of its own per farm on the server
//!   of `FTW_TEST_POSTGRES_URL`, `tests/farm/postgres.sh`), and a
//!   PostgreSQL server stopped in the middle of a job pauses the job, which
//!   goes on to the identical result (`outage.rs`), and a standby
//!   coordinator on the same database takes over from a leader killed with
//!   SIGKILL, to the identical result (`failover.rs`).

#[path = "farm/abuse.rs"]
mod abuse;
#[path = "farm/bounds.rs"]
mod bounds;
#[path = "farm/browser.rs"]
mod browser;
#[path = "farm/dashboard.rs"]
mod dashboard;
#[path = "farm/delay_proxy.rs"]
mod delay_proxy;
#[path = "farm/failover.rs"]
mod failover;
#[path = "farm/headline.rs"]
mod headline;
#[path = "farm/liars.rs"]
mod liars;
#[path = "farm/logs.rs"]
mod logs;
#[path = "farm/outage.rs"]
mod outage;
#[path = "farm/remote.rs"]
mod remote;
#[path = "farm/seeds.rs"]
mod seeds;
#[path = "farm/store_damage.rs"]
mod store_damage;
#[path = "farm/stragglers.rs"]
mod stragglers;
#[path = "farm/support.rs"]
mod support;

use ftw_farm::{ClientConfig, FarmClient, JobEvent, JobState, JobStatus};
use ftw_spec::Format;
use std::future::Future;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};
use support::{design, free_port, FTW};

fn job_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/jobs/farm.toml")
}

fn quick_job_file() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/jobs/planar3-limits.toml")
}

/// One farm test at a time (their kill timings need the cores).
fn serial() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|p| p.into_inner())
}

/// Where a farm's coordinator keeps its jobs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Store {
    /// SQLite in the farm's directory (`--data`).
    Sqlite,
    /// A fresh database on the test server (`--store postgres://...`).
    Postgres,
}

/// The stores the tests that hold for every store run on: SQLite, and
/// PostgreSQL unless `FTW_TEST_POSTGRES=skip` (without a server and
/// without that, the PostgreSQL runs fail saying how to start one).
fn stores() -> Vec<Store> {
    let mut all = vec![Store::Sqlite];
    if ftw_farm::test_postgres::server_url().is_some() {
        all.push(Store::Postgres);
    }
    all
}

/// A child process killed (SIGKILL) when dropped.
struct Proc {
    child: Child,
    what: String,
}

impl Proc {
    /// Freezes the process (SIGSTOP): it keeps its connections open and
    /// answers nothing, so whatever it holds stays held.
    fn pause(&self) {
        let st = Command::new("kill")
            .args(["-STOP", &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(st.success(), "kill -STOP {} failed", self.what);
    }

    fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill();
    }
}

fn log_file(dir: &Path, name: &str) -> std::fs::File {
    std::fs::File::create(dir.join(format!("{name}.log"))).unwrap()
}

struct Farm {
    dir: tempfile::TempDir,
    port: u16,
    metrics: u16,
    token: Option<String>,
    /// (certificate, key, CA) PEM paths when the farm runs TLS.
    tls: Option<(PathBuf, PathBuf, PathBuf)>,
    coordinator: Option<Proc>,
    workers: Vec<Proc>,
    starts: usize,
    /// Its processes log at their default level (`RUST_LOG` unset), not at
    /// `info`.
    default_logs: bool,
    /// The coordinator's PostgreSQL database, when its store is one
    /// (else SQLite under `dir`).
    postgres: Option<String>,
    /// The workers' own credentials file (`FTW_WORKER_CREDENTIALS`) the
    /// coordinator reads, if any.
    credentials: Option<PathBuf>,
}

impl Farm {
    /// A farm with the SQLite store.
    fn new(token: Option<&str>) -> Farm {
        Farm::on(Store::Sqlite, token)
    }

    /// A farm whose coordinator keeps its jobs in `store`.
    fn on(store: Store, token: Option<&str>) -> Farm {
        let postgres = match store {
            Store::Sqlite => None,
            Store::Postgres => Some(
                ftw_farm::test_postgres::fresh_database("farm")
                    .expect("PostgreSQL runs only where stores() lists it"),
            ),
        };
        Farm {
            postgres,
            dir: tempfile::tempdir().unwrap(),
            port: free_port(),
            metrics: free_port(),
            token: token.map(str::to_string),
            tls: None,
            coordinator: None,
            workers: Vec::new(),
            starts: 0,
            default_logs: false,
            credentials: None,
        }
    }

    /// Gives the coordinator (from its next start) a credentials file of
    /// `(identity, token)` lines: a worker started with
    /// [`Farm::start_worker_as`] one of these tokens has that identity.
    fn with_worker_credentials(&mut self, credentials: &[(&str, &str)]) {
        let path = self.dir.path().join("worker-credentials");
        let text: String = credentials
            .iter()
            .map(|(identity, token)| format!("{identity} {token}\n"))
            .collect();
        std::fs::write(&path, text).unwrap();
        self.credentials = Some(path);
    }

    fn url(&self) -> String {
        let scheme = if self.tls.is_some() { "https" } else { "http" };
        format!("{scheme}://127.0.0.1:{}", self.port)
    }

    fn command(&self, args: &[&str]) -> Command {
        let mut c = Command::new(FTW);
        c.args(args);
        if self.default_logs {
            c.env_remove("RUST_LOG");
        } else {
            c.env("RUST_LOG", "info");
        }
        c.env_remove("FTW_TOKEN").env_remove("FTW_WORKER_TOKEN");
        c.env_remove("FTW_COORDINATOR");
        if let Some(t) = &self.token {
            // Clients and workers have tokens of their own.
            c.env("FTW_TOKEN", t)
                .env("FTW_WORKER_TOKEN", format!("{t}-worker"));
        }
        for k in ["FTW_TLS_CERT", "FTW_TLS_KEY", "FTW_TLS_CA"] {
            c.env_remove(k);
        }
        if let Some((cert, key, ca)) = &self.tls {
            c.env("FTW_TLS_CERT", cert)
                .env("FTW_TLS_KEY", key)
                .env("FTW_TLS_CA", ca);
        }
        c
    }

    /// Starts (or restarts) the coordinator on the same data directory and
    /// waits until it is healthy (at most 20 s).
    fn start_coordinator(&mut self) {
        self.start_coordinator_with(&[]);
    }

    /// As [`Farm::start_coordinator`], with more flags.
    fn start_coordinator_with(&mut self, extra: &[&str]) {
        let child = self.spawn_coordinator(extra);
        self.coordinator = Some(child);
        self.wait_started(20);
    }

    /// As [`Farm::wait_healthy`] for the coordinator this farm has just
    /// started, failing at once with its exit status and the end of its log
    /// when it exits first (its port taken by another process, a bad
    /// setting), instead of after the whole wait.
    fn wait_started(&mut self, secs: u64) {
        let deadline = Instant::now() + Duration::from_secs(secs);
        while !self.is_healthy() {
            let exited = self
                .coordinator
                .as_mut()
                .and_then(|c| c.child.try_wait().ok().flatten());
            if let Some(status) = exited {
                let path = self
                    .dir
                    .path()
                    .join(format!("coordinator-{}.log", self.starts));
                let log = std::fs::read_to_string(path).unwrap_or_default();
                let tail: Vec<&str> = log.lines().rev().take(20).collect();
                panic!(
                    "the coordinator exited ({status}) before it was healthy; its log ends:\n{}",
                    tail.into_iter().rev().collect::<Vec<_>>().join("\n")
                );
            }
            assert!(
                Instant::now() < deadline,
                "coordinator not healthy in {secs} s"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// True when the farm's address answers healthy.
    fn is_healthy(&self) -> bool {
        self.command(&["health", "--coordinator", &self.url()])
            .stderr(Stdio::null())
            .status()
            .unwrap()
            .success()
    }

    /// Starts a coordinator process of this farm (its log
    /// `coordinator-N.log`) without waiting for it. On PostgreSQL a lease
    /// not renewed for 3 s is taken over (a restarted coordinator waits
    /// that long for its killed predecessor's lease) unless `extra` sets
    /// `--lead-seconds`.
    fn spawn_coordinator(&mut self, extra: &[&str]) -> Proc {
        self.starts += 1;
        let listen = format!("127.0.0.1:{}", self.port);
        let metrics = format!("127.0.0.1:{}", self.metrics);
        let data = self.dir.path().join("data");
        let mut store = vec!["--data".to_string(), data.to_str().unwrap().to_string()];
        if let Some(url) = &self.postgres {
            store = ["--store", url].map(String::from).to_vec();
            if !extra.contains(&"--lead-seconds") {
                store.extend(["--lead-seconds", "3"].map(String::from));
            }
        }
        let log = log_file(self.dir.path(), &format!("coordinator-{}", self.starts));
        let child = self
            .command(&[
                "coordinator",
                "--listen",
                &listen,
                "--metrics",
                &metrics,
                "--lease-seconds",
                "5",
            ])
            .args(&store)
            .args(extra)
            .env_remove("FTW_WORKER_CREDENTIALS")
            .envs(
                self.credentials
                    .iter()
                    .map(|p| ("FTW_WORKER_CREDENTIALS", p)),
            )
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .unwrap();
        Proc {
            child,
            what: format!("coordinator {}", self.starts),
        }
    }

    /// Waits (at most `secs`) until the farm's address answers healthy.
    fn wait_healthy(&self, secs: u64) {
        let deadline = Instant::now() + Duration::from_secs(secs);
        loop {
            if self.is_healthy() {
                return;
            }
            assert!(
                Instant::now() < deadline,
                "coordinator not healthy in {secs} s"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    fn kill_coordinator(&mut self) {
        if let Some(mut c) = self.coordinator.take() {
            c.kill();
        }
    }

    fn start_worker(&mut self, capacity: usize) -> usize {
        let url = self.url();
        self.start_worker_at(capacity, &url)
    }

    /// A worker that reaches the coordinator at `url` (through a proxy).
    fn start_worker_at(&mut self, capacity: usize, url: &str) -> usize {
        self.spawn_worker(capacity, url, None)
    }

    /// A worker that presents `token`, its own credential (see
    /// [`Farm::with_worker_credentials`]), instead of the shared worker
    /// token.
    fn start_worker_as(&mut self, capacity: usize, token: &str) -> usize {
        let url = self.url();
        self.spawn_worker(capacity, &url, Some(token))
    }

    fn spawn_worker(&mut self, capacity: usize, url: &str, token: Option<&str>) -> usize {
        let n = self.workers.len();
        let log = log_file(self.dir.path(), &format!("worker-{n}"));
        let mut command = self.command(&[
            "worker",
            "--coordinator",
            url,
            "--capacity",
            &capacity.to_string(),
            "--name",
            &format!("w{n}"),
        ]);
        if let Some(token) = token {
            command.env("FTW_WORKER_TOKEN", token);
        }
        let child = command.stdout(Stdio::null()).stderr(log).spawn().unwrap();
        self.workers.push(Proc {
            child,
            what: format!("worker {n}"),
        });
        n
    }

    fn submit(&self, job: &Path) -> String {
        let out = self
            .command(&[
                "submit",
                job.to_str().unwrap(),
                "--coordinator",
                &self.url(),
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "submit failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap().trim().to_string()
    }

    fn client(&self) -> ClientConfig {
        self.client_as(self.token.as_deref())
    }

    /// A client presenting `token` (or none).
    fn client_as(&self, token: Option<&str>) -> ClientConfig {
        ClientConfig {
            coordinator: self.url(),
            token: token.map(str::to_string),
            tls_ca: self.tls.as_ref().map(|t| t.2.clone()),
        }
    }

    /// Runs `f` with the typed client presenting `token` (or none), on a
    /// runtime of its own.
    fn with_client<T, F, Fut>(&self, token: Option<&str>, f: F) -> T
    where
        F: FnOnce(FarmClient) -> Fut,
        Fut: Future<Output = T>,
    {
        let config = self.client_as(token);
        rt().block_on(async move { f(FarmClient::connect(config).await.unwrap()).await })
    }

    /// Runs `f` with the typed client presenting the farm's token.
    fn call<T, F, Fut>(&self, f: F) -> T
    where
        F: FnOnce(FarmClient) -> Fut,
        Fut: Future<Output = T>,
    {
        self.with_client(self.token.as_deref(), f)
    }

    fn job(&self, id: &str) -> JobStatus {
        self.call(|c| async move { c.job(id).await.unwrap() })
    }

    /// Waits (at most `secs`) until `pred` holds for the job.
    fn wait_for(
        &self,
        id: &str,
        secs: u64,
        what: &str,
        pred: impl Fn(&JobStatus) -> bool,
    ) -> JobStatus {
        let deadline = Instant::now() + Duration::from_secs(secs);
        loop {
            let j = self.job(id);
            if pred(&j) {
                return j;
            }
            assert!(
                Instant::now() < deadline,
                "{id}: not {what} within {secs} s (last: {j:?}); logs in {}",
                self.dir.path().display()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn wait_succeeded(&self, id: &str, secs: u64) {
        let j = self.wait_for(id, secs, "ended", JobStatus::is_final);
        assert_eq!(
            j.state,
            Some(JobState::Succeeded),
            "{id} did not succeed: {j:?}"
        );
    }

    /// `ftw result ID --out DIR`, returning result.json's bytes.
    fn result_json(&self, id: &str) -> Vec<u8> {
        let out = self.dir.path().join(format!("result-{id}-{}", self.starts));
        let st = self
            .command(&[
                "result",
                id,
                "--out",
                out.to_str().unwrap(),
                "--coordinator",
                &self.url(),
            ])
            .stdout(Stdio::null())
            .status()
            .unwrap();
        assert!(st.success());
        for f in ["best.toml", "best.urdf", "convergence.svg", "workspace.svg"] {
            assert!(out.join(f).is_file(), "ftw result wrote no {f}");
        }
        std::fs::read(out.join("result.json")).unwrap()
    }

    /// Asserts that the job's result.json (as `ftw result` writes it) is
    /// `reference`, byte for byte.
    fn assert_result(&self, id: &str, reference: &[u8], what: &str) {
        assert!(self.result_json(id) == reference, "{what}");
    }

    /// A Prometheus gauge's value from the coordinator's /metrics.
    fn metric(&self, name: &str) -> Option<f64> {
        use std::io::{Read, Write};
        let mut s = std::net::TcpStream::connect(("127.0.0.1", self.metrics)).ok()?;
        s.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
        write!(s, "GET /metrics HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n").ok()?;
        let mut text = String::new();
        s.read_to_string(&mut text).ok()?;
        text.lines()
            .find(|l| l.starts_with(name) && l[name.len()..].starts_with(' '))
            .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
    }
}

impl Drop for Farm {
    fn drop(&mut self) {
        for w in &mut self.workers {
            w.kill();
        }
        self.kill_coordinator();
        if std::thread::panicking() {
            // Keep the logs of a failed test.
            let dir = std::mem::replace(&mut self.dir, tempfile::tempdir().unwrap());
            eprintln!("farm logs kept in {}", dir.keep().display());
        }
    }
}

fn rt() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap()
}

/// result.json of the embedded run (`ftw design`), computed once.
fn embedded(job: &Path) -> Vec<u8> {
    type Results = Vec<(PathBuf, Vec<u8>)>;
    static CACHE: OnceLock<Mutex<Results>> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(Vec::new()));
    if let Some((_, r)) = cache.lock().unwrap().iter().find(|(p, _)| p == job) {
        return r.clone();
    }
    let dir = tempfile::tempdir().unwrap();
    let st = design(job, dir.path());
    assert!(st.success(), "ftw design failed");
    let r = std::fs::read(dir.path().join("result.json")).unwrap();
    cache.lock().unwrap().push((job.to_path_buf(), r.clone()));
    r
}

#[test]
fn the_result_is_byte_identical_embedded_on_one_worker_and_on_three() {
    for store in stores() {
        eprintln!("== {store:?}");
        the_result_is_byte_identical_embedded_on_one_worker_and_on_three_on(store);
    }
}

fn the_result_is_byte_identical_embedded_on_one_worker_and_on_three_on(store: Store) {
    let _serial = serial();
    let job = job_file();
    let reference = embedded(&job);
    for workers in [1, 3] {
        let mut farm = Farm::on(store, None);
        farm.start_coordinator();
        for _ in 0..workers {
            farm.start_worker(if workers == 1 { 2 } else { 1 });
        }
        let id = farm.submit(&job);
        farm.wait_succeeded(&id, 240);
        farm.assert_result(
            &id,
            &reference,
            &format!("{workers} worker(s): result.json differs from the embedded run"),
        );
    }
}

#[test]
fn a_worker_killed_mid_generation_changes_nothing() {
    for store in stores() {
        eprintln!("== {store:?}");
        a_worker_killed_mid_generation_changes_nothing_on(store);
    }
}

fn a_worker_killed_mid_generation_changes_nothing_on(store: Store) {
    let _serial = serial();
    let job = job_file();
    let reference = embedded(&job);
    let mut farm = Farm::on(store, None);
    farm.start_coordinator();
    farm.start_worker(1);
    farm.start_worker(1);
    let id = farm.submit(&job);
    // In the middle of generation 2: both workers hold a task.
    farm.wait_for(&id, 120, "at generation 2", |j| j.generations_done >= 2);
    let deadline = Instant::now() + Duration::from_secs(30);
    while farm.metric("ftw_tasks_in_flight").unwrap_or(0.0) < 2.0 {
        assert!(
            Instant::now() < deadline,
            "no two tasks in flight within 30 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // Frozen first, so that the task it holds (or the next one leased to
    // it) cannot finish: killed outright, it could have just answered its
    // last task and hold nothing (stop 45's CI, on PostgreSQL).
    eprintln!("freezing {}", farm.workers[0].what);
    farm.workers[0].pause();
    // Its task goes to the other worker: backed up as a straggler (held
    // over 250 ms) while it is frozen, or queued again when its stream ends.
    let taken_over = |farm: &Farm| {
        farm.metric("ftw_tasks_reissued_total").unwrap_or(0.0)
            + farm.metric("ftw_task_backups_total").unwrap_or(0.0)
    };
    let deadline = Instant::now() + Duration::from_secs(60);
    while taken_over(&farm) < 1.0 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
    }
    let victim = &mut farm.workers[0];
    eprintln!("killing {}", victim.what);
    victim.kill();
    farm.wait_succeeded(&id, 240);
    let reissued = farm.metric("ftw_tasks_reissued_total").unwrap_or(0.0);
    let backups = farm.metric("ftw_task_backups_total").unwrap_or(0.0);
    assert!(
        reissued + backups >= 1.0,
        "the frozen, then killed, worker's task was never leased again (reissued {reissued}, backups {backups})"
    );
    farm.assert_result(
        &id,
        &reference,
        "result.json differs after a worker was killed",
    );
}

#[test]
fn a_coordinator_killed_mid_job_resumes_to_the_identical_result_and_loses_no_job() {
    for store in stores() {
        eprintln!("== {store:?}");
        a_coordinator_killed_mid_job_resumes_to_the_identical_result_and_loses_no_job_on(store);
    }
}

fn a_coordinator_killed_mid_job_resumes_to_the_identical_result_and_loses_no_job_on(store: Store) {
    let _serial = serial();
    let job = job_file();
    let reference = embedded(&job);
    let quick_reference = embedded(&quick_job_file());
    let mut farm = Farm::on(store, None);
    farm.start_coordinator();
    farm.start_worker(2);
    let id = farm.submit(&job);
    let queued = farm.submit(&quick_job_file());
    farm.wait_for(&id, 120, "at generation 3", |j| j.generations_done >= 3);
    let before = farm.job(&id).generations_done;
    eprintln!("killing the coordinator at generation {before} of {id}");
    farm.kill_coordinator();
    farm.start_coordinator();
    let resumed = farm.job(&id);
    assert!(
        resumed.generations_done >= before,
        "a finished generation was lost: {before} before, {} after",
        resumed.generations_done
    );
    // The worker reconnects by itself (backoff at most 5 s).
    farm.wait_succeeded(&id, 240);
    farm.wait_succeeded(&queued, 120);
    farm.assert_result(
        &id,
        &reference,
        "result.json differs after a coordinator restart",
    );
    farm.assert_result(&queued, &quick_reference, "the queued job's result differs");
    let log = std::fs::read_to_string(farm.dir.path().join("coordinator-2.log")).unwrap();
    assert!(
        log.contains("resuming job"),
        "the restarted coordinator did not resume: {log}"
    );
}

#[test]
fn two_jobs_progress_at_once_and_a_cancelled_job_frees_its_worker() {
    for store in stores() {
        eprintln!("== {store:?}");
        two_jobs_progress_at_once_and_a_cancelled_job_frees_its_worker_on(store);
    }
}

fn two_jobs_progress_at_once_and_a_cancelled_job_frees_its_worker_on(store: Store) {
    let _serial = serial();
    let job = job_file();
    let mut farm = Farm::on(store, None);
    farm.start_coordinator();
    farm.start_worker(2);
    let a = farm.submit(&job);
    let b = farm.submit(&job);
    farm.wait_for(&a, 120, "progressing", |j| j.generations_done >= 1);
    farm.wait_for(&b, 120, "progressing", |j| j.generations_done >= 1);
    let st = farm
        .command(&["cancel", &a, "--coordinator", &farm.url()])
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    let cancelled = farm.job(&a);
    assert_eq!(cancelled.state, Some(JobState::Cancelled));
    farm.wait_succeeded(&b, 240);
    let later = farm.job(&a);
    assert_eq!(later.state, Some(JobState::Cancelled));
    assert!(
        later.generations_done <= cancelled.generations_done + 1,
        "the cancelled job went on: {} then {}",
        cancelled.generations_done,
        later.generations_done
    );
    // Cancelling again, or fetching its result, is a failed precondition.
    let cancelled_id = a.as_str();
    farm.call(|c| async move {
        let e = c.cancel(cancelled_id).await.unwrap_err();
        assert_eq!(e.code(), "FAILED_PRECONDITION");
        let e = c.fetch_result(cancelled_id).await.unwrap_err();
        assert_eq!(e.code(), "FAILED_PRECONDITION");
        let e = c.job("job-999").await.unwrap_err();
        assert_eq!(e.code(), "NOT_FOUND");
    });
    // `ftw watch` of the cancelled job exits non-zero, of the other zero.
    let watch = |id: &str| {
        farm.command(&["watch", id, "--coordinator", &farm.url()])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .unwrap()
            .success()
    };
    assert!(!watch(&a));
    assert!(watch(&b));
}

#[test]
fn tokens_and_specs_are_checked_with_the_right_status_codes() {
    for store in stores() {
        eprintln!("== {store:?}");
        tokens_and_specs_are_checked_with_the_right_status_codes_on(store);
    }
}

fn tokens_and_specs_are_checked_with_the_right_status_codes_on(store: Store) {
    let _serial = serial();
    let mut farm = Farm::on(store, Some("s3cret-s3cret-s3cret"));
    farm.start_coordinator();
    farm.start_worker(2);
    let spec = std::fs::read_to_string(quick_job_file()).unwrap();
    let submit = |token: Option<&str>, spec: &str| {
        farm.with_client(token, |c| async move { c.submit(spec, Format::Toml).await })
    };
    let e = submit(None, &spec).unwrap_err();
    assert_eq!(e.code(), "UNAUTHENTICATED");
    let e = submit(Some("wrong"), &spec).unwrap_err();
    assert_eq!(e.code(), "UNAUTHENTICATED");
    let bad = spec.replace("population = 40", "population = 0");
    let e = submit(Some("s3cret-s3cret-s3cret"), &bad).unwrap_err();
    assert_eq!(e.code(), "INVALID_ARGUMENT");
    assert!(e.message().contains("ga.population"), "{}", e.message());
    let e = submit(
        Some("s3cret-s3cret-s3cret"),
        "task = \"planar-position\"\nseed = 1\nbogus = 3\n",
    )
    .unwrap_err();
    assert_eq!(e.code(), "INVALID_ARGUMENT");
    assert!(e.message().contains("bogus"), "{}", e.message());
    let huge = "#".repeat(ftw_farm::MAX_SPEC_BYTES + 1);
    let e = submit(Some("s3cret-s3cret-s3cret"), &huge).unwrap_err();
    assert_eq!(e.code(), "INVALID_ARGUMENT");
    // The right token works end to end, workers included.
    let id = submit(Some("s3cret-s3cret-s3cret"), &spec).unwrap().id;
    farm.wait_succeeded(&id, 120);
    farm.assert_result(
        &id,
        &embedded(&quick_job_file()),
        "result.json differs from the embedded run",
    );
    // Server reflection lists the services (with the token; without, refused).
    let services = |token: Option<&str>| {
        use tonic_reflection::pb::v1::{
            server_reflection_client::ServerReflectionClient,
            server_reflection_request::MessageRequest, server_reflection_response::MessageResponse,
            ServerReflectionRequest,
        };
        let config = farm.client_as(token);
        rt().block_on(async move {
            let channel = config.channel().await.unwrap();
            let mut client =
                ServerReflectionClient::with_interceptor(channel, config.interceptor().unwrap());
            let request = ServerReflectionRequest {
                host: String::new(),
                message_request: Some(MessageRequest::ListServices(String::new())),
            };
            let mut replies = client
                .server_reflection_info(tokio_stream::iter([request]))
                .await?
                .into_inner();
            let mut names = Vec::new();
            while let Some(r) = replies.message().await? {
                if let Some(MessageResponse::ListServicesResponse(l)) = r.message_response {
                    names.extend(l.service.into_iter().map(|s| s.name));
                }
            }
            Ok::<_, tonic::Status>(names)
        })
    };
    let names = services(Some("s3cret-s3cret-s3cret")).unwrap();
    for s in [
        "ftw.v1.JobService",
        "ftw.v1.WorkerService",
        "grpc.health.v1.Health",
    ] {
        assert!(
            names.iter().any(|n| n == s),
            "reflection lists no {s}: {names:?}"
        );
    }
    assert_eq!(
        services(None).unwrap_err().code(),
        tonic::Code::Unauthenticated
    );
    // The health service stays open to probes without a token.
    let st = Command::new(FTW)
        .args(["health", "--coordinator", &farm.url()])
        .env_remove("FTW_TOKEN")
        .status()
        .unwrap();
    assert!(st.success());
}

fn sigterm(p: &Proc) {
    let st = Command::new("kill")
        .args(["-TERM", &p.child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}

/// Waits at most `secs` for the process to exit; its exit status.
fn exited_within(p: &mut Proc, secs: u64) -> Option<std::process::ExitStatus> {
    let deadline = Instant::now() + Duration::from_secs(secs);
    while Instant::now() < deadline {
        if let Some(st) = p.child.try_wait().unwrap() {
            return Some(st);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    None
}

#[test]
fn sigterm_drains_a_worker_and_stops_the_coordinator() {
    let _serial = serial();
    let job = job_file();
    let reference = embedded(&job);
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    farm.start_worker(1);
    farm.start_worker(1);
    let id = farm.submit(&job);
    farm.wait_for(&id, 120, "at generation 2", |j| j.generations_done >= 2);
    sigterm(&farm.workers[0]);
    let st = exited_within(&mut farm.workers[0], 60).expect("a draining worker exits");
    assert!(st.success(), "the drained worker exited with {st}");
    farm.wait_succeeded(&id, 240);
    farm.assert_result(&id, &reference, "result.json differs from the embedded run");
    let log = std::fs::read_to_string(farm.dir.path().join("worker-0.log")).unwrap();
    assert!(log.contains("draining"), "{log}");
    let coordinator = farm.coordinator.as_mut().unwrap();
    sigterm(coordinator);
    let st = exited_within(coordinator, 20)
        .expect("the coordinator exits on SIGTERM with a worker connected");
    assert!(st.success(), "the coordinator exited with {st}");
}

/// A private CA and a certificate for 127.0.0.1 signed by it, as PEM files
/// in `dir`: (certificate, key, CA certificate).
fn private_ca(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    use rcgen::{BasicConstraints, CertificateParams, IsCa, Issuer, KeyPair};
    let ca_key = KeyPair::generate().unwrap();
    let mut ca_params = CertificateParams::new(Vec::<String>::new()).unwrap();
    ca_params.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    ca_params
        .distinguished_name
        .push(rcgen::DnType::CommonName, "ftw test CA");
    let ca_cert = ca_params.self_signed(&ca_key).unwrap();
    let issuer = Issuer::new(ca_params, ca_key);
    let key = KeyPair::generate().unwrap();
    let params =
        CertificateParams::new(vec!["127.0.0.1".to_string(), "localhost".to_string()]).unwrap();
    let cert = params.signed_by(&key, &issuer).unwrap();
    let paths = (
        dir.join("cert.pem"),
        dir.join("key.pem"),
        dir.join("ca.pem"),
    );
    std::fs::write(&paths.0, cert.pem()).unwrap();
    std::fs::write(&paths.1, key.serialize_pem()).unwrap();
    std::fs::write(&paths.2, ca_cert.pem()).unwrap();
    paths
}

#[test]
fn tls_carries_the_whole_farm_and_plaintext_is_refused() {
    let _serial = serial();
    let mut farm = Farm::new(Some("s3cret-s3cret-s3cret"));
    farm.tls = Some(private_ca(farm.dir.path()));
    farm.start_coordinator();
    farm.start_worker(2);
    let id = farm.submit(&quick_job_file());
    farm.wait_succeeded(&id, 120);
    farm.assert_result(
        &id,
        &embedded(&quick_job_file()),
        "result.json differs from the embedded run",
    );
    // A plaintext client does not get through.
    let plain = ClientConfig {
        coordinator: format!("http://127.0.0.1:{}", farm.port),
        token: Some("s3cret-s3cret-s3cret".into()),
        tls_ca: None,
    };
    let reached = rt().block_on(async {
        match FarmClient::connect(plain).await {
            Err(_) => false,
            Ok(c) => c.jobs().await.is_ok(),
        }
    });
    assert!(!reached, "a plaintext call reached a TLS coordinator");
}

#[test]
fn evaluate_on_the_farm_equals_ftw_evaluate_and_bad_robots_are_invalid_arguments() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    farm.start_worker(2);
    let robot = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/p4.toml");
    let out = Command::new(FTW)
        .args(["evaluate", robot.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let local: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let spec = std::fs::read_to_string(&robot).unwrap();
    let (remote, bad) = farm.call(|c| async move {
        let remote = c.evaluate(&spec, Format::Toml).await.unwrap();
        let bad = c
            .evaluate(&spec.replace("l = 1.14", "l = 11.4"), Format::Toml)
            .await
            .unwrap_err();
        (remote, bad)
    });
    assert_eq!(remote.s_f, local["s_f"].as_f64().unwrap());
    assert_eq!(remote.s_0max, local["s_0max"].as_f64().unwrap());
    assert_eq!(remote.units, local["units"].as_str().unwrap());
    assert_eq!(bad.code(), "INVALID_ARGUMENT");
    assert!(bad.message().contains("joint[1].l"), "{}", bad.message());
}
