//! The dashboard's pages as HTML text: pure functions of what they show. No
//! external files (nothing but the coordinator is reachable); the only
//! scripts are the few lines that fetch a fresh fragment of the page when
//! something changed.

use crate::client::JobStatus;
use crate::dispatch::WorkerStatus;
use crate::job_state::JobState;
use std::fmt::Write;

/// `s` with `& < > " '` escaped, for text and attribute values.
pub(crate) fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// The pages' style. On a phone (under 40em) the jobs and workers tables
/// (`table.rows`) become one block per row with each cell labelled, so no
/// column is cut; the DH table's limits wrap after `to` (and it scrolls in
/// its own box if it still does not fit); the chart takes the
/// page's width (its text is sized for that, `ChartLayout::SCREEN`); the
/// workspace plot (a result file drawn 1500 units wide with 14-unit text at
/// the smallest) is never shown under 1080 px, where that text is 10 px, and
/// scrolls sideways in its own box on a narrower screen.
const STYLE: &str = "body{font-family:system-ui,sans-serif;margin:0;color:#222}\
header{background:#1f3a5f;color:#fff;padding:.6em 1em;display:flex;gap:1.5em;align-items:baseline;flex-wrap:wrap}\
header a{color:#fff}main{padding:1em;max-width:72em}\
table{border-collapse:collapse;width:100%}th,td{padding:.35em .6em;border-bottom:1px solid #ddd;text-align:left}\
td.n,th.n{text-align:right;font-variant-numeric:tabular-nums}\
.state{font-weight:600}.failed{color:#b00}.succeeded{color:#070}.running{color:#05a}\
nav.filter{display:flex;flex-wrap:wrap;gap:.3em .9em;margin-bottom:.6em}nav.filter strong{border-bottom:2px solid #1f3a5f}\
.scroll{overflow-x:auto;max-width:100%}td a{white-space:nowrap}table.kv{width:auto}table.kv th{padding-right:2em}\
table.dh td{white-space:nowrap}table.dh td.lim{white-space:normal}table.dh td.lim span{white-space:nowrap}\
div.chart svg{width:100%;max-width:40em;height:auto}img.plot{width:100%;min-width:1080px;height:auto}\
abbr{text-decoration:underline dotted;cursor:help}details.defs{margin:1em 0}details.defs dd{margin:0 0 .5em 1em}\
#conn{padding:.6em 1em;font-weight:600}#conn.down{background:#fde2e1;color:#8a1010}#conn.back{background:#e3f4e3;color:#0b5a0b}\
body.stale #live,body.stale #jobs{opacity:.55}.hint{display:none}\
textarea{width:100%;font-family:monospace}pre.error{color:#b00;white-space:pre-wrap}\
@media (max-width:40em){td,th{padding:.25em .3em;font-size:.9em}main{padding:.6em 1em}\
table.rows thead{display:none}table.rows tr{display:block;border-bottom:2px solid #bbb;padding:.3em 0}\
table.rows td{display:flex;justify-content:space-between;gap:1em;border:0;text-align:right}\
table.rows td::before{content:attr(data-label);font-weight:600;text-align:left}\
table.rows td:empty{display:none}.hint{display:block;font-size:.9em;color:#555}}";

/// The script every page carries: `ftwConn('down' | 'ok' | 'login')`,
/// called by a page's live part when the coordinator stops answering,
/// answers again, or no longer knows the session (it restarted): a banner
/// says which and since when, and the figures are greyed while they are
/// old.
const CONNECTION_SCRIPT: &str = "<script nonce=\"FTW-SCRIPT-NONCE\">(()=>{const c=document.getElementById('conn');\
let since=null;const t=()=>new Date().toLocaleTimeString();\
window.ftwConn=s=>{if(s==='ok'){if(since!==null){since=null;document.body.classList.remove('stale');\
c.className='back';c.textContent='The coordinator answers again (since '+t()+'); the figures are current.';}return;}\
if(since===null)since=t();document.body.classList.add('stale');c.hidden=false;c.className='down';\
if(s==='login'){c.textContent='The coordinator does not know this session (it restarted, or the session ended): ';\
const a=document.createElement('a');a.href='/login';a.textContent='log in again';c.append(a);c.append('.');return;}\
c.textContent='Lost the connection to the coordinator at '+since+': the figures below are as of then. Retrying every few seconds.';};})();</script>";

/// How the pages open their own scripts; the dashboard gives each answer
/// a nonce of its own in place of the mark (and only there: text from a
/// job is escaped, so it never holds this tag).
pub(crate) const SCRIPT_TAG: &str = "<script nonce=\"FTW-SCRIPT-NONCE\">";

