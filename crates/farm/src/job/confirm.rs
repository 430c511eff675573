//! What a job does with the answers it has not confirmed.
//!
//! An answer the audit did not sample (`audit.rs`) is used at once, by the
//! GA, but it is not yet believed: it is kept here with the identity of the
//! worker that gave it and the generation it was given in, and it is not
//! stored, nor is any generation that used it, until it is confirmed:
//!
//! - at the end of each generation, for each identity with unconfirmed
//!   answers in this job, [`draws`] of them (one, and one more for each
//!   [`ANSWERS_PER_DRAW`] of the set) drawn at random without repetition
//!   (from the thread's secret ChaCha stream) are recomputed on the
//!   coordinator's recheck threads, off the job's thread
//!   ([`Confirmations::launch`]); equal
//!   bits for all confirm every answer of that identity the draws were made
//!   from (its set), different bits quarantine the identity;
//! - when an identity is quarantined (by this job, another job or an
//!   `Evaluate` call), every unconfirmed answer of it is thrown away
//!   ([`Confirmations::purge`]) and the job goes back to its last confirmed
//!   generation, whose state it holds, and runs on from there: the
//!   thrown-away answers are computed again by other workers and, since the
//!   GA's streams depend only on the seed and the generation, the run is
//!   the one it would have been without the liar;
//! - before its result is written, the job confirms everything it holds
//!   ([`Confirmations::confirm_all`]), and the sizes in its files are
//!   computed on the coordinator.
//!
//! So a worker that lies on every answer it believes unchecked (after its
//! probation) is caught by the first draw, and changes nothing. A worker
//! that lies on a fraction `q` of its answers passes one generation's `k`
//! draws with probability about `(1 - q)^k` for each set, and what it told
//! in that set stays; docs/farm.md gives the odds.

use crate::audit;
use crate::proto;
use crate::store::EvaluationKey;
use ftw_designer::Evaluation;
use std::collections::HashMap;
use std::sync::{mpsc, Arc};

/// A worker's answer the job uses before it is confirmed.
#[derive(Debug, Clone)]
pub(super) struct Unconfirmed {
    /// Who gave it.
    pub(super) identity: Arc<str>,
    /// The generation whose evaluations it was given in.
    pub(super) generation: u64,
    /// What was asked.
    pub(super) robot: proto::Robot,
    pub(super) settings: proto::EstimatorSettings,
    /// The answer.
    pub(super) evaluation: Evaluation,
}

/// A set of this many answers gets one more draw.
pub(super) const ANSWERS_PER_DRAW: usize = 64;

/// How many answers of a set of `n` are drawn and recomputed:
/// `1 + floor(n / ANSWERS_PER_DRAW)`, at most `n`. The recomputations are
/// at most one per identity and generation plus 1/64 of all answers, and a
/// liar that mixes a share `h` of honest answers into a set of `n` passes
/// with probability about `h^draws(n)`.
pub(super) fn draws(n: usize) -> usize {
    (1 + n / ANSWERS_PER_DRAW).min(n)
}

/// A recheck under way on the recheck threads: [`draws`] answers of
/// `identity` drawn from `set`.
struct InFlight {
    identity: Arc<str>,
    set: Vec<EvaluationKey>,
    /// The drawn answers, for the quarantine's message.
    drawn: Vec<Evaluation>,
    /// True when every drawn answer was recomputed to the same bits.
    done: mpsc::Receiver<bool>,
}

/// A job's unconfirmed answers and the rechecks under way.
#[derive(Default)]
pub(super) struct Confirmations {
    /// By key.
    unconfirmed: HashMap<EvaluationKey, Unconfirmed>,
    in_flight: Vec<InFlight>,
}

/// What a harvest found.
#[derive(Default)]
pub(super) struct Harvest {
    /// Answers now confirmed: to be stored.
    pub(super) confirmed: Vec<(EvaluationKey, Evaluation)>,
    /// Answers thrown away (their identity is quarantined): to be dropped
    /// from the job's cache and computed again.
    pub(super) discarded: Vec<EvaluationKey>,
}

impl Confirmations {
    /// Keeps an answer until it is confirmed.
    pub(super) fn add(&mut self, key: EvaluationKey, answer: Unconfirmed) {
        self.unconfirmed.insert(key, answer);
    }

    /// The earliest generation an unconfirmed answer was given in: no
    /// generation from it on may be stored yet.
    pub(super) fn oldest_generation(&self) -> Option<u64> {
        self.unconfirmed.values().map(|u| u.generation).min()
    }

