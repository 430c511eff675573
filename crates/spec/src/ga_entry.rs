//! The `[ga]` table of a job file: its entries as written ([`GaEntry`]),
//! the GA settings they give ([`GaEntry::settings`], checked field by field)
//! and the way back ([`GaEntry::from`], what a result file records). Both
//! directions live here, next to the entries, so that a new GA setting
//! touches this file and `ftw-designer`'s settings only.

use crate::error::SpecError;
use ftw_designer::{GaSettings, Polish};
use serde::{Deserialize, Serialize};

/// The `[ga]` table (DESIGN.md section 4 defaults when omitted).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaEntry {
    /// Population size (default 20 x free genes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub population: Option<usize>,
    /// Seeded share of the initial population (0.75).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeded_fraction: Option<f64>,
    /// Elite share (0.05).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elite_fraction: Option<f64>,
    /// Share of children mutated (0.15).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mutated_fraction: Option<f64>,
    /// Per-gene mutation probability (0.01).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gene_mutation_probability: Option<f64>,
    /// Generations at most, the initial one included (100).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_generations: Option<usize>,
    /// Stop after this many generations without improvement (20).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stall_generations: Option<usize>,
    /// Restarts after a stall: a new initial population in place of the
    /// stop, this many times at most; the run's best is kept (0; in [0,
    /// 100]; not with `shift_grid`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restarts: Option<usize>,
    /// Refinement evaluations at most (200; 0 disables refinement).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refine_max_evaluations: Option<usize>,
    /// Distinct designs re-evaluated at the verification fidelity before
    /// refinement (8; 0 disables the re-ranking; at most 64).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rerank: Option<usize>,
    /// Generations scored at the screening fidelity (twice the grid, a
    /// quarter of the orientations) before the job's own (0, off; less
    /// than `max_generations`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub screening_generations: Option<usize>,
    /// Successive halving: the share of each generation's new chromosomes
    /// that, best at the screening fidelity first, are scored at the job's
    /// fidelity; the elites always are (1, off; in (0, 1]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub promoted_fraction: Option<f64>,
    /// Sub-populations that breed apart (1; in [1, population / 2]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub islands: Option<usize>,
    /// With islands, generations between ring migrations of each island's
    /// best (10; 0: never).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub migration_interval: Option<usize>,
    /// With islands, generations between restarts of the weakest island
    /// from a fresh seeded population (0: never; else at least 2,
    /// with at least 2 islands).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub island_restart_interval: Option<usize>,
    /// Score each generation on a grid whose sample points are moved inside
    /// their cells (false: the cell centres throughout).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shift_grid: Option<bool>,
    /// With `shift_grid`, generations on each lattice (10; at least 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shift_interval: Option<usize>,
    /// With `shift_grid`, each lattice after the first has orientation
    /// samples of its own (false).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shift_orientations: Option<bool>,
    /// The local search after refinement: `"off"` or `"nelder-mead"`
    /// (off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polish: Option<String>,
    /// Polish: the designs it starts from, the refined one and the best
    /// other re-ranked ones (4; in [1, 64]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polish_starts: Option<usize>,
    /// Polish: candidates at most, all starts together (2000; in [1,
    /// 1000000]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polish_max_evaluations: Option<usize>,
    /// Polish: the first simplex's size as a fraction of each gene's range
    /// (0.05; in (0, 1]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polish_initial_step: Option<f64>,
    /// Polish: the simplex size at which it restarts with half the step,
    /// and below which it ends (0.002; in (0, 1]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polish_min_step: Option<f64>,
}

/// Largest `ga.rerank`: each re-ranked design costs about 4 search
/// evaluations.
pub(crate) const RERANK_MAX: usize = 64;

/// Largest `ga.restarts` (each restart runs at least `stall_generations`
/// more generations, all within `max_generations`).
pub(crate) const RESTARTS_MAX: usize = 100;

/// Largest `ga.polish_max_evaluations` (as `ga.refine_max_evaluations`'s).
pub(crate) const POLISH_MAX: usize = crate::cost::REFINE_MAX;

