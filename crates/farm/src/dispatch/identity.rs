//! Who a worker is, beyond one session: its identity, the quarantine of an
//! identity caught lying, and the rate at which an identity may open
//! sessions.
//!
//! A worker's identity is the name of its own credential
//! (`FTW_WORKER_CREDENTIALS`: one token per worker), or, for a session that
//! presented the shared `FTW_WORKER_TOKEN` (or none), the address its
//! connection comes from (`address:10.0.0.7`). An identity outlives its
//! sessions: once one of its answers fails an audit it is quarantined for
//! the life of the coordinator process, every session it has is closed and
//! a new one is refused (`PERMISSION_DENIED`), and every job throws away the
//! answers of it that were not yet confirmed (`job/confirm.rs`).
//!
//! Opening sessions is rate limited, per identity and in all, so that a
//! peer cannot reconnect faster than its sessions can be judged: a token
//! bucket of [`SESSION_BURST`] sessions refilled at one per
//! [`SESSION_REFILL`] for each identity, and of [`ALL_SESSIONS_BURST`]
//! refilled at [`ALL_SESSIONS_PER_SECOND`] per second for every identity
//! together (`RESOURCE_EXHAUSTED` beyond, with the wait).

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Sessions one identity may open at once before the rate limit applies:
/// enough for 16 workers behind one address (one identity without
/// credentials) to reconnect twice at once after a coordinator restart.
pub const SESSION_BURST: f64 = 32.0;
/// One more session per identity is allowed after each such interval.
pub const SESSION_REFILL: Duration = Duration::from_secs(1);
/// Sessions every identity together may open at once.
pub const ALL_SESSIONS_BURST: f64 = 256.0;
/// Sessions per second every identity together may open after the burst.
pub const ALL_SESSIONS_PER_SECOND: f64 = 32.0;
/// Identities whose session buckets are remembered; beyond it, the full
/// buckets (which say nothing) are forgotten.
const REMEMBERED_BUCKETS: usize = 10_000;

/// The identity of a session that presented no credential of its own.
pub fn address_identity(address: &str) -> String {
    // The port changes with every connection; the host does not.
    let host = address
        .rsplit_once(':')
        .map_or(address, |(h, _)| h)
        .trim_start_matches('[')
        .trim_end_matches(']');
    format!("address:{host}")
}

/// A token bucket.
#[derive(Debug, Clone, Copy)]
struct Bucket {
    tokens: f64,
    at: Instant,
}

impl Bucket {
    fn full(burst: f64, now: Instant) -> Bucket {
        Bucket {
            tokens: burst,
            at: now,
        }
    }

    /// Refills at `per_second` up to `burst`; then takes one token if there
    /// is one, else says how long until there is.
    fn take(&mut self, burst: f64, per_second: f64, now: Instant) -> Result<(), Duration> {
        let dt = now.saturating_duration_since(self.at).as_secs_f64();
        self.tokens = (self.tokens + dt * per_second).min(burst);
        self.at = now;
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            Ok(())
        } else {
            Err(Duration::from_secs_f64((1.0 - self.tokens) / per_second))
        }
    }

    fn is_full(&self, burst: f64, per_second: f64, now: Instant) -> bool {
        let dt = now.saturating_duration_since(self.at).as_secs_f64();
        self.tokens + dt * per_second >= burst
    }
}

/// Why a session was not admitted.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    /// The identity was caught lying (the reason).
    Quarantined(String),
    /// Too many new sessions: retry after this long.
    TooMany {
        /// Whose bucket is empty: the identity's or everyone's.
        whose: &'static str,
        /// Until a session would be admitted.
        retry_after: Duration,
    },
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::Quarantined(reason) => write!(f, "quarantined: {reason}"),
            Refusal::TooMany { whose, retry_after } => write!(
                f,
                "too many new worker sessions ({whose}: at most {SESSION_BURST} at once, then one per {} s per identity, {ALL_SESSIONS_PER_SECOND} per s in all); retry in {:.1} s",
                SESSION_REFILL.as_secs(),
                retry_after.as_secs_f64()
            ),
        }
    }
}

