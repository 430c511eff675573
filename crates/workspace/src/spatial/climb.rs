//! The climbs of `DOR >= 2`: extremes between the samples of the outer
//! swept joints, located on the pre-image surface (the notes on the
//! `impl` block below).

use super::rows::Configuration;
use super::{SpatialPreimage, C1_WINDOW_MARGIN, MAX_ROOT_MOVE, OUTER_ROWS_PER_TURN};
use crate::arc::{Arc, ArcSet};
use crate::curve::{
    chord_point, golden_search, joints_dist, piece_arc, signed_diff, Joints, RefinedExtreme,
};
use std::f64::consts::TAU;

/// Steps of each golden-section line search of a climb on the pre-image
/// surface (`DOR >= 2`, [`SpatialPreimage::climb`]).
const CLIMB_GOLDEN_STEPS: usize = 8;
/// Sweeps over the swept coordinates of one climb (it stops earlier once a
/// sweep gains nothing).
const CLIMB_SWEEPS: usize = 4;
/// Candidates for a feasible window of condition C1 (`DOR >= 2`): the
/// vertices of highest limit margin, at most this many, each at least
/// `-C1_WINDOW_MARGIN` (radians) to be climbed, at least `-DESCENT_MARGIN`
/// to be descended from (`patch.rs`).
const C1_WINDOW_CANDIDATES: usize = 4;
/// Points of a projection's arcs within this (radians) of a gap edge start a
/// climb towards it.
const CLIMB_REACH: f64 = 0.3;
/// Infeasible vertices whose base angle is this near (radians) the known
/// base angles are not climbed for a window (they sit at its edge).
const CLIMB_KNOWN: f64 = 0.05;
/// Vertices this far below the limits (radians), beyond `C1_WINDOW_MARGIN`,
/// are candidates of C1's window for the descent in joint space alone
/// (`patch.rs`): a patch between two outer samples can lie that far from
/// both (fuzz12: 0.154 rad).
const DESCENT_MARGIN: f64 = 0.3;
/// Climbs at each gap edge, from the starts nearest the edge.
const CLIMB_STARTS: usize = 3;
/// Slack (radians) for a start point at an edge.
const ANGLE_TOL: f64 = 1e-9;
/// One move of a climb's path: from, to, and the swept coordinate moved.
type ClimbMove = (Joints, Joints, usize);
/// A move of a climb's path that carries a joint over a gap's edge is cut
/// until its parts move less than this (radians) to show it stays on one
/// sheet ([`SpatialPreimage::joined`]).
const JOIN_FINE: f64 = 0.005;
/// The most bisections of such a move.
const JOIN_DEPTH: usize = 8;
/// The largest share of a move that half of it may take on one sheet
/// ([`SpatialPreimage::joined`]): a half, with room for the curvature and for
/// the square-root motion next to a fold of the coordinate (`1/sqrt 2`).
const JOIN_SHRINK: f64 = 0.8;

