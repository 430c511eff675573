//! The general route for 8-joint arms (DOR = 2): one **outer** joint sampled,
//! each sample a 7R chain solved by the 7-joint general route.
//!
//! # The route
//!
//! With the pose of frame 8 written `T(theta) = Rz(theta_1) C_1 ...
//! Rz(theta_8) C_8` (as in the module notes), holding the outer joint `o`
//! (0-based, not the base) at `v` leaves the 7R chain of the other joints
//! with the constants `C_i` and, ahead of the held joint, the fold
//! `C_{o-1} Rz(v) C_o` ([`fold`]): a [`GeneralPoseSolver`] per sample. The
//! samples are those of the spatial route's outer joints
//! ([`crate::spatial::outer_samples_of`]: the limit arc from its start, both
//! ends, at [`OUTER_ROWS_PER_TURN`] per turn, and the rest of the circle at
//! the same density), so a zero-width limit is held exactly by the first
//! sample. Every sample's 7R solver sweeps the same joint `k` (so that its
//! rows and held-joint probes sit at the same angles in every sample and the
//! early proofs of C2 carry over to the union, below).
//!
//! The pre-image `f^-1(x)` is a union of surfaces; the samples cut it into
//! curves, and what the conditions read is the union over the samples:
//!
//! - reachable: some sample's pre-image is not empty;
//! - `P_i`, `i != o`: the union of the samples' projections (inner bounds;
//!   refined on the curve in every sample where the union nearly covers the
//!   limit, and for the base always);
//! - `P_o`: the samples with a non-empty pre-image, bridged to their cyclic
//!   neighbour when that is non-empty too and, where the bridged piece meets
//!   `A_o`, the pre-image at the midpoint between them is not empty either
//!   (as [`crate::spatial`] projects its outer joints);
//! - `T` of condition C1: the union over the samples inside `A_o`; where
//!   that is empty, the smallest limit margin climbed on the surface from
//!   the samples' best vertices (a C1 window between two samples).
//!
//! What is not covered, as in [`crate::spatial`] for `DOR >= 2`: a piece of
//! the pre-image between two samples of the outer joint that neither sample
//! sees (a surface that vanishes and comes back between two samples, the base
//! angles a C1 window between two samples adds to a `T` that some sample
//! already has, a joint's extreme between samples that no climb from the ends
//! of the union reaches).
//!
//! # The choice of the outer and the swept joint
//!
//! The pair `(o, k)` maximises the conditioning of the rows' 6R chains,
//! worst over 8 values of the outer joint ([`pair_conditioning`]): the
//! measure of the 7-joint route ([`conditioning`]) on the folded chains. A
//! joint with a zero-width limit is preferred as the outer one (held exactly
//! by one sample, whose curve is then the whole pre-image inside that limit),
//! and a second one as the swept one (held exactly by the first row of every
//! sample): a pair scores `1e-6` of its conditioning when some joint has a
//! zero-width limit and the outer one does not, and `1e-6` again when a
//! zero-width joint is neither the outer nor the swept one. The best pair
//! whose samples all build is taken, else [`PoseError::DegenerateSixR`].

use super::climb::{climb, climb_into_limits, smallest_margin};
use super::solver::conditioning;
use super::{GeneralPosePreimage, GeneralPoseSolver, RowSolver, N};
use crate::arc::{Arc, ArcSet};
use crate::conditions::TaskPreimage;
use crate::curve::{circ_dist, nearly_covered, piece_arc, signed_diff, Joints, MAX_JOINTS};
use crate::pose::{PoseError, C1_WINDOW_MARGIN, WRIST_REFINE_GAP};
use crate::probes::held_probes;
use crate::robot::Robot;
use crate::spatial::{outer_samples_of, PointCost};
use ftw_kinematics::JointOriginBound;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use std::cell::{Cell, OnceCell};
use std::f64::consts::TAU;
use std::sync::OnceLock;

/// Margin climbs of condition C1 where no sample has a configuration
/// inside every limit ([`SampledPosePreimage`]'s `base_angles_within_limits`).
pub const C1_CLIMBS: usize = 4;

