//! One row of the sweep: the 3R sub-problem in joint 1 and the solved
//! joints `a < b`, with the swept joints at fixed values (module notes of
//! [`crate::spatial`]).
//!
//! A row is built once per robot ([`SpatialSolver::row`]: everything but two
//! scalars of `h` is independent of the task point) and solved per point
//! ([`SpatialSolver::solve_row`]): every root of the degree-2 trigonometric
//! polynomial `h(theta_b)` ([`Trig2::roots`]) gives one configuration in
//! closed form, verified against the point (a root at `kappa ~ 0` that does
//! not reach it is dropped).
//!
//! Where joint 1's axis and joint `a`'s are coplanar (they meet, as in a
//! spherical shoulder, or are parallel), `A` and `B` are parallel and
//! `kappa = 0`: `h` degenerates into a square and the elimination above
//! breaks down. The sub-problem then decouples ([`Decoupled`]): with
//! `lambda A + mu B = 0`, the combination `C(theta_b) = lambda T_1 + mu T_2 =
//! 0` does not involve `Z`, a degree-1 trigonometric equation with up to two
//! roots (the classical "distance from the shoulder" or "height" equation),
//! and for each root the non-degenerate equation `Re(conj(V) Z) = T` and
//! `|Z| = |u_xy|` give up to two `Z`: a line cut with a circle.

use super::SpatialSolver;
use crate::curve::{rz, Joints, MAX_JOINTS};
use crate::trig::{LinTrig, Trig2};
use nalgebra::{Matrix3, Vector3};

/// The cell-independent part of one row: the 3R sub-problem with the swept
/// joints at fixed values.
#[derive(Debug, Clone)]
pub struct Row {
    /// Swept joint values (indexed by joint; solved entries unused).
    swept: Joints,
    /// `M1` (rotation and translation).
    r1: Matrix3<f64>,
    t1: Vector3<f64>,
    /// `u(theta_b) = cos E + sin F + G`.
    pub(super) e: Vector3<f64>,
    f: Vector3<f64>,
    g: Vector3<f64>,
    /// Horizontal parts of `M1^T t1` and `M1^T e_z`, and `kappa = A x B`.
    ax: f64,
    ay: f64,
    bx: f64,
    by: f64,
    pub(super) kappa: f64,
    /// `T_1 = rho^2 / 2 + t1_0`, `T_2 = z + t2_0`.
    t1_0: LinTrig,
    t2_0: LinTrig,
    /// `L_1 = alpha_1 + l1_0`, `L_2 = alpha_2 + l2_0`.
    l1_0: LinTrig,
    l2_0: LinTrig,
    /// `L1_0^2 + L2_0^2 - kappa^2 |u_xy|^2`.
    k: Trig2,
    /// The decoupled form of a row with `kappa = 0` (see the module notes).
    pub(super) decoupled: Option<Decoupled>,
}

/// A row whose `A` and `B` are parallel (`kappa = 0`, joint 1's axis and
/// joint `a`'s coplanar): `C = lambda T_1 + mu T_2 = 0` fixes `theta_b`, then
/// `Re(conj(V) Z) = T` (`V`, `T` the larger of `A`, `T_1` or `B`, `T_2`) and
/// `|Z| = |u_xy|` fix `Z`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Decoupled {
    lambda: f64,
    mu: f64,
    /// `V`: `A` when `use_a`, else `B`.
    vx: f64,
    vy: f64,
    use_a: bool,
}

impl Decoupled {
    /// `|V|`, the conditioning of the decoupled row (`A` in units of the reach).
    pub(super) fn strength(&self, reach: f64) -> f64 {
        let v = self.vx.hypot(self.vy);
        if self.use_a {
            v / reach
        } else {
            v
        }
    }
}

/// `|kappa| / R` at or below which a row is solved in its decoupled form.
const DECOUPLED_KAPPA: f64 = 1e-9;

/// One configuration of the pre-image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Configuration {
    /// Joint angles (radians, base first; entries past `n` unused).
    pub theta: Joints,
    /// The solved joint `b`'s angle, the coordinate along the row.
    pub along: f64,
}

impl Row {
    /// `h` for the task point `(r, z)`.
    pub(super) fn h(&self, r: f64, z: f64) -> Trig2 {
        let rho2 = r * r + z * z;
        let a1 = 0.5 * rho2 * self.by - z * self.ay;
        let a2 = z * self.ax - 0.5 * rho2 * self.bx;
        let mut h = self
            .k
            .add_lin(&self.l1_0.scale(2.0 * a1).add(&self.l2_0.scale(2.0 * a2)));
        h.k0 += a1 * a1 + a2 * a2;
        h
    }

