//! `ftw design JOB.toml --out DIR`: the embedded designer (DESIGN.md section 5):
//! the whole GA in this process, fitness by rayon.
//!
//! Writes `DIR/result.json` (deterministic: a function of the job file only),
//! `DIR/best.toml` (a robot file for `ftw evaluate`), `DIR/best.urdf` (the
//! arm with its limits, for robotics tools), `DIR/convergence.svg`
//! and `DIR/run.json` (timings and threads: everything that is not
//! reproducible).

use crate::progress;
use crate::shared::{shown, with_threads, write};
use anyhow::Context;
use ftw_designer::{
    Chromosome, DesignResult, Designer, Evaluation, Evaluator, GenerationStats, Phase,
    RayonEvaluator,
};
use ftw_spec::DesignJob;
use ftw_workspace::EstimatorSettings;
use serde::Serialize;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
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
}

/// An evaluator that counts the chromosomes it evaluates and the wall time
/// spent inside the estimator (for run.json: the rest of a run is the GA's
/// own cost).
struct Counting<'a> {
    inner: &'a RayonEvaluator,
    count: AtomicUsize,
    nanos: AtomicU64,
}

impl<'a> Counting<'a> {
    fn new(inner: &'a RayonEvaluator) -> Counting<'a> {
        Counting {
            inner,
            count: AtomicUsize::new(0),
            nanos: AtomicU64::new(0),
        }
    }

    fn seconds(&self) -> f64 {
        self.nanos.load(Ordering::Relaxed) as f64 * 1e-9
    }
}

impl Evaluator for Counting<'_> {
    fn settings(&self) -> EstimatorSettings {
        self.inner.settings()
    }

    fn evaluate_at(&self, settings: &EstimatorSettings, batch: &[Chromosome]) -> Vec<Evaluation> {
        let t = Instant::now();
        let out = self.inner.evaluate_at(settings, batch);
        let nanos = u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.nanos.fetch_add(nanos, Ordering::Relaxed);
        self.count.fetch_add(batch.len(), Ordering::Relaxed);
        out
    }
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

/// The job's copy in the output directory (the original extension kept).
fn job_copy(dir: &Path, original: &Path) -> PathBuf {
    let ext = original
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("toml");
    dir.join(format!("job.{ext}"))
}

/// The job copy found in a run directory, for `--resume`.
fn find_job_copy(dir: &Path) -> anyhow::Result<PathBuf> {
    ["job.toml", "job.json"]
        .iter()
        .map(|n| dir.join(n))
        .find(|p| p.is_file())
        .with_context(|| {
            format!(
                "--resume: {} has no job.toml or job.json (not a ftw design output directory)",
                dir.display()
            )
        })
}

/// Writes `text` to `path` through a temporary file and a rename, so a kill
/// never leaves a half-written file.
fn write_atomically(path: &Path, text: &str) -> anyhow::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}

