//! Setting up the solver of a spatial positioning robot: the choice of the
//! swept joints and the precomputed rows.
//!
//! Every `DOR`-subset of joints `2..n` is tried as the swept set; the two
//! joints left beside joint 1 are the solved pair `a < b` of the 3R rows.
//! The choice keeps the best conditioned sub-problem (`kappa` and `|w_xy|`
//! farthest from 0 over every row), since a degenerate row loses roots;
//! a zero-width limit on a solved joint all but rules a choice out, since a
//! joint held still before a failure must be swept, not solved (with `DOR =
//! 1` it may be solved where every sweep of it is posed a thousand times
//! worse: `held.rs` finds C1 there). Of the swept
//! joints the widest is swept exactly (rows at [`ROWS_PER_TURN`] per turn),
//! the others are sampled ([`OUTER_ROWS_PER_TURN`]).

use super::{
    HeldRow, Row, SpatialError, SpatialPreimage, SpatialSolver, MAX_JOINTS, OUTER_ROWS_PER_TURN,
    ROWS_PER_TURN,
};
use crate::arc::Arc;
use crate::curve::{fixed_configuration, steps_over};
use crate::probes::{held_probes, probe_order};
use crate::robot::Robot;
use nalgebra::{Isometry3, Matrix3, Vector3};
use std::cell::{Cell, OnceCell, RefCell};
use std::f64::consts::TAU;

impl SpatialSolver {
    /// The solver for a spatial positioning robot. The swept joints are chosen
    /// so that the 3R sub-problem is well posed (`kappa` and `|w_xy|` away
    /// from 0 on every row), preferring zero-width limits among the swept ones
    /// (a joint held still before a failure must be swept, not solved; with
    /// `DOR = 1` solved where sweeping it is posed a thousand times worse).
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
        let apart = axis_separation(robot);
        // Candidate swept sets: every DOR-subset of joints 1..n (0-based).
        let mut candidates: Vec<(f64, SpatialSolver)> = Vec::new();
        for swept in subsets(1, n, dor) {
            let solved: Vec<usize> = (1..n).filter(|j| !swept.contains(j)).collect();
            let (a, b) = (solved[0], solved[1]);
            // The exactly swept joint is the widest of those that move
            // every solved joint along the rows (see [`inner_quality`]);
            // the others are sampled.
            let quality: Vec<f64> = (0..n)
                .map(|j| {
                    if dor >= 2 && swept.contains(&j) {
                        inner_quality(robot, &apart, [0, a, b], j)
                    } else {
                        1.0
                    }
                })
                .collect();
            let mut order = swept.clone();
            order.sort_by(|&x, &y| {
                quality[x]
                    .total_cmp(&quality[y])
                    .then(width_key(limits[x]).cmp(&width_key(limits[y])))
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
                q0: held_angle(limits[inner]),
                rows: Vec::new(),
                outer_values: Vec::new(),
                probe_order: probe_order(ROWS_PER_TURN),
                held: Vec::new(),
                cross_link: quality[inner] < 1.0,
            };
            s.outer_values = s.outer_grid();
            s.rows = s.build_rows();
            // An exactly swept joint (nearly) coaxial with a neighbour only
            // shifts that neighbour along the rows: the other joints move
            // between the sampled rows alone, which loses the projections.
            // (With DOR = 1 there is no other joint to sweep.)
            let score = s.conditioning() * quality[inner] * solved_conditioning(robot, [0, a, b]);
            // A zero-width limit on a solved joint all but rules the choice
            // out: with DOR >= 2 nothing finds C1's configurations then; with
            // DOR = 1 the curve's crossings of the held angle do (`held.rs`),
            // so a choice whose rows are posed a thousand times better wins
            // (a near-coaxial pair among the joints the held one's sweep
            // would solve).
            let narrow_solved = solved.iter().any(|&j| limits[j].width() < 1e-9);
            let penalty = if dor == 1 { 1e-3 } else { 1e-6 };
            let score = if narrow_solved {
                score * penalty
            } else {
                score
            };
            candidates.push((score, s));
        }
        let mut best: Option<usize> = None;
        for (k, (score, _)) in candidates.iter().enumerate() {
            if best.is_none_or(|b| *score > candidates[b].0 * (1.0 + 1e-9)) {
                best = Some(k);
            }
        }
        match best {
            Some(k) if candidates[k].0 > 1e-9 => {
                let mut s = candidates.swap_remove(k).1;
                if dor == 1 {
                    s.held = s.held_rows(candidates.into_iter().map(|(_, c)| c));
                }
                Ok(s)
            }
            _ => Err(SpatialError::Degenerate),
        }
    }

