//! Shared test helpers: proptest strategies for random DH robots (the parameter
//! ranges of DESIGN.md section 1) and finite-difference oracles.

use std::f64::consts::{FRAC_PI_2, TAU};
use std::ops::RangeInclusive;

use nalgebra::{DMatrix, Dim, Matrix, Matrix6xX, RawStorage, UnitQuaternion, Vector3};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::sample::select;

use crate::angle::wrap_to_pi;
use crate::{DhJoint, DhRobot, TaskKind};

/// Central-difference step in radians.
pub(crate) const FD_STEP: f64 = 1e-6;

/// Tolerance of a central difference with [`FD_STEP`], per metre of reach: the
/// truncation error is `O(h^2)` (~1e-12) and the rounding error `O(eps / h)` (~1e-10).
pub(crate) const FD_TOLERANCE: f64 = 1e-7;

/// A DH row with `alpha in [-pi/2, pi/2]`, `l in [0, 1]`, `d in [-1, 1]`.
pub(crate) fn joint() -> impl Strategy<Value = DhJoint> {
    (-FRAC_PI_2..=FRAC_PI_2, 0.0..=1.0, -1.0..=1.0f64).prop_map(|(alpha, l, d)| DhJoint {
        alpha,
        l,
        d,
    })
}

/// `n` joint angles in `[-2 pi, 2 pi]`, the full physical range.
pub(crate) fn angles(n: usize) -> impl Strategy<Value = Vec<f64>> {
    vec(-TAU..=TAU, n)
}

/// A random spatial robot with a number of joints in `dof`, and a configuration.
pub(crate) fn robot_with_angles(
    dof: RangeInclusive<usize>,
) -> impl Strategy<Value = (DhRobot, Vec<f64>)> {
    dof.prop_flat_map(|n| (vec(joint(), n), angles(n)))
        .prop_map(|(joints, theta)| (DhRobot::new(joints), theta))
}

/// A random planar robot (`l in [0, 1]`) with a number of joints in `dof`, and a
/// configuration.
pub(crate) fn planar_robot_with_angles(
    dof: RangeInclusive<usize>,
) -> impl Strategy<Value = (DhRobot, Vec<f64>)> {
    dof.prop_flat_map(|n| (vec(0.0..=1.0f64, n), angles(n)))
        .prop_map(|(lengths, theta)| (DhRobot::planar(&lengths), theta))
}

/// A random task kind, a robot for it (planar for the planar kinds) with a number of
/// joints in `dof(m)`, and a configuration.
pub(crate) fn task_robot_with_angles(
    dof: fn(usize) -> RangeInclusive<usize>,
) -> impl Strategy<Value = (TaskKind, DhRobot, Vec<f64>)> {
    select(TaskKind::ALL.to_vec()).prop_flat_map(move |task| {
        let robot = if task.is_planar() {
            planar_robot_with_angles(dof(task.dimension())).boxed()
        } else {
            robot_with_angles(dof(task.dimension())).boxed()
        };
        robot.prop_map(move |(robot, theta)| (task, robot, theta))
    })
}

/// An `m x n` matrix with entries in `[-1, 1]`.
pub(crate) fn matrix(m: usize, n: usize) -> impl Strategy<Value = DMatrix<f64>> {
    vec(-1.0..=1.0f64, m * n).prop_map(move |v| DMatrix::from_vec(m, n, v))
}

/// `|a - b| <= tol`.
pub(crate) fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// `max_ij |a_ij - b_ij|`, infinite if any entry is NaN.
///
/// # Panics
/// If the shapes differ.
pub(crate) fn max_abs_diff<R: Dim, C: Dim, S1, S2>(
    a: &Matrix<f64, R, C, S1>,
    b: &Matrix<f64, R, C, S2>,
) -> f64
where
    S1: RawStorage<f64, R, C>,
    S2: RawStorage<f64, R, C>,
{
    assert_eq!(a.shape(), b.shape(), "shapes differ");
    a.iter()
        .zip(b.iter())
        .map(|(x, y)| (x - y).abs())
        .map(|d| if d.is_nan() { f64::INFINITY } else { d })
        .fold(0.0, f64::max)
}

/// `theta` with `theta_i` moved by `delta`.
fn nudged(theta: &[f64], i: usize, delta: f64) -> Vec<f64> {
    let mut t = theta.to_vec();
    t[i] += delta;
    t
}

/// The angular velocity that takes rotation `minus` to rotation `plus` in time
/// `2 h`: `log(R_+ R_-^T) / (2 h)`, in the base frame. For a single revolute joint
/// moving this is exact, since `R_+ R_-^T = Rot(z_{i-1}, 2 h)`.
fn angular_difference(plus: &UnitQuaternion<f64>, minus: &UnitQuaternion<f64>) -> Vector3<f64> {
    (plus * minus.inverse()).scaled_axis() / (2.0 * FD_STEP)
}

/// Central differences of [`DhRobot::forward`]: linear rows
/// `(p_n(theta + h e_i) - p_n(theta - h e_i)) / 2h`, angular rows from
/// [`angular_difference`].
pub(crate) fn finite_difference_jacobian(robot: &DhRobot, theta: &[f64]) -> Matrix6xX<f64> {
    let mut fd = Matrix6xX::zeros(robot.dof());
    for i in 0..robot.dof() {
        let plus = robot.forward(&nudged(theta, i, FD_STEP));
        let minus = robot.forward(&nudged(theta, i, -FD_STEP));
        let v = (plus.translation.vector - minus.translation.vector) / (2.0 * FD_STEP);
        let w = angular_difference(&plus.rotation, &minus.rotation);
        fd.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
        fd.fixed_view_mut::<3, 1>(3, i).copy_from(&w);
    }
    fd
}

/// Central differences of [`DhRobot::task_point`]. Differences are taken on the
/// task's own space: the planar heading `phi` on the circle (wrapped), the
/// spatial-pose rotation vectors through the rotations they stand for (so the
/// angular rows are an angular velocity, as in [`DhRobot::task_jacobian`]).
pub(crate) fn finite_difference_task_jacobian(
    robot: &DhRobot,
    task: TaskKind,
    theta: &[f64],
) -> DMatrix<f64> {
    let m = task.dimension();
    let mut fd = DMatrix::zeros(m, robot.dof());
    for i in 0..robot.dof() {
        let plus = robot.task_point(task, &nudged(theta, i, FD_STEP));
        let minus = robot.task_point(task, &nudged(theta, i, -FD_STEP));
        let mut column = (&plus - &minus) / (2.0 * FD_STEP);
        match task {
            TaskKind::PlanarPosition | TaskKind::SpatialPosition => {}
            TaskKind::PlanarPose => column[2] = wrap_to_pi(plus[2] - minus[2]) / (2.0 * FD_STEP),
            TaskKind::SpatialPose => {
                let rotation = |x: &nalgebra::DVector<f64>| {
                    UnitQuaternion::from_scaled_axis(Vector3::new(x[3], x[4], x[5]))
                };
                let w = angular_difference(&rotation(&plus), &rotation(&minus));
                column.rows_mut(3, 3).copy_from(&w);
            }
        }
        fd.set_column(i, &column);
    }
    fd
}
