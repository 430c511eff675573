//! Numerical inverse kinematics towards one position: the spatial oracle's
//! Levenberg-Marquardt iteration on the fixed-size [`Arm`], driven by the
//! many-start search of [`crate::oracle::ik`].
//!
//! The damped step inverts the 3x3 `J J^T + lambda I` ([`Matrix3::try_inverse`]);
//! the planar oracle solves the same system by LU on dynamic matrices, which
//! is not the same arithmetic, so each oracle keeps its own iteration.

use super::arm::{Arm, MAX_N};
use crate::oracle::ik::{ManyStartIk, IK_TOL, MAX_ITERS};
use crate::oracle::param::Param;
use ftw_workspace::spatial::Joints;
use nalgebra::{Matrix3, Vector3};

/// Numerical inverse kinematics towards one position.
pub(crate) struct Ik<'a> {
    pub(crate) arm: &'a Arm,
    pub(crate) target: Vector3<f64>,
}

impl ManyStartIk for Ik<'_> {
    type Config = Joints;

    fn config(params: &[Param], u: &[f64]) -> Joints {
        let mut theta = [0.0; MAX_N];
        for (k, (p, &v)) in params.iter().zip(u).enumerate() {
            theta[k] = p.theta(v);
        }
        theta
    }

    fn solve(&self, params: &[Param], u: &mut [f64]) -> f64 {
        let n = u.len();
        let mut theta = Self::config(params, u);
        let mut e = self.arm.position(&theta[..n]) - self.target;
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
            let (_, mut j) = self.arm.jacobian(&theta[..n]);
            for k in 0..n {
                let s = params[k].dtheta(u[k]);
                j.column_mut(k).scale_mut(s);
            }
            let jjt = j * j.transpose();
            let mut accepted = false;
            while lambda < 1e6 {
                let a = jjt + Matrix3::identity() * lambda;
                let Some(inv) = a.try_inverse() else {
                    lambda *= 10.0;
                    continue;
                };
                let du = j.transpose() * (inv * e);
                let mut u_new = [0.0; MAX_N];
                for k in 0..n {
                    u_new[k] = params[k].project(u[k] - du[k]);
                }
                let theta_new = Self::config(params, &u_new[..n]);
                let e_new = self.arm.position(&theta_new[..n]) - self.target;
                let c_new = e_new.norm_squared();
                if c_new < cost {
                    u.copy_from_slice(&u_new[..n]);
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
