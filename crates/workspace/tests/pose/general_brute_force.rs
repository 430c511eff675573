//! The general spatial-pose route ([`ftw_workspace::GeneralPoseSolver`]: a swept
//! joint and a 6R row solver, for 7R arms without a spherical wrist) against
//! a brute-force oracle that knows nothing of the rows: many-start numerical
//! inverse kinematics on the full 7-joint pose map, then continuation along
//! the one-dimensional null space of the 6x7 Jacobian until each self-motion
//! manifold closes (the oracle of [`crate::oracle::pose`], shared with
//! `pose::brute_force`).
//!
//! For every (arm, pose) pair the estimator and the oracle are compared on
//! the manifold count, every joint's projection `P_i` (symmetric difference),
//! condition C2 joint by joint (`A_i subset of P_i`) and condition C1 at the
//! pose itself (some configuration inside every limit). The suite runs 3 arms
//! x 3 poses; the 3 x 110 run is
//! `cargo test --release -p ftw-workspace --test workspace pose::general_brute_force:: -- --ignored --nocapture`.
//! Also: the general route on spherical-wrist arms against the wrist route
//! (beta sets), and `S_0max` against a Monte-Carlo estimate.

use super::arms::{random_general_arm, random_spherical_arm};
use crate::oracle::pose::{random_pose, solve_ik, symmetric_difference, Agreement, MEASURE_TOL, Q};
use crate::robots::arm7_general;
use ftw_kinematics::DhJoint;
use ftw_workspace::{beta_set, PoseSolver};
use nalgebra::{Isometry3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{PI, TAU};

/// Runs `poses` poses on each of `arms` general arms; returns (agreements,
/// total) and prints each disagreement.
fn run(arms: u64, poses: usize) -> (usize, usize) {
    let mut tally = Agreement::default();
    for a in 0..arms {
        let robot = random_general_arm(300 + a);
        let solver = PoseSolver::general(&robot).expect("general 7R");
        let mut rng = ChaCha8Rng::seed_from_u64(17 + a);
        for k in 0..poses {
            let target = random_pose(&robot, &mut rng, k);
            if let Some(report) = tally.add(&robot, &solver, &target, 1000 * a + k as u64) {
                println!(
                    "arm {a} (swept joint {}) pose {k}: {report}",
                    solver.swept_joint().map_or(0, |j| j + 1)
                );
            }
        }
    }
    tally.print();
    (tally.agree, tally.total)
}

#[test]
fn general_preimages_match_brute_force() {
    let (agree, total) = run(3, 3);
    assert!(agree as f64 >= 0.99 * total as f64, "{agree}/{total}");
}

#[test]
#[ignore = "3 x 110 poses, release build"]
fn general_preimages_match_brute_force_330() {
    let (agree, total) = run(3, 110);
    assert!(total >= 300);
    assert!(agree as f64 >= 0.99 * total as f64, "{agree}/{total}");
}

/// The spherical-wrist route and the general route on spherical-wrist arms:
/// the same manifold count and the same `B(c)` (symmetric difference below
/// [`MEASURE_TOL`]) at poses `f(theta)`.
fn spherical_agreement(arms: u64, poses: usize) -> (usize, usize) {
    let (mut agree, mut total) = (0, 0);
    for a in 0..arms {
        let robot = random_spherical_arm(100 + a);
        let wrist = PoseSolver::new(&robot).expect("spherical wrist");
        let general = PoseSolver::general(&robot).expect("general 7R");
        let mut rng = ChaCha8Rng::seed_from_u64(70 + a);
        for k in 0..poses {
            let t = random_pose(&robot, &mut rng, k);
            let (p, rot) = (t.translation.vector, t.rotation);
            let (w, g) = (wrist.at(p.x, p.z, &rot), general.at(p.x, p.z, &rot));
            let (bw, bg) = (
                beta_set(&w, robot.limits(), robot.failure_prone()),
                beta_set(&g, robot.limits(), robot.failure_prone()),
            );
            let sd = symmetric_difference(&bw, &bg);
            total += 1;
            if sd <= MEASURE_TOL && w.manifold_count() == g.manifold_count() {
                agree += 1;
            } else {
                println!(
                    "spherical arm {a} pose {k}: |B| {:.4} (wrist) vs {:.4} (general), symmetric difference {sd:.4}; manifolds {} vs {}",
                    bw.measure(),
                    bg.measure(),
                    w.manifold_count(),
                    g.manifold_count()
                );
            }
        }
    }
    println!("spherical arms: general route agrees with the wrist route at {agree}/{total} poses");
    (agree, total)
}

#[test]
fn general_route_matches_wrist_route_on_spherical_arms() {
    let (agree, total) = spherical_agreement(2, 3);
    assert_eq!(agree, total);
}

#[test]
#[ignore = "2 x 50 poses, release build"]
fn general_route_matches_wrist_route_on_spherical_arms_100() {
    let (agree, total) = spherical_agreement(2, 50);
    assert!(agree as f64 >= 0.98 * total as f64, "{agree}/{total}");
}

/// Whether the numerical oracle reaches `target` from one of `starts` starts.
fn reachable_by_ik(
    rows: &[DhJoint],
    target: &Isometry3<f64>,
    starts: usize,
    rng: &mut ChaCha8Rng,
) -> bool {
    (0..starts).any(|_| {
        let q0: Q = std::array::from_fn(|_| rng.gen_range(-PI..PI));
        solve_ik(rows, q0, target).is_some()
    })
}

#[test]
fn general_arm_estimate_has_s_f_within_s_0max() {
    let robot = arm7_general();
    let settings = ftw_workspace::EstimatorSettings {
        grid: 0.25,
        orientations: 4,
        orientation_seed: 0,
        grid_shift: [0.0, 0.0],
    };
    let e = ftw_workspace::estimate(&robot, &settings).expect("general route");
    println!("grid 0.25, N_o 4: S_F {:.4}, S_0max {:.4}", e.s_f, e.s_0max);
    assert!(e.s_0max > 0.0);
    assert!(e.s_f >= 0.0 && e.s_f <= e.s_0max);
}

/// `S_0max` of the estimator (grid 0.08, `N_o` 25) against Monte Carlo over
/// the cylinder `r <= R, |z| <= R` (density `r`) times SO(3): `S_0max =
/// 2 pi (R^2 / 2) (2 R) pi^2 P(reachable)`, reachability by the numerical
/// oracle (40 starts).
#[test]
#[ignore = "about a minute in release"]
fn general_arm_s_0max_matches_monte_carlo() {
    let robot = arm7_general().unrestricted();
    let settings = ftw_workspace::EstimatorSettings {
        grid: 0.08,
        orientations: 25,
        orientation_seed: 0,
        grid_shift: [0.0, 0.0],
    };
    let e = ftw_workspace::estimate(&robot, &settings).expect("general route");
    let reach = robot.reach();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let samples = 6000;
    let mut hits = 0usize;
    for _ in 0..samples {
        let r = reach * rng.gen_range(0.0f64..1.0).sqrt();
        let z = rng.gen_range(-reach..reach);
        let rot = ftw_workspace::pose::orientation_samples(rng.gen(), 0, 1)[0];
        let target = Isometry3::from_parts(Vector3::new(r, 0.0, z).into(), rot);
        if reachable_by_ik(robot.kinematics().joints(), &target, 40, &mut rng) {
            hits += 1;
        }
    }
    let p = hits as f64 / samples as f64;
    let volume = TAU * 0.5 * reach * reach * 2.0 * reach * PI * PI;
    let mc = volume * p;
    let se = volume * (p * (1.0 - p) / samples as f64).sqrt();
    println!(
        "S_0max: estimator {:.3} (grid 0.08, N_o 25), Monte Carlo {mc:.3} +- {se:.3} ({hits}/{samples}); relative difference {:.2}%",
        e.s_0max,
        100.0 * (e.s_0max - mc) / mc
    );
    assert!((e.s_0max - mc).abs() <= 0.05 * mc + 2.0 * se);
}
