//! A necessary condition for a serial chain of revolute joints to reach a
//! pose at all, from the distances between joint origins: no inverse
//! kinematics, about a microsecond.
//!
//! The chain is `T(theta) = Rz(theta_1) K_1 Rz(theta_2) K_2 ... Rz(theta_n) K_n`
//! (for a DH arm `K_i = DhJoint::transform(0)`; a leading constant is the
//! caller's, applied to the target first), `n >= 3`. With `T_i` the frame after
//! `Rz(theta_i) K_i` and `o_i` its origin (`o_0 = 0`):
//!
//! - **from the base**, `o_1 = Rz(theta_1) K_1 0` runs on a circle about the
//!   base axis (radius `a`, height `h`; `o_0` is the circle of radius 0);
//! - **from the pose** `T`: `T_{n-1} = T K_n^{-1} Rz(-theta_n)`, so `o_{n-1} = T
//!   K_n^{-1} 0` is fixed, and `o_{n-2} = T K_n^{-1} Rz(-theta_n) K_{n-1}^{-1} 0`
//!   runs on a circle;
//! - **between**, `o_k - o_j = sum_{i=j+1}^k R_{i-1} Rz(theta_i) t(K_i)` is a sum
//!   of vectors of lengths `rho_i = |t(K_i)|` (`sqrt(l_i^2 + d_i^2)` for a DH
//!   row), so `|o_k - o_j|` lies in `[d_min, d_max]`, `d_max = sum rho_i`, `d_min
//!   = max(0, 2 max rho_i - sum rho_i)` (no side of a closed polygon is longer
//!   than the others together).
//!
//! The distances from a point `x` (at `rho_x` from the base axis) to the circle
//! `(a, h)` span `[hypot(rho_x - a, z_x - h), hypot(rho_x + a, z_x - h)]`. A
//! pose is unreachable when, for some pair `(j, k)`, `j in {0, 1}`, `k in {n-2,
//! n-1}`, no point of `o_k` has an overlapping span. The circle of `o_{n-2}`
//! is sampled at [`ORIGIN_BOUND_SAMPLES`] points; every distance is
//! 1-Lipschitz in the point, and a point of the circle (radius `r`) lies
//! within `r pi / samples` of a sampled one, so that margin widens `[d_min,
//! d_max]`: the test never rules out a reachable pose (tested on poses of
//! random configurations).
//!
//! On the general 7R arm of `examples/arm7-general.toml` at grid 0.04 it rules
//! out 62% of the poses within reach that are unreachable. Tried there and not
//! kept (they ruled out no further pose): the pairs with `o_2` (a circle per
//! `theta_2`) and `o_{n-3}` (a torus); the rest are unreachable for their
//! orientation, which distances do not see.

use nalgebra::{Isometry3, Point3, Vector3};
use std::f64::consts::{PI, TAU};

/// Samples of the circle of `o_{n-2}`.
pub const ORIGIN_BOUND_SAMPLES: usize = 32;

/// `Rz(theta)` as an isometry.
fn rz(theta: f64) -> Isometry3<f64> {
    Isometry3::rotation(Vector3::z() * theta)
}

/// The pose-independent data of the bound for one chain.
#[derive(Debug, Clone)]
pub struct JointOriginBound {
    /// `K_n^{-1}`.
    tool_inv: Isometry3<f64>,
    /// `K_{n-1}^{-1} 0`.
    c: Vector3<f64>,
    /// Circles `(a, h)` of `o_0` and `o_1`.
    base: [(f64, f64); 2],
    /// `[d_min, d_max]` of `|o_k - o_j|` at `[j][n - 1 - k]`.
    span: [[(f64, f64); 2]; 2],
    /// Sampling margin of the circle of `o_{n-2}`.
    margin: f64,
    /// Rounding allowance (in the chain's length unit).
    tol: f64,
}

impl JointOriginBound {
    /// The bound for the chain with constants `K_1..K_n` (`links[i]` after
    /// joint `i + 1`), or `None` for fewer than 3 joints.
    pub fn new(links: &[Isometry3<f64>]) -> Option<JointOriginBound> {
        let n = links.len();
        if n < 3 {
            return None;
        }
        let rho: Vec<f64> = links.iter().map(|c| c.translation.vector.norm()).collect();
        // The rows j+1..=k (1-based) are links[j..k].
        let span = |j: usize, k: usize| {
            let between = &rho[j..k];
            let sum: f64 = between.iter().sum();
            let max = between.iter().copied().fold(0.0, f64::max);
            ((2.0 * max - sum).max(0.0), sum)
        };
        let c = links[n - 2].inverse().translation.vector;
        let reach: f64 = rho.iter().sum();
        let b = links[0].translation.vector;
        Some(JointOriginBound {
            tool_inv: links[n - 1].inverse(),
            c,
            base: [(0.0, 0.0), (b.x.hypot(b.y), b.z)],
            span: [
                [span(0, n - 1), span(0, n - 2)],
                [span(1, n - 1), span(1, n - 2)],
            ],
            margin: c.x.hypot(c.y) * PI / ORIGIN_BOUND_SAMPLES as f64,
            tol: 1e-9 * (1.0 + reach),
        })
    }

