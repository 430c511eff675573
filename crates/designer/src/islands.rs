//! The island model: the population split into `ga.islands` sub-populations
//! that breed apart, each from its own random streams, with the best of each
//! island copied into the next one every `ga.migration_interval` generations
//! (a ring). With one island this is the plain GA of DESIGN.md section 4,
//! bit for bit. With `ga.island_restart_interval`, the weakest island starts
//! again from a fresh seeded population every so many generations
//! ([`island_restart_after`], [`restarted_island`]) and breeds apart until
//! another one does.
//!
//! Why: the basin a run ends in depends more on its seed than on any
//! fidelity policy (case 2 of docs/designer.md ends between 16.8% and 24.9%
//! verified over five seeds). Islands are several starts in one run; they
//! share the fitness cache, the stall rule (on the run's best) and the
//! re-ranking, and migration moves the search effort of a stuck island
//! towards a better basin. Embedded, a generation's islands are scored as
//! one batch per fidelity; on an evaluator that overlaps batches (the farm)
//! each island advances on its own ([`crate::island_pipeline`]), to the same
//! bits.
//!
//! Everything here is a pure function of (population, fitnesses, job seed,
//! generation), like [`crate::operators::next_generation`], so an island run
//! is reproducible, resumable and identical on the farm.

use crate::chromosome::Chromosome;
use crate::generation::IslandRestart;
use crate::genes::GeneSpace;
use crate::operators::{next_generation, ranking};
use crate::rng::splitmix64;
use crate::seeding::{initial_population, Seeder};
use crate::settings::GaSettings;
use std::ops::Range;

/// The index ranges of the islands of a population of `n` split into `k`:
/// consecutive blocks, the first `n mod k` of them one longer,
/// `|I_i| = floor(n / k) + [i < n mod k]`.
///
/// # Panics
/// If `k` is 0.
pub fn island_ranges(n: usize, k: usize) -> Vec<Range<usize>> {
    assert!(k > 0, "at least one island");
    let (q, r) = (n / k, n % k);
    let mut start = 0;
    (0..k)
        .map(|i| {
            let len = q + usize::from(i < r);
            let range = start..start + len;
            start += len;
            range
        })
        .collect()
}

/// The seed of island `i`'s random streams: the job seed for island 0 (so
/// one island is the plain GA), `splitmix64(job_seed ^ splitmix64(i))` for
/// the others.
pub fn island_seed(job_seed: u64, i: usize) -> u64 {
    if i == 0 {
        job_seed
    } else {
        splitmix64(job_seed ^ splitmix64(i as u64))
    }
}

/// The settings an island breeds with: the job's, with the island's size as
/// the population.
fn island_settings(settings: &GaSettings, len: usize) -> GaSettings {
    GaSettings {
        population: Some(len),
        ..*settings
    }
}

/// Generation 0 of every island, concatenated: island `i` is
/// [`initial_population`] of its size from [`island_seed`]`(seed, i)`.
pub fn initial_islands(
    space: &GeneSpace,
    settings: &GaSettings,
    seed: u64,
    seeder: &dyn Seeder,
) -> Vec<Chromosome> {
    let n = settings.population_size(space.free_count());
    island_ranges(n, settings.islands)
        .into_iter()
        .enumerate()
        .flat_map(|(i, r)| {
            initial_population(
                space,
                &island_settings(settings, r.len()),
                island_seed(seed, i),
                seeder,
            )
        })
        .collect()
}

/// The seed of restart `r` (1, 2, ...; `ga.restarts`):
/// `splitmix64(splitmix64(job_seed) ^ splitmix64(RESTART_TAG + r))`, a
/// stream of its own, neither the job's nor another job seed's.
pub fn restart_seed(job_seed: u64, r: usize) -> u64 {
    /// "restart" in ASCII, to keep these seeds apart from the islands'.
    const RESTART_TAG: u64 = 0x7265_7374_6172_7400;
    splitmix64(splitmix64(job_seed) ^ splitmix64(RESTART_TAG.wrapping_add(r as u64)))
}

/// The population of restart `r`: [`initial_islands`] from
/// [`restart_seed`]`(seed, r)` (each island seeded anew).
pub fn restart_islands(
    space: &GeneSpace,
    settings: &GaSettings,
    seed: u64,
    r: usize,
    seeder: &dyn Seeder,
) -> Vec<Chromosome> {
    initial_islands(space, settings, restart_seed(seed, r), seeder)
}

/// Whether the generation bred after `generation` receives migrants: with
/// more than one island and an interval `m > 0`, when `(generation + 1)` is a
/// multiple of `m`.
pub fn migrates(settings: &GaSettings, generation: u64) -> bool {
    let m = settings.migration_interval as u64;
    settings.islands > 1 && m > 0 && (generation + 1).is_multiple_of(m)
}

