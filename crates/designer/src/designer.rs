//! The design run: initial population, evaluation, next generation, stall
//! rule, then re-ranking, refinement and the verification fidelity of the
//! result, at the fidelities of one [`FidelityPlan`] and with one
//! [`Evaluator`]; driven by a caller (the CLI, the Python package, the farm)
//! through an [`Observer`] that may persist each generation and resume from
//! it.

use crate::chromosome::Chromosome;
use crate::evaluator::{fitness_of, Evaluator, FitnessCache};
use crate::fidelity::FidelityPlan;
use crate::generation::{GenerationState, GenerationStats, Scored};
use crate::genes::{GeneError, GeneSpace};
use crate::island_pipeline::{advance_islands, Advanced, IslandRun};
use crate::islands::{initial_islands, island_ranges, next_islands, restart_islands};
use crate::observer::{Observer, Phase};
use crate::operators::ranking;
use crate::polish::Polishing;
use crate::refine::coordinate_ascent;
use crate::rerank::{self, Reranking};
use crate::scoring::{advance, Scores, Scoring};
use crate::seeding::{Seeder, UniformSeeder};
use crate::settings::{GaSettings, Polish, SettingsError};
use crate::shifted_grid::shifted_settings;
use ftw_workspace::EstimatorSettings;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;
use thiserror::Error;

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
    /// The re-ranking at the verification fidelity (`None` when off, and
    /// for a search alone, [`Designer::search`]).
    pub reranking: Option<Reranking>,
    /// The fidelities the run measured at (a search alone used only its
    /// `search`); the result's files are rendered from them.
    pub plan: FidelityPlan,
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
/// saved [`GenerationState`]. Drive it with [`Designer::run`] (or, for
/// the GA and refinement alone, [`Designer::search`]).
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

    /// The design run, at the fidelities of the plan of the evaluator's
    /// settings ([`FidelityPlan::new`]), all measured by `evaluator`
    /// ([`Evaluator::evaluate_at`]): the first `ga.screening_generations`
    /// generations at the screening fidelity, then the population scored
    /// again at the job's and the GA to its stop rule (with
    /// `ga.promoted_fraction` below 1, every generation screened and only
    /// its best share scored at the job's fidelity: successive halving, see
    /// `scoring::halving`); then the best `ga.rerank` distinct designs of the last
    /// generation re-evaluated at the verification fidelity, refinement by
    /// coordinate ascent from the best of them there, and the refined design
    /// kept only if the verification fidelity scores it at least as high
    /// (see [`crate::rerank`]). `observer` sees every newly evaluated
    /// generation (not the resumed one) and may stop the run (a cancelled
    /// run is not refined), and hears of each [`Phase`] as it starts.
    pub fn run<E: Evaluator + ?Sized>(
        &self,
        evaluator: &E,
        observer: &mut dyn Observer,
    ) -> DesignResult {
        let plan = FidelityPlan::new(evaluator.settings(), self.space.task());
        self.run_inner(evaluator, plan, true, observer)
    }

    /// The GA to its stop rule and the refinement of its best, all at the
    /// evaluator's own fidelity: no screening, halving or re-ranking (the
    /// seed study's runs). `on_generation` is as [`Observer::generation`].
    pub fn search<E, F>(&self, evaluator: &E, mut on_generation: F) -> DesignResult
    where
        E: Evaluator + ?Sized,
        F: FnMut(&GenerationState) -> ControlFlow<()>,
    {
        let plan = FidelityPlan::new(evaluator.settings(), self.space.task());
        self.run_inner(evaluator, plan, false, &mut on_generation)
    }

    /// The run at the fidelities of `plan`; `planned` false is a search
    /// alone (only `plan.search` is used).
    fn run_inner<E: Evaluator + ?Sized>(
        &self,
        evaluator: &E,
        plan: FidelityPlan,
        planned: bool,
        observer: &mut dyn Observer,
    ) -> DesignResult {
        let mut cache = FitnessCache::new();
        // Generations below this one are scored at the screening fidelity.
        let screening = if planned {
            self.settings.screening_generations as u64
        } else {
            0
        };
        let scoring = Scoring {
            settings: &self.settings,
            plan,
            screening,
            halving: planned && self.settings.promoted_fraction < 1.0,
        };
        let n = self.settings.population_size(self.space.free_count());
        let islands = island_ranges(n, self.settings.islands);
        let shift = self.settings.shift_grid;
        // A fidelity's settings on generation `t`'s grid.
        let at = |s: EstimatorSettings, t: u64| shifted_settings(s, t, &self.settings);
        // `fresh`: `pop` is an initial population (generation 0 or a
        // restart), which has no elites.
        let score = |cache: &mut FitnessCache, generation: u64, pop: &[Chromosome], fresh: bool| {
            scoring.score(
                &mut |s, b| cache.evaluate_at(evaluator, s, b),
                generation,
                pop,
                &islands,
                fresh,
            )
        };
        let next = self.start.as_ref().map_or(0, |s| s.generation + 1);
        let screened = next < screening;
        observer.phase(if screened {
            Phase::Screening {
                generations: self.settings.screening_generations,
                fidelity: plan.screening,
            }
        } else {
            Phase::Search {
                fidelity: plan.search,
            }
        });
        let mut state = match &self.start {
            Some(s) => s.clone(),
            None => {
                let pop =
                    initial_islands(&self.space, &self.settings, self.seed, self.seeder.as_ref());
                let evals = score(&mut cache, 0, &pop, true);
                let state = advance(None, 0, pop, evals, shift);
                if observer.generation(&state).is_break() {
                    return self.finish(
                        evaluator,
                        (plan, planned),
                        &mut cache,
                        state,
                        StopReason::Cancelled,
                        observer,
                    );
                }
                state
            }
        };
        // Whether the generation after a state is bred from it as usual:
        // not past the cap, not stalled (a stop or a restart), not the
        // switch from the screening fidelity.
        let breeds_next = |state: &GenerationState| {
            let next = state.generation + 1;
            next < self.settings.max_generations as u64
                && !(state.stall >= self.settings.stall_generations && next >= screening)
                && next != screening
        };
        let pipeline = evaluator.concurrent().filter(|_| islands.len() > 1);
        let stop = loop {
            if state.generation + 1 >= self.settings.max_generations as u64 {
                break StopReason::MaxGenerations;
            }
            let stalled =
                state.stall >= self.settings.stall_generations && state.generation + 1 >= screening;
            let done = state.restarted_at.len();
            if stalled && done >= self.settings.restarts {
                break StopReason::Stalled;
            }
            // A restart: a new initial population in place of the stop. Not
            // on the last screened generation: the switch below scores it
            // again at the job's fidelity (a best of the screening fidelity
            // is not comparable) and starts the stall count anew.
            if stalled && state.generation + 1 > screening {
                let pop = restart_islands(
                    &self.space,
                    &self.settings,
                    self.seed,
                    done + 1,
                    self.seeder.as_ref(),
                );
                let generation = state.generation + 1;
                let evals = score(&mut cache, generation, &pop, true);
                state = restarted(state, generation, pop, evals, self.settings.rerank);
                if observer.generation(&state).is_break() {
                    break StopReason::Cancelled;
                }
                continue;
            }
            if state.generation + 1 == screening {
                // The schedule's switch: the population at the job's fidelity.
                let evals = cache.evaluate_at(
                    evaluator,
                    &at(plan.search, state.generation),
                    &state.population,
                );
                state = rescore(state, Scores::of(evals));
                if screened {
                    observer.phase(Phase::Search {
                        fidelity: plan.search,
                    });
                }
            }
            if let Some(concurrent) = pipeline {
                let run = IslandRun {
                    space: &self.space,
                    settings: &self.settings,
                    seed: self.seed,
                    seeder: self.seeder.as_ref(),
                    scoring: &scoring,
                    islands: &islands,
                    shift,
                    breeds_next: &breeds_next,
                };
                match advance_islands(&run, concurrent, &mut cache, state, observer) {
                    Advanced::Until(s) => state = s,
                    Advanced::Cancelled(s) => {
                        state = s;
                        break StopReason::Cancelled;
                    }
                }
                continue;
            }
            let (pop, island_restart) = next_islands(
                &self.space,
                (&state.population, &state.fitnesses),
                &self.settings,
                self.seed,
                state.generation,
                (self.seeder.as_ref(), state.island_restarts.last().copied()),
            );
            let generation = state.generation + 1;
            let evals = score(&mut cache, generation, &pop, false);
            state = advance(Some(state), generation, pop, evals, shift);
            state.island_restarts.extend(island_restart);
            if observer.generation(&state).is_break() {
                break StopReason::Cancelled;
            }
        };
        self.finish(
            evaluator,
            (plan, planned),
            &mut cache,
            state,
            stop,
            observer,
        )
    }

    /// After the generations: the re-ranking (when `planned`), the
    /// refinement, and the announcement of the verification.
    fn finish<E: Evaluator + ?Sized>(
        &self,
        evaluator: &E,
        (plan, planned): (FidelityPlan, bool),
        cache: &mut FitnessCache,
        state: GenerationState,
        stop: StopReason,
        observer: &mut dyn Observer,
    ) -> DesignResult {
        let ga_best = state.best.clone();
        let cancelled = stop == StopReason::Cancelled;
        // Re-ranking: the start of refinement is the best of the top
        // designs at the verification fidelity.
        let reranked = planned && !cancelled && self.settings.rerank > 0;
        let mut reranking = None;
        let mut start = ga_best.clone();
        let mut start_verified = None;
        // The re-ranked designs with their verification fitnesses.
        let mut reranked_designs: Vec<(Chromosome, f64)> = Vec::new();
        if reranked {
            // The last generation, then what restarts archived.
            let population = [&state.population[..], &state.archive[..]].concat();
            let fitnesses = [&state.fitnesses[..], &state.archive_fitnesses[..]].concat();
            let candidates = rerank::top_distinct(
                (&ga_best.chromosome, ga_best.fitness),
                &population,
                &fitnesses,
                self.settings.rerank,
            );
            observer.phase(Phase::Reranking {
                candidates: candidates.len(),
                fidelity: plan.verification,
            });
            let chromosomes: Vec<Chromosome> = candidates.iter().map(|c| c.0.clone()).collect();
            let (verified, chosen) =
                rerank::verify_candidates(evaluator, &plan.verification, &chromosomes);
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
            reranked_designs = candidates
                .iter()
                .zip(&verified)
                .map(|(c, v)| (c.0.clone(), *v))
                .collect();
            reranking = Some(Reranking {
                candidates: candidates.len(),
                search_fitness: candidates.iter().map(|c| c.1).collect(),
                verified_fitness: verified,
                chosen,
                refined_verified_fitness: None,
                refinement_kept: true,
                polish: None,
            });
        }
        if self.settings.shift_grid && !cancelled {
            // The result is measured on the cell centres (and refinement
            // climbs there), not on the last generation's lattice.
            let e = cache.evaluate(evaluator, std::slice::from_ref(&start.chromosome));
            start.fitness = e.first().map_or(0.0, fitness_of);
            start.record = e.first().and_then(|e| e.as_ref().ok().copied());
        }
        let polished = planned && !cancelled && self.settings.polish != Polish::Off;
        if polished && self.settings.refine_max_evaluations == 0 {
            observer.phase(Phase::Refinement {
                max_evaluations: self.settings.polish_max_evaluations,
                fidelity: plan.search,
            });
        }
        let (best, candidates) = if cancelled || self.settings.refine_max_evaluations == 0 {
            (start, 0)
        } else {
            observer.phase(Phase::Refinement {
                max_evaluations: self.settings.refine_max_evaluations
                    + if polished {
                        self.settings.polish_max_evaluations
                    } else {
                        0
                    },
                fidelity: plan.search,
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
            let keep = match (start_verified, reranking.as_mut()) {
                (Some(before), Some(rr)) if refined.chromosome != start.chromosome => {
                    let after =
                        rerank::verify_one(evaluator, &plan.verification, &refined.chromosome);
                    rr.refined_verified_fitness = Some(after);
                    rr.refinement_kept = after >= before;
                    rr.refinement_kept
                }
                _ => true,
            };
            (if keep { refined } else { start }, r.candidates)
        };
        let best = if polished {
            self.polish(
                evaluator,
                &plan,
                cache,
                best,
                &reranked_designs,
                &mut reranking,
            )
        } else {
            best
        };
        if planned && !cancelled {
            observer.phase(Phase::Verification {
                fidelity: plan.verification,
            });
        }
        DesignResult {
            best,
            ga_best,
            history: state.history.clone(),
            stop,
            last: state,
            evaluations: cache.evaluations(),
            refinement_candidates: candidates,
            reranking,
            plan,
        }
    }
}

impl Designer {
    /// The polish after refinement (`ga.polish`, see [`crate::polish`]):
    /// from `best` and the best other re-ranked designs by their
    /// verification fitness (`reranked`, the re-ranking's designs with
    /// theirs), `ga.polish_starts` in all; each polished design that moved
    /// is verified, and the best of them is the result if the verification
    /// fidelity scores it higher than `best`. Recorded in
    /// `reranking` (made here when the re-ranking was off).
    fn polish<E: Evaluator + ?Sized>(
        &self,
        evaluator: &E,
        plan: &FidelityPlan,
        cache: &mut FitnessCache,
        best: Scored,
        reranked: &[(Chromosome, f64)],
        reranking: &mut Option<Reranking>,
    ) -> Scored {
        // The design after refinement at the verification fidelity: known
        // when the re-ranking measured it or refinement's check did.
        let best_verified = match reranking.as_ref() {
            Some(rr) => match (rr.refined_verified_fitness, rr.refinement_kept) {
                (Some(v), true) => v,
                _ => reranked[rr.chosen].1,
            },
            None => rerank::verify_one(evaluator, &plan.verification, &best.chromosome),
        };
        // The other starts: the re-ranked designs best verified first
        // (earliest on ties), each once, the result's own left out.
        let mut order: Vec<usize> = (0..reranked.len()).collect();
        order.sort_by(|&a, &b| reranked[b].1.total_cmp(&reranked[a].1).then(a.cmp(&b)));
        let mut starts: Vec<Chromosome> = vec![best.chromosome.clone()];
        let mut starts_verified = vec![best_verified];
        for i in order {
            if starts.len() >= self.settings.polish_starts {
                break;
            }
            let c = &reranked[i].0;
            if starts.iter().any(|s| s.genes == c.genes) {
                continue;
            }
            starts.push(c.clone());
            starts_verified.push(reranked[i].1);
        }
        // Their fitnesses at the search fidelity (cached: each was evaluated
        // there, on the centres too with a shifted grid).
        let fitness: Vec<f64> = cache
            .evaluate(evaluator, &starts)
            .iter()
            .map(fitness_of)
            .collect();
        let mut pairs: Vec<(Chromosome, f64)> = starts.iter().cloned().zip(fitness).collect();
        pairs[0].1 = best.fitness;
        let polished =
            crate::polish::nelder_mead(&self.space, &self.settings, evaluator, cache, &pairs);
        // The polished designs that moved, verified as one batch.
        let moved: Vec<usize> = (0..polished.len())
            .filter(|&i| polished[i].chromosome.genes != starts[i].genes)
            .collect();
        let batch: Vec<Chromosome> = moved
            .iter()
            .map(|&i| polished[i].chromosome.clone())
            .collect();
        let mut verified = starts_verified.clone();
        if !batch.is_empty() {
            for (&i, e) in moved
                .iter()
                .zip(evaluator.evaluate_at(&plan.verification, &batch))
            {
                verified[i] = fitness_of(&e);
            }
        }
        // The best verified of the designs that moved (the earliest start
        // on ties), kept only if the verification fidelity scores it higher
        // than the design before the polish (a move the search fidelity
        // cannot tell from its start leaves the result as it was).
        let mut chosen = moved.first().copied().unwrap_or(0);
        for &i in &moved {
            if verified[i] > verified[chosen] {
                chosen = i;
            }
        }
        let kept = !moved.is_empty() && verified[chosen] > best_verified;
        let record = Polishing {
            start_verified_fitness: starts_verified,
            search_fitness: polished.iter().map(|p| p.fitness).collect(),
            verified_fitness: verified,
            chosen,
            kept,
            candidates: polished.iter().map(|p| p.candidates).sum(),
        };
        let rr = reranking.get_or_insert_with(|| Reranking {
            candidates: 0,
            search_fitness: Vec::new(),
            verified_fitness: Vec::new(),
            chosen: 0,
            refined_verified_fitness: None,
            refinement_kept: true,
            polish: None,
        });
        rr.polish = Some(record);
        if !kept {
            return best;
        }
        let p = &polished[chosen];
        let record = match &p.evaluation {
            Some(e) => e.as_ref().ok().copied(),
            None => cache
                .evaluate(evaluator, std::slice::from_ref(&p.chromosome))
                .first()
                .and_then(|e| e.as_ref().ok().copied()),
        };
        Scored {
            chromosome: p.chromosome.clone(),
            fitness: p.fitness,
            record,
        }
    }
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

/// The state of generation `generation`, a restart (`ga.restarts`): the
/// new population `population` scored, the run's best kept (or beaten, as
/// in [`advance`]), the stall count from zero, `generation` added to the
/// restarts and the best `rerank` distinct designs of the replaced
/// population to the archive.
fn restarted(
    state: GenerationState,
    generation: u64,
    population: Vec<Chromosome>,
    scores: Scores,
    rerank: usize,
) -> GenerationState {
    let replaced = rerank::top_distinct(
        (&state.best.chromosome, state.best.fitness),
        &state.population,
        &state.fitnesses,
        rerank.max(1),
    );
    let mut next = advance(Some(state), generation, population, scores, false);
    next.stall = 0;
    next.restarted_at.push(generation);
    for (c, f) in replaced {
        next.archive.push(c);
        next.archive_fitnesses.push(f);
    }
    next
}
