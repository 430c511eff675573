//! Every job file in `examples/jobs/` loads and validates, and the literature
//! cases keep the geometry their write-ups in docs/designer.md rely on.

use ftw_spec::load_job;
use std::path::{Path, PathBuf};

fn job_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/jobs");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_example_job_loads() {
    let files = job_files();
    assert!(files.len() >= 8, "{files:?}");
    for path in files {
        let job = load_job(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(job.space.free_count() > 0, "{}", path.display());
    }
}

#[test]
fn case6_fixes_an_orthogonal_spherical_wrist() {
    // The job's evaluations take the exact spherical-wrist route only while
    // l_5 = l_6 = d_6 = 0, alpha_5 = 90 and alpha_6 = -90 degrees stay fixed.
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/jobs/case6-spatial7-pose.toml");
    let job = load_job(&path).unwrap();
    let fixed = |name: &str| {
        let g = &job.space.genes()[job.space.index_of(name).unwrap()];
        g.fixed
    };
    let right = std::f64::consts::FRAC_PI_2;
    assert_eq!(fixed("joint[5].alpha"), Some(right));
    assert_eq!(fixed("joint[6].alpha"), Some(-right));
    for name in ["joint[5].l", "joint[6].l", "joint[6].d"] {
        assert_eq!(fixed(name), Some(0.0), "{name}");
    }
    assert_eq!(job.space.free_count(), 28);
}
