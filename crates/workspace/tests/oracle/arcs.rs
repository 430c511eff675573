//! Measures on arc sets that the comparisons need and the estimator does not:
//! how far an angle lies outside a set, a set widened by a tolerance, and the
//! measure of the symmetric difference of two sets.

use ftw_workspace::{Arc, ArcSet};

/// The set widened by `eps` on either side of every arc.
pub(crate) fn dilate(set: &ArcSet, eps: f64) -> ArcSet {
    ArcSet::from_arcs(set.arcs().into_iter().map(|a| {
        if a.is_full() {
            a
        } else {
            Arc::from_start_width(a.start() - eps, a.width() + 2.0 * eps)
        }
    }))
}

/// Measure of the symmetric difference of two arc sets, as `|a u b| - |a n b|`
/// (clamped at 0; the pose oracle's [`crate::oracle::pose::symmetric_difference`]
/// rounds differently and is kept apart).
pub(crate) fn symmetric_difference(a: &ArcSet, b: &ArcSet) -> f64 {
    (a.union(b).measure() - a.intersection(b).measure()).max(0.0)
}

/// How far (radians) `t` lies outside the set: 0 inside, `+inf` for the empty set.
pub(crate) fn distance_outside(set: &ArcSet, t: f64) -> f64 {
    set.arcs()
        .iter()
        .map(|a| (-a.margin(t)).max(0.0))
        .fold(f64::INFINITY, f64::min)
}
