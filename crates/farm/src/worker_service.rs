//! A worker's session: the `WorkerService` stream. The first message must be
//! a `Hello` (same FTW version, capacity in 1..=4096); the coordinator
//! answers `Welcome` with the heartbeat period and the lease, registers the
//! worker with the dispatcher (which pushes `Task`s and `CancelTask`s onto
//! the session's outbound channel), and reads results, heartbeats and
//! `Draining` until the stream ends or the coordinator shuts down, when the
//! worker's leases go back to the queue.
//!
//! A result is handed to the dispatcher as it is; whether it is accepted
//! (only from the worker that holds the task) is the dispatcher's rule, see
//! the task's life in `dispatch/`.
//!
//! What a session may make the coordinator hold or write is bounded: a name
//! of at most [`MAX_NAME_CHARS`] characters (logged escaped), heartbeats of
//! at most [`MAX_HEARTBEAT_IDS`] ids (a longer one ends the session with
//! `INVALID_ARGUMENT`), and a log line for only the first
//! [`REJECTIONS_LOGGED`] rejected results (and unexpected messages) of a
//! session and every 1000th after, each with the running count.

use crate::proto::worker_service_server::WorkerService;
use crate::proto::{self, worker_message::Message as In};
use crate::protocol::{MAX_HEARTBEAT_IDS, MAX_NAME_CHARS, VERSION};
use crate::shutdown::Shutdown;
use crate::state::Coordinator;
use std::pin::Pin;
use std::sync::Arc;
use tokio_stream::wrappers::UnboundedReceiverStream;
use tokio_stream::{Stream, StreamExt};
use tonic::{Request, Response, Status};

/// Rejected results (and unexpected messages) of a session logged one line
/// each; after these, every 1000th is.
const REJECTIONS_LOGGED: u64 = 10;

/// The `WorkerService` over the shared [`Coordinator`].
#[derive(Clone)]
pub(crate) struct Workers {
    /// The shared state (the dispatcher, the heartbeat period).
    pub(crate) state: Arc<Coordinator>,
    /// Every session's reader listens to it.
    pub(crate) shutdown: Shutdown,
}

type CoordinatorStream =
    Pin<Box<dyn Stream<Item = Result<proto::CoordinatorMessage, Status>> + Send>>;

#[tonic::async_trait]
impl WorkerService for Workers {
    type SessionStream = CoordinatorStream;

