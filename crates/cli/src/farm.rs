//! The farm commands: `ftw coordinator`, `ftw worker`, `ftw health` and the
//! clients `ftw submit | watch | result | cancel | jobs` (DESIGN.md
//! section 5). The work is in `ftw-farm`; this file parses arguments,
//! prints, and maps job outcomes to exit statuses.

use crate::progress;
use anyhow::Context;
use ftw_farm::{printable, ClientConfig, ClientError, FarmClient, JobEvent, JobState, JobStatus};
use std::io::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// `--coordinator URL` (else `FTW_COORDINATOR`, else http://127.0.0.1:50051).
#[derive(Debug, clap::Args)]
pub struct Target {
    /// The coordinator, http://HOST:PORT or https://HOST:PORT (env
    /// FTW_COORDINATOR; default http://127.0.0.1:50051), or several separated
    /// by commas (coordinators sharing one PostgreSQL database: the first that
    /// answers, the leader, is used; a worker tries them again in turn when it
    /// reconnects). The token and the CA certificate come from the
    /// environment (below).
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
    /// Data directory of the job store in SQLite (the default store);
    /// created if missing. Either this or --store.
    #[arg(
        long,
        value_name = "DIR",
        required_unless_present = "store",
        conflicts_with = "store"
    )]
    data: Option<PathBuf>,
    /// The job store in a PostgreSQL database instead of SQLite:
    /// postgres://USER[:PASSWORD]@HOST[:PORT]/DATABASE (its tables are made
    /// where it has none). While the database cannot be reached the jobs
    /// pause, and go on when it is back. Either this or --data.
    /// Several coordinators may share one database: one leads (a lease
    /// row in the database, renewed, with a fencing token checked by every
    /// write), the others stand by without listening, and one of them takes
    /// over, resuming every job from its last stored generation, when the
    /// leader's lease runs out (--lead-seconds).
    #[arg(long, value_name = "URL")]
    store: Option<String>,
    /// With --store: a leader's lease not renewed for this many seconds
    /// (it is renewed every third of it) is taken over by a standby.
    #[arg(long, value_name = "SECONDS", default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..=600))]
    lead_seconds: u64,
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
    /// Submit the job once per seed (`1..5`, both ends, or `1,4,9`; at
    /// most 100), each with its `seed` set, and print one id a line in
    /// that order; the jobs share the workers. `ftw result ID... --out DIR`
    /// then ranks them as `ftw design --seeds` does.
    #[arg(long, value_name = "SEEDS", value_parser = crate::seed_list::parse_seeds)]
    seeds: Option<crate::seed_list::SeedList>,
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
    /// The job id; several (the jobs of `ftw submit --seeds`, each of
    /// another seed): each job's files in DIR/seed-S and DIR/seeds.json with
    /// the best, the median and the worst verified ratio, as `ftw design
    /// --seeds` writes them.
    #[arg(value_name = "ID", required = true, num_args = 1..)]
    ids: Vec<String>,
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

/// A failed farm call as `ftw` prints it: the coordinator's answer after
/// the name of its status, the client's own errors as they are.
fn failed(e: ClientError) -> anyhow::Error {
    let words = match e.code() {
        _ if !matches!(e, ClientError::Status(_)) => return e.into(),
        "INVALID_ARGUMENT" => "invalid argument",
        "NOT_FOUND" => "not found",
        "UNAUTHENTICATED" => "unauthenticated",
        "FAILED_PRECONDITION" => "failed precondition",
        "UNAVAILABLE" => "coordinator unavailable",
        "DATA_LOSS" => "data loss",
        "RESOURCE_EXHAUSTED" => "resource exhausted",
        _ => "error",
    };
    anyhow::anyhow!("{words}: {}", e.message())
}

