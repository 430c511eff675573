//! The planar membership oracle: numerical inverse kinematics on the forward
//! kinematics of `ftw_kinematics` ([`DhRobot::task_point`] and
//! [`DhRobot::task_jacobian`]), towards the actual task point (the ray-frame
//! point rotated by `beta`). It knows nothing of the estimator's closed forms,
//! sweeps or the beta decomposition; [`super::membership`] decides C1 and C2
//! with it.
//!
//! The Levenberg-Marquardt step solves `(J J^T + lambda I) y = e` by LU on
//! dynamic matrices (2 or 3 rows); the spatial oracle inverts a fixed-size
//! 3x3 instead, so the two iterations are not the same arithmetic and each
//! oracle keeps its own.

use super::ik::{ManyStartIk, IK_TOL, MAX_ITERS};
use super::membership::{self, Effort, Verdict};
use super::param::{wrap, Param};
use ftw_kinematics::{DhRobot, TaskKind};
use ftw_workspace::Robot;
use nalgebra::{DMatrix, DVector};
use rand_chacha::ChaCha8Rng;

/// Numerical inverse kinematics towards one task point.
pub(crate) struct Ik<'a> {
    pub(crate) kin: &'a DhRobot,
    pub(crate) task: TaskKind,
    /// `(x, y)` or `(x, y, phi)`.
    pub(crate) target: DVector<f64>,
}

impl Ik<'_> {
    fn residual(&self, theta: &[f64]) -> DVector<f64> {
        let mut e = self.kin.task_point(self.task, theta) - &self.target;
        if self.task == TaskKind::PlanarPose {
            e[2] = wrap(e[2]);
        }
        e
    }
}

impl ManyStartIk for Ik<'_> {
    type Config = Vec<f64>;

    fn config(params: &[Param], u: &[f64]) -> Vec<f64> {
        params.iter().zip(u).map(|(p, &v)| p.theta(v)).collect()
    }

    fn solve(&self, params: &[Param], u: &mut [f64]) -> f64 {
        let n = u.len();
        let m = self.target.len();
        let mut theta = Self::config(params, u);
        let mut e = self.residual(&theta);
        let mut cost = e.norm_squared();
        let mut lambda = 1e-6;
        let mut cost_at_check = cost;
        for it in 0..MAX_ITERS {
            if cost.sqrt() < IK_TOL {
                break;
            }
            // Stalled: 30 iterations without a tenfold drop (a local minimum).
            if it % 30 == 29 {
                if cost > 0.1 * cost_at_check {
                    break;
                }
                cost_at_check = cost;
            }
            let mut j = self.kin.task_jacobian(self.task, &theta);
            for k in 0..n {
                let s = params[k].dtheta(u[k]);
                j.column_mut(k).scale_mut(s);
            }
            let jjt = &j * j.transpose();
            let mut accepted = false;
            while lambda < 1e6 {
                let a = &jjt + DMatrix::<f64>::identity(m, m) * lambda;
                let Some(y) = a.lu().solve(&e) else {
                    lambda *= 10.0;
                    continue;
                };
                let du = j.transpose() * y;
                let u_new: Vec<f64> = u
                    .iter()
                    .zip(du.iter())
                    .zip(params)
                    .map(|((a, d), p)| p.project(a - d))
                    .collect();
                let theta_new = Self::config(params, &u_new);
                let e_new = self.residual(&theta_new);
                let c_new = e_new.norm_squared();
                if c_new < cost {
                    u.copy_from_slice(&u_new);
                    theta = theta_new;
                    e = e_new;
                    cost = c_new;
                    lambda = (lambda * 0.2).max(1e-12);
                    accepted = true;
                    break;
                }
                lambda *= 8.0;
            }
            if !accepted {
                break;
            }
        }
        cost.sqrt()
    }
}

/// Brute-force membership of the task point `target` (`(x, y)` or `(x, y, phi)`,
/// base frame) in `W_F`. With `complete` false it stops at the first failed
/// condition.
pub(crate) fn brute_member(
    robot: &Robot,
    target: &[f64],
    effort: Effort,
    complete: bool,
    rng: &mut ChaCha8Rng,
) -> Verdict<Vec<f64>> {
    membership::brute_member(robot, &towards(robot, target), effort, complete, rng)
}

/// The oracle's verdict at `target`: a quick pass, settled by a thorough one
/// where it disagrees with `expected` (the estimator). Returns the final
/// verdict and whether the thorough pass was needed.
pub(crate) fn oracle(
    robot: &Robot,
    target: &[f64],
    expected: bool,
    rng: &mut ChaCha8Rng,
) -> (Verdict<Vec<f64>>, bool) {
    membership::oracle(robot, &towards(robot, target), expected, rng)
}

/// The solver of `robot` towards `target`.
fn towards<'a>(robot: &'a Robot, target: &[f64]) -> Ik<'a> {
    Ik {
        kin: robot.kinematics(),
        task: robot.task(),
        target: DVector::from_column_slice(target),
    }
}

/// The task point `(r, 0, phi)` of the ray frame rotated by `beta` about joint 1.
pub(crate) fn rotated_target(task: TaskKind, r: f64, phi: f64, beta: f64) -> Vec<f64> {
    let (s, c) = beta.sin_cos();
    if task.has_orientation() {
        vec![r * c, r * s, wrap(phi + beta)]
    } else {
        vec![r * c, r * s]
    }
}

/// The ray-frame coordinates `(r, phi, beta)` of the task point `f(theta)`:
/// the point is the ray-frame point `(r, 0, phi)` rotated by `beta`.
pub(crate) fn ray_frame(robot: &Robot, theta: &[f64]) -> (f64, f64, f64) {
    let x = robot.kinematics().task_point(robot.task(), theta);
    let beta = x[1].atan2(x[0]);
    let phi = if robot.task().has_orientation() {
        wrap(x[2] - beta)
    } else {
        0.0
    };
    (x[0].hypot(x[1]), phi, beta)
}
