//! Pre-images of planar task points, exactly.
//!
//! A planar arm with link lengths `l_1..l_n` puts its end effector at
//! `x = sum_k l_k e^{i Phi_k}`, `Phi_k = theta_1 + ... + theta_k`, and (pose task)
//! orients it at `phi = Phi_n`. Two facts make the planar pre-image exact:
//!
//! - A chain whose joints are all free reaches exactly the annulus
//!   `max(0, 2 max_k l_k - sum_k l_k) <= |x| <= sum_k l_k` ([`chain_annulus`]).
//! - Locking one joint at `q` leaves such a free chain: joint 1 locked moves the
//!   chain's base to `l_1 e^{iq}`; joint `i >= 2` locked fuses links `i-1` and `i`
//!   into one of length `|l_{i-1} + l_i e^{iq}|`; for a pose task the wrist point
//!   `w = x - l_n e^{i phi}` removes the last link, and joint `n` locked fixes the
//!   direction of link `n-1`. So the projection `P_i` of the whole pre-image is
//!   `{q : c_lo <= cos(q - q_0) <= c_hi}` in closed form ([`PlanarPreimage::projection`]):
//!   condition C2 is decided from exact end points.
//!
//! Condition C1 needs the configurations inside the limits. For those one
//! swept joint (`DOR = 1`) parametrises each branch of the self-motion manifold
//! and a closed-form 2R solve gives the rest; [`crate::sweep`] locates every
//! limit crossing and every critical point of `theta_1` on the branch. For
//! `DOR >= 2` the further swept joints are sampled and the last one is swept
//! exactly.

use crate::arc::{wrap_signed, Arc, ArcSet};
use crate::conditions::TaskPreimage;
use crate::robot::Robot;
use crate::sweep::{sweep_branch, BranchSample, SweepGrid};
use nalgebra::Complex;
use std::f64::consts::TAU;

/// Reach interval `[r_min, r_max]` of a planar chain whose joints are all free:
/// `r_max = sum_k l_k`, `r_min = max(0, 2 max_k l_k - r_max)`.
pub fn chain_annulus(lengths: &[f64]) -> (f64, f64) {
    let sum: f64 = lengths.iter().sum();
    let max = lengths.iter().copied().fold(0.0, f64::max);
    ((2.0 * max - sum).max(0.0), sum)
}

/// `{q : c_lo <= cos(q - q0) <= c_hi}`: empty, one arc or two arcs symmetric
/// about `q0`.
pub fn cos_band(q0: f64, c_lo: f64, c_hi: f64) -> ArcSet {
    if c_lo > 1.0 || c_hi < -1.0 || c_lo > c_hi {
        return ArcSet::empty();
    }
    // cos t >= c_lo  <=>  |t| <= acos(c_lo);  cos t <= c_hi  <=>  |t| >= acos(c_hi).
    let outer = c_lo.max(-1.0).acos();
    let inner = c_hi.min(1.0).acos();
    if inner <= 0.0 {
        return ArcSet::from_arc(Arc::from_start_width(q0 - outer, 2.0 * outer));
    }
    ArcSet::from_arcs([
        Arc::from_start_width(q0 - outer, outer - inner),
        Arc::from_start_width(q0 + inner, outer - inner),
    ])
}

/// `{q : d_min <= |p - lever e^{i(q - q0 + arg p)}| <= d_max}` for a point at
/// distance `dist = |p|`: by the law of cosines
/// `|.|^2 = dist^2 + lever^2 - 2 dist lever cos(q - q0)`.
fn distance_band(dist: f64, lever: f64, q0: f64, d_min: f64, d_max: f64) -> ArcSet {
    let base = dist * dist + lever * lever;
    let two_dl = 2.0 * dist * lever;
    if two_dl <= 1e-300 {
        // The distance does not depend on q.
        let d = base.sqrt();
        return if d >= d_min && d <= d_max {
            ArcSet::full()
        } else {
            ArcSet::empty()
        };
    }
    cos_band(
        q0,
        (base - d_max * d_max) / two_dl,
        (base - d_min * d_min) / two_dl,
    )
}

