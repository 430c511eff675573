//! The published 7-joint arms of `examples/arms/` (KUKA iiwa 7 and 14, Franka
//! Panda, Kinova Gen3, UFACTORY xArm 7), read from their files as a user
//! writes them, and the 6D example arms with a coaxial pair, against the
//! estimator-independent checks:
//!
//! - the pre-image at reachable poses against the brute-force oracle of
//!   [`crate::oracle::pose`] (manifold count, every projection, C2 per joint,
//!   C1), on the route the estimator picks for the arm;
//! - `S_0max` against a Monte-Carlo estimate on the same grid: cells drawn
//!   with the estimator's weights `r g^2` (times the full turn `2 pi` about
//!   joint 1 and the `pi^2` of SO(3)), uniformly random orientations,
//!   reachability by many-start numerical IK.
//!
//! `cargo test` runs a few poses and a coarse grid; the full run (100 poses
//! per arm, the default 6D settings) is
//! `cargo test --release -p ftw-workspace --test workspace real_arms_full -- --ignored --nocapture`.

use crate::oracle::pose::{random_pose, solve_ik, Agreement, Q};
use crate::robots::{arm7, arm7_general};
use ftw_workspace::pose::orientation_samples;
use ftw_workspace::{estimate, EstimatorSettings, PoseSolver, Robot};
use nalgebra::{Isometry3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The files of `examples/arms/`, sorted by name.
fn arm_files() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/arms");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(
        files.len() >= 5,
        "examples/arms/ holds {} arms",
        files.len()
    );
    files
}

fn load(path: &Path) -> (String, Robot) {
    let spec = ftw_spec::load(path).unwrap_or_else(|e| panic!("{e}"));
    let name = spec.name_or("arm").to_string();
    (name, spec.robot)
}

/// Pre-images at `poses` reachable poses against the oracle.
fn membership(name: &str, robot: &Robot, poses: usize, seed: u64) -> Agreement {
    let started = Instant::now();
    let solver = PoseSolver::new(robot).unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut tally = Agreement::default();
    for k in 0..poses {
        let target = random_pose(robot, &mut rng, k);
        if let Some(report) = tally.add(robot, &solver, &target, seed * 1000 + k as u64) {
            println!("{name} pose {k}: {report}");
        }
    }
    print!("{name}: ");
    tally.print();
    println!("  ({:.1} s)", started.elapsed().as_secs_f64());
    tally
}

/// Whether many-start numerical IK reaches `target` (no joint limits).
fn reachable_by_ik(
    robot: &Robot,
    target: &Isometry3<f64>,
    starts: usize,
    rng: &mut ChaCha8Rng,
) -> bool {
    let rows = robot.kinematics().joints();
    (0..starts).any(|_| {
        let q0: Q = std::array::from_fn(|_| rng.gen_range(-PI..PI));
        solve_ik(rows, q0, target).is_some()
    })
}

/// `S_0max` of the estimator at `settings` and of Monte Carlo with
/// `samples` draws on the same grid; returns (estimator, Monte Carlo, its
/// standard error, the estimator's own sampling error).
fn s_0max_against_monte_carlo(
    robot: &Robot,
    settings: &EstimatorSettings,
    samples: usize,
    seed: u64,
) -> (f64, f64, f64, f64) {
    s_0max_monte_carlo_with(robot, settings, samples, seed, IK_STARTS)
}

/// Random IK starts before a Monte-Carlo pose counts as unreachable.
const IK_STARTS: usize = 60;

