//! The worker: stateless. It connects to the coordinator, announces its
//! capacity, evaluates the tasks it is leased (the estimator, rayon inside)
//! and streams the results back, with heartbeats that renew its leases. It
//! evaluates at most `capacity` tasks at once and queues the rest, so the
//! coordinator can lease it tasks ahead of need (`lease_ahead`) and a
//! worker far from the coordinator never waits a round trip for its next
//! task; results that finish together go back in one message. When
//! the stream breaks it reconnects with exponential backoff (what it was
//! evaluating is re-leased by the coordinator, so nothing is lost); when the
//! coordinator refuses its token (UNAUTHENTICATED, PERMISSION_DENIED) it
//! exits with the reason, since asking again cannot change the answer. When
//! asked to stop (SIGTERM) it drains: it tells the coordinator, takes nothing
//! new, finishes and returns what it holds, and exits. The stop comes in as a
//! [`Shutdown`] (see `shutdown.rs`), which the session and the reconnect
//! loop both listen to.

use crate::client::{ClientConfig, ClientError};
use crate::evaluation::evaluate_task;
use crate::proto::worker_service_client::WorkerServiceClient;
use crate::proto::{self, coordinator_message::Message as Out, worker_message::Message as In};
use crate::protocol::VERSION;
use crate::shutdown::{self, Shutdown};
use std::collections::{HashMap, HashSet, VecDeque};
use std::time::{Duration, Instant};
use thiserror::Error;
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;

