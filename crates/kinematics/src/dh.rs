//! The DH robot model and its forward kinematics.
//!
//! A [`DhJoint`] is one row `(alpha, l, d)` of the standard convention
//! `T_{i-1,i}(theta) = Rz(theta) Tz(d) Tx(l) Rx(alpha)` (DESIGN.md section 1); a
//! [`DhRobot`] is the rows, base first, with [`DhRobot::forward`] and
//! [`DhRobot::frames`] as the products of their transforms. Plain data (serde), read
//! from robot files; a planar arm is the special case `alpha = d = 0`.
//!
//! Key decision: revolute joints only, and no joint-angle offsets or limits in the
//! model. An angle offset is a shift of `theta`, and limits and failures belong to
//! `ftw-workspace`, so the model stays the few numbers every other crate agrees on.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// One revolute joint and the link that follows it, as a standard DH row.
///
/// The homogeneous transform from frame `i-1` to frame `i` is
/// `T_{i-1,i}(theta) = Rz(theta) Tz(d) Tx(l) Rx(alpha)` (DESIGN.md section 1).
/// Angles in radians, lengths in metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DhJoint {
    /// Link twist `alpha_i` (radians), the rotation about `x_i`.
    pub alpha: f64,
    /// Link length `l_i` (the DH `a_i`, metres), the offset along `x_i`.
    pub l: f64,
    /// Link offset `d_i` (metres), the offset along `z_{i-1}`.
    pub d: f64,
}

impl DhJoint {
    /// A planar joint: `alpha = d = 0`, link length `l`.
    pub fn planar(l: f64) -> Self {
        DhJoint {
            alpha: 0.0,
            l,
            d: 0.0,
        }
    }

    /// `T_{i-1,i}(theta) = Rz(theta) Tz(d) Tx(l) Rx(alpha)`.
    pub fn transform(&self, theta: f64) -> Isometry3<f64> {
        let (s, c) = theta.sin_cos();
        let translation = Translation3::new(self.l * c, self.l * s, self.d);
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), self.alpha);
        Isometry3::from_parts(translation, rotation)
    }

    /// Upper bound of the distance this link adds to the reach: `sqrt(l^2 + d^2)`.
    pub fn reach(&self) -> f64 {
        self.l.hypot(self.d)
    }
}

/// A serial robot of revolute joints, base first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DhRobot {
    joints: Vec<DhJoint>,
}

impl DhRobot {
    /// A robot from its DH rows, base first.
    pub fn new(joints: Vec<DhJoint>) -> Self {
        DhRobot { joints }
    }

    /// A planar robot with the given link lengths.
    pub fn planar(lengths: &[f64]) -> Self {
        DhRobot::new(lengths.iter().map(|&l| DhJoint::planar(l)).collect())
    }

    /// The DH rows, base first.
    pub fn joints(&self) -> &[DhJoint] {
        &self.joints
    }

