//! An HTTP server on a thread and a runtime of its own: the metrics
//! endpoint and the dashboard run this way, so no load on the gRPC side
//! (thousands of waiting calls, a blocked runtime) can delay a scrape or a
//! page. It listens to the coordinator's shutdown like every other loop:
//! when it fires, the server and its connections (a dashboard's event
//! streams too) are dropped with the thread's runtime, and the thread ends.

use crate::shutdown::Shutdown;
use std::net::SocketAddr;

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
                    // The peer's address for the handlers that need it
                    // (the dashboard's login limit).
                    served = axum::serve(
                        listener,
                        app.into_make_service_with_connect_info::<SocketAddr>(),
                    ) => {
                        if let Err(e) = served {
                            tracing::error!(server = %what, error = %e, "stopped");
                        }
                    }
                    _ = shutdown.recv() => {}
                }
            });
        })
        .map_err(|e| e.to_string())?;
    Ok(bound)
}
