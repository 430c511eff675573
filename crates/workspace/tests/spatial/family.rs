//! The comparison of a family of spatial arms (position or pose) with the
//! brute-force oracle, point by point and failure set by failure set: the
//! method of the special-geometry family ([`super::special`]) and of the
//! combinations and the fuzzer ([`super::combined`]), the 6D arms of the
//! latter included.
//!
//! Points are reachable by construction (`f(theta)` with `theta` in the limit
//! box, over the whole torus, or near a boundary cell of the estimator's own
//! map), at a random azimuth. The estimator answers through
//! [`TaskPointSolver`] (the arm the robot's joints act as, as `estimate`
//! asks it); the oracle ([`brute_per_joint`]) is numerical IK on the forward
//! kinematics alone ([`crate::oracle::pose_locked`] for pose tasks). Every
//! point is judged for every failure-prone set: all
//! joints, and each joint alone. Where the oracle's quick pass disagrees with
//! the estimator on any set, a thorough pass decides; an estimator-only pair
//! that survives it is a point the estimator puts in `W_F` wrongly.

use super::cases::{ray_frame, rotated_target};
use crate::oracle::ik::ManyStartIk;
use crate::oracle::membership::{brute_per_joint, JointVerdicts};
use crate::oracle::pose_locked::PoseIk;
use crate::oracle::spatial::{Arm, Ik};
use ftw_workspace::{workspace_map, EstimatorSettings, Robot, TaskPointSolver};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::time::Instant;

/// One member of a family: a name and its robot.
pub(crate) struct Member {
    pub(crate) name: String,
    pub(crate) robot: Robot,
}

