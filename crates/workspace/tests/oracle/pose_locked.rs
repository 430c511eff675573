//! Numerical inverse kinematics towards one spatial pose for an arm of any
//! number of joints, driven by the many-start search of [`crate::oracle::ik`]
//! and the locked-joint membership method of [`crate::oracle::membership`]:
//! the brute-force oracle of `pose::sampled_brute_force` (8-joint arms, where
//! the continuation oracle of [`crate::oracle::pose`], written for a
//! one-dimensional null space, does not apply).
//!
//! The residual is the whole pose error `(p* - p, log(R* R^T))` (metres and
//! radians) of the chain of [`DhJoint::transform`]s; the damped step solves
//! the 6x6 `J J^T + lambda I` by LU on fixed-size matrices. It knows nothing
//! of the estimator's rows, samples or graphs.

use super::ik::{ManyStartIk, IK_TOL, MAX_ITERS};
use super::param::Param;
use ftw_kinematics::DhJoint;
use nalgebra::{Isometry3, Matrix6, SMatrix, Vector3, Vector6};

/// Most joints of an arm this oracle solves.
pub(crate) const MAX_N: usize = 8;

/// Numerical inverse kinematics towards one pose (base frame).
pub(crate) struct PoseIk<'a> {
    pub(crate) rows: &'a [DhJoint],
    pub(crate) target: Isometry3<f64>,
}

impl PoseIk<'_> {
    /// Pose error `(p* - p, log(R* R^T))` at `theta` and the geometric
    /// Jacobian (columns `(z_{i-1} x (p - o_{i-1}), z_{i-1})`), zero-padded
    /// beyond the arm's joints.
    fn error_and_jacobian(&self, theta: &[f64]) -> (Vector6<f64>, SMatrix<f64, 6, MAX_N>) {
        let n = self.rows.len();
        let mut frame = Isometry3::identity();
        let mut axes = [(Vector3::zeros(), Vector3::zeros()); MAX_N];
        for i in 0..n {
            axes[i] = (frame.rotation * Vector3::z(), frame.translation.vector);
            frame *= self.rows[i].transform(theta[i]);
        }
        let p = frame.translation.vector;
        let mut j = SMatrix::<f64, 6, MAX_N>::zeros();
        for (i, (z, o)) in axes.iter().enumerate().take(n) {
            let v = z.cross(&(p - o));
            for r in 0..3 {
                j[(r, i)] = v[r];
                j[(r + 3, i)] = z[r];
            }
        }
        let dp = self.target.translation.vector - p;
        let dr = (self.target.rotation * frame.rotation.inverse()).scaled_axis();
        (Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z), j)
    }
}

impl ManyStartIk for PoseIk<'_> {
    type Config = [f64; MAX_N];

    fn config(params: &[Param], u: &[f64]) -> [f64; MAX_N] {
        let mut theta = [0.0; MAX_N];
        for (k, (p, &v)) in params.iter().zip(u).enumerate() {
            theta[k] = p.theta(v);
        }
        theta
    }

    fn solve(&self, params: &[Param], u: &mut [f64]) -> f64 {
        let n = u.len();
        let theta = Self::config(params, u);
        let (mut e, mut j) = self.error_and_jacobian(&theta[..n]);
        let mut cost = e.norm_squared();
        let mut lambda = 1e-3;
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
            for k in 0..n {
                let s = params[k].dtheta(u[k]);
                j.column_mut(k).scale_mut(s);
            }
            let jjt = j * j.transpose();
            let mut accepted = false;
            while lambda < 1e6 {
                let a = jjt + Matrix6::identity() * lambda;
                let Some(y) = a.lu().solve(&e) else {
                    lambda *= 10.0;
                    continue;
                };
                let du = j.transpose() * y;
                let mut u_new = [0.0; MAX_N];
                for k in 0..n {
                    u_new[k] = params[k].project(u[k] + du[k]);
                }
                let theta_new = Self::config(params, &u_new[..n]);
                let (e_new, j_new) = self.error_and_jacobian(&theta_new[..n]);
                let c_new = e_new.norm_squared();
                if c_new < cost {
                    u.copy_from_slice(&u_new[..n]);
                    (e, j) = (e_new, j_new);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::oracle::ik::REACH_TOL;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn pose_ik_reaches_poses_of_random_configurations_and_keeps_locked_joints() {
        let rows: Vec<DhJoint> = (0..8)
            .map(|i| DhJoint {
                alpha: 0.4 + 0.3 * i as f64,
                l: 0.2 + 0.05 * i as f64,
                d: 0.1 - 0.03 * i as f64,
            })
            .collect();
        let theta: Vec<f64> = (0..8).map(|i| (1.3 * i as f64).sin() * 2.0).collect();
        let target = rows
            .iter()
            .zip(&theta)
            .fold(Isometry3::identity(), |t, (r, &q)| t * r.transform(q));
        let ik = PoseIk {
            rows: &rows,
            target,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut params = vec![Param::Free; 8];
        params[4] = Param::Fixed(theta[4]);
        let q = ik.find(&params, None, 40, &mut rng).expect("reached");
        assert_eq!(q[4], theta[4]);
        let (e, _) = ik.error_and_jacobian(&q[..8]);
        assert!(e.norm() < REACH_TOL);
        // A pose beyond the reach is never reached.
        let far = PoseIk {
            rows: &rows,
            target: Isometry3::translation(10.0, 0.0, 0.0),
        };
        assert!(far.find(&[Param::Free; 8], None, 20, &mut rng).is_none());
    }
}