/// Projection onto joint `i` (0-based) of the position pre-image of `p` for the
/// free chain `lengths` (DESIGN.md section 2, `P_i[f^-1(x)]`).
fn position_projection(lengths: &[f64], p: Complex<f64>, i: usize) -> ArcSet {
    let r = p.norm();
    if i == 0 {
        // Joint 1 locked at q: the rest must reach p from l_1 e^{iq}.
        let (lo, hi) = chain_annulus(&lengths[1..]);
        return distance_band(r, lengths[0], p.arg(), lo, hi);
    }
    // Joint i locked at q fuses links i-1 and i into L(q) = |a + b e^{iq}|; the
    // free chain (others, L) reaches r iff max(0, r - S', 2M' - S' - r) <= L <= r + S'.
    let (a, b) = (lengths[i - 1], lengths[i]);
    let (mut s_other, mut m_other) = (0.0, 0.0f64);
    for (k, &l) in lengths.iter().enumerate() {
        if k != i && k + 1 != i {
            s_other += l;
            m_other = m_other.max(l);
        }
    }
    let l_min = (r - s_other).max(2.0 * m_other - s_other - r).max(0.0);
    let l_max = r + s_other;
    // L^2 = a^2 + b^2 + 2ab cos q.
    distance_band(a, b, std::f64::consts::PI, l_min, l_max)
}

/// The 2R closure `x = e^{i t1}(a + e^{i t} b)`: the existence margin
/// `1 - |cos|` (law of cosines), the angle `t` on the branch `sign` (clamped
/// to the fold where there is no solution) and `t1`. `None` where the
/// sub-chain degenerates to a point.
fn two_link(
    a: Complex<f64>,
    b: Complex<f64>,
    x: Complex<f64>,
    sign: f64,
) -> Option<(f64, f64, f64)> {
    let (aa, bb) = (a.norm(), b.norm());
    let denom = 2.0 * aa * bb;
    if denom <= 1e-300 {
        return None;
    }
    let cval = (x.norm_sqr() - aa * aa - bb * bb) / denom;
    let exist = 1.0 - cval.abs();
    let t = a.arg() - b.arg() + sign * cval.clamp(-1.0, 1.0).acos();
    let h = a + cis(t) * b;
    let t1 = x.arg() - h.arg();
    Some((exist, t, t1))
}

/// The unit vector `e^{i t}`.
fn cis(t: f64) -> Complex<f64> {
    let (s, c) = t.sin_cos();
    Complex::new(c, s)
}

/// How a configuration of the pre-image is recovered in closed form: the
/// swept joints are given, the solved joints follow.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarSolver {
    lengths: Vec<f64>,
    limits: Vec<Arc>,
    pose: bool,
    /// Swept joints sampled on a grid (DOR >= 2), then the one swept exactly.
    outer: Vec<usize>,
    inner: usize,
    /// The solved joints other than joint 1: `[k]` (position) or `[j, k]` (pose).
    solved: Vec<usize>,
    /// The role of each joint, indexed by joint.
    roles: Vec<Role>,
    /// Sweep samples per full turn.
    per_turn: usize,
}

/// What the closed-form solve does with a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    /// Joint 1 and the solved joints.
    Solved,
    /// The exactly swept joint.
    Inner,
    /// A sampled swept joint (DOR >= 2).
    Outer,
}

/// Samples per full turn of the exactly swept joint. The samples only bracket
/// events (every decision is refined to machine precision); 96 resolves the
/// shape of every branch of the validation cases (see docs/validation.md).
pub const SWEEP_SAMPLES_PER_TURN: usize = 96;
/// Samples per full turn of each further swept joint for DOR >= 2.
pub const OUTER_SAMPLES_PER_TURN: usize = 72;