    /// Draws [`draws`] answers from the unconfirmed set of each identity that has
    /// no recheck under way, and rechecks them on the recheck threads.
    pub(super) fn launch(&mut self) {
        let mut sets: HashMap<Arc<str>, Vec<EvaluationKey>> = HashMap::new();
        for (key, u) in &self.unconfirmed {
            if self.in_flight.iter().any(|f| f.identity == u.identity) {
                continue;
            }
            sets.entry(u.identity.clone())
                .or_default()
                .push(key.clone());
        }
        let mut rng = rand::thread_rng();
        for (identity, set) in sets {
            let picked = rand::seq::index::sample(&mut rng, set.len(), draws(set.len()));
            let asked: Vec<(proto::Robot, proto::EstimatorSettings, Evaluation)> = picked
                .iter()
                .map(|i| {
                    let u = &self.unconfirmed[&set[i]];
                    (u.robot.clone(), u.settings, u.evaluation.clone())
                })
                .collect();
            let claimed: Vec<Evaluation> = asked.iter().map(|a| a.2.clone()).collect();
            let (tx, done) = mpsc::channel();
            audit::on_recheck_thread(move || {
                let clean = asked
                    .iter()
                    .all(|(robot, settings, answer)| audit::recheck(robot, *settings, answer));
                let _ = tx.send(clean);
            });
            self.in_flight.push(InFlight {
                identity,
                set,
                drawn: claimed,
                done,
            });
        }
    }

    /// Takes in the rechecks that have finished (all of them, waiting, when
    /// `wait`): a clean one confirms its set, a mismatch quarantines its
    /// identity; then throws away every unconfirmed answer of a
    /// quarantined identity.
    pub(super) fn harvest(
        &mut self,
        dispatcher: &crate::dispatch::Dispatcher,
        wait: bool,
    ) -> Harvest {
        let mut out = Harvest::default();
        let mut running = Vec::new();
        for f in std::mem::take(&mut self.in_flight) {
            let verdict = if wait {
                f.done.recv().ok()
            } else {
                match f.done.try_recv() {
                    Ok(v) => Some(v),
                    Err(mpsc::TryRecvError::Empty) => {
                        running.push(f);
                        continue;
                    }
                    Err(mpsc::TryRecvError::Disconnected) => None,
                }
            };
            match verdict {
                Some(true) if !dispatcher.is_quarantined(&f.identity) => {
                    for key in f.set {
                        if let Some(u) = self.unconfirmed.remove(&key) {
                            out.confirmed.push((key, u.evaluation));
                        }
                    }
                }
                Some(true) => {}
                Some(false) => {
                    metrics::counter!("ftw_workers_quarantined_total").increment(1);
                    dispatcher.quarantine_identity(
                        &f.identity,
                        &format!(
                            "one of its answers {:?} differs from the coordinator's recheck",
                            f.drawn
                        ),
                    );
                }
                // The recheck's thread died (a bug): the next generation
                // draws again.
                None => {}
            }
        }
        self.in_flight = running;
        out.discarded = self.purge(dispatcher);
        out
    }

    /// Throws away the unconfirmed answers of every quarantined identity;
    /// returns their keys.
    fn purge(&mut self, dispatcher: &crate::dispatch::Dispatcher) -> Vec<EvaluationKey> {
        let mut liars: HashMap<Arc<str>, bool> = HashMap::new();
        let gone: Vec<EvaluationKey> = self
            .unconfirmed
            .iter()
            .filter(|(_, u)| {
                *liars
                    .entry(u.identity.clone())
                    .or_insert_with(|| dispatcher.is_quarantined(&u.identity))
            })
            .map(|(k, _)| k.clone())
            .collect();
        for k in &gone {
            self.unconfirmed.remove(k);
        }
        self.in_flight
            .retain(|f| !liars.get(&f.identity).copied().unwrap_or(false));
        if !gone.is_empty() {
            metrics::counter!("ftw_answers_discarded_total").increment(gone.len() as u64);
        }
        gone
    }

    /// Confirms every answer held, drawing again for each set until none
    /// is left; the harvest of everything confirmed, and of what was
    /// thrown away if a liar was found (then the job must go back).
    pub(super) fn confirm_all(&mut self, dispatcher: &crate::dispatch::Dispatcher) -> Harvest {
        let mut all = Harvest::default();
        loop {
            let h = self.harvest(dispatcher, true);
            all.confirmed.extend(h.confirmed);
            if !h.discarded.is_empty() {
                all.discarded = h.discarded;
                return all;
            }
            if self.unconfirmed.is_empty() {
                return all;
            }
            self.launch();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_set_gets_one_draw_and_one_more_per_64_answers() {
        assert_eq!(draws(1), 1);
        assert_eq!(draws(63), 1);
        assert_eq!(draws(64), 2);
        assert_eq!(draws(136), 3);
        assert_eq!(draws(1000), 16);
        // Never more draws than answers.
        assert!((1..200).all(|n| (1..=n).contains(&draws(n))));
    }
}
