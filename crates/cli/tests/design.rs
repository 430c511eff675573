//! `ftw design` against the contract of DESIGN.md section 7: deterministic
//! results, a best design that `ftw evaluate` reproduces, one-line errors.

mod common;

use common::{ftw, scratch_dir};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn quick_job() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/jobs/planar3-limits.toml")
        .display()
        .to_string()
}

/// A fresh scratch directory for one test.
fn scratch(test: &str) -> PathBuf {
    scratch_dir("ftw-design", test)
}

/// Runs the quick job into `dir` with optional `--threads`.
fn design(dir: &Path, threads: Option<&str>) -> Output {
    let job = quick_job();
    let out = dir.display().to_string();
    let mut args = vec!["design", job.as_str(), "--out", out.as_str()];
    if let Some(t) = threads {
        args.extend(["--threads", t]);
    }
    let o = ftw(&args);
    assert!(
        o.status.success(),
        "ftw design failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// One shared run of the quick job (default threads).
fn shared_run() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = scratch("shared");
        design(&dir, None);
        dir
    })
}

fn read(dir: &Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn quick_job_result_is_byte_identical_across_runs_and_threads() {
    let a = scratch("t1");
    let b = scratch("t2");
    let c = scratch("t2-again");
    let d = scratch("t4");
    design(&a, Some("1"));
    design(&b, Some("2"));
    design(&c, Some("2"));
    design(&d, Some("4"));
    let base = shared_run();
    for name in ["result.json", "best.toml", "convergence.svg"] {
        let x = read(&a, name);
        assert_eq!(x, read(&b, name), "{name}: --threads 1 vs 2");
        assert_eq!(x, read(&c, name), "{name}: two runs");
        assert_eq!(x, read(&d, name), "{name}: --threads 1 vs 4");
        assert_eq!(x, read(base, name), "{name}: default threads");
    }
    let run: serde_json::Value = serde_json::from_slice(&read(&a, "run.json")).unwrap();
    assert_eq!(run["threads"], 1);
    let seconds = run["seconds"].as_f64().unwrap();
    let inside = run["estimator_seconds"].as_f64().unwrap();
    assert!(inside > 0.0 && inside <= seconds, "{run}");
    let share = run["outside_estimator_share"].as_f64().unwrap();
    assert!((share - (1.0 - inside / seconds)).abs() < 1e-12, "{run}");
    // No schedule, no halving: nothing at the screening fidelity; the
    // re-ranking's candidates at the verification fidelity.
    assert_eq!(run["screening_evaluations"], 0, "{run}");
    assert!(
        run["verification_evaluations"].as_u64().unwrap() >= 1,
        "{run}"
    );
}

#[test]
fn result_json_has_the_contract_fields() {
    let r: serde_json::Value = serde_json::from_slice(&read(shared_run(), "result.json")).unwrap();
    for key in [
        "ftw_version",
        "seed",
        "task",
        "joint",
        "estimator",
        "s_f",
        "s_0max",
        "ratio",
        "history",
    ] {
        assert!(r.get(key).is_some(), "result.json lacks {key}: {r}");
    }
    assert_eq!(r["seed"], 1);
    // The headline's fidelity (best.toml's) is a quarter of the search's grid (planar).
    assert_eq!(r["estimator"]["grid"], 0.025);
    assert_eq!(r["search"]["estimator"]["grid"], 0.1);
    assert!(r.get("seconds").is_none(), "no timings in result.json");
    let history = r["history"].as_array().unwrap();
    assert!(!history.is_empty() && history.len() <= 10);
    for (i, h) in history.iter().enumerate() {
        assert_eq!(h["generation"], i as u64);
        assert!(h["best"].as_f64().unwrap() >= h["mean"].as_f64().unwrap());
    }
    // Lengths were fixed at 1; the limits were optimised into a positive ratio.
    for j in r["joint"].as_array().unwrap() {
        assert_eq!(j["l"], 1.0);
    }
    let ratio = r["ratio"].as_f64().unwrap();
    assert!(ratio > 0.0 && ratio <= 1.0, "ratio {ratio}");
    let svg = String::from_utf8(read(shared_run(), "convergence.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("generation"));
}

#[test]
fn best_toml_evaluates_to_the_recorded_ratio() {
    let dir = shared_run();
    let r: serde_json::Value = serde_json::from_slice(&read(dir, "result.json")).unwrap();
    let best = dir.join("best.toml").display().to_string();
    let o = ftw(&["evaluate", &best, "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let e: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(e["grid"], r["estimator"]["grid"]);
    for key in ["ratio", "s_f", "s_0max"] {
        assert_eq!(e[key], r[key], "{key}");
    }
}

/// Writes `text` as a job file and runs `ftw design` on it.
fn bad_job(test: &str, text: &str) -> String {
    let dir = scratch(test);
    let job = dir.join("job.toml");
    std::fs::write(&job, text).unwrap();
    let o = ftw(&[
        "design",
        &job.display().to_string(),
        "--out",
        &dir.join("out").display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{test}: exit status");
    assert!(o.stdout.is_empty());
    let err = String::from_utf8(o.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{test}: one line: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert!(!dir.join("out").join("result.json").exists());
    err
}

const P3: &str = "task = \"planar-position\"\nseed = 1\n\
    [[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n";

#[test]
fn bad_job_files_exit_2_with_one_line_naming_the_field() {
    let e = bad_job("population", &format!("{P3}[ga]\npopulation = 0\n"));
    assert!(e.contains("ga.population: must be >= 2, got 0"), "{e}");

    let e = bad_job("rerank", &format!("{P3}[ga]\nrerank = 65\n"));
    assert!(e.contains("ga.rerank: must be in [0, 64], got 65"), "{e}");
    let e = bad_job(
        "screening",
        &format!("{P3}[ga]\nmax_generations = 10\nscreening_generations = 10\n"),
    );
    assert!(
        e.contains("ga.screening_generations: must be less than ga.max_generations (10), got 10"),
        "{e}"
    );

    let t = "task = \"planar-position\"\nseed = 1\n\
        [[joint]]\nl = 1.0\n[[joint]]\nl = [0.9, 0.5]\n[[joint]]\nl = 1.0\n";
    let e = bad_job("range", t);
    assert!(e.contains("joint[2].l: range lo 0.9 above hi 0.5"), "{e}");

    let e = bad_job("unknown", &format!("{P3}[ga]\npopulaton = 40\n"));
    assert!(e.contains("ga.populaton: unknown field"), "{e}");
    assert!(e.contains("population"), "lists the allowed fields: {e}");

    let ranged = P3.replacen("l = 1.0", "l = [0.5, 1.0]", 1);
    let e = bad_job("seed", &ranged.replace("seed = 1\n", ""));
    assert!(e.contains("seed: required field is missing"), "{e}");
}

/// Issue 38: `ftw design --out DIR` overwrote another job's results without
/// a word. A directory that holds another job's run or result is refused,
/// before anything in it changes, unless `--force`; the same job may run
/// there again (its result is the same).
#[test]
fn out_refuses_another_jobs_result_unless_forced() {
    let dir = shared_run();
    let before = read(dir, "result.json");
    let job = std::fs::read_to_string(quick_job()).unwrap();
    let other_dir = scratch("other-job");
    let other = other_dir.join("other.toml");
    std::fs::write(&other, job.replace("seed = 1", "seed = 2")).unwrap();
    assert_ne!(
        std::fs::read_to_string(&other).unwrap(),
        job,
        "the seed changed"
    );
    let (other_arg, out) = (other.display().to_string(), dir.display().to_string());
    let o = ftw(&["design", &other_arg, "--out", &out]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8(o.stderr).unwrap();
    assert_eq!(
        err.trim_end(),
        format!(
            "error: --out: {out} holds another job's result (job.toml is not this job's); \
             choose another directory, or --force to overwrite it (--resume DIR continues \
             the run that is there)"
        )
    );
    assert_eq!(read(dir, "result.json"), before, "nothing was touched");
    assert_eq!(read(dir, "job.toml"), job.as_bytes());

    // A directory of results without a job copy (`ftw result --out`) counts too.
    let fetched = scratch("fetched");
    std::fs::write(fetched.join("result.json"), &before).unwrap();
    let fetched_arg = fetched.display().to_string();
    let o = ftw(&["design", &other_arg, "--out", &fetched_arg]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("(result.json is not this job's)"));

    // The same job again, and --force, both run.
    let again = scratch("same-job-again");
    design(&again, None);
    design(&again, None);
    let o = ftw(&[
        "design",
        &other_arg,
        "--out",
        &again.display().to_string(),
        "--force",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(read(&again, "job.toml"), read(&other_dir, "other.toml"));
    assert_ne!(
        read(&again, "result.json"),
        before,
        "the other job's result"
    );
}

/// Issue 38: the help of `design` defines S_F and S_0max and names every
/// file a run writes: checked against the files of a real run.
#[test]
fn design_help_names_every_file_a_run_writes() {
    let o = ftw(&["design", "--help"]);
    assert!(o.status.success());
    let help = String::from_utf8(o.stdout).unwrap();
    assert!(help.contains("S_F: the size of"), "{help}");
    assert!(
        help.contains("S_0max: the size of all it reaches"),
        "{help}"
    );
    assert!(help.contains("m^3 rad^3"), "{help}");
    let mut written: Vec<String> = std::fs::read_dir(shared_run())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    written.sort();
    assert!(written.len() >= 7, "{written:?}");
    for name in &written {
        assert!(
            help.contains(&format!("\n  {name} ")),
            "{name} is written but not named in the help:\n{help}"
        );
    }
    assert!(help.contains("--force"), "{help}");
}

#[test]
fn resume_after_an_interruption_gives_the_uninterrupted_result() {
    // A run stopped after generation 3 leaves state.json exactly as the full
    // run had it then (a generation is a pure function of the previous one,
    // and max_generations only decides when to stop). Resuming it with the
    // full job must give the full run's files byte for byte.
    let full = shared_run();
    let job = std::fs::read_to_string(quick_job()).unwrap();
    assert!(
        job.contains("max_generations = 10"),
        "the quick job changed"
    );
    let short = job.replace("max_generations = 10", "max_generations = 4");
    let dir = scratch("resume");
    let short_path = dir.join("short.toml");
    std::fs::write(&short_path, short).unwrap();
    let run_dir = dir.join("run");
    let (job_arg, out_arg) = (
        short_path.display().to_string(),
        run_dir.display().to_string(),
    );
    let o = ftw(&["design", &job_arg, "--out", &out_arg]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let state: serde_json::Value =
        serde_json::from_slice(&read(&run_dir, "state.json")).expect("state.json");
    assert_eq!(state["generation"], 3);
    // "Interrupted" here: put the full job back and resume.
    std::fs::write(run_dir.join("job.toml"), job).unwrap();
    let o = ftw(&["design", "--resume", &out_arg]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in ["result.json", "best.toml", "convergence.svg"] {
        assert_eq!(
            read(&run_dir, name),
            read(full, name),
            "{name} differs after resume"
        );
    }
}

/// A job long enough to be killed in the middle (a few seconds) and short
/// enough for CI: the quick job on a finer grid with more generations.
fn killable_job() -> String {
    std::fs::read_to_string(quick_job())
        .unwrap()
        .replace(
            "max_generations = 10",
            "max_generations = 40\nstall_generations = 40",
        )
        .replace("grid = 0.1", "grid = 0.02")
}

/// The generation saved in `dir/state.json`, if any.
fn saved_generation(dir: &Path) -> Option<u64> {
    let text = std::fs::read(dir.join("state.json")).ok()?;
    let state: serde_json::Value = serde_json::from_slice(&text).ok()?;
    state["generation"].as_u64()
}

#[test]
fn resume_after_sigkill_gives_the_uninterrupted_result_byte_for_byte() {
    use std::time::{Duration, Instant};
    let dir = scratch("kill");
    let job = dir.join("job.toml");
    let text = killable_job();
    assert!(text.contains("max_generations = 40") && text.contains("grid = 0.02"));
    std::fs::write(&job, text).unwrap();
    let job_arg = job.display().to_string();

    let full = dir.join("full");
    let full_arg = full.display().to_string();
    let o = ftw(&["design", &job_arg, "--out", &full_arg]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let generations = serde_json::from_slice::<serde_json::Value>(&read(&full, "result.json"))
        .unwrap()["generations"]
        .as_u64()
        .unwrap();
    assert!(
        generations >= 10,
        "the job must run long enough to be killed: {generations}"
    );

    let killed = dir.join("killed");
    let killed_arg = killed.display().to_string();
    let mut child = Command::new(env!("CARGO_BIN_EXE_ftw"))
        .args(["design", &job_arg, "--out", &killed_arg])
        .env_remove("RUST_LOG")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("start ftw design");
    // Kill (SIGKILL: no chance to clean up) once a few generations are saved.
    let deadline = Instant::now() + Duration::from_secs(120);
    let at_kill = loop {
        if let Some(g) = saved_generation(&killed).filter(|&g| g >= 3) {
            break g;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "ftw design finished before it could be killed"
        );
        assert!(
            Instant::now() < deadline,
            "no generation saved within 120 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    child.kill().expect("SIGKILL");
    let status = child.wait().unwrap();
    assert!(!status.success(), "killed, not finished: {status:?}");
    assert!(
        !killed.join("result.json").exists(),
        "killed at generation {at_kill} of {generations}, before the end"
    );
    let saved = saved_generation(&killed).expect("state.json survives the kill");
    assert!(saved >= at_kill && saved + 1 < generations, "saved {saved}");

    let o = ftw(&["design", "--resume", &killed_arg]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in ["result.json", "best.toml", "convergence.svg"] {
        assert_eq!(
            read(&killed, name),
            read(&full, name),
            "{name} differs after kill at generation {saved} and resume"
        );
    }
}

#[test]
fn resume_of_a_directory_without_a_run_is_a_clear_error() {
    let dir = scratch("resume-empty");
    let o = ftw(&["design", "--resume", &dir.display().to_string()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error:") && err.contains("--resume"),
        "{err}"
    );
}

/// Off a terminal (a log file, CI, a pipe) `ftw design` printed nothing
/// until it ended: it now writes a progress line per generation (at most
/// one every 2 s, the first and the last always) on stderr, and ends with
/// one line on stdout naming the folder and the ratios of result.json.
#[test]
fn off_a_terminal_design_shows_progress_lines_and_ends_with_the_summary() {
    let dir = scratch("plain-progress");
    let o = design(&dir, None);
    let stderr = String::from_utf8_lossy(&o.stderr);
    let first = stderr
        .lines()
        .find(|l| l.starts_with("generation "))
        .unwrap_or_else(|| panic!("no progress line in: {stderr}"));
    assert!(
        first.starts_with("generation 1/10: search best "),
        "{first}"
    );
    // The whole job's time left (its search and the phases after it),
    // from the first generation to the last.
    assert!(first.contains(" (whole job) | "), "{first}");
    let last = stderr
        .lines()
        .find(|l| l.starts_with("generation 10/10: "))
        .unwrap_or_else(|| panic!("no last generation in: {stderr}"));
    assert!(last.contains(" | ETA "), "{last}");
    let result: serde_json::Value = serde_json::from_slice(&read(&dir, "result.json")).unwrap();
    let expected = format!(
        "wrote {}: ratio {:.4}% (verified at grid {}); the search saw {:.4}% at grid {}\n",
        dir.display(),
        100.0 * result["ratio"].as_f64().unwrap(),
        result["estimator"]["grid"].as_f64().unwrap(),
        100.0 * result["search"]["ratio"].as_f64().unwrap(),
        result["search"]["estimator"]["grid"].as_f64().unwrap(),
    );
    assert_eq!(String::from_utf8_lossy(&o.stdout), expected);
}

/// A pose job's headline: verified at half the grid, as many orientations
/// and an orientation seed the search never used (planar-pose samples
/// turned off the search's), named in the summary line; best.toml carries
/// that fidelity, so `ftw evaluate best.toml` gives the headline exactly.
#[test]
fn a_pose_designs_headline_is_verified_on_orientations_the_search_never_saw() {
    let dir = scratch("pose-headline");
    let job = dir.join("job.toml");
    std::fs::write(
        &job,
        "name = \"pose-headline\"\ntask = \"planar-pose\"\njoints = 4\ntotal_length = 4.0\nseed = 3\n\
[ga]\npopulation = 12\nmax_generations = 3\nrefine_max_evaluations = 4\n\
[estimator]\ngrid = 0.1\norientations = 8\n",
    )
    .unwrap();
    let out = dir.join("out");
    let o = ftw(&[
        "design",
        job.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&read(&out, "result.json")).unwrap();
    assert_eq!(r["estimator"]["grid"], 0.025);
    assert_eq!(r["estimator"]["orientations"], 8);
    assert_eq!(r["estimator"]["orientation_seed"], 1);
    assert_eq!(r["search"]["estimator"]["orientation_seed"], 0);
    let ratio = r["ratio"].as_f64().unwrap();
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(
        summary.contains(&format!(
            "ratio {:.4}% (verified at grid 0.025, 8 orientations (seed 1))",
            100.0 * ratio
        )),
        "{summary}"
    );
    let best = out.join("best.toml").display().to_string();
    let e = ftw(&["evaluate", &best, "--json"]);
    let e: serde_json::Value = serde_json::from_slice(&e.stdout).unwrap();
    assert_eq!(e["ratio"].as_f64(), Some(ratio));
}

/// Issue 39: `--seeds 1..3` runs the job once per seed, each run the one a
/// user gets from that seed alone (seed 1 is the job's own: its result.json
/// is the plain run's, byte for byte), and seeds.json ranks them: best,
/// median and worst verified ratio, each a run that happened.
#[test]
fn seeds_run_the_job_once_per_seed_and_rank_the_verified_ratios() {
    let dir = scratch("seeds");
    let job = quick_job();
    let out = dir.display().to_string();
    let o = ftw(&[
        "design",
        job.as_str(),
        "--out",
        out.as_str(),
        "--seeds",
        "1..3",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let last = stdout.lines().last().unwrap();
    assert!(last.starts_with("3 seeds: best "), "{stdout}");
    // planar3-limits.toml has seed = 1: the plain run is seed 1's.
    assert_eq!(
        read(&dir.join("seed-1"), "result.json"),
        read(shared_run(), "result.json"),
        "seed 1 is the job's own run"
    );
    let seeds: serde_json::Value = serde_json::from_slice(&read(&dir, "seeds.json")).unwrap();
    let mut ratios = Vec::new();
    for s in 1..=3u64 {
        let r: serde_json::Value =
            serde_json::from_slice(&read(&dir.join(format!("seed-{s}")), "result.json")).unwrap();
        assert_eq!(r["seed"], s, "seed-{s}/result.json");
        ratios.push((r["ratio"].as_f64().unwrap(), s));
    }
    ratios.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    assert_eq!(seeds["worst"]["seed"], ratios[0].1);
    assert_eq!(seeds["median"]["seed"], ratios[1].1);
    assert_eq!(seeds["best"]["seed"], ratios[2].1);
    assert_eq!(seeds["best"]["ratio"].as_f64(), Some(ratios[2].0));
    // A bad list is a one-line error naming the flag.
    let bad = ftw(&[
        "design",
        job.as_str(),
        "--out",
        out.as_str(),
        "--seeds",
        "3..1",
    ]);
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("--seeds") && err.contains("empty"), "{err}");
}
