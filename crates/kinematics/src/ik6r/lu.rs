//! A dense 12 x 12 LU with partial pivoting on row-major arrays, for the null vector
//! of `M(a)` at each root (`back_substitution.rs`). The determinant samples do not
//! use it (`determinant.rs` exploits the block structure); the dense reference of the
//! tests does (`reference.rs`).

use super::{Mat12, Vec12};

/// Gaussian elimination with partial pivoting of a 12 x 12 matrix (row-major arrays),
/// for the null vector of `M(a)` at each root (`null_vector` in `back_substitution.rs`);
/// the determinant samples use the block structure instead
/// ([`det_block`](super::determinant::det_block)).
pub(super) struct Lu12 {
    pub(super) lu: [[f64; 12]; 12],
    perm: [usize; 12],
    /// The permutation's sign (for the determinant of the dense reference in tests).
    #[cfg_attr(not(test), allow(dead_code))]
    pub(super) sign: f64,
}

impl Lu12 {
    pub(super) fn new(m: Mat12) -> Lu12 {
        let mut lu = [[0.0; 12]; 12];
        for (c, col) in m.column_iter().enumerate() {
            for (r, v) in col.iter().enumerate() {
                lu[r][c] = *v;
            }
        }
        let mut perm: [usize; 12] = std::array::from_fn(|i| i);
        let mut sign = 1.0;
        for k in 0..12 {
            let mut p = k;
            let mut best = lu[k][k].abs();
            for (i, row) in lu.iter().enumerate().skip(k + 1) {
                if row[k].abs() > best {
                    best = row[k].abs();
                    p = i;
                }
            }
            if p != k {
                lu.swap(k, p);
                perm.swap(k, p);
                sign = -sign;
            }
            let pivot = lu[k][k];
            if pivot == 0.0 {
                continue;
            }
            let (upper, lower) = lu.split_at_mut(k + 1);
            let pivot_row = &upper[k];
            for row in lower.iter_mut() {
                let f = row[k] / pivot;
                row[k] = f;
                if f != 0.0 {
                    for (x, y) in row[k + 1..].iter_mut().zip(&pivot_row[k + 1..]) {
                        *x -= f * y;
                    }
                }
            }
        }
        Lu12 { lu, perm, sign }
    }

    /// Solves `M x = b`, replacing zero pivots by a tiny one (inverse iteration only
    /// needs the direction).
    pub(super) fn solve(&self, b: &Vec12) -> Vec12 {
        let amax = self
            .lu
            .iter()
            .flatten()
            .fold(0.0_f64, |m, v| m.max(v.abs()));
        let tiny = 1e-300_f64.max(amax * 1e-17);
        let mut x = [0.0; 12];
        for i in 0..12 {
            x[i] = b[self.perm[i]];
            for k in 0..i {
                x[i] -= self.lu[i][k] * x[k];
            }
        }
        for i in (0..12).rev() {
            for k in i + 1..12 {
                x[i] -= self.lu[i][k] * x[k];
            }
            let p = self.lu[i][i];
            x[i] /= if p.abs() < tiny { tiny } else { p };
        }
        Vec12::from_column_slice(&x)
    }
}
