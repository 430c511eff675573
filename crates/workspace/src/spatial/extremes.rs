//! The projections of a spatial pre-image, with the extremes refined on the
//! curve.
//!
//! The graph's pieces give inner bounds of every projection `P_i`; where a
//! decision can depend on an exact extreme it is located on the manifold
//! (DESIGN.md section 2, the critical points `n_i = 0`). The walk over the
//! vertices where the value has a local extremum is the routes' common one
//! ([`local_extremes`]); what is particular to this route is how a point of
//! the curve at a swept angle is found: the root of that row nearest the
//! chord between the bracketing vertices ([`on_chord`]), an exact point, or,
//! where the piece bends too far from its chord for that, the point followed
//! along the curve from the piece's nearer end
//! ([`SpatialPreimage::tracked`]).
//! The search is successive parabolic interpolation in the swept angle, or
//! golden-section search where the extreme is sharp against the row step
//! (the wrist angles of [`crate::pose`]). A parabolic step that falls below
//! every point it kept (a sharp peak next to a fold of the swept joint, where
//! the value is far from a parabola) hands its bracket to golden-section
//! search ([`stray_bracket`]). The outer swept joints of
//! `DOR >= 2` are projected from their samples ([`SpatialPreimage::outer_projection`]).

use super::rows::Configuration;
use super::SpatialPreimage;
use crate::arc::{Arc, ArcSet};
use crate::curve::{
    chord_point, crossing_on_piece, feasible_window, golden_search, joints_dist, local_extremes,
    local_extremes_at, piece_arc, signed_diff, Joints, LocalExtreme, RefinedExtreme, GOLDEN_STEPS,
};

