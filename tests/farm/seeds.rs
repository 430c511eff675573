//! The seeds of one job on the farm (issue 39): `ftw submit JOB --seeds
//! 2,3` submits the job once per seed, the jobs share the workers, and `ftw
//! result ID ID --out DIR` writes each seed's files and ranks them into
//! DIR/seeds.json exactly as `ftw design JOB --seeds 2,3` does locally.

use super::*;

#[test]
fn the_seeds_of_a_job_share_the_workers_and_rank_as_ftw_design_seeds_does() {
    let _serial = serial();
    let job = quick_job_file();
    let job = job.to_str().unwrap();
    let local = tempfile::tempdir().unwrap();
    let st = Command::new(FTW)
        .args(["design", job, "--out"])
        .arg(local.path())
        .args(["--seeds", "2,3"])
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success(), "ftw design --seeds failed");

    let mut farm = Farm::new(None);
    farm.start_coordinator();
    farm.start_worker(2);
    let url = farm.url();
    let out = farm
        .command(&["submit", job, "--seeds", "2,3", "--coordinator", &url])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "submit --seeds failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ids: Vec<String> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();
    assert_eq!(ids.len(), 2, "one id a seed: {ids:?}");
    for (id, seed) in ids.iter().zip([2, 3]) {
        assert_eq!(farm.job(id).seed, seed, "{id}");
        farm.wait_succeeded(id, 240);
    }
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().to_str().unwrap();
    // `ftw result A B --out DIR`.
    let result = |a: &str, b: &str| {
        farm.command(&["result", a, b, "--out", out_dir, "--coordinator", &url])
            .output()
            .unwrap()
    };
    let out = result(&ids[0], &ids[1]);
    assert!(
        out.status.success(),
        "result of two jobs failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = String::from_utf8(out.stdout).unwrap();
    assert!(line.contains("2 seeds: best "), "{line}");
    for seed in [2, 3] {
        let name = format!("seed-{seed}/result.json");
        assert!(
            std::fs::read(dir.path().join(&name)).unwrap()
                == std::fs::read(local.path().join(&name)).unwrap(),
            "{name}: the farm's differs from ftw design --seeds'"
        );
    }
    let summary = |p: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(p.join("seeds.json")).unwrap()).unwrap()
    };
    let (farm_summary, local_summary) = (summary(dir.path()), summary(local.path()));
    assert_eq!(farm_summary["seeds"], local_summary["seeds"]);
    for key in ["best", "median", "worst"] {
        for field in ["seed", "ratio", "search_ratio"] {
            assert_eq!(
                farm_summary[key][field], local_summary[key][field],
                "{key}.{field}"
            );
        }
    }
    // One directory a seed: the same job twice is refused, naming both.
    let out = result(&ids[0], &ids[0]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("have the same seed 2"), "{err}");
}
