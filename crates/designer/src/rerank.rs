//! Re-ranking at the verification fidelity: what keeps a design the search
//! tuned to the cells of its own grid from becoming the result.
//!
//! A GA scores every candidate on one grid, and its best candidates are
//! those whose features fall luckily on that grid's cell centres (case 1 at
//! grid 0.04: 32.1% there, 25.5% at grid 0.01). So before refinement the
//! best `K` distinct designs of the final population (the run's best first)
//! are evaluated once more at the verification fidelity
//! ([`crate::FidelityPlan::verification`]), and refinement starts from the one that
//! scores best there; after refinement the refined design is verified too,
//! and kept only if it is at least as good there as where it started. Cost:
//! `K + 1` evaluations at the verification fidelity, about 4 search
//! evaluations each.

use crate::chromosome::Chromosome;
use crate::evaluator::{fitness_of, Evaluator};
use crate::polish::Polishing;
use ftw_workspace::EstimatorSettings;
use serde::{Deserialize, Serialize};

/// What the re-ranking did, for result.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reranking {
    /// Distinct designs re-evaluated at the verification fidelity.
    pub candidates: usize,
    /// Their search fitnesses, best first.
    pub search_fitness: Vec<f64>,
    /// Their fitnesses at the verification fidelity, in the same order.
    pub verified_fitness: Vec<f64>,
    /// The position (0 = the search's best) of the design refinement
    /// started from.
    pub chosen: usize,
    /// The refined design's fitness at the verification fidelity (`None`
    /// when refinement changed nothing or was off).
    pub refined_verified_fitness: Option<f64>,
    /// Whether the refined design was kept (else the chosen one is the
    /// result).
    pub refinement_kept: bool,
    /// What the polish did (`None` when off; `ga.polish`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polish: Option<Polishing>,
}

/// The best `k` distinct chromosomes with their search fitnesses: the
/// run's `best` first, then `population` by falling `fitnesses` (earliest
/// first on ties), each gene vector once.
pub(crate) fn top_distinct(
    best: (&Chromosome, f64),
    population: &[Chromosome],
    fitnesses: &[f64],
    k: usize,
) -> Vec<(Chromosome, f64)> {
    let mut order: Vec<usize> = (0..population.len()).collect();
    order.sort_by(|&a, &b| fitnesses[b].total_cmp(&fitnesses[a]).then(a.cmp(&b)));
    let mut out = vec![(best.0.clone(), best.1)];
    for i in order {
        if out.len() >= k {
            break;
        }
        let c = &population[i];
        if out.iter().any(|(s, _)| same_genes(s, c)) {
            continue;
        }
        out.push((c.clone(), fitnesses[i]));
    }
    out.truncate(k.max(1));
    out
}

fn same_genes(a: &Chromosome, b: &Chromosome) -> bool {
    a.genes.len() == b.genes.len()
        && a.genes
            .iter()
            .zip(&b.genes)
            .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The candidates' fitnesses at the verification fidelity `fine`, and the
/// index of the best (the earliest on ties, so the search's order decides).
pub(crate) fn verify_candidates<E: Evaluator + ?Sized>(
    evaluator: &E,
    fine: &EstimatorSettings,
    candidates: &[Chromosome],
) -> (Vec<f64>, usize) {
    let verified: Vec<f64> = evaluator
        .evaluate_at(fine, candidates)
        .iter()
        .map(fitness_of)
        .collect();
    let mut chosen = 0;
    for (i, v) in verified.iter().enumerate() {
        if *v > verified[chosen] {
            chosen = i;
        }
    }
    (verified, chosen)
}

/// The refined design's fitness at the verification fidelity `fine`.
pub(crate) fn verify_one<E: Evaluator + ?Sized>(
    evaluator: &E,
    fine: &EstimatorSettings,
    c: &Chromosome,
) -> f64 {
    evaluator
        .evaluate_at(fine, std::slice::from_ref(c))
        .first()
        .map_or(0.0, fitness_of)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(x: f64) -> Chromosome {
        Chromosome { genes: vec![x] }
    }

    #[test]
    fn the_candidates_are_distinct_best_first_and_start_with_the_runs_best() {
        let population = vec![c(1.0), c(2.0), c(2.0), c(3.0), c(4.0)];
        let fitnesses = vec![0.1, 0.5, 0.5, 0.4, 0.5];
        let best = c(9.0);
        let top = top_distinct((&best, 0.6), &population, &fitnesses, 4);
        let genes: Vec<f64> = top.iter().map(|s| s.0.genes[0]).collect();
        assert_eq!(genes, vec![9.0, 2.0, 4.0, 3.0]);
        assert_eq!(top[0].1, 0.6);
        assert_eq!(
            top_distinct((&best, 0.6), &population, &fitnesses, 1).len(),
            1
        );
    }
}
