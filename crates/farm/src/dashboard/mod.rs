//! The web dashboard (`ftw coordinator --http ADDR`): the jobs with their
//! state, generation, best ratio, evaluations, time and ETA (filtered by
//! state, refreshed every 2 s, a cancel button each); a job's page with its
//! figures and convergence chart kept current from its events (`live.rs`),
//! its result files and job file; a submit form that shows a refusal as the
//! CLI prints it; the connected workers; JSON of the same under `/api/`.
//!
//! The key decisions: it runs on a thread and a runtime of its own, like
//! the metrics endpoint, so no gRPC load can slow a page; pages are HTML
//! built on the server (`html.rs`) with the charts as inline SVG, since no
//! CDN or npm is reachable; with a client token on the coordinator, a
//! login form checks the token and gives a session (a random id in an
//! `HttpOnly`, `SameSite=Strict` cookie, never the token, never in a URL;
//! it ends at logout or after 12 hours), and every page and API call
//! without one is refused. Every request passes the checks of `guard.rs`
//! first (Host without a token, same origin for every POST) and every
//! answer carries its security headers.

mod guard;
mod html;
mod job_html;
mod live;

use crate::client::JobStatus;
use crate::shutdown::Shutdown;
use crate::state::Coordinator;
use axum::extract::{ConnectInfo, Path, Query, Request, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Redirect, Response};
use axum::routing::{get, post};
use axum::{Form, Router};
use live::Filter;
use std::net::SocketAddr;
use std::sync::Arc;

/// The cookie that carries the session id.
const COOKIE: &str = "ftw_session";

struct Dashboard {
    coordinator: Arc<Coordinator>,
    token: Option<String>,
    /// The logins' sessions.
    sessions: guard::Sessions,
    /// Wrong logins per peer.
    logins: guard::LoginLimit,
}

type Shared = Arc<Dashboard>;

/// Serves the dashboard on `addr` from a thread of its own until
/// `shutdown`; binding happens here, so a taken port is the caller's error.
pub(crate) fn serve_dashboard(
    addr: SocketAddr,
    coordinator: Arc<Coordinator>,
    token: Option<String>,
    shutdown: Shutdown,
) -> Result<SocketAddr, String> {
    let state = Arc::new(Dashboard {
        coordinator,
        token,
        sessions: guard::Sessions::new(),
        logins: guard::LoginLimit::new(),
    });
    crate::http_thread::serve_on_own_thread("ftw-dashboard", addr, router(state), shutdown)
}

/// The pages (and their forms), which send a visitor without the cookie to
/// the login form; what scripts and programs fetch, which answers 401
/// instead; and the login itself, open to all.
fn router(state: Shared) -> Router {
    let pages = Router::new()
        .route("/", get(jobs_page))
        .route("/jobs/{id}", get(job_page))
        .route("/jobs/{id}/spec", get(job_spec))
        .route("/jobs/{id}/files/{name}", get(job_file))
        .route("/jobs/{id}/cancel", get(cancel_form).post(cancel))
        .route("/submit", get(submit_form).post(submit))
        .route("/workers", get(workers_page))
        .route_layer(middleware::from_fn_with_state(state.clone(), pages_guard));
    let fetched = Router::new()
        .route("/jobs-table", get(live::jobs_table))
        .route("/jobs/{id}/live", get(live::job_live))
        .route("/jobs/{id}/events", get(live::job_events))
        .route("/api/jobs", get(api_jobs))
        .route("/api/workers", get(api_workers))
        .route_layer(middleware::from_fn_with_state(state.clone(), fetched_guard));
    Router::new()
        .merge(pages)
        .merge(fetched)
        .route("/login", get(login_form).post(login))
        .route("/logout", post(logout))
        .layer(middleware::from_fn_with_state(state.clone(), request_guard))
        .layer(middleware::map_response(with_security_headers))
        .with_state(state)
}

/// Every answer with its security headers; an HTML page's own scripts get
/// a nonce of this answer's (the one the policy lets run).
async fn with_security_headers(r: Response) -> Response {
    let is_html = r
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("text/html"));
    if !is_html {
        let mut r = r;
        guard::security_headers(r.headers_mut(), None);
        return r;
    }
    let (mut parts, body) = r.into_parts();
    let (Ok(bytes), Some(nonce)) = (
        axum::body::to_bytes(body, usize::MAX).await,
        guard::random_hex(16),
    ) else {
        return (StatusCode::INTERNAL_SERVER_ERROR, "page not rendered\n").into_response();
    };
    let page = String::from_utf8_lossy(&bytes)
        .replace(html::SCRIPT_TAG, &format!("<script nonce=\"{nonce}\">"));
    guard::security_headers(&mut parts.headers, Some(&nonce));
    parts.headers.remove(header::CONTENT_LENGTH);
    Response::from_parts(parts, axum::body::Body::from(page))
}