/// Runs `ftw design`.
pub fn run(args: &DesignArgs) -> anyhow::Result<()> {
    let (job_path, out, resume) = match &args.resume {
        Some(dir) => (find_job_copy(dir)?, dir.clone(), true),
        None => (
            args.job
                .clone()
                .expect("clap requires JOB without --resume"),
            args.out
                .clone()
                .expect("clap requires --out without --resume"),
            false,
        ),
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
    std::fs::create_dir_all(&out)
        .with_context(|| format!("--out: cannot create {}", out.display()))?;
    // Seeding from self-motion manifolds (DESIGN.md section 4); spaces the
    // seeder does not support (planar DOR >= 2, spatial pose) get uniform
    // samples inside the seeder.
    let mut designer = Designer::new(job.space.clone(), job.ga, job.seed)
        .with_context(|| file.clone())?
        .with_seeder(Box::new(ftw_designer::ManifoldSeeder));
    let state_path = out.join("state.json");
    if resume {
        let text = std::fs::read_to_string(&state_path).with_context(|| {
            format!(
                "--resume: cannot read {} (no generation finished yet?)",
                state_path.display()
            )
        })?;
        let state: ftw_designer::GenerationState =
            serde_json::from_str(&text).with_context(|| {
                format!(
                    "--resume: {} is not a generation state",
                    state_path.display()
                )
            })?;
        tracing::info!(generation = state.generation, "resuming");
        designer = designer.resume(state).context("--resume")?;
    } else {
        let copy = job_copy(&out, &job_path);
        let bytes = std::fs::read(&job_path).with_context(|| format!("cannot read {file}"))?;
        std::fs::write(&copy, bytes).with_context(|| format!("cannot write {}", copy.display()))?;
        let _ = std::fs::remove_file(&state_path);
    }
    let rayon_eval = RayonEvaluator::new(job.space.clone(), job.estimator);
    let evaluator = Counting::new(&rayon_eval);
    // The schedule's first generations and successive halving's screen, at
    // the screening fidelity.
    let rayon_screener = RayonEvaluator::new(
        job.space.clone(),
        ftw_designer::screening_settings(&job.estimator),
    );
    let screener = Counting::new(&rayon_screener);
    let screening = job.ga.screening_generations as u64;
    // The re-ranking's evaluator, at the verification fidelity.
    let rayon_verifier = RayonEvaluator::new(
        job.space.clone(),
        ftw_designer::verification_settings(&job.estimator, job.space.task().is_planar()),
    );
    let verifier = Counting::new(&rayon_verifier);
    let generations = job.ga.max_generations as u64;
    let bar = progress::Progress::new(generations, progress::GENERATIONS, "generation");
    let start = Instant::now();
    let pose = job.space.task().has_orientation();
    let fine_text = ftw_report::fidelity_text(&verifier.settings(), pose);
    // The search's measured wall time per evaluation, for the phases' times.
    let per_evaluation = || {
        let n = evaluator.count.load(Ordering::Relaxed);
        (n > 0).then(|| evaluator.nanos.load(Ordering::Relaxed) as f64 * 1e-9 / n as f64)
    };
    let line = |n: ftw_report::PhaseNote| {
        progress::phase_note(
            n.phase,
            &n.what,
            n.search_evaluations,
            n.bound,
            per_evaluation(),
        )
    };
    let mut on_phase = |phase: Phase| {
        let note = line(ftw_report::phase_note(phase, &fine_text));
        bar.note(&note);
        bar.suspend(|| tracing::info!(%note, "phase"));
    };
    let (result, threads) = with_threads(args.threads, || {
        let result = designer.run_verified(
            &evaluator,
            &verifier,
            Some(&screener),
            |state| {
                let s = state.history.last().copied().unwrap_or(GenerationStats {
                    generation: state.generation,
                    best: 0.0,
                    mean: 0.0,
                });
                let evals = evaluator.count.load(Ordering::Relaxed);
                let rate = evals as f64 / start.elapsed().as_secs_f64().max(1e-9);
                bar.update(
                    state.generation + 1,
                    &format!(
                        "{} best {:.5} (run {:.5}) mean {:.5} | {rate:.1} eval/s",
                        if state.generation < screening {
                            "screening"
                        } else {
                            "search"
                        },
                        s.best,
                        state.best.fitness,
                        s.mean
                    ),
                );
                bar.suspend(|| {
                    tracing::info!(
                        generation = state.generation,
                        best = s.best,
                        mean = s.mean,
                        run_best = state.best.fitness,
                        evaluations = evals,
                        "generation done"
                    )
                });
                // Every finished generation is persisted before the next starts
                // (serde_json writes each f64 in its shortest exact form).
                match serde_json::to_string(state) {
                    Ok(text) => {
                        if let Err(e) = write_atomically(&state_path, &text) {
                            tracing::warn!(error = %e, "generation state not saved");
                        }
                    }
                    Err(e) => tracing::warn!(error = %e, "generation state not serialised"),
                }
                ControlFlow::Continue(())
            },
            &mut on_phase,
        );
        (result, rayon::current_num_threads())
    })?;
    let note = line(ftw_report::verification_note(&fine_text));
    bar.finish();
    // After the bar: the last phase is a line of its own.
    eprintln!("{note}");
    tracing::info!(%note, "phase");
    let seconds = start.elapsed().as_secs_f64();
    let evaluations = evaluator.count.load(Ordering::Relaxed);
    let estimator_seconds = evaluator.seconds() + screener.seconds() + verifier.seconds();
    tracing::info!(
        seconds,
        evaluations,
        best = result.best.fitness,
        stop = ?result.stop,
        "design done"
    );
    let summary = write_outputs(&out, &job, &file, &result)?;
    let run = RunFile {
        ftw_version: env!("CARGO_PKG_VERSION"),
        job: file,
        threads,
        seconds,
        evaluations,
        evaluations_per_second: evaluations as f64 / seconds.max(1e-9),
        screening_evaluations: screener.count.load(Ordering::Relaxed),
        verification_evaluations: verifier.count.load(Ordering::Relaxed),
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
        "wrote {}: ratio {:.6} (verified at {}); the search saw {:.6} at {}",
        out.display(),
        files.ratio,
        ftw_report::fidelity_text(&files.verification, pose),
        files.search_ratio,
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
    let files = ftw_report::render_design(
        job,
        result,
        &mut |robot, settings| {
            ftw_designer::evaluate_robot(robot, settings).map_err(|e| e.to_string())
        },
        &mut |robot, settings| {
            ftw_workspace::workspace_map(robot, settings).map_err(|e| e.to_string())
        },
    )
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
