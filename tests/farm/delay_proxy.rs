//! A TCP proxy on 127.0.0.1 that delays each direction by a fixed time: a
//! worker "on another machine" for the farm tests and benchmarks. Bytes are
//! forwarded in order, each chunk held until `delay` after it was read, so
//! the link has the latency of a long wire and the bandwidth of loopback
//! (a round trip costs `2 * delay`, pipelined traffic does not queue).
//!
//! The proxy runs on its own one-thread runtime and stops, with every
//! connection, when it is dropped.

use std::net::SocketAddr;
use std::time::Duration;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::mpsc;
use tokio::time::Instant;

/// A running proxy: connect to `port` to reach the target with the delay.
pub struct DelayProxy {
    /// The proxy's port on 127.0.0.1.
    pub port: u16,
    runtime: Option<tokio::runtime::Runtime>,
}

impl DelayProxy {
    /// A proxy to `127.0.0.1:target` holding every chunk `delay` in each
    /// direction.
    pub fn start(target: u16, delay: Duration) -> DelayProxy {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .unwrap();
        let listener = runtime.block_on(TcpListener::bind("127.0.0.1:0")).unwrap();
        let port = listener.local_addr().unwrap().port();
        let target = SocketAddr::from(([127, 0, 0, 1], target));
        runtime.spawn(async move {
            while let Ok((inbound, _)) = listener.accept().await {
                tokio::spawn(async move {
                    let Ok(outbound) = TcpStream::connect(target).await else {
                        return;
                    };
                    let _ = inbound.set_nodelay(true);
                    let _ = outbound.set_nodelay(true);
                    let (ri, wi) = inbound.into_split();
                    let (ro, wo) = outbound.into_split();
                    tokio::spawn(pipe(ri, wo, delay));
                    tokio::spawn(pipe(ro, wi, delay));
                });
            }
        });
        DelayProxy {
            port,
            runtime: Some(runtime),
        }
    }
}

impl Drop for DelayProxy {
    fn drop(&mut self) {
        if let Some(rt) = self.runtime.take() {
            rt.shutdown_background();
        }
    }
}

/// Copies `from` to `to`, each chunk written `delay` after it was read; an
/// end of stream is passed on (after the same delay) as a write shutdown.
async fn pipe(
    mut from: tokio::net::tcp::OwnedReadHalf,
    mut to: tokio::net::tcp::OwnedWriteHalf,
    delay: Duration,
) {
    let (tx, mut rx) = mpsc::unbounded_channel::<(Instant, Vec<u8>)>();
    let writer = tokio::spawn(async move {
        while let Some((due, chunk)) = rx.recv().await {
            tokio::time::sleep_until(due).await;
            if chunk.is_empty() {
                break;
            }
            if to.write_all(&chunk).await.is_err() {
                return;
            }
        }
        let _ = to.shutdown().await;
    });
    let mut buf = vec![0u8; 64 * 1024];
    loop {
        let n = from.read(&mut buf).await.unwrap_or(0);
        if tx
            .send((Instant::now() + delay, buf[..n].to_vec()))
            .is_err()
            || n == 0
        {
            break;
        }
    }
    let _ = writer.await;
}
