//! `ftw.design`: the embedded designer, as `ftw design` runs it (the same
//! run, seeder, evaluator and renderer, so `result.json` is byte-identical),
//! with progress on the calling thread, Ctrl-C, and with `out` a run
//! directory that `resume` continues. An adapter of the designer's run: its
//! observer sends the progress events and saves state.json.

use crate::errors::{from_dict_spec, from_spec, spec_error};
use crate::evaluate::pool;
use crate::interrupt::run_interruptible;
use crate::robot::{from_json, path_of, to_json, Robot};
use ftw_designer::{
    DesignResult, Designer, Fidelity, FidelityPlan, GenerationState, Observer, Phase,
    RayonEvaluator, StopReason, Tallied,
};
use ftw_report::{RunDir, RunDirError};
use ftw_spec::{DesignJob, Format};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyMapping};
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::Arc;
use std::time::Instant;

/// A job from a path or a dict of the job file's fields, validated.
pub fn load_job_from(py: Python<'_>, job: &Bound<'_, PyAny>) -> PyResult<DesignJob> {
    if job.cast::<PyMapping>().is_ok() || job.cast::<PyDict>().is_ok() {
        let text = to_json(py, job)?;
        return ftw_spec::parse_job(&text, Format::Json)
            .and_then(|j| j.validate())
            .map_err(|e| from_dict_spec(py, e));
    }
    match path_of(job) {
        Some(path) => ftw_spec::load_job(&path).map_err(|e| from_spec(py, &e)),
        None => Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "job: expected a job file path or a dict of its fields, got {}",
            job.get_type().name()?
        ))),
    }
}

/// Validates a job (path or dict) and returns its fields.
#[pyfunction]
pub fn load_job<'py>(py: Python<'py>, job: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let (text, format) = job_text(py, job)?;
    load_job_from(py, job)?;
    let file = ftw_spec::parse_job(&text, format).map_err(|e| from_spec(py, &e))?;
    let json = serde_json::to_string(&file)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    from_json(py, &json)
}

/// What the GA thread tells the calling thread.
enum Progress {
    /// A generation finished.
    Generation {
        generation: u64,
        max_generations: u64,
        best: f64,
        mean: f64,
        run_best: f64,
        evaluations: usize,
    },
    /// The search ended: the best designs are re-evaluated at the
    /// verification fidelity.
    Reranking {
        candidates: usize,
        evaluations: usize,
    },
    /// The refinement runs.
    Refining { run_best: f64, evaluations: usize },
}

/// A finished design: what `ftw design` writes, in memory.
#[pyclass(module = "ftw", frozen)]
pub struct Design {
    files: Vec<(String, String)>,
    result: DesignResult,
    best: Robot,
    ratio: f64,
    evaluations: usize,
    seconds: f64,
    threads: usize,
}

#[pymethods]
impl Design {
    /// result.json's `ratio`: `S_F / S_0max` of `best` as written to
    /// best.toml, at its `[estimator]`: the verification fidelity (half the
    /// search's grid, orientation samples the search never saw).
    #[getter]
    fn ratio(&self) -> f64 {
        self.ratio
    }
    /// The best design.
    #[getter]
    fn best(&self) -> Robot {
        self.best.clone()
    }
    /// Per generation: `generation` (counted from 1, as the progress
    /// events and every display count them; result.json's `history` counts
    /// from 0), `best`, `mean`.
    #[getter]
    fn history<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for s in &self.result.history {
            let d = PyDict::new(py);
            d.set_item("generation", s.generation + 1)?;
            d.set_item("best", s.best)?;
            d.set_item("mean", s.mean)?;
            list.append(d)?;
        }
        Ok(list)
    }
    /// result.json, parsed.
    #[getter]
    fn result<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, self.file("result.json")?)
    }
    /// The files `ftw design` writes: name -> text.
    #[getter]
    fn files<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, text) in &self.files {
            d.set_item(name, text)?;
        }
        Ok(d)
    }
    /// Why the GA stopped: `max-generations` or `stalled`.
    #[getter]
    fn stop(&self) -> &'static str {
        match self.result.stop {
            StopReason::MaxGenerations => "max-generations",
            StopReason::Stalled => "stalled",
            StopReason::Cancelled => "cancelled",
        }
    }
    /// Chromosomes evaluated (cache hits excluded).
    #[getter]
    fn evaluations(&self) -> usize {
        self.evaluations
    }
    /// Wall time of the GA and the refinement.
    #[getter]
    fn seconds(&self) -> f64 {
        self.seconds
    }
    /// Threads of the pool.
    #[getter]
    fn threads(&self) -> usize {
        self.threads
    }
    /// Writes the files into the directory `out` (created if missing).
    fn write(&self, py: Python<'_>, out: PathBuf) -> PyResult<()> {
        write_files(py, &self.files, &out)
    }
    fn __repr__(&self) -> String {
        format!(
            "Design(ratio = {}, {} generations, {} evaluations, {:.1} s)",
            ftw_report::percent(self.ratio),
            self.result.history.len(),
            self.evaluations,
            self.seconds
        )
    }
}

