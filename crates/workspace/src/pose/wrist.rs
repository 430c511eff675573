//! The spherical-wrist route: the exact split of the 6D pre-image into the
//! wrist centre's positioning problem and a two-solution wrist (module notes
//! of [`crate::pose`]).
//!
//! The positioning arm ahead of the wrist is solved by [`SpatialSolver`];
//! each of its vertices carries two configurations of the full arm, one per
//! wrist branch ([`wrist_angles`]), and each of its curve pieces two pieces.
//! The positioning joints' projections are the positioning arm's, shifted;
//! the wrist joints' and the base angles of C1 are read off the doubled
//! graph, with extremes refined on the positioning arm's curves by
//! golden-section search (the wrist angles are sharp near the singularity).

use super::{
    PoseError, C1_WINDOW_MARGIN, MAX_POSE_JOINTS, MIN_JOINTS, POSE_ROWS_PER_TURN, WRIST_REFINE_GAP,
};
use crate::arc::{Arc, ArcSet};
use crate::conditions::{fills_c1, limit_margin, TaskPreimage};
use crate::curve::{
    covered_by_refining, insert_windows, joint_arcs, joint_arcs_cut, nearly_covered, piece_arc,
    Joints, LocalExtreme,
};
use crate::robot::Robot;
use crate::spatial::{PointCost, SpatialError, SpatialPreimage, SpatialSolver};
use ftw_kinematics::{DhJoint, DhRobot, TaskKind};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use std::cell::OnceCell;
use std::f64::consts::PI;

/// Tolerance (metres, radians) of the spherical-wrist conditions.
pub const WRIST_TOL: f64 = 1e-9;

/// One solution of the orthogonal spherical wrist
/// `Q = Rz(t5) Rx(alpha5) Rz(t6) Rx(alpha6) Rz(t7)` with `sin alpha5 = s5`,
/// `sin alpha6 = s6` (each `+-1`), on the branch `sigma = sign(sin t6)`:
/// the third column of `Q` is `(cos t5 s6 sin t6, sin t5 s6 sin t6,
/// -s5 s6 cos t6)` and its third row `(s5 sin t6 cos t7, -s5 sin t6 sin t7, .)`,
/// so `cos t6 = -s5 s6 Q_22`, `t6 = sigma acos(.)`,
/// `t5 = atan2(sigma s6 Q_12, sigma s6 Q_02)`, `t7 = atan2(-sigma s5 Q_21,
/// sigma s5 Q_20)`.
pub fn wrist_angles(q: &Matrix3<f64>, s5: f64, s6: f64, sigma: f64) -> [f64; 3] {
    wrist_angles_from(q, s5, s6, sigma, wrist_acos(q, s5, s6))
}

/// [`wrist_angles`] on both branches, `sigma = 1` first: the same angles to
/// the bit, with the one `acos` they share (`t6 = sigma acos(c)`).
pub fn wrist_angles_on_both_branches(q: &Matrix3<f64>, s5: f64, s6: f64) -> [[f64; 3]; 2] {
    let a6 = wrist_acos(q, s5, s6);
    [1.0, -1.0].map(|sigma| wrist_angles_from(q, s5, s6, sigma, a6))
}

/// `acos(cos t6)`, `cos t6 = -s5 s6 Q_22` ([`wrist_angles`]).
fn wrist_acos(q: &Matrix3<f64>, s5: f64, s6: f64) -> f64 {
    (-s5 * s6 * q[(2, 2)]).clamp(-1.0, 1.0).acos()
}

/// [`wrist_angles`] with `a6 = acos(cos t6)` given.
fn wrist_angles_from(q: &Matrix3<f64>, s5: f64, s6: f64, sigma: f64, a6: f64) -> [f64; 3] {
    let k5 = sigma * s6;
    let t5 = (k5 * q[(1, 2)]).atan2(k5 * q[(0, 2)]);
    let k7 = sigma * s5;
    let t7 = (-k7 * q[(2, 1)]).atan2(k7 * q[(2, 0)]);
    [t5, sigma * a6, t7]
}

