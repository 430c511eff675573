//! `ftw design JOB.toml --out DIR`: the embedded designer (DESIGN.md section 5):
//! the whole GA in this process, fitness by rayon.
//!
//! An adapter of the designer's run ([`Designer::run`]): the progress bar
//! and state.json ([`RunDir`]) are its observer, a counting rayon evaluator
//! its evaluator. Writes `DIR/result.json` (deterministic: a function of
//! the job file only), `DIR/best.toml` (a robot file for `ftw evaluate`),
//! `DIR/best.urdf` (the arm with its limits, for robotics tools),
//! `DIR/convergence.svg` and `DIR/run.json` (timings and threads:
//! everything that is not reproducible).

use crate::progress;
use crate::shared::{shown, with_threads, write};
use anyhow::Context;
use ftw_designer::{
    DesignResult, Designer, Fidelity, FidelityPlan, GenerationState, GenerationStats, Observer,
    Phase, RayonEvaluator, Tallied,
};
use ftw_report::RunDir;
use ftw_spec::DesignJob;
use serde::Serialize;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `ftw design`.
#[derive(Debug, clap::Args)]
pub struct DesignArgs {
    /// The job file (TOML, or JSON by extension or content).
    #[arg(value_name = "JOB.toml", required_unless_present = "resume")]
    job: Option<PathBuf>,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR", required_unless_present = "resume")]
    out: Option<PathBuf>,
    /// Continue the interrupted run in DIR from its last finished generation
    /// (DIR/state.json, with the job copied to DIR at the start); the result
    /// equals that of an uninterrupted run.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["job", "out"])]
    resume: Option<PathBuf>,
    /// Worker threads (default: one per core). The result does not depend on it.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    threads: Option<u16>,
    /// Run the job once per seed (`1..5`, both ends included, or `1,4,9`;
    /// at most 100), each into DIR/seed-S with the job's `seed` set to S, and
    /// report the best, the median and the worst verified ratio with their
    /// designs (DIR/seeds.json): what a search gives, not one lucky seed.
    #[arg(long, value_name = "SEEDS", value_parser = crate::seed_list::parse_seeds, conflicts_with = "resume")]
    seeds: Option<crate::seed_list::SeedList>,
    /// Write into DIR even when it holds another job's result (without it,
    /// such a directory is refused; a rerun of the same job is allowed).
    #[arg(long, conflicts_with = "resume")]
    force: bool,
}

/// `run.json`: what varies between runs.
#[derive(Serialize)]
struct RunFile {
    ftw_version: &'static str,
    job: String,
    threads: usize,
    /// Wall time of the GA and the refinement (writing the outputs excluded).
    seconds: f64,
    /// Distinct chromosomes evaluated at the job's fidelity.
    evaluations: usize,
    evaluations_per_second: f64,
    /// Distinct chromosomes evaluated at the screening fidelity (the
    /// schedule's generations, successive halving's screen).
    screening_evaluations: usize,
    /// Distinct chromosomes evaluated at the verification fidelity (the
    /// re-ranking; the verification of the result is not included).
    verification_evaluations: usize,
    /// Wall time inside the estimator's batches (the parallel evaluation)
    /// at all three fidelities.
    estimator_seconds: f64,
    /// `1 - estimator_seconds / seconds`: selection, crossover, mutation,
    /// repair, the cache, saving state.json and the progress display.
    outside_estimator_share: f64,
}

/// What `ftw design` makes of a design run's reports: the progress bar and
/// the log, and state.json after every generation.
struct Watcher<'a> {
    bar: progress::Progress,
    run_dir: &'a RunDir,
    evaluator: &'a Tallied<RayonEvaluator>,
    start: Instant,
    pose: bool,
    /// The phase of the generations: `screening` or `search`.
    generations: &'static str,
    /// The whole job's time left.
    clock: ftw_report::JobClock,
}