impl SpatialPreimage<'_> {
    /// The projection onto the outer swept joint of dimension `d`: the arcs
    /// between cyclically neighbouring samples that both have a non-empty
    /// pre-image, where they meet the joint's limit only if a path on the
    /// pre-image along the joint joins the two
    /// ([`SpatialPreimage::outer_span_covered`]); else the samples alone.
    pub(super) fn outer_projection(&self, d: usize) -> ArcSet {
        let g = self.graph();
        let samples = self.solver.outer_samples();
        let counts: Vec<usize> = samples.iter().map(Vec::len).collect();
        let total: usize = counts.iter().product();
        let stride: usize = counts[d + 1..].iter().product();
        let mut nonempty = vec![false; total];
        for &o in &g.outer {
            nonempty[o] = true;
        }
        let mut arcs = Vec::new();
        for o in 0..total {
            if !nonempty[o] {
                continue;
            }
            let k = (o / stride) % counts[d];
            let next = o - k * stride + ((k + 1) % counts[d]) * stride;
            let v = samples[d][k];
            let w = samples[d][(k + 1) % counts[d]];
            let piece = piece_arc(v, w);
            // Where the bridged piece can decide C2 (it meets the joint's
            // limits), a path on the pre-image along the outer joint must
            // join the samples: a pre-image that vanishes between them (a
            // gap of the projection) is not bridged there.
            let limit = ArcSet::from_arc(self.solver.limits[self.solver.outer[d]]);
            let meets_limits = !ArcSet::from_arc(piece).intersection(&limit).is_empty();
            let bridged = nonempty[next]
                && counts[d] > 1
                && (!meets_limits || self.outer_span_covered(o, next, d));
            if bridged {
                arcs.push(piece);
            } else {
                arcs.push(Arc::point(v));
            }
        }
        ArcSet::from_arcs(arcs)
    }

    /// The extreme values of joint `i` refined on the curve: at every vertex
    /// where `theta_i` has a local extremum along the graph (both neighbours
    /// on the same side), and where the swept joint runs monotonically through
    /// the three vertices, successive parabolic interpolation in the swept
    /// angle locates the critical point (`n_i = 0`, DESIGN.md section 2) on
    /// the manifold; the arc from the vertex to it is returned. With `margin`
    /// only vertices whose three points are feasible take part.
    fn refined_extremes(&self, i: usize, margin: Option<&dyn Fn(&Joints) -> f64>) -> Vec<Arc> {
        self.refined_extremes_by(&|p: &Joints| p[i], margin, false, false, false)
            .into_iter()
            .map(|e| e.arc)
            .collect()
    }

    /// [`Self::refined_extremes`] of any angle `value(theta)` that is a smooth
    /// function of the configuration along the curve (a joint, or a wrist
    /// angle computed from the configuration, [`crate::pose`]). With `golden`
    /// the extreme is located by [`GOLDEN_STEPS`] steps of golden-section
    /// search between the neighbouring vertices instead of successive
    /// parabolic interpolation: slower, and robust where the extreme is sharp
    /// against the row step (a wrist angle near the wrist singularity). With
    /// `maxima_only` the minima are skipped. With `window` (golden searches
    /// only), where the best value is `>= 0` the ends of the stretch around
    /// it where the value stays `>= 0` are located by bisection towards both
    /// neighbours ([`RefinedExtreme::window_ends`]).
    pub(crate) fn refined_extremes_by(
        &self,
        value: &dyn Fn(&Joints) -> f64,
        margin: Option<&dyn Fn(&Joints) -> f64>,
        golden: bool,
        maxima_only: bool,
        window: bool,
    ) -> Vec<RefinedExtreme> {
        let g = self.graph();
        local_extremes(
            &g.vertices,
            &g.edges,
            self.solver.inner,
            value,
            margin,
            maxima_only,
        )
        .filter_map(|e| self.refine(&e, value, margin, golden, window))
        .collect()
    }

    /// The vertices of the graph where a value has a local extremum
    /// ([`local_extremes_at`]: the value and the margin read by vertex
    /// index), each to be refined by [`Self::refine`]: for a caller that
    /// holds the values, or refines only some of the extremes, in its own
    /// order.
    pub(crate) fn local_extremes_at<'g>(
        &'g self,
        value_at: impl Fn(usize) -> f64 + 'g,
        margin_at: Option<impl Fn(usize) -> f64 + 'g>,
        maxima_only: bool,
    ) -> impl Iterator<Item = LocalExtreme<'g>> {
        let g = self.graph();
        local_extremes_at(
            &g.vertices,
            &g.edges,
            self.solver.inner,
            value_at,
            margin_at,
            maxima_only,
        )
    }

    /// One extreme `e` of the walk over the graph refined on the curve (the
    /// search of [`Self::refined_extremes_by`], with the same `value`,
    /// `margin`, `golden` and `window`); `None` where the search did not move
    /// off the vertex.
    pub(crate) fn refine(
        &self,
        e: &LocalExtreme<'_>,
        value: &dyn Fn(&Joints) -> f64,
        margin: Option<&dyn Fn(&Joints) -> f64>,
        golden: bool,
        window: bool,
    ) -> Option<RefinedExtreme> {
        let g = self.graph();
        let s = self.solver;
        let outer_vals = &s.outer_values;
        let k = s.inner;
        let (pu, pv, pw) = (e.pu, e.pv, e.pw);
        let (yv, sign, qu, qw) = (e.yv, e.sign, e.qu, e.qw);
        // The point of the row of `v`'s outer sample at swept angle `xs` on
        // the piece from `from` to `to` ([`Self::point_on_piece`]).
        let on_piece = |xs: f64, from: &Joints, to: &Joints, t: f64| {
            self.point_on_piece(&outer_vals[g.outer[e.v]], xs, from, to, t)
        };
        if !e.monotone {
            // `v` is a turning point of the swept joint (or next to one):
            // the extreme lies on one of its two pieces, each a graph over
            // the swept joint; each is searched on its own.
            let (mut best, mut best_cfg) = (yv, *pv);
            for (from, to, qf, qt) in [(pu, pv, qu, pv[k]), (pv, pw, pv[k], qw)] {
                if (qt - qf).abs() < 1e-12 {
                    continue;
                }
                let eval = |xs: f64| -> (f64, Option<Joints>) {
                    let t = (xs - qf) / (qt - qf);
                    match on_piece(xs, from, to, t) {
                        Some(c) if !margin.is_some_and(|m| m(&c.theta) < 0.0) => (
                            sign * (yv + signed_diff(yv, value(&c.theta))),
                            Some(c.theta),
                        ),
                        _ => (f64::NEG_INFINITY, None),
                    }
                };
                let search = golden_search(qf.min(qt), qf.max(qt), GOLDEN_STEPS, eval);
                if let (f, Some(c)) = search.best {
                    if f > sign * best {
                        best = sign * f;
                        best_cfg = c;
                    }
                }
            }
            return e.refined(best, best_cfg, None);
        }
        // Points (q, theta_i) unwrapped about the vertex; maximise
        // sign * theta_i.
        let mut pts = [(qu, yv + e.du), (pv[k], yv), (qw, yv + e.dw)];
        let (lo, hi) = (qu.min(qw), qu.max(qw));
        let mut best = yv;
        let mut best_cfg = *pv;
        let mut window_ends = None;
        // The point of this branch at xs: on the piece between the
        // bracketing vertices, near its chord ([`on_chord`]). An `xs` at
        // `u`'s angle itself (a parabolic step clamped to the bracket) is
        // `u`'s piece at `t = 0`, not the other piece's chord extended to
        // `t = -1`, whose nearest root may lie on another branch.
        let point_at = |xs: f64| -> Option<Configuration> {
            let (from, to, t) =
                if (xs - qu) * (pv[k] - qu) >= 0.0 && (xs - pv[k]) * (qu - pv[k]) >= 0.0 {
                    (pu, pv, (xs - qu) / (pv[k] - qu))
                } else {
                    (pv, pw, (xs - pv[k]) / (qw - pv[k]))
                };
            on_piece(xs, from, to, t)
        };
        // `sign * value` at the point of the branch at x, for golden-section
        // search (`-inf` where there is none or it is infeasible).
        let eval = |x: f64| -> (f64, Option<Configuration>) {
            match point_at(x) {
                Some(c) if margin.is_none_or(|m| m(&c.theta) >= 0.0) => {
                    (sign * (yv + signed_diff(yv, value(&c.theta))), Some(c))
                }
                _ => (f64::NEG_INFINITY, None),
            }
        };
        if golden {
            // Golden-section search of sign * value over [lo, hi]: robust
            // where the extreme is sharp against the row step.
            let (improved, found) = golden_search(lo, hi, GOLDEN_STEPS, eval).improve(sign, best);
            best = improved;
            let mut best_x = None;
            if let Some((c, x)) = found {
                best_cfg = c.theta;
                best_x = Some(x);
            }
            if let Some(xb) = best_x.filter(|_| window && value(&best_cfg) >= 0.0) {
                // Bisect for the last point with value >= 0 towards each end.
                let inside = |x: f64| {
                    point_at(x)
                        .filter(|c| value(&c.theta) >= 0.0)
                        .map(|c| c.theta)
                };
                window_ends = Some(feasible_window(xb, [lo, hi], best_cfg, inside));
            }
        } else {
            let mut stray = None;
            for _ in 0..5 {
                let [(x0, y0), (x1, y1), (x2, y2)] = pts;
                let den = (x1 - x0) * (y1 - y2) - (x1 - x2) * (y1 - y0);
                if den.abs() < 1e-300 {
                    break;
                }
                let num = (x1 - x0).powi(2) * (y1 - y2) - (x1 - x2).powi(2) * (y1 - y0);
                let xs = (x1 - 0.5 * num / den).clamp(lo, hi);
                let Some(c) = point_at(xs) else {
                    break;
                };
                if margin.is_some_and(|m| m(&c.theta) < 0.0) {
                    break;
                }
                let ys = yv + signed_diff(yv, value(&c.theta));
                if sign * ys > sign * best {
                    best = ys;
                    best_cfg = c.theta;
                }
                // Keep the three best points.
                let worst = (0..3)
                    .min_by(|&a, &b| (sign * pts[a].1).total_cmp(&(sign * pts[b].1)))
                    .expect("three points");
                if sign * ys <= sign * pts[worst].1 {
                    stray = Some((xs, ys));
                    break;
                }
                pts[worst] = (xs, ys);
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            }
            if let Some(bracket) = stray.and_then(|s| stray_bracket(&pts, s, sign)) {
                // The parabola's step fell below every kept point: the
                // value is far from a parabola in the swept angle (a sharp
                // peak next to a fold of the swept joint). The best point's
                // neighbours bracket a higher value; golden-section search
                // locates it.
                let search = golden_search(bracket.0, bracket.1, GOLDEN_STEPS, eval);
                if let (f, Some(c)) = search.best {
                    if f > sign * best {
                        best = sign * f;
                        best_cfg = c.theta;
                    }
                }
            }
        }
        e.refined(best, best_cfg, window_ends)
    }

    /// `P_i` with the extremes always refined on the curve (the projection
    /// [`TaskPreimage::projection`](crate::conditions::TaskPreimage::projection) refines only where a decision can depend
    /// on them); for comparisons with an oracle.
    pub fn refined_projection(&self, joint: usize) -> ArcSet {
        if let Some(d) = self.solver.outer.iter().position(|&j| j == joint) {
            return self.outer_projection(d);
        }
        let mut p = self.arcs_of(joint, None);
        for a in self.refined_extremes(joint, None) {
            p.insert(a);
        }
        p
    }
}