/// The cell-independent solver of the spherical-wrist route.
#[derive(Debug, Clone)]
pub struct WristSolver {
    position: SpatialSolver,
    rows: Vec<DhJoint>,
    /// Artificial limits of the full arm.
    limits: Vec<Arc>,
    /// Index (0-based) of the first wrist joint, `n - 3`.
    w: usize,
    /// Angle offset of the last positioning joint: `theta' = theta + psi`.
    psi: f64,
    /// Tool offset in frame `n`: `c = p - R tool`.
    tool: Vector3<f64>,
    /// `Rx(-alpha_n)`.
    rx_last_inv: Matrix3<f64>,
    /// Signs of `sin alpha_w` and `sin alpha_{w+1}`.
    s5: f64,
    s6: f64,
    /// `(sin alpha_j, cos alpha_j)` of the positioning rows `j < w`.
    alpha_sc: Vec<(f64, f64)>,
}

/// `Rz(theta) Rx(alpha)`, the rotation of one DH row.
#[cfg(test)]
fn row_rotation(theta: f64, alpha: f64) -> Matrix3<f64> {
    row_rotation_sc(theta, alpha.sin_cos())
}

/// `Rz(theta) Rx(alpha)` with `(sin alpha, cos alpha)` given (a row's
/// constant, computed once per robot).
fn row_rotation_sc(theta: f64, (sa, ca): (f64, f64)) -> Matrix3<f64> {
    let (st, ct) = theta.sin_cos();
    Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca)
}

