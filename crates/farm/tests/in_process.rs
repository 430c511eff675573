//! The farm in one process: a coordinator with the in-memory store (and
//! again with the PostgreSQL store, in a database of its own on the server
//! of `FTW_TEST_POSTGRES_URL`), workers and the typed client, all on one
//! tokio runtime, talking gRPC over 127.0.0.1. Quicker than the farm's
//! end-to-end tests (which run real `ftw` processes, `tests/farm.rs` at the
//! top of the workspace) and with nothing on disk; what they show is that
//! the farm's parts give the embedded design run's files byte for byte,
//! with any number of workers, with a worker lost in the middle, and beside
//! a cancelled job, whichever store holds the jobs (the PostgreSQL store is
//! called from the runtime's tasks here, as the services call it).

use ftw_designer::{Designer, GenerationState, ManifoldSeeder, RayonEvaluator};
use ftw_farm::{
    ClientConfig, CoordinatorConfig, FarmClient, JobEvent, JobState, JobStatus, Storage,
    WorkerConfig,
};
use ftw_spec::Format;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};
use tokio::sync::oneshot;
use tokio::task::JoinHandle;

/// One farm at a time: the tests' timings need the cores.
fn serial() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|p| p.into_inner())
}

fn example_job() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/jobs/planar3-limits.toml")
}

/// The files `ftw design` writes for the job at `path` (the same run and
/// renderer, in this process): name and text.
fn embedded(path: &Path) -> Vec<(String, String)> {
    let job = ftw_spec::load_job(path).unwrap();
    let designer = Designer::new(job.space.clone(), job.ga, job.seed)
        .unwrap()
        .with_seeder(Box::new(ManifoldSeeder));
    let evaluator = RayonEvaluator::new(job.space.clone(), job.estimator);
    let result = designer.run(&evaluator, &mut |_: &GenerationState| {
        ControlFlow::Continue(())
    });
    ftw_report::render_design(&job, &result, &mut ftw_report::InProcess)
        .unwrap()
        .files
}

/// The stores these tests run on: memory, and a fresh PostgreSQL database
/// unless `FTW_TEST_POSTGRES=skip`.
fn storages() -> Vec<Storage> {
    let mut all = vec![Storage::Memory];
    if let Some(url) = ftw_farm::test_postgres::fresh_database("in_process") {
        all.push(Storage::postgres(&url).unwrap());
    }
    all
}

/// A coordinator with the given store on 127.0.0.1, and its workers, as
/// tasks of the test's runtime.
struct Farm {
    url: String,
    stop: Option<oneshot::Sender<()>>,
    coordinator: JoinHandle<()>,
    workers: Vec<(oneshot::Sender<()>, JoinHandle<()>)>,
}

impl Farm {
    async fn start(storage: Storage) -> Farm {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let url = format!("http://{}", listener.local_addr().unwrap());
        let mut config = CoordinatorConfig::with_storage(storage);
        config.lease = Duration::from_secs(5);
        config.heartbeat = Duration::from_millis(200);
        let (stop, stopped) = oneshot::channel::<()>();
        let coordinator = tokio::spawn(async move {
            ftw_farm::serve(config, listener, async move {
                let _ = stopped.await;
            })
            .await
            .unwrap();
        });
        Farm {
            url,
            stop: Some(stop),
            coordinator,
            workers: Vec::new(),
        }
    }

    fn client_config(&self) -> ClientConfig {
        ClientConfig {
            coordinator: self.url.clone(),
            token: None,
            tls_ca: None,
        }
    }

    /// A worker of `capacity` that connects (retrying) to the coordinator.
    fn add_worker(&mut self, capacity: usize) {
        let config = WorkerConfig {
            client: self.client_config(),
            capacity,
            name: format!("w{}", self.workers.len()),
        };
        let (stop, stopped) = oneshot::channel::<()>();
        let handle = tokio::spawn(async move {
            ftw_farm::run_worker(config, async move {
                let _ = stopped.await;
            })
            .await
            .unwrap();
        });
        self.workers.push((stop, handle));
    }