/// Why a worker cannot start or go on: its client settings are wrong, or
/// the coordinator refuses it for a reason that retrying cannot change.
#[derive(Debug, Error)]
pub enum WorkerError {
    /// `--coordinator`, `FTW_TLS_CA` or `FTW_WORKER_TOKEN` is not usable.
    #[error(transparent)]
    Client(#[from] ClientError),
    /// The coordinator refused the session with UNAUTHENTICATED or
    /// PERMISSION_DENIED (a missing or wrong `FTW_WORKER_TOKEN`).
    #[error("the coordinator at {coordinator} refused this worker: {code}: {message}")]
    Refused {
        /// The coordinator's URL.
        coordinator: String,
        /// The gRPC status code's name (`UNAUTHENTICATED`).
        code: &'static str,
        /// The coordinator's message (`wrong token (FTW_WORKER_TOKEN)`).
        message: String,
    },
}

impl SessionError {
    /// The name of the status code when the coordinator refused this worker
    /// for good: its token, which only the operator can change.
    fn refusal(&self) -> Option<(&'static str, &str)> {
        match self {
            SessionError::Status(s) => match s.code() {
                tonic::Code::Unauthenticated => Some(("UNAUTHENTICATED", s.message())),
                tonic::Code::PermissionDenied => Some(("PERMISSION_DENIED", s.message())),
                _ => None,
            },
            _ => None,
        }
    }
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
                // A refused token is refused again: exit with the reason.
                if let Some((code, message)) = why.refusal() {
                    return Err(WorkerError::Refused {
                        coordinator: config.client.coordinator.clone(),
                        code,
                        message: message.to_string(),
                    });
                }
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
        .max_decoding_message_size(crate::protocol::MAX_MESSAGE_BYTES);
    let (out, out_rx) = mpsc::channel::<proto::WorkerMessage>(4096);
    out.send(message(In::Hello(proto::Hello {
        capacity: config.capacity as u32,
        version: VERSION.to_string(),
        name: config.name.clone(),
        lease_ahead: true,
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
    tracing::info!(
        target: crate::protocol::SERVICE_LOG,
        coordinator = %config.client.coordinator,
        capacity = config.capacity,
        name = %config.name,
        "worker connected to the coordinator"
    );
    let (done_tx, mut done_rx) = mpsc::unbounded_channel::<proto::TaskResult>();
    let mut tasks = TaskQueue::new(config.capacity, done_tx);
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
                    tasks.take(vec![task]);
                }
                Ok(Some(proto::CoordinatorMessage { message: Some(Out::Tasks(batch)) })) => {
                    tasks.take(batch.tasks);
                }
                Ok(Some(proto::CoordinatorMessage { message: Some(Out::Cancel(c)) })) => {
                    tasks.cancel(c.task_id);
                }
                Ok(Some(_)) => {}
                Ok(None) => return Ok(SessionEnd::Lost(SessionError::Closed)),
                Err(s) => return Ok(SessionEnd::Lost(SessionError::Status(s))),
            },
            Some(first) = done_rx.recv() => {
                // Whatever else has finished goes back in the same message.
                let mut results = Vec::new();
                let mut next = Some(first);
                while let Some(r) = next {
                    results.extend(tasks.finished(r));
                    next = done_rx.try_recv().ok();
                }
                tasks.start_ready();
                let m = match results.len() {
                    0 => None,
                    1 => results.pop().map(In::Result),
                    _ => Some(In::Results(proto::TaskResults { results })),
                };
                if let Some(m) = m {
                    if out.send(message(m)).await.is_err() {
                        return Ok(SessionEnd::Lost(SessionError::OutboundClosed));
                    }
                }
                if draining && tasks.is_empty() {
                    break SessionEnd::Drained;
                }
            }
            _ = tick.tick() => {
                let ids = tasks.held();
                if out.send(message(In::Heartbeat(proto::Heartbeat { task_ids: ids }))).await.is_err() {
                    return Ok(SessionEnd::Lost(SessionError::OutboundClosed));
                }
            }
            _ = drain.recv(), if !draining => {
                draining = true;
                tracing::info!(holding = tasks.len(), "draining: finishing what this worker holds");
                let _ = out.send(message(In::Draining(proto::Draining {}))).await;
                if tasks.is_empty() {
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

/// The tasks a worker session holds: at most `capacity` evaluating (each on
/// a blocking thread, rayon inside), the rest queued in the order leased.
struct TaskQueue {
    capacity: usize,
    /// Every held task and when it arrived (for `held_seconds`).
    held: HashMap<u64, Instant>,
    queued: VecDeque<proto::Task>,
    running: usize,
    /// Running tasks the coordinator withdrew: their results are dropped.
    dropped: HashSet<u64>,
    done: mpsc::UnboundedSender<proto::TaskResult>,
}

impl TaskQueue {
    fn new(capacity: usize, done: mpsc::UnboundedSender<proto::TaskResult>) -> TaskQueue {
        TaskQueue {
            capacity: capacity.max(1),
            held: HashMap::new(),
            queued: VecDeque::new(),
            running: 0,
            dropped: HashSet::new(),
            done,
        }
    }

    /// Newly leased tasks: queued, and started while slots are free.
    fn take(&mut self, tasks: Vec<proto::Task>) {
        let now = Instant::now();
        for t in tasks {
            if self.held.insert(t.task_id, now).is_none() {
                self.queued.push_back(t);
            }
        }
        self.start_ready();
    }

    /// Starts queued tasks while fewer than `capacity` run.
    fn start_ready(&mut self) {
        while self.running < self.capacity {
            let Some(task) = self.queued.pop_front() else {
                return;
            };
            self.running += 1;
            let done = self.done.clone();
            tokio::task::spawn_blocking(move || {
                let t = Instant::now();
                let outcome = evaluate_task(&task);
                let _ = done.send(proto::TaskResult {
                    task_id: task.task_id,
                    outcome: Some(outcome),
                    seconds: t.elapsed().as_secs_f64(),
                    held_seconds: 0.0,
                });
            });
        }
    }

    /// The coordinator withdrew task `id`: a queued one is forgotten, a
    /// running one's result will be dropped.
    fn cancel(&mut self, id: u64) {
        if let Some(i) = self.queued.iter().position(|t| t.task_id == id) {
            self.queued.remove(i);
            self.held.remove(&id);
        } else if self.held.contains_key(&id) {
            self.dropped.insert(id);
        }
    }

    /// A running task finished: its result to send (with the time it was
    /// held), or `None` when it was withdrawn.
    fn finished(&mut self, mut result: proto::TaskResult) -> Option<proto::TaskResult> {
        self.running = self.running.saturating_sub(1);
        let arrived = self.held.remove(&result.task_id);
        if self.dropped.remove(&result.task_id) {
            return None;
        }
        result.held_seconds = arrived.map_or(result.seconds, |a| a.elapsed().as_secs_f64());
        Some(result)
    }

    /// The ids of every held task (queued or running), for the heartbeat.
    fn held(&self) -> Vec<u64> {
        self.held.keys().copied().collect()
    }

    fn len(&self) -> usize {
        self.held.len()
    }

    fn is_empty(&self) -> bool {
        self.held.is_empty()
    }
}
