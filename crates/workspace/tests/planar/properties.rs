//! Invariants of the planar estimator (DESIGN.md sections 2 and 3), checked on
//! random planar robots: 3 to 5 links, limits that may be empty-width, full or
//! anything between, and random failure-prone sets.

use super::sampled_outer_joint;
use crate::oracle::arcs::distance_outside;
use crate::oracle::param::wrap;
use crate::oracle::planar::ray_frame;
use ftw_kinematics::{DhRobot, TaskKind};
use ftw_workspace::planar::OUTER_SAMPLES_PER_TURN;
use ftw_workspace::{
    beta_set, estimate, Arc, ArcSet, EstimatorSettings, PlanarSolver, Robot, TaskPreimage,
};
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, TestRunner};
use std::cell::Cell;
use std::f64::consts::{PI, TAU};

/// `cases` cases; failures are kept next to this file
/// (`properties.proptest-regressions`) and replayed first.
fn config(cases: u32) -> Config {
    Config {
        cases,
        source_file: Some(file!()),
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..Config::default()
    }
}

/// Slack of a membership at a singular configuration: an end of `P_i` or `T`
/// that a configuration just attains is a root of `1 - |cos|`, known to about
/// `sqrt(rounding)`.
const PROJECTION_TOL: f64 = 1e-7;
/// The same for the bisection-located ends of `T`.
const BASE_ANGLE_TOL: f64 = 1e-6;

/// A limit arc: the full circle, a single angle, or a random arc.
fn limit() -> impl Strategy<Value = Arc> {
    prop_oneof![
        1 => Just(Arc::FULL),
        1 => (-PI..PI).prop_map(Arc::point),
        4 => (-PI..PI, 0.0..TAU).prop_map(|(s, w)| Arc::from_start_width(s, w)),
    ]
}

/// The planar task kinds with their joint counts: 3 to 5 links, DOR 1 to 3.
fn task_and_joints() -> impl Strategy<Value = (TaskKind, usize)> {
    prop_oneof![
        Just((TaskKind::PlanarPosition, 3)),
        Just((TaskKind::PlanarPosition, 4)),
        Just((TaskKind::PlanarPosition, 5)),
        Just((TaskKind::PlanarPose, 4)),
        Just((TaskKind::PlanarPose, 5)),
    ]
}

/// A random planar robot: lengths in `[0.05, 1]`, random limits, a random
/// (possibly empty) failure-prone set.
fn planar_robot() -> impl Strategy<Value = Robot> {
    task_and_joints().prop_flat_map(|(task, n)| {
        (
            prop::collection::vec(0.05..1.0f64, n),
            prop::collection::vec(limit(), n),
            prop::collection::vec(any::<bool>(), n),
        )
            .prop_map(move |(lengths, limits, prone)| {
                let failure_prone = (0..n).filter(|&i| prone[i]).collect();
                Robot::new(DhRobot::planar(&lengths), task, limits, failure_prone)
                    .expect("valid robot")
            })
    })
}

/// A random robot and a configuration whose joints `2..n` lie inside their
/// limits (joint 1 anywhere): `u[i]` in `[0, 1]` places joint `i` in its arc.
fn robot_and_configuration() -> impl Strategy<Value = (Robot, Vec<f64>)> {
    planar_robot()
        .prop_flat_map(|robot| {
            let n = robot.dof();
            (
                Just(robot),
                -TAU..TAU,
                prop::collection::vec(0.0..=1.0f64, n),
            )
        })
        .prop_map(|(robot, theta1, u)| {
            let mut theta: Vec<f64> = robot
                .limits()
                .iter()
                .zip(&u)
                .map(|(a, &t)| a.start() + a.width() * t)
                .collect();
            theta[0] = theta1;
            (robot, theta)
        })
}

/// The C1 part of `B` alone: `A_1 - T` (DESIGN.md section 3), or the full
/// circle when `A_1` is full and `T` is not empty.
fn c1_set(pre: &impl TaskPreimage, a1: Arc) -> ArcSet {
    let t = pre.base_angles_within_limits(true);
    if t.is_empty() {
        ArcSet::empty()
    } else if a1.is_full() {
        ArcSet::full()
    } else {
        t.subtracted_from(a1)
    }
}