impl WristSolver {
    /// The solver for a spatial-pose robot, or why its kinematics are outside
    /// the class this estimator handles (module notes).
    pub fn new(robot: &Robot) -> Result<WristSolver, PoseError> {
        let n = robot.dof();
        if !(MIN_JOINTS..=MAX_POSE_JOINTS).contains(&n) {
            return Err(PoseError::JointCount(n));
        }
        let rows = robot.kinematics().joints().to_vec();
        let w = n - 3;
        let bad = |joint: usize, field: &'static str, value: f64| PoseError::NotSphericalWrist {
            joint: joint + 1,
            field,
            value,
            w: w + 1,
            w1: w + 2,
        };
        for (joint, field, value) in [
            (w, "l", rows[w].l),
            (w + 1, "l", rows[w + 1].l),
            (w + 1, "d", rows[w + 1].d),
        ] {
            if value.abs() > WRIST_TOL {
                return Err(bad(joint, field, value));
            }
        }
        for joint in [w, w + 1] {
            if (rows[joint].alpha.sin().abs() - 1.0).abs() > WRIST_TOL {
                return Err(bad(joint, "alpha", rows[joint].alpha.to_degrees()));
            }
        }
        // The positioning arm: rows 0..w, the last carrying the wrist offset d_w.
        let last = rows[w - 1];
        let dw = rows[w].d;
        let (sa, ca) = last.alpha.sin_cos();
        let psi = (-sa * dw).atan2(last.l);
        let mut pos_rows: Vec<DhJoint> = rows[..w].to_vec();
        pos_rows[w - 1] = DhJoint {
            alpha: last.alpha,
            l: last.l.hypot(sa * dw),
            d: last.d + ca * dw,
        };
        let mut limits: Vec<Arc> = robot.limits()[..w].to_vec();
        let a = limits[w - 1];
        if !a.is_full() {
            limits[w - 1] = Arc::from_start_width(a.start() + psi, a.width());
        }
        let pos_robot = Robot::new(
            DhRobot::new(pos_rows),
            TaskKind::SpatialPosition,
            limits,
            Robot::all_joints(w),
        )
        .map_err(|_| PoseError::Position(SpatialError::Degenerate))?;
        let position = SpatialSolver::new(&pos_robot)
            .map_err(PoseError::Position)?
            .with_rows_per_turn(POSE_ROWS_PER_TURN);
        let tail = rows[n - 1];
        let (st, ct) = tail.alpha.sin_cos();
        Ok(WristSolver {
            position,
            rows: rows.clone(),
            limits: robot.limits().to_vec(),
            w,
            psi,
            tool: Vector3::new(tail.l, tail.d * st, tail.d * ct),
            rx_last_inv: *Rotation3::from_axis_angle(&Vector3::x_axis(), -tail.alpha).matrix(),
            s5: rows[w].alpha.sin().signum(),
            s6: rows[w + 1].alpha.sin().signum(),
            alpha_sc: rows[..w].iter().map(|r| r.alpha.sin_cos()).collect(),
        })
    }

    /// Number of joints `n`.
    pub fn dof(&self) -> usize {
        self.rows.len()
    }

    /// The pre-image of the pose `(r, 0, z)` with orientation `rot` (ray frame).
    pub fn at(&self, r: f64, z: f64, rot: &UnitQuaternion<f64>) -> WristPreimage<'_> {
        let target = *rot.to_rotation_matrix().matrix();
        let c = Vector3::new(r, 0.0, z) - target * self.tool;
        let rc = c.x.hypot(c.y);
        let phi = c.y.atan2(c.x);
        WristPreimage {
            solver: self,
            position: self.position.at(rc, c.z),
            phi,
            target: target * self.rx_last_inv,
            graph: OnceCell::new(),
        }
    }

    /// The full configuration of a positioning configuration `p` (ray frame of
    /// the wrist centre, azimuth `phi`) on wrist branch `sigma`, for the
    /// orientation `target = R Rx(-alpha_n)`.
    fn configuration(&self, p: &Joints, phi: f64, target: &Matrix3<f64>, sigma: f64) -> Joints {
        let (theta, q) = self.wrist_frame(p, phi, target);
        self.on_branch(theta, &q, sigma)
    }

    /// The positioning joints of `p` in the full arm's angles (joint 1 turned
    /// by `phi`, the last by `-psi`) and the wrist's rotation `Q = R_{w-1}^T
    /// target`, `R_{w-1} = prod_{j < w} Rz(theta_j) Rx(alpha_j)`: the part of
    /// [`Self::configuration`] that both wrist branches share.
    fn wrist_frame(&self, p: &Joints, phi: f64, target: &Matrix3<f64>) -> (Joints, Matrix3<f64>) {
        let w = self.w;
        let mut theta = *p;
        theta[0] += phi;
        theta[w - 1] -= self.psi;
        let r_w = (0..w).fold(Matrix3::identity(), |m, j| {
            m * row_rotation_sc(theta[j], self.alpha_sc[j])
        });
        (theta, r_w.transpose() * target)
    }

    /// `theta` completed by the wrist angles of `q` on branch `sigma`.
    fn on_branch(&self, mut theta: Joints, q: &Matrix3<f64>, sigma: f64) -> Joints {
        let w = self.w;
        let t = wrist_angles(q, self.s5, self.s6, sigma);
        theta[w..w + 3].copy_from_slice(&t);
        theta
    }
}

/// The pre-image graph of one pose: both wrist branches over the positioning
/// arm's graph (vertex `v` of branch `b` is `b * nv + v`).
#[derive(Debug, Clone, Default)]
struct PoseGraph {
    vertices: Vec<Joints>,
    edges: Vec<(usize, usize)>,
    components: usize,
}

/// The pre-image `f^-1(x)` of one spatial pose on the spherical-wrist route
/// (ray frame).
#[derive(Debug)]
pub struct WristPreimage<'a> {
    solver: &'a WristSolver,
    position: SpatialPreimage<'a>,
    /// Azimuth of the wrist centre: `theta_1 = theta_1' + phi`.
    phi: f64,
    /// `R Rx(-alpha_n)`.
    target: Matrix3<f64>,
    graph: OnceCell<PoseGraph>,
}

