//! The dispatcher: the synchronous state of `dispatch/` behind one mutex
//! (tasks, the job queues, the workers, the counters) and the calls that
//! move it, as the module doc draws the rules.

use super::backup::{backup_after, overdue, straggler, take_overdue, BACKUP_MIN};
use super::delivery::{Delivery, Reply};
use super::identity::{Identities, Refusal};
use super::queue::{JobQueues, RoundRobin};
use super::task::{Lease, Released, TaskEntry, TaskSpec, TaskState};
use super::workers::{least_loaded, WorkerChannel, WorkerEntry, WorkerHello, WorkerStatus};
use crate::convert::evaluation_of;
use crate::proto::{self, coordinator_message::Message as Out};
use std::collections::{BTreeMap, HashMap};
use std::sync::Mutex;
use std::time::{Duration, Instant};

struct State {
    next_task: u64,
    next_worker: u64,
    tasks: HashMap<u64, TaskEntry>,
    /// The queued tasks and the policy that orders them.
    queue: Box<dyn JobQueues>,
    workers: BTreeMap<u64, WorkerEntry>,
    completed: u64,
    rejected: u64,
    reissued: u64,
    quarantined: u64,
    backups: u64,
    /// Stragglers found by the housekeeping tick while work is queued,
    /// oldest first: backed up before queued work is leased (`backup.rs`).
    overdue: Vec<u64>,
    /// Whether this coordinator has leased a task yet (its first lease is
    /// logged: how long a standby that took the lead needs to serve).
    leased_any: bool,
    /// The quarantined identities and the session buckets.
    identities: Identities,
}

/// Why a worker's result was not accepted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Rejection {
    /// No such task is outstanding (finished already, or cancelled).
    UnknownTask(u64),
    /// The worker was told to drop the task (withdrawn, its lease expired,
    /// or its other holder finished first) and its result crossed that word
    /// on the wire: expected in a healthy farm (a backup race), not a fault.
    Withdrawn(u64),
    /// The task is leased to another worker (or to none).
    NotHolder(u64),
    /// The result carries no outcome.
    Malformed(u64),
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rejection::UnknownTask(t) => write!(f, "task {t} is not outstanding"),
            Rejection::Withdrawn(t) => {
                write!(
                    f,
                    "task {t} was withdrawn from this worker before its result came"
                )
            }
            Rejection::NotHolder(t) => write!(f, "task {t} is not leased to this worker"),
            Rejection::Malformed(t) => write!(f, "result for task {t} has no outcome"),
        }
    }
}

/// Counters for metrics and tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DispatchStats {
    /// Tasks waiting for a worker.
    pub queued: usize,
    /// Tasks leased to a worker.
    pub in_flight: usize,
    /// Connected workers.
    pub workers: usize,
    /// Results accepted since start.
    pub completed: u64,
    /// Results rejected since start.
    pub rejected: u64,
    /// Leases taken back (expired or lost stream) since start.
    pub reissued: u64,
    /// Worker sessions ended for a result that did not match its check.
    pub quarantined: u64,
    /// Backup leases of stragglers.
    pub backups: u64,
}

/// The dispatcher.
pub struct Dispatcher {
    state: Mutex<State>,
    lease: Duration,
}

impl Dispatcher {
    /// A dispatcher whose leases last `lease` without a heartbeat, its jobs
    /// served round-robin.
    pub fn new(lease: Duration) -> Dispatcher {
        Dispatcher {
            state: Mutex::new(State {
                next_task: 0,
                next_worker: 0,
                tasks: HashMap::new(),
                queue: Box::new(RoundRobin::default()),
                workers: BTreeMap::new(),
                completed: 0,
                rejected: 0,
                reissued: 0,
                quarantined: 0,
                backups: 0,
                overdue: Vec::new(),
                leased_any: false,
                identities: Identities::new(),
            }),
            lease,
        }
    }

