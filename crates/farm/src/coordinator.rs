//! The coordinator: the `JobService` for clients, the `WorkerService` for
//! workers, gRPC health and reflection, Prometheus metrics, the lease clock.

use crate::auth::TokenCheck;
use crate::dispatch::Dispatcher;
use crate::job::{
    format_name, history_events, job_to_proto, parse_job, spawn_job, JobContext, JobHandle,
};
use crate::proto;
use crate::proto::job_service_server::{JobService, JobServiceServer};
use crate::proto::worker_service_server::WorkerServiceServer;
use crate::store::{JobState, Store};
use crate::worker_stream::Workers;
use crate::{MAX_MESSAGE_BYTES, MAX_SPEC_BYTES};
use ftw_spec::Format;
use std::collections::HashMap;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::pin::Pin;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio_stream::wrappers::TcpListenerStream;
use tokio_stream::Stream;
use tonic::{Request, Response, Status};

/// How the coordinator runs.
#[derive(Debug, Clone)]
pub struct CoordinatorConfig {
    /// The data directory (the SQLite store).
    pub data: PathBuf,
    /// Where to serve Prometheus metrics over HTTP (`/metrics`), if anywhere.
    pub metrics: Option<SocketAddr>,
    /// The shared token, if any.
    pub token: Option<String>,
    /// TLS certificate and key (PEM), if any.
    pub tls: Option<(PathBuf, PathBuf)>,
    /// A lease not renewed for this long is taken back.
    pub lease: Duration,
    /// How often workers are asked to send heartbeats.
    pub heartbeat: Duration,
}

impl CoordinatorConfig {
    /// Defaults: lease 15 s, heartbeat 2 s, no metrics, token or TLS.
    pub fn new(data: PathBuf) -> CoordinatorConfig {
        CoordinatorConfig {
            data,
            metrics: None,
            token: None,
            tls: None,
            lease: Duration::from_secs(15),
            heartbeat: Duration::from_secs(2),
        }
    }
}

/// The services' shared state.
pub struct Coordinator {
    pub(crate) ctx: Arc<JobContext>,
    jobs: Mutex<HashMap<String, Arc<JobHandle>>>,
    pub(crate) heartbeat: Duration,
}

fn internal(e: impl std::fmt::Display) -> Status {
    Status::internal(e.to_string())
}

fn spec_format(format: i32, text: &str) -> Format {
    match proto::SpecFormat::try_from(format) {
        Ok(proto::SpecFormat::Json) => Format::Json,
        Ok(proto::SpecFormat::Toml) => Format::Toml,
        _ => Format::detect(std::path::Path::new(""), text),
    }
}

fn check_spec_size(spec: &str) -> Result<(), Status> {
    if spec.len() > MAX_SPEC_BYTES {
        return Err(Status::invalid_argument(format!(
            "spec: at most {MAX_SPEC_BYTES} bytes, got {}",
            spec.len()
        )));
    }
    if spec.trim().is_empty() {
        return Err(Status::invalid_argument("spec: empty"));
    }
    Ok(())
}

impl Coordinator {
    /// Opens the store, resumes every unfinished job, and returns the state
    /// the services share.
    pub fn start(config: &CoordinatorConfig) -> anyhow::Result<Arc<Coordinator>> {
        let store = Arc::new(Store::open(&config.data)?);
        let dispatcher = Arc::new(Dispatcher::new(config.lease));
        let ctx = Arc::new(JobContext { store, dispatcher });
        let resumed = crate::job::resume_unfinished(&ctx)?;
        if !resumed.is_empty() {
            tracing::info!(jobs = resumed.len(), "resumed unfinished jobs");
        }
        Ok(Arc::new(Coordinator {
            ctx,
            jobs: Mutex::new(resumed.into_iter().collect()),
            heartbeat: config.heartbeat,
        }))
    }

    /// The dispatcher (for metrics and benchmarks).
    pub fn dispatcher(&self) -> &Arc<Dispatcher> {
        &self.ctx.dispatcher
    }

    /// The store.
    pub fn store(&self) -> &Arc<Store> {
        &self.ctx.store
    }

    fn handle(&self, id: &str) -> Option<Arc<JobHandle>> {
        self.jobs
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(id)
            .cloned()
    }

    fn row(&self, id: &str) -> Result<crate::store::JobRow, Status> {
        self.ctx
            .store
            .job(id)
            .map_err(internal)?
            .ok_or_else(|| Status::not_found(format!("id: no job {id:?}")))
    }
}

