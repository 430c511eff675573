//! Pre-images of spatial-pose (6D) task points for general 7R arms: the route
//! for arms without a spherical wrist.
//!
//! # The route
//!
//! With the DH transform of row `i` written `Rz(theta_i) C_i`
//! (`C_i = Tz(d_i) Tx(l_i) Rx(alpha_i)`, [`DhJoint::transform`] at 0), the pose
//! of frame 7 is `T(theta) = Rz(theta_1) C_1 Rz(theta_2) C_2 ... Rz(theta_7) C_7`.
//! One joint `k` (not the base) is swept over the full circle; at each value
//! `q` the remaining six joints form the 6R chain
//!
//! `T = L_0 Rz(theta_{j_1}) L_1 ... Rz(theta_{j_6}) L_6`,
//!
//! with `L_0 = I`, `L_i = C_{j_i}` and, where the swept joint follows
//! (`j_i + 1 = k`), the fold `L_i = C_{k-1} Rz(q) C_k`. Every row is one such
//! chain, built once per robot ([`RowSolver::build`], pose-independent); for a
//! pose `(r, 0, z, R)` in the ray frame each row yields **all** its real
//! solutions ([`RowSolver::solve`], at most 16). The DOR = 1 pre-image is the
//! union of closed curves in joint space; the rows cut it into points:
//!
//! - consecutive rows are linked by an assignment of their roots that
//!   minimises the total joint-space move (Hungarian method; up to 16 roots, so
//!   no permutations); where the number of roots changes, or a root moves
//!   farther than [`MAX_ROOT_MOVE`], the row interval is bisected: a change in
//!   the count brackets a turning point of the swept joint (`n_k = 0`), where
//!   two roots meet; at the last level the roots the assignment leaves over
//!   are joined in closest pairs;
//! - the connected components of the graph are the self-motion manifolds.
//!
//! Every vertex is an exact point of the pre-image, so the ranges read off the
//! graph's pieces are inner bounds of the projections `P_i`; where a decision
//! can depend on an exact extreme it is located on the curve by golden-section
//! search in the swept joint over exact points (Newton corrections of the
//! chord between two vertices with joint `k` held, quadratically convergent).
//! The swept joint's own extremes are the turning points, bracketed by the
//! bisection to `2 pi / (POSE_ROWS_PER_TURN 2^TURNING_DEPTH)`.
//!
//! The swept joint is the one whose 6R chain is best conditioned (median of
//! `|det J_6| / R^3` over fixed configurations, worst over sampled `q`),
//! preferring a joint with a zero-width limit as the swept one (a joint held
//! still before a failure must be swept; the rows start at its limit, so one
//! row holds it exactly).
//!
//! # Deciding before the graph
//!
//! Most poses are decided from a few 6R solves, each step a proof, so `B(c)`
//! is that of the full graph (`tests/pose_shortcuts.rs`):
//!
//! - a pose the [`JointOriginBound`] excludes is unreachable (no solve; the
//!   same bound runs inside every row's [`SixRChain::solve`]);
//! - reachability asks the rows coarse to fine (every 64th, 32nd, ...) and stops at
//!   the first with a configuration;
//! - C2 fails for joint `i` when the 6R chain with joint `i` held at an angle
//!   of `A_i` (1e-3 rad inside each end and the middle, [`HELD_PROBE_OFFSET`];
//!   chains built once per robot) has no solution,
//!   or, for the swept joint, when a row inside its limit is empty
//!   ([`TaskPreimage::misses_a_limit`]).
//!
//! Only the poses left (3.9% at grid 0.04 on `examples/arm7-general.toml`)
//! solve every row and build the graph.
//!
//! What is not covered: a whole manifold between two rows (narrower than a
//! row step in the swept joint) is not seen, as in [`crate::spatial`].

use crate::arc::{Arc, ArcSet};
use crate::conditions::TaskPreimage;
use crate::curve::{circ_dist, connected_components, joint_arcs, piece_arc, signed_diff};
use crate::pose::{PoseError, C1_WINDOW_MARGIN, POSE_ROWS_PER_TURN, WRIST_REFINE_GAP};
use crate::robot::Robot;
use crate::spatial::{
    Joints, PointCost, RefinedExtreme, GOLDEN_STEPS, MAX_JOINTS, WINDOW_BISECTIONS,
};
use ftw_kinematics::{JointOriginBound, SixRChain};
use nalgebra::{Isometry3, Matrix6, SMatrix, UnitQuaternion, Vector3, Vector6};
use std::cell::{Cell, OnceCell};
use std::f64::consts::TAU;
use std::sync::OnceLock;

