//! The generation loop: initial population, evaluation, next generation,
//! stall rule, refinement; driven by a caller that may persist each
//! generation and resume from it.

use crate::chromosome::Chromosome;
use crate::evaluator::{fitness_of, Evaluation, Evaluator, FitnessCache, FitnessRecord};
use crate::genes::{GeneError, GeneSpace};
use crate::islands::{initial_islands, island_ranges, next_islands};
use crate::operators::ranking;
use crate::refine::coordinate_ascent;
use crate::rerank::{self, Reranking};
use crate::seeding::{Seeder, UniformSeeder};
use crate::settings::{GaSettings, SettingsError};
use crate::shifted_grid::shifted_settings;
use ftw_workspace::EstimatorSettings;
use serde::{Deserialize, Serialize};
use std::ops::{ControlFlow, Range};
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

/// A step of a run after its generations, announced to the caller of
/// [`Designer::run_verified`] as it starts (the caller's own last step,
/// the verification of the result, comes after).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// The best `candidates` distinct designs are evaluated at the
    /// verification fidelity.
    Reranking {
        /// Designs re-evaluated.
        candidates: usize,
    },
    /// Coordinate ascent from the chosen design, at the search's fidelity.
    Refinement {
        /// Evaluations at most.
        max_evaluations: usize,
    },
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
    /// The re-ranking at the verification fidelity, when a verifier was
    /// given ([`Designer::run_verified`]).
    pub reranking: Option<Reranking>,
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
    pub fn run<E, F>(&self, evaluator: &E, on_generation: F) -> DesignResult
    where
        E: Evaluator + ?Sized,
        F: FnMut(&GenerationState) -> ControlFlow<()>,
    {
        self.run_inner(evaluator, None, None, on_generation, &mut |_| {})
    }

    /// As [`Designer::run`], with the best `ga.rerank` distinct designs of
    /// the last generation re-evaluated by `verifier` (an evaluator at the
    /// verification fidelity, [`crate::verification_settings`]) before refinement,
    /// refinement started from the best of them there, and the refined
    /// design kept only if `verifier` scores it at least as high (see
    /// [`crate::rerank`]). With a `screener` (an evaluator at a cheaper
    /// fidelity, [`crate::screening_settings`]) the first
    /// `ga.screening_generations` generations are scored by it, and the
    /// population is scored again by `evaluator` before the first
    /// generation at the job's fidelity (a fidelity schedule). With
    /// `ga.promoted_fraction` below 1, every later generation is screened
    /// and only its best share is scored by `evaluator` (successive
    /// halving, see [`halving`]). `on_phase`
    /// hears of each step after the generations as it starts.
    pub fn run_verified<E, V, F>(
        &self,
        evaluator: &E,
        verifier: &V,
        screener: Option<&dyn Evaluator>,
        on_generation: F,
        on_phase: &mut dyn FnMut(Phase),
    ) -> DesignResult
    where
        E: Evaluator + ?Sized,
        V: Evaluator,
        F: FnMut(&GenerationState) -> ControlFlow<()>,
    {
        self.run_inner(
            evaluator,
            Some(verifier as &dyn Evaluator),
            screener,
            on_generation,
            on_phase,
        )
    }

    fn run_inner<E, F>(
        &self,
        evaluator: &E,
        verifier: Option<&dyn Evaluator>,
        screener: Option<&dyn Evaluator>,
        mut on_generation: F,
        on_phase: &mut dyn FnMut(Phase),
    ) -> DesignResult
    where
        E: Evaluator + ?Sized,
        F: FnMut(&GenerationState) -> ControlFlow<()>,
    {
        let mut cache = FitnessCache::new();
        // Generations below this one are scored by the screener.
        let screening = match screener {
            Some(_) => self.settings.screening_generations as u64,
            None => 0,
        };
        let n = self.settings.population_size(self.space.free_count());
        let islands = island_ranges(n, self.settings.islands);
        let shift = self.settings.shift_grid;
        // An evaluator's settings on generation `t`'s grid.
        let at = |e: &dyn Evaluator, t: u64| shifted_settings(e.settings(), t, &self.settings);
        let job = |t: u64| shifted_settings(evaluator.settings(), t, &self.settings);
        let score = |cache: &mut FitnessCache, generation: u64, pop: &[Chromosome]| match screener {
            Some(s) if generation < screening => {
                Scores::of(cache.evaluate_at(s, &at(s, generation), pop))
            }
            Some(s) if self.settings.promoted_fraction < 1.0 => {
                // The initial population has no elites.
                let elites = |len| match generation {
                    0 => 0,
                    _ => self.settings.elite_count(len),
                };
                let fidelities = Fidelities {
                    evaluator,
                    evaluator_at: job(generation),
                    screener: s,
                    screener_at: at(s, generation),
                };
                halving(&self.settings, cache, &fidelities, pop, &islands, elites)
            }
            _ => Scores::of(cache.evaluate_at(evaluator, &job(generation), pop)),
        };
        let mut state = match &self.start {
            Some(s) => s.clone(),
            None => {
                let pop =
                    initial_islands(&self.space, &self.settings, self.seed, self.seeder.as_ref());
                let evals = score(&mut cache, 0, &pop);
                let state = advance(None, 0, pop, evals, shift);
                if on_generation(&state).is_break() {
                    return self.finish(
                        evaluator,
                        verifier,
                        &mut cache,
                        state,
                        StopReason::Cancelled,
                        on_phase,
                    );
                }
                state
            }
        };
        let stop = loop {
            if state.generation + 1 >= self.settings.max_generations as u64 {
                break StopReason::MaxGenerations;
            }
            if state.stall >= self.settings.stall_generations && state.generation + 1 >= screening {
                break StopReason::Stalled;
            }
            if state.generation + 1 == screening {
                // The schedule's switch: the population at the job's fidelity.
                let evals = cache.evaluate_at(evaluator, &job(state.generation), &state.population);
                state = rescore(state, Scores::of(evals));
            }
            let pop = next_islands(
                &self.space,
                &state.population,
                &state.fitnesses,
                &self.settings,
                self.seed,
                state.generation,
            );
            let generation = state.generation + 1;
            let evals = score(&mut cache, generation, &pop);
            state = advance(Some(state), generation, pop, evals, shift);
            if on_generation(&state).is_break() {
                break StopReason::Cancelled;
            }
        };
        self.finish(evaluator, verifier, &mut cache, state, stop, on_phase)
    }

    fn finish<E: Evaluator + ?Sized>(
        &self,
        evaluator: &E,
        verifier: Option<&dyn Evaluator>,
        cache: &mut FitnessCache,
        state: GenerationState,
        stop: StopReason,
        on_phase: &mut dyn FnMut(Phase),
    ) -> DesignResult {
        let ga_best = state.best.clone();
        let cancelled = stop == StopReason::Cancelled;
        // Re-ranking: the start of refinement is the best of the top
        // designs at the verification fidelity.
        let mut reranking = None;
        let mut start = ga_best.clone();
        let mut start_verified = None;
        if let Some(v) = verifier.filter(|_| !cancelled && self.settings.rerank > 0) {
            let candidates = rerank::top_distinct(
                (&ga_best.chromosome, ga_best.fitness),
                &state.population,
                &state.fitnesses,
                self.settings.rerank,
            );
            on_phase(Phase::Reranking {
                candidates: candidates.len(),
            });
            let chromosomes: Vec<Chromosome> = candidates.iter().map(|c| c.0.clone()).collect();
            let (verified, chosen) = rerank::verify_candidates(v, &chromosomes);
            if chosen != 0 {
                // Its sizes at the search's fidelity (cached: it was evaluated).
                let (chromosome, fitness) = candidates[chosen].clone();
                let e = cache.evaluate(evaluator, std::slice::from_ref(&chromosome));
                start = Scored {
                    chromosome,
                    fitness,
                    record: e.first().and_then(|e| e.as_ref().ok().copied()),
                };
            }
            start_verified = Some(verified[chosen]);
            reranking = Some(Reranking {
                candidates: candidates.len(),
                search_fitness: candidates.iter().map(|c| c.1).collect(),
                verified_fitness: verified,
                chosen,
                refined_verified_fitness: None,
                refinement_kept: true,
            });
        }
        if self.settings.shift_grid && !cancelled {
            // The result is measured on the cell centres (and refinement
            // climbs there), not on the last generation's lattice.
            let e = cache.evaluate(evaluator, std::slice::from_ref(&start.chromosome));
            start.fitness = e.first().map_or(0.0, fitness_of);
            start.record = e.first().and_then(|e| e.as_ref().ok().copied());
        }
        let (best, candidates) = if cancelled || self.settings.refine_max_evaluations == 0 {
            (start, 0)
        } else {
            on_phase(Phase::Refinement {
                max_evaluations: self.settings.refine_max_evaluations,
            });
            let r = coordinate_ascent(
                &self.space,
                &self.settings,
                evaluator,
                cache,
                &start.chromosome,
                start.fitness,
            );
            let record = match &r.evaluation {
                Some(e) => e.as_ref().ok().copied(),
                None => start.record,
            };
            let refined = Scored {
                chromosome: r.chromosome,
                fitness: r.fitness,
                record,
            };
            // Kept only if the verification fidelity agrees it is better.
            let keep = match (verifier, start_verified, reranking.as_mut()) {
                (Some(v), Some(before), Some(rr)) if refined.chromosome != start.chromosome => {
                    let after = rerank::verify_one(v, &refined.chromosome);
                    rr.refined_verified_fitness = Some(after);
                    rr.refinement_kept = after >= before;
                    rr.refinement_kept
                }
                _ => true,
            };
            (if keep { refined } else { start }, r.candidates)
        };
        DesignResult {
            best,
            ga_best,
            history: state.history.clone(),
            stop,
            last: state,
            evaluations: cache.evaluations(),
            refinement_candidates: candidates,
            reranking,
        }
    }
}

