//! Differential kinematics: the geometric Jacobian and the task map `x = f(theta)`
//! with its Jacobian for each [`TaskKind`].
//!
//! [`DhRobot::geometric_jacobian`] is the `6 x n` twist Jacobian `[v; omega]` from
//! the joint frames; [`DhRobot::task_jacobian`] selects its rows for a task, and
//! [`DhRobot::task_point`] is the task map itself. Key decision (crate documentation):
//! the orientation rows are angular velocities, not derivatives of the rotation vector
//! of `task_point`, so the null space is the self-motion with no singularity of the
//! parameterization.

use nalgebra::{DMatrix, DVector, Matrix6xX, Vector3};

use crate::angle::wrap_to_pi;
use crate::{DhRobot, TaskKind};

impl DhRobot {
    /// The geometric Jacobian `J(theta)` (6 x n) in the base frame: the end-effector
    /// twist is `[v; omega] = J(theta) * theta_dot`, with `v` the linear velocity of the
    /// origin of frame `n` and `omega` the angular velocity of frame `n`.
    ///
    /// For revolute joints, column `i` (1-based) is
    /// `J_i = [z_{i-1} x (p_n - p_{i-1}); z_{i-1}]`, where `z_{i-1}` and `p_{i-1}` are the
    /// z-axis and origin of frame `i-1` (the axis joint `i` rotates about) and `p_n` the
    /// origin of frame `n`, all in frame 0.
    ///
    /// # Panics
    /// If `theta.len() != self.dof()`.
    pub fn geometric_jacobian(&self, theta: &[f64]) -> Matrix6xX<f64> {
        let frames = self.frames(theta);
        let p_n = frames[self.dof()].translation.vector;
        let mut jacobian = Matrix6xX::zeros(self.dof());
        for (i, frame) in frames[..self.dof()].iter().enumerate() {
            let z = frame.rotation * Vector3::z();
            let linear = z.cross(&(p_n - frame.translation.vector));
            jacobian.fixed_view_mut::<3, 1>(0, i).copy_from(&linear);
            jacobian.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        jacobian
    }

    /// The task Jacobian (m x n): the rows of [`DhRobot::geometric_jacobian`] that the
    /// task constrains, `x_dot = J_task(theta) * theta_dot`.
    ///
    /// | task | rows |
    /// | --- | --- |
    /// | planar-position | `(v_x, v_y)` |
    /// | planar-pose | `(v_x, v_y, omega_z)` |
    /// | spatial-position | `(v_x, v_y, v_z)` |
    /// | spatial-pose | `(v_x, v_y, v_z, omega_x, omega_y, omega_z)` |
    ///
    /// For the position tasks and, on planar robots (`alpha_i = d_i = 0`), for
    /// planar-pose (where `omega_z = d phi / dt`), this is exactly the derivative of
    /// [`DhRobot::task_point`]. For spatial-pose the angular rows are the angular
    /// velocity `omega`, not the derivative of the rotation vector `r` of `task_point`
    /// (`r_dot = J_r(r)^-1 omega`); `omega` is what null-space motion must annihilate,
    /// since `omega = 0` is equivalent to the orientation staying fixed.
    ///
    /// # Panics
    /// If `theta.len() != self.dof()`.
    pub fn task_jacobian(&self, task: TaskKind, theta: &[f64]) -> DMatrix<f64> {
        self.geometric_jacobian(theta).select_rows(task_rows(task))
    }

    /// The task point `x = f(theta)` (length m, DESIGN.md section 1), all in frame 0:
    ///
    /// - planar-position: `(x, y)` of the origin of frame `n`;
    /// - planar-pose: `(x, y, phi)` with `phi = atan2(x_n . y_0, x_n . x_0)` the heading
    ///   of the x-axis of frame `n`, wrapped to `(-pi, pi]`; on a planar robot this is
    ///   `sum_i theta_i` wrapped to `(-pi, pi]`;
    /// - spatial-position: `(x, y, z)` of the origin of frame `n`;
    /// - spatial-pose: `(x, y, z, r_x, r_y, r_z)`, the position followed by the rotation
    ///   vector (scaled axis) `r = angle * axis` of the rotation of frame `n`, with
    ///   `angle in [0, pi]`, so that `R_{0,n} = exp([r]_x)`. (At `angle = pi` the axis
    ///   sign is arbitrary: `r` and `-r` are the same rotation.)
    ///
    /// # Panics
    /// If `theta.len() != self.dof()`.
    pub fn task_point(&self, task: TaskKind, theta: &[f64]) -> DVector<f64> {
        let pose = self.forward(theta);
        let p = pose.translation.vector;
        match task {
            TaskKind::PlanarPosition => DVector::from_column_slice(&[p.x, p.y]),
            TaskKind::PlanarPose => {
                let x_axis = pose.rotation * Vector3::x();
                let phi = wrap_to_pi(x_axis.y.atan2(x_axis.x));
                DVector::from_column_slice(&[p.x, p.y, phi])
            }
            TaskKind::SpatialPosition => DVector::from_column_slice(p.as_slice()),
            TaskKind::SpatialPose => {
                let r = pose.rotation.scaled_axis();
                DVector::from_column_slice(&[p.x, p.y, p.z, r.x, r.y, r.z])
            }
        }
    }
}

/// The rows of the geometric Jacobian `[v; omega]` that a task constrains.
fn task_rows(task: TaskKind) -> &'static [usize] {
    match task {
        TaskKind::PlanarPosition => &[0, 1],
        TaskKind::PlanarPose => &[0, 1, 5],
        TaskKind::SpatialPosition => &[0, 1, 2],
        TaskKind::SpatialPose => &[0, 1, 2, 3, 4, 5],
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::PI;

    use super::*;
    use crate::test_support::{
        close, finite_difference_jacobian, finite_difference_task_jacobian, max_abs_diff,
        robot_with_angles, task_robot_with_angles, FD_TOLERANCE,
    };
    use crate::DhJoint;
    use proptest::prelude::*;

    #[test]
    fn two_link_planar_jacobian_matches_closed_form() {
        let (l1, l2) = (0.7, 0.4);
        let (t1, t2) = (0.3, -1.1);
        let robot = DhRobot::planar(&[l1, l2]);
        let j = robot.task_jacobian(TaskKind::PlanarPose, &[t1, t2]);
        let (s1, c1) = t1.sin_cos();
        let (s12, c12) = (t1 + t2).sin_cos();
        let expected = DMatrix::from_row_slice(
            3,
            2,
            &[
                -l1 * s1 - l2 * s12,
                -l2 * s12,
                l1 * c1 + l2 * c12,
                l2 * c12,
                1.0,
                1.0,
            ],
        );
        assert!(max_abs_diff(&j, &expected) < 1e-12, "{j} vs {expected}");
    }

    #[test]
    fn spatial_pose_jacobian_is_the_geometric_jacobian() {
        let robot = DhRobot::new(vec![
            DhJoint {
                alpha: 0.5,
                l: 0.3,
                d: 0.2,
            },
            DhJoint {
                alpha: -1.2,
                l: 0.8,
                d: -0.4,
            },
            DhJoint {
                alpha: 0.1,
                l: 0.0,
                d: 0.9,
            },
        ]);
        let theta = [0.4, 2.0, -0.7];
        let g = robot.geometric_jacobian(&theta);
        let t = robot.task_jacobian(TaskKind::SpatialPose, &theta);
        assert_eq!(t.shape(), (6, 3));
        assert!(t.iter().zip(g.iter()).all(|(a, b)| a == b));
    }

    #[test]
    fn planar_pose_angle_is_wrapped_to_half_open_interval() {
        assert_eq!(wrap_to_pi(-PI), PI);
        assert_eq!(wrap_to_pi(PI), PI);
        assert!(close(wrap_to_pi(3.0 * PI), PI, 1e-12));
        assert!(close(wrap_to_pi(-0.5 - 4.0 * PI), -0.5, 1e-12));
        // Joint sum 3.5 rad, past pi: the heading is 3.5 - 2 pi.
        let robot = DhRobot::planar(&[1.0, 1.0]);
        let x = robot.task_point(TaskKind::PlanarPose, &[2.0, 1.5]);
        assert!(close(x[2], 3.5 - 2.0 * PI, 1e-12), "phi = {}", x[2]);
    }

    #[test]
    fn spatial_pose_point_ends_with_rotation_vector() {
        // One joint about z_0 with no twist: the rotation vector is theta * z.
        let robot = DhRobot::new(vec![DhJoint {
            alpha: 0.0,
            l: 0.5,
            d: 0.3,
        }]);
        let x = robot.task_point(TaskKind::SpatialPose, &[0.8]);
        let expected = [0.5 * 0.8f64.cos(), 0.5 * 0.8f64.sin(), 0.3, 0.0, 0.0, 0.8];
        for (a, b) in x.iter().zip(expected) {
            assert!(close(*a, b, 1e-12), "{x} vs {expected:?}");
        }
    }

    proptest! {
        #[test]
        fn jacobian_matches_finite_differences((robot, theta) in robot_with_angles(3..=8)) {
            let j = robot.geometric_jacobian(&theta);
            let fd = finite_difference_jacobian(&robot, &theta);
            let err = max_abs_diff(&j, &fd);
            prop_assert!(err < FD_TOLERANCE * (1.0 + robot.reach()), "error {err}\n{j}{fd}");
        }

        #[test]
        fn task_jacobian_matches_finite_differences_of_task_point(
            (task, robot, theta) in task_robot_with_angles(|_| 3..=8),
        ) {
            let j = robot.task_jacobian(task, &theta);
            let fd = finite_difference_task_jacobian(&robot, task, &theta);
            let err = max_abs_diff(&j, &fd);
            prop_assert!(err < FD_TOLERANCE * (1.0 + robot.reach()), "{task}: error {err}\n{j}{fd}");
        }

        #[test]
        fn task_outputs_have_task_dimension(
            (task, robot, theta) in task_robot_with_angles(|_| 1..=8),
        ) {
            let m = task.dimension();
            prop_assert_eq!(robot.task_point(task, &theta).len(), m);
            prop_assert_eq!(robot.task_jacobian(task, &theta).shape(), (m, robot.dof()));
        }
    }
}