/// Every request: without a token, only to a loopback name; a POST only
/// from a page of this dashboard (`guard.rs`); else 403 with the reason.
async fn request_guard(State(d): State<Shared>, request: Request, next: Next) -> Response {
    let headers = request.headers();
    let checked = if d.token.is_none() {
        guard::check_host(headers)
    } else {
        Ok(())
    }
    .and_then(|()| {
        if guard::is_safe(request.method()) {
            Ok(())
        } else {
            guard::check_same_origin(headers)
        }
    });
    match checked {
        Ok(()) => next.run(request).await,
        Err(why) => {
            tracing::warn!(reason = %why.trim_end(), "dashboard request refused");
            (StatusCode::FORBIDDEN, why).into_response()
        }
    }
}

/// A page without the cookie: to the login form.
async fn pages_guard(State(d): State<Shared>, request: Request, next: Next) -> Response {
    if allowed(&d, request.headers()) {
        next.run(request).await
    } else {
        to_login()
    }
}

/// A fetch without the cookie: 401.
async fn fetched_guard(State(d): State<Shared>, request: Request, next: Next) -> Response {
    if allowed(&d, request.headers()) {
        next.run(request).await
    } else {
        unauthorized()
    }
}

/// The session id the request's cookie carries, if any.
fn session_of(headers: &HeaderMap) -> Option<&str> {
    headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|kv| kv.trim().split_once('='))
        .find(|(k, _)| *k == COOKIE)
        .map(|(_, v)| v)
}

/// True when the request may see the dashboard: no token is set, or its
/// cookie carries a session that lasts.
fn allowed(d: &Dashboard, headers: &HeaderMap) -> bool {
    d.token.is_none() || session_of(headers).is_some_and(|s| d.sessions.is_valid(s))
}

/// What a page answers without the cookie: the login form.
fn to_login() -> Response {
    Redirect::to("/login").into_response()
}

/// What an API call answers without the cookie.
fn unauthorized() -> Response {
    (StatusCode::UNAUTHORIZED, "log in at /login first\n").into_response()
}

fn html(body: String) -> Response {
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        body,
    )
        .into_response()
}

fn now_unix() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64)
}

/// A stored job as the pages show it.
fn job_status(c: &Coordinator, row: &crate::store::JobRow) -> JobStatus {
    crate::job_service::job_reply(c, row).into()
}

/// Every stored job, newest first.
fn all_jobs(c: &Coordinator) -> Result<Vec<JobStatus>, Response> {
    let rows = c
        .store()
        .jobs()
        .map_err(|e| (StatusCode::SERVICE_UNAVAILABLE, format!("store: {e}\n")).into_response())?;
    let counts = c
        .store()
        .evaluation_counts()
        .map_err(|e| (StatusCode::SERVICE_UNAVAILABLE, format!("store: {e}\n")).into_response())?;
    let mut jobs: Vec<JobStatus> = rows
        .iter()
        .map(|r| crate::job_service::job_reply_counted(c, r, &counts).into())
        .collect();
    jobs.sort_by_key(|j| std::cmp::Reverse(job_number(&j.id)));
    Ok(jobs)
}

