//! Waiting without the GIL and with Ctrl-C: a long call runs off the calling
//! thread, which releases the GIL while it waits, wakes every
//! [`SIGNAL_POLL`] to check for signals (`PyErr_CheckSignals` works only on
//! the main thread and only with the GIL held), and runs the Python side of
//! the call's events (progress callbacks) on the calling thread.

use pyo3::prelude::*;
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::time::Duration;

/// How often a waiting call looks at pending signals: the delay of Ctrl-C.
pub const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Runs `work` on a new thread, with a sender for its events, and waits for
/// it with the GIL released. Each event is handed to `on_event` on the
/// calling thread, with the GIL. When a signal handler raises (Ctrl-C:
/// `KeyboardInterrupt`) or `on_event` fails, `stop` is called (it must make
/// `work` return soon), `work` is joined and that exception returned.
pub fn run_interruptible<T, E, W, H, S>(
    py: Python<'_>,
    work: W,
    mut on_event: H,
    stop: S,
) -> PyResult<T>
where
    T: Send,
    E: Send,
    W: FnOnce(Sender<E>) -> T + Send,
    H: FnMut(Python<'_>, E) -> PyResult<()>,
    S: Fn(),
{
    let (tx, rx) = mpsc::channel::<E>();
    std::thread::scope(|scope| {
        let handle = scope.spawn(move || work(tx));
        let mut failure: Option<PyErr> = None;
        let mut rx = Some(rx);
        loop {
            let receiver = rx.take().expect("the receiver is put back after each wait");
            let (next, receiver) = py.detach(move || {
                let next = receiver.recv_timeout(SIGNAL_POLL);
                (next, receiver)
            });
            rx = Some(receiver);
            match next {
                Ok(event) => {
                    if failure.is_none() {
                        if let Err(e) = on_event(py, event) {
                            stop();
                            failure = Some(e);
                        }
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                // The sender is dropped when `work` returns.
                Err(RecvTimeoutError::Disconnected) => break,
            }
            if failure.is_none() {
                if let Err(e) = py.check_signals() {
                    stop();
                    failure = Some(e);
                }
            }
        }
        let joined = py.detach(move || handle.join());
        let value = joined.unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        match failure {
            Some(e) => Err(e),
            None => Ok(value),
        }
    })
}