/// Joints of the arms of the general route (DOR = 1 for a 6D task).
pub const GENERAL_JOINTS: usize = 7;
const N: usize = GENERAL_JOINTS;

/// Bisection depth for a change in the number of roots between rows: brackets
/// the turning point of the swept joint to `2 pi / (96 * 2^7) = 5e-4` rad.
pub const TURNING_DEPTH: usize = 7;
/// Bisection depth when roots of neighbouring rows are far apart. Deep: near
/// a singular configuration a joint turns fast (by up to pi within 2e-3 rad
/// of the swept joint, measured), and two manifolds pass close; the
/// assignment only separates them once the step resolves the turn.
pub const SPREAD_DEPTH: usize = 10;
/// Roots of neighbouring rows farther apart than this (radians, largest
/// joint difference) make the row interval be bisected.
pub const MAX_ROOT_MOVE: f64 = 0.5;
/// Pose residual (metres and radians, Euclidean) a Newton-corrected point
/// must reach to count as a point of the pre-image.
const NEWTON_TOL: f64 = 1e-10;
/// Newton iterations of one correction.
const NEWTON_STEPS: usize = 12;

/// The row solver of the general route: every real solution of a 6R chain
/// `T(theta) = L_0 Rz(theta_1) L_1 ... Rz(theta_6) L_6`. The only dependency of
/// this module on the 6R inverse kinematics; [`SixRChain`] implements it.
pub trait RowSolver: Sized + Send + Sync {
    /// The pose-independent precomputation of a chain, `None` when the chain
    /// is degenerate (no finite set of solutions for a generic pose).
    fn build(links: [Isometry3<f64>; 7]) -> Option<Self>;
    /// Every real solution for `target` (verified), angles in `(-pi, pi]`.
    fn solve(&self, target: &Isometry3<f64>) -> Vec<[f64; 6]>;
}

impl RowSolver for SixRChain {
    fn build(links: [Isometry3<f64>; 7]) -> Option<Self> {
        SixRChain::new(links).ok()
    }

    fn solve(&self, target: &Isometry3<f64>) -> Vec<[f64; 6]> {
        SixRChain::solve(self, target)
    }
}

/// `Rz(theta)` as an isometry.
fn rz(theta: f64) -> Isometry3<f64> {
    Isometry3::rotation(Vector3::z() * theta)
}

/// Distance of two configurations: the largest circular joint difference.
fn joints_dist(a: &Joints, b: &Joints) -> f64 {
    (0..N).map(|j| circ_dist(a[j], b[j])).fold(0.0, f64::max)
}

/// Pose error `(p* - p, log(R* R^T))` of the full arm and its geometric
/// Jacobian (columns `(z_{i-1} x (p - o_{i-1}), z_{i-1})`).
fn error_and_jacobian(
    consts: &[Isometry3<f64>; N],
    theta: &Joints,
    target: &Isometry3<f64>,
) -> (Vector6<f64>, SMatrix<f64, 6, N>) {
    let mut frame = Isometry3::identity();
    let mut axes = [(Vector3::zeros(), Vector3::zeros()); N];
    for i in 0..N {
        axes[i] = (frame.rotation * Vector3::z(), frame.translation.vector);
        frame = frame * rz(theta[i]) * consts[i];
    }
    let p = frame.translation.vector;
    let mut j = SMatrix::<f64, 6, N>::zeros();
    for (i, (z, o)) in axes.iter().enumerate() {
        let v = z.cross(&(p - o));
        for r in 0..3 {
            j[(r, i)] = v[r];
            j[(r + 3, i)] = z[r];
        }
    }
    let dp = target.translation.vector - p;
    let dr = (target.rotation * frame.rotation.inverse()).scaled_axis();
    (Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z), j)
}

/// The Jacobian of a 6R chain `L_0 Rz(t_1) L_1 ... Rz(t_6) L_6` at `t`.
fn chain_jacobian(links: &[Isometry3<f64>; 7], t: &[f64; 6]) -> Matrix6<f64> {
    let mut frame = links[0];
    let mut axes = [(Vector3::zeros(), Vector3::zeros()); 6];
    for i in 0..6 {
        axes[i] = (frame.rotation * Vector3::z(), frame.translation.vector);
        frame = frame * rz(t[i]) * links[i + 1];
    }
    let p = frame.translation.vector;
    let mut j = Matrix6::zeros();
    for (i, (z, o)) in axes.iter().enumerate() {
        let v = z.cross(&(p - o));
        for r in 0..3 {
            j[(r, i)] = v[r];
            j[(r + 3, i)] = z[r];
        }
    }
    j
}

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
        .map(|x| big.iter().map(|y| joints_dist(x, y)).collect())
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

