//! The connected workers as the dispatcher keeps them ([`WorkerEntry`]):
//! what each announced, what it holds, its [`Window`], its stream; and the
//! pick of the next worker to lease to ([`least_loaded`]).

use super::window::Window;
use crate::proto;
use std::collections::{BTreeMap, HashSet, VecDeque};
use std::time::Instant;
use tokio::sync::mpsc::UnboundedSender;

/// The outbound channel of a worker's stream.
pub type WorkerChannel = UnboundedSender<Result<proto::CoordinatorMessage, tonic::Status>>;

/// A connected worker as its `Hello` describes it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WorkerHello {
    /// Its name in logs.
    pub name: String,
    /// Who it is beyond this session (`identity.rs`): its credential's
    /// name, or `address:HOST`.
    pub identity: std::sync::Arc<str>,
    /// The address its connection comes from (`?` when unknown).
    pub address: String,
    /// Tasks it evaluates at once.
    pub capacity: usize,
    /// It queues tasks beyond `capacity` and takes `TaskBatch` messages.
    pub lease_ahead: bool,
}

/// A connected worker as the dashboard shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkerStatus {
    /// The session id.
    pub id: u64,
    /// Its name.
    pub name: String,
    /// The address its connection comes from.
    pub address: String,
    /// Tasks it evaluates at once.
    pub capacity: usize,
    /// Tasks it holds now (evaluating and queued).
    pub holding: usize,
    /// Tasks leased beyond its capacity (the lease-ahead of `window.rs`).
    pub ahead: usize,
    /// Its measured round trip, seconds.
    pub round_trip: Option<f64>,
    /// Results accepted per second since it joined.
    pub evaluations_per_second: f64,
    /// Seconds since its last heartbeat or result.
    pub last_seen_seconds: f64,
    /// Its leases that expired (taken back and reissued).
    pub expired: u64,
    /// It takes nothing new.
    pub draining: bool,
}

/// How many of the tasks a worker was told to drop it remembers (the
/// newest): far more than a worker holds, so a result that crossed its
/// cancel on the wire is always recognised.
const WITHDRAWN_MEMORY: usize = 4096;

/// The message that tells a worker to drop task `task_id`.
pub(super) fn cancel_message(task_id: u64) -> proto::CoordinatorMessage {
    proto::CoordinatorMessage {
        message: Some(proto::coordinator_message::Message::Cancel(
            proto::CancelTask { task_id },
        )),
    }
}

/// One worker session.
pub(super) struct WorkerEntry {
    pub(super) name: String,
    pub(super) identity: std::sync::Arc<str>,
    pub(super) address: String,
    pub(super) window: Window,
    /// Results accepted from this session.
    pub(super) accepted: u64,
    /// The tasks it holds (as holder or backup).
    pub(super) holding: HashSet<u64>,
    pub(super) channel: WorkerChannel,
    pub(super) draining: bool,
    /// When the session joined.
    pub(super) joined: Instant,
    /// Its last heartbeat or result.
    pub(super) last_seen: Instant,
    /// Its leases that expired.
    pub(super) expired: u64,
    /// The tasks it was told to drop, newest last (at most
    /// [`WITHDRAWN_MEMORY`]): a result it sent before the word reached it
    /// is a race of the protocol, not a fault.
    withdrawn: VecDeque<u64>,
}

impl WorkerEntry {
    /// A new session of the worker `hello` describes, streaming to `channel`.
    pub(super) fn new(hello: WorkerHello, channel: WorkerChannel) -> WorkerEntry {
        WorkerEntry {
            name: hello.name,
            identity: hello.identity,
            address: hello.address,
            window: Window::new(hello.capacity, hello.lease_ahead),
            accepted: 0,
            holding: HashSet::new(),
            channel,
            draining: false,
            joined: Instant::now(),
            last_seen: Instant::now(),
            expired: 0,
            withdrawn: VecDeque::new(),
        }
    }

    /// Tells it to drop task `id` (withdrawn, expired, or finished by its
    /// other holder), and remembers that it was told.
    pub(super) fn drop_task(&mut self, id: u64) {
        self.holding.remove(&id);
        let _ = self.channel.send(Ok(cancel_message(id)));
        if self.withdrawn.len() == WITHDRAWN_MEMORY {
            self.withdrawn.pop_front();
        }
        self.withdrawn.push_back(id);
    }

    /// True, once, when it was told to drop task `id`: its result for it
    /// crossed the word on the wire.
    pub(super) fn was_told_to_drop(&mut self, id: u64) -> bool {
        match self.withdrawn.iter().rposition(|&t| t == id) {
            Some(i) => {
                self.withdrawn.remove(i);
                true
            }
            None => false,
        }
    }

    /// It has returned a result as a holder, so its speed is known: it is
    /// leased to before sessions that have not, and only it backs up
    /// stragglers (`backup.rs`).
    pub(super) fn is_proven(&self) -> bool {
        self.window.service_seconds().is_some()
    }

    /// Tasks it can be leased now.
    pub(super) fn free(&self) -> usize {
        self.window.free(self.holding.len(), self.draining)
    }

    /// The worker as the dashboard shows it.
    pub(super) fn status(&self, id: u64, now: Instant) -> WorkerStatus {
        WorkerStatus {
            id,
            name: self.name.clone(),
            address: self.address.clone(),
            capacity: self.window.capacity,
            holding: self.holding.len(),
            ahead: self.window.ahead(),
            round_trip: self.window.round_trip,
            evaluations_per_second: self.accepted as f64
                / now.duration_since(self.joined).as_secs_f64().max(1e-3),
            last_seen_seconds: now.duration_since(self.last_seen).as_secs_f64(),
            expired: self.expired,
            draining: self.draining,
        }
    }
}

/// The worker to lease to next: a proven one before one that has returned
/// nothing yet ([`WorkerEntry::is_proven`]), then the most free slots, then
/// the lowest id.
pub(super) fn least_loaded(workers: &BTreeMap<u64, WorkerEntry>) -> Option<u64> {
    workers
        .iter()
        .filter(|(_, w)| w.free() > 0)
        .max_by_key(|(&id, w)| (w.is_proven(), w.free(), std::cmp::Reverse(id)))
        .map(|(&id, _)| id)
}
