//! The GA's fitness on the farm: [`evaluate_on_farm`] sends robots to the
//! dispatcher and waits until every one has a permanent result, and
//! [`FarmEvaluator`] is the `ftw-designer` evaluator built on it, with the
//! job's stored evaluations as a cache. Because every result is the exact
//! output of `evaluate_robot` on a worker, and a lost task is sent again
//! until it has one, the GA sees the same fitnesses as `ftw design`.

use super::confirm::{Confirmations, Harvest, Unconfirmed};
use super::{JobContext, JobHandle};
use crate::audit::{self, Verdict};
use crate::convert::{robot_to_proto, settings_to_proto};
use crate::dispatch::{Dispatcher, TaskSpec};
use crate::proto;
use crate::store::{EvaluationKey, StoreError};
use ftw_designer::{Chromosome, EvalError, Evaluation, Evaluator, GeneSpace};
use ftw_spec::DesignJob;
use ftw_workspace::EstimatorSettings;
use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

/// What receives each answer of a batch: its tag, the answer, and the
/// identity that gave it when the audit did not confirm it.
pub(crate) type OnResult<'a> = dyn FnMut(usize, &Evaluation, Option<&Arc<str>>) + 'a;

/// Evaluates tasks on the farm until every one has a result; `None` when the
/// wait was cancelled. Tasks whose reply was lost are sent again, so the
/// answer never depends on which worker died. Each answer reaches
/// `on_result` once the batch is done, with the identity of the worker that
/// gave it when the audit did not confirm it (`None`: confirmed).
///
/// An answer that fails its audit quarantines its worker's identity; that
/// identity's answers of this batch taken unchecked are thrown away, and
/// only they (and answers of an identity quarantined meanwhile) are sent
/// again: the other workers' tasks stay where they are.
pub(crate) fn evaluate_on_farm(
    dispatcher: &Dispatcher,
    job_id: &str,
    generation: u64,
    settings: &EstimatorSettings,
    robots: Vec<(usize, proto::Robot)>,
    cancel: &dyn Fn() -> bool,
    on_result: &mut OnResult<'_>,
) -> Option<HashMap<usize, Evaluation>> {
    let robots: HashMap<usize, proto::Robot> = robots.into_iter().collect();
    let wire_settings = settings_to_proto(settings);
    let mut pending: HashSet<usize> = robots.keys().copied().collect();
    let mut done = HashMap::new();
    // Answers taken without an audit, by identity: held back from
    // `on_result` until the batch ends, since a later audit may show their
    // identity lying.
    let mut unchecked: HashMap<usize, Arc<str>> = HashMap::new();
    // One channel for the batch and for what is sent again.
    let (tx, rx) = mpsc::channel();
    let send = |tags: &mut Vec<usize>| {
        tags.sort_unstable();
        let tasks = tags
            .iter()
            .map(|&tag| TaskSpec {
                tag,
                robot: robots[&tag].clone(),
            })
            .collect();
        dispatcher.submit(job_id, generation, wire_settings, tasks, tx.clone());
    };
    send(&mut pending.iter().copied().collect());
    loop {
        while !pending.is_empty() {
            if cancel() {
                dispatcher.cancel_job(job_id);
                return None;
            }
            let Ok(d) = rx.recv_timeout(Duration::from_millis(200)) else {
                continue;
            };
            if !pending.contains(&d.tag) {
                continue;
            }
            // Sent before its identity was quarantined: not believed.
            if dispatcher.is_quarantined(&d.identity) {
                send(&mut vec![d.tag]);
                continue;
            }
            match audit::accept(dispatcher, &d, &robots[&d.tag], wire_settings) {
                Verdict::Lie => {
                    let mut back: Vec<usize> = unchecked
                        .iter()
                        .filter(|(_, i)| **i == d.identity)
                        .map(|(t, _)| *t)
                        .collect();
                    for t in &back {
                        unchecked.remove(t);
                        done.remove(t);
                        pending.insert(*t);
                    }
                    back.push(d.tag);
                    send(&mut back);
                }
                Verdict::Confirmed => {
                    pending.remove(&d.tag);
                    done.insert(d.tag, d.evaluation);
                }
                Verdict::Unchecked => {
                    pending.remove(&d.tag);
                    unchecked.insert(d.tag, d.identity.clone());
                    done.insert(d.tag, d.evaluation);
                }
            }
        }
        // An identity quarantined meanwhile (by another job's audit): its
        // answers go again.
        let mut back: Vec<usize> = unchecked
            .iter()
            .filter(|(_, i)| dispatcher.is_quarantined(i))
            .map(|(t, _)| *t)
            .collect();
        if back.is_empty() {
            break;
        }
        for t in &back {
            unchecked.remove(t);
            done.remove(t);
            pending.insert(*t);
        }
        send(&mut back);
    }
    let mut tags: Vec<usize> = done.keys().copied().collect();
    tags.sort_unstable();
    for t in tags {
        on_result(t, &done[&t], unchecked.get(&t));
    }
    Some(done)
}

