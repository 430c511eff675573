//! The planar estimator against the brute-force membership oracle
//! ([`crate::oracle::planar`]) of membership in `W_F` (DESIGN.md section 2).
//!
//! The oracle knows nothing of the estimator's closed forms, sweeps or the beta
//! decomposition. It decides both conditions at the actual task point (the
//! ray-frame point rotated by `beta`) by numerical inverse kinematics on the
//! forward kinematics of `ftw_kinematics`, from many starts:
//!
//! - C1: a damped-least-squares (Levenberg-Marquardt) solve in which every
//!   limited joint is parametrised inside its arc, `theta = mid + half sin(u)`,
//!   so any zero of the residual is a configuration with every joint in `A_i`;
//! - C2: for every joint `i` (all are failure prone) and densely sampled locked
//!   values `q` in `A_i`, ends included, a solve over the other joints (the full
//!   circle), continued from the solution at the previous `q` and restarted at
//!   random where the continuation fails.
//!
//! A point counts as reached when the residual falls below [`REACH_TOL`]; the
//! oracle can therefore only be wrong within about that distance of a boundary,
//! where a locked projection has a gap narrower than the `q` step, or where its
//! random starts miss a configuration. A found configuration is a certificate;
//! wherever the quick pass disagrees with the estimator a thorough pass (more
//! starts, finer `q`) decides.
//!
//! Test robots get their limits from a self-motion manifold through a random
//! configuration (the designer's seeding), so `W_F` is not empty, and half of
//! the test points are drawn near where the estimator's `W_F` lies, so about
//! 40-65% of them are inside. The last section holds the regression cases of
//! the estimator defects these comparisons found.