    async fn session(
        &self,
        request: Request<tonic::Streaming<proto::WorkerMessage>>,
    ) -> Result<Response<CoordinatorStream>, Status> {
        let peer = request
            .remote_addr()
            .map_or_else(|| "?".to_string(), |a| a.to_string());
        // Its own credential's name, else the host it connects from.
        let identity: Arc<str> = match request.extensions().get::<crate::auth::WorkerIdentity>() {
            Some(i) => i.0.clone(),
            None => Arc::from(crate::dispatch::address_identity(&peer)),
        };
        // Before anything is read: a quarantined identity, or one opening
        // sessions too fast, gets nothing.
        if let Err(refusal) = self.state.dispatcher().admit_session(&identity) {
            metrics::counter!("ftw_worker_sessions_refused_total").increment(1);
            return Err(match refusal {
                crate::dispatch::Refusal::Quarantined(_) => {
                    Status::permission_denied(refusal.to_string())
                }
                crate::dispatch::Refusal::TooMany { .. } => {
                    Status::resource_exhausted(refusal.to_string())
                }
            });
        }
        let mut inbound = request.into_inner();
        let hello = match inbound.message().await? {
            Some(proto::WorkerMessage {
                message: Some(In::Hello(h)),
            }) => h,
            _ => {
                return Err(Status::invalid_argument(
                    "the first message of a worker must be a Hello",
                ))
            }
        };
        if hello.version != VERSION {
            return Err(Status::failed_precondition(format!(
                "version: this coordinator runs ftw {VERSION}, the worker {} (results must be bit-identical)",
                hello.version
            )));
        }
        if hello.capacity == 0 || hello.capacity > 4096 {
            return Err(Status::invalid_argument(format!(
                "capacity: must be in 1..=4096, got {}",
                hello.capacity
            )));
        }
        crate::peer_text::check_chars("name", &hello.name, MAX_NAME_CHARS)?;
        let c = self.state.clone();
        let mut shutdown = self.shutdown.clone();
        let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
        let name = if hello.name.is_empty() {
            peer.clone()
        } else {
            hello.name.clone()
        };
        let welcome = proto::CoordinatorMessage {
            message: Some(proto::coordinator_message::Message::Welcome(
                proto::Welcome {
                    worker_id: String::new(),
                    heartbeat_millis: c.heartbeat().as_millis() as u32,
                    lease_millis: c.dispatcher().lease().as_millis() as u32,
                },
            )),
        };
        let _ = tx.send(Ok(welcome));
        // Ends the session with a status of its own (the reader's refusals).
        let refuse = tx.clone();
        let id = c.dispatcher().add_worker(
            crate::dispatch::WorkerHello {
                name: name.clone(),
                identity,
                address: peer.clone(),
                capacity: hello.capacity as usize,
                lease_ahead: hello.lease_ahead,
            },
            tx,
        );
        // As the log lines show it: cut and escaped.
        let name = crate::peer_text::echoed(&name);
        tokio::spawn(async move {
            let dispatcher = c.dispatcher().clone();
            let mut rejected: u64 = 0;
            let mut unexpected: u64 = 0;
            loop {
                let next = tokio::select! {
                    next = inbound.next() => next,
                    // The dispatcher has dropped this worker already
                    // (`disconnect_all`); nothing it sends now can count.
                    _ = shutdown.recv() => break,
                };
                match next {
                    Some(Ok(m)) => match m.message {
                        Some(In::Result(r)) => complete(&dispatcher, id, &name, r, &mut rejected),
                        Some(In::Results(batch)) => {
                            for r in batch.results {
                                complete(&dispatcher, id, &name, r, &mut rejected);
                            }
                        }
                        Some(In::Heartbeat(h)) if h.task_ids.len() > MAX_HEARTBEAT_IDS => {
                            tracing::warn!(worker = id, name = %name, ids = h.task_ids.len(), "heartbeat over the bound: session ended");
                            let _ = refuse.send(Err(Status::invalid_argument(format!(
                                "heartbeat.task_ids: at most {MAX_HEARTBEAT_IDS} ids, got {}",
                                h.task_ids.len()
                            ))));
                            break;
                        }
                        Some(In::Heartbeat(h)) => dispatcher.renew(id, &h.task_ids),
                        Some(In::Draining(_)) => dispatcher.set_draining(id),
                        Some(In::Hello(_)) | None => {
                            unexpected += 1;
                            if logged(unexpected) {
                                tracing::warn!(worker = id, name = %name, dropped = unexpected, "unexpected worker message dropped");
                            }
                        }
                    },
                    Some(Err(e)) => {
                        tracing::info!(worker = id, name = %name, error = %e, "worker stream broke");
                        break;
                    }
                    None => break,
                }
            }
            dispatcher.remove_worker(id);
        });
        Ok(Response::new(Box::pin(UnboundedReceiverStream::new(rx))))
    }
}

/// True when the `n`-th (from 1) rejected or unexpected message of a
/// session gets a log line: the first [`REJECTIONS_LOGGED`] and every
/// 1000th after.
fn logged(n: u64) -> bool {
    n <= REJECTIONS_LOGGED || n.checked_rem(1000) == Some(0)
}

/// Hands one result to the dispatcher, counting it (and its rejection, in
/// `rejected`: the session's rejections so far, which decide the log line).
fn complete(
    dispatcher: &crate::dispatch::Dispatcher,
    id: u64,
    name: &str,
    r: proto::TaskResult,
    rejected: &mut u64,
) {
    metrics::counter!("ftw_task_results_total").increment(1);
    match dispatcher.complete(id, r) {
        Ok(()) => {}
        // A result that crossed its cancel on the wire: a healthy farm's
        // race (a straggler's backup finished first), not a fault.
        Err(e @ crate::dispatch::Rejection::Withdrawn(_)) => {
            metrics::counter!("ftw_task_results_rejected_total").increment(1);
            tracing::debug!(worker = id, name = %name, reason = %e, "result dropped");
        }
        Err(e) => {
            metrics::counter!("ftw_task_results_rejected_total").increment(1);
            *rejected += 1;
            if logged(*rejected) {
                tracing::warn!(worker = id, name = %name, reason = %e, rejected = *rejected, "result rejected");
            }
        }
    }
}