/// A whole page: the header with the navigation, then `body`.
pub(crate) fn page(title: &str, body: &str) -> String {
    shell(title, body, true)
}

/// A page, with the log-out button when `logged_in` (every page but the
/// login form).
fn shell(title: &str, body: &str, logged_in: bool) -> String {
    let logout = if logged_in {
        "<form method=\"post\" action=\"/logout\" class=\"logout\"><button type=\"submit\">Log out</button></form>"
    } else {
        ""
    };
    format!(
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">\
<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
<title>{t} - FTW farm</title><style>{STYLE}</style></head><body>\
<header><strong>FTW farm</strong><a href=\"/\">Jobs</a><a href=\"/workers\">Workers</a><a href=\"/submit\">Submit</a>{logout}</header>\
<div id=\"conn\" role=\"status\" hidden></div>\
<main><h1>{t}</h1>{body}</main>{CONNECTION_SCRIPT}</body></html>",
        t = escape(title)
    )
}

/// A ratio as every page (and the CLI) shows it: `33.3300%`.
pub(crate) use ftw_report::percent;

pub(crate) use ftw_report::duration;

/// Seconds a job has run (to its last update once it ended) and, while it
/// runs, the whole job's time left as its thread estimates it
/// ([`ftw_report::JobClock`]: the search's remaining generations between
/// its stall and its cap, then the phases after it).
pub(crate) fn times(job: &JobStatus, now_unix: i64) -> (f64, Option<ftw_report::Eta>) {
    let running = job.state == Some(JobState::Running);
    let end = if running || job.state == Some(JobState::Queued) {
        now_unix
    } else {
        job.updated_unix
    };
    let elapsed = (end - job.created_unix).max(0) as f64;
    (elapsed, job.time_left.filter(|_| running))
}

/// `2026-12-24 15:02:11 UTC` for unix seconds.
pub(crate) fn utc(unix: i64) -> String {
    let days = unix.div_euclid(86_400);
    let secs = unix.rem_euclid(86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02}:{:02} UTC",
        secs / 3600,
        secs % 3600 / 60,
        secs % 60
    )
}

/// The whole job's time left as the page says it: `12 s to 3 min 05 s`;
/// `-` for a job that is not running or has no pace yet.
pub(crate) fn eta_text(eta: Option<ftw_report::Eta>) -> String {
    eta.map_or("-".to_string(), |e| e.text())
}

/// The most jobs the jobs table shows (the newest that match its filter):
/// a page stays small however many jobs are stored.
pub(crate) const JOBS_SHOWN: usize = 100;

/// The jobs table, optionally only those in state `filter` (the fragment
/// the jobs page refreshes).
pub(crate) fn jobs_table(jobs: &[JobStatus], filter: Option<&str>, now_unix: i64) -> String {
    let mut body = String::from(
        "<div class=\"scroll\"><table class=\"rows\"><thead><tr><th>job</th><th>name</th><th>submitted</th><th>state</th>\
<th class=\"n\">generation</th><th class=\"n\" title=\"the best ratio the search found, at the job's own fidelity\">search best</th>\
<th class=\"n\" title=\"S_F / S_0max of the design, at the verification fidelity\">ratio (verified)</th>\
<th class=\"n\">evaluations</th><th class=\"n\">time</th>\
<th class=\"n\" title=\"the whole job's time left: its search between stalling and its generation cap, then re-ranking, refinement and verification\">ETA</th><th></th></tr></thead><tbody>",
    );
    let mut shown = 0;
    let mut matching = 0;
    for j in jobs {
        let state = j.state_name();
        if filter.is_some_and(|f| f != state) {
            continue;
        }
        matching += 1;
        if shown == JOBS_SHOWN {
            continue;
        }
        shown += 1;
        let (elapsed, eta) = times(j, now_unix);
        let _ = write!(
            body,
            "<tr><td data-label=\"job\"><a href=\"/jobs/{id}\">{id}</a></td><td data-label=\"name\">{name}</td>\
<td data-label=\"submitted\">{submitted}</td>\
<td data-label=\"state\" class=\"state {state}\">{shown}</td><td data-label=\"generation\" class=\"n\">{done} of {max}</td>\
<td data-label=\"search best\" class=\"n\">{best}</td><td data-label=\"ratio (verified)\" class=\"n\">{ratio}</td>\
<td data-label=\"evaluations\" class=\"n\">{evals}</td><td data-label=\"time\" class=\"n\">{t}</td>\
<td data-label=\"ETA\" class=\"n\">{eta}</td><td>{cancel}</td></tr>",
            id = escape(&j.id),
            name = escape(&j.name),
            submitted = utc(j.created_unix),
            shown = state_and_phase(j),
            done = j.generations_done,
            max = j.max_generations,
            best = search_best(j),
            ratio = ratio(j),
            evals = j.evaluations,
            t = duration(elapsed),
            eta = eta_text(eta),
            cancel = cancel_button(j),
        );
    }
    body.push_str("</tbody></table></div>");
    if shown == 0 {
        body.push_str("<p>No jobs.</p>");
    }
    if matching > shown {
        let _ = write!(
            body,
            "<p class=\"more\">The newest {shown} of {matching} jobs; <code>ftw jobs</code> lists \
them all.</p>"
        );
    }
    body
}

