//! A worker's flow control ([`Window`]): how many tasks it may hold now.
//! Slow start: a new session holds at most [`SLOW_START`], one more per
//! result up to its limit, half as many per expired lease or per task its
//! backup finished first, so a worker that holds tasks and returns nothing
//! soon holds none. Lease-ahead: a worker that queues tasks holds, beyond
//! its capacity, as many as cover its measured round trip, but never more
//! than it drains in [`AHEAD_DRAIN_MAX`] at the speed the coordinator sees
//! ([`Window::ahead`]), so a slow worker cannot hold a job hostage
//! whatever it says of itself.

/// Tasks a new worker session may hold at first; one more per result it
/// returns, up to its limit, and half as many each time one of its leases
/// expires.
pub const SLOW_START: usize = 2;
/// The most tasks a `lease_ahead` worker holds beyond its capacity,
/// whatever its round trip (a bound against a wild estimate).
pub const LEASE_AHEAD_MAX: usize = 64;
/// The lease-ahead covers this many measured round trips, so that jitter of
/// the link or of the task times does not drain a far worker's queue.
pub const LEASE_AHEAD_ROUND_TRIPS: f64 = 2.0;
/// A worker's tasks beyond its capacity are at most what it finishes in
/// this many seconds at its observed speed ([`Window::service_seconds`]).
pub const AHEAD_DRAIN_MAX: f64 = 2.0;

/// `x <- x + (sample - x) / 8`, the first sample taken as it is.
fn smooth(x: &mut Option<f64>, sample: f64) {
    *x = Some(match *x {
        None => sample,
        Some(v) => v + (sample - v) / 8.0,
    });
}

/// How many tasks one worker session may hold.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Window {
    /// Tasks it evaluates at once.
    pub(super) capacity: usize,
    /// It queues tasks beyond `capacity`.
    pub(super) lease_ahead: bool,
    /// Tasks it may hold now (slow start), at most [`Window::limit`].
    size: usize,
    /// The round trip to it in seconds (lease to result, less the time the
    /// worker held the task), exponentially weighted.
    pub(super) round_trip: Option<f64>,
    /// Its evaluation time per task in seconds, as it reports it,
    /// exponentially weighted.
    task_seconds: Option<f64>,
    /// Seconds per task per slot as the coordinator sees it, exponentially
    /// weighted (see [`Window::on_result`]).
    service: Option<f64>,
}

impl Window {
    /// The window of a new session of `capacity` (at least 1).
    pub(super) fn new(capacity: usize, lease_ahead: bool) -> Window {
        let capacity = capacity.max(1);
        Window {
            capacity,
            lease_ahead,
            size: SLOW_START.min(capacity),
            round_trip: None,
            task_seconds: None,
            service: None,
        }
    }

    /// Tasks to lease beyond the capacity so that the worker's slots stay
    /// busy across a round trip: by Little's law a slot needs
    /// `1 + rtt / t` tasks in flight, so, with a margin of `k` round trips
    /// ([`LEASE_AHEAD_ROUND_TRIPS`]),
    ///
    /// `ahead = ceil(min(capacity * k * rtt / t, capacity * D / s))`, at
    /// most [`LEASE_AHEAD_MAX`],
    ///
    /// with `rtt` the measured round trip, `t` the worker's evaluation time,
    /// `s` its observed seconds per task per slot and `D` =
    /// [`AHEAD_DRAIN_MAX`]: what it holds beyond its capacity it finishes
    /// in at most `D` at the speed it has shown, whatever its reports say;
    /// 0 for a worker that does not queue, or before its first result.
    pub(super) fn ahead(&self) -> usize {
        match (self.lease_ahead, self.round_trip, self.task_seconds) {
            (true, Some(rtt), Some(t)) => {
                let cover = self.capacity as f64 * LEASE_AHEAD_ROUND_TRIPS * rtt / t.max(1e-6);
                let drain = self.service.map_or(f64::INFINITY, |s| {
                    self.capacity as f64 * AHEAD_DRAIN_MAX / s.max(1e-6)
                });
                let n = cover.min(drain).ceil();
                if n.is_finite() {
                    (n.max(0.0) as usize).min(LEASE_AHEAD_MAX)
                } else {
                    LEASE_AHEAD_MAX
                }
            }
            _ => 0,
        }
    }

    /// The most tasks it may hold: its capacity and the lease-ahead.
    pub(super) fn limit(&self) -> usize {
        self.capacity + self.ahead()
    }

