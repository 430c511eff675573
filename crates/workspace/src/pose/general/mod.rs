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
//! is that of the full graph (`tests/pose/shortcuts.rs`). Where the graph was
//! wrong (a row that lost a 6R solution, fixed in [`SixRChain::solve`] on
//! 2026-12-22: the graph then covered an angle that no configuration
//! reaches; docs/validation.md), the interior held-joint probes proved the C2
//! failure the graph did not show; `S_F` of `examples/arm7-general.toml` at
//! `N_o = 20` moved from 16.268533 to 16.261499 with them:
//!
//! - a pose the [`JointOriginBound`] excludes is unreachable (no solve; the
//!   same bound runs inside every row's [`SixRChain::solve`]);
//! - reachability asks the rows coarse to fine (every 64th, 32nd, ...) and stops at
//!   the first with a configuration;
//! - C2 fails for joint `i` when the 6R chain with joint `i` held at an angle
//!   of `A_i` (1e-3 rad inside each end and the middle, [`HELD_PROBE_OFFSET`],
//!   then interior angles at most 0.25 rad apart; chains built once per
//!   robot) has no solution,
//!   or, for the swept joint, when a row inside its limit is empty
//!   ([`TaskPreimage::misses_a_limit`]).
//!
//! Only the poses left (3.9% at grid 0.04 on `examples/arm7-general.toml`)
//! solve every row and build the graph.
//!
//! What is not covered: a whole manifold between two rows (narrower than a
//! row step in the swept joint) is not seen, as in [`crate::spatial`].
//!
//! # Files
//!
//! - `solver.rs`: the choice of the swept joint, the rows' 6R chains, the
//!   held-joint probes and the Newton correction onto the pre-image;
//! - `graph.rs`: linking the roots of consecutive rows into curves and the
//!   self-motion manifolds;
//! - `extremes.rs`: extremes refined on the curve;
//! - `sampled.rs`: the route for 8-joint arms, an outer joint sampled over
//!   this one ([`SampledPoseSolver`]);
//! - `climb.rs`: the extremes of a joint on the two-dimensional pre-image of
//!   an 8-joint arm, between the outer joint's samples.
//!
//! This file holds the types they share and the conditions of
//! [`TaskPreimage`], the early decisions first.

mod climb;
mod extremes;
mod graph;
mod sampled;
mod solver;

pub use crate::probes::HELD_PROBE_OFFSET;
pub use sampled::{SampledPosePreimage, SampledPoseSolver, SAMPLED_JOINTS};

use super::{C1_WINDOW_MARGIN, WRIST_REFINE_GAP};
use crate::arc::{Arc, ArcSet};
use crate::conditions::{fills_c1, limit_margin, TaskPreimage};
use crate::curve::{covered_by_refining, insert_windows, local_extremes, nearly_covered, Joints};
use ftw_kinematics::{JointOriginBound, SixRChain};
use graph::Graph;
use nalgebra::Isometry3;
use std::cell::{Cell, OnceCell};
use std::sync::OnceLock;

/// Joints of the arms of the general route (DOR = 1 for a 6D task).
pub const GENERAL_JOINTS: usize = 7;
pub(super) const N: usize = GENERAL_JOINTS;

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

/// The row solver of the general route: every real solution of a 6R chain
/// `T(theta) = L_0 Rz(theta_1) L_1 ... Rz(theta_6) L_6`. The only dependency of
/// this module on the 6R inverse kinematics; [`SixRChain`] implements it.
pub trait RowSolver: Sized + Send + Sync {
    /// The pose-independent precomputation of a chain, `None` when the chain
    /// is degenerate (no finite set of solutions for a generic pose).
    fn build(links: [Isometry3<f64>; 7]) -> Option<Self>;
    /// Every real solution for `target` (verified), angles in `(-pi, pi]`.
    fn solve(&self, target: &Isometry3<f64>) -> Vec<[f64; 6]>;
    /// Whether `target` has a solution (`!solve(target).is_empty()`, which an
    /// implementation may decide at its first solution).
    fn has_solution(&self, target: &Isometry3<f64>) -> bool {
        !self.solve(target).is_empty()
    }
}

impl RowSolver for SixRChain {
    fn build(links: [Isometry3<f64>; 7]) -> Option<Self> {
        SixRChain::new(links).ok()
    }

    fn solve(&self, target: &Isometry3<f64>) -> Vec<[f64; 6]> {
        SixRChain::solve(self, target)
    }

