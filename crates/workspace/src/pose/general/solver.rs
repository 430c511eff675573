//! Setting up the general route's solver, and what it answers per row.
//!
//! The swept joint is the one whose 6R chain is best conditioned (module
//! notes); every row's chain is built once per robot ([`RowSolver::build`]),
//! and so are the held-joint probes that prove C2 fails before any row is
//! solved, and, on first use, the bisection rows every pose shares. A row
//! solve gives the configurations at one swept angle; a Newton correction
//! with the swept joint held puts a point of a chord onto the pre-image
//! (the refinements of `extremes.rs`).

use super::{GeneralPosePreimage, GeneralPoseSolver, RowSolver, N, SPREAD_DEPTH, TURNING_DEPTH};
use crate::arc::Arc;
use crate::curve::{rz, Joints, MAX_JOINTS};
use crate::pose::{PoseError, POSE_ROWS_PER_TURN};
use crate::probes::{held_probes, interior_held_probes, probe_order};
use crate::robot::Robot;
use ftw_kinematics::JointOriginBound;
use nalgebra::{Isometry3, Matrix6, SMatrix, UnitQuaternion, Vector3, Vector6};
use std::cell::{Cell, OnceCell};
use std::f64::consts::TAU;
use std::sync::OnceLock;

/// Largest spacing (radians) of the interior held-joint probes.
const INTERIOR_PROBE_STEP: f64 = 0.25;

/// Pose residual (metres and radians, Euclidean) a Newton-corrected point
/// must reach to count as a point of the pre-image.
const NEWTON_TOL: f64 = 1e-10;
/// Newton iterations of one correction.
const NEWTON_STEPS: usize = 12;

