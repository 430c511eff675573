//! The random arms of the pose comparisons: 7R arms with an orthogonal
//! spherical wrist (the wrist route) and general 7R and 8R arms whose axes
//! never meet three at a time (the general routes), each from a seed.

use crate::oracle::pose::N;
use ftw_kinematics::{DhJoint, DhRobot, TaskKind};
use ftw_workspace::{Arc, Robot};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// A random 7R arm with an orthogonal spherical wrist: joints 1-4 with
/// `|alpha|` in `[20, 90]` degrees, `l` in `[0.1, 1]`, `d` in `[-0.5, 0.5]`;
/// wrist offset `d_5` in `[-0.5, 0.5]`; `alpha_5, alpha_6 = +-90`; a tool
/// offset. Limits: random arcs of width 120-330 degrees, joint 6 kept off 0
/// on one side (a wrist locked at `sin t6 = 0` reaches no general pose).
pub(crate) fn random_spherical_arm(seed: u64) -> Robot {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rows = Vec::new();
    for _ in 0..4 {
        let sign = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        rows.push(DhJoint {
            alpha: sign * rng.gen_range(20f64..90.0).to_radians(),
            l: rng.gen_range(0.1..1.0),
            d: rng.gen_range(-0.5..0.5),
        });
    }
    let s5 = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
    let s6 = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
    rows.push(DhJoint {
        alpha: s5 * PI / 2.0,
        l: 0.0,
        d: rng.gen_range(-0.5..0.5),
    });
    rows.push(DhJoint {
        alpha: s6 * PI / 2.0,
        l: 0.0,
        d: 0.0,
    });
    rows.push(DhJoint {
        alpha: rng.gen_range(-PI / 2.0..PI / 2.0),
        l: rng.gen_range(0.0..0.2),
        d: rng.gen_range(0.0..0.3),
    });
    let limits = (0..N)
        .map(|i| {
            if i == 5 {
                let lo = rng.gen_range(5f64..40.0).to_radians();
                let hi = rng.gen_range(100f64..175.0).to_radians();
                Arc::new(lo, hi)
            } else {
                let w = rng.gen_range(120f64..330.0).to_radians();
                let c = rng.gen_range(-PI..PI);
                Arc::new(c - 0.5 * w, c + 0.5 * w)
            }
        })
        .collect();
    arm(rows, limits)
}

/// A random general 7R arm: every `|alpha|` in `[15, 90]` degrees, `l` in
/// `[0.05, 0.8]`, `d` in `[-0.5, 0.5]`, so no three consecutive axes meet
/// (no spherical wrist). Limits: random arcs of width 120-330 degrees.
pub(crate) fn random_general_arm(seed: u64) -> Robot {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rows: Vec<DhJoint> = (0..N)
        .map(|_| {
            let sign = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            DhJoint {
                alpha: sign * rng.gen_range(15f64..90.0).to_radians(),
                l: rng.gen_range(0.05..0.8),
                d: rng.gen_range(-0.5..0.5),
            }
        })
        .collect();
    let limits = (0..N)
        .map(|_| {
            let w = rng.gen_range(120f64..330.0).to_radians();
            let c = rng.gen_range(-PI..PI);
            Arc::new(c - 0.5 * w, c + 0.5 * w)
        })
        .collect();
    arm(rows, limits)
}

/// A random general 8R arm, drawn as [`random_general_arm`] draws its 7
/// rows and limits: every `|alpha|` in `[15, 90]` degrees, `l` in `[0.05,
/// 0.8]`, `d` in `[-0.5, 0.5]` (no three consecutive axes meet, so no
/// spherical wrist); limits random arcs of width 120-330 degrees.
pub(crate) fn random_general_arm8(seed: u64) -> Robot {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rows: Vec<DhJoint> = (0..8)
        .map(|_| {
            let sign = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            DhJoint {
                alpha: sign * rng.gen_range(15f64..90.0).to_radians(),
                l: rng.gen_range(0.05..0.8),
                d: rng.gen_range(-0.5..0.5),
            }
        })
        .collect();
    let limits = (0..8)
        .map(|_| {
            let w = rng.gen_range(120f64..330.0).to_radians();
            let c = rng.gen_range(-PI..PI);
            Arc::new(c - 0.5 * w, c + 0.5 * w)
        })
        .collect();
    arm(rows, limits)
}

/// A spatial-pose arm from its rows and limits, every joint failure prone.
fn arm(rows: Vec<DhJoint>, limits: Vec<Arc>) -> Robot {
    let n = rows.len();
    Robot::new(
        DhRobot::new(rows),
        TaskKind::SpatialPose,
        limits,
        Robot::all_joints(n),
    )
    .expect("valid arm")
}
