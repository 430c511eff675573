//! Pieces across the outer samples (`DOR >= 2`): the pre-image surface
//! between two neighbouring samples of an outer swept joint, where the rows
//! alone leave a comb.
//!
//! The graph links roots along the exactly swept joint only, so the surface
//! between two outer samples is seen only through the climbs. Where the
//! exactly swept joint leaves a solved joint (nearly) still along the rows,
//! that joint moves with the outer joint alone: a joint whose axis (nearly)
//! coincides with an outer joint's (a coaxial partner), or the members of a
//! spherical group when a near-coaxial partner of joint 1 is swept. Its
//! projection is then a comb of teeth one outer step apart, and C2 fails
//! where the surface covers the limit. The solver flags such a choice
//! (`cross_link`, an exactly swept joint of quality below 1,
//! [`super::solver`]); its pre-images then also link each precomputed row
//! to the row with the same swept angle at the neighbouring sample of each
//! outer joint, as the graph links rows along the swept joint: the interval
//! is first halved twice (no piece spans more than a quarter of the outer
//! step, [`CROSS_MIN_DEPTH`], so that a gap of the pre-image between the
//! samples is seen by a row inside it), the roots are
//! matched (least total move, each at most [`MAX_ROOT_MOVE`]), and a match
//! whose roots move more than [`DOUBLE_FOLD_MOVE`] must have the middle row
//! (the outer joint halfway) with as many roots, each piece passing within
//! [`BEND_FRACTION`] of its chord. Where that fails, or the root counts
//! differ (one of them may be empty: the surface is born or dies between the
//! samples), the outer interval is bisected to [`CROSS_DEPTH`]; where the
//! counts still differ there, a fold of the outer joint lies between the
//! rows and the pair that meets at it is joined, as the graph joins a
//! turning point of the swept joint ([`link_fold`]); what is still not
//! matched is not linked. Every piece joins exact points of one sheet, so the
//! projections stay inner bounds (to the first order of the step at a fold).
//!
//! The projection onto an outer joint itself joins two neighbouring samples
//! only where such a path along the outer joint is found
//! ([`SpatialPreimage::outer_span_covered`]).

use super::graph::{config_dist, match_rows, passes_near_chord, BEND_FRACTION, DOUBLE_FOLD_MOVE};
use super::rows::Configuration;
use super::{SpatialPreimage, MAX_ROOT_MOVE};
use crate::curve::{signed_diff, Joints};

/// Bisection depth of an outer interval whose rows do not match: an outer
/// step of `2 pi / 30` halved down to 0.1 degrees, as fine as the graph
/// brackets the turning points of the swept joint.
const CROSS_DEPTH: usize = 7;

/// The bisection depth from which the rows of an outer interval may be
/// linked ([`SpatialPreimage::link_outer`]): pieces across span at most a
/// quarter of the outer step, as the paths of
/// [`SpatialPreimage::outer_span_covered`] step.
const CROSS_MIN_DEPTH: usize = 2;
/// The first step of a path along an outer joint between two samples
/// ([`SpatialPreimage::outer_span_covered`]), as a fraction of the span: a
/// quarter of the outer step, 3 degrees at 30 samples a turn.
const SPAN_FIRST_STEP: f64 = 0.25;
/// The shortest step of such a path (a fraction of the span) before the row
/// is given up: 1/64 of the outer step, about 0.19 degrees.
const SPAN_MIN_STEP: f64 = 1.0 / 64.0;

/// The pieces across outer samples of one point: their end points (exact
/// configurations, the graph's and those of the bisection rows) and the
/// pieces between them.
#[derive(Debug, Clone, Default)]
pub(super) struct CrossPieces {
    pub(super) vertices: Vec<Joints>,
    pub(super) edges: Vec<(usize, usize)>,
}

/// One end of an outer interval: the outer joints' values and the row's
/// configurations.
type End<'c> = (&'c [f64], &'c [Configuration]);

