//! The web dashboard (`ftw coordinator --http ADDR`, issue 18), over plain
//! HTTP on 127.0.0.1: the login and its cookie, the jobs table and its
//! filter, a job's page with its chart and files, the workers.

use super::*;

/// One HTTP/1.1 exchange (the connection closed after it): the whole
/// response, head and body.
pub(super) fn get(port: u16, request: &str) -> String {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    s.write_all(request.as_bytes()).unwrap();
    let mut text = String::new();
    let _ = s.read_to_string(&mut text);
    text
}

pub(super) fn request(method: &str, path: &str, cookie: Option<&str>, body: &str) -> String {
    let cookie = cookie.map_or(String::new(), |c| format!("Cookie: {c}\r\n"));
    format!(
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n{cookie}\
Content-Type: application/x-www-form-urlencoded\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
}

fn status(response: &str) -> &str {
    response.lines().next().unwrap_or("")
}

pub(super) fn body(response: &str) -> &str {
    response.split_once("\r\n\r\n").map_or("", |(_, b)| b)
}

#[test]
fn the_dashboard_needs_the_token_cookie_and_shows_jobs_charts_files_and_workers() {
    let _serial = serial();
    let mut farm = Farm::new(Some("dash-token-0123456"));
    let port = free_port();
    let http = format!("127.0.0.1:{port}");
    farm.start_coordinator_with(&["--http", &http]);
    farm.start_worker(2);
    // Without the cookie: pages go to the login form, the API is refused.
    let r = get(port, &request("GET", "/", None, ""));
    assert!(status(&r).contains("303"), "{r}");
    assert!(r.to_lowercase().contains("location: /login"), "{r}");
    for path in ["/api/jobs", "/api/workers"] {
        let r = get(port, &request("GET", path, None, ""));
        assert!(status(&r).contains("401"), "{path}: {r}");
    }
    let r = get(port, &request("GET", "/", Some("ftw_session=wrong"), ""));
    assert!(status(&r).contains("303"), "a wrong cookie: {r}");
    let r = get(port, &request("POST", "/login", None, "token=wrong"));
    assert!(status(&r).contains("401"), "{r}");
    assert!(!r.to_lowercase().contains("set-cookie"), "{r}");
    // The worker token is not a client token.
    let r = get(
        port,
        &request("POST", "/login", None, "token=dash-token-0123456-worker"),
    );
    assert!(status(&r).contains("401"), "{r}");
    let r = get(
        port,
        &request("POST", "/login", None, "token=dash-token-0123456"),
    );
    assert!(status(&r).contains("303"), "{r}");
    let cookie_line = r
        .lines()
        .find(|l| l.to_lowercase().starts_with("set-cookie:"))
        .unwrap_or_else(|| panic!("no cookie: {r}"));
    // A session id, never the token itself, for a limited time.
    assert!(!cookie_line.contains("dash-token"), "{cookie_line}");
    let session = cookie_line
        .split_once("ftw_session=")
        .and_then(|(_, v)| v.split(';').next())
        .unwrap_or_else(|| panic!("no session: {cookie_line}"))
        .to_string();
    assert_eq!(session.len(), 64, "{cookie_line}");
    assert!(cookie_line.contains("Max-Age=43200"), "{cookie_line}");
    assert!(cookie_line.contains("HttpOnly"), "{cookie_line}");
    assert!(cookie_line.contains("SameSite=Strict"), "{cookie_line}");
    let location = r
        .lines()
        .find(|l| l.to_lowercase().starts_with("location:"))
        .unwrap();
    assert!(
        !location.contains("dash-token-0123456"),
        "the token in a URL: {location}"
    );
    let session_cookie = format!("ftw_session={session}");
    let cookie = Some(session_cookie.as_str());
    assert!(
        !get(
            port,
            &request("GET", "/", Some("ftw_token=dash-token-0123456"), "")
        )
        .contains("200 OK"),
        "the raw token as a cookie is no session"
    );

    let id = farm.submit(&quick_job_file());
    farm.wait_succeeded(&id, 120);
    let jobs = get(port, &request("GET", "/", cookie, ""));
    assert!(status(&jobs).contains("200"), "{jobs}");
    let row = body(&jobs)
        .split("<tr>")
        .find(|r| r.contains(&format!(">{id}<")))
        .unwrap_or_else(|| panic!("{id} not listed: {jobs}"));
    assert!(
        row.contains("succeeded") && row.contains("10 of 10"),
        "{row}"
    );
    let running = get(port, &request("GET", "/?state=running", cookie, ""));
    assert!(!body(&running).contains(&format!(">{id}<")), "the filter");
    let page = get(port, &request("GET", &format!("/jobs/{id}"), cookie, ""));
    assert!(body(&page).contains("<svg"), "no chart: {page}");
    assert!(body(&page).contains("generation"), "the chart's axis");
    assert!(body(&page).contains(&format!("/jobs/{id}/files/result.json")));
    assert!(
        body(&page).contains("Best design (standard DH, best.toml)"),
        "the best design's table"
    );
    assert!(
        body(&page).contains(&format!("src=\"/jobs/{id}/files/workspace.svg\"")),
        "the best design's workspace plot"
    );
    let plot = get(
        port,
        &request(
            "GET",
            &format!("/jobs/{id}/files/workspace.svg"),
            cookie,
            "",
        ),
    );
    assert!(plot.contains("image/svg+xml") && body(&plot).starts_with("<svg"));
    let file = get(
        port,
        &request("GET", &format!("/jobs/{id}/files/result.json"), cookie, ""),
    );
    assert_eq!(body(&file).as_bytes(), farm.result_json(&id), "result.json");
    let spec = get(
        port,
        &request("GET", &format!("/jobs/{id}/spec"), cookie, ""),
    );
    let submitted = std::fs::read_to_string(quick_job_file()).unwrap();
    assert_eq!(body(&spec), submitted, "the job file as submitted");
    let api: serde_json::Value =
        serde_json::from_str(body(&get(port, &request("GET", "/api/jobs", cookie, "")))).unwrap();
    assert_eq!(api[0]["id"], id.as_str());
    assert_eq!(api[0]["state"], "succeeded");
    assert_eq!(
        api[0]["search_best"].as_f64(),
        Some(farm.job(&id).best_fitness)
    );
    let result: serde_json::Value = serde_json::from_slice(&farm.result_json(&id)).unwrap();
    assert_eq!(api[0]["ratio"].as_f64(), result["ratio"].as_f64());
    assert_eq!(api[0]["verification"], "grid 0.025");
    let workers = get(port, &request("GET", "/workers", cookie, ""));
    assert!(body(&workers).contains(">w0<"), "{workers}");
    assert!(body(&workers).contains("1 worker connected"), "{workers}");
    let missing = get(port, &request("GET", "/jobs/job-999", cookie, ""));
    assert!(status(&missing).contains("404"), "{missing}");
}

/// A job's page stays current from its events: the event stream sends a
/// message per generation while the job runs. The page's cancel button and
/// submit form do what `ftw cancel` and `ftw submit` do, and a refused job
/// file is shown with its field, as the CLI prints it.
#[test]
fn the_dashboard_streams_generations_cancels_and_submits() {
    use std::io::{BufRead, Write};
    let _serial = serial();
    let mut farm = Farm::new(None);
    let port = free_port();
    let http = format!("127.0.0.1:{port}");
    farm.start_coordinator_with(&["--http", &http]);
    farm.start_worker(2);
    let id = farm.submit(&job_file());
    // The event stream: generation messages while the job runs (two, of
    // the job's 12 generations).
    let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    s.write_all(request("GET", &format!("/jobs/{id}/events"), None, "").as_bytes())
        .unwrap();
    let mut lines = std::io::BufReader::new(s).lines();
    let mut generations = 0;
    while generations < 2 {
        let line = lines
            .next()
            .expect("the stream ended")
            .expect("no event within 60 s");
        if let Some(data) = line.strip_prefix("data: {") {
            assert!(data.contains("\"generation\":"), "{line}");
            generations += 1;
        }
    }
    assert!(!farm.job(&id).is_final(), "the events came only at the end");
    drop(lines);
    // Cancel from the page.
    let r = get(
        port,
        &request("POST", &format!("/jobs/{id}/cancel"), None, ""),
    );
    assert!(status(&r).contains("303"), "{r}");
    assert_eq!(farm.job(&id).state, Some(JobState::Cancelled));
    let again = get(
        port,
        &request("POST", &format!("/jobs/{id}/cancel"), None, ""),
    );
    assert!(status(&again).contains("409"), "{again}");
    // Submit: a refused file is shown with its field, a good one starts.
    let bad = "seed = 1\ntask = \"planar-position\"\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n[ga]\npopulation = 1000000000\n";
    let form = |spec: &str| {
        let encoded: String = spec
            .bytes()
            .map(|b| match b {
                b'a'..=b'z' | b'A'..=b'Z' | b'0'..=b'9' | b'-' | b'_' | b'.' => {
                    (b as char).to_string()
                }
                _ => format!("%{b:02X}"),
            })
            .collect();
        format!("spec={encoded}")
    };
    let r = get(port, &request("POST", "/submit", None, &form(bad)));
    assert!(status(&r).contains("400"), "{r}");
    assert!(body(&r).contains("error: ga.population"), "{r}");
    let good = std::fs::read_to_string(quick_job_file()).unwrap();
    let r = get(port, &request("POST", "/submit", None, &form(&good)));
    assert!(status(&r).contains("303"), "{r}");
    let location = r
        .lines()
        .find_map(|l| l.strip_prefix("location: "))
        .unwrap_or_else(|| panic!("{r}"));
    let new_id = location.trim().trim_start_matches("/jobs/").to_string();
    farm.wait_succeeded(&new_id, 120);
    assert_eq!(farm.result_json(&new_id), embedded(&quick_job_file()));
}

/// A request with a `Host` of our own and more headers.
fn forged(
    method: &str,
    path: &str,
    host: &str,
    cookie: Option<&str>,
    headers: &[(&str, &str)],
    body: &str,
) -> String {
    let cookie = cookie.map_or(String::new(), |c| format!("Cookie: {c}\r\n"));
    let extra: String = headers
        .iter()
        .map(|(k, v)| format!("{k}: {v}\r\n"))
        .collect();
    format!(
        "{method} {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n{cookie}{extra}\
Content-Type: application/x-www-form-urlencoded\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
}

/// `header: value` of a response (case-insensitive name), if there.
fn header_of<'a>(response: &'a str, name: &str) -> Option<&'a str> {
    response.split("\r\n\r\n").next()?.lines().find_map(|l| {
        let (k, v) = l.split_once(':')?;
        k.eq_ignore_ascii_case(name).then(|| v.trim())
    })
}