/// `job-12` -> 12 (newest first in the table).
fn job_number(id: &str) -> u64 {
    id.rsplit('-')
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

async fn jobs_page(State(d): State<Shared>, Query(filter): Query<Filter>) -> Response {
    match all_jobs(&d.coordinator) {
        Ok(jobs) => html(html::jobs_page(&jobs, filter.state.as_deref(), now_unix())),
        Err(r) => r,
    }
}

/// The stored job `id`, or 404.
fn stored(c: &Coordinator, id: &str) -> Result<crate::store::JobRow, Response> {
    match c.store().job(id) {
        Ok(Some(row)) => Ok(row),
        Ok(None) => Err((StatusCode::NOT_FOUND, "no such job\n").into_response()),
        Err(e) => Err((StatusCode::SERVICE_UNAVAILABLE, format!("store: {e}\n")).into_response()),
    }
}

/// As [`stored`], for a page: an unknown id is a page that says so (404).
fn stored_page(c: &Coordinator, id: &str) -> Result<crate::store::JobRow, Response> {
    match c.store().job(id) {
        Ok(None) => {
            let mut r = html(job_html::unknown_job_page(id));
            *r.status_mut() = StatusCode::NOT_FOUND;
            Err(r)
        }
        _ => stored(c, id),
    }
}

async fn job_page(State(d): State<Shared>, Path(id): Path<String>) -> Response {
    let c = &d.coordinator;
    let row = match stored_page(c, &id) {
        Ok(r) => r,
        Err(r) => return r,
    };
    let job = job_status(c, &row);
    let chart = chart(c, &row);
    let stored_files = c.store().results(&id).unwrap_or_default();
    let result_json = stored_files
        .iter()
        .find(|f| f.name == "result.json")
        .and_then(|f| std::str::from_utf8(&f.content).ok());
    let design = result_json.and_then(job_html::design_table);
    let result = result_json.and_then(job_html::ResultFacts::of_result_json);
    let spec = job_html::SpecFacts::of_spec(&row.spec, row.format);
    let files: Vec<(String, usize)> = stored_files
        .into_iter()
        .map(|f| (f.name, f.content.len()))
        .collect();
    let view = job_html::JobView {
        job: &job,
        chart: chart.as_deref(),
        spec: spec.as_ref(),
        result: result.as_ref(),
        now_unix: now_unix(),
    };
    html(job_html::job_page(&view, design.as_deref(), &files))
}

/// The figures of a job's page that change ([`job_html::job_live`]), read
/// from the store.
fn job_live_fragment(c: &Coordinator, row: &crate::store::JobRow) -> String {
    let job = job_status(c, row);
    let chart = chart(c, row);
    let result = if row.state == crate::job_state::JobState::Succeeded {
        c.store()
            .results(&row.id)
            .unwrap_or_default()
            .iter()
            .find(|f| f.name == "result.json")
            .and_then(|f| std::str::from_utf8(&f.content).ok())
            .and_then(job_html::ResultFacts::of_result_json)
    } else {
        None
    };
    let spec = job_html::SpecFacts::of_spec(&row.spec, row.format);
    job_html::job_live(&job_html::JobView {
        job: &job,
        chart: chart.as_deref(),
        spec: spec.as_ref(),
        result: result.as_ref(),
        now_unix: now_unix(),
    })
}

/// The convergence chart of a job's stored generations (SVG text, drawn
/// for a screen from a phone's width up).
fn chart(c: &Coordinator, row: &crate::store::JobRow) -> Option<String> {
    let g = c.store().last_generation(&row.id).ok().flatten()?;
    let title = format!("{}: search fitness per generation", row.id);
    ftw_report::convergence_chart(
        &title,
        ftw_report::ChartLayout::SCREEN,
        &[ftw_report::Series {
            best_label: "best".into(),
            mean_label: "mean".into(),
            history: &g.history,
        }],
    )
    .ok()
}

/// The page that asks to confirm a cancel; a job that ended already is
/// shown instead.
async fn cancel_form(State(d): State<Shared>, Path(id): Path<String>) -> Response {
    let c = &d.coordinator;
    let row = match stored_page(c, &id) {
        Ok(r) => r,
        Err(r) => return r,
    };
    if row.state.is_final() {
        return Redirect::to(&format!("/jobs/{}", url_part(&id))).into_response();
    }
    html(job_html::cancel_page(&job_status(c, &row)))
}

/// `CancelJob` from the page: back to the job's page, or 409 with the
/// reason (it ended already).
async fn cancel(State(d): State<Shared>, Path(id): Path<String>) -> Response {
    match crate::job_service::cancel(&d.coordinator, &id) {
        Ok(_) => Redirect::to(&format!("/jobs/{}", url_part(&id))).into_response(),
        Err(s) => (status_of(&s), format!("{}\n", s.message())).into_response(),
    }
}

async fn submit_form() -> Response {
    html(html::submit_page(None, ""))
}

#[derive(serde::Deserialize)]
struct Submitted {
    spec: String,
}

/// `SubmitJob` from the form: to the new job's page, or the form again
/// with the refusal (the field, and the line for a file that does not
/// parse) and the text kept.
async fn submit(State(d): State<Shared>, Form(form): Form<Submitted>) -> Response {
    // Browsers send the textarea with CRLF line ends.
    let spec = form.spec.replace("\r\n", "\n");
    match crate::job_service::submit(&d.coordinator, &spec, 0) {
        Ok(job) => Redirect::to(&format!("/jobs/{}", url_part(&job.id))).into_response(),
        Err(s) => {
            let mut r = html(html::submit_page(Some(s.message()), &spec));
            *r.status_mut() = status_of(&s);
            r
        }
    }
}

/// The HTTP status of a gRPC refusal.
fn status_of(s: &tonic::Status) -> StatusCode {
    match s.code() {
        tonic::Code::InvalidArgument => StatusCode::BAD_REQUEST,
        tonic::Code::NotFound => StatusCode::NOT_FOUND,
        tonic::Code::FailedPrecondition => StatusCode::CONFLICT,
        tonic::Code::ResourceExhausted => StatusCode::SERVICE_UNAVAILABLE,
        _ => StatusCode::INTERNAL_SERVER_ERROR,
    }
}

/// A job id as a URL path segment (ids are `job-N`; anything else is cut
/// to what is safe).
fn url_part(id: &str) -> String {
    id.chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == '-')
        .collect()
}