/// A job's state, with its phase while it runs: `running (refinement)`.
fn state_and_phase(job: &JobStatus) -> String {
    let state = job.state_name();
    if job.phase.is_empty() {
        state.to_string()
    } else {
        format!("{state} ({})", escape(&job.phase))
    }
}

/// The search's best fitness as a percent, or `-` before its first
/// generation (the table's column head says its fidelity is the job's).
fn search_best(job: &JobStatus) -> String {
    if job.generations_done == 0 {
        "-".to_string()
    } else {
        percent(job.best_fitness)
    }
}

/// The design's verified ratio (result.json `ratio`) with its fidelity, or
/// `-` before the job succeeded.
fn ratio(job: &JobStatus) -> String {
    job.ratio.map_or("-".to_string(), |r| {
        format!("{} at {}", percent(r), escape(&job.verification))
    })
}

/// A cancel link for a queued or running job, to the page that asks to
/// confirm it (`job_html.rs`), else nothing.
pub(crate) fn cancel_button(job: &JobStatus) -> String {
    let live = job.state == Some(JobState::Queued) || job.state == Some(JobState::Running);
    if !live {
        return String::new();
    }
    format!(
        "<a class=\"cancel\" href=\"/jobs/{}/cancel\">cancel…</a>",
        escape(&job.id)
    )
}

/// The jobs page: the filter and the table, refreshed every 2 s.
pub(crate) fn jobs_page(jobs: &[JobStatus], filter: Option<&str>, now_unix: i64) -> String {
    const STATES: [&str; 5] = ["queued", "running", "succeeded", "failed", "cancelled"];
    let filter = filter.filter(|f| STATES.contains(f));
    let mut body = String::from("<nav class=\"filter\" id=\"filter\">Show: ");
    for s in std::iter::once("all").chain(STATES) {
        let href = if s == "all" {
            "/".to_string()
        } else {
            format!("/?state={s}")
        };
        if filter.unwrap_or("all") == s {
            let _ = write!(body, "<strong aria-current=\"page\">{s}</strong>");
        } else {
            let _ = write!(body, "<a href=\"{href}\">{s}</a>");
        }
    }
    let query = filter.map_or(String::new(), |f| format!("?state={f}"));
    let _ = write!(
        body,
        "</nav><div id=\"jobs\">{}</div><script nonce=\"FTW-SCRIPT-NONCE\">\
setInterval(async()=>{{try{{const r=await fetch('/jobs-table{query}');\
if(r.ok){{document.getElementById('jobs').innerHTML=await r.text();ftwConn('ok');}}\
else if(r.status===401)ftwConn('login');}}catch(e){{ftwConn('down');}}}},2000);</script>",
        jobs_table(jobs, filter, now_unix)
    );
    let title = match filter {
        Some(f) => format!("Jobs: {f}"),
        None => "Jobs".to_string(),
    };
    page(&title, &body)
}

/// The submit form; `error` is the refusal of the last try, as the CLI
/// prints it, and `spec` its text (kept for correcting).
pub(crate) fn submit_page(error: Option<&str>, spec: &str) -> String {
    let error = error.map_or(String::new(), |e| {
        format!("<pre class=\"error\">error: {}</pre>", escape(e))
    });
    page(
        "Submit a job",
        &format!(
            "{error}<form method=\"post\" action=\"/submit\">\
<p><label>Job file (TOML or JSON) <input type=\"file\" id=\"file\" accept=\".toml,.json\"></label></p>\
<p><textarea name=\"spec\" id=\"spec\" rows=\"24\" required>{spec}</textarea></p>\
<p><button type=\"submit\">Submit</button></p></form>\
<script nonce=\"FTW-SCRIPT-NONCE\">document.getElementById('file').onchange=async e=>{{const f=e.target.files[0];\
if(f)document.getElementById('spec').value=await f.text();}};</script>",
            spec = escape(spec)
        ),
    )
}

