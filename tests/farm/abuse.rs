//! The coordinator against a careless or hostile client (issue 15): requests
//! that crashed, fooled or exhausted it before, each answered now with the
//! right status code while the coordinator keeps serving.

use super::*;

use super::liars::fake_worker;
use ftw_farm::{proto, ClientError, EVALUATE_MAX_WAITING};

/// A job file (TOML), sent as `SubmitJob`.
fn submit(farm: &Farm, spec: &str) -> Result<JobStatus, ClientError> {
    farm.call(|c| async move { c.submit(spec, Format::Toml).await })
}

/// A job file sent with the wire's `format` number as it is (an unknown
/// one too), as a client of the raw protocol may send it.
fn submit_as(farm: &Farm, spec: &str, format: i32) -> Result<proto::Job, ClientError> {
    let config = farm.client();
    let spec = spec.to_string();
    rt().block_on(async move {
        let request = proto::SubmitJobRequest { spec, format };
        let answer = config.jobs().await?.submit_job(request).await?;
        Ok(answer.into_inner())
    })
}

/// A robot file (TOML), sent as `Evaluate`.
fn evaluate(farm: &Farm, spec: &str) -> Result<ftw_farm::Evaluated, ClientError> {
    farm.call(|c| async move { c.evaluate(spec, Format::Toml).await })
}

fn invalid(result: Result<impl std::fmt::Debug, ClientError>, names: &[&str]) {
    let e = result.expect_err("refused");
    assert_eq!(e.code(), "INVALID_ARGUMENT", "{e:?}");
    for n in names {
        assert!(e.message().contains(n), "{n:?} not in {:?}", e.message());
    }
}

/// A population of a billion was accepted, and its job thread aborted the
/// coordinator (18 GB), at every restart since the job was stored.
#[test]
fn jobs_that_can_never_run_are_refused_naming_the_field_and_the_bound() {
    for store in stores() {
        eprintln!("== {store:?}");
        jobs_that_can_never_run_are_refused_naming_the_field_and_the_bound_on(store);
    }
}

fn jobs_that_can_never_run_are_refused_naming_the_field_and_the_bound_on(store: Store) {
    let _serial = serial();
    let mut farm = Farm::on(store, None);
    farm.start_coordinator();
    let spec = std::fs::read_to_string(quick_job_file()).unwrap();
    invalid(
        submit(
            &farm,
            &spec.replace("population = 40", "population = 1000000000"),
        ),
        &["ga.population", "at most 20000"],
    );
    invalid(
        submit(
            &farm,
            &spec.replace("max_generations = 10", "max_generations = 10000000"),
        ),
        &["ga.max_generations", "at most 100000"],
    );
    let spatial_pose = "task = \"spatial-pose\"\njoints = 7\nseed = 1\n\
                        [estimator]\ngrid = 0.0001\n";
    invalid(
        submit(&farm, spatial_pose),
        &["estimator.grid", "task points", "at most 1000000"],
    );
    invalid(
        submit(
            &farm,
            &spatial_pose.replace("grid = 0.0001", "grid = 0.04\norientations = 50000"),
        ),
        &["estimator.orientations", "at most 20000"],
    );
    // An unknown enum value is not silently taken for "detect".
    invalid(submit_as(&farm, &spec, 99), &["format", "99"]);
    // One evaluation on its own has a larger bound, still finite.
    let arm = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/arm7.toml"),
    )
    .unwrap();
    let fine = format!(
        "{}\n[estimator]\ngrid = 0.001\norientations = 200\n",
        arm.split("[estimator]").next().unwrap()
    );
    invalid(
        evaluate(&farm, &fine),
        &["estimator.grid", "at most 4000000"],
    );
    // The coordinator is still there, with no job stored.
    let jobs = farm.call(|c| async move { c.jobs().await });
    assert!(jobs.unwrap().is_empty());
}

