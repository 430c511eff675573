//! Pre-images of arms without redundancy: a finite set of configurations.
//!
//! A [`Reduction`](crate::reduction::Reduction) can leave an arm with as many
//! joints as the task has dimensions (a 4-joint positioning arm with a coaxial
//! pair, a 7-joint 6D arm with one). Its pre-image is then a finite set of
//! configurations: the classical closed forms for planar arms (two solutions
//! of the elbow) and for 3R positioning arms (the quartic of
//! [`crate::spatial`]'s rows, solved with no joint swept), and every real
//! solution of the general 6R inverse kinematics ([`SixRChain`]) for 6D arms.
//!
//! The conditions then read (DESIGN.md section 2): C1 asks for one of the
//! configurations inside the limits, C2 of a joint asks `A_i` to be one of
//! its finitely many angles, which only a zero-width limit can be (and then
//! only on a set of task points of zero volume).

mod spherical;

use crate::arc::{Arc, ArcSet};
use crate::conditions::{limit_margin, TaskPreimage};
use crate::curve::{circ_dist, Joints, MAX_JOINTS};
use crate::robot::Robot;
use crate::spatial::{SpatialError, SpatialSolver};
use ftw_kinematics::{SixRChain, TaskKind};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
pub use spherical::SphericalSixR;

/// How near (radians) a configuration's angle must be to a zero-width limit
/// for C2 of that joint to hold.
const HELD_TOL: f64 = 1e-9;

/// The cell-independent solver of an arm without redundancy.
#[derive(Debug, Clone)]
pub struct FiniteSolver {
    kind: Kind,
    limits: Vec<Arc>,
}

#[derive(Debug, Clone)]
enum Kind {
    /// Planar position (2 joints) or pose (3 joints): the link lengths.
    Planar { lengths: Vec<f64>, pose: bool },
    /// A 3R positioning arm: one row of the spatial solver, nothing swept.
    Spatial(Box<SpatialSolver>),
    /// A 6R arm with three axes through a point: its chain in closed form.
    Spherical(Box<SphericalSixR>),
    /// Any other 6R arm: its chain `Rz(theta_1) C_1 ... Rz(theta_6) C_6`.
    Pose(Box<SixRChain>),
}

/// Why an arm without redundancy cannot be solved: its closed form is
/// degenerate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FiniteError {
    /// The 3R positioning arm is degenerate.
    #[error(transparent)]
    Spatial(#[from] SpatialError),
    /// The 6R arm is degenerate: neither the closed form of three axes
    /// through a point nor the general elimination accepts it.
    #[error("joint: degenerate kinematics: the 6R arm the joints act as has neither three axes through a point nor a chain the general 6R elimination accepts")]
    DegenerateSixR,
}

impl FiniteSolver {
    /// The solver of `robot`, which must have exactly as many joints as its
    /// task has dimensions.
    ///
    /// # Panics
    /// If the robot has redundancy.
    pub fn new(robot: &Robot) -> Result<FiniteSolver, FiniteError> {
        assert_eq!(robot.redundancy(), 0, "an arm without redundancy");
        let kind = match robot.task() {
            TaskKind::PlanarPosition | TaskKind::PlanarPose => Kind::Planar {
                lengths: robot.kinematics().lengths(),
                pose: robot.task().has_orientation(),
            },
            TaskKind::SpatialPosition => {
                let c = |j: usize| robot.kinematics().joints()[j].transform(0.0);
                Kind::Spatial(Box::new(SpatialSolver::non_redundant(
                    [c(0), c(1), c(2)],
                    robot.reach(),
                )?))
            }
            TaskKind::SpatialPose => {
                let mut links = [Isometry3::identity(); 7];
                for (l, j) in links[1..].iter_mut().zip(robot.kinematics().joints()) {
                    *l = j.transform(0.0);
                }
                match SphericalSixR::new(links, robot.reach()) {
                    Some(s) => Kind::Spherical(Box::new(s)),
                    None => Kind::Pose(Box::new(
                        SixRChain::new(links).map_err(|_| FiniteError::DegenerateSixR)?,
                    )),
                }
            }
        };
        Ok(FiniteSolver {
            kind,
            limits: robot.limits().to_vec(),
        })
    }