/// The connected workers.
pub(crate) fn workers_page(workers: &[WorkerStatus]) -> String {
    let mut body = String::from(
        "<div class=\"scroll\"><table class=\"rows\"><thead><tr><th>worker</th><th>address</th><th class=\"n\">capacity</th>\
<th class=\"n\">tasks held</th><th class=\"n\">leased ahead</th><th class=\"n\">round trip</th>\
<th class=\"n\">evaluations/s</th><th class=\"n\">last heard</th><th class=\"n\">tasks reissued</th>\
<th>state</th></tr></thead><tbody>",
    );
    for w in workers {
        let _ = write!(
            body,
            "<tr><td data-label=\"worker\">{name}</td><td data-label=\"address\">{address}</td>\
<td data-label=\"capacity\" class=\"n\">{cap}</td><td data-label=\"tasks held\" class=\"n\">{held}</td>\
<td data-label=\"leased ahead\" class=\"n\">{ahead}</td><td data-label=\"round trip\" class=\"n\">{rtt}</td>\
<td data-label=\"evaluations/s\" class=\"n\">{rate:.1}</td><td data-label=\"last heard\" class=\"n\">{seen:.1} s ago</td>\
<td data-label=\"tasks reissued\" class=\"n\">{expired}</td><td data-label=\"state\">{state}</td></tr>",
            name = escape(&w.name),
            address = escape(&w.address),
            cap = w.capacity,
            held = w.holding,
            ahead = w.ahead,
            rtt = w
                .round_trip
                .map_or("-".to_string(), |r| format!("{:.1} ms", r * 1e3)),
            rate = w.evaluations_per_second,
            seen = w.last_seen_seconds,
            expired = w.expired,
            state = if w.draining { "draining" } else { "serving" },
        );
    }
    body.push_str("</tbody></table></div>");
    let n = workers.len();
    let _ = write!(
        body,
        "<p>{n} {} connected.</p>",
        if n == 1 { "worker" } else { "workers" }
    );
    page("Workers", &body)
}

/// The login form (with a token set on the coordinator).
pub(crate) fn login_page(failed: bool) -> String {
    let note = if failed {
        "<p class=\"failed\">That token is not the coordinator's client token.</p>"
    } else {
        ""
    };
    shell(
        "Log in",
        &format!(
            "{note}<form method=\"post\" action=\"/login\"><label>Client token (FTW_TOKEN) \
<input type=\"password\" name=\"token\" autocomplete=\"current-password\" required></label> \
<button type=\"submit\">Log in</button></form>"
        ),
        false,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every script of every page opens with the tag the dashboard gives
    /// its nonce to (a script without it would not run under the policy).
    #[test]
    fn every_script_carries_the_nonce_mark() {
        let job = JobStatus {
            id: "job-1".into(),
            state: Some(JobState::Running),
            ..JobStatus::default()
        };
        for page in [
            jobs_page(std::slice::from_ref(&job), None, 0),
            submit_page(None, ""),
            login_page(false),
            workers_page(&[]),
        ] {
            let scripts = page.matches("<script").count();
            assert_eq!(page.matches(SCRIPT_TAG).count(), scripts, "{page}");
        }
        assert!(jobs_page(&[job], None, 0).contains(SCRIPT_TAG));
    }

    #[test]
    fn text_is_escaped() {
        assert_eq!(
            escape("<a href=\"x\">&'"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;"
        );
        let job = JobStatus {
            id: "job-1".into(),
            name: "<script>alert(1)</script>".into(),
            ..Default::default()
        };
        let html = jobs_page(&[job], None, 0);
        assert!(!html.contains("<script>alert"));
        assert!(html.contains("&lt;script&gt;"));
    }

    #[test]
    fn utc_times() {
        assert_eq!(utc(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc(1_798_124_531), "2026-12-24 15:02:11 UTC");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00:00 UTC");
    }

    #[test]
    fn durations_and_the_eta() {
        assert_eq!(duration(12.4), "12 s");
        assert_eq!(duration(185.0), "3 min 05 s");
        assert_eq!(duration(3720.0), "1 h 02 min");
        let job = JobStatus {
            state: Some(JobState::Running),
            created_unix: 100,
            generations_done: 4,
            max_generations: 10,
            ..Default::default()
        };
        assert_eq!(times(&job, 140), (40.0, None), "no estimate yet");
        let eta = ftw_report::Eta {
            at_least: 5.0,
            at_most: 60.0,
        };
        let job = JobStatus {
            time_left: Some(eta),
            ..job
        };
        assert_eq!(times(&job, 140), (40.0, Some(eta)));
        assert_eq!(eta_text(Some(eta)), "5 s to 1 min 00 s");
        let ended = JobStatus {
            state: Some(JobState::Succeeded),
            ..job
        };
        assert_eq!(times(&ended, 140).1, None, "an ended job has no time left");
    }
}
