//! DOR 1: the estimator's spatial-position pre-images against the oracle's
//! ([`crate::oracle::spatial`]): for 1,000 random 4-joint robots and reachable
//! points, the number of self-motion manifolds (one estimator component per
//! oracle curve) and every projection `P_i` (symmetric difference at most
//! 0.02 rad, and the estimator's inside the oracle's widened by 1e-6 rad); that
//! every vertex is a point of the pre-image; and the rotation about joint 1.
//! The last section holds the regression cases of the defects found.

use super::cases::{
    dor1_pair, dor2_arm, random_kinematics, ray_frame, rotated_target, spatial_robot, CONTAIN_TOL,
};
use crate::oracle::arcs::{dilate, distance_outside, symmetric_difference};
use crate::oracle::ik::{ManyStartIk, REACH_TOL};
use crate::oracle::param::Param;
use crate::oracle::spatial::{
    brute_preimage, Arm, Ik, TraceEffort, ON_CURVE, Q4, QUICK_TRACE, THOROUGH_TRACE,
};
use crate::robots;
use ftw_kinematics::{DhJoint, DhRobot, TaskKind};
use ftw_workspace::spatial::{SpatialError, SpatialSolver};
use ftw_workspace::{Arc, ArcSet, Robot, TaskPreimage};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{PI, TAU};
use std::time::Instant;

/// Four values in scientific notation, for reports.
fn sci(v: &[f64; 4]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.2e}")).collect();
    format!("[{}]", parts.join(", "))
}

/// Projections of the estimator and the oracle agree when their symmetric
/// difference is below this (radians).
const MEASURE_TOL: f64 = 0.02;

/// The comparison at one ray-frame point.
#[derive(Debug, Clone)]
struct Dor1Outcome {
    /// Manifolds: estimator, oracle.
    counts: (usize, usize),
    /// Every estimator manifold lies on exactly one oracle curve, and no two
    /// on the same one.
    bijection: bool,
    /// Estimator vertices farther than [`ON_CURVE`] from every oracle curve.
    stray_vertices: usize,
    /// Largest FK residual of an estimator vertex (metres).
    vertex_residual: f64,
    /// Per joint: symmetric difference (radians) of the estimator's
    /// projection, as it enters a decision, and the oracle's.
    symdiff: [f64; 4],
    /// Per joint: measure of the estimator's projection outside the oracle's
    /// widened by [`CONTAIN_TOL`] (the estimator claims what is not there).
    spill: [f64; 4],
    /// Per joint: the farthest an oracle curve point or range end lies
    /// outside the estimator's projection (radians).
    uncovered: [f64; 4],
    /// Per joint: symmetric difference of the coarse projection (the graph's
    /// inner bound, unrefined for joints 2..4 with full limits) and the oracle's.
    coarse_symdiff: [f64; 4],
    /// Smallest singular value of the Jacobian on the oracle's curves.
    min_sigma: f64,
    /// Joint-space length (radians) of the shortest oracle curve.
    shortest: f64,
    /// Traces that failed.
    trace_failures: usize,
}

impl Dor1Outcome {
    fn agree(&self) -> bool {
        self.counts.0 == self.counts.1
            && self.bijection
            && self.stray_vertices == 0
            && self.symdiff.iter().all(|&d| d <= MEASURE_TOL)
            && self.spill.iter().all(|&d| d <= 1e-9)
    }

    /// Why the comparison failed, in words (empty if it did not).
    fn reasons(&self) -> Vec<String> {
        let mut out = Vec::new();
        let (e, o) = self.counts;
        if e < o {
            out.push(format!("estimator misses {} manifold(s)", o - e));
        } else if e > o {
            out.push(format!("estimator splits: {e} components on {o} curves"));
        } else if !self.bijection {
            out.push("components and curves do not match one to one".to_string());
        }
        if self.stray_vertices > 0 {
            out.push(format!(
                "{} estimator vertices on no oracle curve",
                self.stray_vertices
            ));
        }
        for i in 0..4 {
            if self.spill[i] > 1e-9 {
                out.push(format!(
                    "P_{} claims {:.2e} rad the oracle does not reach",
                    i + 1,
                    self.spill[i]
                ));
            } else if self.symdiff[i] > MEASURE_TOL {
                out.push(format!("P_{} short by {:.2e} rad", i + 1, self.symdiff[i]));
            }
        }
        out
    }
}

