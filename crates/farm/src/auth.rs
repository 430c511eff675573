//! The two tokens: the client token (`FTW_TOKEN`) for the job service and
//! reflection, the worker token (`FTW_WORKER_TOKEN`) for the worker
//! service. When the coordinator has one, every call of its services must
//! carry `authorization: Bearer <token>`, else it fails with
//! UNAUTHENTICATED; a client token cannot open a worker session and a worker
//! token cannot submit. The health service stays open for probes.
//!
//! Workers may instead (or also) have a credential each
//! (`FTW_WORKER_CREDENTIALS`, a file of `identity token` lines): a session
//! that presents one carries that identity ([`WorkerIdentity`]), which
//! outlives the session (`dispatch/identity.rs`).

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
    /// Workers' own credentials: (identity, token).
    credentials: Arc<Vec<(Arc<str>, Arc<str>)>>,
    /// The setting that holds it, for the messages (`FTW_TOKEN`).
    setting: &'static str,
}

impl TokenCheck {
    /// Checks against `token` (the value of `setting`), or lets everything
    /// through when `None`.
    pub(crate) fn new(token: Option<String>, setting: &'static str) -> TokenCheck {
        TokenCheck {
            token: token.filter(|t| !t.is_empty()).map(Arc::from),
            credentials: Arc::new(Vec::new()),
            setting,
        }
    }

    /// Also lets through each of `credentials` (identity, token), marking
    /// the request with its [`WorkerIdentity`].
    pub(crate) fn with_credentials(mut self, credentials: &[(String, String)]) -> TokenCheck {
        self.credentials = Arc::new(
            credentials
                .iter()
                .map(|(i, t)| (Arc::from(i.as_str()), Arc::from(t.as_str())))
                .collect(),
        );
        self
    }

    /// True when a token is required.
    pub(crate) fn is_enabled(&self) -> bool {
        self.token.is_some() || !self.credentials.is_empty()
    }
}

/// The identity of the worker credential a request presented.
#[derive(Debug, Clone)]
pub(crate) struct WorkerIdentity(pub(crate) Arc<str>);

/// Reads a credentials file: one `identity token` per line (blank lines
/// and `#` comments skipped); identities are 1-64 printable characters
/// without spaces, tokens at least `min_chars` long, both unique. The error
/// names the file's setting and the line.
pub fn read_credentials(text: &str, min_chars: usize) -> Result<Vec<(String, String)>, String> {
    const SETTING: &str = "FTW_WORKER_CREDENTIALS";
    let mut out: Vec<(String, String)> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let n = n + 1;
        let mut parts = line.split_whitespace();
        let (Some(identity), Some(token), None) = (parts.next(), parts.next(), parts.next()) else {
            return Err(format!(
                "{SETTING}: line {n}: expected `identity token` (two words)"
            ));
        };
        if identity.chars().count() > 64 || identity.chars().any(|c| c.is_control()) {
            return Err(format!(
                "{SETTING}: line {n}: an identity is 1-64 printable characters"
            ));
        }
        if identity.starts_with("address:") {
            return Err(format!(
                "{SETTING}: line {n}: an identity may not start with `address:` (the identity of workers without a credential)"
            ));
        }
        if token.chars().count() < min_chars || !token.is_ascii() {
            return Err(format!(
                "{SETTING}: line {n}: the token of `{identity}` must be at least {min_chars} ASCII characters"
            ));
        }
        if out.iter().any(|(i, _)| i == identity) {
            return Err(format!(
                "{SETTING}: line {n}: identity `{identity}` given twice"
            ));
        }
        if out.iter().any(|(_, t)| t == token) {
            return Err(format!(
                "{SETTING}: line {n}: a token given twice (each worker has its own)"
            ));
        }
        out.push((identity.to_string(), token.to_string()));
    }
    Ok(out)
}

/// Equality in time independent of where the inputs differ.
pub(crate) fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

impl tonic::service::Interceptor for TokenCheck {
    fn call(&mut self, request: Request<()>) -> Result<Request<()>, Status> {
        if !self.is_enabled() {
            return Ok(request);
        }
        let given = request
            .metadata()
            .get("authorization")
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "))
            .map(str::to_string);
        // Every credential is compared, in constant time each.
        let credential = given.as_deref().and_then(|g| {
            self.credentials
                .iter()
                .fold(None, |found, (identity, token)| {
                    if same(g.as_bytes(), token.as_bytes()) {
                        Some(identity.clone())
                    } else {
                        found
                    }
                })
        });
        if let Some(identity) = credential {
            let mut request = request;
            request.extensions_mut().insert(WorkerIdentity(identity));
            return Ok(request);
        }
        let shared = self.token.as_ref();
        match given {
            Some(g) if shared.is_some_and(|t| same(g.as_bytes(), t.as_bytes())) => Ok(request),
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

    #[test]
    fn a_worker_credential_marks_its_identity_and_the_shared_token_none() {
        let creds = read_credentials(
            "# two workers\nw1 aaaaaaaaaaaaaaaa\n\nw2 bbbbbbbbbbbbbbbb\n",
            16,
        )
        .unwrap();
        let mut check = TokenCheck::new(Some("shared-shared-shared".into()), "FTW_WORKER_TOKEN")
            .with_credentials(&creds);
        let with = |t: &str| {
            AddToken::new(Some(t))
                .unwrap()
                .call(Request::new(()))
                .unwrap()
        };
        let r = check.call(with("bbbbbbbbbbbbbbbb")).unwrap();
        assert_eq!(&*r.extensions().get::<WorkerIdentity>().unwrap().0, "w2");
        let r = check.call(with("shared-shared-shared")).unwrap();
        assert!(r.extensions().get::<WorkerIdentity>().is_none());
        assert_eq!(
            check.call(with("cccccccccccccccc")).unwrap_err().code(),
            tonic::Code::Unauthenticated
        );
        // Credentials alone require one of them.
        let mut only = TokenCheck::new(None, "FTW_WORKER_TOKEN").with_credentials(&creds);
        assert!(only.call(Request::new(())).is_err());
        assert!(only.call(with("aaaaaaaaaaaaaaaa")).is_ok());
    }

    #[test]
    fn a_bad_credentials_file_names_the_line() {
        for (text, what) in [
            ("w1\n", "line 1: expected"),
            (
                "w1 short\n",
                "line 1: the token of `w1` must be at least 16",
            ),
            (
                "w1 aaaaaaaaaaaaaaaa\nw1 bbbbbbbbbbbbbbbb\n",
                "line 2: identity `w1` given twice",
            ),
            (
                "w1 aaaaaaaaaaaaaaaa\nw2 aaaaaaaaaaaaaaaa\n",
                "line 2: a token given twice",
            ),
            (
                "# who\n\naddress:10.0.0.7 aaaaaaaaaaaaaaaa\n",
                "line 3: an identity may not start with `address:`",
            ),
        ] {
            let e = read_credentials(text, 16).unwrap_err();
            assert!(
                e.starts_with("FTW_WORKER_CREDENTIALS: ") && e.contains(what),
                "{e}"
            );
        }
    }
}