impl GaEntry {
    /// The GA settings of this table over DESIGN.md section 4's defaults,
    /// for a job with `free` free genes; the error names the field
    /// (`ga.population`) and the allowed range.
    pub(crate) fn settings(&self, free: usize) -> Result<GaSettings, SpecError> {
        let g = self;
        let mut s = GaSettings::default();
        if let Some(p) = g.population {
            if p < 2 {
                return Err(SpecError::field(
                    "ga.population",
                    format!("must be >= 2, got {p}"),
                ));
            }
            s.population = Some(p);
        }
        for (field, v, slot) in [
            ("seeded_fraction", g.seeded_fraction, &mut s.seeded_fraction),
            ("elite_fraction", g.elite_fraction, &mut s.elite_fraction),
            (
                "mutated_fraction",
                g.mutated_fraction,
                &mut s.mutation_fraction,
            ),
            (
                "gene_mutation_probability",
                g.gene_mutation_probability,
                &mut s.gene_mutation_probability,
            ),
        ] {
            if let Some(v) = v {
                if !(0.0..=1.0).contains(&v) {
                    return Err(SpecError::field(
                        format!("ga.{field}"),
                        format!("must be in [0, 1], got {v}"),
                    ));
                }
                *slot = v;
            }
        }
        for (field, v, slot) in [
            ("max_generations", g.max_generations, &mut s.max_generations),
            (
                "stall_generations",
                g.stall_generations,
                &mut s.stall_generations,
            ),
        ] {
            if let Some(v) = v {
                if v < 1 {
                    return Err(SpecError::field(
                        format!("ga.{field}"),
                        format!("must be >= 1, got {v}"),
                    ));
                }
                *slot = v;
            }
        }
        if let Some(v) = g.restarts {
            if v > RESTARTS_MAX {
                return Err(SpecError::field(
                    "ga.restarts",
                    format!("must be in [0, {RESTARTS_MAX}], got {v}"),
                ));
            }
            s.restarts = v;
        }
        if let Some(v) = g.refine_max_evaluations {
            s.refine_max_evaluations = v;
        }
        if let Some(v) = g.rerank {
            if v > RERANK_MAX {
                return Err(SpecError::field(
                    "ga.rerank",
                    format!("must be in [0, {RERANK_MAX}], got {v}"),
                ));
            }
            s.rerank = v;
        }
        if let Some(v) = g.screening_generations {
            if v >= s.max_generations {
                return Err(SpecError::field(
                    "ga.screening_generations",
                    format!(
                        "must be less than ga.max_generations ({}), got {v}",
                        s.max_generations
                    ),
                ));
            }
            s.screening_generations = v;
        }
        if let Some(v) = g.promoted_fraction {
            if !(v > 0.0 && v <= 1.0) {
                return Err(SpecError::field(
                    "ga.promoted_fraction",
                    format!("must be in (0, 1], got {v}"),
                ));
            }
            s.promoted_fraction = v;
        }
        if let Some(v) = g.islands {
            s.islands = v;
        }
        if let Some(v) = g.migration_interval {
            s.migration_interval = v;
        }
        if let Some(v) = g.island_restart_interval {
            s.island_restart_interval = v;
        }
        if let Some(v) = g.shift_grid {
            s.shift_grid = v;
        }
        if let Some(v) = g.shift_interval {
            s.shift_interval = v;
        }
        if let Some(v) = g.shift_orientations {
            s.shift_orientations = v;
        }
        if let Some(v) = &g.polish {
            s.polish = Polish::from_name(v).ok_or_else(|| {
                SpecError::field(
                    "ga.polish",
                    format!("must be \"off\" or \"nelder-mead\", got \"{v}\""),
                )
            })?;
        }
        for (field, v, max, slot) in [
            (
                "polish_starts",
                g.polish_starts,
                RERANK_MAX,
                &mut s.polish_starts,
            ),
            (
                "polish_max_evaluations",
                g.polish_max_evaluations,
                POLISH_MAX,
                &mut s.polish_max_evaluations,
            ),
        ] {
            if let Some(v) = v {
                if !(1..=max).contains(&v) {
                    return Err(SpecError::field(
                        format!("ga.{field}"),
                        format!("must be in [1, {max}], got {v}"),
                    ));
                }
                *slot = v;
            }
        }
        if let Some(v) = g.polish_initial_step {
            s.polish_initial_step = v;
        }
        if let Some(v) = g.polish_min_step {
            s.polish_min_step = v;
        }
        s.validate(free).map_err(|e| {
            let t = e
                .to_string()
                .replace("ga.mutation_fraction", "ga.mutated_fraction");
            match t.split_once(": ") {
                Some((f, r)) => SpecError::field(f, r),
                None => SpecError::field("ga", t),
            }
        })?;
        crate::cost::check_ga_cost(
            s.population_size(free),
            s.max_generations,
            s.stall_generations,
            s.refine_max_evaluations,
            (s.polish != Polish::Off).then_some(s.polish_max_evaluations),
        )?;
        Ok(s)
    }
}