/// A 100,000-character id was echoed into the status message, which then
/// exceeded the header limit: RESOURCE_EXHAUSTED instead of NOT_FOUND. An
/// id longer than any the coordinator gives is INVALID_ARGUMENT naming the
/// maximum, without the echo (issue 37, item 7).
#[test]
fn a_huge_job_id_is_invalid_without_the_echo() {
    for store in stores() {
        eprintln!("== {store:?}");
        a_huge_job_id_is_invalid_without_the_echo_on(store);
    }
}

fn a_huge_job_id_is_invalid_without_the_echo_on(store: Store) {
    let _serial = serial();
    let mut farm = Farm::on(store, None);
    farm.start_coordinator();
    let id = "x".repeat(100_000);
    let e = farm.call(|c| async move { c.job(&id).await }).unwrap_err();
    assert_eq!(e.code(), "INVALID_ARGUMENT", "{e:?}");
    assert!(
        e.message().len() < 200,
        "{} bytes echoed",
        e.message().len()
    );
    assert!(
        e.message()
            .contains("id: at most 64 characters, got 100000"),
        "{}",
        e.message()
    );
}

/// The stock Python `grpcio-reflection` client speaks v1alpha only.
#[test]
fn reflection_v1alpha_lists_the_services() {
    use tonic_reflection::pb::v1alpha::{
        server_reflection_client::ServerReflectionClient,
        server_reflection_request::MessageRequest, server_reflection_response::MessageResponse,
        ServerReflectionRequest,
    };
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    let config = farm.client();
    let names = rt().block_on(async move {
        let channel = config.channel().await.unwrap();
        let mut client = ServerReflectionClient::new(channel);
        let request = ServerReflectionRequest {
            host: String::new(),
            message_request: Some(MessageRequest::ListServices(String::new())),
        };
        let mut replies = client
            .server_reflection_info(tokio_stream::iter([request]))
            .await
            .unwrap()
            .into_inner();
        let mut names = Vec::new();
        while let Some(r) = replies.message().await.unwrap() {
            if let Some(MessageResponse::ListServicesResponse(l)) = r.message_response {
                names.extend(l.service.into_iter().map(|s| s.name));
            }
        }
        names
    });
    for s in ["ftw.v1.JobService", "ftw.v1.WorkerService"] {
        assert!(
            names.iter().any(|n| n == s),
            "v1alpha lists no {s}: {names:?}"
        );
    }
}

/// One raw HTTP/1.0 exchange with the metrics port: the status line and body.
fn http(port: u16, request: &str) -> String {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    write!(s, "{request}\r\nHost: 127.0.0.1\r\n\r\n").unwrap();
    let mut text = String::new();
    let _ = s.read_to_string(&mut text);
    text
}

/// Series appeared only after their first event, a running total was a
/// gauge, there was no `# HELP`, and any path or method got the metrics.
#[test]
fn metrics_are_declared_from_the_start_and_only_get_metrics_serves_them() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    let page = http(farm.metrics, "GET /metrics HTTP/1.0");
    assert!(
        page.starts_with("HTTP/1.0 200") || page.starts_with("HTTP/1.1 200"),
        "{page}"
    );
    for (name, kind) in [
        ("ftw_task_results_rejected_total", "counter"),
        ("ftw_task_results_total", "counter"),
        ("ftw_tasks_reissued_total", "counter"),
        ("ftw_task_backups_total", "counter"),
        ("ftw_workers_quarantined_total", "counter"),
        ("ftw_worker_sessions_refused_total", "counter"),
        ("ftw_answers_discarded_total", "counter"),
        ("ftw_job_rewinds_total", "counter"),
        ("ftw_tasks_queued", "gauge"),
        ("ftw_workers", "gauge"),
    ] {
        assert!(
            page.contains(&format!("# HELP {name} ")),
            "no HELP for {name}:\n{page}"
        );
        assert!(
            page.contains(&format!("# TYPE {name} {kind}")),
            "{name} is not a {kind}:\n{page}"
        );
        assert_eq!(farm.metric(name), Some(0.0), "{name} at start");
    }
    assert!(page.contains("ftw_jobs{state=\"failed\"} 0"), "{page}");
    assert!(
        !page.contains("ftw_tasks_reissued "),
        "the old gauge name is gone"
    );
    let other = http(farm.metrics, "GET /anything HTTP/1.0");
    assert!(other.contains(" 404 "), "{other}");
    let post = http(farm.metrics, "POST /metrics HTTP/1.0");
    assert!(post.contains(" 405 "), "{post}");
}

