//! The sizes `S_F` and `S_0max` by the cell sums of DESIGN.md section 3.

use crate::arc::ArcSet;
use crate::conditions::{beta_set, TaskPreimage};
use crate::planar::{planar_orientation_samples, PlanarSolver};
use crate::robot::Robot;
use ftw_kinematics::TaskKind;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;
use thiserror::Error;

/// The user's estimator settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EstimatorSettings {
    /// Cell side as a fraction `rho` of the reach: `g = rho R` (default 0.04).
    pub grid: f64,
    /// Orientation samples per cell `N_o` for pose tasks (ignored otherwise).
    pub orientations: usize,
    /// Seed of the spatial-pose orientation samples.
    pub orientation_seed: u64,
}

/// Allowed range of [`EstimatorSettings::grid`].
pub const GRID_RANGE: (f64, f64) = (1e-4, 0.5);
/// Allowed range of [`EstimatorSettings::orientations`].
pub const ORIENTATION_RANGE: (usize, usize) = (1, 100_000);

impl EstimatorSettings {
    /// The defaults of DESIGN.md section 3 for a task: grid 0.04, `N_o` = 25
    /// (planar pose) or 200 (spatial pose).
    pub fn for_task(task: TaskKind) -> EstimatorSettings {
        EstimatorSettings {
            grid: 0.04,
            orientations: match task {
                TaskKind::PlanarPose => 25,
                TaskKind::SpatialPose => 200,
                _ => 1,
            },
            orientation_seed: 0,
        }
    }

    /// Checks the ranges; the error names the field.
    pub fn validate(&self) -> Result<(), EstimatorError> {
        if !(self.grid >= GRID_RANGE.0 && self.grid <= GRID_RANGE.1) {
            return Err(EstimatorError::Grid(self.grid));
        }
        if self.orientations < ORIENTATION_RANGE.0 || self.orientations > ORIENTATION_RANGE.1 {
            return Err(EstimatorError::Orientations(self.orientations));
        }
        Ok(())
    }
}

/// Why an estimate cannot be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EstimatorError {
    /// Grid outside its range.
    #[error("grid: must be in [{lo}, {hi}] (fraction of the reach), got {0}", lo = GRID_RANGE.0, hi = GRID_RANGE.1)]
    Grid(f64),
    /// Orientation count outside its range.
    #[error("orientations: must be in [{lo}, {hi}], got {0}", lo = ORIENTATION_RANGE.0, hi = ORIENTATION_RANGE.1)]
    Orientations(usize),
    /// A task kind this estimator does not handle yet.
    #[error("task: {0} is not supported by this estimator yet (supported: planar-position, planar-pose)")]
    Unsupported(TaskKind),
}

/// The result of one evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorkspaceEstimate {
    /// Failure-tolerant workspace size `S_F`.
    pub s_f: f64,
    /// Unrestricted workspace size `S_0max`.
    pub s_0max: f64,
    /// Fitness `S_F / S_0max` (0 when `S_0max` is 0).
    pub ratio: f64,
    /// Units of `S_F` and `S_0max`.
    pub units: String,
    /// Relative cell side `rho`.
    pub grid: f64,
    /// Cell side `g = rho R`, metres.
    pub cell_side: f64,
    /// Number of cells of the half-plane (or ray).
    pub cells: usize,
    /// Orientation samples per cell (1 for position tasks).
    pub orientations: usize,
    /// Task points whose pre-image was computed (`cells x orientations`).
    pub task_points: usize,
}

/// One task point of the grid and its base-rotation set.
#[derive(Debug, Clone, PartialEq)]
pub struct PointResult {
    /// Cell index along the ray (`r = (i + 0.5) g`).
    pub cell: usize,
    /// Distance from the joint-1 axis, metres.
    pub r: f64,
    /// Orientation sample relative to the ray (planar pose), radians.
    pub phi: f64,
    /// Reachable with every joint free.
    pub reachable: bool,
    /// `B(c)`: rotations about joint 1 that keep the point failure tolerant.
    pub beta: ArcSet,
}

/// The failure-tolerant workspace on the grid: every task point with its
/// `B(c)`, for plots and for checks that look inside the sums.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkspaceMap {
    /// The sizes.
    pub estimate: WorkspaceEstimate,
    /// Every task point, ordered by cell then orientation.
    pub points: Vec<PointResult>,
}