impl From<&GaSettings> for GaEntry {
    /// The entries that give `s`: every field, except `population` when it
    /// is the default (20 x the free genes, which this table does not know;
    /// see `DesignJob::ga_entry`), `shift_grid` and `shift_interval` when
    /// the grid does not shift, `shift_orientations` when false, `restarts` and
    /// `island_restart_interval` when 0 and the `polish` entries
    /// when it is off
    /// (they change nothing then, and result files stay as they were
    /// before the setting existed).
    fn from(s: &GaSettings) -> GaEntry {
        let polished = s.polish != Polish::Off;
        GaEntry {
            population: s.population,
            seeded_fraction: Some(s.seeded_fraction),
            elite_fraction: Some(s.elite_fraction),
            mutated_fraction: Some(s.mutation_fraction),
            gene_mutation_probability: Some(s.gene_mutation_probability),
            max_generations: Some(s.max_generations),
            stall_generations: Some(s.stall_generations),
            restarts: (s.restarts > 0).then_some(s.restarts),
            refine_max_evaluations: Some(s.refine_max_evaluations),
            rerank: Some(s.rerank),
            screening_generations: Some(s.screening_generations),
            promoted_fraction: Some(s.promoted_fraction),
            islands: Some(s.islands),
            migration_interval: Some(s.migration_interval),
            island_restart_interval: (s.island_restart_interval > 0)
                .then_some(s.island_restart_interval),
            shift_grid: s.shift_grid.then_some(true),
            shift_interval: s.shift_grid.then_some(s.shift_interval),
            shift_orientations: s.shift_orientations.then_some(true),
            polish: polished.then(|| s.polish.name().to_string()),
            polish_starts: polished.then_some(s.polish_starts),
            polish_max_evaluations: polished.then_some(s.polish_max_evaluations),
            polish_initial_step: polished.then_some(s.polish_initial_step),
            polish_min_step: polished.then_some(s.polish_min_step),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The way back gives the settings again, defaults and a shifted grid
    /// included.
    #[test]
    fn the_entry_of_settings_gives_the_same_settings() {
        let free = 8;
        for s in [
            GaSettings::default(),
            GaSettings {
                population: Some(60),
                islands: 3,
                promoted_fraction: 0.25,
                screening_generations: 4,
                shift_grid: true,
                shift_interval: 3,
                ..GaSettings::default()
            },
            GaSettings {
                shift_grid: true,
                shift_orientations: true,
                ..GaSettings::default()
            },
            GaSettings {
                polish: Polish::NelderMead,
                polish_starts: 3,
                polish_max_evaluations: 500,
                polish_min_step: 0.001,
                ..GaSettings::default()
            },
            GaSettings {
                restarts: 3,
                ..GaSettings::default()
            },
            GaSettings {
                islands: 4,
                island_restart_interval: 30,
                shift_grid: true,
                ..GaSettings::default()
            },
        ] {
            assert_eq!(GaEntry::from(&s).settings(free).unwrap(), s);
        }
        let entry = GaEntry::from(&GaSettings::default());
        assert_eq!((entry.shift_grid, entry.shift_interval), (None, None));
        assert_eq!(entry.shift_orientations, None);
        assert_eq!((entry.polish, entry.polish_starts), (None, None));
        assert_eq!(entry.restarts, None);
        assert_eq!(entry.island_restart_interval, None);
    }
}