/// `?download`: the file as an attachment rather than shown.
#[derive(serde::Deserialize)]
struct Download {
    download: Option<String>,
}

/// The `Content-Disposition` of a served file.
fn disposition(name: &str, download: &Download) -> String {
    let how = if download.download.is_some() {
        "attachment"
    } else {
        "inline"
    };
    let safe: String = name
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_'))
        .collect();
    format!("{how}; filename=\"{safe}\"")
}

async fn job_spec(
    State(d): State<Shared>,
    Path(id): Path<String>,
    Query(download): Query<Download>,
) -> Response {
    match stored_page(&d.coordinator, &id) {
        Ok(row) => {
            let (kind, ext) = if row.format == ftw_spec::Format::Json {
                ("application/json", "json")
            } else {
                ("text/plain; charset=utf-8", "toml")
            };
            let name = format!("{}.{ext}", url_part(&id));
            (
                [
                    (header::CONTENT_TYPE, kind.to_string()),
                    (header::CONTENT_DISPOSITION, disposition(&name, &download)),
                ],
                row.spec,
            )
                .into_response()
        }
        Err(r) => r,
    }
}

async fn job_file(
    State(d): State<Shared>,
    Path((id, name)): Path<(String, String)>,
    Query(download): Query<Download>,
) -> Response {
    let files = match d.coordinator.store().results(&id) {
        Ok(f) => f,
        // A damaged record is DATA_LOSS on gRPC; here it is not served.
        Err(e) => return (StatusCode::INTERNAL_SERVER_ERROR, format!("{e}\n")).into_response(),
    };
    let Some(file) = files.into_iter().find(|f| f.name == name) else {
        return (StatusCode::NOT_FOUND, "no such file\n").into_response();
    };
    let kind = match name.rsplit('.').next() {
        Some("svg") => "image/svg+xml",
        Some("json") => "application/json",
        Some("png") => "image/png",
        _ => "text/plain; charset=utf-8",
    };
    (
        [
            (header::CONTENT_TYPE, kind.to_string()),
            (header::CONTENT_DISPOSITION, disposition(&name, &download)),
        ],
        file.content,
    )
        .into_response()
}

async fn workers_page(State(d): State<Shared>) -> Response {
    html(html::workers_page(&d.coordinator.dispatcher().workers()))
}

#[derive(serde::Serialize)]
struct JobJson {
    id: String,
    name: String,
    state: &'static str,
    generations_done: u64,
    max_generations: u64,
    /// While running: search, re-ranking, refinement or verification.
    phase: String,
    /// The search's best fitness at the job's own fidelity.
    search_best: f64,
    /// The design's verified ratio (result.json `ratio`), once succeeded.
    ratio: Option<f64>,
    /// The fidelity `ratio` was measured at.
    verification: String,
    evaluations: u64,
    seconds: f64,
    /// The whole job's time left: fewest seconds (the search stalls as
    /// soon as it can) ...
    eta_seconds_at_least: Option<f64>,
    /// ... and most (it runs to its generation cap).
    eta_seconds_at_most: Option<f64>,
}