    /// The worker `k` gone at once, as if its process died: its stream
    /// ends and the coordinator takes its leases back.
    fn lose_worker(&mut self, k: usize) {
        self.workers[k].1.abort();
    }

    /// A client, once the coordinator answers (at most 10 s).
    async fn client(&self) -> FarmClient {
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            match FarmClient::connect(self.client_config()).await {
                Ok(c) => return c,
                Err(e) => assert!(Instant::now() < deadline, "no coordinator: {e}"),
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// Stops the workers (they drain) and the coordinator.
    async fn stop(mut self) {
        for (stop, handle) in self.workers.drain(..) {
            let _ = stop.send(());
            let _ = tokio::time::timeout(Duration::from_secs(20), handle).await;
        }
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        tokio::time::timeout(Duration::from_secs(20), &mut self.coordinator)
            .await
            .expect("the coordinator stops")
            .unwrap();
    }
}

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
}

/// Follows a job's events to its end (at most `secs`); returns the final
/// status and the generations seen. On the way it checks the job's time
/// left: replayed history (at most the first events) carries none, every
/// live generation and phase one whose range is in order, the last live
/// one more than nothing (the phases after the search are ahead), the
/// final status none.
async fn watch_to_the_end(client: &FarmClient, id: &str, secs: u64) -> (JobStatus, Vec<u64>) {
    let mut events = client.watch(id).await.unwrap();
    let mut generations = Vec::new();
    let mut times = Vec::new();
    let follow = async {
        while let Some(e) = events.next().await.unwrap() {
            match e {
                JobEvent::Generation {
                    generation,
                    time_left,
                    ..
                } => {
                    generations.push(generation);
                    times.push(time_left);
                }
                JobEvent::Phase { time_left, .. } => {
                    let t = time_left.expect("a phase carries the time left");
                    assert!(t.at_least <= t.at_most, "{t:?}");
                }
                JobEvent::Finished(j) => return j,
                _ => {}
            }
        }
        panic!("{id}: the event stream ended without Finished");
    };
    let done = tokio::time::timeout(Duration::from_secs(secs), follow)
        .await
        .unwrap_or_else(|_| panic!("{id} did not end within {secs} s"));
    let live = times.iter().skip_while(|t| t.is_none()).collect::<Vec<_>>();
    assert!(
        live.iter()
            .all(|t| t.is_some_and(|t| t.at_least <= t.at_most)),
        "{id}: {times:?}"
    );
    if let Some(Some(last)) = live.last() {
        assert!(
            last.at_most > 0.0,
            "{id}: nothing left after the search: {last:?}"
        );
    }
    assert_eq!(done.time_left, None, "{id}: an ended job's time left");
    (done, generations)
}

/// Asserts that the job's fetched files are `reference`, byte for byte.
async fn assert_files(client: &FarmClient, id: &str, reference: &[(String, String)], what: &str) {
    let result = client.fetch_result(id).await.unwrap();
    let names: Vec<&str> = result.files.iter().map(|f| f.name.as_str()).collect();
    let expected: Vec<&str> = reference.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, expected, "{what}: the files");
    for (f, (name, text)) in result.files.iter().zip(reference) {
        assert!(f.content == text.as_bytes(), "{what}: {name} differs");
    }
}

#[test]
fn a_job_on_one_or_three_workers_in_process_gives_the_embedded_files() {
    for storage in storages() {
        eprintln!("== {storage:?}");
        a_job_on_one_or_three_workers_in_process_gives_the_embedded_files_on(storage);
    }
}

fn a_job_on_one_or_three_workers_in_process_gives_the_embedded_files_on(storage: Storage) {
    let _serial = serial();
    let job = example_job();
    let reference = embedded(&job);
    let spec = std::fs::read_to_string(&job).unwrap();
    runtime().block_on(async {
        for workers in [1, 3] {
            let mut farm = Farm::start(storage.clone()).await;
            for _ in 0..workers {
                farm.add_worker(1);
            }
            let client = farm.client().await;
            let id = client.submit(&spec, Format::Toml).await.unwrap().id;
            let (done, generations) = watch_to_the_end(&client, &id, 120).await;
            assert_eq!(done.state, Some(JobState::Succeeded), "{done:?}");
            assert_eq!(generations, (0..10).collect::<Vec<u64>>());
            assert_files(&client, &id, &reference, &format!("{workers} worker(s)")).await;
            // A watcher that comes after the end gets the history without
            // a time left it no longer has.
            let mut replay = client.watch(&id).await.unwrap();
            while let Some(e) = replay.next().await.unwrap() {
                match e {
                    JobEvent::Generation { time_left, .. } => assert_eq!(time_left, None),
                    JobEvent::Finished(_) => break,
                    _ => {}
                }
            }
            farm.stop().await;
        }
    });
}