/// Ring migration on an evaluated population: the best chromosome of island
/// `i` (earliest on ties), with its fitness, replaces the worst of island
/// `i + 1 mod k` (latest on ties). All migrants are chosen before any is
/// placed.
pub fn migrate(ranges: &[Range<usize>], population: &mut [Chromosome], fitnesses: &mut [f64]) {
    let k = ranges.len();
    let best: Vec<usize> = ranges
        .iter()
        .map(|r| r.start + ranking(&fitnesses[r.clone()])[0])
        .collect();
    let migrants: Vec<(Chromosome, f64)> = best
        .iter()
        .map(|&b| (population[b].clone(), fitnesses[b]))
        .collect();
    for (i, (chromosome, fitness)) in migrants.into_iter().enumerate() {
        let to = &ranges[(i + 1) % k];
        let worst = to.start
            + *ranking(&fitnesses[to.clone()])
                .last()
                .expect("island of 2+");
        population[worst] = chromosome;
        fitnesses[worst] = fitness;
    }
}

/// The migrant island `to` receives after an evaluated generation (ring
/// migration, [`migrate`]): the best chromosome of the island before it
/// (`from`, earliest on ties) with its fitness.
pub fn migrant_from(from: &[Chromosome], from_fitnesses: &[f64]) -> (Chromosome, f64) {
    let b = ranking(from_fitnesses)[0];
    (from[b].clone(), from_fitnesses[b])
}

/// Island `i`'s generation after `generation`, from its own evaluated
/// population (`population`, `fitnesses`) and, when [`migrates`], the
/// migrant it receives ([`migrant_from`] of island `i - 1 mod k`), which
/// replaces its worst (latest on ties) before it breeds: the island's block
/// of [`next_islands`], and all an island needs to advance on its own.
pub fn breed_island(
    space: &GeneSpace,
    settings: &GaSettings,
    seed: u64,
    i: usize,
    (population, fitnesses): (&[Chromosome], &[f64]),
    migrant: Option<(Chromosome, f64)>,
    generation: u64,
) -> Vec<Chromosome> {
    let island = island_settings(settings, population.len());
    let Some((chromosome, fitness)) = migrant else {
        return next_generation(
            space,
            population,
            fitnesses,
            &island,
            island_seed(seed, i),
            generation,
        );
    };
    let mut pop = population.to_vec();
    let mut fit = fitnesses.to_vec();
    let worst = *ranking(&fit).last().expect("island of 2+");
    pop[worst] = chromosome;
    fit[worst] = fitness;
    next_generation(space, &pop, &fit, &island, island_seed(seed, i), generation)
}

/// Whether generation `generation + 1` restarts an island
/// (`ga.island_restart_interval = r`): with more than one island and `r > 0`,
/// when `generation + 1` is a multiple of `r`.
pub fn restarts_island(settings: &GaSettings, generation: u64) -> bool {
    let r = settings.island_restart_interval as u64;
    settings.islands > 1 && r > 0 && (generation + 1).is_multiple_of(r)
}

/// The island that starts again in the generation after an evaluated one
/// (`fitnesses`, islands `ranges`): of the islands other than `spared` (the
/// one restarted last), the one whose best fitness is lowest, the latest on
/// ties. A converged ring's islands share one best, and island 0 keeps it
/// (unless two islands are all and island 1 is spared).
///
/// # Panics
/// With fewer than two islands.
pub fn weakest_island(ranges: &[Range<usize>], fitnesses: &[f64], spared: Option<usize>) -> usize {
    assert!(ranges.len() > 1, "a restart needs two islands");
    let best = |r: &Range<usize>| {
        fitnesses[r.clone()]
            .iter()
            .copied()
            .fold(f64::MIN, f64::max)
    };
    let mut weakest: Option<(usize, f64)> = None;
    for (i, r) in ranges.iter().enumerate() {
        if Some(i) == spared {
            continue;
        }
        let b = best(r);
        if weakest.is_none_or(|(_, w)| b <= w) {
            weakest = Some((i, b));
        }
    }
    weakest.expect("two islands, one spared at most").0
}

/// The seed of the fresh population of the island restarted in generation
/// `generation`: `splitmix64(splitmix64(job_seed) ^ splitmix64(TAG +
/// generation))`, a stream of its own, neither an island's nor a run
/// restart's ([`restart_seed`]).
pub fn island_restart_seed(job_seed: u64, generation: u64) -> u64 {
    /// "isl rst" in ASCII, apart from the run restarts' tag.
    const ISLAND_RESTART_TAG: u64 = 0x6973_6c20_7273_7400;
    splitmix64(splitmix64(job_seed) ^ splitmix64(ISLAND_RESTART_TAG.wrapping_add(generation)))
}

