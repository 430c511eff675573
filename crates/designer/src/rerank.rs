//! Re-ranking at the verification fidelity: what keeps a design the search
//! tuned to the cells of its own grid from becoming the result.
//!
//! A GA scores every candidate on one grid, and its best candidates are
//! those whose features fall luckily on that grid's cell centres (case 1 at
//! grid 0.04: 32.1% there, 25.5% at grid 0.01). So before refinement the
//! best `K` distinct designs of the final population (the run's best first)
//! are evaluated once more at the verification fidelity
//! ([`verification_settings`]), and refinement starts from the one that
//! scores best there; after refinement the refined design is verified too,
//! and kept only if it is at least as good there as where it started. Cost:
//! `K + 1` evaluations at the verification fidelity, about 4 search
//! evaluations each.

use crate::chromosome::Chromosome;
use crate::evaluator::{fitness_of, Evaluator};
use ftw_workspace::EstimatorSettings;
use serde::{Deserialize, Serialize};

/// The verification fidelity of a design searched at `search`, for a
/// planar (`planar = true`) or spatial task: a quarter of the grid for a
/// planar task and half for a spatial one (a planar estimate costs about
/// `1 / grid`, a spatial one at least `1 / grid^2`, so either costs about 4
/// search evaluations), as many orientation samples, and an orientation
/// seed the search never used (`seed + 1`: other spatial-pose samples, and
/// planar-pose samples turned off the search's). A design's headline ratio
/// is measured here.
pub fn verification_settings(search: &EstimatorSettings, planar: bool) -> EstimatorSettings {
    EstimatorSettings {
        grid: search.grid / if planar { 4.0 } else { 2.0 },
        orientations: search.orientations,
        orientation_seed: search.orientation_seed.wrapping_add(1),
        grid_shift: [0.0, 0.0],
    }
}

/// The screening fidelity of a job searched at `search`: twice the grid
/// (at most 0.5) and a quarter of the orientation samples (at least 1),
/// same seed. A planar estimate there costs about half a search
/// evaluation, a spatial one a quarter or less; used for the first
/// `ga.screening_generations` generations.
pub fn screening_settings(search: &EstimatorSettings) -> EstimatorSettings {
    EstimatorSettings {
        grid: (search.grid * 2.0).min(ftw_workspace::estimator::GRID_RANGE.1),
        orientations: (search.orientations / 4).max(1),
        orientation_seed: search.orientation_seed,
        grid_shift: search.grid_shift,
    }
}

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

/// The candidates' fitnesses at the verification fidelity, and the index
/// of the best (the earliest on ties, so the search's order decides).
pub(crate) fn verify_candidates<V: Evaluator + ?Sized>(
    verifier: &V,
    candidates: &[Chromosome],
) -> (Vec<f64>, usize) {
    let verified: Vec<f64> = verifier
        .evaluate(candidates)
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

/// The refined design's fitness at the verification fidelity.
pub(crate) fn verify_one<V: Evaluator + ?Sized>(verifier: &V, c: &Chromosome) -> f64 {
    verifier
        .evaluate(std::slice::from_ref(c))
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

    #[test]
    fn the_verification_fidelity_is_finer_and_sees_other_orientations() {
        let search = EstimatorSettings {
            grid: 0.04,
            orientations: 25,
            orientation_seed: 0,
            grid_shift: [0.0, 0.0],
        };
        let planar = verification_settings(&search, true);
        assert_eq!(
            (planar.grid, planar.orientations, planar.orientation_seed),
            (0.01, 25, 1)
        );
        let spatial = verification_settings(&search, false);
        assert_eq!(spatial.grid, 0.02);
        let wrap = EstimatorSettings {
            orientation_seed: u64::MAX,
            ..search
        };
        assert_eq!(verification_settings(&wrap, false).orientation_seed, 0);
    }
}
