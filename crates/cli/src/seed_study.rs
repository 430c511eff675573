//! `ftw seed-study JOB.toml --samples N --out DIR`: what seeding from
//! self-motion manifolds (DESIGN.md section 4) buys.
//!
//! Draws `N` chromosomes uniformly from the job's gene ranges and `N` from the
//! [`ManifoldSeeder`] (the streams the GA's initial population uses), evaluates
//! both groups with the job's estimator and compares their initial fitness:
//! share at zero, best, mean, median and a histogram (`DIR/histogram.svg`).
//! Then it runs the GA twice from the same job seed, once with the seeded
//! initial population and once with a uniformly random one, and plots the best
//! and mean fitness per generation of both (`DIR/convergence.svg`). Refinement
//! is off in these runs: they compare the GA, not the final polish.
//! Everything measured goes to `DIR/summary.json`.

use crate::{shown, with_threads};
use anyhow::Context;
use ftw_designer::rng::{stream, Purpose};
use ftw_designer::{
    fitness_of, Chromosome, Designer, Evaluator, GaSettings, GeneSpace, GenerationStats,
    ManifoldSeeder, RayonEvaluator, Seeder, UniformSeeder,
};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use plotters::prelude::*;
use serde::Serialize;
use std::io::IsTerminal;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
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

/// Bins of the histogram above zero (fitness exactly 0 has a bin of its own).
const BINS: usize = 20;
/// Chromosomes seeded or evaluated between two progress updates.
const CHUNK: usize = 20;

/// Initial fitness of one group.
#[derive(Debug, Serialize)]
struct GroupStats {
    /// How the chromosomes were made.
    source: &'static str,
    samples: usize,
    /// Chromosomes with fitness exactly 0 (S_F = 0 or a failed evaluation).
    zero: usize,
    zero_share: f64,
    best: f64,
    mean: f64,
    median: f64,
    /// Counts per histogram bin: `[0]` fitness 0, `[k]` fitness in
    /// `((k - 1) w, k w]` with `w = histogram.bin_width`.
    histogram: Vec<usize>,
    /// Time to make the chromosomes (seeding), seconds.
    make_seconds: f64,
    /// Time to evaluate them, seconds.
    evaluate_seconds: f64,
}

/// One GA run of the study.
#[derive(Debug, Serialize)]
struct RunStats {
    initial_population: &'static str,
    best: f64,
    generations: usize,
    seconds: f64,
    history: Vec<GenerationStats>,
}

#[derive(Debug, Serialize)]
struct Histogram {
    bin_width: f64,
    bins_above_zero: usize,
}

