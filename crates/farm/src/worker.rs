//! The worker: stateless. It connects to the coordinator, announces its
//! capacity, evaluates the tasks it is leased (the estimator, rayon inside)
//! and streams the results back, with heartbeats that renew its leases. When
//! the stream breaks it reconnects with exponential backoff (what it was
//! evaluating is re-leased by the coordinator, so nothing is lost). When
//! asked to stop (SIGTERM) it drains: it tells the coordinator, takes nothing
//! new, finishes and returns what it holds, and exits.

use crate::client::ClientConfig;
use crate::convert::{robot_from_proto, settings_from_proto};
use crate::proto::worker_service_client::WorkerServiceClient;
use crate::proto::{self, coordinator_message::Message as Out, worker_message::Message as In};
use crate::VERSION;
use std::collections::HashSet;
use std::time::{Duration, Instant};
use tokio::sync::{mpsc, watch};
use tokio_stream::wrappers::ReceiverStream;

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

/// Evaluates one task exactly as the embedded designer would.
pub fn evaluate_task(task: &proto::Task) -> proto::task_result::Outcome {
    let robot = task.robot.as_ref().ok_or("task.robot: missing".to_string());
    let settings = task
        .settings
        .as_ref()
        .ok_or("task.settings: missing".to_string());
    let outcome = robot.and_then(robot_from_proto).and_then(|robot| {
        let settings = settings.and_then(settings_from_proto)?;
        ftw_designer::evaluate_robot(&robot, &settings).map_err(|e| e.to_string())
    });
    match outcome {
        Ok(r) => proto::task_result::Outcome::Sizes(proto::Sizes {
            s_f: r.s_f,
            s_0max: r.s_0max,
            ratio: r.ratio,
        }),
        Err(e) => proto::task_result::Outcome::EstimateError(e),
    }
}

enum SessionEnd {
    /// Drained and done: exit.
    Drained,
    /// The stream ended or broke: reconnect.
    Lost(String),
}

fn message(m: In) -> proto::WorkerMessage {
    proto::WorkerMessage { message: Some(m) }
}

/// Runs the worker until `shutdown` completes and what it holds is done.
pub async fn run(
    config: WorkerConfig,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> anyhow::Result<()> {
    let (drain_tx, drain_rx) = watch::channel(false);
    tokio::spawn(async move {
        shutdown.await;
        let _ = drain_tx.send(true);
    });
    // Validate the settings once, so a typo fails at start, not in a loop.
    config.client.endpoint()?;
    config.client.interceptor()?;
    let mut backoff = Duration::from_millis(100);
    loop {
        let started = Instant::now();
        match session(&config, drain_rx.clone()).await {
            Ok(SessionEnd::Drained) => {
                tracing::info!("drained; exiting");
                return Ok(());
            }
            Ok(SessionEnd::Lost(why)) | Err(why) => {
                if *drain_rx.borrow() {
                    tracing::info!(reason = %why, "stream ended while draining; exiting");
                    return Ok(());
                }
                if started.elapsed() > Duration::from_secs(10) {
                    backoff = Duration::from_millis(100);
                }
                tracing::warn!(reason = %why, retry_in_ms = backoff.as_millis() as u64, "not connected to the coordinator");
                let mut drain = drain_rx.clone();
                tokio::select! {
                    _ = tokio::time::sleep(backoff) => {}
                    _ = drain.wait_for(|d| *d) => return Ok(()),
                }
                backoff = (backoff * 2).min(Duration::from_secs(5));
            }
        }
    }
}

async fn session(
    config: &WorkerConfig,
    mut drain: watch::Receiver<bool>,
) -> Result<SessionEnd, String> {
    let channel = config.client.channel().await.map_err(|e| e.to_string())?;
    let interceptor = config.client.interceptor().map_err(|e| e.to_string())?;
    let mut client = WorkerServiceClient::with_interceptor(channel, interceptor)
        .max_decoding_message_size(crate::MAX_MESSAGE_BYTES);
    let (out, out_rx) = mpsc::channel::<proto::WorkerMessage>(4096);
    out.send(message(In::Hello(proto::Hello {
        capacity: config.capacity as u32,
        version: VERSION.to_string(),
        name: config.name.clone(),
    })))
    .await
    .map_err(|e| e.to_string())?;
    let mut inbound = client
        .session(ReceiverStream::new(out_rx))
        .await
        .map_err(|s| format!("{}: {}", s.code(), s.message()))?
        .into_inner();
    let heartbeat = match inbound.message().await {
        Ok(Some(proto::CoordinatorMessage {
            message: Some(Out::Welcome(w)),
        })) => Duration::from_millis(w.heartbeat_millis.clamp(100, 60_000) as u64),
        Ok(_) => return Err("the coordinator did not welcome this worker".into()),
        Err(s) => return Err(format!("{}: {}", s.code(), s.message())),
    };
    tracing::info!(coordinator = %config.client.coordinator, capacity = config.capacity, "connected");
    let (done_tx, mut done_rx) = mpsc::unbounded_channel::<proto::TaskResult>();
    let mut held: HashSet<u64> = HashSet::new();
    let mut dropped: HashSet<u64> = HashSet::new();
    let mut tick = tokio::time::interval(heartbeat);
    let mut draining = *drain.borrow();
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
                Ok(None) => return Ok(SessionEnd::Lost("the coordinator closed the stream".into())),
                Err(s) => return Ok(SessionEnd::Lost(format!("{}: {}", s.code(), s.message()))),
            },
            Some(result) = done_rx.recv() => {
                held.remove(&result.task_id);
                if !dropped.remove(&result.task_id)
                    && out.send(message(In::Result(result))).await.is_err()
                {
                    return Ok(SessionEnd::Lost("outbound stream closed".into()));
                }
                if draining && held.is_empty() {
                    break SessionEnd::Drained;
                }
            }
            _ = tick.tick() => {
                let ids: Vec<u64> = held.iter().copied().collect();
                if out.send(message(In::Heartbeat(proto::Heartbeat { task_ids: ids }))).await.is_err() {
                    return Ok(SessionEnd::Lost("outbound stream closed".into()));
                }
            }
            changed = drain.changed(), if !draining => {
                if changed.is_err() || *drain.borrow() {
                    draining = true;
                    tracing::info!(holding = held.len(), "draining: finishing what this worker holds");
                    let _ = out.send(message(In::Draining(proto::Draining {}))).await;
                    if held.is_empty() {
                        break SessionEnd::Drained;
                    }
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
