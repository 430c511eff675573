//! `ftw.evaluate`: one estimate of `S_F` and `S_0max`, the same call as
//! `ftw evaluate` (bit for bit), with the task points and plottable grids.

use crate::errors::{from_spec, spec_error};
use crate::grids::{half_plane, plane, Grid};
use crate::interrupt::run_interruptible;
use crate::robot::{from_json, Robot};
use ftw_report::EvaluationReport;
use ftw_workspace::{EstimatorError, WorkspaceMap};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::f64::consts::TAU;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// A workspace on a plottable grid (see the stub for the layout).
#[pyclass(module = "ftw", frozen)]
pub struct WorkspaceGrid {
    grid: Grid,
}

#[pymethods]
impl WorkspaceGrid {
    /// `"r-z"` or `"x-y"`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.grid.kind
    }
    /// Column centres, metres.
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.grid.x)
    }
    /// Row centres, metres.
    #[getter]
    fn y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.grid.y)
    }
    /// Failure-tolerant share per point, `(len(y), len(x))`.
    #[getter]
    fn tolerant<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.array(py, &self.grid.tolerant)
    }
    /// Reachable share per point, `(len(y), len(x))`.
    #[getter]
    fn reachable<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.array(py, &self.grid.reachable)
    }
    /// `(x_min, x_max, y_min, y_max)` for `imshow(..., extent=...)`.
    #[getter]
    fn extent(&self) -> (f64, f64, f64, f64) {
        self.grid.extent()
    }
    /// Cell side, metres.
    #[getter]
    fn cell_side(&self) -> f64 {
        self.grid.cell_side
    }
    /// Axis label of `x`.
    #[getter]
    fn x_label(&self) -> &'static str {
        if self.grid.kind == "r-z" {
            "r (m), distance from the joint-1 axis"
        } else {
            "x (m)"
        }
    }
    /// Axis label of `y`.
    #[getter]
    fn y_label(&self) -> &'static str {
        if self.grid.kind == "r-z" {
            "z (m), along the joint-1 axis"
        } else {
            "y (m)"
        }
    }
    fn __repr__(&self) -> String {
        format!(
            "WorkspaceGrid({}, {} x {} points, cell side {} m)",
            self.grid.kind,
            self.grid.y.len(),
            self.grid.x.len(),
            self.grid.cell_side
        )
    }
}

impl WorkspaceGrid {
    fn array<'py>(&self, py: Python<'py>, v: &[f64]) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let shape = (self.grid.y.len(), self.grid.x.len());
        let a = Array2::from_shape_vec(shape, v.to_vec())
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok(a.into_pyarray(py))
    }
}

/// Every task point as parallel arrays, in grid order.
#[pyclass(module = "ftw", frozen)]
pub struct Points {
    map: Arc<WorkspaceMap>,
}

#[pymethods]
impl Points {
    /// Cell index of each point.
    #[getter]
    fn cell<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.column(py, |p| p.cell as i64)
    }
    /// Distance from the joint-1 axis (planar: along the ray), metres.
    #[getter]
    fn r<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |p| p.r)
    }
    /// Height along the joint-1 axis (spatial), metres.
    #[getter]
    fn z<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |p| p.z)
    }
    /// Orientation sample relative to the ray (planar pose), radians.
    #[getter]
    fn phi<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |p| p.phi)
    }
    /// Reachable with every joint free.
    #[getter]
    fn reachable<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        self.column(py, |p| p.reachable)
    }
    /// `|B(c)| / 2 pi`: the failure-tolerant share of the turn about joint 1.
    #[getter]
    fn tolerant<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.column(py, |p| p.beta.measure() / TAU)
    }
    fn __len__(&self) -> usize {
        self.map.points.len()
    }
}

impl Points {
    fn column<'py, T: numpy::Element>(
        &self,
        py: Python<'py>,
        f: impl Fn(&ftw_workspace::PointResult) -> T,
    ) -> Bound<'py, PyArray1<T>> {
        self.map
            .points
            .iter()
            .map(f)
            .collect::<Vec<T>>()
            .into_pyarray(py)
    }
}

/// One evaluation, with the keys of `ftw evaluate --json`.
#[pyclass(module = "ftw", frozen)]
pub struct Estimate {
    report: EvaluationReport,
    map: Option<Arc<WorkspaceMap>>,
    grid: Option<Py<WorkspaceGrid>>,
}

