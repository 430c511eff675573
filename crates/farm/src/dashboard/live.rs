//! What keeps a page current without a reload: a job's events as
//! server-sent events (`/jobs/ID/events`), and the fragments a page's
//! script fetches when one arrives (`/jobs/ID/live`, `/jobs-table`).

use super::{html, now_unix, stored, Shared};
use crate::proto;
use axum::extract::{Path, Query, State};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use std::convert::Infallible;
use std::time::Duration;
use tokio_stream::StreamExt;

/// One SSE message per finished generation and per phase (`data` = its
/// JSON), `event: refining` when refinement starts, then `event: finished`
/// when the job ends; a job that has ended already gets
/// the `finished` message at once.
pub(super) async fn job_events(State(d): State<Shared>, Path(id): Path<String>) -> Response {
    let c = &d.coordinator;
    // Subscribe before reading the state, so no event falls between.
    let live = c.handle(&id).map(|h| h.events.subscribe());
    let row = match stored(c, &id) {
        Ok(r) => r,
        Err(r) => return r,
    };
    let (tx, rx) = tokio::sync::mpsc::channel::<Event>(64);
    let done = row.state.is_final();
    tokio::spawn(async move {
        let Some(mut live) = live.filter(|_| !done) else {
            let _ = tx.send(Event::default().event("finished").data(id)).await;
            return;
        };
        loop {
            use proto::job_event::Event as E;
            use tokio::sync::broadcast::error::RecvError;
            // Generation and phase events are plain messages (JSON), so
            // that the page refreshes its figures on each.
            let message = match live.recv().await {
                Ok(proto::JobEvent {
                    event: Some(E::Generation(g)),
                }) => Event::default().data(
                    serde_json::json!({
                        "generation": g.generation,
                        "best": g.best,
                        "mean": g.mean,
                        "run_best": g.run_best,
                    })
                    .to_string(),
                ),
                Ok(proto::JobEvent {
                    event: Some(E::Phase(p)),
                }) => Event::default()
                    .data(serde_json::json!({ "phase": p.phase, "what": p.what }).to_string()),
                Ok(proto::JobEvent {
                    event: Some(E::Refining(_)),
                }) => Event::default().event("refining").data(&id),
                Ok(proto::JobEvent {
                    event: Some(E::Finished(_)),
                })
                | Err(RecvError::Closed) => {
                    let _ = tx.send(Event::default().event("finished").data(&id)).await;
                    return;
                }
                Ok(_) | Err(RecvError::Lagged(_)) => continue,
            };
            if tx.send(message).await.is_err() {
                return;
            }
        }
    });
    let stream = tokio_stream::wrappers::ReceiverStream::new(rx).map(Ok::<Event, Infallible>);
    Sse::new(stream)
        .keep_alive(KeepAlive::new().interval(Duration::from_secs(15)))
        .into_response()
}

/// The live part of a job's page: its figures and its chart.
pub(super) async fn job_live(State(d): State<Shared>, Path(id): Path<String>) -> Response {
    let c = &d.coordinator;
    let row = match stored(c, &id) {
        Ok(r) => r,
        Err(r) => return r,
    };
    super::html(super::job_live_fragment(c, &row))
}

#[derive(serde::Deserialize)]
pub(super) struct Filter {
    pub(super) state: Option<String>,
}

/// The jobs table alone (the jobs page refreshes it every 2 s).
pub(super) async fn jobs_table(State(d): State<Shared>, Query(filter): Query<Filter>) -> Response {
    match super::all_jobs(&d.coordinator) {
        Ok(jobs) => super::html(html::jobs_table(&jobs, filter.state.as_deref(), now_unix())),
        Err(r) => r,
    }
}
