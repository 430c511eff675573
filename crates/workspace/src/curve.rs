//! What the pre-image graphs of the routes share ([`crate::spatial`] and both
//! routes of [`crate::pose`]): the configuration type [`Joints`], angle
//! differences along a curve piece, the arcs a joint sweeps over the graph's
//! pieces, the graph's connected components (the self-motion manifolds), and
//! the refinement of an extreme on the curve: the walk over the vertices
//! where a value has a local extremum along the graph
//! ([`local_extremes`]), one golden-section search ([`golden_search`]) and
//! the bisection of a feasible window's ends ([`feasible_window`]).
//!
//! The routes differ only in how they find an exact point of the curve at a
//! given swept angle (a 3R row solve for positioning and the wrist route, a
//! Newton correction for the general 7R route), so that is what each passes
//! in; the walk and the searches that drive it live here once.
//!
//! (The planar sweep, [`crate::sweep`], keeps its own golden-section search:
//! its constant `1/phi` is rounded to a different `f64` and it reads off the
//! last bracket, so it is not the same computation.)

use crate::arc::{rem_tau, wrap_positive, Arc, ArcSet};
use nalgebra::{Isometry3, Vector3};
use std::f64::consts::{PI, TAU};

/// Most joints an arm may have in any route here (a spatial positioning arm,
/// or a spatial-pose arm with its wrist).
pub const MAX_JOINTS: usize = 8;
/// Joint angles of one configuration (entries past the robot's `n` unused).
pub type Joints = [f64; MAX_JOINTS];

/// Golden-section steps of a robust extreme search (the bracket of two row
/// steps shrinks by 0.618 per step).
pub(crate) const GOLDEN_STEPS: usize = 16;
/// Bisection steps locating each end of a feasible window (the bracket of a
/// row step shrinks below 1e-5 of it).
pub(crate) const WINDOW_BISECTIONS: usize = 16;

/// `Rz(theta)` as an isometry: the joint rotation of a DH row, from which
/// the 3R and the 6R rows are built.
pub(crate) fn rz(theta: f64) -> Isometry3<f64> {
    Isometry3::rotation(Vector3::z() * theta)
}

/// Circular distance between two angles, in `[0, pi]`.
pub(crate) fn circ_dist(a: f64, b: f64) -> f64 {
    let d = wrap_positive(a - b);
    d.min(TAU - d)
}

/// `b - a` wrapped into `(-pi, pi]`.
pub(crate) fn signed_diff(a: f64, b: f64) -> f64 {
    let mut d = rem_tau(b - a);
    if d > PI {
        d -= TAU;
    }
    d
}

/// The arc swept by a joint along a short curve piece from `a` to `b` (the
/// shorter way round).
pub(crate) fn piece_arc(a: f64, b: f64) -> Arc {
    let d = signed_diff(a, b);
    if d >= 0.0 {
        Arc::from_start_width(a, d)
    } else {
        Arc::from_start_width(b, -d)
    }
}

/// Configuration `k` of a fixed low-discrepancy sequence of `n` joints
/// (deterministic, spread over the torus `[-pi, pi)^n`): where a robot's
/// structure is measured at sample configurations (the rank of its task
/// Jacobian, the conditioning of a sub-problem).
pub(crate) fn fixed_configuration(k: usize, n: usize) -> Vec<f64> {
    (0..n)
        .map(|j| {
            let x = ((k + 1) as f64 * (j as f64 + 1.0).sqrt() * 0.618_033_988_749_895).fract();
            std::f64::consts::TAU * x - std::f64::consts::PI
        })
        .collect()
}

/// `ceil(x)` steps (at least 1) for `x` sample steps' worth of an arc, with
/// `x` within [`STEPS_TOL`] of a whole number taken as that number: a limit
/// of 240 degrees is 20 steps of 12 whether its width rounded up or down, so
/// two tables that write the same limit differently (an angle offset, the
/// end points of the other sign) get the same samples.
pub(crate) fn steps_over(x: f64) -> usize {
    ((x - STEPS_TOL).ceil() as usize).max(1)
}

/// See [`steps_over`].
const STEPS_TOL: f64 = 1e-9;