/// A generation's fitnesses as selection sees them, with the sizes behind
/// each where they were measured at the job's fidelity.
struct Scores {
    fitnesses: Vec<f64>,
    records: Vec<Option<FitnessRecord>>,
}

impl Scores {
    /// Every chromosome scored by one evaluator.
    fn of(evals: Vec<Evaluation>) -> Scores {
        Scores {
            fitnesses: evals.iter().map(fitness_of).collect(),
            records: evals.iter().map(|e| e.as_ref().ok().copied()).collect(),
        }
    }
}

/// The two evaluators of successive halving, with the settings each
/// scores one generation at.
struct Fidelities<'a, E: ?Sized> {
    evaluator: &'a E,
    evaluator_at: EstimatorSettings,
    screener: &'a dyn Evaluator,
    screener_at: EstimatorSettings,
}

/// One generation of successive halving, island by island
/// ([`crate::islands`]; one island is the whole population). The first
/// `elites(|I|)` chromosomes of island `I` (the elites carried over, best
/// first) are scored by `evaluator` at the job's fidelity; the others (the
/// new ones) are scored by `screener`, and the best `promoted_count(new)` of
/// an island's new ones there (earliest first on ties) are scored by
/// `evaluator` too. A promoted chromosome's fitness is its fitness at the
/// job's fidelity, `F_i`; one not promoted keeps its screening fitness
/// capped at the lowest promoted one of its island,
/// `f_i = min(s_i, min_{P(I)} F_j)`, so that it ranks below every promoted
/// chromosome of its island: the elites, the run's best and the re-ranking's
/// candidates are always measured at the job's fidelity, and no record is
/// kept for the others. Each fidelity is one batch over all islands. A pure
/// function of the population (the cache only saves work), so a resumed
/// run and the farm give the same generation. Each evaluator scores at the
/// settings given with it in `fidelities` (the generation's grid).
fn halving<E: Evaluator + ?Sized>(
    settings: &GaSettings,
    cache: &mut FitnessCache,
    fidelities: &Fidelities<'_, E>,
    pop: &[Chromosome],
    islands: &[Range<usize>],
    elites: impl Fn(usize) -> usize,
) -> Scores {
    // The new chromosomes of every island, in population order.
    let kept: Vec<usize> = islands
        .iter()
        .map(|r| elites(r.len()).min(r.len()))
        .collect();
    let new: Vec<usize> = islands
        .iter()
        .zip(&kept)
        .flat_map(|(r, &k)| r.start + k..r.end)
        .collect();
    let batch: Vec<Chromosome> = new.iter().map(|&i| pop[i].clone()).collect();
    let mut screened = vec![0.0; pop.len()];
    for (&i, e) in
        new.iter()
            .zip(cache.evaluate_at(fidelities.screener, &fidelities.screener_at, &batch))
    {
        screened[i] = fitness_of(&e);
    }
    let mut promoted: Vec<usize> = Vec::new();
    for (r, &k) in islands.iter().zip(&kept) {
        let first_new = r.start + k;
        promoted.extend(r.start..first_new);
        promoted.extend(
            ranking(&screened[first_new..r.end])
                .into_iter()
                .take(settings.promoted_count(r.end - first_new))
                .map(|i| first_new + i),
        );
    }
    promoted.sort_unstable();
    let batch: Vec<Chromosome> = promoted.iter().map(|&i| pop[i].clone()).collect();
    let evals = cache.evaluate_at(fidelities.evaluator, &fidelities.evaluator_at, &batch);
    let mut fitnesses = vec![0.0; pop.len()];
    let mut records = vec![None; pop.len()];
    let mut is_promoted = vec![false; pop.len()];
    for (&i, e) in promoted.iter().zip(&evals) {
        fitnesses[i] = fitness_of(e);
        records[i] = e.as_ref().ok().copied();
        is_promoted[i] = true;
    }
    for r in islands {
        let cap = r
            .clone()
            .filter(|&i| is_promoted[i])
            .map(|i| fitnesses[i])
            .fold(f64::INFINITY, f64::min);
        for i in r.clone().filter(|&i| !is_promoted[i]) {
            fitnesses[i] = screened[i].min(cap);
        }
    }
    Scores { fitnesses, records }
}

