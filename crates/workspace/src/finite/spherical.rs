//! Every solution of a 6R chain whose first or last three axes meet in a
//! point (a spherical shoulder or wrist), in closed form: the classical split
//! into a 3R positioning problem and three rotations.
//!
//! For the chain `T = L_0 Rz(t_1) L_1 ... Rz(t_6) L_6` with axes 4, 5, 6
//! through a point `P` (coordinates `w` in the frame of axis 4): the three
//! last rotations fix `P`, so `P` is also a constant point `w_e` of the end
//! frame, and
//!
//! - `Rz(t_1) L_1 Rz(t_2) L_2 Rz(t_3) (L_3 w) = L_0^-1 T w_e`, a 3R
//!   positioning problem ([`SpatialSolver::non_redundant`]);
//! - `Rz(t_4) A Rz(t_5) B Rz(t_6) C = R_3^T R_T` with `A, B, C` the rotations
//!   of `L_4, L_5, L_6` and `R_3` that of `L_0 Rz(t_1) ... L_3`: three
//!   rotations about known axes ([`three_rotations`]).
//!
//! A spherical shoulder (axes 1, 2, 3 through a point) is a spherical wrist of
//! the inverse chain `T^-1 = L_6^-1 Rz(-t_6) L_5^-1 ... Rz(-t_1) L_0^-1`.
//! The general elimination ([`ftw_kinematics::SixRChain`]) degenerates on
//! such chains (axes that meet the dropped one), which reduced 7-joint arms
//! with a coaxial pair and a spherical group are.

use crate::spatial::SpatialSolver;
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Vector3};

/// Distance (in units of the chain's scale) within which three axes count
/// as meeting in a point.
const MEET_TOL: f64 = 1e-9;

/// A 6R chain with three axes through a point, solved in closed form.
#[derive(Debug, Clone)]
pub struct SphericalSixR {
    /// The chain's links, of the chain itself or, for a shoulder, of its
    /// inverse (`inverted`).
    links: [Isometry3<f64>; 7],
    inverted: bool,
    /// The point in the end frame.
    w_e: Vector3<f64>,
    position: SpatialSolver,
    scale: f64,
}

impl SphericalSixR {
    /// The closed-form solver of the chain `links`, if its last three axes
    /// (or its first three) meet in a point; `scale` bounds the chain's
    /// lengths (its reach).
    pub fn new(links: [Isometry3<f64>; 7], scale: f64) -> Option<SphericalSixR> {
        let inverse: [Isometry3<f64>; 7] = std::array::from_fn(|i| links[6 - i].inverse());
        [(links, false), (inverse, true)]
            .into_iter()
            .find_map(|(l, inverted)| Self::with_wrist(l, inverted, scale))
    }

    /// The solver of `links` with axes 4, 5, 6 through one point, if they are.
    fn with_wrist(links: [Isometry3<f64>; 7], inverted: bool, scale: f64) -> Option<SphericalSixR> {
        // Axis 4: the z axis of its frame; axes 5 and 6 at t_4 = t_5 = 0.
        let a5 = links[4];
        let a6 = links[4] * links[5];
        let w = meeting_point(
            (Point3::origin(), Vector3::z()),
            (
                Point3::from(a5.translation.vector),
                a5.rotation * Vector3::z(),
            ),
            scale,
        )?;
        let on_six = distance_to_line(
            &w,
            &Point3::from(a6.translation.vector),
            &(a6.rotation * Vector3::z()),
        );
        if on_six > MEET_TOL * scale {
            return None;
        }
        let w_e = (links[4] * links[5] * links[6]).inverse() * w;
        let position = SpatialSolver::non_redundant(
            [
                links[1],
                links[2],
                Isometry3::from_parts((links[3] * w).coords.into(), Default::default()),
            ],
            4.0 * scale,
        )
        .ok()?;
        Some(SphericalSixR {
            links,
            inverted,
            w_e: w_e.coords,
            position,
            scale,
        })
    }