/// [`s_0max_against_monte_carlo`] with `starts` IK starts per pose.
fn s_0max_monte_carlo_with(
    robot: &Robot,
    settings: &EstimatorSettings,
    samples: usize,
    seed: u64,
    starts: usize,
) -> (f64, f64, f64, f64) {
    let e = estimate(robot, settings).expect("the arm evaluates");
    let reach = robot.reach();
    let g = settings.grid * reach;
    let n_r = (1.0 / settings.grid - 1e-9).ceil() as usize;
    let n_z = 2 * n_r;
    // Cell weights r g^2 (every z row of a column has the same weight).
    let weights: Vec<f64> = (0..n_r).map(|i| (i as f64 + 0.5) * g * g * g).collect();
    let total: f64 = weights.iter().sum::<f64>() * n_z as f64;
    let mut cumulative = Vec::with_capacity(n_r);
    let mut acc = 0.0;
    for w in &weights {
        acc += w;
        cumulative.push(acc);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let unrestricted = robot.unrestricted();
    let mut hits = 0usize;
    for _ in 0..samples {
        let u = rng.gen::<f64>() * acc;
        let i = cumulative.partition_point(|&c| c < u).min(n_r - 1);
        let j = rng.gen_range(0..n_z);
        let r = (i as f64 + 0.5) * g;
        let z = -reach + (j as f64 + 0.5) * g;
        let rot = orientation_samples(rng.gen(), 0, 1)[0];
        let target = Isometry3::from_parts(Vector3::new(r, 0.0, z).into(), rot);
        if reachable_by_ik(&unrestricted, &target, starts, &mut rng) {
            hits += 1;
        }
    }
    // Every cell of the half-plane stands for its full turn about joint 1.
    let volume = total * 2.0 * PI * PI * PI;
    let p = hits as f64 / samples as f64;
    let se = volume * (p * (1.0 - p) / samples as f64).sqrt();
    // The estimator's orientations are a sample too: N_o per cell.
    let q = e.s_0max / volume;
    let points = (n_r * n_z * settings.orientations) as f64;
    let se_est = volume * (q * (1.0 - q) / points).sqrt();
    (e.s_0max, volume * p, se, se_est)
}

/// The real arms, then the 6D arms of `examples/` with a coaxial pair
/// (joints 1 and 2, and 3 and 4: `alpha = 0, l = 0` on the row between),
/// on both routes.
fn arms() -> Vec<(String, Robot)> {
    let mut arms: Vec<(String, Robot)> = arm_files().iter().map(|p| load(p)).collect();
    let coaxial = |robot: Robot, row: usize| -> Robot {
        let mut rows = robot.kinematics().joints().to_vec();
        rows[row].alpha = 0.0;
        rows[row].l = 0.0;
        Robot::new(
            ftw_kinematics::DhRobot::new(rows),
            robot.task(),
            robot.limits().to_vec(),
            robot.failure_prone().to_vec(),
        )
        .expect("valid arm")
    };
    arms.push(("arm7, joints 1-2 coaxial".into(), coaxial(arm7(), 0)));
    arms.push((
        "arm7-general, joints 1-2 coaxial".into(),
        coaxial(arm7_general(), 0),
    ));
    arms.push((
        "arm7-general, joints 3-4 coaxial".into(),
        coaxial(arm7_general(), 2),
    ));
    arms
}

fn check_arms(poses: usize, settings: &EstimatorSettings, samples: usize) {
    let mut failed = Vec::new();
    for (k, (name, robot)) in arms().into_iter().enumerate() {
        let started = Instant::now();
        let t = membership(&name, &robot, poses, 40 + k as u64);
        if (t.agree as f64) < 0.99 * t.total as f64 {
            failed.push(format!("{name}: pre-images {}/{}", t.agree, t.total));
        }
        let (est, mc, se, se_est) =
            s_0max_against_monte_carlo(&robot, settings, samples, 90 + k as u64);
        let sigma = se.hypot(se_est);
        println!(
            "{name}: S_0max estimator {est:.4}, Monte Carlo {mc:.4} +- {se:.4} ({samples} draws; grid {}, N_o {}): \
             difference {:.2} sigma ({:.1} s)",
            settings.grid,
            settings.orientations,
            (est - mc) / sigma,
            started.elapsed().as_secs_f64()
        );
        if (est - mc).abs() > 3.0 * sigma {
            failed.push(format!(
                "{name}: S_0max {est:.4} vs Monte Carlo {mc:.4} +- {sigma:.4}"
            ));
        }
    }
    assert!(failed.is_empty(), "{failed:?}");
}

#[test]
fn real_arms_match_brute_force_and_monte_carlo() {
    let settings = EstimatorSettings {
        grid: 0.25,
        orientations: 8,
        orientation_seed: 0,
        grid_shift: [0.0, 0.0],
    };
    check_arms(2, &settings, 400);
}

#[test]
#[ignore = "100 poses per arm and the default 6D settings: release build, about 20 minutes"]
fn real_arms_full() {
    check_arms(
        100,
        &EstimatorSettings::for_task(ftw_kinematics::TaskKind::SpatialPose),
        4000,
    );
}

/// The Panda's Monte-Carlo `S_0max` against the number of IK starts: the
/// estimator counts a pose only with an exact configuration, so a Monte Carlo
/// that gives up too early reads low.
#[test]
#[ignore = "the Panda's Monte Carlo at 60 and 600 starts: release build, about 10 minutes"]
fn panda_monte_carlo_against_ik_starts() {
    let path = arm_files()
        .into_iter()
        .find(|p| p.to_string_lossy().contains("panda"))
        .expect("the Panda");
    let (_, robot) = load(&path);
    let settings = EstimatorSettings::for_task(ftw_kinematics::TaskKind::SpatialPose);
    for starts in [60, 600] {
        let (est, mc, se, _) = s_0max_monte_carlo_with(&robot, &settings, 2000, 7, starts);
        println!("Panda: {starts} IK starts: Monte Carlo {mc:.4} +- {se:.4}; estimator {est:.4}");
    }
}
