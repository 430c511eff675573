//! Exact one-parameter sweeps along a self-motion manifold.
//!
//! A branch of a self-motion manifold is parametrised by one swept joint angle
//! `s` over its limit arc; a closed-form inverse kinematics gives the rest of the
//! configuration, in particular the base angle `theta_1(s)`. The branch is
//! *feasible* at `s` where the closed form has a solution and every solved joint
//! lies inside its limits, i.e. where the feasibility margin `F(s) >= 0`
//! (`F` = minimum of the existence margin and the signed limit margins, all
//! continuous in `s`).
//!
//! Samples alone decide nothing here: they only bracket the events. Every end of
//! a feasible interval is a root of `F`, located by bisection to machine
//! precision; a thin feasible window between two samples is found from the local
//! maxima of `F`; and the range of `theta_1` over a feasible interval is taken at
//! its ends and at its interior critical points (`d theta_1 / ds = 0`, the
//! critical points of DESIGN.md section 2), each refined by golden-section search.

use crate::arc::{Arc, ArcSet};
use std::f64::consts::{PI, TAU};

/// Bisection steps: shrink a bracket of at most `2 pi / samples` below 1e-13.
const BISECTION_STEPS: usize = 44;
/// Golden-section steps for an extremum inside two sample steps.
const GOLDEN_STEPS: usize = 48;

/// Largest change of `theta_1` between neighbouring samples of a feasible
/// interval before the gap is halved (radians).
const MAX_THETA1_STEP: f64 = 0.3;
/// Bound on the samples inserted into one feasible interval.
const MAX_INSERTED: usize = 4096;

/// What a branch evaluates to at a swept angle.
#[derive(Debug, Clone, Copy)]
pub struct BranchSample {
    /// Feasibility margin `F(s)`: `>= 0` iff the branch exists at `s` and every
    /// solved joint is inside its limits.
    pub margin: f64,
    /// Base angle `theta_1(s)` (radians, any branch of the angle).
    pub theta1: f64,
    /// Existence margin: `>= 0` where the closed-form solve has solutions
    /// (the same for both branches of a pair).
    pub exist: f64,
}

/// Sample positions of a sweep, ascending: uniform over an arc, plus samples
/// that close in on every fold of the branch pair (see [`SweepGrid::refine_near_folds`]).
#[derive(Debug, Clone)]
pub struct SweepGrid {
    positions: Vec<f64>,
}

/// Samples added on each side of a fold, at distances `step / 2^k`.
const FOLD_SAMPLES: usize = 12;

impl SweepGrid {
    /// Samples of `arc` with about `per_turn` steps per full turn (at least one
    /// step; a zero-width arc is its single angle).
    pub fn over(arc: Arc, per_turn: usize) -> SweepGrid {
        if arc.width() == 0.0 {
            return SweepGrid {
                positions: vec![arc.start()],
            };
        }
        let steps = crate::curve::steps_over(arc.width() / TAU * per_turn as f64);
        let step = arc.width() / steps as f64;
        SweepGrid {
            positions: (0..=steps).map(|t| arc.start() + step * t as f64).collect(),
        }
    }

    /// Adds samples near every fold: where the existence margin `exist(s)`
    /// (`>= 0` where the closed-form solve has solutions) changes sign between
    /// two samples, the fold is located by bisection and samples are placed on
    /// its solvable side at distances `step / 2^k`. Near a fold the solved
    /// joints move like `sqrt(s - s_fold)`, so uniform samples in `s` are far
    /// apart on the manifold there; these keep them close.
    pub fn refine_near_folds(&mut self, exist: impl Fn(f64) -> f64) {
        if self.positions.len() < 2 {
            return;
        }
        let e: Vec<f64> = self.positions.iter().map(|&s| exist(s)).collect();
        let mut extra = Vec::new();
        for t in 0..self.positions.len() - 1 {
            if (e[t] >= 0.0) == (e[t + 1] >= 0.0) {
                continue;
            }
            let (a, b) = (self.positions[t], self.positions[t + 1]);
            let (mut inside, mut outside) = if e[t] >= 0.0 { (a, b) } else { (b, a) };
            for _ in 0..BISECTION_STEPS {
                let mid = 0.5 * (inside + outside);
                if exist(mid) >= 0.0 {
                    inside = mid;
                } else {
                    outside = mid;
                }
            }
            let dir = if inside < outside { -1.0 } else { 1.0 };
            let span = (b - a).abs();
            extra.push(inside);
            for k in 1..=FOLD_SAMPLES {
                extra.push(inside + dir * span / (1u64 << k) as f64);
            }
        }
        if extra.is_empty() {
            return;
        }
        self.positions.extend(extra);
        self.positions.sort_by(f64::total_cmp);
        self.positions.dedup();
    }