/// The client of `--coordinator`, connected.
async fn connect(target: &Target) -> anyhow::Result<FarmClient> {
    Ok(FarmClient::connect(target.config()).await?)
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
    let storage = match (&args.data, &args.store) {
        (Some(dir), None) => ftw_farm::Storage::Sqlite(dir.clone()),
        // The URL is not repeated in the error: it may hold a password.
        (None, Some(url)) => {
            ftw_farm::Storage::postgres(url).map_err(|e| anyhow::anyhow!("--store: {e}"))?
        }
        _ => anyhow::bail!("give --data DIR or --store URL, not both"),
    };
    let mut config = ftw_farm::CoordinatorConfig::with_storage(storage);
    config.metrics = args.metrics;
    config.http = args.http;
    config.token = std::env::var("FTW_TOKEN").ok().filter(|t| !t.is_empty());
    config.worker_token = std::env::var("FTW_WORKER_TOKEN")
        .ok()
        .filter(|t| !t.is_empty());
    if let Some(path) = std::env::var_os("FTW_WORKER_CREDENTIALS").filter(|p| !p.is_empty()) {
        let text = std::fs::read_to_string(&path).map_err(|e| {
            anyhow::anyhow!(
                "FTW_WORKER_CREDENTIALS: cannot read {}: {e}",
                std::path::Path::new(&path).display()
            )
        })?;
        config.worker_credentials = ftw_farm::read_credentials(&text, ftw_farm::MIN_TOKEN_CHARS)
            .map_err(anyhow::Error::msg)?;
    }
    config.tls = tls;
    config.lease = Duration::from_secs(args.lease_seconds);
    config.max_running_jobs = usize::from(args.max_jobs);
    if let Some(url) = &args.store {
        // Before listening: a standby serves nothing until it leads.
        let holder = format!("{} pid {}", host_name(), std::process::id());
        config.lead = Some(ftw_farm::take_lead(
            url,
            &holder,
            Duration::from_secs(args.lead_seconds),
        )?);
    }
    let lead = config.lead.clone();
    runtime()?.block_on(async {
        let listener = tokio::net::TcpListener::bind(args.listen)
            .await
            .with_context(|| format!("--listen: cannot bind {}", args.listen))?;
        Ok::<_, anyhow::Error>(ftw_farm::serve(config, listener, ftw_farm::terminate()).await?)
    })?;
    // Stopped by SIGTERM: a standby takes over now rather than when the
    // lease runs out.
    if let Some(lead) = lead {
        if let Err(e) = lead.release() {
            tracing::warn!(error = %e, "the lead was not given up; a standby takes it when the lease runs out");
        }
    }
    Ok(())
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

/// Runs `ftw submit`: prints the job id (with `--seeds`, one a line, in
/// the seeds' order).
pub fn submit(args: &SubmitArgs) -> anyhow::Result<()> {
    let file = crate::shared::shown(&args.job);
    let text = std::fs::read_to_string(&args.job).with_context(|| format!("cannot read {file}"))?;
    let format = ftw_spec::Format::detect(&args.job, &text);
    let texts: Vec<(Option<u64>, String)> = match &args.seeds {
        None => vec![(None, text)],
        Some(seeds) => seeds
            .0
            .iter()
            .map(|&seed| Ok((Some(seed), crate::seeds::with_seed(&text, format, seed)?)))
            .collect::<anyhow::Result<_>>()
            .with_context(|| format!("--seeds: {file}"))?,
    };
    runtime()?.block_on(async {
        let client = connect(&args.target).await?;
        for (seed, text) in &texts {
            let what = match seed {
                Some(s) => format!("{file} with seed {s}"),
                None => file.clone(),
            };
            let job = client
                .submit(text, format)
                .await
                .map_err(|e| failed(e).context(what.clone()))?;
            println!("{}", printable(&job.id));
            if let Some(s) = seed {
                eprintln!("seed {s}: {}", printable(&job.id));
            }
        }
        anyhow::Ok(())
    })
}

/// Runs `ftw watch`: a progress bar per generation; Ok when the job
/// succeeded, an error when it failed or was cancelled.
pub fn watch(args: &JobIdArgs) -> anyhow::Result<()> {
    let job = runtime()?.block_on(async {
        let client = connect(&args.target).await?;
        let first = client.job(&args.id).await.map_err(failed)?;
        let bar = progress::Progress::new(
            first.max_generations.max(1),
            progress::GENERATIONS,
            "generation",
        );
        let mut events = client.watch(&args.id).await.map_err(failed)?;
        let mut last = first;
        while let Some(event) = events.next().await.map_err(failed)? {
            match event {
                JobEvent::Generation {
                    generation,
                    best,
                    mean,
                    run_best,
                    time_left,
                    ..
                } => {
                    // Replayed history has no time left: none is shown.
                    bar.update(
                        generation + 1,
                        &format!(
                            "search best {} (run {}) mean {}{}",
                            ftw_report::percent(best),
                            ftw_report::percent(run_best),
                            ftw_report::percent(mean),
                            progress::eta_text(time_left)
                        ),
                    );
                    bar.suspend(|| {
                        tracing::info!(
                            job = %printable(&args.id),
                            generation,
                            best,
                            mean,
                            run_best,
                            "generation"
                        )
                    });
                }
                JobEvent::Phase {
                    phase,
                    what,
                    search_evaluations,
                    bound,
                    time_left,
                } => {
                    // The search's rate so far, for the phase's time.
                    let per_evaluation = client
                        .job(&args.id)
                        .await
                        .ok()
                        .filter(|j| j.evaluations > 0)
                        .map(|j| {
                            let now = std::time::SystemTime::now()
                                .duration_since(std::time::UNIX_EPOCH)
                                .map_or(0, |d| d.as_secs() as i64);
                            (now - j.created_unix).max(0) as f64 / j.evaluations as f64
                        });
                    let note = crate::progress::phase_note(
                        &phase,
                        &what,
                        search_evaluations,
                        bound,
                        per_evaluation,
                    ) + &progress::eta_text(time_left);
                    let note = printable(&note);
                    bar.note(&note);
                    bar.suspend(|| tracing::info!(job = %printable(&args.id), %note, "phase"));
                }
                JobEvent::Finished(j) => {
                    last = j;
                    break;
                }
                // `Refining` comes with the refinement phase; old
                // coordinators send only it.
                JobEvent::Refining(_) | JobEvent::Unknown => {}
            }
        }
        bar.finish();
        anyhow::Ok(last)
    })?;
    println!("{}", printable(&watch_summary(&job)));
    let id = printable(&job.id);
    match job.state {
        Some(JobState::Succeeded) => Ok(()),
        Some(JobState::Failed) => anyhow::bail!("job {id} failed: {}", printable(&job.error)),
        _ => anyhow::bail!("job {id} ended {}", job.state_name()),
    }
}

/// The line `ftw watch` ends with: the design's verified ratio once the
/// job succeeded (what result.json calls its `ratio`), and the search's
/// best fitness after the generations it ran.
fn watch_summary(job: &JobStatus) -> String {
    let state = job.state_name();
    let search = format!(
        "search best {} after {} generations",
        ftw_report::percent(job.best_fitness),
        job.generations_done
    );
    match job.ratio {
        Some(r) => format!(
            "{} {state}: ratio {} (verified at {}); {search}",
            job.id,
            ftw_report::percent(r),
            job.verification
        ),
        None => format!("{} {state}: {search}", job.id),
    }
}

/// `ratio` as the jobs table shows it: the verified ratio, or `-` before
/// the job succeeded.
fn ratio_cell(job: &JobStatus) -> String {
    job.ratio.map_or("-".to_string(), ftw_report::percent)
}

/// Runs `ftw result`: writes the job's files into DIR, once every one of
/// them arrived with its name and SHA-256 checked; with several jobs, each
/// into DIR/seed-S and their ranking into DIR/seeds.json.
pub fn result(args: &ResultArgs) -> anyhow::Result<()> {
    let runs = runtime()?.block_on(async {
        let client = connect(&args.target).await?;
        if let [id] = &args.ids[..] {
            let n = fetch_into(&client, id, &args.out).await?;
            println!(
                "{}: {n} files in {} (SHA-256 checked)",
                printable(id),
                args.out.display()
            );
            return anyhow::Ok(None);
        }
        let mut runs: Vec<crate::seeds::SeedRun> = Vec::with_capacity(args.ids.len());
        let mut by_seed: std::collections::BTreeMap<u64, &str> = Default::default();
        for id in &args.ids {
            let seed = client.job(id).await.map_err(failed)?.seed;
            if let Some(other) = by_seed.insert(seed, id) {
                anyhow::bail!(
                    "jobs {} and {} have the same seed {seed}: one directory a seed",
                    printable(other),
                    printable(id)
                );
            }
            let dir = args.out.join(format!("seed-{seed}"));
            fetch_into(&client, id, &dir).await?;
            runs.push(crate::seeds::read_run(seed, &dir)?);
        }
        Ok(Some(runs))
    })?;
    let Some(runs) = runs else {
        return Ok(());
    };
    let ids: Vec<String> = args.ids.iter().map(|i| printable(i).into_owned()).collect();
    crate::seeds::summarise(&format!("farm jobs {}", ids.join(" ")), &args.out, &runs)
}

/// Fetches job `id`'s files into `out` (created if missing), each checked
/// against its SHA-256 before anything is written, and prints each digest;
/// returns how many there are.
async fn fetch_into(client: &FarmClient, id: &str, out: &Path) -> anyhow::Result<usize> {
    let result = client.fetch_result(id).await.map_err(|e| match e {
        ClientError::DigestMismatch { .. } => anyhow::anyhow!("data loss: {e}; nothing written"),
        e => failed(e),
    })?;
    std::fs::create_dir_all(out)
        .with_context(|| format!("--out: cannot create {}", out.display()))?;
    for f in &result.files {
        let path = out.join(&f.name);
        std::fs::write(&path, &f.content)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    for f in &result.files {
        println!("{}  {}", f.sha256, printable(&f.name));
    }
    Ok(result.files.len())
}

/// Runs `ftw cancel`.
pub fn cancel(args: &JobIdArgs) -> anyhow::Result<()> {
    let job = runtime()?.block_on(async {
        let client = connect(&args.target).await?;
        client.cancel(&args.id).await.map_err(failed)
    })?;
    println!("{} {}", printable(&job.id), job.state_name());
    Ok(())
}

/// Runs `ftw delete`.
pub fn delete(args: &JobIdArgs) -> anyhow::Result<()> {
    let job = runtime()?.block_on(async {
        let client = connect(&args.target).await?;
        client.delete(&args.id).await.map_err(failed)
    })?;
    println!("{} deleted ({})", printable(&job.id), job.state_name());
    Ok(())
}

/// Runs `ftw jobs`: one line per job, newest first, printed a page of
/// `ListJobs` at a time; ids and names with their control characters
/// replaced (a name's escape sequences must not reach the terminal).
pub fn jobs(args: &JobsArgs) -> anyhow::Result<()> {
    let runtime = runtime()?;
    let client = runtime.block_on(connect(&args.target))?;
    // Written, not printed: a reader that goes away (`ftw jobs | head -1`)
    // is a broken pipe, which ends the command quietly (see `main`).
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "{:<10} {:<10} {:>11} {:>11} {:>10} {:>11}  name",
        "id", "state", "generations", "search best", "ratio", "evaluations"
    )?;
    let mut token = String::new();
    loop {
        let (page, next) = runtime
            .block_on(client.jobs_page(0, &token))
            .map_err(failed)?;
        for j in page {
            writeln!(
                out,
                "{:<10} {:<10} {:>5}/{:<5} {:>11} {:>10} {:>11}  {}",
                printable(&j.id),
                j.state_name(),
                j.generations_done,
                j.max_generations,
                ftw_report::percent(j.best_fitness),
                ratio_cell(&j),
                j.evaluations,
                printable(&j.name)
            )?;
        }
        // A token that does not move on would page for ever.
        if next.is_empty() || next == token {
            return Ok(());
        }
        token = next;
    }
}
