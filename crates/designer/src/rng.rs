//! The random streams of a job: one `ChaCha20Rng` per (job seed, generation,
//! purpose), derived by a fixed function so that any process can recreate it.
//!
//! Derivation (stable; changing it changes every job's results):
//!
//! ```text
//! h0 = splitmix64(job_seed)
//! h1 = splitmix64(h0 ^ generation)
//! h2 = splitmix64(h1 ^ purpose.code())
//! seed bytes = little-endian splitmix64(h2 + k) for k = 0, 1, 2, 3   (32 bytes)
//! ```
//!
//! with SplitMix64 as published by Steele, Lea and Flood (2014):
//! `z = x + 0x9E3779B97F4A7C15; z = (z ^ z>>30) * 0xBF58476D1CE4E5B9;
//! z = (z ^ z>>27) * 0x94D049BB133111EB; z ^ z>>31` (wrapping arithmetic).

use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha20Rng;

/// What a stream is used for; each purpose of a generation has its own stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Purpose {
    /// The seeded part of the initial population (handed to the [`crate::Seeder`]).
    Seeding,
    /// The uniformly random part of the initial population.
    Uniform,
    /// Parent selection (stochastic universal sampling and pairing).
    Selection,
    /// Crossover cut points.
    Crossover,
    /// Choice of mutated children and their genes.
    Mutation,
}

impl Purpose {
    /// The fixed number of the purpose in the derivation.
    pub fn code(self) -> u64 {
        match self {
            Purpose::Seeding => 1,
            Purpose::Uniform => 2,
            Purpose::Selection => 3,
            Purpose::Crossover => 4,
            Purpose::Mutation => 5,
        }
    }
}

/// SplitMix64's output function of `x` (one step of the generator whose state is `x`).
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The 32-byte ChaCha seed of (job seed, generation, purpose); see the module doc.
pub fn stream_seed(job_seed: u64, generation: u64, purpose: Purpose) -> [u8; 32] {
    let h = splitmix64(splitmix64(splitmix64(job_seed) ^ generation) ^ purpose.code());
    let mut seed = [0u8; 32];
    for (k, chunk) in seed.chunks_exact_mut(8).enumerate() {
        chunk.copy_from_slice(&splitmix64(h.wrapping_add(k as u64)).to_le_bytes());
    }
    seed
}

/// The generator of (job seed, generation, purpose).
pub fn stream(job_seed: u64, generation: u64, purpose: Purpose) -> ChaCha20Rng {
    ChaCha20Rng::from_seed(stream_seed(job_seed, generation, purpose))
}

/// A uniform number in `[0, 1)` from the top 53 bits of one `u64` draw
/// (independent of any library's float sampling, so stable across versions).
pub fn unit(rng: &mut ChaCha20Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A uniform number in `[lo, hi]` (returns `lo` when `hi <= lo`).
pub fn uniform(rng: &mut ChaCha20Rng, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        (lo + unit(rng) * (hi - lo)).min(hi)
    } else {
        lo
    }
}

/// A uniform index in `0..n` (`n > 0`), drawn on `u64` so that it is the same
/// on 32- and 64-bit platforms.
///
/// # Panics
/// If `n == 0`.
pub fn below(rng: &mut ChaCha20Rng, n: usize) -> usize {
    assert!(n > 0, "below(0)");
    rng.gen_range(0..n as u64) as usize
}

/// Fisher-Yates shuffle with [`below`].
pub fn shuffle<T>(rng: &mut ChaCha20Rng, items: &mut [T]) {
    for i in (1..items.len()).rev() {
        let j = below(rng, i + 1);
        items.swap(i, j);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_reference_sequence() {
        // Reference: the SplitMix64 generator seeded with 0 yields
        // 0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4 (state advanced by the golden gamma).
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(0x9E37_79B9_7F4A_7C15), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn streams_differ_by_generation_and_purpose() {
        let a = stream_seed(7, 3, Purpose::Selection);
        assert_eq!(a, stream_seed(7, 3, Purpose::Selection));
        assert_ne!(a, stream_seed(7, 4, Purpose::Selection));
        assert_ne!(a, stream_seed(7, 3, Purpose::Mutation));
        assert_ne!(a, stream_seed(8, 3, Purpose::Selection));
    }

    #[test]
    fn unit_is_in_half_open_interval() {
        let mut r = stream(1, 0, Purpose::Uniform);
        for _ in 0..10_000 {
            let u = unit(&mut r);
            assert!((0.0..1.0).contains(&u));
        }
    }
}