impl PlanarSolver {
    /// The solver for a planar robot: the `DOR` joints among `2..n` with the
    /// narrowest limits are swept (a zero-width limit is then a single exact
    /// sample), the others are solved in closed form.
    ///
    /// # Panics
    /// If the robot's task is not planar.
    pub fn new(robot: &Robot) -> PlanarSolver {
        assert!(robot.task().is_planar(), "planar solver for a spatial task");
        let pose = robot.task().has_orientation();
        let n = robot.dof();
        let limits = robot.limits().to_vec();
        let mut order: Vec<usize> = (1..n).collect();
        order.sort_by(|&a, &b| {
            limits[a]
                .width()
                .total_cmp(&limits[b].width())
                .then(a.cmp(&b))
        });
        let dor = robot.degree_of_redundancy();
        let mut swept: Vec<usize> = order[..dor].to_vec();
        let mut solved: Vec<usize> = order[dor..].to_vec();
        solved.sort_unstable();
        // The exactly swept joint is the widest of the swept ones.
        swept.sort_by(|&a, &b| {
            limits[a]
                .width()
                .total_cmp(&limits[b].width())
                .then(a.cmp(&b))
        });
        let inner = swept.pop().expect("DOR >= 1");
        let mut roles = vec![Role::Solved; n];
        roles[inner] = Role::Inner;
        for &j in &swept {
            roles[j] = Role::Outer;
        }
        PlanarSolver {
            roles,
            lengths: robot.kinematics().lengths(),
            limits,
            pose,
            outer: swept,
            inner,
            solved,
            per_turn: SWEEP_SAMPLES_PER_TURN,
        }
    }

    /// The pre-image of a task point in the ray frame: end effector at `(r, 0)`,
    /// orientation `phi` for pose tasks.
    pub fn at(&self, r: f64, phi: f64) -> PlanarPreimage<'_> {
        let x = Complex::new(r, 0.0);
        let n = self.lengths.len();
        let wrist = if self.pose {
            x - self.lengths[n - 1] * cis(phi)
        } else {
            x
        };
        PlanarPreimage {
            solver: self,
            x,
            phi,
            wrist,
        }
    }

    /// The branch `sign` (+1 or -1) of the closed-form solve with the outer
    /// swept joints at `outer` (angles indexed by joint; other entries ignored)
    /// and the exactly swept joint at `s`: feasibility margin and `theta_1`.
    fn branch(&self, x: Complex<f64>, phi: f64, outer: &[f64], s: f64, sign: f64) -> BranchSample {
        let Some(b) = self.branch_angles(x, phi, outer, s, sign) else {
            return BranchSample {
                margin: -1.0,
                theta1: 0.0,
                exist: -1.0,
            };
        };
        let mut margin = b.exist.min(self.limits[b.k].margin(b.tk));
        if let Some(j) = b.j {
            margin = margin.min(self.limits[j].margin(b.tj));
        }
        BranchSample {
            margin,
            theta1: b.t1,
            exist: b.exist,
        }
    }

    /// The closed-form solve behind [`PlanarSolver::branch`]: the existence
    /// margin `1 - |cos|` of the 2R sub-problem and the solved angles (clamped
    /// to the nearest fold where the sub-problem has no solution). `None`
    /// where the sub-chain degenerates to a point.
    #[inline]
    fn branch_angles(
        &self,
        x: Complex<f64>,
        phi: f64,
        outer: &[f64],
        s: f64,
        sign: f64,
    ) -> Option<BranchAngles> {
        let l = &self.lengths;
        // Partial sums of the chain with theta_1 and the solved joints at zero,
        // split at the solved joints.
        let cut_j = if self.pose {
            self.solved[0]
        } else {
            usize::MAX
        };
        let cut_k = *self.solved.last().expect("one solved joint");
        let zero = Complex::new(0.0, 0.0);
        let (mut a, mut b, mut c) = (zero, zero, zero);
        let mut phi_acc = 0.0;
        for m in 0..l.len() {
            phi_acc += match self.roles[m] {
                Role::Solved => 0.0,
                Role::Inner => s,
                Role::Outer => outer[m],
            };
            let v = l[m] * cis(phi_acc);
            if m >= cut_k {
                c += v;
            } else if m >= cut_j {
                b += v;
            } else {
                a += v;
            }
        }
        if self.pose {
            // x = e^{i t1}(a + e^{i tj} b) + e^{i psi} c, psi = t1 + tj + tk = phi - sigma.
            let psi = phi - phi_acc;
            let w = x - cis(psi) * c;
            let (exist, tj, t1) = two_link(a, b, w, sign)?;
            let tk = psi - t1 - tj;
            Some(BranchAngles {
                exist,
                t1,
                j: Some(self.solved[0]),
                tj,
                k: self.solved[1],
                tk,
            })
        } else {
            // x = e^{i t1}(a + e^{i tk} c).
            let (exist, tk, t1) = two_link(a, c, x, sign)?;
            Some(BranchAngles {
                exist,
                t1,
                j: None,
                tj: 0.0,
                k: cut_k,
                tk,
            })
        }
    }

    /// The whole configuration on branch `sign` with the swept joints at
    /// `outer` and `s` (clamped to the fold where the branch does not exist),
    /// and the existence margin.
    fn configuration(
        &self,
        x: Complex<f64>,
        phi: f64,
        outer: &[f64],
        s: f64,
        sign: f64,
    ) -> Option<(f64, Vec<f64>)> {
        let b = self.branch_angles(x, phi, outer, s, sign)?;
        let mut theta: Vec<f64> = (0..self.lengths.len())
            .map(|m| match self.roles[m] {
                Role::Inner => s,
                Role::Outer => outer[m],
                Role::Solved => 0.0,
            })
            .collect();
        theta[0] = b.t1;
        theta[b.k] = b.tk;
        if let Some(j) = b.j {
            theta[j] = b.tj;
        }
        Some((b.exist, theta.into_iter().map(wrap_signed).collect()))
    }
}

