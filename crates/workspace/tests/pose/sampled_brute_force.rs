//! The sampled general route for 8-joint arms
//! ([`ftw_workspace::SampledPoseSolver`]: an outer joint sampled, each sample
//! a 7R chain of the general route) against a brute-force oracle that knows
//! nothing of samples, rows or graphs: many-start numerical inverse
//! kinematics on the full 8-joint pose map ([`crate::oracle::pose_locked`]),
//! with the locked-joint method of [`crate::oracle::membership`].
//!
//! For every (arm, pose) pair the estimator and the oracle are compared on
//!
//! - reachability (the oracle: 40 free starts, 400 on a disagreement);
//! - C2 joint by joint, `A_i subset of P_i` for every joint (the estimator's
//!   [`TaskPreimage::projection`] as the conditions read it; the oracle: joint
//!   `i` locked at every 0.5 degrees of `A_i`, ends included, the other
//!   joints free, continued from the previous solution and restarted at
//!   random where that fails; 0.1 degrees on a disagreement);
//! - C1 at the pose (some configuration with every joint inside its limit);
//! - the contract of [`TaskPreimage::misses_a_limit`]: wherever it claims a
//!   proof for joint `i`, the projection does not contain `A_i`.
//!
//! The poses are `f(theta)` of random configurations (inside the limits for
//! every other pose, so that C1 is decided both ways), every sixth with its
//! position pushed out by 25% (so that reachability is too), in the ray frame.
//! The suite runs 1 arm x 3 poses and the 9 poses where the 300 run found the
//! estimator short before the climbs ([`CLIMB_REGRESSIONS`] for C2,
//! `c1_windows_between_outer_samples_are_climbed`); the 3 x 100 run is
//! `cargo test --release -p ftw-workspace --test workspace pose::sampled_brute_force:: -- --ignored --nocapture`.

use super::arms::random_general_arm8;
use crate::oracle::ik::ManyStartIk;
use crate::oracle::membership::brute_per_joint;
use crate::oracle::param::Param;
use crate::oracle::pose::ray_frame;
use crate::oracle::pose_locked::PoseIk;
use ftw_workspace::{ArcSet, PoseSolver, Robot, TaskPreimage};
use nalgebra::Isometry3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use std::time::Instant;

/// The agreement over many poses, by kind of check.
#[derive(Debug, Default)]
struct Agreement8 {
    agree: usize,
    total: usize,
    /// Agreements on reachability, C2 (every joint), C1 and the proof contract.
    by_kind: [usize; 4],
    /// Poses the oracle reaches, and those inside `W_F` (every joint failure prone).
    reachable: usize,
    member: usize,
    /// Joint C2 decisions compared, and those the oracle says hold.
    c2_pairs: usize,
    c2_hold: usize,
    /// Poses where the quick pass disagreed and the thorough one decided.
    settled: usize,
}

/// The estimator's answers at one ray-frame pose.
struct Estimate {
    reachable: bool,
    c2: Vec<bool>,
    c1: bool,
    /// Joints for which `misses_a_limit` claims a proof the projection contradicts.
    broken_proofs: Vec<usize>,
}

fn estimate(robot: &Robot, solver: &PoseSolver, target: &Isometry3<f64>) -> Estimate {
    let p = target.translation.vector;
    assert!(p.y.abs() < 1e-12, "ray frame");
    let pre = solver.at(p.x, p.z, &target.rotation);
    let limits = robot.limits();
    let reachable = pre.reachable();
    let c2: Vec<bool> = (0..robot.dof())
        .map(|i| reachable && pre.projection(i).contains_arc(limits[i]))
        .collect();
    let broken_proofs = (1..robot.dof())
        .filter(|&i| reachable && pre.misses_a_limit(limits, &[i]) && c2[i])
        .collect();
    let c1 = reachable
        && !pre
            .base_angles_within_limits(true)
            .intersection(&ArcSet::from_arc(limits[0]))
            .is_empty();
    Estimate {
        reachable,
        c2,
        c1,
        broken_proofs,
    }
}