impl Design {
    fn file(&self, name: &str) -> PyResult<&str> {
        self.files
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, t)| t.as_str())
            .ok_or_else(|| pyo3::exceptions::PyKeyError::new_err(name.to_string()))
    }
}

fn write_files(py: Python<'_>, files: &[(String, String)], out: &std::path::Path) -> PyResult<()> {
    let io =
        |e: std::io::Error| pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", out.display()));
    std::fs::create_dir_all(out).map_err(io)?;
    py.detach(|| ftw_report::write_files(files, out))
        .map_err(io)
}

/// What the GA thread sends: the event, the seconds since the call started
/// (stamped when it happened) and the whole run's time left then.
type Event = (Progress, f64, Option<ftw_report::Eta>);

/// The event as the dict the progress callback receives, with `elapsed`:
/// seconds since the call started, stamped when the event happened, and
/// `eta_seconds`: the whole run's time left then, `(fewest, most)`, or
/// `None` before there is a pace (`ftw_report::JobClock`, as `ftw design`
/// and the farm estimate it).
fn event_dict<'py>(py: Python<'py>, (p, elapsed, eta): &Event) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("elapsed", *elapsed)?;
    d.set_item("eta_seconds", eta.map(|e| (e.at_least, e.at_most)))?;
    match *p {
        Progress::Generation {
            generation,
            max_generations,
            best,
            mean,
            run_best,
            evaluations,
        } => {
            d.set_item("phase", "search")?;
            d.set_item("generation", generation)?;
            d.set_item("max_generations", max_generations)?;
            d.set_item("best", best)?;
            d.set_item("mean", mean)?;
            d.set_item("run_best", run_best)?;
            d.set_item("evaluations", evaluations)?;
        }
        Progress::Reranking {
            candidates,
            evaluations,
        } => {
            d.set_item("phase", "re-ranking")?;
            d.set_item("candidates", candidates)?;
            d.set_item("evaluations", evaluations)?;
        }
        Progress::Refining {
            run_best,
            evaluations,
        } => {
            d.set_item("phase", "refining")?;
            d.set_item("run_best", run_best)?;
            d.set_item("evaluations", evaluations)?;
        }
    }
    Ok(d)
}

/// What `ftw.design` makes of a design run's reports: the progress events
/// for the calling thread, state.json when the run has a directory, and
/// the stop flag of Ctrl-C.
struct Reporter<'a> {
    events: &'a Sender<Event>,
    /// The run's time left.
    clock: ftw_report::JobClock,
    /// When the call started: events carry the seconds since.
    start: Instant,
    evaluator: &'a Tallied<RayonEvaluator>,
    stop: &'a AtomicBool,
    run_dir: Option<&'a RunDir>,
    max_generations: u64,
    /// The run's best fitness after the last generation.
    run_best: f64,
    /// A state.json that could not be written (the run stops).
    unsaved: Option<RunDirError>,
}

impl Observer for Reporter<'_> {
    fn generation(&mut self, state: &GenerationState) -> ControlFlow<()> {
        self.run_best = state.best.fitness;
        let last = state.history.last().copied();
        let elapsed = self.start.elapsed().as_secs_f64();
        let now = Instant::now();
        self.clock.generation(
            state,
            self.evaluator.evaluations(Fidelity::Search) as u64,
            self.evaluator.seconds(Fidelity::Search),
            now,
        );
        let _ = self.events.send((
            Progress::Generation {
                // Counted from 1, as ftw design, ftw watch, the dashboard
                // and the charts count them.
                generation: state.generation + 1,
                max_generations: self.max_generations,
                best: last.map_or(0.0, |s| s.best),
                mean: last.map_or(0.0, |s| s.mean),
                run_best: state.best.fitness,
                evaluations: self.evaluator.evaluations(Fidelity::Search),
            },
            elapsed,
            self.clock.eta(now),
        ));
        // A stop raised while the generation was evaluated left some of it
        // unevaluated: it is not a state to resume from.
        if self.stop.load(Ordering::Relaxed) {
            return ControlFlow::Break(());
        }
        if let Some(Err(e)) = self.run_dir.map(|d| d.save_state(state)) {
            self.unsaved = Some(e);
            return ControlFlow::Break(());
        }
        ControlFlow::Continue(())
    }

    fn phase(&mut self, phase: Phase) {
        let now = Instant::now();
        self.clock.phase(phase, now);
        let evaluations = self.evaluator.evaluations(Fidelity::Search);
        let event = match phase {
            Phase::Reranking { candidates, .. } => Progress::Reranking {
                candidates,
                evaluations,
            },
            Phase::Refinement { .. } => Progress::Refining {
                run_best: self.run_best,
                evaluations,
            },
            // The generations say their own phase; the verification is
            // the rendering after the run.
            Phase::Screening { .. } | Phase::Search { .. } | Phase::Verification { .. } => return,
        };
        let _ = self.events.send((
            event,
            self.start.elapsed().as_secs_f64(),
            self.clock.eta(now),
        ));
    }
}

