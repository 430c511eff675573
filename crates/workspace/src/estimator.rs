//! The sizes `S_F` and `S_0max` by the cell sums of DESIGN.md section 3.

use crate::arc::ArcSet;
use crate::conditions::{beta_set, TaskPreimage};
use crate::finite::{FiniteError, FiniteSolver};
use crate::planar::{planar_orientation_samples, PlanarSolver};
use crate::pose::{orientation_samples, PoseError, PoseSolver};
use crate::reduction::Reduction;
use crate::robot::Robot;
use crate::spatial::{SpatialError, SpatialSolver};
use ftw_kinematics::TaskKind;
use nalgebra::UnitQuaternion;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use thiserror::Error;

/// The user's estimator settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EstimatorSettings {
    /// Cell side as a fraction `rho` of the reach: `g = rho R` (default 0.04).
    pub grid: f64,
    /// Orientation samples per cell `N_o` for pose tasks (ignored otherwise).
    pub orientations: usize,
    /// Seed of the orientation samples: the spatial-pose samples are drawn
    /// from it; the planar-pose ones, evenly spaced, are turned by a
    /// fraction of their step taken from it (none for seed 0).
    pub orientation_seed: u64,
    /// Where the sample point of every cell of the cell sums sits, as
    /// fractions of the cell side from its centre along `r` and along `z`
    /// (the planar ray uses `r` only): `r_i = (i + 1/2 + s_r) g`,
    /// `z_j = -R + (j + 1/2 + s_z) g`, each in `[-1/2, 1/2)` so the point stays
    /// in its cell; `[0, 0]` (the default) is the cell centres. The weights
    /// stay `r_i g` (ray) and `r_i g^2` (half-plane): a Riemann sum with
    /// moved tags, whose mean over uniform shifts is the exact integral. A
    /// search moves the points between generations (`ga.shift_grid`) so
    /// that it cannot reward a design for fitting one lattice. The
    /// boundary-located planar quadrature (`estimate_refined`) does not use it.
    #[serde(default, skip_serializing_if = "is_centred")]
    pub grid_shift: [f64; 2],
}

/// True for the cell centres (`grid_shift` `[0, 0]`), which are not written.
fn is_centred(shift: &[f64; 2]) -> bool {
    *shift == [0.0, 0.0]
}

/// Allowed range of [`EstimatorSettings::grid`].
pub const GRID_RANGE: (f64, f64) = (1e-4, 0.5);
/// Allowed range of each of [`EstimatorSettings::grid_shift`], half-open.
pub const GRID_SHIFT_RANGE: (f64, f64) = (-0.5, 0.5);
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
            grid_shift: [0.0, 0.0],
        }
    }

    /// Checks the ranges, grid first; the error names the field. The one
    /// range check of the settings: robot and job files (`ftw-spec`) and the
    /// command-line flags go through it too, with their own messages.
    pub fn validate(&self) -> Result<(), SettingsRangeError> {
        if !(self.grid >= GRID_RANGE.0 && self.grid <= GRID_RANGE.1) {
            return Err(SettingsRangeError::Grid(self.grid));
        }
        if self.orientations < ORIENTATION_RANGE.0 || self.orientations > ORIENTATION_RANGE.1 {
            return Err(SettingsRangeError::Orientations(self.orientations));
        }
        if let Some(&s) = self
            .grid_shift
            .iter()
            .find(|s| !(**s >= GRID_SHIFT_RANGE.0 && **s < GRID_SHIFT_RANGE.1))
        {
            return Err(SettingsRangeError::GridShift(s));
        }
        Ok(())
    }
}

/// An estimator setting outside its range. The check also rejects a grid
/// that is not finite (NaN and infinities fail both comparisons).
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum SettingsRangeError {
    /// Grid outside [`GRID_RANGE`].
    #[error("grid: must be in [{lo}, {hi}] (fraction of the reach), got {0}", lo = GRID_RANGE.0, hi = GRID_RANGE.1)]
    Grid(f64),
    /// Orientation count outside [`ORIENTATION_RANGE`].
    #[error("orientations: must be in [{lo}, {hi}], got {0}", lo = ORIENTATION_RANGE.0, hi = ORIENTATION_RANGE.1)]
    Orientations(usize),
    /// A grid shift outside [`GRID_SHIFT_RANGE`].
    #[error("grid_shift: must be in [{lo}, {hi}) (fraction of a cell), got {0}", lo = GRID_SHIFT_RANGE.0, hi = GRID_SHIFT_RANGE.1)]
    GridShift(f64),
}

