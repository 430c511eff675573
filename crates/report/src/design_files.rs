//! The files of a finished design, rendered as text: `result.json`,
//! `best.toml`, `best.urdf`, `convergence.svg` and `workspace.svg` (the
//! design's W_F and W_0 at the verification fidelity) ([`render_design`]).
//!
//! Driven by `ftw design` (in process) and by the farm's coordinator when a
//! job ends; `ftw result` fetches what the coordinator rendered. The key
//! decisions: the design's ratio (result.json `ratio`, the plot's title,
//! [`DesignFiles::ratio`] for every other place that shows it) is measured
//! at a verification fidelity finer than the search's and with orientation
//! samples the search never saw (the run's [`ftw_designer::FidelityPlan`],
//! recorded in its result), since a GA
//! tunes its designs to the cells of its own grid; the sizes are those of
//! the design as written to `best.toml`, whose `[estimator]` is that
//! fidelity, so that `ftw evaluate best.toml` reproduces them to the bit;
//! and nothing in it depends on a path, a clock or a thread count.

use crate::convergence_chart::convergence_svg;
use crate::measure::Measure;
use crate::workspace_plot::workspace_svg;
use ftw_designer::{DesignResult, GenerationStats, IslandRestart, Reranking, StopReason};
use ftw_spec::{DesignJob, EstimatorEntry, GaEntry, RobotFile};
use ftw_workspace::EstimatorSettings;
use serde::Serialize;
use thiserror::Error;

/// The rendered files, by name, and the headline they carry.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignFiles {
    /// `(file name, content)` in a fixed order: result.json, best.toml,
    /// best.urdf, convergence.svg, workspace.svg.
    pub files: Vec<(String, String)>,
    /// The design's ratio S_F / S_0max at the verification fidelity
    /// (result.json `ratio`): the one number called the design's ratio.
    pub ratio: f64,
    /// The fidelity `ratio` was measured at (best.toml's `[estimator]`).
    pub verification: EstimatorSettings,
    /// The design's ratio at the search's fidelity (result.json
    /// `search.ratio`).
    pub search_ratio: f64,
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
        write_files(&self.files, dir)
    }
}

/// Writes `(name, content)` files into `dir` (which must exist), each
/// through a temporary file and a rename.
pub fn write_files(files: &[(String, String)], dir: &std::path::Path) -> std::io::Result<()> {
    for (name, content) in files {
        let path = dir.join(name);
        let tmp = dir.join(format!(".{name}.tmp"));
        std::fs::write(&tmp, content)?;
        std::fs::rename(&tmp, &path)?;
    }
    Ok(())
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

/// `result.json`. Its sizes and `ratio` are the design's at the
/// verification fidelity, the `[estimator]` it carries (that of best.toml);
/// what the search saw is under `search`.
#[derive(Serialize)]
struct ResultFile<'a> {
    ftw_version: &'static str,
    seed: u64,
    #[serde(flatten)]
    robot: &'a RobotFile,
    s_f: f64,
    s_0max: f64,
    ratio: f64,
    search: Search<'a>,
    genes: Vec<GeneValue<'a>>,
    stop: StopReason,
    generations: usize,
    /// The generations that were a restart's new population (`ga.restarts`;
    /// not written when there were none, as before restarts existed).
    #[serde(skip_serializing_if = "<[u64]>::is_empty")]
    restarted_at: &'a [u64],
    /// The islands that started again from a fresh population
    /// (`ga.island_restart_interval`; not written when there were none).
    #[serde(skip_serializing_if = "<[IslandRestart]>::is_empty")]
    island_restarts: &'a [IslandRestart],
    refinement_candidates: usize,
    ga: GaEntry,
    history: &'a [GenerationStats],
}

/// The design at the fidelity it was searched at (the job's estimator).
#[derive(Serialize)]
struct Search<'a> {
    estimator: EstimatorEntry,
    /// The design as written to best.toml, at the search's fidelity.
    s_f: f64,
    s_0max: f64,
    ratio: f64,
    /// The GA fitness of the best chromosome after refinement (equal to
    /// `ratio` unless writing the design as a file moved it by rounding).
    fitness: f64,
    /// The best fitness the GA loop reached before refinement.
    ga_best_fitness: f64,
    /// The re-ranking of the best designs at the verification fidelity
    /// before refinement (absent when off).
    #[serde(skip_serializing_if = "Option::is_none")]
    reranking: Option<&'a Reranking>,
}

