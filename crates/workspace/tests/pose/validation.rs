//! Spatial-pose (6D) estimates against cases reduced to the validated T1
//! positioning arm (DESIGN.md section 8), and the estimator's invariants.
//!
//! The constructed arm is T1 followed by an orthogonal spherical wrist whose
//! joints never fail and are unrestricted (`F = {1, 2, 3, 4}`). Then a pose
//! `(p, R)` is in the 6D `W_F` exactly when its wrist centre `c = p - R t`
//! (`t` the tool offset) is in T1's `W_F`:
//!
//! - with no tool offset the cells see T1's own points, so on the same grid
//!   `S_0max = pi^2 S_0max(T1)` to rounding, and `S_F = pi^2 S_F(T1)` up to
//!   the one refinement of C1 that only the pose estimator makes (it can only
//!   add to `S_F`; measured: +0.07% at grid 0.08);
//! - with a tool offset, `p -> p - R t` preserves volume for every `R`, so the
//!   continuous sizes are again `pi^2` times T1's (15.70 and 96.3 m^3,
//!   DESIGN.md section 8); the estimate differs by the grid's discretisation
//!   error and the orientation sampling error.

use crate::robots::{arm7, t1};
use ftw_kinematics::{DhJoint, DhRobot, TaskKind};
use ftw_workspace::pose::POSE_ROWS_PER_TURN;
use ftw_workspace::spatial::SpatialSolver;
use ftw_workspace::{
    beta_set, estimate, workspace_map, Arc, EstimatorSettings, Robot, TaskPreimage,
};
use std::f64::consts::{PI, TAU};

/// T1 with an orthogonal spherical wrist and the tool offset `(l_7, d_7)`;
/// joints 1-4 keep T1's limits and are the failure-prone ones.
fn t1_with_wrist(l7: f64, d7: f64) -> Robot {
    let t1 = t1();
    let mut rows = t1.kinematics().joints().to_vec();
    rows.push(DhJoint {
        alpha: PI / 2.0,
        l: 0.0,
        d: 0.0,
    });
    rows.push(DhJoint {
        alpha: -PI / 2.0,
        l: 0.0,
        d: 0.0,
    });
    rows.push(DhJoint {
        alpha: 0.0,
        l: l7,
        d: d7,
    });
    let mut limits = t1.limits().to_vec();
    limits.extend([Arc::FULL; 3]);
    Robot::new(
        DhRobot::new(rows),
        TaskKind::SpatialPose,
        limits,
        vec![0, 1, 2, 3],
    )
    .expect("valid arm")
}

fn settings(grid: f64, orientations: usize, seed: u64) -> EstimatorSettings {
    EstimatorSettings {
        grid,
        orientations,
        orientation_seed: seed,
        grid_shift: [0.0, 0.0],
    }
}

/// T1's cell sums (DESIGN.md section 3) with its positioning solver at the
/// pose estimator's rows per turn.
fn t1_sums(grid: f64) -> (f64, f64) {
    let t1 = t1();
    let solver = SpatialSolver::new(&t1)
        .expect("T1 solver")
        .with_rows_per_turn(POSE_ROWS_PER_TURN);
    let reach = t1.reach();
    let g = grid * reach;
    let n_r = (1.0 / grid - 1e-9).ceil() as usize;
    let (mut sf, mut s0) = (0.0, 0.0);
    for i in 0..n_r {
        let r = (i as f64 + 0.5) * g;
        for j in 0..2 * n_r {
            let z = -reach + (j as f64 + 0.5) * g;
            let pre = solver.at(r, z);
            if pre.reachable() {
                s0 += r * g * g * TAU;
                sf += r * g * g * beta_set(&pre, t1.limits(), t1.failure_prone()).measure();
            }
        }
    }
    (sf, s0)
}