/// Joints of the arms of the sampled general route (DOR = 2 for a 6D task).
pub const SAMPLED_JOINTS: usize = N + 1;
const M: usize = SAMPLED_JOINTS;

/// A 7R solver built on first use (`None` when its chain is degenerate).
type LazySolver<C> = OnceLock<Option<GeneralPoseSolver<C>>>;

/// The cell-independent solver of an 8R spatial-pose arm of any geometry.
#[derive(Debug, Clone)]
pub struct SampledPoseSolver<C = super::SixRRow> {
    /// `C_i = DhJoint::transform(0)` of every row.
    consts: [Isometry3<f64>; M],
    limits: Vec<Arc>,
    reach: f64,
    /// The outer joint (0-based, not the base).
    outer: usize,
    /// The outer joint's samples, in cyclic order from the start of its limit.
    values: Vec<f64>,
    /// One 7R solver per sample, every one with the same swept joint.
    samples: Vec<GeneralPoseSolver<C>>,
    /// The 7R solvers halfway between cyclically neighbouring samples (the
    /// bridging checks of `P_o`), built on first use and shared by every pose.
    midpoints: Vec<LazySolver<C>>,
    /// Held-joint probes `(joint, angle, solver)` of every joint but the base
    /// and the outer one: the 7R general route of the other joints with
    /// `joint` held at `angle` ([`held_probes`]), built on first use.
    held: Vec<(usize, f64, LazySolver<C>)>,
    /// A necessary condition of reachability for the whole 8R chain.
    reach_bound: JointOriginBound,
}

/// The pre-image `f^-1(x)` of one spatial pose of an 8R arm (ray frame).
#[derive(Debug)]
pub struct SampledPosePreimage<'a, C = super::SixRRow> {
    solver: &'a SampledPoseSolver<C>,
    target: Isometry3<f64>,
    rot: UnitQuaternion<f64>,
    /// The 7R pre-image of each sample.
    samples: Vec<GeneralPosePreimage<'a, C>>,
    /// Whether the pre-image halfway after each sample is not empty, asked on
    /// first use, and the rows that asking solved.
    midpoints: Vec<OnceCell<(bool, usize)>>,
    /// Rows solved by the held-joint probes of this pose.
    held_rows: Cell<usize>,
}

/// The 8-joint index of joint `j` of the 7R chain with joint `o` held.
fn to_full(o: usize, j: usize) -> usize {
    if j < o {
        j
    } else {
        j + 1
    }
}

/// The 7R chain of the 8R chain `consts` with joint `o >= 1` held at `v`:
/// `C_i` ahead of joint `o - 1`, `C_{o-1} Rz(v) C_o` for joint `o - 1`, and
/// `C_{i+1}` for the joints after (7R index `i`).
fn fold(consts: &[Isometry3<f64>; M], o: usize, v: f64) -> [Isometry3<f64>; N] {
    std::array::from_fn(|j| {
        if j + 1 == o {
            consts[j] * Isometry3::rotation(Vector3::z() * v) * consts[o]
        } else {
            consts[to_full(o, j)]
        }
    })
}

/// A bound on `|p|` of every pose the chain `links` reaches: `sum |t(C_i)|`.
fn chain_reach(links: &[Isometry3<f64>]) -> f64 {
    links.iter().map(|c| c.translation.vector.norm()).sum()
}

/// The conditioning of the pair (outer joint `o`, swept 7R joint `k`): the
/// smallest [`conditioning`] of joint `k` over the 7R chains folded at 8
/// values of the outer joint (`0.3 + 2 pi s / 8`), scaled by `reach`.
fn pair_conditioning(consts: &[Isometry3<f64>; M], o: usize, k: usize, reach: f64) -> f64 {
    (0..8)
        .map(|s| conditioning(&fold(consts, o, 0.3 + TAU * s as f64 / 8.0), k, reach))
        .fold(f64::INFINITY, f64::min)
}

