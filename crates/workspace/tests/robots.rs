//! The validation robots of DESIGN.md section 8 and the example arms, built
//! from degrees as the robot files give them.
//!
//! Shared with the estimator bench (`benches/estimator.rs` includes this file
//! by path), which uses a different subset: hence the `allow(dead_code)`.
#![allow(dead_code)]

use ftw_kinematics::{DhJoint, DhRobot, TaskKind};
use ftw_workspace::{Arc, Robot};

/// Degrees to radians.
pub(crate) fn deg(d: f64) -> f64 {
    d.to_radians()
}

/// A limit arc from degrees; `None` is unrestricted.
pub(crate) fn limit(range: Option<(f64, f64)>) -> Arc {
    match range {
        None => Arc::FULL,
        Some((lo, hi)) => Arc::new(deg(lo), deg(hi)),
    }
}

/// A planar robot with every joint failure prone.
pub(crate) fn planar(task: TaskKind, lengths: &[f64], limits: &[Option<(f64, f64)>]) -> Robot {
    Robot::new(
        DhRobot::planar(lengths),
        task,
        limits.iter().map(|&l| limit(l)).collect(),
        Robot::all_joints(lengths.len()),
    )
    .expect("valid robot")
}

/// P3b: W_F is the annulus 1 <= r <= 2, S_F = 3 pi.
pub(crate) fn p3b() -> Robot {
    planar(
        TaskKind::PlanarPosition,
        &[0.5, 1.25, 1.25],
        &[None, Some((-53.1301, 126.8699)), Some((106.2602, 106.2602))],
    )
}

/// P3eq: S_F = pi/9 (1 - (sqrt 3 - 1)^2).
pub(crate) fn p3eq() -> Robot {
    let t = 1.0 / 3.0;
    planar(
        TaskKind::PlanarPosition,
        &[t, t, t],
        &[None, Some((60.0, 120.0)), Some((60.0, 120.0))],
    )
}

/// P3a: S_F between 3.56 and 3.58 (two independent fine-grid methods).
pub(crate) fn p3a() -> Robot {
    planar(
        TaskKind::PlanarPosition,
        &[1.0, 1.0, 1.0],
        &[
            Some((-18.2074, 18.2074)),
            Some((-111.3415, 111.3415)),
            Some((-111.3415, 111.3415)),
        ],
    )
}

/// P4: S_F = 2 pi^2 (1.04^2 - 0.5444^2).
pub(crate) fn p4() -> Robot {
    planar(
        TaskKind::PlanarPose,
        &[1.14, 1.24, 1.14, 0.48],
        &[None, Some((90.0, 143.0)), Some((90.0, 143.0)), None],
    )
}

/// A spatial positioning robot from DH rows `(alpha deg, l, d, lo deg, hi deg)`,
/// every joint failure prone.
pub(crate) fn spatial(rows: &[(f64, f64, f64, f64, f64)]) -> Robot {
    dh_robot(TaskKind::SpatialPosition, rows)
}

/// A robot for `task` from DH rows `(alpha deg, l, d, lo deg, hi deg)`, every
/// joint failure prone.
fn dh_robot(task: TaskKind, rows: &[(f64, f64, f64, f64, f64)]) -> Robot {
    Robot::new(
        DhRobot::new(
            rows.iter()
                .map(|&(a, l, d, _, _)| DhJoint {
                    alpha: deg(a),
                    l,
                    d,
                })
                .collect(),
        ),
        task,
        rows.iter()
            .map(|&(_, _, _, lo, hi)| limit(Some((lo, hi))))
            .collect(),
        Robot::all_joints(rows.len()),
    )
    .expect("valid robot")
}

/// T1's DH rows `(alpha deg, l, d, lo deg, hi deg)`: the 4-joint spatial
/// positioning robot of DESIGN.md section 8 (`examples/t1.toml`).
pub(crate) const T1_ROWS: [(f64, f64, f64, f64, f64); 4] = [
    (85.0, 0.50, -0.29, -146.0, 146.0),
    (-53.0, 0.48, 0.0, -234.0, 10.0),
    (-89.0, 0.76, 0.05, -115.0, 132.0),
    (68.0, 0.95, 1.0, -101.0, 118.0),
];

/// S5's DH rows: a 5-joint spatial positioning arm (DOR 2),
/// `examples/spatial5.toml`.
pub(crate) const S5_ROWS: [(f64, f64, f64, f64, f64); 5] = [
    (85.0, 0.50, -0.29, -146.0, 146.0),
    (-53.0, 0.48, 0.0, -234.0, 10.0),
    (-89.0, 0.76, 0.05, -115.0, 132.0),
    (68.0, 0.55, 0.5, -101.0, 118.0),
    (45.0, 0.40, 0.5, -120.0, 120.0),
];

/// arm7's DH rows (`examples/arm7.toml`): orthogonal spherical wrist, wrist
/// offset d_5 = 0.4, tool offset l_7 = 0.05, d_7 = 0.15.
pub(crate) const ARM7_ROWS: [(f64, f64, f64, f64, f64); 7] = [
    (85.0, 0.50, -0.29, -146.0, 146.0),
    (-53.0, 0.48, 0.0, -234.0, 10.0),
    (-89.0, 0.76, 0.05, -115.0, 132.0),
    (68.0, 0.55, 0.3, -101.0, 118.0),
    (90.0, 0.0, 0.4, -150.0, 150.0),
    (-90.0, 0.0, 0.0, 30.0, 120.0),
    (0.0, 0.05, 0.15, -170.0, 170.0),
];

/// T1: the 4-joint spatial positioning robot of DESIGN.md section 8.
pub(crate) fn t1() -> Robot {
    spatial(&T1_ROWS)
}

/// S5: a 5-joint spatial positioning arm (DOR 2), `examples/spatial5.toml`.
pub(crate) fn s5() -> Robot {
    spatial(&S5_ROWS)
}

/// arm7: the 7-joint spatial-pose arm of `examples/arm7.toml` (orthogonal
/// spherical wrist, wrist offset d_5 = 0.4, tool offset l_7 = 0.05, d_7 = 0.15).
pub(crate) fn arm7() -> Robot {
    pose_arm(&ARM7_ROWS)
}

/// arm7-general: `examples/arm7-general.toml`, arm7 with an offset,
/// non-orthogonal wrist (the general 7R route).
pub(crate) fn arm7_general() -> Robot {
    pose_arm(&[
        (85.0, 0.50, -0.29, -146.0, 146.0),
        (-53.0, 0.48, 0.0, -234.0, 10.0),
        (-89.0, 0.76, 0.05, -115.0, 132.0),
        (68.0, 0.55, 0.3, -101.0, 118.0),
        (75.0, 0.08, 0.4, -150.0, 150.0),
        (-60.0, 0.06, 0.1, -100.0, 100.0),
        (30.0, 0.05, 0.15, -170.0, 170.0),
    ])
}

/// A 7-joint spatial-pose arm from rows `(alpha deg, l, d, lo deg, hi deg)`.
pub(crate) fn pose_arm(rows: &[(f64, f64, f64, f64, f64); 7]) -> Robot {
    dh_robot(TaskKind::SpatialPose, rows)
}
