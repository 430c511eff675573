//! Condition C1 where a solved joint is held by a zero-width limit (`DOR =
//! 1`).
//!
//! The swept joint is chosen to be the held one where that gives a
//! well-posed 3R sub-problem ([`SpatialSolver::new`]); where it does not (a
//! near-coaxial pair among the joints that would be solved), the held joint
//! is solved. Its margin `m_j(theta) = -|theta_j - h|` (`h` its held angle)
//! is then 0 at isolated points of the pre-image curve and negative
//! everywhere else, so neither the vertices nor a window search ever meet a
//! point with every margin `>= 0`, and `T` came out empty: `S_F` lost those
//! points (80.5% agreement with the oracle on a T1 arm with joints 1-2 at
//! 0.1 degrees from coaxial and joint 3 held).
//!
//! Each piece of the graph along which `theta_j - h` changes sign is cut
//! where it crosses 0 ([`SpatialPreimage::limit_crossing`]: false position
//! over exact points), and the point found is solved again with `theta_j =
//! h` exactly: Newton's method on the other three joints,
//!
//! `J_S(theta) d theta_S = x - p(theta)`,
//!
//! `p(theta) = Rz(theta_1) K_1 ... Rz(theta_4) K_4 0` (the chain of the rows,
//! `newton.rs`) and `J_S` the position Jacobian's columns of the
//! joints other than `j`, `z_{i-1} x (p - o_{i-1})`. A configuration that
//! reaches the point within [`HELD_TOL`]` R` with every margin `>= 0` is a
//! certificate: its base angle is in `T`. The set `T` stays an inner bound.

use super::newton::onto_preimage;
use super::{SpatialPreimage, SpatialSolver};
use crate::arc::{Arc, ArcSet};
use crate::conditions::limit_margin;
use crate::curve::{signed_diff, Joints};
use nalgebra::{Isometry3, Vector3};

/// Residual (in units of the reach `R`) within which a configuration with the
/// held joint at its angle exactly counts as reaching the point: a hundred
/// times below the `1e-7 R` of a row's verification.
pub(crate) const HELD_TOL: f64 = 1e-9;

/// A piece whose held joint moves more than this (radians) between its ends
/// is not searched: the sign change is the wrap of the angle, not a
/// crossing of the held angle.
const MAX_PIECE_MOVE: f64 = 1.0;

/// The configuration near `theta` with joint `j` at `h` exactly that reaches
/// `target` within `tol` (Newton's method on the other joints, module
/// notes), or `None` where it does not converge.
pub(crate) fn hold_exactly(
    consts: &[Isometry3<f64>],
    theta: &Joints,
    j: usize,
    h: f64,
    target: &Vector3<f64>,
    tol: f64,
) -> Option<Joints> {
    let mut q = *theta;
    q[j] = h;
    onto_preimage(consts, &q, target, tol, Some(j))
}

impl SpatialPreimage<'_> {
    /// Adds to `t` the base angles of the configurations with a solved joint
    /// held by a zero-width limit at its angle exactly and every other joint
    /// inside its limit (module notes). `DOR = 1` only.
    pub(super) fn insert_held_crossings(&self, t: &mut ArcSet) {
        let s: &SpatialSolver = self.solver;
        if !s.outer.is_empty() {
            return;
        }
        let held: Vec<usize> = (1..s.limits.len())
            .filter(|&j| j != s.inner && s.limits[j].width() == 0.0)
            .collect();
        if held.is_empty() {
            return;
        }
        let g = self.graph();
        let target = Vector3::new(self.r, 0.0, self.z);
        let tol = HELD_TOL * s.reach;
        for &j in &held {
            let h = s.limits[j].start();
            let off = |q: &Joints| signed_diff(h, q[j]);
            for &(u, v) in &g.edges {
                let (du, dv) = (off(&g.vertices[u]), off(&g.vertices[v]));
                if du == 0.0 || dv == 0.0 || (du > 0.0) == (dv > 0.0) {
                    continue;
                }
                if (du - dv).abs() > MAX_PIECE_MOVE {
                    continue;
                }
                // From the end above the held angle to the one below.
                let (f, o) = if du > 0.0 { (u, v) } else { (v, u) };
                let Some(near) = self.limit_crossing(f, o, &off) else {
                    continue;
                };
                let Some(q) = hold_exactly(&s.consts, &near, j, h, &target, tol) else {
                    continue;
                };
                if limit_margin(&q, &s.limits) >= 0.0 {
                    t.insert(Arc::point(q[0]));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::MAX_JOINTS;
    use ftw_kinematics::{DhJoint, DhRobot};

    /// T1's rows (alpha deg, l, d), joints 1-2 a tenth of a degree from
    /// coaxial.
    fn robot() -> DhRobot {
        let rows = [
            (0.1f64, 0.0, -0.29),
            (-53.0, 0.48, 0.0),
            (-89.0, 0.76, 0.05),
            (68.0, 0.95, 1.0),
        ];
        DhRobot::new(
            rows.iter()
                .map(|&(a, l, d)| DhJoint {
                    alpha: a.to_radians(),
                    l,
                    d,
                })
                .collect(),
        )
    }

    /// From a configuration 1e-9 rad off the held angle, Newton lands on one
    /// with the joint at it exactly that reaches the point; from a point that
    /// the held arm cannot reach it finds nothing.
    #[test]
    fn holding_a_joint_exactly_reaches_the_point_or_nothing() {
        let robot = robot();
        let c: Vec<Isometry3<f64>> = robot.joints().iter().map(|j| j.transform(0.0)).collect();
        let position = |q: &Joints| robot.forward(&q[..4]).translation.vector;
        let mut q = [0.0; MAX_JOINTS];
        q[..4].copy_from_slice(&[0.3, -1.2, 0.7, 2.1]);
        let x = position(&q);
        let mut near = q;
        near[2] += 1e-9;
        near[0] -= 2e-9;
        let held = hold_exactly(&c, &near, 2, 0.7, &x, 1e-12).expect("converges");
        assert_eq!(held[2], 0.7);
        assert!((position(&held) - x).norm() <= 1e-12);
        // Farther than the arm reaches: no configuration.
        let far = x * 3.0;
        assert!(hold_exactly(&c, &q, 2, 0.7, &far, 1e-12).is_none());
    }
}