impl Observer for Watcher<'_> {
    fn generation(&mut self, state: &GenerationState) -> ControlFlow<()> {
        let s = state.history.last().copied().unwrap_or(GenerationStats {
            generation: state.generation,
            best: 0.0,
            mean: 0.0,
        });
        let evals = self.evaluator.evaluations(Fidelity::Search);
        let rate = evals as f64 / self.start.elapsed().as_secs_f64().max(1e-9);
        let now = Instant::now();
        // Time per evaluation at the search's fidelity, which the phases
        // after it are counted in.
        let seconds = self.evaluator.seconds(Fidelity::Search);
        self.clock.generation(state, evals as u64, seconds, now);
        let eta = progress::eta_text(self.clock.eta(now));
        self.bar.update(
            state.generation + 1,
            &format!(
                "{} best {} (run {}) mean {} | {rate:.1} eval/s{eta}",
                self.generations,
                ftw_report::percent(s.best),
                ftw_report::percent(state.best.fitness),
                ftw_report::percent(s.mean)
            ),
        );
        self.bar.suspend(|| {
            tracing::info!(
                generation = state.generation,
                best = s.best,
                mean = s.mean,
                run_best = state.best.fitness,
                evaluations = evals,
                "generation done"
            )
        });
        // Every finished generation is persisted before the next starts.
        if let Err(e) = self.run_dir.save_state(state) {
            tracing::warn!(error = %e, "generation state not saved");
        }
        ControlFlow::Continue(())
    }

    fn phase(&mut self, phase: Phase) {
        let now = Instant::now();
        self.clock.phase(phase, now);
        let eta = progress::eta_text(self.clock.eta(now));
        let Some(n) = ftw_report::phase_note(phase, self.pose) else {
            self.generations = phase.name();
            return;
        };
        let note = progress::phase_note(
            n.phase,
            &n.what,
            n.search_evaluations,
            n.bound,
            self.evaluator.seconds_per_search_evaluation(),
        ) + &eta;
        if let Phase::Verification { .. } = phase {
            // After the bar: the last phase is a line of its own.
            self.bar.finish();
            eprintln!("{note}");
        } else {
            self.bar.note(&note);
        }
        self.bar.suspend(|| tracing::info!(%note, "phase"));
    }
}

impl DesignArgs {
    /// The job file, the output directory and the seeds (`--seeds`), when
    /// given.
    pub(crate) fn seeds(&self) -> Option<(&std::path::Path, &std::path::Path, &[u64])> {
        Some((
            self.job.as_deref()?,
            self.out.as_deref()?,
            self.seeds.as_ref()?.0.as_slice(),
        ))
    }

    /// The same run of `job` into `out`, one seed's (`--seeds`).
    pub(crate) fn one_seed(&self, job: PathBuf, out: PathBuf) -> DesignArgs {
        DesignArgs {
            job: Some(job),
            out: Some(out),
            resume: None,
            threads: self.threads,
            seeds: None,
            force: self.force,
        }
    }
}