/// Reachable test points of `robot` in the ray frame `(r, z, beta)`: in turn
/// `f(theta)` with `theta` in the limit box, over the whole torus, and near
/// a random occupied cell of the estimator's map (jittered inside the cell,
/// `beta` around that cell's `B`); the oracle decides them all.
pub(crate) fn reachable_points(
    robot: &Robot,
    count: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<(f64, f64, f64)> {
    let arm = Arm::new(robot.kinematics());
    let map = workspace_map(robot, &EstimatorSettings::for_task(robot.task())).expect("map");
    let cell = map.estimate.cell_side;
    let occupied: Vec<_> = map.points.iter().filter(|p| !p.beta.is_empty()).collect();
    (0..count)
        .map(|k| {
            let theta: Vec<f64> = match k % 3 {
                0 => robot
                    .limits()
                    .iter()
                    .map(|a| a.start() + a.width() * rng.gen::<f64>())
                    .collect(),
                1 => (0..robot.dof()).map(|_| rng.gen_range(-PI..PI)).collect(),
                _ if !occupied.is_empty() => {
                    let c = occupied[rng.gen_range(0..occupied.len())];
                    let arcs = c.beta.arcs();
                    let a = arcs[rng.gen_range(0..arcs.len())];
                    let beta = a.start() + a.width() * rng.gen_range(-0.2..1.2);
                    return (
                        (c.r + cell * rng.gen_range(-0.5..0.5)).max(0.0),
                        c.z + cell * rng.gen_range(-0.5..0.5),
                        beta,
                    );
                }
                _ => (0..robot.dof()).map(|_| rng.gen_range(-PI..PI)).collect(),
            };
            ray_frame(&arm.position(&theta))
        })
        .collect()
}

/// Reachable test poses of a spatial-pose `robot` in the ray frame
/// `(r, z, beta, rotation)`: `f(theta)` with `theta` in turn in the limit box
/// and over the whole torus, rotated about joint 1 by `-beta` into the
/// half-plane.
fn reachable_poses(
    robot: &Robot,
    count: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<(f64, f64, f64, UnitQuaternion<f64>)> {
    (0..count)
        .map(|k| {
            let theta: Vec<f64> = if k % 2 == 0 {
                robot
                    .limits()
                    .iter()
                    .map(|a| a.start() + a.width() * rng.gen::<f64>())
                    .collect()
            } else {
                (0..robot.dof()).map(|_| rng.gen_range(-PI..PI)).collect()
            };
            let t = robot.kinematics().forward(&theta);
            let p = t.translation.vector;
            let beta = p.y.atan2(p.x);
            let back = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -beta);
            (p.x.hypot(p.y), p.z, beta, back * t.rotation)
        })
        .collect()
}

/// The oracle's verdicts per joint at one point, quick or thorough.
fn verdicts<I: ManyStartIk>(
    robot: &Robot,
    ik: &I,
    thorough: bool,
    rng: &mut ChaCha8Rng,
) -> JointVerdicts<I::Config> {
    brute_per_joint(robot, ik, thorough, rng)
}

/// Agreement of one arm over every (point, failure set) pair.
#[derive(Debug, Default, Clone)]
pub(crate) struct ArmTally {
    pub(crate) pairs: usize,
    pub(crate) agree: usize,
    /// Disagreements with the estimator "in" and the oracle "out" (after the
    /// oracle's thorough pass).
    pub(crate) estimator_only: usize,
    /// Disagreements with the oracle "in" and the estimator "out".
    pub(crate) oracle_only: usize,
    /// (point, failure set) pairs the oracle puts inside `W_F`.
    pub(crate) inside: usize,
    pub(crate) points: usize,
    pub(crate) seconds: f64,
}

impl ArmTally {
    pub(crate) fn rate(&self) -> f64 {
        self.agree as f64 / self.pairs.max(1) as f64
    }

    fn add(&mut self, other: &ArmTally) {
        self.pairs += other.pairs;
        self.agree += other.agree;
        self.estimator_only += other.estimator_only;
        self.oracle_only += other.oracle_only;
        self.inside += other.inside;
        self.points += other.points;
        self.seconds += other.seconds;
    }

    /// A row of the table of docs/validation.md.
    fn row(&self, name: &str) -> String {
        format!(
            "| {} | {} | {} | {:.2}% | {} | {} | {} | {:.1} |",
            name,
            self.points,
            self.pairs,
            100.0 * self.rate(),
            self.inside,
            self.estimator_only,
            self.oracle_only,
            self.seconds
        )
    }
}

/// The header of [`ArmTally`]'s table rows.
pub(crate) const TABLE_HEADER: &str = "| arm | points | (point, F) pairs | agreement | oracle in W_F | estimator-only | oracle-only | seconds |\n| --- | --- | --- | --- | --- | --- | --- | --- |";

/// Compares the estimator with the oracle on `count` points of `member`,
/// for the failure sets "all joints" and each joint alone; `Err` with the
/// estimator's message where it refuses the arm.
pub(crate) fn compare(member: &Member, count: usize, seed: u64) -> Result<ArmTally, String> {
    let started = Instant::now();
    let robot = &member.robot;
    let n = robot.dof();
    let solver = TaskPointSolver::new(robot).map_err(|e| e.to_string())?;
    let arm = Arm::new(robot.kinematics());
    let mut sets: Vec<Vec<usize>> = vec![(0..n).collect()];
    sets.extend((0..n).map(|i| vec![i]));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut tally = ArmTally::default();
    let pose = robot.task().has_orientation();
    let points: Vec<(f64, f64, f64, UnitQuaternion<f64>)> = if pose {
        reachable_poses(robot, count, &mut rng)
    } else {
        reachable_points(robot, count, &mut rng)
            .into_iter()
            .map(|(r, z, beta)| (r, z, beta, UnitQuaternion::identity()))
            .collect()
    };
    for (r, z, beta, rotation) in points {
        let (_, betas) = solver.classify(r, z, 0.0, &rotation, &sets);
        let estimate: Vec<bool> = betas.iter().map(|b| b.contains(beta)).collect();
        // The oracle's answer for every set: C1 and each joint's C2.
        let judge = |thorough: bool, rng: &mut ChaCha8Rng| -> (bool, Vec<Option<f64>>) {
            let target = rotated_target(r, z, beta);
            if pose {
                let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), beta);
                let ik = PoseIk {
                    rows: robot.kinematics().joints(),
                    target: Isometry3::from_parts(target.into(), turn * rotation),
                };
                let v = verdicts(robot, &ik, thorough, rng);
                (v.c1_theta.is_some(), v.c2_failure)
            } else {
                let ik = Ik { arm: &arm, target };
                let v = verdicts(robot, &ik, thorough, rng);
                (v.c1_theta.is_some(), v.c2_failure)
            }
        };
        let inside = |v: &(bool, Vec<Option<f64>>), set: &[usize]| {
            v.0 && set.iter().all(|&i| v.1[i].is_none())
        };
        let mut verdict = judge(false, &mut rng);
        if sets
            .iter()
            .zip(&estimate)
            .any(|(set, &e)| inside(&verdict, set) != e)
        {
            verdict = judge(true, &mut rng);
        }
        tally.points += 1;
        for (set, &e) in sets.iter().zip(&estimate) {
            let o = inside(&verdict, set);
            tally.pairs += 1;
            tally.inside += usize::from(o);
            match (e, o) {
                (true, false) => tally.estimator_only += 1,
                (false, true) => tally.oracle_only += 1,
                _ => tally.agree += 1,
            }
            if e != o {
                println!(
                    "{}: F = {:?}: disagreement at r = {r}, z = {z}, beta = {beta}, rotation = {:?}: estimator {e}, oracle {o} \
                     (C1 {}, C2 failures {:?})",
                    member.name,
                    set.iter().map(|i| i + 1).collect::<Vec<_>>(),
                    rotation.coords.as_slice(),
                    verdict.0,
                    verdict.1
                );
            }
        }
    }
    tally.seconds = started.elapsed().as_secs_f64();
    Ok(tally)
}

