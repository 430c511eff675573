//! The files of a finished design, rendered as text: `result.json`,
//! `best.toml`, `best.urdf` and `convergence.svg` ([`render_design`]).
//!
//! Driven by `ftw design` (in process) and by the farm's coordinator when a
//! job ends; `ftw result` fetches what the coordinator rendered. The key
//! decision: `result.json` and the sizes in it are those of the design as
//! written to `best.toml` and read back, so that `ftw evaluate best.toml`
//! reproduces them to the bit; and nothing in it depends on a path, a clock
//! or a thread count.

use crate::convergence_chart::convergence_svg;
use ftw_designer::{DesignResult, FitnessRecord, GenerationStats, StopReason};
use ftw_spec::{DesignJob, GaEntry, RobotFile};
use ftw_workspace::{EstimatorSettings, Robot};
use serde::Serialize;
use thiserror::Error;

/// The verification grid: half the grid the job optimised on (four times
/// the cells of a spatial estimate, twice those of a planar one).
pub fn verification_settings(optimised: &EstimatorSettings) -> EstimatorSettings {
    EstimatorSettings {
        grid: optimised.grid / 2.0,
        ..*optimised
    }
}

/// The rendered files, by name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DesignFiles {
    /// `(file name, content)` in a fixed order: result.json, best.toml,
    /// best.urdf, convergence.svg.
    pub files: Vec<(String, String)>,
}

impl DesignFiles {
    /// The content of a file by name.
    pub fn get(&self, name: &str) -> Option<&str> {
        self.files
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, c)| c.as_str())
    }

    /// Writes every file into `dir` (which must exist), each through a
    /// temporary file and a rename.
    pub fn write_to(&self, dir: &std::path::Path) -> std::io::Result<()> {
        for (name, content) in &self.files {
            let path = dir.join(name);
            let tmp = dir.join(format!(".{name}.tmp"));
            std::fs::write(&tmp, content)?;
            std::fs::rename(&tmp, &path)?;
        }
        Ok(())
    }
}

/// Why the files cannot be rendered.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ReportError {
    /// The best chromosome does not decode (cannot happen for a chromosome
    /// the GA scored above 0).
    #[error("the best design does not decode: {0}")]
    Decode(String),
    /// `best.toml` does not read back.
    #[error("best.toml does not read back: {0}")]
    ReadBack(String),
    /// The design as written cannot be evaluated.
    #[error("the best design cannot be estimated: {0}")]
    Estimate(String),
    /// Drawing the plot failed.
    #[error("convergence.svg: drawing failed: {0}")]
    Plot(String),
    /// Serialising result.json failed.
    #[error("result.json: {0}")]
    Json(String),
}

/// `result.json`.
#[derive(Serialize)]
struct ResultFile<'a> {
    ftw_version: &'static str,
    seed: u64,
    #[serde(flatten)]
    robot: &'a RobotFile,
    s_f: f64,
    s_0max: f64,
    ratio: f64,
    /// The GA fitness of the best chromosome (equal to `ratio` unless writing
    /// the design as a file moved it by rounding).
    fitness: f64,
    ga_best_fitness: f64,
    verification: Verification,
    genes: Vec<GeneValue<'a>>,
    stop: StopReason,
    generations: usize,
    refinement_candidates: usize,
    ga: GaEntry,
    history: &'a [GenerationStats],
}

/// The best design re-evaluated at a finer grid than it was optimised on.
#[derive(Serialize)]
struct Verification {
    grid: f64,
    s_f: f64,
    s_0max: f64,
    ratio: f64,
}

#[derive(Serialize)]
struct GeneValue<'a> {
    name: &'a str,
    value: f64,
    fixed: bool,
}

/// Renders the files of a finished run of `job`. `evaluate` computes the
/// sizes of a robot under the given settings (called twice: the design as
/// written at the job's grid, and at the verification grid).
pub fn render_design(
    job: &DesignJob,
    result: &DesignResult,
    evaluate: &mut dyn FnMut(&Robot, &EstimatorSettings) -> Result<FitnessRecord, String>,
) -> Result<DesignFiles, ReportError> {
    let robot = job
        .space
        .decode(&result.best.chromosome.genes)
        .map_err(|e| ReportError::Decode(e.to_string()))?;
    let mut best = RobotFile::from_robot(&robot).with_estimator(&job.estimator);
    best.name = job.name.clone();
    // The job's name, not its path: result.json must not depend on where the
    // job file lies (nor on a resume reading the job's copy in the output).
    best.description = Some(format!(
        "Best design of job {} (seed {}), ftw design {}",
        job.name.as_deref().unwrap_or("(unnamed)"),
        job.seed,
        env!("CARGO_PKG_VERSION")
    ));
    let toml = best.to_toml();
    // The sizes of the design exactly as written: what `ftw evaluate best.toml` gives.
    let spec = ftw_spec::parse_spec(&toml, ftw_spec::Format::Toml)
        .map_err(|e| ReportError::ReadBack(e.to_string()))?;
    let estimate = evaluate(&spec.robot, &spec.settings).map_err(ReportError::Estimate)?;
    let fine = verification_settings(&spec.settings);
    let verified = evaluate(&spec.robot, &fine).map_err(ReportError::Estimate)?;
    let urdf_name = job.name.as_deref().unwrap_or("ftw_design");
    let urdf = ftw_spec::to_urdf(&spec.robot, urdf_name);

    let ga = GaEntry {
        population: Some(job.ga.population_size(job.space.free_count())),
        seeded_fraction: Some(job.ga.seeded_fraction),
        elite_fraction: Some(job.ga.elite_fraction),
        mutated_fraction: Some(job.ga.mutation_fraction),
        gene_mutation_probability: Some(job.ga.gene_mutation_probability),
        max_generations: Some(job.ga.max_generations),
        stall_generations: Some(job.ga.stall_generations),
        refine_max_evaluations: Some(job.ga.refine_max_evaluations),
    };
    let genes = job
        .space
        .genes()
        .iter()
        .zip(&result.best.chromosome.genes)
        .map(|(g, &value)| GeneValue {
            name: &g.name,
            value,
            fixed: !g.is_free(),
        })
        .collect();
    let result_file = ResultFile {
        ftw_version: env!("CARGO_PKG_VERSION"),
        seed: job.seed,
        robot: &best,
        s_f: estimate.s_f,
        s_0max: estimate.s_0max,
        ratio: estimate.ratio,
        fitness: result.best.fitness,
        ga_best_fitness: result.ga_best.fitness,
        verification: Verification {
            grid: fine.grid,
            s_f: verified.s_f,
            s_0max: verified.s_0max,
            ratio: verified.ratio,
        },
        genes,
        stop: result.stop,
        generations: result.history.len(),
        refinement_candidates: result.refinement_candidates,
        ga,
        history: &result.history,
    };
    let json = serde_json::to_string_pretty(&result_file)
        .map_err(|e| ReportError::Json(e.to_string()))?
        + "\n";
    let title = format!(
        "{}: best {:.4}, seed {}",
        job.name.as_deref().unwrap_or("design"),
        result.best.fitness,
        job.seed
    );
    let svg =
        convergence_svg(&title, &result.history).map_err(|e| ReportError::Plot(e.to_string()))?;
    Ok(DesignFiles {
        files: vec![
            ("result.json".into(), json),
            ("best.toml".into(), toml),
            ("best.urdf".into(), urdf),
            ("convergence.svg".into(), svg),
        ],
    })
}