/// Outer-joint refinement for `DOR >= 2`.
///
/// The graph holds curves at sampled values of the outer swept joints, so its
/// projections and base angles are unions over slices of the pre-image
/// surface: inner bounds whose extremes are off by up to `O(h^2)` in the
/// outer step `h`, and which miss a feasible patch narrower than `h`. Where
/// such an extreme decides a condition it is climbed to on the surface: the
/// surface is parametrised near a point by the swept coordinates (the exactly
/// swept joint and the outer ones), a point at given coordinates is the root
/// of that row nearest the current point, and golden-section line searches
/// along each coordinate in turn maximise the score. Every accepted point is
/// an exact point of the pre-image and the path between accepted points stays
/// on one sheet, so what a climb adds is still an inner bound.
impl SpatialPreimage<'_> {
    /// The roots of the row with the swept joints at `reference`'s values,
    /// except joint `j` at `x`.
    fn roots_at(&self, reference: &Joints, j: usize, x: f64) -> Vec<Configuration> {
        let s = self.solver;
        let mut outer_vals: Vec<f64> = s.outer.iter().map(|&k| reference[k]).collect();
        let mut q = reference[s.inner];
        if j == s.inner {
            q = x;
        } else if let Some(d) = s.outer.iter().position(|&k| k == j) {
            outer_vals[d] = x;
        }
        self.solve_row_at(&outer_vals, q)
    }

    /// The root nearest `near` among `roots`, if it is clearly nearer than
    /// any other (at most half the runner-up's distance), with its distance.
    pub(super) fn nearest_root(
        &self,
        roots: &[Configuration],
        near: &Joints,
    ) -> Option<(f64, Joints)> {
        let n = self.solver.consts.len();
        let mut by_dist: Vec<(f64, Joints)> = roots
            .iter()
            .map(|c| (joints_dist(&c.theta, near, n), c.theta))
            .collect();
        by_dist.sort_by(|a, b| a.0.total_cmp(&b.0));
        let &(d0, theta) = by_dist.first()?;
        let runner_up = by_dist.get(1).map_or(f64::INFINITY, |x| x.0);
        (runner_up >= 2.0 * d0 + 1e-12).then_some((d0, theta))
    }

    /// The pre-image point with the swept joints at `reference`'s values,
    /// except joint `j` at `x`, on the sheet of `reference`: the row's nearest
    /// root, if it is within [`MAX_ROOT_MOVE`] and clearly nearer than any
    /// other.
    fn surface_point(&self, reference: &Joints, j: usize, x: f64) -> Option<(f64, Joints)> {
        let (d0, theta) = self.nearest_root(&self.roots_at(reference, j, x), reference)?;
        (d0 <= MAX_ROOT_MOVE).then_some((d0, theta))
    }

    /// Whether halfway between `reference` and `theta` (a move of `d0` in
    /// joint space with joint `j` from `reference[j]` to `x`) the surface
    /// stays near the chord, within a quarter of the move: a root of another
    /// sheet, taken where the reference's sheet folds back, fails this test.
    fn stays_on_sheet(
        &self,
        reference: &Joints,
        theta: &Joints,
        d0: f64,
        j: usize,
        x: f64,
    ) -> bool {
        let chord = chord_point(reference, theta, 0.5, self.solver.consts.len());
        let mid = 0.5 * (reference[j] + x);
        self.nearest_root(&self.roots_at(reference, j, mid), &chord)
            .is_some_and(|(dm, _)| dm <= 0.25 * d0 + 1e-9)
    }

    /// Maximises `score` over the pre-image surface from `start` (see the
    /// notes of this block); returns the best point found (`start` if none
    /// beats it). A score of `-inf` marks points that do not count.
    fn climb(&self, start: &Joints, score: &dyn Fn(&Joints) -> f64) -> (f64, Joints) {
        self.climb_path(start, score).0
    }

    /// [`Self::climb`], with the moves of its path: `(from, to, coordinate)`
    /// for each improvement, in order.
    fn climb_path(
        &self,
        start: &Joints,
        score: &dyn Fn(&Joints) -> f64,
    ) -> ((f64, Joints), Vec<ClimbMove>) {
        let s = self.solver;
        let mut best = (score(start), *start);
        let mut links = Vec::new();
        if !best.0.is_finite() {
            return (best, links);
        }
        let inner_step = TAU / s.rows_per_turn as f64;
        let outer_step = TAU / OUTER_ROWS_PER_TURN as f64;
        let coords: Vec<(usize, f64)> = std::iter::once((s.inner, inner_step))
            .chain(s.outer.iter().map(|&j| (j, outer_step)))
            .collect();
        for _ in 0..CLIMB_SWEEPS {
            let before = best.0;
            for &(j, h) in &coords {
                let reference = best.1;
                // A point that would improve on the best is checked to be on
                // the reference's sheet (one more row); others need not be.
                let eval = |x: f64, best: f64| -> (f64, Option<Joints>) {
                    match self.surface_point(&reference, j, x) {
                        Some((d0, t)) => {
                            let f = score(&t);
                            if f <= best || self.stays_on_sheet(&reference, &t, d0, j, x) {
                                (f, Some(t))
                            } else {
                                (f64::NEG_INFINITY, None)
                            }
                        }
                        None => (f64::NEG_INFINITY, None),
                    }
                };
                let mut running = best.0;
                let (f, c) = golden_search(
                    reference[j] - h,
                    reference[j] + h,
                    CLIMB_GOLDEN_STEPS,
                    |x| {
                        let r = eval(x, running);
                        if r.1.is_some() && r.0 > running {
                            running = r.0;
                        }
                        r
                    },
                )
                .best;
                if let Some(c) = c.filter(|_| f > best.0) {
                    links.push((best.1, c, j));
                    best = (f, c);
                }
            }
            if best.0 <= before + 1e-12 {
                break;
            }
        }
        (best, links)
    }

    /// Whether the move from `a` to `b` along swept coordinate `j` (the
    /// others equal) stays on one sheet of the pre-image: bisected until a
    /// part moves less than [`JOIN_FINE`] (or [`JOIN_DEPTH`] times), at
    /// each halfway value of `j` the row's root clearly nearest the chord's
    /// midpoint lies within a quarter of the move from it, and each half
    /// moves at most [`JOIN_SHRINK`] of the whole. On one smooth sheet the
    /// halves move half as far; a move between two sheets that pass close
    /// (the two edges of a narrow gap of a projection) keeps their distance
    /// however finely it is cut.
    fn joined(&self, a: &Joints, b: &Joints, j: usize, depth: usize) -> bool {
        let n = self.solver.consts.len();
        let d = joints_dist(a, b, n);
        if d <= JOIN_FINE || depth == 0 {
            return true;
        }
        let chord = chord_point(a, b, 0.5, n);
        let x = chord[j];
        let Some((dm, m)) = self.nearest_root(&self.roots_at(a, j, x), &chord) else {
            return false;
        };
        dm <= 0.25 * d + 1e-9
            && joints_dist(a, &m, n) <= JOIN_SHRINK * d + 1e-9
            && joints_dist(&m, b, n) <= JOIN_SHRINK * d + 1e-9
            && self.joined(a, &m, j, depth - 1)
            && self.joined(&m, b, j, depth - 1)
    }

    /// Candidate starts of climbs: the graph's vertices and the refined
    /// extremes' points.
    fn climb_candidates<'s>(
        &'s self,
        extremes: &'s [RefinedExtreme],
    ) -> impl Iterator<Item = &'s Joints> {
        self.graph()
            .vertices
            .iter()
            .chain(extremes.iter().map(|e| &e.best))
    }

    /// Climbs at both edges of every gap of `p`, the projection onto `joint`
    /// (within `limit` if given): from each of the [`CLIMB_STARTS`] candidate
    /// points nearest each edge, towards the edge and into the gap; the arc
    /// from each start's angle to its best is added to `p`. A climb is a
    /// local search on the surface, so one start can stall where another
    /// gets through.
    pub(super) fn climb_gap_edges(
        &self,
        joint: usize,
        p: &mut ArcSet,
        extremes: &[RefinedExtreme],
        limit: Option<Arc>,
    ) {
        let mut gaps = p.complement();
        if let Some(l) = limit {
            gaps = gaps.intersection(&ArcSet::from_arc(l));
        }
        for gap in gaps.arcs() {
            let (g0, g1) = (gap.start(), gap.end());
            // Upward from below g0, downward from above g1.
            for up in [true, false] {
                let reach = |t: &Joints| {
                    if up {
                        signed_diff(g0, t[joint])
                    } else {
                        signed_diff(t[joint], g1)
                    }
                };
                let mut starts: Vec<&Joints> = self
                    .climb_candidates(extremes)
                    .filter(|t| (-CLIMB_REACH..=ANGLE_TOL).contains(&reach(t)))
                    .collect();
                starts.sort_by(|a, b| reach(b).total_cmp(&reach(a)));
                let score = |t: &Joints| {
                    let d = reach(t);
                    if d < -CLIMB_REACH - MAX_ROOT_MOVE {
                        f64::NEG_INFINITY
                    } else {
                        d
                    }
                };
                let edge = if up { g0 } else { g1 };
                for start in starts.into_iter().take(CLIMB_STARTS) {
                    let ((_, mut best), links) = self.climb_path(start, &score);
                    // A move that carries the joint over the gap's edge must
                    // stay on one sheet at a fine scale; the path ends
                    // before the first that does not.
                    for (from, to, j) in links {
                        let over = piece_arc(from[joint], to[joint]).contains(edge);
                        if over && !self.joined(&from, &to, j, JOIN_DEPTH) {
                            best = from;
                            break;
                        }
                    }
                    p.insert(piece_arc(start[joint], best[joint]));
                }
            }
        }
    }

    /// Outer-joint refinement of the base angles `t` of condition C1: when
    /// `t` is empty, the near-feasible vertices are climbed on the limit
    /// margin (a feasible patch between the samples); with `need_range`, each
    /// end of `t`'s arcs is climbed on `theta_1` among feasible points.
    pub(super) fn climb_base_angles(
        &self,
        t: &mut ArcSet,
        extremes: &[RefinedExtreme],
        margin: &dyn Fn(&Joints) -> f64,
        need_range: bool,
    ) {
        let mut windows: Vec<Joints> = Vec::new();
        if t.is_empty() || need_range {
            // Local maxima of the margin along the curves, off the known
            // base angles.
            let g = self.graph();
            let m: Vec<f64> = g.vertices.iter().map(margin).collect();
            let mut top = vec![true; m.len()];
            for &(a, b) in &g.edges {
                if m[b] > m[a] {
                    top[a] = false;
                } else if m[a] > m[b] {
                    top[b] = false;
                }
            }
            let known = |x: f64| {
                t.contains(x) || t.contains(x + CLIMB_KNOWN) || t.contains(x - CLIMB_KNOWN)
            };
            let mut near: Vec<(f64, &Joints)> = g
                .vertices
                .iter()
                .enumerate()
                .filter(|&(v, p)| {
                    top[v] && (-DESCENT_MARGIN..-ANGLE_TOL).contains(&m[v]) && !known(p[0])
                })
                .map(|(v, p)| (m[v], p))
                .collect();
            near.sort_by(|a, b| b.0.total_cmp(&a.0));
            for &(mv, v) in near.iter().take(C1_WINDOW_CANDIDATES) {
                if t.contains(v[0]) {
                    continue;
                }
                // A vertex below -C1_WINDOW_MARGIN is only descended from.
                let (m, mut best) = if mv >= -C1_WINDOW_MARGIN {
                    self.climb(v, &|p: &Joints| margin(p))
                } else {
                    (mv, *v)
                };
                let mut found = m >= 0.0;
                if !found {
                    // Next to a fold no coordinate move may stay on the
                    // sheet: steps in joint space instead (`patch.rs`).
                    if let Some(q) = self.feasible_by_null_space(v) {
                        (best, found) = (q, margin(&q) >= 0.0);
                    }
                }
                if found {
                    t.insert(Arc::point(best[0]));
                    windows.push(best);
                    if !need_range {
                        return;
                    }
                }
            }
        }
        if !need_range || t.is_empty() || t.is_full() {
            return;
        }
        for arc in t.arcs() {
            for up in [true, false] {
                let e = if up { arc.end() } else { arc.start() };
                let reach = |p: &Joints| {
                    if up {
                        signed_diff(e, p[0])
                    } else {
                        signed_diff(p[0], e)
                    }
                };
                let start = self
                    .climb_candidates(extremes)
                    .chain(&windows)
                    .filter(|p| margin(p) >= 0.0 && (-CLIMB_REACH..=ANGLE_TOL).contains(&reach(p)))
                    .max_by(|a, b| reach(a).total_cmp(&reach(b)));
                let Some(start) = start else { continue };
                let score = |p: &Joints| {
                    if margin(p) >= 0.0 {
                        reach(p)
                    } else {
                        f64::NEG_INFINITY
                    }
                };
                let (_, best) = self.climb(start, &score);
                t.insert(piece_arc(start[0], best[0]));
            }
        }
    }
}
