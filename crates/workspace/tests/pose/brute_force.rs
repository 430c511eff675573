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
//! `cargo test --release -p ftw-workspace --test workspace pose::brute_force:: -- --ignored --nocapture`.

use super::arms::random_spherical_arm;
use crate::oracle::pose::{error_and_jacobian, forward, null_vector, random_pose, Agreement, N, Q};
use ftw_workspace::PoseSolver;
use nalgebra::SMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

/// Runs `poses` poses on each of `arms` arms; returns (agreements, total) and
/// prints each disagreement.
fn run(arms: u64, poses: usize) -> (usize, usize, [usize; 4]) {
    let mut tally = Agreement::default();
    for a in 0..arms {
        let robot = random_spherical_arm(100 + a);
        let solver = PoseSolver::new(&robot).expect("spherical wrist");
        let mut rng = ChaCha8Rng::seed_from_u64(7 + a);
        for k in 0..poses {
            let target = random_pose(&robot, &mut rng, k);
            if let Some(report) = tally.add(&robot, &solver, &target, 1000 * a + k as u64) {
                println!("arm {a} pose {k}: {report}");
            }
        }
    }
    tally.print();
    (tally.agree, tally.total, tally.by_kind)
}

#[test]
fn oracle_kinematics_match_dh_robot() {
    let robot = random_spherical_arm(1);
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

/// Found as the one miss of the 3 x 110 run (arm 1, pose 33): `P_6` was
/// 0.131 rad short. Between two rows of the positioning graph that
/// bisection brought 1/8 of a row step apart (swept angles 0.5727 and
/// 0.5890), the curve is an S: it runs on to a fold of the swept joint near
/// 0.5884, back to another near 0.5860 and on through the second row. The
/// S's middle strand is born and dies between the rows, so the double-fold
/// check's middle row (0.5808) has as many roots as the rows, and the graph
/// linked the rows directly; the minimum of `cos t6` on the S (`t6` 3.1389,
/// next to the wrist singularity) was out of the refinement's reach. The
/// middle row now also has to pass near the chord of a fast-moving piece.
#[test]
fn t6_extreme_on_an_s_bend_between_two_rows_is_found() {
    use crate::oracle::arcs::symmetric_difference;
    use crate::oracle::pose::{oracle, projection, random_pose, MEASURE_TOL};
    // Arm 1, pose 33 of [`run`].
    let robot = random_spherical_arm(101);
    let solver = PoseSolver::new(&robot).expect("spherical wrist");
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let target = (0..=33)
        .map(|k| random_pose(&robot, &mut rng, k))
        .last()
        .expect("34 poses");
    let p = target.translation.vector;
    let pre = solver.at(p.x, p.z, &target.rotation);
    let (curves, closed) = oracle(robot.kinematics().joints(), &target, 300, 0.002, 1034);
    assert!(closed && curves.len() == 4 && pre.manifold_count() == 4);
    let (e, b) = (pre.refined_projection(5), projection(&curves, 5));
    let sd = symmetric_difference(&e, &b);
    assert!(
        sd < MEASURE_TOL,
        "P_6 {:?}, oracle {:?}: {sd:.4} rad",
        e.arcs(),
        b.arcs()
    );
}

/// A pose of `examples/arm7.toml` at the default settings (cell 423,
/// orientation 22 of 200) that the estimator once held failure tolerant for
/// every rotation about joint 1: the positioning graph bridged an S-bend
/// between two rows, and the bridge covered joint 4's limit. The oracle's
/// projections of joints 1 and 4 miss their limits; the estimator, with the
/// middle row checked against the chord, agrees. arm7's S_F moved from
/// 39.89588 to 39.89133 (-1.1e-4) with the fix, most of it from this pose.
#[test]
fn arm7_pose_across_an_s_bend_is_not_failure_tolerant() {
    use crate::oracle::arcs::symmetric_difference;
    use crate::oracle::pose::{oracle, projection};
    use ftw_workspace::beta_set;
    use ftw_workspace::pose::orientation_samples;
    use nalgebra::{Isometry3, Translation3};
    let robot = crate::robots::arm7();
    let g = 0.04 * robot.reach();
    let (r, z) = (8.5 * g, -robot.reach() + 23.5 * g);
    let rotation = orientation_samples(0, 423, 200)[22];
    let solver = PoseSolver::new(&robot).expect("spherical wrist");
    let pre = solver.at(r, z, &rotation);
    let b = beta_set(&pre, robot.limits(), robot.failure_prone());
    let target = Isometry3::from_parts(Translation3::new(r, 0.0, z), rotation);
    let (curves, closed) = oracle(robot.kinematics().joints(), &target, 300, 0.002, 423);
    assert!(closed);
    for i in [0, 3] {
        let truth = projection(&curves, i);
        let limit = robot.limits()[i];
        assert!(
            !truth.contains_arc(limit),
            "oracle P_{} = {:?} covers {limit:?}",
            i + 1,
            truth.arcs()
        );
        let p = pre.refined_projection(i);
        println!(
            "P_{}: estimator {:?}, oracle {:?}, difference {:.2e}",
            i + 1,
            p.arcs(),
            truth.arcs(),
            symmetric_difference(&p, &truth)
        );
    }
    assert!(b.is_empty(), "B = {:?}", b.arcs());
}