/// The angles of one closed-form solve (joint indices 0-based).
#[derive(Debug, Clone, Copy)]
struct BranchAngles {
    /// `1 - |cos|` of the 2R sub-problem: negative where it has no solution.
    exist: f64,
    /// `theta_1`.
    t1: f64,
    /// The first solved joint of a pose task.
    j: Option<usize>,
    /// Its angle.
    tj: f64,
    /// The last solved joint.
    k: usize,
    /// Its angle.
    tk: f64,
}

/// A self-motion manifold of a planar arm with one degree of redundancy: a
/// closed curve in joint space, sampled in order.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarManifold {
    /// Configurations along the curve (radians, in `[-pi, pi)`); the last
    /// one connects back to the first.
    pub points: Vec<Vec<f64>>,
    /// The range of each joint over the curve: the union of the arcs each
    /// joint sweeps between consecutive points. An inner bound of the true
    /// range (the curve between two samples may overshoot at an extremum),
    /// which approaches it as the sampling is refined.
    pub ranges: Vec<ArcSet>,
}

/// Samples per full turn of the swept joint when tracing manifolds
/// ([`PlanarPreimage::manifolds`]).
pub const MANIFOLD_SAMPLES_PER_TURN: usize = 720;

/// The arc swept by a joint along a short curve piece from `a` to `b` (the
/// shorter way round).
fn piece_arc(a: f64, b: f64) -> Arc {
    let d = wrap_signed(b - a);
    if d >= 0.0 {
        Arc::from_start_width(a, d)
    } else {
        Arc::from_start_width(b, -d)
    }
}

/// The ranges of each joint along a closed sampled curve.
fn closed_curve_ranges(points: &[Vec<f64>], joints: usize) -> Vec<ArcSet> {
    (0..joints)
        .map(|i| {
            ArcSet::from_arcs((0..points.len()).map(|p| {
                let q = (p + 1) % points.len();
                piece_arc(points[p][i], points[q][i])
            }))
        })
        .collect()
}

/// The pre-image `f^-1(x)` of one planar task point (ray frame), queried lazily.
#[derive(Debug, Clone)]
pub struct PlanarPreimage<'a> {
    solver: &'a PlanarSolver,
    x: Complex<f64>,
    phi: f64,
    /// The point the position sub-chain must reach: `x` itself, or the wrist
    /// `x - l_n e^{i phi}` for pose tasks.
    wrist: Complex<f64>,
}