/// The Python exception of a run directory that cannot be used.
fn run_dir_error(e: RunDirError) -> PyErr {
    match e {
        RunDirError::BadState { .. } => pyo3::exceptions::PyValueError::new_err(e.to_string()),
        // The CLI's message names its flags; these are the keywords.
        RunDirError::OtherJob { dir, found } => {
            pyo3::exceptions::PyFileExistsError::new_err(format!(
                "out: {} holds another job's result ({found} is not this job's); choose another \
             directory, or force=True to overwrite it (resume=DIR continues the run that is there)",
                dir.display()
            ))
        }
        _ => pyo3::exceptions::PyOSError::new_err(e.to_string()),
    }
}

/// A job's text and format (for its copy in a run directory, a submit): a
/// dict as JSON, a path's file as it is.
pub fn job_text(py: Python<'_>, job: &Bound<'_, PyAny>) -> PyResult<(String, Format)> {
    if job.cast::<PyMapping>().is_ok() || job.cast::<PyDict>().is_ok() {
        return Ok((to_json(py, job)?, Format::Json));
    }
    let path = path_of(job).ok_or_else(|| {
        pyo3::exceptions::PyTypeError::new_err(
            "job: expected a job file path or a dict of its fields",
        )
    })?;
    let text = std::fs::read_to_string(&path).map_err(|e| {
        spec_error(
            py,
            None,
            format!("{}: cannot read the job file: {e}", path.display()),
        )
    })?;
    let format = Format::detect(&path, &text);
    Ok((text, format))
}