/// The names of the threads of the process `pid`, sorted.
pub(super) fn thread_names(pid: u32) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(format!("/proc/{pid}/task"))
        .map(|d| {
            d.filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("comm")).ok())
                .map(|n| n.trim().to_string())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}

pub(super) fn threads_of(pid: u32) -> usize {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("Threads:").map(|v| v.trim().parse().ok()))
                .flatten()
        })
        .unwrap_or(0)
}

/// 600 calls with a 3 s deadline and no worker left 515 threads, /metrics
/// stopped answering, and a worker connecting later computed all 600
/// abandoned evaluations.
#[test]
fn an_evaluate_flood_is_bounded_withdrawn_at_its_deadline_and_never_computed() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    let pid = farm.coordinator.as_ref().unwrap().child.id();
    let before = threads_of(pid);
    let spec = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/p4.toml"),
    )
    .unwrap();
    let calls = 300;
    let config = farm.client();
    // The calls must run while this thread looks at the coordinator.
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let flood = runtime.spawn(async move {
        let jobs = config.jobs().await.unwrap();
        let mut set = tokio::task::JoinSet::new();
        for _ in 0..calls {
            let mut jobs = jobs.clone();
            let spec = spec.clone();
            set.spawn(async move {
                let mut request = tonic::Request::new(proto::EvaluateRequest {
                    spec,
                    format: proto::SpecFormat::Toml as i32,
                });
                request.set_timeout(Duration::from_secs(3));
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
    // While the calls wait: the metrics answer at once, the threads stay few.
    std::thread::sleep(Duration::from_millis(1500));
    let t = Instant::now();
    let queued = farm.metric("ftw_tasks_queued");
    let scrape = t.elapsed();
    let during = threads_of(pid);
    let codes = runtime.block_on(flood).unwrap();
    assert!(
        scrape < Duration::from_secs(1),
        "a scrape took {scrape:?} under the flood"
    );
    assert_eq!(
        queued,
        Some(EVALUATE_MAX_WAITING as f64),
        "the waiting calls' tasks are queued, the others refused: {codes:?}"
    );
    let exhausted = codes
        .iter()
        .filter(|c| **c == Err(tonic::Code::ResourceExhausted))
        .count();
    assert_eq!(exhausted, calls - EVALUATE_MAX_WAITING, "{codes:?}");
    assert!(
        codes.iter().all(|c| matches!(
            c,
            Err(tonic::Code::ResourceExhausted)
                | Err(tonic::Code::DeadlineExceeded)
                | Err(tonic::Code::Cancelled)
        )),
        "{codes:?}"
    );
    assert!(
        during <= before + 8,
        "threads grew from {before} to {during} with {calls} waiting calls"
    );
    // At their deadline the calls' tasks are withdrawn: a worker that
    // connects now computes none of them.
    let deadline = Instant::now() + Duration::from_secs(5);
    while farm.metric("ftw_tasks_queued") != Some(0.0) {
        assert!(Instant::now() < deadline, "abandoned tasks still queued");
        std::thread::sleep(Duration::from_millis(100));
    }
    farm.start_worker(2);
    std::thread::sleep(Duration::from_secs(2));
    assert_eq!(farm.metric("ftw_task_results_total"), Some(0.0));
    assert!(
        threads_of(pid) <= before + 8,
        "threads after: {}",
        threads_of(pid)
    );
}

/// A 0-byte store started an empty one silently (every job gone, ids
/// reused from job-1); an existing store is never replaced.
#[test]
fn the_coordinator_refuses_an_empty_store_file_naming_it() {
    let _serial = serial();
    let farm = Farm::new(None);
    let data = farm.dir.path().join("data");
    std::fs::create_dir_all(&data).unwrap();
    std::fs::write(data.join("ftw.sqlite3"), b"").unwrap();
    let out = farm
        .command(&[
            "coordinator",
            "--listen",
            &format!("127.0.0.1:{}", farm.port),
            "--data",
            data.to_str().unwrap(),
        ])
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    let errors: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("error: "))
        .collect();
    assert_eq!(errors.len(), 1, "{stderr}");
    assert!(
        errors[0].contains("ftw.sqlite3") && errors[0].contains("empty"),
        "{stderr}"
    );
    assert!(errors[0].contains("ftw store check"), "{stderr}");
    assert_eq!(
        std::fs::metadata(data.join("ftw.sqlite3")).unwrap().len(),
        0
    );
}

/// One digit of the stored result.json of job `id` changed, behind the
/// coordinator's back, in whichever store the farm has.
fn damage_result_json(farm: &Farm, id: &str) {
    let bump = |content: &mut Vec<u8>| {
        let k = content.iter().position(|b| b.is_ascii_digit()).unwrap();
        content[k] = if content[k] == b'9' {
            b'8'
        } else {
            content[k] + 1
        };
    };
    let select = "SELECT content FROM results WHERE job_id = $1 AND name = 'result.json'";
    let update = "UPDATE results SET content = $1 WHERE job_id = $2 AND name = 'result.json'";
    match &farm.postgres {
        Some(url) => {
            let mut db = postgres::Client::connect(url, postgres::NoTls).unwrap();
            let mut content: Vec<u8> = db.query_one(select, &[&id]).unwrap().get(0);
            bump(&mut content);
            assert_eq!(db.execute(update, &[&content, &id]).unwrap(), 1);
        }
        None => {
            let db = rusqlite::Connection::open(farm.dir.path().join("data/ftw.sqlite3")).unwrap();
            let mut content: Vec<u8> = db.query_row(select, [id], |r| r.get(0)).unwrap();
            bump(&mut content);
            let n = db.execute(update, rusqlite::params![content, id]).unwrap();
            assert_eq!(n, 1);
        }
    }
}

/// A byte changed inside a stored result was served as it was.
#[test]
fn a_damaged_result_is_data_loss_and_ftw_result_writes_nothing() {
    for store in stores() {
        eprintln!("== {store:?}");
        a_damaged_result_is_data_loss_and_ftw_result_writes_nothing_on(store);
    }
}

fn a_damaged_result_is_data_loss_and_ftw_result_writes_nothing_on(store: Store) {
    let _serial = serial();
    let mut farm = Farm::on(store, None);
    farm.start_coordinator();
    farm.start_worker(2);
    let id = farm.submit(&quick_job_file());
    farm.wait_succeeded(&id, 120);
    let good = farm.result_json(&id);
    // What a failing disk does: one byte of result.json changes.
    damage_result_json(&farm, &id);
    let request_id = id.clone();
    let e = farm
        .call(|c| async move { c.fetch_result(&request_id).await })
        .unwrap_err();
    assert_eq!(e.code(), "DATA_LOSS", "{e:?}");
    assert!(e.message().contains("result.json"), "{}", e.message());
    let out = farm.dir.path().join("damaged-result");
    let run = farm
        .command(&[
            "result",
            &id,
            "--out",
            out.to_str().unwrap(),
            "--coordinator",
            &farm.url(),
        ])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&run.stderr).contains("data loss"),
        "{run:?}"
    );
    assert!(
        !out.join("result.json").exists(),
        "nothing damaged is written"
    );
    assert!(!good.is_empty());
}

/// Anyone holding the one shared token could open a worker session and
/// answer tasks with made-up sizes (the job SUCCEEDED with ratio 0.999).
#[test]
fn clients_and_workers_have_separate_tokens() {
    for store in stores() {
        eprintln!("== {store:?}");
        clients_and_workers_have_separate_tokens_on(store);
    }
}

fn clients_and_workers_have_separate_tokens_on(store: Store) {
    use ftw_farm::proto::worker_service_client::WorkerServiceClient;
    let _serial = serial();
    // A client token without a worker token is refused at start.
    let lone = Farm::on(store, None);
    let out = lone
        .command(&[
            "coordinator",
            "--listen",
            &format!("127.0.0.1:{}", lone.port),
            "--data",
            lone.dir.path().join("data").to_str().unwrap(),
        ])
        .env("FTW_TOKEN", "only-one")
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("FTW_WORKER_TOKEN: required"),
        "{out:?}"
    );
    let mut farm = Farm::on(store, Some("client-secret-0123"));
    farm.start_coordinator();
    // The client token cannot open a worker session.
    let session = |token: &str| {
        let mut config = farm.client();
        config.token = Some(token.to_string());
        rt().block_on(async move {
            let channel = config.channel().await.unwrap();
            let mut workers =
                WorkerServiceClient::with_interceptor(channel, config.interceptor().unwrap());
            let hello = proto::WorkerMessage {
                message: Some(proto::worker_message::Message::Hello(proto::Hello {
                    capacity: 4096,
                    version: env!("CARGO_PKG_VERSION").into(),
                    name: "impostor".into(),
                    lease_ahead: false,
                })),
            };
            workers
                .session(tokio_stream::iter([hello]))
                .await
                .map(|_| ())
        })
    };
    assert_eq!(
        session("client-secret-0123").unwrap_err().code(),
        tonic::Code::Unauthenticated
    );
    // The worker token cannot submit.
    let spec = std::fs::read_to_string(quick_job_file()).unwrap();
    let e = farm
        .with_client(Some("client-secret-0123-worker"), |c| async move {
            c.submit(&spec, Format::Toml).await
        })
        .unwrap_err();
    assert_eq!(e.code(), "UNAUTHENTICATED");
    assert!(e.message().contains("FTW_TOKEN"), "{}", e.message());
    // Each token opens its own door.
    assert!(session("client-secret-0123-worker").is_ok());
    farm.start_worker(2);
    let id = farm.submit(&quick_job_file());
    farm.wait_succeeded(&id, 120);
}

