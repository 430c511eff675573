//! The GA's fitness on the farm: [`evaluate_on_farm`] sends robots to the
//! dispatcher and waits until every one has a permanent result, and
//! [`FarmEvaluator`] is the `ftw-designer` evaluator built on it, with the
//! job's stored evaluations as a cache. Because every result is the exact
//! output of `evaluate_robot` on a worker, and a lost task is sent again
//! until it has one, the GA sees the same fitnesses as `ftw design`.

use super::{JobContext, JobHandle};
use crate::audit;
use crate::convert::{robot_to_proto, settings_to_proto};
use crate::dispatch::{Dispatcher, TaskSpec};
use crate::proto;
use crate::store::{EvaluationKey, StoreError};
use ftw_designer::{Chromosome, EvalError, Evaluation, Evaluator, GeneSpace};
use ftw_spec::DesignJob;
use ftw_workspace::EstimatorSettings;
use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{mpsc, Mutex};
use std::time::{Duration, Instant};

/// Evaluates tasks on the farm until every one has a result; `None` when the
/// wait was cancelled. Tasks whose reply was lost (they were withdrawn) are
/// sent again, so the answer never depends on which worker died.
pub(crate) fn evaluate_on_farm(
    dispatcher: &Dispatcher,
    job_id: &str,
    generation: u64,
    settings: &EstimatorSettings,
    robots: Vec<(usize, proto::Robot)>,
    cancel: &dyn Fn() -> bool,
    on_result: &mut dyn FnMut(usize, &Evaluation),
) -> Option<HashMap<usize, Evaluation>> {
    let robots: HashMap<usize, proto::Robot> = robots.into_iter().collect();
    let wire_settings = settings_to_proto(settings);
    let mut pending: HashSet<usize> = robots.keys().copied().collect();
    let mut done = HashMap::new();
    // Answers taken without an audit, by worker: held back from `on_result`
    // (the store) until the batch ends, since a later audit may show their
    // worker lying.
    let mut unchecked: HashMap<usize, u64> = HashMap::new();
    while !pending.is_empty() {
        if cancel() {
            return None;
        }
        let (tx, rx) = mpsc::channel();
        let mut tags: Vec<usize> = pending.iter().copied().collect();
        tags.sort_unstable();
        let tasks = tags
            .iter()
            .map(|&tag| TaskSpec {
                tag,
                robot: robots[&tag].clone(),
            })
            .collect();
        dispatcher.submit(job_id, generation, wire_settings, tasks, tx);
        loop {
            if cancel() {
                dispatcher.cancel_job(job_id);
                return None;
            }
            match rx.recv_timeout(Duration::from_millis(200)) {
                Ok(d) => {
                    if !pending.contains(&d.tag) {
                        continue;
                    }
                    if !audit::accept(dispatcher, &d, &robots[&d.tag], wire_settings) {
                        // The liar's other unchecked answers of this batch go
                        // back too; everything outstanding is sent again.
                        let liar = d.worker;
                        let back: Vec<usize> = unchecked
                            .iter()
                            .filter(|(_, w)| **w == liar)
                            .map(|(t, _)| *t)
                            .collect();
                        for t in back {
                            unchecked.remove(&t);
                            done.remove(&t);
                            pending.insert(t);
                        }
                        dispatcher.cancel_job(job_id);
                        break;
                    }
                    pending.remove(&d.tag);
                    if audit::is_audited(&d) {
                        on_result(d.tag, &d.evaluation);
                    } else {
                        unchecked.insert(d.tag, d.worker);
                    }
                    done.insert(d.tag, d.evaluation);
                    if pending.is_empty() {
                        break;
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                // Every task entry is gone without an answer (withdrawn):
                // submit the rest again.
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
    }
    let mut rest: Vec<usize> = unchecked.into_keys().collect();
    rest.sort_unstable();
    for t in rest {
        on_result(t, &done[&t]);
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
    /// spent waiting for them (the job's pace per evaluation).
    sent: AtomicU64,
    waited: AtomicU64,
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
        let generation = self.generation.load(Ordering::Relaxed);
        let mut last_save = Instant::now();
        let (sending, started) = (send.len() as u64, Instant::now());
        let answered = evaluate_on_farm(
            &self.ctx.dispatcher,
            &self.job_id,
            generation,
            settings,
            send,
            &|| self.handle.cancelled(),
            &mut |i, e| {
                fresh.push((keys[i].clone(), e.clone()));
                if last_save.elapsed() > Duration::from_secs(1) {
                    self.save(&fresh);
                    fresh.clear();
                    last_save = Instant::now();
                }
            },
        );
        // The search's own fidelity sets the pace the phases after it are
        // counted in.
        if sending > 0 && *settings == self.settings {
            let nanos = u64::try_from(started.elapsed().as_nanos()).unwrap_or(u64::MAX);
            self.sent.fetch_add(sending, Ordering::Relaxed);
            self.waited.fetch_add(nanos, Ordering::Relaxed);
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