/// The GA's evaluator on the farm, at every fidelity of the job's run:
/// answers from the job's stored evaluations first, decodes the rest and
/// sends them to the workers, and waits for all of them (a lost worker's
/// tasks are re-leased by the dispatcher). Results are stored as they
/// arrive, each under the key of its fidelity ([`EvaluationKey`]), so a
/// restarted coordinator re-evaluates nothing it had.
pub(crate) struct FarmEvaluator<'a> {
    job_id: String,
    space: GeneSpace,
    /// The job's own estimator settings (the search's fidelity).
    settings: EstimatorSettings,
    ctx: &'a JobContext,
    handle: &'a JobHandle,
    cache: Mutex<HashMap<EvaluationKey, Evaluation>>,
    generation: AtomicU64,
    /// Evaluations sent to the workers by this run, and the nanoseconds
    /// spent waiting for them (the job's pace per evaluation): the time
    /// any batch at the search's fidelity waited, counted once however
    /// many waited at once (islands that advance on their own).
    sent: AtomicU64,
    waited: AtomicU64,
    /// Batches at the search's fidelity waiting now, and since when.
    waiting: Mutex<(usize, Option<Instant>)>,
    /// The answers used and not yet confirmed (`confirm.rs`).
    confirmations: Mutex<Confirmations>,
    /// A quarantine threw away answers this run used: it must go back to
    /// its last confirmed generation.
    rewind: std::sync::atomic::AtomicBool,
}

impl<'a> FarmEvaluator<'a> {
    /// The evaluator of job `job_id`, with its stored evaluations loaded.
    pub(crate) fn new(
        job_id: &str,
        job: &DesignJob,
        ctx: &'a JobContext,
        handle: &'a JobHandle,
    ) -> Result<FarmEvaluator<'a>, StoreError> {
        Ok(FarmEvaluator {
            job_id: job_id.to_string(),
            space: job.space.clone(),
            settings: job.estimator,
            ctx,
            handle,
            cache: Mutex::new(ctx.store.evaluations(job_id)?),
            generation: AtomicU64::new(0),
            sent: AtomicU64::new(0),
            waited: AtomicU64::new(0),
            waiting: Mutex::new((0, None)),
            confirmations: Mutex::new(Confirmations::default()),
            rewind: std::sync::atomic::AtomicBool::new(false),
        })
    }

    /// The generation the next batch belongs to (its tasks carry it).
    pub(crate) fn set_generation(&self, generation: u64) {
        self.generation.store(generation, Ordering::Relaxed);
    }

    /// Evaluations this run sent to the workers and the seconds it waited
    /// for them, for the job's time left.
    pub(crate) fn sent(&self) -> (u64, f64) {
        (
            self.sent.load(Ordering::Relaxed),
            self.waited.load(Ordering::Relaxed) as f64 * 1e-9,
        )
    }

    /// Takes in the finished rechecks (`confirm.rs`): stores what they
    /// confirmed, drops what a quarantine threw away from the cache; true
    /// when the run used any of it (it must go back).
    pub(crate) fn settle(&self) -> bool {
        let h = self.confirms().harvest(&self.ctx.dispatcher, false);
        self.apply(h)
    }

    /// Draws this generation's rechecks, one per identity with unconfirmed
    /// answers.
    pub(crate) fn launch_confirmations(&self) {
        self.confirms().launch();
    }

    /// The earliest generation with an unconfirmed answer (none from it on
    /// may be stored).
    pub(crate) fn oldest_unconfirmed(&self) -> Option<u64> {
        self.confirms().oldest_generation()
    }

    /// Confirms every answer held, waiting; false when a liar was found
    /// (its answers are gone and the run must go back).
    pub(crate) fn confirm_all(&self) -> bool {
        let h = self.confirms().confirm_all(&self.ctx.dispatcher);
        !self.apply(h)
    }

    /// True once after a quarantine threw away answers this run used.
    pub(crate) fn take_rewind(&self) -> bool {
        self.rewind.swap(false, Ordering::SeqCst)
    }

    fn confirms(&self) -> std::sync::MutexGuard<'_, Confirmations> {
        self.confirmations.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn apply(&self, h: Harvest) -> bool {
        if !h.confirmed.is_empty() {
            self.save(&h.confirmed);
        }
        if h.discarded.is_empty() {
            return false;
        }
        let mut cache = self.cache.lock().unwrap_or_else(|p| p.into_inner());
        for k in &h.discarded {
            cache.remove(k);
        }
        tracing::warn!(job = %self.job_id, discarded = h.discarded.len(), "answers of a quarantined worker thrown away: the job goes back to its last confirmed generation");
        self.rewind.store(true, Ordering::SeqCst);
        true
    }

    /// A batch at the search's fidelity starts to wait.
    fn wait_starts(&self) {
        let mut w = self.waiting.lock().unwrap_or_else(|p| p.into_inner());
        if w.0 == 0 {
            w.1 = Some(Instant::now());
        }
        w.0 += 1;
    }

    /// A batch at the search's fidelity has its answers: the last of those
    /// waiting adds the time since the first began to wait.
    fn wait_ends(&self) {
        let mut w = self.waiting.lock().unwrap_or_else(|p| p.into_inner());
        w.0 -= 1;
        if w.0 == 0 {
            if let Some(since) = w.1.take() {
                let nanos = u64::try_from(since.elapsed().as_nanos()).unwrap_or(u64::MAX);
                self.waited.fetch_add(nanos, Ordering::Relaxed);
            }
        }
    }

    fn save(&self, fresh: &[(EvaluationKey, Evaluation)]) {
        if let Err(e) = self.ctx.store.save_evaluations(&self.job_id, fresh) {
            tracing::error!(job = %self.job_id, error = %e, "evaluations not stored");
        }
    }
}

