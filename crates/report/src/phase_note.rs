//! The steps of a design after its generations (re-ranking, refinement,
//! verification) as people read them: one description that `ftw design`,
//! the farm's `PhaseEvent` (and so `ftw watch` and the dashboard) share.

use crate::design_files::fidelity_text;
use ftw_designer::{Phase, VERIFICATION_COST};

/// A step after the generations.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseNote {
    /// `re-ranking`, `refinement` or `verification`.
    pub phase: &'static str,
    /// What it does: `8 designs at grid 0.025`.
    pub what: String,
    /// Its evaluations in search evaluations' worth, for a time estimate
    /// from the search's rate.
    pub search_evaluations: f64,
    /// Whether `search_evaluations` is a bound (refinement) or about right.
    pub bound: bool,
}

/// The note of a step after the generations, for a pose task (`pose`) or a
/// position task; `None` for the generations' own phases (screening,
/// search), which the generations' progress shows.
pub fn phase_note(phase: Phase, pose: bool) -> Option<PhaseNote> {
    let at = |fidelity| fidelity_text(&fidelity, pose);
    let note = match phase {
        Phase::Screening { .. } | Phase::Search { .. } => return None,
        Phase::Reranking {
            candidates,
            fidelity,
        } => PhaseNote {
            phase: phase.name(),
            what: format!("{candidates} designs at {}", at(fidelity)),
            search_evaluations: candidates as f64 * VERIFICATION_COST,
            bound: false,
        },
        Phase::Refinement {
            max_evaluations, ..
        } => PhaseNote {
            phase: phase.name(),
            what: format!("{max_evaluations} evaluations at most"),
            search_evaluations: max_evaluations as f64,
            bound: true,
        },
        // The design at the verification fidelity and at the search's.
        Phase::Verification { fidelity } => PhaseNote {
            phase: phase.name(),
            what: format!("the design at {} and its workspace plot", at(fidelity)),
            search_evaluations: 1.0 + 2.0 * VERIFICATION_COST,
            bound: false,
        },
    };
    Some(note)
}