#[derive(Debug, Serialize)]
struct Runs {
    population: usize,
    max_generations: usize,
    seeded_fraction: f64,
    seeded: RunStats,
    random: RunStats,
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
    let supported = ManifoldSeeder::supports(&space);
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
    let mut ga = job.ga;
    if let Some(p) = args.population {
        ga.population = Some(p as usize);
    }
    let generations = args.generations.unwrap_or(ga.max_generations);
    ga.max_generations = generations.max(1);
    ga.refine_max_evaluations = 0;
    if generations > 0 {
        ga.validate(space.free_count())
            .map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    let evaluator = RayonEvaluator::new(space.clone(), job.estimator);
    let population = ga.population_size(space.free_count());
    let bar = progress_bar(3 * samples as u64 + 2 * generations as u64);
    let start = Instant::now();
    let (groups, runs, threads) = with_threads(args.threads, || {
        bar.set_message("random chromosomes");
        let t = Instant::now();
        let random =
            UniformSeeder.seed(&space, samples, &mut stream(job.seed, 0, Purpose::Uniform));
        bar.inc(samples as u64);
        let random_make = t.elapsed().as_secs_f64();
        bar.set_message("seeding from self-motion manifolds");
        let t = Instant::now();
        let seeded = seeded_group(&space, samples, job.seed, &bar);
        let seeded_make = t.elapsed().as_secs_f64();
        tracing::info!(seconds = seeded_make, "seeded chromosomes made");
        bar.set_message("evaluating random chromosomes");
        let (rf, rt) = evaluate(&evaluator, &random, &bar);
        tracing::info!(seconds = rt, "random chromosomes evaluated");
        bar.set_message("evaluating seeded chromosomes");
        let (sf, st) = evaluate(&evaluator, &seeded, &bar);
        tracing::info!(seconds = st, "seeded chromosomes evaluated");
        let runs = (generations > 0).then(|| {
            let seeded_run = ga_run(&space, ga, job.seed, &evaluator, true, &bar);
            let random_run = ga_run(&space, ga, job.seed, &evaluator, false, &bar);
            Runs {
                population,
                max_generations: generations,
                seeded_fraction: ga.seeded_fraction,
                seeded: seeded_run,
                random: random_run,
            }
        });
        (
            ((rf, random_make, rt), (sf, seeded_make, st)),
            runs,
            rayon::current_num_threads(),
        )
    })?;
    bar.finish_and_clear();
    let ((rf, rm, rt), (sf, sm, st)) = groups;
    let top = rf.iter().chain(&sf).copied().fold(0.0f64, f64::max);
    let bin_width = if top > 0.0 { top / BINS as f64 } else { 1.0 };
    let random = group_stats("uniform from the gene ranges", &rf, bin_width, rm, rt);
    let seeded_source = if supported {
        "self-motion-manifold seeder"
    } else {
        "uniform (the manifold seeder does not support this space)"
    };
    let seeded = group_stats(seeded_source, &sf, bin_width, sm, st);
    tracing::info!(
        random_zero_share = random.zero_share,
        seeded_zero_share = seeded.zero_share,
        random_best = random.best,
        seeded_best = seeded.best,
        "initial fitness"
    );
    let title = job.name.clone().unwrap_or_else(|| file.clone());
    let svg = histogram_svg(&title, &random, &seeded, bin_width)
        .map_err(|e| anyhow::anyhow!("histogram.svg: drawing failed: {e}"))?;
    write(&args.out.join("histogram.svg"), svg)?;
    if let Some(r) = &runs {
        let svg = convergence_svg(&title, r)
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
        histogram: Histogram {
            bin_width,
            bins_above_zero: BINS,
        },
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

/// `count` chromosomes from the manifold seeder on the GA's seeding stream
/// (the same chromosomes, in order, as the seeded part of the initial
/// population), made in chunks for the progress bar: the seeder draws each
/// chromosome's numbers in turn, so chunks give the same sequence.
fn seeded_group(space: &GeneSpace, count: usize, seed: u64, bar: &ProgressBar) -> Vec<Chromosome> {
    let mut rng = stream(seed, 0, Purpose::Seeding);
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let n = CHUNK.min(count - out.len());
        let mut chunk = ManifoldSeeder.seed(space, n, &mut rng);
        for c in &mut chunk {
            space.repair(&mut c.genes);
        }
        out.extend(chunk);
        bar.inc(n as u64);
    }
    out
}

/// Fitness of each chromosome (in parallel, chunk by chunk) and the seconds taken.
fn evaluate(
    evaluator: &RayonEvaluator,
    batch: &[Chromosome],
    bar: &ProgressBar,
) -> (Vec<f64>, f64) {
    let t = Instant::now();
    let chunk = CHUNK.max(4 * rayon::current_num_threads());
    let mut out = Vec::with_capacity(batch.len());
    for part in batch.chunks(chunk) {
        out.extend(evaluator.evaluate(part).iter().map(fitness_of));
        bar.inc(part.len() as u64);
    }
    (out, t.elapsed().as_secs_f64())
}

/// One GA run from a seeded (`seeded = true`) or uniformly random initial population.
fn ga_run(
    space: &GeneSpace,
    mut ga: GaSettings,
    seed: u64,
    evaluator: &RayonEvaluator,
    seeded: bool,
    bar: &ProgressBar,
) -> RunStats {
    let label = if seeded { "seeded" } else { "random" };
    let t = Instant::now();
    if !seeded {
        ga.seeded_fraction = 0.0;
    }
    let designer = Designer::new(space.clone(), ga, seed)
        .expect("settings validated")
        .with_seeder(Box::new(ManifoldSeeder));
    // The generations this run did not need (stall rule) still count on the bar.
    let before = bar.position();
    let result = designer.run(evaluator, |state| {
        bar.set_message(format!(
            "GA from a {label} population: best {:.5}",
            state.best.fitness
        ));
        bar.inc(1);
        bar.suspend(|| {
            tracing::info!(
                run = label,
                generation = state.generation,
                best = state.best.fitness,
                "generation done"
            )
        });
        ControlFlow::Continue(())
    });
    bar.set_position(before + ga.max_generations as u64);
    RunStats {
        initial_population: if seeded {
            "seeded (ManifoldSeeder for the seeded fraction, the rest uniform)"
        } else {
            "uniform"
        },
        best: result.best.fitness,
        generations: result.history.len(),
        seconds: t.elapsed().as_secs_f64(),
        history: result.history,
    }
}

fn group_stats(
    source: &'static str,
    fitness: &[f64],
    bin_width: f64,
    make_seconds: f64,
    evaluate_seconds: f64,
) -> GroupStats {
    let n = fitness.len();
    let zero = fitness.iter().filter(|&&f| f == 0.0).count();
    let mut sorted = fitness.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    };
    let mut histogram = vec![0usize; BINS + 1];
    for &f in fitness {
        let k = if f == 0.0 {
            0
        } else {
            ((f / bin_width).ceil() as usize).clamp(1, BINS)
        };
        histogram[k] += 1;
    }
    GroupStats {
        source,
        samples: n,
        zero,
        zero_share: zero as f64 / n as f64,
        best: sorted[n - 1],
        mean: fitness.iter().sum::<f64>() / n as f64,
        median,
        histogram,
        make_seconds,
        evaluate_seconds,
    }
}

fn progress_bar(len: u64) -> ProgressBar {
    let target = if std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let bar = ProgressBar::with_draw_target(Some(len), target);
    bar.set_style(
        ProgressStyle::with_template("[{bar:30}] {pos}/{len} {msg} | ETA {eta}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar
}

fn write(path: &Path, text: String) -> anyhow::Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

/// Side-by-side bars of the share of each group per fitness bin; the bin left
/// of 0 is fitness exactly 0.
fn histogram_svg(
    title: &str,
    random: &GroupStats,
    seeded: &GroupStats,
    w: f64,
) -> Result<String, Box<dyn std::error::Error>> {
    let share = |g: &GroupStats, k: usize| 100.0 * g.histogram[k] as f64 / g.samples as f64;
    let top = (0..=BINS)
        .flat_map(|k| [share(random, k), share(seeded, k)])
        .fold(1.0f64, f64::max)
        * 1.1;
    let caption = format!(
        "{title}: initial fitness of {} random and {} seeded chromosomes",
        random.samples, seeded.samples
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 560)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(-w..(BINS as f64) * w, 0.0..top)?;
        chart
            .configure_mesh()
            .x_desc("fitness S_F / S_0max (the bar left of 0: fitness exactly 0)")
            .y_desc("share of the group (%)")
            .draw()?;
        let bars = |g: &GroupStats, left: bool| {
            (0..=BINS)
                .map(|k| {
                    let x0 = (k as f64 - 1.0) * w + if left { 0.05 * w } else { 0.5 * w };
                    let x1 = x0 + 0.45 * w;
                    (x0, x1, share(g, k))
                })
                .collect::<Vec<_>>()
        };
        for (g, left, color, label) in [
            (random, true, RED, "random"),
            (seeded, false, BLUE, "seeded"),
        ] {
            let label = format!(
                "{label}: {:.1}% at 0, best {:.4}",
                100.0 * g.zero_share,
                g.best
            );
            chart
                .draw_series(
                    bars(g, left)
                        .into_iter()
                        .map(|(x0, x1, y)| Rectangle::new([(x0, 0.0), (x1, y)], color.filled())),
                )?
                .label(label)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.filled())
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }
    Ok(svg)
}

/// Best and mean fitness per generation of the seeded and the random run.
fn convergence_svg(title: &str, runs: &Runs) -> Result<String, Box<dyn std::error::Error>> {
    let caption = format!(
        "{title}: GA from a seeded vs a random population ({})",
        runs.population
    );
    fn series<'a>(run: &'a RunStats, name: &str) -> ftw_report::Series<'a> {
        ftw_report::Series {
            best_label: format!("{name}: best ({:.4})", run.best),
            mean_label: format!("{name}: mean"),
            history: &run.history,
        }
    }
    ftw_report::convergence_chart(
        &caption,
        &[
            series(&runs.seeded, "seeded"),
            series(&runs.random, "random"),
        ],
    )
}
