//! The initial population: a seeded part from a [`Seeder`] and a uniformly
//! random part (DESIGN.md section 4: 75% and 25% by default).

use crate::chromosome::Chromosome;
use crate::genes::GeneSpace;
use crate::rng::{stream, Purpose};
use crate::settings::GaSettings;
use rand_chacha::ChaCha20Rng;

/// Makes the seeded part of an initial population.
///
/// The generator handed in is the job's (seed, generation 0, Seeding) stream;
/// an implementation must draw all its randomness from it (an expensive seeder
/// may draw one `u64` per chromosome first and then work in parallel, each
/// chromosome from its own `ChaCha20Rng::seed_from_u64`). The chromosomes are
/// repaired by the caller.
///
/// [`UniformSeeder`] is the simple implementation. The self-motion-manifold
/// seeder of DESIGN.md section 4 is a separate type implementing this trait,
/// added next to it.
pub trait Seeder {
    /// `count` chromosomes of `space`.
    fn seed(&self, space: &GeneSpace, count: usize, rng: &mut ChaCha20Rng) -> Vec<Chromosome>;
}

/// Seeds uniformly from the gene ranges (the same distribution as the random part).
#[derive(Debug, Clone, Copy, Default)]
pub struct UniformSeeder;

impl Seeder for UniformSeeder {
    fn seed(&self, space: &GeneSpace, count: usize, rng: &mut ChaCha20Rng) -> Vec<Chromosome> {
        (0..count).map(|_| space.sample_uniform(rng)).collect()
    }
}

/// Generation 0: `round(seeded_fraction x n)` chromosomes from `seeder` (stream
/// (seed, 0, Seeding)), then the rest uniformly random (stream (seed, 0,
/// Uniform)); every one repaired. A pure function of its arguments.
///
/// # Panics
/// If the seeder returns another number of chromosomes than asked for, or
/// chromosomes of the wrong length.
pub fn initial_population(
    space: &GeneSpace,
    settings: &GaSettings,
    seed: u64,
    seeder: &dyn Seeder,
) -> Vec<Chromosome> {
    let n = settings.population_size(space.free_count());
    let seeded = ((settings.seeded_fraction * n as f64).round() as usize).min(n);
    let mut pop = seeder.seed(space, seeded, &mut stream(seed, 0, Purpose::Seeding));
    assert_eq!(pop.len(), seeded, "seeder returned the wrong count");
    for c in &mut pop {
        space.repair(&mut c.genes);
    }
    let mut rng = stream(seed, 0, Purpose::Uniform);
    pop.extend((seeded..n).map(|_| space.sample_uniform(&mut rng)));
    pop
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_kinematics::TaskKind;

    #[test]
    fn initial_population_has_the_configured_size_and_is_reproducible() {
        let space = GeneSpace::new(3, TaskKind::PlanarPosition).unwrap();
        let s = GaSettings::default();
        let a = initial_population(&space, &s, 11, &UniformSeeder);
        assert_eq!(a.len(), 20 * 8);
        assert_eq!(a, initial_population(&space, &s, 11, &UniformSeeder));
        assert_ne!(a, initial_population(&space, &s, 12, &UniformSeeder));
    }

    struct Marker;
    impl Seeder for Marker {
        fn seed(&self, space: &GeneSpace, count: usize, _: &mut ChaCha20Rng) -> Vec<Chromosome> {
            vec![Chromosome::new(vec![0.5; space.len()]); count]
        }
    }

    #[test]
    fn seeded_fraction_of_the_initial_population_comes_from_the_seeder() {
        let space = GeneSpace::new(3, TaskKind::PlanarPosition).unwrap();
        let s = GaSettings {
            population: Some(41),
            ..GaSettings::default()
        };
        let pop = initial_population(&space, &s, 1, &Marker);
        let seeded = pop
            .iter()
            .filter(|c| c.genes[0] == 0.5 && c.genes[1] == 0.5)
            .count();
        assert_eq!(seeded, 31); // round(0.75 x 41)
        assert!(pop[..31].iter().all(|c| c.genes[0] == 0.5));
    }
}
