//! What stands between the dashboard and a hostile page or a guesser:
//! the request checks (Host, and same origin for every state-changing
//! request), the login sessions, the login rate limit and the security
//! headers of every answer (a page's own scripts run by a nonce of that
//! answer, given in place of `html::SCRIPT_TAG`'s mark).
//!
//! - Without a client token, only requests addressed to a loopback name
//!   (`127.0.0.1`, `localhost`, `[::1]`) are answered: a page elsewhere that
//!   rebinds its own name to this address (DNS rebinding) is refused.
//! - A POST (cancel, submit, login, logout) is refused with 403 when the
//!   browser says it comes from another site: `Sec-Fetch-Site` other than
//!   `same-origin`, or an `Origin` (other than `null`, which tells nothing)
//!   or `Referer` whose host is not the request's `Host`. A request with
//!   none of them is not a browser's, and passes; across sites a browser
//!   also sends no session cookie (`SameSite=Strict`).
//! - The cookie holds a random session id (256 bits from the system's
//!   generator), never the token; a session ends at logout or after
//!   [`SESSION_LIFETIME`].
//! - Wrong logins are limited per peer address ([`LOGIN_BURST`] at once,
//!   one more every [`LOGIN_REFILL`]); beyond, every login from there is
//!   429 (a right one too, so the limit tells a guesser nothing).

use axum::http::{header, HeaderMap, HeaderValue, Method};
use std::collections::HashMap;
use std::net::IpAddr;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How long a login lasts.
pub(super) const SESSION_LIFETIME: Duration = Duration::from_secs(12 * 3600);

/// Most sessions kept at once (the oldest goes first).
const MAX_SESSIONS: usize = 10_000;

/// Wrong logins a peer may make at once.
pub(super) const LOGIN_BURST: u32 = 10;

/// One more wrong login per this long.
pub(super) const LOGIN_REFILL: Duration = Duration::from_secs(6);

/// Most peers whose wrong logins are remembered.
const MAX_PEERS: usize = 10_000;

/// The host (without port, brackets kept for IPv6) of a `host[:port]`.
fn host_part(authority: &str) -> &str {
    if authority.starts_with('[') {
        return authority.split_inclusive(']').next().unwrap_or(authority);
    }
    authority.split(':').next().unwrap_or(authority)
}

