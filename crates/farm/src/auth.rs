//! The two tokens: the client token (`FTW_TOKEN`) for the job service and
//! reflection, the worker token (`FTW_WORKER_TOKEN`) for the worker
//! service. When the coordinator has one, every call of its services must
//! carry `authorization: Bearer <token>`, else it fails with
//! UNAUTHENTICATED; a client token cannot open a worker session and a worker
//! token cannot submit. The health service stays open for probes.

use std::sync::Arc;
use thiserror::Error;
use tonic::metadata::MetadataValue;
use tonic::{Request, Status};

/// A token that cannot be sent as a header.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("FTW_TOKEN: must be printable ASCII")]
pub struct TokenError;

/// The server-side check of one token.
#[derive(Clone, Default)]
pub(crate) struct TokenCheck {
    token: Option<Arc<str>>,
    /// The setting that holds it, for the messages (`FTW_TOKEN`).
    setting: &'static str,
}

impl TokenCheck {
    /// Checks against `token` (the value of `setting`), or lets everything
    /// through when `None`.
    pub(crate) fn new(token: Option<String>, setting: &'static str) -> TokenCheck {
        TokenCheck {
            token: token.filter(|t| !t.is_empty()).map(Arc::from),
            setting,
        }
    }

    /// True when a token is required.
    pub(crate) fn is_enabled(&self) -> bool {
        self.token.is_some()
    }
}

/// Equality in time independent of where the inputs differ.
pub(crate) fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

impl tonic::service::Interceptor for TokenCheck {
    fn call(&mut self, request: Request<()>) -> Result<Request<()>, Status> {
        let Some(token) = &self.token else {
            return Ok(request);
        };
        let given = request
            .metadata()
            .get("authorization")
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "));
        match given {
            Some(g) if same(g.as_bytes(), token.as_bytes()) => Ok(request),
            Some(_) => Err(Status::unauthenticated(format!(
                "wrong token ({})",
                self.setting
            ))),
            None => Err(Status::unauthenticated(format!(
                "this service requires a token: set {} (metadata `authorization: Bearer <token>`)",
                self.setting
            ))),
        }
    }
}

/// The client side: adds the token to every call when one is set.
#[derive(Clone, Default)]
pub struct AddToken {
    header: Option<MetadataValue<tonic::metadata::Ascii>>,
}

impl AddToken {
    /// Adds `token` (if any); the error names `FTW_TOKEN` when it is not
    /// valid header text.
    pub fn new(token: Option<&str>) -> Result<AddToken, TokenError> {
        let header = match token.filter(|t| !t.is_empty()) {
            None => None,
            Some(t) => Some(format!("Bearer {t}").parse().map_err(|_| TokenError)?),
        };
        Ok(AddToken { header })
    }
}

impl tonic::service::Interceptor for AddToken {
    fn call(&mut self, mut request: Request<()>) -> Result<Request<()>, Status> {
        if let Some(h) = &self.header {
            request.metadata_mut().insert("authorization", h.clone());
        }
        Ok(request)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tonic::service::Interceptor;

    #[test]
    fn tokens_are_checked_exactly() {
        let mut check = TokenCheck::new(Some("s3cret".into()), "FTW_TOKEN");
        let mut good = AddToken::new(Some("s3cret")).unwrap();
        let mut bad = AddToken::new(Some("s3cre")).unwrap();
        let ok = good.call(Request::new(())).unwrap();
        assert!(check.call(ok).is_ok());
        let wrong = bad.call(Request::new(())).unwrap();
        assert_eq!(
            check.call(wrong).unwrap_err().code(),
            tonic::Code::Unauthenticated
        );
        assert_eq!(
            check.call(Request::new(())).unwrap_err().code(),
            tonic::Code::Unauthenticated
        );
        let mut open = TokenCheck::new(None, "FTW_TOKEN");
        assert!(open.call(Request::new(())).is_ok());
        assert!(!TokenCheck::new(Some(String::new()), "FTW_TOKEN").is_enabled());
    }
}
