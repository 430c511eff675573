//! Pre-images of spatial positioning task points: every self-motion manifold.
//!
//! In the ray frame the target is `x = (r, 0, z)`. One joint `k` (`DOR = 1`) is
//! swept over the full circle; at each value the remaining 3R problem in
//! joint 1 and two solved joints `a < b` is solved for **all** its solutions:
//! with the chain written `p = Rz(theta_1) M1 Rz(theta_a) M2 Rz(theta_b) w`,
//! `u = M2 Rz(theta_b) w` and `Z = (u_x + i u_y) e^{i theta_a}`, the two
//! equations that do not involve `theta_1`,
//!
//! - `|p|^2 = r^2 + z^2`  =>  `Re(conj(A) Z) = T_1(theta_b)`,
//! - `p_z = z`            =>  `Re(conj(B) Z) = T_2(theta_b)`,
//!
//! (`A`, `B` the horizontal parts of `M1^T t_1` and `M1^T e_z`) are linear in
//! `Z`, and `|Z| = |u_xy|` leaves one equation
//! `h(theta_b) = L_1^2 + L_2^2 - kappa^2 |u_xy|^2 = 0`, a trigonometric
//! polynomial of degree 2 (a quartic in `tan(theta_b / 2)`, the classical 3R
//! result), whose every root [`Trig2::roots`] finds. `theta_a` and `theta_1`
//! follow in closed form. Everything except two scalars of `h` is independent
//! of the task point, so it is computed once per robot ([`Row`]).
//!
//! The roots of consecutive rows are linked into curves (matching in cyclic
//! order; rows are bisected where the number of roots changes, which locates
//! the turning points of the swept joint, and where roots move far); the
//! connected components of that graph are the self-motion manifolds. Every
//! vertex is an exact point of the pre-image, so the ranges read off the graph
//! are inner bounds of the true projections; where a decision depends on the
//! exact extreme of a joint, it is refined on the curve (see
//! [`SpatialPreimage::projection`]). For `DOR >= 2` the further swept joints
//! are sampled ([`OUTER_ROWS_PER_TURN`]); where an extreme between the
//! samples decides a condition (a gap edge of `P_i` within `A_i` or of
//! `P_1`, an end of the base angles `T` of C1, a feasible patch of C1 that
//! the samples step over), it is climbed to on the pre-image surface by
//! line searches along the swept coordinates, through exact points only
//! (see the block of [`SpatialPreimage::climb`]).

use crate::arc::{Arc, ArcSet};
use crate::conditions::TaskPreimage;
use crate::curve::{circ_dist, connected_components, joint_arcs, piece_arc, signed_diff};
use crate::robot::Robot;
use crate::trig::{LinTrig, Trig2};
use nalgebra::{Isometry3, Matrix3, Vector3};
use std::cell::OnceCell;
use std::f64::consts::TAU;
use thiserror::Error;

/// Most joints a spatial positioning robot may have here.
pub const MAX_JOINTS: usize = 8;
/// Joint angles of one configuration (entries past the robot's `n` unused).
pub type Joints = [f64; MAX_JOINTS];

/// Rows per full turn of the swept joint.
pub const ROWS_PER_TURN: usize = 48;
/// Samples per full turn of each further swept joint (`DOR >= 2`). With the
/// climbs between samples, 30 gives S5's S_F within 0.5% of its value at 72
/// (and 500/500 on the DOR-2 brute-force membership test).
pub const OUTER_ROWS_PER_TURN: usize = 30;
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
/// A limit arc whose uncovered part by the graph's projection is narrower
/// than this (radians) makes the projection's extremes be refined.
const REFINE_GAP: f64 = 0.2;
/// Bisection steps locating each end of a feasible window (the bracket of a
/// row step shrinks below 1e-5 of it).
pub(crate) const WINDOW_BISECTIONS: usize = 16;
/// Golden-section steps of a robust extreme search (the bracket of two row
/// steps shrinks by 0.618 per step).
pub(crate) const GOLDEN_STEPS: usize = 16;
/// Roots of neighbouring rows farther apart than this (radians) are split.
const MAX_ROOT_MOVE: f64 = 0.5;

/// Why a spatial robot cannot be handled.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SpatialError {
    /// More joints than [`MAX_JOINTS`].
    #[error("joint: at most {MAX_JOINTS} joints are supported for spatial-position, got {0}")]
    TooManyJoints(usize),
    /// No choice of swept joints gives a well-posed 3R sub-problem.
    #[error("joint: degenerate kinematics: no choice of swept joints gives a well-posed 3R sub-problem (parallel axes or zero offsets everywhere)")]
    Degenerate,
}

/// The cell-independent part of one row: the 3R sub-problem with the swept
/// joints at fixed values.
#[derive(Debug, Clone)]
pub struct Row {
    /// Swept joint values (indexed by joint; solved entries unused).
    swept: Joints,
    /// `M1` (rotation and translation).
    r1: Matrix3<f64>,
    t1: Vector3<f64>,
    /// `u(theta_b) = cos E + sin F + G`.
    e: Vector3<f64>,
    f: Vector3<f64>,
    g: Vector3<f64>,
    /// Horizontal parts of `M1^T t1` and `M1^T e_z`, and `kappa = A x B`.
    ax: f64,
    ay: f64,
    bx: f64,
    by: f64,
    kappa: f64,
    /// `T_1 = rho^2 / 2 + t1_0`, `T_2 = z + t2_0`.
    t1_0: LinTrig,
    t2_0: LinTrig,
    /// `L_1 = alpha_1 + l1_0`, `L_2 = alpha_2 + l2_0`.
    l1_0: LinTrig,
    l2_0: LinTrig,
    /// `L1_0^2 + L2_0^2 - kappa^2 |u_xy|^2`.
    k: Trig2,
}