#[test]
fn a_worker_lost_in_the_middle_of_a_job_changes_nothing() {
    for storage in storages() {
        eprintln!("== {storage:?}");
        a_worker_lost_in_the_middle_of_a_job_changes_nothing_on(storage);
    }
}

fn a_worker_lost_in_the_middle_of_a_job_changes_nothing_on(storage: Storage) {
    let _serial = serial();
    let job = example_job();
    let reference = embedded(&job);
    let spec = std::fs::read_to_string(&job).unwrap();
    runtime().block_on(async {
        let mut farm = Farm::start(storage.clone()).await;
        farm.add_worker(1);
        farm.add_worker(1);
        let client = farm.client().await;
        let id = client.submit(&spec, Format::Toml).await.unwrap().id;
        let deadline = Instant::now() + Duration::from_secs(60);
        while client.job(&id).await.unwrap().generations_done < 3 {
            assert!(Instant::now() < deadline, "no progress");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        farm.lose_worker(0);
        let (done, _) = watch_to_the_end(&client, &id, 120).await;
        assert_eq!(done.state, Some(JobState::Succeeded), "{done:?}");
        assert_files(&client, &id, &reference, "a worker lost").await;
        farm.stop().await;
    });
}

#[test]
fn a_cancelled_job_ends_cancelled_and_the_other_job_is_unchanged() {
    for storage in storages() {
        eprintln!("== {storage:?}");
        a_cancelled_job_ends_cancelled_and_the_other_job_is_unchanged_on(storage);
    }
}

fn a_cancelled_job_ends_cancelled_and_the_other_job_is_unchanged_on(storage: Storage) {
    let _serial = serial();
    let job = example_job();
    let reference = embedded(&job);
    let spec = std::fs::read_to_string(&job).unwrap();
    // A longer job of the same arm to cancel while it runs.
    let long = spec.replace("max_generations = 10", "max_generations = 200");
    runtime().block_on(async {
        let mut farm = Farm::start(storage.clone()).await;
        farm.add_worker(2);
        let client = farm.client().await;
        let cancelled = client.submit(&long, Format::Toml).await.unwrap().id;
        let kept = client.submit(&spec, Format::Toml).await.unwrap().id;
        let deadline = Instant::now() + Duration::from_secs(60);
        while client.job(&cancelled).await.unwrap().generations_done < 1 {
            assert!(Instant::now() < deadline, "no progress");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        let answer = client.cancel(&cancelled).await.unwrap();
        assert_eq!(answer.state, Some(JobState::Cancelled));
        let (done, _) = watch_to_the_end(&client, &cancelled, 60).await;
        assert_eq!(done.state, Some(JobState::Cancelled), "{done:?}");
        let e = client.fetch_result(&cancelled).await.unwrap_err();
        assert_eq!(e.code(), "FAILED_PRECONDITION", "{e}");
        let e = client.cancel(&cancelled).await.unwrap_err();
        assert_eq!(e.code(), "FAILED_PRECONDITION", "{e}");
        let (done, _) = watch_to_the_end(&client, &kept, 120).await;
        assert_eq!(done.state, Some(JobState::Succeeded), "{done:?}");
        assert_files(&client, &kept, &reference, "beside a cancelled job").await;
        let ids: Vec<String> = client
            .jobs()
            .await
            .unwrap()
            .into_iter()
            .map(|j| j.id)
            .collect();
        assert_eq!(ids, [kept.clone(), cancelled.clone()], "newest first");
        farm.stop().await;
    });
}