/// The `JobService` over a shared [`Coordinator`].
#[derive(Clone)]
pub struct Jobs(pub Arc<Coordinator>);

type EventStream = Pin<Box<dyn Stream<Item = Result<proto::JobEvent, Status>> + Send>>;

#[tonic::async_trait]
impl JobService for Jobs {
    async fn submit_job(
        &self,
        request: Request<proto::SubmitJobRequest>,
    ) -> Result<Response<proto::Job>, Status> {
        let r = request.into_inner();
        check_spec_size(&r.spec)?;
        let format = spec_format(r.format, &r.spec);
        let job = parse_job(&r.spec, format).map_err(Status::invalid_argument)?;
        let c = &self.0;
        let row = c
            .ctx
            .store
            .insert_job(
                job.name.as_deref().unwrap_or(""),
                &r.spec,
                format_name(format),
                job.seed,
                job.ga.max_generations as u64,
            )
            .map_err(internal)?;
        let handle = Arc::new(JobHandle::new());
        c.jobs
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .insert(row.id.clone(), handle.clone());
        tracing::info!(job = %row.id, name = %row.name, seed = row.seed, "job submitted");
        let reply = job_to_proto(&c.ctx.store, &row);
        spawn_job(c.ctx.clone(), handle, row);
        Ok(Response::new(reply))
    }

    async fn get_job(
        &self,
        request: Request<proto::GetJobRequest>,
    ) -> Result<Response<proto::Job>, Status> {
        let row = self.0.row(&request.into_inner().id)?;
        Ok(Response::new(job_to_proto(&self.0.ctx.store, &row)))
    }

    async fn list_jobs(
        &self,
        _request: Request<proto::ListJobsRequest>,
    ) -> Result<Response<proto::ListJobsResponse>, Status> {
        let store = &self.0.ctx.store;
        let jobs = store
            .jobs()
            .map_err(internal)?
            .iter()
            .map(|r| job_to_proto(store, r))
            .collect();
        Ok(Response::new(proto::ListJobsResponse { jobs }))
    }

    type WatchJobStream = EventStream;

    async fn watch_job(
        &self,
        request: Request<proto::WatchJobRequest>,
    ) -> Result<Response<EventStream>, Status> {
        let id = request.into_inner().id;
        let c = self.0.clone();
        // Subscribe before reading the history, so no event falls between.
        let live = c.handle(&id).map(|h| h.events.subscribe());
        let row = c.row(&id)?;
        let history = history_events(&c.ctx.store, &row);
        let last = history.last().and_then(|e| match &e.event {
            Some(proto::job_event::Event::Generation(g)) => Some(g.generation),
            _ => None,
        });
        let (tx, rx) = tokio::sync::mpsc::channel(256);
        tokio::spawn(async move {
            for e in history {
                if tx.send(Ok(e)).await.is_err() {
                    return;
                }
            }
            let finished = |c: &Coordinator| -> Option<proto::JobEvent> {
                let row = c.ctx.store.job(&id).ok().flatten()?;
                row.state.is_final().then(|| proto::JobEvent {
                    event: Some(proto::job_event::Event::Finished(job_to_proto(
                        &c.ctx.store,
                        &row,
                    ))),
                })
            };
            if let Some(done) = finished(&c) {
                let _ = tx.send(Ok(done)).await;
                return;
            }
            let Some(mut live) = live else {
                return;
            };
            loop {
                match live.recv().await {
                    Ok(e) => {
                        let fin = matches!(e.event, Some(proto::job_event::Event::Finished(_)));
                        if let Some(proto::job_event::Event::Generation(g)) = &e.event {
                            if last.is_some_and(|l| g.generation <= l) {
                                continue;
                            }
                        }
                        if tx.send(Ok(e)).await.is_err() || fin {
                            return;
                        }
                    }
                    Err(tokio::sync::broadcast::error::RecvError::Lagged(_)) => continue,
                    Err(tokio::sync::broadcast::error::RecvError::Closed) => {
                        if let Some(done) = finished(&c) {
                            let _ = tx.send(Ok(done)).await;
                        }
                        return;
                    }
                }
            }
        });
        Ok(Response::new(Box::pin(
            tokio_stream::wrappers::ReceiverStream::new(rx),
        )))
    }