impl Evaluator for FarmEvaluator<'_> {
    fn settings(&self) -> EstimatorSettings {
        self.settings
    }

    fn evaluate_at(&self, settings: &EstimatorSettings, batch: &[Chromosome]) -> Vec<Evaluation> {
        self.evaluate_in(self.generation.load(Ordering::Relaxed), settings, batch)
    }

    /// Islands that advance on their own: each island's batches go to the
    /// dispatcher as soon as the island has them, side by side with the
    /// others', tagged with their own generation.
    fn concurrent(&self) -> Option<&(dyn Evaluator + Sync)> {
        Some(self)
    }

    fn evaluate_in(
        &self,
        generation: u64,
        settings: &EstimatorSettings,
        batch: &[Chromosome],
    ) -> Vec<Evaluation> {
        let keys: Vec<EvaluationKey> = batch
            .iter()
            .map(|c| EvaluationKey::new(&c.genes, &self.settings, settings))
            .collect();
        let mut out: Vec<Option<Evaluation>> = vec![None; batch.len()];
        let mut send = Vec::new();
        let mut fresh = Vec::new();
        {
            let cache = self.cache.lock().unwrap_or_else(|p| p.into_inner());
            for (i, c) in batch.iter().enumerate() {
                if let Some(e) = cache.get(&keys[i]) {
                    out[i] = Some(e.clone());
                    continue;
                }
                match self.space.decode(&c.genes) {
                    Ok(robot) => send.push((i, robot_to_proto(&robot))),
                    Err(e) => {
                        let e = Err(EvalError::Decode(e.to_string()));
                        fresh.push((keys[i].clone(), e.clone()));
                        out[i] = Some(e);
                    }
                }
            }
        }
        let sending = send.len() as u64;
        // The search's own fidelity sets the pace the phases after it are
        // counted in.
        let paced = sending > 0 && *settings == self.settings;
        if paced {
            self.wait_starts();
        }
        let wire: HashMap<usize, proto::Robot> = send.iter().cloned().collect();
        let wire_settings = settings_to_proto(settings);
        let mut unconfirmed = Vec::new();
        let answered = evaluate_on_farm(
            &self.ctx.dispatcher,
            &self.job_id,
            generation,
            settings,
            send,
            &|| self.handle.cancelled(),
            &mut |i, e, identity| match identity {
                None => fresh.push((keys[i].clone(), e.clone())),
                Some(identity) => unconfirmed.push((
                    keys[i].clone(),
                    Unconfirmed {
                        identity: identity.clone(),
                        generation,
                        robot: wire[&i].clone(),
                        settings: wire_settings,
                        evaluation: e.clone(),
                    },
                )),
            },
        );
        {
            let mut confirms = self.confirms();
            for (k, u) in unconfirmed {
                confirms.add(k, u);
            }
        }
        if paced {
            self.sent.fetch_add(sending, Ordering::Relaxed);
            self.wait_ends();
        }
        self.save(&fresh);
        let mut cache = self.cache.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(answered) = answered {
            for (i, e) in answered {
                cache.insert(keys[i].clone(), e.clone());
                out[i] = Some(e);
            }
        }
        out.into_iter()
            .map(|e| e.unwrap_or_else(|| Err(EvalError::Unavailable("job cancelled".into()))))
            .collect()
    }
}