/// What [`run_family`] found: the family's totals, the arms below the
/// bound, those with an estimator-only pair and those the estimator refused.
pub(crate) struct FamilyResult {
    pub(crate) total: ArmTally,
    pub(crate) below: Vec<String>,
    pub(crate) estimator_only: Vec<String>,
    pub(crate) refused: Vec<String>,
}

/// The seed of a member's points: `seed0` mixed with its name (FNV-1a), so
/// that a member draws the same points in any selection of the family.
fn member_seed(seed0: u64, name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325 ^ seed0, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Compares every member on `points` points (seeds from `seed0` and the
/// member's name, [`member_seed`]), printing
/// the table of docs/validation.md; returns the totals, the arms that agree
/// on less than `per_arm` of their pairs, those with an estimator-only pair
/// and those the estimator refused.
pub(crate) fn run_family(
    members: &[Member],
    points: usize,
    seed0: u64,
    per_arm: f64,
) -> FamilyResult {
    println!("{TABLE_HEADER}");
    let mut result = FamilyResult {
        total: ArmTally::default(),
        below: Vec::new(),
        estimator_only: Vec::new(),
        refused: Vec::new(),
    };
    for member in members {
        let t = match compare(member, points, member_seed(seed0, &member.name)) {
            Ok(t) => t,
            Err(e) => {
                println!("| {} | refused: {e} |", member.name);
                result.refused.push(format!("{}: {e}", member.name));
                continue;
            }
        };
        println!("{}", t.row(&member.name));
        if t.rate() < per_arm {
            result
                .below
                .push(format!("{} ({:.2}%)", member.name, 100.0 * t.rate()));
        }
        if t.estimator_only > 0 {
            result
                .estimator_only
                .push(format!("{} ({})", member.name, t.estimator_only));
        }
        result.total.add(&t);
    }
    let total = &result.total;
    println!(
        "family: {}/{} ({:.2}%), {} estimator-only, {} oracle-only, {:.0} s",
        total.agree,
        total.pairs,
        100.0 * total.rate(),
        total.estimator_only,
        total.oracle_only,
        total.seconds
    );
    result
}
