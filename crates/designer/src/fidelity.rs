//! The fidelity plan of a design run: at which estimator settings each of
//! its steps measures, derived once from the job's own ([`FidelityPlan::new`]).
//!
//! - **search**: the job's `[estimator]`, at which the generations after
//!   screening, successive halving's promoted chromosomes and the
//!   refinement are scored;
//! - **screening**: twice the grid (at most 0.5) and a quarter of the
//!   orientation samples (at least 1), same seed: the first
//!   `ga.screening_generations` generations and successive halving's screen
//!   (a planar estimate there costs about half a search evaluation, a
//!   spatial one a quarter or less);
//! - **verification**: a quarter of the grid for a planar task and half for
//!   a spatial one, as many orientation samples, and an orientation seed
//!   the search never used (`seed + 1`: other spatial-pose samples, and
//!   planar-pose samples turned off the search's): the re-ranking of the
//!   best designs, the check of the refined one, and the design's headline
//!   ratio (what best.toml's `[estimator]` holds).
//!
//! The key decision: the plan is a value that the run carries into its
//! result ([`crate::DesignResult::plan`]), so the files of a design are
//! rendered from the fidelities it used, and every front end (the CLI,
//! Python, the farm) gets them from here; a change of rule is a change of
//! this file.

use ftw_kinematics::TaskKind;
use ftw_workspace::EstimatorSettings;
use serde::{Deserialize, Serialize};

/// What one evaluation at the verification fidelity costs in search
/// evaluations, about: a planar estimate costs about `1 / grid`, a spatial
/// one at least `1 / grid^2`, so a quarter of the grid (planar) or half
/// (spatial) costs about 4 either way.
pub const VERIFICATION_COST: f64 = 4.0;

/// The three fidelities of a design run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FidelityPlan {
    /// The job's own.
    pub search: EstimatorSettings,
    /// The cheaper one of the schedule's first generations and of
    /// successive halving's screen.
    pub screening: EstimatorSettings,
    /// The finer one of the re-ranking and of the design's ratio.
    pub verification: EstimatorSettings,
}

/// One of the plan's fidelities.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fidelity {
    /// [`FidelityPlan::search`].
    Search,
    /// [`FidelityPlan::screening`].
    Screening,
    /// [`FidelityPlan::verification`].
    Verification,
}

impl FidelityPlan {
    /// The plan of a job searched at `search` for a task of kind `task`
    /// (see the module doc for the rules).
    pub fn new(search: EstimatorSettings, task: TaskKind) -> FidelityPlan {
        let centred = EstimatorSettings {
            grid_shift: [0.0, 0.0],
            ..search
        };
        FidelityPlan {
            search,
            screening: EstimatorSettings {
                grid: (search.grid * 2.0).min(ftw_workspace::estimator::GRID_RANGE.1),
                orientations: (search.orientations / 4).max(1),
                ..search
            },
            verification: EstimatorSettings {
                grid: search.grid / if task.is_planar() { 4.0 } else { 2.0 },
                orientation_seed: search.orientation_seed.wrapping_add(1),
                ..centred
            },
        }
    }

    /// The settings of a fidelity.
    pub fn settings(&self, fidelity: Fidelity) -> EstimatorSettings {
        match fidelity {
            Fidelity::Search => self.search,
            Fidelity::Screening => self.screening,
            Fidelity::Verification => self.verification,
        }
    }

    /// Which fidelity `settings` measure at, on whatever grid shift
    /// ([`crate::shifted_settings`]): the verification's, else the
    /// search's, else the screening's (`None` for settings outside the
    /// plan). Where two coincide (a job at the coarsest grid screens at its
    /// own), the earlier in that order is named.
    pub fn fidelity_of(&self, settings: &EstimatorSettings) -> Option<Fidelity> {
        let unshifted = |s: &EstimatorSettings| EstimatorSettings {
            grid_shift: [0.0, 0.0],
            ..*s
        };
        let s = unshifted(settings);
        [
            Fidelity::Verification,
            Fidelity::Search,
            Fidelity::Screening,
        ]
        .into_iter()
        .find(|&f| unshifted(&self.settings(f)) == s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_verification_fidelity_is_finer_and_sees_other_orientations() {
        let search = EstimatorSettings {
            grid: 0.04,
            orientations: 25,
            orientation_seed: 0,
            grid_shift: [0.0, 0.0],
        };
        let planar = FidelityPlan::new(search, TaskKind::PlanarPose).verification;
        assert_eq!(
            (planar.grid, planar.orientations, planar.orientation_seed),
            (0.01, 25, 1)
        );
        let spatial = FidelityPlan::new(search, TaskKind::SpatialPose).verification;
        assert_eq!(spatial.grid, 0.02);
        let wrap = EstimatorSettings {
            orientation_seed: u64::MAX,
            ..search
        };
        assert_eq!(
            FidelityPlan::new(wrap, TaskKind::SpatialPosition)
                .verification
                .orientation_seed,
            0
        );
    }

    #[test]
    fn the_screening_fidelity_is_coarser_with_fewer_orientations() {
        let search = EstimatorSettings {
            grid: 0.3,
            orientations: 200,
            orientation_seed: 7,
            grid_shift: [0.0, 0.0],
        };
        let plan = FidelityPlan::new(search, TaskKind::SpatialPose);
        assert_eq!(
            (
                plan.screening.grid,
                plan.screening.orientations,
                plan.screening.orientation_seed
            ),
            (0.5, 50, 7)
        );
        let shifted = EstimatorSettings {
            grid_shift: [-0.5, 0.0],
            ..plan.screening
        };
        assert_eq!(plan.fidelity_of(&shifted), Some(Fidelity::Screening));
        assert_eq!(
            plan.fidelity_of(&plan.verification),
            Some(Fidelity::Verification)
        );
        assert_eq!(plan.fidelity_of(&search), Some(Fidelity::Search));
        let other = EstimatorSettings {
            grid: 0.1,
            ..search
        };
        assert_eq!(plan.fidelity_of(&other), None);
    }
}