/// A planar grid: cells on the ray and orientation samples.
pub(crate) struct PlanarGrid {
    pub(crate) cell_side: f64,
    pub(crate) cells: usize,
    pub(crate) phis: Vec<f64>,
}

impl PlanarGrid {
    pub(crate) fn new(robot: &Robot, settings: &EstimatorSettings) -> PlanarGrid {
        let cell_side = settings.grid * robot.reach();
        // Cells cover r in [0, R]; the last may stick out past R.
        let cells = (1.0 / settings.grid - 1e-9).ceil() as usize;
        let phis = if robot.task().has_orientation() {
            planar_orientation_samples(settings.orientations)
        } else {
            vec![0.0]
        };
        PlanarGrid {
            cell_side,
            cells,
            phis,
        }
    }

    pub(crate) fn r(&self, cell: usize) -> f64 {
        (cell as f64 + 0.5) * self.cell_side
    }
}

/// `S_F`, `S_0max` and their ratio for a robot (DESIGN.md section 3), computed
/// in parallel over the task points; bit-identical for any number of threads
/// (the sums run in a fixed order).
pub fn estimate(
    robot: &Robot,
    settings: &EstimatorSettings,
) -> Result<WorkspaceEstimate, EstimatorError> {
    evaluate(robot, settings, false).map(|m| m.estimate)
}

/// As [`estimate`], keeping every task point's `B(c)`.
pub fn workspace_map(
    robot: &Robot,
    settings: &EstimatorSettings,
) -> Result<WorkspaceMap, EstimatorError> {
    evaluate(robot, settings, true)
}

/// Unrestricted reachability and `B(c)` of one planar task point (ray frame).
pub(crate) fn classify_point(
    solver: &PlanarSolver,
    robot: &Robot,
    r: f64,
    phi: f64,
) -> (bool, ArcSet) {
    let pre = solver.at(r, phi);
    if pre.reachable() {
        (true, beta_set(&pre, robot.limits(), robot.failure_prone()))
    } else {
        (false, ArcSet::empty())
    }
}

/// Checks the settings and that the task is one this estimator handles.
pub(crate) fn check_supported(
    robot: &Robot,
    settings: &EstimatorSettings,
) -> Result<(), EstimatorError> {
    settings.validate()?;
    if !robot.task().is_planar() {
        return Err(EstimatorError::Unsupported(robot.task()));
    }
    Ok(())
}

fn evaluate(
    robot: &Robot,
    settings: &EstimatorSettings,
    keep: bool,
) -> Result<WorkspaceMap, EstimatorError> {
    check_supported(robot, settings)?;
    let grid = PlanarGrid::new(robot, settings);
    let solver = PlanarSolver::new(robot);
    let n_phi = grid.phis.len();
    let total = grid.cells * n_phi;
    let points: Vec<PointResult> = (0..total)
        .into_par_iter()
        .map(|idx| {
            let (cell, k) = (idx / n_phi, idx % n_phi);
            let r = grid.r(cell);
            let phi = grid.phis[k];
            let (reachable, beta) = classify_point(&solver, robot, r, phi);
            PointResult {
                cell,
                r,
                phi,
                reachable,
                beta,
            }
        })
        .collect();
    // Element r g |B| (position) or r g |B_k| 2 pi / N_o (pose), summed in order.
    let g = grid.cell_side;
    let orientation_weight = if robot.task().has_orientation() {
        TAU / n_phi as f64
    } else {
        1.0
    };
    let (mut s_f, mut s_0max) = (0.0, 0.0);
    for p in &points {
        let w = p.r * g * orientation_weight;
        s_f += w * p.beta.measure();
        if p.reachable {
            s_0max += w * TAU;
        }
    }
    let estimate = WorkspaceEstimate {
        s_f,
        s_0max,
        ratio: if s_0max > 0.0 { s_f / s_0max } else { 0.0 },
        units: robot.task().size_units().to_string(),
        grid: settings.grid,
        cell_side: g,
        cells: grid.cells,
        orientations: n_phi,
        task_points: total,
    };
    Ok(WorkspaceMap {
        estimate,
        points: if keep { points } else { Vec::new() },
    })
}