/// One configuration of the pre-image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Configuration {
    /// Joint angles (radians, base first; entries past `n` unused).
    pub theta: Joints,
    /// The solved joint `b`'s angle, the coordinate along the row.
    pub along: f64,
}

impl Row {
    /// `h` for the task point `(r, z)`.
    fn h(&self, r: f64, z: f64) -> Trig2 {
        let rho2 = r * r + z * z;
        let a1 = 0.5 * rho2 * self.by - z * self.ay;
        let a2 = z * self.ax - 0.5 * rho2 * self.bx;
        let mut h = self
            .k
            .add_lin(&self.l1_0.scale(2.0 * a1).add(&self.l2_0.scale(2.0 * a2)));
        h.k0 += a1 * a1 + a2 * a2;
        h
    }

    /// The configuration for the root `tb` of `h`, or `None` if it does not
    /// reach the point (a spurious root at `kappa ~ 0`).
    fn configuration(
        &self,
        solver: &SpatialSolver,
        r: f64,
        z: f64,
        tb: f64,
    ) -> Option<Configuration> {
        let (s, c) = tb.sin_cos();
        let u = self.e * c + self.f * s + self.g;
        let rho2 = r * r + z * z;
        let t1 = 0.5 * rho2 + self.t1_0.at(c, s);
        let t2 = z + self.t2_0.at(c, s);
        let l1 = t1 * self.by - t2 * self.ay;
        let l2 = self.ax * t2 - self.bx * t1;
        // Z = (L1 + i L2) / kappa = U e^{i theta_a}.
        let arg_z = if self.kappa >= 0.0 {
            l2.atan2(l1)
        } else {
            (-l2).atan2(-l1)
        };
        let ta = arg_z - u.y.atan2(u.x);
        let (sa, ca) = ta.sin_cos();
        let rz_u = Vector3::new(ca * u.x - sa * u.y, sa * u.x + ca * u.y, u.z);
        let v = self.r1 * rz_u + self.t1;
        let scale = solver.reach;
        if (v.z - z).abs() > 1e-7 * scale || (v.x.hypot(v.y) - r).abs() > 1e-7 * scale {
            return None;
        }
        let t0 = -v.y.atan2(v.x);
        let mut theta = self.swept;
        theta[0] = t0;
        theta[solver.a] = ta;
        theta[solver.b] = tb;
        Some(Configuration { theta, along: tb })
    }
}

/// The cell-independent solver of a spatial positioning robot.
#[derive(Debug, Clone)]
pub struct SpatialSolver {
    consts: Vec<Isometry3<f64>>,
    limits: Vec<Arc>,
    reach: f64,
    a: usize,
    b: usize,
    inner: usize,
    outer: Vec<usize>,
    /// Rows per full turn of the exactly swept joint.
    rows_per_turn: usize,
    /// Precomputed rows: for every outer sample, `rows_per_turn` rows.
    rows: Vec<Vec<Row>>,
    /// The outer samples (tensor grid), one assignment per row set.
    outer_values: Vec<Vec<f64>>,
}

/// `Rz(theta)` as an isometry.
fn rz(theta: f64) -> Isometry3<f64> {
    Isometry3::rotation(Vector3::z() * theta)
}

impl SpatialSolver {
    /// The solver for a spatial positioning robot. The swept joints are chosen
    /// so that the 3R sub-problem is well posed (`kappa` and `|w_xy|` away
    /// from 0 on every row), preferring zero-width limits among the swept ones
    /// (a joint held still before a failure must be swept, not solved).
    pub fn new(robot: &Robot) -> Result<SpatialSolver, SpatialError> {
        let n = robot.dof();
        if n > MAX_JOINTS {
            return Err(SpatialError::TooManyJoints(n));
        }
        let dor = robot.degree_of_redundancy();
        let consts: Vec<Isometry3<f64>> = robot
            .kinematics()
            .joints()
            .iter()
            .map(|j| j.transform(0.0))
            .collect();
        let limits = robot.limits().to_vec();
        let reach = robot.reach();
        // Candidate swept sets: every DOR-subset of joints 1..n (0-based).
        let mut best: Option<(f64, SpatialSolver)> = None;
        for swept in subsets(1, n, dor) {
            let solved: Vec<usize> = (1..n).filter(|j| !swept.contains(j)).collect();
            let (a, b) = (solved[0], solved[1]);
            // The exactly swept joint is the widest; the others are sampled.
            let mut order = swept.clone();
            order.sort_by(|&x, &y| {
                limits[x]
                    .width()
                    .total_cmp(&limits[y].width())
                    .then(x.cmp(&y))
            });
            let inner = *order.last().expect("DOR >= 1");
            let outer: Vec<usize> = order[..order.len() - 1].to_vec();
            let mut s = SpatialSolver {
                consts: consts.clone(),
                limits: limits.clone(),
                reach,
                a,
                b,
                inner,
                outer,
                rows_per_turn: ROWS_PER_TURN,
                rows: Vec::new(),
                outer_values: Vec::new(),
            };
            s.outer_values = s.outer_grid();
            s.rows = s.build_rows();
            let score = s.conditioning();
            // A zero-width limit on a solved joint is a defect of the choice.
            let narrow_solved = solved.iter().any(|&j| limits[j].width() < 1e-9);
            let score = if narrow_solved { score * 1e-6 } else { score };
            if best.as_ref().is_none_or(|(b, _)| score > *b * (1.0 + 1e-9)) {
                best = Some((score, s));
            }
        }
        match best {
            Some((score, s)) if score > 1e-9 => Ok(s),
            _ => Err(SpatialError::Degenerate),
        }
    }