impl WristPreimage<'_> {
    fn graph(&self) -> &PoseGraph {
        self.graph.get_or_init(|| {
            let s = self.solver;
            let parts = self.position.graph_parts();
            let (verts, edges, comps) = (parts.vertices, parts.edges, parts.components);
            let nv = verts.len();
            let mut g = PoseGraph {
                vertices: Vec::with_capacity(2 * nv),
                edges: Vec::with_capacity(2 * edges.len()),
                components: 2 * comps,
            };
            // Branch +1 first, then branch -1; the wrist frame once per vertex.
            g.vertices.resize(2 * nv, [0.0; crate::curve::MAX_JOINTS]);
            for (v, p) in verts.iter().enumerate() {
                let (theta, q) = s.wrist_frame(p, self.phi, &self.target);
                let w = s.w;
                for (b, t) in wrist_angles_on_both_branches(&q, s.s5, s.s6)
                    .into_iter()
                    .enumerate()
                {
                    let vertex = &mut g.vertices[b * nv + v];
                    *vertex = theta;
                    vertex[w..w + 3].copy_from_slice(&t);
                }
            }
            for b in 0..2 {
                g.edges
                    .extend(edges.iter().map(|&(x, y)| (b * nv + x, b * nv + y)));
            }
            g
        })
    }

    /// The self-motion manifolds as joint-space point sets (every vertex of
    /// the graph, grouped by manifold): the positioning arm's manifolds, each
    /// on both wrist branches.
    pub fn manifolds(&self) -> Vec<Vec<Joints>> {
        let g = self.graph();
        let parts = self.position.graph_parts();
        let (comp, comps) = (parts.component, parts.components);
        let nv = comp.len();
        let mut out = vec![Vec::new(); 2 * comps];
        for (v, cfg) in g.vertices.iter().enumerate() {
            let branch = v / nv.max(1);
            out[branch * comps + comp[v % nv.max(1)]].push(*cfg);
        }
        out
    }

    /// Number of self-motion manifolds.
    pub fn manifold_count(&self) -> usize {
        self.graph().components
    }

    /// Cost of this point: the positioning arm's rows, and the manifolds of
    /// the full arm.
    ///
    /// Counts what deciding the pose did, without building anything: the
    /// positioning arm's rows and graph (the pre-image graph's structure:
    /// both wrist branches share it), and the full arm's vertices and
    /// manifolds where the wrist angles of its vertices were computed.
    pub fn cost(&self) -> PointCost {
        let mut c = self.position.cost();
        let g = self.graph.get();
        c.vertices = g.map_or(0, |g| g.vertices.len());
        c.manifolds = g.map_or(0, |g| g.components);
        c
    }

    /// `P_i` of a wrist joint: the graph's curve pieces on both branches, with
    /// every local extremum of the wrist angle refined on the curve
    /// (golden-section search in the swept joint, exact points).
    fn wrist_projection(&self, joint: usize) -> ArcSet {
        let mut p = self.joint_arcs(joint, None);
        for b in 0..2 {
            for e in self.wrist_candidates(joint, b) {
                if let Some(arc) = self.refine_wrist(joint, b, &e) {
                    p.insert(arc);
                }
            }
        }
        p
    }

    /// The full configuration of the positioning graph's vertex `v` on wrist
    /// branch `b` (`0`: `sigma = 1`, `1`: `sigma = -1`), as the doubled graph
    /// holds it: bit for bit what [`WristSolver::configuration`] gives.
    fn vertex(&self, b: usize, v: usize) -> &Joints {
        let g = self.graph();
        &g.vertices[b * (g.vertices.len() / 2) + v]
    }

    /// The wrist angle `joint` at the point `q` of the positioning curve, on
    /// wrist branch `b`.
    fn wrist_angle(&self, joint: usize, b: usize, q: &Joints) -> f64 {
        let sigma = [1.0, -1.0][b];
        self.solver.configuration(q, self.phi, &self.target, sigma)[joint]
    }

    /// The value whose extremes are searched for wrist joint `joint` with
    /// angle `t`: the angle, for t6 its cosine (`t6 = sigma acos(c)` has a
    /// cusp where `c -> +-1`, the wrist singularity; the extremes are those
    /// of the smooth `c = cos t6`).
    fn searched(&self, joint: usize, t: f64) -> f64 {
        if joint == self.solver.w + 1 {
            t.cos()
        } else {
            t
        }
    }

    /// The vertices where the searched value of wrist joint `joint` has a
    /// local extremum on branch `b`, the values read off the doubled graph.
    fn wrist_candidates(&self, joint: usize, b: usize) -> impl Iterator<Item = LocalExtreme<'_>> {
        self.position.local_extremes_at(
            move |v| self.searched(joint, self.vertex(b, v)[joint]),
            None::<fn(usize) -> f64>,
            false,
        )
    }

    /// The candidate `e` of [`Self::wrist_candidates`] refined on the curve
    /// (golden-section search in the swept joint, exact points), as an arc
    /// of the wrist angle; `None` where the search did not move off the
    /// vertex.
    fn refine_wrist(&self, joint: usize, b: usize, e: &LocalExtreme<'_>) -> Option<Arc> {
        let value = |q: &Joints| self.searched(joint, self.wrist_angle(joint, b, q));
        let r = self.position.refine(e, &value, None, true, false)?;
        Some(if joint == self.solver.w + 1 {
            piece_arc(
                self.wrist_angle(joint, b, &r.vertex),
                self.wrist_angle(joint, b, &r.best),
            )
        } else {
            r.arc
        })
    }

    /// Whether `P_i` of a wrist joint contains `limit`: the answer of
    /// `self.projection(joint).contains_arc(limit)`, with the extremes
    /// refined one at a time, those nearest the part of `limit` still
    /// uncovered first, until the limit is covered ([`covered_by_refining`]).
    fn wrist_covers(&self, joint: usize, limit: Arc) -> bool {
        let p = self.joint_arcs(joint, None);
        if p.contains_arc(limit) {
            return true;
        }
        // Refined exactly where the projection refines (near its own limit).
        if !nearly_covered(&p, self.solver.limits[joint], WRIST_REFINE_GAP) {
            return false;
        }
        // t6 = sigma acos(c) lies in sigma [0, pi]: each branch's refined
        // arcs stay on its half of the circle (a branch whose half misses
        // the uncovered part, as the second one for arm7's limit inside
        // (0, pi), is not refined).
        let region = |b: usize| {
            (joint == self.solver.w + 1).then(|| match b {
                0 => Arc::new(0.0, PI),
                _ => Arc::new(-PI, 0.0),
            })
        };
        let candidates = (0..2)
            .flat_map(|b| {
                self.wrist_candidates(joint, b)
                    .map(move |e| (self.vertex(b, e.v)[joint], region(b), (b, e)))
            })
            .collect();
        covered_by_refining(p, limit, candidates, |(b, e)| {
            self.refine_wrist(joint, *b, e)
        })
    }

    /// `P_i` with every extreme refined on the curve (the projection of
    /// [`TaskPreimage::projection`] refines positioning joints only where a
    /// decision can depend on them); for comparisons with an oracle.
    pub fn refined_projection(&self, joint: usize) -> ArcSet {
        if joint < self.solver.w {
            self.in_arm_angles(joint, self.position.refined_projection(joint))
        } else {
            self.wrist_projection(joint)
        }
    }

    /// A positioning joint's projection `p` in the full arm's angles: joint 1
    /// shifted by the wrist centre's azimuth, the last positioning joint by
    /// the offset `psi`, the others as they are.
    fn in_arm_angles(&self, joint: usize, p: ArcSet) -> ArcSet {
        let w = self.solver.w;
        if joint == 0 {
            p.rotated(self.phi)
        } else if joint == w - 1 {
            p.rotated(-self.solver.psi)
        } else {
            p
        }
    }

    /// [`joint_arcs`] over both wrist branches of the graph.
    fn joint_arcs(&self, i: usize, margin: Option<&dyn Fn(&Joints) -> f64>) -> ArcSet {
        let g = self.graph();
        joint_arcs(&g.vertices, &g.edges, i, margin)
    }
}