    /// The lease duration.
    pub fn lease(&self) -> Duration {
        self.lease
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Queues tasks of a job; each result comes back on `reply` with its tag.
    pub fn submit(
        &self,
        job_id: &str,
        generation: u64,
        settings: proto::EstimatorSettings,
        tasks: Vec<TaskSpec>,
        reply: impl Into<Reply>,
    ) {
        let reply = reply.into();
        let mut s = self.lock();
        for t in tasks {
            s.next_task += 1;
            let id = s.next_task;
            s.tasks.insert(
                id,
                TaskEntry {
                    job_id: job_id.to_string(),
                    generation,
                    tag: t.tag,
                    robot: t.robot,
                    settings,
                    reply: reply.clone(),
                    state: TaskState::Queued,
                },
            );
            s.queue.push_back(job_id, generation, id);
        }
        self.pump(&mut s);
    }

    /// Registers a connected worker; returns its id.
    pub fn add_worker(&self, hello: WorkerHello, channel: WorkerChannel) -> u64 {
        let mut s = self.lock();
        s.next_worker += 1;
        let id = s.next_worker;
        tracing::info!(worker = id, name = %crate::peer_text::echoed(&hello.name), capacity = hello.capacity.max(1), lease_ahead = hello.lease_ahead, "worker joined");
        s.workers.insert(id, WorkerEntry::new(hello, channel));
        self.pump(&mut s);
        id
    }

    /// Forgets a worker whose stream ended; its leases go back to the queue.
    pub fn remove_worker(&self, worker: u64) {
        let mut s = self.lock();
        if let Some(w) = s.workers.remove(&worker) {
            let n = w.holding.len();
            for t in w.holding {
                Self::release(&mut s, t, worker);
            }
            tracing::info!(worker, name = %crate::peer_text::echoed(&w.name), requeued = n, "worker left");
        }
        self.pump(&mut s);
    }

    /// A session of `identity` may open now, or the reason it may not
    /// (quarantined, or too many new sessions: `identity.rs`).
    pub fn admit_session(&self, identity: &std::sync::Arc<str>) -> Result<(), Refusal> {
        self.lock().identities.admit(identity, Instant::now())
    }

    /// True when `identity` was caught lying.
    pub fn is_quarantined(&self, identity: &str) -> bool {
        self.lock().identities.is_quarantined(identity)
    }

    /// Quarantines `identity` for the life of this process: every session
    /// it has is closed with `PERMISSION_DENIED`, their leases go back to
    /// the queue, and a new session of it is refused. The jobs throw away
    /// its answers that were not yet confirmed (`job/confirm.rs`).
    pub fn quarantine_identity(&self, identity: &std::sync::Arc<str>, reason: &str) {
        let mut s = self.lock();
        if s.identities.quarantine(identity, reason) {
            s.quarantined += 1;
            tracing::error!(identity = %crate::peer_text::echoed(identity), reason, "worker identity quarantined");
        }
        let sessions: Vec<u64> = s
            .workers
            .iter()
            .filter(|(_, w)| w.identity == *identity)
            .map(|(&id, _)| id)
            .collect();
        for worker in sessions {
            if let Some(w) = s.workers.remove(&worker) {
                let _ = w.channel.send(Err(tonic::Status::permission_denied(format!(
                    "quarantined: {reason}"
                ))));
                let n = w.holding.len();
                for t in w.holding {
                    Self::release(&mut s, t, worker);
                }
                tracing::error!(worker, name = %crate::peer_text::echoed(&w.name), requeued = n, "worker session closed: its identity is quarantined");
            }
        }
        self.pump(&mut s);
    }

    /// Closes every worker's stream (the coordinator is stopping): their
    /// outbound channels are dropped, so their sessions end and they
    /// reconnect to whichever coordinator comes up next.
    pub fn disconnect_all(&self) {
        let mut s = self.lock();
        let ids: Vec<u64> = s.workers.keys().copied().collect();
        for id in ids {
            if let Some(w) = s.workers.remove(&id) {
                for t in w.holding {
                    Self::release(&mut s, t, id);
                }
            }
        }
    }

    /// The worker takes nothing new (it finishes what it holds).
    pub fn set_draining(&self, worker: u64) {
        let mut s = self.lock();
        if let Some(w) = s.workers.get_mut(&worker) {
            w.draining = true;
            tracing::info!(worker, name = %crate::peer_text::echoed(&w.name), holding = w.holding.len(), "worker draining");
        }
    }

    /// Renews the leases of the listed tasks that `worker` holds.
    pub fn renew(&self, worker: u64, task_ids: &[u64]) {
        let deadline = Instant::now() + self.lease;
        let mut s = self.lock();
        if let Some(w) = s.workers.get_mut(&worker) {
            w.last_seen = Instant::now();
        }
        for t in task_ids {
            if let Some(e) = s.tasks.get_mut(t) {
                e.renew(worker, deadline);
            }
        }
    }

    /// A result from `worker`; delivered to the job if the worker holds the task.
    pub fn complete(&self, worker: u64, result: proto::TaskResult) -> Result<(), Rejection> {
        let id = result.task_id;
        let arrived = Instant::now();
        let mut s = self.lock();
        let outcome = match result.outcome {
            Some(o) => o,
            None => {
                s.rejected += 1;
                return Err(Rejection::Malformed(id));
            }
        };
        let held = s.tasks.get(&id).map(|e| e.held_by(worker));
        if held != Some(true) {
            s.rejected += 1;
            let told = s
                .workers
                .get_mut(&worker)
                .is_some_and(|w| w.was_told_to_drop(id));
            return Err(match held {
                _ if told => Rejection::Withdrawn(id),
                None => Rejection::UnknownTask(id),
                Some(_) => Rejection::NotHolder(id),
            });
        }
        let entry = s.tasks.remove(&id).expect("checked above");
        // The other holder drops it; a holder beaten by its backup gets its
        // window halved (shut, when it has never returned a result: a
        // crowd of sessions that never answer costs one backup each).
        let primary = entry.holder();
        for other in entry.holders().filter(|&w| w != worker) {
            if let Some(o) = s.workers.get_mut(&other) {
                o.drop_task(id);
                if Some(other) == primary {
                    if o.is_proven() {
                        o.window.halve();
                    } else {
                        o.window.shut();
                    }
                }
            }
        }
        let mut in_flight = None;
        if let TaskState::Leased { holder, since, .. } = entry.state {
            if holder.worker == worker {
                in_flight = Some(arrived.saturating_duration_since(since).as_secs_f64());
            }
        }
        let mut accepted = 0;
        let mut identity: std::sync::Arc<str> = std::sync::Arc::from("");
        if let Some(w) = s.workers.get_mut(&worker) {
            identity = w.identity.clone();
            let holding = w.holding.len();
            w.holding.remove(&id);
            w.accepted += 1;
            w.last_seen = arrived;
            w.window
                .on_result(in_flight, result.held_seconds, result.seconds, holding);
            tracing::debug!(
                worker,
                round_trip_ms = w.window.round_trip.unwrap_or(0.0) * 1e3,
                task_ms = w.window.task_seconds().unwrap_or(0.0) * 1e3,
                ahead = w.window.ahead(),
                window = w.window.size(),
                holding = w.holding.len(),
                "result accepted"
            );
            accepted = w.accepted;
        }
        s.completed += 1;
        let evaluation = evaluation_of(outcome);
        // The job may have stopped waiting (cancelled): nothing to deliver to.
        let _ = entry.reply.send(Delivery {
            tag: entry.tag,
            evaluation,
            worker,
            identity,
            accepted,
        });
        self.pump(&mut s);
        Ok(())
    }

    /// Takes back every lease whose deadline passed (the holder is told to
    /// drop the task); returns how many.
    pub fn expire(&self, now: Instant) -> usize {
        let mut s = self.lock();
        let expired: Vec<(u64, u64)> = s
            .tasks
            .iter()
            .flat_map(|(&id, e)| {
                e.leases()
                    .filter(move |l| l.deadline <= now)
                    .map(move |l| (id, l.worker))
            })
            .collect();
        for &(id, w) in &expired {
            if let Some(worker) = s.workers.get_mut(&w) {
                worker.drop_task(id);
                worker.window.halve();
                worker.expired += 1;
                tracing::warn!(task = id, worker = w, name = %crate::peer_text::echoed(&worker.name), "lease expired");
            }
            Self::release(&mut s, id, w);
        }
        // Also the clock of the backups: called every 250 ms. While work is
        // queued, the stragglers for the fastest proven worker are collected
        // here (one scan a tick), to go before the queue in `pump`.
        let fastest = s
            .workers
            .values()
            .filter_map(|w| w.window.service_seconds())
            .min_by(f64::total_cmp);
        s.overdue = match backup_after(fastest) {
            Some(after) if !s.queue.is_empty() => overdue(&s.tasks, after, now),
            _ => Vec::new(),
        };
        self.pump(&mut s);
        expired.len()
    }

    /// Withdraws every task of a job; returns how many were outstanding.
    pub fn cancel_job(&self, job_id: &str) -> usize {
        let mut s = self.lock();
        s.queue.remove_job(job_id);
        let ids: Vec<u64> = s
            .tasks
            .iter()
            .filter(|(_, e)| e.job_id == job_id)
            .map(|(&id, _)| id)
            .collect();
        for id in &ids {
            if let Some(e) = s.tasks.remove(id) {
                for w in e.holders() {
                    if let Some(worker) = s.workers.get_mut(&w) {
                        worker.drop_task(*id);
                    }
                }
            }
        }
        self.pump(&mut s);
        ids.len()
    }

    /// Every connected worker, by session id.
    pub fn workers(&self) -> Vec<WorkerStatus> {
        let s = self.lock();
        let now = Instant::now();
        s.workers.iter().map(|(&id, w)| w.status(id, now)).collect()
    }

    /// Current counters.
    pub fn stats(&self) -> DispatchStats {
        let s = self.lock();
        let in_flight = s
            .tasks
            .values()
            .filter(|e| e.state != TaskState::Queued)
            .count();
        DispatchStats {
            queued: s.tasks.len() - in_flight,
            in_flight,
            workers: s.workers.len(),
            completed: s.completed,
            rejected: s.rejected,
            reissued: s.reissued,
            quarantined: s.quarantined,
            backups: s.backups,
        }
    }

    /// `worker` no longer holds task `id` (expiry, lost stream,
    /// quarantine): a backup becomes the holder, else the task is queued
    /// again.
    fn release(s: &mut State, id: u64, worker: u64) {
        let released = s.tasks.get_mut(&id).map(|e| e.release(worker));
        if released == Some(Released::Requeued) {
            Self::requeue(s, id);
        }
    }

    /// Task `id` back to the front of its job's queue, QUEUED.
    fn requeue(s: &mut State, id: u64) {
        if let Some(e) = s.tasks.get_mut(&id) {
            e.state = TaskState::Queued;
            let (job, generation) = (e.job_id.clone(), e.generation);
            s.reissued += 1;
            s.queue.push_front(&job, generation, id);
        }
    }

    /// Leases queued tasks to workers with free slots, the least loaded
    /// first, in the queue policy's order; what one worker gets in one pump
    /// goes out as one message (a `TaskBatch` to a `lease_ahead` worker).
    fn pump(&self, s: &mut State) {
        loop {
            let deadline = Instant::now() + self.lease;
            let mut batches: BTreeMap<u64, Vec<proto::Task>> = BTreeMap::new();
            while let Some(worker) = least_loaded(&s.workers) {
                if !s.overdue.is_empty() && self.back_up_overdue(s, worker) {
                    continue;
                }
                let Some(task) = s.queue.pop() else {
                    break;
                };
                let entry = s.tasks.get_mut(&task).expect("queued tasks exist");
                entry.lease(worker, deadline);
                let wire = entry.message(task);
                s.workers
                    .get_mut(&worker)
                    .expect("picked above")
                    .holding
                    .insert(task);
                batches.entry(worker).or_default().push(wire);
            }
            let mut lost = false;
            if !s.leased_any && !batches.is_empty() {
                s.leased_any = true;
                tracing::info!(
                    workers = batches.len(),
                    tasks = batches.values().map(Vec::len).sum::<usize>(),
                    "first tasks leased"
                );
            }
            for (worker, tasks) in batches {
                let ids: Vec<u64> = tasks.iter().map(|t| t.task_id).collect();
                let w = s.workers.get_mut(&worker).expect("picked above");
                let sent = if w.window.lease_ahead && tasks.len() > 1 {
                    w.channel.send(Ok(batch_message(tasks))).is_ok()
                } else {
                    tasks.into_iter().all(|t| {
                        w.channel
                            .send(Ok(proto::CoordinatorMessage {
                                message: Some(Out::Task(t)),
                            }))
                            .is_ok()
                    })
                };
                if !sent {
                    // The stream is gone; its reader will remove the worker.
                    // Give the tasks back and stop leasing to it.
                    w.draining = true;
                    for t in &ids {
                        w.holding.remove(t);
                    }
                    for t in ids {
                        Self::requeue(s, t);
                    }
                    lost = true;
                }
            }
            if !lost {
                break;
            }
        }
        // Windows halve to 0 and grow only with results: when work is
        // queued and no worker holds any, every worker that may take work
        // gets a window of one again, so no job waits for ever.
        if !s.queue.is_empty() && s.workers.values().all(|w| w.holding.is_empty()) {
            let mut probed = false;
            for w in s.workers.values_mut().filter(|w| !w.draining) {
                probed |= w.window.probe();
            }
            if probed {
                return self.pump(s);
            }
        }
        self.lease_backups(s);
    }

    /// With nothing queued, gives each proven worker with a free slot a
    /// second copy of the stragglers it is fast enough to help with,
    /// oldest first (see `backup.rs`).
    fn lease_backups(&self, s: &mut State) {
        if !s.queue.is_empty() {
            return;
        }
        let now = Instant::now();
        let free: Vec<u64> = s
            .workers
            .iter()
            .filter(|(_, w)| w.free() > 0 && w.is_proven())
            .map(|(&id, _)| id)
            .collect();
        for worker in free {
            while s.workers.get(&worker).is_some_and(|w| w.free() > 0) {
                let after = backup_after(s.workers[&worker].window.service_seconds())
                    .unwrap_or(BACKUP_MIN.as_secs_f64());
                let Some(task) = straggler(&s.tasks, worker, after, now) else {
                    break;
                };
                if !self.lease_backup(s, task, worker, now) {
                    break;
                }
            }
        }
    }

    /// While work is queued: backs up, with `worker`, the oldest straggler
    /// the tick found that `worker` is proven fast enough for; false when
    /// there is none (then it is leased queued work).
    fn back_up_overdue(&self, s: &mut State, worker: u64) -> bool {
        let now = Instant::now();
        let Some(after) = s
            .workers
            .get(&worker)
            .and_then(|w| backup_after(w.window.service_seconds()))
        else {
            return false;
        };
        let Some(task) = take_overdue(&mut s.overdue, &s.tasks, worker, after, now) else {
            return false;
        };
        self.lease_backup(s, task, worker, now);
        true
    }

    /// Leases straggler `task` to `worker` as its backup; false when the
    /// worker's stream is gone (it is then drained).
    fn lease_backup(&self, s: &mut State, task: u64, worker: u64, now: Instant) -> bool {
        let entry = s.tasks.get_mut(&task).expect("a straggler exists");
        if let TaskState::Leased { backup, .. } = &mut entry.state {
            *backup = Some(Lease {
                worker,
                deadline: now + self.lease,
            });
        }
        let message = proto::CoordinatorMessage {
            message: Some(Out::Task(entry.message(task))),
        };
        let w = s
            .workers
            .get_mut(&worker)
            .expect("a worker with a free slot");
        if w.channel.send(Ok(message)).is_err() {
            w.draining = true;
            if let Some(e) = s.tasks.get_mut(&task) {
                e.release(worker);
            }
            return false;
        }
        w.holding.insert(task);
        s.backups += 1;
        tracing::info!(task, worker, "straggler leased again as a backup");
        true
    }
}

fn batch_message(tasks: Vec<proto::Task>) -> proto::CoordinatorMessage {
    proto::CoordinatorMessage {
        message: Some(Out::Tasks(proto::TaskBatch { tasks })),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dispatch::backup::BACKUP_MIN;
    use crate::dispatch::window::SLOW_START;
    use std::sync::mpsc;
    use tokio::sync::mpsc::unbounded_channel;

    fn robot() -> proto::Robot {
        proto::Robot {
            task: proto::TaskKind::PlanarPosition as i32,
            joints: vec![],
            failure_prone: vec![],
        }
    }

    fn settings() -> proto::EstimatorSettings {
        proto::EstimatorSettings {
            grid: 0.1,
            orientations: 1,
            orientation_seed: 0,
            ..Default::default()
        }
    }

    fn tasks(n: usize) -> Vec<TaskSpec> {
        (0..n)
            .map(|tag| TaskSpec {
                tag,
                robot: robot(),
            })
            .collect()
    }

    fn leased(rx: &mut Outbound) -> Vec<proto::Task> {
        let mut out = Vec::new();
        while let Ok(Ok(m)) = rx.try_recv() {
            match m.message {
                Some(Out::Task(t)) => out.push(t),
                Some(Out::Tasks(b)) => out.extend(b.tasks),
                _ => {}
            }
        }
        out
    }

    type Outbound =
        tokio::sync::mpsc::UnboundedReceiver<Result<proto::CoordinatorMessage, tonic::Status>>;

    /// A connected worker of `capacity`: its id and what it is sent.
    fn worker(d: &Dispatcher, name: &str, capacity: usize) -> (u64, Outbound) {
        let (tx, rx) = unbounded_channel();
        let hello = WorkerHello {
            address: "127.0.0.1:1".into(),
            identity: std::sync::Arc::from(name),
            name: name.into(),
            capacity,
            lease_ahead: false,
        };
        (d.add_worker(hello, tx), rx)
    }

    fn sizes(task_id: u64, r: f64) -> proto::TaskResult {
        proto::TaskResult {
            task_id,
            outcome: Some(proto::task_result::Outcome::Sizes(proto::Sizes {
                s_f: r,
                s_0max: 1.0,
                ratio: r,
            })),
            seconds: 0.0,
            held_seconds: 0.0,
        }
    }

    #[test]
    fn capacity_bounds_what_a_worker_holds() {
        let d = Dispatcher::new(Duration::from_secs(10));
        let (w, mut rx) = worker(&d, "w", 2);
        let (reply, results) = mpsc::channel();
        d.submit("job-1", 0, settings(), tasks(5), reply);
        let first = leased(&mut rx);
        assert_eq!(first.len(), 2);
        assert_eq!(d.stats().queued, 3);
        d.complete(w, sizes(first[0].task_id, 0.5)).unwrap();
        assert_eq!(leased(&mut rx).len(), 1, "one slot freed, one task leased");
        assert_eq!(results.try_recv().unwrap().tag, 0);
    }

    #[test]
    fn a_lost_worker_s_tasks_go_to_another_and_late_results_are_rejected() {
        let d = Dispatcher::new(Duration::from_secs(10));
        let (w1, mut rx1) = worker(&d, "w1", 2);
        let (reply, results) = mpsc::channel();
        d.submit("job-1", 0, settings(), tasks(3), reply);
        let held = leased(&mut rx1);
        assert_eq!(held.len(), 2);
        d.remove_worker(w1);
        assert_eq!(d.stats().queued, 3);
        let (w2, mut rx2) = worker(&d, "w2", 4);
        let mut again = leased(&mut rx2);
        assert_eq!(again.len(), SLOW_START, "a new session starts small");
        // The first worker's result arrives late: not delivered.
        assert_eq!(
            d.complete(w1, sizes(held[0].task_id, 0.9)),
            Err(Rejection::NotHolder(held[0].task_id))
        );
        for t in &again {
            d.complete(w2, sizes(t.task_id, 0.25)).unwrap();
        }
        // Its results open its window: the third task follows.
        let third = leased(&mut rx2);
        assert_eq!(third.len(), 1);
        d.complete(w2, sizes(third[0].task_id, 0.25)).unwrap();
        again.extend(third);
        // Duplicates after completion are rejected too.
        assert_eq!(
            d.complete(w2, sizes(again[0].task_id, 0.25)),
            Err(Rejection::UnknownTask(again[0].task_id))
        );
        let got: Vec<_> = results.try_iter().collect();
        assert_eq!(got.len(), 3);
        assert!(got
            .iter()
            .all(|d| d.evaluation.as_ref().unwrap().ratio == 0.25));
        assert_eq!(d.stats().rejected, 2);
    }

    #[test]
    fn expired_leases_are_reissued_and_renewed_ones_are_not() {
        let d = Dispatcher::new(Duration::from_millis(50));
        let (w, mut rx) = worker(&d, "w", 2);
        let (reply, _results) = mpsc::channel();
        d.submit("job-1", 0, settings(), tasks(2), reply);
        let held = leased(&mut rx);
        // Both leases end 50 ms after t0. At t0 + 30 ms the first is renewed
        // to t0 + 80 ms; at t0 + 55 ms only the second has expired.
        assert_eq!(d.expire(Instant::now()), 0);
        std::thread::sleep(Duration::from_millis(30));
        d.renew(w, &[held[0].task_id]);
        assert_eq!(d.expire(Instant::now() + Duration::from_millis(25)), 1);
        // The worker was told to drop it; its window halved, so it is not
        // given it again until it returns a result.
        let mut cancels = 0;
        let mut tasks = 0;
        while let Ok(Ok(m)) = rx.try_recv() {
            match m.message {
                Some(Out::Cancel(_)) => cancels += 1,
                Some(Out::Task(_)) => tasks += 1,
                _ => {}
            }
        }
        assert_eq!((cancels, tasks), (1, 0));
        d.complete(w, sizes(held[0].task_id, 0.5)).unwrap();
        assert_eq!(leased(&mut rx).len(), 1, "a result reopens the window");
    }

    #[test]
    fn jobs_share_workers_round_robin_and_cancel_withdraws() {
        let d = Dispatcher::new(Duration::from_secs(10));
        let (reply_a, _ra) = mpsc::channel();
        let (reply_b, _rb) = mpsc::channel();
        d.submit("job-1", 0, settings(), tasks(10), reply_a);
        d.submit("job-2", 0, settings(), tasks(10), reply_b);
        let (w, mut rx) = worker(&d, "w", 6);
        let mut got = leased(&mut rx);
        // Results open the window to the capacity, 6.
        while got.len() < 6 {
            let t = got.pop().unwrap();
            d.complete(w, sizes(t.task_id, 0.5)).unwrap();
            got = leased(&mut rx).into_iter().chain(got).collect();
            if got.len() < 6 {
                got.extend(leased(&mut rx));
            }
        }
        let a = got.iter().filter(|t| t.job_id == "job-1").count();
        assert!(
            a >= 2 && got.len() - a >= 2,
            "both jobs served: {a} of {}",
            got.len()
        );
        let withdrawn = d.cancel_job("job-1");
        assert!(withdrawn >= a, "{withdrawn}");
        let after = leased(&mut rx);
        assert_eq!(after.len(), a, "the freed slots go to the other job");
        assert!(after.iter().all(|t| t.job_id == "job-2"));
    }

    /// A worker announcing capacity 4096 that heartbeats and never
    /// answers held every task and stalled every job.
    #[test]
    fn a_worker_that_returns_nothing_soon_holds_nothing() {
        let d = Dispatcher::new(Duration::from_millis(20));
        let (reply, _results) = mpsc::channel();
        d.submit("job-1", 0, settings(), tasks(100), reply);
        let (_silent, mut rx) = worker(&d, "silent", 4096);
        assert_eq!(leased(&mut rx).len(), SLOW_START);
        std::thread::sleep(Duration::from_millis(30));
        assert_eq!(d.expire(Instant::now()), SLOW_START);
        // Alone, it is tried with one task at a time, so that no job waits
        // for ever on windows of 0.
        assert_eq!(leased(&mut rx).len(), 1, "a window of one while alone");
        assert_eq!(d.stats().in_flight, 1);
        // An honest worker takes everything, its window growing with its
        // results, the silent one's last task too once its lease expires.
        let (honest, mut rx2) = worker(&d, "honest", 8);
        let mut done = 0;
        let mut most = 0;
        for _ in 0..1000 {
            let batch = leased(&mut rx2);
            if batch.is_empty() {
                if done == 100 {
                    break;
                }
                std::thread::sleep(Duration::from_millis(30));
                d.expire(Instant::now());
                continue;
            }
            most = most.max(batch.len());
            for t in batch {
                d.complete(honest, sizes(t.task_id, 0.5)).unwrap();
                done += 1;
            }
        }
        assert_eq!(done, 100);
        assert!(leased(&mut rx).is_empty());
        assert!(most <= 8);
    }

    /// What the audit samples by (`audit.rs`): each delivery counts the
    /// results its worker session has had accepted, from 1.
    #[test]
    fn each_delivery_counts_the_results_its_session_had_accepted() {
        let d = Dispatcher::new(Duration::from_secs(10));
        let (reply, results) = mpsc::channel();
        d.submit("job-1", 0, settings(), tasks(200), reply);
        let (w, mut rx) = worker(&d, "w", 4);
        let mut n = 0;
        while n < 200 {
            for t in leased(&mut rx) {
                d.complete(w, sizes(t.task_id, 0.5)).unwrap();
                n += 1;
            }
        }
        let counts: Vec<u64> = results.try_iter().map(|d| d.accepted).collect();
        assert_eq!(counts, (1..=200).collect::<Vec<u64>>());
    }

    #[test]
    fn a_quarantined_worker_is_cut_off_and_its_tasks_go_back() {
        let d = Dispatcher::new(Duration::from_secs(10));
        let (reply, _results) = mpsc::channel();
        d.submit("job-1", 0, settings(), tasks(4), reply);
        let (_liar, mut rx) = worker(&d, "liar", 2);
        assert_eq!(leased(&mut rx).len(), 2);
        let identity: std::sync::Arc<str> = std::sync::Arc::from("liar");
        d.quarantine_identity(&identity, "test");
        let mut closed = false;
        while let Ok(m) = rx.try_recv() {
            closed |= matches!(m, Err(s) if s.code() == tonic::Code::PermissionDenied);
        }
        assert!(closed, "its stream ends with PERMISSION_DENIED");
        assert_eq!(d.stats().queued, 4);
        assert_eq!(d.stats().quarantined, 1);
        assert!(
            d.admit_session(&identity).is_err(),
            "a new session is refused"
        );
    }

    /// A worker announcing capacity 4096 that heartbeats forever and never
    /// answers stalled every job: its tasks are backed up by an idle worker,
    /// whose first result counts, and its window shrinks until it holds none.
    #[test]
    fn a_staller_s_tasks_are_backed_up_and_it_is_cut_off() {
        let d = Dispatcher::new(Duration::from_secs(60));
        let (reply, results) = mpsc::channel();
        let (staller, mut rx_s) = worker(&d, "staller", 4096);
        d.submit("job-1", 0, settings(), tasks(2), reply);
        let stalled = leased(&mut rx_s);
        assert_eq!(stalled.len(), 2);
        let (honest, mut rx_h) = worker(&d, "honest", 2);
        // It proves itself first: only a worker whose speed is known backs up.
        prove(&d, honest, &mut rx_h);
        assert!(leased(&mut rx_h).is_empty(), "no backup before BACKUP_MIN");
        std::thread::sleep(BACKUP_MIN + Duration::from_millis(50));
        d.renew(staller, &[stalled[0].task_id, stalled[1].task_id]);
        d.expire(Instant::now());
        let backups = leased(&mut rx_h);
        assert_eq!(backups.len(), 2, "the idle worker backs both up");
        for t in &backups {
            d.complete(honest, sizes(t.task_id, 0.5)).unwrap();
        }
        assert_eq!(results.try_iter().count(), 2, "each delivered once");
        let cancels = std::iter::from_fn(|| rx_s.try_recv().ok())
            .filter(|m| {
                matches!(
                    m,
                    Ok(proto::CoordinatorMessage {
                        message: Some(Out::Cancel(_))
                    })
                )
            })
            .count();
        assert_eq!(cancels, 2, "the staller is told to drop both");
        assert_eq!(
            d.complete(staller, sizes(stalled[0].task_id, 0.9)),
            Err(Rejection::Withdrawn(stalled[0].task_id)),
            "its late answer is rejected, as the race it is"
        );
        // Once: a second copy of the same answer is a fault.
        assert_eq!(
            d.complete(staller, sizes(stalled[0].task_id, 0.9)),
            Err(Rejection::UnknownTask(stalled[0].task_id))
        );
        // Beaten once without a result, its window is shut: new tasks go
        // elsewhere.
        let (reply, _r) = mpsc::channel();
        d.submit("job-1", 1, settings(), tasks(4), reply);
        assert!(leased(&mut rx_s).is_empty());
        assert_eq!(d.stats().backups, 2);
        // But when no one else can take the queued work, it gets one task
        // again: a shut window never stalls a job for good.
        d.remove_worker(honest);
        assert_eq!(leased(&mut rx_s).len(), 1, "a window of one again");
    }

    /// Gives `worker` one task of a job of its own and completes it, so
    /// that its speed is known (it is proven).
    fn prove(d: &Dispatcher, worker: u64, rx: &mut Outbound) {
        let (reply, results) = mpsc::channel();
        d.submit("job-proof", 0, settings(), tasks(1), reply);
        let t = leased(rx);
        assert_eq!(t.len(), 1, "the proof task goes to {worker}");
        d.complete(worker, sizes(t[0].task_id, 0.5)).unwrap();
        assert_eq!(results.try_iter().count(), 1);
    }

    /// A thousand sessions that never answer took the backups too, and each
    /// generation waited for their leases to expire. A session that has
    /// returned nothing backs nothing up, and is leased to only after the
    /// proven ones.
    #[test]
    fn a_session_that_has_returned_nothing_backs_nothing_up_and_comes_last() {
        let d = Dispatcher::new(Duration::from_secs(60));
        let mut idle: Vec<(u64, Outbound)> =
            (0..8).map(|i| worker(&d, &format!("idle{i}"), 2)).collect();
        // The idle sessions (the older ones, lower ids) are busy while the
        // honest one proves itself, then free again.
        let (fill, _f) = mpsc::channel();
        d.submit("job-fill", 0, settings(), tasks(16), fill);
        let (honest, mut rx_h) = worker(&d, "honest", 2);
        prove(&d, honest, &mut rx_h);
        assert_eq!(d.cancel_job("job-fill"), 16);
        for (_, rx) in &mut idle {
            assert_eq!(leased(rx).len(), 2);
        }
        let (reply, results) = mpsc::channel();
        d.submit("job-1", 0, settings(), tasks(4), reply);
        // The proven worker (the newest session) is leased to first, the
        // idle ones get what is left.
        let mine = leased(&mut rx_h);
        assert_eq!(mine.len(), 2, "the proven worker fills its window first");
        let mut theirs: Vec<u64> = idle
            .iter_mut()
            .flat_map(|(_, rx)| leased(rx))
            .map(|t| t.task_id)
            .collect();
        assert_eq!(theirs.len(), 2);
        for t in &mine {
            d.complete(honest, sizes(t.task_id, 0.5)).unwrap();
        }
        assert!(leased(&mut rx_h).is_empty(), "no backup before BACKUP_MIN");
        std::thread::sleep(BACKUP_MIN + Duration::from_millis(50));
        d.expire(Instant::now());
        // Only the proven worker backs up the idle sessions' two.
        let mut backups: Vec<u64> = leased(&mut rx_h).iter().map(|t| t.task_id).collect();
        backups.sort_unstable();
        theirs.sort_unstable();
        assert_eq!(backups, theirs, "the proven worker backs up both");
        for (_, rx) in &mut idle {
            assert!(leased(rx).is_empty(), "an idle session is leased no backup");
        }
        for &t in &backups {
            d.complete(honest, sizes(t, 0.5)).unwrap();
        }
        assert_eq!(results.try_iter().count(), 4);
        assert_eq!(d.stats().backups, 2);
    }

    /// Backups were leased only with nothing queued, so a job waiting on a
    /// straggler waited for every other job's queue too. The housekeeping
    /// tick finds the stragglers while work is queued, and a proven worker's
    /// next free slot backs one up before it takes queued work.
    #[test]
    fn a_straggler_is_backed_up_before_queued_work() {
        let d = Dispatcher::new(Duration::from_secs(60));
        let (fast, mut rx_f) = worker(&d, "fast", 1);
        prove(&d, fast, &mut rx_f);
        let (_slow, mut rx_s) = worker(&d, "slow", 1);
        let (reply_a, results_a) = mpsc::channel();
        d.submit("job-a", 0, settings(), tasks(2), reply_a);
        let a1 = leased(&mut rx_f);
        let a2 = leased(&mut rx_s);
        assert_eq!((a1.len(), a2.len()), (1, 1));
        let (reply_b, _results_b) = mpsc::channel();
        d.submit("job-b", 0, settings(), tasks(3), reply_b);
        d.complete(fast, sizes(a1[0].task_id, 0.5)).unwrap();
        let b1 = leased(&mut rx_f);
        assert_eq!(b1.len(), 1, "queued work while nothing is late");
        std::thread::sleep(BACKUP_MIN + Duration::from_millis(50));
        d.expire(Instant::now());
        d.complete(fast, sizes(b1[0].task_id, 0.5)).unwrap();
        let next = leased(&mut rx_f);
        assert_eq!(next.len(), 1);
        assert_eq!(
            next[0].task_id, a2[0].task_id,
            "the straggler of job-a goes before job-b's queue"
        );
        d.complete(fast, sizes(a2[0].task_id, 0.5)).unwrap();
        assert_eq!(results_a.try_iter().count(), 2, "job-a is whole");
        assert_eq!(d.stats().backups, 1);
    }

    /// Each message's tasks (a `Task` is a batch of one).
    fn batches(rx: &mut Outbound) -> Vec<Vec<proto::Task>> {
        let mut out = Vec::new();
        while let Ok(Ok(m)) = rx.try_recv() {
            match m.message {
                Some(Out::Task(t)) => out.push(vec![t]),
                Some(Out::Tasks(b)) => out.push(b.tasks),
                _ => {}
            }
        }
        out
    }

    /// A worker behind a 50 ms round trip with 10 ms tasks and capacity 2
    /// needs `2 * 50 / 10 = 10` tasks beyond its capacity to stay busy, 20
    /// with the margin of 2 round trips: it is leased up to that many
    /// (after slow start), in batches, and never more.
    #[test]
    fn a_lease_ahead_worker_holds_a_round_trip_s_worth_in_batches() {
        let d = Dispatcher::new(Duration::from_secs(60));
        let (reply, results) = mpsc::channel();
        d.submit("job-1", 0, settings(), tasks(400), reply);
        let (tx, mut rx) = unbounded_channel();
        let hello = WorkerHello {
            address: "127.0.0.1:1".into(),
            identity: std::sync::Arc::from("far"),
            name: "far".into(),
            capacity: 2,
            lease_ahead: true,
        };
        let w = d.add_worker(hello, tx);
        let mut held: Vec<u64> = Vec::new();
        let mut most = 0;
        let mut largest_batch = 0;
        for _ in 0..12 {
            for b in batches(&mut rx) {
                largest_batch = largest_batch.max(b.len());
                held.extend(b.iter().map(|t| t.task_id));
            }
            most = most.max(held.len());
            // 60 ms between lease and result, 10 ms of it held by the
            // worker: a round trip of at least 50 ms.
            std::thread::sleep(Duration::from_millis(60));
            for id in held.drain(..) {
                let mut r = sizes(id, 0.5);
                r.seconds = 0.01;
                r.held_seconds = 0.01;
                d.complete(w, r).unwrap();
            }
        }
        // The round trip measured is at least 50 ms (the sleep) and, on a
        // machine this busy, well under 0.15 s: ahead is 20 to 60 tasks.
        assert!(
            (2 + 20..=2 + 60).contains(&most),
            "held at most {most} tasks"
        );
        assert!(largest_batch > 1, "tasks went out in batches");
        assert!(results.try_iter().count() > 100);
    }

    /// A worker that does not queue (no `lease_ahead`) never holds more
    /// than its capacity, whatever its round trip.
    #[test]
    fn a_worker_without_lease_ahead_holds_at_most_its_capacity() {
        let d = Dispatcher::new(Duration::from_secs(60));
        let (reply, _results) = mpsc::channel();
        d.submit("job-1", 0, settings(), tasks(100), reply);
        let (w, mut rx) = worker(&d, "old", 2);
        for _ in 0..5 {
            let b = batches(&mut rx);
            assert!(b.iter().all(|b| b.len() == 1), "one task a message");
            let ids: Vec<u64> = b.into_iter().flatten().map(|t| t.task_id).collect();
            assert!(ids.len() <= 2, "{}", ids.len());
            std::thread::sleep(Duration::from_millis(20));
            for id in ids {
                let mut r = sizes(id, 0.5);
                r.seconds = 0.001;
                r.held_seconds = 0.001;
                d.complete(w, r).unwrap();
            }
        }
    }

    #[test]
    fn malformed_results_are_rejected() {
        let d = Dispatcher::new(Duration::from_secs(10));
        let (w, _rx) = worker(&d, "w", 1);
        let r = proto::TaskResult {
            task_id: 1,
            outcome: None,
            seconds: 0.0,
            held_seconds: 0.0,
        };
        assert_eq!(d.complete(w, r), Err(Rejection::Malformed(1)));
    }
}
