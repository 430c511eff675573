//! One headline (issue 17): the number called a design's ratio is the same
//! everywhere a user reads it, and it is the verified one (result.json
//! `ratio`, at best.toml's `[estimator]`, half the search's grid): `ftw
//! design`'s last line, `ftw evaluate best.toml`, the farm's GetJob and
//! WatchJob, `ftw watch`, `ftw jobs`, the coordinator's log, the plot's
//! title and the dashboard.

use super::dashboard::{body, get, request};
use super::*;

/// The text between `start` and the next `end` in `s`.
fn between<'a>(s: &'a str, start: &str, end: &str) -> Option<&'a str> {
    let from = s.find(start)? + start.len();
    let to = s[from..].find(end)? + from;
    Some(&s[from..to])
}

#[test]
fn a_designs_ratio_is_the_same_verified_number_in_every_place() {
    let _serial = serial();
    let job = quick_job_file();
    // Embedded: the summary line, result.json, best.toml evaluated.
    let out = tempfile::tempdir().unwrap();
    let o = Command::new(FTW)
        .args(["design", job.to_str().unwrap(), "--out"])
        .arg(out.path())
        .output()
        .unwrap();
    assert!(o.status.success());
    let result: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.path().join("result.json")).unwrap()).unwrap();
    let ratio = result["ratio"].as_f64().unwrap();
    let shown = format!("{:.4}%", 100.0 * ratio);
    assert_eq!(result["estimator"]["grid"], 0.025, "the verification grid");
    assert_eq!(
        result["search"]["estimator"]["grid"], 0.1,
        "the search grid"
    );
    let search = result["search"]["ratio"].as_f64().unwrap();
    assert_ne!(ratio, search, "the headline is not the search's figure");
    let summary = String::from_utf8(o.stdout).unwrap();
    assert!(
        summary.contains(&format!("ratio {shown} (verified at grid 0.025)")),
        "{summary}"
    );
    let e = Command::new(FTW)
        .args(["evaluate", "--json"])
        .arg(out.path().join("best.toml"))
        .output()
        .unwrap();
    let e: serde_json::Value = serde_json::from_slice(&e.stdout).unwrap();
    assert_eq!(e["ratio"].as_f64(), Some(ratio), "ftw evaluate best.toml");
    let svg = std::fs::read_to_string(out.path().join("convergence.svg")).unwrap();
    assert!(
        svg.contains(&format!("ratio {ratio:.4} (grid 0.025)")),
        "the plot's title"
    );

    // The farm: GetJob, WatchJob, ftw watch, ftw jobs, the log, the dashboard.
    let mut farm = Farm::new(None);
    let port = free_port();
    farm.start_coordinator_with(&["--http", &format!("127.0.0.1:{port}")]);
    farm.start_worker(2);
    let id = farm.submit(&job);
    let watched_id = id.as_str();
    let watched = farm.call(|c| async move {
        let mut events = c.watch(watched_id).await.unwrap();
        let mut running = None;
        while let Some(e) = events.next().await.unwrap() {
            match e {
                JobEvent::Finished(j) => return (running, j),
                JobEvent::Refining(j) => running = Some(j),
                _ => {}
            }
        }
        panic!("the event stream ended without Finished");
    });
    let (refining, finished) = watched;
    assert_eq!(
        refining.and_then(|j| j.ratio),
        None,
        "a ratio before the verification"
    );
    assert_eq!(finished.ratio, Some(ratio), "WatchJob's Finished event");
    assert_eq!(finished.verification, "grid 0.025");
    assert_eq!(farm.job(&id).ratio, Some(ratio), "GetJob");
    assert_eq!(
        farm.result_json(&id),
        std::fs::read(out.path().join("result.json")).unwrap(),
        "result.json on the farm"
    );
    let cli = |args: &[&str]| {
        let o = farm
            .command(args)
            .args(["--coordinator", &farm.url()])
            .output()
            .unwrap();
        String::from_utf8(o.stdout).unwrap()
    };
    let watch = cli(&["watch", &id]);
    assert!(
        watch.contains(&format!(
            "{id} succeeded: ratio {shown} (verified at grid 0.025)"
        )),
        "{watch}"
    );
    let jobs = cli(&["jobs"]);
    let row = jobs
        .lines()
        .find(|l| l.starts_with(&id))
        .unwrap_or_else(|| panic!("{jobs}"));
    assert!(row.split_whitespace().any(|c| c == shown), "{jobs}");
    let log = std::fs::read_to_string(farm.dir.path().join("coordinator-1.log")).unwrap();
    let line = log
        .lines()
        .find(|l| l.contains("job succeeded"))
        .unwrap_or_else(|| panic!("{log}"));
    assert!(line.contains(&format!("ratio={ratio}")), "{line}");
    let api: serde_json::Value =
        serde_json::from_str(body(&get(port, &request("GET", "/api/jobs", None, "")))).unwrap();
    assert_eq!(api[0]["ratio"].as_f64(), Some(ratio), "/api/jobs");
    let page = get(port, &request("GET", &format!("/jobs/{id}"), None, ""));
    assert_eq!(
        between(body(&page), "<td id=\"ratio\">", "</td>"),
        Some(format!("{shown} at grid 0.025").as_str()),
        "the job's page"
    );
    let table = get(port, &request("GET", "/jobs-table", None, ""));
    assert!(
        body(&table).contains(&format!(
            "<td data-label=\"ratio (verified)\" class=\"n\">{shown} at grid 0.025</td>"
        )),
        "the jobs table"
    );
}

