//! How a coordinator runs: where it keeps its jobs, lease and heartbeat, and
//! the optional metrics address, token and TLS files. Filled in by `ftw
//! coordinator` from its flags and environment; read by the shared state
//! (`state.rs`) and the server (`coordinator.rs`).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

/// Where the coordinator keeps its jobs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Storage {
    /// SQLite (`ftw.sqlite3`) in this data directory, created if missing:
    /// every job survives a restart.
    Sqlite(PathBuf),
    /// A PostgreSQL database (a `postgres://` or `postgresql://` URL, checked
    /// by [`Storage::postgres`]): every job survives a restart, and the
    /// store can live on another host.
    Postgres(String),
    /// In memory: nothing survives the process (a farm in one process, as
    /// the farm's own tests run it).
    Memory,
}

impl Storage {
    /// The PostgreSQL store at `url`, or why `url` is not a PostgreSQL URL
    /// (its scheme, or what the client's parser says; the URL itself is not
    /// repeated, as it may hold a password).
    pub fn postgres(url: &str) -> Result<Storage, String> {
        if !(url.starts_with("postgres://") || url.starts_with("postgresql://")) {
            return Err(
                "not a PostgreSQL URL: it starts with neither postgres:// nor \
                        postgresql:// (postgres://USER@HOST:PORT/DATABASE)"
                    .to_string(),
            );
        }
        url.parse::<postgres::Config>()
            .map_err(|e| format!("not a PostgreSQL URL: {e}"))?;
        Ok(Storage::Postgres(url.to_string()))
    }
}

/// How the coordinator runs.
#[derive(Debug, Clone)]
pub struct CoordinatorConfig {
    /// Where the jobs are kept.
    pub storage: Storage,
    /// Where to serve Prometheus metrics over HTTP (`/metrics`), if anywhere.
    pub metrics: Option<SocketAddr>,
    /// Where to serve the web dashboard over HTTP, if anywhere.
    pub http: Option<SocketAddr>,
    /// The client token (`FTW_TOKEN`: job service and reflection), if any.
    pub token: Option<String>,
    /// The worker token (`FTW_WORKER_TOKEN`: worker service), if any;
    /// required, and different, when `token` is set.
    pub worker_token: Option<String>,
    /// Workers' own credentials, (identity, token) (`FTW_WORKER_CREDENTIALS`,
    /// read by [`crate::read_credentials`]): a session that presents one
    /// carries that identity beyond the session.
    pub worker_credentials: Vec<(String, String)>,
    /// TLS certificate and key (PEM), if any.
    pub tls: Option<(PathBuf, PathBuf)>,
    /// A lease not renewed for this long is taken back.
    pub lease: Duration,
    /// How often workers are asked to send heartbeats.
    pub heartbeat: Duration,
    /// Most jobs whose GA runs at once (one thread each); the others wait,
    /// QUEUED, in submission order.
    pub max_running_jobs: usize,
    /// The lead of the PostgreSQL database this coordinator shares with
    /// standbys ([`crate::take_lead`]), if it took one: its store's writes
    /// are fenced by it.
    pub lead: Option<Lead>,
}

/// The lead of a coordinator: who holds it and the fencing token.
/// Taken by [`crate::take_lead`] (`store/postgres/lead.rs`, which renews it).
#[derive(Clone)]
pub struct Lead {
    /// The database.
    pub(crate) url: String,
    /// This coordinator's name in the lease row.
    pub(crate) holder: String,
    /// The fencing token: raised at every change of holder.
    pub(crate) epoch: i64,
    /// A lease not renewed for this long is taken over.
    pub(crate) lease: Duration,
}

impl Lead {
    /// The fencing token.
    pub(crate) fn epoch(&self) -> i64 {
        self.epoch
    }
}

impl std::fmt::Debug for Lead {
    // Without the URL: it may hold a password.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Lead")
            .field("holder", &self.holder)
            .field("epoch", &self.epoch)
            .field("lease", &self.lease)
            .finish()
    }
}

/// The default of [`CoordinatorConfig::max_running_jobs`].
pub const DEFAULT_MAX_RUNNING_JOBS: usize = 8;

impl CoordinatorConfig {
    /// Defaults, with the SQLite store in `data`: lease 15 s, heartbeat
    /// 2 s, no metrics, token or TLS.
    pub fn new(data: PathBuf) -> CoordinatorConfig {
        CoordinatorConfig::with_storage(Storage::Sqlite(data))
    }

    /// The same defaults with the jobs kept in `storage`.
    pub fn with_storage(storage: Storage) -> CoordinatorConfig {
        CoordinatorConfig {
            storage,
            metrics: None,
            http: None,
            token: None,
            worker_token: None,
            worker_credentials: Vec::new(),
            tls: None,
            lease: Duration::from_secs(15),
            heartbeat: Duration::from_secs(2),
            max_running_jobs: DEFAULT_MAX_RUNNING_JOBS,
            lead: None,
        }
    }
}
