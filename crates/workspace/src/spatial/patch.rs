//! A feasible patch of condition C1 next to a fold (`DOR >= 2`): found by
//! steps in joint space along the pre-image surface, not along the swept
//! coordinates.
//!
//! The climbs of `climb.rs` move on the surface through its rows: a point is
//! the root of the row at given swept coordinates nearest the last one.
//! Where the patch lies next to a fold of the surface over those coordinates
//! (fuzz12 of the fuzzer: at the vertex of highest margin the row 0.03 rad
//! further in the exactly swept joint has no root, the row 0.05 rad further
//! in the outer one has its nearest root 0.4 rad away), no coordinate move
//! stays on the sheet, and the patch (1.5 degrees deep, found by scipy's
//! bounded least squares from a quarter of its starts) was never reached.
//!
//! Here the step is the projection of the descent direction of the limit
//! violation `V(theta) = sum_{j >= 2} max(0, -m_j(theta))` onto the null
//! space of the position Jacobian,
//!
//! `d = -(I - J^T (J J^T)^-1 J) grad V`,
//!
//! followed by Newton's minimal-norm correction back onto the pre-image,
//! `theta <- theta + J^T (J J^T)^-1 (x - p(theta))` (`newton.rs`),
//! halved until `V` falls. A point with `V = 0` that reaches the target
//! within [`HELD_TOL`]` R` is a configuration with every joint but the base
//! inside its limit: its base angle is in `T` (a certificate, so `T` stays an
//! inner bound). No path is claimed between the start and that point.
//!
//! It starts from the candidates of C1's window search (local maxima of the
//! smallest margin over the graph's vertices) where the climb ends below 0,
//! and from those between `-C1_WINDOW_MARGIN` and `-DESCENT_MARGIN`, which
//! the climb does not try: a patch between two outer samples can lie 0.154
//! rad below the limits at the nearest vertex (fuzz12).

use super::held::HELD_TOL;
use super::newton::{jacobian, min_norm, onto_preimage};
use super::SpatialPreimage;
use crate::curve::Joints;
use nalgebra::{DVector, Vector3};

/// Descent steps of [`SpatialPreimage::feasible_by_null_space`].
const DESCENT_STEPS: usize = 40;
/// Halvings of one step.
const HALVINGS: usize = 12;
/// The longest step (radians, joint space).
const MAX_STEP: f64 = 0.1;
impl SpatialPreimage<'_> {
    /// The limit violation `V` of joints `2..n` (module notes), radians.
    fn violation(&self, theta: &Joints) -> f64 {
        let limits = &self.solver.limits;
        theta[1..limits.len()]
            .iter()
            .zip(&limits[1..])
            .map(|(&t, a)| (-a.margin(t)).max(0.0))
            .sum()
    }

    /// A configuration of the pre-image with every joint but the base inside
    /// its limit, by projected descent of the violation from `start` (module
    /// notes), or `None`.
    pub(super) fn feasible_by_null_space(&self, start: &Joints) -> Option<Joints> {
        let s = self.solver;
        let n = s.consts.len();
        let target = Vector3::new(self.r, 0.0, self.z);
        let tol = HELD_TOL * s.reach;
        let mut q = onto_preimage(&s.consts, start, &target, tol, None)?;
        let mut v = self.violation(&q);
        for _ in 0..DESCENT_STEPS {
            if v == 0.0 {
                return Some(q);
            }
            // grad V: each violating joint pulls towards its nearer end.
            let mut grad = DVector::zeros(n);
            for k in 1..n {
                let h = 1e-7;
                let (mut a, mut b) = (q, q);
                a[k] += h;
                b[k] -= h;
                grad[k] = (self.violation(&a) - self.violation(&b)) / (2.0 * h);
            }
            let (_, jac) = jacobian(&s.consts, &q, None);
            let jg = &jac * &grad;
            let along = min_norm(&jac, &Vector3::new(jg[0], jg[1], jg[2]))?;
            let d = -(grad - along);
            let norm = d.norm();
            if norm < 1e-12 {
                return None;
            }
            // V falls by about alpha |d|^2 along d.
            let mut alpha = (v / (norm * norm)).min(MAX_STEP / norm);
            let mut moved = false;
            for _ in 0..HALVINGS {
                let mut trial = q;
                for k in 0..n {
                    trial[k] += alpha * d[k];
                }
                if let Some(c) = onto_preimage(&s.consts, &trial, &target, tol, None) {
                    let vc = self.violation(&c);
                    if vc < v - 1e-15 {
                        (q, v, moved) = (c, vc, true);
                        break;
                    }
                }
                alpha *= 0.5;
            }
            if !moved {
                return None;
            }
        }
        (v == 0.0).then_some(q)
    }
}