/// Found by the issue-37 client: with the cookie, a cancel or submit from a
/// forged cross-site Origin, Referer and Sec-Fetch-Site executed; 200 wrong
/// tokens were tried in 0.65 s; the cookie held the raw token with no
/// expiry and no logout; no CSP, X-Frame-Options, nosniff or
/// Referrer-Policy.
#[test]
fn the_dashboard_refuses_cross_site_posts_and_limits_logins() {
    let _serial = serial();
    let token = "dash-token-0123456";
    let mut farm = Farm::new(Some(token));
    let port = free_port();
    let http = format!("127.0.0.1:{port}");
    farm.start_coordinator_with(&["--http", &http]);
    let here = format!("127.0.0.1:{port}");
    let origin = format!("http://{here}");
    let r = get(
        port,
        &forged(
            "POST",
            "/login",
            &here,
            None,
            &[],
            &format!("token={token}"),
        ),
    );
    assert!(status(&r).contains("303"), "{r}");
    let session = header_of(&r, "set-cookie")
        .and_then(|c| c.split(';').next())
        .unwrap()
        .to_string();
    let cookie = Some(session.as_str());
    // Every answer carries the security headers.
    let page = get(port, &forged("GET", "/", &here, cookie, &[], ""));
    assert!(status(&page).contains("200"), "{page}");
    assert!(
        header_of(&page, "content-security-policy")
            .is_some_and(|v| v.contains("frame-ancestors 'none'")),
        "{page}"
    );
    // The page's own scripts run by a nonce of this answer; no other does.
    let csp = header_of(&page, "content-security-policy").unwrap();
    let nonce = csp
        .split("'nonce-")
        .nth(1)
        .and_then(|n| n.split('\'').next())
        .unwrap_or_else(|| panic!("no script nonce: {csp}"));
    assert!(!csp.contains("script-src 'unsafe-inline'"), "{csp}");
    assert_eq!(
        body(&page).matches("<script").count(),
        body(&page)
            .matches(&format!("<script nonce=\"{nonce}\">"))
            .count(),
        "{page}"
    );
    assert!(body(&page).contains(&format!("<script nonce=\"{nonce}\">")));
    let again = get(port, &forged("GET", "/", &here, cookie, &[], ""));
    assert!(!again.contains(nonce), "a nonce per answer");
    assert_eq!(header_of(&page, "x-frame-options"), Some("DENY"));
    assert_eq!(header_of(&page, "x-content-type-options"), Some("nosniff"));
    assert_eq!(header_of(&page, "referrer-policy"), Some("no-referrer"));
    let id = farm.submit(&quick_job_file());
    // Cross-site cancels and submits are refused, whatever the cookie.
    for headers in [
        vec![("Origin", "http://evil.example")],
        vec![("Referer", "http://evil.example/page")],
        vec![("Sec-Fetch-Site", "cross-site")],
        vec![
            ("Origin", "http://evil.example"),
            ("Referer", "http://evil.example/page"),
            ("Sec-Fetch-Site", "cross-site"),
        ],
    ] {
        let r = get(
            port,
            &forged(
                "POST",
                &format!("/jobs/{id}/cancel"),
                &here,
                cookie,
                &headers,
                "",
            ),
        );
        assert!(status(&r).contains("403"), "{headers:?}: {r}");
        assert!(body(&r).contains("cross-site"), "{r}");
        let spec = "seed = 1\n";
        let r = get(
            port,
            &forged(
                "POST",
                "/submit",
                &here,
                cookie,
                &headers,
                &format!("spec={spec}"),
            ),
        );
        assert!(status(&r).contains("403"), "{headers:?}: {r}");
    }
    assert!(!farm.job(&id).is_final(), "a forged cancel executed");
    let jobs = farm.call(|c| async move { c.jobs().await }).unwrap();
    assert_eq!(jobs.len(), 1, "a forged submit stored a job");
    // The page's own cancel (same origin) works.
    let same = [
        ("Origin", origin.as_str()),
        ("Sec-Fetch-Site", "same-origin"),
    ];
    let r = get(
        port,
        &forged(
            "POST",
            &format!("/jobs/{id}/cancel"),
            &here,
            cookie,
            &same,
            "",
        ),
    );
    assert!(status(&r).contains("303"), "{r}");
    assert_eq!(farm.job(&id).state, Some(JobState::Cancelled));
    // Logout ends the session: its cookie opens nothing any more.
    let r = get(port, &forged("POST", "/logout", &here, cookie, &same, ""));
    assert!(status(&r).contains("303"), "{r}");
    assert!(
        header_of(&r, "set-cookie").is_some_and(|c| c.contains("Max-Age=0")),
        "{r}"
    );
    let r = get(port, &forged("GET", "/api/jobs", &here, cookie, &[], ""));
    assert!(status(&r).contains("401"), "after logout: {r}");
    // 200 wrong logins: the guesser is held back, and then even the right
    // token from there waits.
    let mut limited = 0;
    for k in 0..200 {
        let r = get(
            port,
            &forged(
                "POST",
                "/login",
                &here,
                None,
                &[],
                &format!("token=guess{k}"),
            ),
        );
        if status(&r).contains("429") {
            assert!(header_of(&r, "retry-after").is_some(), "{r}");
            limited += 1;
        } else {
            assert!(status(&r).contains("401"), "{r}");
        }
    }
    assert!(limited >= 180, "{limited} of 200 wrong logins limited");
    let r = get(
        port,
        &forged(
            "POST",
            "/login",
            &here,
            None,
            &[],
            &format!("token={token}"),
        ),
    );
    assert!(status(&r).contains("429"), "{r}");
}

