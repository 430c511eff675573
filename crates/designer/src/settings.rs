//! The GA settings of a job, with the defaults of DESIGN.md section 4.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Every number of the GA; [`GaSettings::default`] is DESIGN.md section 4.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GaSettings {
    /// Population size; `None` means 20 x the number of free genes.
    pub population: Option<usize>,
    /// Fraction of the initial population made by the [`crate::Seeder`] (0.75);
    /// the rest is uniformly random.
    pub seeded_fraction: f64,
    /// Fraction of each generation passed on unchanged, best first (0.05;
    /// at least one chromosome when positive).
    pub elite_fraction: f64,
    /// Fraction of the children picked for mutation (0.15).
    pub mutation_fraction: f64,
    /// Probability that a gene of a picked child is replaced by a uniform
    /// value from its range (0.01).
    pub gene_mutation_probability: f64,
    /// Generations evaluated at most, the initial one included (100).
    pub max_generations: usize,
    /// Stop when the best fitness has not improved for this many generations (20).
    pub stall_generations: usize,
    /// Restarts after a stall (0: none): when the best has not improved for
    /// `stall_generations` generations and a restart is left, the next
    /// generation is a new initial population (from the streams of
    /// [`crate::restart_seed`]) instead of the stop; the run's best is
    /// kept, and the best designs of the population it replaced stay
    /// candidates of the re-ranking. Not with `shift_grid` (whose best is
    /// each generation's champion, which a new population would lose).
    pub restarts: usize,
    /// Refinement: first coordinate step as a fraction of the gene's range (0.05).
    pub refine_initial_step: f64,
    /// Refinement: stop once the step fraction is below this (0.002).
    pub refine_min_step: f64,
    /// Refinement: evaluations at most (200; 0 disables refinement).
    pub refine_max_evaluations: usize,
    /// Distinct designs of the last generation re-evaluated at the
    /// verification fidelity before refinement (8; 0 disables the
    /// re-ranking; not in a search alone, [`crate::Designer::search`]).
    pub rerank: usize,
    /// Generations scored at the screening fidelity before the job's own
    /// (0, off; not in a search alone, [`crate::Designer::search`]).
    pub screening_generations: usize,
    /// Successive halving in the generations at the job's fidelity: the
    /// share of each generation's new chromosomes (the initial population,
    /// later the children) that, best at the screening fidelity first, are
    /// scored at the job's fidelity; the elites always are (1, off: every
    /// chromosome at the job's fidelity; not in a search alone,
    /// [`crate::Designer::search`]).
    pub promoted_fraction: f64,
    /// Sub-populations that breed apart, each from its own random streams
    /// (1: the plain GA; see [`crate::islands`]). The population is split
    /// into near-equal islands.
    pub islands: usize,
    /// With more than one island, every this many generations the best of
    /// each island is copied into the next one in place of its worst (10;
    /// 0: never, the islands are independent starts).
    pub migration_interval: usize,
    /// With more than one island, every this many generations the weakest
    /// island (the lowest best fitness, the latest on ties; never the one
    /// restarted last) starts again from a fresh seeded population, and
    /// the island restarted last receives no migrant (0: never; see
    /// [`crate::islands::restarted_island`]).
    pub island_restart_interval: usize,
    /// Score generation `t` on a grid whose sample points are moved inside
    /// their cells by [`crate::generation_shift`] (false: the cell centres
    /// throughout; see [`crate::shifted_grid`]). Refinement and
    /// verification stay on the centres.
    pub shift_grid: bool,
    /// With `shift_grid`, generations on each lattice before the next
    /// (10; at least 1).
    pub shift_interval: usize,
    /// With `shift_grid`, the orientation samples move too: each lattice
    /// after the first has orientation samples of its own
    /// ([`crate::shifted_grid::moved_orientation_seed`]) instead of the
    /// search's (false). Only with `shift_grid`.
    pub shift_orientations: bool,
    /// The local search after refinement ([`Polish::Off`]; see
    /// [`crate::polish`]; not in a search alone, [`crate::Designer::search`]).
    pub polish: Polish,
    /// Polish: the designs it starts from, the refined one first and then
    /// the best other re-ranked ones (4; at least 1; fewer when the
    /// re-ranking has fewer distinct designs, one when it is off).
    pub polish_starts: usize,
    /// Polish: candidates at most, all starts together, shared equally
    /// (2000; at least 1).
    pub polish_max_evaluations: usize,
    /// Polish: the size of the first simplex as a fraction of each gene's
    /// range (0.05; in (0, 1]).
    pub polish_initial_step: f64,
    /// Polish: a simplex within this fraction of its best restarts with half
    /// the step; below it, it ends (0.002; in (0, 1]).
    pub polish_min_step: f64,
}