/// Runs `ftw design`.
pub fn run(args: &DesignArgs) -> anyhow::Result<()> {
    let opened = match &args.resume {
        Some(dir) => Some(RunDir::open(dir).context("--resume")?),
        None => None,
    };
    let job_path = match &opened {
        Some(d) => d.job_file().to_path_buf(),
        None => args
            .job
            .clone()
            .expect("clap requires JOB without --resume"),
    };
    let job = ftw_spec::load_job(&job_path)?;
    let file = shown(&job_path);
    tracing::info!(
        job = %file,
        task = %job.space.task(),
        joints = job.space.joints(),
        free_genes = job.space.free_count(),
        seed = job.seed,
        "loaded job"
    );
    // Seeding from self-motion manifolds (DESIGN.md section 4); spaces the
    // seeder does not support (planar DOR >= 2, spatial pose) get uniform
    // samples inside the seeder.
    let mut designer = Designer::new(job.space.clone(), job.ga, job.seed)
        .with_context(|| file.clone())?
        .with_seeder(Box::new(ftw_designer::ManifoldSeeder));
    // Generations finished before this run (a resumed one).
    let mut done_before = 0;
    let run_dir = match opened {
        Some(d) => {
            let state = d.load_state().context("--resume")?;
            tracing::info!(generation = state.generation, "resuming");
            done_before = state.generation + 1;
            designer = designer.resume(state).context("--resume")?;
            d
        }
        None => {
            let out = args
                .out
                .as_deref()
                .expect("clap requires --out without --resume");
            let text = std::fs::read_to_string(&job_path)
                .with_context(|| format!("cannot read {file}"))?;
            if !args.force {
                RunDir::check_free(out, &text).context("--out")?;
            }
            RunDir::start(out, &text, ftw_spec::Format::detect(&job_path, &text))
                .context("--out")?
        }
    };
    let plan = FidelityPlan::new(job.estimator, job.space.task());
    let evaluator = Tallied::new(RayonEvaluator::new(job.space.clone(), job.estimator), plan);
    let start = Instant::now();
    let mut watcher = Watcher {
        bar: progress::Progress::new(
            job.ga.max_generations as u64,
            progress::GENERATIONS,
            "generation",
        ),
        run_dir: &run_dir,
        evaluator: &evaluator,
        start,
        pose: job.space.task().has_orientation(),
        generations: "search",
        clock: ftw_report::JobClock::new(
            &job.ga,
            job.space.free_count(),
            done_before,
            Instant::now(),
        ),
    };
    let (result, threads) = with_threads(args.threads, || {
        let result = designer.run(&evaluator, &mut watcher);
        (result, rayon::current_num_threads())
    })?;
    watcher.bar.finish();
    let seconds = start.elapsed().as_secs_f64();
    let evaluations = evaluator.evaluations(Fidelity::Search);
    let estimator_seconds = [
        Fidelity::Search,
        Fidelity::Screening,
        Fidelity::Verification,
    ]
    .iter()
    .map(|&f| evaluator.seconds(f))
    .sum::<f64>();
    tracing::info!(
        seconds,
        evaluations,
        best = result.best.fitness,
        stop = ?result.stop,
        "design done"
    );
    let out = run_dir.dir();
    let summary = write_outputs(out, &job, &file, &result)?;
    let run = RunFile {
        ftw_version: env!("CARGO_PKG_VERSION"),
        job: file,
        threads,
        seconds,
        evaluations,
        evaluations_per_second: evaluations as f64 / seconds.max(1e-9),
        screening_evaluations: evaluator.evaluations(Fidelity::Screening),
        verification_evaluations: evaluator.evaluations(Fidelity::Verification),
        estimator_seconds,
        outside_estimator_share: 1.0 - estimator_seconds / seconds.max(1e-9),
    };
    write(
        &out.join("run.json"),
        serde_json::to_string_pretty(&run)? + "\n",
    )?;
    println!("{summary}");
    Ok(())
}

/// The one line `ftw design` ends with: where the files are, the design's
/// ratio at the verification fidelity (result.json `ratio`, measured at
/// its `[estimator]`) and what the search saw (`search.ratio`, at the job's
/// own fidelity).
fn summary_line(out: &Path, job: &DesignJob, files: &ftw_report::DesignFiles) -> String {
    let pose = job.space.task().has_orientation();
    format!(
        "wrote {}: ratio {} (verified at {}); the search saw {} at {}",
        out.display(),
        ftw_report::percent(files.ratio),
        ftw_report::fidelity_text(&files.verification, pose),
        ftw_report::percent(files.search_ratio),
        ftw_report::fidelity_text(&job.estimator, pose)
    )
}

/// Writes the result files; returns the [`summary_line`].
fn write_outputs(
    out: &Path,
    job: &DesignJob,
    file: &str,
    result: &DesignResult,
) -> anyhow::Result<String> {
    let files = ftw_report::render_design(job, result, &mut ftw_report::InProcess)
        .with_context(|| file.to_string())?;
    files
        .write_to(out)
        .with_context(|| format!("cannot write the results into {}", out.display()))?;
    tracing::info!(
        ratio = files.ratio,
        verification = %ftw_report::fidelity_text(&files.verification, job.space.task().has_orientation()),
        search_ratio = files.search_ratio,
        "design done"
    );
    Ok(summary_line(out, job, &files))
}
