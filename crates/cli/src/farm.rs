//! The farm commands: `ftw coordinator`, `ftw worker`, `ftw health` and the
//! clients `ftw submit | watch | result | cancel | jobs` (DESIGN.md
//! section 5). The work is in `ftw-farm`; this file parses arguments,
//! prints, and maps job outcomes to exit statuses.

use crate::progress;
use anyhow::Context;
use ftw_farm::proto;
use ftw_farm::ClientConfig;
use std::io::Write;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

/// `--coordinator URL` (else `FTW_COORDINATOR`, else http://127.0.0.1:50051).
#[derive(Debug, clap::Args)]
pub struct Target {
    /// The coordinator, http://HOST:PORT or https://HOST:PORT (env
    /// FTW_COORDINATOR; default http://127.0.0.1:50051). FTW_TOKEN and
    /// FTW_TLS_CA are read from the environment.
    #[arg(long, value_name = "URL")]
    coordinator: Option<String>,
}

impl Target {
    fn config(&self) -> ClientConfig {
        ClientConfig::from_env(self.coordinator.clone())
    }
}

/// Arguments of `ftw coordinator`.
#[derive(Debug, clap::Args)]
pub struct CoordinatorArgs {
    /// Address for gRPC (the job and worker services, health, reflection).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:50051")]
    listen: SocketAddr,
    /// Data directory (the durable job store); created if missing.
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Address for Prometheus metrics over HTTP (GET /metrics).
    #[arg(long, value_name = "ADDR")]
    metrics: Option<SocketAddr>,
    /// Address for the web dashboard over HTTP (jobs, a job's chart and
    /// files, workers; a login form when FTW_TOKEN is set).
    #[arg(long, value_name = "ADDR")]
    http: Option<SocketAddr>,
    /// A lease not renewed by the worker's heartbeats for this many seconds
    /// is taken back and the task leased again.
    #[arg(long, value_name = "SECONDS", default_value_t = 15, value_parser = clap::value_parser!(u64).range(1..=3600))]
    lease_seconds: u64,
    /// Most jobs whose GA runs at once (a thread each); later ones wait,
    /// queued, in submission order.
    #[arg(long, value_name = "N", default_value_t = 8, value_parser = clap::value_parser!(u16).range(1..=1024))]
    max_jobs: u16,
}

/// Arguments of `ftw worker`.
#[derive(Debug, clap::Args)]
pub struct WorkerArgs {
    #[command(flatten)]
    target: Target,
    /// Tasks evaluated at once (default: the number of cores).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=4096))]
    capacity: Option<u32>,
    /// The name the coordinator logs for this worker (default: the host name).
    #[arg(long, value_name = "NAME")]
    name: Option<String>,
}

/// Arguments of `ftw health`.
#[derive(Debug, clap::Args)]
pub struct HealthArgs {
    #[command(flatten)]
    target: Target,
}

/// Arguments of `ftw submit`.
#[derive(Debug, clap::Args)]
pub struct SubmitArgs {
    /// The job file (TOML, or JSON by extension or content).
    #[arg(value_name = "JOB.toml")]
    job: PathBuf,
    #[command(flatten)]
    target: Target,
}

/// Arguments of the commands that name a job.
#[derive(Debug, clap::Args)]
pub struct JobIdArgs {
    /// The job id printed by `ftw submit` (see `ftw jobs`).
    #[arg(value_name = "ID")]
    id: String,
    #[command(flatten)]
    target: Target,
}

/// Arguments of `ftw result`.
#[derive(Debug, clap::Args)]
pub struct ResultArgs {
    /// The job id.
    #[arg(value_name = "ID")]
    id: String,
    /// Output directory (created if missing): result.json, best.toml,
    /// best.urdf, convergence.svg, as `ftw design` writes them.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    #[command(flatten)]
    target: Target,
}

/// Arguments of `ftw jobs`.
#[derive(Debug, clap::Args)]
pub struct JobsArgs {
    #[command(flatten)]
    target: Target,
}

fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("cannot start the async runtime")
}

fn status(s: tonic::Status) -> anyhow::Error {
    let code = match s.code() {
        tonic::Code::InvalidArgument => "invalid argument",
        tonic::Code::NotFound => "not found",
        tonic::Code::Unauthenticated => "unauthenticated",
        tonic::Code::FailedPrecondition => "failed precondition",
        tonic::Code::Unavailable => "coordinator unavailable",
        tonic::Code::DataLoss => "data loss",
        tonic::Code::ResourceExhausted => "resource exhausted",
        _ => "error",
    };
    anyhow::anyhow!("{code}: {}", s.message())
}

fn env_path(key: &str) -> Option<PathBuf> {
    std::env::var_os(key)
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
}

/// Runs `ftw coordinator`.
pub fn coordinator(args: &CoordinatorArgs) -> anyhow::Result<()> {
    let tls = match (env_path("FTW_TLS_CERT"), env_path("FTW_TLS_KEY")) {
        (Some(c), Some(k)) => Some((c, k)),
        (None, None) => None,
        _ => anyhow::bail!("FTW_TLS_CERT and FTW_TLS_KEY: set both (PEM files) or neither"),
    };
    let mut config = ftw_farm::CoordinatorConfig::new(args.data.clone());
    config.metrics = args.metrics;
    config.http = args.http;
    config.token = std::env::var("FTW_TOKEN").ok().filter(|t| !t.is_empty());
    config.worker_token = std::env::var("FTW_WORKER_TOKEN")
        .ok()
        .filter(|t| !t.is_empty());
    config.tls = tls;
    config.lease = Duration::from_secs(args.lease_seconds);
    config.max_running_jobs = usize::from(args.max_jobs);
    runtime()?.block_on(async {
        let listener = tokio::net::TcpListener::bind(args.listen)
            .await
            .with_context(|| format!("--listen: cannot bind {}", args.listen))?;
        Ok(ftw_farm::serve(config, listener, ftw_farm::terminate()).await?)
    })
}

fn host_name() -> String {
    std::env::var("HOSTNAME")
        .ok()
        .filter(|h| !h.is_empty())
        .or_else(|| {
            std::fs::read_to_string("/etc/hostname")
                .ok()
                .map(|h| h.trim().to_string())
        })
        .unwrap_or_else(|| format!("worker-{}", std::process::id()))
}

/// Runs `ftw worker`.
pub fn worker(args: &WorkerArgs) -> anyhow::Result<()> {
    let capacity = args.capacity.map_or_else(
        || std::thread::available_parallelism().map_or(1, |n| n.get()),
        |c| c as usize,
    );
    // A worker presents the worker token, never the client one.
    let mut client = args.target.config();
    client.token = std::env::var("FTW_WORKER_TOKEN")
        .ok()
        .filter(|t| !t.is_empty());
    let config = ftw_farm::WorkerConfig {
        client,
        capacity,
        name: args.name.clone().unwrap_or_else(host_name),
    };
    Ok(runtime()?.block_on(ftw_farm::run_worker(config, ftw_farm::terminate()))?)
}

/// Runs `ftw health`: prints `serving` and exits 0 when SERVING, else 1.
pub fn health(args: &HealthArgs) -> anyhow::Result<std::process::ExitCode> {
    let config = args.target.config();
    let healthy = runtime()?.block_on(async {
        match tokio::time::timeout(Duration::from_secs(5), config.healthy()).await {
            Ok(answer) => answer.map_err(anyhow::Error::from),
            Err(_) => Err(anyhow::anyhow!("no answer within 5 s")),
        }
    });
    match healthy {
        Ok(true) => {
            // A closed stdout (`ftw health | true`) changes nothing: the
            // status is the answer.
            let _ = writeln!(std::io::stdout(), "serving");
            Ok(std::process::ExitCode::SUCCESS)
        }
        Ok(false) => {
            eprintln!("not serving: {}", config.coordinator);
            Ok(std::process::ExitCode::from(1))
        }
        Err(e) => {
            eprintln!("unhealthy: {e:#}");
            Ok(std::process::ExitCode::from(1))
        }
    }
}

