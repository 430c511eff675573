//! One server-wide fix of a status code: a request larger than the message
//! limit ([`crate::protocol::MAX_MESSAGE_BYTES`]) is refused by tonic's decoder with
//! `OUT_OF_RANGE`; the gRPC convention for a message over a limit is
//! `RESOURCE_EXHAUSTED`, which clients (and retry policies) expect. This
//! layer rewrites that one status, recognised by its message, in the
//! response headers (where a trailers-only error response carries it).

use std::future::Future;
use std::pin::Pin;
use std::task::{Context, Poll};

/// The layer, for `Server::builder().layer(...)`.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct TooLargeIsResourceExhausted;

impl<S> tower_layer::Layer<S> for TooLargeIsResourceExhausted {
    type Service = Rewrite<S>;

    fn layer(&self, inner: S) -> Rewrite<S> {
        Rewrite(inner)
    }
}

/// The service the layer wraps around the server's routes.
#[derive(Debug, Clone)]
pub(crate) struct Rewrite<S>(S);

/// True when the headers carry tonic's "message too large" decode error.
fn is_too_large(headers: &http::HeaderMap) -> bool {
    let status = headers.get("grpc-status").and_then(|v| v.to_str().ok());
    let message = headers
        .get("grpc-message")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    status == Some("11") && (message.contains("too large") || message.contains("too%20large"))
}

impl<S, B, R> tower_service::Service<http::Request<B>> for Rewrite<S>
where
    S: tower_service::Service<http::Request<B>, Response = http::Response<R>>,
    S::Future: Send + 'static,
{
    type Response = http::Response<R>;
    type Error = S::Error;
    type Future = Pin<Box<dyn Future<Output = Result<http::Response<R>, S::Error>> + Send>>;

    fn poll_ready(&mut self, cx: &mut Context<'_>) -> Poll<Result<(), S::Error>> {
        self.0.poll_ready(cx)
    }

    fn call(&mut self, request: http::Request<B>) -> Self::Future {
        let future = self.0.call(request);
        Box::pin(async move {
            let mut response = future.await?;
            if is_too_large(response.headers()) {
                response
                    .headers_mut()
                    .insert("grpc-status", http::HeaderValue::from_static("8"));
            }
            Ok(response)
        })
    }
}
