//! The operators of one generation step (DESIGN.md section 4): elitism,
//! fitness-proportional stochastic universal sampling, two-point crossover,
//! uniform mutation, repair.

use crate::chromosome::Chromosome;
use crate::genes::GeneSpace;
use crate::rng::{below, shuffle, stream, uniform, unit, Purpose};
use crate::settings::GaSettings;
use rand_chacha::ChaCha20Rng;

/// Indices of the population sorted best first (ties: lower index first).
/// Non-finite or negative fitness counts as 0.
pub fn ranking(fitnesses: &[f64]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..fitnesses.len()).collect();
    idx.sort_by(|&a, &b| {
        sanitize(fitnesses[b])
            .total_cmp(&sanitize(fitnesses[a]))
            .then(a.cmp(&b))
    });
    idx
}

fn sanitize(f: f64) -> f64 {
    if f.is_finite() && f > 0.0 {
        f
    } else {
        0.0
    }
}

/// Stochastic universal sampling (Baker 1987): `count` indices chosen with
/// probability proportional to `weights`, by `count` equally spaced pointers
/// with one random offset. Each index `i` is chosen `floor(e_i)` or
/// `ceil(e_i)` times, `e_i = count w_i / sum w`. All-zero weights select
/// uniformly. The result is in index order; shuffle it before pairing.
pub fn stochastic_universal_sampling(
    weights: &[f64],
    count: usize,
    rng: &mut ChaCha20Rng,
) -> Vec<usize> {
    assert!(!weights.is_empty(), "selection from an empty population");
    let w: Vec<f64> = weights.iter().map(|&x| sanitize(x)).collect();
    let total: f64 = w.iter().sum();
    let w = if total > 0.0 {
        w
    } else {
        vec![1.0; weights.len()]
    };
    let total: f64 = w.iter().sum();
    let step = total / count as f64;
    let start = unit(rng) * step;
    let mut out = Vec::with_capacity(count);
    let (mut i, mut acc) = (0usize, w[0]);
    for k in 0..count {
        let pointer = start + k as f64 * step;
        while pointer >= acc && i + 1 < w.len() {
            i += 1;
            acc += w[i];
        }
        out.push(i);
    }
    out
}

/// Two-point crossover: two distinct cut points `c1 < c2` in `1..len` (one
/// point at `len` for two genes), children `a[..c1] b[c1..c2] a[c2..]` and
/// `b[..c1] a[c1..c2] b[c2..]`. With fewer than two genes the parents are copied.
pub fn two_point_crossover(a: &[f64], b: &[f64], rng: &mut ChaCha20Rng) -> (Vec<f64>, Vec<f64>) {
    let len = a.len();
    let (mut x, mut y) = (a.to_vec(), b.to_vec());
    if len < 2 {
        return (x, y);
    }
    let (c1, c2) = if len == 2 {
        (1, 2)
    } else {
        let p = 1 + below(rng, len - 1);
        let mut q = 1 + below(rng, len - 2);
        if q >= p {
            q += 1;
        }
        (p.min(q), p.max(q))
    };
    x[c1..c2].copy_from_slice(&b[c1..c2]);
    y[c1..c2].copy_from_slice(&a[c1..c2]);
    (x, y)
}

/// Replaces each free gene with probability `p` by a uniform value from its
/// range (one draw per free gene for the decision, one more when it fires).
pub fn mutate(space: &GeneSpace, genes: &mut [f64], p: f64, rng: &mut ChaCha20Rng) {
    for (x, g) in genes.iter_mut().zip(space.genes()) {
        if g.is_free() && unit(rng) < p {
            *x = uniform(rng, g.lo, g.hi);
        }
    }
}

