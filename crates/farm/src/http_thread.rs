//! An HTTP server on a thread and a runtime of its own: the metrics
//! endpoint and the dashboard run this way, so no load on the gRPC side
//! (thousands of waiting calls, a blocked runtime) can delay a scrape or a
//! page. It listens to the coordinator's shutdown like every other loop:
//! when it fires, the server and its connections (a dashboard's event
//! streams too) are dropped with the thread's runtime, and the thread ends.
//!
//! What a peer can hold is bounded, so that half-sent requests cannot take
//! the process's descriptors (the gRPC port's too): each listener serves at
//! most [`HTTP_MAX_CONNECTIONS`] connections at once (one more is closed as
//! soon as it is accepted), and a connection that has not sent a whole
//! request head within [`HTTP_HEADER_TIMEOUT`], the first or the next one
//! on a kept-alive connection, is closed. A dashboard's event stream, once
//! its request is in, stays open (it is one of the connections).

use crate::shutdown::Shutdown;
use axum::extract::ConnectInfo;
use hyper_util::rt::{TokioIo, TokioTimer};
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::Semaphore;
use tower_service::Service;

/// Most connections one HTTP listener (metrics, dashboard) serves at once.
pub const HTTP_MAX_CONNECTIONS: usize = 256;
/// Longest a connection may take to send a request head (the first, or the
/// next one while it is kept alive) before it is closed.
pub const HTTP_HEADER_TIMEOUT: Duration = Duration::from_secs(10);

/// Binds `addr` here (a taken port is the caller's error) and serves `app`
/// from a thread named `name` until `shutdown`; returns the bound address.
/// The thread is not joined: it holds nothing that must be written before
/// the process ends.
pub(crate) fn serve_on_own_thread(
    name: &str,
    addr: SocketAddr,
    app: axum::Router,
    mut shutdown: Shutdown,
) -> Result<SocketAddr, String> {
    let listener = std::net::TcpListener::bind(addr).map_err(|e| e.to_string())?;
    listener.set_nonblocking(true).map_err(|e| e.to_string())?;
    let bound = listener.local_addr().map_err(|e| e.to_string())?;
    let what = name.to_string();
    std::thread::Builder::new()
        .name(name.into())
        .spawn(move || {
            let runtime = match tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
            {
                Ok(r) => r,
                Err(e) => {
                    tracing::error!(server = %what, error = %e, "not started");
                    return;
                }
            };
            runtime.block_on(async move {
                let listener = match tokio::net::TcpListener::from_std(listener) {
                    Ok(l) => l,
                    Err(e) => {
                        tracing::error!(server = %what, error = %e, "not started");
                        return;
                    }
                };
                tokio::select! {
                    _ = accept_loop(&what, listener, app) => {}
                    _ = shutdown.recv() => {}
                }
            });
        })
        .map_err(|e| e.to_string())?;
    Ok(bound)
}

/// Accepts connections for ever, each served on a task of its own while a
/// connection permit is free.
async fn accept_loop(what: &str, listener: tokio::net::TcpListener, app: axum::Router) {
    let permits = Arc::new(Semaphore::new(HTTP_MAX_CONNECTIONS));
    let mut refused: u64 = 0;
    loop {
        let (stream, peer) = match listener.accept().await {
            Ok(s) => s,
            Err(e) => {
                // Out of descriptors (the process's, not this listener's)
                // or a connection reset before it was taken: try again soon.
                tracing::warn!(server = %what, error = %e, "accept failed");
                tokio::time::sleep(Duration::from_millis(50)).await;
                continue;
            }
        };
        let Ok(permit) = permits.clone().try_acquire_owned() else {
            // Closed at once: the descriptor is given back now. Logged once
            // per thousand, so that a flood does not write one line each.
            if refused.checked_rem(1000) == Some(0) {
                tracing::warn!(
                    server = %what,
                    refused = refused + 1,
                    "{HTTP_MAX_CONNECTIONS} connections open already; connection closed"
                );
            }
            refused += 1;
            drop(stream);
            continue;
        };
        let app = app.clone();
        tokio::spawn(async move {
            let _permit = permit;
            // The peer's address for the handlers that need it (the
            // dashboard's login limit).
            let service = hyper::service::service_fn(
                move |mut request: http::Request<hyper::body::Incoming>| {
                    request.extensions_mut().insert(ConnectInfo(peer));
                    app.clone().call(request)
                },
            );
            let _ = hyper::server::conn::http1::Builder::new()
                .timer(TokioTimer::new())
                .header_read_timeout(HTTP_HEADER_TIMEOUT)
                .serve_connection(TokioIo::new(stream), service)
                .await;
        });
    }
}
