//! The PostgreSQL store's one connection, owned by a thread of its own.
//!
//! Why a thread: the `postgres` client is synchronous (as [`JobStore`] is)
//! and drives a small tokio runtime inside, which panics when it is entered
//! from a thread that already runs one, and the store is called from the
//! gRPC services' and the dashboard's async tasks as well as from the job
//! threads. So every call is a closure sent to [`Connection`]'s thread,
//! which runs it on the client and sends the answer back; callers block
//! as they block on SQLite's lock. The thread ends when the store is
//! dropped.
//!
//! The connection is made again on the first call after it broke: while
//! the server cannot be reached every call answers
//! [`StoreError::Unavailable`], which pauses the jobs (as a full disk does)
//! rather than failing them.
//!
//! [`JobStore`]: super::super::JobStore

use super::super::StoreError;
use postgres::error::SqlState;
use postgres::{Client, Config, NoTls};
use std::sync::mpsc;
use std::time::Duration;

/// How long a connection attempt may take before the server counts as
/// unreachable.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);

/// The text of a client error: the client's own text of a server error is
/// "db error", and the server's message is in the source.
fn error_text(e: &postgres::Error) -> String {
    match e.as_db_error() {
        Some(db) => format!("PostgreSQL: {}: {}", db.severity(), db.message()),
        None => match std::error::Error::source(e) {
            Some(s) => format!("PostgreSQL: {e}: {s}"),
            None => format!("PostgreSQL: {e}"),
        },
    }
}

impl From<postgres::Error> for StoreError {
    fn from(e: postgres::Error) -> StoreError {
        let text = error_text(&e);
        match e.code() {
            Some(c) if *c == SqlState::DISK_FULL => StoreError::DiskFull(text),
            Some(c) if unreachable_code(c) => StoreError::Unavailable(text),
            Some(_) => StoreError::Backend(text),
            // No server answer: the connection closed, or its socket failed.
            None if e.is_closed()
                || std::error::Error::source(&e).is_some_and(|s| s.is::<std::io::Error>()) =>
            {
                StoreError::Unavailable(text)
            }
            None => StoreError::Backend(text),
        }
    }
}

/// Server errors that mean "not now" rather than "never": the connection
/// classes (08), the server shutting down or starting (57P01-57P03), too
/// many connections (53300).
fn unreachable_code(c: &SqlState) -> bool {
    c.code().starts_with("08")
        || [
            SqlState::ADMIN_SHUTDOWN,
            SqlState::CRASH_SHUTDOWN,
            SqlState::CANNOT_CONNECT_NOW,
            SqlState::TOO_MANY_CONNECTIONS,
        ]
        .contains(c)
}

/// A call waiting for the connection's thread.
type Call = Box<dyn FnOnce(&mut Link) + Send>;

/// The client as the thread holds it: made on demand, dropped when broken.
pub(super) struct Link {
    config: Config,
    client: Option<Client>,
}

impl Link {
    /// Runs `f` on a live client (connecting first when there is none);
    /// a call that finds the server gone drops the client, so the next one
    /// connects again.
    fn run<T>(
        &mut self,
        f: impl FnOnce(&mut Client) -> Result<T, StoreError>,
    ) -> Result<T, StoreError> {
        if self.client.as_ref().is_none_or(Client::is_closed) {
            self.client = None;
            let client = self.config.connect(NoTls).map_err(|e| {
                StoreError::Unavailable(format!("cannot connect: {}", error_text(&e)))
            })?;
            self.client = Some(client);
        }
        let client = self.client.as_mut().expect("connected above");
        let out = f(client);
        if matches!(out, Err(StoreError::Unavailable(_))) {
            self.client = None;
        }
        out
    }
}

/// The handle of the connection's thread; dropping it ends the thread.
pub(super) struct Connection {
    calls: mpsc::Sender<Call>,
}

impl Connection {
    /// Starts the thread for the server `config` names (it connects on the
    /// first call).
    pub(super) fn start(mut config: Config) -> Result<Connection, StoreError> {
        // A server gone from the network (no answer, no reset) is found
        // within about 30 s, in a call or between calls, instead of after
        // the kernel's retransmissions (minutes): the jobs pause then.
        config
            .connect_timeout(CONNECT_TIMEOUT)
            .keepalives(true)
            .keepalives_idle(Duration::from_secs(10))
            .keepalives_interval(Duration::from_secs(5))
            .keepalives_retries(3)
            .tcp_user_timeout(Duration::from_secs(30))
            .application_name("ftw coordinator");
        let (calls, incoming) = mpsc::channel::<Call>();
        std::thread::Builder::new()
            .name("ftw-postgres".into())
            .spawn(move || {
                let mut link = Link {
                    config,
                    client: None,
                };
                for call in incoming {
                    call(&mut link);
                }
            })
            .map_err(|e| StoreError::Backend(format!("cannot start the PostgreSQL thread: {e}")))?;
        Ok(Connection { calls })
    }

    /// Runs `f` on the connection's thread and waits for its answer.
    pub(super) fn call<T: Send + 'static>(
        &self,
        f: impl FnOnce(&mut Client) -> Result<T, StoreError> + Send + 'static,
    ) -> Result<T, StoreError> {
        let (answer, wait) = mpsc::sync_channel(1);
        let gone = || StoreError::Backend("the PostgreSQL thread has ended".into());
        self.calls
            .send(Box::new(move |link: &mut Link| {
                // The caller may be gone (it panicked): nothing to answer.
                let _ = answer.send(link.run(f));
            }))
            .map_err(|_| gone())?;
        wait.recv().map_err(|_| gone())?
    }
}