impl<C: RowSolver> SampledPoseSolver<C> {
    /// The solver for an 8-joint spatial-pose robot of any geometry (module
    /// notes), [`PoseError::GeneralRouteJoints`] for another number of
    /// joints, [`PoseError::DegenerateSixR`] when no pair of outer and swept
    /// joint leaves 6R chains the row solver accepts in every sample.
    pub fn new(robot: &Robot) -> Result<Self, PoseError> {
        let n = robot.dof();
        if n != M {
            return Err(PoseError::GeneralRouteJoints {
                joints: n,
                wrist: None,
            });
        }
        let consts: [Isometry3<f64>; M] =
            std::array::from_fn(|i| robot.kinematics().joints()[i].transform(0.0));
        let limits = robot.limits().to_vec();
        let reach = robot.reach();
        let narrow = |j: usize| limits[j].width() < 1e-9;
        let any_narrow = (1..M).any(narrow);
        let mut candidates = Vec::new();
        for o in 1..M {
            for k in 1..N {
                let score = pair_conditioning(&consts, o, k, reach);
                if score <= 1e-12 {
                    continue;
                }
                let ks = to_full(o, k);
                let mut penalty = 1.0;
                if any_narrow && !narrow(o) {
                    penalty *= 1e-6;
                }
                if (1..M).any(|j| j != o && j != ks && narrow(j)) {
                    penalty *= 1e-6;
                }
                candidates.push((score * penalty, o, k));
            }
        }
        candidates.sort_by(|a, b| b.0.total_cmp(&a.0).then((a.1, a.2).cmp(&(b.1, b.2))));
        for (_, o, k) in candidates {
            if let Some(s) = Self::with_pair(consts, limits.clone(), reach, o, k) {
                return Ok(s);
            }
        }
        Err(PoseError::DegenerateSixR)
    }

    /// The solver with outer joint `o` and swept 7R joint `k`; `None` when a
    /// sample's chain is degenerate.
    fn with_pair(
        consts: [Isometry3<f64>; M],
        limits: Vec<Arc>,
        reach: f64,
        o: usize,
        k: usize,
    ) -> Option<Self> {
        let values = outer_samples_of(limits[o]);
        let samples = values
            .iter()
            .map(|&v| Self::sample_solver(&consts, &limits, o, k, v))
            .collect::<Option<Vec<_>>>()?;
        let held = (1..M)
            .filter(|&i| i != o)
            .flat_map(|i| held_probes(limits[i]).into_iter().map(move |q| (i, q)))
            .map(|(i, q)| (i, q, OnceLock::new()))
            .collect();
        Some(SampledPoseSolver {
            consts,
            held,
            midpoints: (0..values.len()).map(|_| OnceLock::new()).collect(),
            limits,
            reach,
            outer: o,
            values,
            samples,
            reach_bound: JointOriginBound::new(&consts).expect("8 joints"),
        })
    }

    /// The 7R solver of the chain with joint `o` held at `v` and joint `k` of
    /// the 7R chain swept; its reach is that of the folded chain.
    fn sample_solver(
        consts: &[Isometry3<f64>; M],
        limits: &[Arc],
        o: usize,
        k: usize,
        v: f64,
    ) -> Option<GeneralPoseSolver<C>> {
        let links = fold(consts, o, v);
        let limits7: Vec<Arc> = (0..N).map(|j| limits[to_full(o, j)]).collect();
        GeneralPoseSolver::with_swept(links, limits7, chain_reach(&links), k)
            .map(GeneralPoseSolver::sharing_bisection_rows_to_turning_depth)
    }

    /// The 7R solver of held probe `h` (built on first use): the general
    /// route's own choice of swept joint on the chain folded at the probe;
    /// `None` when that chain is degenerate (the probe proves nothing).
    fn held_solver(&self, h: usize) -> Option<&GeneralPoseSolver<C>> {
        let (i, q, cell) = &self.held[h];
        cell.get_or_init(|| {
            let links = fold(&self.consts, *i, *q);
            let limits7: Vec<Arc> = (0..N).map(|j| self.limits[to_full(*i, j)]).collect();
            GeneralPoseSolver::from_links(links, limits7, chain_reach(&links))
                .ok()
                .map(GeneralPoseSolver::sharing_bisection_rows_to_turning_depth)
        })
        .as_ref()
    }

