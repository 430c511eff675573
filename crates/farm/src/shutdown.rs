//! Shutdown, in one place: the signal the binaries wait for ([`terminate`]),
//! the trigger that is fired once ([`Trigger`]), and what every task of the
//! coordinator and of the worker listens to ([`Shutdown`]).
//!
//! # How it is driven
//!
//! - The coordinator ([`crate::coordinator::serve_started`]) makes one
//!   trigger. When the caller's shutdown future completes it ends the
//!   workers' streams (their sessions would hold the graceful shutdown open
//!   forever), fires the trigger, and gives the calls still open a grace
//!   period. Housekeeping, every worker session and the metrics and
//!   dashboard threads listen and return.
//! - The worker ([`crate::worker::run`]) fires its trigger when its shutdown
//!   future completes; its session then drains (takes nothing new, finishes
//!   what it holds) and the reconnect loop stops.
//!
//! # The key decision
//!
//! A `watch` channel of one `bool` rather than a `broadcast` or a `Notify`:
//! a task that starts listening after the trigger fired (a worker session
//! that connects during the grace period, a reconnect that begins after
//! SIGTERM) still sees it, and any number of tasks can wait at once. A
//! trigger dropped without firing (its owner ended early) also ends every
//! wait, so no task outlives the thing that would have stopped it.
//!
//! What does not listen: the job threads. They are plain threads, detached
//! on purpose, and the coordinator does not join them; see
//! [`crate::coordinator::serve_started`] for why that is safe. A job's cancel
//! flag is the client's `CancelJob`, not shutdown: a job stopped by shutdown
//! must resume after a restart, not end as cancelled.

use tokio::sync::watch;

/// Completes on SIGTERM or Ctrl-C (on other platforms than Unix, Ctrl-C):
/// the shutdown future that `ftw coordinator` and `ftw worker` pass in.
pub async fn terminate() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        match signal(SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = term.recv() => {}
                    _ = tokio::signal::ctrl_c() => {}
                }
            }
            Err(_) => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = tokio::signal::ctrl_c().await;
    }
}

/// The sending side: fired once by whoever owns the shutdown.
pub(crate) struct Trigger(watch::Sender<bool>);

/// Listens for the shutdown: cloned into every task that must stop.
#[derive(Clone)]
pub(crate) struct Shutdown(watch::Receiver<bool>);

/// A trigger and its first listener.
pub(crate) fn channel() -> (Trigger, Shutdown) {
    let (tx, rx) = watch::channel(false);
    (Trigger(tx), Shutdown(rx))
}

/// A listener fired when `signal` completes (on a task of its own).
pub(crate) fn on(signal: impl std::future::Future<Output = ()> + Send + 'static) -> Shutdown {
    let (trigger, shutdown) = channel();
    tokio::spawn(async move {
        signal.await;
        trigger.fire();
    });
    shutdown
}

impl Trigger {
    /// Tells every listener to stop.
    pub(crate) fn fire(&self) {
        // Fails only when no listener is left, and then nobody is to be told.
        let _ = self.0.send(true);
    }
}

impl Shutdown {
    /// True once the trigger fired.
    pub(crate) fn is_shutdown(&self) -> bool {
        *self.0.borrow()
    }

    /// Waits until the trigger fires, or is dropped without firing.
    pub(crate) async fn recv(&mut self) {
        // An error means the trigger is gone: nothing can fire any more, so
        // the wait is over as well.
        let _ = self.0.wait_for(|fired| *fired).await;
    }
}