impl TaskPreimage for WristPreimage<'_> {
    fn reachable(&self) -> bool {
        self.position.reachable()
    }

    /// The positioning arm's early proofs ([`crate::spatial`]: an empty row
    /// inside its swept joint's limit, a held-joint probe) for the
    /// failure-prone positioning joints: C2 fails for a joint `i < w` exactly
    /// as it does in the positioning arm, whose projection of joint `i` is
    /// the full arm's (shifted for the last positioning joint, as is its
    /// limit). Under the arm's own limits only (else not known).
    fn misses_a_limit(&self, limits: &[Arc], failure_prone: &[usize]) -> bool {
        // The positioning arm's proofs name only its own joints (`i < w`),
        // so the wrist joints in `failure_prone` are never asked there.
        limits == self.solver.limits.as_slice() && self.position.misses_own_limit(failure_prone)
    }

    /// Positioning joints: the positioning arm's projection (refined extremes),
    /// shifted by the wrist centre's azimuth (joint 1) or the offset `psi`
    /// (the last positioning joint). Wrist joints: the graph's curve pieces on
    /// both branches.
    fn projection(&self, joint: usize) -> ArcSet {
        if joint < self.solver.w {
            self.in_arm_angles(joint, self.position.projection(joint))
        } else {
            // The curve pieces are an inner bound; refine where that can
            // change C2: the limit is not covered, but nearly.
            let coarse = self.joint_arcs(joint, None);
            let limit = self.solver.limits[joint];
            let uncovered = limit.width() - coarse.intersection(&ArcSet::from_arc(limit)).measure();
            if coarse.contains_arc(limit) || uncovered >= WRIST_REFINE_GAP {
                coarse
            } else {
                self.wrist_projection(joint)
            }
        }
    }

    /// Positioning joints as [`TaskPreimage::projection`]; wrist joints by
    /// [`WristPreimage::wrist_covers`], the same answer with fewer extremes
    /// refined.
    fn covers(&self, joint: usize, limit: Arc) -> bool {
        if joint < self.solver.w {
            self.projection(joint).contains_arc(limit)
        } else {
            self.wrist_covers(joint, limit)
        }
    }

    fn base_angles_within_limits(&self, need_range: bool) -> ArcSet {
        self.base_angles(need_range, None)
    }

    /// The graph's `T` where it already makes `A_1 - T` the full circle:
    /// the refined extremes only add base angles.
    fn base_angles_for_c1(&self, a1: Arc) -> ArcSet {
        self.base_angles(!a1.is_full(), Some(a1))
    }
}