/// The cell-independent solver of a 7R spatial-pose arm of any geometry.
#[derive(Debug, Clone)]
pub struct GeneralPoseSolver<C = SixRChain> {
    /// `C_i = DhJoint::transform(0)` of every row.
    consts: [Isometry3<f64>; N],
    limits: Vec<Arc>,
    reach: f64,
    /// The swept joint (0-based, not the base).
    swept: usize,
    /// The six solved joints in chain order.
    free: [usize; 6],
    /// Swept angle of row 0 (the start of the swept joint's limit).
    q0: f64,
    rows_per_turn: usize,
    /// One chain per row, at `q0 + 2 pi t / rows_per_turn`.
    rows: Vec<C>,
    /// Held-joint probes `(joint, angle, chain)`: the 6R chain of the other
    /// joints with `joint` held at `angle` inside its limit ([`held_probes`]).
    held: Vec<(usize, f64, C)>,
    /// A necessary condition of reachability, checked before any row.
    reach_bound: JointOriginBound,
    /// The rows in the order a pose asks them while only reachability and
    /// the swept joint's condition C2 are in question ([`probe_order`]).
    probe_order: Vec<usize>,
    /// Chains of the bisection rows, built on first use and shared by every
    /// pose: slot `s` holds the row at `q0 + 2 pi s / (rows_per_turn
    /// 2^TURNING_DEPTH)` (building a chain costs about ten solves).
    bisection_rows: Vec<OnceLock<Option<C>>>,
}

impl<C: RowSolver> GeneralPoseSolver<C> {
    /// The solver for a 7-joint spatial-pose robot of any geometry, or
    /// [`PoseError::DegenerateSixR`] when no swept joint leaves a 6R chain the
    /// row solver accepts at every row.
    pub fn new(robot: &Robot) -> Result<Self, PoseError> {
        let n = robot.dof();
        if n != N {
            return Err(PoseError::GeneralRouteJoints {
                joints: n,
                wrist: None,
            });
        }
        let consts: [Isometry3<f64>; N] =
            std::array::from_fn(|i| robot.kinematics().joints()[i].transform(0.0));
        let limits = robot.limits().to_vec();
        let reach = robot.reach();
        let mut candidates: Vec<(f64, usize)> = (1..N)
            .map(|k| {
                let score = conditioning(&consts, k, reach);
                // A zero-width limit on a solved joint is a defect of the choice.
                let narrow_solved = (1..N).any(|j| j != k && limits[j].width() < 1e-9);
                (if narrow_solved { score * 1e-6 } else { score }, k)
            })
            .collect();
        candidates.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        for (score, k) in candidates {
            if score <= 1e-12 {
                break;
            }
            let mut s = GeneralPoseSolver {
                consts,
                limits: limits.clone(),
                reach,
                swept: k,
                free: free_joints(k),
                q0: limits[k].start(),
                rows_per_turn: POSE_ROWS_PER_TURN,
                rows: Vec::new(),
                probe_order: probe_order(POSE_ROWS_PER_TURN),
                held: Vec::new(),
                reach_bound: JointOriginBound::new(&consts).expect("7 joints"),
                bisection_rows: Vec::new(),
            };
            if let Some(rows) = s.build_rows() {
                s.rows = rows;
                s.held = s.build_held_probes();
                s.bisection_rows = s.empty_bisection_rows();
                return Ok(s);
            }
        }
        Err(PoseError::DegenerateSixR)
    }

    /// The same solver with another number of rows per turn (convergence
    /// studies); `None` if a row's chain is degenerate.
    pub fn with_rows_per_turn(mut self, rows: usize) -> Option<Self> {
        self.rows_per_turn = rows.max(8);
        self.rows = self.build_rows()?;
        self.probe_order = probe_order(self.rows_per_turn);
        self.bisection_rows = self.empty_bisection_rows();
        Some(self)
    }

    /// The swept joint (0-based).
    pub fn swept_joint(&self) -> usize {
        self.swept
    }

    fn row_angle(&self, t: usize) -> f64 {
        self.q0 + TAU * t as f64 / self.rows_per_turn as f64
    }

    fn build_rows(&self) -> Option<Vec<C>> {
        (0..self.rows_per_turn)
            .map(|t| C::build(links(&self.consts, self.swept, self.row_angle(t))))
            .collect()
    }

    /// The held-joint probes of every joint but the base and the swept one,
    /// at the angles of [`held_probes`]; a probe whose chain is degenerate is
    /// left out (it only ever proves a failure).
    fn build_held_probes(&self) -> Vec<(usize, f64, C)> {
        (1..N)
            .filter(|&i| i != self.swept)
            .flat_map(|i| held_probes(self.limits[i]).into_iter().map(move |q| (i, q)))
            .filter_map(|(i, q)| C::build(links(&self.consts, i, q)).map(|c| (i, q, c)))
            .collect()
    }