/// The farm job of `tests/jobs/farm.toml` with `line` added to `[ga]`:
/// run embedded (`check` sees its result.json), then submitted to a farm
/// whose coordinator is killed once two generations are done (`at_kill`
/// sees the job then) and restarted; the farm's result.json must be the
/// embedded one byte for byte.
fn farm_equals_embedded_across_a_restart(
    line: &str,
    check: impl Fn(&serde_json::Value),
    at_kill: impl Fn(&JobStatus),
) {
    farm_equals_embedded_across_a_kill_after(line, check, at_kill, |_| 2);
}

/// As [`farm_equals_embedded_across_a_restart`], with the coordinator
/// killed once `kill_after(embedded result.json)` generations are done.
fn farm_equals_embedded_across_a_kill_after(
    line: &str,
    check: impl Fn(&serde_json::Value),
    at_kill: impl Fn(&JobStatus),
    kill_after: impl Fn(&serde_json::Value) -> u64,
) {
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("job.toml");
    // Each `key = value` of `line` in place of the job's own, if it has one.
    let mut text = std::fs::read_to_string(job_file()).unwrap();
    for key in line
        .lines()
        .filter_map(|l| l.split_once(" = "))
        .map(|(k, _)| k)
    {
        text = text
            .lines()
            .filter(|l| !l.starts_with(&format!("{key} = ")))
            .map(|l| format!("{l}\n"))
            .collect();
    }
    let text = text.replace("[ga]\n", &format!("[ga]\n{line}\n"));
    assert!(text.contains(line));
    std::fs::write(&job, text).unwrap();
    let reference = embedded(&job);
    let result = serde_json::from_slice(&reference).unwrap();
    check(&result);
    let after = kill_after(&result);
    let mut farm = Farm::new(None);
    farm.start_coordinator();
    farm.start_worker(2);
    let id = farm.submit(&job);
    let j = farm.wait_for(&id, 120, "the generations before the kill", |j| {
        j.generations_done >= after
    });
    at_kill(&j);
    farm.kill_coordinator();
    farm.start_coordinator();
    farm.wait_succeeded(&id, 240);
    farm.assert_result(&id, &reference, "result.json differs from the embedded run");
}

/// A fidelity schedule (issue 17, multi-fidelity): the screening
/// generations' tasks go to the workers at their own fidelity, and the
/// result is the embedded run's, byte for byte; a coordinator killed in
/// the screening generations and restarted resumes to it as well.
#[test]
fn a_screening_schedule_gives_the_embedded_result_on_the_farm_and_across_a_restart() {
    farm_equals_embedded_across_a_restart(
        "screening_generations = 6",
        |r| assert_eq!(r["ga"]["screening_generations"], 6),
        |j| {
            if j.generations_done < 6 {
                assert_eq!(j.phase, "screening", "{j:?}");
            }
        },
    );
}

