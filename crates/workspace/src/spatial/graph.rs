//! Linking the roots of consecutive rows into curves: the pre-image graph of
//! one task point, and its connected components, the self-motion manifolds.
//!
//! Roots of neighbouring rows are matched in the assignment of least total
//! joint-space move (at most four roots a row, so by permutations). Where the
//! number of roots changes, a turning point of the swept joint lies between
//! the rows: the interval is bisected to [`TURNING_DEPTH`] (or, once the
//! meeting pair is unambiguous, linked through its exact fold point from
//! [`CLEAN_TURNING_DEPTH`] on), and the pair that meets is joined through the
//! fold ([`SpatialPreimage::exact_fold`]), an exact point of the pre-image.
//! Where roots move farther than [`MAX_ROOT_MOVE`] the interval is bisected
//! to [`SPREAD_DEPTH`], since a wrong match there would join two manifolds.
//! Where they move farther than [`DOUBLE_FOLD_MOVE`], the middle row must
//! have as many roots (two folds between the rows keep the count at the
//! ends) and pass within [`BEND_FRACTION`] of the move from each piece's
//! chord (an S-bend, whose middle strand is born and dies between the rows),
//! or the interval is bisected.
//! Every vertex is an exact point, so what is read off the graph is an inner
//! bound.

use super::rows::Configuration;
use super::{PointCost, SpatialPreimage, MAX_ROOT_MOVE};
use crate::arc::{Arc, ArcSet};
use crate::curve::{
    chord_point, circ_dist, connected_components, joint_arcs, joint_arcs_cut, joints_dist,
    piece_arc, signed_diff, Joints,
};

/// Bisection depth for a change in the number of roots between rows.
const TURNING_DEPTH: usize = 10;
/// Depth from which a change in the number of roots is linked through its
/// exact turning point without further bisection, when that is unambiguous
/// ([`SpatialPreimage::link_clean_turning`]).
const CLEAN_TURNING_DEPTH: usize = 4;
/// The meeting pair of a clean turning point is this many times closer (in
/// joint space) than any other pair of its row.
const CLEAN_PAIR_RATIO: f64 = 4.0;
/// Largest move (radians) of the other roots across a clean turning point.
const CLEAN_MOVE: f64 = 0.1;
/// Bisection depth when roots of neighbouring rows are far apart.
const SPREAD_DEPTH: usize = 6;
/// A match of two rows whose roots move more than this (radians) is checked
/// against the middle row (two folds between the rows, see [`SpatialPreimage::link`]).
pub(super) const DOUBLE_FOLD_MOVE: f64 = 0.1;
/// A piece that moves more than [`DOUBLE_FOLD_MOVE`] must pass the middle row
/// within this fraction of its move from its chord's midpoint, or the
/// interval is bisected (an S-bend, see [`SpatialPreimage::link`]).
pub(super) const BEND_FRACTION: f64 = 0.25;
/// Roots of one row closer to each other than this many times the largest
/// move of the match to the next row make the middle row be asked
/// ([`close_pair`]).
const CLOSE_PAIR_RATIO: f64 = 2.0;
/// The largest joint move (radians) of a curve piece ([`push_edge`]).
const LONG_EDGE: f64 = 1.0;

/// A borrowed view of a pre-image graph (see [`SpatialPreimage::graph_parts`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct GraphParts<'a> {
    /// Vertex configurations.
    pub(crate) vertices: &'a [Joints],
    /// Curve pieces between vertices.
    pub(crate) edges: &'a [(usize, usize)],
    /// Component (self-motion manifold) of each vertex.
    pub(crate) component: &'a [usize],
    /// Number of components.
    pub(crate) components: usize,
}

/// A self-motion manifold as the graph code sees it: a connected set of
/// pre-image points and the curve pieces between them.
#[derive(Debug, Clone, PartialEq)]
pub struct SelfMotionManifold {
    /// The points (exact configurations of the pre-image; entries past `n` unused).
    pub points: Vec<Joints>,
    /// Curve pieces between points (indices into `points`).
    pub edges: Vec<(usize, usize)>,
    /// The range of each joint over the manifold (inner bound from the points,
    /// extremes refined on the curve).
    pub ranges: Vec<ArcSet>,
}

/// One row of the sweep as the linking sees it: swept angle, configurations
/// and their vertex ids.
type RowView<'r> = (f64, &'r [Configuration], &'r [usize]);

