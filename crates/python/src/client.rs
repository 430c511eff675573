//! `ftw.Client`: the farm client of the `ftw` commands (ftw-farm's
//! `ClientConfig`: token, TLS, timeouts) behind blocking Python calls that
//! release the GIL and honour Ctrl-C.

use crate::errors::{farm_error, from_client, from_status};
use crate::interrupt::SIGNAL_POLL;
use crate::robot::{path_of, to_json};
use ftw_farm::proto;
use ftw_farm::{ClientConfig, JobClient};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyMapping};
use std::future::Future;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// A job as a dict.
fn job_dict<'py>(py: Python<'py>, j: &proto::Job) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("id", &j.id)?;
    d.set_item("name", &j.name)?;
    d.set_item("state", ftw_farm::job_state_name(j.state))?;
    d.set_item("seed", j.seed)?;
    d.set_item("generations_done", j.generations_done)?;
    d.set_item("max_generations", j.max_generations)?;
    d.set_item("best_fitness", j.best_fitness)?;
    d.set_item("error", &j.error)?;
    d.set_item("created_unix", j.created_unix)?;
    d.set_item("updated_unix", j.updated_unix)?;
    d.set_item("evaluations", j.evaluations)?;
    // The design's verified ratio (result.json "ratio") once succeeded.
    d.set_item("ratio", j.ratio)?;
    d.set_item("verification", &j.verification)?;
    d.set_item("phase", &j.phase)?;
    Ok(d)
}

/// The runtime and the connection the calls share.
struct Connection {
    runtime: tokio::runtime::Runtime,
    jobs: Mutex<Option<JobClient>>,
}

