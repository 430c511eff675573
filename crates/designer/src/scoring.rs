//! How a generation is scored and applied: its fitnesses ([`Scores`]) at
//! the run's fidelities on the generation's grid ([`Scoring`], with
//! successive halving, [`halving`]), and the run's state after it
//! ([`advance`]); shared by the design run's one-batch loop
//! ([`crate::designer`]) and the islands that advance on their own
//! ([`crate::island_pipeline`]).

use crate::chromosome::Chromosome;
use crate::evaluator::{fitness_of, Evaluation, FitnessRecord};
use crate::fidelity::FidelityPlan;
use crate::generation::{GenerationState, GenerationStats, Scored};
use crate::operators::ranking;
use crate::settings::GaSettings;
use crate::shifted_grid::shifted_settings;
use ftw_workspace::EstimatorSettings;
use std::ops::Range;

/// A generation's fitnesses as selection sees them, with the sizes behind
/// each where they were measured at the job's fidelity.
pub(crate) struct Scores {
    pub(crate) fitnesses: Vec<f64>,
    pub(crate) records: Vec<Option<FitnessRecord>>,
}

impl Scores {
    /// Every chromosome scored by one evaluator.
    pub(crate) fn of(evals: Vec<Evaluation>) -> Scores {
        Scores {
            fitnesses: evals.iter().map(fitness_of).collect(),
            records: evals.iter().map(|e| e.as_ref().ok().copied()).collect(),
        }
    }
}

/// How the generations of a run are scored: at the screening fidelity
/// below generation `screening`, then at the job's (with successive halving
/// when `halving`), each on its generation's grid
/// ([`shifted_settings`]).
pub(crate) struct Scoring<'a> {
    pub(crate) settings: &'a GaSettings,
    pub(crate) plan: FidelityPlan,
    pub(crate) screening: u64,
    pub(crate) halving: bool,
}

impl Scoring<'_> {
    /// Generation `generation`'s population `pop` scored, island by island
    /// where it halves (`islands`); `fresh`: an initial population (no
    /// elites). `eval` evaluates a batch at some settings (through a cache).
    pub(crate) fn score(
        &self,
        eval: &mut dyn FnMut(&EstimatorSettings, &[Chromosome]) -> Vec<Evaluation>,
        generation: u64,
        pop: &[Chromosome],
        islands: &[Range<usize>],
        fresh: bool,
    ) -> Scores {
        let at = |s: EstimatorSettings| shifted_settings(s, generation, self.settings);
        if generation < self.screening {
            return Scores::of(eval(&at(self.plan.screening), pop));
        }
        if !self.halving {
            return Scores::of(eval(&at(self.plan.search), pop));
        }
        let elites = |len| match fresh {
            true => 0,
            false => self.settings.elite_count(len),
        };
        let fidelities = Fidelities {
            search: at(self.plan.search),
            screening: at(self.plan.screening),
        };
        halving(self.settings, eval, &fidelities, pop, islands, elites)
    }
}

/// The settings successive halving scores one generation at (the
/// generation's grid).
pub(crate) struct Fidelities {
    pub(crate) search: EstimatorSettings,
    pub(crate) screening: EstimatorSettings,
}

/// One generation of successive halving, island by island
/// ([`crate::islands`]; one island is the whole population). The first
/// `elites(|I|)` chromosomes of island `I` (the elites carried over, best
/// first) are scored at the job's fidelity; the others (the new ones) at the
/// screening fidelity, and the best `promoted_count(new)` of an island's new
/// ones there (earliest first on ties) at the job's fidelity too. A promoted chromosome's fitness is its fitness at the
/// job's fidelity, `F_i`; one not promoted keeps its screening fitness
/// capped at the lowest promoted one of its island,
/// `f_i = min(s_i, min_{P(I)} F_j)`, so that it ranks below every promoted
/// chromosome of its island: the elites, the run's best and the re-ranking's
/// candidates are always measured at the job's fidelity, and no record is
/// kept for the others. Each fidelity is one batch over all islands. A pure
/// function of the population (the cache only saves work), so a resumed
/// run and the farm give the same generation. `eval` scores both
/// fidelities (through the cache), at the settings of `fidelities` (the
/// generation's grid).
pub(crate) fn halving(
    settings: &GaSettings,
    eval: &mut dyn FnMut(&EstimatorSettings, &[Chromosome]) -> Vec<Evaluation>,
    fidelities: &Fidelities,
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
    for (&i, e) in new.iter().zip(eval(&fidelities.screening, &batch)) {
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
    let evals = eval(&fidelities.search, &batch);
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

/// The state of generation `generation` from the previous state and the
/// evaluated population. On one grid the run's best is the best fitness
/// seen, and it improves when a generation's champion beats it. On a
/// shifted grid (`shifted`, `ga.shift_grid`) fitnesses on different
/// lattices are not compared: the run's best is the generation's champion,
/// and it improves when the champion is a different chromosome from the
/// previous best (which, an elite, was scored on this lattice too and lost
/// to it). Within one lattice's generations the two rules agree.
pub(crate) fn advance(
    mut previous: Option<GenerationState>,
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
    let (restarted_at, archive, archive_fitnesses, island_restarts) = match &mut previous {
        Some(p) => (
            std::mem::take(&mut p.restarted_at),
            std::mem::take(&mut p.archive),
            std::mem::take(&mut p.archive_fitnesses),
            std::mem::take(&mut p.island_restarts),
        ),
        None => Default::default(),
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
        restarted_at,
        archive,
        archive_fitnesses,
        island_restarts,
    }
}
