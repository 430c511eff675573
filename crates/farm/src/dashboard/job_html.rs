//! A job's page as HTML text: its figures (what they are, in words and
//! units), its convergence chart, the best design's DH table, its files and
//! the script that keeps it current. Pure functions of what they show.
//!
//! The key decision: every ratio reads the same way, as a percent with the
//! fidelity it was measured at (`33.3333% at grid 0.00125`), and every figure
//! has its definition beside it ([`DEFINITIONS`], and a hover title on its
//! label), so the page never shows a bare `0.333300` next to `33.33%` again.

use super::html::{cancel_button, duration, escape, eta_text, page, percent, times, utc};
use crate::client::JobStatus;
use crate::job_state::JobState;
use std::fmt::Write;

/// What the job file says that the page shows: the task's size units, the
/// fidelity the search measured at and the stall length.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SpecFacts {
    /// `m^3` and the like ([`ftw_kinematics::TaskKind::size_units`]).
    pub(crate) units: &'static str,
    /// The search's fidelity as text (`grid 0.04`).
    pub(crate) search_fidelity: String,
    /// Generations without improvement that end the search.
    pub(crate) stall_generations: usize,
}

impl SpecFacts {
    /// The facts of a stored job file (one that the coordinator took, so it
    /// parses; `None` if it does not).
    pub(crate) fn of_spec(spec: &str, format: ftw_spec::Format) -> Option<SpecFacts> {
        let job = ftw_spec::parse_job(spec, format).ok()?.validate().ok()?;
        let task = job.space.task();
        let pose = matches!(
            task,
            ftw_kinematics::TaskKind::PlanarPose | ftw_kinematics::TaskKind::SpatialPose
        );
        Some(SpecFacts {
            units: task.size_units(),
            search_fidelity: ftw_report::fidelity_text(&job.estimator, pose),
            stall_generations: job.ga.stall_generations,
        })
    }
}

/// What a succeeded job's result.json says that the page shows.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ResultFacts {
    /// S_F of the design at the verification fidelity.
    pub(crate) s_f: f64,
    /// S_0max of the design at the verification fidelity.
    pub(crate) s_0max: f64,
    /// Why the search ended (result.json `stop`).
    pub(crate) stop: String,
    /// Generations the search ran.
    pub(crate) generations: u64,
    /// The generations that began again from a new population
    /// (`ga.restarts`; result.json `restarted_at`, absent without any).
    pub(crate) restarted_at: Vec<u64>,
}

impl ResultFacts {
    /// The facts of result.json's text; `None` if it lacks them.
    pub(crate) fn of_result_json(text: &str) -> Option<ResultFacts> {
        let v: serde_json::Value = serde_json::from_str(text).ok()?;
        Some(ResultFacts {
            s_f: v.get("s_f")?.as_f64()?,
            s_0max: v.get("s_0max")?.as_f64()?,
            stop: v.get("stop")?.as_str()?.to_string(),
            generations: v.get("generations")?.as_u64()?,
            restarted_at: match v.get("restarted_at") {
                None => Vec::new(),
                Some(a) => a
                    .as_array()?
                    .iter()
                    .map(serde_json::Value::as_u64)
                    .collect::<Option<_>>()?,
            },
        })
    }
}

/// Why a job's search ended, in words: `converged: no better design for 8
/// generations (stopped after generation 23 of at most 60)`, `generation
/// cap: all 60 generations ran`, `cancelled after generation 5`; `None`
/// while it runs.
pub(crate) fn stop_reason(
    job: &JobStatus,
    result: Option<&ResultFacts>,
    spec: Option<&SpecFacts>,
) -> Option<String> {
    match job.state {
        Some(JobState::Cancelled) => Some(format!(
            "cancelled after generation {} of at most {}",
            job.generations_done, job.max_generations
        )),
        Some(JobState::Failed) => Some("failed (the error is below)".to_string()),
        Some(JobState::Succeeded) => {
            let r = result?;
            let restarts = match &r.restarted_at[..] {
                [] => String::new(),
                at => format!(
                    "; {} restart{} from a new population, at generation{} {}",
                    at.len(),
                    if at.len() == 1 { "" } else { "s" },
                    if at.len() == 1 { "" } else { "s" },
                    at.iter().map(u64::to_string).collect::<Vec<_>>().join(", ")
                ),
            };
            Some(
                match r.stop.as_str() {
                    "Stalled" => format!(
                    "converged: no better design for {} generations (stopped after generation {} \
of at most {})",
                    spec.map_or("the stall".to_string(), |s| s.stall_generations.to_string()),
                    r.generations,
                    job.max_generations
                ),
                    "MaxGenerations" => format!(
                        "generation cap: all {} generations ran (the search may still have been \
improving)",
                        r.generations
                    ),
                    other => escape(other),
                } + &restarts,
            )
        }
        _ => None,
    }
}

