//! A job's wire form ([`job_to_proto`]) and its events: one per finished
//! generation, `Refining` before the final estimates, `Finished` at the
//! end. A watcher that comes late gets the stored history first
//! ([`history_events`]), rebuilt from the last stored generation, so live
//! and replayed events agree.

use crate::convert::job_state_to_proto;
use crate::job_state::JobState;
use crate::proto;
use crate::store::{JobRow, JobStore};
use ftw_designer::GenerationState;

/// The wire form of a stored job with its evaluation count.
pub(crate) fn job_message(row: &JobRow, evaluations: u64) -> proto::Job {
    proto::Job {
        id: row.id.clone(),
        name: row.name.clone(),
        state: job_state_to_proto(row.state) as i32,
        seed: row.seed,
        generations_done: row.generations_done,
        max_generations: row.max_generations,
        best_fitness: row.best_fitness,
        error: row.error.clone(),
        created_unix: row.created,
        updated_unix: row.updated,
        evaluations,
        ratio: row.verified.as_ref().map(|v| v.ratio),
        verification: row
            .verified
            .as_ref()
            .map_or(String::new(), |v| v.fidelity.clone()),
        phase: if row.state == JobState::Running {
            row.phase.clone()
        } else {
            String::new()
        },
        // The job thread's estimate; see `job_reply`.
        time_left: None,
    }
}

/// The wire form of a stored job.
pub(crate) fn job_to_proto(store: &dyn JobStore, row: &JobRow) -> proto::Job {
    let evaluations = store.evaluation_count(&row.id).unwrap_or(0);
    job_message(row, evaluations)
}

pub(super) fn event_generation(
    state: &GenerationState,
    max: u64,
    time_left: Option<proto::TimeLeft>,
) -> proto::JobEvent {
    let last = state.history.last();
    proto::JobEvent {
        event: Some(proto::job_event::Event::Generation(
            proto::GenerationEvent {
                generation: state.generation,
                best: last.map_or(0.0, |s| s.best),
                mean: last.map_or(0.0, |s| s.mean),
                run_best: state.best.fitness,
                max_generations: max,
                time_left,
            },
        )),
    }
}

/// The events that replay a job's stored history (for a late watcher).
pub(crate) fn history_events(store: &dyn JobStore, row: &JobRow) -> Vec<proto::JobEvent> {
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
                        // History is replayed without the time left it had.
                        time_left: None,
                    },
                )),
            }
        })
        .collect()
}
