//! The DH robot model and its forward kinematics.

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