    /// The outer joint (0-based).
    pub fn outer_joint(&self) -> usize {
        self.outer
    }

    /// The swept joint of every sample's 7R chain (0-based, of the 8 joints).
    pub fn swept_joint(&self) -> usize {
        to_full(self.outer, self.samples[0].swept_joint())
    }

    /// The outer joint's sampled values, in cyclic order.
    pub fn outer_values(&self) -> &[f64] {
        &self.values
    }

    /// The angle halfway from sample `s` to its cyclic neighbour.
    fn midpoint_value(&self, s: usize) -> f64 {
        let (v, w) = (self.values[s], self.values[(s + 1) % self.values.len()]);
        v + 0.5 * signed_diff(v, w)
    }

    /// The 7R solver halfway after sample `s` (built on first use).
    fn midpoint(&self, s: usize) -> Option<&GeneralPoseSolver<C>> {
        self.midpoints[s]
            .get_or_init(|| {
                let k = self.samples[0].swept_joint();
                let v = self.midpoint_value(s);
                Self::sample_solver(&self.consts, &self.limits, self.outer, k, v)
            })
            .as_ref()
    }

    /// The pre-image of the pose `(r, 0, z)` with orientation `rot` (ray frame).
    pub fn at(&self, r: f64, z: f64, rot: &UnitQuaternion<f64>) -> SampledPosePreimage<'_, C> {
        SampledPosePreimage {
            solver: self,
            target: Isometry3::from_parts(Vector3::new(r, 0.0, z).into(), *rot),
            rot: *rot,
            samples: self.samples.iter().map(|s| s.at(r, z, rot)).collect(),
            midpoints: (0..self.values.len()).map(|_| OnceCell::new()).collect(),
            held_rows: Cell::new(0),
        }
    }
}

