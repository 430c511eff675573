//! The coordinator's server: one gRPC listener for the `JobService`
//! (clients, `job_service.rs`), the `WorkerService` (one session per
//! worker, `worker_service.rs`), gRPC health and reflection, behind the
//! token check; Prometheus metrics; the housekeeping task; and the
//! shutdown (`shutdown.rs`).
//!
//! [`serve_started`] is the whole life of a started coordinator: it starts
//! the metrics and dashboard threads and spawns housekeeping, serves until
//! the caller's shutdown future completes, then ends the worker sessions,
//! fires the one shutdown trigger every task and thread listens to, and
//! waits at most 5 s for the calls still open.

use crate::auth::TokenCheck;
use crate::config::CoordinatorConfig;
use crate::housekeeping::housekeeping;
use crate::job_service::Jobs;
use crate::proto;
use crate::proto::job_service_server::JobServiceServer;
use crate::proto::worker_service_server::WorkerServiceServer;
use crate::protocol::MAX_MESSAGE_BYTES;
use crate::shutdown;
use crate::state::Coordinator;
use crate::store::StoreError;
use crate::worker_service::Workers;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;
use thiserror::Error;

/// Why the coordinator cannot start or stopped serving.
///
/// The variants that carry another error print it in their message and do
/// not report it as their source, so a chain printed with `{:#}` names it
/// once; the others are the underlying error itself.
#[derive(Debug, Error)]
pub enum ServeError {
    /// The store cannot be opened, or the unfinished jobs not read.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The metrics listener cannot be installed.
    #[error("--metrics {addr}: {error}")]
    Metrics {
        /// The address asked for.
        addr: SocketAddr,
        /// Why.
        error: String,
    },
    /// The dashboard listener cannot be bound.
    #[error("--http {addr}: {error}")]
    Http {
        /// The address asked for.
        addr: SocketAddr,
        /// Why.
        error: String,
    },
    /// The reflection service cannot be built.
    #[error(transparent)]
    Reflection(#[from] tonic_reflection::server::Error),
    /// A TLS file cannot be read.
    #[error("{setting}: {}: {error}", .path.display())]
    ReadTls {
        /// `FTW_TLS_CERT` or `FTW_TLS_KEY`.
        setting: &'static str,
        /// The file.
        path: PathBuf,
        /// What the system said.
        error: std::io::Error,
    },
    /// The TLS identity is refused.
    #[error("TLS: {0}")]
    Tls(tonic::transport::Error),
    /// The listener's address cannot be read.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The server failed.
    #[error(transparent)]
    Transport(#[from] tonic::transport::Error),
    /// The tokens do not separate clients from workers.
    #[error("{0}")]
    Tokens(&'static str),
    /// A token is shorter than [`MIN_TOKEN_CHARS`].
    #[error("{setting}: at least {MIN_TOKEN_CHARS} characters, got {chars} (a short token is guessed; `openssl rand -hex 16` makes one)")]
    TokenLength {
        /// `FTW_TOKEN` or `FTW_WORKER_TOKEN`.
        setting: &'static str,
        /// Its length.
        chars: usize,
    },
}

/// Checks that clients and workers have separate credentials: with a client
/// token, a worker token is required and must differ.
pub fn check_tokens(config: &CoordinatorConfig) -> Result<(), ServeError> {
    fn set(t: &Option<String>) -> Option<&str> {
        t.as_deref().filter(|t| !t.is_empty())
    }
    if let Some(c) = set(&config.token) {
        if config.worker_credentials.iter().any(|(_, t)| t == c) {
            return Err(ServeError::Tokens(
                "FTW_WORKER_CREDENTIALS: a worker's token must differ from FTW_TOKEN",
            ));
        }
    }
    if let Some(w) = set(&config.worker_token) {
        if config.worker_credentials.iter().any(|(_, t)| t == w) {
            return Err(ServeError::Tokens(
                "FTW_WORKER_CREDENTIALS: a worker's own token must differ from FTW_WORKER_TOKEN",
            ));
        }
    }
    match (set(&config.token), set(&config.worker_token)) {
        (Some(_), None) if !config.worker_credentials.is_empty() => Ok(()),
        (Some(_), None) => Err(ServeError::Tokens(
            "FTW_WORKER_TOKEN: required when FTW_TOKEN is set: workers get a token of their own \
             (a client token cannot open a worker session, a worker token cannot submit)",
        )),
        (Some(c), Some(w)) if c == w => Err(ServeError::Tokens(
            "FTW_WORKER_TOKEN: must differ from FTW_TOKEN (clients and workers are told apart by it)",
        )),
        (c, w) => {
            for (setting, token) in [("FTW_TOKEN", c), ("FTW_WORKER_TOKEN", w)] {
                if let Some(n) = token.map(|t| t.chars().count()) {
                    if n < MIN_TOKEN_CHARS {
                        return Err(ServeError::TokenLength { setting, chars: n });
                    }
                }
            }
            Ok(())
        }
    }
}

/// The shortest token a coordinator takes: one guessed from the dashboard's
/// login or a gRPC call must not be short.
pub const MIN_TOKEN_CHARS: usize = 16;

/// Starts the coordinator (store, resumed jobs) and serves it on `listener`
/// until `shutdown` completes.
pub async fn serve(
    config: CoordinatorConfig,
    listener: tokio::net::TcpListener,
    shutdown: impl std::future::Future<Output = ()> + Send,
) -> Result<(), ServeError> {
    check_tokens(&config)?;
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
) -> Result<(), ServeError> {
    let (trigger, stopping) = shutdown::channel();
    // Where everything listens, for the one line logged at the start.
    let mut listening = Vec::new();
    if let Some(addr) = config.metrics {
        let bound = crate::metrics_http::serve_metrics(addr, stopping.clone())
            .map_err(|error| ServeError::Metrics { addr, error })?;
        listening.push(format!("metrics http://{bound}/metrics"));
    }
    if let Some(addr) = config.http {
        let bound = crate::dashboard::serve_dashboard(
            addr,
            coordinator.clone(),
            config.token.clone(),
            stopping.clone(),
        )
        .map_err(|error| ServeError::Http { addr, error })?;
        listening.push(format!("dashboard http://{bound}/"));
    }
    tokio::spawn(housekeeping(coordinator.clone(), stopping.clone()));

    let (health, health_service) = tonic_health::server::health_reporter();
    health.set_serving::<JobServiceServer<Jobs>>().await;
    health.set_serving::<WorkerServiceServer<Workers>>().await;
    // Reflection in both versions: v1, and v1alpha that the stock clients
    // (Python's grpcio-reflection, older grpcurl) still speak.
    let reflection_builder = || {
        tonic_reflection::server::Builder::configure()
            .register_encoded_file_descriptor_set(proto::FILE_DESCRIPTOR_SET)
            .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
    };
    let reflection = reflection_builder().build_v1()?;
    let reflection_v1alpha = reflection_builder().build_v1alpha()?;
    let check = TokenCheck::new(config.token.clone(), "FTW_TOKEN");
    let worker_check = TokenCheck::new(config.worker_token.clone(), "FTW_WORKER_TOKEN")
        .with_credentials(&config.worker_credentials);
    let jobs = JobServiceServer::new(Jobs(coordinator.clone()))
        .max_decoding_message_size(MAX_MESSAGE_BYTES);
    let workers = WorkerServiceServer::new(Workers {
        state: coordinator.clone(),
        shutdown: stopping.clone(),
    })
    .max_decoding_message_size(MAX_MESSAGE_BYTES);

    // What one peer's connection may hold: 1,024 calls at once (the
    // Evaluate bound is 256 waiting calls in all), 64 KiB of headers, and a
    // connection whose peer stops answering pings (HTTP/2 and TCP) is closed.
    let mut builder = tonic::transport::Server::builder()
        .http2_keepalive_interval(Some(Duration::from_secs(10)))
        .http2_keepalive_timeout(Some(Duration::from_secs(20)))
        .max_concurrent_streams(Some(1024))
        .http2_max_header_list_size(Some(64 << 10))
        .tcp_keepalive(Some(Duration::from_secs(60)));
    if let Some((cert, key)) = &config.tls {
        let cert_pem = std::fs::read(cert).map_err(|error| ServeError::ReadTls {
            setting: "FTW_TLS_CERT",
            path: cert.clone(),
            error,
        })?;
        let key_pem = std::fs::read(key).map_err(|error| ServeError::ReadTls {
            setting: "FTW_TLS_KEY",
            path: key.clone(),
            error,
        })?;
        let identity = tonic::transport::Identity::from_pem(cert_pem, key_pem);
        builder = builder
            .tls_config(tonic::transport::ServerTlsConfig::new().identity(identity))
            .map_err(ServeError::Tls)?;
    }
    let addr = listener.local_addr()?;
    let scheme = if config.tls.is_some() {
        "https"
    } else {
        "http"
    };
    listening.insert(0, format!("gRPC {scheme}://{addr}"));
    tracing::info!(
        target: crate::protocol::SERVICE_LOG,
        token = check.is_enabled(),
        worker_token = worker_check.is_enabled(),
        worker_credentials = config.worker_credentials.len(),
        storage = ?config.storage,
        "coordinator listening: {}",
        listening.join(", ")
    );
    // On shutdown, end the workers' streams (they would hold the graceful
    // shutdown open forever), tell every task, and give the other calls a
    // few seconds.
    let signal = {
        let dispatcher = coordinator.dispatcher().clone();
        async move {
            shutdown.await;
            tracing::info!("shutting down");
            dispatcher.disconnect_all();
            trigger.fire();
        }
    };
    let server = builder
        .layer(crate::status_map::TooLargeIsResourceExhausted)
        .add_service(health_service)
        .add_service(tonic::service::interceptor::InterceptedService::new(
            reflection,
            check.clone(),
        ))
        .add_service(tonic::service::interceptor::InterceptedService::new(
            reflection_v1alpha,
            check.clone(),
        ))
        .add_service(tonic::service::interceptor::InterceptedService::new(
            jobs,
            check.clone(),
        ))
        .add_service(tonic::service::interceptor::InterceptedService::new(
            workers,
            worker_check,
        ))
        .serve_with_incoming_shutdown(
            crate::grpc_incoming::incoming(listener, config.tls.is_some()),
            signal,
        );
    let mut grace = stopping;
    tokio::select! {
        r = server => r?,
        _ = async {
            grace.recv().await;
            tokio::time::sleep(Duration::from_secs(5)).await;
        } => tracing::warn!("calls still open after 5 s; stopping anyway"),
    }
    // The job threads are not joined, on purpose: a job waits on its
    // workers, who are gone, and would never finish. Ending the process
    // under them is safe because everything a job has done is already
    // stored: each finished generation and each result is one store write
    // (one SQLite transaction) before the job goes on, so the worst a stop
    // can lose is work in progress, exactly as after a SIGKILL, and the next
    // start resumes every unfinished job from its last stored generation.
    // (The memory store keeps nothing past the process, by its nature.)
    Ok(())
}
