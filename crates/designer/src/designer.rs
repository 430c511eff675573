//! The generation loop: initial population, evaluation, next generation,
//! stall rule, refinement; driven by a caller that may persist each
//! generation and resume from it.

use crate::chromosome::Chromosome;
use crate::evaluator::{fitness_of, Evaluation, Evaluator, FitnessCache, FitnessRecord};
use crate::genes::{GeneError, GeneSpace};
use crate::operators::{next_generation, ranking};
use crate::refine::coordinate_ascent;
use crate::seeding::{initial_population, Seeder, UniformSeeder};
use crate::settings::{GaSettings, SettingsError};
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;
use thiserror::Error;

/// A chromosome with its fitness.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scored {
    /// The genes.
    pub chromosome: Chromosome,
    /// Its fitness (0 for a failed evaluation).
    pub fitness: f64,
    /// Its sizes, when the evaluation succeeded.
    pub record: Option<FitnessRecord>,
}

/// Best and mean fitness of one generation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GenerationStats {
    /// Generation number (0 = initial population).
    pub generation: u64,
    /// Best fitness of the generation.
    pub best: f64,
    /// Mean fitness of the generation.
    pub mean: f64,
}

/// Everything needed to continue a run after generation `generation`: an
/// evaluated population. No generator state is needed (the random streams
/// are derived from the job seed and the generation number), so persisting
/// this value after each generation makes a run resumable.
///
/// The store must keep every `f64` exactly: one ulp of difference in a gene
/// or a fitness changes the continued run. Binary formats and most JSON
/// parsers do; `serde_json` does only with its `float_roundtrip` feature (its
/// default parser may be one ulp off, which the resume test caught).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerationState {
    /// Generation number (0 = initial population).
    pub generation: u64,
    /// The population of this generation.
    pub population: Vec<Chromosome>,
    /// Fitness of each chromosome.
    pub fitnesses: Vec<f64>,
    /// The best chromosome of the run so far (earliest on ties).
    pub best: Scored,
    /// Generations since the best last improved.
    pub stall: usize,
    /// Best and mean of every generation so far.
    pub history: Vec<GenerationStats>,
}

/// Why the GA loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StopReason {
    /// `max_generations` were evaluated.
    MaxGenerations,
    /// The best did not improve for `stall_generations` generations.
    Stalled,
    /// The generation callback asked to stop (no refinement is done).
    Cancelled,
}

/// The outcome of [`Designer::run`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignResult {
    /// The final design: the GA's best after refinement.
    pub best: Scored,
    /// The GA's best before refinement.
    pub ga_best: Scored,
    /// Best and mean fitness per generation.
    pub history: Vec<GenerationStats>,
    /// Why the loop ended.
    pub stop: StopReason,
    /// The last generation's state.
    pub last: GenerationState,
    /// Chromosomes this run sent to the evaluator (distinct keys only).
    pub evaluations: usize,
    /// Refinement candidates looked up.
    pub refinement_candidates: usize,
}

/// Why a designer cannot be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DesignError {
    /// Invalid gene space.
    #[error(transparent)]
    Genes(#[from] GeneError),
    /// Invalid GA settings.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// A generation state that does not belong to this job.
    #[error("state: {0}")]
    State(String),
}

/// A GA job: gene space, settings, seed and seeder, optionally resumed from a
/// saved [`GenerationState`]. Drive it with [`Designer::run`].
pub struct Designer {
    space: GeneSpace,
    settings: GaSettings,
    seed: u64,
    seeder: Box<dyn Seeder + Send + Sync>,
    start: Option<GenerationState>,
}

impl Designer {
    /// A job with the [`UniformSeeder`]; checks the space and the settings.
    pub fn new(space: GeneSpace, settings: GaSettings, seed: u64) -> Result<Designer, DesignError> {
        space.validate()?;
        settings.validate(space.free_count())?;
        Ok(Designer {
            space,
            settings,
            seed,
            seeder: Box::new(UniformSeeder),
            start: None,
        })
    }

    /// The same job with another seeder for the initial population.
    pub fn with_seeder(mut self, seeder: Box<dyn Seeder + Send + Sync>) -> Designer {
        self.seeder = seeder;
        self
    }

