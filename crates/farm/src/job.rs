//! One design job on the farm: the GA of `ftw-designer`, fitness from the
//! workers, every finished generation in the store.

use crate::convert::{robot_to_proto, settings_to_proto};
use crate::dispatch::{Dispatcher, TaskSpec};
use crate::proto;
use crate::store::{gene_key, JobRow, JobState, Store, StoreError};
use ftw_designer::{
    Chromosome, Designer, EvalError, Evaluation, Evaluator, FitnessRecord, GeneSpace,
    GenerationState, ManifoldSeeder,
};
use ftw_spec::{DesignJob, Format};
use ftw_workspace::{EstimatorSettings, Robot};
use std::collections::HashMap;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::broadcast;

/// What the job threads share with the services.
pub struct JobContext {
    /// The durable store.
    pub store: Arc<Store>,
    /// The task dispatcher.
    pub dispatcher: Arc<Dispatcher>,
}

/// A running job's controls: its cancel flag and its event channel (for
/// `WatchJob`).
pub struct JobHandle {
    /// Set by `CancelJob`.
    pub cancel: AtomicBool,
    /// Per-generation and final events.
    pub events: broadcast::Sender<proto::JobEvent>,
}

impl JobHandle {
    /// A handle with no watchers yet.
    pub fn new() -> JobHandle {
        JobHandle {
            cancel: AtomicBool::new(false),
            events: broadcast::channel(1024).0,
        }
    }

    /// True once the job was cancelled.
    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::SeqCst)
    }
}

impl Default for JobHandle {
    fn default() -> Self {
        JobHandle::new()
    }
}

/// Parses and validates a job spec as `ftw design` does; the error names the
/// field.
pub fn parse_job(spec: &str, format: Format) -> Result<DesignJob, String> {
    ftw_spec::parse_job(spec, format)
        .and_then(|j| j.validate())
        .map_err(|e| e.to_string())
}

/// The stored format name of a spec.
pub fn format_name(format: Format) -> &'static str {
    match format {
        Format::Json => "json",
        _ => "toml",
    }
}

