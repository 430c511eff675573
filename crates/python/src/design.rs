//! `ftw.design`: the embedded designer, as `ftw design` runs it (the same
//! seeder, evaluator and renderer, so `result.json` is byte-identical), with
//! progress on the calling thread and Ctrl-C.

use crate::errors::{from_dict_spec, from_spec, spec_error};
use crate::evaluate::pool;
use crate::interrupt::run_interruptible;
use crate::robot::{from_json, path_of, to_json, Robot};
use ftw_designer::{
    Chromosome, DesignResult, Designer, Evaluation, Evaluator, RayonEvaluator, StopReason,
};
use ftw_spec::{DesignJob, Format};
use ftw_workspace::EstimatorSettings;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyMapping};
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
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
    let text = if job.cast::<PyMapping>().is_ok() || job.cast::<PyDict>().is_ok() {
        to_json(py, job)?
    } else {
        let path: PathBuf = path_of(job).ok_or_else(|| {
            pyo3::exceptions::PyTypeError::new_err("job: expected a job file path or a dict")
        })?;
        std::fs::read_to_string(&path).map_err(|e| {
            spec_error(
                py,
                None,
                format!("{}: cannot read the job file: {e}", path.display()),
            )
        })?
    };
    load_job_from(py, job)?;
    let format = if text.trim_start().starts_with('{') {
        Format::Json
    } else {
        Format::Toml
    };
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

/// The evaluator of the run: the in-process one, counting.
struct Counting {
    inner: RayonEvaluator,
    count: AtomicUsize,
}

impl Evaluator for Counting {
    fn settings(&self) -> EstimatorSettings {
        self.inner.settings()
    }

    fn evaluate_at(&self, settings: &EstimatorSettings, batch: &[Chromosome]) -> Vec<Evaluation> {
        let out = self.inner.evaluate_at(settings, batch);
        self.count.fetch_add(batch.len(), Ordering::Relaxed);
        out
    }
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
    /// Per generation: `generation`, `best`, `mean`.
    #[getter]
    fn history<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for s in &self.result.history {
            let d = PyDict::new(py);
            d.set_item("generation", s.generation)?;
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
            "Design(ratio = {:.4} %, {} generations, {} evaluations, {:.1} s)",
            100.0 * self.ratio,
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

/// The event as the dict the progress callback receives.
fn event_dict<'py>(py: Python<'py>, p: &Progress) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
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

/// Runs the embedded designer on a job file path or a dict of its fields.
#[pyfunction]
#[pyo3(signature = (job, *, progress = None, threads = None, out = None))]
pub fn design(
    py: Python<'_>,
    job: &Bound<'_, PyAny>,
    progress: Option<Bound<'_, PyAny>>,
    threads: Option<usize>,
    out: Option<PathBuf>,
) -> PyResult<Design> {
    let job = load_job_from(py, job)?;
    let stop = Arc::new(AtomicBool::new(false));
    let designer = Designer::new(job.space.clone(), job.ga, job.seed)
        .map_err(|e| spec_error(py, None, e.to_string()))?
        .with_seeder(Box::new(ftw_designer::StoppableManifoldSeeder::new(
            Arc::clone(&stop),
        )));
    let pool = pool(py, threads)?;
    let evaluator = Counting {
        inner: RayonEvaluator::new(job.space.clone(), job.estimator).with_stop(Arc::clone(&stop)),
        count: AtomicUsize::new(0),
    };
    let screener = RayonEvaluator::new(
        job.space.clone(),
        ftw_designer::screening_settings(&job.estimator),
    )
    .with_stop(Arc::clone(&stop));
    let verifier = RayonEvaluator::new(
        job.space.clone(),
        ftw_designer::verification_settings(&job.estimator, job.space.task().is_planar()),
    )
    .with_stop(Arc::clone(&stop));
    let generations = job.ga.max_generations as u64;
    let work = |events: Sender<Progress>| {
        let start = Instant::now();
        let run = || {
            let run_best = std::sync::atomic::AtomicU64::new(0);
            let mut on_phase = |phase: ftw_designer::Phase| {
                let evaluations = evaluator.count.load(Ordering::Relaxed);
                let _ = events.send(match phase {
                    ftw_designer::Phase::Reranking { candidates } => Progress::Reranking {
                        candidates,
                        evaluations,
                    },
                    ftw_designer::Phase::Refinement { .. } => Progress::Refining {
                        run_best: f64::from_bits(run_best.load(Ordering::Relaxed)),
                        evaluations,
                    },
                });
            };
            let result = designer.run_verified(
                &evaluator,
                &verifier,
                Some(&screener),
                |state| {
                    run_best.store(state.best.fitness.to_bits(), Ordering::Relaxed);
                    let last = state.history.last().copied();
                    let evaluations = evaluator.count.load(Ordering::Relaxed);
                    let _ = events.send(Progress::Generation {
                        generation: state.generation,
                        max_generations: generations,
                        best: last.map_or(0.0, |s| s.best),
                        mean: last.map_or(0.0, |s| s.mean),
                        run_best: state.best.fitness,
                        evaluations,
                    });
                    if stop.load(Ordering::Relaxed) {
                        return ControlFlow::Break(());
                    }
                    ControlFlow::Continue(())
                },
                &mut on_phase,
            );
            (result, rayon::current_num_threads())
        };
        let (result, threads) = match &pool {
            Some(p) => p.install(run),
            None => run(),
        };
        (result, threads, start.elapsed().as_secs_f64())
    };
    let (result, threads, seconds) = match &progress {
        Some(callback) => run_interruptible(
            py,
            work,
            |py, event| callback.call1((event_dict(py, &event)?,)).map(|_| ()),
            || stop.store(true, Ordering::Relaxed),
        )?,
        None => run_interruptible(
            py,
            work,
            |_, _| Ok(()),
            || stop.store(true, Ordering::Relaxed),
        )?,
    };
    if result.stop == StopReason::Cancelled {
        return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
            "the design was stopped",
        ));
    }
    let rendered = py.detach(|| {
        ftw_report::render_design(
            &job,
            &result,
            &mut |robot, settings| {
                ftw_designer::evaluate_robot(robot, settings).map_err(|e| e.to_string())
            },
            &mut |robot, settings| {
                ftw_workspace::workspace_map(robot, settings).map_err(|e| e.to_string())
            },
        )
    });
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
    if let Some(dir) = &out {
        write_files(py, &files, dir)?;
    }
    Ok(Design {
        files,
        result,
        best,
        ratio,
        evaluations: evaluator.count.load(Ordering::Relaxed),
        seconds,
        threads,
    })
}