impl SpatialPreimage<'_> {
    /// The pieces across outer samples (module notes), once per point; empty
    /// unless the solver links across.
    pub(super) fn cross_pieces(&self) -> &CrossPieces {
        self.cross.get_or_init(|| {
            let mut c = Box::<CrossPieces>::default();
            if self.solver.cross_link {
                self.link_across(&mut c);
            }
            c
        })
    }

    /// Whether every value of outer joint `d` between the outer samples `o`
    /// and `next` (its cyclic neighbour along `d`, the other outer joints
    /// equal) is attained on the pre-image: shown by a path along `d` alone.
    /// For some precomputed row `t` (the exactly swept joint held at its
    /// angle), a root at `o` is followed to a root at `next` by steps of at
    /// most [`SPAN_FIRST_STEP`] of the span: a step is taken where the row
    /// at its end has a root clearly nearest the current one (at most half
    /// the runner-up's distance), within [`MAX_ROOT_MOVE`], and the row
    /// halfway has a root within [`BEND_FRACTION`] of the move from the
    /// chord's midpoint; else the step is halved, down to [`SPAN_MIN_STEP`].
    /// Where the pre-image vanishes between the samples (a gap of the
    /// projection) no row's path gets across it.
    pub(super) fn outer_span_covered(&self, o: usize, next: usize, d: usize) -> bool {
        let s = self.solver;
        let (from, to) = (&s.outer_values[o], &s.outer_values[next]);
        let span = signed_diff(from[d], to[d]);
        (0..s.rows_per_turn).any(|t| {
            let start = self.solve_counted(&s.rows[o][t]);
            if start.is_empty() {
                return false;
            }
            let end = self.solve_counted(&s.rows[next][t]);
            !end.is_empty()
                && start
                    .iter()
                    .any(|c| self.follows_along_outer(t, from, d, span, c, &end))
        })
    }

    /// The path of [`Self::outer_span_covered`] from the root `start` of row
    /// `t` at the outer values `from`, along outer joint `d` by `span`, to
    /// one of the roots `end`.
    fn follows_along_outer(
        &self,
        t: usize,
        from: &[f64],
        d: usize,
        span: f64,
        start: &Configuration,
        end: &[Configuration],
    ) -> bool {
        let s = self.solver;
        let n = s.consts.len();
        let q = s.row_angle(t);
        let mut vals = from.to_vec();
        let mut at = *start;
        let (mut done, mut h) = (0.0_f64, SPAN_FIRST_STEP);
        let mut solve_at = |x: f64| {
            vals[d] = from[d] + span * x;
            self.solve_row_at(&vals, q)
        };
        while done < 1.0 {
            if h < SPAN_MIN_STEP {
                return false;
            }
            let x = (done + h).min(1.0);
            let roots = if x >= 1.0 { end.to_vec() } else { solve_at(x) };
            let step = self
                .nearest_root(&roots, &at.theta)
                .filter(|(dist, theta)| {
                    *dist <= MAX_ROOT_MOVE && {
                        let b = Configuration {
                            theta: *theta,
                            along: theta[s.b],
                        };
                        let mid = solve_at(0.5 * (done + x));
                        passes_near_chord(&mid, &at, &b, BEND_FRACTION * dist, n)
                    }
                });
            match step {
                Some((_, theta)) => {
                    at = Configuration {
                        theta,
                        along: theta[s.b],
                    };
                    done = x;
                    h = (2.0 * h).min(SPAN_FIRST_STEP);
                }
                None => h *= 0.5,
            }
        }
        true
    }

    fn link_across(&self, c: &mut CrossPieces) {
        let s = self.solver;
        let g = self.graph();
        if g.row_ids.is_empty() {
            return;
        }
        let samples = s.outer_samples();
        let counts: Vec<usize> = samples.iter().map(Vec::len).collect();
        let configs = |ids: &[usize]| -> Vec<Configuration> {
            ids.iter()
                .map(|&v| Configuration {
                    theta: g.vertices[v],
                    along: g.vertices[v][s.b],
                })
                .collect()
        };
        for d in 0..counts.len() {
            if counts[d] < 2 {
                continue;
            }
            let stride: usize = counts[d + 1..].iter().product();
            for o in 0..g.row_ids.len() {
                let k = (o / stride) % counts[d];
                let next = o - k * stride + ((k + 1) % counts[d]) * stride;
                for t in 0..s.rows_per_turn {
                    let (ia, ib) = (&g.row_ids[o][t], &g.row_ids[next][t]);
                    if ia.is_empty() && ib.is_empty() {
                        continue;
                    }
                    let (ca, cb) = (configs(ia), configs(ib));
                    let (oa, ob) = (&s.outer_values[o], &s.outer_values[next]);
                    self.link_outer(c, d, t, (oa, &ca), (ob, &cb), 0);
                }
            }
        }
    }

    /// Links the roots of row `t` at two values of outer joint `d` (the
    /// other outer joints equal), bisecting the interval where they do not
    /// match (module notes).
    fn link_outer(
        &self,
        c: &mut CrossPieces,
        d: usize,
        t: usize,
        lo: End<'_>,
        hi: End<'_>,
        depth: usize,
    ) {
        let s = self.solver;
        let n = s.consts.len();
        let ((va, ca), (vb, cb)) = (lo, hi);
        if ca.is_empty() && cb.is_empty() {
            return;
        }
        let matched =
            match_rows(ca, cb, n).filter(|(_, worst)| !ca.is_empty() && *worst <= MAX_ROOT_MOVE);
        // No piece spans more than a quarter of the outer step: a gap of the
        // pre-image between the samples is seen by a row inside it.
        let short = depth >= CROSS_MIN_DEPTH;
        if short
            && matched
                .as_ref()
                .is_some_and(|(_, worst)| *worst <= DOUBLE_FOLD_MOVE)
        {
            let (perm, _) = matched.expect("matched");
            push_pieces(c, ca, cb, &perm);
            return;
        }
        if depth >= CROSS_DEPTH {
            if matched.is_none() {
                link_fold(c, ca, cb, n);
            }
            return;
        }
        let mut mid = va.to_vec();
        mid[d] = va[d] + 0.5 * signed_diff(va[d], vb[d]);
        let cm = self.solve_row_at(&mid, s.row_angle(t));
        if let Some((perm, _)) = matched.filter(|_| short) {
            let bent = ca.iter().zip(&perm).any(|(a, &j)| {
                let dist = config_dist(a, &cb[j], n);
                dist > DOUBLE_FOLD_MOVE
                    && !passes_near_chord(&cm, a, &cb[j], BEND_FRACTION * dist, n)
            });
            if cm.len() == ca.len() && !bent {
                push_pieces(c, ca, cb, &perm);
                return;
            }
        }
        self.link_outer(c, d, t, lo, (&mid, &cm), depth + 1);
        self.link_outer(c, d, t, (&mid, &cm), hi, depth + 1);
    }
}