/// The point at the fraction `t` of the chord from `from` to `to`, each of
/// the first `n` joints along its shorter arc:
/// `from_j + t signed_diff(from_j, to_j)` (the entries past `n` are `from`'s).
pub(crate) fn chord_point(from: &Joints, to: &Joints, t: f64, n: usize) -> Joints {
    let mut chord = *from;
    for j in 0..n {
        chord[j] = from[j] + t * signed_diff(from[j], to[j]);
    }
    chord
}

/// Distance between two joint vectors: the largest circular distance over the
/// first `n` joints.
pub(crate) fn joints_dist(a: &Joints, b: &Joints, n: usize) -> f64 {
    a[..n]
        .iter()
        .zip(&b[..n])
        .map(|(&x, &y)| circ_dist(x, y))
        .fold(0.0, f64::max)
}

/// Whether `coarse`, an inner bound of a projection, leaves part of `limit`
/// uncovered but less than `gap` (radians): where refining its extremes on
/// the curve can change condition C2.
pub(crate) fn nearly_covered(coarse: &ArcSet, limit: Arc, gap: f64) -> bool {
    !coarse.contains_arc(limit)
        && limit.width() - coarse.intersection(&ArcSet::from_arc(limit)).measure() < gap
}

/// Whether `p` grown by refined extremes contains `limit`: the answer of
/// inserting every refined arc, then asking `contains_arc`, with the
/// candidates refined one at a time, those whose vertex value (the `f64` of
/// each) lies nearest the part of `limit` that `p` leaves uncovered first,
/// until `p` covers the limit. Adding arcs only grows `p`, so stopping there
/// gives the same answer; only where no subset covers the limit are all
/// refined. `refine` gives a candidate's arc, `None` where its search did
/// not move off the vertex.
///
/// A candidate may name an arc that holds whatever its refinement gives
/// (the `Option<Arc>`); where that arc stays more than [`REGION_MARGIN`]
/// from every uncovered point of the limit, the candidate cannot cover any
/// of it and is not refined.
pub(crate) fn covered_by_refining<E>(
    mut p: ArcSet,
    limit: Arc,
    mut candidates: Vec<(f64, Option<Arc>, E)>,
    mut refine: impl FnMut(&E) -> Option<Arc>,
) -> bool {
    if p.contains_arc(limit) {
        return true;
    }
    let gaps = ArcSet::from_arc(limit).intersection(&p.complement());
    let distance = |y: f64| {
        gaps.arcs()
            .iter()
            .map(|a| (-a.margin(y)).max(0.0))
            .fold(f64::INFINITY, f64::min)
    };
    let can_reach_a_gap = |region: Arc| {
        let grown = Arc::from_start_width(
            region.start() - REGION_MARGIN,
            region.width() + 2.0 * REGION_MARGIN,
        );
        !ArcSet::from_arc(grown).intersection(&gaps).is_empty()
    };
    candidates.retain(|c| c.1.is_none_or(can_reach_a_gap));
    for c in candidates.iter_mut() {
        c.0 = distance(c.0);
    }
    candidates.sort_by(|x, y| x.0.total_cmp(&y.0));
    for (_, _, e) in &candidates {
        if let Some(arc) = refine(e) {
            p.insert(arc);
            if p.contains_arc(limit) {
                return true;
            }
        }
    }
    false
}

/// How far (radians) a candidate's region of [`covered_by_refining`] must
/// stay from the uncovered part of the limit to be skipped: far beyond the
/// rounding of the angles and the `ANGLE_EPS` by which arcs merge.
pub(crate) const REGION_MARGIN: f64 = 1e-6;

/// Arcs of joint `i` over the curve pieces `edges` between `vertices` whose
/// ends satisfy `margin >= 0`, and the isolated vertices (a zero-width sample
/// row, a lone root) that satisfy it. Without `margin` every piece and vertex
/// counts. A piece whose margin changes sign gives its feasible end alone
/// (an inner bound); a route that can follow its curve gives the part of such
/// a piece up to an exact feasible point with [`joint_arcs_cut`].
pub(crate) fn joint_arcs(
    vertices: &[Joints],
    edges: &[(usize, usize)],
    i: usize,
    margin: Option<&dyn Fn(&Joints) -> f64>,
) -> ArcSet {
    // Each vertex's margin once (a vertex ends two pieces or more).
    let margins: Vec<f64> = margin.map_or_else(Vec::new, |m| vertices.iter().map(m).collect());
    joint_arcs_cut(vertices, edges, i, &margins, &mut |_, _| None)
}