/// Pre-image graph of one task point.
#[derive(Debug, Clone, Default)]
pub(super) struct PreimageGraph {
    /// Vertex configurations.
    pub(super) vertices: Vec<Joints>,
    /// Curve pieces between vertices, each inside one outer sample.
    pub(super) edges: Vec<(usize, usize)>,
    /// Outer sample of each vertex (index into the solver's outer grid).
    pub(super) outer: Vec<usize>,
    /// Component of each vertex (a self-motion manifold within one outer sample).
    pub(super) component: Vec<usize>,
    pub(super) components: usize,
    /// The vertices of each precomputed row, `row_ids[o][t]` (empty vectors
    /// for an outer sample without a root), for the pieces across outer
    /// samples ([`SpatialPreimage::cross_pieces`]).
    pub(super) row_ids: Vec<Vec<Vec<usize>>>,
}

impl<'a> SpatialPreimage<'a> {
    pub(super) fn graph(&self) -> &PreimageGraph {
        self.graph.get_or_init(|| self.build_graph())
    }

    fn build_graph(&self) -> PreimageGraph {
        let s = self.solver;
        let mut g = PreimageGraph::default();
        // Beyond the reach R = sum sqrt(l^2 + d^2) nothing is reachable; a
        // point found unreachable early has every row empty.
        if !self.within_reach() || self.reachable.get() == Some(false) {
            return g;
        }
        let outer_vals = &s.outer_values;
        for (o, rows) in s.rows.iter().enumerate() {
            let solved: Vec<Vec<Configuration>> =
                (0..rows.len()).map(|t| self.take_solved(o, t)).collect();
            if solved.iter().all(|v| v.is_empty()) {
                if s.cross_link {
                    g.row_ids.push(vec![Vec::new(); rows.len()]);
                }
                continue;
            }
            let ids: Vec<Vec<usize>> = solved
                .iter()
                .map(|cfgs| cfgs.iter().map(|c| push_vertex(&mut g, c, o)).collect())
                .collect();
            if s.cross_link {
                g.row_ids.push(ids.clone());
            }
            let m = rows.len();
            for t in 0..m {
                let t1 = (t + 1) % m;
                let qa = s.row_angle(t);
                let qb = s.row_angle(t + 1);
                self.link(
                    &mut g,
                    o,
                    &outer_vals[o],
                    (qa, &solved[t], &ids[t]),
                    (qb, &solved[t1], &ids[t1]),
                    0,
                );
            }
        }
        (g.component, g.components) = connected_components(g.vertices.len(), &g.edges);
        g
    }

