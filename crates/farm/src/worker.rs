//! The worker: stateless. It connects to the coordinator, announces its
//! capacity, evaluates the tasks it is leased (the estimator, rayon inside)
//! and streams the results back, with heartbeats that renew its leases. When
//! the stream breaks it reconnects with exponential backoff (what it was
//! evaluating is re-leased by the coordinator, so nothing is lost). When
//! asked to stop (SIGTERM) it drains: it tells the coordinator, takes nothing
//! new, finishes and returns what it holds, and exits. The stop comes in as a
//! [`Shutdown`] (see `shutdown.rs`), which the session and the reconnect
//! loop both listen to.

use crate::client::{ClientConfig, ClientError};
use crate::convert::{robot_from_proto, settings_from_proto, WireError};
use crate::proto::worker_service_client::WorkerServiceClient;
use crate::proto::{self, coordinator_message::Message as Out, worker_message::Message as In};
use crate::shutdown::{self, Shutdown};
use crate::VERSION;
use std::collections::HashSet;
use std::time::{Duration, Instant};
use thiserror::Error;
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;

/// Why a worker cannot start: its client settings are wrong.
#[derive(Debug, Error)]
pub enum WorkerError {
    /// `--coordinator`, `FTW_TLS_CA` or `FTW_TOKEN` is not usable.
    #[error(transparent)]
    Client(#[from] ClientError),
}

/// Why a session ended or could not start (logged; the worker reconnects).
#[derive(Debug, Error)]
enum SessionError {
    /// No connection.
    #[error(transparent)]
    Client(#[from] ClientError),
    /// The coordinator refused the session or broke it.
    #[error("{}: {}", .0.code(), .0.message())]
    Status(tonic::Status),
    /// The first answer was not a `Welcome`.
    #[error("the coordinator did not welcome this worker")]
    NotWelcomed,
    /// The coordinator ended its stream.
    #[error("the coordinator closed the stream")]
    Closed,
    /// Our own stream to the coordinator is gone.
    #[error("outbound stream closed")]
    OutboundClosed,
    /// The `Hello` could not be queued.
    #[error(transparent)]
    Hello(#[from] mpsc::error::SendError<proto::WorkerMessage>),
}

/// How the worker runs.
#[derive(Debug, Clone)]
pub struct WorkerConfig {
    /// Where the coordinator is.
    pub client: ClientConfig,
    /// Tasks evaluated at once.
    pub capacity: usize,
    /// The name shown in the coordinator's logs.
    pub name: String,
}

/// Why a task has no sizes; its text goes back to the coordinator as the
/// task's estimate error.
#[derive(Debug, Error)]
enum TaskError {
    /// The task is not valid input.
    #[error(transparent)]
    Wire(#[from] WireError),
    /// The estimator refused the robot (or panicked).
    #[error(transparent)]
    Estimate(#[from] ftw_designer::EvalError),
}

/// Evaluates one task exactly as the embedded designer would.
pub(crate) fn evaluate_task(task: &proto::Task) -> proto::task_result::Outcome {
    let robot = task.robot.as_ref().ok_or(WireError::Missing("robot"));
    let settings = task.settings.as_ref().ok_or(WireError::Missing("settings"));
    let outcome = robot
        .and_then(robot_from_proto)
        .map_err(TaskError::from)
        .and_then(|robot| {
            let settings = settings.and_then(settings_from_proto)?;
            Ok(ftw_designer::evaluate_robot(&robot, &settings)?)
        });
    match outcome {
        Ok(r) => proto::task_result::Outcome::Sizes(proto::Sizes {
            s_f: r.s_f,
            s_0max: r.s_0max,
            ratio: r.ratio,
        }),
        Err(e) => proto::task_result::Outcome::EstimateError(e.to_string()),
    }
}

enum SessionEnd {
    /// Drained and done: exit.
    Drained,
    /// The stream ended or broke: reconnect.
    Lost(SessionError),
}

fn message(m: In) -> proto::WorkerMessage {
    proto::WorkerMessage { message: Some(m) }
}

/// Runs the worker until `shutdown` completes and what it holds is done.
pub async fn run(
    config: WorkerConfig,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> Result<(), WorkerError> {
    let drain = shutdown::on(shutdown);
    // Validate the settings once, so a typo fails at start, not in a loop.
    config.client.endpoint()?;
    config.client.interceptor()?;
    let mut backoff = Duration::from_millis(100);
    loop {
        let started = Instant::now();
        match session(&config, drain.clone()).await {
            Ok(SessionEnd::Drained) => {
                tracing::info!("drained; exiting");
                return Ok(());
            }
            Ok(SessionEnd::Lost(why)) | Err(why) => {
                if drain.is_shutdown() {
                    tracing::info!(reason = %why, "stream ended while draining; exiting");
                    return Ok(());
                }
                if started.elapsed() > Duration::from_secs(10) {
                    backoff = Duration::from_millis(100);
                }
                tracing::warn!(reason = %why, retry_in_ms = backoff.as_millis() as u64, "not connected to the coordinator");
                let mut drain = drain.clone();
                tokio::select! {
                    _ = tokio::time::sleep(backoff) => {}
                    _ = drain.recv() => return Ok(()),
                }
                backoff = (backoff * 2).min(Duration::from_secs(5));
            }
        }
    }
}

async fn session(config: &WorkerConfig, mut drain: Shutdown) -> Result<SessionEnd, SessionError> {
    let channel = config.client.channel().await?;
    let interceptor = config.client.interceptor()?;
    let mut client = WorkerServiceClient::with_interceptor(channel, interceptor)
        .max_decoding_message_size(crate::MAX_MESSAGE_BYTES);
    let (out, out_rx) = mpsc::channel::<proto::WorkerMessage>(4096);
    out.send(message(In::Hello(proto::Hello {
        capacity: config.capacity as u32,
        version: VERSION.to_string(),
        name: config.name.clone(),
    })))
    .await?;
    let mut inbound = client
        .session(ReceiverStream::new(out_rx))
        .await
        .map_err(SessionError::Status)?
        .into_inner();
    let heartbeat = match inbound.message().await {
        Ok(Some(proto::CoordinatorMessage {
            message: Some(Out::Welcome(w)),
        })) => Duration::from_millis(w.heartbeat_millis.clamp(100, 60_000) as u64),
        Ok(_) => return Err(SessionError::NotWelcomed),
        Err(s) => return Err(SessionError::Status(s)),
    };
    tracing::info!(coordinator = %config.client.coordinator, capacity = config.capacity, "connected");
    let (done_tx, mut done_rx) = mpsc::unbounded_channel::<proto::TaskResult>();
    let mut held: HashSet<u64> = HashSet::new();
    let mut dropped: HashSet<u64> = HashSet::new();
    let mut tick = tokio::time::interval(heartbeat);
    let mut draining = drain.is_shutdown();
    if draining {
        let _ = out.send(message(In::Draining(proto::Draining {}))).await;
        return Ok(SessionEnd::Drained);
    }
    let end = loop {
        tokio::select! {
            m = inbound.message() => match m {
                Ok(Some(proto::CoordinatorMessage { message: Some(Out::Task(task)) })) => {
                    held.insert(task.task_id);
                    let done = done_tx.clone();
                    tokio::task::spawn_blocking(move || {
                        let t = Instant::now();
                        let outcome = evaluate_task(&task);
                        let _ = done.send(proto::TaskResult {
                            task_id: task.task_id,
                            outcome: Some(outcome),
                            seconds: t.elapsed().as_secs_f64(),
                        });
                    });
                }
                Ok(Some(proto::CoordinatorMessage { message: Some(Out::Cancel(c)) })) => {
                    if held.contains(&c.task_id) {
                        dropped.insert(c.task_id);
                    }
                }
                Ok(Some(_)) => {}
                Ok(None) => return Ok(SessionEnd::Lost(SessionError::Closed)),
                Err(s) => return Ok(SessionEnd::Lost(SessionError::Status(s))),
            },
            Some(result) = done_rx.recv() => {
                held.remove(&result.task_id);
                if !dropped.remove(&result.task_id)
                    && out.send(message(In::Result(result))).await.is_err()
                {
                    return Ok(SessionEnd::Lost(SessionError::OutboundClosed));
                }
                if draining && held.is_empty() {
                    break SessionEnd::Drained;
                }
            }
            _ = tick.tick() => {
                let ids: Vec<u64> = held.iter().copied().collect();
                if out.send(message(In::Heartbeat(proto::Heartbeat { task_ids: ids }))).await.is_err() {
                    return Ok(SessionEnd::Lost(SessionError::OutboundClosed));
                }
            }
            _ = drain.recv(), if !draining => {
                draining = true;
                tracing::info!(holding = held.len(), "draining: finishing what this worker holds");
                let _ = out.send(message(In::Draining(proto::Draining {}))).await;
                if held.is_empty() {
                    break SessionEnd::Drained;
                }
            }
        }
    };
    // Close our side and let the results in flight reach the coordinator:
    // it ends the stream once it has seen ours end.
    drop(out);
    let _ = tokio::time::timeout(Duration::from_secs(10), async {
        while let Ok(Some(_)) = inbound.message().await {}
    })
    .await;
    Ok(end)
}
