//! `ftw seed-study JOB.toml --samples N --out DIR`: what seeding from
//! self-motion manifolds (DESIGN.md section 4) buys.
//!
//! The study is `ftw_designer::SeedStudy` (the two groups of chromosomes,
//! their initial fitness, a GA run from each) and its plots are
//! `ftw_report::histogram_svg` and `ftw_report::runs_convergence_svg`. This
//! file parses the arguments, shows the progress, writes `DIR/histogram.svg`,
//! `DIR/convergence.svg` and `DIR/summary.json` (everything measured, with
//! the timings and the thread count), and prints a two-line summary.

use crate::progress;
use crate::shared::{shown, with_threads, write};
use anyhow::Context;
use ftw_designer::seed_study::{GroupStats, Histogram, Runs};
use ftw_designer::{SeedStudy, StudyProgress};
use serde::Serialize;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Arguments of `ftw seed-study`.
#[derive(Debug, clap::Args)]
pub struct SeedStudyArgs {
    /// The job file (TOML, or JSON by extension or content).
    #[arg(value_name = "JOB.toml")]
    job: PathBuf,
    /// Chromosomes per group (random and seeded).
    #[arg(long, value_name = "N", default_value_t = 1000,
          value_parser = clap::value_parser!(u32).range(1..))]
    samples: u32,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Generations of each of the two GA runs (default: the job's
    /// `ga.max_generations`); 0 skips the runs.
    #[arg(long, value_name = "N")]
    generations: Option<usize>,
    /// Population of the two GA runs (default: the job's).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(2..))]
    population: Option<u32>,
    /// Worker threads (default: one per core). The results do not depend on it.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    threads: Option<u16>,
}

/// `summary.json`.
#[derive(Debug, Serialize)]
struct Summary {
    ftw_version: &'static str,
    job: String,
    name: Option<String>,
    task: String,
    seed: u64,
    free_genes: usize,
    grid: f64,
    orientations: usize,
    /// False when the seeder falls back to uniform samples for this space.
    manifold_seeding: bool,
    threads: usize,
    histogram: Histogram,
    random: GroupStats,
    seeded: GroupStats,
    runs: Option<Runs>,
    seconds: f64,
}

/// Runs `ftw seed-study`.
pub fn run(args: &SeedStudyArgs) -> anyhow::Result<()> {
    let job = ftw_spec::load_job(&args.job)?;
    let file = shown(&args.job);
    let samples = args.samples as usize;
    let space = job.space.clone();
    let supported = ftw_designer::ManifoldSeeder::supports(&space);
    tracing::info!(
        job = %file,
        task = %space.task(),
        free_genes = space.free_count(),
        samples,
        manifold_seeding = supported,
        "seed study"
    );
    if !supported {
        tracing::warn!(
            task = %space.task(),
            "the manifold seeder falls back to uniform samples for this space"
        );
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("--out: cannot create {}", args.out.display()))?;
    let study = SeedStudy::new(
        space.clone(),
        job.ga,
        job.estimator,
        job.seed,
        samples,
        args.generations,
        args.population.map(|p| p as usize),
    )
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    let bar = Bar {
        progress: progress::Progress::new(
            study.work(),
            "[{bar:30}] {pos}/{len} {msg} | ETA {eta}",
            "step",
        ),
        pos: AtomicU64::new(0),
        message: Mutex::new(String::new()),
    };
    let start = Instant::now();
    let (result, threads) = with_threads(args.threads, || {
        (study.run(&bar), rayon::current_num_threads())
    })?;
    bar.progress.finish();
    let (random, seeded, runs) = (result.random, result.seeded, result.runs);
    tracing::info!(
        random_zero_share = random.zero_share,
        seeded_zero_share = seeded.zero_share,
        random_best = random.best,
        seeded_best = seeded.best,
        "initial fitness"
    );
    let title = job.name.clone().unwrap_or_else(|| file.clone());
    let svg = ftw_report::histogram_svg(&title, &random, &seeded, result.histogram.bin_width)
        .map_err(|e| anyhow::anyhow!("histogram.svg: drawing failed: {e}"))?;
    write(&args.out.join("histogram.svg"), svg)?;
    if let Some(r) = &runs {
        let svg = ftw_report::runs_convergence_svg(&title, r)
            .map_err(|e| anyhow::anyhow!("convergence.svg: drawing failed: {e}"))?;
        write(&args.out.join("convergence.svg"), svg)?;
    }
    let summary = Summary {
        ftw_version: env!("CARGO_PKG_VERSION"),
        job: file,
        name: job.name.clone(),
        task: space.task().to_string(),
        seed: job.seed,
        free_genes: space.free_count(),
        grid: job.estimator.grid,
        orientations: job.estimator.orientations,
        manifold_seeding: supported,
        threads,
        histogram: result.histogram,
        random,
        seeded,
        runs,
        seconds: start.elapsed().as_secs_f64(),
    };
    write(
        &args.out.join("summary.json"),
        serde_json::to_string_pretty(&summary)? + "\n",
    )?;
    let s = &summary;
    println!(
        "random: {:.1}% at zero, best {:.4}; seeded: {:.1}% at zero, best {:.4} ({} each)",
        100.0 * s.random.zero_share,
        s.random.best,
        100.0 * s.seeded.zero_share,
        s.seeded.best,
        samples
    );
    if let Some(r) = &s.runs {
        println!(
            "GA ({} generations, population {}): seeded best {:.4}, random best {:.4}",
            r.max_generations, r.population, r.seeded.best, r.random.best
        );
    }
    println!("wrote {}", args.out.display());
    Ok(())
}

/// The study's progress (a bar, or lines off a terminal), its steps and
/// generations in the log.
struct Bar {
    progress: progress::Progress,
    pos: AtomicU64,
    message: Mutex<String>,
}

impl Bar {
    fn advance_with(&self, units: u64, message: Option<String>) {
        let mut m = self.message.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(message) = message {
            *m = message;
        }
        let pos = self.pos.fetch_add(units, Ordering::Relaxed) + units;
        self.progress.update(pos, &m);
    }
}

impl StudyProgress for Bar {
    fn stage(&self, message: &str) {
        self.advance_with(0, Some(message.to_string()));
    }

    fn advance(&self, units: u64) {
        self.advance_with(units, None);
    }

    fn step_done(&self, step: &'static str, seconds: f64) {
        tracing::info!(seconds, "{step}");
    }

    fn generation(&self, run: &'static str, generation: u64, best: f64) {
        self.advance_with(
            1,
            Some(format!("GA from a {run} population: best {best:.5}")),
        );
        self.progress
            .suspend(|| tracing::info!(run, generation, best, "generation done"));
    }
}