/// The local search after refinement (`ga.polish`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Polish {
    /// None (the default): the design after refinement is the result.
    #[default]
    Off,
    /// Nelder-Mead over all free genes from the best re-ranked designs
    /// ([`crate::polish::nelder_mead`]).
    NelderMead,
}

impl Polish {
    /// The job-file spelling: `off`, `nelder-mead`.
    pub fn name(self) -> &'static str {
        match self {
            Polish::Off => "off",
            Polish::NelderMead => "nelder-mead",
        }
    }

    /// The polish of a job-file spelling (`None` for an unknown one).
    pub fn from_name(name: &str) -> Option<Polish> {
        [Polish::Off, Polish::NelderMead]
            .into_iter()
            .find(|p| p.name() == name)
    }
}

impl Default for GaSettings {
    fn default() -> GaSettings {
        GaSettings {
            population: None,
            seeded_fraction: 0.75,
            elite_fraction: 0.05,
            mutation_fraction: 0.15,
            gene_mutation_probability: 0.01,
            max_generations: 100,
            stall_generations: 20,
            restarts: 0,
            refine_initial_step: 0.05,
            refine_min_step: 0.002,
            refine_max_evaluations: 200,
            rerank: 8,
            screening_generations: 0,
            promoted_fraction: 1.0,
            islands: 1,
            island_restart_interval: 0,
            migration_interval: 10,
            shift_grid: false,
            shift_interval: 10,
            shift_orientations: false,
            polish: Polish::Off,
            polish_starts: 4,
            polish_max_evaluations: 2000,
            polish_initial_step: 0.05,
            polish_min_step: 0.002,
        }
    }
}

/// Why GA settings are invalid; the message names the field and the range.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SettingsError {
    /// A count below its minimum.
    #[error("ga.{field}: must be at least {min}, got {got}")]
    TooSmall {
        /// Field name.
        field: &'static str,
        /// Smallest allowed value.
        min: usize,
        /// The value.
        got: usize,
    },
    /// A fraction or probability outside `[0, 1]`, or a step outside `(0, 1]`.
    #[error("ga.{field}: must be in {range}, got {got}")]
    Fraction {
        /// Field name.
        field: &'static str,
        /// The allowed range, as text.
        range: &'static str,
        /// The value.
        got: f64,
    },
    /// Orientations moved on a grid that does not move.
    #[error("ga.shift_orientations: needs ga.shift_grid = true (the orientations move with the lattice)")]
    OrientationsWithoutShiftedGrid,
    /// Restarts with a shifted grid.
    #[error("ga.restarts: must be 0 with ga.shift_grid = true, got {restarts}")]
    RestartsWithShiftedGrid {
        /// The value.
        restarts: usize,
    },
    /// Island restarts every generation, or without several islands.
    #[error("ga.island_restart_interval: must be 0 (off) or at least 2, with ga.islands at least 2 (one island of several restarts); got {interval} with {islands} island(s)")]
    IslandRestartInterval {
        /// The value.
        interval: usize,
        /// `ga.islands`.
        islands: usize,
    },
    /// More islands than the population has pairs.
    #[error(
        "ga.islands: must be in [1, population / 2] ({}), got {islands}",
        population / 2
    )]
    Islands {
        /// The value.
        islands: usize,
        /// The population size.
        population: usize,
    },
}

impl GaSettings {
    /// The population size for a space with `free_genes` free genes.
    pub fn population_size(&self, free_genes: usize) -> usize {
        self.population.unwrap_or(20 * free_genes)
    }

    /// Of `new` chromosomes screened, how many are scored at the job's
    /// fidelity: `ceil(promoted_fraction * new)`, at least one (all of them
    /// when halving is off).
    pub fn promoted_count(&self, new: usize) -> usize {
        if self.promoted_fraction >= 1.0 {
            return new;
        }
        ((self.promoted_fraction * new as f64).ceil() as usize)
            .max(1)
            .min(new)
    }

