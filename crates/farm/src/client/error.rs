//! Why a client call failed ([`ClientError`]): every message names the
//! setting to fix (`--coordinator`, `FTW_TLS_CA`, `FTW_TOKEN`) or says what
//! the coordinator answered; [`ClientError::code`] gives it the gRPC status
//! name, for the front ends that report by code (the Python package).

use crate::auth::TokenError;
use std::path::PathBuf;
use thiserror::Error;

/// Why the client cannot talk to the coordinator.
///
/// The variants that carry another error print it in their message and do
/// not report it as their source, so a chain printed with `{:#}` names it
/// once.
#[derive(Debug, Error)]
pub enum ClientError {
    /// The address is not `http://` or `https://`.
    #[error("--coordinator: must be http://HOST:PORT or https://HOST:PORT, got {0:?}")]
    Scheme(String),
    /// The address does not parse.
    #[error("--coordinator: {url:?}: {error}")]
    Address {
        /// The address as given.
        url: String,
        /// What the parser said.
        error: tonic::transport::Error,
    },
    /// An `https` coordinator without `FTW_TLS_CA`.
    #[error("FTW_TLS_CA: an https coordinator needs the CA certificate (PEM) to trust")]
    NoCa,
    /// The CA file cannot be read.
    #[error("FTW_TLS_CA: {}: {error}", .path.display())]
    ReadCa {
        /// The file.
        path: PathBuf,
        /// What the system said.
        error: std::io::Error,
    },
    /// The TLS settings are refused.
    #[error("FTW_TLS_CA: {0}")]
    Tls(tonic::transport::Error),
    /// The connection failed.
    #[error("cannot reach the coordinator at {coordinator}: {error}")]
    Unreachable {
        /// The address.
        coordinator: String,
        /// Why.
        error: tonic::transport::Error,
    },
    /// The token is not valid header text.
    #[error(transparent)]
    Token(#[from] TokenError),
    /// The coordinator answered a call with an error status.
    #[error(transparent)]
    Status(#[from] tonic::Status),
    /// A result file's name would write outside the output directory.
    #[error("the coordinator sent a file with an unsafe name {0:?}")]
    UnsafeName(String),
    /// A result file's bytes do not match the digest the coordinator
    /// stored with them.
    #[error("{name} arrived with SHA-256 {arrived}, the coordinator stored {stored}")]
    DigestMismatch {
        /// The file.
        name: String,
        /// The SHA-256 of what arrived.
        arrived: String,
        /// The SHA-256 the coordinator stored.
        stored: String,
    },
}

impl ClientError {
    /// The gRPC status name of the failure (`NOT_FOUND`): the coordinator's
    /// for a status; `INVALID_ARGUMENT` for an address or token that is not
    /// usable; `DATA_LOSS` for a result file that is unsafe or damaged;
    /// `UNAVAILABLE` for a coordinator that cannot be reached.
    pub fn code(&self) -> &'static str {
        match self {
            ClientError::Status(s) => code_name(s.code()),
            ClientError::Scheme(_) | ClientError::Address { .. } | ClientError::Token(_) => {
                "INVALID_ARGUMENT"
            }
            ClientError::UnsafeName(_) | ClientError::DigestMismatch { .. } => "DATA_LOSS",
            ClientError::NoCa
            | ClientError::ReadCa { .. }
            | ClientError::Tls(_)
            | ClientError::Unreachable { .. } => "UNAVAILABLE",
        }
    }

    /// What went wrong, without the code: the coordinator's message for a
    /// status, the error's own otherwise.
    pub fn message(&self) -> String {
        match self {
            ClientError::Status(s) => s.message().to_string(),
            other => other.to_string(),
        }
    }
}

/// The gRPC name of a status code (`NOT_FOUND`), as grpcio and the spec spell it.
fn code_name(code: tonic::Code) -> &'static str {
    use tonic::Code::*;
    match code {
        Ok => "OK",
        Cancelled => "CANCELLED",
        Unknown => "UNKNOWN",
        InvalidArgument => "INVALID_ARGUMENT",
        DeadlineExceeded => "DEADLINE_EXCEEDED",
        NotFound => "NOT_FOUND",
        AlreadyExists => "ALREADY_EXISTS",
        PermissionDenied => "PERMISSION_DENIED",
        ResourceExhausted => "RESOURCE_EXHAUSTED",
        FailedPrecondition => "FAILED_PRECONDITION",
        Aborted => "ABORTED",
        OutOfRange => "OUT_OF_RANGE",
        Unimplemented => "UNIMPLEMENTED",
        Internal => "INTERNAL",
        Unavailable => "UNAVAILABLE",
        DataLoss => "DATA_LOSS",
        Unauthenticated => "UNAUTHENTICATED",
    }
}
