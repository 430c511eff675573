//! Conditions C1 and C2 and the base-rotation set `B(c)` of a task point.

use crate::arc::{Arc, ArcSet};

/// The pre-image `f^-1(x)` of one task point in the ray frame, as the
/// conditions query it. Implementations answer lazily: `beta_set` asks only
/// what it needs, cheapest first.
pub trait TaskPreimage {
    /// `f^-1(x)` is not empty (all joints free): the point counts for `S_0max`.
    fn reachable(&self) -> bool;

    /// `P_i[f^-1(x)]`: the projection of the whole pre-image (every
    /// self-motion manifold) onto joint `i` (0-based), joints unrestricted.
    fn projection(&self, joint: usize) -> ArcSet;

    /// `A_i subset of P_i` for joint `i >= 2`: exactly
    /// `self.projection(joint).contains_arc(limit)`. An implementation may
    /// refine fewer extremes where the answer is the same: the projection
    /// only grows as extremes are refined, so refinement can stop once the
    /// limit is covered.
    fn covers(&self, joint: usize, limit: Arc) -> bool {
        self.projection(joint).contains_arc(limit)
    }

    /// `T = {theta_1 : theta in f^-1(x), theta_j in A_j for j >= 2}`: the base
    /// angles of the configurations whose other joints lie inside their limits.
    /// With `need_range` false only emptiness matters (an implementation may
    /// return the full circle for a non-empty `T`).
    fn base_angles_within_limits(&self, need_range: bool) -> ArcSet;

    /// `T` as condition C1 with the base limit `a1` uses it, through
    /// `A_1 - T`: [`Self::base_angles_within_limits`], or a subset `T'` of
    /// `T` that an implementation can give more cheaply where it is empty
    /// exactly when `T` is and `A_1 - T'` is the full circle (then so is
    /// `A_1 - T`, the same set, since `T' subset of T`).
    fn base_angles_for_c1(&self, a1: Arc) -> ArcSet {
        self.base_angles_within_limits(!a1.is_full())
    }

    /// A cheap proof that C2 fails for some failure-prone joint `i >= 2`
    /// (`A_i` not a subset of `P_i`), asked before any projection: `true`
    /// only when the full [`TaskPreimage::projection`] of that joint would not
    /// contain its limit either, so [`beta_set`] gives the same answer.
    /// `false` means "not known".
    fn misses_a_limit(&self, limits: &[Arc], failure_prone: &[usize]) -> bool {
        let _ = (limits, failure_prone);
        false
    }
}

/// True when base angles `t`, a subset of `T`, already make `A_1 - t` the
/// full circle for the base limit `a1` (if one is given): then `A_1 - T` is
/// the same full circle, so [`TaskPreimage::base_angles_for_c1`] may return
/// `t` without refining it. Exactly the full circle `[0, 2 pi]`, so the set
/// `B` built from it is the same to the bit.
pub(crate) fn fills_c1(t: &ArcSet, a1: Option<Arc>) -> bool {
    a1.is_some_and(|a1| !t.is_empty() && t.subtracted_from(a1) == ArcSet::full())
}

/// The smallest signed limit margin of joints `2..n` of `theta` (`n` the
/// number of `limits`): `>= 0` exactly when every joint but the base lies
/// inside its limit, the configurations that count for `T` of condition C1.
pub(crate) fn limit_margin(theta: &[f64], limits: &[Arc]) -> f64 {
    theta[1..limits.len()]
        .iter()
        .zip(&limits[1..])
        .map(|(&t, a)| a.margin(t))
        .fold(f64::INFINITY, f64::min)
}

/// The set `B(c)` of base rotations `beta` for which the point rotated by
/// `beta` about joint 1 lies in the failure-tolerant workspace (DESIGN.md
/// section 3):
///
/// - C2 for each failure-prone joint `i >= 2`: `A_i subset of P_i`, all or
///   nothing for the cell, since rotating about joint 1 leaves `P_i` unchanged;
/// - C2 for joint 1 (if failure prone): `{beta : A_1 subset of P_1 + beta}`;
/// - C1: `{beta : theta_1 + beta in A_1 for some theta_1 in T} = A_1 - T`.
///
/// An unreachable point gives the empty set.
pub fn beta_set(pre: &impl TaskPreimage, limits: &[Arc], failure_prone: &[usize]) -> ArcSet {
    if !pre.reachable() {
        return ArcSet::empty();
    }
    if pre.misses_a_limit(limits, failure_prone) {
        return ArcSet::empty();
    }
    for &i in failure_prone.iter().filter(|&&i| i != 0) {
        if !pre.covers(i, limits[i]) {
            return ArcSet::empty();
        }
    }
    let a1 = limits[0];
    let c2_base = if failure_prone.first() == Some(&0) {
        let b = pre.projection(0).shifts_containing(a1);
        if b.is_empty() {
            return b;
        }
        b
    } else {
        ArcSet::full()
    };
    let t = pre.base_angles_for_c1(a1);
    if t.is_empty() {
        return t;
    }
    let c1 = if a1.is_full() {
        ArcSet::full()
    } else {
        t.subtracted_from(a1)
    };
    c2_base.intersection(&c1)
}