/// The identities the dispatcher knows: the quarantined ones and the
/// session buckets.
#[derive(Debug)]
pub(super) struct Identities {
    quarantined: HashMap<Arc<str>, String>,
    buckets: HashMap<Arc<str>, Bucket>,
    all: Bucket,
}

impl Identities {
    pub(super) fn new() -> Identities {
        Identities {
            quarantined: HashMap::new(),
            buckets: HashMap::new(),
            all: Bucket::full(ALL_SESSIONS_BURST, Instant::now()),
        }
    }

    /// Quarantines `identity` (once); true when it was not yet.
    pub(super) fn quarantine(&mut self, identity: &Arc<str>, reason: &str) -> bool {
        if self.quarantined.contains_key(identity) {
            return false;
        }
        self.quarantined
            .insert(identity.clone(), reason.to_string());
        true
    }

    pub(super) fn is_quarantined(&self, identity: &str) -> bool {
        self.quarantined.contains_key(identity)
    }

    /// Admits a new session of `identity` now, or says why not.
    pub(super) fn admit(&mut self, identity: &Arc<str>, now: Instant) -> Result<(), Refusal> {
        if let Some(reason) = self.quarantined.get(identity) {
            return Err(Refusal::Quarantined(reason.clone()));
        }
        let per_identity = 1.0 / SESSION_REFILL.as_secs_f64();
        if self.buckets.len() >= REMEMBERED_BUCKETS {
            self.buckets
                .retain(|_, b| !b.is_full(SESSION_BURST, per_identity, now));
        }
        let mut mine = self
            .buckets
            .get(identity)
            .copied()
            .unwrap_or_else(|| Bucket::full(SESSION_BURST, now));
        // Both must have a token; neither is spent unless both do.
        let mut all = self.all;
        let result = mine
            .take(SESSION_BURST, per_identity, now)
            .map_err(|retry_after| Refusal::TooMany {
                whose: "this identity",
                retry_after,
            })
            .and_then(|()| {
                all.take(ALL_SESSIONS_BURST, ALL_SESSIONS_PER_SECOND, now)
                    .map_err(|retry_after| Refusal::TooMany {
                        whose: "all identities",
                        retry_after,
                    })
            });
        if result.is_ok() {
            self.buckets.insert(identity.clone(), mine);
            self.all = all;
        }
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_address_identity_keeps_the_host_not_the_port() {
        assert_eq!(address_identity("10.0.0.7:53122"), "address:10.0.0.7");
        assert_eq!(address_identity("[::1]:4000"), "address:::1");
        assert_eq!(address_identity("?"), "address:?");
    }

    #[test]
    fn sessions_are_admitted_in_a_burst_then_at_the_refill_rate() {
        let mut ids = Identities::new();
        let me: Arc<str> = Arc::from("w1");
        let t0 = Instant::now();
        for _ in 0..SESSION_BURST as usize {
            ids.admit(&me, t0).unwrap();
        }
        let Err(Refusal::TooMany { retry_after, .. }) = ids.admit(&me, t0) else {
            panic!("the burst is spent");
        };
        assert!(retry_after <= SESSION_REFILL);
        // Another identity is not held up by this one.
        ids.admit(&Arc::from("w2"), t0).unwrap();
        ids.admit(&me, t0 + SESSION_REFILL).unwrap();
        assert!(ids.admit(&me, t0 + SESSION_REFILL).is_err());
    }

    #[test]
    fn a_quarantined_identity_is_refused_for_good_and_counted_once() {
        let mut ids = Identities::new();
        let liar: Arc<str> = Arc::from("liar");
        assert!(ids.quarantine(&liar, "lied"));
        assert!(!ids.quarantine(&liar, "lied again"));
        assert_eq!(
            ids.admit(&liar, Instant::now() + Duration::from_secs(3600)),
            Err(Refusal::Quarantined("lied".into()))
        );
    }

    #[test]
    fn every_identity_together_is_bounded_too() {
        let mut ids = Identities::new();
        let t0 = Instant::now();
        let admitted = (0..1000)
            .filter(|i| ids.admit(&Arc::from(format!("id{i}")), t0).is_ok())
            .count();
        assert_eq!(admitted, ALL_SESSIONS_BURST as usize);
    }
}
