//! The Raghavan-Roth equations of one formulation and the elimination of two joints
//! (module documentation of `ik6r`, "Equations").
//!
//! A [`Formulation`] is one elimination order (the chain or its inverse, and the
//! dropped joint) with the pose-independent coefficients `F`, computed once in
//! [`SixRChain::new`](super::SixRChain::new). [`Formulation::eliminate`] runs per
//! target: it computes `G` for the pose, removes the 8 columns of the joints `e, f`
//! by a Householder QR and returns the [`Elimination`], the 6 x 9 blocks of
//! `M(a) = M_1 + cos(a) M_c + sin(a) M_s`.
//!
//! Key decision: both sides' coefficients come from exact trigonometric interpolation
//! of the loop on 3-point grids rather than from a closed-form expansion in DH
//! parameters, so any product form works and no symbolic expansion can be wrong.

use std::f64::consts::TAU;

use nalgebra::{DMatrix, Isometry3, SMatrix, Vector3};

use super::product_form::rz;
use super::Mat12;

/// Number of Raghavan-Roth equations.
const NEQ: usize = 14;
/// A 6 x 9 block, row-major.
pub(super) type Block = [[f64; 9]; 6];

/// One elimination order: a chain (the given one or its inverse), the dropped joint
/// and the pose-independent coefficients `F`.
#[derive(Debug, Clone)]
pub(super) struct Formulation {
    /// True for the inverse chain: `theta'_k = -theta_{5-k}`, target `T^-1`.
    pub(super) reversed: bool,
    /// The dropped joint `j` (0-based, 3..=5) in this chain.
    pub(super) drop: usize,
    /// The scaled links of this chain.
    pub(super) links: [Isometry3<f64>; 7],
    /// `F`: row per equation, column `9 k_a + 3 k_b + k_c` with `k` in `{1, cos, sin}`.
    pub(super) lhs: SMatrix<f64, NEQ, 27>,
}

/// The pose-dependent result of the elimination.
pub(super) struct Elimination {
    /// The 6 x 9 blocks `P_1`, `P_c`, `P_s` of `M_1`, `M_c`, `M_s`: the 6 equations in
    /// the monomials `x_b^i x_c^j` (`i, j <= 2`, column `3 i + j`). `M` is
    /// `[P 0; 0 P]` with the lower copy shifted by 3 columns (multiplied by `x_b`).
    p: [Block; 3],
    /// The first 8 rows of `H^T F'`.
    pub(super) top: SMatrix<f64, 8, 27>,
    /// `R` of `Q = H [R; 0]`.
    pub(super) r: SMatrix<f64, 8, 8>,
    /// The loop link `E = L_6 T^-1 L_0`.
    pub(super) e: Isometry3<f64>,
    /// Singular-value ratio of `Q` (only computed on request).
    pub(super) q_cond: f64,
}

/// Interpolation nodes `{0, 2 pi/3, 4 pi/3}`.
const NODES: [f64; 3] = [0.0, TAU / 3.0, 2.0 * TAU / 3.0];

