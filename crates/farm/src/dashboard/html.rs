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

const STYLE: &str = "body{font-family:system-ui,sans-serif;margin:0;color:#222}\
header{background:#1f3a5f;color:#fff;padding:.6em 1em;display:flex;gap:1.5em;align-items:baseline;flex-wrap:wrap}\
header a{color:#fff}main{padding:1em;max-width:72em}\
table{border-collapse:collapse;width:100%}th,td{padding:.35em .6em;border-bottom:1px solid #ddd;text-align:left}\
td.n,th.n{text-align:right;font-variant-numeric:tabular-nums}\
.state{font-weight:600}.failed{color:#b00}.succeeded{color:#070}.running{color:#05a}\
nav.filter{display:flex;flex-wrap:wrap;gap:.3em .9em;margin-bottom:.6em}\
.scroll{overflow-x:auto}td a{white-space:nowrap}table.kv{width:auto}table.kv th{padding-right:2em}\
svg,img.plot{max-width:100%;height:auto}\
textarea{width:100%;font-family:monospace}pre.error{color:#b00;white-space:pre-wrap}\
@media (max-width:40em){td,th{padding:.25em .3em;font-size:.85em}.wide{display:none}}";

/// How the pages open their own scripts; the dashboard gives each answer
/// a nonce of its own in place of the mark (and only there: text from a
/// job is escaped, so it never holds this tag).
pub(crate) const SCRIPT_TAG: &str = "<script nonce=\"FTW-SCRIPT-NONCE\">";

/// A whole page: the header with the navigation, then `body`.
pub(crate) fn page(title: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">\
<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
<title>{t} - FTW farm</title><style>{STYLE}</style></head><body>\
<header><strong>FTW farm</strong><a href=\"/\">Jobs</a><a href=\"/workers\">Workers</a><a href=\"/submit\">Submit</a></header>\
<main><h1>{t}</h1>{body}</main>\
<footer><form method=\"post\" action=\"/logout\"><button type=\"submit\">Log out</button></form></footer></body></html>",
        t = escape(title)
    )
}

/// `s` seconds as `1 h 02 min`, `3 min 05 s` or `12 s`.
pub(crate) fn duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..=59 => format!("{s} s"),
        60..=3599 => format!("{} min {:02} s", s / 60, s % 60),
        _ => format!("{} h {:02} min", s / 3600, (s % 3600) / 60),
    }
}

/// Seconds a job has run (to its last update once it ended) and, while it
/// runs, the time left at most: `elapsed / done x (max - done)`.
pub(crate) fn times(job: &JobStatus, now_unix: i64) -> (f64, Option<f64>) {
    let running = job.state == Some(JobState::Running);
    let end = if running || job.state == Some(JobState::Queued) {
        now_unix
    } else {
        job.updated_unix
    };
    let elapsed = (end - job.created_unix).max(0) as f64;
    let eta = (running && job.generations_done > 0).then(|| {
        elapsed / job.generations_done as f64
            * job.max_generations.saturating_sub(job.generations_done) as f64
    });
    (elapsed, eta)
}

/// The most jobs the jobs table shows (the newest that match its filter):
/// a page stays small however many jobs are stored.
pub(crate) const JOBS_SHOWN: usize = 100;

