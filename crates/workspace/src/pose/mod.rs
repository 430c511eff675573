//! Pre-images of spatial-pose (6D) task points: the spherical-wrist route,
//! the general 7R route, and the choice between them.
//!
//! # The route, and the class of arms it covers
//!
//! The last three joints `w = n-2, n-1, n` (1-based) form an **orthogonal
//! spherical wrist** when `l_w = l_{w+1} = d_{w+1} = 0` and
//! `alpha_w, alpha_{w+1} = +-90 deg`: their axes then meet in one point, the
//! wrist centre `c = o_{w-1} + d_w z_{w-1}`. For such an arm the 6D problem
//! splits exactly (the classical Pieper decomposition):
//!
//! - **position**: the tool offset of the last row is fixed in frame `n`, so
//!   `c = p - R (l_n, d_n sin alpha_n, d_n cos alpha_n)` is known from the pose
//!   `(R, p)`; `c` is reached by the `n - 3` joints ahead of the wrist, a
//!   spatial positioning arm of `DOR = n - 6` whose last row carries the wrist
//!   offset: in frame `w-2` the centre is `Rz(theta_{w-1}) (l, -sin(alpha) d_w,
//!   d + cos(alpha) d_w)` (row `w-1`'s `alpha, l, d`), a standard DH row with
//!   `l' = hypot(l, sin(alpha) d_w)`, `d' = d + cos(alpha) d_w` and the angle
//!   offset `psi = atan2(-sin(alpha) d_w, l)`. Its pre-image, every self-motion
//!   manifold, comes from [`SpatialSolver`](crate::spatial::SpatialSolver);
//! - **orientation**: with `R_{w-1}` the orientation of frame `w-1` on that
//!   pre-image, `Q = R_{w-1}^T R Rx(-alpha_n) = Rz(t_w) Rx(alpha_w) Rz(t_{w+1})
//!   Rx(alpha_{w+1}) Rz(t_n)` has exactly two solutions for every `Q`
//!   ([`wrist_angles`]), one with `sin t_{w+1} > 0` and one with `< 0`.
//!
//! So every self-motion manifold of the positioning arm carries two manifolds
//! of the full arm, one per wrist branch, and the branches meet only where
//! `z_{w-1}` is parallel to `z_{w+1}` (`sin t_{w+1} = 0`), a codimension-2
//! condition a generic pose's curves do not meet. The projections onto the
//! positioning joints are those of the positioning arm (refined extremes, see
//! [`crate::spatial`]); the wrist joints' projections and the base angles of
//! condition C1 are read off the graph's curve pieces (inner bounds, linear in
//! the joint angles between exact vertices), with every extreme that can
//! decide a condition located on the curve by golden-section search over exact
//! points ([`WRIST_REFINE_GAP`], [`C1_WINDOW_MARGIN`]). C2 of a wrist joint
//! asks only whether its limit is covered
//! ([`TaskPreimage::covers`](crate::conditions::TaskPreimage::covers)): the
//! extremes nearest the uncovered part are refined first, and refinement
//! stops once the limit is covered, the answer of refining them all (for
//! t6 only the wrist branch whose half circle `sigma [0, pi]` meets the
//! uncovered part). C1 takes the graph's base angles unrefined where they
//! already make `A_1 - T` the full circle
//! ([`TaskPreimage::base_angles_for_c1`](crate::conditions::TaskPreimage::base_angles_for_c1)).
//!
//! With more than 7 joints the positioning arm has `DOR >= 2` and its further
//! swept joints are sampled ([`crate::spatial`]); the vertices are exact
//! points of the pre-image (tested), but only 7-joint arms are validated
//! against brute force, and [`PosePreimage::manifold_count`] then counts the
//! curves within each sample of the outer joints, not the manifolds.
//!
//! Other 7-joint arms (offset or non-orthogonal wrists, any geometry) take
//! the general route of [`general`]: one joint swept, each row a
//! general 6R inverse-kinematics problem ([`PoseSolver`] chooses the route).
//! Other 8-joint arms take the same route under an outer joint sampled at
//! [`OUTER_ROWS_PER_TURN`](crate::spatial::OUTER_ROWS_PER_TURN) values per
//! turn, each sample a 7R chain ([`SampledPoseSolver`]; validated against
//! brute force in `tests/pose/sampled_brute_force.rs`). Arms with more joints
//! are rejected ([`PoseError::JointCount`]), never estimated approximately.
//!
//! # Orientation samples
//!
//! [`orientation_samples`] draws `N_o` rotations uniform on SO(3) (uniform unit
//! quaternions, Shoemake's method) from a ChaCha8 stream keyed by the
//! orientation seed and the cell index: independent across cells, and the same
//! for every robot evaluated with the same settings.
//!
//! # Files
//!
//! - `route.rs`: the choice of the route ([`PoseSolver`], [`PosePreimage`]);
//! - `wrist.rs`: the spherical-wrist route ([`WristSolver`]);
//! - `general/`: the general 7R route ([`GeneralPoseSolver`]) and the 8R
//!   route over it ([`SampledPoseSolver`]);
//! - `orientations.rs`: the orientation samples.
//!
//! This file holds what the routes share: the error type and the tuning
//! constants both routes read (rows per turn, refinement gap, C1 windows).