/// True when two arc sets hold the same angles: equal measure and equal
/// membership at probes away from every end.
fn same_set(a: &ArcSet, b: &ArcSet) -> Result<(), String> {
    if (a.measure() - b.measure()).abs() > 1e-9 {
        return Err(format!("measures {} and {}", a.measure(), b.measure()));
    }
    let ends: Vec<Arc> = a.arcs().into_iter().chain(b.arcs()).collect();
    for k in 0..720 {
        let t = (k as f64 + 0.31) * TAU / 720.0;
        if ends
            .iter()
            .any(|e| !e.is_full() && e.margin(t).abs() < 1e-9)
        {
            continue;
        }
        if a.contains(t) != b.contains(t) {
            return Err(format!("differ at {t}: {:?} vs {:?}", a.arcs(), b.arcs()));
        }
    }
    Ok(())
}

/// Cheap settings for whole-robot estimates: 10 cells, 5 orientations.
fn coarse(task: TaskKind) -> EstimatorSettings {
    EstimatorSettings {
        grid: 0.1,
        orientations: 5,
        ..EstimatorSettings::for_task(task)
    }
}

/// The joint whose samples the solver takes on a grid for DOR 2 (the narrowest
/// of joints `2..n`, the lower index on a tie), with its sample angles
/// (`OUTER_SAMPLES_PER_TURN` per turn, ends included). `None` for DOR 1.
fn outer_joint_samples(robot: &Robot) -> Option<(usize, Vec<f64>)> {
    if robot.degree_of_redundancy() != 2 {
        return None;
    }
    let limits = robot.limits();
    let j = sampled_outer_joint(robot);
    let a = limits[j];
    if a.width() == 0.0 {
        return Some((j, vec![a.start()]));
    }
    let steps = ((a.width() / TAU * OUTER_SAMPLES_PER_TURN as f64).ceil() as usize).max(1);
    Some((
        j,
        (0..=steps)
            .map(|k| a.start() + a.width() * k as f64 / steps as f64)
            .collect(),
    ))
}

proptest! {
    #![proptest_config(config(48))]

    #[test]
    fn s_f_never_exceeds_s_0max(robot in planar_robot()) {
        let e = estimate(&robot, &coarse(robot.task())).expect("planar estimate");
        // S_0max may be 0: a long last link with few orientation samples.
        prop_assert!(e.s_f >= 0.0 && e.s_0max >= 0.0, "{e:?}");
        prop_assert!(e.s_f <= e.s_0max * (1.0 + 1e-12), "S_F {} > S_0max {}", e.s_f, e.s_0max);
        prop_assert!((0.0..=1.0).contains(&e.ratio));
    }

    #[test]
    fn s_0max_ignores_limits_and_failures(robot in planar_robot()) {
        prop_assume!(robot.degree_of_redundancy() <= 2);
        let settings = coarse(robot.task());
        let limited = estimate(&robot, &settings).expect("planar estimate");
        let free = estimate(&robot.unrestricted(), &settings).expect("planar estimate");
        prop_assert_eq!(limited.s_0max.to_bits(), free.s_0max.to_bits());
    }
}

proptest! {
    #![proptest_config(config(4000))]

    /// The closed-form projections are complete: every configuration's joint
    /// values lie in the projections of its own task point. Joint 1 is seen in
    /// the ray frame, i.e. shifted by the point's angle `beta`.
    #[test]
    fn projections_contain_the_joint_values_of_configurations(
        robot in planar_robot(),
        theta in prop::collection::vec(-TAU..TAU, 5),
    ) {
        let theta = &theta[..robot.dof()];
        let (r, phi, beta) = ray_frame(&robot, theta);
        let solver = PlanarSolver::new(&robot);
        let pre = solver.at(r, phi);
        prop_assert!(pre.reachable(), "f(theta) unreachable at r = {r}");
        for i in 0..robot.dof() {
            let q = if i == 0 { theta[0] - beta } else { theta[i] };
            let p = pre.projection(i);
            let d = distance_outside(&p, q);
            prop_assert!(d <= PROJECTION_TOL, "joint {i}: {q} is {d:e} outside P_{i} = {:?} (r {r}, phi {phi})", p.arcs());
        }
    }
}

