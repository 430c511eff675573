//! An HTTP server on a thread and a runtime of its own: the metrics
//! endpoint and the dashboard run this way, so no load on the gRPC side
//! (thousands of waiting calls, a blocked runtime) can delay a scrape or a
//! page.

use std::net::SocketAddr;

/// Binds `addr` here (a taken port is the caller's error) and serves `app`
/// from a thread named `name`; returns the bound address.
pub(crate) fn serve_on_own_thread(
    name: &str,
    addr: SocketAddr,
    app: axum::Router,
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
                if let Err(e) = axum::serve(listener, app).await {
                    tracing::error!(server = %what, error = %e, "stopped");
                }
            });
        })
        .map_err(|e| e.to_string())?;
    Ok(bound)
}