/// The fresh population of `len` chromosomes of the island restarted in
/// generation `generation`: [`initial_population`] of that size from
/// [`island_restart_seed`]`(seed, generation)` with the job's seeder.
pub fn restarted_island(
    space: &GeneSpace,
    settings: &GaSettings,
    seed: u64,
    generation: u64,
    len: usize,
    seeder: &dyn Seeder,
) -> Vec<Chromosome> {
    initial_population(
        space,
        &island_settings(settings, len),
        island_restart_seed(seed, generation),
        seeder,
    )
}

/// The island restart of generation `generation + 1`, if it restarts one
/// ([`restarts_island`]): the [`weakest_island`] of the evaluated
/// generation `generation`, sparing `last`'s island.
pub fn island_restart_after(
    settings: &GaSettings,
    ranges: &[Range<usize>],
    fitnesses: &[f64],
    generation: u64,
    last: Option<IslandRestart>,
) -> Option<IslandRestart> {
    restarts_island(settings, generation).then(|| IslandRestart {
        generation: generation + 1,
        island: weakest_island(ranges, fitnesses, last.map(|l| l.island)),
    })
}

/// Whether island `i` receives its migrant in the generation bred after a
/// migration: not when it is the island restarted last (`latest`, this
/// generation's restart included), which breeds apart until another island
/// restarts.
pub fn receives_migrant(i: usize, latest: Option<IslandRestart>) -> bool {
    latest.is_none_or(|l| l.island != i)
}

/// The generation after `generation`: migration when [`migrates`], then each
/// island's [`next_generation`] from its own seed, concatenated; with island
/// restarts, the island [`island_restart_after`] chooses (sparing `last`,
/// the run's latest island restart) is a fresh population instead and the
/// restart is returned. Each island starts with its elites, best first.
/// Island by island ([`breed_island`]), which is [`migrate`] since every
/// migrant and every worst is chosen on the population before any is
/// placed.
pub fn next_islands(
    space: &GeneSpace,
    (population, fitnesses): (&[Chromosome], &[f64]),
    settings: &GaSettings,
    seed: u64,
    generation: u64,
    (seeder, last): (&dyn Seeder, Option<IslandRestart>),
) -> (Vec<Chromosome>, Option<IslandRestart>) {
    let ranges = island_ranges(population.len(), settings.islands);
    if ranges.len() == 1 {
        let next = next_generation(space, population, fitnesses, settings, seed, generation);
        return (next, None);
    }
    let k = ranges.len();
    let migrating = migrates(settings, generation);
    let restart = island_restart_after(settings, &ranges, fitnesses, generation, last);
    let latest = restart.or(last);
    let next = ranges
        .iter()
        .enumerate()
        .flat_map(|(i, r)| {
            if restart.is_some_and(|x| x.island == i) {
                return restarted_island(space, settings, seed, generation + 1, r.len(), seeder);
            }
            let migrant = (migrating && receives_migrant(i, latest)).then(|| {
                let from = ranges[(i + k - 1) % k].clone();
                migrant_from(&population[from.clone()], &fitnesses[from])
            });
            breed_island(
                space,
                settings,
                seed,
                i,
                (&population[r.clone()], &fitnesses[r.clone()]),
                migrant,
                generation,
            )
        })
        .collect();
    (next, restart)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_partition_the_population_into_near_equal_blocks() {
        assert_eq!(island_ranges(10, 1), vec![0..10]);
        assert_eq!(island_ranges(10, 3), vec![0..4, 4..7, 7..10]);
        assert_eq!(island_ranges(8, 4), vec![0..2, 2..4, 4..6, 6..8]);
    }

    #[test]
    fn island_zero_keeps_the_job_seed_and_the_others_differ() {
        assert_eq!(island_seed(7, 0), 7);
        let s: Vec<u64> = (0..5).map(|i| island_seed(7, i)).collect();
        for i in 0..5 {
            for j in 0..i {
                assert_ne!(s[i], s[j]);
            }
        }
        // Not the next job seed: island 1 of seed 1 is not seed 2's run.
        assert_ne!(island_seed(1, 1), 2);
    }

    #[test]
    fn migration_moves_each_best_into_the_next_islands_worst() {
        let c = |x: f64| Chromosome::new(vec![x]);
        let mut pop: Vec<Chromosome> = [0.1, 0.9, 0.5, 0.2, 0.3, 0.8]
            .iter()
            .map(|&x| c(x))
            .collect();
        let mut fit = vec![0.1, 0.9, 0.5, 0.2, 0.3, 0.8];
        let ranges = island_ranges(6, 3);
        migrate(&ranges, &mut pop, &mut fit);
        // Islands [0.1 0.9] [0.5 0.2] [0.3 0.8]: bests 0.9, 0.5, 0.8 go to
        // islands 1, 2, 0 in place of 0.2, 0.3, 0.1.
        assert_eq!(fit, vec![0.8, 0.9, 0.5, 0.9, 0.5, 0.8]);
        assert_eq!(pop[3], c(0.9));
    }
}