/// Drives `future` on `runtime` with the GIL released, checking for signals
/// every [`SIGNAL_POLL`]; Ctrl-C drops the future (the call is abandoned).
fn block<T, F>(py: Python<'_>, runtime: &tokio::runtime::Runtime, future: F) -> PyResult<T>
where
    T: Send + 'static,
    F: Future<Output = T> + Send + 'static,
{
    let mut handle = runtime.spawn(future);
    loop {
        let (next, h) = py.detach(move || {
            let next =
                runtime.block_on(async { tokio::time::timeout(SIGNAL_POLL, &mut handle).await });
            (next, handle)
        });
        handle = h;
        match next {
            Ok(Ok(value)) => return Ok(value),
            Ok(Err(join)) => {
                return Err(pyo3::exceptions::PyRuntimeError::new_err(format!(
                    "the farm call failed: {join}"
                )))
            }
            Err(_elapsed) => {
                if let Err(e) = py.check_signals() {
                    handle.abort();
                    return Err(e);
                }
            }
        }
    }
}

/// A farm client.
#[pyclass(module = "ftw", frozen)]
pub struct Client {
    config: ClientConfig,
    timeout: Duration,
    connection: Arc<Connection>,
}

impl Client {
    /// The job service client, connected on first use.
    fn service(&self, py: Python<'_>) -> PyResult<JobClient> {
        if let Some(c) = self.connection.jobs.lock().expect("not poisoned").as_ref() {
            return Ok(c.clone());
        }
        let config = self.config.clone();
        let client = block(
            py,
            &self.connection.runtime,
            async move { config.jobs().await },
        )?
        .map_err(|e| from_client(py, e))?;
        *self.connection.jobs.lock().expect("not poisoned") = Some(client.clone());
        Ok(client)
    }

    /// One unary call with the client's deadline.
    fn call<T, F, Fut>(&self, py: Python<'_>, f: F) -> PyResult<T>
    where
        T: Send + 'static,
        F: FnOnce(JobClient) -> Fut,
        Fut: Future<Output = Result<tonic::Response<T>, tonic::Status>> + Send + 'static,
    {
        let jobs = self.service(py)?;
        let timeout = self.timeout;
        let future = f(jobs);
        let answer = block(py, &self.connection.runtime, async move {
            tokio::time::timeout(timeout, future).await
        })?;
        match answer {
            Ok(Ok(response)) => Ok(response.into_inner()),
            Ok(Err(status)) => Err(from_status(py, &status)),
            Err(_) => Err(farm_error(
                py,
                "DEADLINE_EXCEEDED",
                format!(
                    "no answer from {} within {:?} (Client(timeout=...))",
                    self.config.coordinator, timeout
                ),
            )),
        }
    }

    /// A job as the request's text and format: a path is read, a dict is JSON.
    fn job_text(py: Python<'_>, job: &Bound<'_, PyAny>) -> PyResult<(String, proto::SpecFormat)> {
        if job.cast::<PyMapping>().is_ok() || job.cast::<PyDict>().is_ok() {
            return Ok((to_json(py, job)?, proto::SpecFormat::Json));
        }
        let path: PathBuf = path_of(job).ok_or_else(|| {
            pyo3::exceptions::PyTypeError::new_err(
                "job: expected a job file path or a dict of its fields",
            )
        })?;
        let text = std::fs::read_to_string(&path).map_err(|e| {
            crate::errors::spec_error(
                py,
                None,
                format!("{}: cannot read the job file: {e}", path.display()),
            )
        })?;
        let format = match ftw_spec::Format::detect(&path, &text) {
            ftw_spec::Format::Json => proto::SpecFormat::Json,
            _ => proto::SpecFormat::Toml,
        };
        Ok((text, format))
    }
}

#[pymethods]
impl Client {
    #[new]
    #[pyo3(signature = (url = None, *, token = None, ca = None, timeout = 30.0))]
    fn new(
        url: Option<String>,
        token: Option<String>,
        ca: Option<PathBuf>,
        timeout: f64,
    ) -> PyResult<Client> {
        let mut config = ClientConfig::from_env(url);
        if token.is_some() {
            config.token = token;
        }
        if ca.is_some() {
            config.tls_ca = ca;
        }
        if !(timeout.is_finite() && timeout > 0.0) {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "timeout: must be a positive number of seconds, got {timeout}"
            )));
        }
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("ftw-client")
            .enable_all()
            .build()
            .map_err(|e| {
                pyo3::exceptions::PyRuntimeError::new_err(format!(
                    "cannot start the client runtime: {e}"
                ))
            })?;
        Ok(Client {
            config,
            timeout: Duration::from_secs_f64(timeout),
            connection: Arc::new(Connection {
                runtime,
                jobs: Mutex::new(None),
            }),
        })
    }

    /// The coordinator's address.
    #[getter]
    fn url(&self) -> String {
        self.config.coordinator.clone()
    }

    /// True when the coordinator's health service reports SERVING.
    fn health(&self, py: Python<'_>) -> PyResult<bool> {
        let config = self.config.clone();
        let timeout = self.timeout;
        let answer = block(py, &self.connection.runtime, async move {
            tokio::time::timeout(timeout, config.healthy()).await
        })?;
        match answer {
            Ok(Ok(serving)) => Ok(serving),
            Ok(Err(e)) => Err(from_client(py, e)),
            Err(_) => Err(farm_error(
                py,
                "DEADLINE_EXCEEDED",
                format!("no health answer within {timeout:?}"),
            )),
        }
    }

    /// Submits a job (path or dict); returns its id.
    fn submit(&self, py: Python<'_>, job: &Bound<'_, PyAny>) -> PyResult<String> {
        let (spec, format) = Client::job_text(py, job)?;
        let job = self.call(py, move |mut c| async move {
            c.submit_job(proto::SubmitJobRequest {
                spec,
                format: format as i32,
            })
            .await
        })?;
        Ok(job.id)
    }

    /// One job's status.
    fn job<'py>(&self, py: Python<'py>, id: String) -> PyResult<Bound<'py, PyDict>> {
        let j = self.call(py, move |mut c| async move {
            c.get_job(proto::GetJobRequest { id }).await
        })?;
        job_dict(py, &j)
    }

    /// Every job, newest first.
    fn jobs<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let list = self.call(py, move |mut c| async move {
            c.list_jobs(proto::ListJobsRequest {}).await
        })?;
        list.jobs.iter().map(|j| job_dict(py, j)).collect()
    }

    /// Cancels a job; returns its status.
    fn cancel<'py>(&self, py: Python<'py>, id: String) -> PyResult<Bound<'py, PyDict>> {
        let j = self.call(py, move |mut c| async move {
            c.cancel_job(proto::CancelJobRequest { id }).await
        })?;
        job_dict(py, &j)
    }

    /// The finished job's files (name -> bytes); also written into `out`.
    #[pyo3(signature = (id, out = None))]
    fn result<'py>(
        &self,
        py: Python<'py>,
        id: String,
        out: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let result = self.call(py, move |mut c| async move {
            c.get_result(proto::GetResultRequest { id }).await
        })?;
        for f in &result.files {
            if f.name.contains('/') || f.name.contains('\\') || f.name.starts_with('.') {
                return Err(farm_error(
                    py,
                    "DATA_LOSS",
                    format!(
                        "the coordinator sent a file with an unsafe name {:?}",
                        f.name
                    ),
                ));
            }
            let digest = ftw_farm::sha256_hex(&f.content);
            if !f.sha256.is_empty() && f.sha256 != digest {
                return Err(farm_error(
                    py,
                    "DATA_LOSS",
                    format!(
                        "{} arrived with SHA-256 {digest}, the coordinator stored {}",
                        f.name, f.sha256
                    ),
                ));
            }
        }
        if let Some(dir) = &out {
            let io = |e: std::io::Error| {
                pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", dir.display()))
            };
            std::fs::create_dir_all(dir).map_err(io)?;
            for f in &result.files {
                std::fs::write(dir.join(&f.name), &f.content).map_err(io)?;
            }
        }
        let d = PyDict::new(py);
        for f in &result.files {
            d.set_item(&f.name, PyBytes::new(py, &f.content))?;
        }
        Ok(d)
    }

    /// The job's events as they come (an iterator).
    fn watch(&self, py: Python<'_>, id: String) -> PyResult<Watch> {
        let jobs = self.service(py)?;
        let timeout = self.timeout;
        let opened = block(py, &self.connection.runtime, async move {
            let mut jobs = jobs;
            tokio::time::timeout(timeout, jobs.watch_job(proto::WatchJobRequest { id })).await
        })?;
        let stream = match opened {
            Ok(Ok(response)) => response.into_inner(),
            Ok(Err(status)) => return Err(from_status(py, &status)),
            Err(_) => {
                return Err(farm_error(
                    py,
                    "DEADLINE_EXCEEDED",
                    format!("WatchJob not answered within {timeout:?}"),
                ))
            }
        };
        Ok(Watch {
            connection: Arc::clone(&self.connection),
            stream: Arc::new(tokio::sync::Mutex::new(Some(stream))),
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Client({:?}, token {})",
            self.config.coordinator,
            if self.config.token.is_some() {
                "set"
            } else {
                "not set"
            }
        )
    }
}