proptest! {
    #![proptest_config(config(1500))]

    /// C1 is complete on the exactly swept part of the pre-image: a
    /// configuration with joints `2..n` inside their limits has its ray-frame
    /// base angle in `T`. For DOR 2 the narrowest joint is sampled on a grid
    /// (planar.rs), so it is put on one of its samples here. More zero-width
    /// limits among joints `2..n` than the DOR leave a solved joint pinned, so
    /// C1 holds on a null set of task points only (no volume), and the solve
    /// never lands exactly on the pinned angle: such robots are skipped.
    #[test]
    fn base_angles_contain_theta1_of_configurations_inside_limits(
        (robot, mut theta) in robot_and_configuration(),
        pick in 0usize..1000,
    ) {
        let dor = robot.degree_of_redundancy();
        prop_assume!(dor <= 2);
        prop_assume!(robot.limits()[1..].iter().filter(|a| a.width() == 0.0).count() <= dor);
        if let Some((j, samples)) = outer_joint_samples(&robot) {
            theta[j] = samples[pick % samples.len()];
        }
        let (r, phi, beta) = ray_frame(&robot, &theta);
        let solver = PlanarSolver::new(&robot);
        let pre = solver.at(r, phi);
        let t = pre.base_angles_within_limits(true);
        let d = distance_outside(&t, theta[0] - beta);
        prop_assert!(
            d <= BASE_ANGLE_TOL,
            "theta_1 - beta = {} is {d:e} outside T = {:?} (r {r}, phi {phi}, theta {theta:?})",
            wrap(theta[0] - beta),
            t.arcs()
        );
        prop_assert!(!pre.base_angles_within_limits(false).is_empty());
    }
}

proptest! {
    #![proptest_config(config(400))]

    /// Rotating a point about joint 1 by `delta` is the same as rotating the
    /// limit of joint 1 by `-delta` (DESIGN.md section 3): so shifting `A_1` by
    /// `delta` shifts `B` by `delta`, for every point of the ray.
    #[test]
    fn shifting_joint1_limits_shifts_beta_set(
        robot in planar_robot(),
        delta in -PI..PI,
        x in 0.0..1.0f64,
        phi in -PI..PI,
    ) {
        prop_assume!(robot.degree_of_redundancy() <= 2);
        let mut limits = robot.limits().to_vec();
        let a1 = limits[0];
        limits[0] = Arc::from_start_width(a1.start() + delta, a1.width());
        let shifted = Robot::new(robot.kinematics().clone(), robot.task(), limits, robot.failure_prone().to_vec())
            .expect("valid robot");
        let r = x * robot.reach();
        let b = beta_set(&PlanarSolver::new(&robot).at(r, phi), robot.limits(), robot.failure_prone());
        let b_shifted = beta_set(&PlanarSolver::new(&shifted).at(r, phi), shifted.limits(), shifted.failure_prone());
        same_set(&b.rotated(delta), &b_shifted).map_err(TestCaseError::fail)?;
    }

    /// A configuration of the ray-frame pre-image, with `theta_1 + beta`, reaches
    /// the point rotated by `beta`, orientation included; and the rotated point
    /// has the same ray-frame coordinates.
    #[test]
    fn rotation_about_joint1_shifts_theta1(
        robot in planar_robot(),
        theta in prop::collection::vec(-TAU..TAU, 5),
        beta in -PI..PI,
    ) {
        let theta = &theta[..robot.dof()];
        let (r, phi, b0) = ray_frame(&robot, theta);
        let mut turned = theta.to_vec();
        turned[0] += beta;
        let (r2, phi2, b2) = ray_frame(&robot, &turned);
        prop_assert!((r - r2).abs() < 1e-12);
        prop_assert!(wrap(phi - phi2).abs() < 1e-9);
        prop_assert!(r < 1e-9 || wrap(b2 - b0 - beta).abs() < 1e-9);
        let x = robot.kinematics().task_point(robot.task(), theta);
        let y = robot.kinematics().task_point(robot.task(), &turned);
        let (s, c) = beta.sin_cos();
        prop_assert!((y[0] - (c * x[0] - s * x[1])).abs() < 1e-12);
        prop_assert!((y[1] - (s * x[0] + c * x[1])).abs() < 1e-12);
        if robot.task().has_orientation() {
            prop_assert!(wrap(y[2] - x[2] - beta).abs() < 1e-9);
        }
    }
}

// Regressions: estimator defects the properties found.