impl SpatialPreimage<'_> {
    /// The exact point of the graph's piece from the vertex `f` (`margin >=
    /// 0`) to the vertex `o` (`margin < 0`) of one outer sample that lies on
    /// the feasible side of where the margin crosses 0
    /// ([`crossing_on_piece`], in the swept angle): each step's point is the
    /// row's root on the piece ([`on_chord`], else followed along it,
    /// [`Self::tracked`]). `None` where the piece is no graph
    /// over the swept joint (the pair of a turning point) or no point of it
    /// is found: the caller then keeps the vertex `f` alone.
    pub(crate) fn limit_crossing(
        &self,
        f: usize,
        o: usize,
        margin: &dyn Fn(&Joints) -> f64,
    ) -> Option<Joints> {
        let g = self.graph();
        let s = self.solver;
        let k = s.inner;
        if g.outer[f] != g.outer[o] {
            return None;
        }
        let (from, to) = (&g.vertices[f], &g.vertices[o]);
        let span = signed_diff(from[k], to[k]);
        if span.abs() < 1e-9 {
            return None;
        }
        let outer_vals = s.outer_values[g.outer[f]].as_slice();
        let point = |t: f64| {
            self.point_on_piece(outer_vals, from[k] + t * span, from, to, t)
                .map(|c| c.theta)
        };
        crossing_on_piece(&point, margin(from), margin(to), margin)
    }

    /// The point at swept angle `xs` (the outer swept joints at
    /// `outer_vals`) on the curve piece from `from` to `to`, at the fraction
    /// `t` of its chord: the row's root on the chord ([`on_chord`]), else
    /// followed along the piece ([`Self::tracked`]). Only the roots that
    /// `on_chord` can take or weigh are found: those whose solved joint is
    /// within twice the chord's length of the chord's point (any other lies
    /// farther than 4 times the largest distance `on_chord` accepts), so the
    /// point is the one all the row's roots give.
    fn point_on_piece(
        &self,
        outer_vals: &[f64],
        xs: f64,
        from: &Joints,
        to: &Joints,
        t: f64,
    ) -> Option<Configuration> {
        let s = self.solver;
        let n = s.consts.len();
        let row = s.row(outer_vals, xs);
        self.extra_rows.set(self.extra_rows.get() + 1);
        let center = from[s.b] + t * signed_diff(from[s.b], to[s.b]);
        let radius = 2.0 * joints_dist(from, to, n) + 1e-8;
        let cfgs = s.solve_row_near(&row, self.r, self.z, center, radius);
        on_chord(&cfgs, from, to, t, n)
            .copied()
            .or_else(|| self.tracked(outer_vals, from, to, t, xs))
    }

    /// The point of the curve piece from `from` to `to` at swept angle `xs`
    /// (the fraction `t` of the piece) where the piece bends too far from its
    /// chord for [`on_chord`]: followed from the nearer end in
    /// [`TRACK_STEPS`] equal steps of the swept angle, each step's point the
    /// row's root nearest the one before, taken only where it is clearly
    /// nearer than any other root. `None` where a step is ambiguous.
    fn tracked(
        &self,
        outer_vals: &[f64],
        from: &Joints,
        to: &Joints,
        t: f64,
        xs: f64,
    ) -> Option<Configuration> {
        let s = self.solver;
        let n = s.consts.len();
        let k = s.inner;
        let span = signed_diff(from[k], to[k]);
        let (mut prev, x0) = if t <= 0.5 {
            (*from, xs - t * span)
        } else {
            (*to, xs + (1.0 - t) * span)
        };
        let mut found = None;
        for i in 1..=TRACK_STEPS {
            let x = x0 + (xs - x0) * i as f64 / TRACK_STEPS as f64;
            let cfgs = self.solve_row_at(outer_vals, x);
            let (d0, c) = clearly_nearest(&cfgs, &prev, n)?;
            if d0 > TRACK_MAX_STEP {
                return None;
            }
            prev = c.theta;
            found = Some(*c);
        }
        found
    }
}