pub mod general;
mod orientations;
mod route;
mod wrist;

pub use general::{
    GeneralPosePreimage, GeneralPoseSolver, SampledPosePreimage, SampledPoseSolver, GENERAL_JOINTS,
    SAMPLED_JOINTS,
};
pub use orientations::orientation_samples;
pub use route::{PosePreimage, PoseSolver};
pub use wrist::{wrist_angles, WristPreimage, WristSolver, WRIST_TOL};

use crate::curve::MAX_JOINTS;
use crate::spatial::SpatialError;
use thiserror::Error;

/// Fewest joints of a spatial-pose arm (`m = 6`, `DOR >= 1`).
pub const MIN_JOINTS: usize = 7;
/// Most joints: a configuration is held in
/// [`Joints`](crate::spatial::Joints) (positioning joints and
/// the three wrist joints).
pub const MAX_POSE_JOINTS: usize = MAX_JOINTS;
/// Rows per turn of the positioning arm's swept joint. Twice the positioning
/// default ([`crate::spatial::ROWS_PER_TURN`]): the wrist angles move faster
/// along the curves than the positioning joints, and the wrist joints' limits
/// and projections enter C1 and C2 (measured in `tests/pose/brute_force.rs`).
pub const POSE_ROWS_PER_TURN: usize = 96;
/// A wrist joint's projection is refined on the curve when the part of its
/// limit arc that the graph's pieces leave uncovered is narrower than this
/// (radians). Wider than the positioning solver's gap: near the wrist
/// singularity the pieces miss up to 0.28 rad of `t6` (measured).
pub const WRIST_REFINE_GAP: f64 = 0.5;
/// C1 windows between infeasible vertices are looked for where the smallest
/// limit margin has a local maximum within this (radians) below 0.
pub const C1_WINDOW_MARGIN: f64 = 0.1;

/// Why a spatial-pose arm cannot be handled.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PoseError {
    /// Fewer than [`MIN_JOINTS`] or more than [`MAX_POSE_JOINTS`] joints.
    #[error("joint: the spatial-pose estimator handles {MIN_JOINTS} to {MAX_POSE_JOINTS} joints, got {0}")]
    JointCount(usize),
    /// The last three joints do not form an orthogonal spherical wrist.
    #[error("joint[{joint}].{field}: the spatial-pose estimator handles arms whose last three joints form an orthogonal spherical wrist (l_{w} = l_{w1} = d_{w1} = 0, alpha_{w} = alpha_{w1} = +-90 deg), so that the 6D pre-image splits exactly into a positioning problem and a two-solution wrist; got {field} = {value}")]
    NotSphericalWrist {
        /// 1-based joint number of the offending row.
        joint: usize,
        /// `l`, `d` or `alpha` (degrees).
        field: &'static str,
        /// The value (metres or degrees).
        value: f64,
        /// 1-based number of the first wrist joint.
        w: usize,
        /// `w + 1`.
        w1: usize,
    },
    /// The positioning arm ahead of the wrist is degenerate.
    #[error("{0} (in the positioning arm ahead of the spherical wrist)")]
    Position(SpatialError),
    /// No orthogonal spherical wrist, and neither 7 nor 8 joints: the general
    /// routes ([`general`]) cover 7-joint arms (DOR = 1) and 8-joint arms
    /// (DOR = 2, an outer sampled joint) only. With [`MAX_POSE_JOINTS`] = 8
    /// the pose solver meets it only through a route's own constructor
    /// ([`GeneralPoseSolver::new`], [`SampledPoseSolver::new`]) given another
    /// arm.
    #[error("{}", general_route_message(*.joints, .wrist.as_deref()))]
    GeneralRouteJoints {
        /// Number of joints.
        joints: usize,
        /// Why the spherical-wrist route does not apply, when it was asked.
        wrist: Option<Box<PoseError>>,
    },
    /// Every choice of the swept joint leaves a 6R chain that the 6R solver
    /// rejects as degenerate (e.g. coincident axes).
    #[error("joint: degenerate kinematics: for every choice of the swept joint the remaining 6R chain is degenerate (coincident or otherwise dependent axes)")]
    DegenerateSixR,
}

