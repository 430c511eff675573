//! The position chain of a DH robot with fixed-size types: the kinematics of
//! the spatial oracle, built on [`DhJoint::transform`] alone (nothing of the
//! solver's rows, quartic or graph) and without allocation, since the oracle
//! evaluates it millions of times.

use ftw_kinematics::{DhJoint, DhRobot};
use nalgebra::{Isometry3, SMatrix, Vector3};

/// Most joints handled here (the solver's [`ftw_workspace::spatial::MAX_JOINTS`]).
pub(crate) const MAX_N: usize = ftw_workspace::spatial::MAX_JOINTS;

/// The position chain of a DH robot, evaluated with fixed-size types (the
/// oracle calls it millions of times). Built on [`DhJoint::transform`] and
/// checked against [`DhRobot::forward`] and [`DhRobot::task_jacobian`] in
/// `spatial::preimages::fixed_size_kinematics_match_dh_robot`.
pub(crate) struct Arm {
    joints: Vec<DhJoint>,
}

impl Arm {
    pub(crate) fn new(kin: &DhRobot) -> Arm {
        assert!(kin.dof() <= MAX_N);
        Arm {
            joints: kin.joints().to_vec(),
        }
    }

    fn n(&self) -> usize {
        self.joints.len()
    }

    /// Origin of frame `n` in frame 0.
    pub(crate) fn position(&self, theta: &[f64]) -> Vector3<f64> {
        let mut t = Isometry3::identity();
        for (j, &q) in self.joints.iter().zip(theta) {
            t *= j.transform(q);
        }
        t.translation.vector
    }

    /// Origin of frame `n` and the position Jacobian (columns past `n` zero):
    /// column `i` is `z_{i-1} x (p_n - p_{i-1})`.
    pub(crate) fn jacobian(&self, theta: &[f64]) -> (Vector3<f64>, SMatrix<f64, 3, MAX_N>) {
        let n = self.n();
        let mut t = Isometry3::identity();
        let mut axes = [Vector3::zeros(); MAX_N];
        let mut origins = [Vector3::zeros(); MAX_N];
        for i in 0..n {
            axes[i] = t.rotation * Vector3::z();
            origins[i] = t.translation.vector;
            t *= self.joints[i].transform(theta[i]);
        }
        let p = t.translation.vector;
        let mut jac = SMatrix::<f64, 3, MAX_N>::zeros();
        for i in 0..n {
            jac.set_column(i, &axes[i].cross(&(p - origins[i])));
        }
        (p, jac)
    }
}