/// `state` scored again at the job's fidelity after the screening
/// generations: the same population with its new fitnesses, the best of
/// them as the run's best (screening fitnesses are not comparable), the
/// stall count from zero; the history as it was.
fn rescore(state: GenerationState, scores: Scores) -> GenerationState {
    let Scores { fitnesses, records } = scores;
    let top = ranking(&fitnesses)[0];
    let best = Scored {
        chromosome: state.population[top].clone(),
        fitness: fitnesses[top],
        record: records[top],
    };
    GenerationState {
        fitnesses,
        best,
        stall: 0,
        ..state
    }
}

/// The state of generation `generation` from the previous state and the
/// evaluated population. On one grid the run's best is the best fitness
/// seen, and it improves when a generation's champion beats it. On a
/// shifted grid (`shifted`, `ga.shift_grid`) fitnesses on different
/// lattices are not compared: the run's best is the generation's champion,
/// and it improves when the champion is a different chromosome from the
/// previous best (which, an elite, was scored on this lattice too and lost
/// to it). Within one lattice's generations the two rules agree.
fn advance(
    previous: Option<GenerationState>,
    generation: u64,
    population: Vec<Chromosome>,
    scores: Scores,
    shifted: bool,
) -> GenerationState {
    let Scores { fitnesses, records } = scores;
    let top = ranking(&fitnesses)[0];
    let mean = fitnesses.iter().sum::<f64>() / fitnesses.len() as f64;
    let champion = Scored {
        chromosome: population[top].clone(),
        fitness: fitnesses[top],
        record: records[top],
    };
    let stats = GenerationStats {
        generation,
        best: fitnesses[top],
        mean,
    };
    let (best, stall, mut history) = match previous {
        None => (champion, 0, Vec::new()),
        Some(p) if shifted => {
            let stall = if champion.chromosome == p.best.chromosome {
                p.stall + 1
            } else {
                0
            };
            (champion, stall, p.history)
        }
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