/// Runs `ftw submit`: prints the job id.
pub fn submit(args: &SubmitArgs) -> anyhow::Result<()> {
    let file = crate::shared::shown(&args.job);
    let text = std::fs::read_to_string(&args.job).with_context(|| format!("cannot read {file}"))?;
    let format = match ftw_spec::Format::detect(&args.job, &text) {
        ftw_spec::Format::Json => proto::SpecFormat::Json,
        _ => proto::SpecFormat::Toml,
    };
    let config = args.target.config();
    let job = runtime()?.block_on(async {
        let mut jobs = config.jobs().await?;
        jobs.submit_job(proto::SubmitJobRequest {
            spec: text,
            format: format as i32,
        })
        .await
        .map(|r| r.into_inner())
        .map_err(|s| status(s).context(file.clone()))
    })?;
    println!("{}", job.id);
    Ok(())
}

use ftw_farm::job_state_name as state_name;

/// Runs `ftw watch`: a progress bar per generation; Ok when the job
/// succeeded, an error when it failed or was cancelled.
pub fn watch(args: &JobIdArgs) -> anyhow::Result<()> {
    let config = args.target.config();
    let job = runtime()?.block_on(async {
        let mut jobs = config.jobs().await?;
        let first = jobs
            .get_job(proto::GetJobRequest {
                id: args.id.clone(),
            })
            .await
            .map_err(status)?
            .into_inner();
        let bar = progress::Progress::new(
            first.max_generations.max(1),
            progress::GENERATIONS,
            "generation",
        );
        let mut stream = jobs
            .watch_job(proto::WatchJobRequest {
                id: args.id.clone(),
            })
            .await
            .map_err(status)?
            .into_inner();
        let mut last = first;
        while let Some(event) = stream.message().await.map_err(status)? {
            match event.event {
                Some(proto::job_event::Event::Generation(g)) => {
                    bar.update(
                        g.generation + 1,
                        &format!(
                            "search best {:.5} (run {:.5}) mean {:.5}",
                            g.best, g.run_best, g.mean
                        ),
                    );
                    bar.suspend(|| {
                        tracing::info!(
                            job = %args.id,
                            generation = g.generation,
                            best = g.best,
                            mean = g.mean,
                            run_best = g.run_best,
                            "generation"
                        )
                    });
                }
                // `Refining` comes with the refinement phase; old
                // coordinators send only it.
                Some(proto::job_event::Event::Refining(_)) => {}
                Some(proto::job_event::Event::Phase(p)) => {
                    // The search's rate so far, for the phase's time.
                    let per_evaluation = jobs
                        .get_job(proto::GetJobRequest {
                            id: args.id.clone(),
                        })
                        .await
                        .ok()
                        .map(|j| j.into_inner())
                        .filter(|j| j.evaluations > 0)
                        .map(|j| {
                            let now = std::time::SystemTime::now()
                                .duration_since(std::time::UNIX_EPOCH)
                                .map_or(0, |d| d.as_secs() as i64);
                            (now - j.created_unix).max(0) as f64 / j.evaluations as f64
                        });
                    let note = crate::progress::phase_note(
                        &p.phase,
                        &p.what,
                        p.search_evaluations,
                        p.bound,
                        per_evaluation,
                    );
                    bar.note(&note);
                    bar.suspend(|| tracing::info!(job = %args.id, %note, "phase"));
                }
                Some(proto::job_event::Event::Finished(j)) => {
                    last = j;
                    break;
                }
                None => {}
            }
        }
        bar.finish();
        anyhow::Ok(last)
    })?;
    let state = state_name(job.state);
    println!("{}", watch_summary(&job));
    match proto::JobState::try_from(job.state) {
        Ok(proto::JobState::Succeeded) => Ok(()),
        Ok(proto::JobState::Failed) => anyhow::bail!("job {} failed: {}", job.id, job.error),
        _ => anyhow::bail!("job {} ended {state}", job.id),
    }
}

