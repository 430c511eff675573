//! Agreement statistics of a comparison of the estimator's membership
//! decisions with an oracle's verdicts, and the assertion the comparisons end
//! with. Each disagreement is counted by its direction: for DOR >= 2 the
//! estimator is an inner approximation, so only "oracle-only" misses may occur.

use super::membership::Verdict;
use ftw_workspace::{Arc, TaskPreimage};

/// Agreement statistics of one comparison.
#[derive(Debug, Default)]
pub(crate) struct Tally {
    pub(crate) points: usize,
    pub(crate) agree: usize,
    /// Points the oracle puts inside `W_F`.
    pub(crate) inside: usize,
    /// Disagreements with the estimator saying "in", the oracle "out".
    pub(crate) estimator_only: usize,
    /// Disagreements with the oracle saying "in", the estimator "out".
    pub(crate) oracle_only: usize,
    /// Points where the quick pass disagreed and the thorough one was run.
    pub(crate) settled: usize,
}

impl Tally {
    pub(crate) fn add<C>(&mut self, exact: bool, verdict: &Verdict<C>, thorough: bool) {
        self.points += 1;
        self.inside += usize::from(verdict.member());
        self.settled += usize::from(thorough);
        match (exact, verdict.member()) {
            (true, false) => self.estimator_only += 1,
            (false, true) => self.oracle_only += 1,
            _ => self.agree += 1,
        }
    }

    pub(crate) fn rate(&self) -> f64 {
        self.agree as f64 / self.points.max(1) as f64
    }

    pub(crate) fn summary(&self, label: &str, seconds: f64) {
        println!(
            "{label}: {}/{} agree ({:.2}%): {} inside W_F, {} outside (oracle); disagreements: {} estimator-only, \
             {} oracle-only; {} settled by the thorough pass; {seconds:.1} s",
            self.agree,
            self.points,
            100.0 * self.rate(),
            self.inside,
            self.points - self.inside,
            self.estimator_only,
            self.oracle_only,
            self.settled,
        );
    }
}

/// At least `min_points` points, agreement at least `min_rate`, and at least
/// `min_inside` of the points inside `W_F` (so that both answers are tested).
pub(crate) fn assert_agreement(t: &Tally, min_points: usize, min_rate: f64, min_inside: f64) {
    assert!(t.points >= min_points, "{} points < {min_points}", t.points);
    assert!(
        t.rate() >= min_rate,
        "agreement {:.4} < {min_rate}",
        t.rate()
    );
    let share = t.inside as f64 / t.points as f64;
    assert!(
        share >= min_inside,
        "only {share:.3} of the points are inside W_F"
    );
}

/// The estimator's condition C2 joint by joint at the rotation `beta` (joint
/// 1: `beta` among the shifts of `A_1` inside `P_1`; the others: `A_i` inside
/// `P_i`), for the report of a disagreement.
pub(crate) fn c2_per_joint(pre: &impl TaskPreimage, limits: &[Arc], beta: f64) -> Vec<bool> {
    (0..limits.len())
        .map(|i| {
            if i == 0 {
                pre.projection(0)
                    .shifts_containing(limits[0])
                    .contains(beta)
            } else {
                pre.projection(i).contains_arc(limits[i])
            }
        })
        .collect()
}
