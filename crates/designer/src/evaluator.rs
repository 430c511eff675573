//! The boundary between the GA and whatever computes fitness.
//!
//! The GA hands an [`Evaluator`] a batch of chromosomes and needs one result
//! per chromosome, in batch order. How the evaluator gets them is its own
//! business; the contract that makes a distributed evaluator safe is:
//!
//! - **Keys, not order.** Each request is identified by its [`EvalKey`] (gene
//!   bits plus estimator settings; [`EvalKey::digest`] on the wire). A remote
//!   evaluator sends `(key, chromosome)` pairs, accepts results in any order,
//!   matches them to requests by key and assembles the batch-ordered answer at
//!   the end (see [`FitnessCache::assemble`]).
//! - **Duplicates and retries are harmless.** The estimator is deterministic,
//!   so any answer for a key is the answer; a lost or expired task is simply
//!   sent again, and a second result for the same key is dropped.
//! - **Failures are values.** A chromosome that cannot be decoded or estimated
//!   yields an [`EvalError`] and fitness 0, never a panic. Transient errors
//!   ([`EvalError::Unavailable`]) are not cached, so a later batch retries them.
//!   The designer itself scores whatever it receives, so an evaluator that
//!   can fail transiently (a remote farm) must retry until every chromosome has
//!   a permanent result before returning; otherwise a lost worker would change
//!   the run.
//! - **Overlap is opt-in.** An evaluator that offers itself through
//!   [`Evaluator::concurrent`] is called from several threads at once, one
//!   per island, each batch tagged with its generation
//!   ([`Evaluator::evaluate_in`]); it must give every batch the results it
//!   would give it alone ([`crate::island_pipeline`]).

use crate::chromosome::{Chromosome, EvalKey};
use crate::genes::GeneSpace;
use ftw_workspace::{
    estimate, workspace_map_until, EstimatorError, EstimatorSettings, Robot, WorkspaceEstimate,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use thiserror::Error;

/// The sizes of one evaluated design (DESIGN.md section 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FitnessRecord {
    /// Failure-tolerant workspace size `S_F`.
    pub s_f: f64,
    /// Unrestricted workspace size `S_0max`.
    pub s_0max: f64,
    /// `S_F / S_0max`, the fitness.
    pub ratio: f64,
}

/// Why a chromosome has no fitness record.
#[derive(Debug, Clone, PartialEq, Eq, Error, Serialize, Deserialize)]
pub enum EvalError {
    /// The genes do not decode to a valid robot (a property of the chromosome).
    #[error("decode: {0}")]
    Decode(String),
    /// The estimator rejected the robot (a property of the chromosome).
    #[error("estimate: {0}")]
    Estimate(String),
    /// No result could be obtained this time (lost worker, cancelled, no answer
    /// for the key); may succeed on retry.
    #[error("unavailable: {0}")]
    Unavailable(String),
}

impl EvalError {
    /// True when the same chromosome will always fail the same way (so the
    /// failure may be cached).
    pub fn is_permanent(&self) -> bool {
        !matches!(self, EvalError::Unavailable(_))
    }
}

/// The result of evaluating one chromosome.
pub type Evaluation = Result<FitnessRecord, EvalError>;

/// The fitness the GA uses: the ratio for a record (0 when not a finite
/// non-negative number), 0 for an error.
pub fn fitness_of(e: &Evaluation) -> f64 {
    match e {
        Ok(r) if r.ratio.is_finite() && r.ratio > 0.0 => r.ratio,
        _ => 0.0,
    }
}

/// Computes fitness for batches of chromosomes; see the module doc for the
/// contract a remote implementation must keep.
pub trait Evaluator {
    /// The estimator settings used; part of every [`EvalKey`].
    fn settings(&self) -> EstimatorSettings;

    /// One result per chromosome of `batch` under `settings` (the
    /// evaluator's own, or those with a moved grid, see
    /// [`crate::shifted_settings`]), in batch order. Must return the same
    /// result for the same key every time (up to transient
    /// [`EvalError::Unavailable`] errors).
    fn evaluate_at(&self, settings: &EstimatorSettings, batch: &[Chromosome]) -> Vec<Evaluation>;

    /// [`Evaluator::evaluate_at`] the evaluator's own settings.
    fn evaluate(&self, batch: &[Chromosome]) -> Vec<Evaluation> {
        self.evaluate_at(&self.settings(), batch)
    }