impl WristPreimage<'_> {
    /// `T` of [`TaskPreimage::base_angles_within_limits`]; with `a1`, the
    /// graph's `T` where `a1 - T` is already the full circle
    /// ([`TaskPreimage::base_angles_for_c1`]).
    fn base_angles(&self, need_range: bool, a1: Option<Arc>) -> ArcSet {
        let margin = |theta: &Joints| limit_margin(theta, &self.solver.limits);
        // Each vertex's margin once, for the pieces, the extremes and the
        // windows (vertex `v` of branch `b` at `b * nv + v`).
        let g = self.graph();
        let nv = g.vertices.len() / 2;
        let margins: Vec<f64> = g.vertices.iter().map(margin).collect();
        let s = self.solver;
        // A piece that crosses a limit counts up to an exact point on the
        // feasible side, located on the positioning arm's curve with the
        // wrist angles of its branch.
        let mut t = joint_arcs_cut(&g.vertices, &g.edges, 0, &margins, &mut |f, o| {
            let sigma = if f < nv { 1.0 } else { -1.0 };
            let full = |p: &Joints| s.configuration(p, self.phi, &self.target, sigma);
            self.position
                .limit_crossing(f % nv, o % nv, &|p: &Joints| margin(&full(p)))
                .map(|p| full(&p))
        });
        if !need_range && !t.is_empty() {
            return ArcSet::full();
        }
        if fills_c1(&t, a1) {
            return t;
        }
        // The extremes of theta_1 on the feasible pieces, refined on the curve;
        // the values and margins at the vertices from the doubled graph.
        let positions = self.position.graph_parts().vertices;
        for (b, sigma) in [1.0, -1.0].into_iter().enumerate() {
            let full = |p: &Joints| s.configuration(p, self.phi, &self.target, sigma);
            let value = |p: &Joints| p[0] + self.phi;
            let m = |p: &Joints| margin(&full(p));
            let extremes = self
                .position
                .local_extremes_at(
                    |v| positions[v][0] + self.phi,
                    Some(|v| margins[b * nv + v]),
                    false,
                )
                .filter_map(|e| self.position.refine(&e, &value, Some(&m), true, false));
            for e in extremes {
                t.insert(e.arc);
            }
            // A feasible stretch between two infeasible vertices: where the
            // margin has a local maximum just below 0 on the graph, its
            // maximum on the curve is located; a non-negative one adds its
            // base angle.
            // Clamped to [-C1_WINDOW_MARGIN, 0]: only near-feasible maxima count.
            let lift = |m: f64| m.clamp(-C1_WINDOW_MARGIN, 0.0);
            let lifted = |p: &Joints| lift(margin(&full(p)));
            let windows: Vec<_> = self
                .position
                .local_extremes_at(
                    |v| lift(margins[b * nv + v]),
                    None::<fn(usize) -> f64>,
                    true,
                )
                .filter_map(|e| self.position.refine(&e, &lifted, None, true, true))
                .collect();
            insert_windows(&mut t, windows, &lifted, &|p: &Joints| p[0] + self.phi);
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_arms::wrist_arm as arm;
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wrist_angles_reproduce_the_wrist_rotation_on_both_branches() {
        for (k, (s5, s6)) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)]
            .into_iter()
            .enumerate()
        {
            for t in 0..20 {
                let x = 0.37 * t as f64 + 0.1 * k as f64;
                let t5 = 2.9 * x.sin();
                let t6 = 0.1 + 2.9 * (0.5 + 0.5 * (1.7 * x).cos());
                let t7 = 3.0 * (2.3 * x).cos();
                let q = row_rotation(t5, s5 * PI / 2.0)
                    * row_rotation(t6, s6 * PI / 2.0)
                    * row_rotation(t7, 0.0);
                let both = wrist_angles_on_both_branches(&q, s5, s6);
                for (branch, sigma) in [1.0, -1.0].into_iter().enumerate() {
                    let [a, b, c] = wrist_angles(&q, s5, s6, sigma);
                    // The graph's pair of branches: the same angles to the bit.
                    assert_eq!(both[branch].map(f64::to_bits), [a, b, c].map(f64::to_bits));
                    let back = row_rotation(a, s5 * PI / 2.0)
                        * row_rotation(b, s6 * PI / 2.0)
                        * row_rotation(c, 0.0);
                    assert!((back - q).norm() < 1e-12, "sigma {sigma}: {back} vs {q}");
                    assert!(sigma * b.sin() >= 0.0);
                }
            }
        }
    }

    #[test]
    fn every_vertex_reaches_the_pose() {
        let robot = arm(vec![Arc::FULL; 7]);
        let solver = WristSolver::new(&robot).expect("spherical wrist");
        let kin = robot.kinematics();
        let mut found = 0;
        for k in 0..20 {
            let x = k as f64;
            let theta: Vec<f64> = (0..7)
                .map(|j| 3.0 * (1.3 * x + 0.7 * j as f64).sin())
                .collect();
            let t = kin.forward(&theta);
            // Into the ray frame of the end effector: rotate by -beta.
            let beta = t.translation.y.atan2(t.translation.x);
            let back = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -beta);
            let rot = back * t.rotation;
            let p = back * t.translation.vector;
            let pre = solver.at(p.x, p.z, &rot);
            assert!(pre.reachable(), "f(theta) is reachable");
            let g = pre.graph();
            assert_eq!(pre.manifold_count() % 2, 0);
            for v in &g.vertices {
                let f = kin.forward(&v[..7]);
                assert!((f.translation.vector - p).norm() < 1e-7, "position");
                assert!(f.rotation.angle_to(&rot) < 1e-7, "orientation");
            }
            found += g.vertices.len();
            // The generating configuration's base angle, shifted into the ray
            // frame, lies in the projection of joint 1.
            assert!(pre.projection(0).contains(theta[0] - beta));
        }
        assert!(found > 0);
    }

    /// `covers` refines the extremes nearest the uncovered part first and
    /// stops once covered: its answer must be the full projection's, also
    /// where the coarse projection nearly covers the limit (the lazy path).
    /// `base_angles_for_c1` may leave the base angles unrefined: `A_1 - T`
    /// must be the refined one's.
    #[test]
    fn covers_and_c1_give_the_answers_of_the_refined_projections() {
        use super::super::test_arms::{
            check_c1, check_covers, limits_deg, poses_inside, CoversTally,
        };
        // examples/arm7.toml's limits.
        let limits = limits_deg(&[
            (-146.0, 146.0),
            (-234.0, 10.0),
            (-115.0, 132.0),
            (-101.0, 118.0),
            (-150.0, 150.0),
            (30.0, 120.0),
            (-170.0, 170.0),
        ]);
        let robot = arm(limits.clone());
        let solver = WristSolver::new(&robot).expect("spherical wrist");
        let mut tally = CoversTally::default();
        for (r, z, rot) in poses_inside(&robot, 150) {
            for (joint, &limit) in limits.iter().enumerate().skip(4) {
                let pre = solver.at(r, z, &rot);
                check_covers(
                    |q| solver.at(r, z, &rot).covers(joint, q),
                    &pre.joint_arcs(joint, None),
                    &pre.projection(joint),
                    limit,
                    &mut tally,
                    &format!("pose ({r}, {z}), joint {}", joint + 1),
                );
            }
        }
        assert!(tally.lazy >= 20, "{tally:?}");
        assert!(tally.by_refined >= 20, "{tally:?}");
        assert!(tally.answers[0] > 0 && tally.answers[1] > 0, "{tally:?}");
        // C1 through `base_angles_for_c1`: the same `A_1 - T` as the refined `T`.
        let (mut cheaper, mut asked) = (0, 0);
        for (r, z, rot) in poses_inside(&robot, 150) {
            let t = solver.at(r, z, &rot).base_angles_within_limits(true);
            let t_c1 = solver.at(r, z, &rot).base_angles_for_c1(limits[0]);
            asked += 1;
            cheaper += usize::from(check_c1(&t, &t_c1, limits[0], &format!("pose ({r}, {z})")));
        }
        assert!(
            cheaper >= 20 && cheaper < asked,
            "{cheaper} of {asked} cheaper"
        );
    }

    #[test]
    fn eight_joint_vertices_reach_the_pose() {
        let mut rows = arm(vec![Arc::FULL; 7]).kinematics().joints().to_vec();
        rows.insert(
            2,
            DhJoint {
                alpha: 0.7,
                l: 0.3,
                d: 0.1,
            },
        );
        let robot = Robot::new(
            DhRobot::new(rows),
            TaskKind::SpatialPose,
            vec![Arc::FULL; 8],
            Robot::all_joints(8),
        )
        .expect("valid robot");
        let solver = WristSolver::new(&robot).expect("spherical wrist");
        let kin = robot.kinematics();
        let theta: Vec<f64> = (0..8).map(|j| 2.0 * (0.9 * j as f64 + 0.3).sin()).collect();
        let t = kin.forward(&theta);
        let beta = t.translation.y.atan2(t.translation.x);
        let back = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -beta);
        let (rot, p) = (back * t.rotation, back * t.translation.vector);
        let pre = solver.at(p.x, p.z, &rot);
        assert!(pre.reachable());
        let g = pre.graph();
        assert!(!g.vertices.is_empty());
        for v in &g.vertices {
            let f = kin.forward(&v[..8]);
            assert!((f.translation.vector - p).norm() < 1e-7, "position");
            assert!(f.rotation.angle_to(&rot) < 1e-7, "orientation");
        }
    }
}