    fn empty_bisection_rows(&self) -> Vec<OnceLock<Option<C>>> {
        (0..self.rows_per_turn << TURNING_DEPTH)
            .map(|_| OnceLock::new())
            .collect()
    }

    /// Calls `f` with the chain of the row at swept angle `q` (a bisection
    /// row): from the shared slots when `q` lies on their grid, else built.
    /// The slot's chain is the one built from the same `q` (bisection
    /// midpoints are computed the same way for every pose), so results do
    /// not depend on which pose built it first.
    fn with_chain_at<T>(&self, q: f64, f: impl FnOnce(Option<&C>) -> T) -> T {
        let slots = self.bisection_rows.len();
        let pos = (q - self.q0) / TAU * slots as f64;
        let slot = pos.round();
        if (pos - slot).abs() < 1e-6 && slot >= 0.0 && (slot as usize) < slots {
            let c = self.bisection_rows[slot as usize]
                .get_or_init(|| C::build(links(&self.consts, self.swept, q)));
            f(c.as_ref())
        } else {
            f(C::build(links(&self.consts, self.swept, q)).as_ref())
        }
    }

    /// Every configuration of the row `chain` at swept angle `q`.
    fn solve(&self, chain: &C, q: f64, target: &Isometry3<f64>) -> Vec<Joints> {
        chain
            .solve(target)
            .into_iter()
            .filter(|t| t.iter().all(|x| x.is_finite()))
            .map(|t| {
                let mut theta = [0.0; MAX_JOINTS];
                theta[self.swept] = q;
                for (&j, &x) in self.free.iter().zip(&t) {
                    theta[j] = x;
                }
                theta
            })
            .collect()
    }

    /// Newton correction of `theta` onto the pre-image of `target` with the
    /// swept joint held: `J_free dtheta = e` (6 x 6), until the residual is
    /// below [`NEWTON_TOL`].
    fn correct(&self, mut theta: Joints, target: &Isometry3<f64>) -> Option<Joints> {
        for _ in 0..NEWTON_STEPS {
            let (e, j) = error_and_jacobian(&self.consts, &theta, target);
            if e.norm() < NEWTON_TOL {
                return Some(theta);
            }
            let mut m = Matrix6::zeros();
            for (c, &f) in self.free.iter().enumerate() {
                m.set_column(c, &j.column(f));
            }
            let step = m.lu().solve(&e)?;
            for (c, &f) in self.free.iter().enumerate() {
                theta[f] += step[c];
            }
        }
        let (e, _) = error_and_jacobian(&self.consts, &theta, target);
        (e.norm() < NEWTON_TOL).then_some(theta)
    }

    /// The pre-image of the pose `(r, 0, z)` with orientation `rot` (ray frame).
    pub fn at(&self, r: f64, z: f64, rot: &UnitQuaternion<f64>) -> GeneralPosePreimage<'_, C> {
        GeneralPosePreimage {
            solver: self,
            target: Isometry3::from_parts(Vector3::new(r, 0.0, z).into(), *rot),
            solved: (0..self.rows.len()).map(|_| OnceCell::new()).collect(),
            graph: OnceCell::new(),
            extra_rows: Cell::new(0),
        }
    }
}

/// How far inside its limit's ends a held-joint probe lies (radians, at most
/// a quarter of the limit's width).
pub const HELD_PROBE_OFFSET: f64 = 1e-3;

/// The angles at which a joint is held to prove that C2 fails for it: a
/// pose none of whose configurations has joint `i` at `q` has `q` outside
/// `P_i`, so `A_i subset of P_i` fails for any `q` in `A_i`. The limit's ends
/// (where a projection usually falls short), moved inside by
/// [`HELD_PROBE_OFFSET`], and its middle; four angles for a full circle.
fn held_probes(limit: Arc) -> Vec<f64> {
    if limit.is_full() {
        return (0..4).map(|k| TAU * k as f64 / 4.0).collect();
    }
    let w = limit.width();
    if w < 1e-9 {
        return vec![limit.start()];
    }
    let d = HELD_PROBE_OFFSET.min(0.25 * w);
    vec![limit.start() + d, limit.end() - d, limit.start() + 0.5 * w]
}

/// The rows `0..m` coarse to fine: every `2^p`-th row for the largest `2^p <
/// m`, then the rows halfway between, and so on. Reachability and a gap in
/// the swept joint's projection inside its limit are found after a few rows
/// when they are found at all, and the order is fixed, so the result does not
/// depend on it.
fn probe_order(m: usize) -> Vec<usize> {
    let mut stride = 1;
    while 2 * stride < m {
        stride *= 2;
    }
    let mut seen = vec![false; m];
    let mut order = Vec::with_capacity(m);
    loop {
        for t in (0..m).step_by(stride) {
            if !seen[t] {
                seen[t] = true;
                order.push(t);
            }
        }
        if stride == 1 {
            return order;
        }
        stride /= 2;
    }
}