    /// Every solution `t` of `T(t) = target`, verified by the forward
    /// kinematics (position within `1e-9` of the scale, rotation within
    /// `1e-9` rad).
    pub fn solve(&self, target: &Isometry3<f64>) -> Vec<[f64; 6]> {
        let goal = if self.inverted {
            target.inverse()
        } else {
            *target
        };
        let l = &self.links;
        let p = l[0].inverse() * (goal * Point3::from(self.w_e));
        let mut out = Vec::new();
        for [t1, t2, t3] in self.position.non_redundant_solutions(&p.coords) {
            let frame3 = l[0] * rz(t1) * l[1] * rz(t2) * l[2] * rz(t3) * l[3];
            let q = (frame3.rotation.inverse() * goal.rotation)
                .to_rotation_matrix()
                .into_inner();
            let abc = [l[4], l[5], l[6]].map(|x| x.rotation.to_rotation_matrix().into_inner());
            for [t4, t5, t6] in three_rotations(&q, &abc[0], &abc[1], &abc[2]) {
                let t = [t1, t2, t3, t4, t5, t6];
                if self.reaches(&t, &goal) {
                    out.push(if self.inverted {
                        [-t6, -t5, -t4, -t3, -t2, -t1]
                    } else {
                        t
                    });
                }
            }
        }
        out
    }

    fn reaches(&self, t: &[f64; 6], goal: &Isometry3<f64>) -> bool {
        let l = &self.links;
        let mut f = l[0];
        for k in 0..6 {
            f = f * rz(t[k]) * l[k + 1];
        }
        (f.translation.vector - goal.translation.vector).norm() <= 1e-9 * self.scale
            && f.rotation.angle_to(&goal.rotation) <= 1e-9
    }
}

/// `Rz(theta)`.
fn rz(theta: f64) -> Isometry3<f64> {
    Isometry3::rotation(Vector3::z() * theta)
}

/// The point where two lines `(point, direction)` meet, if they do (within
/// [`MEET_TOL`] of `scale`) and are not parallel.
fn meeting_point(
    (p1, u1): (Point3<f64>, Vector3<f64>),
    (p2, u2): (Point3<f64>, Vector3<f64>),
    scale: f64,
) -> Option<Point3<f64>> {
    let (u1, u2) = (u1.normalize(), u2.normalize());
    let n = u1.cross(&u2);
    let s2 = n.norm_squared();
    if s2 < 1e-12 {
        return None;
    }
    let d = p2 - p1;
    // Closest points p1 + a u1 and p2 + b u2.
    let a = d.cross(&u2).dot(&n) / s2;
    let b = d.cross(&u1).dot(&n) / s2;
    let (q1, q2) = (p1 + u1 * a, p2 + u2 * b);
    ((q1 - q2).norm() <= MEET_TOL * scale).then(|| Point3::from(0.5 * (q1.coords + q2.coords)))
}

fn distance_to_line(x: &Point3<f64>, p: &Point3<f64>, u: &Vector3<f64>) -> f64 {
    (x - p).cross(&u.normalize()).norm()
}

/// Every `(a, b, c)` with `Rz(a) A Rz(b) B Rz(c) C = Q`:
/// with `v = Q C^T e_z` (the last axis, which `Rz(c)` fixes), `e_z . v =
/// p . Rz(b) q` for `p = A^T e_z`, `q = B e_z` fixes `b` (a degree-1
/// trigonometric equation, up to two roots); `v = Rz(a) (A Rz(b) q)` fixes
/// `a`; `Rz(c) = B^T Rz(b)^T A^T Rz(a)^T Q C^T` fixes `c`. Empty where the
/// axes are degenerate (`p` or `q` along `e_z`) or `Q` is not reached.
pub(crate) fn three_rotations(
    q: &Matrix3<f64>,
    a: &Matrix3<f64>,
    b: &Matrix3<f64>,
    c: &Matrix3<f64>,
) -> Vec<[f64; 3]> {
    let ez = Vector3::z();
    let v = q * c.transpose() * ez;
    let p = a.transpose() * ez;
    let qq = b * ez;
    // p . Rz(b) qq = kc cos b + ks sin b + k0.
    let kc = p.x * qq.x + p.y * qq.y;
    let ks = p.y * qq.x - p.x * qq.y;
    let k0 = p.z * qq.z;
    let amp = kc.hypot(ks);
    if amp < 1e-12 {
        return Vec::new();
    }
    let cosine = (v.z - k0) / amp;
    if cosine.is_nan() || cosine.abs() > 1.0 + 1e-12 {
        return Vec::new();
    }
    let phi = ks.atan2(kc);
    let half = cosine.clamp(-1.0, 1.0).acos();
    let bs: &[f64] = if half == 0.0 { &[0.0] } else { &[-1.0, 1.0] };
    let mut out = Vec::new();
    for &sign in bs {
        let tb = phi + sign * half;
        let rb = rot_z(tb);
        let u = a * rb * qq;
        if u.x.hypot(u.y) < 1e-12 {
            continue;
        }
        let ta = v.y.atan2(v.x) - u.y.atan2(u.x);
        let m = b.transpose()
            * rb.transpose()
            * a.transpose()
            * rot_z(ta).transpose()
            * q
            * c.transpose();
        let tc = m[(1, 0)].atan2(m[(0, 0)]);
        out.push([ta, tb, tc]);
    }
    out
}

