//! The record of one evaluation as `ftw evaluate --json` prints it and the
//! Python package's `Estimate.to_dict()` returns it: one definition of the
//! keys for both.

use ftw_spec::RobotSpec;
use ftw_workspace::{CostBreakdown, EstimatorSettings, WorkspaceEstimate};
use serde::Serialize;

/// One estimate with everything needed to reproduce it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvaluationReport {
    /// The `ftw` version that computed it.
    pub ftw_version: &'static str,
    /// The robot file as given (or the robot's name, for robots not read from a file).
    pub robot: String,
    /// The file's `name`.
    pub name: Option<String>,
    /// The task kind.
    pub task: &'static str,
    /// Number of joints.
    pub joints: usize,
    /// The reach bound `R`, metres.
    pub reach: f64,
    /// The sizes and the grid (`s_f`, `s_0max`, `ratio`, `units`, `grid`,
    /// `cell_side`, `cells`, `orientations`, `task_points`), flattened into
    /// the record so the keys are those of [`WorkspaceEstimate`].
    #[serde(flatten)]
    pub estimate: WorkspaceEstimate,
    /// Wall time of the estimate, seconds.
    pub seconds: f64,
    /// Threads of the pool that computed it.
    pub threads: usize,
    /// The settings used.
    pub estimator: EstimatorSettings,
    /// The plot written, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plot: Option<String>,
    /// Where the time went, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost: Option<CostBreakdown>,
    /// How the joints act where some merge or move nothing, or span too
    /// little ([`acts_as`]); absent where every joint acts on its own.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub acts_as: Vec<String>,
}

/// How a robot's joints act, one line each, where it is not one joint per
/// joint: coaxial groups and an idle last joint
/// ([`ftw_workspace::Reduction::describe`]), and why what it reaches has no
/// volume ([`ftw_workspace::thin`]). Empty for a generic arm.
pub fn acts_as(robot: &ftw_workspace::Robot) -> Vec<String> {
    let mut lines = ftw_workspace::Reduction::of(robot)
        .map(|r| r.describe())
        .unwrap_or_default();
    lines.extend(ftw_workspace::thin(robot));
    lines
}

impl EvaluationReport {
    /// The report of `estimate` of `spec` (robot label `robot`) under
    /// `settings`, computed in `seconds` on `threads` threads.
    pub fn new(
        robot: String,
        spec: &RobotSpec,
        estimate: &WorkspaceEstimate,
        settings: EstimatorSettings,
        seconds: f64,
        threads: usize,
    ) -> EvaluationReport {
        EvaluationReport {
            ftw_version: env!("CARGO_PKG_VERSION"),
            robot,
            name: spec.name.clone(),
            task: spec.robot.task().name(),
            joints: spec.robot.dof(),
            reach: spec.robot.reach(),
            estimate: estimate.clone(),
            acts_as: acts_as(&spec.robot),
            seconds,
            threads,
            estimator: settings,
            plot: None,
            cost: None,
        }
    }
}
