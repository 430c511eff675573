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

use crate::arc::{Arc, ArcSet};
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
        let infeasible = BranchSample {
            margin: -1.0,
            theta1: 0.0,
            exist: -1.0,
        };
        if self.pose {
            // x = e^{i t1}(a + e^{i tj} b) + e^{i psi} c, psi = t1 + tj + tk = phi - sigma.
            let psi = phi - phi_acc;
            let w = x - cis(psi) * c;
            let (aa, bb) = (a.norm(), b.norm());
            let denom = 2.0 * aa * bb;
            if denom <= 1e-300 {
                return infeasible;
            }
            let cval = (w.norm_sqr() - aa * aa - bb * bb) / denom;
            let exist = 1.0 - cval.abs();
            let tj = a.arg() - b.arg() + sign * cval.clamp(-1.0, 1.0).acos();
            let h = a + cis(tj) * b;
            let t1 = w.arg() - h.arg();
            let tk = psi - t1 - tj;
            let (j, k) = (self.solved[0], self.solved[1]);
            let margin = exist
                .min(self.limits[j].margin(tj))
                .min(self.limits[k].margin(tk));
            BranchSample {
                margin,
                theta1: t1,
                exist,
            }
        } else {
            // x = e^{i t1}(a + e^{i tk} c).
            let (aa, cc) = (a.norm(), c.norm());
            let denom = 2.0 * aa * cc;
            if denom <= 1e-300 {
                return infeasible;
            }
            let cval = (x.norm_sqr() - aa * aa - cc * cc) / denom;
            let exist = 1.0 - cval.abs();
            let tk = a.arg() - c.arg() + sign * cval.clamp(-1.0, 1.0).acos();
            let g = a + cis(tk) * c;
            let t1 = x.arg() - g.arg();
            let margin = exist.min(self.limits[cut_k].margin(tk));
            BranchSample {
                margin,
                theta1: t1,
                exist,
            }
        }
    }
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

/// Every orientation sample of a planar-pose cell: `phi_k = -pi + 2 pi k / N_o`
/// relative to the ray (DESIGN.md section 8).
pub fn planar_orientation_samples(count: usize) -> Vec<f64> {
    (0..count)
        .map(|k| -std::f64::consts::PI + TAU * k as f64 / count as f64)
        .collect()
}
