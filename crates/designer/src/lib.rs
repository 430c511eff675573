//! The genetic-algorithm designer of DESIGN.md section 4: it searches robot
//! parameters and artificial joint limits for the largest fitness
//! `S_F / S_0max`.
//!
//! What it provides: the gene space of a robot template ([`GeneSpace`]), the
//! job settings ([`GaSettings`]), the operators (elitism, stochastic universal
//! sampling, two-point crossover, uniform mutation, repair), the initial
//! population with a pluggable [`Seeder`], the [`Evaluator`] boundary with an
//! in-process [`RayonEvaluator`] and a [`FitnessCache`], and the design run
//! ([`Designer::run`]): the generation loop with its stall rule, the
//! re-ranking and the final coordinate-ascent refinement, at the fidelities
//! of one [`FidelityPlan`] (search, screening, verification), reporting to
//! an [`Observer`] (generations and [`Phase`]s). The front ends (the CLI,
//! the Python package, the farm) pass an evaluator and an observer and
//! differ in nothing else. What it does not do: read job files, talk to a network, or
//! store anything; those live in the crates that drive it.
//!
//! # The key decision: a generation is a pure function
//!
//! The next population depends only on (population, fitnesses, job seed,
//! generation number); every random number comes from a `ChaCha20Rng` whose
//! seed is derived from (job seed, generation, purpose) by a fixed function
//! ([`rng::stream`]). No global generator, no clock, no dependence on the order
//! in which evaluations finish. Three things follow:
//!
//! - a run is reproducible bit for bit, on any number of threads or workers;
//! - a run is resumable: a persisted [`GenerationState`] (serde) is all a
//!   coordinator needs to continue after a restart, and the continued run equals
//!   the uninterrupted one; there is no generator state to save;
//! - the evaluator can be anything (rayon here, a gRPC farm elsewhere) as long
//!   as it returns the same fitness for the same chromosome; results are matched
//!   by a stable [`EvalKey`], never by arrival order.
//!
//! The price: operators must not draw "a few more" numbers from a shared stream
//! depending on data-dependent control flow across purposes; each purpose
//! (selection, crossover, mutation, initial population) owns its own stream so
//! that changing one operator leaves the others' draws unchanged.
//!
//! Seeding: [`UniformSeeder`] draws chromosomes uniformly from the gene ranges;
//! [`ManifoldSeeder`] is the self-motion-manifold seeder of DESIGN.md section 4
//! (limits spanning the widest self-motion manifold of a reachable point), for
//! spatial positioning robots and planar robots with one degree of redundancy.
//! [`SeedStudy`] measures what it buys: the initial fitness of seeded and
//! random chromosomes, and a GA run from each.
#![deny(missing_docs)]

pub mod chromosome;
pub mod designer;
pub mod evaluator;
pub mod fidelity;
pub mod generation;
pub mod genes;
pub mod island_pipeline;
pub mod islands;
pub mod manifold_seeder;
pub mod observer;
pub mod operators;
pub mod polish;
pub mod refine;
pub mod rerank;
pub mod rng;
mod scoring;
pub mod seed_study;
pub mod seeding;
pub mod settings;
pub mod shifted_grid;
pub mod tally;

pub use chromosome::{Chromosome, EvalKey};
pub use designer::{DesignError, DesignResult, Designer, StopReason};
pub use evaluator::{
    evaluate_robot, evaluate_robot_until, fitness_of, panic_message, EvalError, Evaluation,
    Evaluator, FitnessCache, FitnessRecord, RayonEvaluator,
};
pub use fidelity::{Fidelity, FidelityPlan, VERIFICATION_COST};
pub use generation::{GenerationState, GenerationStats, IslandRestart, Scored};
pub use genes::{Gene, GeneError, GeneRole, GeneSpace};
pub use islands::restart_seed;
pub use manifold_seeder::{ManifoldSeeder, StoppableManifoldSeeder};
pub use observer::{Observer, Phase};
pub use operators::next_generation;
pub use polish::{Polished, Polishing};
pub use rerank::Reranking;
pub use seed_study::{SeedStudy, SeedStudyResult, StudyProgress};
pub use seeding::{initial_population, Seeder, UniformSeeder};
pub use settings::{GaSettings, Polish, SettingsError};
pub use shifted_grid::{generation_shift, shifted_settings};
pub use tally::Tallied;