    fn has_solution(&self, target: &Isometry3<f64>) -> bool {
        SixRChain::has_solution(self, target)
    }
}

/// The row solver the general route uses: the general 6R elimination
/// ([`SixRChain`]) where it accepts the chain, else, for a chain with three
/// axes through one point (a spherical shoulder or wrist left in the row,
/// where the elimination degenerates), the closed form of
/// [`crate::finite::SphericalSixR`]. An arm the elimination accepts gets the
/// same bits as with [`SixRChain`] alone.
#[derive(Debug, Clone)]
pub enum SixRRow {
    /// The general elimination.
    General(Box<SixRChain>),
    /// Three axes through a point, in closed form.
    Spherical(Box<crate::finite::SphericalSixR>),
}

impl RowSolver for SixRRow {
    fn build(links: [Isometry3<f64>; 7]) -> Option<Self> {
        match SixRChain::new(links) {
            Ok(c) => Some(SixRRow::General(Box::new(c))),
            Err(_) => {
                // The chain's scale for the closed form's verification
                // tolerance: the summed link offsets, a bound on its reach
                // (the finite route passes the arm's reach).
                let scale = links
                    .iter()
                    .map(|l| l.translation.vector.norm())
                    .sum::<f64>()
                    .max(1e-9);
                crate::finite::SphericalSixR::new(links, scale)
                    .map(|s| SixRRow::Spherical(Box::new(s)))
            }
        }
    }

    fn solve(&self, target: &Isometry3<f64>) -> Vec<[f64; 6]> {
        match self {
            SixRRow::General(c) => c.solve(target),
            SixRRow::Spherical(s) => s
                .solve(target)
                .into_iter()
                .map(|t| t.map(crate::arc::wrap_signed))
                .collect(),
        }
    }

    fn has_solution(&self, target: &Isometry3<f64>) -> bool {
        match self {
            SixRRow::General(c) => c.has_solution(target),
            SixRRow::Spherical(s) => !s.solve(target).is_empty(),
        }
    }
}

/// The cell-independent solver of a 7R spatial-pose arm of any geometry.
#[derive(Debug, Clone)]
pub struct GeneralPoseSolver<C = SixRRow> {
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
    /// joints with `joint` held at `angle` inside its limit ([`held_probes`](crate::probes::held_probes)).
    held: Vec<(usize, f64, C)>,
    /// A necessary condition of reachability, checked before any row.
    reach_bound: JointOriginBound,
    /// The rows in the order a pose asks them while only reachability and
    /// the swept joint's condition C2 are in question ([`probe_order`](crate::probes::probe_order)).
    probe_order: Vec<usize>,
    /// Chains of the bisection rows, built on first use and shared by every
    /// pose: slot `s` holds the row at `q0 + 2 pi s / (rows_per_turn
    /// 2^max(TURNING_DEPTH, SPREAD_DEPTH))` (building a chain costs about ten
    /// solves). Boxed: a chain is about 4.5 kB and most slots stay empty, and
    /// the 8-joint route holds dozens of these solvers.
    bisection_rows: Vec<OnceLock<Option<Box<C>>>>,
}

/// The pre-image `f^-1(x)` of one spatial pose of a general 7R arm (ray frame).
#[derive(Debug)]
pub struct GeneralPosePreimage<'a, C = SixRRow> {
    solver: &'a GeneralPoseSolver<C>,
    target: Isometry3<f64>,
    /// The configurations of each precomputed row, solved on first use.
    solved: Vec<OnceCell<Vec<Joints>>>,
    graph: OnceCell<Graph>,
    /// 6R rows built and solved for this point beyond the precomputed ones.
    extra_rows: Cell<usize>,
}