/// The format of a stored format name.
pub fn format_of(name: &str) -> Format {
    if name == "json" {
        Format::Json
    } else {
        Format::Toml
    }
}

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
    let mut pending: HashMap<usize, proto::Robot> = robots.into_iter().collect();
    let mut done = HashMap::new();
    while !pending.is_empty() {
        if cancel() {
            return None;
        }
        let (tx, rx) = mpsc::channel();
        let tasks = pending
            .iter()
            .map(|(&tag, r)| TaskSpec {
                tag,
                robot: r.clone(),
            })
            .collect();
        dispatcher.submit(job_id, generation, settings_to_proto(settings), tasks, tx);
        loop {
            if cancel() {
                dispatcher.cancel_job(job_id);
                return None;
            }
            match rx.recv_timeout(Duration::from_millis(200)) {
                Ok((tag, e)) => {
                    if pending.remove(&tag).is_some() {
                        on_result(tag, &e);
                        done.insert(tag, e);
                    }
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
    Some(done)
}

/// The GA's evaluator on the farm: answers from the job's stored
/// evaluations first, decodes the rest and sends them to the workers, and
/// waits for all of them (a lost worker's tasks are re-leased by the
/// dispatcher). Results are stored as they arrive, so a restarted
/// coordinator re-evaluates nothing it had.
pub struct FarmEvaluator<'a> {
    job_id: String,
    space: GeneSpace,
    settings: EstimatorSettings,
    ctx: &'a JobContext,
    handle: &'a JobHandle,
    cache: Mutex<HashMap<String, Evaluation>>,
    generation: AtomicU64,
}

impl<'a> FarmEvaluator<'a> {
    /// The evaluator of job `job_id`, with its stored evaluations loaded.
    pub fn new(
        job_id: &str,
        job: &DesignJob,
        ctx: &'a JobContext,
        handle: &'a JobHandle,
    ) -> Result<FarmEvaluator<'a>, StoreError> {
        let cache = ctx.store.evaluations(job_id)?;
        Ok(FarmEvaluator {
            job_id: job_id.to_string(),
            space: job.space.clone(),
            settings: job.estimator,
            ctx,
            handle,
            cache: Mutex::new(cache),
            generation: AtomicU64::new(0),
        })
    }

    fn save(&self, fresh: &[(String, Evaluation)]) {
        if let Err(e) = self.ctx.store.save_evaluations(&self.job_id, fresh) {
            tracing::error!(job = %self.job_id, error = %e, "evaluations not stored");
        }
    }
}

impl Evaluator for FarmEvaluator<'_> {
    fn settings(&self) -> EstimatorSettings {
        self.settings
    }

    fn evaluate(&self, batch: &[Chromosome]) -> Vec<Evaluation> {
        let keys: Vec<String> = batch.iter().map(|c| gene_key(&c.genes)).collect();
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
        let answered = evaluate_on_farm(
            &self.ctx.dispatcher,
            &self.job_id,
            generation,
            &self.settings,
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

fn job_message(row: &JobRow, evaluations: u64) -> proto::Job {
    proto::Job {
        id: row.id.clone(),
        name: row.name.clone(),
        state: match row.state {
            JobState::Queued => proto::JobState::Queued,
            JobState::Running => proto::JobState::Running,
            JobState::Succeeded => proto::JobState::Succeeded,
            JobState::Failed => proto::JobState::Failed,
            JobState::Cancelled => proto::JobState::Cancelled,
        } as i32,
        seed: row.seed,
        generations_done: row.generations_done,
        max_generations: row.max_generations,
        best_fitness: row.best_fitness,
        error: row.error.clone(),
        created_unix: row.created,
        updated_unix: row.updated,
        evaluations,
    }
}

/// The wire form of a stored job.
pub fn job_to_proto(store: &Store, row: &JobRow) -> proto::Job {
    let evaluations = store.evaluation_count(&row.id).unwrap_or(0);
    job_message(row, evaluations)
}

fn event_generation(state: &GenerationState, max: u64) -> proto::JobEvent {
    let last = state.history.last();
    proto::JobEvent {
        event: Some(proto::job_event::Event::Generation(
            proto::GenerationEvent {
                generation: state.generation,
                best: last.map_or(0.0, |s| s.best),
                mean: last.map_or(0.0, |s| s.mean),
                run_best: state.best.fitness,
                max_generations: max,
            },
        )),
    }
}

/// Runs (or resumes) a job to its end on the calling thread: the GA loop,
/// the result files, the final state in the store and the final event.
pub fn run_job(ctx: &JobContext, handle: &JobHandle, row: &JobRow) {
    let id = row.id.clone();
    // A bug must fail the job, not leave it running forever.
    let outcome =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| drive(ctx, handle, row)))
            .unwrap_or_else(|p| {
                let msg = p
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| p.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "panic".into());
                Err(format!("internal error: {msg}"))
            });
    let state = match &outcome {
        Ok(true) => None,
        Ok(false) => Some((JobState::Cancelled, String::new())),
        Err(e) => Some((JobState::Failed, e.clone())),
    };
    if let Some((state, error)) = &state {
        if *state == JobState::Failed {
            tracing::error!(job = %id, error = %error, "job failed");
        }
        if let Err(e) = ctx.store.set_state(&id, *state, error) {
            tracing::error!(job = %id, error = %e, "job state not stored");
        }
    }
    if let Ok(Some(row)) = ctx.store.job(&id) {
        let _ = handle.events.send(proto::JobEvent {
            event: Some(proto::job_event::Event::Finished(job_to_proto(
                &ctx.store, &row,
            ))),
        });
    }
}

