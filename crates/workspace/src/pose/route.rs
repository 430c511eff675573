//! The choice of the route for a spatial-pose arm, and the pre-image that
//! answers on it.
//!
//! The spherical-wrist route ([`WristSolver`]) applies where the last three
//! joints form an orthogonal spherical wrist, and is then always taken (it
//! is exact in the wrist); any other 7-joint arm takes the general route
//! ([`GeneralPoseSolver`]), any other 8-joint arm the general route with an
//! outer sampled joint ([`SampledPoseSolver`]); other arms are rejected by
//! name ([`PoseError::GeneralRouteJoints`]), never estimated approximately.
//! The two types here only dispatch.

use super::general::{
    GeneralPosePreimage, GeneralPoseSolver, SampledPosePreimage, SampledPoseSolver, GENERAL_JOINTS,
    SAMPLED_JOINTS,
};
use super::wrist::{WristPreimage, WristSolver};
use super::PoseError;
use crate::arc::{Arc, ArcSet};
use crate::conditions::TaskPreimage;
use crate::curve::Joints;
use crate::robot::Robot;
use crate::spatial::PointCost;
use nalgebra::UnitQuaternion;

/// The cell-independent solver of a spatial-pose arm: the spherical-wrist
/// route ([`WristSolver`]) when the last three joints form an orthogonal
/// spherical wrist, else, for 7 joints, the general route
/// ([`GeneralPoseSolver`], a swept joint and a 6R row solver), for 8 joints
/// the general route under an outer sampled joint ([`SampledPoseSolver`]).
#[derive(Debug, Clone)]
pub struct PoseSolver {
    route: Route,
}

#[derive(Debug, Clone)]
enum Route {
    Wrist(Box<WristSolver>),
    General(Box<GeneralPoseSolver>),
    Sampled(Box<SampledPoseSolver>),
}

impl PoseSolver {
    /// The solver for a spatial-pose robot, or why its kinematics are outside
    /// the classes this estimator handles (module notes): the spherical-wrist
    /// route where it applies (unchanged), the general route for any other
    /// 7-joint arm, the sampled general route for any other 8-joint arm,
    /// [`PoseError::GeneralRouteJoints`] for other arms with more joints.
    pub fn new(robot: &Robot) -> Result<PoseSolver, PoseError> {
        let n = robot.dof();
        match WristSolver::new(robot) {
            Ok(s) => Ok(PoseSolver {
                route: Route::Wrist(Box::new(s)),
            }),
            Err(e @ PoseError::NotSphericalWrist { .. }) => {
                if n == GENERAL_JOINTS || n == SAMPLED_JOINTS {
                    PoseSolver::general(robot)
                } else {
                    Err(PoseError::GeneralRouteJoints {
                        joints: n,
                        wrist: Some(Box::new(e)),
                    })
                }
            }
            Err(e) => Err(e),
        }
    }

    /// The general route for any 7-joint arm and the sampled general route
    /// for any 8-joint arm, spherical wrist or not (for comparisons of the
    /// routes); [`PoseError::GeneralRouteJoints`] for other arms.
    pub fn general(robot: &Robot) -> Result<PoseSolver, PoseError> {
        let route = if robot.dof() == SAMPLED_JOINTS {
            Route::Sampled(Box::new(SampledPoseSolver::new(robot)?))
        } else {
            Route::General(Box::new(GeneralPoseSolver::new(robot)?))
        };
        Ok(PoseSolver { route })
    }

    /// True when a general route (7 joints, or 8 with an outer sampled
    /// joint) is taken.
    pub fn is_general(&self) -> bool {
        !matches!(self.route, Route::Wrist(_))
    }

    /// The swept joint (0-based) of the general route (of every sample's 7R
    /// chain on the sampled route); `None` on the wrist route.
    pub fn swept_joint(&self) -> Option<usize> {
        match &self.route {
            Route::General(g) => Some(g.swept_joint()),
            Route::Sampled(g) => Some(g.swept_joint()),
            Route::Wrist(_) => None,
        }
    }