/// The oracle's answers: reachability, C2 per joint, C1.
fn brute(
    robot: &Robot,
    target: &Isometry3<f64>,
    thorough: bool,
    seed: u64,
) -> (bool, Vec<bool>, bool) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let ik = PoseIk {
        rows: robot.kinematics().joints(),
        target: *target,
    };
    let starts = if thorough { 400 } else { 40 };
    let reach = ik
        .find(&vec![Param::Free; robot.dof()], None, starts, &mut rng)
        .is_some();
    let v = brute_per_joint(robot, &ik, thorough, &mut rng);
    let c2 = v.c2_failure.iter().map(Option::is_none).collect();
    (reach, c2, v.c1_theta.is_some())
}

impl Agreement8 {
    /// Compares estimator and oracle at `target`, settling a disagreement of
    /// the quick pass with the thorough one; the report of a remaining
    /// disagreement is returned.
    fn add(
        &mut self,
        robot: &Robot,
        solver: &PoseSolver,
        target: &Isometry3<f64>,
        seed: u64,
    ) -> Option<String> {
        let e = estimate(robot, solver, target);
        let mut o = brute(robot, target, false, seed);
        let differs =
            |o: &(bool, Vec<bool>, bool)| o.0 != e.reachable || o.1 != e.c2 || o.2 != e.c1;
        if differs(&o) {
            self.settled += 1;
            o = brute(robot, target, true, seed + 1);
        }
        let (reach, c2, c1) = o;
        self.total += 1;
        self.reachable += usize::from(reach);
        self.member += usize::from(c1 && c2.iter().all(|&c| c));
        self.c2_pairs += c2.len();
        self.c2_hold += c2.iter().filter(|&&c| c).count();
        let oks = [
            reach == e.reachable,
            c2 == e.c2,
            c1 == e.c1,
            e.broken_proofs.is_empty(),
        ];
        for (n, ok) in oks.into_iter().enumerate() {
            self.by_kind[n] += usize::from(ok);
        }
        if oks.iter().all(|&x| x) {
            self.agree += 1;
            return None;
        }
        let mut report = format!("reachable {} (oracle {reach})", e.reachable);
        for (i, (&a, &b)) in e.c2.iter().zip(&c2).enumerate() {
            if a != b {
                report += &format!("; C2 joint {}: {a} (oracle {b})", i + 1);
            }
        }
        if c1 != e.c1 {
            report += &format!("; C1 {} (oracle {c1})", e.c1);
        }
        if !e.broken_proofs.is_empty() {
            report += &format!(
                "; misses_a_limit contradicted for joints {:?}",
                e.broken_proofs
            );
        }
        Some(report)
    }

    fn print(&self, seconds: f64) {
        println!(
            "agreement {}/{} ({:.2}%); reachability {}, C2 {}, C1 {}, proofs {}; oracle: {} reachable, {} in W_F, \
             C2 holds for {}/{} joints; {} settled by the thorough pass; {seconds:.1} s",
            self.agree,
            self.total,
            100.0 * self.agree as f64 / self.total.max(1) as f64,
            self.by_kind[0],
            self.by_kind[1],
            self.by_kind[2],
            self.by_kind[3],
            self.reachable,
            self.member,
            self.c2_hold,
            self.c2_pairs,
            self.settled
        );
    }
}

/// A ray-frame pose of `robot`: `f(theta)` of a random `theta` (inside the
/// limit box for even `k`), every sixth with its position scaled by 1.25.
fn random_pose8(robot: &Robot, rng: &mut ChaCha8Rng, k: usize) -> Isometry3<f64> {
    let theta: Vec<f64> = robot
        .limits()
        .iter()
        .map(|a| {
            if k.is_multiple_of(2) {
                a.start() + rng.gen_range(0.0..=1.0) * a.width()
            } else {
                rng.gen_range(-PI..PI)
            }
        })
        .collect();
    let mut t = robot.kinematics().forward(&theta);
    if k % 6 == 5 {
        t.translation.vector *= 1.25;
    }
    ray_frame(&t)
}

/// Arm `a` of the comparison (seed `800 + a`) and its sampled solver.
fn arm_and_solver(a: u64) -> (Robot, PoseSolver) {
    let robot = random_general_arm8(800 + a);
    let built = Instant::now();
    let solver = PoseSolver::new(&robot).expect("sampled general route");
    println!(
        "arm {a}: outer joint {}, swept joint {}, solver built in {:.2} s",
        solver.outer_joint().expect("sampled route") + 1,
        solver.swept_joint().expect("general route") + 1,
        built.elapsed().as_secs_f64()
    );
    (robot, solver)
}