    /// The same solver with another number of rows per turn (for
    /// convergence studies and reference computations).
    pub fn with_rows_per_turn(mut self, rows: usize) -> SpatialSolver {
        self.rows_per_turn = rows.max(8);
        self.rows = self.build_rows();
        self
    }

    /// The smallest of `|kappa| / R` and `|w_xy| / R` over the rows: how far the
    /// sub-problem is from its degenerate cases.
    fn conditioning(&self) -> f64 {
        let mut worst = f64::INFINITY;
        for row in self.rows.iter().flatten() {
            let wxy = row.e.norm();
            worst = worst
                .min(row.kappa.abs() / self.reach)
                .min(wxy / self.reach);
        }
        worst
    }

    /// Samples of each outer swept joint, in cyclic order around the circle:
    /// the limit arc at `OUTER_ROWS_PER_TURN` per turn with both ends (for
    /// C1), and the rest of the circle at the same density (the projections
    /// range over the whole pre-image, limits or not).
    fn outer_samples(&self) -> Vec<Vec<f64>> {
        self.outer
            .iter()
            .map(|&j| {
                let arc = self.limits[j];
                let per = OUTER_ROWS_PER_TURN as f64 / TAU;
                let inside = if arc.width() == 0.0 {
                    0
                } else {
                    ((arc.width() * per).ceil() as usize).max(1)
                };
                let mut v: Vec<f64> = if arc.is_full() {
                    (0..inside)
                        .map(|t| arc.start() + TAU * t as f64 / inside as f64)
                        .collect()
                } else {
                    (0..=inside)
                        .map(|t| arc.start() + arc.width() * t as f64 / inside.max(1) as f64)
                        .collect()
                };
                if !arc.is_full() {
                    let gap = TAU - arc.width();
                    let outside = ((gap * per).ceil() as usize).max(1);
                    v.extend((1..outside).map(|t| arc.end() + gap * t as f64 / outside as f64));
                }
                if arc.width() == 0.0 {
                    v.truncate(1);
                    let outside = OUTER_ROWS_PER_TURN;
                    v.extend((1..outside).map(|t| arc.start() + TAU * t as f64 / outside as f64));
                }
                v
            })
            .collect()
    }

    /// Tensor grid of outer samples (one empty assignment for DOR = 1); the
    /// last outer joint varies fastest.
    fn outer_grid(&self) -> Vec<Vec<f64>> {
        let mut grid: Vec<Vec<f64>> = vec![Vec::new()];
        for values in self.outer_samples() {
            let mut next = Vec::with_capacity(grid.len() * values.len());
            for g in &grid {
                for &v in &values {
                    let mut g2 = g.clone();
                    g2.push(v);
                    next.push(g2);
                }
            }
            grid = next;
        }
        grid
    }

    fn build_rows(&self) -> Vec<Vec<Row>> {
        self.outer_grid()
            .into_iter()
            .map(|outer_vals| {
                (0..self.rows_per_turn)
                    .map(|t| self.row(&outer_vals, TAU * t as f64 / self.rows_per_turn as f64))
                    .collect()
            })
            .collect()
    }

    /// The row with the outer swept joints at `outer_vals` and the inner one at `q`.
    fn row(&self, outer_vals: &[f64], q: f64) -> Row {
        let n = self.consts.len();
        let mut swept = [0.0; MAX_JOINTS];
        for (&j, &v) in self.outer.iter().zip(outer_vals) {
            swept[j] = v;
        }
        swept[self.inner] = q;
        // M1 = C_0 prod_{0<j<a} Rz(theta_j) C_j; M2 = C_a prod_{a<j<b} ...;
        // w = (C_b prod_{j>b} Rz(theta_j) C_j) origin.
        let chain = |from: usize, to: usize| {
            (from + 1..to).fold(self.consts[from], |m, j| m * rz(swept[j]) * self.consts[j])
        };
        let m1 = chain(0, self.a);
        let m2 = chain(self.a, self.b);
        let w = chain(self.b, n).translation.vector;
        let r1 = *m1.rotation.to_rotation_matrix().matrix();
        let t1 = m1.translation.vector;
        let r2 = *m2.rotation.to_rotation_matrix().matrix();
        let t2 = m2.translation.vector;
        let e = r2 * Vector3::new(w.x, w.y, 0.0);
        let f = r2 * Vector3::new(-w.y, w.x, 0.0);
        let g = r2 * Vector3::new(0.0, 0.0, w.z) + t2;
        let am = r1.transpose() * t1;
        let bm = r1.transpose() * Vector3::z();
        let (ax, ay, bx, by) = (am.x, am.y, bm.x, bm.y);
        let kappa = ax * by - ay * bx;
        // |u|^2 = |E|^2 + |G|^2 + 2 (E.G) cos + 2 (F.G) sin (E, F orthogonal, equal length).
        let n_u = LinTrig {
            c0: e.norm_squared() + g.norm_squared(),
            cc: 2.0 * e.dot(&g),
            cs: 2.0 * f.dot(&g),
        };
        let uz = LinTrig {
            c0: g.z,
            cc: e.z,
            cs: f.z,
        };
        let t1_0 = n_u
            .add(&LinTrig {
                c0: t1.norm_squared(),
                cc: 0.0,
                cs: 0.0,
            })
            .scale(-0.5)
            .add(&uz.scale(-am.z));
        let t2_0 = LinTrig {
            c0: -t1.z,
            cc: 0.0,
            cs: 0.0,
        }
        .add(&uz.scale(-bm.z));
        let l1_0 = t1_0.scale(by).add(&t2_0.scale(-ay));
        let l2_0 = t2_0.scale(ax).add(&t1_0.scale(-bx));
        // |u_xy|^2 = |u|^2 - u_z^2.
        let uxy2 = uz.mul(&uz).scale(-1.0).add_lin(&n_u);
        let k = l1_0
            .mul(&l1_0)
            .add(&l2_0.mul(&l2_0))
            .add(&uxy2.scale(-kappa * kappa));
        Row {
            swept,
            r1,
            t1,
            e,
            f,
            g,
            ax,
            ay,
            bx,
            by,
            kappa,
            t1_0,
            t2_0,
            l1_0,
            l2_0,
            k,
        }
    }