/// The message of [`PoseError::GeneralRouteJoints`]: the wrist reason first
/// (it names the field), then the general route's limit.
fn general_route_message(joints: usize, wrist: Option<&PoseError>) -> String {
    let limit = format!("the general routes for arms without an orthogonal spherical wrist cover {GENERAL_JOINTS} joints (DOR = 1) and {SAMPLED_JOINTS} joints (DOR = 2, an outer sampled joint), got {joints}");
    match wrist {
        Some(w) => format!("{w}; {limit}"),
        None => format!("joint: {limit}"),
    }
}

/// The 7R test arms of both routes.
#[cfg(test)]
pub(crate) mod test_arms {
    use crate::arc::{Arc, ArcSet};
    use crate::robot::Robot;
    use ftw_kinematics::{DhJoint, DhRobot, TaskKind};

    /// A spatial-pose arm from its DH rows `(alpha in degrees, l, d)`.
    fn arm(rows: &[(f64, f64, f64)], limits: Vec<Arc>) -> Robot {
        Robot::new(
            DhRobot::new(
                rows.iter()
                    .map(|&(a, l, d): &(f64, f64, f64)| DhJoint {
                        alpha: a.to_radians(),
                        l,
                        d,
                    })
                    .collect(),
            ),
            TaskKind::SpatialPose,
            limits,
            Robot::all_joints(rows.len()),
        )
        .expect("valid robot")
    }

    /// A 7R spatial-pose arm from its DH rows `(alpha in degrees, l, d)`.
    fn arm7(rows: [(f64, f64, f64); 7], limits: Vec<Arc>) -> Robot {
        arm(&rows, limits)
    }

    /// The 8R arm without a spherical wrist of the sampled route's tests
    /// (arm7-general with a joint after the shoulder).
    pub(crate) fn general_arm8(limits: Vec<Arc>) -> Robot {
        arm(
            &[
                (85.0, 0.50, -0.29),
                (-53.0, 0.48, 0.0),
                (70.0, 0.30, 0.1),
                (-89.0, 0.76, 0.05),
                (68.0, 0.55, 0.3),
                (75.0, 0.08, 0.4),
                (-60.0, 0.06, 0.1),
                (30.0, 0.05, 0.15),
            ],
            limits,
        )
    }

    /// A 7R arm with an orthogonal spherical wrist, a wrist offset `d_5` and a
    /// tool offset.
    pub(crate) fn wrist_arm(limits: Vec<Arc>) -> Robot {
        arm7(
            [
                (85.0, 0.50, -0.29),
                (-53.0, 0.48, 0.0),
                (-89.0, 0.76, 0.05),
                (68.0, 0.55, 0.3),
                (90.0, 0.0, 0.4),
                (-90.0, 0.0, 0.0),
                (30.0, 0.05, 0.15),
            ],
            limits,
        )
    }

    /// The arm of `examples/arm7-general.toml`.
    pub(crate) fn general_arm() -> Robot {
        general_arm_with(vec![Arc::FULL; 7])
    }

    /// The arm of `examples/arm7-general.toml` under the given limits.
    pub(crate) fn general_arm_with(limits: Vec<Arc>) -> Robot {
        arm7(
            [
                (85.0, 0.50, -0.29),
                (-53.0, 0.48, 0.0),
                (-89.0, 0.76, 0.05),
                (68.0, 0.55, 0.3),
                (75.0, 0.08, 0.4),
                (-60.0, 0.06, 0.1),
                (30.0, 0.05, 0.15),
            ],
            limits,
        )
    }