    async fn cancel_job(
        &self,
        request: Request<proto::CancelJobRequest>,
    ) -> Result<Response<proto::Job>, Status> {
        let id = request.into_inner().id;
        let c = &self.0;
        let row = c.row(&id)?;
        if row.state.is_final() {
            return Err(Status::failed_precondition(format!(
                "id: job {id} already ended ({:?})",
                row.state
            )));
        }
        if let Some(h) = c.handle(&id) {
            h.cancel.store(true, std::sync::atomic::Ordering::SeqCst);
        }
        let withdrawn = c.ctx.dispatcher.cancel_job(&id);
        c.ctx
            .store
            .set_state(&id, JobState::Cancelled, "")
            .map_err(internal)?;
        tracing::info!(job = %id, withdrawn, "job cancelled");
        let row = c.row(&id)?;
        Ok(Response::new(job_to_proto(&c.ctx.store, &row)))
    }

    async fn get_result(
        &self,
        request: Request<proto::GetResultRequest>,
    ) -> Result<Response<proto::JobResult>, Status> {
        let id = request.into_inner().id;
        let c = &self.0;
        let row = c.row(&id)?;
        if row.state != JobState::Succeeded {
            return Err(Status::failed_precondition(format!(
                "id: job {id} has no result ({:?})",
                row.state
            )));
        }
        let files = c
            .ctx
            .store
            .results(&id)
            .map_err(internal)?
            .into_iter()
            .map(|(name, content)| proto::ResultFile { name, content })
            .collect();
        Ok(Response::new(proto::JobResult {
            job: Some(job_to_proto(&c.ctx.store, &row)),
            files,
        }))
    }

    async fn evaluate(
        &self,
        request: Request<proto::EvaluateRequest>,
    ) -> Result<Response<proto::EvaluateResponse>, Status> {
        let r = request.into_inner();
        check_spec_size(&r.spec)?;
        let format = spec_format(r.format, &r.spec);
        let spec = ftw_spec::parse_spec(&r.spec, format)
            .map_err(|e| Status::invalid_argument(e.to_string()))?;
        let dispatcher = self.0.ctx.dispatcher.clone();
        let robot = spec.robot.clone();
        let settings = spec.settings;
        let deadline = Instant::now() + Duration::from_secs(600);
        let answer = tokio::task::spawn_blocking(move || {
            static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
            let id = format!(
                "evaluate-{}",
                NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
            );
            crate::job::evaluate_on_farm(
                &dispatcher,
                &id,
                0,
                &settings,
                vec![(0, crate::convert::robot_to_proto(&robot))],
                &|| Instant::now() > deadline,
                &mut |_, _| {},
            )
        })
        .await
        .map_err(internal)?;
        match answer.and_then(|mut a| a.remove(&0)) {
            Some(Ok(s)) => Ok(Response::new(proto::EvaluateResponse {
                s_f: s.s_f,
                s_0max: s.s_0max,
                ratio: s.ratio,
                units: spec.robot.task().size_units().to_string(),
                grid: settings.grid,
                orientations: settings.orientations as u64,
            })),
            Some(Err(e)) => Err(Status::invalid_argument(e.to_string())),
            None => Err(Status::deadline_exceeded(
                "no worker answered within 600 s (are workers connected?)",
            )),
        }
    }
}

/// Keeps leases honest and the gauges fresh.
async fn housekeeping(c: Arc<Coordinator>) {
    let mut tick = tokio::time::interval(Duration::from_millis(250));
    let mut last = (Instant::now(), 0u64);
    let mut since_jobs = Duration::ZERO;
    loop {
        tick.tick().await;
        c.ctx.dispatcher.expire(Instant::now());
        let s = c.ctx.dispatcher.stats();
        metrics::gauge!("ftw_tasks_queued").set(s.queued as f64);
        metrics::gauge!("ftw_tasks_in_flight").set(s.in_flight as f64);
        metrics::gauge!("ftw_workers").set(s.workers as f64);
        metrics::gauge!("ftw_tasks_reissued").set(s.reissued as f64);
        let now = Instant::now();
        let dt = now.duration_since(last.0).as_secs_f64();
        if dt >= 2.0 {
            metrics::gauge!("ftw_evaluations_per_second").set((s.completed - last.1) as f64 / dt);
            last = (now, s.completed);
        }
        since_jobs += Duration::from_millis(250);
        if since_jobs >= Duration::from_secs(2) {
            since_jobs = Duration::ZERO;
            if let Ok(rows) = c.ctx.store.jobs() {
                for (state, label) in [
                    (JobState::Queued, "queued"),
                    (JobState::Running, "running"),
                    (JobState::Succeeded, "succeeded"),
                    (JobState::Failed, "failed"),
                    (JobState::Cancelled, "cancelled"),
                ] {
                    let n = rows.iter().filter(|r| r.state == state).count();
                    metrics::gauge!("ftw_jobs", "state" => label).set(n as f64);
                }
            }
        }
    }
}