    /// Every configuration of the row for the point `(r, z)`, ordered along it.
    fn solve_row(&self, row: &Row, r: f64, z: f64) -> Vec<Configuration> {
        let mut out = Vec::new();
        for tb in row.h(r, z).roots() {
            if let Some(c) = row.configuration(self, r, z, tb) {
                out.push(c);
            }
        }
        out
    }

    /// The pre-image of the task point `(r, 0, z)` (ray frame).
    pub fn at(&self, r: f64, z: f64) -> SpatialPreimage<'_> {
        SpatialPreimage {
            solver: self,
            r,
            z,
            graph: OnceCell::new(),
            extra_rows: std::cell::Cell::new(0),
        }
    }

    /// The joints that are swept (exactly swept first), for cost reports.
    pub fn swept_joints(&self) -> Vec<usize> {
        std::iter::once(self.inner)
            .chain(self.outer.iter().copied())
            .collect()
    }
}

/// All `k`-subsets of `lo..hi`, in lexicographic order.
fn subsets(lo: usize, hi: usize, k: usize) -> Vec<Vec<usize>> {
    if k == 0 {
        return vec![Vec::new()];
    }
    let mut out = Vec::new();
    for first in lo..hi {
        for mut rest in subsets(first + 1, hi, k - 1) {
            rest.insert(0, first);
            out.push(rest);
        }
    }
    out
}

/// Work done for one task point (see [`SpatialPreimage::cost`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PointCost {
    /// Precomputed rows whose 3R sub-problem was solved.
    pub rows: usize,
    /// Rows built and solved on the fly (turning points, spread, refinement).
    pub extra_rows: usize,
    /// Configurations in the pre-image graph.
    pub vertices: usize,
    /// Self-motion manifolds found.
    pub manifolds: usize,
    /// 1 when deciding the point built its whole pre-image graph (the
    /// general 7R route decides most points from a few rows; the other
    /// routes build the graph of every point within reach).
    pub graphs: usize,
}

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

/// Pre-image graph of one task point.
#[derive(Debug, Clone, Default)]
struct PreimageGraph {
    /// Vertex configurations.
    vertices: Vec<Joints>,
    /// Curve pieces between vertices, each inside one outer sample.
    edges: Vec<(usize, usize)>,
    /// Outer sample of each vertex (index into the solver's outer grid).
    outer: Vec<usize>,
    /// Component of each vertex (a self-motion manifold within one outer sample).
    component: Vec<usize>,
    components: usize,
}

/// The pre-image `f^-1(x)` of a spatial positioning point (ray frame).
#[derive(Debug)]
pub struct SpatialPreimage<'a> {
    solver: &'a SpatialSolver,
    r: f64,
    z: f64,
    graph: OnceCell<PreimageGraph>,
    /// Rows built for this point beyond the precomputed ones (cost reports).
    extra_rows: std::cell::Cell<usize>,
}

impl<'a> SpatialPreimage<'a> {
    fn graph(&self) -> &PreimageGraph {
        self.graph.get_or_init(|| self.build_graph())
    }

