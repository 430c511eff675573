//! Extremes of the general route refined on the curve.
//!
//! The walk over the vertices where a value has a local extremum is the
//! routes' common one ([`local_extremes`]); the point of the curve at a
//! swept angle is the chord between the bracketing vertices, Newton-corrected
//! with the swept joint held ([`GeneralPosePreimage::point_between`]), and
//! the search golden-section (the turning points of the swept joint, where
//! it is not monotone, are the swept joint's own extremes, bracketed by the
//! bisection, so they are not searched).

use super::{GeneralPosePreimage, RowSolver, N};
use crate::arc::ArcSet;
use crate::curve::{
    chord_point, feasible_window, golden_search, joints_dist, local_extremes, signed_diff, Joints,
    LocalExtreme, RefinedExtreme, GOLDEN_STEPS,
};

impl<C: RowSolver> GeneralPosePreimage<'_, C> {
    /// The exact point of the curve between the vertices `from` and `to`
    /// (neighbours on the graph) at swept angle `x`: the chord between them,
    /// Newton-corrected with the swept joint held at `x`; `None` unless it
    /// converges within half the chord's length of the chord (another branch
    /// is not taken).
    pub(super) fn point_between(&self, from: &Joints, to: &Joints, x: f64) -> Option<Joints> {
        let k = self.solver.swept;
        let span = signed_diff(from[k], to[k]);
        if span.abs() < 1e-300 {
            return None;
        }
        let t = signed_diff(from[k], x) / span;
        let mut chord = chord_point(from, to, t, N);
        chord[k] = x;
        let c = self.solver.correct(chord, &self.target)?;
        (joints_dist(&c, &chord, N) <= 0.5 * joints_dist(from, to, N) + 1e-9).then_some(c)
    }

    /// The extremes of an angle `value(theta)`, smooth along the curve, refined
    /// on the curve: at every vertex where it has a local extremum along the
    /// graph (both neighbours on the same side) and the swept joint runs
    /// monotonically through the three vertices, golden-section search in the
    /// swept angle over exact points locates the critical point; returns the
    /// arc from the vertex's value to the extreme. With `margin` only
    /// vertices whose three points are feasible (and feasible points) count;
    /// with `maxima_only` the minima are skipped.
    ///
    /// With `window`, where the best value is `>= 0` the ends of the stretch
    /// around it where the value stays `>= 0` are located by bisection towards
    /// both neighbours ([`RefinedExtreme::window_ends`]).
    pub(super) fn refined_extremes_by(
        &self,
        value: &dyn Fn(&Joints) -> f64,
        margin: Option<&dyn Fn(&Joints) -> f64>,
        maxima_only: bool,
        window: bool,
    ) -> Vec<RefinedExtreme> {
        let g = self.graph();
        local_extremes(
            &g.vertices,
            &g.edges,
            self.solver.swept,
            value,
            margin,
            maxima_only,
        )
        .filter_map(|e| self.refine(&e, value, margin, window))
        .collect()
    }

    /// One extreme `e` of the walk of [`Self::refined_extremes_by`] (with the
    /// same `value`, `margin` and `window`) refined on the curve; `None`
    /// where the swept joint is not monotone through it or the search did
    /// not move off the vertex.
    pub(super) fn refine(
        &self,
        e: &LocalExtreme<'_>,
        value: &dyn Fn(&Joints) -> f64,
        margin: Option<&dyn Fn(&Joints) -> f64>,
        window: bool,
    ) -> Option<RefinedExtreme> {
        if !e.monotone {
            return None;
        }
        let k = self.solver.swept;
        let (pu, pv, pw) = (e.pu, e.pv, e.pw);
        let (yv, sign, qu, qw) = (e.yv, e.sign, e.qu, e.qw);
        let eval = |x: f64| -> (f64, Option<Joints>) {
            let (from, to) = if (x - pv[k]) * (qu - pv[k]) > 0.0 {
                (pu, pv)
            } else {
                (pv, pw)
            };
            match self.point_between(from, to, x) {
                Some(c) if margin.is_none_or(|m| m(&c) >= 0.0) => {
                    (sign * (yv + signed_diff(yv, value(&c))), Some(c))
                }
                _ => (f64::NEG_INFINITY, None),
            }
        };
        let search = golden_search(qu.min(qw), qu.max(qw), GOLDEN_STEPS, &eval);
        let (best, found) = search.improve(sign, yv);
        let best_cfg = found.map_or(*pv, |(c, _)| c);
        let mut window_ends = None;
        if let Some((_, xb)) = found.filter(|_| window && value(&best_cfg) >= 0.0) {
            // The last point with value >= 0 towards each neighbour.
            let inside = |mid: f64| eval(mid).1.filter(|c| value(c) >= 0.0);
            window_ends = Some(feasible_window(xb, [qu, qw], best_cfg, inside));
        }
        e.refined(best, best_cfg, window_ends)
    }

    /// `P_i` with every extreme refined on the curve (the projection of
    /// [`TaskPreimage::projection`](crate::conditions::TaskPreimage::projection) refines only where a decision can depend
    /// on it); for comparisons with an oracle.
    pub fn refined_projection(&self, joint: usize) -> ArcSet {
        let mut p = self.joint_arcs(joint, None);
        if joint != self.solver.swept {
            for e in self.refined_extremes_by(&|q: &Joints| q[joint], None, false, false) {
                p.insert(e.arc);
            }
        }
        p
    }
}