/// The bracket of a parabolic search whose last step `stray` fell below
/// every kept point `pts` (ascending in `x`): the neighbours of the best of
/// the four points, where that best point lies strictly between them and
/// the stray step moved farther than rounding from it; `None` otherwise (the
/// search had converged, or the best point is at an end).
fn stray_bracket(pts: &[(f64, f64); 3], stray: (f64, f64), sign: f64) -> Option<(f64, f64)> {
    let mut all = [pts[0], pts[1], pts[2], stray];
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    let b = (0..4).max_by(|&i, &j| (sign * all[i].1).total_cmp(&(sign * all[j].1)))?;
    if b == 0 || b == 3 {
        return None;
    }
    let (xl, xr) = (all[b - 1].0, all[b + 1].0);
    if (stray.0 - all[b].0).abs() <= 1e-9 * (1.0 + all[b].0.abs()) || xr - xl <= 0.0 {
        return None;
    }
    Some((xl, xr))
}

/// Steps of [`SpatialPreimage::tracked`] from a piece's end to the point.
const TRACK_STEPS: usize = 8;

/// The largest joint-space move (radians) one tracking step may take.
const TRACK_MAX_STEP: f64 = 0.5;

/// The root of `cfgs` on the curve piece from `from` to `to` at the fraction
/// `t` of its chord: the root nearest the chord's point, if it is within half
/// the chord's length (the curve leaves the chord by `O(h^2)`) and clearly
/// nearer than any other root (another branch passing close, near a singular
/// point, is not taken).
fn on_chord<'c>(
    cfgs: &'c [Configuration],
    from: &Joints,
    to: &Joints,
    t: f64,
    n: usize,
) -> Option<&'c Configuration> {
    let chord = chord_point(from, to, t, n);
    let chord_len = joints_dist(from, to, n);
    let (d0, c) = clearly_nearest(cfgs, &chord, n)?;
    if d0 > 0.5 * chord_len + 1e-9 {
        return None;
    }
    Some(c)
}