    fn build_graph(&self) -> PreimageGraph {
        let s = self.solver;
        let mut g = PreimageGraph::default();
        // Beyond the reach R = sum sqrt(l^2 + d^2) nothing is reachable.
        if self.r * self.r + self.z * self.z > s.reach * s.reach {
            return g;
        }
        let outer_vals = &s.outer_values;
        for (o, rows) in s.rows.iter().enumerate() {
            let solved: Vec<Vec<Configuration>> = rows
                .iter()
                .map(|row| s.solve_row(row, self.r, self.z))
                .collect();
            if solved.iter().all(|v| v.is_empty()) {
                continue;
            }
            let ids: Vec<Vec<usize>> = solved
                .iter()
                .map(|cfgs| cfgs.iter().map(|c| push_vertex(&mut g, c, o)).collect())
                .collect();
            let m = rows.len();
            for t in 0..m {
                let t1 = (t + 1) % m;
                let qa = TAU * t as f64 / m as f64;
                let qb = TAU * (t + 1) as f64 / m as f64;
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
        lo: (f64, &[Configuration], &[usize]),
        hi: (f64, &[Configuration], &[usize]),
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
        if spread_ok || depth >= max_depth {
            if let Some((perm, _)) = matched {
                for (k, &j) in perm[..ca.len()].iter().enumerate() {
                    g.edges.push((ia[k], ib[j]));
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
        let row = self.solver.row(outer_vals, qm);
        self.extra_rows.set(self.extra_rows.get() + 1);
        let cm = self.solver.solve_row(&row, self.r, self.z);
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
        lo: (f64, &[Configuration], &[usize]),
        hi: (f64, &[Configuration], &[usize]),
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
        g.edges.push((big_i[p], fv));
        g.edges.push((fv, big_i[q]));
        for (k, &j) in perm[..rest.len()].iter().enumerate() {
            g.edges.push((big_i[rest[k]], small_i[j]));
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
        let (mut fa, x, _) = at(a, guess);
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

    /// [`joint_arcs`] over this point's graph.
    fn arcs_of(&self, i: usize, margin: Option<&dyn Fn(&Joints) -> f64>) -> ArcSet {
        let g = self.graph();
        joint_arcs(&g.vertices, &g.edges, i, margin)
    }

    /// The projection onto the outer swept joint of dimension `d`: the arcs
    /// between cyclically neighbouring samples that both have a non-empty
    /// pre-image (a sampled approximation: a pre-image that vanishes and comes
    /// back between two samples is not seen).
    fn outer_projection(&self, d: usize) -> ArcSet {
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
            // limits), the pre-image must also exist halfway: a pre-image
            // that vanishes between the samples is not bridged there.
            let limit = ArcSet::from_arc(self.solver.limits[self.solver.outer[d]]);
            let meets_limits = !ArcSet::from_arc(piece).intersection(&limit).is_empty();
            let bridged = nonempty[next]
                && counts[d] > 1
                && (!meets_limits || {
                    let mut mid = self.solver.outer_values[o].clone();
                    mid[d] = v + 0.5 * signed_diff(v, w);
                    self.reachable_at(&mid)
                });
            if bridged {
                arcs.push(piece);
            } else {
                arcs.push(Arc::point(v));
            }
        }
        ArcSet::from_arcs(arcs)
    }

    /// Whether the pre-image has a point with the outer swept joints at
    /// `outer_vals` (stops at the first row with a solution).
    fn reachable_at(&self, outer_vals: &[f64]) -> bool {
        let s = self.solver;
        (0..s.rows_per_turn).any(|t| {
            let row = s.row(outer_vals, TAU * t as f64 / s.rows_per_turn as f64);
            self.extra_rows.set(self.extra_rows.get() + 1);
            !s.solve_row(&row, self.r, self.z).is_empty()
        })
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
        let s = self.solver;
        let nv = g.vertices.len();
        let mut adj = vec![[usize::MAX; 2]; nv];
        let mut deg = vec![0usize; nv];
        for &(a, b) in &g.edges {
            for (x, y) in [(a, b), (b, a)] {
                if deg[x] < 2 {
                    adj[x][deg[x]] = y;
                }
                deg[x] += 1;
            }
        }
        let outer_vals = &s.outer_values;
        let n = s.consts.len();
        let mut out = Vec::new();
        for v in 0..nv {
            if deg[v] != 2 {
                continue;
            }
            let (u, w) = (adj[v][0], adj[v][1]);
            let (pu, pv, pw) = (&g.vertices[u], &g.vertices[v], &g.vertices[w]);
            let (yu, yv, yw) = (value(pu), value(pv), value(pw));
            let (du, dw) = (signed_diff(yv, yu), signed_diff(yv, yw));
            let is_max = du < 0.0 && dw < 0.0;
            let is_min = du > 0.0 && dw > 0.0 && !maxima_only;
            if !(is_max || is_min) {
                continue;
            }
            if let Some(m) = margin {
                if m(pu) < 0.0 || m(pv) < 0.0 || m(pw) < 0.0 {
                    continue;
                }
            }
            let k = s.inner;
            let (qu, qw) = (
                pv[k] + signed_diff(pv[k], pu[k]),
                pv[k] + signed_diff(pv[k], pw[k]),
            );
            if !((qu < pv[k] && pv[k] < qw) || (qw < pv[k] && pv[k] < qu)) {
                // `v` is a turning point of the swept joint (or next to one):
                // the extreme lies on one of its two pieces, each a graph over
                // the swept joint; each is searched on its own.
                let sign = if is_max { 1.0 } else { -1.0 };
                let (mut best, mut best_cfg) = (yv, *pv);
                for (from, to, qf, qt) in [(pu, pv, qu, pv[k]), (pv, pw, pv[k], qw)] {
                    if (qt - qf).abs() < 1e-12 {
                        continue;
                    }
                    let eval = |xs: f64| -> (f64, Option<Joints>) {
                        let row = s.row(&outer_vals[g.outer[v]], xs);
                        self.extra_rows.set(self.extra_rows.get() + 1);
                        let cfgs = s.solve_row(&row, self.r, self.z);
                        let t = (xs - qf) / (qt - qf);
                        let mut chord = *from;
                        for j in 0..n {
                            chord[j] = from[j] + t * signed_diff(from[j], to[j]);
                        }
                        let chord_len = joints_dist(from, to, n);
                        let mut by_dist: Vec<(f64, &Configuration)> = cfgs
                            .iter()
                            .map(|c| (joints_dist(&c.theta, &chord, n), c))
                            .collect();
                        by_dist.sort_by(|a, b| a.0.total_cmp(&b.0));
                        let Some(&(d0, c)) = by_dist.first() else {
                            return (f64::NEG_INFINITY, None);
                        };
                        let runner_up = by_dist.get(1).map_or(f64::INFINITY, |x| x.0);
                        if d0 > 0.5 * chord_len + 1e-9
                            || runner_up < 4.0 * d0 + 1e-9
                            || margin.is_some_and(|m| m(&c.theta) < 0.0)
                        {
                            return (f64::NEG_INFINITY, None);
                        }
                        (
                            sign * (yv + signed_diff(yv, value(&c.theta))),
                            Some(c.theta),
                        )
                    };
                    if let (f, Some(c)) = golden_max(qf.min(qt), qf.max(qt), GOLDEN_STEPS, eval) {
                        if f > sign * best {
                            best = sign * f;
                            best_cfg = c;
                        }
                    }
                }
                if best != yv {
                    out.push(RefinedExtreme {
                        arc: piece_arc(yv, best),
                        vertex: *pv,
                        best: best_cfg,
                        window_ends: None,
                    });
                }
                continue;
            }
            // Points (q, theta_i) unwrapped about the vertex; maximise
            // sign * theta_i.
            let sign = if is_max { 1.0 } else { -1.0 };
            let mut pts = [(qu, yv + du), (pv[k], yv), (qw, yv + dw)];
            let (lo, hi) = (qu.min(qw), qu.max(qw));
            let mut best = yv;
            let mut best_cfg = *pv;
            let mut window_ends = None;
            // The point of this branch at xs is the root nearest the chord
            // between the bracketing vertices, and near it: within half the
            // chord's length (the curve leaves the chord by O(h^2)), and
            // clearly nearer than any other root (another branch passing
            // close, near a singular point, is not taken).
            let point_at = |xs: f64| -> Option<Configuration> {
                let row = s.row(&outer_vals[g.outer[v]], xs);
                self.extra_rows.set(self.extra_rows.get() + 1);
                let cfgs = s.solve_row(&row, self.r, self.z);
                let (from, to, t) =
                    if (xs - qu) * (pv[k] - qu) > 0.0 && (xs - pv[k]) * (qu - pv[k]) >= 0.0 {
                        (pu, pv, (xs - qu) / (pv[k] - qu))
                    } else {
                        (pv, pw, (xs - pv[k]) / (qw - pv[k]))
                    };
                let mut chord = Configuration {
                    theta: *from,
                    along: from[s.b],
                };
                for j in 0..n {
                    chord.theta[j] = from[j] + t * signed_diff(from[j], to[j]);
                }
                let chord_len = joints_dist(from, to, n);
                let mut by_dist: Vec<(f64, &Configuration)> = cfgs
                    .iter()
                    .map(|c| (config_dist(c, &chord, n), c))
                    .collect();
                by_dist.sort_by(|a, b| a.0.total_cmp(&b.0));
                let &(d0, c) = by_dist.first()?;
                let runner_up = by_dist.get(1).map_or(f64::INFINITY, |x| x.0);
                if d0 > 0.5 * chord_len + 1e-9 || runner_up < 4.0 * d0 + 1e-9 {
                    return None;
                }
                Some(*c)
            };
            if golden {
                // Golden-section search of sign * value over [lo, hi]: robust
                // where the extreme is sharp against the row step.
                const INV_PHI: f64 = 0.618_033_988_749_894_9;
                let eval = |x: f64| -> (f64, Option<Configuration>) {
                    match point_at(x) {
                        Some(c) if margin.is_none_or(|m| m(&c.theta) >= 0.0) => {
                            (sign * (yv + signed_diff(yv, value(&c.theta))), Some(c))
                        }
                        _ => (f64::NEG_INFINITY, None),
                    }
                };
                let (mut a, mut b) = (lo, hi);
                let mut x1 = b - INV_PHI * (b - a);
                let mut x2 = a + INV_PHI * (b - a);
                let (mut f1, mut c1) = eval(x1);
                let (mut f2, mut c2) = eval(x2);
                for _ in 0..GOLDEN_STEPS {
                    if f1 >= f2 {
                        b = x2;
                        (x2, f2, c2) = (x1, f1, c1);
                        x1 = b - INV_PHI * (b - a);
                        (f1, c1) = eval(x1);
                    } else {
                        a = x1;
                        (x1, f1, c1) = (x2, f2, c2);
                        x2 = a + INV_PHI * (b - a);
                        (f2, c2) = eval(x2);
                    }
                }
                let mut best_x = None;
                for (f, c, x) in [(f1, c1, x1), (f2, c2, x2)] {
                    if let Some(c) = c {
                        if f > sign * best {
                            best = sign * f;
                            best_cfg = c.theta;
                            best_x = Some(x);
                        }
                    }
                }
                if let Some(xb) = best_x.filter(|_| window && value(&best_cfg) >= 0.0) {
                    // Bisect for the last point with value >= 0 towards each end.
                    let inside = |x: f64| point_at(x).filter(|c| value(&c.theta) >= 0.0);
                    let mut ends = [best_cfg; 2];
                    for (k, end) in [lo, hi].into_iter().enumerate() {
                        let (mut good, mut bad) = (xb, end);
                        for _ in 0..WINDOW_BISECTIONS {
                            let mid = 0.5 * (good + bad);
                            match inside(mid) {
                                Some(c) => {
                                    good = mid;
                                    ends[k] = c.theta;
                                }
                                None => bad = mid,
                            }
                        }
                    }
                    window_ends = Some((ends[0], ends[1]));
                }
            } else {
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
                        break;
                    }
                    pts[worst] = (xs, ys);
                    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                }
            }
            if best != yv || window_ends.is_some() {
                out.push(RefinedExtreme {
                    arc: piece_arc(yv, best),
                    vertex: *pv,
                    best: best_cfg,
                    window_ends,
                });
            }
        }
        out
    }

    /// `P_i` with the extremes always refined on the curve (the projection
    /// [`TaskPreimage::projection`] refines only where a decision can depend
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
    pub fn cost(&self) -> PointCost {
        let g = self.graph();
        let within_reach =
            self.r * self.r + self.z * self.z <= self.solver.reach * self.solver.reach;
        PointCost {
            rows: if within_reach {
                self.solver.rows.iter().map(Vec::len).sum()
            } else {
                0
            },
            extra_rows: self.extra_rows.get(),
            vertices: g.vertices.len(),
            manifolds: g.components,
            graphs: usize::from(within_reach),
        }
    }
}

/// Steps of each golden-section line search of a climb on the pre-image
/// surface (`DOR >= 2`, [`SpatialPreimage::climb`]).
const CLIMB_GOLDEN_STEPS: usize = 8;
/// Sweeps over the swept coordinates of one climb (it stops earlier once a
/// sweep gains nothing).
const CLIMB_SWEEPS: usize = 4;
/// Candidates for a feasible window of condition C1 (`DOR >= 2`): the
/// vertices of highest limit margin, at most this many, each at least
/// `-C1_WINDOW_MARGIN` (radians).
const C1_WINDOW_CANDIDATES: usize = 4;
/// Margin (radians) below 0 within which an infeasible vertex may sit next to
/// a feasible window that the samples of the swept joints step over.
const C1_WINDOW_MARGIN: f64 = 0.1;
/// Points of a projection's arcs within this (radians) of a gap edge start a
/// climb towards it.
const CLIMB_REACH: f64 = 0.3;
/// Infeasible vertices whose base angle is this near (radians) the known
/// base angles are not climbed for a window (they sit at its edge).
const CLIMB_KNOWN: f64 = 0.05;
/// Slack (radians) for a start point at an edge.
const ANGLE_TOL: f64 = 1e-9;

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
        let row = s.row(&outer_vals, q);
        self.extra_rows.set(self.extra_rows.get() + 1);
        s.solve_row(&row, self.r, self.z)
    }

    /// The root nearest `near` among `roots`, if it is clearly nearer than
    /// any other (at most half the runner-up's distance), with its distance.
    fn nearest_root(&self, roots: &[Configuration], near: &Joints) -> Option<(f64, Joints)> {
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
        let n = self.solver.consts.len();
        let mut chord = *reference;
        for k in 0..n {
            chord[k] = reference[k] + 0.5 * signed_diff(reference[k], theta[k]);
        }
        let mid = 0.5 * (reference[j] + x);
        self.nearest_root(&self.roots_at(reference, j, mid), &chord)
            .is_some_and(|(dm, _)| dm <= 0.25 * d0 + 1e-9)
    }

    /// Maximises `score` over the pre-image surface from `start` (see the
    /// notes of this block); returns the best point found (`start` if none
    /// beats it). A score of `-inf` marks points that do not count.
    fn climb(&self, start: &Joints, score: &dyn Fn(&Joints) -> f64) -> (f64, Joints) {
        let s = self.solver;
        let mut best = (score(start), *start);
        if !best.0.is_finite() {
            return best;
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
                let (f, c) = golden_max(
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
                );
                if let Some(c) = c.filter(|_| f > best.0) {
                    best = (f, c);
                }
            }
            if best.0 <= before + 1e-12 {
                break;
            }
        }
        best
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
    /// (within `limit` if given): from the point of `p`'s arcs nearest each
    /// edge, towards the edge and into the gap; the arc from the start's angle
    /// to the best is added to `p`.
    fn climb_gap_edges(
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
                let start = self
                    .climb_candidates(extremes)
                    .filter(|t| (-CLIMB_REACH..=ANGLE_TOL).contains(&reach(t)))
                    .max_by(|a, b| reach(a).total_cmp(&reach(b)));
                let Some(start) = start else { continue };
                let score = |t: &Joints| {
                    let d = reach(t);
                    if d < -CLIMB_REACH - MAX_ROOT_MOVE {
                        f64::NEG_INFINITY
                    } else {
                        d
                    }
                };
                let (_, best) = self.climb(start, &score);
                p.insert(piece_arc(start[joint], best[joint]));
            }
        }
    }