fn never(_: &proto::Task) -> Option<proto::task_result::Outcome> {
    None
}

/// A worker announcing capacity 4096 that heartbeats forever and never
/// answers stalled every job while honest workers idled.
#[test]
fn a_worker_that_never_answers_stalls_nothing() {
    for store in stores() {
        eprintln!("== {store:?}");
        a_worker_that_never_answers_stalls_nothing_on(store);
    }
}

fn a_worker_that_never_answers_stalls_nothing_on(store: Store) {
    let _serial = serial();
    let mut farm = Farm::on(store, None);
    farm.start_coordinator();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let staller = fake_worker(&farm, 4096, never, stop.clone());
    std::thread::sleep(Duration::from_millis(500));
    farm.start_worker(2);
    let t = Instant::now();
    let id = farm.submit(&quick_job_file());
    farm.wait_succeeded(&id, 120);
    let took = t.elapsed();
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let _ = staller.join();
    farm.assert_result(
        &id,
        &embedded(&quick_job_file()),
        "the staller changed result.json",
    );
    // The job is a few seconds on one honest worker; the staller's two
    // tasks cost at most a backup delay or two.
    assert!(took < Duration::from_secs(60), "the job took {took:?}");
}

/// A message over the 16 MiB limit answered OUT_OF_RANGE; the gRPC
/// convention for a limit is RESOURCE_EXHAUSTED.
#[test]
fn a_message_over_the_limit_is_resource_exhausted() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    let huge = "#".repeat(ftw_farm::MAX_MESSAGE_BYTES + 1024);
    let e = submit(&farm, &huge).unwrap_err();
    assert_eq!(e.code(), "RESOURCE_EXHAUSTED", "{e:?}");
    // And the coordinator goes on answering.
    let spec = std::fs::read_to_string(quick_job_file()).unwrap();
    invalid(submit_as(&farm, &spec, 99), &["format"]);
}