impl PlanarPreimage<'_> {
    fn position_chain(&self) -> &[f64] {
        let l = &self.solver.lengths;
        if self.solver.pose {
            &l[..l.len() - 1]
        } else {
            l
        }
    }
}

impl PlanarPreimage<'_> {
    /// The self-motion manifolds of this point (DESIGN.md section 2), for an
    /// arm with one degree of redundancy; `None` for `DOR >= 2` (their
    /// manifolds are surfaces, not traced here). Empty when the point is
    /// unreachable. The limits of the robot play no part.
    ///
    /// The swept joint `s` runs over the full circle at
    /// [`MANIFOLD_SAMPLES_PER_TURN`] samples; the closed-form 2R solve gives
    /// two branches wherever it has a solution. Where it has one for every
    /// `s`, each branch is a closed curve of its own; otherwise every interval
    /// of `s` with a solution gives one curve, the `+` branch out and the `-`
    /// branch back, joined at the two folds (located by bisection) where the
    /// branches meet.
    pub fn manifolds(&self) -> Option<Vec<PlanarManifold>> {
        let solver = self.solver;
        if !solver.outer.is_empty() {
            return None;
        }
        let n = solver.lengths.len();
        let none = vec![0.0; n];
        let count = MANIFOLD_SAMPLES_PER_TURN;
        let at = |k: usize| TAU * k as f64 / count as f64 - std::f64::consts::PI;
        let exist = |s: f64| {
            solver
                .branch_angles(self.x, self.phi, &none, s, 1.0)
                .map_or(-1.0, |b| b.exist)
        };
        let config = |s: f64, sign: f64| {
            solver
                .configuration(self.x, self.phi, &none, s, sign)
                .map(|(_, t)| t)
        };
        let inside: Vec<bool> = (0..count).map(|k| exist(at(k)) >= 0.0).collect();
        let curve = |points: Vec<Vec<f64>>| PlanarManifold {
            ranges: closed_curve_ranges(&points, n),
            points,
        };
        if inside.iter().all(|&b| b) {
            return Some(
                [1.0, -1.0]
                    .iter()
                    .filter_map(|&sign| {
                        let pts: Option<Vec<_>> = (0..count).map(|k| config(at(k), sign)).collect();
                        pts.map(curve)
                    })
                    .collect(),
            );
        }
        // The fold between an outside sample and an inside one, by bisection
        // on the existence margin (the inside end is kept).
        let fold = |out_s: f64, in_s: f64| {
            let (mut o, mut i) = (out_s, in_s);
            for _ in 0..60 {
                let m = 0.5 * (o + i);
                if exist(m) >= 0.0 {
                    i = m;
                } else {
                    o = m;
                }
            }
            i
        };
        let mut out = Vec::new();
        // Start after an outside sample so that no run wraps past the start.
        let first_out = inside
            .iter()
            .position(|&b| !b)
            .expect("some sample outside");
        let mut k = 0;
        while k < count {
            let idx = (first_out + k) % count;
            if !inside[idx] {
                k += 1;
                continue;
            }
            let start = k;
            while k < count && inside[(first_out + k) % count] {
                k += 1;
            }
            // Samples start..k (offsets from first_out) are inside; the
            // neighbours start - 1 and k are outside. Unwrapped angles keep
            // the bisection intervals short.
            let s_of = |off: usize| at(first_out) + TAU * off as f64 / count as f64;
            let s0 = fold(s_of(start - 1), s_of(start));
            let s1 = fold(s_of(k), s_of(k - 1));
            let mut ss = vec![s0];
            ss.extend((start..k).map(s_of));
            ss.push(s1);
            let mut pts: Vec<Vec<f64>> = Vec::with_capacity(2 * ss.len());
            for &s in &ss {
                pts.extend(config(s, 1.0));
            }
            for &s in ss.iter().rev().skip(1).take(ss.len().saturating_sub(2)) {
                pts.extend(config(s, -1.0));
            }
            if !pts.is_empty() {
                out.push(curve(pts));
            }
        }
        Some(out)
    }
}