/// The events of one job, as an iterator; it ends after the `finished` event.
#[pyclass(module = "ftw", frozen)]
pub struct Watch {
    connection: Arc<Connection>,
    stream: Arc<tokio::sync::Mutex<Option<tonic::Streaming<proto::JobEvent>>>>,
}

#[pymethods]
impl Watch {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let stream = Arc::clone(&self.stream);
        let next = block(py, &self.connection.runtime, async move {
            let mut guard = stream.lock().await;
            let Some(s) = guard.as_mut() else {
                return Ok(None);
            };
            let message = s.message().await;
            if !matches!(message, Ok(Some(_))) {
                *guard = None;
            }
            message
        })?;
        let event = match next {
            Ok(Some(e)) => e,
            Ok(None) => return Ok(None),
            Err(status) => return Err(from_status(py, &status)),
        };
        let d = PyDict::new(py);
        match event.event {
            Some(proto::job_event::Event::Generation(g)) => {
                d.set_item("type", "generation")?;
                d.set_item("generation", g.generation)?;
                d.set_item("max_generations", g.max_generations)?;
                d.set_item("best", g.best)?;
                d.set_item("mean", g.mean)?;
                d.set_item("run_best", g.run_best)?;
            }
            Some(proto::job_event::Event::Refining(j)) => {
                d.set_item("type", "refining")?;
                d.set_item("job", job_dict(py, &j)?)?;
            }
            Some(proto::job_event::Event::Phase(p)) => {
                d.set_item("type", "phase")?;
                d.set_item("phase", &p.phase)?;
                d.set_item("what", &p.what)?;
            }
            Some(proto::job_event::Event::Finished(j)) => {
                d.set_item("type", "finished")?;
                d.set_item("job", job_dict(py, &j)?)?;
                *self.stream.blocking_lock() = None;
            }
            None => {
                d.set_item("type", "unknown")?;
            }
        }
        Ok(Some(d))
    }
}