    /// Tasks it can be leased now, holding `holding` (0 while `draining`).
    pub(super) fn free(&self, holding: usize, draining: bool) -> usize {
        if draining {
            return 0;
        }
        self.size.min(self.limit()).saturating_sub(holding)
    }

    /// A result came back: the round trip (`in_flight` less the `held`
    /// seconds the worker says it held the task, when it says), the task
    /// time and the observed speed are measured, and the window grows by
    /// one. The speed comes from the coordinator's clock and counts alone:
    /// by Little's law a worker holding `h` tasks that each spend
    /// `in_flight` seconds with it finishes `h / in_flight` a second, so
    /// one of its `capacity` slots takes
    ///
    /// `s = in_flight * capacity / max(h, capacity)` seconds a task.
    pub(super) fn on_result(
        &mut self,
        in_flight: Option<f64>,
        held: f64,
        seconds: f64,
        holding: usize,
    ) {
        if let Some(t) = in_flight {
            if held > 0.0 && held.is_finite() {
                smooth(&mut self.round_trip, (t - held).max(0.0));
            }
            let depth = holding.max(self.capacity) as f64;
            smooth(&mut self.service, t * self.capacity as f64 / depth);
        }
        if seconds > 0.0 && seconds.is_finite() {
            smooth(&mut self.task_seconds, seconds);
        }
        self.size = (self.size + 1).min(self.limit());
    }

    /// A lease expired, or the worker's backup finished first: half the
    /// window.
    pub(super) fn halve(&mut self) {
        self.size /= 2;
    }

    /// A session that held tasks and never returned a result was beaten
    /// by a backup: it is leased nothing more until [`Window::probe`].
    pub(super) fn shut(&mut self) {
        self.size = 0;
    }

    /// A window of 0 opens to one task (nothing else can take the queued
    /// work); true when it was 0.
    pub(super) fn probe(&mut self) -> bool {
        let was_shut = self.size == 0;
        self.size = self.size.max(1);
        was_shut
    }

    /// The window's size, for the log.
    pub(super) fn size(&self) -> usize {
        self.size
    }

    /// The measured task time, for the log.
    pub(super) fn task_seconds(&self) -> Option<f64> {
        self.task_seconds
    }

    /// Seconds per task per slot as the coordinator has seen this worker
    /// finish them (None before its first result as a holder).
    pub(super) fn service_seconds(&self) -> Option<f64> {
        self.service
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lease_ahead_is_bounded() {
        let mut w = Window::new(4, true);
        w.size = 1000;
        assert_eq!(w.ahead(), 0, "nothing measured yet");
        smooth(&mut w.round_trip, 0.05);
        smooth(&mut w.task_seconds, 0.015);
        assert_eq!(w.ahead(), 27, "ceil(4 * 2 * 50 / 15)");
        assert_eq!(w.limit(), 31);
        w.task_seconds = Some(0.0);
        assert_eq!(w.ahead(), LEASE_AHEAD_MAX);
        w.round_trip = Some(f64::INFINITY);
        assert_eq!(w.ahead(), LEASE_AHEAD_MAX);
        w.lease_ahead = false;
        assert_eq!(w.limit(), 4);
    }

    /// A worker that holds each answer 0.9 s but reports 1 ms tasks and a
    /// long round trip was leased 64 ahead and held a job hostage; the
    /// speed the coordinator sees bounds it to what it drains in 2 s.
    #[test]
    fn a_slow_worker_holds_no_more_than_it_drains_in_the_bound() {
        let mut w = Window::new(2, true);
        w.size = 1000;
        for _ in 0..50 {
            // 30 tasks held, each 14 s with it: 0.93 s a task a slot.
            w.on_result(Some(14.0), 0.001, 0.001, 30);
        }
        let s = w.service_seconds().unwrap();
        assert!((s - 14.0 * 2.0 / 30.0).abs() < 1e-6, "{s}");
        assert_eq!(w.ahead(), (2.0 * AHEAD_DRAIN_MAX / s).ceil() as usize);
        assert!(w.ahead() <= 5, "{}", w.ahead());
        // A fast far worker keeps its round trip's worth.
        let mut far = Window::new(4, true);
        far.size = 1000;
        for _ in 0..50 {
            far.on_result(Some(0.1), 0.05, 0.015, 31);
        }
        assert_eq!(
            far.ahead(),
            27,
            "ceil(4 * 2 * 50 / 15), not bound by the drain"
        );
    }
}