/// Pose error `(p* - p, log(R* R^T))` of the `K`-joint chain
/// `Rz(theta_1) C_1 ... Rz(theta_K) C_K` and its geometric Jacobian (columns
/// `(z_{i-1} x (p - o_{i-1}), z_{i-1})`).
pub(super) fn error_and_jacobian<const K: usize>(
    consts: &[Isometry3<f64>; K],
    theta: &Joints,
    target: &Isometry3<f64>,
) -> (Vector6<f64>, SMatrix<f64, 6, K>) {
    let mut frame = Isometry3::identity();
    let mut axes = [(Vector3::zeros(), Vector3::zeros()); K];
    for i in 0..K {
        axes[i] = (frame.rotation * Vector3::z(), frame.translation.vector);
        frame = frame * rz(theta[i]) * consts[i];
    }
    let p = frame.translation.vector;
    let mut j = SMatrix::<f64, 6, K>::zeros();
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

impl<C: RowSolver> GeneralPoseSolver<C> {
    /// The solver for a 7-joint spatial-pose robot of any geometry, or
    /// [`PoseError::DegenerateSixR`] when no swept joint leaves a 6R chain the
    /// row solver accepts at every row: [`GeneralPoseSolver::from_links`] of
    /// the robot's `C_i = DhJoint::transform(0)`, limits and reach.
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
        Self::from_links(consts, robot.limits().to_vec(), robot.reach())
    }

    /// The solver for the 7R chain `Rz(theta_1) C_1 ... Rz(theta_7) C_7` with
    /// the joint limits `limits` and a reach `reach >= |p|` of every reachable
    /// pose: the swept joint is the best-conditioned one ([`conditioning`]),
    /// a joint other than the swept one with a zero-width limit scoring
    /// `1e-6` times its conditioning; the first (best) that builds every row
    /// is taken ([`GeneralPoseSolver::with_swept`]), else
    /// [`PoseError::DegenerateSixR`].
    pub fn from_links(
        consts: [Isometry3<f64>; N],
        limits: Vec<Arc>,
        reach: f64,
    ) -> Result<Self, PoseError> {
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
            if let Some(s) = Self::with_swept(consts, limits.clone(), reach, k) {
                return Ok(s);
            }
        }
        Err(PoseError::DegenerateSixR)
    }

    /// The solver of the 7R chain `consts` with joint `k` (0-based, not the
    /// base) swept, its rows starting at the start of `limits[k]`; `None`
    /// when some row's 6R chain is degenerate ([`RowSolver::build`]).
    pub fn with_swept(
        consts: [Isometry3<f64>; N],
        limits: Vec<Arc>,
        reach: f64,
        k: usize,
    ) -> Option<Self> {
        assert!((1..N).contains(&k), "the swept joint is not the base");
        let mut s = GeneralPoseSolver {
            consts,
            q0: limits[k].start(),
            limits,
            reach,
            swept: k,
            free: free_joints(k),
            rows_per_turn: POSE_ROWS_PER_TURN,
            rows: Vec::new(),
            probe_order: probe_order(POSE_ROWS_PER_TURN),
            held: Vec::new(),
            reach_bound: JointOriginBound::new(&consts).expect("7 joints"),
            bisection_rows: Vec::new(),
        };
        s.rows = s.build_rows()?;
        s.held = s.build_held_probes();
        s.bisection_rows = s.empty_bisection_rows();
        Some(s)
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

    pub(super) fn row_angle(&self, t: usize) -> f64 {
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
        let joints = || (1..N).filter(|&i| i != self.swept);
        let ends =
            joints().flat_map(|i| held_probes(self.limits[i]).into_iter().map(move |q| (i, q)));
        let interior = joints().flat_map(|i| {
            interior_held_probes(self.limits[i], INTERIOR_PROBE_STEP)
                .into_iter()
                .map(move |q| (i, q))
        });
        ends.chain(interior)
            .filter_map(|(i, q)| C::build(links(&self.consts, i, q)).map(|c| (i, q, c)))
            .collect()
    }

    fn empty_bisection_rows(&self) -> Vec<OnceLock<Option<Box<C>>>> {
        self.bisection_slots(TURNING_DEPTH.max(SPREAD_DEPTH))
    }

    /// Empty slots for the bisection rows' chains to bisection depth `depth`.
    fn bisection_slots(&self, depth: usize) -> Vec<OnceLock<Option<Box<C>>>> {
        (0..self.rows_per_turn << depth)
            .map(|_| OnceLock::new())
            .collect()
    }

    /// The same solver sharing the bisection rows' chains across poses only
    /// to [`TURNING_DEPTH`] (deeper ones are built where they are asked, as
    /// every chain is, so the answers are the same): for the many solvers of
    /// the 8-joint route, whose memory the shared chains would otherwise
    /// bound (at most `rows_per_turn 2^depth` chains of about 4.5 kB each).
    pub(crate) fn sharing_bisection_rows_to_turning_depth(mut self) -> Self {
        self.bisection_rows = self.bisection_slots(TURNING_DEPTH);
        self
    }

    /// Calls `f` with the chain of the row at swept angle `q` (a bisection
    /// row): from the shared slots when `q` lies on their grid, else built.
    /// The slot's chain is the one built from the same `q` (bisection
    /// midpoints are computed the same way for every pose), so results do
    /// not depend on which pose built it first.
    pub(super) fn with_chain_at<T>(&self, q: f64, f: impl FnOnce(Option<&C>) -> T) -> T {
        let slots = self.bisection_rows.len();
        let pos = (q - self.q0) / TAU * slots as f64;
        let slot = pos.round();
        if (pos - slot).abs() < 1e-6 && slot >= 0.0 && (slot as usize) < slots {
            let c = self.bisection_rows[slot as usize]
                .get_or_init(|| C::build(links(&self.consts, self.swept, q)).map(Box::new));
            f(c.as_deref())
        } else {
            f(C::build(links(&self.consts, self.swept, q)).as_ref())
        }
    }

    /// Every configuration of the row `chain` at swept angle `q`.
    pub(super) fn solve(&self, chain: &C, q: f64, target: &Isometry3<f64>) -> Vec<Joints> {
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
    pub(super) fn correct(&self, mut theta: Joints, target: &Isometry3<f64>) -> Option<Joints> {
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
pub(super) fn conditioning(consts: &[Isometry3<f64>; N], k: usize, reach: f64) -> f64 {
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

#[cfg(test)]
mod tests {
    use super::super::super::test_arms::general_arm as arm;
    use super::*;
    use ftw_kinematics::{DhJoint, DhRobot, SixRChain, TaskKind};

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
}