impl TaskPreimage for PlanarPreimage<'_> {
    fn reachable(&self) -> bool {
        let (lo, hi) = chain_annulus(self.position_chain());
        let r = self.wrist.norm();
        r >= lo && r <= hi
    }

    fn projection(&self, joint: usize) -> ArcSet {
        let chain = self.position_chain();
        if self.solver.pose && joint == self.solver.lengths.len() - 1 {
            // Joint n locked at q: link n-1 points along phi - q, and the chain
            // before it must reach w - l_{n-1} e^{i(phi - q)}:
            // |.|^2 = |w|^2 + l^2 - 2 |w| l cos(q - (phi - arg w)).
            let n1 = chain.len() - 1;
            let (lo, hi) = chain_annulus(&chain[..n1]);
            return distance_band(
                self.wrist.norm(),
                chain[n1],
                self.phi - self.wrist.arg(),
                lo,
                hi,
            );
        }
        position_projection(chain, self.wrist, joint)
    }

    fn base_angles_within_limits(&self, need_range: bool) -> ArcSet {
        let s = self.solver;
        let mut theta = vec![0.0; s.lengths.len()];
        let mut out = ArcSet::empty();
        let inner_grid = SweepGrid::over(s.limits[s.inner], s.per_turn);
        // Tensor grid over the outer swept joints (empty for DOR = 1).
        let outer_grids: Vec<SweepGrid> = s
            .outer
            .iter()
            .map(|&j| SweepGrid::over(s.limits[j], OUTER_SAMPLES_PER_TURN))
            .collect();
        let mut idx = vec![0usize; outer_grids.len()];
        loop {
            for (d, &j) in s.outer.iter().enumerate() {
                theta[j] = outer_grids[d].at(idx[d]);
            }
            let mut grid = inner_grid.clone();
            grid.refine_near_folds(|v| s.branch(self.x, self.phi, &theta, v, 1.0).exist);
            for sign in [1.0, -1.0] {
                let branch = |v: f64| s.branch(self.x, self.phi, &theta, v, sign);
                if sweep_branch(&branch, &grid, need_range, &mut out) && !need_range {
                    return out;
                }
            }
            if out.is_full() {
                return out;
            }
            // Next outer grid index (odometer order).
            let mut d = 0;
            loop {
                if d == idx.len() {
                    return out;
                }
                idx[d] += 1;
                if idx[d] < outer_grids[d].len() {
                    break;
                }
                idx[d] = 0;
                d += 1;
            }
        }
    }
}

/// Every orientation sample of a planar-pose cell, relative to the ray:
/// `phi_k = -pi + 2 pi (k + u) / N_o` (DESIGN.md section 8), turned by a
/// fraction `u` of a step taken from `seed` ([`planar_orientation_shift`];
/// `u = 0` for seed 0, the default). Another seed gives samples that none
/// of seed 0's coincide with: what a verification of a design searched at
/// one seed evaluates it on.
pub fn planar_orientation_samples(count: usize, seed: u64) -> Vec<f64> {
    let u = planar_orientation_shift(seed);
    (0..count)
        .map(|k| -std::f64::consts::PI + TAU * (k as f64 + u) / count as f64)
        .collect()
}