/// The population of generation `generation + 1` from the evaluated
/// population of generation `generation`: a pure function of its arguments.
///
/// The elites (best first) come first, then the children in pair order.
/// Random streams: (seed, generation, Selection) for the parents and their
/// pairing, (seed, generation, Crossover) for the cut points, (seed,
/// generation, Mutation) for which children mutate and how. Every child is
/// repaired.
///
/// # Panics
/// If `population` is empty or `fitnesses` has another length.
pub fn next_generation(
    space: &GeneSpace,
    population: &[Chromosome],
    fitnesses: &[f64],
    settings: &GaSettings,
    seed: u64,
    generation: u64,
) -> Vec<Chromosome> {
    assert!(!population.is_empty(), "empty population");
    assert_eq!(
        population.len(),
        fitnesses.len(),
        "one fitness per chromosome"
    );
    let n = population.len();
    let elites = settings.elite_count(n);
    let children = n - elites;
    let pairs = children.div_ceil(2);

    let mut select = stream(seed, generation, Purpose::Selection);
    let mut parents = stochastic_universal_sampling(fitnesses, 2 * pairs, &mut select);
    shuffle(&mut select, &mut parents);

    let mut cross = stream(seed, generation, Purpose::Crossover);
    let mut kids: Vec<Vec<f64>> = Vec::with_capacity(2 * pairs);
    for pair in parents.chunks_exact(2) {
        let (x, y) = two_point_crossover(
            &population[pair[0]].genes,
            &population[pair[1]].genes,
            &mut cross,
        );
        kids.push(x);
        kids.push(y);
    }
    kids.truncate(children);

    let mut mutation = stream(seed, generation, Purpose::Mutation);
    let picked = (settings.mutation_fraction * children as f64).round() as usize;
    let mut order: Vec<usize> = (0..children).collect();
    shuffle(&mut mutation, &mut order);
    let mut chosen = order[..picked.min(children)].to_vec();
    chosen.sort_unstable();
    for i in chosen {
        mutate(
            space,
            &mut kids[i],
            settings.gene_mutation_probability,
            &mut mutation,
        );
    }

    let mut next: Vec<Chromosome> = ranking(fitnesses)[..elites]
        .iter()
        .map(|&i| population[i].clone())
        .collect();
    for mut genes in kids {
        space.repair(&mut genes);
        next.push(Chromosome::new(genes));
    }
    next
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_kinematics::TaskKind;

    #[test]
    fn sus_counts_are_floor_or_ceil_of_expectation() {
        let w = [1.0, 2.0, 3.0, 4.0, 0.0];
        for seed in 0..50 {
            let mut rng = stream(seed, 0, Purpose::Selection);
            let picks = stochastic_universal_sampling(&w, 37, &mut rng);
            for (i, &wi) in w.iter().enumerate() {
                let e = 37.0 * wi / 10.0;
                let c = picks.iter().filter(|&&p| p == i).count() as f64;
                assert!(c >= e.floor() && c <= e.ceil(), "index {i}: {c} vs {e}");
            }
        }
    }

    #[test]
    fn sus_with_all_zero_fitness_selects_uniformly() {
        let mut rng = stream(1, 0, Purpose::Selection);
        let picks = stochastic_universal_sampling(&[0.0; 4], 8, &mut rng);
        for i in 0..4 {
            assert_eq!(picks.iter().filter(|&&p| p == i).count(), 2);
        }
    }

    #[test]
    fn crossover_swaps_one_inner_segment() {
        let a: Vec<f64> = (0..9).map(f64::from).collect();
        let b: Vec<f64> = (0..9).map(|i| -f64::from(i) - 1.0).collect();
        let mut rng = stream(2, 0, Purpose::Crossover);
        let mut cut_hist = [0usize; 10];
        for _ in 0..2000 {
            let (x, y) = two_point_crossover(&a, &b, &mut rng);
            let from_b: Vec<bool> = x.iter().map(|v| *v < 0.0).collect();
            for i in 0..9 {
                // Complementary children.
                assert_eq!(y[i] < 0.0, !from_b[i]);
            }
            // Exactly one contiguous run from b, not touching gene 0.
            let first = from_b.iter().position(|&f| f).expect("non-empty segment");
            let last = from_b.iter().rposition(|&f| f).unwrap();
            assert!(first >= 1);
            assert!(from_b[first..=last].iter().all(|&f| f));
            cut_hist[first] += 1;
        }
        // The first cut point takes every value 1..=7 (8 only as a single gene at the end).
        assert!(cut_hist[1..8].iter().all(|&c| c > 50), "{cut_hist:?}");
    }

    #[test]
    fn mutation_rate_matches_fraction_times_gene_probability() {
        let space = GeneSpace::new(4, TaskKind::SpatialPosition).unwrap();
        let settings = GaSettings {
            mutation_fraction: 0.4,
            gene_mutation_probability: 0.05,
            elite_fraction: 0.0,
            ..GaSettings::default()
        };
        // Identical parents: any changed gene is a mutation (crossover is then a no-op).
        let mut rng = stream(5, 0, Purpose::Uniform);
        let parent = space.sample_uniform(&mut rng);
        let pop = vec![parent.clone(); 1000];
        let fit = vec![1.0; 1000];
        let next = next_generation(&space, &pop, &fit, &settings, 9, 0);
        let mutated_children = next.iter().filter(|c| c.genes != parent.genes).count();
        // 400 picked children, each changed with probability 1 - 0.95^19 (sd about 10).
        let expect_children = 400.0 * (1.0 - 0.95f64.powi(19));
        assert!(
            (mutated_children as f64 - expect_children).abs() < 30.0,
            "{mutated_children} vs {expect_children}"
        );
        // Kinematic genes (alpha, l, d; repair never couples them): 0.05 x 12 per
        // picked child, 240 in all (sd about 15).
        let kinematic: Vec<usize> = space
            .genes()
            .iter()
            .enumerate()
            .filter(|(_, g)| {
                !matches!(
                    g.role,
                    crate::GeneRole::Lower(_) | crate::GeneRole::Upper(_)
                )
            })
            .map(|(i, _)| i)
            .collect();
        assert_eq!(kinematic.len(), 12);
        let changed: usize = next
            .iter()
            .map(|c| {
                kinematic
                    .iter()
                    .filter(|&&i| c.genes[i] != parent.genes[i])
                    .count()
            })
            .sum();
        assert!((changed as f64 - 240.0).abs() < 50.0, "{changed}");
    }

    #[test]
    fn elites_pass_unchanged_best_first() {
        let space = GeneSpace::new(3, TaskKind::PlanarPosition).unwrap();
        let mut rng = stream(5, 0, Purpose::Uniform);
        let pop: Vec<Chromosome> = (0..40).map(|_| space.sample_uniform(&mut rng)).collect();
        let fit: Vec<f64> = (0..40).map(|i| f64::from(i) / 40.0).collect();
        let next = next_generation(&space, &pop, &fit, &GaSettings::default(), 1, 3);
        assert_eq!(next.len(), 40);
        assert_eq!(next[0], pop[39]);
        assert_eq!(next[1], pop[38]);
    }

    #[test]
    fn selection_prefers_fitter_parents() {
        // Two distinct chromosomes, fitness 3:1; children are mixtures, count genes by origin.
        let space = GeneSpace::new(3, TaskKind::PlanarPosition).unwrap();
        let a = Chromosome::new(vec![0.9, 1.0, 0.9, -1.0, 1.0, 0.9, -1.0, 1.0]);
        let b = Chromosome::new(vec![0.1, 2.0, 0.1, -2.0, 2.0, 0.1, -2.0, 2.0]);
        let mut pop = vec![a.clone(); 500];
        pop.extend(vec![b; 500]);
        let mut fit = vec![3.0; 500];
        fit.extend(vec![1.0; 500]);
        let settings = GaSettings {
            elite_fraction: 0.0,
            mutation_fraction: 0.0,
            ..GaSettings::default()
        };
        let next = next_generation(&space, &pop, &fit, &settings, 4, 0);
        let from_a: usize = next
            .iter()
            .map(|c| c.genes.iter().zip(&a.genes).filter(|(x, y)| x == y).count())
            .sum();
        let share = from_a as f64 / (1000.0 * 8.0);
        assert!((share - 0.75).abs() < 0.02, "{share}");
    }
}
