//! The seed study: what seeding from self-motion manifolds (DESIGN.md
//! section 4) buys over uniformly random chromosomes.
//!
//! Draws `N` chromosomes uniformly from the job's gene ranges and `N` from the
//! [`ManifoldSeeder`] (the streams the GA's initial population uses), evaluates
//! both groups with the job's estimator and compares their initial fitness:
//! share at zero, best, mean, median and a histogram ([`GroupStats`]). Then it
//! runs the GA twice from the same job seed, once with the seeded initial
//! population and once with a uniformly random one ([`Runs`]). Refinement is
//! off in these runs: they compare the GA, not the final polish.
//!
//! Driven by `ftw seed-study`: [`SeedStudy::new`] applies the command's
//! overrides to the job's GA settings, [`SeedStudy::run`] does the work and
//! reports its progress to a [`StudyProgress`] (a progress bar and logs in the
//! command). The key decision: the study is a pure function of the job (the
//! same random streams as a design run), so its numbers do not depend on the
//! thread count; the progress is reported in chunks of [`CHUNK`] chromosomes,
//! which draw the same numbers in the same order as one big batch.

use crate::chromosome::Chromosome;
use crate::designer::Designer;
use crate::evaluator::{fitness_of, Evaluator, RayonEvaluator};
use crate::generation::GenerationStats;
use crate::genes::GeneSpace;
use crate::manifold_seeder::ManifoldSeeder;
use crate::rng::{stream, Purpose};
use crate::seeding::{Seeder, UniformSeeder};
use crate::settings::{GaSettings, SettingsError};
use ftw_workspace::EstimatorSettings;
use serde::Serialize;
use std::ops::ControlFlow;
use std::time::Instant;

/// Bins of the histogram above zero (fitness exactly 0 has a bin of its own).
pub const HISTOGRAM_BINS: usize = 20;
/// Chromosomes seeded or evaluated between two progress updates.
pub const CHUNK: usize = 20;

/// Where a running study reports what it is doing. Every call comes from the
/// thread that called [`SeedStudy::run`], in the order of the work.
pub trait StudyProgress {
    /// A stage starts; `message` says what it does.
    fn stage(&self, message: &str);
    /// `units` more of the [`SeedStudy::work`] units are done.
    fn advance(&self, units: u64);
    /// A timed step ended (`step` names it, for logs).
    fn step_done(&self, step: &'static str, seconds: f64);
    /// A generation of the GA run `run` (`"seeded"` or `"random"`) ended
    /// with the run's best fitness `best`; it counts one unit of work.
    fn generation(&self, run: &'static str, generation: u64, best: f64);
}

/// Initial fitness of one group.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupStats {
    /// How the chromosomes were made.
    pub source: &'static str,
    /// Chromosomes in the group.
    pub samples: usize,
    /// Chromosomes with fitness exactly 0 (S_F = 0 or a failed evaluation).
    pub zero: usize,
    /// `zero / samples`.
    pub zero_share: f64,
    /// The best fitness.
    pub best: f64,
    /// The mean fitness.
    pub mean: f64,
    /// The median fitness.
    pub median: f64,
    /// Counts per histogram bin: `[0]` fitness 0, `[k]` fitness in
    /// `((k - 1) w, k w]` with `w = histogram.bin_width`.
    pub histogram: Vec<usize>,
    /// Time to make the chromosomes (seeding), seconds.
    pub make_seconds: f64,
    /// Time to evaluate them, seconds.
    pub evaluate_seconds: f64,
}

/// One GA run of the study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunStats {
    /// How the initial population was made.
    pub initial_population: &'static str,
    /// The run's best fitness.
    pub best: f64,
    /// Generations run.
    pub generations: usize,
    /// Wall time of the run, seconds.
    pub seconds: f64,
    /// Best and mean fitness per generation.
    pub history: Vec<GenerationStats>,
}

/// The bins of both groups' histograms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Histogram {
    /// Width `w` of a bin above zero.
    pub bin_width: f64,
    /// [`HISTOGRAM_BINS`].
    pub bins_above_zero: usize,
}

