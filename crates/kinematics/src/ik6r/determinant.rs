//! `det M(a)` as a trigonometric polynomial of degree 8: 18 equally spaced samples
//! (module documentation of `ik6r`, "Root finding") and their Fourier coefficients.
//!
//! Each sample is the determinant of `M(a) = [P(a) 0; 0 P(a)]` by block Gaussian
//! elimination ([`det_block`]), about half the work of a dense 12 x 12 LU and as
//! stable. The 18 samples fix modes 0..=8 exactly, and the 9th (aliasing) mode, zero
//! in exact arithmetic, measures the rounding noise: `score.rs` rejects a
//! formulation whose `det M` is identically zero by it.

use std::f64::consts::TAU;
use std::sync::OnceLock;

use super::equations::{Block, Elimination};

/// Samples of `det M(a)` (modes 0..=8 exactly, mode 9 as an aliasing check).
pub(super) const NSAMPLES: usize = 18;
/// Degree of `det M(a)` as a trigonometric polynomial.
pub(super) const DEGREE: usize = 8;

impl Elimination {
    /// Samples `det M(2 pi n / 18)` ([`det_block`]).
    pub(super) fn det_samples(&self) -> [f64; NSAMPLES] {
        let circle = sample_circle();
        std::array::from_fn(|n| det_block(&self.block(circle[n])))
    }
}

/// `det [P 0; 0 P]` (the lower copy shifted by 3 columns) for `P = [A_0 A_1 A_2]`
/// (6 x 3 blocks): columns 0..3 of `M` are nonzero only in the upper rows, columns
/// 9..12 only in the lower ones. Gaussian elimination with partial pivoting of the
/// upper rows on `A_0` and of the lower rows on `A_2` leaves the 3 x 6 Schur complements
/// `S_u`, `S_l` on the shared columns 3..9, and
///
/// ```text
/// det M = -det(pivots on A_0) det(pivots on A_2) det [S_u; S_l]
/// ```
///
/// (the sign: moving the 3 lower pivot rows before the 3 remaining upper rows). This is
/// Gaussian elimination with partial pivoting of `M` with columns ordered
/// `0..3, 9..12, 3..9`, i.e. as stable as the dense LU, at about half the work.
pub(super) fn det_block(p: &Block) -> f64 {
    let mut upper = *p;
    let mut lower: Block = std::array::from_fn(|r| std::array::from_fn(|j| p[r][(j + 6) % 9]));
    let du = gepp(&mut upper, 3);
    let dl = gepp(&mut lower, 3);
    if du == 0.0 || dl == 0.0 {
        return 0.0;
    }
    let mut s: [[f64; 6]; 6] = std::array::from_fn(|r| {
        let row = if r < 3 { &upper[r + 3] } else { &lower[r] };
        std::array::from_fn(|j| row[j + 3])
    });
    -du * dl * gepp(&mut s, 6)
}

/// `steps` steps of Gaussian elimination with partial pivoting on the 6 rows of `a`:
/// returns the signed product of the pivots (the determinant of the leading
/// `steps x steps` block of the row-permuted matrix); rows `steps..6`, columns
/// `steps..N` then hold the Schur complement. Zero at the first zero pivot column.
fn gepp<const N: usize>(a: &mut [[f64; N]; 6], steps: usize) -> f64 {
    let mut det = 1.0;
    for k in 0..steps {
        let mut p = k;
        for i in k + 1..6 {
            if a[i][k].abs() > a[p][k].abs() {
                p = i;
            }
        }
        if p != k {
            a.swap(k, p);
            det = -det;
        }
        let pivot = a[k][k];
        if pivot == 0.0 {
            return 0.0;
        }
        det *= pivot;
        let inv = 1.0 / pivot;
        let pivot_row = a[k];
        for row in a.iter_mut().skip(k + 1) {
            let f = row[k] * inv;
            for j in k + 1..N {
                row[j] -= f * pivot_row[j];
            }
        }
    }
    det
}

/// `(cos, sin)` of the sample angles `2 pi m / 18`, `m = 0..18`.
fn sample_circle() -> &'static [(f64, f64); NSAMPLES] {
    static TABLE: OnceLock<[(f64, f64); NSAMPLES]> = OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|m| {
            let (s, c) = (TAU * m as f64 / NSAMPLES as f64).sin_cos();
            (c, s)
        })
    })
}

/// `(cos, sin)` of `k t_i`, `t_i = 2 pi i / 18`, at `[i][k]`, `k = 0..=8` (computed as
/// `k * t_i`, not reduced mod 18: the Fourier coefficients are bit for bit those of the
/// direct evaluation).
#[allow(clippy::type_complexity)]
fn fourier_table() -> &'static [[(f64, f64); DEGREE + 1]; NSAMPLES] {
    static TABLE: OnceLock<[[(f64, f64); DEGREE + 1]; NSAMPLES]> = OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|i| {
            let t = TAU * i as f64 / NSAMPLES as f64;
            std::array::from_fn(|k| {
                let (s, c) = (k as f64 * t).sin_cos();
                (c, s)
            })
        })
    })
}

/// Fourier coefficients `(a_k, b_k)`, `k = 0..=8`, of the samples, and the mode-9
/// (aliasing) coefficient: `a_k = 2/18 sum_i f_i cos(2 pi k i / 18)` (`1/18` for
/// `k = 0`), `b_k` likewise with `sin` (the angles from [`fourier_table`]).
pub(super) fn fourier(samples: &[f64; NSAMPLES]) -> ([f64; DEGREE + 1], [f64; DEGREE + 1], f64) {
    let mut a = [0.0; DEGREE + 1];
    let mut b = [0.0; DEGREE + 1];
    let n = NSAMPLES as f64;
    let table = fourier_table();
    for (i, &f) in samples.iter().enumerate() {
        for k in 0..=DEGREE {
            let (c, s) = table[i][k];
            a[k] += f * c;
            b[k] += f * s;
        }
    }
    a[0] /= n;
    for k in 1..=DEGREE {
        a[k] *= 2.0 / n;
        b[k] *= 2.0 / n;
    }
    let nyquist = samples
        .iter()
        .enumerate()
        .map(|(i, f)| if i % 2 == 0 { *f } else { -*f })
        .sum::<f64>()
        / n;
    (a, b, nyquist)
}
