//! Linking the roots of consecutive rows of the general route into curves,
//! and the self-motion manifolds.
//!
//! A row has up to 16 roots, so the roots of two rows are matched by the
//! assignment of least total joint-space move (Hungarian method, not
//! permutations). Where the number of roots changes, or a root moves
//! farther than [`MAX_ROOT_MOVE`], the interval is bisected (the bisection
//! rows' chains are shared by every pose); at the last
//! level the roots the assignment leaves over are joined in closest pairs
//! (they meet at a turning point of the swept joint between the rows).

use super::{GeneralPosePreimage, RowSolver, MAX_ROOT_MOVE, N, SPREAD_DEPTH, TURNING_DEPTH};
use crate::arc::ArcSet;
use crate::curve::{
    connected_components, crossing_on_piece, joint_arcs, joint_arcs_cut, joints_dist, signed_diff,
    Joints,
};
use crate::spatial::PointCost;

/// Solves the assignment problem for an `r x c` cost matrix with `r <= c`
/// (Hungarian method with potentials, `O(r^2 c)`): the column of every row,
/// minimising the total cost.
fn assignment(cost: &[Vec<f64>]) -> Vec<usize> {
    let r = cost.len();
    if r == 0 {
        return Vec::new();
    }
    let c = cost[0].len();
    debug_assert!(r <= c);
    // 1-based potentials u (rows), v (columns); p[j] = row matched to column j.
    let mut u = vec![0.0; r + 1];
    let mut v = vec![0.0; c + 1];
    let mut p = vec![0usize; c + 1];
    let mut way = vec![0usize; c + 1];
    for i in 1..=r {
        p[0] = i;
        let mut j0 = 0;
        let mut minv = vec![f64::INFINITY; c + 1];
        let mut used = vec![false; c + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=c {
                if !used[j] {
                    let cur = cost[i0 - 1][j - 1] - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=c {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut out = vec![0usize; r];
    for j in 1..=c {
        if p[j] != 0 {
            out[p[j] - 1] = j - 1;
        }
    }
    out
}

/// The assignment of the roots of two rows (any counts) with the smallest
/// total joint-space move: the matched pairs `(index in a, index in b)` and
/// the largest single move.
fn match_rows(a: &[Joints], b: &[Joints]) -> (Vec<(usize, usize)>, f64) {
    let (small, big, flipped) = if a.len() <= b.len() {
        (a, b, false)
    } else {
        (b, a, true)
    };
    let cost: Vec<Vec<f64>> = small
        .iter()
        .map(|x| big.iter().map(|y| joints_dist(x, y, N)).collect())
        .collect();
    let cols = assignment(&cost);
    let worst = cols
        .iter()
        .enumerate()
        .map(|(i, &j)| cost[i][j])
        .fold(0.0, f64::max);
    let pairs = cols
        .into_iter()
        .enumerate()
        .map(|(i, j)| if flipped { (j, i) } else { (i, j) })
        .collect();
    (pairs, worst)
}

/// The pre-image graph of one pose: vertices (exact configurations), curve
/// pieces between them and the component (self-motion manifold) of each.
#[derive(Debug, Clone, Default)]
pub(super) struct Graph {
    pub(super) vertices: Vec<Joints>,
    pub(super) edges: Vec<(usize, usize)>,
    pub(super) component: Vec<usize>,
    pub(super) components: usize,
}

impl Graph {
    fn push(&mut self, theta: &Joints) -> usize {
        self.vertices.push(*theta);
        self.vertices.len() - 1
    }
}

/// One row of the sweep as the linking sees it: swept angle (unwrapped),
/// configurations and their vertex ids.
type RowView<'r> = (f64, &'r [Joints], &'r [usize]);

impl<C: RowSolver> GeneralPosePreimage<'_, C> {
    pub(super) fn graph(&self) -> &Graph {
        self.graph.get_or_init(|| self.build_graph())
    }

    /// Within the reach `R = sum sqrt(l^2 + d^2)` and not excluded by the
    /// joint-origin distances ([`JointOriginBound`]): beyond, nothing is reachable.
    pub(super) fn within_reach(&self) -> bool {
        self.target.translation.vector.norm() <= self.solver.reach
            && !self.solver.reach_bound.excludes(&self.target)
    }

    /// Every configuration of precomputed row `t` (solved once).
    pub(super) fn row(&self, t: usize) -> &[Joints] {
        let s = self.solver;
        self.solved[t].get_or_init(|| s.solve(&s.rows[t], s.row_angle(t), &self.target))
    }

    fn build_graph(&self) -> Graph {
        let s = self.solver;
        let mut g = Graph::default();
        // Beyond the reach R = sum sqrt(l^2 + d^2) nothing is reachable.
        if !self.within_reach() {
            return g;
        }
        let m = s.rows.len();
        let solved: Vec<&[Joints]> = (0..m).map(|t| self.row(t)).collect();
        if solved.iter().all(|r| r.is_empty()) {
            return g;
        }
        let ids: Vec<Vec<usize>> = solved
            .iter()
            .map(|cfgs| cfgs.iter().map(|c| g.push(c)).collect())
            .collect();
        for t in 0..m {
            let t1 = (t + 1) % m;
            let (qa, qb) = (s.row_angle(t), s.row_angle(t + 1));
            self.link(
                &mut g,
                (qa, solved[t], &ids[t]),
                (qb, solved[t1], &ids[t1]),
                0,
            );
        }
        (g.component, g.components) = connected_components(g.vertices.len(), &g.edges);
        g
    }

    /// Links the roots of two rows at `qa < qb`, bisecting the interval where
    /// the number of roots changes (a turning point of the swept joint lies
    /// between) or roots move farther than [`MAX_ROOT_MOVE`].
    fn link(&self, g: &mut Graph, lo: RowView<'_>, hi: RowView<'_>, depth: usize) {
        let (qa, ca, ia) = lo;
        let (qb, cb, ib) = hi;
        if ca.is_empty() && cb.is_empty() {
            return;
        }
        let (pairs, worst) = match_rows(ca, cb);
        let equal = ca.len() == cb.len();
        let max_depth = if equal { SPREAD_DEPTH } else { TURNING_DEPTH };
        if !(equal && worst <= MAX_ROOT_MOVE) && depth < max_depth {
            let qm = 0.5 * (qa + qb);
            self.extra_rows.set(self.extra_rows.get() + 1);
            let solved = self
                .solver
                .with_chain_at(qm, |c| c.map(|c| self.solver.solve(c, qm, &self.target)));
            if let Some(cm) = solved {
                let im: Vec<usize> = cm.iter().map(|c| g.push(c)).collect();
                self.link(g, lo, (qm, &cm, &im), depth + 1);
                self.link(g, (qm, &cm, &im), hi, depth + 1);
                return;
            }
        }
        for &(x, y) in &pairs {
            g.edges.push((ia[x], ib[y]));
        }
        // The roots left over in the row with more meet in pairs at turning
        // points between the rows: join the closest pairs.
        let (big, big_ids, used): (&[Joints], &[usize], Vec<usize>) = if ca.len() > cb.len() {
            (ca, ia, pairs.iter().map(|p| p.0).collect())
        } else {
            (cb, ib, pairs.iter().map(|p| p.1).collect())
        };
        let mut rest: Vec<usize> = (0..big.len()).filter(|x| !used.contains(x)).collect();
        while rest.len() >= 2 {
            let mut best = (0, 1, f64::INFINITY);
            for x in 0..rest.len() {
                for y in x + 1..rest.len() {
                    let d = joints_dist(&big[rest[x]], &big[rest[y]], N);
                    if d < best.2 {
                        best = (x, y, d);
                    }
                }
            }
            let (p, q) = (rest[best.0], rest[best.1]);
            g.edges.push((big_ids[p], big_ids[q]));
            rest.retain(|&x| x != p && x != q);
        }
    }

    /// The self-motion manifolds as joint-space point sets (every vertex of
    /// the graph, grouped by manifold).
    pub fn manifolds(&self) -> Vec<Vec<Joints>> {
        let g = self.graph();
        let mut out = vec![Vec::new(); g.components];
        for (v, cfg) in g.vertices.iter().enumerate() {
            out[g.component[v]].push(*cfg);
        }
        out
    }

    /// Number of self-motion manifolds.
    pub fn manifold_count(&self) -> usize {
        self.graph().components
    }

    /// Cost of this point so far: precomputed rows solved (only those asked:
    /// a pose ruled out early solves few) and bisection rows solved (their
    /// chains shared across poses to the deeper of [`TURNING_DEPTH`] and
    /// [`SPREAD_DEPTH`]; the Newton points of refinements are not counted), counted
    /// before the graph is completed; then the vertices and manifolds of the
    /// whole graph when the conditions built it (`graphs` = 1), 0 when they
    /// decided the pose without it. It builds nothing itself: `ftw evaluate
    /// --cost` counts the work of the evaluation it times.
    pub fn cost(&self) -> PointCost {
        let rows = self.solved.iter().filter(|r| r.get().is_some()).count();
        let extra_rows = self.extra_rows.get();
        let (vertices, manifolds) = self
            .graph
            .get()
            .map_or((0, 0), |g| (g.vertices.len(), g.components));
        PointCost {
            rows,
            extra_rows,
            vertices,
            manifolds,
            graphs: usize::from(self.graph.get().is_some()),
        }
    }

    /// [`joint_arcs`] over this pose's graph; with `margin`, a piece that
    /// crosses a limit counts up to an exact point on the feasible side
    /// ([`crossing_on_piece`] in the swept angle, each point
    /// [`Self::point_between`] the piece's ends).
    pub(super) fn joint_arcs(&self, i: usize, margin: Option<&dyn Fn(&Joints) -> f64>) -> ArcSet {
        let g = self.graph();
        let Some(m) = margin else {
            return joint_arcs(&g.vertices, &g.edges, i, None);
        };
        let margins: Vec<f64> = g.vertices.iter().map(m).collect();
        let k = self.solver.swept;
        joint_arcs_cut(&g.vertices, &g.edges, i, &margins, &mut |f, o| {
            let (from, to) = (&g.vertices[f], &g.vertices[o]);
            let span = signed_diff(from[k], to[k]);
            let point = |t: f64| self.point_between(from, to, from[k] + t * span);
            crossing_on_piece(&point, margins[f], margins[o], m)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hungarian_assignment_is_optimal() {
        // Against every permutation of small square and rectangular matrices.
        fn best(cost: &[Vec<f64>], row: usize, used: &mut Vec<bool>) -> f64 {
            if row == cost.len() {
                return 0.0;
            }
            let mut b = f64::INFINITY;
            for j in 0..cost[0].len() {
                if !used[j] {
                    used[j] = true;
                    b = b.min(cost[row][j] + best(cost, row + 1, used));
                    used[j] = false;
                }
            }
            b
        }
        for seed in 0..40u32 {
            let (r, c) = (
                1 + (seed % 5) as usize,
                1 + (seed % 5) as usize + (seed % 3) as usize,
            );
            let cost: Vec<Vec<f64>> = (0..r)
                .map(|i| {
                    (0..c)
                        .map(|j| 1.0 + (seed as f64 * 0.77 + i as f64 * 1.3 + j as f64 * 2.1).sin())
                        .collect()
                })
                .collect();
            let a = assignment(&cost);
            let mut cols = a.clone();
            cols.sort_unstable();
            cols.dedup();
            assert_eq!(cols.len(), r, "distinct columns");
            let total: f64 = a.iter().enumerate().map(|(i, &j)| cost[i][j]).sum();
            let opt = best(&cost, 0, &mut vec![false; c]);
            assert!((total - opt).abs() < 1e-12, "{total} vs {opt}");
        }
    }
}