/// The two GA runs of the study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Runs {
    /// Population of each run.
    pub population: usize,
    /// Generations of each run at most.
    pub max_generations: usize,
    /// Seeded share of the seeded run's initial population.
    pub seeded_fraction: f64,
    /// The run from a seeded initial population.
    pub seeded: RunStats,
    /// The run from a uniformly random initial population.
    pub random: RunStats,
}

/// What the study measured.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedStudyResult {
    /// The histogram bins.
    pub histogram: Histogram,
    /// The uniformly random group.
    pub random: GroupStats,
    /// The manifold-seeded group.
    pub seeded: GroupStats,
    /// The two GA runs, unless no generations were asked for.
    pub runs: Option<Runs>,
}

/// A seed study of one job, ready to run.
#[derive(Debug, Clone)]
pub struct SeedStudy {
    space: GeneSpace,
    ga: GaSettings,
    estimator: EstimatorSettings,
    seed: u64,
    samples: usize,
    generations: usize,
}

impl SeedStudy {
    /// The study of a job (`space`, `ga`, `estimator`, `seed`) with `samples`
    /// chromosomes per group. `generations` (default: the job's
    /// `max_generations`; 0 skips the runs) and `population` (default: the
    /// job's) override the GA runs; refinement is off. The GA settings are
    /// checked only when there are runs.
    pub fn new(
        space: GeneSpace,
        mut ga: GaSettings,
        estimator: EstimatorSettings,
        seed: u64,
        samples: usize,
        generations: Option<usize>,
        population: Option<usize>,
    ) -> Result<SeedStudy, SettingsError> {
        if let Some(p) = population {
            ga.population = Some(p);
        }
        let generations = generations.unwrap_or(ga.max_generations);
        ga.max_generations = generations.max(1);
        ga.refine_max_evaluations = 0;
        if generations > 0 {
            ga.validate(space.free_count())?;
        }
        Ok(SeedStudy {
            space,
            ga,
            estimator,
            seed,
            samples,
            generations,
        })
    }

    /// False when the manifold seeder falls back to uniform samples for this
    /// space.
    pub fn manifold_seeding(&self) -> bool {
        ManifoldSeeder::supports(&self.space)
    }

    /// Units of work, for a progress display: each chromosome of the two
    /// groups made and evaluated (`4 x samples`), and each generation of the
    /// two runs (a run that stalls ends short of its share).
    pub fn work(&self) -> u64 {
        4 * self.samples as u64 + 2 * self.generations as u64
    }

    /// Runs the study (in the current rayon pool).
    pub fn run(&self, progress: &impl StudyProgress) -> SeedStudyResult {
        let (space, samples, seed) = (&self.space, self.samples, self.seed);
        let evaluator = RayonEvaluator::new(space.clone(), self.estimator);
        let population = self.ga.population_size(space.free_count());
        progress.stage("random chromosomes");
        let t = Instant::now();
        let random = UniformSeeder.seed(space, samples, &mut stream(seed, 0, Purpose::Uniform));
        progress.advance(samples as u64);
        let random_make = t.elapsed().as_secs_f64();
        progress.stage("seeding from self-motion manifolds");
        let t = Instant::now();
        let seeded = seeded_group(space, samples, seed, progress);
        let seeded_make = t.elapsed().as_secs_f64();
        progress.step_done("seeded chromosomes made", seeded_make);
        progress.stage("evaluating random chromosomes");
        let (rf, rt) = evaluate(&evaluator, &random, progress);
        progress.step_done("random chromosomes evaluated", rt);
        progress.stage("evaluating seeded chromosomes");
        let (sf, st) = evaluate(&evaluator, &seeded, progress);
        progress.step_done("seeded chromosomes evaluated", st);
        let runs = (self.generations > 0).then(|| {
            let seeded_run = ga_run(space, self.ga, seed, &evaluator, true, progress);
            let random_run = ga_run(space, self.ga, seed, &evaluator, false, progress);
            Runs {
                population,
                max_generations: self.generations,
                seeded_fraction: self.ga.seeded_fraction,
                seeded: seeded_run,
                random: random_run,
            }
        });
        let top = rf.iter().chain(&sf).copied().fold(0.0f64, f64::max);
        let bin_width = if top > 0.0 {
            top / HISTOGRAM_BINS as f64
        } else {
            1.0
        };
        let random = group_stats(
            "uniform from the gene ranges",
            &rf,
            bin_width,
            random_make,
            rt,
        );
        let seeded_source = if self.manifold_seeding() {
            "self-motion-manifold seeder"
        } else {
            "uniform (the manifold seeder does not support this space)"
        };
        let seeded = group_stats(seeded_source, &sf, bin_width, seeded_make, st);
        SeedStudyResult {
            histogram: Histogram {
                bin_width,
                bins_above_zero: HISTOGRAM_BINS,
            },
            random,
            seeded,
            runs,
        }
    }
}