/// The job threads of a coordinator process, by name.
fn job_threads(pid: u32) -> usize {
    std::fs::read_dir(format!("/proc/{pid}/task"))
        .map(|d| {
            d.filter_map(|t| t.ok())
                .filter(|t| {
                    std::fs::read_to_string(t.path().join("comm"))
                        .is_ok_and(|c| c.starts_with("ftw-job"))
                })
                .count()
        })
        .unwrap_or(0)
}

/// One thread per job: 50 jobs made 53 threads.
#[test]
fn jobs_beyond_the_bound_wait_for_a_job_thread() {
    for store in stores() {
        eprintln!("== {store:?}");
        jobs_beyond_the_bound_wait_for_a_job_thread_on(store);
    }
}

fn jobs_beyond_the_bound_wait_for_a_job_thread_on(store: Store) {
    let _serial = serial();
    let mut farm = Farm::on(store, None);
    farm.start_coordinator_with(&["--max-jobs", "2"]);
    let pid = farm.coordinator.as_ref().unwrap().child.id();
    let ids: Vec<String> = (0..6).map(|_| farm.submit(&quick_job_file())).collect();
    std::thread::sleep(Duration::from_millis(300));
    let most = job_threads(pid);
    assert!(most <= 2, "{most} job threads for 6 jobs with --max-jobs 2");
    let queued = ids
        .iter()
        .filter(|id| farm.job(id).state == Some(JobState::Queued))
        .count();
    assert!(queued >= 4, "{queued} of 6 jobs queued");
    farm.start_worker(2);
    let reference = embedded(&quick_job_file());
    for id in &ids {
        farm.wait_succeeded(id, 180);
        farm.assert_result(id, &reference, "a job that waited differs");
    }
}