    /// Number of elites in a population of `n`.
    pub fn elite_count(&self, n: usize) -> usize {
        let e = (self.elite_fraction * n as f64).round() as usize;
        if self.elite_fraction > 0.0 {
            e.clamp(1, n)
        } else {
            0
        }
    }

    /// Checks every field for a space with `free_genes` free genes.
    pub fn validate(&self, free_genes: usize) -> Result<(), SettingsError> {
        let n = self.population_size(free_genes);
        if n < 2 {
            return Err(SettingsError::TooSmall {
                field: "population",
                min: 2,
                got: n,
            });
        }
        if self.max_generations < 1 {
            return Err(SettingsError::TooSmall {
                field: "max_generations",
                min: 1,
                got: self.max_generations,
            });
        }
        if self.stall_generations < 1 {
            return Err(SettingsError::TooSmall {
                field: "stall_generations",
                min: 1,
                got: self.stall_generations,
            });
        }
        for (field, v) in [
            ("seeded_fraction", self.seeded_fraction),
            ("elite_fraction", self.elite_fraction),
            ("mutation_fraction", self.mutation_fraction),
            ("gene_mutation_probability", self.gene_mutation_probability),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(SettingsError::Fraction {
                    field,
                    range: "[0, 1]",
                    got: v,
                });
            }
        }
        if self.restarts > 0 && self.shift_grid {
            return Err(SettingsError::RestartsWithShiftedGrid {
                restarts: self.restarts,
            });
        }
        if self.shift_orientations && !self.shift_grid {
            return Err(SettingsError::OrientationsWithoutShiftedGrid);
        }
        if self.shift_interval < 1 {
            return Err(SettingsError::TooSmall {
                field: "shift_interval",
                min: 1,
                got: self.shift_interval,
            });
        }
        if self.islands < 1 {
            return Err(SettingsError::TooSmall {
                field: "islands",
                min: 1,
                got: self.islands,
            });
        }
        if self.island_restart_interval > 0
            && (self.island_restart_interval < 2 || self.islands < 2)
        {
            return Err(SettingsError::IslandRestartInterval {
                interval: self.island_restart_interval,
                islands: self.islands,
            });
        }
        if n / self.islands < 2 {
            return Err(SettingsError::Islands {
                islands: self.islands,
                population: n,
            });
        }
        // Every island breeds with its own elites: the smaller and the
        // larger island size must both leave a child.
        for len in [n / self.islands, n.div_ceil(self.islands)] {
            if self.elite_count(len) >= len {
                return Err(SettingsError::Fraction {
                    field: "elite_fraction",
                    range: "[0, 1) leaving at least one child in every island",
                    got: self.elite_fraction,
                });
            }
        }
        for (field, min, got) in [
            ("polish_starts", 1, self.polish_starts),
            ("polish_max_evaluations", 1, self.polish_max_evaluations),
        ] {
            if got < min {
                return Err(SettingsError::TooSmall { field, min, got });
            }
        }
        for (field, v) in [
            ("refine_initial_step", self.refine_initial_step),
            ("refine_min_step", self.refine_min_step),
            ("promoted_fraction", self.promoted_fraction),
            ("polish_initial_step", self.polish_initial_step),
            ("polish_min_step", self.polish_min_step),
        ] {
            if !(v > 0.0 && v <= 1.0) {
                return Err(SettingsError::Fraction {
                    field,
                    range: "(0, 1]",
                    got: v,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_follow_design_section_4() {
        let s = GaSettings::default();
        assert_eq!(s.population_size(19), 380);
        assert_eq!(s.elite_count(380), 19);
        assert_eq!(s.seeded_fraction, 0.75);
        assert_eq!(s.mutation_fraction, 0.15);
        assert_eq!(s.gene_mutation_probability, 0.01);
        assert!(s.validate(19).is_ok());
    }

    #[test]
    fn invalid_settings_name_the_field() {
        let s = GaSettings {
            population: Some(1),
            ..GaSettings::default()
        };
        assert_eq!(
            s.validate(5).unwrap_err().to_string(),
            "ga.population: must be at least 2, got 1"
        );
        let s = GaSettings {
            mutation_fraction: 1.5,
            ..GaSettings::default()
        };
        assert!(s
            .validate(5)
            .unwrap_err()
            .to_string()
            .starts_with("ga.mutation_fraction"));
    }
}
