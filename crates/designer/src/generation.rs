//! A generation as the design run hands it on: each chromosome with its
//! fitness ([`Scored`]), the generation's best and mean
//! ([`GenerationStats`]), and everything a run needs to continue after it
//! ([`GenerationState`]), which the front ends persist and resume from.

use crate::chromosome::Chromosome;
use crate::evaluator::FitnessRecord;
use serde::{Deserialize, Serialize};

/// A chromosome with its fitness.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scored {
    /// The genes.
    pub chromosome: Chromosome,
    /// Its fitness (0 for a failed evaluation).
    pub fitness: f64,
    /// Its sizes, when the evaluation succeeded.
    pub record: Option<FitnessRecord>,
}

/// Best and mean fitness of one generation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GenerationStats {
    /// Generation number (0 = initial population).
    pub generation: u64,
    /// Best fitness of the generation.
    pub best: f64,
    /// Mean fitness of the generation.
    pub mean: f64,
}

/// Everything needed to continue a run after generation `generation`: an
/// evaluated population. No generator state is needed (the random streams
/// are derived from the job seed and the generation number), so persisting
/// this value after each generation makes a run resumable.
///
/// The store must keep every `f64` exactly: one ulp of difference in a gene
/// or a fitness changes the continued run. Binary formats and most JSON
/// parsers do; `serde_json` does only with its `float_roundtrip` feature (its
/// default parser may be one ulp off, which the resume test caught).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerationState {
    /// Generation number (0 = initial population).
    pub generation: u64,
    /// The population of this generation.
    pub population: Vec<Chromosome>,
    /// Fitness of each chromosome.
    pub fitnesses: Vec<f64>,
    /// The best chromosome of the run so far (earliest on ties).
    pub best: Scored,
    /// Generations since the best last improved.
    pub stall: usize,
    /// Best and mean of every generation so far.
    pub history: Vec<GenerationStats>,
    /// The generations that were a new initial population (`ga.restarts`),
    /// in order; empty without restarts (and then not written, so a state
    /// of a job without restarts is stored as before they existed).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub restarted_at: Vec<u64>,
    /// The best distinct designs of each population a restart replaced, up
    /// to `ga.rerank` of each, with their fitnesses in `archive_fitnesses`:
    /// the re-ranking chooses among them as among the last generation.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub archive: Vec<Chromosome>,
    /// The fitness of each design of `archive`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub archive_fitnesses: Vec<f64>,
    /// The islands that started again from a fresh population
    /// (`ga.island_restart_interval`), in order; empty without them (and
    /// then not written).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub island_restarts: Vec<IslandRestart>,
}

/// One island started again from a fresh seeded population
/// (`ga.island_restart_interval`, [`crate::islands::restarted_island`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct IslandRestart {
    /// The generation whose island `island` is the fresh population.
    pub generation: u64,
    /// The island (0-based, in population order).
    pub island: usize,
}