    /// Links the roots of two rows at `qa < qb`, bisecting the interval where
    /// the number of roots changes or roots move far.
    #[allow(clippy::too_many_arguments)]
    fn link(
        &self,
        g: &mut PreimageGraph,
        o: usize,
        outer_vals: &[f64],
        lo: RowView<'_>,
        hi: RowView<'_>,
        depth: usize,
    ) {
        let (qa, ca, ia) = lo;
        let (qb, cb, ib) = hi;
        if ca.is_empty() && cb.is_empty() {
            // A whole manifold between two rows would be narrower than the
            // row step in the swept joint; see the module notes.
            return;
        }
        let n = self.solver.consts.len();
        let matched = match_rows(ca, cb, n);
        let spread_ok = matched.as_ref().is_some_and(|(_, d)| *d <= MAX_ROOT_MOVE);
        let max_depth = if matched.is_some() {
            SPREAD_DEPTH
        } else {
            TURNING_DEPTH
        };
        if matched.is_none()
            && depth >= CLEAN_TURNING_DEPTH
            && depth < max_depth
            && self.link_clean_turning(g, o, outer_vals, lo, hi)
        {
            return;
        }
        // Two folds inside one interval (two roots die, two are born) keep
        // the root count of its ends, and the match would bridge a gap of
        // the pre-image. Such roots move fast near the folds: where they move
        // more than [`DOUBLE_FOLD_MOVE`], the middle row must have as many
        // roots, else the interval is bisected like a turning point.
        // The same row also shows an S-bend: two folds so close that the
        // middle strand is born and dies between the rows (and maybe between
        // them and the middle row too). The piece of such a fast-moving root
        // then passes the middle row far from its chord; where no root of
        // the middle row lies within [`BEND_FRACTION`] of the move from the
        // chord's midpoint (for any piece of the match, once the middle row
        // is asked), the interval is bisected. Where two roots of a row lie
        // close to each other ([`close_pair`]), a fold is near and the two
        // folds may keep every move small: the interval is bisected.
        let double_fold = |perm: &[usize; 4], close: bool| {
            let qm = 0.5 * (qa + qb);
            let cm = self.solve_row_at(outer_vals, qm);
            let bent = || {
                ca.iter().zip(perm).any(|(a, &j)| {
                    let d = config_dist(a, &cb[j], n);
                    !passes_near_chord(&cm, a, &cb[j], BEND_FRACTION * d, n)
                })
            };
            (close || cm.len() != ca.len() || bent()).then_some((qm, cm))
        };
        let checked = match &matched {
            Some((perm, d)) if spread_ok && depth < max_depth => {
                let close = close_pair(ca, n, *d) || close_pair(cb, n, *d);
                if close || *d > DOUBLE_FOLD_MOVE {
                    double_fold(perm, close)
                } else {
                    None
                }
            }
            _ => None,
        };
        if let Some((qm, cm)) = checked {
            let im: Vec<usize> = cm.iter().map(|c| push_vertex(g, c, o)).collect();
            self.link(g, o, outer_vals, lo, (qm, &cm, &im), depth + 1);
            self.link(g, o, outer_vals, (qm, &cm, &im), hi, depth + 1);
            return;
        }
        if spread_ok || depth >= max_depth {
            if let Some((perm, _)) = matched {
                for (k, &j) in perm[..ca.len()].iter().enumerate() {
                    push_edge(g, ia[k], ib[j], n);
                }
            } else {
                let (q_big, q_small) = if ca.len() > cb.len() {
                    (qa, qb)
                } else {
                    (qb, qa)
                };
                let fold = |p: &Configuration, q: &Configuration| {
                    self.exact_fold(outer_vals, q_big, q_small, p, q)
                };
                link_turning(g, n, o, ca, ia, cb, ib, &fold);
            }
            return;
        }
        let qm = 0.5 * (qa + qb);
        let cm = self.solve_row_at(outer_vals, qm);
        let im: Vec<usize> = cm.iter().map(|c| push_vertex(g, c, o)).collect();
        self.link(g, o, outer_vals, lo, (qm, &cm, &im), depth + 1);
        self.link(g, o, outer_vals, (qm, &cm, &im), hi, depth + 1);
    }