    /// The `t`-th sample.
    pub fn at(&self, t: usize) -> f64 {
        self.positions[t]
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Always false: a grid has at least one sample.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}

/// The root of `f` in `[a, b]` where `f(a) >= 0 > f(b)` or the reverse, by
/// bisection; returns the end of the bracket on the feasible side (`f >= 0`).
fn feasible_edge(f: &impl Fn(f64) -> f64, mut inside: f64, mut outside: f64) -> f64 {
    for _ in 0..BISECTION_STEPS {
        let mid = 0.5 * (inside + outside);
        if f(mid) >= 0.0 {
            inside = mid;
        } else {
            outside = mid;
        }
    }
    inside
}

/// Argmax of `f` on `[a, b]` by golden-section search (for unimodal `f`).
///
/// Not the routes' [`crate::curve::golden_search`], and deliberately kept
/// apart: its `1/phi` literal rounds to another `f64` (one ulp below), it
/// moves the upper end on `!(f1 < f2)` (the routes on `f1 >= f2`, which
/// differ for NaN), and it answers the better of the last bracket's points
/// rather than the best seen. Merging would move the planar figures.
fn golden_max(f: &impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> (f64, f64) {
    const INV_PHI: f64 = 0.618_033_988_749_894_8;
    let mut x1 = b - INV_PHI * (b - a);
    let mut x2 = a + INV_PHI * (b - a);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..GOLDEN_STEPS {
        if f1 < f2 {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + INV_PHI * (b - a);
            f2 = f(x2);
        } else {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - INV_PHI * (b - a);
            f1 = f(x1);
        }
    }
    if f1 >= f2 {
        (x1, f1)
    } else {
        (x2, f2)
    }
}

/// `t - reference` wrapped into `(-pi, pi]`, added back to `reference`: the
/// branch of angle `t` closest to `reference` (unwrapping along a curve).
fn unwrap_near(t: f64, reference: f64) -> f64 {
    let mut d = (t - reference).rem_euclid(TAU);
    if d > PI {
        d -= TAU;
    }
    reference + d
}

/// The sample bracket `[a, b]` around sample `t` when `t` is a discrete local
/// maximum of `values` (an end sample counts when it exceeds its one
/// neighbour), else `None`.
fn window_around(values: &[f64], t: usize) -> Option<(usize, usize)> {
    let last = values.len() - 1;
    if last == 0 {
        return None;
    }
    let v = values[t];
    let left_ok = t == 0 || values[t - 1] < v;
    let right_ok = t == last || values[t + 1] < v;
    (left_ok && right_ok).then(|| (t.saturating_sub(1), (t + 1).min(last)))
}

/// Feasible intervals `[s_a, s_b]` of one branch over a sweep grid, exact up to
/// bisection precision. Samples with `F >= 0` that are isolated (a zero-width
/// grid) give degenerate intervals `[s, s]`.
pub fn feasible_intervals(
    branch: &impl Fn(f64) -> BranchSample,
    grid: &SweepGrid,
    first_only: bool,
) -> Vec<(f64, f64)> {
    let f = |s: f64| branch(s).margin;
    let margins: Vec<f64> = (0..grid.len()).map(|t| f(grid.at(t))).collect();
    let mut out = Vec::new();
    let mut open: Option<f64> = None;
    for t in 0..grid.len() {
        let s = grid.at(t);
        let m = margins[t];
        if m >= 0.0 {
            if open.is_none() {
                open = Some(if t == 0 {
                    s
                } else {
                    feasible_edge(&f, s, grid.at(t - 1))
                });
            }
        } else {
            if let Some(a) = open.take() {
                out.push((a, feasible_edge(&f, grid.at(t - 1), s)));
                if first_only {
                    return out;
                }
            } else if let Some((a, b)) = window_around(&margins, t) {
                // A local maximum of F below zero at a sample: the true maximum
                // between its neighbours (or, at an end of the grid, between the
                // end and its one neighbour) may still reach zero: a thin window.
                let (sa, sb) = (grid.at(a), grid.at(b));
                let (s_star, f_star) = golden_max(&f, sa, sb);
                if f_star >= 0.0 {
                    let lo = if f(sa) >= 0.0 {
                        sa
                    } else {
                        feasible_edge(&f, s_star, sa)
                    };
                    let hi = if f(sb) >= 0.0 {
                        sb
                    } else {
                        feasible_edge(&f, s_star, sb)
                    };
                    out.push((lo, hi));
                    if first_only {
                        return out;
                    }
                }
            }
        }
    }
    if let Some(a) = open {
        out.push((a, grid.at(grid.len() - 1)));
    }
    out
}

/// The arc of base angles `{theta_1(s) : s in [s_a, s_b]}` of a continuous
/// branch: the range of the unwrapped angle over the interval ends and its
/// interior critical points (`d theta_1 / ds = 0`).
pub fn theta1_range(
    branch: &impl Fn(f64) -> BranchSample,
    grid: &SweepGrid,
    sa: f64,
    sb: f64,
) -> Arc {
    let th = |s: f64| branch(s).theta1;
    if sb <= sa {
        return Arc::point(th(sa));
    }
    // Sample positions: the ends and the grid samples strictly inside.
    let mut ss = vec![sa];
    for t in 0..grid.len() {
        let s = grid.at(t);
        if s > sa && s < sb {
            ss.push(s);
        }
    }
    ss.push(sb);
    if ss.len() == 2 {
        ss.insert(1, 0.5 * (sa + sb));
    }
    // Near a singular configuration theta_1 can turn fast; where neighbours
    // differ by more than MAX_THETA1_STEP the gap is halved (bounded), so that
    // unwrapping follows the branch and extrema are bracketed.
    let mut raw: Vec<f64> = ss.iter().map(|&s| th(s)).collect();
    let mut k = 0;
    let mut inserted = 0;
    while k + 1 < ss.len() {
        let jump = unwrap_near(raw[k + 1], raw[k]) - raw[k];
        if jump.abs() > MAX_THETA1_STEP && ss[k + 1] - ss[k] > 1e-12 && inserted < MAX_INSERTED {
            let m = 0.5 * (ss[k] + ss[k + 1]);
            ss.insert(k + 1, m);
            raw.insert(k + 1, th(m));
            inserted += 1;
        } else {
            k += 1;
        }
    }
    let mut vals = Vec::with_capacity(ss.len());
    let mut prev = raw[0];
    vals.push(prev);
    for &t in &raw[1..] {
        prev = unwrap_near(t, prev);
        vals.push(prev);
    }
    let (mut lo, mut hi) = (vals[0], vals[0]);
    let negated: Vec<f64> = vals.iter().map(|v| -v).collect();
    for k in 0..vals.len() {
        lo = lo.min(vals[k]);
        hi = hi.max(vals[k]);
        // A discrete extremum (an end sample included: the critical point may
        // lie between the interval's end and the next sample, as next to a
        // fold of the manifold) is refined between its neighbours.
        let reference = vals[k];
        let unwrapped = |s: f64| unwrap_near(th(s), reference);
        if let Some((a, b)) = window_around(&vals, k) {
            let (_, v) = golden_max(&unwrapped, ss[a], ss[b]);
            hi = hi.max(v);
        }
        if let Some((a, b)) = window_around(&negated, k) {
            let (_, v) = golden_max(&|s| -unwrapped(s), ss[a], ss[b]);
            lo = lo.min(-v);
        }
    }
    Arc::from_start_width(lo, hi - lo)
}

/// Base angles of the feasible part of one branch, added to `out`. With
/// `need_range` false only non-emptiness matters: the first feasible point
/// makes `out` the full circle.
///
/// Returns true when the branch has a feasible point.
pub fn sweep_branch(
    branch: &impl Fn(f64) -> BranchSample,
    grid: &SweepGrid,
    need_range: bool,
    out: &mut ArcSet,
) -> bool {
    let intervals = feasible_intervals(branch, grid, !need_range);
    if intervals.is_empty() {
        return false;
    }
    if !need_range {
        *out = ArcSet::full();
        return true;
    }
    for (sa, sb) in intervals {
        out.insert(theta1_range(branch, grid, sa, sb));
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thin_window_between_samples_is_found() {
        // F(s) = 1e-4 - (s - 0.3)^2 is feasible only on |s - 0.3| <= 0.01,
        // far narrower than the sample step.
        let branch = |s: f64| BranchSample {
            margin: 1e-4 - (s - 0.3).powi(2),
            theta1: s,
            exist: 1.0,
        };
        let grid = SweepGrid::over(Arc::new(0.0, 3.0), 12);
        let iv = feasible_intervals(&branch, &grid, false);
        assert_eq!(iv.len(), 1);
        assert!((iv[0].0 - 0.29).abs() < 1e-9 && (iv[0].1 - 0.31).abs() < 1e-9);
    }

    #[test]
    fn theta1_range_finds_interior_extremum() {
        // theta1(s) = sin(s) on [0, 3]: the maximum 1 lies between samples.
        let branch = |s: f64| BranchSample {
            margin: 1.0,
            theta1: s.sin(),
            exist: 1.0,
        };
        let grid = SweepGrid::over(Arc::new(0.0, 3.0), 7);
        let a = theta1_range(&branch, &grid, 0.0, 3.0);
        assert!((a.start() - 0.0).abs() < 1e-12);
        assert!((a.width() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn theta1_range_unwraps_across_pi() {
        let branch = |s: f64| BranchSample {
            margin: 1.0,
            theta1: crate::arc::wrap_signed(PI - 0.5 + s),
            exist: 1.0,
        };
        let grid = SweepGrid::over(Arc::new(0.0, 1.0), 64);
        let a = theta1_range(&branch, &grid, 0.0, 1.0);
        assert!((a.width() - 1.0).abs() < 1e-12);
        assert!((a.start() - (PI - 0.5)).abs() < 1e-12);
    }
}
