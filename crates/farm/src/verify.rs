//! Results are not taken on faith: a worker session's first
//! [`PROBATION`](crate::dispatch::PROBATION) results and every
//! [`VERIFY_EVERY`](crate::dispatch::VERIFY_EVERY)-th after them are
//! recomputed on the coordinator exactly as a worker computes them
//! (`worker::evaluate_task`) and compared bit for bit before they are used;
//! a mismatch quarantines the session (its stream is closed, its results of
//! the batch are thrown away and evaluated again elsewhere). Honest workers
//! give identical bits, so checking never changes a result.

use crate::dispatch::{evaluation_of, Delivery, Dispatcher};
use crate::proto;
use crate::worker::evaluate_task;
use ftw_designer::Evaluation;

/// The evaluation of `robot` under `settings`, as a worker computes it.
pub(crate) fn recompute(robot: &proto::Robot, settings: proto::EstimatorSettings) -> Evaluation {
    let task = proto::Task {
        task_id: 0,
        job_id: String::new(),
        generation: 0,
        robot: Some(robot.clone()),
        settings: Some(settings),
    };
    evaluation_of(evaluate_task(&task))
}

/// True when two evaluations are the same to the last bit.
pub(crate) fn same_bits(a: &Evaluation, b: &Evaluation) -> bool {
    match (a, b) {
        (Ok(x), Ok(y)) => {
            x.s_f.to_bits() == y.s_f.to_bits()
                && x.s_0max.to_bits() == y.s_0max.to_bits()
                && x.ratio.to_bits() == y.ratio.to_bits()
        }
        (Err(x), Err(y)) => x == y,
        _ => false,
    }
}

/// Checks a delivery marked for checking; on a mismatch quarantines its
/// worker and returns false (the answer must not be used).
pub(crate) fn accept(
    dispatcher: &Dispatcher,
    delivery: &Delivery,
    robot: &proto::Robot,
    settings: proto::EstimatorSettings,
) -> bool {
    if !delivery.verify {
        return true;
    }
    let truth = recompute(robot, settings);
    if same_bits(&truth, &delivery.evaluation) {
        return true;
    }
    metrics::counter!("ftw_workers_quarantined_total").increment(1);
    dispatcher.quarantine(
        delivery.worker,
        &format!(
            "its answer {:?} differs from the coordinator's check {:?}",
            delivery.evaluation, truth
        ),
    );
    false
}
