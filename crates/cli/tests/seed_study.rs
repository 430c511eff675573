//! `ftw seed-study`: the summary counts every sample once, the seeded group
//! comes from the manifold seeder, and the plots are written.

use std::path::Path;
use std::process::Command;

#[test]
fn seed_study_of_the_quick_job_writes_a_consistent_summary_and_plots() {
    let job = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/jobs/planar3-limits.toml");
    let dir = std::env::temp_dir().join(format!("ftw-seed-study-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = Command::new(env!("CARGO_BIN_EXE_ftw"))
        .args(["seed-study", &job.display().to_string(), "--samples", "40"])
        .args(["--generations", "3", "--out", &dir.display().to_string()])
        .env_remove("RUST_LOG")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8(o.stdout).unwrap();
    assert!(stdout.starts_with("random: "), "{stdout}");
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["manifold_seeding"], true);
    for group in ["random", "seeded"] {
        let g = &s[group];
        assert_eq!(g["samples"], 40);
        let counts: u64 = g["histogram"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_u64().unwrap())
            .sum();
        assert_eq!(counts, 40, "{group}: every sample in one bin");
        assert_eq!(g["histogram"][0], g["zero"], "{group}: bin 0 is fitness 0");
        let share = g["zero_share"].as_f64().unwrap();
        assert!((share - g["zero"].as_f64().unwrap() / 40.0).abs() < 1e-15);
        assert!(g["best"].as_f64().unwrap() >= g["mean"].as_f64().unwrap());
    }
    // Seeding is what the study is about: on this job it must help.
    assert!(
        s["seeded"]["zero"].as_u64().unwrap() < s["random"]["zero"].as_u64().unwrap(),
        "{s}"
    );
    let runs = &s["runs"];
    assert_eq!(runs["max_generations"], 3);
    for run in ["seeded", "random"] {
        let h = runs[run]["history"].as_array().unwrap();
        assert!(!h.is_empty() && h.len() <= 3, "{run}");
    }
    for name in ["histogram.svg", "convergence.svg"] {
        let svg = std::fs::read_to_string(dir.join(name)).unwrap();
        assert!(svg.starts_with("<svg"), "{name}");
    }
}

#[test]
fn seed_study_of_a_bad_job_is_one_error_line() {
    let dir = std::env::temp_dir().join(format!("ftw-seed-study-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let job = dir.join("job.toml");
    std::fs::write(
        &job,
        "task = \"planar-position\"\nseed = 1\njoints = 3\n[ga]\npopulation = 0\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_ftw"))
        .args(["seed-study", &job.display().to_string()])
        .args(["--out", &dir.join("out").display().to_string()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8(o.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("ga.population"), "{err}");
}
