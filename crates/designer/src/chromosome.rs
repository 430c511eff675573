//! A chromosome (the gene vector of one design) and its evaluation key.

use crate::rng::splitmix64;
use ftw_workspace::EstimatorSettings;
use serde::{Deserialize, Serialize};

/// The genes of one design, in the order of its [`crate::GeneSpace`].
///
/// A plain vector: the meaning of each position lives in the gene space, so a
/// chromosome can be stored, sent and compared without it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Chromosome {
    /// Gene values (radians for angles, metres for lengths).
    pub genes: Vec<f64>,
}

impl Chromosome {
    /// A chromosome from its gene values.
    pub fn new(genes: Vec<f64>) -> Chromosome {
        Chromosome { genes }
    }

    /// The key of this chromosome under the given estimator settings.
    pub fn key(&self, settings: &EstimatorSettings) -> EvalKey {
        EvalKey::new(self, settings)
    }
}

/// What identifies one fitness evaluation: the exact bits of every gene and of
/// the estimator settings. Two requests with equal keys have the same answer
/// (the estimator is deterministic), so a duplicate or retried result is
/// harmless and results can arrive in any order.
///
/// The key itself is exact (no collisions); [`EvalKey::digest`] is a 64-bit
/// summary for wire protocols and database indices.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct EvalKey {
    /// `f64::to_bits` of every gene.
    pub genes: Vec<u64>,
    /// `f64::to_bits` of the grid fraction.
    pub grid: u64,
    /// Orientation samples per cell.
    pub orientations: u64,
    /// Seed of the orientation samples.
    pub orientation_seed: u64,
    /// `f64::to_bits` of the grid shift along `r` and `z`.
    #[serde(default)]
    pub grid_shift: [u64; 2],
}

impl EvalKey {
    /// The key of `chromosome` under `settings`.
    pub fn new(chromosome: &Chromosome, settings: &EstimatorSettings) -> EvalKey {
        EvalKey {
            genes: chromosome.genes.iter().map(|g| g.to_bits()).collect(),
            grid: settings.grid.to_bits(),
            orientations: settings.orientations as u64,
            orientation_seed: settings.orientation_seed,
            grid_shift: settings.grid_shift.map(f64::to_bits),
        }
    }

    /// A stable 64-bit digest: SplitMix64 chained over the words
    /// `grid, orientations, orientation_seed, number of genes, gene bits...`
    /// (`h = splitmix64(h ^ word)`, starting from `h = 0`), then, for a
    /// shifted grid only, the two shift words (so the keys of the cell
    /// centres are those of before the shift existed). Fixed forever, so it
    /// may be persisted.
    pub fn digest(&self) -> u64 {
        let head = [
            self.grid,
            self.orientations,
            self.orientation_seed,
            self.genes.len() as u64,
        ];
        let shift: &[u64] = if self.grid_shift == [0, 0] {
            &[]
        } else {
            &self.grid_shift
        };
        head.iter()
            .chain(self.genes.iter())
            .chain(shift)
            .fold(0u64, |h, &w| splitmix64(h ^ w))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> EstimatorSettings {
        EstimatorSettings {
            grid: 0.1,
            orientations: 1,
            orientation_seed: 0,
            grid_shift: [0.0, 0.0],
        }
    }

    #[test]
    fn key_depends_on_every_gene_bit_and_the_settings() {
        let a = Chromosome::new(vec![0.5, 1.0]);
        let b = Chromosome::new(vec![0.5, f64::from_bits(1.0f64.to_bits() + 1)]);
        let s = settings();
        assert_eq!(a.key(&s), a.clone().key(&s));
        assert_ne!(a.key(&s), b.key(&s));
        assert_ne!(a.key(&s).digest(), b.key(&s).digest());
        let s2 = EstimatorSettings { grid: 0.05, ..s };
        assert_ne!(a.key(&s).digest(), a.key(&s2).digest());
        let shifted = EstimatorSettings {
            grid_shift: [0.25, 0.0],
            ..s
        };
        assert_ne!(a.key(&s), a.key(&shifted));
        assert_ne!(a.key(&s).digest(), a.key(&shifted).digest());
    }

    #[test]
    fn centred_digest_is_the_one_from_before_grid_shifts() {
        // The words of the original formula, chained by hand.
        let a = Chromosome::new(vec![0.5, 1.0]);
        let s = settings();
        let words = [
            0.1f64.to_bits(),
            1,
            0,
            2,
            0.5f64.to_bits(),
            1.0f64.to_bits(),
        ];
        let expected = words.iter().fold(0u64, |h, &w| splitmix64(h ^ w));
        assert_eq!(a.key(&s).digest(), expected);
    }
}