/// Unmounts the test's tmpfs when dropped.
struct Mounted(PathBuf);

impl Drop for Mounted {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.0).status();
    }
}

/// Fills the filesystem of `dir` (a small tmpfs) with `dir/filler`.
fn fill(dir: &Path) {
    use std::io::Write;
    let mut f = std::fs::File::create(dir.join("filler")).unwrap();
    let chunk = vec![0u8; 64 * 1024];
    while f.write_all(&chunk).is_ok() {}
    let _ = f.sync_all();
}

/// A store write that failed for lack of space failed the running job for
/// good, and failed submits were not logged.
#[test]
fn a_full_disk_pauses_the_job_until_space_returns() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    let data = farm.dir.path().join("data");
    std::fs::create_dir_all(&data).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=8m", "tmpfs"])
        .arg(&data)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("SKIPPED a_full_disk_pauses_the_job_until_space_returns: cannot mount a tmpfs here (needs root)");
        return;
    }
    let _mount = Mounted(data.clone());
    farm.start_coordinator();
    farm.start_worker(2);
    // A full disk refuses submits with RESOURCE_EXHAUSTED.
    fill(&data);
    let spec = std::fs::read_to_string(job_file()).unwrap();
    let e = submit(&farm, &spec).unwrap_err();
    assert_eq!(e.code(), "RESOURCE_EXHAUSTED", "{e:?}");
    std::fs::remove_file(data.join("filler")).unwrap();
    // A job whose disk fills while it runs pauses, RUNNING, and goes on.
    let id = submit(&farm, &spec).unwrap().id;
    farm.wait_for(&id, 60, "running", |j| j.generations_done >= 1);
    fill(&data);
    std::thread::sleep(Duration::from_secs(4));
    let paused = farm.job(&id);
    assert_eq!(paused.state, Some(JobState::Running), "{paused:?}");
    let at = paused.generations_done;
    std::thread::sleep(Duration::from_secs(2));
    assert_eq!(
        farm.job(&id).generations_done,
        at,
        "no generation is stored while full"
    );
    std::fs::remove_file(data.join("filler")).unwrap();
    farm.wait_succeeded(&id, 180);
    farm.assert_result(
        &id,
        &embedded(&job_file()),
        "the paused job's result differs",
    );
}

