//! The gRPC port's connections, before tonic sees them: at most
//! [`GRPC_MAX_CONNECTIONS`] at once (one more is closed as soon as it is
//! accepted), and a connection that has not sent its first bytes (the
//! HTTP/2 preface in plaintext, 24 bytes; the first byte of a TLS hello)
//! within [`GRPC_PREFACE_TIMEOUT`] is closed, so that half-sent connections
//! cannot hold the process's descriptors. After the preface, HTTP/2
//! keepalive pings (coordinator.rs) close a peer that stops answering.
//!
//! Each connection waits for its preface on a task of its own, so one slow
//! peer delays no other; the bytes read are given to tonic first.

use std::io;
use std::pin::Pin;
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{mpsc, OwnedSemaphorePermit, Semaphore};
use tokio_stream::wrappers::ReceiverStream;
use tonic::transport::server::{Connected, TcpConnectInfo};

/// Most gRPC connections (workers and clients) open at once.
pub const GRPC_MAX_CONNECTIONS: usize = 1024;
/// Longest a new gRPC connection may take to send its first bytes.
pub const GRPC_PREFACE_TIMEOUT: Duration = Duration::from_secs(10);

/// The client preface of HTTP/2, what a plaintext connection starts with.
const PREFACE_BYTES: usize = 24;

/// An accepted connection: its first bytes already read (served first),
/// and its permit, given back when tonic drops it.
pub(crate) struct Conn {
    stream: TcpStream,
    head: Vec<u8>,
    at: usize,
    _permit: OwnedSemaphorePermit,
}

impl Connected for Conn {
    type ConnectInfo = TcpConnectInfo;

    fn connect_info(&self) -> TcpConnectInfo {
        self.stream.connect_info()
    }
}

impl AsyncRead for Conn {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        if self.at < self.head.len() {
            let n = buf.remaining().min(self.head.len() - self.at);
            let at = self.at;
            buf.put_slice(&self.head[at..at + n]);
            self.at += n;
            return Poll::Ready(Ok(()));
        }
        Pin::new(&mut self.stream).poll_read(cx, buf)
    }
}

impl AsyncWrite for Conn {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.stream).poll_write(cx, buf)
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.stream).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.stream).poll_shutdown(cx)
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.stream).poll_write_vectored(cx, bufs)
    }

    fn is_write_vectored(&self) -> bool {
        self.stream.is_write_vectored()
    }
}

/// Reads the first `need` bytes of `stream` (fewer if it ends), within
/// [`GRPC_PREFACE_TIMEOUT`]; None when the peer is too slow or gone.
async fn first_bytes(stream: &mut TcpStream, need: usize) -> Option<Vec<u8>> {
    let mut head = vec![0u8; need];
    let mut got = 0;
    let read = async {
        while got < need {
            match stream.read(&mut head[got..]).await {
                Ok(0) | Err(_) => return got > 0,
                Ok(n) => got += n,
            }
        }
        true
    };
    match tokio::time::timeout(GRPC_PREFACE_TIMEOUT, read).await {
        Ok(true) => {
            head.truncate(got);
            Some(head)
        }
        _ => None,
    }
}

/// The connections of `listener` for tonic, bounded as the module says;
/// `tls` when the server runs TLS (only the hello's first byte is awaited).
pub(crate) fn incoming(listener: TcpListener, tls: bool) -> ReceiverStream<io::Result<Conn>> {
    let (tx, rx) = mpsc::channel(64);
    let permits = std::sync::Arc::new(Semaphore::new(GRPC_MAX_CONNECTIONS));
    let need = if tls { 1 } else { PREFACE_BYTES };
    tokio::spawn(async move {
        let mut refused: u64 = 0;
        loop {
            let (mut stream, _) = tokio::select! {
                accepted = listener.accept() => match accepted {
                    Ok(s) => s,
                    Err(e) => {
                        // Out of descriptors or a connection reset before
                        // it was taken: try again soon.
                        tracing::warn!(error = %e, "gRPC accept failed");
                        tokio::time::sleep(Duration::from_millis(50)).await;
                        continue;
                    }
                },
                // The server is gone (shut down): stop accepting.
                _ = tx.closed() => return,
            };
            let Ok(permit) = permits.clone().try_acquire_owned() else {
                if refused.checked_rem(1000) == Some(0) {
                    tracing::warn!(
                        refused = refused + 1,
                        "{GRPC_MAX_CONNECTIONS} gRPC connections open already; connection closed"
                    );
                }
                refused += 1;
                continue;
            };
            let _ = stream.set_nodelay(true);
            let tx = tx.clone();
            tokio::spawn(async move {
                if let Some(head) = first_bytes(&mut stream, need).await {
                    let conn = Conn {
                        stream,
                        head,
                        at: 0,
                        _permit: permit,
                    };
                    let _ = tx.send(Ok(conn)).await;
                }
            });
        }
    });
    ReceiverStream::new(rx)
}
