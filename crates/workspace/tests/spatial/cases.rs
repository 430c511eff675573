//! The spatial test cases: random spatial DH arms, the robots whose limits
//! come from a self-motion manifold (the DOR-2 arm among them), the random
//! DOR-1 (robot, point) pairs, the ray frame, and the tolerance of "an oracle
//! point lies in the estimator's projection" that the pre-image and the
//! membership comparisons share.

use crate::oracle::self_motion::limits_along_self_motion;
use crate::oracle::spatial::{Arm, Ik};
use ftw_kinematics::{DhJoint, DhRobot, TaskKind};
use ftw_workspace::{Arc, Robot};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI};

/// A random spatial DH robot: `|alpha|` in `[10, 90]` degrees (away from
/// parallel axes), `l` in `[0.1, 1]`, `d` in `[-1, 1]`.
pub(crate) fn random_kinematics(n: usize, rng: &mut ChaCha8Rng) -> DhRobot {
    DhRobot::new(
        (0..n)
            .map(|_| {
                let sign = if rng.gen::<bool>() { 1.0 } else { -1.0 };
                DhJoint {
                    alpha: sign * rng.gen_range(10f64.to_radians()..=FRAC_PI_2),
                    l: rng.gen_range(0.1..=1.0),
                    d: rng.gen_range(-1.0..=1.0),
                }
            })
            .collect(),
    )
}

/// A spatial-position robot with every joint failure prone.
pub(crate) fn spatial_robot(kin: DhRobot, limits: Vec<Arc>) -> Robot {
    let n = kin.dof();
    Robot::new(kin, TaskKind::SpatialPosition, limits, Robot::all_joints(n)).expect("valid robot")
}

/// The ray-frame coordinates `(r, z, beta)` of a base-frame position.
pub(crate) fn ray_frame(p: &Vector3<f64>) -> (f64, f64, f64) {
    (p.x.hypot(p.y), p.z, p.y.atan2(p.x))
}

/// The base-frame position of the ray-frame point `(r, 0, z)` rotated by `beta`.
pub(crate) fn rotated_target(r: f64, z: f64, beta: f64) -> Vector3<f64> {
    let (s, c) = beta.sin_cos();
    Vector3::new(r * c, r * s, z)
}

/// A random spatial robot whose limits come from a self-motion manifold
/// through a random configuration `theta*` (the designer's seeding of
/// DESIGN.md section 4): a walk along the pre-image of `f(theta*)` by
/// null-space steps, each joint's range over the walk becoming its limit, cut
/// to `[60, 200]` degrees of width around `theta*_i`. Returns the robot and
/// `theta*`.
pub(crate) fn smm_robot(n: usize, seed: u64) -> (Robot, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let kin = random_kinematics(n, &mut rng);
    let arm = Arm::new(&kin);
    let task = TaskKind::SpatialPosition;
    let star: Vec<f64> = (0..n).map(|_| rng.gen_range(-PI..PI)).collect();
    let ik = Ik {
        arm: &arm,
        target: arm.position(&star),
    };
    let limits = limits_along_self_motion(&kin, task, &star, &ik, &mut rng);
    (spatial_robot(kin, limits), star)
}

/// The DOR-2 test arm: five joints, limits from a self-motion manifold through
/// `theta*` (seed chosen so that the oracle puts `f(theta*)` inside `W_F`).
pub(crate) fn dor2_arm() -> (Robot, Vec<f64>) {
    smm_robot(5, 0)
}

/// A random 4-joint robot with full limits and a reachable ray-frame point
/// `(r, z)`: the position of a random configuration.
fn random_dor1_case(rng: &mut ChaCha8Rng) -> (Robot, f64, f64) {
    let kin = random_kinematics(4, rng);
    let theta: Vec<f64> = (0..4).map(|_| rng.gen_range(-PI..PI)).collect();
    let p = kin.forward(&theta).translation.vector;
    let (r, z, _) = ray_frame(&p);
    (spatial_robot(kin, vec![Arc::FULL; 4]), r, z)
}

/// The `k`-th (robot, point) pair of the completeness comparison.
pub(crate) fn dor1_pair(k: u64) -> (Robot, f64, f64) {
    random_dor1_case(&mut ChaCha8Rng::seed_from_u64(300_000 + k))
}

/// Tolerance (radians) of "an oracle point lies in the estimator's projection".
pub(crate) const CONTAIN_TOL: f64 = 1e-6;