/// Weights taking the samples of `A + B cos(t) + C sin(t)` at [`NODES`] to `(A, B, C)`.
fn interp_weights() -> [[f64; 3]; 3] {
    let s = 1.0 / 3f64.sqrt();
    [
        [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
        [2.0 / 3.0, -1.0 / 3.0, -1.0 / 3.0],
        [0.0, s, -s],
    ]
}

/// Half-angle form of the basis `{1, cos, sin}` times `(1 + x^2)`: `1 + x^2`,
/// `1 - x^2`, `2x`, as coefficients of `x^0, x^1, x^2`.
const HALF_ANGLE: [[f64; 3]; 3] = [[1.0, 0.0, 1.0], [1.0, 0.0, -1.0], [0.0, 2.0, 0.0]];

/// The 14 Raghavan-Roth quantities of the line `(l, p)`:
/// `l, p, l.p, p.p, l x p, (p.p) l - 2 (l.p) p`.
pub(super) fn rr14(iso: &Isometry3<f64>) -> [f64; NEQ] {
    let l = iso.rotation * Vector3::z();
    let p = iso.translation.vector;
    let lp = l.dot(&p);
    let pp = p.dot(&p);
    let lxp = l.cross(&p);
    let q = l * pp - p * (2.0 * lp);
    [
        l.x, l.y, l.z, p.x, p.y, p.z, lp, pp, lxp.x, lxp.y, lxp.z, q.x, q.y, q.z,
    ]
}

/// `phi(a, b, c) = [1, c_a, s_a] (x) [1, c_b, s_b] (x) [1, c_c, s_c]`, entry
/// `9 k_a + 3 k_b + k_c`.
pub(super) fn trig3(ta: f64, tb: f64, tc: f64) -> SMatrix<f64, 27, 1> {
    let (ca, cb, cc) = (trig(ta), trig(tb), trig(tc));
    SMatrix::<f64, 27, 1>::from_fn(|i, _| ca[i / 9] * cb[(i / 3) % 3] * cc[i % 3])
}

/// `[1, cos t, sin t]`.
fn trig(t: f64) -> [f64; 3] {
    let (s, c) = t.sin_cos();
    [1.0, c, s]
}

impl Formulation {
    /// `(a, b, c, j, e, f)`: the loop read from the joint after the dropped one.
    pub(super) fn order(&self) -> [usize; 6] {
        let j = self.drop;
        [j - 3, j - 2, j - 1, j, (j + 1) % 6, (j + 2) % 6]
    }

    /// The link after joint `i` in the loop (`E` after joint 6).
    pub(super) fn link_after(&self, i: usize, e: &Isometry3<f64>) -> Isometry3<f64> {
        if i == 5 {
            *e
        } else {
            self.links[i + 1]
        }
    }

    pub(super) fn new(reversed: bool, drop: usize, scaled: &[Isometry3<f64>; 7]) -> Formulation {
        let links = if reversed {
            std::array::from_fn(|k| scaled[6 - k].inverse())
        } else {
            *scaled
        };
        let mut form = Formulation {
            reversed,
            drop,
            links,
            lhs: SMatrix::zeros(),
        };
        let [a, b, c, ..] = form.order();
        let (la, lb, lc) = (links[a + 1], links[b + 1], links[c + 1]);
        let w = interp_weights();
        let mut samples = [[0.0; NEQ]; 27];
        for (ma, &ta) in NODES.iter().enumerate() {
            for (mb, &tb) in NODES.iter().enumerate() {
                for (mc, &tc) in NODES.iter().enumerate() {
                    let x = rz(ta) * la * rz(tb) * lb * rz(tc) * lc;
                    samples[9 * ma + 3 * mb + mc] = rr14(&x);
                }
            }
        }
        for ka in 0..3 {
            for kb in 0..3 {
                for kc in 0..3 {
                    for ma in 0..3 {
                        for mb in 0..3 {
                            for mc in 0..3 {
                                let wt = w[ka][ma] * w[kb][mb] * w[kc][mc];
                                let s = &samples[9 * ma + 3 * mb + mc];
                                for (k, v) in s.iter().enumerate() {
                                    form.lhs[(k, 9 * ka + 3 * kb + kc)] += wt * v;
                                }
                            }
                        }
                    }
                }
            }
        }
        form
    }

    /// This formulation's target for the scaled target of the given chain.
    pub(super) fn target(&self, target: &Isometry3<f64>) -> Isometry3<f64> {
        if self.reversed {
            target.inverse()
        } else {
            *target
        }
    }

    /// Steps 1-2 of the module documentation for the formulation's target `t`.
    pub(super) fn eliminate(&self, t: &Isometry3<f64>, with_cond: bool) -> Elimination {
        let e = self.links[6] * t.inverse() * self.links[0];
        let [_, _, _, j, ei, fi] = self.order();
        let lj_inv = self.link_after(j, &e).inverse();
        let le_inv = self.link_after(ei, &e).inverse();
        let lf_inv = self.link_after(fi, &e).inverse();
        let mut samples = [[0.0; NEQ]; 9];
        for (me, &te) in NODES.iter().enumerate() {
            let inner = le_inv * rz(-te) * lj_inv;
            for (mf, &tf) in NODES.iter().enumerate() {
                samples[3 * me + mf] = rr14(&(lf_inv * rz(-tf) * inner));
            }
        }
        let w = interp_weights();
        let mut g = SMatrix::<f64, NEQ, 9>::zeros();
        for ke in 0..3 {
            for kf in 0..3 {
                for me in 0..3 {
                    for mf in 0..3 {
                        let wt = w[ke][me] * w[kf][mf];
                        for (k, v) in samples[3 * me + mf].iter().enumerate() {
                            g[(k, 3 * ke + kf)] += wt * v;
                        }
                    }
                }
            }
        }
        let mut fm = self.lhs;
        for k in 0..NEQ {
            fm[(k, 0)] -= g[(k, 0)];
        }
        let q: SMatrix<f64, NEQ, 8> = g.fixed_columns::<8>(1).into_owned();
        let q_cond = if with_cond {
            let sv = DMatrix::from_column_slice(NEQ, 8, q.as_slice())
                .svd(false, false)
                .singular_values;
            let max = sv.max();
            if max > 0.0 {
                sv.min() / max
            } else {
                0.0
            }
        } else {
            f64::NAN
        };
        let qr = q.qr();
        qr.q_tr_mul(&mut fm);
        let r = qr.r();
        let top = fm.fixed_rows::<8>(0).into_owned();
        let mut p = [[[0.0; 9]; 6]; 3];
        for (ka, pk) in p.iter_mut().enumerate() {
            for row in 0..6 {
                let mut poly = [[0.0; 3]; 3];
                for kb in 0..3 {
                    for kc in 0..3 {
                        let s = fm[(8 + row, 9 * ka + 3 * kb + kc)];
                        if s == 0.0 {
                            continue;
                        }
                        for ib in 0..3 {
                            for ic in 0..3 {
                                poly[ib][ic] += s * HALF_ANGLE[kb][ib] * HALF_ANGLE[kc][ic];
                            }
                        }
                    }
                }
                for ib in 0..3 {
                    for ic in 0..3 {
                        pk[row][3 * ib + ic] = poly[ib][ic];
                    }
                }
            }
        }
        Elimination {
            p,
            top,
            r,
            e,
            q_cond,
        }
    }
}

impl Elimination {
    /// `P(a) = P_1 + cos(a) P_c + sin(a) P_s` from `(cos a, sin a)`.
    pub(super) fn block(&self, (c, s): (f64, f64)) -> Block {
        let [p1, pc, ps] = &self.p;
        std::array::from_fn(|r| std::array::from_fn(|j| p1[r][j] + c * pc[r][j] + s * ps[r][j]))
    }

    /// `M(a) = M_1 + cos(a) M_c + sin(a) M_s = [P(a) 0; 0 P(a)]` (lower copy shifted by
    /// 3 columns).
    pub(super) fn matrix(&self, a: f64) -> Mat12 {
        let (s, c) = a.sin_cos();
        let p = self.block((c, s));
        let mut m = Mat12::zeros();
        for (r, row) in p.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                m[(r, j)] = *v;
                m[(r + 6, j + 3)] = *v;
            }
        }
        m
    }
}