impl<C: RowSolver> SampledPosePreimage<'_, C> {
    /// Within the reach and not excluded by the 8R chain's joint-origin
    /// distances ([`JointOriginBound`]).
    fn within_reach(&self) -> bool {
        self.target.translation.vector.norm() <= self.solver.reach
            && !self.solver.reach_bound.excludes(&self.target)
    }

    /// Whether sample `s`'s pre-image is not empty (its rows are cached).
    fn sample_reachable(&self, s: usize) -> bool {
        self.within_reach() && self.samples[s].reachable()
    }

    /// Whether the pre-image halfway after sample `s` is not empty.
    fn midpoint_reachable(&self, s: usize) -> bool {
        self.midpoints[s]
            .get_or_init(|| match self.solver.midpoint(s) {
                Some(m) => {
                    let p = self.target.translation.vector;
                    let pre = m.at(p.x, p.z, &self.rot);
                    let found = pre.reachable();
                    let c = pre.cost();
                    (found, c.rows + c.extra_rows)
                }
                None => (false, 0),
            })
            .0
    }

    /// The projection onto the outer joint: the non-empty samples, each
    /// bridged to its cyclic neighbour when that is non-empty too and, where
    /// the bridged piece meets `A_o`, the midpoint between them is not empty.
    fn outer_projection(&self) -> ArcSet {
        let s = self.solver;
        let m = s.values.len();
        let nonempty: Vec<bool> = (0..m).map(|t| self.sample_reachable(t)).collect();
        let limit = ArcSet::from_arc(s.limits[s.outer]);
        let mut arcs = Vec::new();
        for t in (0..m).filter(|&t| nonempty[t]) {
            let next = (t + 1) % m;
            let piece = piece_arc(s.values[t], s.values[next]);
            let meets_limit = !ArcSet::from_arc(piece).intersection(&limit).is_empty();
            let bridged = m > 1 && nonempty[next] && (!meets_limit || self.midpoint_reachable(t));
            arcs.push(if bridged {
                piece
            } else {
                Arc::point(s.values[t])
            });
        }
        ArcSet::from_arcs(arcs)
    }

    /// The union of the samples' projections onto joint `joint` (8-joint
    /// index, not the outer one). Where `refine` says so of the coarse union,
    /// the extremes are refined on each sample's curve (but for the swept
    /// joint, whose extremes are turning points) and then, from the exact
    /// point at each end of every gap of the union that meets `A_i` (every
    /// gap for the base), climbed on the surface between the samples
    /// ([`climb`]).
    fn union_projection(&self, joint: usize, refine: &dyn Fn(&ArcSet) -> bool) -> ArcSet {
        let s = self.solver;
        let o = s.outer;
        let j = if joint < o { joint } else { joint - 1 };
        let mut coarse = ArcSet::empty();
        for p in &self.samples {
            coarse = coarse.union(&p.joint_arcs(j, None));
        }
        if !refine(&coarse) {
            return coarse;
        }
        let full = |q: &Joints, v: f64| self.full_config(q, v);
        // Exact points: every vertex and every refined extreme.
        let mut p = coarse;
        let mut points: Vec<Joints> = Vec::new();
        for (pre, &v) in self.samples.iter().zip(&s.values) {
            points.extend(pre.graph().vertices.iter().map(|q| full(q, v)));
            if j != s.samples[0].swept {
                for e in pre.refined_extremes_by(&|q: &Joints| q[j], None, false, false) {
                    p.insert(e.arc);
                    points.push(full(&e.best, v));
                }
            }
        }
        let limit = ArcSet::from_arc(s.limits[joint]);
        let gaps: Vec<Arc> = p
            .complement()
            .arcs()
            .into_iter()
            .filter(|g| joint == 0 || !ArcSet::from_arc(*g).intersection(&limit).is_empty())
            .collect();
        let mut climbed = Vec::new();
        for g in gaps {
            for (end, sign) in [(g.start(), 1.0), (g.end(), -1.0)] {
                let nearest = points
                    .iter()
                    .min_by(|a, b| circ_dist(a[joint], end).total_cmp(&circ_dist(b[joint], end)));
                let Some(x) = nearest else { continue };
                let (d, _) = climb(&s.consts, &self.target, x, joint, sign);
                climbed.push(if d.abs() >= TAU {
                    Arc::FULL
                } else if d >= 0.0 {
                    Arc::from_start_width(x[joint], d)
                } else {
                    Arc::from_start_width(x[joint] + d, -d)
                });
            }
        }
        for a in climbed {
            p.insert(a);
        }
        p
    }

    /// The 8-joint configuration of the 7R configuration `q` of the sample
    /// at outer value `v`.
    fn full_config(&self, q: &Joints, v: f64) -> Joints {
        let o = self.solver.outer;
        let mut theta = [0.0; MAX_JOINTS];
        for k in 0..N {
            theta[to_full(o, k)] = q[k];
        }
        theta[o] = v;
        theta
    }

    /// `P_i` with every extreme refined on the curve in every sample; for
    /// comparisons with an oracle.
    pub fn refined_projection(&self, joint: usize) -> ArcSet {
        if joint == self.solver.outer {
            return self.outer_projection();
        }
        self.union_projection(joint, &|_| true)
    }

    /// The vertices of every sample's graph, grouped by the sample's
    /// manifolds, as 8-joint configurations (the outer joint at its sample).
    pub fn manifolds(&self) -> Vec<Vec<Joints>> {
        let mut out = Vec::new();
        for (pre, &v) in self.samples.iter().zip(&self.solver.values) {
            for curve in pre.manifolds() {
                out.push(curve.iter().map(|q| self.full_config(q, v)).collect());
            }
        }
        out
    }

    /// The number of curves over all samples: each sample's self-motion
    /// manifolds of the 7R chain (the curves in which the sample cuts the
    /// pose's two-dimensional manifolds), summed; not the number of the
    /// pose's manifolds.
    pub fn manifold_count(&self) -> usize {
        self.samples.iter().map(|p| p.manifold_count()).sum()
    }

    /// The samples' costs summed (`graphs` counts the sample graphs built),
    /// with the rows of the midpoint checks among the extra rows.
    pub fn cost(&self) -> PointCost {
        let mut c = PointCost::default();
        for p in &self.samples {
            let q = p.cost();
            c.rows += q.rows;
            c.extra_rows += q.extra_rows;
            c.vertices += q.vertices;
            c.manifolds += q.manifolds;
            c.graphs += q.graphs;
        }
        c.extra_rows += self.held_rows.get();
        c.extra_rows += self
            .midpoints
            .iter()
            .filter_map(|m| m.get())
            .map(|m| m.1)
            .sum::<usize>();
        c
    }
}