#[pymethods]
impl Estimate {
    #[getter]
    fn s_f(&self) -> f64 {
        self.report.estimate.s_f
    }
    #[getter]
    fn s_0max(&self) -> f64 {
        self.report.estimate.s_0max
    }
    #[getter]
    fn ratio(&self) -> f64 {
        self.report.estimate.ratio
    }
    #[getter]
    fn units(&self) -> &str {
        &self.report.estimate.units
    }
    #[getter]
    fn grid(&self) -> f64 {
        self.report.estimate.grid
    }
    #[getter]
    fn cell_side(&self) -> f64 {
        self.report.estimate.cell_side
    }
    #[getter]
    fn cells(&self) -> usize {
        self.report.estimate.cells
    }
    #[getter]
    fn orientations(&self) -> usize {
        self.report.estimate.orientations
    }
    #[getter]
    fn task_points(&self) -> usize {
        self.report.estimate.task_points
    }
    #[getter]
    fn task(&self) -> &'static str {
        self.report.task
    }
    #[getter]
    fn joints(&self) -> usize {
        self.report.joints
    }
    #[getter]
    fn reach(&self) -> f64 {
        self.report.reach
    }
    #[getter]
    fn name(&self) -> Option<String> {
        self.report.name.clone()
    }
    /// Wall time of the estimator call, measured inside Rust.
    #[getter]
    fn seconds(&self) -> f64 {
        self.report.seconds
    }
    #[getter]
    fn threads(&self) -> usize {
        self.report.threads
    }
    /// The estimator settings used.
    #[getter]
    fn estimator<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_value(py, &self.report.estimator)
    }
    /// The plottable grid (`None` with `evaluate(..., map=False)`).
    #[getter]
    fn map(&self, py: Python<'_>) -> Option<Py<WorkspaceGrid>> {
        self.grid.as_ref().map(|g| g.clone_ref(py))
    }
    /// Every task point (`None` with `evaluate(..., map=False)`).
    #[getter]
    fn points(&self) -> Option<Points> {
        self.map.as_ref().map(|m| Points { map: Arc::clone(m) })
    }
    /// The fields of `ftw evaluate --json`.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_value(py, &self.report)
    }
    fn __repr__(&self) -> String {
        format!(
            "Estimate(S_F = {} {u}, S_0max = {} {u}, ratio = {}, grid {}, {} task points, {:.3} s)",
            ftw_report::sig(self.report.estimate.s_f, 6),
            ftw_report::sig(self.report.estimate.s_0max, 6),
            ftw_report::percent(self.report.estimate.ratio),
            self.report.estimate.grid,
            self.report.estimate.task_points,
            self.report.seconds,
            u = self.report.estimate.units
        )
    }
}

/// A serde value as Python objects (through JSON, so floats round-trip).
fn json_value<'py, T: serde::Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    from_json(py, &text)
}

/// A rayon pool of `threads` threads, or `None` for the global pool.
pub fn pool(py: Python<'_>, threads: Option<usize>) -> PyResult<Option<rayon::ThreadPool>> {
    match threads {
        None => Ok(None),
        Some(0) => Err(spec_error(
            py,
            Some("threads"),
            "threads: must be at least 1, got 0".to_string(),
        )),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map(Some)
            .map_err(|e| {
                spec_error(
                    py,
                    Some("threads"),
                    format!("threads: cannot start {n} threads: {e}"),
                )
            }),
    }
}

