//! The straightforward path of [`SixRChain::solve`](super::SixRChain::solve), the
//! reference of the fast path in the tests (`Path::Reference`): determinant samples by
//! the dense 12 x 12 LU, and the Aberth-Ehrlich iteration with `hypot` moduli and
//! complex division.
//!
//! Kept on purpose, and only under `cfg(test)`: `fast_path_matches_reference` checks
//! that the production path (block determinant, [`aberth`](super::aberth::aberth))
//! finds the same solutions on hundreds of targets. [`aberth_reference`] is not a copy
//! of `aberth`: its arithmetic differs (moduli by `hypot` rather than
//! `sqrt(|z|^2)`, `1 / d` by complex division rather than `conj(d) / |d|^2`, seeds
//! placed by distance rather than squared distance), so the two agree to rounding,
//! not bit for bit; merging them would take away the independent check. What they
//! share bit for bit, the starting points, lives once in
//! [`starting_points`](super::aberth::starting_points).

use std::f64::consts::TAU;

use nalgebra::Complex;

use super::aberth::{starting_points, ABERTH_ITERATIONS, ABERTH_NOISE_AFTER};
use super::determinant::NSAMPLES;
use super::equations::Elimination;
use super::lu::Lu12;

impl Elimination {
    /// Samples `det M(2 pi n / 18)` by the dense LU of the 12 x 12 matrix: the
    /// reference for [`Elimination::det_samples`].
    pub(super) fn det_samples_dense(&self) -> [f64; NSAMPLES] {
        std::array::from_fn(|n| Lu12::new(self.matrix(TAU * n as f64 / NSAMPLES as f64)).det())
    }
}

impl Lu12 {
    /// The determinant: the product of the pivots and the permutation's sign.
    pub(super) fn det(&self) -> f64 {
        (0..12).map(|k| self.lu[k][k]).product::<f64>() * self.sign
    }
}

/// All 16 complex roots of the monic polynomial `sum_m c_m y^m` (`|c_m| <= 1`) by the
/// Aberth-Ehrlich simultaneous iteration written the straightforward way: the update
/// of [`aberth`](super::aberth::aberth), `y_k -= w / (1 - w sum_{j != k} 1/(y_k - y_j))`,
/// `w = p(y_k) / p'(y_k)`, with moduli by `hypot` (`Complex::norm`) and `1 / d` by
/// `Complex::inv`. The test reference of `aberth` (module documentation).
///
/// `seeds` are real starting points (the sign changes of the polynomial); the other
/// iterates start at [`starting_points`].
pub(super) fn aberth_reference(c: &[f64; 17], seeds: &[f64]) -> [Complex<f64>; 16] {
    let mut y = starting_points(c);
    // Each real seed replaces the nearest starting point not yet replaced.
    let mut replaced = [false; 16];
    for &x in seeds {
        let seed = Complex::new(x, 0.0);
        let mut best = (usize::MAX, f64::INFINITY);
        for (k, yk) in y.iter().enumerate() {
            let d = (yk - seed).norm();
            if !replaced[k] && d < best.1 {
                best = (k, d);
            }
        }
        if best.0 < 16 {
            y[best.0] = seed;
            replaced[best.0] = true;
        }
    }
    let mut done = [false; 16];
    for iteration in 0..ABERTH_ITERATIONS {
        let mut all_done = true;
        for k in 0..16 {
            if done[k] {
                continue;
            }
            let z = y[k];
            let mut p = Complex::new(c[16], 0.0);
            let mut dp = Complex::new(0.0, 0.0);
            let mut bound = c[16].abs();
            let zn = z.norm();
            for m in (0..16).rev() {
                dp = dp * z + p;
                p = p * z + c[m];
                bound = bound * zn + c[m].abs();
            }
            // At the rounding level of Horner's rule no step can improve the root
            // (this also stops the slow, linear convergence on multiple roots); not
            // in the first iterations, in which an iterate may cross a cluster of
            // roots on its way to a root beside it.
            if p.norm() == 0.0
                || (iteration >= ABERTH_NOISE_AFTER && p.norm() <= 1024.0 * f64::EPSILON * bound)
            {
                done[k] = true;
                continue;
            }
            let ratio = p / dp;
            let mut sum = Complex::new(0.0, 0.0);
            for (j, yj) in y.iter().enumerate() {
                if j != k {
                    sum += (z - yj).inv();
                }
            }
            let w = ratio / (Complex::new(1.0, 0.0) - ratio * sum);
            if !(w.re.is_finite() && w.im.is_finite()) {
                done[k] = true;
                continue;
            }
            y[k] = z - w;
            if w.norm() <= 1e-15 * (z.norm() + 1e-300) {
                done[k] = true;
            } else {
                all_done = false;
            }
        }
        if all_done {
            break;
        }
    }
    y
}