    /// The solver of the 3R positioning chain `p = Rz(theta_1) C_0
    /// Rz(theta_2) C_1 Rz(theta_3) w`, `w` the origin of `C_2` (a 3-joint
    /// arm without redundancy, whose `C_i` are its DH rows, or the position
    /// part of a 6R chain with three axes through a point,
    /// [`crate::finite`]): nothing swept, one row
    /// ([`Self::non_redundant_solutions`]); [`SpatialError::Degenerate`]
    /// when that row is not well posed. `reach` bounds `|p|` and scales the
    /// verification of every configuration.
    pub(crate) fn non_redundant(
        consts: [Isometry3<f64>; 3],
        reach: f64,
    ) -> Result<SpatialSolver, SpatialError> {
        let mut s = SpatialSolver {
            consts: consts.to_vec(),
            limits: vec![Arc::FULL; 3],
            reach,
            a: 1,
            b: 2,
            // No joint is swept: the row's chains never read joint 1's
            // entry, and the configuration's `theta_1` is solved.
            inner: 0,
            outer: Vec::new(),
            rows_per_turn: 1,
            q0: 0.0,
            rows: Vec::new(),
            outer_values: vec![Vec::new()],
            probe_order: vec![0],
            held: Vec::new(),
            cross_link: false,
        };
        s.rows = vec![vec![s.row(&[], 0.0)]];
        if s.conditioning() > 1e-9 {
            Ok(s)
        } else {
            Err(SpatialError::Degenerate)
        }
    }

    /// Every configuration `(theta_1, theta_2, theta_3)` of a
    /// [`Self::non_redundant`] chain reaching `p` (any frame: `theta_1`
    /// turns the ray-frame solutions to `p`'s azimuth).
    pub(crate) fn non_redundant_solutions(&self, p: &Vector3<f64>) -> Vec<[f64; 3]> {
        let (r, z, beta) = (p.x.hypot(p.y), p.z, p.y.atan2(p.x));
        self.solve_row(&self.rows[0][0], r, z)
            .into_iter()
            .map(|c| [c.theta[0] + beta, c.theta[1], c.theta[2]])
            .collect()
    }

    /// The held-joint probes of a `DOR = 1` solver: for every joint `i >= 2`
    /// but the swept one, the row of the solver that sweeps `i` (one of the
    /// other candidates) at each angle of [`dense_held_probes`]`(A_i)`, as
    /// far apart as the swept joint's rows. A probe row is kept where it is
    /// posed at least as well as [`PROBE_CONDITIONING`] or as the worst of
    /// this solver's own rows; a worse one would not be a proof (a root lost
    /// to a nearly degenerate row).
    fn held_rows(&self, others: impl Iterator<Item = SpatialSolver>) -> Vec<HeldRow> {
        let worst = self.conditioning().min(PROBE_CONDITIONING);
        let mut held = Vec::new();
        for mut other in others {
            let joint = other.inner;
            other.rows = Vec::new();
            for angle in held_probes(self.limits[joint]) {
                let row = other.row(&[], angle);
                if other.row_conditioning(&row) >= worst {
                    held.push(HeldRow {
                        joint,
                        row,
                        solver: other.clone(),
                    });
                }
            }
        }
        held.sort_by_key(|h| h.joint);
        held
    }

    /// The same solver with another number of rows per turn (for
    /// convergence studies and reference computations).
    pub fn with_rows_per_turn(mut self, rows: usize) -> SpatialSolver {
        self.rows_per_turn = rows.max(8);
        self.rows = self.build_rows();
        self.probe_order = probe_order(self.rows_per_turn);
        self
    }

    /// The smallest [`Self::row_conditioning`] over the rows: how far the
    /// sub-problem is from its degenerate cases.
    fn conditioning(&self) -> f64 {
        self.rows
            .iter()
            .flatten()
            .map(|row| self.row_conditioning(row))
            .fold(f64::INFINITY, f64::min)
    }

    /// The smaller of `|kappa| / R` (a decoupled row: `|V|`, weighted by
    /// [`DECOUPLED_WEIGHT`]) and `|w_xy| / R` of one row.
    fn row_conditioning(&self, row: &Row) -> f64 {
        let wxy = row.e.norm();
        // A decoupled row links its turning points by bisection alone
        // (no exact fold): the elimination form is preferred wherever
        // some choice of swept joints has it well posed.
        let posed = match &row.decoupled {
            Some(dc) => DECOUPLED_WEIGHT * dc.strength(self.reach),
            None => row.kappa.abs() / self.reach,
        };
        posed.min(wxy / self.reach)
    }

