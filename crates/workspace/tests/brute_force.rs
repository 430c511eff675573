//! An independent brute-force oracle for membership in `W_F` (DESIGN.md
//! section 2) of planar robots, and its comparison with the exact planar
//! estimator.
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
//! 40-65% of them are inside.

mod common;

use common::{wrap, Param};

use ftw_kinematics::{null_space_basis, DhRobot, TaskKind};
use ftw_workspace::{
    beta_set, estimate, workspace_map, Arc, ArcSet, EstimatorSettings, PlanarSolver, PointResult,
    Robot, TaskPreimage,
};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{PI, TAU};
use std::time::Instant;

/// Residual below which the Levenberg-Marquardt iteration stops (converged).
const IK_TOL: f64 = 1e-11;
/// Residual (metres, radians) below which a task point counts as reached.
const REACH_TOL: f64 = 1e-8;
/// Iteration cap of one solve.
const MAX_ITERS: usize = 300;

/// How hard the oracle tries before it declares a point unreached.
#[derive(Debug, Clone, Copy)]
struct Effort {
    /// Random starts of the constrained C1 solve.
    c1_starts: usize,
    /// Random restarts of a locked-joint solve whose continuation failed.
    c2_restarts: usize,
    /// Step of the locked joint value along `A_i` (radians).
    c2_step: f64,
}

/// The oracle's first pass: 40 C1 starts, 24 restarts, `q` every 0.5 degrees.
const QUICK: Effort = Effort {
    c1_starts: 40,
    c2_restarts: 24,
    c2_step: PI / 360.0,
};

/// The pass that settles a disagreement with the estimator: ten times the
/// starts, `q` every 0.1 degrees. A found configuration is a certificate, so
/// more effort can only turn a wrong "unreached" into "reached", and a finer
/// `q` step only finds a gap in a projection the quick pass stepped over.
const THOROUGH: Effort = Effort {
    c1_starts: 400,
    c2_restarts: 100,
    c2_step: PI / 1800.0,
};

/// How one joint angle is parametrised by an unconstrained variable `u`.
/// Numerical inverse kinematics towards one task point.
struct Ik<'a> {
    kin: &'a DhRobot,
    task: TaskKind,
    /// `(x, y)` or `(x, y, phi)`.
    target: DVector<f64>,
}

impl Ik<'_> {
    fn thetas(params: &[Param], u: &[f64]) -> Vec<f64> {
        params.iter().zip(u).map(|(p, &v)| p.theta(v)).collect()
    }

    fn residual(&self, theta: &[f64]) -> DVector<f64> {
        let mut e = self.kin.task_point(self.task, theta) - &self.target;
        if self.task == TaskKind::PlanarPose {
            e[2] = wrap(e[2]);
        }
        e
    }

    /// Levenberg-Marquardt from `u` (updated in place); returns the final
    /// residual norm.
    fn solve(&self, params: &[Param], u: &mut [f64]) -> f64 {
        let n = u.len();
        let m = self.target.len();
        let mut theta = Self::thetas(params, u);
        let mut e = self.residual(&theta);
        let mut cost = e.norm_squared();
        let mut lambda = 1e-6;
        let mut cost_at_check = cost;
        for it in 0..MAX_ITERS {
            if cost.sqrt() < IK_TOL {
                break;
            }
            // Stalled: 30 iterations without a tenfold drop (a local minimum).
            if it % 30 == 29 {
                if cost > 0.1 * cost_at_check {
                    break;
                }
                cost_at_check = cost;
            }
            let mut j = self.kin.task_jacobian(self.task, &theta);
            for k in 0..n {
                let s = params[k].dtheta(u[k]);
                j.column_mut(k).scale_mut(s);
            }
            let jjt = &j * j.transpose();
            let mut accepted = false;
            while lambda < 1e6 {
                let a = &jjt + DMatrix::<f64>::identity(m, m) * lambda;
                let Some(y) = a.lu().solve(&e) else {
                    lambda *= 10.0;
                    continue;
                };
                let du = j.transpose() * y;
                let u_new: Vec<f64> = u.iter().zip(du.iter()).map(|(a, d)| a - d).collect();
                let theta_new = Self::thetas(params, &u_new);
                let e_new = self.residual(&theta_new);
                let c_new = e_new.norm_squared();
                if c_new < cost {
                    u.copy_from_slice(&u_new);
                    theta = theta_new;
                    e = e_new;
                    cost = c_new;
                    lambda = (lambda * 0.2).max(1e-12);
                    accepted = true;
                    break;
                }
                lambda *= 8.0;
            }
            if !accepted {
                break;
            }
        }
        cost.sqrt()
    }

    /// A configuration reaching the target with joint `k` given by `params[k]`,
    /// from `starts` random starts (after the optional warm start), or `None`.
    fn find(
        &self,
        params: &[Param],
        warm: Option<&[f64]>,
        starts: usize,
        rng: &mut ChaCha8Rng,
    ) -> Option<Vec<f64>> {
        if let Some(theta) = warm {
            let mut u: Vec<f64> = params
                .iter()
                .zip(theta)
                .map(|(p, &t)| p.variable_for(t))
                .collect();
            if self.solve(params, &mut u) < REACH_TOL {
                return Some(Ik::thetas(params, &u));
            }
        }
        for _ in 0..starts {
            let mut u: Vec<f64> = (0..params.len()).map(|_| rng.gen_range(-PI..PI)).collect();
            if self.solve(params, &mut u) < REACH_TOL {
                return Some(Ik::thetas(params, &u));
            }
        }
        None
    }
}