/// The root of `cfgs` nearest `reference` (by [`joints_dist`]), with its
/// distance, if it is clearly nearer than any other root: the runner-up at
/// least 4 times as far, plus `1e-9`. Of equally near roots, the first
/// (the order of a stable sort by `total_cmp`).
fn clearly_nearest<'c>(
    cfgs: &'c [Configuration],
    reference: &Joints,
    n: usize,
) -> Option<(f64, &'c Configuration)> {
    let mut nearest: Option<(f64, &Configuration)> = None;
    let mut runner_up: Option<f64> = None;
    for c in cfgs {
        let d = joints_dist(&c.theta, reference, n);
        match nearest {
            Some((d0, _)) if !d.total_cmp(&d0).is_lt() => {
                if runner_up.is_none_or(|r| d.total_cmp(&r).is_lt()) {
                    runner_up = Some(d);
                }
            }
            _ => {
                runner_up = nearest.map(|(d0, _)| d0);
                nearest = Some((d, c));
            }
        }
    }
    let (d0, c) = nearest?;
    if runner_up.unwrap_or(f64::INFINITY) < 4.0 * d0 + 1e-9 {
        return None;
    }
    Some((d0, c))
}

#[cfg(test)]
mod tests {
    use super::stray_bracket;

    #[test]
    fn a_stray_step_brackets_the_best_point_by_its_neighbours() {
        // Maximising: the step to 1.0 fell below every kept point; the best
        // (0.6) lies between 0.5 and 1.0.
        let pts = [(0.0, 1.0), (0.5, 2.0), (0.6, 2.5)];
        assert_eq!(stray_bracket(&pts, (1.0, 0.5), 1.0), Some((0.5, 1.0)));
        // Minimising reads the values with the other sign.
        let pts = [(0.0, -1.0), (0.5, -2.0), (0.6, -2.5)];
        assert_eq!(stray_bracket(&pts, (1.0, -0.5), -1.0), Some((0.5, 1.0)));
        // A best point at an end has no bracket.
        let pts = [(0.0, 3.0), (0.5, 2.0), (0.6, 1.0)];
        assert_eq!(stray_bracket(&pts, (1.0, 0.5), 1.0), None);
        // A step that stayed on the best point (converged) is no stray.
        let pts = [(0.0, 1.0), (0.5, 2.0), (0.6, 2.5)];
        assert_eq!(stray_bracket(&pts, (0.6, 2.5 - 1e-15), 1.0), None);
    }
}