    /// The outer sampled joint (0-based) of the sampled general route
    /// (8 joints); `None` on the other routes.
    pub fn outer_joint(&self) -> Option<usize> {
        match &self.route {
            Route::Sampled(g) => Some(g.outer_joint()),
            _ => None,
        }
    }

    /// The pre-image of the pose `(r, 0, z)` with orientation `rot` (ray frame).
    pub fn at(&self, r: f64, z: f64, rot: &UnitQuaternion<f64>) -> PosePreimage<'_> {
        PosePreimage {
            route: match &self.route {
                Route::Wrist(s) => PreimageRoute::Wrist(s.at(r, z, rot)),
                Route::General(s) => PreimageRoute::General(s.at(r, z, rot)),
                Route::Sampled(s) => PreimageRoute::Sampled(s.at(r, z, rot)),
            },
        }
    }
}

/// The pre-image `f^-1(x)` of one spatial pose (ray frame), on the route of
/// its [`PoseSolver`].
#[derive(Debug)]
pub struct PosePreimage<'a> {
    route: PreimageRoute<'a>,
}

#[derive(Debug)]
enum PreimageRoute<'a> {
    Wrist(WristPreimage<'a>),
    General(GeneralPosePreimage<'a>),
    Sampled(SampledPosePreimage<'a>),
}

impl PosePreimage<'_> {
    /// The self-motion manifolds as joint-space point sets (every vertex of
    /// the pre-image graph, grouped by manifold).
    pub fn manifolds(&self) -> Vec<Vec<Joints>> {
        match &self.route {
            PreimageRoute::Wrist(p) => p.manifolds(),
            PreimageRoute::General(p) => p.manifolds(),
            PreimageRoute::Sampled(p) => p.manifolds(),
        }
    }

    /// Number of self-motion manifolds.
    pub fn manifold_count(&self) -> usize {
        match &self.route {
            PreimageRoute::Wrist(p) => p.manifold_count(),
            PreimageRoute::General(p) => p.manifold_count(),
            PreimageRoute::Sampled(p) => p.manifold_count(),
        }
    }

    /// Cost of this point (rows, extra rows, vertices, manifolds).
    pub fn cost(&self) -> PointCost {
        match &self.route {
            PreimageRoute::Wrist(p) => p.cost(),
            PreimageRoute::General(p) => p.cost(),
            PreimageRoute::Sampled(p) => p.cost(),
        }
    }

    /// `P_i` with every extreme refined on the curve; for comparisons with
    /// an oracle.
    pub fn refined_projection(&self, joint: usize) -> ArcSet {
        match &self.route {
            PreimageRoute::Wrist(p) => p.refined_projection(joint),
            PreimageRoute::General(p) => p.refined_projection(joint),
            PreimageRoute::Sampled(p) => p.refined_projection(joint),
        }
    }
}

impl TaskPreimage for PosePreimage<'_> {
    fn reachable(&self) -> bool {
        match &self.route {
            PreimageRoute::Wrist(p) => p.reachable(),
            PreimageRoute::General(p) => p.reachable(),
            PreimageRoute::Sampled(p) => p.reachable(),
        }
    }

    fn projection(&self, joint: usize) -> ArcSet {
        match &self.route {
            PreimageRoute::Wrist(p) => p.projection(joint),
            PreimageRoute::General(p) => p.projection(joint),
            PreimageRoute::Sampled(p) => p.projection(joint),
        }
    }

    fn covers(&self, joint: usize, limit: Arc) -> bool {
        match &self.route {
            PreimageRoute::Wrist(p) => p.covers(joint, limit),
            PreimageRoute::General(p) => p.covers(joint, limit),
            PreimageRoute::Sampled(p) => p.covers(joint, limit),
        }
    }

    fn base_angles_within_limits(&self, need_range: bool) -> ArcSet {
        match &self.route {
            PreimageRoute::Wrist(p) => p.base_angles_within_limits(need_range),
            PreimageRoute::General(p) => p.base_angles_within_limits(need_range),
            PreimageRoute::Sampled(p) => p.base_angles_within_limits(need_range),
        }
    }

    fn base_angles_for_c1(&self, a1: Arc) -> ArcSet {
        match &self.route {
            PreimageRoute::Wrist(p) => p.base_angles_for_c1(a1),
            PreimageRoute::General(p) => p.base_angles_for_c1(a1),
            PreimageRoute::Sampled(p) => p.base_angles_for_c1(a1),
        }
    }

    fn misses_a_limit(&self, limits: &[Arc], failure_prone: &[usize]) -> bool {
        match &self.route {
            PreimageRoute::Wrist(p) => p.misses_a_limit(limits, failure_prone),
            PreimageRoute::General(p) => p.misses_a_limit(limits, failure_prone),
            PreimageRoute::Sampled(p) => p.misses_a_limit(limits, failure_prone),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_arms::wrist_arm as arm;
    use super::super::MAX_POSE_JOINTS;
    use super::*;
    use ftw_kinematics::{DhJoint, DhRobot, TaskKind};

    #[test]
    fn too_many_joints_are_rejected_not_a_panic() {
        let rows = vec![
            DhJoint {
                alpha: 0.5,
                l: 0.3,
                d: 0.1
            };
            MAX_POSE_JOINTS + 1
        ];
        let n = rows.len();
        let robot = Robot::new(
            DhRobot::new(rows),
            TaskKind::SpatialPose,
            vec![Arc::FULL; n],
            Robot::all_joints(n),
        )
        .expect("valid robot");
        assert_eq!(
            PoseSolver::new(&robot).unwrap_err(),
            PoseError::JointCount(n)
        );
    }

    #[test]
    fn seven_joint_arms_without_a_spherical_wrist_take_the_general_route() {
        let wrist = PoseSolver::new(&arm(vec![Arc::FULL; 7])).expect("spherical wrist");
        assert!(!wrist.is_general());
        for (row, field) in [(5, "l"), (4, "alpha")] {
            let mut rows = arm(vec![Arc::FULL; 7]).kinematics().joints().to_vec();
            if field == "l" {
                rows[row].l = 0.1;
            } else {
                rows[row].alpha = 0.5;
            }
            let robot = Robot::new(
                DhRobot::new(rows),
                TaskKind::SpatialPose,
                vec![Arc::FULL; 7],
                Robot::all_joints(7),
            )
            .unwrap();
            // The wrist route still names the defect; the pose solver routes.
            let e = WristSolver::new(&robot).unwrap_err();
            assert!(
                e.to_string()
                    .starts_with(&format!("joint[{}].{field}: ", row + 1)),
                "{e}"
            );
            assert!(PoseSolver::new(&robot).expect("general route").is_general());
        }
    }

    #[test]
    fn eight_joint_arms_without_a_spherical_wrist_take_the_sampled_route() {
        let mut rows = arm(vec![Arc::FULL; 7]).kinematics().joints().to_vec();
        rows.insert(
            2,
            DhJoint {
                alpha: 0.7,
                l: 0.3,
                d: 0.1,
            },
        );
        let eight = |rows: Vec<DhJoint>| {
            Robot::new(
                DhRobot::new(rows),
                TaskKind::SpatialPose,
                vec![Arc::FULL; 8],
                Robot::all_joints(8),
            )
            .unwrap()
        };
        // With the spherical wrist kept, the wrist route (unchanged).
        let wrist = PoseSolver::new(&eight(rows.clone())).expect("spherical wrist");
        assert!(!wrist.is_general() && wrist.outer_joint().is_none());
        rows[6].l = 0.1;
        let robot = eight(rows);
        // The wrist route still names the defect; the pose solver routes.
        let e = WristSolver::new(&robot).unwrap_err();
        assert!(e.to_string().starts_with("joint[7].l: "), "{e}");
        let s = PoseSolver::new(&robot).expect("sampled general route");
        assert!(s.is_general());
        let (o, k) = (s.outer_joint().expect("outer"), s.swept_joint().unwrap());
        assert!(o != 0 && k != 0 && o != k && o < 8 && k < 8, "{o} {k}");
        // The general routes' own constructors name the joint counts they cover.
        let msg = GeneralPoseSolver::<ftw_kinematics::SixRChain>::new(&robot)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains(
                "cover 7 joints (DOR = 1) and 8 joints (DOR = 2, an outer sampled joint), got 8"
            ),
            "{msg}"
        );
    }
}