/// Why an estimate cannot be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EstimatorError {
    /// A setting outside its range.
    #[error(transparent)]
    Settings(#[from] SettingsRangeError),
    /// Spatial-position kinematics the pre-image solver cannot handle.
    #[error(transparent)]
    Spatial(#[from] SpatialError),
    /// Spatial-pose kinematics the pre-image solver cannot handle.
    #[error(transparent)]
    Pose(#[from] PoseError),
    /// An arm without redundancy (as its joints act) whose closed form is
    /// degenerate.
    #[error(transparent)]
    Finite(FiniteError),
    /// A task kind this estimator does not handle yet.
    #[error("task: {0} is not supported by this estimator yet (supported: planar-position, planar-pose, spatial-position, spatial-pose)")]
    Unsupported(TaskKind),
    /// The solvers found no well-posed sub-problem for an arm that spans the
    /// task only barely ([`crate::reduction::span`] below
    /// [`crate::reduction::NEARLY_THIN`]).
    #[error("joint: the joints span the task only barely (its weakest direction is {span:.1e} of its strongest at best: axes within a small tilt of coaxial or of meeting in a point), so what the arm reaches has almost no volume and the pre-image solvers find no well-posed sub-problem ({source}); make such axes coincide exactly or stand at least 0.1 degree apart")]
    NearlyThin {
        /// [`crate::reduction::span`] of the arm.
        span: f64,
        /// The solver's own error.
        source: Box<EstimatorError>,
    },
    /// The caller's stop flag was raised ([`workspace_map_until`]).
    #[error("cancelled before the estimate was complete")]
    Cancelled,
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
    /// Cell index: along the ray (`r = (i + 0.5) g`) for planar tasks,
    /// `i n_z + j` for spatial ones (`z = -R + (j + 0.5) g`).
    pub cell: usize,
    /// Distance from the joint-1 axis, metres.
    pub r: f64,
    /// Height along the joint-1 axis (spatial tasks), metres.
    pub z: f64,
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
        let phis = if robot.task().has_orientation() {
            planar_orientation_samples(settings.orientations, settings.orientation_seed)
        } else {
            vec![0.0]
        };
        PlanarGrid {
            cell_side,
            cells: cells_along_reach(settings.grid),
            phis,
        }
    }

    pub(crate) fn r(&self, cell: usize) -> f64 {
        (cell as f64 + 0.5) * self.cell_side
    }
}

/// Cells of side `rho R` that cover `[0, R]` (the last may stick out past `R`).
fn cells_along_reach(rho: f64) -> usize {
    (1.0 / rho - 1e-9).ceil() as usize
}

/// The number of task points one evaluation of a `task` robot under
/// `settings` computes (its cost and memory are about proportional): planar
/// `n` cells on the ray times the orientation samples (pose), spatial
/// `n x 2n` half-plane cells times the orientation samples (pose), with
/// `n = ceil(1 / grid)`. Saturates instead of overflowing.
pub fn task_point_count(task: TaskKind, settings: &EstimatorSettings) -> u64 {
    let n = if settings.grid.is_finite() && settings.grid > 0.0 {
        (1.0 / settings.grid - 1e-9).ceil().min(u64::MAX as f64) as u64
    } else {
        u64::MAX
    };
    let cells = if task.is_planar() {
        n
    } else {
        n.saturating_mul(n.saturating_mul(2))
    };
    let orientations = if task.has_orientation() {
        settings.orientations as u64
    } else {
        1
    };
    cells.saturating_mul(orientations)
}

/// The estimator's view of a robot, asked task point by task point: the arm
/// its joints act as ([`Reduction`]; the robot itself where nothing reduces)
/// and the pre-image solver of that arm's task kind and redundancy. Built
/// once per robot (the solvers' rows are precomputed); [`estimate`] asks it
/// at every grid point, and a test or a plot can ask it anywhere.
pub struct TaskPointSolver {
    /// The arm the conditions are asked on: its limits and failure-prone set.
    arm: Robot,
    /// How the robot's joints map to the arm's (`None`: one to one).
    reduction: Option<Reduction>,
    kind: SolverKind,
}

/// The pre-image solver of a [`TaskPointSolver`].
pub(crate) type Solver = TaskPointSolver;

enum SolverKind {
    Planar(PlanarSolver),
    Spatial(SpatialSolver),
    Pose(Box<PoseSolver>),
    /// No redundancy left after the reduction: a finite pre-image.
    Finite(FiniteSolver),
    /// Fewer joints than the task's dimension after the reduction, or a task
    /// Jacobian of lower rank everywhere ([`crate::reduction::thin`]): what
    /// the arm reaches has no volume, and no task point of the grid counts.
    Thin,
}

impl TaskPointSolver {
    /// The solver of `robot`, or why its kinematics are outside what the
    /// estimator handles.
    pub fn new(robot: &Robot) -> Result<TaskPointSolver, EstimatorError> {
        let reduction = Reduction::of(robot);
        let arm = match &reduction {
            Some(r) => r.robot(robot),
            None => robot.clone(),
        };
        let kind = match arm.redundancy() {
            _ if crate::reduction::thin(robot).is_some() => SolverKind::Thin,
            0 => SolverKind::Finite(FiniteSolver::new(&arm).map_err(|e| match e {
                FiniteError::Spatial(e) => EstimatorError::Spatial(e),
                other => EstimatorError::Finite(other),
            })?),
            _ => {
                let kind = match arm.task() {
                    TaskKind::PlanarPosition | TaskKind::PlanarPose => {
                        Ok(SolverKind::Planar(PlanarSolver::new(&arm)))
                    }
                    TaskKind::SpatialPosition => SpatialSolver::new(&arm)
                        .map(SolverKind::Spatial)
                        .map_err(EstimatorError::from),
                    TaskKind::SpatialPose => PoseSolver::new(&arm)
                        .map(|s| SolverKind::Pose(Box::new(s)))
                        .map_err(EstimatorError::from),
                };
                kind.map_err(|e| {
                    let span = crate::reduction::span(robot);
                    if span < crate::reduction::NEARLY_THIN {
                        EstimatorError::NearlyThin {
                            span,
                            source: Box::new(e),
                        }
                    } else {
                        e
                    }
                })?
            }
        };
        Ok(TaskPointSolver {
            arm,
            reduction,
            kind,
        })
    }

    /// The arm the robot's joints act as ([`Reduction`]).
    pub fn reduction(&self) -> Option<&Reduction> {
        self.reduction.as_ref()
    }

    /// Unrestricted reachability of the task point `(r, 0, z)` (planar:
    /// `(r, 0)`, with `z` ignored) with orientation `phi` (planar pose) or
    /// `rotation` (spatial pose), in the ray frame, and `B(c)` for each of
    /// the failure-prone sets `sets` (0-based joints of the robot, any
    /// subset): one pre-image, asked once per set.
    pub fn classify(
        &self,
        r: f64,
        z: f64,
        phi: f64,
        rotation: &UnitQuaternion<f64>,
        sets: &[Vec<usize>],
    ) -> (bool, Vec<ArcSet>) {
        let arm_sets: Vec<Vec<usize>> = sets
            .iter()
            .map(|set| match &self.reduction {
                Some(r) => r.failure_prone_of(set),
                None => set.clone(),
            })
            .collect();
        let limits = self.arm.limits();
        let of = |pre: &dyn TaskPreimageDyn| -> (bool, Vec<ArcSet>) {
            if !pre.reachable_dyn() {
                return (false, vec![ArcSet::empty(); sets.len()]);
            }
            (
                true,
                arm_sets.iter().map(|f| pre.beta_dyn(limits, f)).collect(),
            )
        };
        match &self.kind {
            SolverKind::Planar(s) => of(&s.at(r, phi)),
            SolverKind::Spatial(s) => of(&s.at(r, z)),
            SolverKind::Pose(s) => of(&s.at(r, z, rotation)),
            SolverKind::Finite(s) => of(&s.at(r, z, phi, rotation)),
            SolverKind::Thin => (false, vec![ArcSet::empty(); sets.len()]),
        }
    }

    /// Unrestricted reachability and `B(c)` of the task point `(r, 0, z)`
    /// (planar: `(r, 0)`) with orientation `phi` (planar pose) or `rotation`
    /// (spatial pose), in the ray frame; with `measure`, also what it cost
    /// (spatial tasks).
    fn classify_at(
        &self,
        r: f64,
        z: f64,
        phi: f64,
        rotation: &UnitQuaternion<f64>,
        measure: bool,
        within: bool,
    ) -> (bool, ArcSet, Option<PointSample>) {
        let arm = &self.arm;
        match &self.kind {
            SolverKind::Planar(s) => {
                let (reachable, beta) = classify(&s.at(r, phi), arm);
                (reachable, beta, None)
            }
            SolverKind::Spatial(s) => {
                classify_timed(&s.at(r, z), arm, measure, within, |q| q.cost())
            }
            SolverKind::Pose(s) => {
                classify_timed(&s.at(r, z, rotation), arm, measure, within, |q| q.cost())
            }
            SolverKind::Finite(s) => classify_timed(
                &s.at(r, z, phi, rotation),
                arm,
                measure && !arm.task().is_planar(),
                within,
                |_| crate::spatial::PointCost::default(),
            ),
            SolverKind::Thin => (false, ArcSet::empty(), None),
        }
    }

    fn is_planar(&self) -> bool {
        self.arm.task().is_planar()
    }
}

/// [`TaskPreimage`] behind a reference, for [`TaskPointSolver::classify`].
trait TaskPreimageDyn {
    fn reachable_dyn(&self) -> bool;
    fn beta_dyn(&self, limits: &[crate::arc::Arc], failure_prone: &[usize]) -> ArcSet;
}

impl<P: TaskPreimage> TaskPreimageDyn for P {
    fn reachable_dyn(&self) -> bool {
        self.reachable()
    }

    fn beta_dyn(&self, limits: &[crate::arc::Arc], failure_prone: &[usize]) -> ArcSet {
        beta_set(self, limits, failure_prone)
    }
}

/// Unrestricted reachability and `B(c)` of one pre-image.
fn classify(pre: &impl TaskPreimage, robot: &Robot) -> (bool, ArcSet) {
    if pre.reachable() {
        (true, beta_set(pre, robot.limits(), robot.failure_prone()))
    } else {
        (false, ArcSet::empty())
    }
}

/// Unrestricted reachability and `B(c)` of one planar task point (ray frame).
pub(crate) fn classify_point(solver: &Solver, r: f64, phi: f64) -> (bool, ArcSet) {
    let (reachable, beta, _) =
        solver.classify_at(r, 0.0, phi, &UnitQuaternion::identity(), false, true);
    (reachable, beta)
}

/// Checks the settings and that the task is planar (for the planar-only paths).
pub(crate) fn check_planar(
    robot: &Robot,
    settings: &EstimatorSettings,
) -> Result<(), EstimatorError> {
    settings.validate()?;
    if !robot.task().is_planar() {
        return Err(EstimatorError::Unsupported(robot.task()));
    }
    Ok(())
}

/// One task point of a grid: cell index, `r`, `z`, `phi`, and the weight of
/// its element per radian of `B` (DESIGN.md section 3).
#[derive(Debug, Clone, Copy)]
struct GridPoint {
    cell: usize,
    r: f64,
    z: f64,
    phi: f64,
    /// Orientation relative to the half-plane frame (spatial pose).
    rotation: UnitQuaternion<f64>,
    weight: f64,
}

/// The task points of a grid in a fixed order (cells in `r`-major order, then
/// orientations).
struct GridPoints {
    points: Vec<GridPoint>,
    cells: usize,
    orientations: usize,
    cell_side: f64,
}

impl GridPoints {
    fn new(robot: &Robot, settings: &EstimatorSettings) -> GridPoints {
        let g = settings.grid * robot.reach();
        let n_r = cells_along_reach(settings.grid);
        let [s_r, s_z] = settings.grid_shift;
        let mut points = Vec::new();
        if robot.task().is_planar() {
            let phis = if robot.task().has_orientation() {
                planar_orientation_samples(settings.orientations, settings.orientation_seed)
            } else {
                vec![0.0]
            };
            // Element r g |B| (position) or r g |B_k| 2 pi / N_o (pose).
            let w_phi = if robot.task().has_orientation() {
                TAU / phis.len() as f64
            } else {
                1.0
            };
            for cell in 0..n_r {
                let r = (cell as f64 + 0.5 + s_r) * g;
                for &phi in &phis {
                    points.push(GridPoint {
                        cell,
                        r,
                        z: 0.0,
                        phi,
                        rotation: UnitQuaternion::identity(),
                        weight: r * g * w_phi,
                    });
                }
            }
            return GridPoints {
                points,
                cells: n_r,
                orientations: phis.len(),
                cell_side: g,
            };
        }
        // Half-plane cells r in [0, R], z in [-R, R]; element r g^2 |B|
        // (position) or r g^2 |B_k| pi^2 / N_o (pose, SO(3) has volume pi^2).
        let n_z = 2 * n_r;
        let reach = robot.reach();
        let pose = robot.task().has_orientation();
        let n_o = if pose { settings.orientations } else { 1 };
        let w_o = if pose { PI * PI / n_o as f64 } else { 1.0 };
        for i in 0..n_r {
            let r = (i as f64 + 0.5 + s_r) * g;
            for j in 0..n_z {
                let cell = i * n_z + j;
                let rotations = if pose {
                    orientation_samples(settings.orientation_seed, cell, n_o)
                } else {
                    vec![UnitQuaternion::identity()]
                };
                for rotation in rotations {
                    points.push(GridPoint {
                        cell,
                        r,
                        z: -reach + (j as f64 + 0.5 + s_z) * g,
                        phi: 0.0,
                        rotation,
                        weight: r * g * g * w_o,
                    });
                }
            }
        }
        GridPoints {
            points,
            cells: n_r * n_z,
            orientations: n_o,
            cell_side: g,
        }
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

/// As [`estimate`] (`keep = false`) or [`workspace_map`] (`keep = true`),
/// stopping early with [`EstimatorError::Cancelled`] once `stop` is raised:
/// every task point checks the flag before its pre-image is built, so a
/// caller (Ctrl-C in the Python package, a cancelled job) waits at most one
/// point per thread. The sizes are those of [`estimate`] bit for bit when
/// the flag stays down.
pub fn workspace_map_until(
    robot: &Robot,
    settings: &EstimatorSettings,
    keep: bool,
    stop: &AtomicBool,
) -> Result<WorkspaceMap, EstimatorError> {
    evaluate_until(robot, settings, keep, Some(stop), None)
}

/// As [`workspace_map_until`], also counting in `done` the task points
/// finished (one increment each, from whichever thread), so that a caller
/// can show how far an evaluation has got. The count reaches the task
/// points of [`task_point_count`] when the evaluation completes; the sizes
/// are those of [`estimate`] bit for bit.
pub fn workspace_map_watched(
    robot: &Robot,
    settings: &EstimatorSettings,
    keep: bool,
    stop: &AtomicBool,
    done: &AtomicUsize,
) -> Result<WorkspaceMap, EstimatorError> {
    evaluate_until(robot, settings, keep, Some(stop), Some(done))
}

fn evaluate(
    robot: &Robot,
    settings: &EstimatorSettings,
    keep: bool,
) -> Result<WorkspaceMap, EstimatorError> {
    evaluate_until(robot, settings, keep, None, None)
}

fn evaluate_until(
    robot: &Robot,
    settings: &EstimatorSettings,
    keep: bool,
    stop: Option<&AtomicBool>,
    done: Option<&AtomicUsize>,
) -> Result<WorkspaceMap, EstimatorError> {
    evaluate_measured(robot, settings, keep, Watch { stop, done }, false).map(|(m, _)| m)
}

/// What a caller watches an evaluation through: a stop flag it may raise
/// and a count of the task points done.
#[derive(Clone, Copy, Default)]
struct Watch<'a> {
    stop: Option<&'a AtomicBool>,
    done: Option<&'a AtomicUsize>,
}

/// The estimator's loop over the task points; with `measure`, also the
/// [`CostBreakdown`] of this very evaluation (spatial tasks only).
fn evaluate_measured(
    robot: &Robot,
    settings: &EstimatorSettings,
    keep: bool,
    watch: Watch<'_>,
    measure: bool,
) -> Result<(WorkspaceMap, Option<CostBreakdown>), EstimatorError> {
    settings.validate()?;
    let solver = Solver::new(robot)?;
    if measure && solver.is_planar() {
        return Err(EstimatorError::Unsupported(robot.task()));
    }
    let grid = GridPoints::new(robot, settings);
    let stopped = || watch.stop.is_some_and(|s| s.load(Ordering::Relaxed));
    let count = || {
        if let Some(done) = watch.done {
            done.fetch_add(1, Ordering::Relaxed);
        }
    };
    let reach2 = robot.reach() * robot.reach();
    let point = |p: &GridPoint| {
        let mut result = PointResult {
            cell: p.cell,
            r: p.r,
            z: p.z,
            phi: p.phi,
            reachable: false,
            beta: ArcSet::empty(),
        };
        // A point on the joint-1 axis (r = 0, only with a grid shift of -1/2
        // along r) has an element of size 0: it adds nothing to either sum,
        // and the axis is where pre-image solvers are singular. It is not
        // solved and counts as unreachable.
        if stopped() || p.weight == 0.0 {
            count();
            return (result, None);
        }
        let within = p.r * p.r + p.z * p.z <= reach2;
        let (reachable, beta, sample) =
            solver.classify_at(p.r, p.z, p.phi, &p.rotation, measure, within);
        count();
        result.reachable = reachable;
        result.beta = beta;
        (result, sample)
    };
    // The samples are kept only when measuring (a 6D grid has 250,000 points).
    let (points, cost): (Vec<PointResult>, Option<CostBreakdown>) = if measure {
        let (points, samples): (Vec<PointResult>, Vec<Option<PointSample>>) =
            grid.points.par_iter().map(point).unzip();
        // Counts and seconds added in the grid's order.
        let mut c = CostBreakdown {
            task_points: grid.points.len(),
            ..CostBreakdown::default()
        };
        for sample in samples.iter().flatten() {
            c.add(sample);
        }
        (points, Some(c))
    } else {
        (grid.points.par_iter().map(|p| point(p).0).collect(), None)
    };
    if stopped() {
        return Err(EstimatorError::Cancelled);
    }
    // Summed in the grid's order: bit-identical for any thread count.
    let (mut s_f, mut s_0max) = (0.0, 0.0);
    for (p, g) in points.iter().zip(&grid.points) {
        s_f += g.weight * p.beta.measure();
        if p.reachable {
            s_0max += g.weight * TAU;
        }
    }
    let estimate = WorkspaceEstimate {
        s_f,
        s_0max,
        ratio: if s_0max > 0.0 { s_f / s_0max } else { 0.0 },
        units: robot.task().size_units().to_string(),
        grid: settings.grid,
        cell_side: grid.cell_side,
        cells: grid.cells,
        orientations: grid.orientations,
        task_points: points.len(),
    };
    let map = WorkspaceMap {
        estimate,
        points: if keep { points } else { Vec::new() },
    };
    Ok((map, cost))
}

/// [`classify`] of one spatial point; with `measure`, also what it cost.
fn classify_timed<P: TaskPreimage>(
    pre: &P,
    robot: &Robot,
    measure: bool,
    within_reach: bool,
    cost: impl Fn(&P) -> crate::spatial::PointCost,
) -> (bool, ArcSet, Option<PointSample>) {
    if !measure {
        let (reachable, beta) = classify(pre, robot);
        return (reachable, beta, None);
    }
    let start = std::time::Instant::now();
    let reachable = pre.reachable();
    let mid = std::time::Instant::now();
    let beta = if reachable {
        beta_set(pre, robot.limits(), robot.failure_prone())
    } else {
        ArcSet::empty()
    };
    let sample = PointSample {
        within_reach,
        reachable,
        tolerant: !beta.is_empty(),
        cost: cost(pre),
        seconds_preimage: (mid - start).as_secs_f64(),
        seconds_conditions: mid.elapsed().as_secs_f64(),
    };
    (reachable, beta, Some(sample))
}

/// What one task point cost (see [`CostBreakdown`]).
#[derive(Debug, Clone, Copy)]
struct PointSample {
    within_reach: bool,
    reachable: bool,
    tolerant: bool,
    cost: crate::spatial::PointCost,
    seconds_preimage: f64,
    seconds_conditions: f64,
}

/// Where the time of one evaluation goes (spatial tasks): counts over the
/// grid and the time of the two phases, measured during the evaluation on
/// every thread (the seconds are summed over the threads: CPU seconds).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CostBreakdown {
    /// Task points of the grid.
    pub task_points: usize,
    /// Points within the reach bound `|x| <= R` (the others cost nothing).
    pub within_reach: usize,
    /// Reachable points.
    pub reachable: usize,
    /// Points with a non-empty `B` (inside `W_F` for some rotation).
    pub tolerant: usize,
    /// Self-motion manifolds found, over all points (the general 7R route:
    /// over the points whose full graph was built).
    pub manifolds: usize,
    /// Precomputed rows whose 3R sub-problem was solved.
    pub rows_solved: usize,
    /// Rows built and solved on the fly (turning points, spread, refinement).
    pub extra_rows: usize,
    /// Configurations of the pre-image graphs built.
    pub vertices: usize,
    /// Points whose decision built the whole pre-image graph.
    pub graphs: usize,
    /// Seconds building pre-images (rows, roots, linking), summed over the
    /// threads.
    pub seconds_preimages: f64,
    /// Seconds deciding C1/C2 and the beta sets (projections, refinements),
    /// summed over the threads.
    pub seconds_conditions: f64,
    /// The same seconds by class of point: within reach but unreachable
    /// (the proof of unreachability), reachable and decided without the
    /// whole pre-image graph (early proofs), and reachable with it.
    #[serde(default)]
    pub seconds_by_class: CostByClass,
}

/// CPU seconds (summed over the threads) of one evaluation by class of task
/// point within reach (see [`CostBreakdown::seconds_by_class`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct CostByClass {
    /// Points within reach that are unreachable.
    pub unreachable: f64,
    /// Reachable points decided without their whole pre-image graph.
    pub without_graph: f64,
    /// Reachable points whose decision built the whole graph.
    pub with_graph: f64,
}