/// [`joint_arcs`] with each vertex's margin given (`margins[v]`; an empty
/// slice: every piece and vertex counts), where a piece from a feasible vertex `a` to an
/// infeasible one `b` also gives the arc from `a` to `cut(a, b)`: an exact
/// point of the piece with `margin >= 0`, located on the curve by the route
/// (`None`: `a` alone). The chord's linear estimate of where the margin
/// crosses 0 is an error of second order in the row step on either side of
/// the crossing, so it is not used as a bound; it only says which pieces may
/// extend the arcs of the rest: `cut` is asked only where that estimate's
/// arc is not already covered.
pub(crate) fn joint_arcs_cut(
    vertices: &[Joints],
    edges: &[(usize, usize)],
    i: usize,
    margins: &[f64],
    cut: &mut dyn FnMut(usize, usize) -> Option<Joints>,
) -> ArcSet {
    let mut arcs = Vec::with_capacity(edges.len());
    let mut degree = vec![0usize; vertices.len()];
    let margin_of = |v: usize| margins.get(v).copied().unwrap_or(1.0);
    // Mixed pieces: (feasible end, infeasible end, the chord's estimate).
    let mut mixed = Vec::new();
    for &(a, b) in edges {
        degree[a] += 1;
        degree[b] += 1;
        let (va, vb) = (&vertices[a], &vertices[b]);
        let (ma, mb) = (margin_of(a), margin_of(b));
        if ma >= 0.0 && mb >= 0.0 {
            arcs.push(piece_arc(va[i], vb[i]));
        } else if ma >= 0.0 || mb >= 0.0 {
            let (f, o, mf, mo) = if ma >= 0.0 {
                (a, b, ma, mb)
            } else {
                (b, a, mb, ma)
            };
            arcs.push(Arc::point(vertices[f][i]));
            let t = mf / (mf - mo);
            let estimate = vertices[f][i] + t * signed_diff(vertices[f][i], vertices[o][i]);
            mixed.push((f, o, piece_arc(vertices[f][i], estimate)));
        }
    }
    for (v, cfg) in vertices.iter().enumerate() {
        if degree[v] == 0 && margin_of(v) >= 0.0 {
            arcs.push(Arc::point(cfg[i]));
        }
    }
    let mut set = ArcSet::from_arcs(arcs);
    for (f, o, estimate) in mixed {
        if set.contains_arc(estimate) {
            continue;
        }
        if let Some(c) = cut(f, o) {
            set.insert(piece_arc(vertices[f][i], c[i]));
        }
    }
    set
}

/// Steps of false position of [`crossing_on_piece`].
const CUT_STEPS: usize = 16;

/// The margin (radians) at which [`crossing_on_piece`] stops: its point is
/// that close to the limit it crosses.
const CUT_MARGIN: f64 = 1e-9;

/// The exact point of a curve piece, parametrised by `t` in `[0, 1]` from
/// its feasible end (`m0 = margin >= 0`) to its infeasible one (`m1 < 0`),
/// on the feasible side of where `margin` crosses 0, as close to it as
/// [`CUT_STEPS`] steps of false position with the Illinois rule get (the
/// margin of an end kept twice is halved; stop at [`CUT_MARGIN`]). `point(t)`
/// is the route's exact point of the piece at `t`; where it finds none the
/// bracket shrinks towards the feasible end. Only points with `margin >= 0`
/// are returned; `None` if no step found one.
pub(crate) fn crossing_on_piece(
    point: &dyn Fn(f64) -> Option<Joints>,
    m0: f64,
    m1: f64,
    margin: &dyn Fn(&Joints) -> f64,
) -> Option<Joints> {
    let (mut tl, mut ml) = (0.0, m0);
    let (mut th, mut mh) = (1.0, m1);
    let mut best = None;
    // Which end the last step moved: -1 the feasible one, 1 the other.
    let mut last = 0i8;
    for _ in 0..CUT_STEPS {
        if ml <= CUT_MARGIN || th - tl <= 1e-12 || ml < 0.0 || mh >= 0.0 {
            break;
        }
        let w = th - tl;
        let t = (tl + ml / (ml - mh) * w).clamp(tl + 1e-3 * w, th - 1e-3 * w);
        let Some(c) = point(t) else {
            (th, last) = (t, 0);
            continue;
        };
        let m = margin(&c);
        if m >= 0.0 {
            best = Some(c);
            (tl, ml) = (t, m);
            if last == -1 {
                mh *= 0.5;
            }
            last = -1;
        } else {
            (th, mh) = (t, m);
            if last == 1 {
                ml *= 0.5;
            }
            last = 1;
        }
    }
    best
}