/// The fraction of a step, in `[0, 1)`, that seed `seed` turns the
/// planar orientation samples by: 0 for seed 0, else the top 53 bits of
/// `seed x 0x9E3779B97F4A7C15` (mod 2^64) over 2^53, so that consecutive
/// seeds spread over the step.
pub fn planar_orientation_shift(seed: u64) -> f64 {
    (seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64 / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_kinematics::{DhRobot, TaskKind};
    use rand::{Rng, SeedableRng};
    use std::f64::consts::PI;

    #[test]
    fn seed_0_keeps_the_planar_orientation_samples_and_another_seed_turns_them_off_them() {
        let base = planar_orientation_samples(25, 0);
        for (k, phi) in base.iter().enumerate() {
            assert_eq!(*phi, -PI + TAU * k as f64 / 25.0);
        }
        let step = TAU / 25.0;
        for seed in [1u64, 2, 7, 0x9E37_79B9_7F4A_7C15, u64::MAX] {
            let u = planar_orientation_shift(seed);
            assert!((0.0..1.0).contains(&u), "seed {seed}: {u}");
            let turned = planar_orientation_samples(25, seed);
            for (a, b) in base.iter().zip(&turned) {
                let off = b - a;
                assert!(off > 1e-6 * step && off < step, "seed {seed}: {off}");
            }
        }
    }

    fn free_robot(task: TaskKind, lengths: &[f64]) -> Robot {
        let n = lengths.len();
        Robot::new(
            DhRobot::planar(lengths),
            task,
            vec![Arc::FULL; n],
            Robot::all_joints(n),
        )
        .unwrap()
    }

    /// Random DOR-1 planar arms and reachable points (ray frame): every
    /// traced configuration reaches the point, and the manifolds' ranges
    /// together cover the closed-form projection of each joint up to the
    /// sampling (and never exceed it).
    fn check_manifolds(task: TaskKind, n: usize, seed: u64) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut traced = 0;
        for _ in 0..40 {
            let lengths: Vec<f64> = (0..n).map(|_| rng.gen_range(0.1..1.0)).collect();
            let robot = free_robot(task, &lengths);
            let theta: Vec<f64> = (0..n).map(|_| rng.gen_range(-PI..PI)).collect();
            let p = robot.kinematics().forward(&theta).translation.vector;
            let (r, heading) = (p.x.hypot(p.y), p.y.atan2(p.x));
            let phi = wrap_signed(theta.iter().sum::<f64>() - heading);
            let solver = PlanarSolver::new(&robot);
            let pre = solver.at(r, phi);
            let manifolds = pre.manifolds().expect("DOR 1");
            assert!(!manifolds.is_empty(), "a reached point has a manifold");
            for m in &manifolds {
                for q in &m.points {
                    let x = robot.kinematics().forward(q).translation.vector;
                    assert!(
                        (x.x - r).abs() < 1e-9 && x.y.abs() < 1e-9,
                        "{x:?} vs ({r}, 0)"
                    );
                    if task == TaskKind::PlanarPose {
                        let d = wrap_signed(q.iter().sum::<f64>() - phi);
                        assert!(d.abs() < 1e-9, "orientation off by {d}");
                    }
                }
            }
            for i in 0..n {
                let union = manifolds
                    .iter()
                    .fold(ArcSet::empty(), |u, m| u.union(&m.ranges[i]));
                let exact = pre.projection(i);
                let gap = exact.measure() - union.measure();
                assert!(
                    (-1e-9..0.02).contains(&gap),
                    "joint {i}: projection {} vs traced {}",
                    exact.measure(),
                    union.measure()
                );
                traced += 1;
            }
        }
        assert_eq!(traced, 40 * n);
    }

    #[test]
    fn planar_position_manifolds_reach_the_point_and_cover_the_projections() {
        check_manifolds(TaskKind::PlanarPosition, 3, 1);
    }

    #[test]
    fn planar_pose_manifolds_reach_the_point_and_cover_the_projections() {
        check_manifolds(TaskKind::PlanarPose, 4, 2);
    }

    #[test]
    fn equal_links_near_full_reach_have_one_manifold_and_dor2_has_none() {
        // L = [1, 1, 1] at r = 2.9: the elbow-up and elbow-down branches meet
        // at two folds, so the pre-image is one closed curve.
        let robot = free_robot(TaskKind::PlanarPosition, &[1.0, 1.0, 1.0]);
        let solver = PlanarSolver::new(&robot);
        assert_eq!(solver.at(2.9, 0.0).manifolds().unwrap().len(), 1);
        assert!(solver.at(3.1, 0.0).manifolds().unwrap().is_empty());
        let four = free_robot(TaskKind::PlanarPosition, &[1.0; 4]);
        assert!(PlanarSolver::new(&four).at(1.0, 0.0).manifolds().is_none());
    }
}