/// The line `ftw watch` ends with: the design's verified ratio once the
/// job succeeded (what result.json calls its `ratio`), and the search's
/// best fitness after the generations it ran.
fn watch_summary(job: &proto::Job) -> String {
    let state = state_name(job.state);
    let search = format!(
        "search best {:.6} after {} generations",
        job.best_fitness, job.generations_done
    );
    match job.ratio {
        Some(r) => format!(
            "{} {state}: ratio {r:.6} (verified at {}); {search}",
            job.id, job.verification
        ),
        None => format!("{} {state}: {search}", job.id),
    }
}

/// `ratio` as the jobs table shows it: the verified ratio, or `-` before
/// the job succeeded.
fn ratio_cell(job: &proto::Job) -> String {
    job.ratio.map_or("-".to_string(), |r| format!("{r:.6}"))
}

/// Runs `ftw result`: writes the job's files into DIR.
pub fn result(args: &ResultArgs) -> anyhow::Result<()> {
    let config = args.target.config();
    let result = runtime()?.block_on(async {
        let mut jobs = config.jobs().await?;
        jobs.get_result(proto::GetResultRequest {
            id: args.id.clone(),
        })
        .await
        .map(|r| r.into_inner())
        .map_err(status)
    })?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("--out: cannot create {}", args.out.display()))?;
    // Every file is checked before any is written.
    for f in &result.files {
        if f.name.contains('/') || f.name.contains('\\') || f.name.starts_with('.') {
            anyhow::bail!(
                "the coordinator sent a file with an unsafe name {:?}",
                f.name
            );
        }
        let digest = ftw_farm::sha256_hex(&f.content);
        if !f.sha256.is_empty() && f.sha256 != digest {
            anyhow::bail!(
                "data loss: {} arrived with SHA-256 {digest}, the coordinator stored {}; nothing written",
                f.name,
                f.sha256
            );
        }
    }
    for f in &result.files {
        let path = args.out.join(&f.name);
        std::fs::write(&path, &f.content)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    for f in &result.files {
        println!("{}  {}", f.sha256, f.name);
    }
    println!(
        "{}: {} files in {} (SHA-256 checked)",
        args.id,
        result.files.len(),
        args.out.display()
    );
    Ok(())
}

/// Runs `ftw cancel`.
pub fn cancel(args: &JobIdArgs) -> anyhow::Result<()> {
    let config = args.target.config();
    let job = runtime()?.block_on(async {
        let mut jobs = config.jobs().await?;
        jobs.cancel_job(proto::CancelJobRequest {
            id: args.id.clone(),
        })
        .await
        .map(|r| r.into_inner())
        .map_err(status)
    })?;
    println!("{} {}", job.id, state_name(job.state));
    Ok(())
}

/// Runs `ftw jobs`: one line per job, newest first.
pub fn jobs(args: &JobsArgs) -> anyhow::Result<()> {
    let config = args.target.config();
    let list = runtime()?.block_on(async {
        let mut jobs = config.jobs().await?;
        jobs.list_jobs(proto::ListJobsRequest {})
            .await
            .map(|r| r.into_inner())
            .map_err(status)
    })?;
    // Written, not printed: a reader that goes away (`ftw jobs | head -1`)
    // is a broken pipe, which ends the command quietly (see `main`).
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "{:<10} {:<10} {:>11} {:>11} {:>10} {:>11}  name",
        "id", "state", "generations", "search best", "ratio", "evaluations"
    )?;
    for j in list.jobs {
        writeln!(
            out,
            "{:<10} {:<10} {:>5}/{:<5} {:>11.6} {:>10} {:>11}  {}",
            j.id,
            state_name(j.state),
            j.generations_done,
            j.max_generations,
            j.best_fitness,
            ratio_cell(&j),
            j.evaluations,
            j.name
        )?;
    }
    Ok(())
}