    /// What the `covers` tests count over their poses.
    #[derive(Debug, Default)]
    pub(crate) struct CoversTally {
        /// Poses and joints where the coarse projection nearly covers the
        /// arm's limit, so `covers` takes its lazy path.
        pub(crate) lazy: usize,
        /// Answers `false` and `true`.
        pub(crate) answers: [usize; 2],
        /// `true` answers that the coarse projection alone does not give.
        pub(crate) by_refined: usize,
    }

    /// Checks `covers(joint, q)` against the refined projection's
    /// `contains_arc(q)` for the arm's own limit `own` and, where the lazy
    /// path is taken (`coarse` nearly covers `own`), for each arc of the
    /// refined `projection` just inside its ends (covered only with the
    /// extremes at both ends) and just beyond them.
    pub(crate) fn check_covers(
        covers: impl Fn(Arc) -> bool,
        coarse: &ArcSet,
        projection: &ArcSet,
        own: Arc,
        tally: &mut CoversTally,
        at: &str,
    ) {
        let mut queries = vec![own];
        if crate::curve::nearly_covered(coarse, own, super::WRIST_REFINE_GAP) {
            tally.lazy += 1;
            for a in projection.arcs() {
                if a.width() > 1e-6 && !a.is_full() {
                    queries.push(Arc::from_start_width(a.start() + 1e-9, a.width() - 2e-9));
                    queries.push(Arc::from_start_width(a.start() - 1e-6, a.width() + 2e-6));
                }
            }
        }
        for q in queries {
            let got = covers(q);
            assert_eq!(got, projection.contains_arc(q), "{at}, limit {q:?}");
            tally.answers[usize::from(got)] += 1;
            tally.by_refined += usize::from(got && !coarse.contains_arc(q));
        }
    }

    /// Checks `T' = base_angles_for_c1(a1)` against the refined `T =
    /// base_angles_within_limits(true)`: both empty or neither, and `A_1 -
    /// T'` the same intervals as `A_1 - T`, bit for bit. Returns whether
    /// `T'` was the cheaper subset (it differs from `T`).
    pub(crate) fn check_c1(t: &ArcSet, t_c1: &ArcSet, a1: Arc, at: &str) -> bool {
        let bits = |s: &ArcSet| -> Vec<(u64, u64)> {
            s.intervals()
                .iter()
                .map(|&(a, b)| (a.to_bits(), b.to_bits()))
                .collect()
        };
        assert_eq!(t.is_empty(), t_c1.is_empty(), "{at}");
        assert_eq!(
            bits(&t.subtracted_from(a1)),
            bits(&t_c1.subtracted_from(a1)),
            "{at}"
        );
        t != t_c1
    }

    /// Limits in degrees `[lo, hi]`, as the example files give them.
    pub(crate) fn limits_deg(deg: &[(f64, f64)]) -> Vec<Arc> {
        deg.iter()
            .map(|&(lo, hi)| Arc::new(lo.to_radians(), hi.to_radians()))
            .collect()
    }

    /// The poses `f(theta)` of `n` configurations spread over the joint
    /// space (inside `limits`), each in the ray frame of its end effector:
    /// `(r, z, orientation)`.
    pub(crate) fn poses_inside(
        robot: &Robot,
        n: usize,
    ) -> Vec<(f64, f64, nalgebra::UnitQuaternion<f64>)> {
        use nalgebra::{UnitQuaternion, Vector3};
        let kin = robot.kinematics();
        let limits = robot.limits();
        (0..n)
            .map(|k| {
                let theta: Vec<f64> = limits
                    .iter()
                    .enumerate()
                    .map(|(j, a)| {
                        let u = 0.5 + 0.5 * (1.7 * k as f64 + 2.3 * j as f64 + 0.4).sin();
                        a.start() + u * a.width()
                    })
                    .collect();
                let t = kin.forward(&theta);
                let beta = t.translation.y.atan2(t.translation.x);
                let back = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -beta);
                let p = back * t.translation.vector;
                (p.x, p.z, back * t.rotation)
            })
            .collect()
    }
}