/// A robot with the kinematics of `robot`, every limit full but `A_i = limit`.
fn with_limit(robot: &Robot, i: usize, limit: Arc) -> Robot {
    let mut limits = vec![Arc::FULL; robot.dof()];
    limits[i] = limit;
    spatial_robot(robot.kinematics().clone(), limits)
}

/// Compares the estimator's pre-image of `(r, 0, z)` with the oracle's.
///
/// The estimator's projections are inner bounds from its graph, refined where
/// an end decides C2 (always for joint 1; for joint `i >= 2` when `A_i` is
/// nearly covered). So `P_i` is compared as it enters a decision: with `A_i`
/// set to the widest arc of the oracle's `P_i`, where that is not full. The
/// unrefined projection is compared too, for the report.
fn compare_preimage(
    robot: &Robot,
    solver: &SpatialSolver,
    r: f64,
    z: f64,
    effort: TraceEffort,
    rng: &mut ChaCha8Rng,
) -> Dor1Outcome {
    let arm = Arm::new(robot.kinematics());
    let target = Vector3::new(r, 0.0, z);
    let (curves, trace_failures) = brute_preimage(&arm, r, z, effort, rng);
    let pre = solver.at(r, z);
    let manifolds = pre.manifolds();
    // Every estimator vertex: its FK residual and its nearest oracle curve.
    let mut vertex_residual: f64 = 0.0;
    let mut stray_vertices = 0;
    let mut owner: Vec<Option<usize>> = Vec::new();
    let mut bijection = manifolds.len() == curves.len();
    for m in &manifolds {
        let mut mine: Option<usize> = None;
        for p in &m.points {
            vertex_residual = vertex_residual.max((arm.position(&p[..4]) - target).norm());
            let q = Q4::new(p[0], p[1], p[2], p[3]);
            let nearest = curves
                .iter()
                .enumerate()
                .map(|(k, c)| (k, c.distance(&q)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match nearest {
                Some((k, d)) if d < ON_CURVE => {
                    if mine.is_some_and(|c| c != k) {
                        bijection = false;
                    }
                    mine = Some(k);
                }
                _ => stray_vertices += 1,
            }
        }
        if mine.is_none() || owner.contains(&mine) {
            bijection = false;
        }
        owner.push(mine);
    }
    let mut symdiff = [0.0; 4];
    let mut coarse_symdiff = [0.0; 4];
    let mut spill = [0.0; 4];
    let mut uncovered = [0.0f64; 4];
    for i in 0..4 {
        let brute = ArcSet::from_arcs(curves.iter().map(|c| c.ranges[i]));
        let coarse = pre.projection(i);
        coarse_symdiff[i] = symmetric_difference(&coarse, &brute);
        let widest = brute
            .arcs()
            .into_iter()
            .max_by(|a, b| a.width().total_cmp(&b.width()));
        let est = match widest {
            Some(a) if i > 0 && !a.is_full() => {
                let limited = with_limit(robot, i, a);
                let s = SpatialSolver::new(&limited).expect("same kinematics");
                s.at(r, z).projection(i)
            }
            _ => coarse,
        };
        symdiff[i] = symmetric_difference(&est, &brute);
        spill[i] =
            (est.measure() - est.intersection(&dilate(&brute, CONTAIN_TOL)).measure()).max(0.0);
        for c in &curves {
            let ends = if c.ranges[i].is_full() {
                Vec::new()
            } else {
                vec![c.ranges[i].start(), c.ranges[i].end()]
            };
            for t in c.points.iter().map(|p| p[i]).chain(ends) {
                uncovered[i] = uncovered[i].max(distance_outside(&est, t));
            }
        }
    }
    Dor1Outcome {
        counts: (manifolds.len(), curves.len()),
        bijection,
        stray_vertices,
        vertex_residual,
        symdiff,
        spill,
        uncovered,
        coarse_symdiff,
        min_sigma: curves
            .iter()
            .map(|c| c.min_sigma)
            .fold(f64::INFINITY, f64::min),
        shortest: curves
            .iter()
            .map(|c| c.length())
            .fold(f64::INFINITY, f64::min),
        trace_failures,
    }
}

#[test]
fn dor1_preimages_match_brute_force() {
    let started = Instant::now();
    let pairs = 1000u64;
    let (mut degenerate, mut compared, mut agree, mut settled) = (0, 0, 0, 0);
    let mut worst_symdiff = [0.0f64; 4];
    let mut worst_coarse = [0.0f64; 4];
    let mut worst_uncovered = [0.0f64; 4];
    let mut within = [0usize; 4];
    let mut manifolds = 0;
    let (mut worst_residual, mut inexact): (f64, usize) = (0.0, 0);
    for k in 0..pairs {
        let (robot, r, z) = dor1_pair(k);
        let solver = match SpatialSolver::new(&robot) {
            Ok(s) => s,
            Err(SpatialError::Degenerate) => {
                degenerate += 1;
                continue;
            }
            Err(e) => panic!("{e}"),
        };
        compared += 1;
        let mut rng = ChaCha8Rng::seed_from_u64(k);
        let mut out = compare_preimage(&robot, &solver, r, z, QUICK_TRACE, &mut rng);
        if !out.agree() {
            settled += 1;
            out = compare_preimage(&robot, &solver, r, z, THOROUGH_TRACE, &mut rng);
        }
        manifolds += out.counts.1;
        worst_residual = worst_residual.max(out.vertex_residual);
        inexact += usize::from(out.vertex_residual >= REACH_TOL);
        for (w, d) in worst_coarse.iter_mut().zip(&out.coarse_symdiff) {
            *w = w.max(*d);
        }
        if out.agree() {
            agree += 1;
            for i in 0..4 {
                worst_symdiff[i] = worst_symdiff[i].max(out.symdiff[i]);
                worst_uncovered[i] = worst_uncovered[i].max(out.uncovered[i]);
                within[i] += usize::from(out.uncovered[i] <= CONTAIN_TOL);
            }
        } else {
            println!(
                "pair {k} (r = {r}, z = {z}): {}; oracle: shortest curve {:.3} rad, smallest sigma {:.1e}, \
                 {} failed traces; {out:?}",
                out.reasons().join("; "),
                out.shortest,
                out.min_sigma,
                out.trace_failures
            );
        }
    }
    let rate = agree as f64 / compared as f64;
    println!(
        "DOR 1 pre-images: {agree}/{compared} pairs agree ({:.2}%), {degenerate} degenerate robots skipped, \
         {settled} settled by the thorough pass, {manifolds} oracle manifolds; on the agreeing pairs: worst \
         symmetric difference per joint {} rad, oracle points within {CONTAIN_TOL:.0e} of the estimator's \
         projection on {within:?} pairs (worst {} rad); unrefined projections: worst symmetric difference {} rad; \
         pairs with a vertex off the pre-image by {REACH_TOL:.0e} m or more: {inexact} (worst {worst_residual:.1e} m); {:.1} s",
        100.0 * rate,
        sci(&worst_symdiff),
        sci(&worst_uncovered),
        sci(&worst_coarse),
        started.elapsed().as_secs_f64()
    );
    assert!(rate >= 0.995, "agreement {rate:.4} < 0.995");
}

/// Pins the position chain against `ftw_kinematics`: the oracle's fixed-size
/// kinematics equal [`DhRobot::forward`] and [`DhRobot::task_jacobian`].
#[test]
fn fixed_size_kinematics_match_dh_robot() {
    let mut rng = ChaCha8Rng::seed_from_u64(501);
    for _ in 0..200 {
        let n = rng.gen_range(4..=6);
        let kin = random_kinematics(n, &mut rng);
        let arm = Arm::new(&kin);
        let theta: Vec<f64> = (0..n).map(|_| rng.gen_range(-TAU..TAU)).collect();
        let p = kin.forward(&theta).translation.vector;
        let (q, jac) = arm.jacobian(&theta);
        assert!((arm.position(&theta) - p).norm() < 1e-12 && (q - p).norm() < 1e-12);
        let reference = kin.task_jacobian(TaskKind::SpatialPosition, &theta);
        for i in 0..n {
            for row in 0..3 {
                assert!((jac[(row, i)] - reference[(row, i)]).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn t1_manifold_vertices_reach_the_point() {
    // Every vertex of every self-motion manifold is an exact point of the
    // pre-image: f(theta) = (r, 0, z) to 1e-8 m, by DhRobot::forward.
    let robot = robots::t1();
    let kin = robot.kinematics();
    let solver = SpatialSolver::new(&robot).expect("T1 is well posed");
    let reach = robot.reach();
    let mut rng = ChaCha8Rng::seed_from_u64(502);
    let (mut points, mut vertices, mut fk_points, mut fk_found) = (0, 0, 0, 0);
    let mut worst: f64 = 0.0;
    for k in 0..2000 {
        let (r, z) = if k % 2 == 0 {
            let theta: Vec<f64> = (0..4).map(|_| rng.gen_range(-PI..PI)).collect();
            let (r, z, _) = ray_frame(&kin.forward(&theta).translation.vector);
            (r, z)
        } else {
            (reach * rng.gen::<f64>(), reach * rng.gen_range(-1.0..1.0))
        };
        let pre = solver.at(r, z);
        let manifolds = pre.manifolds();
        assert_eq!(pre.reachable(), !manifolds.is_empty());
        if k % 2 == 0 {
            fk_points += 1;
            fk_found += usize::from(pre.reachable());
        }
        points += usize::from(pre.reachable());
        for m in &manifolds {
            assert!(m
                .edges
                .iter()
                .all(|&(a, b)| a < m.points.len() && b < m.points.len()));
            for theta in &m.points {
                let p = kin.forward(&theta[..4]).translation.vector;
                let residual = (p - Vector3::new(r, 0.0, z)).norm();
                worst = worst.max(residual);
                assert!(
                    residual < REACH_TOL,
                    "vertex {theta:?} misses ({r}, 0, {z}) by {residual:e} m"
                );
                vertices += 1;
            }
        }
    }
    println!(
        "T1: {vertices} vertices at {points} reachable points checked, worst residual {worst:.1e} m; \
         {fk_found} of {fk_points} positions of random configurations found reachable"
    );
    // A position of a configuration is reachable; the estimator may miss only
    // manifolds narrower than its row step (next to the workspace boundary).
    assert!(fk_found as f64 >= 0.995 * fk_points as f64);
}

#[test]
fn rotation_about_joint1_shifts_theta1() {
    // Rotating the task point about joint 1 by beta shifts theta_1 by beta:
    // every configuration of the pre-image with theta_1 + beta reaches the
    // rotated point, exactly as well as it reaches the ray-frame point.
    let mut rng = ChaCha8Rng::seed_from_u64(503);
    let mut robots: Vec<Robot> = (0..40).map(|k| dor1_pair(10_000 + k).0).collect();
    robots.push(robots::t1());
    robots.push(dor2_arm().0);
    let (mut checked, mut exact) = (0, 0);
    for robot in &robots {
        let Ok(solver) = SpatialSolver::new(robot) else {
            continue;
        };
        let n = robot.dof();
        let kin = robot.kinematics();
        for _ in 0..3 {
            let theta: Vec<f64> = (0..n).map(|_| rng.gen_range(-PI..PI)).collect();
            let (r, z, _) = ray_frame(&kin.forward(&theta).translation.vector);
            let beta = rng.gen_range(-PI..PI);
            let target = rotated_target(r, z, beta);
            for m in solver.at(r, z).manifolds() {
                for q in &m.points {
                    let here =
                        (kin.forward(&q[..n]).translation.vector - Vector3::new(r, 0.0, z)).norm();
                    let mut shifted = q[..n].to_vec();
                    shifted[0] += beta;
                    let there = (kin.forward(&shifted).translation.vector - target).norm();
                    assert!(
                        (there - here).abs() < 1e-12,
                        "{q:?} shifted by {beta}: residual {there:e} m, {here:e} m before"
                    );
                    if here < REACH_TOL {
                        assert!(there < REACH_TOL);
                        exact += 1;
                    }
                    checked += 1;
                }
            }
        }
    }
    println!("{checked} rotated configurations checked ({exact} exact pre-image points)");
    assert!(exact > 10_000);
}

// ---------------------------------------------------------------------------
// Regressions: estimator defects the pre-image comparison found.

/// A near-singular point of T1 where the refined extremes of `P_1` once jumped
/// between two branches passing within `MAX_ROOT_MOVE` of each other and
/// bridged a 3e-3 rad gap of the true projection. Found by
/// [`dor1_preimages_match_brute_force`]'s kind of comparison on T1.
#[test]
fn t1_gap_in_the_theta1_projection_is_kept() {
    let robot = robots::t1();
    let (r, z) = (1.4797651718373612, -0.3704386014340752);
    let arm = Arm::new(robot.kinematics());
    let mut rng = ChaCha8Rng::seed_from_u64(507);
    let (curves, failures) = brute_preimage(&arm, r, z, THOROUGH_TRACE, &mut rng);
    assert_eq!((curves.len(), failures), (1, 0));
    let truth = ArcSet::from_arcs(curves.iter().map(|c| c.ranges[0]));
    let gaps = truth.complement().arcs();
    assert_eq!(gaps.len(), 1, "oracle P_1 = {:?}", truth.arcs());
    let q = gaps[0].start() + 0.5 * gaps[0].width();
    // No configuration with theta_1 locked in the gap reaches the point.
    let ik = Ik {
        arm: &arm,
        target: Vector3::new(r, 0.0, z),
    };
    let mut params = vec![Param::Free; 4];
    params[0] = Param::Fixed(q);
    assert!(ik.find(&params, None, 1000, &mut rng).is_none());
    let solver = SpatialSolver::new(&robot).expect("T1 is well posed");
    let p = solver.at(r, z).projection(0);
    assert!(
        !p.contains(q),
        "P_1 = {:?} holds {q}, in the gap {:?} of the true projection",
        p.arcs(),
        gaps[0]
    );
}

/// Found by [`dor1_preimages_match_brute_force`] on a random arm with full
/// limits: the upper end of `P_1` was short by 5.2e-3 rad. Next to a fold of
/// the swept joint, `theta_1` is a sharp peak in the swept angle; the
/// parabolic search's step fell past it onto the bracketing vertex and the
/// search stopped at 3.5169 against the oracle's 3.5221. A step that falls
/// below every kept point now hands the bracket to golden-section search.
#[test]
fn theta1_extreme_next_to_a_fold_of_the_swept_joint_is_refined() {
    let rows = [
        (1.085586873276504, 0.7509880642728084, -0.1609644784194646),
        (-0.1788305152481808, 0.7896881103049377, 0.02530245239253648),
        (0.9071326872274074, 0.4662106913824636, 0.6565237664277976),
        (1.0858433717055365, 0.8386628766167992, 0.8517105197744268),
    ];
    let (r, z) = (0.7400913808652473, 1.0918035462268645);
    let kin = DhRobot::new(
        rows.iter()
            .map(|&(alpha, l, d)| DhJoint { alpha, l, d })
            .collect(),
    );
    let robot = spatial_robot(kin, vec![Arc::FULL; 4]);
    let arm = Arm::new(robot.kinematics());
    let mut rng = ChaCha8Rng::seed_from_u64(508);
    let (curves, _) = brute_preimage(&arm, r, z, THOROUGH_TRACE, &mut rng);
    let truth = ArcSet::from_arcs(curves.iter().map(|c| c.ranges[0]));
    let solver = SpatialSolver::new(&robot).expect("well posed");
    let p = solver.at(r, z).projection(0);
    let d = symmetric_difference(&p, &truth);
    assert!(
        d < CONTAIN_TOL,
        "P_1 = {:?}, oracle {:?}: difference {d:e} rad",
        p.arcs(),
        truth.arcs()
    );
}