/// The six joints other than `k`, in chain order.
fn free_joints(k: usize) -> [usize; 6] {
    let mut free = [0usize; 6];
    for (slot, j) in free.iter_mut().zip((0..N).filter(|&j| j != k)) {
        *slot = j;
    }
    free
}

/// The links of the 6R chain with joint `k` at `q`: `L_0 = I`, `L_i =
/// C_{j_i}`, and `C_{k-1} Rz(q) C_k` after the joint ahead of the swept one.
fn links(consts: &[Isometry3<f64>; N], k: usize, q: f64) -> [Isometry3<f64>; 7] {
    let free = free_joints(k);
    let mut l = [Isometry3::identity(); 7];
    for (i, &j) in free.iter().enumerate() {
        l[i + 1] = if j + 1 == k {
            consts[j] * rz(q) * consts[k]
        } else {
            consts[j]
        };
    }
    l
}

/// How far the 6R chains of swept joint `k` are from degenerate: over 8
/// values of `q`, the smallest median of `|det J_6| / R^3` over 16 fixed
/// configurations (a chain with coincident axes, or otherwise losing a
/// degree of freedom everywhere, gives 0).
fn conditioning(consts: &[Isometry3<f64>; N], k: usize, reach: f64) -> f64 {
    let scale = reach.max(1e-9).powi(3);
    (0..8)
        .map(|s| {
            let l = links(consts, k, 0.3 + TAU * s as f64 / 8.0);
            let mut dets: Vec<f64> = (0..16)
                .map(|c| {
                    let t: [f64; 6] = std::array::from_fn(|i| {
                        3.0 * (1.7 * c as f64 + 0.9 * i as f64 + 0.4 * s as f64).sin()
                    });
                    chain_jacobian(&l, &t).determinant().abs() / scale
                })
                .collect();
            dets.sort_by(f64::total_cmp);
            dets[8]
        })
        .fold(f64::INFINITY, f64::min)
}

/// The pre-image graph of one pose: vertices (exact configurations), curve
/// pieces between them and the component (self-motion manifold) of each.
#[derive(Debug, Clone, Default)]
struct Graph {
    vertices: Vec<Joints>,
    edges: Vec<(usize, usize)>,
    component: Vec<usize>,
    components: usize,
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

/// The pre-image `f^-1(x)` of one spatial pose of a general 7R arm (ray frame).
#[derive(Debug)]
pub struct GeneralPosePreimage<'a, C = SixRChain> {
    solver: &'a GeneralPoseSolver<C>,
    target: Isometry3<f64>,
    /// The configurations of each precomputed row, solved on first use.
    solved: Vec<OnceCell<Vec<Joints>>>,
    graph: OnceCell<Graph>,
    /// 6R rows built and solved for this point beyond the precomputed ones.
    extra_rows: Cell<usize>,
}