/// The first `count` poses of arm `a` ([`random_pose8`] from seed `29 + a`).
fn poses(robot: &Robot, a: u64, count: usize) -> Vec<Isometry3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(29 + a);
    (0..count)
        .map(|k| random_pose8(robot, &mut rng, k))
        .collect()
}

/// Compares the poses `picked(a)` of each of the random 8R arms `arms`;
/// returns (agreements, total) and prints each disagreement.
fn run_poses(arms: &[u64], picked: &dyn Fn(u64) -> Vec<usize>) -> (usize, usize) {
    let mut tally = Agreement8::default();
    let start = Instant::now();
    for &a in arms {
        let ks = picked(a);
        if ks.is_empty() {
            continue;
        }
        let (robot, solver) = arm_and_solver(a);
        let all = poses(&robot, a, ks.iter().max().map_or(0, |k| k + 1));
        for k in ks {
            if let Some(report) = tally.add(&robot, &solver, &all[k], 1000 * a + k as u64) {
                println!("arm {a} pose {k}: {report}");
            }
        }
    }
    tally.print(start.elapsed().as_secs_f64());
    (tally.agree, tally.total)
}

/// Runs `poses` poses on each of the random 8R arms `arms`.
fn run(arms: &[u64], poses: usize) -> (usize, usize) {
    run_poses(arms, &|_| (0..poses).collect())
}

#[test]
fn sampled_preimages_match_brute_force() {
    let (agree, total) = run(&[0], 3);
    assert_eq!(total, 3);
    assert!(agree as f64 >= 0.99 * total as f64, "{agree}/{total}");
}

#[test]
#[ignore = "3 x 100 poses, release build"]
fn sampled_preimages_match_brute_force_300() {
    let (agree, total) = run(&[0, 1, 2], 100);
    assert!(total >= 300);
    assert!(agree as f64 >= 0.99 * total as f64, "{agree}/{total}");
}

/// The same comparison on 3 arms and 300 poses not looked at while the
/// climbs were made (arms 10-12: seeds 810-812, poses from seeds 39-41).
#[test]
#[ignore = "3 x 100 poses on fresh arms, release build"]
fn sampled_preimages_match_brute_force_fresh_300() {
    let (agree, total) = run(&[10, 11, 12], 100);
    assert!(total >= 300);
    assert!(agree as f64 >= 0.99 * total as f64, "{agree}/{total}");
}

/// The poses (arm, pose) of the 300 run where C2 of one joint was false and
/// the oracle's true before the climbs between the outer samples: the union
/// of the samples' projections ended short of a limit, the surface reached
/// it between two samples (joint 7 of arm 0, joints 1 and 4 of arm 1,
/// joints 2 and 1 of arm 2).
const CLIMB_REGRESSIONS: [(u64, usize); 8] = [
    (0, 7),
    (0, 8),
    (0, 20),
    (0, 47),
    (1, 4),
    (1, 22),
    (2, 13),
    (2, 44),
];

#[test]
fn joint_extremes_between_outer_samples_are_climbed() {
    let picked = |a: u64| {
        CLIMB_REGRESSIONS
            .iter()
            .filter(|r| r.0 == a)
            .map(|r| r.1)
            .collect()
    };
    let (agree, total) = run_poses(&[0, 1, 2], &picked);
    assert_eq!(total, CLIMB_REGRESSIONS.len());
    assert_eq!(agree, total);
}

/// The one disagreement of the 300 run left after the climbs of the joints
/// (arm 2, pose 51): C1 holds (the oracle finds a configuration inside every
/// limit) but no sample of the outer joint has one, a C1 window between two
/// samples; found since by the margin climb of `base_angles_within_limits`.
#[test]
fn c1_windows_between_outer_samples_are_climbed() {
    let (agree, total) = run_poses(&[2], &|_| vec![51]);
    assert_eq!(total, 1);
    assert_eq!(agree, total);
}