use super::sampled_outer_joint;
use crate::oracle::membership::{Verdict, QUICK, THOROUGH};
use crate::oracle::param::wrap;
use crate::oracle::planar::{brute_member, oracle, ray_frame, rotated_target, Ik};
use crate::oracle::self_motion::limits_along_self_motion;
use crate::oracle::tally::{assert_agreement, c2_per_joint, Tally};
use crate::robots;
use ftw_kinematics::{DhRobot, TaskKind};
use ftw_workspace::{
    beta_set, estimate, workspace_map, Arc, ArcSet, EstimatorSettings, PlanarSolver, PointResult,
    Robot, TaskPreimage,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{PI, TAU};
use std::time::Instant;

/// The estimator's verdict: `beta in B` of the ray-frame point `(r, phi)`.
fn estimator_member(robot: &Robot, solver: &PlanarSolver, r: f64, phi: f64, beta: f64) -> bool {
    let pre = solver.at(r, phi);
    beta_set(&pre, robot.limits(), robot.failure_prone()).contains(beta)
}

/// A sampled test point in the ray frame: `(r, phi, beta)`.
#[derive(Debug, Clone, Copy)]
struct TestPoint {
    r: f64,
    phi: f64,
    beta: f64,
}

/// The ray-frame coordinates of the task point `f(theta)`.
fn point_of(robot: &Robot, theta: &[f64]) -> TestPoint {
    let (r, phi, beta) = ray_frame(robot, theta);
    TestPoint { r, phi, beta }
}

/// A random planar robot whose limits come from a self-motion manifold through
/// a random configuration `theta*` (the designer's seeding of DESIGN.md section
/// 4): a walk along the pre-image of `f(theta*)` by null-space steps, each joint's
/// range over the walk becoming its limit, cut to `[60, 200]` degrees of width
/// around `theta*_i`. Then `f(theta*)` satisfies C1 and, where no range was
/// widened to 60 degrees, C2. Returns the robot and `theta*`.
fn smm_robot(task: TaskKind, n: usize, seed: u64) -> (Robot, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let lengths: Vec<f64> = (0..n).map(|_| rng.gen_range(0.3..1.0)).collect();
    let kin = DhRobot::planar(&lengths);
    let star: Vec<f64> = (0..n).map(|_| rng.gen_range(-PI..PI)).collect();
    let target = kin.task_point(task, &star);
    let ik = Ik {
        kin: &kin,
        task,
        target: target.clone(),
    };
    let limits = limits_along_self_motion(&kin, task, &star, &ik, &mut rng);
    let robot = Robot::new(kin, task, limits, Robot::all_joints(n)).expect("valid robot");
    (robot, star)
}

/// Test points, in turn: `f(theta)` with `theta` uniform in the limit box (C1
/// holds); `f(theta)` near `theta*`; uniform over the reach disc and the
/// orientations; and, for half of all points, guided ones: a ray-frame point
/// jittered inside a random grid cell where the estimator's `B` is not empty,
/// with `beta` drawn from that cell's `B` widened by a fifth of each arc's width
/// on either side (inside `W_F` and across its boundary). The oracle alone
/// decides membership of every kind.
fn sample_points(
    robot: &Robot,
    star: &[f64],
    count: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<TestPoint> {
    let n = robot.dof();
    let pose = robot.task().has_orientation();
    let settings = EstimatorSettings {
        grid: 0.02,
        ..EstimatorSettings::for_task(robot.task())
    };
    let map = workspace_map(robot, &settings).expect("planar map");
    let cell = map.estimate.cell_side;
    let dphi = TAU / map.estimate.orientations as f64;
    let occupied: Vec<&PointResult> = map.points.iter().filter(|p| !p.beta.is_empty()).collect();
    (0..count)
        .map(|k| match k % 6 {
            0 => {
                let theta: Vec<f64> = robot
                    .limits()
                    .iter()
                    .map(|a| a.start() + a.width() * rng.gen::<f64>())
                    .collect();
                point_of(robot, &theta)
            }
            1 => {
                let theta: Vec<f64> = (0..n)
                    .map(|i| star[i] + rng.gen_range(-0.15..0.15))
                    .collect();
                point_of(robot, &theta)
            }
            2 => uniform_point(robot, rng),
            _ if occupied.is_empty() => uniform_point(robot, rng),
            _ => {
                let c = occupied[rng.gen_range(0..occupied.len())];
                let arcs = c.beta.arcs();
                let a = arcs[rng.gen_range(0..arcs.len())];
                TestPoint {
                    r: (c.r + cell * rng.gen_range(-0.5..0.5)).max(0.0),
                    phi: if pose {
                        wrap(c.phi + dphi * rng.gen_range(-0.5..0.5))
                    } else {
                        0.0
                    },
                    beta: wrap(a.start() + a.width() * rng.gen_range(-0.2..1.2)),
                }
            }
        })
        .collect()
}

/// A point uniform over the reach disc, the orientations and the rotations.
fn uniform_point(robot: &Robot, rng: &mut ChaCha8Rng) -> TestPoint {
    TestPoint {
        r: robot.reach() * rng.gen::<f64>().sqrt(),
        phi: if robot.task().has_orientation() {
            rng.gen_range(-PI..PI)
        } else {
            0.0
        },
        beta: rng.gen_range(-PI..PI),
    }
}

/// Distances from a point to the estimator's membership boundary along `beta`
/// (arc length `r * dbeta` to the nearest end of `B`), along `r` and along
/// `phi` (the smallest probed step that flips membership), for the report.
fn boundary_distance(robot: &Robot, solver: &PlanarSolver, p: TestPoint) -> (f64, f64, f64) {
    let pre = solver.at(p.r, p.phi);
    let b: ArcSet = beta_set(&pre, robot.limits(), robot.failure_prone());
    let d_beta = b
        .arcs()
        .iter()
        .map(|a| a.margin(p.beta).abs())
        .fold(f64::INFINITY, f64::min)
        * p.r;
    let here = b.contains(p.beta);
    let steps: Vec<f64> = (0..=40)
        .map(|k| 1e-6 * 10f64.powf(k as f64 / 8.0))
        .collect();
    let flip = |f: &dyn Fn(f64) -> bool| {
        steps
            .iter()
            .copied()
            .find(|&h| f(h) != here || f(-h) != here)
            .unwrap_or(f64::INFINITY)
    };
    let d_r = flip(&|h| estimator_member(robot, solver, (p.r + h).max(0.0), p.phi, p.beta));
    let d_phi = if robot.task().has_orientation() {
        flip(&|h| estimator_member(robot, solver, p.r, p.phi + h, p.beta))
    } else {
        f64::INFINITY
    };
    (d_beta, d_r, d_phi)
}

/// Prints one disagreement: the estimator's conditions, the oracle's verdict
/// (with its C1 certificate and whether the certificate's base angle lies in
/// the estimator's `T`), and the distances to the estimator's boundary.
fn report_disagreement(
    label: &str,
    ri: usize,
    robot: &Robot,
    solver: &PlanarSolver,
    p: TestPoint,
    exact: bool,
    v: &Verdict<Vec<f64>>,
) {
    let pre = solver.at(p.r, p.phi);
    let limits = robot.limits();
    let c2 = c2_per_joint(&pre, limits, p.beta);
    let t = pre.base_angles_within_limits(true);
    let c1 = t.subtracted_from(limits[0]).contains(p.beta);
    let certificate = v.c1_theta.as_ref().map(|th| {
        let deg: Vec<f64> = th.iter().map(|t| t.to_degrees()).collect();
        format!(
            "theta {deg:.4?} deg, theta_1 - beta in T: {}",
            t.contains(th[0] - p.beta)
        )
    });
    let (d_beta, d_r, d_phi) = boundary_distance(robot, solver, p);
    println!(
        "  DISAGREE {label} robot {ri} r {:.9} phi {:.9} beta {:.9}: estimator {exact} (C1 {c1}, C2 per joint {c2:?}); \
         oracle {} (C1 certificate {certificate:?}, first C2 failure {:?}); distance to the estimator's boundary: \
         beta-arc {d_beta:.2e}, r {d_r:.2e}, phi {d_phi:.2e}",
        p.r,
        p.phi,
        p.beta,
        v.member(),
        v.c2_failure,
    );
}

/// Prints a robot's parameters and its `S_F / S_0max` at the default grid.
fn describe(label: &str, ri: usize, robot: &Robot) {
    let lengths = robot.kinematics().lengths();
    let limits: Vec<(f64, f64)> = robot
        .limits()
        .iter()
        .map(|a| (a.start().to_degrees(), a.width().to_degrees()))
        .collect();
    let sizes =
        estimate(robot, &EstimatorSettings::for_task(robot.task())).expect("planar estimate");
    println!(
        "{label} robot {ri}: lengths {lengths:.3?}, limits (start, width) deg {limits:.1?}, S_F/S_0max {:.3}",
        sizes.ratio
    );
}

/// Compares oracle and estimator on `per_robot` points of each robot; prints
/// the agreement and every disagreement.
fn compare(label: &str, robots: &[(Robot, Vec<f64>)], per_robot: usize, seed: u64) -> Tally {
    let started = Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut tally = Tally::default();
    for (ri, (robot, star)) in robots.iter().enumerate() {
        describe(label, ri, robot);
        let solver = PlanarSolver::new(robot);
        for p in sample_points(robot, star, per_robot, &mut rng) {
            let exact = estimator_member(robot, &solver, p.r, p.phi, p.beta);
            let target = rotated_target(robot.task(), p.r, p.phi, p.beta);
            let (verdict, thorough) = oracle(robot, &target, exact, &mut rng);
            tally.add(exact, &verdict, thorough);
            if verdict.member() != exact {
                report_disagreement(label, ri, robot, &solver, p, exact, &verdict);
            }
        }
    }
    tally.summary(label, started.elapsed().as_secs_f64());
    tally
}

/// Compares oracle and estimator next to the ends of `B`: at ray-frame points
/// jittered inside occupied grid cells, `beta` a distance `delta` inside or
/// outside a random end of a random arc of `B` (arcs narrower than `4 delta`
/// and full circles skipped). Agreement says the estimator's arc ends are
/// right to `delta`. For disagreements outside an arc, the oracle's own end is
/// located by bisection (at most `measure` of them) and the errors printed.
fn compare_at_arc_ends(
    label: &str,
    robots: &[(Robot, Vec<f64>)],
    per_robot: usize,
    delta: f64,
    measure: usize,
    seed: u64,
) -> Tally {
    let started = Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut tally = Tally::default();
    let mut end_errors = Vec::new();
    for (ri, (robot, _)) in robots.iter().enumerate() {
        let solver = PlanarSolver::new(robot);
        let settings = EstimatorSettings {
            grid: 0.02,
            ..EstimatorSettings::for_task(robot.task())
        };
        let map = workspace_map(robot, &settings).expect("planar map");
        let cell = map.estimate.cell_side;
        let dphi = TAU / map.estimate.orientations as f64;
        let occupied: Vec<&PointResult> =
            map.points.iter().filter(|p| !p.beta.is_empty()).collect();
        assert!(
            !occupied.is_empty(),
            "{label} robot {ri}: W_F is empty on the grid"
        );
        let mut done = 0;
        while done < per_robot {
            let c = occupied[rng.gen_range(0..occupied.len())];
            let r = (c.r + cell * rng.gen_range(-0.5..0.5)).max(0.0);
            let phi = if robot.task().has_orientation() {
                wrap(c.phi + dphi * rng.gen_range(-0.5..0.5))
            } else {
                0.0
            };
            let b = beta_set(&solver.at(r, phi), robot.limits(), robot.failure_prone());
            let arcs: Vec<Arc> = b
                .arcs()
                .into_iter()
                .filter(|a| a.width() >= 4.0 * delta && !a.is_full())
                .collect();
            if arcs.is_empty() {
                continue;
            }
            done += 1;
            let a = arcs[rng.gen_range(0..arcs.len())];
            // The end and the outward direction at it.
            let (end, out) = if rng.gen::<bool>() {
                (a.start(), -1.0)
            } else {
                (a.end(), 1.0)
            };
            let outside = rng.gen::<bool>();
            let beta = wrap(end + if outside { out * delta } else { -out * delta });
            let exact = b.contains(beta);
            let target = rotated_target(robot.task(), r, phi, beta);
            let (verdict, thorough) = oracle(robot, &target, exact, &mut rng);
            tally.add(exact, &verdict, thorough);
            if verdict.member() == exact {
                continue;
            }
            let p = TestPoint { r, phi, beta };
            report_disagreement(label, ri, robot, &solver, p, exact, &verdict);
            if outside && end_errors.len() < measure {
                // The oracle's end: grow the step until the point leaves W_F, then bisect.
                let inside_at = |d: f64, rng: &mut ChaCha8Rng| {
                    let target = rotated_target(robot.task(), r, phi, end + out * d);
                    brute_member(robot, &target, QUICK, false, rng).member()
                };
                let (mut lo, mut hi) = (delta, 2.0 * delta);
                while hi < 1.0 && inside_at(hi, &mut rng) {
                    lo = hi;
                    hi *= 2.0;
                }
                for _ in 0..10 {
                    let mid = 0.5 * (lo + hi);
                    if inside_at(mid, &mut rng) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                end_errors.push(lo);
            }
        }
    }
    if !end_errors.is_empty() {
        end_errors.sort_by(f64::total_cmp);
        println!(
            "{label}: of the ends found short by more than {delta:.0e} rad, {} measured: the oracle's end lies \
             beyond the estimator's by median {:.2e}, max {:.2e} rad",
            end_errors.len(),
            end_errors[end_errors.len() / 2],
            end_errors[end_errors.len() - 1],
        );
    }
    tally.summary(
        &format!("{label}, {delta:.0e} rad from the ends of B"),
        started.elapsed().as_secs_f64(),
    );
    tally
}

/// The test robots: limits from a self-motion manifold, seeds chosen (once,
/// by their `S_F / S_0max` at the default grid) so that `W_F` is not tiny.
fn robots(task: TaskKind, n: usize, seeds: &[u64]) -> Vec<(Robot, Vec<f64>)> {
    seeds.iter().map(|&s| smm_robot(task, n, s)).collect()
}

fn dor1_position() -> Vec<(Robot, Vec<f64>)> {
    robots(TaskKind::PlanarPosition, 3, &[1, 2, 25])
}

fn dor1_pose() -> Vec<(Robot, Vec<f64>)> {
    robots(TaskKind::PlanarPose, 4, &[37, 20, 2])
}

fn dor2_position() -> Vec<(Robot, Vec<f64>)> {
    robots(TaskKind::PlanarPosition, 4, &[11, 12, 13])
}

fn dor2_pose() -> Vec<(Robot, Vec<f64>)> {
    robots(TaskKind::PlanarPose, 5, &[21, 22, 23])
}

#[test]
fn oracle_reproduces_p3b_annulus() {
    // W_F of P3b is the annulus 1 <= r <= 2 for every base rotation; joint 3
    // has a zero-width limit.
    let robot = robots::p3b();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for k in 0..40 {
        let r = 0.05 + 2.9 * (k as f64 + 0.5) / 40.0;
        let beta = rng.gen_range(-PI..PI);
        let target = rotated_target(robot.task(), r, 0.0, beta);
        let v = brute_member(&robot, &target, QUICK, false, &mut rng);
        assert_eq!(v.member(), (1.0..=2.0).contains(&r), "r = {r}: {v:?}");
    }
}

#[test]
fn dor2_planar_position_matches_brute_force() {
    let t = compare("DOR 2 planar-position", &dor2_position(), 250, 101);
    assert_agreement(&t, 500, 0.99, 0.2);
}

#[test]
fn dor2_planar_pose_matches_brute_force() {
    let t = compare("DOR 2 planar-pose", &dor2_pose(), 250, 102);
    assert_agreement(&t, 500, 0.99, 0.2);
}

#[test]
fn dor1_planar_position_matches_brute_force() {
    let t = compare("DOR 1 planar-position", &dor1_position(), 250, 103);
    assert_agreement(&t, 500, 0.995, 0.2);
}

#[test]
fn dor1_planar_pose_matches_brute_force() {
    let t = compare("DOR 1 planar-pose", &dor1_pose(), 250, 104);
    assert_agreement(&t, 500, 0.995, 0.2);
}

#[test]
fn dor1_arc_ends_of_b_are_exact() {
    // DOR 1 decides every end from exact events: right to 1e-5 rad.
    for (label, robots, seed) in [
        ("DOR 1 planar-position", dor1_position(), 201),
        ("DOR 1 planar-pose", dor1_pose(), 202),
    ] {
        let t = compare_at_arc_ends(label, &robots, 200, 1e-5, 0, seed);
        assert!(
            t.rate() >= 0.995,
            "{label}: agreement {:.4} at the arc ends",
            t.rate()
        );
    }
}

#[test]
fn dor2_beta_sets_are_inner_approximations() {
    // For DOR >= 2 the estimator samples the outer swept joints (planar.rs), so
    // its C1 base angles T are a subset of the true ones and B can only be too
    // small: near the ends of B the oracle may say "in" where the estimator
    // says "out", never the reverse.
    for (label, robots, seed) in [
        ("DOR 2 planar-position", dor2_position(), 203),
        ("DOR 2 planar-pose", dor2_pose(), 204),
    ] {
        let t = compare_at_arc_ends(label, &robots, 100, 1e-3, 12, seed);
        assert_eq!(
            t.estimator_only, 0,
            "{label}: the estimator's B exceeds W_F"
        );
    }
}

/// `B` of a ray-frame point with the C1 base angles `t` (DESIGN.md section 3:
/// C2 for joints `i >= 2` all or nothing, C2 for joint 1 and C1 as arcs).
fn beta_from_parts(robot: &Robot, pre: &impl TaskPreimage, t: &ArcSet) -> ArcSet {
    let limits = robot.limits();
    if !pre.reachable() {
        return ArcSet::empty();
    }
    let fp = robot.failure_prone();
    if fp
        .iter()
        .any(|&i| i != 0 && !pre.projection(i).contains_arc(limits[i]))
    {
        return ArcSet::empty();
    }
    let c2_base = if fp.contains(&0) {
        pre.projection(0).shifts_containing(limits[0])
    } else {
        ArcSet::full()
    };
    let c1 = if t.is_empty() {
        ArcSet::empty()
    } else if limits[0].is_full() {
        ArcSet::full()
    } else {
        t.subtracted_from(limits[0])
    };
    c2_base.intersection(&c1)
}

/// `S_F` of a DOR-2 robot with the sampled outer joint refined `factor` times:
/// `T` is the union over the finer samples `v` of the exact one-parameter `T`
/// of the robot with the outer joint pinned at `v` (a zero-width limit, which
/// the solver sweeps as its single exact sample, with the same inner and solved
/// joints). Same cells, orientations and weights as [`estimate`].
fn s_f_with_refined_outer_joint(robot: &Robot, settings: &EstimatorSettings, factor: usize) -> f64 {
    let limits = robot.limits();
    let outer = sampled_outer_joint(robot);
    let a = limits[outer];
    let steps = ((a.width() / TAU * ftw_workspace::planar::OUTER_SAMPLES_PER_TURN as f64).ceil()
        as usize)
        .max(1)
        * factor;
    let pinned: Vec<(Robot, PlanarSolver)> = (0..=steps)
        .map(|k| {
            let mut l = limits.to_vec();
            l[outer] = Arc::point(a.start() + a.width() * k as f64 / steps as f64);
            let r = Robot::new(
                robot.kinematics().clone(),
                robot.task(),
                l,
                robot.failure_prone().to_vec(),
            )
            .expect("valid robot");
            let solver = PlanarSolver::new(&r);
            (r, solver)
        })
        .collect();
    let solver = PlanarSolver::new(robot);
    let g = settings.grid * robot.reach();
    let cells = (1.0 / settings.grid - 1e-9).ceil() as usize;
    let phis: Vec<f64> = if robot.task().has_orientation() {
        (0..settings.orientations)
            .map(|k| -PI + TAU * k as f64 / settings.orientations as f64)
            .collect()
    } else {
        vec![0.0]
    };
    let weight = if robot.task().has_orientation() {
        TAU / phis.len() as f64
    } else {
        1.0
    };
    let mut s_f = 0.0;
    for cell in 0..cells {
        let r = (cell as f64 + 0.5) * g;
        for &phi in &phis {
            let pre = solver.at(r, phi);
            if !pre.reachable() {
                continue;
            }
            let mut t = ArcSet::empty();
            for (_, s) in &pinned {
                t = t.union(&s.at(r, phi).base_angles_within_limits(true));
            }
            s_f += r * g * weight * beta_from_parts(robot, &pre, &t).measure();
        }
    }
    s_f
}

#[test]
fn dor2_outer_sampling_bias_of_s_f() {
    // The sampled outer joint can only lose configurations: refining it never
    // shrinks S_F. Prints by how much it grows.
    let started = Instant::now();
    for (label, robots) in [
        ("DOR 2 planar-position", dor2_position()),
        ("DOR 2 planar-pose", dor2_pose()),
    ] {
        for (ri, (robot, _)) in robots.iter().enumerate() {
            let settings = EstimatorSettings {
                grid: 0.1,
                orientations: 10,
                ..EstimatorSettings::for_task(robot.task())
            };
            let plain = estimate(robot, &settings).expect("planar estimate").s_f;
            let fine = s_f_with_refined_outer_joint(robot, &settings, 8);
            println!(
                "{label} robot {ri}: S_F {plain:.5} with {} outer samples per turn, {fine:.5} with 8x (+{:.3}%)",
                ftw_workspace::planar::OUTER_SAMPLES_PER_TURN,
                100.0 * (fine - plain) / plain
            );
            assert!(
                fine >= plain * (1.0 - 1e-9),
                "{label} robot {ri}: refined {fine} < plain {plain}"
            );
        }
    }
    println!("{:.1} s", started.elapsed().as_secs_f64());
}

// ---------------------------------------------------------------------------
// Regressions: estimator defects the comparisons above found.

/// Regression for a C1 window of a DOR-1 branch that lies wholly inside the
/// last sample interval of the sweep grid (joint 2 within 1.6 degrees of its
/// upper limit): `sweep::feasible_intervals` looks for thin windows only
/// around interior local maxima of the feasibility margin, so a maximum at the
/// grid's end sample is skipped and `T` comes out empty (it is
/// `[5.4299, 5.4747]` rad with 1000 samples per turn). Found by the oracle's
/// comparisons (commit 5853ab4).
#[test]
fn thin_c1_window_in_last_sweep_interval_is_found() {
    let limits = [
        (1.2428209479474193, 3.4906585039886595),
        (1.6939659636749549, 1.0471975511965974),
        (1.3617944604080816, 1.0471975511965974),
        (3.1648278333321898, 3.490658503988659),
    ]
    .iter()
    .map(|&(start, width)| Arc::from_start_width(start, width))
    .collect();
    let robot = Robot::new(
        DhRobot::planar(&[
            0.8078221758688109,
            0.7075962037427419,
            0.677942267469736,
            0.5869583484732268,
        ]),
        TaskKind::PlanarPose,
        limits,
        Robot::all_joints(4),
    )
    .expect("valid robot");
    let (r, phi, beta) = (0.260092, 1.183533, 2.302111);
    let target = rotated_target(robot.task(), r, phi, beta);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let verdict = brute_member(&robot, &target, THOROUGH, true, &mut rng);
    let theta = verdict.c1_theta.clone().expect("a C1 certificate");
    for (a, t) in robot.limits().iter().zip(&theta) {
        assert!(a.margin(*t) >= 0.0);
    }
    let solver = PlanarSolver::new(&robot);
    let t = solver.at(r, phi).base_angles_within_limits(true);
    assert!(
        t.contains(theta[0] - beta),
        "theta_1 - beta = {} not in T = {:?}",
        theta[0] - beta,
        t.arcs()
    );
    assert!(verdict.member());
    assert!(estimator_member(&robot, &solver, r, phi, beta));
}