/// Connected components of the graph on `n` vertices with `edges`
/// (union-find): the component of each vertex, numbered in order of first
/// appearance, and their number.
pub(crate) fn connected_components(n: usize, edges: &[(usize, usize)]) -> (Vec<usize>, usize) {
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for &(a, b) in edges {
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            parent[ra] = rb;
        }
    }
    let mut label = vec![usize::MAX; n];
    let mut count = 0;
    let component = (0..n)
        .map(|v| {
            let r = find(&mut parent, v);
            if label[r] == usize::MAX {
                label[r] = count;
                count += 1;
            }
            label[r]
        })
        .collect();
    (component, count)
}

/// One refined extreme of a value along the pre-image graph: the arc from the
/// vertex's value to the extreme, the vertex and the configuration at the
/// extreme (an exact point of the pre-image).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RefinedExtreme {
    pub(crate) arc: Arc,
    pub(crate) vertex: Joints,
    pub(crate) best: Joints,
    /// With `window` searches: the outermost points on either side of `best`
    /// where the value is still `>= 0` (the ends of a feasible window).
    pub(crate) window_ends: Option<(Joints, Joints)>,
}

/// A vertex of degree 2 where a value has a local extremum along the graph
/// (both neighbours on the same side): where a route refines the extreme on
/// the curve. Yielded by [`local_extremes`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct LocalExtreme<'g> {
    /// The vertex's index.
    pub(crate) v: usize,
    /// The neighbours `u`, `w` and the vertex `v` itself.
    pub(crate) pu: &'g Joints,
    pub(crate) pv: &'g Joints,
    pub(crate) pw: &'g Joints,
    /// The value at `v`, and the neighbours' values minus it (wrapped).
    pub(crate) yv: f64,
    pub(crate) du: f64,
    pub(crate) dw: f64,
    /// `1` at a maximum, `-1` at a minimum: the searches maximise
    /// `sign * value`.
    pub(crate) sign: f64,
    /// The swept joint's angle at `u` and `w`, unwrapped about its angle at `v`.
    pub(crate) qu: f64,
    pub(crate) qw: f64,
    /// The swept joint runs monotonically through `u`, `v`, `w` (else `v` is
    /// a turning point of the swept joint, or next to one).
    pub(crate) monotone: bool,
}

impl LocalExtreme<'_> {
    /// The refined extreme found at `best` (value) and `best_cfg`, if the
    /// search moved off the vertex or located a window.
    pub(crate) fn refined(
        &self,
        best: f64,
        best_cfg: Joints,
        window_ends: Option<(Joints, Joints)>,
    ) -> Option<RefinedExtreme> {
        (best != self.yv || window_ends.is_some()).then(|| RefinedExtreme {
            arc: piece_arc(self.yv, best),
            vertex: *self.pv,
            best: best_cfg,
            window_ends,
        })
    }
}

/// The walk behind every refined extreme: the vertices of degree 2 of the
/// graph (`vertices`, `edges`) where `value` has a local extremum along the
/// graph (both neighbours on the same side; with `maxima_only` the minima are
/// skipped), in vertex order. With `margin` only vertices whose three points
/// are feasible take part. `k` is the swept joint (the coordinate along the
/// curve in which the routes search).
pub(crate) fn local_extremes<'g>(
    vertices: &'g [Joints],
    edges: &[(usize, usize)],
    k: usize,
    value: &'g dyn Fn(&Joints) -> f64,
    margin: Option<&'g dyn Fn(&Joints) -> f64>,
    maxima_only: bool,
) -> impl Iterator<Item = LocalExtreme<'g>> {
    local_extremes_at(
        vertices,
        edges,
        k,
        move |v: usize| value(&vertices[v]),
        margin.map(|m| move |v: usize| m(&vertices[v])),
        maxima_only,
    )
}