/// The brute-force verdict at one task point.
#[derive(Debug, Clone)]
struct Verdict {
    /// A configuration with every joint inside its limits reaching the point
    /// (the certificate of C1), if one was found.
    c1_theta: Option<Vec<f64>>,
    /// The first joint and locked value found for which the point is not reached.
    c2_failure: Option<(usize, f64)>,
}

impl Verdict {
    fn c1(&self) -> bool {
        self.c1_theta.is_some()
    }

    fn member(&self) -> bool {
        self.c1() && self.c2_failure.is_none()
    }
}

/// Locked values `q` sampled over `A_i` every `step`, both ends included.
fn locked_samples(limit: Arc, step: f64) -> Vec<f64> {
    if limit.width() == 0.0 {
        return vec![limit.start()];
    }
    let steps = (limit.width() / step).ceil().max(1.0) as usize;
    let full = limit.is_full();
    (0..=steps)
        .filter(|&k| !(full && k == steps))
        .map(|k| limit.start() + limit.width() * k as f64 / steps as f64)
        .collect()
}

/// The oracle's verdict: a quick pass, settled by a thorough one where it
/// disagrees with `expected` (the estimator). Returns the final verdict and
/// whether the thorough pass was needed.
fn oracle(robot: &Robot, target: &[f64], expected: bool, rng: &mut ChaCha8Rng) -> (Verdict, bool) {
    let quick = brute_member(robot, target, QUICK, false, rng);
    if quick.member() == expected {
        return (quick, false);
    }
    (brute_member(robot, target, THOROUGH, true, rng), true)
}

/// Brute-force membership of the task point `target` (`(x, y)` or `(x, y, phi)`,
/// base frame) in `W_F`. With `complete` false it stops at the first failed
/// condition.
fn brute_member(
    robot: &Robot,
    target: &[f64],
    effort: Effort,
    complete: bool,
    rng: &mut ChaCha8Rng,
) -> Verdict {
    let n = robot.dof();
    let ik = Ik {
        kin: robot.kinematics(),
        task: robot.task(),
        target: DVector::from_column_slice(target),
    };
    // C1: a configuration with every joint inside its limits.
    let inside: Vec<Param> = robot.limits().iter().map(|&a| Param::inside(a)).collect();
    let c1_theta = ik.find(&inside, None, effort.c1_starts, rng);
    let mut verdict = Verdict {
        c1_theta: c1_theta.clone(),
        c2_failure: None,
    };
    if !verdict.c1() && !complete {
        return verdict;
    }
    // C2: every failure-prone joint locked anywhere in its limits.
    let mut warm = c1_theta;
    for &i in robot.failure_prone() {
        let mut params = vec![Param::Free; n];
        for q in locked_samples(robot.limits()[i], effort.c2_step) {
            params[i] = Param::Fixed(q);
            match ik.find(&params, warm.as_deref(), effort.c2_restarts, rng) {
                Some(theta) => warm = Some(theta),
                None => {
                    verdict.c2_failure = Some((i, q));
                    return verdict;
                }
            }
        }
    }
    verdict
}