/// CPU seconds (user + system) the process `pid` has used.
pub(super) fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    // Fields after the command name (which is in parentheses).
    let rest = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime are fields 14 and 15 of the whole line: 11 and 12 here.
    (ticks(11) + ticks(12)) / 100.0
}

/// Cancelling a job while its first generation was being seeded (a large
/// population) left most of a core busy long after.
#[test]
fn a_job_cancelled_while_it_is_seeded_stops_at_once() {
    for store in stores() {
        eprintln!("== {store:?}");
        a_job_cancelled_while_it_is_seeded_stops_at_once_on(store);
    }
}

fn a_job_cancelled_while_it_is_seeded_stops_at_once_on(store: Store) {
    let _serial = serial();
    let mut farm = Farm::on(store, None);
    farm.start_coordinator();
    let pid = farm.coordinator.as_ref().unwrap().child.id();
    let spec = std::fs::read_to_string(quick_job_file())
        .unwrap()
        .replace("population = 40", "population = 20000");
    let id = submit(&farm, &spec).unwrap().id;
    std::thread::sleep(Duration::from_millis(500));
    let cancel_id = id.clone();
    farm.call(|c| async move { c.cancel(&cancel_id).await.unwrap() });
    std::thread::sleep(Duration::from_secs(1));
    let before = cpu_seconds(pid);
    std::thread::sleep(Duration::from_secs(3));
    let used = cpu_seconds(pid) - before;
    assert!(
        used < 0.5,
        "the coordinator used {used:.2} CPU s in the 3 s after the cancel"
    );
    farm.wait_for(&id, 10, "cancelled", |j| {
        j.state == Some(JobState::Cancelled)
    });
}

/// `ftw jobs | head -1` panicked (exit 101) on the broken pipe, and `ftw
/// health` printed nothing when healthy (issue 18's frictions).
#[test]
fn ftw_jobs_into_a_closed_pipe_exits_quietly_and_health_says_serving() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    for _ in 0..3 {
        farm.submit(&quick_job_file());
    }
    let health = farm
        .command(&["health", "--coordinator", &farm.url()])
        .output()
        .unwrap();
    assert!(health.status.success());
    assert_eq!(String::from_utf8_lossy(&health.stdout), "serving\n");
    // The reader is gone before the command writes.
    let mut child = farm
        .command(&["jobs", "--coordinator", &farm.url()])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// `ftw watch` redirected to a file printed nothing until the job ended:
/// off a terminal it now prints a line per generation (at most one every
/// 2 s) as the events come. Its first line arrives while the job runs.
#[test]
fn ftw_watch_off_a_terminal_prints_each_generation_as_it_comes() {
    use std::io::BufRead;
    let _serial = serial();
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    farm.start_worker(2);
    let id = farm.submit(&job_file());
    let mut child = farm
        .command(&["watch", &id, "--coordinator", &farm.url()])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr).lines() {
            let Ok(line) = line else { return };
            if tx.send(line).is_err() {
                return;
            }
        }
    });
    let first = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("no progress line within 60 s");
    let state = farm.job(&id).state;
    assert!(
        first.starts_with("generation 1/12: search best "),
        "first line: {first}"
    );
    assert!(
        !state.is_some_and(JobState::is_final),
        "the first line came only when the job had ended ({state:?})"
    );
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    // The reader ends when the child's stderr closes.
    let rest: Vec<String> = rx.iter().collect();
    assert!(
        rest.iter().any(|l| l.starts_with("generation 12/12: ")),
        "{rest:?}"
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.starts_with(&format!("{id} succeeded: ratio ")),
        "{stdout}"
    );
}
