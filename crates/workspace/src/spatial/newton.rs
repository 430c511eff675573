//! Newton's method onto the pre-image of a position, shared by the steps
//! that leave the rows (`held.rs`, `patch.rs`): the chain `p(theta) =
//! Rz(theta_1) K_1 ... Rz(theta_n) K_n 0` of the rows, its position Jacobian
//! with columns `z_{i-1} x (p - o_{i-1})`, and the minimal-norm correction
//!
//! `theta <- theta + J^T (J J^T)^-1 (x - p(theta))`,
//!
//! the column of a held joint set to 0 (so it does not move; with three
//! joints left for three equations this is Newton's method on them).

use crate::curve::Joints;
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Vector3};

/// Newton steps of [`onto_preimage`].
const NEWTON_STEPS: usize = 12;

/// A joint's axis `z_{i-1}` and a point on it, `o_{i-1}` (base frame).
type JointAxis = (Vector3<f64>, Vector3<f64>);

/// The position of the chain `Rz(theta_1) K_1 ... Rz(theta_n) K_n` at the
/// origin of its last frame, and the joints' axes.
fn chain_position(consts: &[Isometry3<f64>], theta: &Joints) -> (Vector3<f64>, Vec<JointAxis>) {
    let mut frame = Isometry3::identity();
    let mut axes = Vec::with_capacity(consts.len());
    for (k, c) in consts.iter().enumerate() {
        axes.push((frame.rotation * Vector3::z(), frame.translation.vector));
        frame = frame * Isometry3::rotation(Vector3::z() * theta[k]) * c;
    }
    (frame.translation.vector, axes)
}

/// The `3 x n` position Jacobian of the chain at `theta` (the column of
/// `held`, if any, 0) and its position.
pub(super) fn jacobian(
    consts: &[Isometry3<f64>],
    theta: &Joints,
    held: Option<usize>,
) -> (Vector3<f64>, DMatrix<f64>) {
    let (p, axes) = chain_position(consts, theta);
    let n = consts.len();
    let mut jac = DMatrix::zeros(3, n);
    for (k, (z, o)) in axes.iter().enumerate() {
        if Some(k) != held {
            let c = z.cross(&(p - o));
            jac.set_column(k, &DVector::from_column_slice(c.as_slice()));
        }
    }
    (p, jac)
}

/// `J^T (J J^T)^-1 v`, or `None` where `J J^T` is singular.
pub(super) fn min_norm(jac: &DMatrix<f64>, v: &Vector3<f64>) -> Option<DVector<f64>> {
    let jjt = jac * jac.transpose();
    let m = Matrix3::from_iterator(jjt.iter().copied());
    let y = m.lu().solve(v)?;
    Some(jac.transpose() * DVector::from_column_slice(y.as_slice()))
}

/// The configuration near `theta` on the pre-image of `target` (Newton's
/// minimal-norm steps, joint `held` kept where it is), within `tol`, or
/// `None`.
pub(super) fn onto_preimage(
    consts: &[Isometry3<f64>],
    theta: &Joints,
    target: &Vector3<f64>,
    tol: f64,
    held: Option<usize>,
) -> Option<Joints> {
    let n = consts.len();
    let mut q = *theta;
    for _ in 0..NEWTON_STEPS {
        let (p, jac) = jacobian(consts, &q, held);
        let e = target - p;
        if e.norm() <= tol {
            return Some(q);
        }
        let step = min_norm(&jac, &e)?;
        for k in 0..n {
            q[k] += step[k];
        }
    }
    let (p, _) = chain_position(consts, &q);
    ((target - p).norm() <= tol).then_some(q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::MAX_JOINTS;
    use ftw_kinematics::{DhJoint, DhRobot};

    #[test]
    fn the_chain_position_is_the_forward_kinematics() {
        let robot = DhRobot::new(
            [
                (0.1f64, 0.0, -0.29),
                (-53.0, 0.48, 0.0),
                (-89.0, 0.76, 0.05),
                (68.0, 0.95, 1.0),
            ]
            .iter()
            .map(|&(a, l, d)| DhJoint {
                alpha: a.to_radians(),
                l,
                d,
            })
            .collect(),
        );
        let c: Vec<Isometry3<f64>> = robot.joints().iter().map(|j| j.transform(0.0)).collect();
        let mut q = [0.0; MAX_JOINTS];
        q[..4].copy_from_slice(&[0.3, -1.2, 0.7, 2.1]);
        let fk = robot.forward(&q[..4]).translation.vector;
        let (p, _) = chain_position(&c, &q);
        assert!((p - fk).norm() < 1e-14, "{p} against {fk}");
    }
}