impl<C: RowSolver> TaskPreimage for SampledPosePreimage<'_, C> {
    /// Some sample's pre-image is not empty, asked row by row coarse to fine
    /// across the samples (the first rows of every sample before the others).
    fn reachable(&self) -> bool {
        if !self.within_reach() {
            return false;
        }
        let order = &self.solver.samples[0].probe_order;
        order.iter().any(|&t| {
            self.samples
                .iter()
                .any(|p| p.within_reach() && !p.row(t).is_empty())
        })
    }

    /// A proof that some failure-prone joint's projection misses an angle of
    /// its limit (asked cheapest first):
    ///
    /// - a joint `i` other than the base and the outer one: the pre-image with
    ///   `i` held at a probe angle `q` in `A_i` (a 7R problem, solved by the
    ///   general route of the held solver) is empty, so no configuration has
    ///   `theta_i = q`, and no point of the projection (every one an exact
    ///   point of the pre-image, the climbs' too) has either;
    /// - the outer joint: a sample inside `A_o` has an empty pre-image (the
    ///   bridged projection only covers the samples it bridges from and to).
    fn misses_a_limit(&self, limits: &[Arc], failure_prone: &[usize]) -> bool {
        let s = self.solver;
        let o = s.outer;
        let prone = |i: usize| i != 0 && failure_prone.contains(&i);
        let p = self.target.translation.vector;
        let held = (0..s.held.len()).any(|h| {
            let (i, q, _) = &s.held[h];
            prone(*i)
                && limits[*i].margin(*q) >= 0.0
                && s.held_solver(h).is_some_and(|g| {
                    let pre = g.at(p.x, p.z, &self.rot);
                    let empty = !pre.reachable();
                    let c = pre.cost();
                    self.held_rows
                        .set(self.held_rows.get() + c.rows + c.extra_rows);
                    empty
                })
        });
        held || (prone(o)
            && (0..s.values.len())
                .any(|t| limits[o].margin(s.values[t]) >= 0.0 && !self.sample_reachable(t)))
    }

    /// For the outer joint the bridged samples ([`Self::outer_projection`]);
    /// for another the union of the samples' graph pieces, with the
    /// extremes refined on the curve in every sample for the base always
    /// and for the others where the union nearly covers the limit
    /// ([`WRIST_REFINE_GAP`]); the swept joint's extremes are the turning
    /// points of every sample, bracketed by its bisection.
    fn projection(&self, joint: usize) -> ArcSet {
        if joint == self.solver.outer {
            return self.outer_projection();
        }
        let limit = self.solver.limits[joint];
        self.union_projection(joint, &|coarse| {
            joint == 0 || nearly_covered(coarse, limit, WRIST_REFINE_GAP)
        })
    }

    /// The union of the samples' `T` over the samples inside `A_o`. Where
    /// that is empty, C1 can still hold between two samples: from the
    /// [`C1_CLIMBS`] vertices of the samples with the largest smallest limit
    /// margin over the joints but the base (the outer one included), each
    /// above `-C1_WINDOW_MARGIN`, the margin is climbed on the surface
    /// ([`climb_into_limits`]); the base angle of a point it reaches inside
    /// every limit is in `T`.
    fn base_angles_within_limits(&self, need_range: bool) -> ArcSet {
        let s = self.solver;
        let mut t = ArcSet::empty();
        for (pre, &v) in self.samples.iter().zip(&s.values) {
            if s.limits[s.outer].margin(v) < 0.0 {
                continue;
            }
            let b = pre.base_angles_within_limits(need_range);
            if !need_range && !b.is_empty() {
                return ArcSet::full();
            }
            t = t.union(&b);
        }
        if !t.is_empty() {
            return t;
        }
        let joints: Vec<usize> = (1..M).collect();
        let mut starts: Vec<(f64, Joints)> = Vec::new();
        for (pre, &v) in self.samples.iter().zip(&s.values) {
            for q in &pre.graph().vertices {
                let x = self.full_config(q, v);
                let m = smallest_margin(&s.limits, &joints, &x);
                if m > -C1_WINDOW_MARGIN {
                    starts.push((m, x));
                }
            }
        }
        starts.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (_, x) in starts.iter().take(C1_CLIMBS) {
            if let Some(c) = climb_into_limits(&s.consts, &self.target, x, &s.limits, &joints) {
                return if need_range {
                    ArcSet::from_arc(Arc::point(c[0]))
                } else {
                    ArcSet::full()
                };
            }
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::general::SixRChain;
    use crate::spatial::OUTER_ROWS_PER_TURN;

    /// An 8R arm without a spherical wrist.
    fn arm8(limits: Vec<Arc>) -> Robot {
        crate::pose::test_arms::general_arm8(limits)
    }

    #[test]
    fn folded_chain_reproduces_the_arm_for_every_outer_joint() {
        let robot = arm8(vec![Arc::FULL; M]);
        let consts: [Isometry3<f64>; M] =
            std::array::from_fn(|i| robot.kinematics().joints()[i].transform(0.0));
        let theta: Vec<f64> = (0..M).map(|j| 2.5 * (1.1 * j as f64 + 0.4).sin()).collect();
        let full = robot.kinematics().forward(&theta);
        for o in 1..M {
            let links = fold(&consts, o, theta[o]);
            let chain = (0..N).fold(Isometry3::identity(), |t, j| {
                t * Isometry3::rotation(Vector3::z() * theta[to_full(o, j)]) * links[j]
            });
            assert!(
                (chain.to_homogeneous() - full.to_homogeneous()).norm() < 1e-12,
                "outer joint {o}"
            );
            assert!(chain_reach(&links) <= robot.reach() + 1e-12);
        }
    }

    #[test]
    fn a_zero_width_limit_is_the_outer_joint_and_held_by_the_first_sample() {
        let mut limits = vec![Arc::new(-2.5, 2.5); M];
        limits[3] = Arc::point(0.4);
        let s = SampledPoseSolver::<SixRChain>::new(&arm8(limits)).expect("8R");
        assert_eq!(s.outer_joint(), 3);
        assert_eq!(s.outer_values()[0], 0.4);
        assert_eq!(s.outer_values().len(), OUTER_ROWS_PER_TURN);
    }

    #[test]
    fn sampled_vertices_reach_the_pose_and_keep_the_outer_value() {
        let robot = arm8(vec![Arc::FULL; M]);
        let solver = SampledPoseSolver::<SixRChain>::new(&robot).expect("8R");
        let kin = robot.kinematics();
        let o = solver.outer_joint();
        let theta: Vec<f64> = (0..M).map(|j| 2.0 * (0.9 * j as f64 + 0.2).cos()).collect();
        let t = kin.forward(&theta);
        let beta = t.translation.y.atan2(t.translation.x);
        let back = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -beta);
        let (rot, p) = (back * t.rotation, back * t.translation.vector);
        let pre = solver.at(p.x, p.z, &rot);
        assert!(pre.reachable());
        let manifolds = pre.manifolds();
        assert!(!manifolds.is_empty());
        for q in manifolds.iter().flatten() {
            let f = kin.forward(&q[..M]);
            assert!((f.translation.vector - p).norm() < 1e-7, "position");
            assert!(f.rotation.angle_to(&rot) < 1e-7, "orientation");
            assert!(solver.outer_values().contains(&q[o]), "outer value");
        }
        assert_eq!(manifolds.len(), pre.manifold_count());
        // A full limit on every joint: the pose is reached from every sample
        // whose 7R pre-image is not empty, and the outer projection covers
        // those samples.
        let p_o = pre.projection(o);
        for (t, &v) in solver.outer_values().iter().enumerate() {
            assert_eq!(p_o.contains(v), pre.sample_reachable(t), "sample {t}");
        }
    }
}