    /// Number of joints `n`.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Link lengths `l_i`.
    pub fn lengths(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.l).collect()
    }

    /// True when every twist and offset is zero: the arm moves in the x-y plane.
    pub fn is_planar(&self) -> bool {
        self.joints.iter().all(|j| j.alpha == 0.0 && j.d == 0.0)
    }

    /// Reach `R = sum_i sqrt(l_i^2 + d_i^2)`, an upper bound of the end
    /// effector's distance from the base origin (DESIGN.md section 3).
    pub fn reach(&self) -> f64 {
        self.joints.iter().map(DhJoint::reach).sum()
    }

    /// Forward kinematics: the pose of frame `n` in frame 0,
    /// `T_{0,n} = prod_i T_{i-1,i}(theta_i)`.
    ///
    /// # Panics
    /// If `theta.len() != self.dof()`.
    pub fn forward(&self, theta: &[f64]) -> Isometry3<f64> {
        assert_eq!(theta.len(), self.dof(), "one joint angle per joint");
        self.joints
            .iter()
            .zip(theta)
            .fold(Isometry3::identity(), |t, (j, &q)| t * j.transform(q))
    }

    /// The poses of frames `0..=n` in frame 0 (`frames[0]` is the identity).
    ///
    /// # Panics
    /// If `theta.len() != self.dof()`.
    pub fn frames(&self, theta: &[f64]) -> Vec<Isometry3<f64>> {
        assert_eq!(theta.len(), self.dof(), "one joint angle per joint");
        let mut frames = Vec::with_capacity(self.dof() + 1);
        let mut t = Isometry3::identity();
        frames.push(t);
        for (j, &q) in self.joints.iter().zip(theta) {
            t *= j.transform(q);
            frames.push(t);
        }
        frames
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angle::wrap_to_pi;
    use crate::test_support::{angles, planar_robot_with_angles, robot_with_angles};
    use crate::TaskKind;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    /// Rounding tolerance for positions, per metre of reach.
    const TOL: f64 = 1e-12;

    #[test]
    fn two_link_planar_forward_matches_closed_form() {
        let (l1, l2, t1, t2) = (0.7, 0.4, 0.3, -1.1);
        let pose = DhRobot::planar(&[l1, l2]).forward(&[t1, t2]);
        let p = pose.translation.vector;
        let expected = Vector3::new(
            l1 * t1.cos() + l2 * (t1 + t2).cos(),
            l1 * t1.sin() + l2 * (t1 + t2).sin(),
            0.0,
        );
        assert!((p - expected).norm() < TOL, "{p} vs {expected}");
        assert!((pose.rotation.angle() - (t1 + t2).abs()).abs() < TOL);
    }

    #[test]
    fn stretched_planar_arm_attains_reach() {
        let robot = DhRobot::planar(&[0.5, 0.3, 0.2]);
        let p = robot.forward(&[0.0; 3]).translation.vector;
        assert!((p.norm() - robot.reach()).abs() < TOL);
    }

    #[test]
    fn single_joint_transform_follows_dh_convention() {
        // Rz(theta) Tz(d) Tx(l) Rx(alpha) applied to the origin and the axes.
        let joint = DhJoint {
            alpha: 0.4,
            l: 0.6,
            d: -0.3,
        };
        let theta = 1.2f64;
        let t = joint.transform(theta);
        let (s, c) = theta.sin_cos();
        let (sa, ca) = joint.alpha.sin_cos();
        assert!((t.translation.vector - Vector3::new(0.6 * c, 0.6 * s, -0.3)).norm() < TOL);
        assert!((t.rotation * Vector3::x() - Vector3::new(c, s, 0.0)).norm() < TOL);
        let z = Vector3::new(s * sa, -c * sa, ca);
        assert!((t.rotation * Vector3::z() - z).norm() < TOL);
    }

    proptest! {
        #[test]
        fn frames_start_at_base_and_end_at_forward((robot, theta) in robot_with_angles(3..=8)) {
            let frames = robot.frames(&theta);
            prop_assert_eq!(frames.len(), robot.dof() + 1);
            prop_assert_eq!(frames[0], Isometry3::identity());
            prop_assert_eq!(frames[robot.dof()], robot.forward(&theta));
        }

        #[test]
        fn rotation_about_joint1_rotates_end_effector(
            (robot, theta) in robot_with_angles(3..=8),
            beta in -PI..PI,
        ) {
            let mut shifted = theta.clone();
            shifted[0] += beta;
            let rz = Isometry3::rotation(Vector3::z() * beta);
            let expected = rz * robot.forward(&theta);
            let actual = robot.forward(&shifted);
            let dp = (actual.translation.vector - expected.translation.vector).norm();
            prop_assert!(dp < TOL * (1.0 + robot.reach()), "position off by {dp}");
            let dr = actual.rotation.angle_to(&expected.rotation);
            prop_assert!(dr < 1e-9, "orientation off by {dr}");
        }

        #[test]
        fn planar_robot_stays_in_plane_and_turns_by_joint_sum(
            (robot, theta) in planar_robot_with_angles(1..=8),
        ) {
            let pose = robot.forward(&theta);
            prop_assert!(pose.translation.vector.z.abs() < TOL * (1.0 + robot.reach()));
            let sum: f64 = theta.iter().sum();
            let expected = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), sum);
            prop_assert!(pose.rotation.angle_to(&expected) < 1e-9);
            let phi = robot.task_point(TaskKind::PlanarPose, &theta)[2];
            prop_assert!(-PI < phi && phi <= PI);
            prop_assert!(wrap_to_pi(phi - sum).abs() < 1e-9, "phi {phi}, sum {sum}");
        }

        #[test]
        fn end_effector_distance_is_at_most_reach((robot, theta) in robot_with_angles(1..=8)) {
            let distance = robot.forward(&theta).translation.vector.norm();
            prop_assert!(distance <= robot.reach() * (1.0 + TOL), "{distance} > {}", robot.reach());
        }

        #[test]
        fn forward_is_periodic_in_every_joint(
            (robot, theta) in robot_with_angles(3..=8),
            turns in angles(8),
        ) {
            // Shift each joint by a whole number of turns (-1, 0 or 1).
            let shifted: Vec<f64> = theta
                .iter()
                .zip(&turns)
                .map(|(q, t)| q + (t / (2.0 * PI)).round() * 2.0 * PI)
                .collect();
            let (a, b) = (robot.forward(&theta), robot.forward(&shifted));
            prop_assert!((a.translation.vector - b.translation.vector).norm() < 1e-9 * (1.0 + robot.reach()));
            prop_assert!(a.rotation.angle_to(&b.rotation) < 1e-9);
        }
    }
}