    /// Samples of each outer swept joint, in cyclic order around the circle:
    /// the limit arc at `OUTER_ROWS_PER_TURN` per turn with both ends (for
    /// C1), and the rest of the circle at the same density (the projections
    /// range over the whole pre-image, limits or not).
    pub(super) fn outer_samples(&self) -> Vec<Vec<f64>> {
        self.outer
            .iter()
            .map(|&j| outer_samples_of(self.limits[j]))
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
                    .map(|t| self.row(&outer_vals, self.row_angle(t)))
                    .collect()
            })
            .collect()
    }

    /// The exactly swept joint's angle at row `t`: `q0 + 2 pi t / m`, `t`
    /// up to `m` (the row after the last is the first, one turn on).
    pub(super) fn row_angle(&self, t: usize) -> f64 {
        self.q0 + TAU * t as f64 / self.rows_per_turn as f64
    }

    /// The pre-image of the task point `(r, 0, z)` (ray frame).
    pub fn at(&self, r: f64, z: f64) -> SpatialPreimage<'_> {
        SpatialPreimage {
            solver: self,
            r,
            z,
            graph: OnceCell::new(),
            cross: OnceCell::new(),
            extra_rows: Cell::new(0),
            solved: RefCell::new(Vec::new()),
            early_rows: Cell::new(0),
            held_rows: Cell::new(0),
            reachable: Cell::new(None),
        }
    }

    /// The joints that are swept (exactly swept first), for cost reports.
    pub fn swept_joints(&self) -> Vec<usize> {
        std::iter::once(self.inner)
            .chain(self.outer.iter().copied())
            .collect()
    }
}

/// The [`SpatialSolver::row_conditioning`] a held-joint probe row needs
/// (unless the solver's own rows are worse): `|kappa| / R >= 1e-3` bounds
/// the amplification of rounding in `Z = (L_1 + i L_2) / kappa` by `1e3 R`,
/// so a true root's configuration meets the `1e-7 R` verification of
/// [`Row`] by orders of magnitude, and an empty probe row is a proof.
const PROBE_CONDITIONING: f64 = 1e-3;

/// The conditioning of a decoupled row counts this much against an
/// eliminated one's (see [`SpatialSolver::conditioning`]).
const DECOUPLED_WEIGHT: f64 = 1e-3;

/// Axis separations of at least this much leave the exactly swept joint's
/// choice to the limit widths (about 14.5 degrees of twist).
const APART: f64 = 0.25;

/// Shares of [`APART`] and of [`MOTION_OK`] below which the exactly swept
/// joint `inner` counts as a poor choice, as a factor in `[1e-3, 1]`: the
/// smaller of its axis separation over [`APART`] and of its row motion over
/// [`MOTION_OK`]. The row motion is how much every solved joint moves along
/// a row: the median over fixed configurations of `min_j |d theta_j / d
/// theta_inner|` for the solved joints `j` (1, `a`, `b`), from `J_S
/// d theta_S = -J_inner d theta_inner` with the position Jacobian's columns
/// (the sampled joints held). It is 0 where the inner joint only shifts a
/// coaxial neighbour, and where a solved joint cannot move along the rows at
/// all (joint 1 when joints 2-4 meet in a point and joint 3 is swept): such a
/// joint's projection would come from the sampled rows alone.
fn inner_quality(robot: &Robot, apart: &[f64], solved: [usize; 3], inner: usize) -> f64 {
    let kin = robot.kinematics();
    let n = robot.dof();
    // Configurations from a fixed low-discrepancy sequence: deterministic.
    let mut motions: Vec<f64> = (0..MOTION_CONFIGS)
        .filter_map(|k| {
            let theta = fixed_configuration(k, n);
            let jac = kin.task_jacobian(robot.task(), &theta);
            let js = Matrix3::from_fn(|r, c| jac[(r, solved[c])]);
            let ji = Vector3::new(jac[(0, inner)], jac[(1, inner)], jac[(2, inner)]);
            let d = js.lu().solve(&(-ji))?;
            Some(d.iter().map(|x| x.abs()).fold(f64::INFINITY, f64::min))
        })
        .collect();
    if motions.is_empty() {
        return 1e-3;
    }
    motions.sort_by(f64::total_cmp);
    let motion = motions[motions.len() / 2];
    (apart[inner] / APART)
        .min(motion / MOTION_OK)
        .clamp(1e-3, 1.0)
}

/// Configurations of [`inner_quality`].
const MOTION_CONFIGS: usize = 24;
/// Row motion at or above which the exactly swept joint's choice is left to
/// the limit widths ([`inner_quality`]).
const MOTION_OK: f64 = 0.1;