    /// Outer-joint refinement of the base angles `t` of condition C1: when
    /// `t` is empty, the near-feasible vertices are climbed on the limit
    /// margin (a feasible patch between the samples); with `need_range`, each
    /// end of `t`'s arcs is climbed on `theta_1` among feasible points.
    fn climb_base_angles(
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
                    top[v] && (-C1_WINDOW_MARGIN..-ANGLE_TOL).contains(&m[v]) && !known(p[0])
                })
                .map(|(v, p)| (m[v], p))
                .collect();
            near.sort_by(|a, b| b.0.total_cmp(&a.0));
            for &(_, v) in near.iter().take(C1_WINDOW_CANDIDATES) {
                if t.contains(v[0]) {
                    continue;
                }
                let (m, best) = self.climb(v, &|p: &Joints| margin(p));
                if m >= 0.0 {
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

/// Golden-section search for the maximum of `f` over `[a, b]` in `steps`
/// steps: the best value seen and its point.
fn golden_max(
    a: f64,
    b: f64,
    steps: usize,
    mut f: impl FnMut(f64) -> (f64, Option<Joints>),
) -> (f64, Option<Joints>) {
    const INV_PHI: f64 = 0.618_033_988_749_894_9;
    let (mut a, mut b) = (a, b);
    let mut x1 = b - INV_PHI * (b - a);
    let mut x2 = a + INV_PHI * (b - a);
    let (mut f1, c1) = f(x1);
    let (mut f2, c2) = f(x2);
    let mut best = if f1 >= f2 { (f1, c1) } else { (f2, c2) };
    for _ in 0..steps {
        let (fx, cx) = if f1 >= f2 {
            b = x2;
            (x2, f2) = (x1, f1);
            x1 = b - INV_PHI * (b - a);
            let r = f(x1);
            f1 = r.0;
            r
        } else {
            a = x1;
            (x1, f1) = (x2, f2);
            x2 = a + INV_PHI * (b - a);
            let r = f(x2);
            f2 = r.0;
            r
        };
        if cx.is_some() && fx > best.0 {
            best = (fx, cx);
        }
    }
    best
}

fn push_vertex(g: &mut PreimageGraph, c: &Configuration, outer: usize) -> usize {
    g.vertices.push(c.theta);
    g.outer.push(outer);
    g.vertices.len() - 1
}

/// Distance between two joint vectors: the largest circular distance over the
/// first `n` joints.
fn joints_dist(a: &Joints, b: &Joints, n: usize) -> f64 {
    a[..n]
        .iter()
        .zip(&b[..n])
        .map(|(&x, &y)| circ_dist(x, y))
        .fold(0.0, f64::max)
}

/// [`joints_dist`] of two configurations.
fn config_dist(a: &Configuration, b: &Configuration, n: usize) -> f64 {
    joints_dist(&a.theta, &b.theta, n)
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
fn match_rows(a: &[Configuration], b: &[Configuration], n: usize) -> Option<([usize; 4], f64)> {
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
                g.edges.push((big_i[p], fv));
                g.edges.push((fv, big_i[q]));
            }
            _ => g.edges.push((big_i[p], big_i[q])),
        }
        big.retain(|&x| x != p && x != q);
    }
    let rest: Vec<Configuration> = big.iter().map(|&k| big_c[k]).collect();
    if let Some((perm, _)) = match_rows(&rest, small_c, n) {
        for (k, &j) in perm[..rest.len()].iter().enumerate() {
            g.edges.push((big_i[big[k]], small_i[j]));
        }
    }
}