    /// The configuration for the root `tb` of `h`, or `None` if it does not
    /// reach the point (a spurious root at `kappa ~ 0`).
    pub(super) fn configuration(
        &self,
        solver: &SpatialSolver,
        r: f64,
        z: f64,
        tb: f64,
    ) -> Option<Configuration> {
        let (s, c) = tb.sin_cos();
        let u = self.e * c + self.f * s + self.g;
        let rho2 = r * r + z * z;
        let t1 = 0.5 * rho2 + self.t1_0.at(c, s);
        let t2 = z + self.t2_0.at(c, s);
        let l1 = t1 * self.by - t2 * self.ay;
        let l2 = self.ax * t2 - self.bx * t1;
        // Z = (L1 + i L2) / kappa = U e^{i theta_a}.
        let arg_z = if self.kappa >= 0.0 {
            l2.atan2(l1)
        } else {
            (-l2).atan2(-l1)
        };
        self.verified(solver, r, z, arg_z - u.y.atan2(u.x), tb, &u)
    }

    /// The configuration with the solved joints at `ta`, `tb` (`u =
    /// u(tb)`), if it reaches the point; `theta_1` in closed form.
    fn verified(
        &self,
        solver: &SpatialSolver,
        r: f64,
        z: f64,
        ta: f64,
        tb: f64,
        u: &Vector3<f64>,
    ) -> Option<Configuration> {
        let (sa, ca) = ta.sin_cos();
        let rz_u = Vector3::new(ca * u.x - sa * u.y, sa * u.x + ca * u.y, u.z);
        let v = self.r1 * rz_u + self.t1;
        let scale = solver.reach;
        let rv = (v.x * v.x + v.y * v.y).sqrt();
        if (v.z - z).abs() > 1e-7 * scale || (rv - r).abs() > 1e-7 * scale {
            return None;
        }
        let t0 = -v.y.atan2(v.x);
        let mut theta = self.swept;
        theta[0] = t0;
        theta[solver.a] = ta;
        theta[solver.b] = tb;
        Some(Configuration { theta, along: tb })
    }

    /// Every configuration of a decoupled row (module notes): the roots of
    /// `C(theta_b) = c_0 + c_c cos + c_s sin`, `theta_b = phi +- acos(-c_0 /
    /// |(c_c, c_s)|)`, and for each the cut of the line `V . Z = T` with the
    /// circle `|Z| = |u_xy|`: `Z = (T / |V|^2) V +- sqrt(|u_xy|^2 - T^2 /
    /// |V|^2) V_perp / |V|`.
    fn solve_decoupled(
        &self,
        dc: &Decoupled,
        solver: &SpatialSolver,
        r: f64,
        z: f64,
    ) -> Vec<Configuration> {
        let rho2 = r * r + z * z;
        let c = self
            .t1_0
            .scale(dc.lambda)
            .add(&self.t2_0.scale(dc.mu))
            .add(&LinTrig {
                c0: dc.lambda * 0.5 * rho2 + dc.mu * z,
                cc: 0.0,
                cs: 0.0,
            });
        let amp = c.cc.hypot(c.cs);
        if amp == 0.0 || c.c0.abs() > amp {
            return Vec::new();
        }
        let phi = c.cs.atan2(c.cc);
        let half = (-c.c0 / amp).clamp(-1.0, 1.0).acos();
        let roots: Vec<f64> = if half == 0.0 {
            vec![phi]
        } else {
            vec![phi - half, phi + half]
        };
        let vn = (dc.vx * dc.vx + dc.vy * dc.vy).sqrt();
        if vn == 0.0 {
            // A = B = 0: theta_a is free on the whole row (no choice of
            // swept joints with such rows is taken, see `conditioning`).
            return Vec::new();
        }
        let mut out = Vec::new();
        for tb in roots {
            let (s, cb) = tb.sin_cos();
            let u = self.e * cb + self.f * s + self.g;
            let t = if dc.use_a {
                0.5 * rho2 + self.t1_0.at(cb, s)
            } else {
                z + self.t2_0.at(cb, s)
            };
            let uxy2 = u.x * u.x + u.y * u.y;
            let along = t / vn;
            let disc = uxy2 - along * along;
            if disc < -1e-12 * solver.reach * solver.reach {
                continue;
            }
            let w = disc.max(0.0).sqrt();
            let (px, py) = (dc.vx / vn, dc.vy / vn);
            let signs: &[f64] = if w == 0.0 { &[1.0] } else { &[-1.0, 1.0] };
            for &sign in signs {
                let zx = along * px - sign * w * py;
                let zy = along * py + sign * w * px;
                let ta = zy.atan2(zx) - u.y.atan2(u.x);
                if let Some(cfg) = self.verified(solver, r, z, ta, tb, &u) {
                    out.push(cfg);
                }
            }
        }
        out.sort_by(|x, y| {
            x.along
                .total_cmp(&y.along)
                .then(x.theta[solver.a].total_cmp(&y.theta[solver.a]))
        });
        out
    }
}

