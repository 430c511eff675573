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
//!
//! # Files: the steps of the method
//!
//! - `solver.rs`: the choice of the swept joints and the precomputed rows
//!   ([`SpatialSolver::new`]);
//! - `rows.rs`: one row, the 3R sub-problem solved for all its roots;
//! - `early.rs`: what is decided before the graph: reachability from the
//!   rows coarse to fine, and C2 failures proved by a single row (an empty
//!   row inside the swept joint's limit, a held-joint probe);
//! - `graph.rs`: linking the roots of consecutive rows into curves (turning
//!   points, folds) and the self-motion manifolds;
//! - `extremes.rs`: the projections, with extremes refined on the curve;
//! - `held.rs`: C1 where a solved joint is held by a zero-width limit
//!   (`DOR = 1`);
//! - `patch.rs`: a feasible patch of C1 next to a fold, by steps in joint
//!   space (`DOR >= 2`);
//! - `newton.rs`: Newton's method onto the pre-image, for those two;
//! - `climb.rs`: the `DOR >= 2` climbs on the pre-image surface.
//!
//! This file holds what they share: the solver and pre-image types, the
//! constants of the sampling, and the conditions of [`TaskPreimage`].

mod climb;
mod cross;
mod early;
mod extremes;
mod graph;
mod held;
mod newton;
mod patch;
mod rows;
mod solver;

pub use crate::curve::{Joints, MAX_JOINTS};
pub use graph::SelfMotionManifold;
pub use rows::{Configuration, Row};
pub(crate) use solver::outer_samples_of;

use crate::arc::{Arc, ArcSet};
use crate::conditions::{fills_c1, limit_margin, TaskPreimage};
use crate::curve::{insert_windows, nearly_covered};
use graph::PreimageGraph;
use nalgebra::Isometry3;
use std::cell::{Cell, OnceCell, RefCell};
use thiserror::Error;

/// Rows per full turn of the swept joint.
pub const ROWS_PER_TURN: usize = 48;
/// Samples per full turn of each further swept joint (`DOR >= 2`). With the
/// climbs between samples, 30 gives S5's S_F within 0.5% of its value at 72
/// (and 500/500 on the DOR-2 brute-force membership test).
pub const OUTER_ROWS_PER_TURN: usize = 30;
/// A limit arc whose uncovered part by the graph's projection is narrower
/// than this (radians) makes the projection's extremes be refined
/// (`DOR = 1`).
const REFINE_GAP: f64 = 0.2;
/// [`REFINE_GAP`] for `DOR >= 2`, whose projections are unions over slices
/// [`OUTER_ROWS_PER_TURN`] apart in the outer joints (0.21 rad): between two
/// slices a joint can reach farther than that, and the climbs at the gap's
/// edges that close it ran only below 0.2 (fuzz54: a gap of 0.29 rad of
/// `P_5` between slices, which the climbs close).
const OUTER_REFINE_GAP: f64 = 0.4;
/// Margin (radians) below 0 within which an infeasible vertex may sit next to
/// a feasible window of condition C1 that the rows (or, for `DOR >= 2`, the
/// samples of the outer joints) step over.
const C1_WINDOW_MARGIN: f64 = 0.1;
/// Roots of neighbouring rows farther apart than this (radians) are split.
pub(super) const MAX_ROOT_MOVE: f64 = 0.5;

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
    /// The exactly swept joint's angle at row 0: the held angle of a
    /// zero-width limit (one row holds it exactly, as condition C1 needs),
    /// else 0 ([`SpatialSolver::row_angle`]).
    q0: f64,
    /// Precomputed rows: for every outer sample, `rows_per_turn` rows.
    rows: Vec<Vec<Row>>,
    /// The outer samples (tensor grid), one assignment per row set.
    outer_values: Vec<Vec<f64>>,
    /// The rows `0..rows_per_turn` coarse to fine, the order in which a
    /// point asks them before its graph is built ([`early`]).
    probe_order: Vec<usize>,
    /// Held-joint probes (`DOR = 1` only), by joint: proofs that C2 fails
    /// asked before the graph ([`early`]).
    held: Vec<HeldRow>,
    /// Whether pre-images link their rows across the outer samples too
    /// ([`cross`]): `DOR >= 2` with an exactly swept joint that leaves some
    /// solved joint (nearly) still along the rows.
    cross_link: bool,
}

