//! The driver of one job: the GA loop with the farm's evaluator, each
//! finished generation stored in order once every answer it used is
//! confirmed (`confirm.rs`; about a generation later), the result files at
//! the end, the final state and the `Finished` event. A job resumed after a
//! restart starts from its last stored generation; since the GA's random
//! streams depend only on the job seed and the generation, it ends exactly
//! where an uninterrupted run would.

use super::events::{event_generation, job_to_proto};
use super::farm_evaluator::FarmEvaluator;
use super::{parse_job, JobContext, JobError, JobHandle};
use crate::convert::{robot_to_proto, settings_to_proto};
use crate::job_state::JobState;
use crate::proto;
use crate::store::{JobRow, StoreError, Verified};
use ftw_designer::{
    panic_message, Designer, FitnessRecord, GenerationState, Observer, Phase,
    StoppableManifoldSeeder,
};
use ftw_report::Measure;
use ftw_workspace::{EstimatorSettings, Robot, WorkspaceMap};
use std::ops::ControlFlow;

/// Runs (or resumes) a job to its end on the calling thread: the GA loop,
/// the result files, the final state in the store and the final event.
pub(super) fn run_job(ctx: &JobContext, handle: &JobHandle, row: &JobRow) {
    let id = row.id.clone();
    // A bug must fail the job, not leave it running forever.
    let outcome =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| drive(ctx, handle, row)))
            .unwrap_or_else(|p| Err(JobError::Panic(panic_message(&*p))));
    let state = match &outcome {
        Ok(true) => None,
        Ok(false) => Some((JobState::Cancelled, String::new())),
        Err(e) => Some((JobState::Failed, e.to_string())),
    };
    if let Some((state, error)) = &state {
        if *state == JobState::Failed {
            tracing::error!(job = %id, error = %error, "job failed");
        }
        // A full disk or an unreachable database holds the job (and its
        // watchers) until its end is stored: a job left QUEUED or RUNNING in the store with no thread
        // would wait for a restart. (A cancelled job's end is stored by
        // the cancel itself.)
        if let Err(e) = while_paused(&id, handle, || ctx.store.set_state(&id, *state, error)) {
            tracing::error!(job = %id, error = %e, "job state not stored");
        }
    }
    if let Ok(Some(row)) = ctx.store.job(&id) {
        let _ = handle.events.send(proto::JobEvent {
            event: Some(proto::job_event::Event::Finished(job_to_proto(
                ctx.store.as_ref(),
                &row,
            ))),
        });
    }
}

/// What the farm makes of a design run's reports: each finished
/// generation sent to watchers at once and kept until every answer it used
/// is confirmed (`confirm.rs`), then stored before any later one; each
/// phase stored and announced.
struct Reporter<'a> {
    ctx: &'a JobContext,
    handle: &'a JobHandle,
    id: &'a str,
    evaluator: &'a FarmEvaluator<'a>,
    max_generations: u64,
    pose: bool,
    /// The store write that stopped the run, if one did.
    store_error: Option<StoreError>,
    /// The job's time left.
    clock: ftw_report::JobClock,
    /// Generations finished but not yet confirmed, oldest first.
    pending: Vec<GenerationState>,
    /// The last generation stored: where a rewind starts again.
    committed: Option<GenerationState>,
    /// The run stopped to go back to `committed` (a quarantine threw away
    /// answers it used).
    rewind: bool,
}

impl Reporter<'_> {
    /// Stores every pending generation whose answers are all confirmed,
    /// oldest first; `Break` when the store stopped the run or the job was
    /// cancelled during a pause. (Its event went out when it finished:
    /// [`Reporter::announce_generation`].)
    fn commit_confirmed(&mut self) -> ControlFlow<()> {
        while let Some(first) = self.pending.first() {
            if self
                .evaluator
                .oldest_unconfirmed()
                .is_some_and(|g| g <= first.generation)
            {
                break;
            }
            let state = self.pending.remove(0);
            match while_paused(self.id, self.handle, || {
                self.ctx.store.save_generation(self.id, &state)
            }) {
                Ok(Some(())) => {}
                Ok(None) => return ControlFlow::Break(()),
                Err(e) => {
                    self.store_error = Some(e);
                    return ControlFlow::Break(());
                }
            }
            tracing::debug!(job = %self.id, generation = state.generation, "generation confirmed and stored");
            self.committed = Some(state);
        }
        ControlFlow::Continue(())
    }

    /// Times, logs and announces a generation as it finishes, before its
    /// answers are confirmed, so that progress shows at once; a rewind
    /// (a liar's answers thrown away) announces the generations after the
    /// last confirmed one again as they are run again.
    fn announce_generation(&mut self, state: &GenerationState) {
        let now = std::time::Instant::now();
        let (sent, waited) = self.evaluator.sent();
        self.clock.generation(state, sent, waited, now);
        let eta = self.clock.eta(now);
        self.handle.set_time_left(eta);
        tracing::info!(
            job = %self.id,
            generation = state.generation,
            best = state.history.last().map_or(0.0, |s| s.best),
            run_best = state.best.fitness,
            "generation done"
        );
        let _ = self.handle.events.send(event_generation(
            state,
            self.max_generations,
            eta.map(super::time_left_proto),
        ));
    }
}