#[test]
fn t1_with_a_free_wrist_is_pi_squared_times_t1() {
    let arm = t1_with_wrist(0.0, 0.0);
    for grid in [0.08, 0.04] {
        let pose = estimate(&arm, &settings(grid, 3, 5)).expect("pose estimate");
        let (sf, s0) = t1_sums(grid);
        let (sf, s0) = (PI * PI * sf, PI * PI * s0);
        // The pose estimator also locates feasible stretches of C1 between two
        // infeasible vertices (crate::pose), which T1's sum does not: it can
        // only add base angles, and adds little.
        println!("grid {grid}: S_F {} vs pi^2 T1 {sf}", pose.s_f);
        assert!(
            pose.s_f >= sf * (1.0 - 1e-9) && pose.s_f <= sf * 1.002,
            "grid {grid}: {} vs {sf}",
            pose.s_f
        );
        assert!(
            (pose.s_0max - s0).abs() <= 1e-9 * s0,
            "grid {grid}: {} vs {s0}",
            pose.s_0max
        );
        assert_eq!(pose.units, "m^3 rad^3");
        assert_eq!(pose.task_points, pose.cells * 3);
    }
}

#[test]
fn t1_with_a_tool_offset_converges_to_pi_squared_times_t1() {
    // Continuous values: pi^2 15.70 = 154.95 and pi^2 96.3 = 950.4. At grid
    // 0.05 with 40 orientations T1 itself is within 3% (docs/validation.md),
    // and the orientation sampling adds a few percent (the spread table).
    let arm = t1_with_wrist(0.1, 0.3);
    let e = estimate(&arm, &settings(0.05, 40, 0)).expect("estimate");
    let (sf, s0) = (PI * PI * 15.70, PI * PI * 96.3);
    println!(
        "S_F {} (pi^2 15.70 = {sf}), S_0max {} (pi^2 96.3 = {s0})",
        e.s_f, e.s_0max
    );
    assert!((e.s_f - sf).abs() <= 0.08 * sf, "S_F {} vs {sf}", e.s_f);
    assert!(
        (e.s_0max - s0).abs() <= 0.03 * s0,
        "S_0max {} vs {s0}",
        e.s_0max
    );
}

#[test]
fn pose_estimate_is_bit_identical_on_one_and_two_threads() {
    let arm = t1_with_wrist(0.1, 0.3);
    let s = settings(0.1, 8, 3);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| workspace_map(&arm, &s).expect("estimate"))
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.estimate.s_f.to_bits(), b.estimate.s_f.to_bits());
    assert_eq!(a.estimate.s_0max.to_bits(), b.estimate.s_0max.to_bits());
    assert_eq!(a.points, b.points);
}

/// Mean and sample standard deviation.
fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, var.sqrt())
}

#[test]
#[ignore = "minutes in release: the spread table of docs/validation.md"]
fn arm7_orientation_sampling_spread() {
    let arm = arm7();
    println!("| grid | N_o | seeds | S_F mean | S_F sd | S_F sd / mean | S_0max mean | S_0max sd | S_0max sd / mean | ratio mean | ratio sd |");
    println!("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    // FTW_SPREAD_CASES="grid:N_o,..." picks other cases.
    let cases: Vec<(f64, usize)> = std::env::var("FTW_SPREAD_CASES")
        .unwrap_or_else(|_| "0.08:25,0.08:50,0.08:100,0.08:200".to_string())
        .split(',')
        .map(|c| {
            let (g, n) = c.split_once(':').expect("grid:N_o");
            (g.parse().expect("grid"), n.parse().expect("N_o"))
        })
        .collect();
    for (grid, n_o) in cases {
        let (mut sf, mut s0, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
        for seed in 0..10 {
            let e = estimate(&arm, &settings(grid, n_o, seed)).expect("estimate");
            sf.push(e.s_f);
            s0.push(e.s_0max);
            ratio.push(e.ratio);
        }
        let ((mf, sdf), (m0, sd0), (mr, sdr)) = (mean_sd(&sf), mean_sd(&s0), mean_sd(&ratio));
        println!(
            "| {grid} | {n_o} | 10 | {mf:.3} | {sdf:.3} | {:.2}% | {m0:.2} | {sd0:.2} | {:.2}% | {:.3}% | {:.3}% |",
            100.0 * sdf / mf,
            100.0 * sd0 / m0,
            100.0 * mr,
            100.0 * sdr
        );
    }
}
