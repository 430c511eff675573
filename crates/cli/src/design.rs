//! `ftw design JOB.toml --out DIR`: the embedded designer (DESIGN.md section 5):
//! the whole GA in this process, fitness by rayon.
//!
//! Writes `DIR/result.json` (deterministic: a function of the job file only),
//! `DIR/best.toml` (a robot file for `ftw evaluate`), `DIR/convergence.svg`
//! and `DIR/run.json` (timings and threads: everything that is not
//! reproducible).

use crate::{shown, with_threads};
use anyhow::Context;
use ftw_designer::{
    Chromosome, DesignResult, Designer, Evaluation, Evaluator, GenerationStats, RayonEvaluator,
    StopReason,
};
use ftw_spec::{DesignJob, GaEntry, RobotFile};
use ftw_workspace::EstimatorSettings;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use plotters::prelude::*;
use serde::Serialize;
use std::io::IsTerminal;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Arguments of `ftw design`.
#[derive(Debug, clap::Args)]
pub struct DesignArgs {
    /// The job file (TOML, or JSON by extension or content).
    #[arg(value_name = "JOB.toml")]
    job: PathBuf,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Worker threads (default: one per core). The result does not depend on it.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    threads: Option<u16>,
}

/// An evaluator that counts the chromosomes it evaluates.
struct Counting<'a> {
    inner: &'a RayonEvaluator,
    count: AtomicUsize,
}

impl Evaluator for Counting<'_> {
    fn settings(&self) -> EstimatorSettings {
        self.inner.settings()
    }

    fn evaluate(&self, batch: &[Chromosome]) -> Vec<Evaluation> {
        let out = self.inner.evaluate(batch);
        self.count.fetch_add(batch.len(), Ordering::Relaxed);
        out
    }
}

/// `result.json`: the best design as robot-file fields plus its sizes and the
/// run's history. No timings, paths or thread counts: byte-identical for the
/// same job file.
#[derive(Serialize)]
struct ResultFile<'a> {
    ftw_version: &'static str,
    seed: u64,
    #[serde(flatten)]
    robot: &'a RobotFile,
    s_f: f64,
    s_0max: f64,
    ratio: f64,
    /// The GA fitness of the best chromosome (equal to `ratio` unless writing
    /// the design as a file moved it by rounding).
    fitness: f64,
    ga_best_fitness: f64,
    genes: Vec<GeneValue<'a>>,
    stop: StopReason,
    generations: usize,
    evaluations: usize,
    refinement_candidates: usize,
    ga: GaEntry,
    history: &'a [GenerationStats],
}

#[derive(Serialize)]
struct GeneValue<'a> {
    name: &'a str,
    value: f64,
    fixed: bool,
}

/// `run.json`: what varies between runs.
#[derive(Serialize)]
struct RunFile {
    ftw_version: &'static str,
    job: String,
    threads: usize,
    seconds: f64,
    evaluations: usize,
    evaluations_per_second: f64,
}

/// Runs `ftw design`.
pub fn run(args: &DesignArgs) -> anyhow::Result<()> {
    let job = ftw_spec::load_job(&args.job)?;
    let file = shown(&args.job);
    tracing::info!(
        job = %file,
        task = %job.space.task(),
        joints = job.space.joints(),
        free_genes = job.space.free_count(),
        seed = job.seed,
        "loaded job"
    );
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("--out: cannot create {}", args.out.display()))?;
    // Seeding from self-motion manifolds (DESIGN.md section 4); planar spaces
    // fall back to uniform samples inside the seeder.
    let designer = Designer::new(job.space.clone(), job.ga, job.seed)
        .with_context(|| file.clone())?
        .with_seeder(Box::new(ftw_designer::ManifoldSeeder));
    let rayon_eval = RayonEvaluator::new(job.space.clone(), job.estimator);
    let evaluator = Counting {
        inner: &rayon_eval,
        count: AtomicUsize::new(0),
    };
    let generations = job.ga.max_generations as u64;
    let bar = progress_bar(generations);
    let start = Instant::now();
    let (result, threads) = with_threads(args.threads, || {
        let result = designer.run(&evaluator, |state| {
            let s = state.history.last().copied().unwrap_or(GenerationStats {
                generation: state.generation,
                best: 0.0,
                mean: 0.0,
            });
            let evals = evaluator.count.load(Ordering::Relaxed);
            let rate = evals as f64 / start.elapsed().as_secs_f64().max(1e-9);
            bar.set_position(state.generation + 1);
            bar.set_message(format!(
                "best {:.5} (run {:.5}) mean {:.5} | {rate:.1} eval/s",
                s.best, state.best.fitness, s.mean
            ));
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
            if state.stall + 1 >= job.ga.stall_generations || state.generation + 1 >= generations {
                bar.set_message(format!("best {:.5}: refining", state.best.fitness));
            }
            ControlFlow::Continue(())
        });
        (result, rayon::current_num_threads())
    })?;
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    let evaluations = evaluator.count.load(Ordering::Relaxed);
    tracing::info!(
        seconds,
        evaluations,
        best = result.best.fitness,
        stop = ?result.stop,
        "design done"
    );
    write_outputs(args, &job, &file, &result)?;
    let run = RunFile {
        ftw_version: env!("CARGO_PKG_VERSION"),
        job: file,
        threads,
        seconds,
        evaluations,
        evaluations_per_second: evaluations as f64 / seconds.max(1e-9),
    };
    write(
        &args.out.join("run.json"),
        serde_json::to_string_pretty(&run)? + "\n",
    )?;
    Ok(())
}