impl<C: RowSolver> GeneralPosePreimage<'_, C> {
    fn graph(&self) -> &Graph {
        self.graph.get_or_init(|| self.build_graph())
    }

    /// Within the reach `R = sum sqrt(l^2 + d^2)` and not excluded by the
    /// joint-origin distances ([`JointOriginBound`]): beyond, nothing is reachable.
    fn within_reach(&self) -> bool {
        self.target.translation.vector.norm() <= self.solver.reach
            && !self.solver.reach_bound.excludes(&self.target)
    }

    /// Every configuration of precomputed row `t` (solved once).
    fn row(&self, t: usize) -> &[Joints] {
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
                    let d = joints_dist(&big[rest[x]], &big[rest[y]]);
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
    /// chains shared across poses up to [`TURNING_DEPTH`], built on the fly
    /// deeper; the Newton points of refinements are not counted), counted
    /// before the graph is completed; then the vertices and manifolds of the
    /// whole graph (built here if the conditions did not need it; `graphs`
    /// says whether they did).
    pub fn cost(&self) -> PointCost {
        let rows = self.solved.iter().filter(|r| r.get().is_some()).count();
        let extra_rows = self.extra_rows.get();
        let built = self.graph.get().is_some();
        let g = self.graph();
        PointCost {
            rows,
            extra_rows,
            vertices: g.vertices.len(),
            manifolds: g.components,
            graphs: usize::from(built),
        }
    }

    /// [`joint_arcs`] over this pose's graph.
    fn joint_arcs(&self, i: usize, margin: Option<&dyn Fn(&Joints) -> f64>) -> ArcSet {
        let g = self.graph();
        joint_arcs(&g.vertices, &g.edges, i, margin)
    }

    /// The exact point of the curve between the vertices `from` and `to`
    /// (neighbours on the graph) at swept angle `x`: the chord between them,
    /// Newton-corrected with the swept joint held at `x`; `None` unless it
    /// converges within half the chord's length of the chord (another branch
    /// is not taken).
    fn point_between(&self, from: &Joints, to: &Joints, x: f64) -> Option<Joints> {
        let k = self.solver.swept;
        let span = signed_diff(from[k], to[k]);
        if span.abs() < 1e-300 {
            return None;
        }
        let t = signed_diff(from[k], x) / span;
        let mut chord = *from;
        for j in 0..N {
            chord[j] = from[j] + t * signed_diff(from[j], to[j]);
        }
        chord[k] = x;
        let c = self.solver.correct(chord, &self.target)?;
        (joints_dist(&c, &chord) <= 0.5 * joints_dist(from, to) + 1e-9).then_some(c)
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
    fn refined_extremes_by(
        &self,
        value: &dyn Fn(&Joints) -> f64,
        margin: Option<&dyn Fn(&Joints) -> f64>,
        maxima_only: bool,
        window: bool,
    ) -> Vec<RefinedExtreme> {
        let g = self.graph();
        let k = self.solver.swept;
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
        let mut out = Vec::new();
        for v in 0..nv {
            if deg[v] != 2 {
                continue;
            }
            let (pu, pv, pw) = (
                &g.vertices[adj[v][0]],
                &g.vertices[v],
                &g.vertices[adj[v][1]],
            );
            let yv = value(pv);
            let (du, dw) = (signed_diff(yv, value(pu)), signed_diff(yv, value(pw)));
            let is_max = du < 0.0 && dw < 0.0;
            let is_min = du > 0.0 && dw > 0.0 && !maxima_only;
            if !(is_max || is_min) {
                continue;
            }
            if margin.is_some_and(|m| m(pu) < 0.0 || m(pv) < 0.0 || m(pw) < 0.0) {
                continue;
            }
            let (qu, qw) = (
                pv[k] + signed_diff(pv[k], pu[k]),
                pv[k] + signed_diff(pv[k], pw[k]),
            );
            if !((qu < pv[k] && pv[k] < qw) || (qw < pv[k] && pv[k] < qu)) {
                continue;
            }
            let sign = if is_max { 1.0 } else { -1.0 };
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
            const INV_PHI: f64 = 0.618_033_988_749_894_9;
            let (mut a, mut b) = (qu.min(qw), qu.max(qw));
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
            let (mut best, mut best_cfg, mut best_x) = (yv, *pv, None);
            for (f, c, x) in [(f1, c1, x1), (f2, c2, x2)] {
                if let Some(c) = c {
                    if f > sign * best {
                        best = sign * f;
                        best_cfg = c;
                        best_x = Some(x);
                    }
                }
            }
            let mut window_ends = None;
            if let Some(xb) = best_x.filter(|_| window && value(&best_cfg) >= 0.0) {
                // The last point with value >= 0 towards each neighbour.
                let mut ends = [best_cfg; 2];
                for (e, end) in [qu, qw].into_iter().enumerate() {
                    let (mut good, mut bad) = (xb, end);
                    for _ in 0..WINDOW_BISECTIONS {
                        let mid = 0.5 * (good + bad);
                        match eval(mid).1.filter(|c| value(c) >= 0.0) {
                            Some(c) => {
                                good = mid;
                                ends[e] = c;
                            }
                            None => bad = mid,
                        }
                    }
                }
                window_ends = Some((ends[0], ends[1]));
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

    /// `P_i` with every extreme refined on the curve (the projection of
    /// [`TaskPreimage::projection`] refines only where a decision can depend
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

impl<C: RowSolver> TaskPreimage for GeneralPosePreimage<'_, C> {
    /// Some precomputed row has a configuration (the graph's vertices are not
    /// empty exactly then), asked coarse to fine ([`probe_order`]).
    fn reachable(&self) -> bool {
        self.within_reach()
            && self
                .solver
                .probe_order
                .iter()
                .any(|&t| !self.row(t).is_empty())
    }

    /// For the swept joint `k`: a precomputed row inside `A_k` (strictly, no
    /// tolerance) with no configuration. Its angle is then outside `P_k`, and
    /// so outside the graph's projection too, whose pieces end at turning
    /// points bracketed before that row.
    ///
    /// For another failure-prone joint `i >= 2`: a held-joint probe
    /// ([`HELD_PROBE_OFFSET`]) inside `A_i` whose 6R chain has no solution for
    /// this pose. Asked first, one 6R solve each; the swept joint's rows last,
    /// since a pose that passes needs them all anyway.
    fn misses_a_limit(&self, limits: &[Arc], failure_prone: &[usize]) -> bool {
        let s = self.solver;
        let prone = |i: usize| i != 0 && failure_prone.contains(&i);
        let held = s.held.iter().any(|(i, q, chain)| {
            prone(*i) && limits[*i].margin(*q) >= 0.0 && chain.solve(&self.target).is_empty()
        });
        held || (prone(s.swept)
            && s.probe_order
                .iter()
                .any(|&t| limits[s.swept].margin(s.row_angle(t)) >= 0.0 && self.row(t).is_empty()))
    }

    /// The graph's curve pieces (an inner bound), with the extremes refined
    /// on the curve where that can change a decision: for joint 1 always (its
    /// arcs enter `B`), for the others when the limit is not covered but
    /// nearly ([`WRIST_REFINE_GAP`]). The swept joint's extremes are the
    /// turning points, bracketed by the bisection.
    fn projection(&self, joint: usize) -> ArcSet {
        let coarse = self.joint_arcs(joint, None);
        if joint == self.solver.swept {
            return coarse;
        }
        let limit = self.solver.limits[joint];
        let needs = joint == 0 || {
            !coarse.contains_arc(limit)
                && limit.width() - coarse.intersection(&ArcSet::from_arc(limit)).measure()
                    < WRIST_REFINE_GAP
        };
        if !needs {
            return coarse;
        }
        let mut p = coarse;
        for e in self.refined_extremes_by(&|q: &Joints| q[joint], None, false, false) {
            p.insert(e.arc);
        }
        p
    }

    fn base_angles_within_limits(&self, need_range: bool) -> ArcSet {
        let limits = &self.solver.limits;
        let margin = |theta: &Joints| -> f64 {
            theta[1..N]
                .iter()
                .zip(&limits[1..])
                .map(|(&t, a)| a.margin(t))
                .fold(f64::INFINITY, f64::min)
        };
        let mut t = self.joint_arcs(0, Some(&margin));
        if !need_range && !t.is_empty() {
            return ArcSet::full();
        }
        // The extremes of theta_1 on the feasible pieces, refined on the curve.
        for e in self.refined_extremes_by(&|p: &Joints| p[0], Some(&margin), false, false) {
            t.insert(e.arc);
        }
        // A feasible stretch between two infeasible vertices: where the margin
        // has a local maximum just below 0 on the graph (clamped to
        // [-C1_WINDOW_MARGIN, 0]: only near-feasible maxima count), its maximum
        // on the curve is located; a non-negative one adds its base angle.
        let lifted = |p: &Joints| margin(p).clamp(-C1_WINDOW_MARGIN, 0.0);
        for e in self.refined_extremes_by(&lifted, None, true, true) {
            if lifted(&e.best) >= 0.0 && lifted(&e.vertex) < 0.0 {
                // The window's base angles, from one end through the best
                // point to the other (one stretch of the curve).
                let (a, b) = e.window_ends.unwrap_or((e.best, e.best));
                t.insert(piece_arc(a[0], e.best[0]));
                t.insert(piece_arc(e.best[0], b[0]));
            }
        }
        t
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use ftw_kinematics::{DhJoint, DhRobot, TaskKind};

    /// The arm of `examples/arm7-general.toml`.
    pub(crate) fn arm() -> Robot {
        let rows = [
            (85.0, 0.50, -0.29),
            (-53.0, 0.48, 0.0),
            (-89.0, 0.76, 0.05),
            (68.0, 0.55, 0.3),
            (75.0, 0.08, 0.4),
            (-60.0, 0.06, 0.1),
            (30.0, 0.05, 0.15),
        ];
        Robot::new(
            DhRobot::new(
                rows.iter()
                    .map(|&(a, l, d): &(f64, f64, f64)| DhJoint {
                        alpha: a.to_radians(),
                        l,
                        d,
                    })
                    .collect(),
            ),
            TaskKind::SpatialPose,
            vec![Arc::FULL; 7],
            Robot::all_joints(7),
        )
        .expect("valid robot")
    }

    #[test]
    fn probe_order_is_a_coarse_to_fine_permutation() {
        for m in [8, 48, 96, 100] {
            let order = probe_order(m);
            let mut sorted = order.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..m).collect::<Vec<_>>(), "m = {m}");
            assert_eq!(order[0], 0);
        }
        assert_eq!(&probe_order(96)[..6], &[0, 64, 32, 16, 48, 80]);
    }

    #[test]
    fn held_probes_lie_inside_their_limit() {
        for limit in [
            Arc::new(-2.0, 2.5),
            Arc::new(1.0, 1.002),
            Arc::point(0.3),
            Arc::FULL,
        ] {
            let probes = held_probes(limit);
            assert!(!probes.is_empty());
            for q in probes {
                assert!(limit.margin(q) >= 0.0, "{q} outside {limit:?}");
            }
        }
    }

    #[test]
    fn folded_chain_reproduces_the_arm_for_every_swept_joint() {
        let robot = arm();
        let consts: [Isometry3<f64>; N] =
            std::array::from_fn(|i| robot.kinematics().joints()[i].transform(0.0));
        let theta: Vec<f64> = (0..N).map(|j| 2.5 * (1.3 * j as f64 + 0.4).sin()).collect();
        let full = robot.kinematics().forward(&theta);
        for k in 1..N {
            let l = links(&consts, k, theta[k]);
            let free = free_joints(k);
            let chain = (0..6).fold(l[0], |t, i| t * rz(theta[free[i]]) * l[i + 1]);
            assert!(
                (chain.to_homogeneous() - full.to_homogeneous()).norm() < 1e-12,
                "swept joint {k}"
            );
        }
    }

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

    #[test]
    fn conditioning_prefers_well_posed_chains_and_sees_coincident_axes() {
        let robot = arm();
        let consts: [Isometry3<f64>; N] =
            std::array::from_fn(|i| robot.kinematics().joints()[i].transform(0.0));
        for k in 1..N {
            assert!(conditioning(&consts, k, robot.reach()) > 1e-6, "joint {k}");
        }
        // Joints 3 and 4 on one axis (alpha = l = d = 0 in row 3): sweeping
        // joint 2 leaves both in the 6R chain, which loses a degree of freedom.
        let mut rows = robot.kinematics().joints().to_vec();
        rows[2] = DhJoint {
            alpha: 0.0,
            l: 0.0,
            d: 0.0,
        };
        let consts: [Isometry3<f64>; N] = std::array::from_fn(|i| rows[i].transform(0.0));
        assert!(conditioning(&consts, 1, robot.reach()) < 1e-12);
        assert!(conditioning(&consts, 2, robot.reach()) > 1e-6);
    }

    #[test]
    fn arm_degenerate_for_every_swept_joint_is_rejected_by_name() {
        // Axes 2 = 3 and 5 = 6 coincide (rows 2 and 5 are the identity): any
        // one swept joint leaves a coincident pair in the 6R chain.
        let mut rows = arm().kinematics().joints().to_vec();
        for r in [1, 4] {
            rows[r] = DhJoint {
                alpha: 0.0,
                l: 0.0,
                d: 0.0,
            };
        }
        let robot = Robot::new(
            DhRobot::new(rows),
            TaskKind::SpatialPose,
            vec![Arc::FULL; 7],
            Robot::all_joints(7),
        )
        .unwrap();
        let e = GeneralPoseSolver::<SixRChain>::new(&robot).unwrap_err();
        assert_eq!(e, PoseError::DegenerateSixR);
        assert!(e.to_string().starts_with("joint: degenerate"), "{e}");
        assert_eq!(
            crate::pose::PoseSolver::new(&robot).unwrap_err(),
            PoseError::DegenerateSixR
        );
    }

    #[test]
    fn general_vertices_reach_the_pose() {
        let robot = arm();
        let solver = GeneralPoseSolver::<SixRChain>::new(&robot).expect("general 7R");
        let kin = robot.kinematics();
        for k in 0..5 {
            let theta: Vec<f64> = (0..N)
                .map(|j| 3.0 * (1.3 * k as f64 + 0.7 * j as f64).sin())
                .collect();
            let t = kin.forward(&theta);
            let beta = t.translation.y.atan2(t.translation.x);
            let back = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -beta);
            let (rot, p) = (back * t.rotation, back * t.translation.vector);
            let pre = solver.at(p.x, p.z, &rot);
            assert!(pre.reachable());
            for v in &pre.graph().vertices {
                let f = kin.forward(&v[..N]);
                assert!((f.translation.vector - p).norm() < 1e-7, "position");
                assert!(f.rotation.angle_to(&rot) < 1e-7, "orientation");
            }
            // The generating configuration lies in every projection.
            for (i, &q) in theta.iter().enumerate() {
                let q = if i == 0 { q - beta } else { q };
                let p = pre.refined_projection(i);
                let inside = p.contains(q)
                    || p.arcs()
                        .iter()
                        .any(|a| circ_dist(a.start(), q).min(circ_dist(a.end(), q)) < 0.01);
                assert!(inside, "joint {}: {q} outside {p:?}", i + 1);
            }
        }
    }
}
