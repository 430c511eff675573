//! The renderings of FTW's results, for people and for tools: what the
//! commands write besides their one-line summaries.
//!
//! - The files of a finished design ([`render_design`]): what `ftw design
//!   --out DIR` writes and what `ftw result ID --out DIR` fetches from the
//!   farm. One renderer for both, so that the embedded run and the farm give
//!   byte-identical files.
//!   - `result.json`: the best design as a robot file's fields plus `s_f`,
//!     `s_0max`, `ratio` (of the design exactly as written to `best.toml`),
//!     the verification at a finer grid, the genes, the GA settings and the
//!     per-generation `history` (DESIGN.md section 7). It holds no timing,
//!     path or thread count: a function of the job file alone.
//!   - `best.toml`: the best design as a robot file, loadable by `ftw evaluate`.
//!   - `best.urdf`: the arm with its artificial limits, for robotics tools.
//!   - `convergence.svg`: best and mean fitness per generation
//!     ([`convergence_chart`]).
//! - A design's output directory, with the job's copy and the last
//!   finished generation, for a resume ([`RunDir`]).
//! - The record of one evaluation, `ftw evaluate --json` ([`EvaluationReport`]).
//! - The workspace figure of `ftw evaluate --plot` ([`workspace_svg`]).
//! - The table of `ftw convergence` ([`ConvergenceTable`]).
//! - The plots of `ftw seed-study` ([`histogram_svg`], [`runs_convergence_svg`]).
//! - Numbers to significant digits ([`sig`], [`short`]).
//!
//! # The key decision: render to text, let the caller write
//!
//! Every renderer returns text (or writes to a `Write`) and none runs the
//! estimator: the caller passes what was measured, or a [`Measure`] that
//! measures a robot ([`InProcess`], or the farm's workers). So the command
//! line stays thin, and the same bytes come out wherever the work was done.
#![deny(missing_docs)]

mod convergence_chart;
mod convergence_table;
mod design_files;
mod eta;
mod evaluation_report;
mod measure;
mod number;
mod phase_note;
mod run_dir;
mod seed_study;
mod workspace_plot;

pub use convergence_chart::{convergence_chart, convergence_svg, ChartLayout, Series};
pub use convergence_table::{ConvergenceRow, ConvergenceTable};
pub use design_files::{fidelity_text, render_design, write_files, DesignFiles, ReportError};
pub use eta::{duration, Eta, JobClock};
pub use evaluation_report::{acts_as, EvaluationReport};
pub use measure::{InProcess, Measure};
pub use number::{percent, short, sig};
pub use phase_note::{phase_note, PhaseNote};
pub use run_dir::{RunDir, RunDirError};
pub use seed_study::{histogram_svg, runs_convergence_svg};
pub use workspace_plot::{workspace_svg, DrawError};
