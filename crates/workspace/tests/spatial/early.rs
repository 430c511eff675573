//! The spatial positioning route's early decisions change no answer: the
//! coarse-to-fine reachability, the empty rows inside the swept joint's limit
//! and the held-joint probes give the same reachability and the same `B` as
//! the full pre-image graph, on T1 and on random 4R arms with limits from a self-motion manifold.

use super::cases::smm_robot;
use crate::robots::t1;
use ftw_workspace::spatial::{SpatialPreimage, SpatialSolver};
use ftw_workspace::{beta_set, ArcSet, Robot, TaskPreimage};

/// The full graph's answers: every early shortcut off.
struct Full<'a>(&'a SpatialPreimage<'a>);

impl TaskPreimage for Full<'_> {
    fn reachable(&self) -> bool {
        !self.0.manifolds().is_empty()
    }
    fn projection(&self, joint: usize) -> ArcSet {
        self.0.projection(joint)
    }
    fn base_angles_within_limits(&self, need_range: bool) -> ArcSet {
        self.0.base_angles_within_limits(need_range)
    }
}

/// A deterministic low-discrepancy value in `[0, 1)`.
fn seq(k: usize, salt: f64) -> f64 {
    (k as f64 * 0.618_033_988_749_895 + salt).fract()
}

/// Points `(r, z)` of the ray half-plane: half from configurations inside
/// every limit, half spread over the reach.
fn points(robot: &Robot, count: usize) -> Vec<(f64, f64)> {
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
                let p = robot.kinematics().forward(&theta).translation.vector;
                (p.x.hypot(p.y), p.z)
            } else {
                (reach * seq(k, 0.3), reach * (2.0 * seq(k, 0.7) - 1.0))
            }
        })
        .collect()
}

/// (reachable, rejected early, failure tolerant) over `count` points, each
/// decided on a fresh pre-image (early path) and on another (full graph).
fn compare(robot: &Robot, count: usize) -> (usize, usize, usize) {
    let solver = SpatialSolver::new(robot).expect("well posed");
    let (limits, prone) = (robot.limits(), robot.failure_prone());
    let (mut reachable, mut rejected, mut tolerant) = (0, 0, 0);
    for (r, z) in points(robot, count) {
        let early = solver.at(r, z);
        let graph = solver.at(r, z);
        let reach = early.reachable();
        assert_eq!(reach, Full(&graph).reachable(), "point r {r} z {z}");
        if !reach {
            continue;
        }
        reachable += 1;
        let missed = early.misses_a_limit(limits, prone);
        let fast = beta_set(&early, limits, prone);
        let full = beta_set(&Full(&graph), limits, prone);
        assert_eq!(fast, full, "point r {r} z {z}: B differs");
        if missed {
            rejected += 1;
            assert!(full.is_empty(), "point r {r} z {z}");
        }
        tolerant += usize::from(!full.is_empty());
    }
    (reachable, rejected, tolerant)
}

#[test]
fn early_decisions_give_the_full_answers_on_t1() {
    let (reachable, rejected, tolerant) = compare(&t1(), 600);
    eprintln!("T1, 600 points: {reachable} reachable, {rejected} rejected early, {tolerant} failure tolerant");
    assert!(reachable >= 300, "{reachable} reachable");
    assert!(rejected >= 30, "{rejected} rejected early");
    assert!(tolerant >= 30, "{tolerant} failure tolerant");
}

#[test]
fn early_decisions_give_the_full_answers_on_random_arms() {
    let mut rejected_total = 0;
    for seed in 0..6 {
        let (robot, _) = smm_robot(4, 500 + seed);
        if SpatialSolver::new(&robot).is_err() {
            continue;
        }
        let (reachable, rejected, _) = compare(&robot, 200);
        rejected_total += rejected;
        assert!(reachable >= 40, "arm {seed}: {reachable} reachable");
    }
    assert!(rejected_total >= 30, "{rejected_total} rejected early");
}