/// Regression (found by the property above): a fold of the self-motion
/// manifold (the 2R solve at `cos = 1`, a singular configuration) ends a
/// feasible interval of the sweep, and `theta_1` has its minimum between the
/// fold and the last grid sample before it. `sweep::theta1_range` refines
/// extrema only around interior samples, so `T` stops at the fold's value,
/// 1.7e-4 rad short. Joint 3 has a zero-width limit, so the solver sweeps it
/// as one exact sample and sweeps joint 2 exactly: the DOR-1 machinery.
#[test]
fn theta1_extremum_next_to_a_fold_is_found() {
    let limits = vec![
        Arc::FULL,
        Arc::from_start_width(0.0, 4.483313055688629),
        Arc::point(1.0012624091548472),
        Arc::FULL,
    ];
    let robot = Robot::new(
        DhRobot::planar(&[0.05, 0.05, 0.18699361693213593, 0.05]),
        TaskKind::PlanarPosition,
        limits,
        vec![2],
    )
    .expect("valid robot");
    let theta = [
        0.0,
        2.3201045426854243,
        1.0012624091548472,
        6.085377141617695,
    ];
    let (r, phi, beta) = ray_frame(&robot, &theta);
    let t = PlanarSolver::new(&robot)
        .at(r, phi)
        .base_angles_within_limits(true);
    let d = distance_outside(&t, theta[0] - beta);
    assert!(
        d <= BASE_ANGLE_TOL,
        "theta_1 - beta is {d:e} outside T = {:?}",
        t.arcs()
    );
}

/// Where no failure-prone joint has a projection short of the full circle,
/// condition C2 holds for every rotation and `B` is the C1 set alone: failure
/// removes nothing.
#[test]
fn failure_removes_nothing_where_every_projection_is_full() {
    let mut runner = TestRunner::new(config(200));
    let hits = Cell::new(0usize);
    let with_failures = Cell::new(0usize);
    runner
        .run(&planar_robot(), |robot| {
            if robot.degree_of_redundancy() > 2 {
                return Ok(());
            }
            let solver = PlanarSolver::new(&robot);
            let phis: &[f64] = if robot.task().has_orientation() {
                &[-2.5, -1.0, 0.0, 1.3, 2.9]
            } else {
                &[0.0]
            };
            for k in 0..20 {
                let r = (k as f64 + 0.5) / 20.0 * robot.reach();
                for &phi in phis {
                    let pre = solver.at(r, phi);
                    if !pre.reachable()
                        || !robot
                            .failure_prone()
                            .iter()
                            .all(|&i| pre.projection(i).is_full())
                    {
                        continue;
                    }
                    hits.set(hits.get() + 1);
                    with_failures
                        .set(with_failures.get() + usize::from(!robot.failure_prone().is_empty()));
                    let b = beta_set(&pre, robot.limits(), robot.failure_prone());
                    same_set(&b, &c1_set(&pre, robot.limits()[0]))
                        .map_err(|e| TestCaseError::fail(format!("r {r}, phi {phi}: {e}")))?;
                }
            }
            Ok(())
        })
        .unwrap();
    println!(
        "{} points with every failure-prone projection full, {} of them with failure-prone joints",
        hits.get(),
        with_failures.get()
    );
    assert!(
        with_failures.get() >= 50,
        "only {} such points with failure-prone joints",
        with_failures.get()
    );
    assert!(
        hits.get() >= 200,
        "only {} points with every projection full",
        hits.get()
    );
}

/// The estimate is the same to the bit on one and on two rayon threads: the
/// sums run in a fixed order whatever the scheduling.
#[test]
fn estimate_is_bit_identical_on_one_and_two_threads() {
    let mut runner = TestRunner::new(config(12));
    runner
        .run(&planar_robot(), |robot| {
            if robot.degree_of_redundancy() > 2 {
                return Ok(());
            }
            let settings = EstimatorSettings {
                grid: 0.05,
                orientations: 7,
                ..EstimatorSettings::for_task(robot.task())
            };
            let on = |threads: usize| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .expect("thread pool")
                    .install(|| estimate(&robot, &settings).expect("planar estimate"))
            };
            let (one, two) = (on(1), on(2));
            prop_assert_eq!(one.s_f.to_bits(), two.s_f.to_bits());
            prop_assert_eq!(one.s_0max.to_bits(), two.s_0max.to_bits());
            Ok(())
        })
        .unwrap();
}
