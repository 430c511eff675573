//! Numerical inverse kinematics from many starts, the search every membership
//! oracle runs: a warm start first (the solution at the previous locked value,
//! for continuation), then random starts until one converges.
//!
//! Each oracle brings its own Levenberg-Marquardt iteration
//! ([`ManyStartIk::solve`]: the planar one on `nalgebra`'s dynamic matrices,
//! the spatial one on fixed-size types); the search around it is written once
//! here. A point counts as reached when the residual falls below
//! [`REACH_TOL`], so a found configuration is a certificate: more starts can
//! only turn a wrong "unreached" into "reached".

use super::param::Param;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Residual below which the Levenberg-Marquardt iteration stops (converged).
pub(crate) const IK_TOL: f64 = 1e-11;
/// Residual (metres, radians) below which a task point counts as reached.
pub(crate) const REACH_TOL: f64 = 1e-8;
/// Iteration cap of one solve.
pub(crate) const MAX_ITERS: usize = 300;

/// Numerical inverse kinematics towards one task point, every joint `k`
/// given by `params[k]` of its variable `u[k]`.
pub(crate) trait ManyStartIk {
    /// A configuration (joint angles) as the oracle hands it out.
    type Config: Clone + AsRef<[f64]>;

    /// Levenberg-Marquardt from `u` (updated in place); returns the final
    /// residual norm.
    fn solve(&self, params: &[Param], u: &mut [f64]) -> f64;

    /// The joint angles of the variables `u`.
    fn config(params: &[Param], u: &[f64]) -> Self::Config;

    /// A configuration reaching the target with joint `k` given by `params[k]`,
    /// from `starts` random starts (after the optional warm start), or `None`.
    fn find(
        &self,
        params: &[Param],
        warm: Option<&Self::Config>,
        starts: usize,
        rng: &mut ChaCha8Rng,
    ) -> Option<Self::Config> {
        if let Some(theta) = warm {
            let mut u: Vec<f64> = params
                .iter()
                .zip(theta.as_ref())
                .map(|(p, &t)| p.variable_for(t))
                .collect();
            if self.solve(params, &mut u) < REACH_TOL {
                return Some(Self::config(params, &u));
            }
        }
        for _ in 0..starts {
            let mut u: Vec<f64> = (0..params.len()).map(|_| rng.gen_range(-PI..PI)).collect();
            if self.solve(params, &mut u) < REACH_TOL {
                return Some(Self::config(params, &u));
            }
        }
        None
    }
}
