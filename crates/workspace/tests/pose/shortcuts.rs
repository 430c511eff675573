//! The shortcuts change no answer. On the general route: the joint-origin
//! reach bound, the coarse-to-fine reachability probe, and the early proofs
//! that C2 fails (held-joint probes, empty rows inside the swept joint's
//! limit). On the spherical-wrist route: its positioning arm's
//! coarse-to-fine reachability, empty swept rows and held-joint probes. Each
//! gives the same reachability and the same `B` as the full pre-image graph.

use super::arms::random_spherical_arm;
use crate::oracle::pose::ray_pose_of;
use crate::robots::{arm7, arm7_general};
use ftw_workspace::{beta_set, Arc, ArcSet, PosePreimage, PoseSolver, TaskPreimage};
use nalgebra::UnitQuaternion;

/// A pre-image with every shortcut of [`TaskPreimage::misses_a_limit`] off:
/// C2 is decided on the full projections.
struct Full<'a>(&'a PosePreimage<'a>);

impl TaskPreimage for Full<'_> {
    fn reachable(&self) -> bool {
        self.0.reachable()
    }
    fn projection(&self, joint: usize) -> ArcSet {
        self.0.projection(joint)
    }
    fn base_angles_within_limits(&self, need_range: bool) -> ArcSet {
        self.0.base_angles_within_limits(need_range)
    }
}

/// A deterministic low-discrepancy value in `[0, 1)` (golden-ratio sequence).
fn seq(k: usize, salt: f64) -> f64 {
    (k as f64 * 0.618_033_988_749_895 + salt).fract()
}

/// The pose `f(theta)` rotated about the base axis into the ray frame:
/// `(r, z, orientation)`.
fn ray_pose(robot: &ftw_workspace::Robot, theta: &[f64]) -> (f64, f64, UnitQuaternion<f64>) {
    let (t, _) = ray_pose_of(robot, theta);
    (t.translation.x, t.translation.z, t.rotation)
}

/// Poses in the ray frame: half of them from configurations inside every
/// limit (reachable, often failure tolerant), half spread over the half-plane
/// and SO(3) (often unreachable, often failing C2).
fn poses(robot: &ftw_workspace::Robot, count: usize) -> Vec<(f64, f64, UnitQuaternion<f64>)> {
    let reach = robot.reach();
    (0..count)
        .map(|k| {
            if k % 2 == 0 {
                let theta: Vec<f64> = robot
                    .limits()
                    .iter()
                    .enumerate()
                    .map(|(i, a)| a.start() + a.width() * seq(k, 0.1 + 0.13 * i as f64))
                    .collect();
                ray_pose(robot, &theta)
            } else {
                let r = reach * seq(k, 0.3);
                let z = reach * (2.0 * seq(k, 0.7) - 1.0);
                let rot = UnitQuaternion::from_euler_angles(
                    std::f64::consts::TAU * seq(k, 0.2),
                    std::f64::consts::PI * (seq(k, 0.5) - 0.5),
                    std::f64::consts::TAU * seq(k, 0.9),
                );
                (r, z, rot)
            }
        })
        .collect()
}

#[test]
fn shortcuts_give_the_full_answers_on_a_general_arm() {
    let robot = arm7_general();
    let solver = PoseSolver::new(&robot).expect("general route");
    assert!(solver.is_general());
    let (mut reachable, mut rejected, mut tolerant) = (0, 0, 0);
    for (r, z, rot) in poses(&robot, 400) {
        let pre = solver.at(r, z, &rot);
        let reach = pre.reachable();
        // Reachable exactly when the full graph has a manifold.
        assert_eq!(reach, pre.manifold_count() > 0, "pose r {r} z {z}");
        if !reach {
            continue;
        }
        reachable += 1;
        let fast = beta_set(&pre, robot.limits(), robot.failure_prone());
        let early = pre.misses_a_limit(robot.limits(), robot.failure_prone());
        let full = beta_set(&Full(&pre), robot.limits(), robot.failure_prone());
        assert_eq!(fast, full, "pose r {r} z {z}: B differs");
        if early {
            rejected += 1;
            assert!(full.is_empty());
            let c2 = robot
                .failure_prone()
                .iter()
                .filter(|&&i| i != 0)
                .all(|&i| pre.projection(i).contains_arc(robot.limits()[i]));
            assert!(
                !c2,
                "pose r {r} z {z}: an early C2 failure the projections do not show"
            );
        }
        tolerant += usize::from(!full.is_empty());
    }
    eprintln!(
        "400 poses: {reachable} reachable, {rejected} rejected early, {tolerant} failure tolerant"
    );
    // The test exercises both outcomes.
    assert!(reachable >= 200, "{reachable} reachable");
    assert!(rejected >= 50, "{rejected} rejected early");
    assert!(tolerant >= 5, "{tolerant} failure tolerant");
}