/// The task point `(r, 0, phi)` of the ray frame rotated by `beta` about joint 1.
fn rotated_target(task: TaskKind, r: f64, phi: f64, beta: f64) -> Vec<f64> {
    let (s, c) = beta.sin_cos();
    if task.has_orientation() {
        vec![r * c, r * s, wrap(phi + beta)]
    } else {
        vec![r * c, r * s]
    }
}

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
    let x = robot.kinematics().task_point(robot.task(), theta);
    let beta = x[1].atan2(x[0]);
    let phi = if robot.task().has_orientation() {
        wrap(x[2] - beta)
    } else {
        0.0
    };
    TestPoint {
        r: x[0].hypot(x[1]),
        phi,
        beta,
    }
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
    let m = task.dimension();
    let dor = n - m;
    let (min_w, max_w) = (60f64.to_radians(), 200f64.to_radians());
    let star: Vec<f64> = (0..n).map(|_| rng.gen_range(-PI..PI)).collect();
    let target = kin.task_point(task, &star);
    let ik = Ik {
        kin: &kin,
        task,
        target: target.clone(),
    };
    let free = vec![Param::Free; n];
    let (mut lo, mut hi) = (star.clone(), star.clone());
    let mut theta = star.clone();
    let mut dir = DVector::<f64>::from_fn(n, |_, _| rng.gen_range(-1.0..1.0));
    // Walk until every joint has swept `min_w` (or for at most 1500 steps).
    let extra = rng.gen_range(0..60);
    let mut after = None;
    for step in 0..1500 {
        if after.is_none() && (0..n).all(|k| hi[k] - lo[k] >= min_w) {
            after = Some(step + extra);
        }
        if after == Some(step) {
            break;
        }
        let j = kin.task_jacobian(task, &theta);
        let basis = null_space_basis(&j, 1e-9);
        if basis.ncols() != dor {
            break;
        }
        // Keep heading the same way, with a little noise for DOR >= 2.
        let noise = DVector::<f64>::from_fn(n, |_, _| rng.gen_range(-0.3..0.3));
        let mut d = &basis * (basis.transpose() * (&dir + noise * (dor as f64 - 1.0)));
        if d.norm() < 1e-9 {
            break;
        }
        d.normalize_mut();
        let mut next: Vec<f64> = theta
            .iter()
            .zip(d.iter())
            .map(|(t, s)| t + 0.04 * s)
            .collect();
        if ik.solve(&free, &mut next) > REACH_TOL {
            break;
        }
        // Keep the walk's angles continuous (the solve adds increments only).
        theta = next;
        dir = d;
        for k in 0..n {
            lo[k] = lo[k].min(theta[k]);
            hi[k] = hi[k].max(theta[k]);
        }
    }
    let limits = (0..n)
        .map(|k| {
            let (mut a, mut b) = (lo[k], hi[k]);
            if b - a > max_w {
                // A window of width max_w inside [a, b] holding theta*_k.
                let start = (star[k] - 0.5 * max_w).clamp(a, b - max_w);
                a = start;
                b = start + max_w;
            }
            if b - a < min_w {
                let c = 0.5 * (a + b);
                a = c - 0.5 * min_w;
                b = c + 0.5 * min_w;
            }
            Arc::new(a, b)
        })
        .collect();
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

/// Agreement statistics of one comparison.
#[derive(Debug, Default)]
struct Tally {
    points: usize,
    agree: usize,
    /// Points the oracle puts inside `W_F`.
    inside: usize,
    /// Disagreements with the estimator saying "in", the oracle "out".
    estimator_only: usize,
    /// Disagreements with the oracle saying "in", the estimator "out".
    oracle_only: usize,
    /// Points where the quick pass disagreed and the thorough one was run.
    settled: usize,
}

impl Tally {
    fn add(&mut self, exact: bool, verdict: &Verdict, thorough: bool) {
        self.points += 1;
        self.inside += usize::from(verdict.member());
        self.settled += usize::from(thorough);
        match (exact, verdict.member()) {
            (true, false) => self.estimator_only += 1,
            (false, true) => self.oracle_only += 1,
            _ => self.agree += 1,
        }
    }

    fn rate(&self) -> f64 {
        self.agree as f64 / self.points.max(1) as f64
    }

    fn summary(&self, label: &str, seconds: f64) {
        println!(
            "{label}: {}/{} agree ({:.2}%): {} inside W_F, {} outside (oracle); disagreements: {} estimator-only, \
             {} oracle-only; {} settled by the thorough pass; {seconds:.1} s",
            self.agree,
            self.points,
            100.0 * self.rate(),
            self.inside,
            self.points - self.inside,
            self.estimator_only,
            self.oracle_only,
            self.settled,
        );
    }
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
    v: &Verdict,
) {
    let pre = solver.at(p.r, p.phi);
    let limits = robot.limits();
    let c2: Vec<bool> = (0..robot.dof())
        .map(|i| {
            if i == 0 {
                pre.projection(0)
                    .shifts_containing(limits[0])
                    .contains(p.beta)
            } else {
                pre.projection(i).contains_arc(limits[i])
            }
        })
        .collect();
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

fn assert_agreement(t: &Tally, min_points: usize, min_rate: f64, min_inside: f64) {
    assert!(t.points >= min_points, "{} points < {min_points}", t.points);
    assert!(
        t.rate() >= min_rate,
        "agreement {:.4} < {min_rate}",
        t.rate()
    );
    let share = t.inside as f64 / t.points as f64;
    assert!(
        share >= min_inside,
        "only {share:.3} of the points are inside W_F"
    );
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
    let robot = common::p3b();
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
    let outer = (1..robot.dof())
        .min_by(|&a, &b| {
            limits[a]
                .width()
                .total_cmp(&limits[b].width())
                .then(a.cmp(&b))
        })
        .expect("n >= 2");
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

/// Regression for a C1 window of a DOR-1 branch that lies wholly inside the
/// last sample interval of the sweep grid (joint 2 within 1.6 degrees of its
/// upper limit): `sweep::feasible_intervals` looks for thin windows only
/// around interior local maxima of the feasibility margin, so a maximum at the
/// grid's end sample is skipped and `T` comes out empty (it is
/// `[5.4299, 5.4747]` rad with 1000 samples per turn).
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