/// The factor of a choice whose 3R sub-problem is (nearly) degenerate on
/// every row: where the median over [`MOTION_CONFIGS`] fixed configurations
/// of `|det J_S| / R^3` (`J_S` the position Jacobian's columns of the solved
/// joints `0, a, b`) is below [`DET_OK`], `1e-3` times it over [`DET_OK`],
/// else 1. A (nearly) coaxial solved pair, or three solved axes through one
/// point (a spherical group, or joint 1 meeting one), leaves the rows
/// without a well-posed solution for every task point, which the rows'
/// `kappa` and `|w_xy|` do not always show; the factor ranks such a choice
/// below sweeping one of those joints, even where the swept joint's quality
/// is at its floor ([`inner_quality`], whose poor choices the pieces across
/// outer samples repair, [`super::cross`]). S5's and T1's sub-problems all
/// have medians of 4e-3 and more.
fn solved_conditioning(robot: &Robot, solved: [usize; 3]) -> f64 {
    let kin = robot.kinematics();
    let r3 = robot.reach().powi(3);
    let mut dets: Vec<f64> = (0..MOTION_CONFIGS)
        .map(|k| {
            let jac = kin.task_jacobian(robot.task(), &fixed_configuration(k, robot.dof()));
            Matrix3::from_fn(|r, c| jac[(r, solved[c])])
                .determinant()
                .abs()
                / r3
        })
        .collect();
    dets.sort_by(f64::total_cmp);
    let det = dets[dets.len() / 2];
    if det < DET_OK {
        1e-3 * det / DET_OK
    } else {
        1.0
    }
}

/// The median `|det J_S| / R^3` from which a 3R sub-problem counts as well
/// posed ([`solved_conditioning`]).
const DET_OK: f64 = 1e-3;

/// How far each joint's axis is from being coaxial with a neighbour's:
/// `min` over the rows `k` linking it to joint `k +- 1` of
/// `max(|sin alpha_k|, |l_k| / R)`. Row `k` makes joints `k` and `k + 1`
/// coaxial exactly when `sin alpha_k = 0` and `l_k = 0`
/// (`T_k = Rz(theta_k) Tz(d_k) Rx(0 or pi)`): the pair then acts through
/// `theta_k +- theta_{k+1}` alone. 1 for a joint without neighbours.
fn axis_separation(robot: &Robot) -> Vec<f64> {
    let rows = robot.kinematics().joints();
    let reach = robot.reach();
    let link: Vec<f64> = rows
        .iter()
        .map(|j| j.alpha.sin().abs().max(j.l.abs() / reach))
        .collect();
    (0..rows.len())
        .map(|k| {
            let before = if k > 0 { link[k - 1] } else { 1.0 };
            let after = if k + 1 < rows.len() { link[k] } else { 1.0 };
            before.min(after)
        })
        .collect()
}

/// The angle row 0 of an exactly swept joint with limit `limit` sits at:
/// the held angle of a zero-width limit, else 0.
fn held_angle(limit: Arc) -> f64 {
    if limit.width() == 0.0 {
        limit.start()
    } else {
        0.0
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

/// A limit's width in whole nanoradians, the key by which equally good swept
/// joints are ordered: two widths that differ by rounding alone (a limit
/// written as `[0, 60]` and one turned by 180 degrees, as a negative `l` and
/// its offset form give) are a tie, broken by the joint's index, so the two
/// tables choose the same exactly swept joint.
fn width_key(arc: Arc) -> i64 {
    (arc.width() * 1e9).round() as i64
}

/// The samples of an outer swept joint with limit `arc`, in cyclic order
/// around the circle from `arc.start()`: the limit arc at
/// [`OUTER_ROWS_PER_TURN`] per turn with both ends (`ceil(w 30 / 2 pi)`
/// steps over a width `w`, so a zero-width limit is held exactly by the
/// first sample), and the rest of the circle at the same density.
pub(crate) fn outer_samples_of(arc: Arc) -> Vec<f64> {
    let per = OUTER_ROWS_PER_TURN as f64 / TAU;
    let inside = if arc.width() == 0.0 {
        0
    } else {
        steps_over(arc.width() * per)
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
        let outside = steps_over(gap * per);
        v.extend((1..outside).map(|t| arc.end() + gap * t as f64 / outside as f64));
    }
    if arc.width() == 0.0 {
        v.truncate(1);
        let outside = OUTER_ROWS_PER_TURN;
        v.extend((1..outside).map(|t| arc.start() + TAU * t as f64 / outside as f64));
    }
    v
}
