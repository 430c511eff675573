//! The steps of a design after its generations (re-ranking, refinement,
//! verification) as people read them: one description that `ftw design`,
//! the farm's `PhaseEvent` (and so `ftw watch` and the dashboard) share.

use ftw_designer::Phase;

/// What one evaluation at the verification fidelity costs in search
/// evaluations, about: a quarter of the grid for a planar task, half for a
/// spatial one ([`ftw_designer::verification_settings`]).
pub const VERIFICATION_COST: f64 = 4.0;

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

/// A step the designer announces; `verification` is the verification
/// fidelity as [`crate::fidelity_text`] writes it.
pub fn phase_note(phase: Phase, verification: &str) -> PhaseNote {
    match phase {
        Phase::Reranking { candidates } => PhaseNote {
            phase: "re-ranking",
            what: format!("{candidates} designs at {verification}"),
            search_evaluations: candidates as f64 * VERIFICATION_COST,
            bound: false,
        },
        Phase::Refinement { max_evaluations } => PhaseNote {
            phase: "refinement",
            what: format!("{max_evaluations} evaluations at most"),
            search_evaluations: max_evaluations as f64,
            bound: true,
        },
    }
}

/// The last step, the caller's: the design at the verification fidelity
/// (and at the search's) and its workspace plot.
pub fn verification_note(verification: &str) -> PhaseNote {
    PhaseNote {
        phase: "verification",
        what: format!("the design at {verification} and its workspace plot"),
        search_evaluations: 1.0 + 2.0 * VERIFICATION_COST,
        bound: false,
    }
}