/// `Ok(true)` when the job succeeded, `Ok(false)` when it was cancelled.
fn drive(ctx: &JobContext, handle: &JobHandle, row: &JobRow) -> Result<bool, String> {
    let job = parse_job(&row.spec, format_of(&row.format))?;
    let mut designer = Designer::new(job.space.clone(), job.ga, job.seed)
        .map_err(|e| e.to_string())?
        .with_seeder(Box::new(ManifoldSeeder));
    let resumed = ctx
        .store
        .last_generation(&row.id)
        .map_err(|e| e.to_string())?;
    if let Some(state) = resumed {
        tracing::info!(job = %row.id, generation = state.generation, "resuming job");
        designer = designer.resume(state).map_err(|e| e.to_string())?;
    } else {
        tracing::info!(job = %row.id, "starting job");
    }
    ctx.store
        .set_state(&row.id, JobState::Running, "")
        .map_err(|e| e.to_string())?;
    let evaluator = FarmEvaluator::new(&row.id, &job, ctx, handle).map_err(|e| e.to_string())?;
    let max = job.ga.max_generations as u64;
    let mut store_error = None;
    let result = designer.run(&evaluator, |state| {
        if handle.cancelled() {
            return ControlFlow::Break(());
        }
        if let Err(e) = ctx.store.save_generation(&row.id, state) {
            store_error = Some(e.to_string());
            return ControlFlow::Break(());
        }
        evaluator
            .generation
            .store(state.generation + 1, Ordering::Relaxed);
        tracing::info!(
            job = %row.id,
            generation = state.generation,
            best = state.history.last().map_or(0.0, |s| s.best),
            run_best = state.best.fitness,
            "generation done"
        );
        let _ = handle.events.send(event_generation(state, max));
        let last = state.generation + 1 >= max || state.stall >= job.ga.stall_generations;
        if last && job.ga.refine_max_evaluations > 0 {
            if let Ok(Some(row)) = ctx.store.job(&row.id) {
                let _ = handle.events.send(proto::JobEvent {
                    event: Some(proto::job_event::Event::Refining(job_to_proto(
                        &ctx.store, &row,
                    ))),
                });
            }
        }
        ControlFlow::Continue(())
    });
    if let Some(e) = store_error {
        return Err(e);
    }
    if handle.cancelled() {
        return Ok(false);
    }
    // The files, with the two final estimates (as written, and verified at
    // a finer grid) on the workers too.
    let mut evaluate = |robot: &Robot, settings: &EstimatorSettings| {
        let answer = evaluate_on_farm(
            &ctx.dispatcher,
            &row.id,
            max,
            settings,
            vec![(0, robot_to_proto(robot))],
            &|| handle.cancelled(),
            &mut |_, _| {},
        );
        match answer.and_then(|mut a| a.remove(&0)) {
            Some(Ok(r)) => Ok::<FitnessRecord, String>(r),
            Some(Err(e)) => Err(e.to_string()),
            None => Err("job cancelled".to_string()),
        }
    };
    let files = ftw_report::render_design(&job, &result, &mut evaluate);
    if handle.cancelled() {
        return Ok(false);
    }
    let files = files.map_err(|e| e.to_string())?;
    ctx.store
        .finish_job(&row.id, &files.files)
        .map_err(|e| e.to_string())?;
    tracing::info!(job = %row.id, best = result.best.fitness, "job succeeded");
    Ok(true)
}

/// The events that replay a job's stored history (for a late watcher).
pub fn history_events(store: &Store, row: &JobRow) -> Vec<proto::JobEvent> {
    let Ok(Some(last)) = store.last_generation(&row.id) else {
        return Vec::new();
    };
    let mut run_best = 0.0f64;
    last.history
        .iter()
        .map(|s| {
            run_best = run_best.max(s.best);
            proto::JobEvent {
                event: Some(proto::job_event::Event::Generation(
                    proto::GenerationEvent {
                        generation: s.generation,
                        best: s.best,
                        mean: s.mean,
                        run_best,
                        max_generations: row.max_generations,
                    },
                )),
            }
        })
        .collect()
}

/// Every job that was running when the coordinator stopped, resumed on
/// threads of their own; returns their handles.
pub fn resume_unfinished(
    ctx: &Arc<JobContext>,
) -> Result<Vec<(String, Arc<JobHandle>)>, StoreError> {
    let mut out = Vec::new();
    for row in ctx.store.unfinished_jobs()? {
        let handle = Arc::new(JobHandle::new());
        spawn_job(ctx.clone(), handle.clone(), row.clone());
        out.push((row.id, handle));
    }
    Ok(out)
}

/// Runs a job on a thread of its own.
pub fn spawn_job(ctx: Arc<JobContext>, handle: Arc<JobHandle>, row: JobRow) {
    let name = format!("ftw-{}", row.id);
    let spawned = std::thread::Builder::new()
        .name(name)
        .spawn(move || run_job(&ctx, &handle, &row));
    if let Err(e) = spawned {
        tracing::error!(error = %e, "cannot start a job thread");
    }
}