    /// [`Evaluator::evaluate_at`] for a batch of generation `generation`
    /// (an island that advances on its own may be a generation ahead of the
    /// run's last one; a farm tags its tasks with it). The same results.
    fn evaluate_in(
        &self,
        generation: u64,
        settings: &EstimatorSettings,
        batch: &[Chromosome],
    ) -> Vec<Evaluation> {
        let _ = generation;
        self.evaluate_at(settings, batch)
    }

    /// This evaluator as one that may be called from several threads at
    /// once, if it is one whose batches are worth overlapping (a farm, where
    /// each batch waits for a round trip): the islands of a run then advance
    /// on their own ([`crate::island_pipeline`]). `None` (the default): one
    /// batch at a time.
    fn concurrent(&self) -> Option<&(dyn Evaluator + Sync)> {
        None
    }
}

/// The in-process evaluator: decodes each chromosome with its [`GeneSpace`] and
/// runs [`ftw_workspace::estimate`], in parallel with rayon (in the current
/// pool). Bit-identical for any number of threads.
#[derive(Debug, Clone)]
pub struct RayonEvaluator {
    space: GeneSpace,
    settings: EstimatorSettings,
    stop: Option<Arc<AtomicBool>>,
}

impl RayonEvaluator {
    /// An evaluator of chromosomes of `space` under `settings`.
    pub fn new(space: GeneSpace, settings: EstimatorSettings) -> RayonEvaluator {
        RayonEvaluator {
            space,
            settings,
            stop: None,
        }
    }

    /// The same evaluator, giving up once `stop` is raised: the chromosomes
    /// not finished by then (including one inside the estimator, which
    /// checks the flag per task point) are [`EvalError::Unavailable`]. While
    /// the flag is down the results are those of [`RayonEvaluator::new`]
    /// bit for bit.
    pub fn with_stop(mut self, stop: Arc<AtomicBool>) -> RayonEvaluator {
        self.stop = Some(stop);
        self
    }

    /// One chromosome, never panicking on bad input: decode and estimator
    /// errors become [`EvalError`]s (see [`evaluate_robot`]).
    pub fn evaluate_one(&self, c: &Chromosome) -> Evaluation {
        self.evaluate_one_at(&self.settings, c)
    }

    /// As [`RayonEvaluator::evaluate_one`], under `settings`.
    fn evaluate_one_at(&self, settings: &EstimatorSettings, c: &Chromosome) -> Evaluation {
        let robot = self
            .space
            .decode(&c.genes)
            .map_err(|e| EvalError::Decode(e.to_string()))?;
        match &self.stop {
            None => evaluate_robot(&robot, settings),
            Some(stop) => evaluate_robot_until(&robot, settings, stop),
        }
    }
}

/// The message of a caught panic (its `&str` or `String` payload, else
/// `"panic"`), for the places that turn a panic into an error: the
/// estimator here, a farm job's thread in `ftw-farm`.
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".to_string())
}

/// The sizes of one robot: [`ftw_workspace::estimate`] with its errors, and
/// a panic inside the estimator, turned into [`EvalError::Estimate`] (one
/// pathological design must not end a long job). The one function every
/// evaluator (in process, or a farm worker) calls, so that they agree bit for
/// bit.
pub fn evaluate_robot(robot: &Robot, settings: &EstimatorSettings) -> Evaluation {
    let est = std::panic::catch_unwind(AssertUnwindSafe(|| estimate(robot, settings)))
        .map_err(|p| EvalError::Estimate(format!("estimator panicked: {}", panic_message(&*p))))?
        .map_err(|e| EvalError::Estimate(e.to_string()))?;
    Ok(record(&est))
}

/// As [`evaluate_robot`], giving up with [`EvalError::Unavailable`] once
/// `stop` is raised ([`ftw_workspace::workspace_map_until`]).
pub fn evaluate_robot_until(
    robot: &Robot,
    settings: &EstimatorSettings,
    stop: &AtomicBool,
) -> Evaluation {
    if stop.load(Ordering::Relaxed) {
        return Err(EvalError::Unavailable("cancelled".to_string()));
    }
    let map = std::panic::catch_unwind(AssertUnwindSafe(|| {
        workspace_map_until(robot, settings, false, stop)
    }))
    .map_err(|p| EvalError::Estimate(format!("estimator panicked: {}", panic_message(&*p))))?;
    match map {
        Ok(m) => Ok(record(&m.estimate)),
        Err(EstimatorError::Cancelled) => Err(EvalError::Unavailable("cancelled".to_string())),
        Err(e) => Err(EvalError::Estimate(e.to_string())),
    }
}