/// `count` chromosomes from the manifold seeder on the GA's seeding stream
/// (the same chromosomes, in order, as the seeded part of the initial
/// population), made in chunks for the progress display: the seeder draws
/// each chromosome's numbers in turn, so chunks give the same sequence.
fn seeded_group(
    space: &GeneSpace,
    count: usize,
    seed: u64,
    progress: &impl StudyProgress,
) -> Vec<Chromosome> {
    let mut rng = stream(seed, 0, Purpose::Seeding);
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let n = CHUNK.min(count - out.len());
        let mut chunk = ManifoldSeeder.seed(space, n, &mut rng);
        for c in &mut chunk {
            space.repair(&mut c.genes);
        }
        out.extend(chunk);
        progress.advance(n as u64);
    }
    out
}

/// Fitness of each chromosome (in parallel, chunk by chunk) and the seconds taken.
fn evaluate(
    evaluator: &RayonEvaluator,
    batch: &[Chromosome],
    progress: &impl StudyProgress,
) -> (Vec<f64>, f64) {
    let t = Instant::now();
    let chunk = CHUNK.max(4 * rayon::current_num_threads());
    let mut out = Vec::with_capacity(batch.len());
    for part in batch.chunks(chunk) {
        out.extend(evaluator.evaluate(part).iter().map(fitness_of));
        progress.advance(part.len() as u64);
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
    progress: &impl StudyProgress,
) -> RunStats {
    let label = if seeded { "seeded" } else { "random" };
    let t = Instant::now();
    if !seeded {
        ga.seeded_fraction = 0.0;
    }
    let designer = Designer::new(space.clone(), ga, seed)
        .expect("settings validated")
        .with_seeder(Box::new(ManifoldSeeder));
    let mut done = 0u64;
    let result = designer.search(evaluator, |state| {
        progress.generation(label, state.generation, state.best.fitness);
        done += 1;
        ControlFlow::Continue(())
    });
    // The generations this run did not need (stall rule) still count as work.
    progress.advance((ga.max_generations as u64).saturating_sub(done));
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

/// The statistics of one group's fitness values.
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
    let mut histogram = vec![0usize; HISTOGRAM_BINS + 1];
    for &f in fitness {
        let k = if f == 0.0 {
            0
        } else {
            ((f / bin_width).ceil() as usize).clamp(1, HISTOGRAM_BINS)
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

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_kinematics::TaskKind;
    use std::sync::atomic::{AtomicU64, Ordering};

    /// Counts the units of work reported.
    #[derive(Default)]
    struct Count(AtomicU64);

    impl StudyProgress for Count {
        fn stage(&self, _: &str) {}
        fn advance(&self, units: u64) {
            self.0.fetch_add(units, Ordering::Relaxed);
        }
        fn step_done(&self, _: &'static str, _: f64) {}
        fn generation(&self, _: &'static str, _: u64, _: f64) {
            self.0.fetch_add(1, Ordering::Relaxed);
        }
    }

    #[test]
    fn the_units_reported_add_up_to_the_announced_work() {
        // A progress bar once showed "step 400/300": the four groups of
        // chromosomes (two made, two evaluated) were announced as three.
        let space = GeneSpace::new(3, TaskKind::PlanarPosition).unwrap();
        let ga = GaSettings {
            population: Some(10),
            stall_generations: 100,
            ..GaSettings::default()
        };
        let estimator = EstimatorSettings {
            grid: 0.2,
            ..EstimatorSettings::for_task(TaskKind::PlanarPosition)
        };
        let study = SeedStudy::new(space, ga, estimator, 3, 12, Some(2), None).unwrap();
        let count = Count::default();
        study.run(&count);
        assert_eq!(count.0.load(Ordering::Relaxed), study.work());
    }
}