fn rot_z(t: f64) -> Matrix3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), t).into_inner()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_kinematics::DhJoint;
    use std::f64::consts::FRAC_PI_2;

    fn links(rows: &[(f64, f64, f64); 6]) -> [Isometry3<f64>; 7] {
        let mut l = [Isometry3::identity(); 7];
        for (k, &(alpha, l_, d)) in rows.iter().enumerate() {
            l[k + 1] = DhJoint { alpha, l: l_, d }.transform(0.0);
        }
        l
    }

    fn forward(l: &[Isometry3<f64>; 7], t: &[f64; 6]) -> Isometry3<f64> {
        let mut f = l[0];
        for k in 0..6 {
            f = f * rz(t[k]) * l[k + 1];
        }
        f
    }

    /// A wrist (iiwa-like forearm) and a shoulder (the iiwa with joints 6-7
    /// merged): every drawn configuration is among the solutions, and every
    /// solution reaches the pose.
    #[test]
    fn spherical_wrists_and_shoulders_are_solved_in_closed_form() {
        let cases = [
            [
                (1.1, 0.4, 0.3),
                (-0.6, 0.7, 0.1),
                (0.9, 0.3, 0.35),
                (-1.2, 0.0, 0.0),
                (0.8, 0.0, 0.0),
                (0.3, 0.1, 0.15),
            ],
            [
                (-FRAC_PI_2, 0.0, 0.34),
                (FRAC_PI_2, 0.0, 0.0),
                (FRAC_PI_2, 0.0, 0.4),
                (-FRAC_PI_2, 0.0, 0.0),
                (-FRAC_PI_2, 0.0, 0.4),
                (0.0, 0.0, 0.126),
            ],
        ];
        for rows in cases {
            let l = links(&rows);
            let s = SphericalSixR::new(l, 2.0).expect("three axes through a point");
            for k in 0..25 {
                let t: [f64; 6] = std::array::from_fn(|j| ((7 * k + 3 * j + 1) as f64).sin() * 2.8);
                let target = forward(&l, &t);
                let sols = s.solve(&target);
                for u in &sols {
                    let f = forward(&l, u);
                    assert!((f.translation.vector - target.translation.vector).norm() < 1e-8);
                    assert!(f.rotation.angle_to(&target.rotation) < 1e-8);
                }
                let found = sols.iter().any(|u| {
                    u.iter()
                        .zip(&t)
                        .all(|(a, b)| crate::curve::circ_dist(*a, *b) < 1e-6)
                });
                assert!(found, "case {rows:?} configuration {t:?} among {sols:?}");
            }
        }
    }

    #[test]
    fn three_rotations_recover_the_angles() {
        let (a, b, c) = (
            Rotation3::from_euler_angles(0.3, -1.1, 0.2).into_inner(),
            Rotation3::from_euler_angles(-0.7, 0.5, 1.3).into_inner(),
            Rotation3::from_euler_angles(0.1, 0.9, -0.4).into_inner(),
        );
        for k in 0..20 {
            let t = [
                (k as f64).sin() * 3.0,
                (k as f64 * 1.7).cos() * 3.0,
                k as f64 * 0.37,
            ];
            let q = rot_z(t[0]) * a * rot_z(t[1]) * b * rot_z(t[2]) * c;
            let sols = three_rotations(&q, &a, &b, &c);
            assert!(sols.iter().any(|s| s
                .iter()
                .zip(&t)
                .all(|(x, y)| crate::curve::circ_dist(*x, *y) < 1e-9)));
            for s in sols {
                let r = rot_z(s[0]) * a * rot_z(s[1]) * b * rot_z(s[2]) * c;
                assert!((r - q).norm() < 1e-9);
            }
        }
        let _ = Point3::<f64>::origin();
    }
}