/// True for a loopback name: `localhost`, `127.x.y.z`, `[::1]`.
fn is_loopback_host(host: &str) -> bool {
    let host = host.trim_end_matches('.').to_ascii_lowercase();
    if host == "localhost" || host.ends_with(".localhost") {
        return true;
    }
    let ip = host.trim_start_matches('[').trim_end_matches(']');
    ip.parse::<IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// The request's `Host` (HTTP/1.1; the `:authority` of HTTP/2 arrives as it).
fn host(headers: &HeaderMap) -> Option<&str> {
    headers.get(header::HOST).and_then(|v| v.to_str().ok())
}

/// Why a request addressed to a name other than a loopback one is refused
/// when no token is set, if it is.
pub(super) fn check_host(headers: &HeaderMap) -> Result<(), String> {
    match host(headers) {
        Some(h) if is_loopback_host(host_part(h)) => Ok(()),
        h => Err(format!(
            "Host {:?} refused: without FTW_TOKEN the dashboard answers only requests to a \
             loopback address (127.0.0.1, localhost, [::1]); set FTW_TOKEN to serve it to others\n",
            h.unwrap_or("")
        )),
    }
}

/// `scheme://host[:port][/...]` -> `host:port` with the scheme's default
/// port made explicit; `None` when it is not such a URL.
fn origin_authority(url: &str) -> Option<String> {
    let (scheme, rest) = url.split_once("://")?;
    let authority = rest.split(['/', '?', '#']).next()?.to_ascii_lowercase();
    let authority = authority.rsplit('@').next()?.to_string();
    Some(with_port(&authority, scheme))
}

/// `host` with `:80` (http) or `:443` (https) added when it has no port.
fn with_port(authority: &str, scheme: &str) -> String {
    let has_port = match authority.rfind(']') {
        Some(i) => authority[i..].contains(':'),
        None => authority.contains(':'),
    };
    if has_port {
        authority.to_string()
    } else {
        let port = if scheme.eq_ignore_ascii_case("https") {
            443
        } else {
            80
        };
        format!("{authority}:{port}")
    }
}

/// True for the methods that change nothing.
pub(super) fn is_safe(method: &Method) -> bool {
    matches!(*method, Method::GET | Method::HEAD | Method::OPTIONS)
}

/// Why a state-changing request is refused as cross-site, if it is (see
/// the module docs).
pub(super) fn check_same_origin(headers: &HeaderMap) -> Result<(), String> {
    let get = |name: &str| headers.get(name).and_then(|v| v.to_str().ok());
    let refuse = |what: &str| Err(format!("cross-site request refused ({what})\n"));
    let fetch_site = get("sec-fetch-site");
    if let Some(site) = fetch_site {
        if !site.eq_ignore_ascii_case("same-origin") {
            return refuse(&format!("Sec-Fetch-Site: {site}"));
        }
    }
    let Some(host) = host(headers).map(str::to_ascii_lowercase) else {
        return refuse("no Host");
    };
    let matches = |url: &str| {
        origin_authority(url).is_some_and(|a| {
            let scheme = url.split("://").next().unwrap_or("http");
            a == with_port(&host, scheme)
        })
    };
    if let Some(origin) = get("origin") {
        // Our own pages send `null` for a form under `Referrer-Policy:
        // no-referrer`, as any page may: it tells nothing, and
        // `Sec-Fetch-Site` (sent to loopback and HTTPS addresses) and the
        // `SameSite=Strict` session cookie decide.
        if origin != "null" && !matches(origin) {
            return refuse(&format!("Origin: {origin}"));
        }
    }
    if let Some(referer) = get("referer") {
        if !matches(referer) {
            return refuse("Referer of another site");
        }
    }
    Ok(())
}

/// The security headers every answer carries; `nonce` is the one the
/// answer's own scripts carry (an HTML page), else no script runs.
pub(super) fn security_headers(headers: &mut HeaderMap, nonce: Option<&str>) {
    // The pages' own scripts (by nonce) and inline styles; nothing from
    // elsewhere, no framing, forms only to here.
    let scripts = nonce.map_or("'none'".to_string(), |n| format!("'nonce-{n}'"));
    let csp = format!(
        "default-src 'none'; script-src {scripts}; style-src 'unsafe-inline'; \
         img-src 'self' data:; connect-src 'self'; form-action 'self'; \
         frame-ancestors 'none'; base-uri 'none'"
    );
    if let Ok(v) = HeaderValue::from_str(&csp) {
        headers.insert(header::CONTENT_SECURITY_POLICY, v);
    }
    for (name, value) in [
        (header::X_FRAME_OPTIONS, "DENY"),
        (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
        (header::REFERRER_POLICY, "no-referrer"),
    ] {
        headers.insert(name, HeaderValue::from_static(value));
    }
}

/// `bytes` random bytes from the system's generator as hex; `None` when
/// it fails.
pub(super) fn random_hex(bytes: usize) -> Option<String> {
    let mut b = vec![0u8; bytes];
    ring::rand::SecureRandom::fill(&ring::rand::SystemRandom::new(), &mut b).ok()?;
    Some(b.iter().map(|x| format!("{x:02x}")).collect())
}

/// The login sessions: random ids, each with its end.
pub(super) struct Sessions {
    ends: Mutex<HashMap<String, Instant>>,
}

impl Sessions {
    pub(super) fn new() -> Sessions {
        Sessions {
            ends: Mutex::new(HashMap::new()),
        }
    }

    fn ends(&self) -> std::sync::MutexGuard<'_, HashMap<String, Instant>> {
        self.ends.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A new session's id (64 hex digits), valid for [`SESSION_LIFETIME`];
    /// `None` when the system's generator fails.
    pub(super) fn start(&self) -> Option<String> {
        let id = random_hex(32)?;
        let now = Instant::now();
        let mut ends = self.ends();
        ends.retain(|_, end| *end > now);
        if ends.len() >= MAX_SESSIONS {
            if let Some(oldest) = ends.iter().min_by_key(|(_, e)| **e).map(|(k, _)| k.clone()) {
                ends.remove(&oldest);
            }
        }
        ends.insert(id.clone(), now + SESSION_LIFETIME);
        Some(id)
    }

    /// True while session `id` lasts.
    pub(super) fn is_valid(&self, id: &str) -> bool {
        let now = Instant::now();
        let mut ends = self.ends();
        match ends.get(id) {
            Some(end) if *end > now => true,
            Some(_) => {
                ends.remove(id);
                false
            }
            None => false,
        }
    }

    /// Ends session `id` (logout).
    pub(super) fn end(&self, id: &str) {
        self.ends().remove(id);
    }

    /// Moves every session's end by `by` earlier (the expiry test).
    #[cfg(test)]
    pub(super) fn age(&self, by: Duration) {
        for end in self.ends().values_mut() {
            *end = end.checked_sub(by).unwrap_or_else(Instant::now);
        }
    }
}

/// Each peer's bucket: what was left, and when.
type Buckets = HashMap<IpAddr, (f64, Instant)>;

/// Wrong logins per peer: a bucket of [`LOGIN_BURST`] refilled one per
/// [`LOGIN_REFILL`].
pub(super) struct LoginLimit {
    peers: Mutex<Buckets>,
}

impl LoginLimit {
    pub(super) fn new() -> LoginLimit {
        LoginLimit {
            peers: Mutex::new(HashMap::new()),
        }
    }

    /// The peer's bucket now, and the map (locked).
    fn level(&self, peer: IpAddr) -> (std::sync::MutexGuard<'_, Buckets>, f64) {
        let now = Instant::now();
        let peers = self.peers.lock().unwrap_or_else(|p| p.into_inner());
        let level = peers
            .get(&peer)
            .map_or(f64::from(LOGIN_BURST), |(left, at)| {
                (left + now.duration_since(*at).as_secs_f64() / LOGIN_REFILL.as_secs_f64())
                    .min(f64::from(LOGIN_BURST))
            });
        (peers, level)
    }

    /// `None` when the peer may try a login now, else how long it waits.
    pub(super) fn check(&self, peer: IpAddr) -> Option<Duration> {
        let (peers, level) = self.level(peer);
        drop(peers);
        (level < 1.0).then(|| LOGIN_REFILL.mul_f64(1.0 - level))
    }

    /// Counts a wrong login of the peer.
    pub(super) fn failed(&self, peer: IpAddr) {
        let (mut peers, level) = self.level(peer);
        if peers.len() >= MAX_PEERS && !peers.contains_key(&peer) {
            // Forget the peers whose buckets are full again.
            let now = Instant::now();
            peers.retain(|_, (left, at)| {
                *left + now.duration_since(*at).as_secs_f64() / LOGIN_REFILL.as_secs_f64()
                    < f64::from(LOGIN_BURST)
            });
        }
        peers.insert(peer, ((level - 1.0).max(0.0), Instant::now()));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn headers(pairs: &[(&str, &str)]) -> HeaderMap {
        let mut h = HeaderMap::new();
        for (k, v) in pairs {
            h.insert(
                axum::http::HeaderName::from_bytes(k.as_bytes()).unwrap(),
                HeaderValue::from_str(v).unwrap(),
            );
        }
        h
    }

    #[test]
    fn a_post_from_another_site_is_refused_and_one_from_here_passes() {
        let here = [("host", "127.0.0.1:8080")];
        for ok in [
            vec![],
            vec![("origin", "http://127.0.0.1:8080")],
            vec![("sec-fetch-site", "same-origin"), ("origin", "null")],
            // Our own form over plain HTTP to a LAN address, under
            // no-referrer: the session cookie (SameSite=Strict) decides.
            vec![("origin", "null")],
            vec![("referer", "http://127.0.0.1:8080/jobs/job-1")],
        ] {
            let h = headers(&[here.as_slice(), ok.as_slice()].concat());
            assert!(check_same_origin(&h).is_ok(), "{ok:?}");
        }
        for bad in [
            vec![("origin", "http://evil.example")],
            vec![("origin", "http://127.0.0.1:8081")],
            vec![("sec-fetch-site", "cross-site"), ("origin", "null")],
            vec![("referer", "http://evil.example/x")],
            vec![("sec-fetch-site", "cross-site")],
            vec![("sec-fetch-site", "same-site")],
            vec![
                ("sec-fetch-site", "same-origin"),
                ("origin", "http://evil.example"),
            ],
        ] {
            let h = headers(&[here.as_slice(), bad.as_slice()].concat());
            assert!(check_same_origin(&h).is_err(), "{bad:?}");
        }
        // Default ports are the same origin.
        let h = headers(&[
            ("host", "ftw.example"),
            ("origin", "https://ftw.example:443"),
        ]);
        assert!(check_same_origin(&h).is_ok());
    }

    #[test]
    fn without_a_token_only_loopback_names_are_answered() {
        for ok in [
            "127.0.0.1:8080",
            "localhost:8080",
            "[::1]:8080",
            "127.1.2.3",
            "LOCALHOST",
        ] {
            assert!(check_host(&headers(&[("host", ok)])).is_ok(), "{ok}");
        }
        for bad in [
            "evil.example:8080",
            "10.0.0.5:8080",
            "[::2]:80",
            "127.0.0.1.evil.example",
        ] {
            let e = check_host(&headers(&[("host", bad)])).unwrap_err();
            assert!(e.contains("FTW_TOKEN"), "{e}");
        }
        assert!(check_host(&HeaderMap::new()).is_err(), "no Host");
    }

    #[test]
    fn sessions_are_random_end_at_logout_and_expire() {
        let s = Sessions::new();
        let a = s.start().unwrap();
        let b = s.start().unwrap();
        assert_ne!(a, b);
        assert_eq!(a.len(), 64);
        assert!(s.is_valid(&a) && s.is_valid(&b));
        s.end(&a);
        assert!(!s.is_valid(&a));
        s.age(SESSION_LIFETIME);
        assert!(!s.is_valid(&b), "expired");
        assert!(!s.is_valid("anything"));
    }

    #[test]
    fn wrong_logins_are_limited_per_peer() {
        let l = LoginLimit::new();
        let peer: IpAddr = "10.0.0.1".parse().unwrap();
        for _ in 0..LOGIN_BURST {
            assert!(l.check(peer).is_none());
            l.failed(peer);
        }
        let wait = l.check(peer).expect("limited");
        assert!(wait <= LOGIN_REFILL, "{wait:?}");
        assert!(
            l.check("10.0.0.2".parse().unwrap()).is_none(),
            "another peer"
        );
    }
}
