//! Early proofs shared by the spatial routes: the angles at which a joint is
//! held to prove that condition C2 fails for it, and the coarse-to-fine order
//! in which rows are asked before a pre-image graph is built.
//!
//! A held-joint probe is a proof, not a sample: a pose none of whose
//! configurations has joint `i` at `q` has `q` outside the projection `P_i`,
//! so `A_i subset of P_i` (C2) fails for any such `q` in `A_i`. The spatial
//! positioning route ([`crate::spatial`], with its spherical-wrist use in
//! [`crate::pose`]) holds a joint in a 3R row, the general 7R route
//! ([`crate::pose::general`]) in a 6R chain.

use crate::arc::Arc;
use std::f64::consts::TAU;

/// How far inside its limit's ends a held-joint probe lies (radians, at most
/// a quarter of the limit's width).
pub const HELD_PROBE_OFFSET: f64 = 1e-3;

/// The angles at which a joint is held to prove that C2 fails for it: a
/// pose none of whose configurations has joint `i` at `q` has `q` outside
/// `P_i`, so `A_i subset of P_i` fails for any `q` in `A_i`. The limit's ends
/// (where a projection usually falls short), moved inside by
/// [`HELD_PROBE_OFFSET`], and its middle; four angles for a full circle.
pub(crate) fn held_probes(limit: Arc) -> Vec<f64> {
    if limit.is_full() {
        return (0..4).map(|k| TAU * k as f64 / 4.0).collect();
    }
    let w = limit.width();
    if w < 1e-9 {
        return vec![limit.start()];
    }
    let d = HELD_PROBE_OFFSET.min(0.25 * w);
    vec![limit.start() + d, limit.end() - d, limit.start() + 0.5 * w]
}

/// Interior angles of a limit beside those of [`held_probes`]: `m - 1`
/// evenly spaced points at most `step` apart (the middle left out), coarse
/// to fine ([`probe_order`]). None for a point limit.
pub(crate) fn interior_held_probes(limit: Arc, step: f64) -> Vec<f64> {
    let w = limit.width();
    if w < 1e-9 {
        return Vec::new();
    }
    let m = (w / step).ceil().max(2.0) as usize;
    let m = m + m % 2; // even: the middle is one of the points, left out
    probe_order(m)
        .into_iter()
        .filter(|&j| j != 0 && 2 * j != m)
        .map(|j| limit.start() + w * j as f64 / m as f64)
        .collect()
}

/// The rows `0..m` coarse to fine: every `2^p`-th row for the largest `2^p <
/// m`, then the rows halfway between, and so on. Reachability and a gap in
/// the swept joint's projection inside its limit are found after a few rows
/// when they are found at all, and the order is fixed, so the result does not
/// depend on it.
pub(crate) fn probe_order(m: usize) -> Vec<usize> {
    let mut stride = 1;
    while 2 * stride < m {
        stride *= 2;
    }
    let mut seen = vec![false; m];
    let mut order = Vec::with_capacity(m);
    loop {
        for t in (0..m).step_by(stride) {
            if !seen[t] {
                seen[t] = true;
                order.push(t);
            }
        }
        if stride == 1 {
            return order;
        }
        stride /= 2;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probe_order_is_a_coarse_to_fine_permutation() {
        for m in [8, 48, 96, 100] {
            let order = probe_order(m);
            let mut sorted = order.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, (0..m).collect::<Vec<_>>(), "m = {m}");
            assert_eq!(order[0], 0);
        }
        assert_eq!(&probe_order(96)[..6], &[0, 64, 32, 16, 48, 80]);
    }

    #[test]
    fn interior_probes_fill_the_limit_between_the_end_probes() {
        let limit = Arc::new(-2.0, 2.5);
        let interior = interior_held_probes(limit, 0.25);
        let mut all: Vec<f64> = held_probes(limit);
        all.extend(&interior);
        let mut offsets: Vec<f64> = all.iter().map(|q| q - limit.start()).collect();
        offsets.sort_by(f64::total_cmp);
        for q in &interior {
            assert!(limit.margin(*q) > 0.0, "{q} not inside {limit:?}");
        }
        // No angle twice, and no gap wider than the step.
        assert!(
            offsets.windows(2).all(|p| p[1] - p[0] > 1e-9),
            "{offsets:?}"
        );
        assert!(
            offsets.windows(2).all(|p| p[1] - p[0] <= 0.25),
            "{offsets:?}"
        );
        assert!(interior_held_probes(Arc::point(0.3), 0.25).is_empty());
    }

    #[test]
    fn held_probes_lie_inside_their_limit() {
        for limit in [
            Arc::new(-2.0, 2.5),
            Arc::new(1.0, 1.002),
            Arc::point(0.3),
            Arc::FULL,
        ] {
            let probes = held_probes(limit);
            assert!(!probes.is_empty());
            for q in probes {
                assert!(limit.margin(q) >= 0.0, "{q} outside {limit:?}");
            }
        }
    }
}
