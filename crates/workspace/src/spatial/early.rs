//! What a spatial pre-image decides before its graph is built, each step a
//! proof, so the answers are those of the full graph:
//!
//! - **reachability**: the pre-image is empty exactly when every precomputed
//!   row is (the graph's vertices are the roots of its rows and of rows
//!   bisected between two rows whose root counts differ), so the rows are
//!   asked coarse to fine ([`probe_order`](crate::probes::probe_order)) and
//!   the first root decides;
//! - **C2 fails** for a failure-prone joint `i >= 2` (`DOR = 1`) when a row
//!   of the swept joint at an angle inside `A_i` (strictly, no tolerance) has
//!   no root (the graph's
//!   pieces join consecutive rows only, so no piece crosses that angle), or
//!   when the 3R row with joint `i` held at an angle of `A_i` has none (the
//!   held-joint probes of [`crate::probes`]; that angle is outside `P_i`).
//!
//! The rows solved here are kept and the graph reuses them, so a point that
//! needs its graph solves every row once.

use super::rows::Configuration;
use super::SpatialPreimage;

impl SpatialPreimage<'_> {
    /// Whether `(r, z)` is within the reach sphere, where rows can have roots.
    pub(super) fn within_reach(&self) -> bool {
        let s = self.solver;
        self.r * self.r + self.z * self.z <= s.reach * s.reach
    }

    /// Whether precomputed row `t` of outer sample `o` has no root; solved
    /// once and kept for the graph ([`Self::take_solved`]).
    fn row_is_empty(&self, o: usize, t: usize) -> bool {
        let s = self.solver;
        let m = s.rows_per_turn;
        let mut solved = self.solved.borrow_mut();
        if solved.is_empty() {
            solved.resize(s.rows.len() * m, None);
        }
        solved[o * m + t]
            .get_or_insert_with(|| {
                self.early_rows.set(self.early_rows.get() + 1);
                s.solve_row(&s.rows[o][t], self.r, self.z)
            })
            .is_empty()
    }

    /// The roots of precomputed row `t` of outer sample `o`, taken from the
    /// rows solved early where it was, else solved now (for the graph).
    pub(super) fn take_solved(&self, o: usize, t: usize) -> Vec<Configuration> {
        let s = self.solver;
        let m = s.rows_per_turn;
        self.solved
            .borrow_mut()
            .get_mut(o * m + t)
            .and_then(Option::take)
            .unwrap_or_else(|| s.solve_row(&s.rows[o][t], self.r, self.z))
    }

    /// `f^-1(x)` is not empty: from the graph if it is built, else from the
    /// rows coarse to fine, stopping at the first root.
    pub(super) fn reachable_early(&self) -> bool {
        if let Some(g) = self.graph.get() {
            return !g.vertices.is_empty();
        }
        if let Some(known) = self.reachable.get() {
            return known;
        }
        let s = self.solver;
        let found = self.within_reach()
            && (0..s.rows.len()).any(|o| s.probe_order.iter().any(|&t| !self.row_is_empty(o, t)));
        self.reachable.set(Some(found));
        found
    }

    /// A proof that C2 fails for one of the failure-prone joints `i >= 2`
    /// under the solver's own limits, before the graph (module notes):
    /// `DOR = 1` only, and only where the graph is not built yet.
    pub(crate) fn misses_own_limit(&self, failure_prone: &[usize]) -> bool {
        let s = self.solver;
        if !s.outer.is_empty() || self.graph.get().is_some() || !self.reachable_early() {
            return false;
        }
        let prone = |i: usize| i != 0 && failure_prone.contains(&i);
        // The held probes first, one row each; the swept joint's rows last,
        // since a point that passes needs them all for its graph anyway.
        let held = s.held.iter().any(|h| {
            prone(h.joint) && {
                self.held_rows.set(self.held_rows.get() + 1);
                h.solver.solve_row(&h.row, self.r, self.z).is_empty()
            }
        });
        held || (prone(s.inner)
            && s.probe_order.iter().any(|&t| {
                s.limits[s.inner].margin(s.row_angle(t)) >= 0.0 && self.row_is_empty(0, t)
            }))
    }
}