/// Starts the coordinator (store, resumed jobs) and serves it on `listener`
/// until `shutdown` completes.
pub async fn serve(
    config: CoordinatorConfig,
    listener: tokio::net::TcpListener,
    shutdown: impl std::future::Future<Output = ()> + Send,
) -> anyhow::Result<()> {
    let coordinator = Coordinator::start(&config)?;
    serve_started(coordinator, config, listener, shutdown).await
}

/// Serves an already started coordinator (see [`Coordinator::start`]) on
/// `listener` until `shutdown` completes.
pub async fn serve_started(
    coordinator: Arc<Coordinator>,
    config: CoordinatorConfig,
    listener: tokio::net::TcpListener,
    shutdown: impl std::future::Future<Output = ()> + Send,
) -> anyhow::Result<()> {
    if let Some(addr) = config.metrics {
        metrics_exporter_prometheus::PrometheusBuilder::new()
            .with_http_listener(addr)
            .install()
            .map_err(|e| anyhow::anyhow!("--metrics {addr}: {e}"))?;
        tracing::info!(%addr, "metrics on http://{addr}/metrics");
    }
    tokio::spawn(housekeeping(coordinator.clone()));

    let (health, health_service) = tonic_health::server::health_reporter();
    health.set_serving::<JobServiceServer<Jobs>>().await;
    health.set_serving::<WorkerServiceServer<Workers>>().await;
    let reflection = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(proto::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1()?;
    let check = TokenCheck::new(config.token.clone());
    let jobs = JobServiceServer::new(Jobs(coordinator.clone()))
        .max_decoding_message_size(MAX_MESSAGE_BYTES);
    let workers = WorkerServiceServer::new(Workers(coordinator.clone()))
        .max_decoding_message_size(MAX_MESSAGE_BYTES);

    let mut builder = tonic::transport::Server::builder()
        .http2_keepalive_interval(Some(Duration::from_secs(10)))
        .http2_keepalive_timeout(Some(Duration::from_secs(20)));
    if let Some((cert, key)) = &config.tls {
        let cert_pem = std::fs::read(cert)
            .map_err(|e| anyhow::anyhow!("FTW_TLS_CERT: {}: {e}", cert.display()))?;
        let key_pem = std::fs::read(key)
            .map_err(|e| anyhow::anyhow!("FTW_TLS_KEY: {}: {e}", key.display()))?;
        let identity = tonic::transport::Identity::from_pem(cert_pem, key_pem);
        builder = builder
            .tls_config(tonic::transport::ServerTlsConfig::new().identity(identity))
            .map_err(|e| anyhow::anyhow!("TLS: {e}"))?;
    }
    let addr = listener.local_addr()?;
    tracing::info!(
        %addr,
        token = check.is_enabled(),
        tls = config.tls.is_some(),
        data = %config.data.display(),
        "coordinator serving"
    );
    // On shutdown, end the workers' streams (they would hold the graceful
    // shutdown open forever) and give the other calls a few seconds.
    let stopping = Arc::new(tokio::sync::Notify::new());
    let signal = {
        let stopping = stopping.clone();
        let dispatcher = coordinator.ctx.dispatcher.clone();
        async move {
            shutdown.await;
            tracing::info!("shutting down");
            dispatcher.disconnect_all();
            stopping.notify_one();
        }
    };
    let server = builder
        .add_service(health_service)
        .add_service(tonic::service::interceptor::InterceptedService::new(
            reflection,
            check.clone(),
        ))
        .add_service(tonic::service::interceptor::InterceptedService::new(
            jobs,
            check.clone(),
        ))
        .add_service(tonic::service::interceptor::InterceptedService::new(
            workers, check,
        ))
        .serve_with_incoming_shutdown(TcpListenerStream::new(listener), signal);
    tokio::select! {
        r = server => r?,
        _ = async {
            stopping.notified().await;
            tokio::time::sleep(Duration::from_secs(5)).await;
        } => tracing::warn!("calls still open after 5 s; stopping anyway"),
    }
    Ok(())
}