impl SpatialSolver {
    /// The row with the outer swept joints at `outer_vals` and the inner one at `q`.
    pub(super) fn row(&self, outer_vals: &[f64], q: f64) -> Row {
        let n = self.consts.len();
        let mut swept = [0.0; MAX_JOINTS];
        for (&j, &v) in self.outer.iter().zip(outer_vals) {
            swept[j] = v;
        }
        swept[self.inner] = q;
        // M1 = C_0 prod_{0<j<a} Rz(theta_j) C_j; M2 = C_a prod_{a<j<b} ...;
        // w = (C_b prod_{j>b} Rz(theta_j) C_j) origin.
        let chain = |from: usize, to: usize| {
            (from + 1..to).fold(self.consts[from], |m, j| m * rz(swept[j]) * self.consts[j])
        };
        let m1 = chain(0, self.a);
        let m2 = chain(self.a, self.b);
        let w = chain(self.b, n).translation.vector;
        let r1 = *m1.rotation.to_rotation_matrix().matrix();
        let t1 = m1.translation.vector;
        let r2 = *m2.rotation.to_rotation_matrix().matrix();
        let t2 = m2.translation.vector;
        let e = r2 * Vector3::new(w.x, w.y, 0.0);
        let f = r2 * Vector3::new(-w.y, w.x, 0.0);
        let g = r2 * Vector3::new(0.0, 0.0, w.z) + t2;
        let am = r1.transpose() * t1;
        let bm = r1.transpose() * Vector3::z();
        let (ax, ay, bx, by) = (am.x, am.y, bm.x, bm.y);
        let kappa = ax * by - ay * bx;
        // |u|^2 = |E|^2 + |G|^2 + 2 (E.G) cos + 2 (F.G) sin (E, F orthogonal, equal length).
        let n_u = LinTrig {
            c0: e.norm_squared() + g.norm_squared(),
            cc: 2.0 * e.dot(&g),
            cs: 2.0 * f.dot(&g),
        };
        let uz = LinTrig {
            c0: g.z,
            cc: e.z,
            cs: f.z,
        };
        let t1_0 = n_u
            .add(&LinTrig {
                c0: t1.norm_squared(),
                cc: 0.0,
                cs: 0.0,
            })
            .scale(-0.5)
            .add(&uz.scale(-am.z));
        let t2_0 = LinTrig {
            c0: -t1.z,
            cc: 0.0,
            cs: 0.0,
        }
        .add(&uz.scale(-bm.z));
        let l1_0 = t1_0.scale(by).add(&t2_0.scale(-ay));
        let l2_0 = t2_0.scale(ax).add(&t1_0.scale(-bx));
        // |u_xy|^2 = |u|^2 - u_z^2.
        let uxy2 = uz.mul(&uz).scale(-1.0).add_lin(&n_u);
        let k = l1_0
            .mul(&l1_0)
            .add(&l2_0.mul(&l2_0))
            .add(&uxy2.scale(-kappa * kappa));
        let decoupled = (kappa.abs() <= DECOUPLED_KAPPA * self.reach).then(|| {
            // A = c B (use B) or B = c A (use A), whichever is the larger.
            let (na, nb) = (ax.hypot(ay) / self.reach, bx.hypot(by));
            if nb >= na {
                let c = if nb > 0.0 {
                    (ax * bx + ay * by) / (nb * nb)
                } else {
                    0.0
                };
                Decoupled {
                    lambda: 1.0,
                    mu: -c,
                    vx: bx,
                    vy: by,
                    use_a: false,
                }
            } else {
                let a2 = ax * ax + ay * ay;
                let c = (ax * bx + ay * by) / a2;
                Decoupled {
                    lambda: -c,
                    mu: 1.0,
                    vx: ax,
                    vy: ay,
                    use_a: true,
                }
            }
        });
        Row {
            swept,
            r1,
            t1,
            e,
            f,
            g,
            ax,
            ay,
            bx,
            by,
            kappa,
            t1_0,
            t2_0,
            l1_0,
            l2_0,
            k,
            decoupled,
        }
    }

    /// The configurations of [`Self::solve_row`] whose solved joint `b` lies
    /// within `radius` of `center`, and maybe some more, the same to the bit
    /// and in the same order ([`Trig2::roots_near`]): for a search that
    /// wants the point of one branch near a known one.
    pub(super) fn solve_row_near(
        &self,
        row: &Row,
        r: f64,
        z: f64,
        center: f64,
        radius: f64,
    ) -> Vec<Configuration> {
        if let Some(dc) = &row.decoupled {
            return row.solve_decoupled(dc, self, r, z);
        }
        let mut out = Vec::new();
        for tb in row.h(r, z).roots_near(center, radius) {
            if let Some(c) = row.configuration(self, r, z, tb) {
                out.push(c);
            }
        }
        out
    }

    /// Every configuration of the row for the point `(r, z)`, ordered along it.
    pub(super) fn solve_row(&self, row: &Row, r: f64, z: f64) -> Vec<Configuration> {
        if let Some(dc) = &row.decoupled {
            return row.solve_decoupled(dc, self, r, z);
        }
        let mut out = Vec::new();
        for tb in row.h(r, z).roots() {
            if let Some(c) = row.configuration(self, r, z, tb) {
                out.push(c);
            }
        }
        out
    }
}