/// The jobs table, optionally only those in state `filter` (the fragment
/// the jobs page refreshes).
pub(crate) fn jobs_table(jobs: &[JobStatus], filter: Option<&str>, now_unix: i64) -> String {
    let mut body = String::from(
        "<div class=\"scroll\"><table><thead><tr><th>job</th><th class=\"wide\">name</th><th>state</th>\
<th class=\"n\">gen<span class=\"wide\">eration</span></th><th class=\"n wide\">search best</th>\
<th class=\"n\">ratio</th>\
<th class=\"n wide\">evaluations</th><th class=\"n wide\">time</th>\
<th class=\"n\">ETA<span class=\"wide\"> (at most)</span></th><th></th></tr></thead><tbody>",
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
            "<tr><td><a href=\"/jobs/{id}\">{id}</a></td><td class=\"wide\">{name}</td>\
<td class=\"state {state}\">{shown}</td><td class=\"n\">{done}/{max}</td>\
<td class=\"n wide\">{best}</td><td class=\"n\">{ratio}</td><td class=\"n wide\">{evals}</td><td class=\"n wide\">{t}</td><td class=\"n\">{eta}</td>\
<td>{cancel}</td></tr>",
            id = escape(&j.id),
            name = escape(&j.name),
            shown = state_and_phase(j),
            done = j.generations_done,
            max = j.max_generations,
            best = search_best(j, 5),
            ratio = ratio(j, 5),
            evals = j.evaluations,
            t = duration(elapsed),
            eta = eta.map_or("-".to_string(), duration),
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

/// The search's best fitness, or `-` before its first generation.
fn search_best(job: &JobStatus, digits: usize) -> String {
    if job.generations_done == 0 {
        "-".to_string()
    } else {
        format!("{:.*}", digits, job.best_fitness)
    }
}

/// The design's verified ratio (result.json `ratio`), or `-` before the
/// job succeeded.
fn ratio(job: &JobStatus, digits: usize) -> String {
    job.ratio
        .map_or("-".to_string(), |r| format!("{:.*}", digits, r))
}

/// A cancel button for a queued or running job, else nothing.
fn cancel_button(job: &JobStatus) -> String {
    let live = job.state == Some(JobState::Queued) || job.state == Some(JobState::Running);
    if !live {
        return String::new();
    }
    format!(
        "<form method=\"post\" action=\"/jobs/{}/cancel\"><button type=\"submit\">cancel</button></form>",
        escape(&job.id)
    )
}

/// The jobs page: the filter and the table, refreshed every 2 s.
pub(crate) fn jobs_page(jobs: &[JobStatus], filter: Option<&str>, now_unix: i64) -> String {
    let mut body = String::from("<nav class=\"filter\">Show: <a href=\"/\">all</a>");
    for s in ["queued", "running", "succeeded", "failed", "cancelled"] {
        let _ = write!(body, "<a href=\"/?state={s}\">{s}</a>");
    }
    let query = filter.map_or(String::new(), |f| format!("?state={}", escape(f)));
    let _ = write!(
        body,
        "</nav><div id=\"jobs\">{}</div><script nonce=\"FTW-SCRIPT-NONCE\">\
setInterval(async()=>{{const r=await fetch('/jobs-table{query}');\
if(r.ok)document.getElementById('jobs').innerHTML=await r.text();}},2000);</script>",
        jobs_table(jobs, filter, now_unix)
    );
    page("Jobs", &body)
}

/// A job's figures and its convergence chart (SVG text): the part of its
/// page that changes.
pub(crate) fn job_live(job: &JobStatus, chart: Option<&str>, now_unix: i64) -> String {
    let state = job.state_name();
    let (elapsed, eta) = times(job, now_unix);
    let mut body = format!(
        "<table class=\"kv\"><tbody><tr><th>name</th><td>{name}</td></tr>\
<tr><th>state</th><td class=\"state {state}\" id=\"state\">{state}</td></tr>\
<tr><th>phase</th><td id=\"phase\">{phase}</td></tr>\
<tr><th>generation</th><td id=\"generation\">{done} of at most {max}</td></tr>\
<tr><th>ratio (verified)</th><td id=\"ratio\">{ratio}</td></tr>\
<tr><th>search best</th><td id=\"search-best\">{best}</td></tr><tr><th>evaluations</th><td>{evals}</td></tr>\
<tr><th>seed</th><td>{seed}</td></tr><tr><th>time</th><td>{t}</td></tr>\
<tr><th>ETA (at most)</th><td>{eta}</td></tr>",
        name = escape(&job.name),
        phase = if job.phase.is_empty() {
            "-".to_string()
        } else {
            escape(&job.phase)
        },
        done = job.generations_done,
        max = job.max_generations,
        ratio = match job.ratio {
            Some(r) => format!("{r:.6} at {}", escape(&job.verification)),
            None => "- (measured when the search ends)".to_string(),
        },
        best = search_best(job, 6),
        evals = job.evaluations,
        seed = job.seed,
        t = duration(elapsed),
        eta = eta.map_or("-".to_string(), duration),
    );
    if !job.error.is_empty() {
        let _ = write!(
            body,
            "<tr><th>error</th><td class=\"failed\">{}</td></tr>",
            escape(&job.error)
        );
    }
    body.push_str("</tbody></table>");
    body.push_str(&cancel_button(job));
    match chart {
        Some(svg) => {
            body.push_str("<h2>Convergence</h2>");
            body.push_str(svg);
        }
        None => body.push_str("<p>No generation finished yet.</p>"),
    }
    body
}

/// The best design's DH table (standard convention, as in best.toml) from
/// result.json's `joint` rows: twist, length, offset and limits; a field a
/// row leaves out is 0 (planar arms have no twist or offset); `None` when
/// the text has no joints.
pub(crate) fn design_table(result_json: &str) -> Option<String> {
    let v: serde_json::Value = serde_json::from_str(result_json).ok()?;
    let joints = v.get("joint")?.as_array()?;
    let number = |j: &serde_json::Value, k: &str| j.get(k).and_then(|x| x.as_f64()).unwrap_or(0.0);
    let mut t = String::from(
        "<div class=\"scroll\"><table class=\"kv\"><thead><tr><th>joint</th>\
<th class=\"n\">alpha (deg)</th><th class=\"n\">a (m)</th><th class=\"n\">d (m)</th>\
<th class=\"n\">lower limit (deg)</th><th class=\"n\">upper limit (deg)</th></tr></thead><tbody>",
    );
    for (i, j) in joints.iter().enumerate() {
        let limit = |k: usize| {
            j.get("limits")
                .and_then(|l| l.get(k))
                .and_then(|x| x.as_f64())
                .map_or("free".to_string(), |x| format!("{x:.3}"))
        };
        let _ = write!(
            t,
            "<tr><td>{}</td><td class=\"n\">{:.3}</td><td class=\"n\">{:.4}</td>\
<td class=\"n\">{:.4}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>",
            i + 1,
            number(j, "alpha"),
            number(j, "l"),
            number(j, "d"),
            limit(0),
            limit(1)
        );
    }
    t.push_str("</tbody></table></div>");
    Some(t)
}

/// One job's page: [`job_live`], kept current from the job's events, then
/// the best design's DH table (once the job succeeded), its result files
/// and the job file as submitted.
pub(crate) fn job_page(
    job: &JobStatus,
    chart: Option<&str>,
    design: Option<&str>,
    files: &[(String, usize)],
    now_unix: i64,
) -> String {
    let id = escape(&job.id);
    let mut body = format!("<div id=\"live\">{}</div>", job_live(job, chart, now_unix));
    if let Some(table) = design {
        body.push_str("<h2>Best design (standard DH, best.toml)</h2>");
        body.push_str(table);
    }
    if files.iter().any(|(name, _)| name == "workspace.svg") {
        let _ = write!(
            body,
            "<h2>Its workspace: W_F next to W_0 (workspace.svg)</h2>\
<img class=\"plot\" src=\"/jobs/{id}/files/workspace.svg\" \
alt=\"the failure-tolerant workspace W_F of the best design next to its unrestricted workspace W_0\">"
        );
    }
    let _ = write!(
        body,
        "<h2>Files</h2><ul><li><a href=\"/jobs/{id}/spec\">the job file as submitted</a></li>"
    );
    for (name, size) in files {
        let _ = write!(
            body,
            "<li><a href=\"/jobs/{id}/files/{n}\">{n}</a> ({size} bytes)</li>",
            n = escape(name)
        );
    }
    body.push_str("</ul>");
    // On each event, fetch the fresh figures and chart (at most every
    // 0.5 s); on the last one, reload for the result files.
    let _ = write!(
        body,
        "<script nonce=\"FTW-SCRIPT-NONCE\">(()=>{{let busy=false;const live=document.getElementById('live');\
const refresh=async()=>{{if(busy)return;busy=true;try{{const r=await fetch('/jobs/{id}/live');\
if(r.ok)live.innerHTML=await r.text();}}finally{{setTimeout(()=>busy=false,500);}}}};\
const es=new EventSource('/jobs/{id}/events');es.onmessage=refresh;\
es.addEventListener('finished',()=>{{es.close();if({was_live})location.reload();}});}})();</script>",
        was_live = job.state == Some(JobState::Queued)
            || job.state == Some(JobState::Running)
    );
    page(&job.id, &body)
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
        "<div class=\"scroll\"><table><thead><tr><th>worker</th><th class=\"wide\">address</th><th class=\"n\">capacity</th>\
<th class=\"n\">tasks held</th><th class=\"n\">leased ahead</th><th class=\"n\">round trip</th>\
<th class=\"n\">evaluations/s</th><th class=\"n\">last heard</th><th class=\"n\">tasks reissued</th>\
<th>state</th></tr></thead><tbody>",
    );
    for w in workers {
        let _ = write!(
            body,
            "<tr><td>{name}</td><td class=\"wide\">{address}</td><td class=\"n\">{cap}</td><td class=\"n\">{held}</td>\
<td class=\"n\">{ahead}</td><td class=\"n\">{rtt}</td><td class=\"n\">{rate:.1}</td>\
<td class=\"n\">{seen:.1} s ago</td><td class=\"n\">{expired}</td><td>{state}</td></tr>",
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
    page(
        "Log in",
        &format!(
            "{note}<form method=\"post\" action=\"/login\"><label>Client token (FTW_TOKEN) \
<input type=\"password\" name=\"token\" autocomplete=\"current-password\" required></label> \
<button type=\"submit\">Log in</button></form>"
        ),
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
            job_page(&job, None, None, &[], 0),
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
    fn the_design_table_reads_result_json_rows() {
        let t = design_table(
            r#"{"joint":[{"l":1.0,"limits":[-16.5,16.5]},{"alpha":90.0,"l":0.5,"d":0.25}]}"#,
        )
        .unwrap();
        assert!(t.contains("<td>1</td><td class=\"n\">0.000</td><td class=\"n\">1.0000</td>"));
        assert!(t.contains("-16.500") && t.contains("16.500"));
        assert!(t.contains(
            "<td class=\"n\">90.000</td><td class=\"n\">0.5000</td><td class=\"n\">0.2500</td>"
        ));
        assert!(t.contains(">free<"), "a joint without limits");
        assert!(design_table("not json").is_none());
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
        assert_eq!(times(&job, 140), (40.0, Some(60.0)));
    }
}