/// The definitions the job page gives below its figures (and, shortened,
/// as the hover titles of their labels).
pub(crate) const DEFINITIONS: &[(&str, &str)] = &[
    (
        "ratio",
        "S_F / S_0max of the best design, measured once the search ends at the verification \
fidelity (finer than the search's): the share of the unrestricted workspace that stays \
reachable whichever one joint locks, wherever it locks within its limits.",
    ),
    (
        "S_F",
        "the size of the failure-tolerant workspace W_F: the task points reachable within the \
joint limits before a failure and, after any one failure-prone joint locks at any angle in its \
limits, by the other joints over their full range.",
    ),
    (
        "S_0max",
        "the size of the unrestricted workspace W_0: every task point the arm reaches with no \
joint limits and no failure.",
    ),
    (
        "search best",
        "the best S_F / S_0max the genetic search has found so far, at the job's own (coarser) \
fidelity; the ratio verifies it.",
    ),
    (
        "ETA",
        "the whole job's time left, as a range: from the search stalling as soon as it can \
to its running every generation to the cap, at the pace of its last generations, plus \
re-ranking, refinement and verification at their cost in evaluations at the measured time \
per evaluation.",
    ),
];

/// The hover title of a figure's label.
fn defined(label: &str) -> String {
    let title = DEFINITIONS
        .iter()
        .find(|(k, _)| *k == label)
        .map_or("", |(_, d)| *d);
    format!("<abbr title=\"{}\">{}</abbr>", escape(title), escape(label))
}

/// What the live part of a job's page shows.
pub(crate) struct JobView<'a> {
    pub(crate) job: &'a JobStatus,
    /// The convergence chart (SVG text), once a generation finished.
    pub(crate) chart: Option<&'a str>,
    pub(crate) spec: Option<&'a SpecFacts>,
    pub(crate) result: Option<&'a ResultFacts>,
    pub(crate) now_unix: i64,
}

/// A size with its units: `14.634 m^3`.
fn size(v: f64, units: &str) -> String {
    format!("{} {}", ftw_report::short(v, 5), escape(units))
}