    /// The same job continuing after `state` (as passed to the generation
    /// callback of an earlier run with the same space, settings and seed).
    /// The continued run equals the uninterrupted one bit for bit.
    pub fn resume(mut self, state: GenerationState) -> Result<Designer, DesignError> {
        let n = self.settings.population_size(self.space.free_count());
        if state.population.len() != n || state.fitnesses.len() != n {
            return Err(DesignError::State(format!(
                "population of {} with {} fitnesses, expected {n}",
                state.population.len(),
                state.fitnesses.len()
            )));
        }
        if let Some(c) = state
            .population
            .iter()
            .find(|c| c.genes.len() != self.space.len())
        {
            return Err(DesignError::State(format!(
                "chromosome of {} genes, expected {}",
                c.genes.len(),
                self.space.len()
            )));
        }
        if state.history.len() as u64 != state.generation + 1 {
            return Err(DesignError::State(format!(
                "history of {} generations for generation {}",
                state.history.len(),
                state.generation
            )));
        }
        self.start = Some(state);
        Ok(self)
    }

    /// The gene space.
    pub fn space(&self) -> &GeneSpace {
        &self.space
    }

    /// The GA settings.
    pub fn settings(&self) -> &GaSettings {
        &self.settings
    }

    /// The job seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Runs the GA to its stop rule, then refines the best by coordinate
    /// ascent. `on_generation` sees every newly evaluated generation (not the
    /// resumed one) and may stop the run with `ControlFlow::Break(())`, e.g. to
    /// cancel; a cancelled run is not refined.
    pub fn run<E, F>(&self, evaluator: &E, mut on_generation: F) -> DesignResult
    where
        E: Evaluator + ?Sized,
        F: FnMut(&GenerationState) -> ControlFlow<()>,
    {
        let mut cache = FitnessCache::new();
        let mut state = match &self.start {
            Some(s) => s.clone(),
            None => {
                let pop = initial_population(
                    &self.space,
                    &self.settings,
                    self.seed,
                    self.seeder.as_ref(),
                );
                let evals = cache.evaluate(evaluator, &pop);
                let state = advance(None, 0, pop, evals);
                if on_generation(&state).is_break() {
                    return self.finish(evaluator, &mut cache, state, StopReason::Cancelled);
                }
                state
            }
        };
        let stop = loop {
            if state.generation + 1 >= self.settings.max_generations as u64 {
                break StopReason::MaxGenerations;
            }
            if state.stall >= self.settings.stall_generations {
                break StopReason::Stalled;
            }
            let pop = next_generation(
                &self.space,
                &state.population,
                &state.fitnesses,
                &self.settings,
                self.seed,
                state.generation,
            );
            let evals = cache.evaluate(evaluator, &pop);
            let generation = state.generation + 1;
            state = advance(Some(state), generation, pop, evals);
            if on_generation(&state).is_break() {
                break StopReason::Cancelled;
            }
        };
        self.finish(evaluator, &mut cache, state, stop)
    }

    fn finish<E: Evaluator + ?Sized>(
        &self,
        evaluator: &E,
        cache: &mut FitnessCache,
        state: GenerationState,
        stop: StopReason,
    ) -> DesignResult {
        let ga_best = state.best.clone();
        let (best, candidates) =
            if stop == StopReason::Cancelled || self.settings.refine_max_evaluations == 0 {
                (ga_best.clone(), 0)
            } else {
                let r = coordinate_ascent(
                    &self.space,
                    &self.settings,
                    evaluator,
                    cache,
                    &ga_best.chromosome,
                    ga_best.fitness,
                );
                let record = match &r.evaluation {
                    Some(e) => e.as_ref().ok().copied(),
                    None => ga_best.record,
                };
                (
                    Scored {
                        chromosome: r.chromosome,
                        fitness: r.fitness,
                        record,
                    },
                    r.candidates,
                )
            };
        DesignResult {
            best,
            ga_best,
            history: state.history.clone(),
            stop,
            last: state,
            evaluations: cache.evaluations(),
            refinement_candidates: candidates,
        }
    }
}

/// The state of generation `generation` from the previous state and the
/// evaluated population.
fn advance(
    previous: Option<GenerationState>,
    generation: u64,
    population: Vec<Chromosome>,
    evals: Vec<Evaluation>,
) -> GenerationState {
    let fitnesses: Vec<f64> = evals.iter().map(fitness_of).collect();
    let top = ranking(&fitnesses)[0];
    let mean = fitnesses.iter().sum::<f64>() / fitnesses.len() as f64;
    let champion = Scored {
        chromosome: population[top].clone(),
        fitness: fitnesses[top],
        record: evals[top].as_ref().ok().copied(),
    };
    let stats = GenerationStats {
        generation,
        best: fitnesses[top],
        mean,
    };
    let (best, stall, mut history) = match previous {
        None => (champion, 0, Vec::new()),
        Some(p) if champion.fitness > p.best.fitness => (champion, 0, p.history),
        Some(p) => (p.best, p.stall + 1, p.history),
    };
    history.push(stats);
    GenerationState {
        generation,
        population,
        fitnesses,
        best,
        stall,
        history,
    }
}