impl Observer for Reporter<'_> {
    fn generation(&mut self, state: &GenerationState) -> ControlFlow<()> {
        if self.handle.cancelled() {
            return ControlFlow::Break(());
        }
        // The rechecks of the generations before: what they confirmed is
        // stored; a liar they (or anyone) found sends the run back.
        if self.evaluator.settle() {
            self.rewind = true;
            return ControlFlow::Break(());
        }
        self.announce_generation(state);
        self.pending.push(state.clone());
        self.evaluator.launch_confirmations();
        self.evaluator.set_generation(state.generation + 1);
        self.commit_confirmed()
    }

    fn phase(&mut self, phase: Phase) {
        let now = std::time::Instant::now();
        self.clock.phase(phase, now);
        let eta = self.clock.eta(now);
        self.handle.set_time_left(eta);
        match ftw_report::phase_note(phase, self.pose) {
            // The generations' own phases are shown in GetJob only.
            None => {
                if let Err(e) = self.ctx.store.set_phase(self.id, phase.name()) {
                    tracing::warn!(job = %self.id, error = %e, "phase not stored");
                }
            }
            // A cancelled job is not verified.
            Some(_) if self.handle.cancelled() => {}
            Some(note) => announce(
                self.ctx,
                self.handle,
                self.id,
                note,
                eta.map(super::time_left_proto),
            ),
        }
    }
}

/// How the farm measures a finished design for its files: the two final
/// estimates (as written, and at the verification fidelity) and the
/// workspace plot's map, all computed here on the coordinator, so that the
/// sizes a result states are the coordinator's own and not a worker's
/// (about three evaluations, at most [`crate::RECHECK_MAX_RUNNING`] at once
/// with the audit's rechecks); a cancel stops the map.
struct OnTheFarm<'a> {
    handle: &'a JobHandle,
}

impl Measure for OnTheFarm<'_> {
    fn sizes(
        &mut self,
        robot: &Robot,
        settings: &EstimatorSettings,
    ) -> Result<FitnessRecord, String> {
        if self.handle.cancelled() {
            return Err("job cancelled".to_string());
        }
        crate::audit::compute_here(&robot_to_proto(robot), settings_to_proto(settings))
            .map_err(|e| e.to_string())
    }

    fn map(&mut self, robot: &Robot, settings: &EstimatorSettings) -> Result<WorkspaceMap, String> {
        let stop = self.handle.cancel_flag();
        ftw_workspace::workspace_map_until(robot, settings, true, &stop).map_err(|e| e.to_string())
    }
}

/// `Ok(true)` when the job succeeded, `Ok(false)` when it was cancelled.
fn drive(ctx: &JobContext, handle: &JobHandle, row: &JobRow) -> Result<bool, JobError> {
    let job = parse_job(&row.spec, row.format)?;
    // The GA from a stored generation, or from the start.
    let designer_from = |state: Option<GenerationState>| -> Result<Designer, JobError> {
        let designer = Designer::new(job.space.clone(), job.ga, job.seed)?
            .with_seeder(Box::new(StoppableManifoldSeeder::new(handle.cancel_flag())));
        Ok(match state {
            Some(state) => designer.resume(state)?,
            None => designer,
        })
    };
    // A job started (or resumed) while the database is unreachable waits.
    let Some(last) = while_paused(&row.id, handle, || ctx.store.last_generation(&row.id))? else {
        return Ok(false);
    };
    match &last {
        Some(state) => {
            tracing::info!(job = %row.id, generation = state.generation, "resuming job")
        }
        None => tracing::info!(job = %row.id, "starting job"),
    }
    // A job stored as the disk filled waits here, QUEUED, for space (or for
    // the database).
    let started = while_paused(&row.id, handle, || {
        ctx.store.set_state(&row.id, JobState::Running, "")
    })?;
    if started != Some(true) {
        // Cancelled between its start and here: the final state stays.
        return Ok(false);
    }
    let Some(evaluator) = while_paused(&row.id, handle, || {
        FarmEvaluator::new(&row.id, &job, ctx, handle)
    })?
    else {
        return Ok(false);
    };
    let max = job.ga.max_generations as u64;
    let pose = job.space.task().has_orientation();
    let mut reporter = Reporter {
        ctx,
        handle,
        id: &row.id,
        evaluator: &evaluator,
        max_generations: max,
        pose,
        store_error: None,
        clock: ftw_report::JobClock::new(
            &job.ga,
            job.space.free_count(),
            row.generations_done,
            std::time::Instant::now(),
        ),
        pending: Vec::new(),
        committed: last,
        rewind: false,
    };
    // The run, gone back to its last confirmed generation as often as a
    // quarantine throws away answers it used; it ends once everything it
    // used is confirmed.
    let result = loop {
        let from = reporter.committed.clone();
        evaluator.set_generation(from.as_ref().map_or(0, |s| s.generation + 1));
        let result = designer_from(from)?.run(&evaluator, &mut reporter);
        if let Some(e) = reporter.store_error.take() {
            return Err(e.into());
        }
        if handle.cancelled() {
            return Ok(false);
        }
        let back = std::mem::take(&mut reporter.rewind) | evaluator.take_rewind();
        if !back && evaluator.confirm_all() {
            // Everything confirmed: the generations still held are stored.
            if reporter.commit_confirmed().is_break() {
                if let Some(e) = reporter.store_error.take() {
                    return Err(e.into());
                }
                return Ok(false);
            }
            break result;
        }
        evaluator.take_rewind();
        reporter.pending.clear();
        metrics::counter!("ftw_job_rewinds_total").increment(1);
        tracing::warn!(
            job = %row.id,
            generation = reporter.committed.as_ref().map(|s| s.generation),
            "job goes back to its last confirmed generation"
        );
    };
    let mut measure = OnTheFarm { handle };
    let files = ftw_report::render_design(&job, &result, &mut measure);
    if handle.cancelled() {
        return Ok(false);
    }
    let files = files?;
    // What was measured: the fidelity best.toml carries.
    let verification = ftw_report::fidelity_text(&files.verification, pose);
    let finished = while_paused(&row.id, handle, || {
        ctx.store.finish_job(
            &row.id,
            &files.files,
            &Verified {
                ratio: files.ratio,
                fidelity: verification.clone(),
            },
        )
    })?;
    if finished != Some(true) {
        // Cancelled while the files were rendered.
        return Ok(false);
    }
    tracing::info!(
        job = %row.id,
        ratio = files.ratio,
        verification = %verification,
        search_fitness = result.best.fitness,
        "job succeeded"
    );
    Ok(true)
}