/// The wrist route's early decisions (its positioning arm's coarse-to-fine
/// reachability, empty swept rows inside the limit, held-joint probes)
/// against the full graph, each on a fresh pre-image so that the early path
/// runs before any graph: (reachable, rejected early, failure tolerant).
fn wrist_shortcuts(robot: &ftw_workspace::Robot, count: usize) -> (usize, usize, usize) {
    let solver = PoseSolver::new(robot).expect("spherical wrist");
    assert!(!solver.is_general());
    let (limits, prone) = (robot.limits(), robot.failure_prone());
    let (mut reachable, mut rejected, mut tolerant) = (0, 0, 0);
    for (r, z, rot) in poses(robot, count) {
        let early = solver.at(r, z, &rot);
        let graph = solver.at(r, z, &rot);
        let reach = early.reachable();
        assert_eq!(reach, graph.manifold_count() > 0, "pose r {r} z {z}");
        if !reach {
            continue;
        }
        reachable += 1;
        let missed = early.misses_a_limit(limits, prone);
        let fast = beta_set(&early, limits, prone);
        let full = beta_set(&Full(&graph), limits, prone);
        assert_eq!(fast, full, "pose r {r} z {z}: B differs");
        if missed {
            rejected += 1;
            let c2 = prone
                .iter()
                .filter(|&&i| i != 0)
                .all(|&i| graph.projection(i).contains_arc(limits[i]));
            assert!(
                !c2,
                "pose r {r} z {z}: an early C2 failure the projections do not show"
            );
        }
        tolerant += usize::from(!full.is_empty());
    }
    (reachable, rejected, tolerant)
}

#[test]
fn early_decisions_give_the_full_answers_on_spherical_wrist_arms() {
    let (reachable, rejected, tolerant) = wrist_shortcuts(&arm7(), 400);
    eprintln!("arm7, 400 poses: {reachable} reachable, {rejected} rejected early, {tolerant} failure tolerant");
    assert!(reachable >= 200, "{reachable} reachable");
    assert!(rejected >= 50, "{rejected} rejected early");
    assert!(tolerant >= 5, "{tolerant} failure tolerant");
    for seed in 0..3 {
        let robot = random_spherical_arm(40 + seed);
        let (reachable, rejected, _) = wrist_shortcuts(&robot, 200);
        eprintln!("random spherical arm {seed}, 200 poses: {reachable} reachable, {rejected} rejected early");
        assert!(reachable >= 50, "arm {seed}: {reachable} reachable");
    }
}

#[test]
fn reach_bound_keeps_every_pose_of_the_arm() {
    // Configurations anywhere on the torus (no limits): every pose they reach
    // is reachable, so the joint-origin bound never rules it out.
    let robot = arm7_general();
    let solver = PoseSolver::new(&robot).expect("general route");
    let full = Arc::FULL;
    for k in 0..300 {
        let theta: Vec<f64> = (0..7)
            .map(|i| full.width() * seq(k, 0.05 + 0.11 * i as f64))
            .collect();
        let (r, z, rot) = ray_pose(&robot, &theta);
        let pre = solver.at(r, z, &rot);
        assert!(pre.reachable(), "configuration {theta:?} not reachable");
    }
}

// Regressions: estimator defects found by probes.

/// The pose `(r, z, orientation)` (ray frame) of arm7-general where the
/// graph's `P_5` covers an angle no configuration reaches.
fn defect_pose() -> (f64, f64, UnitQuaternion<f64>) {
    let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        0.28613218882015984,
        0.8712819391088359,
        -0.33966396372323765,
        0.20886489616867243,
    ));
    (0.9386428463813259, -0.5631857078287954, rot)
}

/// The pose of [`graph_does_not_cover_an_angle_no_configuration_reaches`]:
/// its C2 failure at joint 5 is proved by an interior held-joint probe, so
/// `B` is empty as the oracle says, and since the 6R rows no longer lose a
/// solution (2026-12-22), the graph alone says so too.
#[test]
fn interior_probes_decide_c2_where_the_graph_covers_an_unreached_angle() {
    let robot = arm7_general();
    let solver = PoseSolver::new(&robot).expect("general route");
    let (r, z, rot) = defect_pose();
    let (limits, prone) = (robot.limits(), robot.failure_prone());
    let pre = solver.at(r, z, &rot);
    assert!(pre.reachable());
    assert!(
        pre.misses_a_limit(limits, prone),
        "no probe proves the C2 failure"
    );
    assert!(beta_set(&pre, limits, prone).is_empty());
    // Before the rows' fix the graph alone had C2 hold there (measured
    // 2026-12-17: B = [3.572, 4.541] rad); the probe corrected the decision.
    let graph = solver.at(r, z, &rot);
    let full = beta_set(&Full(&graph), limits, prone);
    assert!(full.is_empty(), "B on the graph alone: {full:?}");
}

/// Regression (the general-route defect of docs/validation.md, "Known limits
/// (6D)", fixed 2026-12-22): the graph's projection onto joint 5 covered
/// `theta_5 = 5.2763` rad, which no configuration of this pose reaches (the
/// oracle, 400-start IK and continuation, finds one manifold with no
/// configuration there; the 6R chain with joint 5 held at that angle has no
/// solution), and the estimator found two manifolds. The cause: at the
/// bisection row `q = 8.905952` two of the four solutions share joint 4 to
/// 4e-5 rad, the joint the row's 6R formulation eliminates, and the back
/// substitution of that near-double root found only one of them. The row
/// lost a solution, and the linking, left with counts 4, 3, 2, joined the
/// wrong roots across 5e-4 rad of the swept joint (a piece moving 1.7 rad).
/// `SixRChain::solve` now also solves by a second formulation wherever two
/// roots lead to one solution (`ftw-kinematics`,
/// `two_solutions_sharing_the_eliminated_angle_are_both_found`).
#[test]
fn graph_does_not_cover_an_angle_no_configuration_reaches() {
    let robot = arm7_general();
    let solver = PoseSolver::new(&robot).expect("general route");
    let (r, z, rot) = defect_pose();
    let pre = solver.at(r, z, &rot);
    assert!(pre.reachable());
    assert!(
        !pre.projection(4).contains(5.2763),
        "P_5 covers 5.2763 rad; {} manifolds",
        pre.manifold_count()
    );
    assert_eq!(pre.manifold_count(), 1, "the oracle's one manifold");
}