    /// The pre-image of a task point in the ray frame: position `(r, 0, z)`
    /// (planar tasks: `(r, 0)`), orientation `phi` (planar pose) or `rot`
    /// (spatial pose).
    pub fn at(&self, r: f64, z: f64, phi: f64, rot: &UnitQuaternion<f64>) -> FinitePreimage<'_> {
        let configurations = match &self.kind {
            Kind::Planar { lengths, pose } => planar_solutions(lengths, *pose, r, phi),
            Kind::Spatial(s) => s
                .non_redundant_solutions(&Vector3::new(r, 0.0, z))
                .iter()
                .map(|t| joints(t))
                .collect(),
            Kind::Spherical(s) => s
                .solve(&Isometry3::from_parts(Vector3::new(r, 0.0, z).into(), *rot))
                .iter()
                .map(|t| joints(t))
                .collect(),
            Kind::Pose(chain) => chain
                .solve(&Isometry3::from_parts(Vector3::new(r, 0.0, z).into(), *rot))
                .iter()
                .map(|t| joints(t))
                .collect(),
        };
        FinitePreimage {
            limits: &self.limits,
            configurations,
        }
    }
}

/// A configuration as [`Joints`] (entries past its length 0).
fn joints(t: &[f64]) -> Joints {
    let mut theta = [0.0; MAX_JOINTS];
    theta[..t.len()].copy_from_slice(t);
    theta
}

/// The finite pre-image of one task point.
#[derive(Debug, Clone)]
pub struct FinitePreimage<'a> {
    limits: &'a [Arc],
    configurations: Vec<Joints>,
}

impl FinitePreimage<'_> {
    /// The configurations (entries past `n` unused).
    pub fn configurations(&self) -> &[Joints] {
        &self.configurations
    }
}

impl TaskPreimage for FinitePreimage<'_> {
    fn reachable(&self) -> bool {
        !self.configurations.is_empty()
    }

    /// The angles of joint `i` of the configurations, as points.
    fn projection(&self, joint: usize) -> ArcSet {
        ArcSet::from_arcs(self.configurations.iter().map(|c| Arc::point(c[joint])))
    }

    /// Only a zero-width limit at one of the configurations' angles (within
    /// [`HELD_TOL`]) lies in a finite projection.
    fn covers(&self, joint: usize, limit: Arc) -> bool {
        limit.width() == 0.0
            && self
                .configurations
                .iter()
                .any(|c| circ_dist(c[joint], limit.start()) <= HELD_TOL)
    }

    fn base_angles_within_limits(&self, _need_range: bool) -> ArcSet {
        ArcSet::from_arcs(
            self.configurations
                .iter()
                .filter(|c| limit_margin(&c[..], self.limits) >= 0.0)
                .map(|c| Arc::point(c[0])),
        )
    }
}