/// A phase after the generations starts: stored (GetJob shows it while the
/// job runs) and sent to watchers; refinement also as `Refining`, as
/// before phases existed.
fn announce(
    ctx: &JobContext,
    handle: &JobHandle,
    id: &str,
    note: ftw_report::PhaseNote,
    time_left: Option<proto::TimeLeft>,
) {
    let phase = proto::PhaseEvent {
        phase: note.phase.into(),
        search_evaluations: note.search_evaluations,
        bound: note.bound,
        what: note.what,
        time_left,
    };
    tracing::info!(job = %id, phase = %phase.phase, what = %phase.what, "phase");
    if let Err(e) = ctx.store.set_phase(id, &phase.phase) {
        tracing::warn!(job = %id, error = %e, "phase not stored");
    }
    let refining = phase.phase == "refinement";
    let _ = handle.events.send(proto::JobEvent {
        event: Some(proto::job_event::Event::Phase(phase)),
    });
    if refining {
        if let Ok(Some(row)) = ctx.store.job(id) {
            let _ = handle.events.send(proto::JobEvent {
                event: Some(proto::job_event::Event::Refining(job_to_proto(
                    ctx.store.as_ref(),
                    &row,
                ))),
            });
        }
    }
}

/// How often a job paused by a full disk or an unreachable database tries
/// its store call again.
const PAUSE_RETRY: std::time::Duration = std::time::Duration::from_secs(1);

/// Runs a store call, waiting while the store pauses jobs
/// ([`StoreError::pauses_jobs`]: the disk is full, or the database cannot
/// be reached): the job pauses (it stays RUNNING; the coordinator logs it,
/// and submits answer `RESOURCE_EXHAUSTED` or `UNAVAILABLE` meanwhile) and
/// goes on by itself when space or the database returns. Nothing stored
/// before is touched. `Ok(None)` when the job was cancelled during the
/// wait; any other store error ends it as before.
fn while_paused<T>(
    id: &str,
    handle: &JobHandle,
    mut call: impl FnMut() -> Result<T, StoreError>,
) -> Result<Option<T>, StoreError> {
    let mut paused: Option<std::time::Instant> = None;
    loop {
        match call() {
            Ok(v) => {
                if let Some(t) = paused {
                    tracing::warn!(job = %id, paused_seconds = t.elapsed().as_secs(), "the store is back: job goes on");
                }
                return Ok(Some(v));
            }
            Err(e) if e.pauses_jobs() => {
                if handle.cancelled() {
                    return Ok(None);
                }
                if paused.is_none() {
                    if e.is_disk_full() {
                        tracing::error!(job = %id, error = %e, "the store's disk is full: job paused until space returns");
                    } else {
                        tracing::error!(job = %id, error = %e, "the store's database cannot be reached: job paused until it is back");
                    }
                    paused = Some(std::time::Instant::now());
                }
                std::thread::sleep(PAUSE_RETRY);
            }
            Err(e) => return Err(e),
        }
    }
}