/// The fitness record of an estimate.
fn record(est: &WorkspaceEstimate) -> FitnessRecord {
    FitnessRecord {
        s_f: est.s_f,
        s_0max: est.s_0max,
        ratio: est.ratio,
    }
}

impl Evaluator for RayonEvaluator {
    fn settings(&self) -> EstimatorSettings {
        self.settings
    }

    fn evaluate_at(&self, settings: &EstimatorSettings, batch: &[Chromosome]) -> Vec<Evaluation> {
        batch
            .par_iter()
            .map(|c| self.evaluate_one_at(settings, c))
            .collect()
    }
}

/// Results by [`EvalKey`]: identical chromosomes are evaluated once
/// (DESIGN.md section 4). Only results and permanent errors are kept.
#[derive(Debug, Clone, Default)]
pub struct FitnessCache {
    entries: HashMap<EvalKey, Evaluation>,
    evaluations: usize,
}

impl FitnessCache {
    /// An empty cache.
    pub fn new() -> FitnessCache {
        FitnessCache::default()
    }

    /// The cached result of a key.
    pub fn get(&self, key: &EvalKey) -> Option<&Evaluation> {
        self.entries.get(key)
    }

    /// Stores a result (transient errors are ignored; a second result for a
    /// key keeps the first, as any answer for a key is the answer).
    pub fn insert(&mut self, key: EvalKey, result: Evaluation) {
        if result.as_ref().err().is_none_or(EvalError::is_permanent) {
            self.entries.entry(key).or_insert(result);
        }
    }

    /// Entries stored.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True when nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Chromosomes sent to an evaluator through [`FitnessCache::evaluate`] so far.
    pub fn evaluations(&self) -> usize {
        self.evaluations
    }

    /// Takes in a result evaluated elsewhere (by an island that advanced on
    /// its own), counted as [`FitnessCache::evaluate_at`] would have
    /// counted it: once, unless the key is stored already.
    pub fn absorb(&mut self, key: EvalKey, result: Evaluation) {
        if !self.entries.contains_key(&key) {
            self.evaluations += 1;
            self.insert(key, result);
        }
    }

    /// Batch-ordered results for `keys` from results that arrived in any order
    /// (duplicates allowed): the first result for each key wins; a key with no
    /// result gets [`EvalError::Unavailable`].
    pub fn assemble<I>(keys: &[EvalKey], arrived: I) -> Vec<Evaluation>
    where
        I: IntoIterator<Item = (EvalKey, Evaluation)>,
    {
        let mut by_key: HashMap<EvalKey, Evaluation> = HashMap::new();
        for (k, r) in arrived {
            by_key.entry(k).or_insert(r);
        }
        keys.iter()
            .map(|k| {
                by_key.get(k).cloned().unwrap_or_else(|| {
                    Err(EvalError::Unavailable(format!(
                        "no result for key {:016x}",
                        k.digest()
                    )))
                })
            })
            .collect()
    }

    /// Results for `batch` in batch order: cached ones from the cache, the
    /// rest (each distinct key once, in order of first appearance) from
    /// `evaluator`. An evaluator that returns the wrong number of results
    /// leaves the missing ones [`EvalError::Unavailable`].
    pub fn evaluate<E: Evaluator + ?Sized>(
        &mut self,
        evaluator: &E,
        batch: &[Chromosome],
    ) -> Vec<Evaluation> {
        self.evaluate_at(evaluator, &evaluator.settings(), batch)
    }