/// [`local_extremes`] with the value and the margin read by vertex index:
/// for a caller that holds them already (the wrist angles of the wrist
/// route's doubled graph, [`crate::pose`]), the same walk.
pub(crate) fn local_extremes_at<'g>(
    vertices: &'g [Joints],
    edges: &[(usize, usize)],
    k: usize,
    value_at: impl Fn(usize) -> f64 + 'g,
    margin_at: Option<impl Fn(usize) -> f64 + 'g>,
    maxima_only: bool,
) -> impl Iterator<Item = LocalExtreme<'g>> {
    let nv = vertices.len();
    let mut adj = vec![[usize::MAX; 2]; nv];
    let mut deg = vec![0usize; nv];
    for &(a, b) in edges {
        for (x, y) in [(a, b), (b, a)] {
            if deg[x] < 2 {
                adj[x][deg[x]] = y;
            }
            deg[x] += 1;
        }
    }
    // Each vertex's value once (every vertex of degree 2 is asked with its
    // two neighbours), its margin once where it is first asked: the values
    // can cost a configuration each (the wrist angles of [`crate::pose`]).
    let values: Vec<f64> = (0..nv).map(&value_at).collect();
    let mut margins = vec![f64::NAN; if margin_at.is_some() { nv } else { 0 }];
    (0..nv).filter_map(move |v| {
        if deg[v] != 2 {
            return None;
        }
        let (u, w) = (adj[v][0], adj[v][1]);
        let (pu, pv, pw) = (&vertices[u], &vertices[v], &vertices[w]);
        let (yu, yv, yw) = (values[u], values[v], values[w]);
        let (du, dw) = (signed_diff(yv, yu), signed_diff(yv, yw));
        let is_max = du < 0.0 && dw < 0.0;
        let is_min = du > 0.0 && dw > 0.0 && !maxima_only;
        if !(is_max || is_min) {
            return None;
        }
        if let Some(m) = &margin_at {
            let mut at = |x: usize| {
                if margins[x].is_nan() {
                    margins[x] = m(x);
                }
                margins[x]
            };
            // In the order `u`, `v`, `w`, stopping at the first below 0.
            if at(u) < 0.0 || at(v) < 0.0 || at(w) < 0.0 {
                return None;
            }
        }
        let (qu, qw) = (
            pv[k] + signed_diff(pv[k], pu[k]),
            pv[k] + signed_diff(pv[k], pw[k]),
        );
        let monotone = (qu < pv[k] && pv[k] < qw) || (qw < pv[k] && pv[k] < qu);
        Some(LocalExtreme {
            v,
            pu,
            pv,
            pw,
            yv,
            du,
            dw,
            sign: if is_max { 1.0 } else { -1.0 },
            qu,
            qw,
            monotone,
        })
    })
}

/// A golden-section search's outcome (see [`golden_search`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct GoldenSearch<X> {
    /// The two interior points of the last bracket, `(x, f(x), point)`, the
    /// lower first.
    pub(crate) last: [(f64, f64, Option<X>); 2],
    /// The best value seen with a point, and the point: the better of the
    /// first two evaluations (the lower on a tie, point or not) unless a
    /// later evaluation with a point beats it.
    pub(crate) best: (f64, Option<X>),
}

impl<X: Copy> GoldenSearch<X> {
    /// The last bracket's points (lower first) that beat `sign * best` in
    /// turn: the new `best` (a value, not multiplied by `sign`) and the last
    /// such point with its `x`.
    pub(crate) fn improve(&self, sign: f64, mut best: f64) -> (f64, Option<(X, f64)>) {
        let mut found = None;
        for &(x, f, c) in &self.last {
            if let Some(c) = c {
                if f > sign * best {
                    best = sign * f;
                    found = Some((c, x));
                }
            }
        }
        (best, found)
    }
}