/// A fidelity as people read it: `grid 0.05` for a position task, with
/// `, 200 orientations (seed 1)` for a pose task.
pub fn fidelity_text(settings: &EstimatorSettings, pose: bool) -> String {
    if pose {
        format!(
            "grid {}, {} orientation{} (seed {})",
            settings.grid,
            settings.orientations,
            if settings.orientations == 1 { "" } else { "s" },
            settings.orientation_seed
        )
    } else {
        format!("grid {}", settings.grid)
    }
}

#[derive(Serialize)]
struct GeneValue<'a> {
    name: &'a str,
    value: f64,
    fixed: bool,
}

/// Renders the files of a finished run of `job` ([`ftw_designer::Designer::run`],
/// whose plan says at which fidelities). `measure` gives the sizes of the
/// design as written (twice: at the search's fidelity, and at the
/// verification fidelity, which is best.toml's) and its workspace map at
/// the verification fidelity for `workspace.svg` (W_F next to W_0, as `ftw
/// evaluate --plot` draws it).
pub fn render_design(
    job: &DesignJob,
    result: &DesignResult,
    measure: &mut dyn Measure,
) -> Result<DesignFiles, ReportError> {
    let robot = job
        .space
        .decode(&result.best.chromosome.genes)
        .map_err(|e| ReportError::Decode(e.to_string()))?;
    let plan = &result.plan;
    let mut best = RobotFile::from_robot(&robot).with_estimator(&plan.verification);
    best.name = job.name.clone();
    // The job's name, not its path: result.json must not depend on where the
    // job file lies (nor on a resume reading the job's copy in the output).
    best.description = Some(format!(
        "Best design of job {} (seed {}), ftw design {}; [estimator] is the verification fidelity",
        job.name.as_deref().unwrap_or("(unnamed)"),
        job.seed,
        env!("CARGO_PKG_VERSION")
    ));
    let toml = best.to_toml();
    // The design exactly as written: `ftw evaluate best.toml` gives the
    // verified sizes to the bit.
    let spec = ftw_spec::parse_spec(&toml, ftw_spec::Format::Toml)
        .map_err(|e| ReportError::ReadBack(e.to_string()))?;
    let searched = measure
        .sizes(&spec.robot, &plan.search)
        .map_err(ReportError::Estimate)?;
    let verified = measure
        .sizes(&spec.robot, &spec.settings)
        .map_err(ReportError::Estimate)?;
    let urdf_name = job.name.as_deref().unwrap_or("ftw_design");
    let urdf = ftw_spec::to_urdf(&spec.robot, urdf_name);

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
        s_f: verified.s_f,
        s_0max: verified.s_0max,
        ratio: verified.ratio,
        search: Search {
            estimator: EstimatorEntry::from(&plan.search),
            s_f: searched.s_f,
            s_0max: searched.s_0max,
            ratio: searched.ratio,
            fitness: result.best.fitness,
            ga_best_fitness: result.ga_best.fitness,
            reranking: result.reranking.as_ref(),
        },
        genes,
        stop: result.stop,
        generations: result.history.len(),
        restarted_at: &result.last.restarted_at,
        island_restarts: &result.last.island_restarts,
        refinement_candidates: result.refinement_candidates,
        ga: job.ga_entry(),
        history: &result.history,
    };
    let json = serde_json::to_string_pretty(&result_file)
        .map_err(|e| ReportError::Json(e.to_string()))?
        + "\n";
    let pose = spec.robot.task().has_orientation();
    let title = format!(
        "{}: ratio {:.4} ({}), seed {}",
        job.name.as_deref().unwrap_or("design"),
        verified.ratio,
        fidelity_text(&spec.settings, pose),
        job.seed
    );
    let svg =
        convergence_svg(&title, &result.history).map_err(|e| ReportError::Plot(e.to_string()))?;
    let workspace = measure
        .map(&spec.robot, &spec.settings)
        .map_err(ReportError::Estimate)?;
    let workspace =
        workspace_svg(&spec, &workspace).map_err(|e| ReportError::Plot(e.to_string()))?;
    Ok(DesignFiles {
        files: vec![
            ("result.json".into(), json),
            ("best.toml".into(), toml),
            ("best.urdf".into(), urdf),
            ("convergence.svg".into(), svg),
            ("workspace.svg".into(), workspace),
        ],
        ratio: verified.ratio,
        verification: spec.settings,
        search_ratio: searched.ratio,
    })
}
