//! Coordinate-ascent refinement of the GA's best design (DESIGN.md section 4).

use crate::chromosome::Chromosome;
use crate::evaluator::{fitness_of, Evaluation, Evaluator, FitnessCache};
use crate::genes::GeneSpace;
use crate::settings::GaSettings;

/// The refined design and what it cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Refined {
    /// The best chromosome found (the start if nothing improved).
    pub chromosome: Chromosome,
    /// Its fitness.
    pub fitness: f64,
    /// Its evaluation (`None` when the start was never evaluated and no step improved).
    pub evaluation: Option<Evaluation>,
    /// Candidates looked up (cache hits included).
    pub candidates: usize,
}

/// Deterministic coordinate ascent from `start`:
///
/// each round builds, for every free gene `k` in order, the two candidates
/// `x +- step_k e_k` (repaired; `step_k` = step fraction x the gene's range),
/// evaluates them as one batch, and moves to the best candidate if it beats
/// the current fitness strictly (ties: lower gene index, then `+` before `-`).
/// Only one gene changes per move. A round without a move halves the step
/// fraction. Stops when the step fraction drops below `refine_min_step` or the
/// next round would exceed `refine_max_evaluations` candidates.
pub fn coordinate_ascent<E: Evaluator + ?Sized>(
    space: &GeneSpace,
    settings: &GaSettings,
    evaluator: &E,
    cache: &mut FitnessCache,
    start: &Chromosome,
    start_fitness: f64,
) -> Refined {
    let free = space.free_indices();
    let mut best = Refined {
        chromosome: start.clone(),
        fitness: start_fitness,
        evaluation: None,
        candidates: 0,
    };
    let mut step = settings.refine_initial_step;
    while step >= settings.refine_min_step
        && !free.is_empty()
        && best.candidates + 2 * free.len() <= settings.refine_max_evaluations
    {
        let mut batch = Vec::with_capacity(2 * free.len());
        for &k in &free {
            let g = &space.genes()[k];
            let delta = step * (g.hi - g.lo);
            for sign in [1.0, -1.0] {
                let mut genes = best.chromosome.genes.clone();
                genes[k] += sign * delta;
                space.repair(&mut genes);
                batch.push(Chromosome::new(genes));
            }
        }
        best.candidates += batch.len();
        let results = cache.evaluate(evaluator, &batch);
        let mut winner: Option<usize> = None;
        let mut winner_fitness = best.fitness;
        for (i, r) in results.iter().enumerate() {
            let f = fitness_of(r);
            if f > winner_fitness {
                winner = Some(i);
                winner_fitness = f;
            }
        }
        match winner {
            Some(i) => {
                best.chromosome = batch[i].clone();
                best.fitness = winner_fitness;
                best.evaluation = Some(results[i].clone());
            }
            None => step *= 0.5,
        }
    }
    best
}