/// A held-joint probe of a `DOR = 1` solver: joint `joint` held at one angle
/// of its limit, the 3R row of the solver that sweeps that joint.
#[derive(Debug, Clone)]
struct HeldRow {
    joint: usize,
    row: Row,
    solver: SpatialSolver,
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

/// The pre-image `f^-1(x)` of a spatial positioning point (ray frame).
#[derive(Debug)]
pub struct SpatialPreimage<'a> {
    solver: &'a SpatialSolver,
    r: f64,
    z: f64,
    graph: OnceCell<PreimageGraph>,
    /// The graph's pieces across outer samples ([`cross`]).
    cross: OnceCell<Box<cross::CrossPieces>>,
    /// Rows built for this point beyond the precomputed ones (cost reports).
    extra_rows: Cell<usize>,
    /// Precomputed rows solved before the graph (index `outer * m + t`),
    /// kept for the graph ([`early`]).
    solved: RefCell<Vec<Option<Vec<rows::Configuration>>>>,
    /// Precomputed rows solved before the graph.
    early_rows: Cell<usize>,
    /// Held-joint probes solved.
    held_rows: Cell<usize>,
    /// Reachability, once decided without the graph.
    reachable: Cell<Option<bool>>,
}

impl TaskPreimage for SpatialPreimage<'_> {
    fn reachable(&self) -> bool {
        self.reachable_early()
    }

    fn misses_a_limit(&self, limits: &[Arc], failure_prone: &[usize]) -> bool {
        limits == self.solver.limits.as_slice() && self.misses_own_limit(failure_prone)
    }

    fn projection(&self, joint: usize) -> ArcSet {
        if let Some(d) = self.solver.outer.iter().position(|&j| j == joint) {
            // The pieces across outer samples are paths on the pre-image
            // between two values of the outer joint: every value between is
            // attained ([`cross`]).
            let p = self.outer_projection(d);
            if !self.solver.cross_link {
                return p;
            }
            return p.union(&self.arcs_of(joint, None));
        }
        let coarse = self.arcs_of(joint, None);
        // The graph gives an inner bound. Refine the extremes where that can
        // change a decision: for joint 1 always (its arcs enter B), for the
        // others when the limits are not yet covered but nearly are.
        let limit = self.solver.limits[joint];
        let gap = if self.solver.outer.is_empty() {
            REFINE_GAP
        } else {
            OUTER_REFINE_GAP
        };
        let needs = joint == 0 || nearly_covered(&coarse, limit, gap);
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
        self.base_angles(need_range, None)
    }

    /// `T`, without the `DOR = 1` window searches where the rest of `T`
    /// already makes `A_1 - T` the full circle ([`fills_c1`]).
    fn base_angles_for_c1(&self, a1: Arc) -> ArcSet {
        self.base_angles(!a1.is_full(), Some(a1))
    }
}

impl SpatialPreimage<'_> {
    /// Row `row` solved for this point, counted as a row built on the fly.
    pub(super) fn solve_counted(&self, row: &Row) -> Vec<rows::Configuration> {
        self.extra_rows.set(self.extra_rows.get() + 1);
        self.solver.solve_row(row, self.r, self.z)
    }

    /// The row with the outer swept joints at `outer_vals` and the exactly
    /// swept joint at `q`, built and solved for this point (counted).
    pub(super) fn solve_row_at(&self, outer_vals: &[f64], q: f64) -> Vec<rows::Configuration> {
        self.solve_counted(&self.solver.row(outer_vals, q))
    }

    /// [`TaskPreimage::base_angles_within_limits`]; with the base limit
    /// `a1` given, a subset of it that [`TaskPreimage::base_angles_for_c1`]
    /// may return.
    fn base_angles(&self, need_range: bool, a1: Option<Arc>) -> ArcSet {
        let margin = |theta: &Joints| limit_margin(theta, &self.solver.limits);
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
        } else if !fills_c1(&t, a1) {
            // A solved joint held by a zero-width limit meets its margin 0
            // at isolated points of the curve only ([`held`]).
            self.insert_held_crossings(&mut t);
            // A feasible stretch between two infeasible vertices: where the
            // margin has a local maximum just below 0 on the graph, its
            // maximum on the curve is located (golden-section search in the
            // swept joint, exact points); a non-negative one adds the base
            // angles of its window. (`DOR >= 2` climbs to such patches.)
            let lifted = |p: &Joints| margin(p).clamp(-C1_WINDOW_MARGIN, 0.0);
            let windows = self.refined_extremes_by(&lifted, None, true, true, true);
            insert_windows(&mut t, windows, &lifted, &|p: &Joints| p[0]);
        }
        t
    }
}
