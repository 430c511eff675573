//! `ftw.Client`: the farm's typed client (ftw-farm's `FarmClient`: token,
//! TLS, the checks of fetched files) behind blocking Python calls that
//! release the GIL and honour Ctrl-C.

use crate::design::job_text;
use crate::errors::{farm_error, from_client};
use crate::interrupt::SIGNAL_POLL;
use ftw_farm::{ClientConfig, ClientError, FarmClient, JobEvent, JobStatus};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use std::future::Future;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// A job as a dict.
fn job_dict<'py>(py: Python<'py>, j: &JobStatus) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("id", &j.id)?;
    d.set_item("name", &j.name)?;
    d.set_item("state", j.state_name())?;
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
    client: Mutex<Option<FarmClient>>,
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
    /// The typed client, connected on first use.
    fn client(&self, py: Python<'_>) -> PyResult<FarmClient> {
        if let Some(c) = self
            .connection
            .client
            .lock()
            .expect("not poisoned")
            .as_ref()
        {
            return Ok(c.clone());
        }
        let config = self.config.clone();
        let client = block(py, &self.connection.runtime, FarmClient::connect(config))?
            .map_err(|e| from_client(py, e))?;
        *self.connection.client.lock().expect("not poisoned") = Some(client.clone());
        Ok(client)
    }

    /// One call with the client's deadline: `f` gets the connected client.
    fn call<T, F, Fut>(&self, py: Python<'_>, f: F) -> PyResult<T>
    where
        T: Send + 'static,
        F: FnOnce(FarmClient) -> Fut,
        Fut: Future<Output = Result<T, ClientError>> + Send + 'static,
    {
        let future = f(self.client(py)?);
        let timeout = self.timeout;
        let answer = block(py, &self.connection.runtime, async move {
            tokio::time::timeout(timeout, future).await
        })?;
        match answer {
            Ok(Ok(value)) => Ok(value),
            Ok(Err(e)) => Err(from_client(py, e)),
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
                client: Mutex::new(None),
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
        let (spec, format) = job_text(py, job)?;
        let job = self.call(py, move |c| async move { c.submit(&spec, format).await })?;
        Ok(job.id)
    }

    /// One job's status.
    fn job<'py>(&self, py: Python<'py>, id: String) -> PyResult<Bound<'py, PyDict>> {
        let j = self.call(py, move |c| async move { c.job(&id).await })?;
        job_dict(py, &j)
    }

    /// Every job, newest first.
    fn jobs<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let list = self.call(py, move |c| async move { c.jobs().await })?;
        list.iter().map(|j| job_dict(py, j)).collect()
    }

    /// Cancels a job; returns its status.
    fn cancel<'py>(&self, py: Python<'py>, id: String) -> PyResult<Bound<'py, PyDict>> {
        let j = self.call(py, move |c| async move { c.cancel(&id).await })?;
        job_dict(py, &j)
    }

    /// The finished job's files (name -> bytes), each checked; also
    /// written into `out`.
    #[pyo3(signature = (id, out = None))]
    fn result<'py>(
        &self,
        py: Python<'py>,
        id: String,
        out: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let result = self.call(py, move |c| async move { c.fetch_result(&id).await })?;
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
        let events = self.call(py, move |c| async move { c.watch(&id).await })?;
        Ok(Watch {
            connection: Arc::clone(&self.connection),
            events: Arc::new(tokio::sync::Mutex::new(Some(events))),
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
    events: Arc<tokio::sync::Mutex<Option<ftw_farm::Watch>>>,
}

#[pymethods]
impl Watch {
    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let events = Arc::clone(&self.events);
        let next = block(py, &self.connection.runtime, async move {
            let mut guard = events.lock().await;
            let Some(w) = guard.as_mut() else {
                return Ok(None);
            };
            let next = w.next().await;
            if !matches!(next, Ok(Some(_))) {
                *guard = None;
            }
            next
        })?;
        let event = match next {
            Ok(Some(e)) => e,
            Ok(None) => return Ok(None),
            Err(e) => return Err(from_client(py, e)),
        };
        let d = PyDict::new(py);
        match event {
            JobEvent::Generation {
                generation,
                max_generations,
                best,
                mean,
                run_best,
                time_left,
            } => {
                d.set_item("type", "generation")?;
                d.set_item("eta_seconds", time_left.map(|e| (e.at_least, e.at_most)))?;
                // Counted from 1, as the embedded design's events.
                d.set_item("generation", generation + 1)?;
                d.set_item("max_generations", max_generations)?;
                d.set_item("best", best)?;
                d.set_item("mean", mean)?;
                d.set_item("run_best", run_best)?;
            }
            JobEvent::Refining(j) => {
                d.set_item("type", "refining")?;
                d.set_item("job", job_dict(py, &j)?)?;
            }
            JobEvent::Phase {
                phase,
                what,
                time_left,
                ..
            } => {
                d.set_item("type", "phase")?;
                d.set_item("eta_seconds", time_left.map(|e| (e.at_least, e.at_most)))?;
                d.set_item("phase", phase)?;
                d.set_item("what", what)?;
            }
            JobEvent::Finished(j) => {
                d.set_item("type", "finished")?;
                d.set_item("job", job_dict(py, &j)?)?;
                *self.events.blocking_lock() = None;
            }
            JobEvent::Unknown => {
                d.set_item("type", "unknown")?;
            }
        }
        Ok(Some(d))
    }
}