impl<C: RowSolver> TaskPreimage for GeneralPosePreimage<'_, C> {
    /// Some precomputed row has a configuration (the graph's vertices are not
    /// empty exactly then), asked coarse to fine ([`probe_order`](crate::probes::probe_order)).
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
            prone(*i) && limits[*i].margin(*q) >= 0.0 && !chain.has_solution(&self.target)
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
        let needs = joint == 0 || nearly_covered(&coarse, limit, WRIST_REFINE_GAP);
        if !needs {
            return coarse;
        }
        let mut p = coarse;
        for e in self.refined_extremes_by(&|q: &Joints| q[joint], None, false, false) {
            p.insert(e.arc);
        }
        p
    }

    /// [`Self::projection`]'s answer with fewer extremes refined
    /// ([`covered_by_refining`]): those nearest the uncovered part of the
    /// limit first, until it is covered.
    fn covers(&self, joint: usize, limit: Arc) -> bool {
        if joint == 0 || joint == self.solver.swept {
            return self.projection(joint).contains_arc(limit);
        }
        let coarse = self.joint_arcs(joint, None);
        if coarse.contains_arc(limit) {
            return true;
        }
        if !nearly_covered(&coarse, self.solver.limits[joint], WRIST_REFINE_GAP) {
            return false;
        }
        let value = |q: &Joints| q[joint];
        let g = self.graph();
        let candidates = local_extremes(
            &g.vertices,
            &g.edges,
            self.solver.swept,
            &value,
            None,
            false,
        )
        .map(|e| (e.yv, None, e))
        .collect();
        covered_by_refining(coarse, limit, candidates, |e| {
            self.refine(e, &value, None, false).map(|r| r.arc)
        })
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

impl<C: RowSolver> GeneralPosePreimage<'_, C> {
    /// `T` of [`TaskPreimage::base_angles_within_limits`]; with `a1`, the
    /// graph's `T` where `a1 - T` is already the full circle
    /// ([`TaskPreimage::base_angles_for_c1`]).
    fn base_angles(&self, need_range: bool, a1: Option<Arc>) -> ArcSet {
        let margin = |theta: &Joints| limit_margin(theta, &self.solver.limits);
        let mut t = self.joint_arcs(0, Some(&margin));
        if !need_range && !t.is_empty() {
            return ArcSet::full();
        }
        if fills_c1(&t, a1) {
            return t;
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
        let windows = self.refined_extremes_by(&lifted, None, true, true);
        insert_windows(&mut t, windows, &lifted, &|p: &Joints| p[0]);
        t
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_arms::general_arm as arm;
    use super::*;
    use crate::curve::circ_dist;
    use nalgebra::{UnitQuaternion, Vector3};

    /// `covers` refines the extremes nearest the uncovered part first and
    /// stops once covered: its answer must be the full projection's, also
    /// where the coarse projection nearly covers the limit (the lazy path),
    /// there also for the arcs of the refined projection just inside and
    /// just beyond their ends. `base_angles_for_c1` may leave the base
    /// angles unrefined: `A_1 - T` must be the refined one's.
    #[test]
    fn covers_and_c1_give_the_answers_of_the_refined_projections() {
        use super::super::test_arms::{
            check_c1, check_covers, general_arm_with, limits_deg, poses_inside, CoversTally,
        };
        // examples/arm7-general.toml's limits.
        let limits = limits_deg(&[
            (-146.0, 146.0),
            (-234.0, 10.0),
            (-115.0, 132.0),
            (-101.0, 118.0),
            (-150.0, 150.0),
            (-100.0, 100.0),
            (-170.0, 170.0),
        ]);
        let robot = general_arm_with(limits.clone());
        let solver = GeneralPoseSolver::<SixRChain>::new(&robot).expect("general 7R");
        let mut tally = CoversTally::default();
        for (r, z, rot) in poses_inside(&robot, 40) {
            let pre = solver.at(r, z, &rot);
            for (joint, &limit) in limits.iter().enumerate().skip(1) {
                if joint == solver.swept {
                    continue;
                }
                check_covers(
                    |q| pre.covers(joint, q),
                    &pre.joint_arcs(joint, None),
                    &pre.projection(joint),
                    limit,
                    &mut tally,
                    &format!("pose ({r}, {z}), joint {}", joint + 1),
                );
            }
        }
        assert!(tally.lazy >= 5, "{tally:?}");
        // C1 through `base_angles_for_c1`: the same `A_1 - T` as the refined `T`.
        let (mut cheaper, mut asked) = (0, 0);
        for (r, z, rot) in poses_inside(&robot, 40) {
            let pre = solver.at(r, z, &rot);
            let (t, t_c1) = (
                pre.base_angles_within_limits(true),
                pre.base_angles_for_c1(limits[0]),
            );
            asked += 1;
            cheaper += usize::from(check_c1(&t, &t_c1, limits[0], &format!("pose ({r}, {z})")));
        }
        assert!(
            cheaper >= 5 && cheaper < asked,
            "{cheaper} of {asked} cheaper"
        );
        assert!(tally.by_refined >= 5, "{tally:?}");
        assert!(tally.answers[0] > 0 && tally.answers[1] > 0, "{tally:?}");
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