/// A job's figures and its convergence chart: the part of its page that
/// changes.
pub(crate) fn job_live(v: &JobView<'_>) -> String {
    let job = v.job;
    let state = job.state_name();
    let (elapsed, eta) = times(job, v.now_unix);
    let search_fidelity = v.spec.map_or(String::new(), |s| {
        format!(" at {}", escape(&s.search_fidelity))
    });
    let ratio = match job.ratio {
        Some(r) => format!("{} at {}", percent(r), escape(&job.verification)),
        None => "- (measured when the search ends)".to_string(),
    };
    let best = if job.generations_done == 0 {
        "-".to_string()
    } else {
        format!("{}{search_fidelity}", percent(job.best_fitness))
    };
    let mut body = format!(
        "<table class=\"kv\"><tbody><tr><th>name</th><td>{name}</td></tr>\
<tr><th>state</th><td class=\"state {state}\" id=\"state\">{state}</td></tr>",
        name = escape(&job.name),
    );
    if let Some(why) = stop_reason(job, v.result, v.spec) {
        let _ = write!(body, "<tr><th>stopped</th><td id=\"stop\">{why}</td></tr>");
    }
    let _ = write!(
        body,
        "<tr><th>phase</th><td id=\"phase\">{phase}</td></tr>\
<tr><th>generation</th><td id=\"generation\">{done} of at most {max}</td></tr>\
<tr><th>{ratio_label} (verified)</th><td id=\"ratio\">{ratio}</td></tr>",
        phase = if job.phase.is_empty() {
            "-".to_string()
        } else {
            escape(&job.phase)
        },
        done = job.generations_done,
        max = job.max_generations,
        ratio_label = defined("ratio"),
    );
    if let (Some(r), Some(s)) = (v.result, v.spec) {
        let _ = write!(
            body,
            "<tr><th>{}</th><td id=\"s-f\">{}</td></tr><tr><th>{}</th><td id=\"s-0max\">{}</td></tr>",
            defined("S_F"),
            size(r.s_f, s.units),
            defined("S_0max"),
            size(r.s_0max, s.units)
        );
    }
    let _ = write!(
        body,
        "<tr><th>{best_label}</th><td id=\"search-best\">{best}</td></tr>\
<tr><th>evaluations</th><td>{evals}</td></tr>\
<tr><th>seed</th><td>{seed}</td></tr><tr><th>submitted</th><td id=\"submitted\">{submitted}</td></tr>\
<tr><th>time</th><td>{t}</td></tr><tr><th>{eta_label}</th><td id=\"eta\">{eta}</td></tr>",
        best_label = defined("search best"),
        evals = job.evaluations,
        seed = job.seed,
        submitted = utc(job.created_unix),
        t = duration(elapsed),
        eta_label = defined("ETA"),
        eta = eta_text(eta),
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
    match v.chart {
        Some(svg) => {
            body.push_str("<h2>Convergence</h2><div class=\"chart\">");
            body.push_str(svg);
            body.push_str("</div>");
        }
        None => body.push_str("<p>No generation finished yet.</p>"),
    }
    body
}

/// An angle of the DH table: `-108.570`.
fn degrees(x: f64) -> String {
    format!("{x:.3}")
}

/// The best design's DH table (standard convention, as in best.toml) from
/// result.json's `joint` rows: twist, length, offset and limits; a field a
/// row leaves out is 0 (planar arms have no twist or offset); a joint whose
/// limits are one angle reads `held at -108.570`; `None` when the text has
/// no joints.
pub(crate) fn design_table(result_json: &str) -> Option<String> {
    let v: serde_json::Value = serde_json::from_str(result_json).ok()?;
    let joints = v.get("joint")?.as_array()?;
    let number = |j: &serde_json::Value, k: &str| j.get(k).and_then(|x| x.as_f64()).unwrap_or(0.0);
    let mut t = String::from(
        "<div class=\"scroll\"><table class=\"kv dh\"><thead><tr><th>joint</th>\
<th class=\"n\">alpha (deg)</th><th class=\"n\">a (m)</th><th class=\"n\">d (m)</th>\
<th class=\"n\">limits (deg)</th></tr></thead><tbody>",
    );
    for (i, j) in joints.iter().enumerate() {
        let limit = |k: usize| {
            j.get("limits")
                .and_then(|l| l.get(k))
                .and_then(|x| x.as_f64())
        };
        let limits = match (limit(0), limit(1)) {
            (Some(lo), Some(hi)) if lo == hi => format!("held at {}", degrees(lo)),
            (Some(lo), Some(hi)) => format!(
                "<span>{}</span> to <span>{}</span>",
                degrees(lo),
                degrees(hi)
            ),
            _ => "free".to_string(),
        };
        let _ = write!(
            t,
            "<tr><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{:.4}</td>\
<td class=\"n\">{:.4}</td><td class=\"n lim\">{limits}</td></tr>",
            i + 1,
            degrees(number(j, "alpha")),
            number(j, "l"),
            number(j, "d"),
        );
    }
    t.push_str("</tbody></table></div>");
    Some(t)
}

/// One job's page: [`job_live`], kept current from the job's events, then
/// the definitions of its figures, the best design's DH table (once the
/// job succeeded), its workspace plot, its result files (as downloads) and
/// the job file as submitted.
pub(crate) fn job_page(
    view: &JobView<'_>,
    design: Option<&str>,
    files: &[(String, usize)],
) -> String {
    let job = view.job;
    let id = escape(&job.id);
    let mut body = format!("<div id=\"live\">{}</div>", job_live(view));
    body.push_str("<details class=\"defs\"><summary>What these figures are</summary><dl>");
    for (k, d) in DEFINITIONS {
        let _ = write!(body, "<dt>{}</dt><dd>{}</dd>", escape(k), escape(d));
    }
    body.push_str("</dl></details>");
    if let Some(table) = design {
        body.push_str("<h2>Best design (standard DH, best.toml)</h2>");
        body.push_str(table);
    }
    if files.iter().any(|(name, _)| name == "workspace.svg") {
        let _ = write!(
            body,
            "<h2>Its workspace: W_F next to W_0 (workspace.svg)</h2>\
<p class=\"hint\">The plot keeps a width at which its labels read; it scrolls sideways.</p><div class=\"scroll plotbox\"><img class=\"plot\" src=\"/jobs/{id}/files/workspace.svg\" \
alt=\"the failure-tolerant workspace W_F of the best design next to its unrestricted workspace W_0\"></div>"
        );
    }
    let _ = write!(
        body,
        "<h2>Files</h2><ul class=\"files\"><li><a href=\"/jobs/{id}/spec\">the job file as submitted</a> \
(<a href=\"/jobs/{id}/spec?download\" download>download</a>)</li>"
    );
    for (name, size) in files {
        let _ = write!(
            body,
            "<li><a href=\"/jobs/{id}/files/{n}\">{n}</a> ({size} bytes, \
<a href=\"/jobs/{id}/files/{n}?download\" download=\"{n}\">download</a>)</li>",
            n = escape(name)
        );
    }
    body.push_str("</ul>");
    // On each event, fetch the fresh figures and chart (at most every
    // 0.5 s); on the last one, reload for the result files. When the event
    // stream breaks, the banner says so (`ftwConn`, in the page shell) and
    // a poll every 3 s finds when the coordinator answers again.
    let _ = write!(
        body,
        "<script nonce=\"FTW-SCRIPT-NONCE\">(()=>{{let busy=false;const live=document.getElementById('live');\
const refresh=async()=>{{if(busy)return;busy=true;try{{const r=await fetch('/jobs/{id}/live');\
if(r.ok){{live.innerHTML=await r.text();ftwConn('ok');}}else if(r.status===401)ftwConn('login');}}\
catch(e){{ftwConn('down');}}finally{{setTimeout(()=>busy=false,500);}}}};\
let es=null;let poll=null;\
const open=()=>{{es=new EventSource('/jobs/{id}/events');es.onmessage=refresh;\
es.onopen=()=>{{ftwConn('ok');refresh();}};\
es.onerror=()=>{{ftwConn('down');if(es.readyState===EventSource.CLOSED&&!poll){{\
poll=setInterval(async()=>{{try{{const r=await fetch('/jobs/{id}/live');\
if(r.status===401){{ftwConn('login');return;}}if(r.ok){{clearInterval(poll);poll=null;live.innerHTML=await r.text();ftwConn('ok');open();}}}}\
catch(e){{ftwConn('down');}}}},3000);}}}};\
es.addEventListener('finished',()=>{{es.close();if({was_live})location.reload();}});}};open();}})();</script>",
        was_live = job.state == Some(JobState::Queued)
            || job.state == Some(JobState::Running)
    );
    page(&job.id, &body)
}

/// The page of a job id that is not stored (404).
pub(crate) fn unknown_job_page(id: &str) -> String {
    page(
        "No such job",
        &format!(
            "<p>There is no job <code>{}</code> on this coordinator: it was never submitted, \
or it ended and was deleted (<code>ftw delete</code>). <a href=\"/\">The jobs page</a> lists \
every stored job.</p>",
            escape(id)
        ),
    )
}

/// The confirmation a cancel asks for: the job, how far it got and what
/// cancelling keeps.
pub(crate) fn cancel_page(job: &JobStatus) -> String {
    let id = escape(&job.id);
    let name = if job.name.is_empty() {
        String::new()
    } else {
        format!(" ({})", escape(&job.name))
    };
    page(
        &format!("Cancel {}?", job.id),
        &format!(
            "<p>Job <code>{id}</code>{name} is {state} at generation {done} of at most {max}. \
Cancelling stops its search for good: no design and no result files are made, and it cannot be \
resumed.</p><form method=\"post\" action=\"/jobs/{id}/cancel\" class=\"confirm\">\
<button type=\"submit\" id=\"confirm-cancel\">Cancel {id}</button> \
<a href=\"/jobs/{id}\" id=\"keep\">Keep it running</a></form>",
            state = job.state_name(),
            done = job.generations_done,
            max = job.max_generations,
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn running() -> JobStatus {
        JobStatus {
            id: "job-1".into(),
            state: Some(JobState::Running),
            ..JobStatus::default()
        }
    }

    /// Every script of every page opens with the tag the dashboard gives
    /// its nonce to (a script without it would not run under the policy).
    #[test]
    fn the_job_pages_scripts_carry_the_nonce_mark() {
        let job = running();
        let view = JobView {
            job: &job,
            chart: None,
            spec: None,
            result: None,
            now_unix: 0,
        };
        for page in [
            job_page(&view, None, &[]),
            cancel_page(&job),
            unknown_job_page("job-9"),
        ] {
            let scripts = page.matches("<script").count();
            assert_eq!(
                page.matches(super::super::html::SCRIPT_TAG).count(),
                scripts,
                "{page}"
            );
        }
    }

    #[test]
    fn the_design_table_reads_result_json_rows_and_says_held_at() {
        let t = design_table(
            r#"{"joint":[{"l":1.0,"limits":[-16.5,16.5]},{"alpha":90.0,"l":0.5,"d":0.25},
                {"l":0.3,"limits":[-108.57,-108.57]}]}"#,
        )
        .unwrap();
        assert!(t.contains("<td>1</td><td class=\"n\">0.000</td><td class=\"n\">1.0000</td>"));
        assert!(
            t.contains("<span>-16.500</span> to <span>16.500</span>"),
            "{t}"
        );
        assert!(t.contains(
            "<td class=\"n\">90.000</td><td class=\"n\">0.5000</td><td class=\"n\">0.2500</td>"
        ));
        assert!(t.contains(">free<"), "a joint without limits");
        assert!(t.contains(">held at -108.570<"), "{t}");
        assert!(design_table("not json").is_none());
    }

    #[test]
    fn a_succeeded_job_says_why_it_stopped_with_its_sizes_in_units() {
        let job = JobStatus {
            id: "job-2".into(),
            state: Some(JobState::Succeeded),
            max_generations: 60,
            generations_done: 23,
            ratio: Some(1.0 / 3.0),
            verification: "grid 0.00125".into(),
            best_fitness: 0.3331,
            ..JobStatus::default()
        };
        let result = ResultFacts::of_result_json(
            r#"{"s_f":4.71238898,"s_0max":14.1371669,"stop":"Stalled","generations":23}"#,
        )
        .unwrap();
        let spec = SpecFacts {
            units: "m^2",
            search_fidelity: "grid 0.04".into(),
            stall_generations: 8,
        };
        let html = job_live(&JobView {
            job: &job,
            chart: None,
            spec: Some(&spec),
            result: Some(&result),
            now_unix: 0,
        });
        assert!(html.contains(">33.3333% at grid 0.00125<"), "{html}");
        assert!(html.contains(">33.3100% at grid 0.04<"), "{html}");
        assert!(html.contains(">4.7124 m^2<"), "{html}");
        assert!(html.contains(">14.137 m^2<"), "{html}");
        assert!(
            html.contains("converged: no better design for 8 generations (stopped after generation 23 of at most 60)"),
            "{html}"
        );
        let capped = ResultFacts {
            stop: "MaxGenerations".into(),
            generations: 60,
            ..result.clone()
        };
        assert!(stop_reason(&job, Some(&capped), Some(&spec))
            .unwrap()
            .starts_with("generation cap: all 60 generations ran"));
        // Restarts (`ga.restarts`) are said after the reason.
        let restarted = ResultFacts::of_result_json(
            r#"{"s_f":1,"s_0max":3,"stop":"Stalled","generations":23,"restarted_at":[9,17]}"#,
        )
        .unwrap();
        assert_eq!(restarted.restarted_at, vec![9, 17]);
        assert!(stop_reason(&job, Some(&restarted), Some(&spec))
            .unwrap()
            .ends_with("at most 60); 2 restarts from a new population, at generations 9, 17"));
        assert!(ResultFacts::of_result_json(
            r#"{"s_f":1,"s_0max":3,"stop":"Stalled","generations":23,"restarted_at":["x"]}"#
        )
        .is_none());
        let cancelled = JobStatus {
            state: Some(JobState::Cancelled),
            generations_done: 5,
            ..job
        };
        assert_eq!(
            stop_reason(&cancelled, None, None).unwrap(),
            "cancelled after generation 5 of at most 60"
        );
    }
}