    /// Links two rows whose root counts differ by two through one clean
    /// turning point, if there is one: the closest pair of the row with more
    /// roots is at least [`CLEAN_PAIR_RATIO`] times closer than any other
    /// pair, its exact fold point lies between them, and the other roots move
    /// at most [`CLEAN_MOVE`] to the other row. Otherwise nothing is linked
    /// and `false` returned (the interval is bisected further).
    fn link_clean_turning(
        &self,
        g: &mut PreimageGraph,
        o: usize,
        outer_vals: &[f64],
        lo: RowView<'_>,
        hi: RowView<'_>,
    ) -> bool {
        let n = self.solver.consts.len();
        let (big, small) = if lo.1.len() > hi.1.len() {
            (lo, hi)
        } else {
            (hi, lo)
        };
        let (q_big, big_c, big_i) = big;
        let (q_small, small_c, small_i) = small;
        if big_c.len() != small_c.len() + 2 {
            return false;
        }
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for x in 0..big_c.len() {
            for y in x + 1..big_c.len() {
                pairs.push((config_dist(&big_c[x], &big_c[y], n), x, y));
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (d, p, q) = pairs[0];
        if pairs
            .get(1)
            .is_some_and(|next| next.0 < CLEAN_PAIR_RATIO * d)
        {
            return false;
        }
        let Some(f) = self.exact_fold(outer_vals, q_big, q_small, &big_c[p], &big_c[q]) else {
            return false;
        };
        if config_dist(&f, &big_c[p], n) > d + 1e-9 || config_dist(&f, &big_c[q], n) > d + 1e-9 {
            return false;
        }
        let rest: Vec<usize> = (0..big_c.len()).filter(|&k| k != p && k != q).collect();
        let rest_c: Vec<Configuration> = rest.iter().map(|&k| big_c[k]).collect();
        let Some((perm, worst)) = match_rows(&rest_c, small_c, n) else {
            return false;
        };
        if worst > CLEAN_MOVE {
            return false;
        }
        let fv = push_vertex(g, &f, o);
        push_edge(g, big_i[p], fv, n);
        push_edge(g, fv, big_i[q], n);
        for (k, &j) in perm[..rest.len()].iter().enumerate() {
            push_edge(g, big_i[rest[k]], small_i[j], n);
        }
        true
    }

    /// The fold between two rows where the pair `p`, `q` of the row at
    /// `q_big` meets: the swept angle where the extremum of `h` between the
    /// pair touches zero (Illinois iterations on that extremum value, which
    /// changes sign between `q_big` and `q_small`), and the configuration of
    /// that double root, an exact point of the pre-image. `None` if the
    /// iteration does not bracket or the point does not verify.
    fn exact_fold(
        &self,
        outer_vals: &[f64],
        q_big: f64,
        q_small: f64,
        p: &Configuration,
        q: &Configuration,
    ) -> Option<Configuration> {
        let s = self.solver;
        let half = (0.5 * circ_dist(p.along, q.along)).max(1e-3) * 4.0;
        let mut guess = p.along + 0.5 * signed_diff(p.along, q.along);
        let at = |qq: f64, guess: f64| {
            let row = s.row(outer_vals, qq);
            self.extra_rows.set(self.extra_rows.get() + 1);
            let h = row.h(self.r, self.z);
            let x = h.extremum(guess - half, guess + half, guess);
            (h.eval(x), x, row)
        };
        let (mut a, mut b) = (q_big, q_small);
        let (mut fa, x, row_a) = at(a, guess);
        if row_a.decoupled.is_some() {
            // No `h` to follow: a decoupled row's turning points are linked
            // by bisection alone.
            return None;
        }
        guess = x;
        let (mut fb, x, mut row) = at(b, guess);
        guess = x;
        if fa * fb > 0.0 {
            return None;
        }
        for _ in 0..8 {
            if (b - a).abs() <= 1e-13 || fb == 0.0 {
                break;
            }
            let c = b - fb * (b - a) / (fb - fa);
            if (c - b).abs() <= 1e-11 {
                break;
            }
            let (fc, x, rc) = at(c, guess);
            guess = x;
            if fc * fb < 0.0 {
                a = b;
                fa = fb;
            } else {
                fa *= 0.5;
            }
            b = c;
            fb = fc;
            row = rc;
        }
        row.configuration(s, self.r, self.z, guess)
    }

    /// The self-motion manifolds of the point (within each outer sample for
    /// `DOR >= 2`), with the range of every joint.
    pub fn manifolds(&self) -> Vec<SelfMotionManifold> {
        let g = self.graph();
        let n = self.solver.consts.len();
        let mut out: Vec<SelfMotionManifold> = (0..g.components)
            .map(|_| SelfMotionManifold {
                points: Vec::new(),
                edges: Vec::new(),
                ranges: vec![ArcSet::empty(); n],
            })
            .collect();
        let mut local = vec![0usize; g.vertices.len()];
        for (v, cfg) in g.vertices.iter().enumerate() {
            let m = &mut out[g.component[v]];
            local[v] = m.points.len();
            m.points.push(*cfg);
        }
        for &(a, b) in &g.edges {
            let m = &mut out[g.component[a]];
            m.edges.push((local[a], local[b]));
        }
        for m in &mut out {
            for i in 0..n {
                m.ranges[i] = ArcSet::from_arcs(
                    m.edges
                        .iter()
                        .map(|&(a, b)| piece_arc(m.points[a][i], m.points[b][i])),
                );
                if m.edges.is_empty() {
                    m.ranges[i] = ArcSet::from_arcs(m.points.iter().map(|p| Arc::point(p[i])));
                }
            }
        }
        out
    }

    /// [`joint_arcs`] over this point's graph, with the pieces across outer
    /// samples where the solver links them ([`Self::cross_edges`]).
    pub(super) fn arcs_of(&self, i: usize, margin: Option<&dyn Fn(&Joints) -> f64>) -> ArcSet {
        let g = self.graph();
        // A piece that crosses a limit counts up to an exact point on the
        // feasible side ([`Self::limit_crossing`]); a piece across outer
        // samples, which no row follows, counts by its feasible end alone.
        let arcs = match margin {
            None => joint_arcs(&g.vertices, &g.edges, i, None),
            Some(m) => {
                let margins: Vec<f64> = g.vertices.iter().map(m).collect();
                joint_arcs_cut(&g.vertices, &g.edges, i, &margins, &mut |f, o| {
                    self.limit_crossing(f, o, m)
                })
            }
        };
        let cross = self.cross_pieces();
        if cross.edges.is_empty() {
            return arcs;
        }
        arcs.union(&joint_arcs(&cross.vertices, &cross.edges, i, margin))
    }

    /// The pre-image graph as plain data: vertex configurations, curve pieces
    /// between them and the component (self-motion manifold) of each vertex,
    /// with the number of components. For solvers that build on this one
    /// (the spatial-pose wrist decomposition, [`crate::pose`]).
    pub(crate) fn graph_parts(&self) -> GraphParts<'_> {
        let g = self.graph();
        GraphParts {
            vertices: &g.vertices,
            edges: &g.edges,
            component: &g.component,
            components: g.components,
        }
    }

    /// Cost of this point so far: precomputed rows solved, rows built on the
    /// fly (bisections and refinements), vertices and manifolds of the graph.
    ///
    /// Counts what deciding the point did, without building anything: the
    /// held probes solved, and a graph built means every precomputed row was
    /// solved (once, early or for the graph) and is counted with its
    /// vertices and manifolds; else only the rows solved early count.
    pub fn cost(&self) -> PointCost {
        let built = self.graph.get().filter(|_| self.within_reach());
        let held = self.held_rows.get();
        PointCost {
            rows: match built {
                Some(_) => self.solver.rows.iter().map(Vec::len).sum::<usize>() + held,
                None => self.early_rows.get() + held,
            },
            extra_rows: self.extra_rows.get(),
            vertices: built.map_or(0, |g| g.vertices.len()),
            manifolds: built.map_or(0, |g| g.components),
            graphs: usize::from(built.is_some()),
        }
    }
}

fn push_vertex(g: &mut PreimageGraph, c: &Configuration, outer: usize) -> usize {
    g.vertices.push(c.theta);
    g.outer.push(outer);
    g.vertices.len() - 1
}

/// Adds the curve piece between vertices `a` and `b`, unless a joint other
/// than joint 1 moves more than [`LONG_EDGE`] along it. After the
/// bisections such a pair lies across a region where the pre-image turns
/// fast (near the joint-1 axis, near a singularity): the way between them is
/// unknown, and the arc the piece would add to a projection may fill a gap
/// the pre-image has. Leaving it out keeps every projection an inner bound
/// (the vertices still count; the two sides may read as two manifolds).
/// Joint 1 is exempt: near its own axis it turns fast on every manifold,
/// which is no sign of a wrong link.
fn push_edge(g: &mut PreimageGraph, a: usize, b: usize, n: usize) {
    let (va, vb) = (&g.vertices[a], &g.vertices[b]);
    if (1..n).all(|j| circ_dist(va[j], vb[j]) <= LONG_EDGE) {
        g.edges.push((a, b));
    }
}

/// [`joints_dist`] of two configurations.
pub(super) fn config_dist(a: &Configuration, b: &Configuration, n: usize) -> f64 {
    joints_dist(&a.theta, &b.theta, n)
}

/// Whether two roots of `row` lie closer to each other than
/// [`CLOSE_PAIR_RATIO`] times `moved`, the largest move of a match to the
/// next row: next to a fold of the swept joint, where the match cannot tell
/// a pair that turns from one that goes on (a double fold between the rows
/// keeps the root count, and its moves may be small).
fn close_pair(row: &[Configuration], n: usize, moved: f64) -> bool {
    row.iter().enumerate().any(|(k, a)| {
        row[k + 1..]
            .iter()
            .any(|b| config_dist(a, b, n) < CLOSE_PAIR_RATIO * moved)
    })
}

/// Whether some configuration of `row` lies within `tol` (joint space) of
/// the midpoint of the chord from `a` to `b`, each joint halfway along its
/// shorter arc.
pub(super) fn passes_near_chord(
    row: &[Configuration],
    a: &Configuration,
    b: &Configuration,
    tol: f64,
    n: usize,
) -> bool {
    let mid = chord_point(&a.theta, &b.theta, 0.5, n);
    row.iter().any(|c| joints_dist(&c.theta, &mid, n) <= tol)
}

/// Calls `f` with every permutation of `0..m`, `m <= 4` (Heap's algorithm).
fn for_each_permutation(m: usize, f: &mut impl FnMut(&[usize])) {
    let mut p = [0usize, 1, 2, 3];
    let mut c = [0usize; 4];
    f(&p[..m]);
    let mut i = 0;
    while i < m {
        if c[i] < i {
            if i % 2 == 0 {
                p.swap(0, i);
            } else {
                p.swap(c[i], i);
            }
            f(&p[..m]);
            c[i] += 1;
            i = 0;
        } else {
            c[i] = 0;
            i += 1;
        }
    }
}

/// The assignment of the configurations of `a` to those of `b` (equal
/// counts, at most four) with the smallest total joint-space move, and its
/// largest single move.
pub(super) fn match_rows(
    a: &[Configuration],
    b: &[Configuration],
    n: usize,
) -> Option<([usize; 4], f64)> {
    let m = a.len();
    if m != b.len() || m > 4 {
        return None;
    }
    let mut d = [[0.0; 4]; 4];
    for k in 0..m {
        for j in 0..m {
            d[k][j] = config_dist(&a[k], &b[j], n);
        }
    }
    let mut best = ([0usize; 4], f64::INFINITY, 0.0);
    for_each_permutation(m, &mut |p| {
        let total: f64 = (0..m).map(|k| d[k][p[k]]).sum();
        if total < best.1 {
            let worst = (0..m).map(|k| d[k][p[k]]).fold(0.0, f64::max);
            best.0[..m].copy_from_slice(p);
            best.1 = total;
            best.2 = worst;
        }
    });
    Some((best.0, best.2))
}

/// Links two rows whose root counts differ by a turning point between them:
/// in the row with more roots, the closest pair in joint space is the pair
/// that meets; it is joined, and the rest matched.
#[allow(clippy::too_many_arguments)]
fn link_turning(
    g: &mut PreimageGraph,
    n: usize,
    o: usize,
    ca: &[Configuration],
    ia: &[usize],
    cb: &[Configuration],
    ib: &[usize],
    fold: &dyn Fn(&Configuration, &Configuration) -> Option<Configuration>,
) {
    let (big_c, big_i, small_c, small_i) = if ca.len() > cb.len() {
        (ca, ia, cb, ib)
    } else {
        (cb, ib, ca, ia)
    };
    let mut big: Vec<usize> = (0..big_c.len()).collect();
    while big.len() > small_c.len() && big.len() >= 2 {
        let mut best = (0, 1, f64::INFINITY);
        for x in 0..big.len() {
            for y in x + 1..big.len() {
                let d = config_dist(&big_c[big[x]], &big_c[big[y]], n);
                if d < best.2 {
                    best = (x, y, d);
                }
            }
        }
        // The pair meets between the rows: join it through the exact fold
        // point when it can be located, else directly.
        let (p, q) = (big[best.0], big[best.1]);
        match fold(&big_c[p], &big_c[q]) {
            Some(f) if config_dist(&f, &big_c[p], n) <= 2.0 * best.2 + 1e-9 => {
                let fv = push_vertex(g, &f, o);
                push_edge(g, big_i[p], fv, n);
                push_edge(g, fv, big_i[q], n);
            }
            _ => push_edge(g, big_i[p], big_i[q], n),
        }
        big.retain(|&x| x != p && x != q);
    }
    let rest: Vec<Configuration> = big.iter().map(|&k| big_c[k]).collect();
    if let Some((perm, _)) = match_rows(&rest, small_c, n) {
        for (k, &j) in perm[..rest.len()].iter().enumerate() {
            push_edge(g, big_i[big[k]], small_i[j], n);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{passes_near_chord, Configuration};
    use crate::curve::MAX_JOINTS;
    use std::f64::consts::PI;

    fn cfg(t: [f64; 2]) -> Configuration {
        let mut theta = [0.0; MAX_JOINTS];
        theta[..2].copy_from_slice(&t);
        Configuration { theta, along: 0.0 }
    }

    #[test]
    fn the_chord_midpoint_is_taken_along_the_shorter_arcs() {
        // From 3 to -3 the shorter way is through pi: the midpoint is (pi, 0.5).
        let (a, b) = (cfg([3.0, 0.0]), cfg([-3.0, 1.0]));
        assert!(passes_near_chord(&[cfg([PI, 0.5])], &a, &b, 1e-12, 2));
        assert!(passes_near_chord(
            &[cfg([-PI + 0.05, 0.5])],
            &a,
            &b,
            0.051,
            2
        ));
        // The midpoint of the longer way (0, 0.5) is far from it.
        assert!(!passes_near_chord(&[cfg([0.0, 0.5])], &a, &b, 1.0, 2));
        // An empty middle row passes nowhere.
        assert!(!passes_near_chord(&[], &a, &b, 10.0, 2));
    }
}