async fn api_jobs(State(d): State<Shared>) -> Response {
    let jobs = match all_jobs(&d.coordinator) {
        Ok(j) => j,
        Err(r) => return r,
    };
    let now = now_unix();
    let out: Vec<JobJson> = jobs
        .iter()
        .map(|j| {
            let (seconds, eta_seconds) = html::times(j, now);
            JobJson {
                id: j.id.clone(),
                name: j.name.clone(),
                state: j.state_name(),
                generations_done: j.generations_done,
                max_generations: j.max_generations,
                phase: j.phase.clone(),
                search_best: j.best_fitness,
                ratio: j.ratio,
                verification: j.verification.clone(),
                evaluations: j.evaluations,
                seconds,
                eta_seconds_at_least: eta_seconds.map(|e| e.at_least),
                eta_seconds_at_most: eta_seconds.map(|e| e.at_most),
            }
        })
        .collect();
    json(&out)
}

#[derive(serde::Serialize)]
struct WorkerJson {
    name: String,
    address: String,
    capacity: usize,
    holding: usize,
    ahead: usize,
    round_trip_seconds: Option<f64>,
    evaluations_per_second: f64,
    last_seen_seconds: f64,
    leases_expired: u64,
    draining: bool,
}

async fn api_workers(State(d): State<Shared>) -> Response {
    let out: Vec<WorkerJson> = d
        .coordinator
        .dispatcher()
        .workers()
        .into_iter()
        .map(|w| WorkerJson {
            name: w.name,
            address: w.address,
            capacity: w.capacity,
            holding: w.holding,
            ahead: w.ahead,
            round_trip_seconds: w.round_trip,
            evaluations_per_second: w.evaluations_per_second,
            last_seen_seconds: w.last_seen_seconds,
            leases_expired: w.expired,
            draining: w.draining,
        })
        .collect();
    json(&out)
}

fn json(value: &impl serde::Serialize) -> Response {
    match serde_json::to_string(value) {
        Ok(text) => ([(header::CONTENT_TYPE, "application/json")], text).into_response(),
        Err(e) => (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
    }
}

async fn login_form() -> Response {
    html(html::login_page(false))
}

#[derive(serde::Deserialize)]
struct Login {
    token: String,
}

/// Checks the token and starts a session: its id in the cookie
/// (`HttpOnly`, `SameSite=Strict`, whole site, for the session's life); a
/// wrong token is 401 with the form again; a peer past its wrong logins is
/// 429, right token or not.
async fn login(
    State(d): State<Shared>,
    ConnectInfo(peer): ConnectInfo<SocketAddr>,
    Form(form): Form<Login>,
) -> Response {
    let Some(token) = &d.token else {
        return Redirect::to("/").into_response();
    };
    if let Some(wait) = d.logins.check(peer.ip()) {
        let secs = wait.as_secs().max(1);
        tracing::warn!(%peer, "dashboard login refused: too many wrong tokens");
        return (
            StatusCode::TOO_MANY_REQUESTS,
            [(header::RETRY_AFTER, secs.to_string())],
            format!(
                "too many wrong tokens from {}: try again in {secs} s\n",
                peer.ip()
            ),
        )
            .into_response();
    }
    if !crate::auth::same(form.token.as_bytes(), token.as_bytes()) {
        d.logins.failed(peer.ip());
        let mut r = html(html::login_page(true));
        *r.status_mut() = StatusCode::UNAUTHORIZED;
        return r;
    }
    let Some(session) = d.sessions.start() else {
        return (StatusCode::INTERNAL_SERVER_ERROR, "no random session id\n").into_response();
    };
    let cookie = format!(
        "{COOKIE}={session}; HttpOnly; SameSite=Strict; Path=/; Max-Age={}",
        guard::SESSION_LIFETIME.as_secs()
    );
    with_cookie(Redirect::to("/").into_response(), &cookie)
}

/// Ends the cookie's session and clears the cookie: to the login form.
async fn logout(State(d): State<Shared>, headers: HeaderMap) -> Response {
    if let Some(s) = session_of(&headers) {
        d.sessions.end(s);
    }
    let cookie = format!("{COOKIE}=; HttpOnly; SameSite=Strict; Path=/; Max-Age=0");
    with_cookie(to_login(), &cookie)
}

fn with_cookie(mut r: Response, cookie: &str) -> Response {
    if let Ok(v) = header::HeaderValue::from_str(cookie) {
        r.headers_mut().insert(header::SET_COOKIE, v);
    }
    r
}
