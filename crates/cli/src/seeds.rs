//! `ftw design JOB --out DIR --seeds 1..5`: one job, several seeds, and what
//! they give together (issue 39: the worst of five seeds, not the best of
//! one).
//!
//! Each seed is an ordinary `ftw design` run of the job with its `seed` set
//! (the job file's text with that one value changed, kept in
//! DIR/jobs/seed-S.toml), into DIR/seed-S, so each is the run a user gets
//! from that seed, bit for bit, and each can be resumed alone. The key
//! decision: the summary reads the runs' result.json files, not the runs'
//! memory, so it says what the files say.

use crate::design::{self, DesignArgs};
use anyhow::Context;
use std::path::{Path, PathBuf};

/// The job file's text with its top-level `seed` set to `seed`: the TOML
/// line `seed = N` before the first table (comments and the rest kept as
/// written), or the JSON object's `seed`.
pub(crate) fn with_seed(text: &str, format: ftw_spec::Format, seed: u64) -> anyhow::Result<String> {
    if format == ftw_spec::Format::Json {
        let mut v: serde_json::Value = serde_json::from_str(text).context("the job file")?;
        let object = v
            .as_object_mut()
            .context("the job file is not a JSON object")?;
        object.insert("seed".into(), seed.into());
        return Ok(serde_json::to_string_pretty(&v)? + "\n");
    }
    let mut out = String::with_capacity(text.len() + 8);
    let mut done = false;
    let mut in_table = false;
    for line in text.split_inclusive('\n') {
        let t = line.trim_start();
        if t.starts_with('[') {
            in_table = true;
        }
        let is_seed = !in_table
            && t.strip_prefix("seed")
                .is_some_and(|r| r.trim_start().starts_with('='));
        if is_seed && !done {
            out.push_str(&format!("seed = {seed}\n"));
            done = true;
        } else {
            out.push_str(line);
        }
    }
    anyhow::ensure!(done, "the job file has no top-level `seed = N` line to set");
    Ok(out)
}

/// One seed's outcome, from its result.json.
#[derive(Debug, Clone, serde::Serialize)]
pub(crate) struct SeedRun {
    seed: u64,
    /// The design's verified ratio (result.json `ratio`).
    ratio: f64,
    /// What the search saw (result.json `search.ratio`).
    search_ratio: f64,
    /// The run's directory.
    dir: PathBuf,
}

/// The best, the median and the worst of the runs (by verified ratio; the
/// median of an even count is the lower middle one, a run that happened).
fn ranked(runs: &[SeedRun]) -> (SeedRun, SeedRun, SeedRun) {
    let mut sorted = runs.to_vec();
    sorted.sort_by(|a, b| a.ratio.total_cmp(&b.ratio).then(a.seed.cmp(&b.seed)));
    let n = sorted.len();
    (
        sorted[n - 1].clone(),
        sorted[(n - 1) / 2].clone(),
        sorted[0].clone(),
    )
}

/// The run in `dir` (its result.json) of seed `seed`.
pub(crate) fn read_run(seed: u64, dir: &Path) -> anyhow::Result<SeedRun> {
    let path = dir.join("result.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text)?;
    let get = |x: Option<&serde_json::Value>| x.and_then(serde_json::Value::as_f64);
    Ok(SeedRun {
        seed,
        ratio: get(v.get("ratio")).context("result.json has no ratio")?,
        search_ratio: get(v.get("search").and_then(|s| s.get("ratio")))
            .context("result.json has no search.ratio")?,
        dir: dir.to_path_buf(),
    })
}

/// Runs `ftw design`: once per seed with `--seeds`, else once.
pub(crate) fn run(args: &DesignArgs) -> anyhow::Result<()> {
    let Some((job, out, seeds)) = args.seeds() else {
        return design::run(args);
    };
    let text =
        std::fs::read_to_string(job).with_context(|| format!("cannot read {}", job.display()))?;
    let format = ftw_spec::Format::detect(job, &text);
    let ext = if format == ftw_spec::Format::Json {
        "json"
    } else {
        "toml"
    };
    let jobs = out.join("jobs");
    std::fs::create_dir_all(&jobs).with_context(|| format!("--out: {}", jobs.display()))?;
    let mut runs = Vec::with_capacity(seeds.len());
    for (k, &seed) in seeds.iter().enumerate() {
        let file = jobs.join(format!("seed-{seed}.{ext}"));
        std::fs::write(&file, with_seed(&text, format, seed)?)
            .with_context(|| format!("cannot write {}", file.display()))?;
        let dir = out.join(format!("seed-{seed}"));
        eprintln!(
            "seed {seed} ({} of {}): {}",
            k + 1,
            seeds.len(),
            dir.display()
        );
        design::run(&args.one_seed(file, dir.clone())).with_context(|| format!("seed {seed}"))?;
        runs.push(read_run(seed, &dir)?);
    }
    summarise(&job.display().to_string(), out, &runs)
}

/// Writes OUT/seeds.json (every run, the best, the median and the worst by
/// verified ratio) and prints the one line that says them; `job` names the
/// job file or the farm's jobs. Shared by `ftw design --seeds` and `ftw
/// result ID ID ...`, so both say the same of the same files.
pub(crate) fn summarise(job: &str, out: &Path, runs: &[SeedRun]) -> anyhow::Result<()> {
    anyhow::ensure!(!runs.is_empty(), "no runs to summarise");
    let (best, median, worst) = ranked(runs);
    let seeds: Vec<u64> = runs.iter().map(|r| r.seed).collect();
    let summary = serde_json::json!({
        "job": job,
        "seeds": seeds,
        "runs": runs,
        "best": best,
        "median": median,
        "worst": worst,
    });
    let path = out.join("seeds.json");
    std::fs::write(&path, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    let line = |what: &str, r: &SeedRun| {
        format!(
            "{what} {} (seed {}, {})",
            ftw_report::percent(r.ratio),
            r.seed,
            r.dir.join("best.toml").display()
        )
    };
    println!(
        "{} seeds: {}; {}; {} (verified ratios; {})",
        runs.len(),
        line("best", &best),
        line("median", &median),
        line("worst", &worst),
        path.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_seed_line_alone_changes() {
        let toml = "# c\nname = \"x\"\nseed = 1 # keep?\n\n[ga]\nseed_like = 2\n";
        assert_eq!(
            with_seed(toml, ftw_spec::Format::Toml, 42).unwrap(),
            "# c\nname = \"x\"\nseed = 42\n\n[ga]\nseed_like = 2\n"
        );
        assert!(with_seed("name = \"x\"\n[ga]\nseed = 3\n", ftw_spec::Format::Toml, 1).is_err());
        let json = with_seed(
            "{\"seed\": 1, \"task\": \"planar-position\"}",
            ftw_spec::Format::Json,
            9,
        )
        .unwrap();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v["seed"], 9);
        assert_eq!(v["task"], "planar-position");
    }

    #[test]
    fn the_median_is_a_run_that_happened() {
        let run = |seed, ratio| SeedRun {
            seed,
            ratio,
            search_ratio: ratio,
            dir: PathBuf::new(),
        };
        let (b, m, w) = ranked(&[run(1, 0.3), run(2, 0.1), run(3, 0.2), run(4, 0.25)]);
        assert_eq!((b.seed, m.seed, w.seed), (1, 3, 2));
    }
}
