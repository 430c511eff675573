//! The driver of one job: the GA loop with the farm's evaluator, each
//! finished generation stored before the next starts, the result files at
//! the end, the final state and the `Finished` event. A job resumed after a
//! restart starts from its last stored generation; since the GA's random
//! streams depend only on the job seed and the generation, it ends exactly
//! where an uninterrupted run would.

use super::events::{event_generation, job_to_proto};
use super::farm_evaluator::{evaluate_on_farm, FarmEvaluator};
use super::{format_of, parse_job, JobContext, JobError, JobHandle};
use crate::convert::robot_to_proto;
use crate::job_state::JobState;
use crate::proto;
use crate::store::{JobRow, StoreError};
use ftw_designer::{panic_message, Designer, FitnessRecord, Phase, StoppableManifoldSeeder};
use ftw_workspace::{EstimatorSettings, Robot};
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
fn drive(ctx: &JobContext, handle: &JobHandle, row: &JobRow) -> Result<bool, JobError> {
    let job = parse_job(&row.spec, format_of(&row.format))?;
    let mut designer = Designer::new(job.space.clone(), job.ga, job.seed)?
        .with_seeder(Box::new(StoppableManifoldSeeder::new(handle.cancel_flag())));
    let resumed = ctx.store.last_generation(&row.id)?;
    let resumed_generation = resumed.as_ref().map(|s| s.generation);
    if let Some(state) = resumed {
        tracing::info!(job = %row.id, generation = state.generation, "resuming job");
        designer = designer.resume(state)?;
    } else {
        tracing::info!(job = %row.id, "starting job");
    }
    if !ctx.store.set_state(&row.id, JobState::Running, "")? {
        // Cancelled between its start and here: the final state stays.
        return Ok(false);
    }
    ctx.store.set_phase(&row.id, "search")?;
    let evaluator = FarmEvaluator::new(&row.id, &job, ctx, handle)?;
    // The schedule's first generations, at the screening fidelity.
    let screener = FarmEvaluator::at_settings(
        &row.id,
        &job,
        ftw_designer::screening_settings(&job.estimator),
        ctx,
        handle,
    )?;
    let screening = job.ga.screening_generations as u64;
    if screening > 0 && resumed_generation.is_none_or(|g| g + 1 < screening) {
        ctx.store.set_phase(&row.id, "screening")?;
    }
    // The re-ranking's evaluator, at the verification fidelity.
    let fine = ftw_designer::verification_settings(&job.estimator, job.space.task().is_planar());
    let verifier = FarmEvaluator::at_settings(&row.id, &job, fine, ctx, handle)?;
    let max = job.ga.max_generations as u64;
    let pose = job.space.task().has_orientation();
    let fine_text = ftw_report::fidelity_text(&fine, pose);
    let mut store_error = None;
    let mut on_phase = |phase: Phase| {
        announce(
            ctx,
            handle,
            &row.id,
            ftw_report::phase_note(phase, &fine_text),
        )
    };
    let result = designer.run_verified(
        &evaluator,
        &verifier,
        Some(&screener),
        |state| {
            if handle.cancelled() {
                return ControlFlow::Break(());
            }
            match while_disk_full(&row.id, handle, || {
                ctx.store.save_generation(&row.id, state)
            }) {
                Ok(Some(())) => {}
                Ok(None) => return ControlFlow::Break(()),
                Err(e) => {
                    store_error = Some(e);
                    return ControlFlow::Break(());
                }
            }
            evaluator.set_generation(state.generation + 1);
            verifier.set_generation(state.generation + 1);
            screener.set_generation(state.generation + 1);
            if state.generation + 1 == screening {
                // The next generation is scored at the job's own fidelity.
                if let Err(e) = ctx.store.set_phase(&row.id, "search") {
                    tracing::warn!(job = %row.id, error = %e, "phase not stored");
                }
            }
            tracing::info!(
                job = %row.id,
                generation = state.generation,
                best = state.history.last().map_or(0.0, |s| s.best),
                run_best = state.best.fitness,
                "generation done"
            );
            let _ = handle.events.send(event_generation(state, max));
            ControlFlow::Continue(())
        },
        &mut on_phase,
    );
    if let Some(e) = store_error {
        return Err(e.into());
    }
    if handle.cancelled() {
        return Ok(false);
    }
    announce(
        ctx,
        handle,
        &row.id,
        ftw_report::verification_note(&fine_text),
    );
    // The files, with the two final estimates (as written, and verified at
    // a finer grid) on the workers too. The estimate's error is a `String`
    // because that is what `ftw_report::render_design` takes.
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
    // The workspace plot's map is drawn here, on the coordinator (a
    // worker answers sizes, not maps): about one more evaluation, at the
    // verification fidelity; a cancel stops it.
    let stop = handle.cancel_flag();
    let mut map = |robot: &Robot, settings: &EstimatorSettings| {
        ftw_workspace::workspace_map_until(robot, settings, true, &stop).map_err(|e| e.to_string())
    };
    let files = ftw_report::render_design(&job, &result, &mut evaluate, &mut map);
    if handle.cancelled() {
        return Ok(false);
    }
    let files = files?;
    // What was measured: the fidelity best.toml carries.
    let verification = ftw_report::fidelity_text(&files.verification, pose);
    let finished = while_disk_full(&row.id, handle, || {
        ctx.store
            .finish_job(&row.id, &files.files, files.ratio, &verification)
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
fn announce(ctx: &JobContext, handle: &JobHandle, id: &str, note: ftw_report::PhaseNote) {
    let phase = proto::PhaseEvent {
        phase: note.phase.into(),
        search_evaluations: note.search_evaluations,
        bound: note.bound,
        what: note.what,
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
                    &ctx.store, &row,
                ))),
            });
        }
    }
}

/// How often a job paused by a full disk tries its write again.
const DISK_FULL_RETRY: std::time::Duration = std::time::Duration::from_secs(1);

/// Runs a store write, waiting while the disk is full: the job pauses (it
/// stays RUNNING; the coordinator logs it, and submits answer
/// `RESOURCE_EXHAUSTED` meanwhile) and goes on by itself when space returns.
/// Nothing stored before is touched. `Ok(None)` when the job was cancelled
/// during the wait; any other store error ends it as before.
fn while_disk_full<T>(
    id: &str,
    handle: &JobHandle,
    mut write: impl FnMut() -> Result<T, StoreError>,
) -> Result<Option<T>, StoreError> {
    let mut paused: Option<std::time::Instant> = None;
    loop {
        match write() {
            Ok(v) => {
                if let Some(t) = paused {
                    tracing::warn!(job = %id, paused_seconds = t.elapsed().as_secs(), "space again: job goes on");
                }
                return Ok(Some(v));
            }
            Err(e) if e.is_disk_full() => {
                if handle.cancelled() {
                    return Ok(None);
                }
                if paused.is_none() {
                    tracing::error!(job = %id, error = %e, "the store's disk is full: job paused until space returns");
                    paused = Some(std::time::Instant::now());
                }
                std::thread::sleep(DISK_FULL_RETRY);
            }
            Err(e) => return Err(e),
        }
    }
}