    /// As [`FitnessCache::evaluate`], under `settings` (keyed by them).
    pub fn evaluate_at<E: Evaluator + ?Sized>(
        &mut self,
        evaluator: &E,
        settings: &EstimatorSettings,
        batch: &[Chromosome],
    ) -> Vec<Evaluation> {
        let keys: Vec<EvalKey> = batch.iter().map(|c| c.key(settings)).collect();
        let mut todo: Vec<usize> = Vec::new();
        let mut queued: HashMap<&EvalKey, ()> = HashMap::new();
        for (i, k) in keys.iter().enumerate() {
            if !self.entries.contains_key(k) && queued.insert(k, ()).is_none() {
                todo.push(i);
            }
        }
        let requests: Vec<Chromosome> = todo.iter().map(|&i| batch[i].clone()).collect();
        let mut fresh: HashMap<EvalKey, Evaluation> = HashMap::new();
        if !requests.is_empty() {
            self.evaluations += requests.len();
            let results = evaluator.evaluate_at(settings, &requests);
            for (&i, r) in todo.iter().zip(results) {
                fresh.insert(keys[i].clone(), r);
            }
        }
        let out = keys
            .iter()
            .map(|k| {
                self.entries
                    .get(k)
                    .or_else(|| fresh.get(k))
                    .cloned()
                    .unwrap_or_else(|| {
                        Err(EvalError::Unavailable(
                            "evaluator returned too few results".to_string(),
                        ))
                    })
            })
            .collect();
        for (k, r) in fresh {
            self.insert(k, r);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_kinematics::TaskKind;
    use std::cell::Cell;

    struct Counting {
        calls: Cell<usize>,
    }

    impl Evaluator for Counting {
        fn settings(&self) -> EstimatorSettings {
            EstimatorSettings::for_task(TaskKind::PlanarPosition)
        }
        fn evaluate_at(&self, _: &EstimatorSettings, batch: &[Chromosome]) -> Vec<Evaluation> {
            self.calls.set(self.calls.get() + batch.len());
            batch
                .iter()
                .map(|c| {
                    Ok(FitnessRecord {
                        s_f: c.genes[0],
                        s_0max: 1.0,
                        ratio: c.genes[0],
                    })
                })
                .collect()
        }
    }

    #[test]
    fn identical_chromosomes_are_evaluated_once() {
        let e = Counting {
            calls: Cell::new(0),
        };
        let mut cache = FitnessCache::new();
        let a = Chromosome::new(vec![0.25]);
        let b = Chromosome::new(vec![0.5]);
        let r = cache.evaluate(&e, &[a.clone(), b.clone(), a.clone()]);
        assert_eq!(e.calls.get(), 2);
        assert_eq!(fitness_of(&r[2]), 0.25);
        cache.evaluate(&e, &[b, a]);
        assert_eq!(e.calls.get(), 2);
        assert_eq!(cache.evaluations(), 2);
    }

    #[test]
    fn out_of_order_duplicate_results_assemble_by_key() {
        let s = EstimatorSettings::for_task(TaskKind::PlanarPosition);
        let keys: Vec<EvalKey> = [0.1, 0.2, 0.3]
            .iter()
            .map(|&g| Chromosome::new(vec![g]).key(&s))
            .collect();
        let rec = |r| {
            Ok(FitnessRecord {
                s_f: r,
                s_0max: 1.0,
                ratio: r,
            })
        };
        let arrived = vec![
            (keys[2].clone(), rec(0.3)),
            (keys[0].clone(), rec(0.1)),
            (keys[2].clone(), rec(0.3)),
        ];
        let out = FitnessCache::assemble(&keys, arrived);
        assert_eq!(fitness_of(&out[0]), 0.1);
        assert!(matches!(out[1], Err(EvalError::Unavailable(_))));
        assert_eq!(fitness_of(&out[2]), 0.3);
    }

    #[test]
    fn undecodable_robot_gets_fitness_zero_with_the_error() {
        let space = crate::GeneSpace::new(3, TaskKind::PlanarPosition).unwrap();
        let e = RayonEvaluator::new(space, EstimatorSettings::for_task(TaskKind::PlanarPosition));
        let zero_reach = Chromosome::new(vec![0.0; 8]);
        let wrong_len = Chromosome::new(vec![0.0; 3]);
        let r = e.evaluate(&[zero_reach, wrong_len]);
        assert!(matches!(&r[0], Err(EvalError::Decode(m)) if m.contains("reach")));
        assert!(matches!(&r[1], Err(EvalError::Decode(m)) if m.contains("expected 8")));
        assert_eq!(fitness_of(&r[0]), 0.0);
    }

    #[test]
    fn random_spatial_designs_evaluate_without_panicking() {
        let space = crate::GeneSpace::new(4, TaskKind::SpatialPosition).unwrap();
        let settings = EstimatorSettings {
            grid: 0.5,
            ..EstimatorSettings::for_task(TaskKind::SpatialPosition)
        };
        let e = RayonEvaluator::new(space.clone(), settings);
        let mut rng = crate::rng::stream(1, 0, crate::rng::Purpose::Uniform);
        let batch: Vec<Chromosome> = (0..4).map(|_| space.sample_uniform(&mut rng)).collect();
        for r in e.evaluate(&batch) {
            let f = fitness_of(&r);
            assert!((0.0..=1.0).contains(&f), "{r:?}");
        }
    }
}