/// Every configuration of a planar arm without redundancy reaching `(r, 0)`
/// (orientation `phi` for a pose task): the 2R elbow `cos theta_2 = (|w|^2 -
/// l_1^2 - l_2^2) / (2 l_1 l_2)` on both branches, `theta_1 = arg w - atan2(l_2
/// sin theta_2, l_1 + l_2 cos theta_2)`, for the wrist `w = x - l_3 e^{i phi}`
/// and `theta_3 = phi - theta_1 - theta_2` of a pose task (`w = x` otherwise).
fn planar_solutions(lengths: &[f64], pose: bool, r: f64, phi: f64) -> Vec<Joints> {
    let (l1, l2) = (lengths[0], lengths[1]);
    let (wx, wy) = if pose {
        let l3 = lengths[2];
        (r - l3 * phi.cos(), -l3 * phi.sin())
    } else {
        (r, 0.0)
    };
    let w2 = wx * wx + wy * wy;
    let c2 = (w2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
    if c2.is_nan() || c2.abs() > 1.0 {
        return Vec::new();
    }
    let a2 = c2.acos();
    let branches: &[f64] = if a2 == 0.0 { &[0.0] } else { &[a2, -a2] };
    branches
        .iter()
        .map(|&t2| {
            let t1 = wy.atan2(wx) - (l2 * t2.sin()).atan2(l1 + l2 * t2.cos());
            let mut theta = [0.0; MAX_JOINTS];
            theta[0] = t1;
            theta[1] = t2;
            if pose {
                theta[2] = phi - t1 - t2;
            }
            theta
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_kinematics::{DhJoint, DhRobot};

    fn reduced(task: TaskKind, rows: &[(f64, f64, f64)]) -> Robot {
        let n = rows.len();
        Robot::reduced(
            DhRobot::new(
                rows.iter()
                    .map(|&(a, l, d)| DhJoint { alpha: a, l, d })
                    .collect(),
            ),
            task,
            vec![Arc::FULL; n],
            (0..n).collect(),
        )
    }

    /// Every configuration reaches the target, for every task kind.
    #[test]
    fn every_configuration_reaches_the_point() {
        let cases = [
            (
                TaskKind::PlanarPosition,
                vec![(0.0, 0.7, 0.0), (0.0, 0.4, 0.0)],
            ),
            (
                TaskKind::PlanarPose,
                vec![(0.0, 0.7, 0.0), (0.0, 0.4, 0.0), (0.0, 0.3, 0.0)],
            ),
            (
                TaskKind::SpatialPosition,
                vec![(1.2, 0.5, 0.3), (-0.7, 0.8, 0.1), (0.4, 0.6, -0.2)],
            ),
            (
                TaskKind::SpatialPose,
                vec![
                    (1.2, 0.5, 0.3),
                    (-0.7, 0.8, 0.1),
                    (0.4, 0.6, -0.2),
                    (0.9, 0.2, 0.4),
                    (-1.1, 0.3, 0.1),
                    (0.5, 0.1, 0.2),
                ],
            ),
        ];
        for (task, rows) in cases {
            let robot = reduced(task, &rows);
            let solver = FiniteSolver::new(&robot).expect("not degenerate");
            let n = rows.len();
            for k in 0..10 {
                let theta: Vec<f64> = (0..n)
                    .map(|j| ((3 * k + 5 * j) as f64).sin() * 2.5)
                    .collect();
                let t = robot.kinematics().forward(&theta);
                let p = t.translation.vector;
                // The ray frame: turn the pose about z so that y = 0.
                let beta = p.y.atan2(p.x);
                let back = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -beta);
                let rot = back * t.rotation;
                let phi = theta.iter().sum::<f64>() - beta;
                let pre = solver.at(p.x.hypot(p.y), p.z, phi, &rot);
                assert!(pre.reachable(), "{task}: a reached point is reachable");
                let mut found = false;
                for c in pre.configurations() {
                    let mut q: Vec<f64> = c[..n].to_vec();
                    q[0] += beta;
                    let u = robot.kinematics().forward(&q);
                    assert!((u.translation.vector - p).norm() < 1e-8, "{task}");
                    if task.has_orientation() {
                        let planar_phi: f64 = q.iter().sum();
                        if task.is_planar() {
                            assert!(circ_dist(planar_phi, theta.iter().sum()) < 1e-8, "{task}");
                        } else {
                            assert!(u.rotation.angle_to(&t.rotation) < 1e-8, "{task}");
                        }
                    }
                    found |= (0..n).all(|j| circ_dist(q[j], theta[j]) < 1e-6);
                }
                assert!(
                    found,
                    "{task}: the configuration drawn is among the solutions"
                );
            }
        }
    }
}