/// Golden-section search for the maximum of `f` over `[a, b]` in `steps`
/// steps after the first two evaluations. `f` returns the value and the point
/// it stands for (`None`: the value does not count as a point).
pub(crate) fn golden_search<X: Copy>(
    a: f64,
    b: f64,
    steps: usize,
    mut f: impl FnMut(f64) -> (f64, Option<X>),
) -> GoldenSearch<X> {
    const INV_PHI: f64 = 0.618_033_988_749_894_9;
    let (mut a, mut b) = (a, b);
    let mut x1 = b - INV_PHI * (b - a);
    let mut x2 = a + INV_PHI * (b - a);
    let (mut f1, mut c1) = f(x1);
    let (mut f2, mut c2) = f(x2);
    let mut best = if f1 >= f2 { (f1, c1) } else { (f2, c2) };
    for _ in 0..steps {
        let (fx, cx) = if f1 >= f2 {
            b = x2;
            (x2, f2, c2) = (x1, f1, c1);
            x1 = b - INV_PHI * (b - a);
            (f1, c1) = f(x1);
            (f1, c1)
        } else {
            a = x1;
            (x1, f1, c1) = (x2, f2, c2);
            x2 = a + INV_PHI * (b - a);
            (f2, c2) = f(x2);
            (f2, c2)
        };
        if cx.is_some() && fx > best.0 {
            best = (fx, cx);
        }
    }
    GoldenSearch {
        last: [(x1, f1, c1), (x2, f2, c2)],
        best,
    }
}

/// The ends of a feasible window around `xb` (where the point `best` is
/// feasible): towards each of `towards` in turn, [`WINDOW_BISECTIONS`]
/// bisection steps for the last point `inside` accepts (`best` if none).
pub(crate) fn feasible_window<X: Copy>(
    xb: f64,
    towards: [f64; 2],
    best: X,
    mut inside: impl FnMut(f64) -> Option<X>,
) -> (X, X) {
    let mut ends = [best; 2];
    for (k, end) in towards.into_iter().enumerate() {
        let (mut good, mut bad) = (xb, end);
        for _ in 0..WINDOW_BISECTIONS {
            let mid = 0.5 * (good + bad);
            match inside(mid) {
                Some(c) => {
                    good = mid;
                    ends[k] = c;
                }
                None => bad = mid,
            }
        }
    }
    (ends[0], ends[1])
}

/// The base angles that condition C1's feasible windows add to `t`: for
/// every refined extreme of the clamped limit margin `lifted` (a
/// `window` search of its maxima) that reaches 0 from a vertex below it, the
/// base angles `base` from one end of its window through the best point to
/// the other (one stretch of the curve).
pub(crate) fn insert_windows(
    t: &mut ArcSet,
    extremes: Vec<RefinedExtreme>,
    lifted: &dyn Fn(&Joints) -> f64,
    base: &dyn Fn(&Joints) -> f64,
) {
    for e in extremes {
        if lifted(&e.best) >= 0.0 && lifted(&e.vertex) < 0.0 {
            let (a, b) = e.window_ends.unwrap_or((e.best, e.best));
            t.insert(piece_arc(base(&a), base(&e.best)));
            t.insert(piece_arc(base(&e.best), base(&b)));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A piece along which the margin is far from linear: the chord's
    /// estimate of the crossing lies on the infeasible side; the point found
    /// is feasible and at the crossing to rounding.
    #[test]
    fn a_limit_crossing_is_found_on_the_feasible_side() {
        // theta_0 = t along the piece, margin 0.3 - t^2: the crossing at
        // t = sqrt(0.3); the chord from m = 0.3 to m = -0.7 estimates t = 0.3.
        let point = |t: f64| {
            let mut q = [0.0; MAX_JOINTS];
            q[0] = t;
            Some(q)
        };
        let margin = |q: &Joints| 0.3 - q[0] * q[0];
        let c = crossing_on_piece(&point, 0.3, -0.7, &margin).expect("a point");
        assert!(margin(&c) >= 0.0);
        assert!((c[0] - 0.3f64.sqrt()).abs() < 1e-8, "{}", c[0]);
        // The other way round: the estimate falls short; still feasible.
        let margin = |q: &Joints| (1.0 - q[0]).powi(3) - 0.5;
        let c = crossing_on_piece(&point, 0.5, -0.5, &margin).expect("a point");
        assert!(margin(&c) >= 0.0);
        assert!((c[0] - (1.0 - 0.5f64.cbrt())).abs() < 1e-8, "{}", c[0]);
        // No point of the piece found: nothing.
        assert!(crossing_on_piece(&|_| None, 0.3, -0.7, &margin).is_none());
    }
}