impl CostBreakdown {
    /// Adds one task point's cost.
    fn add(&mut self, p: &PointSample) {
        self.within_reach += usize::from(p.within_reach);
        self.reachable += usize::from(p.reachable);
        self.tolerant += usize::from(p.tolerant);
        self.manifolds += p.cost.manifolds;
        self.rows_solved += p.cost.rows;
        self.extra_rows += p.cost.extra_rows;
        self.vertices += p.cost.vertices;
        self.graphs += p.cost.graphs;
        self.seconds_preimages += p.seconds_preimage;
        self.seconds_conditions += p.seconds_conditions;
        let seconds = p.seconds_preimage + p.seconds_conditions;
        let class = &mut self.seconds_by_class;
        match (p.reachable, p.cost.graphs > 0) {
            (false, _) if p.within_reach => class.unreachable += seconds,
            (false, _) => {}
            (true, false) => class.without_graph += seconds,
            (true, true) => class.with_graph += seconds,
        }
    }
}

/// As [`workspace_map`] (`keep = true`) or [`estimate`], also measuring
/// where the time goes ([`CostBreakdown`]) in the same evaluation: the
/// sizes are those of [`estimate`] bit for bit, the counts are exact and
/// independent of the threads, the seconds are summed over them. Spatial
/// tasks only ([`EstimatorError::Unsupported`] for planar ones).
pub fn workspace_map_with_cost(
    robot: &Robot,
    settings: &EstimatorSettings,
    keep: bool,
) -> Result<(WorkspaceMap, CostBreakdown), EstimatorError> {
    let (map, cost) = evaluate_measured(robot, settings, keep, Watch::default(), true)?;
    Ok((map, cost.expect("measured")))
}
