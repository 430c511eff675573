//! What a front end hears of a design run ([`Observer`]): every evaluated
//! generation (the place to persist it, show it, or stop the run) and each
//! [`Phase`] as it starts. The CLI, the Python package and the farm differ
//! in the observer they pass to [`crate::Designer::run`] (and the evaluator),
//! never in the run.

use crate::generation::GenerationState;
use ftw_workspace::EstimatorSettings;
use std::ops::ControlFlow;

/// A step of a design run, announced as it starts, with the fidelity it
/// measures at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Phase {
    /// The first `generations` generations are scored at the screening
    /// fidelity (`ga.screening_generations`).
    Screening {
        /// Generations at the screening fidelity.
        generations: usize,
        /// The screening fidelity.
        fidelity: EstimatorSettings,
    },
    /// The generations are scored at the job's own fidelity (from the
    /// start, or after the screening generations).
    Search {
        /// The job's fidelity.
        fidelity: EstimatorSettings,
    },
    /// The best `candidates` distinct designs are evaluated at the
    /// verification fidelity.
    Reranking {
        /// Designs re-evaluated.
        candidates: usize,
        /// The verification fidelity.
        fidelity: EstimatorSettings,
    },
    /// Coordinate ascent from the chosen design, at the search's fidelity.
    Refinement {
        /// Evaluations at most.
        max_evaluations: usize,
        /// The search's fidelity.
        fidelity: EstimatorSettings,
    },
    /// The last step, the caller's: the design as it writes it (best.toml)
    /// is measured at the verification fidelity, the headline ratio
    /// (`ftw_report::render_design`). Announced when the run returns a
    /// design (not after a cancel).
    Verification {
        /// The verification fidelity.
        fidelity: EstimatorSettings,
    },
}

impl Phase {
    /// The phase as the farm stores it and the clients show it:
    /// `screening`, `search`, `re-ranking`, `refinement`, `verification`.
    pub fn name(&self) -> &'static str {
        match self {
            Phase::Screening { .. } => "screening",
            Phase::Search { .. } => "search",
            Phase::Reranking { .. } => "re-ranking",
            Phase::Refinement { .. } => "refinement",
            Phase::Verification { .. } => "verification",
        }
    }

    /// The fidelity the phase measures at.
    pub fn fidelity(&self) -> EstimatorSettings {
        match *self {
            Phase::Screening { fidelity, .. }
            | Phase::Search { fidelity }
            | Phase::Reranking { fidelity, .. }
            | Phase::Refinement { fidelity, .. }
            | Phase::Verification { fidelity } => fidelity,
        }
    }
}

/// What a design run reports to its caller, on the run's thread.
pub trait Observer {
    /// A newly evaluated generation (not the one a run resumed from); the
    /// caller may persist it (a run resumed from it ends as this one would)
    /// and may stop the run with `ControlFlow::Break(())` (a cancel: the run
    /// returns at once, unrefined).
    fn generation(&mut self, state: &GenerationState) -> ControlFlow<()>;

    /// A phase starts.
    fn phase(&mut self, phase: Phase) {
        let _ = phase;
    }
}

/// A closure that sees the generations (and no phase) is an observer.
impl<F: FnMut(&GenerationState) -> ControlFlow<()>> Observer for F {
    fn generation(&mut self, state: &GenerationState) -> ControlFlow<()> {
        self(state)
    }
}