fn progress_bar(generations: u64) -> ProgressBar {
    let target = if std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let bar = ProgressBar::with_draw_target(Some(generations), target);
    bar.set_style(
        ProgressStyle::with_template(
            "generation {pos}/{len} [{bar:30}] {msg} | ETA {eta} (at most)",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar
}

fn write(path: &Path, text: String) -> anyhow::Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

fn write_outputs(
    args: &DesignArgs,
    job: &DesignJob,
    file: &str,
    result: &DesignResult,
) -> anyhow::Result<()> {
    let robot = job
        .space
        .decode(&result.best.chromosome.genes)
        .with_context(|| format!("{file}: the best design does not decode"))?;
    let mut best = RobotFile::from_robot(&robot).with_estimator(&job.estimator);
    best.name = job.name.clone();
    // The job's file name, not its path: result.json must not depend on the
    // directory the job is run from.
    let job_name = args
        .job
        .file_name()
        .map_or_else(|| file.to_string(), |n| n.to_string_lossy().into_owned());
    best.description = Some(format!(
        "Best design of {job_name} (seed {}), ftw design {}",
        job.seed,
        env!("CARGO_PKG_VERSION")
    ));
    let toml = best.to_toml();
    // The sizes of the design exactly as written: what `ftw evaluate best.toml` gives.
    let spec = ftw_spec::parse_spec(&toml, ftw_spec::Format::Toml)
        .with_context(|| format!("{file}: best.toml does not read back"))?;
    let estimate = ftw_workspace::estimate(&spec.robot, &spec.settings)
        .with_context(|| format!("{file}: the best design cannot be estimated"))?;
    write(&args.out.join("best.toml"), toml)?;

    let ga = GaEntry {
        population: Some(job.ga.population_size(job.space.free_count())),
        seeded_fraction: Some(job.ga.seeded_fraction),
        elite_fraction: Some(job.ga.elite_fraction),
        mutated_fraction: Some(job.ga.mutation_fraction),
        gene_mutation_probability: Some(job.ga.gene_mutation_probability),
        max_generations: Some(job.ga.max_generations),
        stall_generations: Some(job.ga.stall_generations),
        refine_max_evaluations: Some(job.ga.refine_max_evaluations),
    };
    let genes = job
        .space
        .genes()
        .iter()
        .zip(&result.best.chromosome.genes)
        .map(|(g, &value)| GeneValue {
            name: &g.name,
            value,
            fixed: !g.is_free(),
        })
        .collect();
    let out = ResultFile {
        ftw_version: env!("CARGO_PKG_VERSION"),
        seed: job.seed,
        robot: &best,
        s_f: estimate.s_f,
        s_0max: estimate.s_0max,
        ratio: estimate.ratio,
        fitness: result.best.fitness,
        ga_best_fitness: result.ga_best.fitness,
        genes,
        stop: result.stop,
        generations: result.history.len(),
        evaluations: result.evaluations,
        refinement_candidates: result.refinement_candidates,
        ga,
        history: &result.history,
    };
    write(
        &args.out.join("result.json"),
        serde_json::to_string_pretty(&out)? + "\n",
    )?;
    let title = format!(
        "{}: best {:.4}, seed {}",
        job.name.as_deref().unwrap_or(file),
        result.best.fitness,
        job.seed
    );
    let svg = convergence_svg(&title, &result.history)
        .map_err(|e| anyhow::anyhow!("convergence.svg: drawing failed: {e}"))?;
    write(&args.out.join("convergence.svg"), svg)?;
    Ok(())
}

/// Best and mean fitness per generation, as SVG text.
fn convergence_svg(
    title: &str,
    history: &[GenerationStats],
) -> Result<String, Box<dyn std::error::Error>> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 560)).into_drawing_area();
        root.fill(&WHITE)?;
        let last = history.last().map_or(1, |s| s.generation.max(1));
        let top = history
            .iter()
            .map(|s| s.best)
            .fold(0.0f64, f64::max)
            .max(1e-6)
            * 1.1;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(0u64..last, 0.0..top)?;
        chart
            .configure_mesh()
            .x_desc("generation")
            .y_desc("fitness S_F / S_0max")
            .draw()?;
        chart
            .draw_series(LineSeries::new(
                history.iter().map(|s| (s.generation, s.best)),
                BLUE.stroke_width(2),
            ))?
            .label("best")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(
                history.iter().map(|s| (s.generation, s.mean)),
                RED.stroke_width(2),
            ))?
            .label("mean")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED.stroke_width(2)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }
    Ok(svg)
}
