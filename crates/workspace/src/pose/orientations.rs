//! The orientations of a spatial-pose cell: `N_o` rotations uniform on
//! SO(3) (uniform unit quaternions, Shoemake's method) from a ChaCha8 stream
//! keyed by the orientation seed and the cell index. Independent across
//! cells, and the same for every robot evaluated with the same settings, so
//! two designs are compared on the same poses.

use nalgebra::{Quaternion, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

/// `N_o` rotations uniform on SO(3) for one cell: unit quaternions
/// `q = (sqrt(1-u1) sin 2pi u2, sqrt(1-u1) cos 2pi u2, sqrt(u1) sin 2pi u3,
/// sqrt(u1) cos 2pi u3)` with `u1, u2, u3` uniform in `[0, 1)` (Shoemake), from
/// the ChaCha8 stream `cell` of the generator seeded by `seed`.
pub fn orientation_samples(seed: u64, cell: usize, count: usize) -> Vec<UnitQuaternion<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(cell as u64);
    (0..count)
        .map(|_| {
            let (u1, u2, u3): (f64, f64, f64) = (rng.gen(), rng.gen(), rng.gen());
            let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
            let (s2, c2) = (TAU * u2).sin_cos();
            let (s3, c3) = (TAU * u3).sin_cos();
            UnitQuaternion::new_unchecked(Quaternion::new(b * c3, a * s2, a * c2, b * s3))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    #[test]
    fn orientation_samples_are_unit_deterministic_and_per_cell() {
        let a = orientation_samples(7, 3, 200);
        assert_eq!(a, orientation_samples(7, 3, 200));
        assert_ne!(a, orientation_samples(7, 4, 200));
        assert_ne!(a, orientation_samples(8, 3, 200));
        assert!(a.iter().all(|q| (q.norm() - 1.0).abs() < 1e-12));
        // Uniform on SO(3): the mean rotation matrix vanishes (E[R] = 0);
        // with 20000 samples each entry is within 4 standard errors 4/sqrt(3 N).
        let many = orientation_samples(1, 0, 20_000);
        let mean = many
            .iter()
            .fold(Matrix3::zeros(), |m, q| m + q.to_rotation_matrix().matrix())
            / many.len() as f64;
        assert!(mean.amax() < 4.0 / (3.0 * 20_000f64).sqrt(), "{mean}");
    }
}