    /// True when the pose `target` (base frame) is certainly unreachable.
    pub fn excludes(&self, target: &Isometry3<f64>) -> bool {
        let f = target * self.tool_inv;
        if self.apart(&f.transform_point(&Point3::origin()), 0, self.tol) {
            return true;
        }
        let m = self.margin + self.tol;
        (0..ORIGIN_BOUND_SAMPLES).all(|s| {
            let t = TAU * s as f64 / ORIGIN_BOUND_SAMPLES as f64;
            self.apart(&(f * rz(-t) * Point3::from(self.c)), 1, m)
        })
    }

    /// Some circle of the base side (`o_0`, `o_1`) lies farther from `x` (a
    /// point of `o_{n-1}` for `k = 0`, of `o_{n-2}` for `k = 1`) than the rows
    /// between allow, or nearer, with the margin `m` on both sides: squared
    /// distances.
    fn apart(&self, x: &Point3<f64>, k: usize, m: f64) -> bool {
        let rho = x.x.hypot(x.y);
        self.base.iter().zip(&self.span).any(|(&(a, h), span)| {
            let (d_min, d_max) = span[k];
            let dz2 = (x.z - h) * (x.z - h);
            let near2 = (rho - a) * (rho - a) + dz2;
            let far2 = (rho + a) * (rho + a) + dz2;
            let lo = (d_min - m).max(0.0);
            near2 > (d_max + m) * (d_max + m) || far2 < lo * lo
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DhJoint, DhRobot};

    /// The rows of `examples/arm7-general.toml` (alpha deg, l, d).
    fn arm() -> DhRobot {
        let rows: [(f64, f64, f64); 7] = [
            (85.0, 0.50, -0.29),
            (-53.0, 0.48, 0.0),
            (-89.0, 0.76, 0.05),
            (68.0, 0.55, 0.3),
            (75.0, 0.08, 0.4),
            (-60.0, 0.06, 0.1),
            (30.0, 0.05, 0.15),
        ];
        DhRobot::new(
            rows.iter()
                .map(|&(a, l, d)| DhJoint {
                    alpha: a.to_radians(),
                    l,
                    d,
                })
                .collect(),
        )
    }

    fn bound(robot: &DhRobot) -> JointOriginBound {
        let links: Vec<Isometry3<f64>> = robot.joints().iter().map(|j| j.transform(0.0)).collect();
        JointOriginBound::new(&links).expect("7 joints")
    }

    /// A low-discrepancy angle (golden-ratio sequence).
    fn angle(k: usize) -> f64 {
        TAU * (k as f64 * 0.618_033_988_749_895).fract()
    }

    #[test]
    fn poses_of_configurations_are_never_excluded() {
        let robot = arm();
        let b = bound(&robot);
        for k in 0..2000 {
            let theta: Vec<f64> = (0..7).map(|i| angle(k * 7 + i)).collect();
            assert!(
                !b.excludes(&robot.forward(&theta)),
                "configuration {theta:?}"
            );
        }
        // Every sub-chain of 3 to 6 joints, too.
        for first in 0..4 {
            for n in 3..=(7 - first) {
                let rows = DhRobot::new(robot.joints()[first..first + n].to_vec());
                let b = bound(&rows);
                for k in 0..300 {
                    let theta: Vec<f64> = (0..n).map(|i| angle(k * n + i + 11)).collect();
                    assert!(!b.excludes(&rows.forward(&theta)), "{first} {n} {theta:?}");
                }
            }
        }
    }

    #[test]
    fn a_tool_pointing_out_of_the_workspace_is_excluded() {
        // At 2.9 m (reach 3.13 m): with the tool axis pointing back at the
        // base, o_6 lies about 0.15 m farther out, beyond what rows 1-6
        // reach (2.97 m); pointing away, it lies nearer.
        let robot = arm();
        let b = bound(&robot);
        let at = |angle: f64| {
            Isometry3::from_parts(
                Vector3::new(2.9, 0.0, 0.0).into(),
                nalgebra::UnitQuaternion::from_axis_angle(&Vector3::y_axis(), angle),
            )
        };
        assert!(b.excludes(&at(-PI / 2.0)));
        assert!(!b.excludes(&at(PI / 2.0)));
    }

    #[test]
    fn fewer_than_three_joints_have_no_bound() {
        assert!(JointOriginBound::new(&[Isometry3::identity(); 2]).is_none());
    }
}