/// Estimates the failure-tolerant workspace of a robot: `S_F`, `S_0max` and
/// their ratio, the numbers of `ftw evaluate --json` bit for bit.
///
/// Parameters
/// ----------
/// robot : Robot, str, os.PathLike or dict
///     An `ftw.Robot` (also `Robot.from_urdf(...)`), a robot file path
///     (TOML or JSON) or a dict of the robot file's fields.
/// grid : float, optional
///     Cell side as a fraction of the reach (default: the robot's
///     `[estimator] grid`, else 0.04); halving it costs 2x (planar) or 4x
///     (spatial) the time.
/// orientations : int, optional
///     Orientation samples per cell of pose tasks (default 25 planar, 200
///     spatial).
/// orientation_seed : int, optional
///     Seed of the orientation samples (default 0).
/// threads : int, optional
///     Worker threads (default: one per core).
/// map : bool
///     Keep every task point, for `Estimate.points` and `Estimate.map`
///     (default True).
/// max_points : int, optional
///     Refuse more task points than this before starting (default 4,000,000).
/// progress : True or callable, optional
///     True shows a progress bar (tqdm if installed: a widget in a notebook;
///     else a line on stderr). A callable receives a dict a few times a
///     second: `phase` ("evaluate"), `done` and `total` task points, and
///     `elapsed` seconds since the call started.
///
/// Returns
/// -------
/// Estimate
///     `s_f`, `s_0max`, `ratio`, `units`, `grid`, `cells`, `seconds`, ... as
///     attributes; `to_dict()` is the JSON of `ftw evaluate --json`.
///
/// Raises `ftw.SpecError` (with `field`) for a bad robot or setting, and
/// `KeyboardInterrupt` within a second of Ctrl-C.
// The keyword arguments of the Python function, one per setting.
#[allow(clippy::too_many_arguments)]
#[pyfunction]
#[pyo3(signature = (robot, *, grid = None, orientations = None, orientation_seed = None, threads = None, map = true, max_points = None, progress = None))]
pub fn evaluate(
    py: Python<'_>,
    robot: &Bound<'_, PyAny>,
    grid: Option<f64>,
    orientations: Option<usize>,
    orientation_seed: Option<u64>,
    threads: Option<usize>,
    map: bool,
    max_points: Option<u64>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<Estimate> {
    let robot = Robot::coerce(py, robot)?;
    let mut settings = robot.spec.settings;
    if let Some(g) = grid {
        settings.grid = g;
    }
    if let Some(o) = orientations {
        settings.orientations = o;
    }
    if let Some(seed) = orientation_seed {
        settings.orientation_seed = seed;
    }
    ftw_spec::check_settings(&settings, "").map_err(|e| from_spec(py, &e))?;
    let pool = pool(py, threads)?;
    // The cost before anything is allocated, as `ftw evaluate` checks it
    // (ftw-spec's one estimate and bound).
    if max_points == Some(0) {
        return Err(spec_error(
            py,
            Some("max_points"),
            "max_points: must be at least 1, got 0".to_string(),
        ));
    }
    let bound = ftw_spec::CostBound {
        max_points: max_points.unwrap_or(ftw_spec::EVALUATION_TASK_POINTS_MAX),
        prefix: "",
        raise_with: Some("max_points=N"),
        threads: Some(
            pool.as_ref()
                .map_or_else(rayon::current_num_threads, |p| p.current_num_threads()),
        ),
    };
    let cost = ftw_spec::check_evaluation_cost(
        robot.spec.robot.task(),
        robot.spec.robot.dof(),
        &settings,
        &bound,
    )
    .map_err(|e| match &robot.path {
        Some(path) => from_spec(py, &e.in_file(path)),
        None => from_spec(py, &e),
    })?;
    let stop = AtomicBool::new(false);
    let done = AtomicUsize::new(0);
    let finished = AtomicBool::new(false);
    let spec = &robot.spec;
    let total = cost.task_points;
    let progress = crate::progress::callback(py, progress, "ftw.evaluate")?;
    let watched = progress.is_some();
    let run = run_interruptible(
        py,
        |events: std::sync::mpsc::Sender<(usize, f64)>| {
            let start = Instant::now();
            let work = || {
                let result =
                    ftw_workspace::workspace_map_watched(&spec.robot, &settings, map, &stop, &done);
                // The estimator's own time, as `ftw evaluate` reports it.
                let seconds = start.elapsed().as_secs_f64();
                let result = result.map(|m| {
                    let grid = map.then(|| {
                        if spec.robot.task().is_planar() {
                            plane(&m)
                        } else {
                            half_plane(&m)
                        }
                    });
                    (m, grid)
                });
                (result, seconds, rayon::current_num_threads())
            };
            std::thread::scope(|scope| {
                // The task points done, sent a few times a second while a
                // progress callback listens, and once at the end.
                if watched {
                    scope.spawn(|| {
                        while !finished.load(Ordering::Relaxed) {
                            let n = done.load(Ordering::Relaxed);
                            let _ = events.send((n, start.elapsed().as_secs_f64()));
                            std::thread::sleep(std::time::Duration::from_millis(250));
                        }
                    });
                }
                let out = match &pool {
                    Some(p) => p.install(work),
                    None => work(),
                };
                finished.store(true, Ordering::Relaxed);
                if watched {
                    let n = done.load(Ordering::Relaxed);
                    let _ = events.send((n, start.elapsed().as_secs_f64()));
                }
                out
            })
        },
        |py, (n, elapsed)| match &progress {
            Some(callback) => {
                let d = PyDict::new(py);
                d.set_item("phase", "evaluate")?;
                d.set_item("done", n)?;
                d.set_item("total", total)?;
                d.set_item("elapsed", elapsed)?;
                callback.call1((d,)).map(|_| ())
            }
            None => Ok(()),
        },
        || stop.store(true, Ordering::Relaxed),
    );
    crate::progress::close(progress.as_ref())?;
    let (result, seconds, threads) = run?;
    let label = robot
        .path
        .clone()
        .or_else(|| robot.spec.name.clone())
        .unwrap_or_else(|| "<dict>".to_string());
    let (m, grid) = result.map_err(|e| match e {
        EstimatorError::Settings(_) => spec_error(py, Some("grid"), e.to_string()),
        other => spec_error(py, None, format!("{label}: {other}")),
    })?;
    let report = EvaluationReport::new(label, &robot.spec, &m.estimate, settings, seconds, threads);
    let grid = match grid {
        Some(g) => Some(Py::new(py, WorkspaceGrid { grid: g })?),
        None => None,
    };
    Ok(Estimate {
        report,
        map: map.then(|| Arc::new(m)),
        grid,
    })
}
