//! A necessary condition for a 7R arm to reach a pose at all, from the
//! distances between joint origins: no inverse kinematics, a few microseconds.
//!
//! With the DH transform of row `i` written `Rz(theta_i) C_i` and `T_i` the
//! frame after row `i`, `o_i` its origin (`o_0 = 0`):
//!
//! - **from the base**, `o_1 = Rz(theta_1) C_1 0` runs on a circle about the
//!   base axis (radius `a`, height `h`; `o_0` is the circle of radius 0);
//! - **from the pose** `T`: `T_6 = T C_7^{-1} Rz(-theta_7)`, so `o_6 = T C_7^{-1}
//!   0` is fixed, and `o_5 = T C_7^{-1} Rz(-theta_7) C_6^{-1} 0` runs on a circle;
//! - **between**, `o_k - o_j = sum_{i=j+1}^k R_{i-1} Rz(theta_i) (l_i, 0, d_i)` is
//!   a sum of vectors of lengths `rho_i = sqrt(l_i^2 + d_i^2)`, so `|o_k - o_j|`
//!   lies in `[d_min, d_max]`, `d_max = sum rho_i`, `d_min = max(0, 2 max rho_i -
//!   sum rho_i)` (no side of a closed polygon is longer than the others
//!   together).
//!
//! The distances from a point `x` (at `rho_x` from the base axis) to the circle
//! `(a, h)` span `[hypot(rho_x - a, z_x - h), hypot(rho_x + a, z_x - h)]`. A
//! pose is unreachable when, for some pair `(j, k)`, `j in {0, 1}`, `k in {5,
//! 6}`, no point of `o_k` has an overlapping span. The circle of `o_5` is
//! sampled at [`ORIGIN_BOUND_SAMPLES`] points; every distance is 1-Lipschitz in
//! the point, and a point of the circle (radius `r`) lies within `r pi /
//! samples` of a sampled one, so that margin widens `[d_min, d_max]`: the
//! test never rules out a reachable pose (tested on poses of random
//! configurations).
//!
//! On `examples/arm7-general.toml` at grid 0.04 it rules out 62% of the poses
//! within reach that are unreachable. Tried and not kept (they ruled out no
//! further pose there): the pairs with `o_2` (a circle per `theta_2`) and `o_4`
//! (a torus over `theta_6, theta_7`); the rest are unreachable for their
//! orientation, which distances do not see.

use nalgebra::{Isometry3, Point3, Vector3};
use std::f64::consts::{PI, TAU};

/// Samples per swept joint of the origin sets.
pub const ORIGIN_BOUND_SAMPLES: usize = 32;

/// `Rz(theta)` as an isometry.
fn rz(theta: f64) -> Isometry3<f64> {
    Isometry3::rotation(Vector3::z() * theta)
}

/// The pose-independent data of the bound for one 7R arm.
#[derive(Debug, Clone)]
pub struct JointOriginBound {
    /// `C_7^{-1}`.
    tool_inv: Isometry3<f64>,
    /// `C_6^{-1} 0`.
    c6: Vector3<f64>,
    /// Circles `(a, h)` of `o_0` and `o_1`.
    base: [(f64, f64); 2],
    /// `[d_min, d_max]` of `|o_k - o_j|` at `[j][6 - k]`.
    span: [[(f64, f64); 2]; 2],
    /// Sampling margin of the circle of `o_5`.
    margin: f64,
    /// Rounding allowance (metres).
    tol: f64,
}

impl JointOriginBound {
    /// The bound for the arm with row constants `C_i = DhJoint::transform(0)`.
    pub fn new(consts: &[Isometry3<f64>; 7]) -> JointOriginBound {
        let rho: Vec<f64> = consts.iter().map(|c| c.translation.vector.norm()).collect();
        // Rows j+1..=k (1-based) are consts[j..k].
        let span = |j: usize, k: usize| {
            let links = &rho[j..k];
            let sum: f64 = links.iter().sum();
            let max = links.iter().copied().fold(0.0, f64::max);
            ((2.0 * max - sum).max(0.0), sum)
        };
        let c6 = consts[5].inverse().translation.vector;
        let reach: f64 = rho.iter().sum();
        let b = consts[0].translation.vector;
        JointOriginBound {
            tool_inv: consts[6].inverse(),
            c6,
            base: [(0.0, 0.0), (b.x.hypot(b.y), b.z)],
            span: [[span(0, 6), span(0, 5)], [span(1, 6), span(1, 5)]],
            margin: c6.x.hypot(c6.y) * PI / ORIGIN_BOUND_SAMPLES as f64,
            tol: 1e-9 * (1.0 + reach),
        }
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
            self.apart(&(f * rz(-t) * Point3::from(self.c6)), 1, m)
        })
    }

    /// Some circle of the base side (`o_0`, `o_1`) lies farther from `x` (a
    /// point of `o_6` for `k = 0`, of `o_5` for `k = 1`) than the rows between
    /// allow, or nearer, with the margin `m` on both sides: squared distances.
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
    use ftw_kinematics::{DhJoint, DhRobot};

    /// The rows of `examples/arm7-general.toml` (alpha deg, l, d).
    fn arm() -> DhRobot {
        let rows = [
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
                .map(|&(a, l, d): &(f64, f64, f64)| DhJoint {
                    alpha: a.to_radians(),
                    l,
                    d,
                })
                .collect(),
        )
    }

    fn bound(robot: &DhRobot) -> JointOriginBound {
        JointOriginBound::new(&std::array::from_fn(|i| robot.joints()[i].transform(0.0)))
    }

    #[test]
    fn poses_of_configurations_are_never_excluded() {
        let robot = arm();
        let b = bound(&robot);
        for k in 0..2000 {
            let theta: Vec<f64> = (0..7)
                .map(|i| TAU * ((k * 7 + i) as f64 * 0.618_033_988_749_895).fract())
                .collect();
            let t = robot.forward(&theta);
            assert!(!b.excludes(&t), "configuration {theta:?}");
        }
    }

    #[test]
    fn a_tool_pointing_out_of_the_workspace_is_excluded() {
        // At 2.9 m (reach 3.13 m): with the tool axis pointing back at the
        // base, o_6 lies about 0.15 m farther out, beyond what rows 1-6
        // reach (2.97 m); pointing away, it lies nearer.
        let robot = arm();
        let b = bound(&robot);
        let inward = Isometry3::from_parts(
            Vector3::new(2.9, 0.0, 0.0).into(),
            nalgebra::UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -PI / 2.0),
        );
        let outward = Isometry3::from_parts(
            Vector3::new(2.9, 0.0, 0.0).into(),
            nalgebra::UnitQuaternion::from_axis_angle(&Vector3::y_axis(), PI / 2.0),
        );
        assert!(b.excludes(&inward));
        assert!(!b.excludes(&outward));
    }
}