/// Runs the genetic-algorithm designer on a job, as `ftw design` does (the
/// same result.json, byte for byte), or continues an interrupted run.
///
/// Parameters
/// ----------
/// job : str, os.PathLike or dict, optional
///     A job file path or a dict of its fields (see `load_job`); required
///     unless `resume` is given.
/// progress : True or callable, optional
///     True shows a progress bar over the generations (tqdm if installed: a
///     widget in a notebook; else a line on stderr). A callable receives a
///     dict per event: `phase` ("search", "re-ranking" or "refining"),
///     `elapsed` seconds since the call started, `eta_seconds` the whole
///     run's time left as `(fewest, most)` seconds (None before there is a
///     pace), and for the search `generation` (counted from 1),
///     `max_generations`, `best`, `mean`, `run_best` and `evaluations`.
/// threads : int, optional
///     Worker threads (default: one per core).
/// out : str or os.PathLike, optional
///     A run directory: the job's copy and state.json are saved there after
///     every generation, and the result files at the end. A directory that
///     holds another job's run or result is refused (FileExistsError), as
///     `ftw design --out` refuses it.
/// resume : str or os.PathLike, optional
///     Continue the run saved in this directory (an earlier `out`, or
///     `ftw design --out`); give no `job` then.
/// force : bool
///     Overwrite another job's run or result in `out` (default False).
///
/// Returns
/// -------
/// Design
///     `ratio`, `best` (an `ftw.Robot`), `history`, `result` (result.json),
///     `files` (what `ftw design` writes), `write(dir)`.
///
/// Ctrl-C stops the run within a second (`KeyboardInterrupt`); with `out`,
/// `resume=out` continues it.
#[pyfunction]
#[pyo3(signature = (job = None, *, progress = None, threads = None, out = None, resume = None, force = false))]
pub fn design(
    py: Python<'_>,
    job: Option<&Bound<'_, PyAny>>,
    progress: Option<Bound<'_, PyAny>>,
    threads: Option<usize>,
    out: Option<PathBuf>,
    resume: Option<PathBuf>,
    force: bool,
) -> PyResult<Design> {
    let (job, run_dir, state) =
        match (job, resume) {
            (Some(_), Some(_)) => return Err(pyo3::exceptions::PyTypeError::new_err(
                "design: give a job or resume=DIR, not both (a resumed run continues its own job)",
            )),
            (None, None) => return Err(pyo3::exceptions::PyTypeError::new_err(
                "design: a job (a job file path or a dict of its fields) or resume=DIR is required",
            )),
            (None, Some(dir)) => {
                if out.is_some() {
                    return Err(pyo3::exceptions::PyTypeError::new_err(
                        "design: a resumed run writes into its own directory (resume=DIR), not out",
                    ));
                }
                let d = RunDir::open(&dir).map_err(run_dir_error)?;
                let job = ftw_spec::load_job(d.job_file()).map_err(|e| from_spec(py, &e))?;
                let state = d.load_state().map_err(run_dir_error)?;
                (job, Some(d), Some(state))
            }
            (Some(j), None) => {
                let job = load_job_from(py, j)?;
                let run_dir = match &out {
                    Some(dir) => {
                        let (text, format) = job_text(py, j)?;
                        // As `ftw design --out` without --force: another
                        // job's run or result is not overwritten.
                        if !force {
                            RunDir::check_free(dir, &text).map_err(run_dir_error)?;
                        }
                        Some(RunDir::start(dir, &text, format).map_err(run_dir_error)?)
                    }
                    None => None,
                };
                (job, run_dir, None)
            }
        };
    let called = Instant::now();
    let stop = Arc::new(AtomicBool::new(false));
    let mut designer = Designer::new(job.space.clone(), job.ga, job.seed)
        .map_err(|e| spec_error(py, None, e.to_string()))?
        .with_seeder(Box::new(ftw_designer::StoppableManifoldSeeder::new(
            Arc::clone(&stop),
        )));
    let designer_generations_done = state.as_ref().map_or(0, |s| s.generation + 1);
    if let Some(state) = state {
        designer = designer
            .resume(state)
            .map_err(|e| pyo3::exceptions::PyValueError::new_err(format!("resume: {e}")))?;
    }
    let pool = pool(py, threads)?;
    let plan = FidelityPlan::new(job.estimator, job.space.task());
    let evaluator = Tallied::new(
        RayonEvaluator::new(job.space.clone(), job.estimator).with_stop(Arc::clone(&stop)),
        plan,
    );
    let done_before = designer_generations_done;
    let work = |events: Sender<Event>| {
        let mut reporter = Reporter {
            events: &events,
            clock: ftw_report::JobClock::new(
                &job.ga,
                job.space.free_count(),
                done_before,
                Instant::now(),
            ),
            start: called,
            evaluator: &evaluator,
            stop: &stop,
            run_dir: run_dir.as_ref(),
            max_generations: job.ga.max_generations as u64,
            run_best: 0.0,
            unsaved: None,
        };
        let run = |reporter: &mut Reporter<'_>| {
            (
                designer.run(&evaluator, reporter),
                rayon::current_num_threads(),
            )
        };
        let (result, threads) = match &pool {
            Some(p) => p.install(|| run(&mut reporter)),
            None => run(&mut reporter),
        };
        (
            result,
            threads,
            called.elapsed().as_secs_f64(),
            reporter.unsaved,
        )
    };
    let progress = crate::progress::callback(py, progress, "ftw.design")?;
    let run = match &progress {
        Some(callback) => run_interruptible(
            py,
            work,
            |py, event| callback.call1((event_dict(py, &event)?,)).map(|_| ()),
            || stop.store(true, Ordering::Relaxed),
        ),
        None => run_interruptible(
            py,
            work,
            |_, _| Ok(()),
            || stop.store(true, Ordering::Relaxed),
        ),
    };
    crate::progress::close(progress.as_ref())?;
    let (result, threads, seconds, unsaved) = run?;
    if let Some(e) = unsaved {
        return Err(run_dir_error(e));
    }
    if result.stop == StopReason::Cancelled {
        return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
            "the design was stopped",
        ));
    }
    let rendered =
        py.detach(|| ftw_report::render_design(&job, &result, &mut ftw_report::InProcess));
    let files = rendered
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?
        .files;
    let find = |name: &str| {
        files
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, t)| t.as_str())
    };
    let best_toml = find("best.toml").unwrap_or_default();
    let best = Robot::parse(py, best_toml, Format::Toml, Some("best.toml"))?;
    let ratio = serde_json::from_str::<serde_json::Value>(find("result.json").unwrap_or("{}"))
        .ok()
        .and_then(|v| v.get("ratio").and_then(|r| r.as_f64()))
        .unwrap_or(result.best.fitness);
    if let Some(d) = &run_dir {
        write_files(py, &files, d.dir())?;
    }
    Ok(Design {
        files,
        result,
        best,
        ratio,
        evaluations: evaluator.evaluations(Fidelity::Search),
        seconds,
        threads,
    })
}