/// Successive halving (issue 17, multi-fidelity): each generation is
/// dispatched as two batches of ordinary tasks, the children at the
/// screening fidelity, then the promoted share at the job's; the result is
/// the embedded run's, byte for byte, also with a coordinator killed
/// mid-run and restarted.
#[test]
fn successive_halving_gives_the_embedded_result_on_the_farm_and_across_a_restart() {
    farm_equals_embedded_across_a_restart(
        "promoted_fraction = 0.25",
        |r| assert_eq!(r["ga"]["promoted_fraction"], 0.25),
        |_| {},
    );
}

/// The island model (issue 17): three islands with successive halving and
/// a ring migration every other generation; on the farm each island's
/// batches go to the workers as soon as the island has them, an island up
/// to a generation ahead of the others (issue 39), where the embedded run
/// sends one batch per fidelity; the result is the embedded run's, byte for
/// byte, also with a coordinator killed mid-run and restarted.
#[test]
fn islands_give_the_embedded_result_on_the_farm_and_across_a_restart() {
    farm_equals_embedded_across_a_restart(
        "islands = 3\nmigration_interval = 2\npromoted_fraction = 0.25",
        |r| {
            assert_eq!(r["ga"]["islands"], 3);
            assert_eq!(r["ga"]["migration_interval"], 2);
        },
        |_| {},
    );
}

/// Island restarts (issue 39, `ga.island_restart_interval`) with islands
/// that advance on their own: a restart generation waits for every island,
/// the fresh island's tasks go to the workers like any, and the result
/// (its `island_restarts` included) is the embedded run's, byte for byte,
/// also with a coordinator killed after the first island restart and
/// restarted.
#[test]
fn island_restarts_give_the_embedded_result_on_the_farm_and_across_a_restart() {
    farm_equals_embedded_across_a_kill_after(
        "islands = 3\nmigration_interval = 2\nisland_restart_interval = 3\npromoted_fraction = 0.25",
        |r| {
            assert_eq!(r["ga"]["island_restart_interval"], 3);
            let restarts = r["island_restarts"].as_array().expect("islands restarted");
            // Generations 3, 6 and 9 of 12.
            assert_eq!(restarts.len(), 3, "{restarts:?}");
        },
        |_| {},
        // After the first restart: the stored state carries it.
        |_| 4,
    );
}

/// Restarts after a stall (issue 39, `ga.restarts`): the new populations
/// go to the workers like any generation, and the result is the embedded
/// run's, byte for byte, also with a coordinator killed after the first
/// restart and restarted (the stored state it resumes from carries the
/// restarts and their archive).
#[test]
fn restarts_give_the_embedded_result_on_the_farm_and_across_a_restart() {
    let first = |r: &serde_json::Value| r["restarted_at"][0].as_u64();
    farm_equals_embedded_across_a_kill_after(
        "stall_generations = 1\nrestarts = 3",
        |r| {
            assert_eq!(r["ga"]["restarts"], 3);
            let at = r["restarted_at"].as_array().expect("restarts happened");
            assert!(!at.is_empty() && at.len() <= 3, "{at:?}");
            assert!(
                first(r).unwrap() < 11,
                "a restart before the last generation: {at:?}"
            );
        },
        |_| {},
        // Generation `first` done: the state after the restart is stored.
        move |r| first(r).unwrap() + 1,
    );
}

/// The shifted search grid (issue 17, `ga.shift_grid`) with successive
/// halving: each generation's tasks carry its grid shift to the workers
/// (both fidelities), the shifted evaluations are stored under keys of
/// their own, and the result is the embedded run's, byte for byte, also
/// with a coordinator killed mid-run and restarted.
#[test]
fn a_shifted_grid_gives_the_embedded_result_on_the_farm_and_across_a_restart() {
    farm_equals_embedded_across_a_restart(
        "shift_grid = true\nshift_interval = 2\npromoted_fraction = 0.25",
        |r| {
            assert_eq!(r["ga"]["shift_grid"], true);
            assert_eq!(r["ga"]["shift_interval"], 2);
        },
        |_| {},
    );
}
