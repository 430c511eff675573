//! The Prometheus endpoint (`--metrics ADDR`): `GET /metrics` and nothing
//! else (other paths 404, other methods 405), every series declared with a
//! `# HELP` line and present from the start at 0.
//!
//! The key decision: the endpoint runs on a thread and a runtime of its own,
//! so no load on the gRPC side (thousands of waiting calls, a blocked
//! runtime) can delay a scrape.

use crate::job_state::JobState;
use crate::shutdown::Shutdown;
use metrics_exporter_prometheus::{PrometheusBuilder, PrometheusHandle};
use std::net::SocketAddr;

/// The series the coordinator exports: name, kind, help.
const SERIES: [(&str, Kind, &str); 13] = [
    (
        "ftw_tasks_queued",
        Kind::Gauge,
        "Fitness tasks waiting for a worker",
    ),
    (
        "ftw_tasks_in_flight",
        Kind::Gauge,
        "Fitness tasks leased to a worker and not yet answered",
    ),
    ("ftw_workers", Kind::Gauge, "Connected workers"),
    (
        "ftw_evaluations_per_second",
        Kind::Gauge,
        "Fitness evaluations answered per second, over the last 2 s",
    ),
    (
        "ftw_tasks_reissued_total",
        Kind::Counter,
        "Leases taken back (expired or worker gone) and leased again",
    ),
    (
        "ftw_task_backups_total",
        Kind::Counter,
        "Stragglers leased a second time, to a proven worker with a free slot",
    ),
    (
        "ftw_task_results_total",
        Kind::Counter,
        "Task results received from workers",
    ),
    (
        "ftw_task_results_rejected_total",
        Kind::Counter,
        "Task results dropped (unknown, withdrawn or not leased to the sender)",
    ),
    (
        "ftw_workers_quarantined_total",
        Kind::Counter,
        "Worker answers that differed from the coordinator's check (each quarantines its worker's identity)",
    ),
    (
        "ftw_worker_sessions_refused_total",
        Kind::Counter,
        "Worker sessions refused at their start (a quarantined identity, or too many new sessions)",
    ),
    (
        "ftw_answers_discarded_total",
        Kind::Counter,
        "Unconfirmed answers of a quarantined identity thrown away by jobs and computed again",
    ),
    (
        "ftw_job_rewinds_total",
        Kind::Counter,
        "Jobs that went back to their last confirmed generation after a quarantine",
    ),
    (
        "ftw_jobs",
        Kind::Gauge,
        "Jobs in the store by state (label state)",
    ),
];

#[derive(Clone, Copy)]
enum Kind {
    Gauge,
    Counter,
}

/// Installs the recorder, declares and zeroes every series, and serves
/// `GET /metrics` on `addr` from a thread of its own until `shutdown`.
/// Binding happens here, so a taken port is an error of the caller.
pub(crate) fn serve_metrics(addr: SocketAddr, shutdown: Shutdown) -> Result<SocketAddr, String> {
    let handle = PrometheusBuilder::new()
        .install_recorder()
        .map_err(|e| e.to_string())?;
    declare();
    let app = axum::Router::new().route(
        "/metrics",
        axum::routing::get(move || render(handle.clone())),
    );
    crate::http_thread::serve_on_own_thread("ftw-metrics", addr, app, shutdown)
}

async fn render(handle: PrometheusHandle) -> impl axum::response::IntoResponse {
    (
        [(
            axum::http::header::CONTENT_TYPE,
            "text/plain; version=0.0.4; charset=utf-8",
        )],
        handle.render(),
    )
}

/// `# HELP` for every series, and each at 0 before anything happens (a
/// series that appears only after its first event breaks rate queries).
fn declare() {
    for (name, kind, help) in SERIES {
        match kind {
            Kind::Gauge => {
                metrics::describe_gauge!(name, help);
                if name == "ftw_jobs" {
                    for state in JobState::ALL {
                        metrics::gauge!(name, "state" => state.name()).set(0.0);
                    }
                } else {
                    metrics::gauge!(name).set(0.0);
                }
            }
            Kind::Counter => {
                metrics::describe_counter!(name, help);
                metrics::counter!(name).absolute(0);
            }
        }
    }
}
