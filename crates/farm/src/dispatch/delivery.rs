//! How a result reaches its submitter: a [`Delivery`] on the submitter's
//! [`Reply`] channel, a job thread's or an async call's.

use ftw_designer::Evaluation;
use std::sync::mpsc;
use tokio::sync::mpsc::UnboundedSender;

/// One result as the submitter receives it: its tag, the evaluation, the
/// worker that computed it, and how many results that worker session has
/// had accepted (this one included), for the audit's sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Delivery {
    /// The submitter's tag.
    pub tag: usize,
    /// The worker's answer.
    pub evaluation: Evaluation,
    /// The worker session that sent it.
    pub worker: u64,
    /// Who that session is (`identity.rs`).
    pub identity: std::sync::Arc<str>,
    /// The session's accepted results so far: 1 for its first.
    pub accepted: u64,
}

/// Where the result of each submitted task goes: a job thread's channel or
/// an async call's.
#[derive(Debug, Clone)]
pub enum Reply {
    /// A job thread waiting with `recv_timeout`.
    Blocking(mpsc::Sender<Delivery>),
    /// An async call (`Evaluate`) awaiting on the runtime, with no thread of
    /// its own.
    Async(UnboundedSender<Delivery>),
}

impl Reply {
    /// Delivers a result; false when nobody waits any more.
    pub(super) fn send(&self, result: Delivery) -> bool {
        match self {
            Reply::Blocking(tx) => tx.send(result).is_ok(),
            Reply::Async(tx) => tx.send(result).is_ok(),
        }
    }
}

impl From<mpsc::Sender<Delivery>> for Reply {
    fn from(tx: mpsc::Sender<Delivery>) -> Reply {
        Reply::Blocking(tx)
    }
}

impl From<UnboundedSender<Delivery>> for Reply {
    fn from(tx: UnboundedSender<Delivery>) -> Reply {
        Reply::Async(tx)
    }
}
