//! Back substitution for a root `a` of `det M` (module documentation of `ik6r`):
//! `x_b`, `x_c` from the null vector of `M(a)` by inverse iteration ([`null_vector`],
//! on the dense [`Lu12`]), `cos e, sin e, cos f, sin f` from the triangular factor of
//! the elimination, and the dropped joint from the rotation left over.
//!
//! Key decision: the angles are read as ratios of the best-scaled pair of monomials
//! ([`ratio_angle`]) rather than from fixed entries, so an angle near `pi` (where
//! `tan` of the half angle is infinite) is as accurate as any other.

use super::equations::{trig3, Elimination, Formulation};
use super::lu::Lu12;
use super::product_form::rz;
use super::{Mat12, Vec12};

impl Formulation {
    /// Back substitution for a root `a` of `det M` (module documentation): `x_b`,
    /// `x_c` from the null vector of `M(a)`, `cos e, sin e, cos f, sin f` from
    /// `R psi = (H^T F')_8 phi(a, b, c)`, the dropped joint from `Rz(theta_j) = X^-1
    /// Y^-1`; the angles of the given chain (`None` if `R` is singular).
    pub(super) fn back_substitute(&self, elim: &Elimination, ta: f64) -> Option<[f64; 6]> {
        let v = null_vector(&elim.matrix(ta));
        // Monomial x_b^i x_c^j at 3 i + j.
        let tb = ratio_angle(
            &v,
            (0..3).flat_map(|i| (0..3).map(move |j| (3 * i + j, 3 * (i + 1) + j))),
        );
        let tc = ratio_angle(
            &v,
            (0..4).flat_map(|i| (0..2).map(move |j| (3 * i + j, 3 * i + j + 1))),
        );
        let rhs = elim.top * trig3(ta, tb, tc);
        let psi = elim.r.solve_upper_triangular(&rhs)?;
        let te = psi[5].atan2(psi[2]);
        let tf = psi[1].atan2(psi[0]);
        let [ia, ib, ic, ij, ie, if_] = self.order();
        let x =
            rz(ta) * self.links[ia + 1] * rz(tb) * self.links[ib + 1] * rz(tc) * self.links[ic + 1];
        let y = self.link_after(ij, &elim.e)
            * rz(te)
            * self.link_after(ie, &elim.e)
            * rz(tf)
            * self.link_after(if_, &elim.e);
        let zj = (x.inverse() * y.inverse()).rotation.to_rotation_matrix();
        let tj = zj[(1, 0)].atan2(zj[(0, 0)]);
        let mut theta_f = [0.0; 6];
        theta_f[ia] = ta;
        theta_f[ib] = tb;
        theta_f[ic] = tc;
        theta_f[ij] = tj;
        theta_f[ie] = te;
        theta_f[if_] = tf;
        Some(if self.reversed {
            std::array::from_fn(|k| -theta_f[5 - k])
        } else {
            theta_f
        })
    }
}

/// Null vector of a (nearly) singular `M` by two steps of inverse iteration.
fn null_vector(m: &Mat12) -> Vec12 {
    let lu = Lu12::new(*m);
    let mut v = Vec12::from_fn(|i, _| 1.0 + 0.1 * i as f64);
    for _ in 0..2 {
        v = lu.solve(&v);
        let n = v.norm();
        if !(n.is_finite() && n > 0.0) {
            break;
        }
        v /= n;
    }
    v
}

/// Angle `t` with `tan(t/2) = num/den` read from the best-scaled consecutive pair of
/// monomials `(den, num)` of `v`.
fn ratio_angle(v: &Vec12, pairs: impl Iterator<Item = (usize, usize)>) -> f64 {
    let mut best = (0.0, 0.0, -1.0);
    for (den, num) in pairs {
        let w = v[den] * v[den] + v[num] * v[num];
        if w > best.2 {
            best = (v[num], v[den], w);
        }
    }
    2.0 * best.0.atan2(best.1)
}
