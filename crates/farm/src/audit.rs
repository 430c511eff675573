//! Results are not taken on faith: they are audited. A worker session's
//! first [`PROBATION`] results and every [`AUDIT_EVERY`]-th after them (the
//! sampling rule, [`is_audited`]) are recomputed on the coordinator exactly
//! as a worker computes them (`evaluation.rs`) and compared bit for bit
//! before they are used; a mismatch quarantines the session (its stream is
//! closed, its results of the batch are thrown away and evaluated again
//! elsewhere). Honest workers give identical bits, so an audit never
//! changes a result.

use crate::convert::evaluation_of;
use crate::dispatch::{Delivery, Dispatcher};
use crate::evaluation::evaluate_task;
use crate::proto;
use ftw_designer::Evaluation;

/// Results a new worker session must have audited before its results are
/// only sampled: every one of its first [`PROBATION`] results.
pub const PROBATION: u64 = 4;
/// After probation, every [`AUDIT_EVERY`]-th result of a worker session is
/// audited (2%).
pub const AUDIT_EVERY: u64 = 50;

/// True when the delivery is to be audited before its answer is used: its
/// session's first [`PROBATION`] results and every [`AUDIT_EVERY`]-th.
pub(crate) fn is_audited(delivery: &Delivery) -> bool {
    let n = delivery.accepted;
    // `checked_rem`, not `is_multiple_of`: that needs Rust 1.87, FTW 1.85.
    n <= PROBATION || n.checked_rem(AUDIT_EVERY) == Some(0)
}

/// The evaluation of `robot` under `settings`, as a worker computes it.
fn recompute(robot: &proto::Robot, settings: proto::EstimatorSettings) -> Evaluation {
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
fn same_bits(a: &Evaluation, b: &Evaluation) -> bool {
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

/// Audits a delivery if the sampling rule picks it; on a mismatch
/// quarantines its worker and returns false (the answer must not be used).
pub(crate) fn accept(
    dispatcher: &Dispatcher,
    delivery: &Delivery,
    robot: &proto::Robot,
    settings: proto::EstimatorSettings,
) -> bool {
    if !is_audited(delivery) {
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
            "its answer {:?} differs from the coordinator's audit {:?}",
            delivery.evaluation, truth
        ),
    );
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probation_then_a_two_percent_sample_is_audited() {
        let marks: Vec<bool> = (1..=200)
            .map(|accepted| {
                is_audited(&Delivery {
                    tag: 0,
                    evaluation: Err(ftw_designer::EvalError::Estimate(String::new())),
                    worker: 1,
                    accepted,
                })
            })
            .collect();
        assert!(marks[..PROBATION as usize].iter().all(|&v| v), "probation");
        let sampled = marks[PROBATION as usize..].iter().filter(|&&v| v).count();
        assert_eq!(sampled, 4, "every 50th of results 5..=200");
    }
}