impl TaskPreimage for SpatialPreimage<'_> {
    fn reachable(&self) -> bool {
        !self.graph().vertices.is_empty()
    }

    fn projection(&self, joint: usize) -> ArcSet {
        if let Some(d) = self.solver.outer.iter().position(|&j| j == joint) {
            return self.outer_projection(d);
        }
        let coarse = self.arcs_of(joint, None);
        // The graph gives an inner bound. Refine the extremes where that can
        // change a decision: for joint 1 always (its arcs enter B), for the
        // others when the limits are not yet covered but nearly are.
        let limit = self.solver.limits[joint];
        let needs = joint == 0 || {
            !coarse.contains_arc(limit)
                && limit.width() - coarse.intersection(&ArcSet::from_arc(limit)).measure()
                    < REFINE_GAP
        };
        if !needs {
            return coarse;
        }
        let mut p = coarse;
        let extremes = self.refined_extremes_by(&|q: &Joints| q[joint], None, false, false, false);
        for e in &extremes {
            p.insert(e.arc);
        }
        let covered = joint != 0 && p.contains_arc(limit);
        if !self.solver.outer.is_empty() && !covered {
            self.climb_gap_edges(joint, &mut p, &extremes, (joint != 0).then_some(limit));
        }
        p
    }

    fn base_angles_within_limits(&self, need_range: bool) -> ArcSet {
        let limits = &self.solver.limits;
        let n = limits.len();
        let margin = |theta: &Joints| -> f64 {
            theta[1..n]
                .iter()
                .zip(&limits[1..])
                .map(|(&t, a)| a.margin(t))
                .fold(f64::INFINITY, f64::min)
        };
        let mut t = self.arcs_of(0, Some(&margin));
        if !need_range && !t.is_empty() {
            return ArcSet::full();
        }
        let extremes =
            self.refined_extremes_by(&|q: &Joints| q[0], Some(&margin), false, false, false);
        for e in &extremes {
            t.insert(e.arc);
        }
        if !self.solver.outer.is_empty() {
            self.climb_base_angles(&mut t, &extremes, &margin, need_range);
        }
        t
    }
}
