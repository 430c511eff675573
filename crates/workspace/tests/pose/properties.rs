//! Invariants of the spatial-pose pre-images (proptest).

use crate::oracle::param::wrap;
use crate::oracle::pose::ray_pose_of;
use crate::robots::{arm7, arm7_general};
use ftw_workspace::Robot;
use ftw_workspace::{ArcSet, PoseSolver, TaskPreimage};
use proptest::prelude::*;
use std::f64::consts::PI;

/// How far (radians) `t` lies outside `set` (0 inside): the distance to the
/// nearest arc end, not [`crate::oracle::arcs::distance_outside`] (the margin
/// to the arc), so the two are kept apart.
fn outside(set: &ArcSet, t: f64) -> f64 {
    if set.contains(t) {
        return 0.0;
    }
    set.arcs()
        .iter()
        .map(|a| wrap(t - a.start()).abs().min(wrap(t - a.end()).abs()))
        .fold(f64::INFINITY, f64::min)
}

/// Every joint of `theta` lies in the refined projection of its own pose
/// (within 0.01 rad); checks the manifold count's parity on the wrist route.
fn check_projections(robot: &Robot, theta: &[f64]) -> Result<(), TestCaseError> {
    let solver = PoseSolver::new(robot).expect("a 7-joint arm");
    let (t, beta) = ray_pose_of(robot, theta);
    let pre = solver.at(t.translation.x, t.translation.z, &t.rotation);
    prop_assert!(pre.reachable());
    if !solver.is_general() {
        prop_assert_eq!(pre.manifold_count() % 2, 0);
    }
    for (i, &q) in theta.iter().enumerate() {
        let q = if i == 0 { q - beta } else { q };
        let d = outside(&pre.refined_projection(i), q);
        prop_assert!(d < 0.01, "joint {}: {} outside by {}", i + 1, q, d);
    }
    Ok(())
}

/// C1 at the pose reached from `u` (fractions of every limit arc): the base
/// angles of the configurations within limits come within 0.01 rad of that
/// `theta_1`, unless a joint is within 0.02 rad of a limit (the feasible
/// piece is an inner bound there, cut linearly between vertices).
fn check_c1(robot: &Robot, u: &[f64]) -> Result<(), TestCaseError> {
    let theta: Vec<f64> = robot
        .limits()
        .iter()
        .zip(u)
        .map(|(a, &x)| a.start() + x * a.width())
        .collect();
    let solver = PoseSolver::new(robot).expect("a 7-joint arm");
    let (t, beta) = ray_pose_of(robot, &theta);
    let pre = solver.at(t.translation.x, t.translation.z, &t.rotation);
    let d = outside(&pre.base_angles_within_limits(true), theta[0] - beta);
    let near_limit = theta
        .iter()
        .zip(robot.limits())
        .skip(1)
        .any(|(&q, a)| a.margin(q) < 0.02);
    prop_assert!(d < 0.01 || near_limit, "theta_1 outside by {}", d);
    Ok(())
}

proptest! {
    // A fixed seed: CI runs the same cases every time (vary it with
    // PROPTEST_RNG_SEED). Random seeds found the defect reproduced by
    // `t6_extreme_next_to_the_wrist_singularity_is_refined` below.
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_214),
        ..ProptestConfig::default()
    })]

    /// A configuration lies in every projection of its own pose (up to the
    /// inner-bound error of the graph between refined extremes; the
    /// projections with every extreme refined, as the decisions refine only
    /// those that can change a condition), and the
    /// manifolds come in pairs (one per wrist branch). Away from the wrist
    /// singularity `sin theta_6 = 0`, where the two branches meet (a
    /// measure-zero set of poses; near it `theta_6 = acos(c)` amplifies the
    /// error of the located extreme of `c`, see docs/validation.md section 6).
    #[test]
    fn configuration_lies_in_every_projection_of_its_pose(
        mut theta in proptest::collection::vec(-PI..PI, 7),
        t6 in 0.1..PI - 0.1,
        branch in proptest::bool::ANY,
    ) {
        theta[5] = if branch { t6 } else { -t6 };
        check_projections(&arm7(), &theta)?;
    }

    /// C1 holds at a pose reached from inside every limit: the base angles
    /// of the configurations within limits come close to that `theta_1`.
    #[test]
    fn pose_reached_inside_the_limits_satisfies_c1(
        u in proptest::collection::vec(0.0..1.0f64, 7)
    ) {
        check_c1(&arm7(), &u)?;
    }
}

proptest! {
    // The general 7R route (no spherical wrist), on fewer cases: a pose costs
    // about 100 6R solves. Fixed seed as above.
    #![proptest_config(ProptestConfig {
        cases: 24,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_215),
        ..ProptestConfig::default()
    })]

    /// A configuration lies in every projection of its own pose (every
    /// extreme refined).
    #[test]
    fn general_arm_configuration_lies_in_every_projection(
        theta in proptest::collection::vec(-PI..PI, 7),
    ) {
        check_projections(&arm7_general(), &theta)?;
    }

    /// C1 holds at a pose reached from inside every limit.
    #[test]
    fn general_arm_pose_reached_inside_the_limits_satisfies_c1(
        u in proptest::collection::vec(0.0..1.0f64, 7)
    ) {
        check_c1(&arm7_general(), &u)?;
    }
}

// Regressions: estimator defects the property tests found (ignored while not
// fixed).

/// Near the wrist singularity (sin theta_6 = 0.1) the extreme of theta_6 was
/// not refined: P_6 was short by 1.6e-2 rad (1.6e-3 in cos theta_6). The
/// piece of the positioning curve around it bends so far from its chord
/// that `on_chord` rejected both first points of the golden-section search,
/// which then converged away from the extreme; such points are now followed
/// along the curve from the piece's nearer end (`SpatialPreimage::tracked`).
#[test]
fn t6_extreme_next_to_the_wrist_singularity_is_refined() {
    let theta = [
        0.0,
        1.851589626307339,
        -0.4241396083434709,
        0.3866203347305464,
        0.0,
        -3.04135215113909,
        0.0,
    ];
    let robot = arm7();
    let solver = PoseSolver::new(&robot).expect("spherical wrist");
    let (t, _) = ray_pose_of(&robot, &theta);
    let pre = solver.at(t.translation.x, t.translation.z, &t.rotation);
    let d = outside(&pre.refined_projection(5), theta[5]);
    assert!(d < 0.01, "theta_6 = {} outside P_6 by {d}", theta[5]);
}
