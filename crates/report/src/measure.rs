//! What measures a finished design for its files ([`Measure`]): its sizes
//! at a fidelity and its workspace map. The renderer runs no estimator of
//! its own; its caller says where the measuring happens. [`InProcess`] is
//! the measure of a run in this process (`ftw design`, `ftw.design`); the
//! farm's coordinator has its own (sizes from its workers, the map on the
//! coordinator, both stopped by a cancel).

use ftw_designer::FitnessRecord;
use ftw_workspace::{EstimatorSettings, Robot, WorkspaceMap};

/// Measures a robot for [`crate::render_design`]; an error is a sentence.
pub trait Measure {
    /// The robot's sizes under `settings`.
    fn sizes(
        &mut self,
        robot: &Robot,
        settings: &EstimatorSettings,
    ) -> Result<FitnessRecord, String>;

    /// The robot's workspace map under `settings`, for `workspace.svg`.
    fn map(&mut self, robot: &Robot, settings: &EstimatorSettings) -> Result<WorkspaceMap, String>;
}

/// The measure of a run in this process: the embedded evaluator's sizes
/// ([`ftw_designer::evaluate_robot`]) and the estimator's map.
#[derive(Debug, Clone, Copy, Default)]
pub struct InProcess;

impl Measure for InProcess {
    fn sizes(
        &mut self,
        robot: &Robot,
        settings: &EstimatorSettings,
    ) -> Result<FitnessRecord, String> {
        ftw_designer::evaluate_robot(robot, settings).map_err(|e| e.to_string())
    }

    fn map(&mut self, robot: &Robot, settings: &EstimatorSettings) -> Result<WorkspaceMap, String> {
        ftw_workspace::workspace_map(robot, settings).map_err(|e| e.to_string())
    }
}