/// Found by the issue-37 client: without FTW_TOKEN, a forged Host and
/// Origin could submit, cancel and read (DNS rebinding).
#[test]
fn without_a_token_the_dashboard_answers_only_loopback_names() {
    let _serial = serial();
    let mut farm = Farm::new(None);
    let port = free_port();
    let http = format!("127.0.0.1:{port}");
    farm.start_coordinator_with(&["--http", &http]);
    let id = farm.submit(&quick_job_file());
    let evil = format!("evil.example:{port}");
    for (method, path) in [
        ("GET", "/"),
        ("GET", "/api/jobs"),
        ("POST", "/submit"),
        ("POST", &format!("/jobs/{id}/cancel") as &str),
    ] {
        let r = get(
            port,
            &forged(
                method,
                path,
                &evil,
                None,
                &[("Origin", &format!("http://{evil}"))],
                "spec=seed%20%3D%201",
            ),
        );
        assert!(status(&r).contains("403"), "{method} {path}: {r}");
        assert!(body(&r).contains("FTW_TOKEN"), "{r}");
    }
    assert!(!farm.job(&id).is_final(), "a rebound cancel executed");
    for host in [format!("127.0.0.1:{port}"), format!("localhost:{port}")] {
        let r = get(port, &forged("GET", "/api/jobs", &host, None, &[], ""));
        assert!(status(&r).contains("200"), "{host}: {r}");
    }
}

/// Found by the issue-37 client: a one-character token was accepted at
/// start.
#[test]
fn a_short_token_is_refused_at_start_naming_the_setting_and_the_minimum() {
    let _serial = serial();
    let farm = Farm::new(None);
    for (client, worker, named) in [
        ("x", "worker-token-0123456", "FTW_TOKEN"),
        ("client-token-0123456", "short-worker", "FTW_WORKER_TOKEN"),
    ] {
        let out = farm
            .command(&[
                "coordinator",
                "--listen",
                &format!("127.0.0.1:{}", farm.port),
                "--data",
                farm.dir.path().join("data").to_str().unwrap(),
            ])
            .env("FTW_TOKEN", client)
            .env("FTW_WORKER_TOKEN", worker)
            .env("RUST_LOG", "warn")
            .stdin(Stdio::null())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{out:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains(&format!("{named}: at least 16 characters")),
            "{stderr}"
        );
    }
}