/// Links two rows whose root counts differ by a fold of the outer joint
/// between them (at the last bisection level, a step of 1.5 degrees): in the
/// row with more roots the closest pairs are the ones that meet at the fold,
/// and each is joined (the fold lies between its two roots to first order in
/// the step, as in the graph's turning points); the other roots are matched
/// to the row with fewer. Nothing is linked where a pair or a match moves
/// more than [`MAX_ROOT_MOVE`].
fn link_fold(c: &mut CrossPieces, ca: &[Configuration], cb: &[Configuration], n: usize) {
    let (big, small) = if ca.len() > cb.len() {
        (ca, cb)
    } else {
        (cb, ca)
    };
    if (big.len() - small.len()) % 2 != 0 {
        return;
    }
    let mut rest: Vec<usize> = (0..big.len()).collect();
    let mut pairs = Vec::new();
    while rest.len() > small.len() {
        let mut best = (0, 1, f64::INFINITY);
        for x in 0..rest.len() {
            for y in x + 1..rest.len() {
                let d = config_dist(&big[rest[x]], &big[rest[y]], n);
                if d < best.2 {
                    best = (x, y, d);
                }
            }
        }
        if best.2 > MAX_ROOT_MOVE {
            return;
        }
        pairs.push((rest[best.0], rest[best.1]));
        let (p, q) = (rest[best.0], rest[best.1]);
        rest.retain(|&k| k != p && k != q);
    }
    let left: Vec<Configuration> = rest.iter().map(|&k| big[k]).collect();
    let matched = match match_rows(&left, small, n) {
        Some((perm, worst)) if worst <= MAX_ROOT_MOVE => Some(perm),
        Some(_) => return,
        None if left.is_empty() => None,
        None => return,
    };
    for (p, q) in pairs {
        push_piece(c, &big[p], &big[q]);
    }
    if let Some(perm) = matched {
        push_pieces(c, &left, small, &perm);
    }
}

/// Adds the piece between `a` and `b`.
fn push_piece(c: &mut CrossPieces, a: &Configuration, b: &Configuration) {
    let base = c.vertices.len();
    c.vertices.push(a.theta);
    c.vertices.push(b.theta);
    c.edges.push((base, base + 1));
}

/// Adds the pieces of the match `perm` of `ca` onto `cb`.
fn push_pieces(c: &mut CrossPieces, ca: &[Configuration], cb: &[Configuration], perm: &[usize; 4]) {
    for (x, &j) in perm[..ca.len()].iter().enumerate() {
        push_piece(c, &ca[x], &cb[j]);
    }
}
