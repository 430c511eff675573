//! The spatial-pose (6D) pre-images against a brute-force oracle that knows
//! nothing of the wrist decomposition: many-start numerical inverse kinematics
//! on the full 7-joint pose map, then continuation along the one-dimensional
//! null space of the 6x7 Jacobian until each self-motion manifold closes.
//!
//! For every (arm, pose) pair the estimator and the oracle are compared on
//! the manifold count, every joint's projection `P_i` (symmetric difference),
//! condition C2 joint by joint (`A_i subset of P_i`) and condition C1 at the
//! pose itself (some configuration inside every limit). The suite runs 3 arms
//! x 20 poses; the 3 x 110 run of docs/validation.md is
//! `cargo test --release -p ftw-workspace --test pose_brute_force -- --ignored --nocapture`.

mod common;
mod pose_oracle;

use ftw_kinematics::{DhJoint, DhRobot, TaskKind};
use ftw_workspace::{Arc, PoseSolver, Robot};
use nalgebra::SMatrix;
use pose_oracle::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{PI, TAU};

/// A random 7R arm with an orthogonal spherical wrist: joints 1-4 with
/// `|alpha|` in `[20, 90]` degrees, `l` in `[0.1, 1]`, `d` in `[-0.5, 0.5]`;
/// wrist offset `d_5` in `[-0.5, 0.5]`; `alpha_5, alpha_6 = +-90`; a tool
/// offset. Limits: random arcs of width 120-330 degrees, joint 6 kept off 0
/// on one side (a wrist locked at `sin t6 = 0` reaches no general pose).
fn random_arm(seed: u64) -> Robot {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rows = Vec::new();
    for _ in 0..4 {
        let sign = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        rows.push(DhJoint {
            alpha: sign * rng.gen_range(20f64..90.0).to_radians(),
            l: rng.gen_range(0.1..1.0),
            d: rng.gen_range(-0.5..0.5),
        });
    }
    let s5 = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
    let s6 = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
    rows.push(DhJoint {
        alpha: s5 * PI / 2.0,
        l: 0.0,
        d: rng.gen_range(-0.5..0.5),
    });
    rows.push(DhJoint {
        alpha: s6 * PI / 2.0,
        l: 0.0,
        d: 0.0,
    });
    rows.push(DhJoint {
        alpha: rng.gen_range(-PI / 2.0..PI / 2.0),
        l: rng.gen_range(0.0..0.2),
        d: rng.gen_range(0.0..0.3),
    });
    let limits = (0..N)
        .map(|i| {
            if i == 5 {
                let lo = rng.gen_range(5f64..40.0).to_radians();
                let hi = rng.gen_range(100f64..175.0).to_radians();
                Arc::new(lo, hi)
            } else {
                let w = rng.gen_range(120f64..330.0).to_radians();
                let c = rng.gen_range(-PI..PI);
                Arc::new(c - 0.5 * w, c + 0.5 * w)
            }
        })
        .collect();
    Robot::new(
        DhRobot::new(rows),
        TaskKind::SpatialPose,
        limits,
        Robot::all_joints(N),
    )
    .expect("valid arm")
}

/// Runs `poses` poses on each of `arms` arms; returns (agreements, total) and
/// prints each disagreement.
fn run(arms: u64, poses: usize) -> (usize, usize, [usize; 4]) {
    let (mut agree, mut total) = (0, 0);
    let mut by_kind = [0usize; 4];
    for a in 0..arms {
        let robot = random_arm(100 + a);
        let solver = PoseSolver::new(&robot).expect("spherical wrist");
        let mut rng = ChaCha8Rng::seed_from_u64(7 + a);
        for k in 0..poses {
            let target = random_pose(&robot, &mut rng, k);
            let seed = 1000 * a + k as u64;
            let (mut o, mut report) = compare(&robot, &solver, &target, 30, STEP, seed);
            if !o.all() {
                // Settle with ten times the starts and a fifth of the step:
                // more starts only add curves, a finer step only finds the
                // narrow windows (of C1, of a projection's end) the quick
                // pass stepped over.
                (o, report) = compare(&robot, &solver, &target, 300, STEP / 5.0, seed + 1);
            }
            total += 1;
            for (n, ok) in [o.count, o.projections, o.c2, o.c1].into_iter().enumerate() {
                by_kind[n] += usize::from(ok);
            }
            if o.all() {
                agree += 1;
            } else {
                println!("arm {a} pose {k}: {report}");
            }
        }
    }
    println!(
        "agreement {agree}/{total}; count {}, projections {}, C2 {}, C1 {}",
        by_kind[0], by_kind[1], by_kind[2], by_kind[3]
    );
    (agree, total, by_kind)
}

#[test]
fn oracle_kinematics_match_dh_robot() {
    let robot = random_arm(1);
    let q: Q = std::array::from_fn(|i| 0.3 * i as f64 - 1.0);
    let a = forward(robot.kinematics().joints(), &q);
    let b = robot.kinematics().forward(&q);
    assert!((a.to_homogeneous() - b.to_homogeneous()).norm() < 1e-12);
    // The null vector is in the Jacobian's kernel.
    let (_, j) = error_and_jacobian(robot.kinematics().joints(), &q, &a);
    let n = null_vector(&j);
    let v = j * SMatrix::<f64, N, 1>::from_column_slice(&n);
    assert!(v.norm() < 1e-10 * (1.0 + n.iter().map(|x| x.abs()).sum::<f64>()));
    let _ = TAU;
}

#[test]
fn pose_preimages_match_brute_force() {
    let (agree, total, _) = run(3, 20);
    assert!(agree as f64 >= 0.99 * total as f64, "{agree}/{total}");
}

#[test]
#[ignore = "3 x 110 poses, about 15 s in release; docs/validation.md"]
fn pose_preimages_match_brute_force_330() {
    let (agree, total, _) = run(3, 110);
    assert!(total >= 300);
    assert!(agree as f64 >= 0.99 * total as f64, "{agree}/{total}");
}
