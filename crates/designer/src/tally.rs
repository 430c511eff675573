//! [`Tallied`]: an evaluator that counts the chromosomes it is sent at each
//! of a run's fidelities and the wall time spent inside the estimator, for
//! the front ends that report them (the CLI's progress line and run.json,
//! the Python package's `evaluations`). It changes no result.

use crate::chromosome::Chromosome;
use crate::evaluator::{Evaluation, Evaluator};
use crate::fidelity::{Fidelity, FidelityPlan};
use ftw_workspace::EstimatorSettings;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::Instant;

/// `inner`, counting by fidelity of `plan` (settings outside the plan count
/// as the search's). It offers no overlapping batches
/// ([`Evaluator::concurrent`]), whatever `inner` does: its wall times are
/// those of one batch at a time.
#[derive(Debug)]
pub struct Tallied<E> {
    inner: E,
    plan: FidelityPlan,
    /// Chromosomes sent, by fidelity (search, screening, verification).
    sent: [AtomicUsize; 3],
    /// Nanoseconds inside the batches, by fidelity.
    nanos: [AtomicU64; 3],
}

fn slot(f: Fidelity) -> usize {
    match f {
        Fidelity::Search => 0,
        Fidelity::Screening => 1,
        Fidelity::Verification => 2,
    }
}

impl<E: Evaluator> Tallied<E> {
    /// Counts what `inner` is sent, by the fidelities of `plan`.
    pub fn new(inner: E, plan: FidelityPlan) -> Tallied<E> {
        Tallied {
            inner,
            plan,
            sent: Default::default(),
            nanos: Default::default(),
        }
    }

    /// Chromosomes sent at `fidelity` so far.
    pub fn evaluations(&self, fidelity: Fidelity) -> usize {
        self.sent[slot(fidelity)].load(Ordering::Relaxed)
    }

    /// Wall time inside the batches at `fidelity`, seconds.
    pub fn seconds(&self, fidelity: Fidelity) -> f64 {
        self.nanos[slot(fidelity)].load(Ordering::Relaxed) as f64 * 1e-9
    }

    /// The measured wall time of one evaluation at the search's fidelity
    /// (`None` before the first), for the time estimates of the phases.
    pub fn seconds_per_search_evaluation(&self) -> Option<f64> {
        let n = self.evaluations(Fidelity::Search);
        (n > 0).then(|| self.seconds(Fidelity::Search) / n as f64)
    }
}

impl<E: Evaluator> Evaluator for Tallied<E> {
    fn settings(&self) -> EstimatorSettings {
        self.inner.settings()
    }

    fn evaluate_at(&self, settings: &EstimatorSettings, batch: &[Chromosome]) -> Vec<Evaluation> {
        let t = Instant::now();
        let out = self.inner.evaluate_at(settings, batch);
        let k = slot(self.plan.fidelity_of(settings).unwrap_or(Fidelity::Search));
        let nanos = u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.nanos[k].fetch_add(nanos, Ordering::Relaxed);
        self.sent[k].fetch_add(batch.len(), Ordering::Relaxed);
        out
    }
}
