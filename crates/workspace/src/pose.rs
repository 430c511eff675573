//! Pre-images of spatial-pose (6D) task points: the spherical-wrist route,
//! and the choice between it and the general route.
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
//!   manifold, comes from [`SpatialSolver`];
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
//! points ([`WRIST_REFINE_GAP`], [`C1_WINDOW_MARGIN`]).
//!
//! With more than 7 joints the positioning arm has `DOR >= 2` and its further
//! swept joints are sampled ([`crate::spatial`]); the vertices are exact
//! points of the pre-image (tested), but only 7-joint arms are validated
//! against brute force, and [`PosePreimage::manifold_count`] then counts the
//! curves within each sample of the outer joints, not the manifolds.
//!
//! Other 7-joint arms (offset or non-orthogonal wrists, any geometry) take
//! the general route of [`crate::pose_general`]: one joint swept, each row a
//! general 6R inverse-kinematics problem ([`PoseSolver`] chooses the route).
//! Other arms with more joints are rejected with
//! [`PoseError::GeneralRouteJoints`], never estimated approximately.
//!
//! # Orientation samples
//!
//! [`orientation_samples`] draws `N_o` rotations uniform on SO(3) (uniform unit
//! quaternions, Shoemake's method) from a ChaCha8 stream keyed by the
//! orientation seed and the cell index: independent across cells, and the same
//! for every robot evaluated with the same settings.

use crate::arc::{Arc, ArcSet};
use crate::conditions::TaskPreimage;
use crate::curve::{joint_arcs, piece_arc};
use crate::pose_general::{GeneralPosePreimage, GeneralPoseSolver, GENERAL_JOINTS};
use crate::robot::Robot;
use crate::spatial::{Joints, PointCost, SpatialError, SpatialPreimage, SpatialSolver, MAX_JOINTS};
use ftw_kinematics::{DhJoint, DhRobot, TaskKind};
use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::cell::OnceCell;
use std::f64::consts::TAU;
use thiserror::Error;

/// Fewest joints of a spatial-pose arm (`m = 6`, `DOR >= 1`).
pub const MIN_JOINTS: usize = 7;
/// Most joints: a configuration is held in [`Joints`] (positioning joints and
/// the three wrist joints).
pub const MAX_POSE_JOINTS: usize = MAX_JOINTS;
/// Rows per turn of the positioning arm's swept joint. Twice the positioning
/// default ([`crate::spatial::ROWS_PER_TURN`]): the wrist angles move faster
/// along the curves than the positioning joints, and the wrist joints' limits
/// and projections enter C1 and C2 (measured in `tests/pose_brute_force.rs`).
pub const POSE_ROWS_PER_TURN: usize = 96;
/// A wrist joint's projection is refined on the curve when the part of its
/// limit arc that the graph's pieces leave uncovered is narrower than this
/// (radians). Wider than the positioning solver's gap: near the wrist
/// singularity the pieces miss up to 0.28 rad of `t6` (measured).
pub const WRIST_REFINE_GAP: f64 = 0.5;
/// C1 windows between infeasible vertices are looked for where the smallest
/// limit margin has a local maximum within this (radians) below 0.
pub const C1_WINDOW_MARGIN: f64 = 0.1;
/// Tolerance (metres, radians) of the spherical-wrist conditions.
pub const WRIST_TOL: f64 = 1e-9;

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
    /// No orthogonal spherical wrist, and not 7 joints: the general route
    /// ([`crate::pose_general`]) covers 7-joint arms (DOR = 1) only.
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
    let limit = format!("the general route for arms without an orthogonal spherical wrist covers {GENERAL_JOINTS} joints (DOR = 1), got {joints}");
    match wrist {
        Some(w) => format!("{w}; {limit}"),
        None => format!("joint: {limit}"),
    }
}

/// `N_o` rotations uniform on SO(3) for one cell: unit quaternions
/// `q = (sqrt(1-u1) sin 2pi u2, sqrt(1-u1) cos 2pi u2, sqrt(u1) sin 2pi u3,
/// sqrt(u1) cos 2pi u3)` with `u1, u2, u3` uniform in `[0, 1)` (Shoemake), from
/// the ChaCha8 stream `cell` of the generator seeded by `seed`.
pub fn orientation_samples(seed: u64, cell: usize, count: usize) -> Vec<UnitQuaternion<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(cell as u64);
    (0..count)
        .map(|_| {
            let (u1, u2, u3): (f64, f64, f64) = (rng.gen(), rng.gen(), rng.gen());
            let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
            let (s2, c2) = (TAU * u2).sin_cos();
            let (s3, c3) = (TAU * u3).sin_cos();
            UnitQuaternion::new_unchecked(Quaternion::new(b * c3, a * s2, a * c2, b * s3))
        })
        .collect()
}

/// One solution of the orthogonal spherical wrist
/// `Q = Rz(t5) Rx(alpha5) Rz(t6) Rx(alpha6) Rz(t7)` with `sin alpha5 = s5`,
/// `sin alpha6 = s6` (each `+-1`), on the branch `sigma = sign(sin t6)`:
/// the third column of `Q` is `(cos t5 s6 sin t6, sin t5 s6 sin t6,
/// -s5 s6 cos t6)` and its third row `(s5 sin t6 cos t7, -s5 sin t6 sin t7, .)`,
/// so `cos t6 = -s5 s6 Q_22`, `t6 = sigma acos(.)`,
/// `t5 = atan2(sigma s6 Q_12, sigma s6 Q_02)`, `t7 = atan2(-sigma s5 Q_21,
/// sigma s5 Q_20)`.
pub fn wrist_angles(q: &Matrix3<f64>, s5: f64, s6: f64, sigma: f64) -> [f64; 3] {
    let c6 = (-s5 * s6 * q[(2, 2)]).clamp(-1.0, 1.0);
    let t6 = sigma * c6.acos();
    let k5 = sigma * s6;
    let t5 = (k5 * q[(1, 2)]).atan2(k5 * q[(0, 2)]);
    let k7 = sigma * s5;
    let t7 = (-k7 * q[(2, 1)]).atan2(k7 * q[(2, 0)]);
    [t5, t6, t7]
}

/// The cell-independent solver of a spatial-pose arm: the spherical-wrist
/// route ([`WristSolver`]) when the last three joints form an orthogonal
/// spherical wrist, else, for 7 joints, the general route
/// ([`GeneralPoseSolver`], a swept joint and a 6R row solver).
#[derive(Debug, Clone)]
pub struct PoseSolver {
    route: Route,
}

#[derive(Debug, Clone)]
enum Route {
    Wrist(Box<WristSolver>),
    General(Box<GeneralPoseSolver>),
}

impl PoseSolver {
    /// The solver for a spatial-pose robot, or why its kinematics are outside
    /// the classes this estimator handles (module notes): the spherical-wrist
    /// route where it applies (unchanged), the general route for any other
    /// 7-joint arm, [`PoseError::GeneralRouteJoints`] for other arms with
    /// more joints.
    pub fn new(robot: &Robot) -> Result<PoseSolver, PoseError> {
        let n = robot.dof();
        match WristSolver::new(robot) {
            Ok(s) => Ok(PoseSolver {
                route: Route::Wrist(Box::new(s)),
            }),
            Err(e @ PoseError::NotSphericalWrist { .. }) => {
                if n == GENERAL_JOINTS {
                    Ok(PoseSolver {
                        route: Route::General(Box::new(GeneralPoseSolver::new(robot)?)),
                    })
                } else {
                    Err(PoseError::GeneralRouteJoints {
                        joints: n,
                        wrist: Some(Box::new(e)),
                    })
                }
            }
            Err(e) => Err(e),
        }
    }

    /// The general route for any 7-joint arm, spherical wrist or not (for
    /// comparisons of the two routes).
    pub fn general(robot: &Robot) -> Result<PoseSolver, PoseError> {
        Ok(PoseSolver {
            route: Route::General(Box::new(GeneralPoseSolver::new(robot)?)),
        })
    }

    /// True when the general route is taken.
    pub fn is_general(&self) -> bool {
        matches!(self.route, Route::General(_))
    }

    /// The swept joint (0-based) of the general route; `None` on the wrist
    /// route.
    pub fn swept_joint(&self) -> Option<usize> {
        match &self.route {
            Route::General(g) => Some(g.swept_joint()),
            Route::Wrist(_) => None,
        }
    }

    /// The pre-image of the pose `(r, 0, z)` with orientation `rot` (ray frame).
    pub fn at(&self, r: f64, z: f64, rot: &UnitQuaternion<f64>) -> PosePreimage<'_> {
        PosePreimage {
            route: match &self.route {
                Route::Wrist(s) => PreimageRoute::Wrist(s.at(r, z, rot)),
                Route::General(s) => PreimageRoute::General(s.at(r, z, rot)),
            },
        }
    }
}

/// The pre-image `f^-1(x)` of one spatial pose (ray frame), on the route of
/// its [`PoseSolver`].
#[derive(Debug)]
pub struct PosePreimage<'a> {
    route: PreimageRoute<'a>,
}

#[derive(Debug)]
enum PreimageRoute<'a> {
    Wrist(WristPreimage<'a>),
    General(GeneralPosePreimage<'a>),
}

impl PosePreimage<'_> {
    /// The self-motion manifolds as joint-space point sets (every vertex of
    /// the pre-image graph, grouped by manifold).
    pub fn manifolds(&self) -> Vec<Vec<Joints>> {
        match &self.route {
            PreimageRoute::Wrist(p) => p.manifolds(),
            PreimageRoute::General(p) => p.manifolds(),
        }
    }

    /// Number of self-motion manifolds.
    pub fn manifold_count(&self) -> usize {
        match &self.route {
            PreimageRoute::Wrist(p) => p.manifold_count(),
            PreimageRoute::General(p) => p.manifold_count(),
        }
    }

    /// Cost of this point (rows, extra rows, vertices, manifolds).
    pub fn cost(&self) -> PointCost {
        match &self.route {
            PreimageRoute::Wrist(p) => p.cost(),
            PreimageRoute::General(p) => p.cost(),
        }
    }

    /// `P_i` with every extreme refined on the curve; for comparisons with
    /// an oracle.
    pub fn refined_projection(&self, joint: usize) -> ArcSet {
        match &self.route {
            PreimageRoute::Wrist(p) => p.refined_projection(joint),
            PreimageRoute::General(p) => p.refined_projection(joint),
        }
    }
}

impl TaskPreimage for PosePreimage<'_> {
    fn reachable(&self) -> bool {
        match &self.route {
            PreimageRoute::Wrist(p) => p.reachable(),
            PreimageRoute::General(p) => p.reachable(),
        }
    }

    fn projection(&self, joint: usize) -> ArcSet {
        match &self.route {
            PreimageRoute::Wrist(p) => p.projection(joint),
            PreimageRoute::General(p) => p.projection(joint),
        }
    }

    fn base_angles_within_limits(&self, need_range: bool) -> ArcSet {
        match &self.route {
            PreimageRoute::Wrist(p) => p.base_angles_within_limits(need_range),
            PreimageRoute::General(p) => p.base_angles_within_limits(need_range),
        }
    }

    fn misses_a_limit(&self, limits: &[Arc], failure_prone: &[usize]) -> bool {
        match &self.route {
            PreimageRoute::Wrist(p) => p.misses_a_limit(limits, failure_prone),
            PreimageRoute::General(p) => p.misses_a_limit(limits, failure_prone),
        }
    }
}

/// The cell-independent solver of the spherical-wrist route.
#[derive(Debug, Clone)]
pub struct WristSolver {
    position: SpatialSolver,
    rows: Vec<DhJoint>,
    /// Artificial limits of the full arm.
    limits: Vec<Arc>,
    /// Index (0-based) of the first wrist joint, `n - 3`.
    w: usize,
    /// Angle offset of the last positioning joint: `theta' = theta + psi`.
    psi: f64,
    /// Tool offset in frame `n`: `c = p - R tool`.
    tool: Vector3<f64>,
    /// `Rx(-alpha_n)`.
    rx_last_inv: Matrix3<f64>,
    /// Signs of `sin alpha_w` and `sin alpha_{w+1}`.
    s5: f64,
    s6: f64,
}

/// `Rz(theta) Rx(alpha)`, the rotation of one DH row.
fn row_rotation(theta: f64, alpha: f64) -> Matrix3<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca)
}

impl WristSolver {
    /// The solver for a spatial-pose robot, or why its kinematics are outside
    /// the class this estimator handles (module notes).
    pub fn new(robot: &Robot) -> Result<WristSolver, PoseError> {
        let n = robot.dof();
        if !(MIN_JOINTS..=MAX_POSE_JOINTS).contains(&n) {
            return Err(PoseError::JointCount(n));
        }
        let rows = robot.kinematics().joints().to_vec();
        let w = n - 3;
        let bad = |joint: usize, field: &'static str, value: f64| PoseError::NotSphericalWrist {
            joint: joint + 1,
            field,
            value,
            w: w + 1,
            w1: w + 2,
        };
        for (joint, field, value) in [
            (w, "l", rows[w].l),
            (w + 1, "l", rows[w + 1].l),
            (w + 1, "d", rows[w + 1].d),
        ] {
            if value.abs() > WRIST_TOL {
                return Err(bad(joint, field, value));
            }
        }
        for joint in [w, w + 1] {
            if (rows[joint].alpha.sin().abs() - 1.0).abs() > WRIST_TOL {
                return Err(bad(joint, "alpha", rows[joint].alpha.to_degrees()));
            }
        }
        // The positioning arm: rows 0..w, the last carrying the wrist offset d_w.
        let last = rows[w - 1];
        let dw = rows[w].d;
        let (sa, ca) = last.alpha.sin_cos();
        let psi = (-sa * dw).atan2(last.l);
        let mut pos_rows: Vec<DhJoint> = rows[..w].to_vec();
        pos_rows[w - 1] = DhJoint {
            alpha: last.alpha,
            l: last.l.hypot(sa * dw),
            d: last.d + ca * dw,
        };
        let mut limits: Vec<Arc> = robot.limits()[..w].to_vec();
        let a = limits[w - 1];
        if !a.is_full() {
            limits[w - 1] = Arc::from_start_width(a.start() + psi, a.width());
        }
        let pos_robot = Robot::new(
            DhRobot::new(pos_rows),
            TaskKind::SpatialPosition,
            limits,
            Robot::all_joints(w),
        )
        .map_err(|_| PoseError::Position(SpatialError::Degenerate))?;
        let position = SpatialSolver::new(&pos_robot)
            .map_err(PoseError::Position)?
            .with_rows_per_turn(POSE_ROWS_PER_TURN);
        let tail = rows[n - 1];
        let (st, ct) = tail.alpha.sin_cos();
        Ok(WristSolver {
            position,
            rows: rows.clone(),
            limits: robot.limits().to_vec(),
            w,
            psi,
            tool: Vector3::new(tail.l, tail.d * st, tail.d * ct),
            rx_last_inv: *Rotation3::from_axis_angle(&Vector3::x_axis(), -tail.alpha).matrix(),
            s5: rows[w].alpha.sin().signum(),
            s6: rows[w + 1].alpha.sin().signum(),
        })
    }

    /// Number of joints `n`.
    pub fn dof(&self) -> usize {
        self.rows.len()
    }

    /// The pre-image of the pose `(r, 0, z)` with orientation `rot` (ray frame).
    pub fn at(&self, r: f64, z: f64, rot: &UnitQuaternion<f64>) -> WristPreimage<'_> {
        let target = *rot.to_rotation_matrix().matrix();
        let c = Vector3::new(r, 0.0, z) - target * self.tool;
        let rc = c.x.hypot(c.y);
        let phi = c.y.atan2(c.x);
        WristPreimage {
            solver: self,
            position: self.position.at(rc, c.z),
            phi,
            target: target * self.rx_last_inv,
            graph: OnceCell::new(),
        }
    }

    /// The full configuration of a positioning configuration `p` (ray frame of
    /// the wrist centre, azimuth `phi`) on wrist branch `sigma`, for the
    /// orientation `target = R Rx(-alpha_n)`.
    fn configuration(&self, p: &Joints, phi: f64, target: &Matrix3<f64>, sigma: f64) -> Joints {
        let w = self.w;
        let mut theta = *p;
        theta[0] += phi;
        theta[w - 1] -= self.psi;
        let r_w = (0..w).fold(Matrix3::identity(), |m, j| {
            m * row_rotation(theta[j], self.rows[j].alpha)
        });
        let q = r_w.transpose() * target;
        let t = wrist_angles(&q, self.s5, self.s6, sigma);
        theta[w..w + 3].copy_from_slice(&t);
        theta
    }
}

/// The pre-image graph of one pose: both wrist branches over the positioning
/// arm's graph (vertex `v` of branch `b` is `b * nv + v`).
#[derive(Debug, Clone, Default)]
struct PoseGraph {
    vertices: Vec<Joints>,
    edges: Vec<(usize, usize)>,
    components: usize,
}

/// The pre-image `f^-1(x)` of one spatial pose on the spherical-wrist route
/// (ray frame).
#[derive(Debug)]
pub struct WristPreimage<'a> {
    solver: &'a WristSolver,
    position: SpatialPreimage<'a>,
    /// Azimuth of the wrist centre: `theta_1 = theta_1' + phi`.
    phi: f64,
    /// `R Rx(-alpha_n)`.
    target: Matrix3<f64>,
    graph: OnceCell<PoseGraph>,
}

impl WristPreimage<'_> {
    fn graph(&self) -> &PoseGraph {
        self.graph.get_or_init(|| {
            let s = self.solver;
            let parts = self.position.graph_parts();
            let (verts, edges, comps) = (parts.vertices, parts.edges, parts.components);
            let nv = verts.len();
            let mut g = PoseGraph {
                vertices: Vec::with_capacity(2 * nv),
                edges: Vec::with_capacity(2 * edges.len()),
                components: 2 * comps,
            };
            for sigma in [1.0, -1.0] {
                g.vertices.extend(
                    verts
                        .iter()
                        .map(|p| s.configuration(p, self.phi, &self.target, sigma)),
                );
            }
            for b in 0..2 {
                g.edges
                    .extend(edges.iter().map(|&(x, y)| (b * nv + x, b * nv + y)));
            }
            g
        })
    }

    /// The self-motion manifolds as joint-space point sets (every vertex of
    /// the graph, grouped by manifold): the positioning arm's manifolds, each
    /// on both wrist branches.
    pub fn manifolds(&self) -> Vec<Vec<Joints>> {
        let g = self.graph();
        let parts = self.position.graph_parts();
        let (comp, comps) = (parts.component, parts.components);
        let nv = comp.len();
        let mut out = vec![Vec::new(); 2 * comps];
        for (v, cfg) in g.vertices.iter().enumerate() {
            let branch = v / nv.max(1);
            out[branch * comps + comp[v % nv.max(1)]].push(*cfg);
        }
        out
    }

    /// Number of self-motion manifolds.
    pub fn manifold_count(&self) -> usize {
        self.graph().components
    }

    /// Cost of this point: the positioning arm's rows, and the manifolds of
    /// the full arm.
    pub fn cost(&self) -> PointCost {
        let built = self.graph.get().is_some();
        let g = self.graph();
        let mut c = self.position.cost();
        c.graphs = usize::from(built);
        c.vertices = g.vertices.len();
        c.manifolds = g.components;
        c
    }

    /// `P_i` of a wrist joint: the graph's curve pieces on both branches, with
    /// every local extremum of the wrist angle refined on the curve
    /// (successive parabolic interpolation in the swept joint, exact points).
    fn wrist_projection(&self, joint: usize) -> ArcSet {
        let s = self.solver;
        let mut p = self.joint_arcs(joint, None);
        for sigma in [1.0, -1.0] {
            let full = |q: &Joints| s.configuration(q, self.phi, &self.target, sigma);
            if joint == s.w + 1 {
                // t6 = sigma acos(c) has a cusp where c -> +-1 (the wrist
                // singularity); its extremes are those of the smooth c = cos t6.
                let value = |q: &Joints| full(q)[joint].cos();
                for e in self
                    .position
                    .refined_extremes_by(&value, None, true, false, false)
                {
                    p.insert(piece_arc(full(&e.vertex)[joint], full(&e.best)[joint]));
                }
            } else {
                let value = |q: &Joints| full(q)[joint];
                for e in self
                    .position
                    .refined_extremes_by(&value, None, true, false, false)
                {
                    p.insert(e.arc);
                }
            }
        }
        p
    }

    /// `P_i` with every extreme refined on the curve (the projection of
    /// [`TaskPreimage::projection`] refines positioning joints only where a
    /// decision can depend on them); for comparisons with an oracle.
    pub fn refined_projection(&self, joint: usize) -> ArcSet {
        let w = self.solver.w;
        if joint < w {
            let p = self.position.refined_projection(joint);
            if joint == 0 {
                p.rotated(self.phi)
            } else if joint == w - 1 {
                p.rotated(-self.solver.psi)
            } else {
                p
            }
        } else {
            self.wrist_projection(joint)
        }
    }

    /// [`joint_arcs`] over both wrist branches of the graph.
    fn joint_arcs(&self, i: usize, margin: Option<&dyn Fn(&Joints) -> f64>) -> ArcSet {
        let g = self.graph();
        joint_arcs(&g.vertices, &g.edges, i, margin)
    }
}

impl TaskPreimage for WristPreimage<'_> {
    fn reachable(&self) -> bool {
        self.position.reachable()
    }

    /// Positioning joints: the positioning arm's projection (refined extremes),
    /// shifted by the wrist centre's azimuth (joint 1) or the offset `psi`
    /// (the last positioning joint). Wrist joints: the graph's curve pieces on
    /// both branches.
    fn projection(&self, joint: usize) -> ArcSet {
        let w = self.solver.w;
        if joint < w {
            let p = self.position.projection(joint);
            if joint == 0 {
                p.rotated(self.phi)
            } else if joint == w - 1 {
                p.rotated(-self.solver.psi)
            } else {
                p
            }
        } else {
            // The curve pieces are an inner bound; refine where that can
            // change C2: the limit is not covered, but nearly.
            let coarse = self.joint_arcs(joint, None);
            let limit = self.solver.limits[joint];
            let uncovered = limit.width() - coarse.intersection(&ArcSet::from_arc(limit)).measure();
            if coarse.contains_arc(limit) || uncovered >= WRIST_REFINE_GAP {
                coarse
            } else {
                self.wrist_projection(joint)
            }
        }
    }

    fn base_angles_within_limits(&self, need_range: bool) -> ArcSet {
        let limits = &self.solver.limits;
        let margin = |theta: &Joints| -> f64 {
            theta[1..limits.len()]
                .iter()
                .zip(&limits[1..])
                .map(|(&t, a)| a.margin(t))
                .fold(f64::INFINITY, f64::min)
        };
        let mut t = self.joint_arcs(0, Some(&margin));
        if !need_range && !t.is_empty() {
            return ArcSet::full();
        }
        // The extremes of theta_1 on the feasible pieces, refined on the curve.
        let s = self.solver;
        for sigma in [1.0, -1.0] {
            let full = |p: &Joints| s.configuration(p, self.phi, &self.target, sigma);
            let value = |p: &Joints| p[0] + self.phi;
            let m = |p: &Joints| margin(&full(p));
            for e in self
                .position
                .refined_extremes_by(&value, Some(&m), true, false, false)
            {
                t.insert(e.arc);
            }
            // A feasible stretch between two infeasible vertices: where the
            // margin has a local maximum just below 0 on the graph, its
            // maximum on the curve is located; a non-negative one adds its
            // base angle.
            // Clamped to [-C1_WINDOW_MARGIN, 0]: only near-feasible maxima count.
            let lifted = |p: &Joints| margin(&full(p)).clamp(-C1_WINDOW_MARGIN, 0.0);
            for e in self
                .position
                .refined_extremes_by(&lifted, None, true, true, true)
            {
                if lifted(&e.best) >= 0.0 && lifted(&e.vertex) < 0.0 {
                    // The window's base angles, from one end through the
                    // best point to the other (one stretch of the curve).
                    let (a, b) = e.window_ends.unwrap_or((e.best, e.best));
                    t.insert(piece_arc(a[0] + self.phi, e.best[0] + self.phi));
                    t.insert(piece_arc(e.best[0] + self.phi, b[0] + self.phi));
                }
            }
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_kinematics::DhRobot;
    use std::f64::consts::PI;

    /// A 7R arm with an orthogonal spherical wrist, a wrist offset `d_5` and a
    /// tool offset.
    fn arm(limits: Vec<Arc>) -> Robot {
        let rows = [
            (85.0, 0.50, -0.29),
            (-53.0, 0.48, 0.0),
            (-89.0, 0.76, 0.05),
            (68.0, 0.55, 0.3),
            (90.0, 0.0, 0.4),
            (-90.0, 0.0, 0.0),
            (30.0, 0.05, 0.15),
        ];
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
            Robot::all_joints(7),
        )
        .expect("valid robot")
    }

    #[test]
    fn wrist_angles_reproduce_the_wrist_rotation_on_both_branches() {
        for (k, (s5, s6)) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)]
            .into_iter()
            .enumerate()
        {
            for t in 0..20 {
                let x = 0.37 * t as f64 + 0.1 * k as f64;
                let t5 = 2.9 * x.sin();
                let t6 = 0.1 + 2.9 * (0.5 + 0.5 * (1.7 * x).cos());
                let t7 = 3.0 * (2.3 * x).cos();
                let q = row_rotation(t5, s5 * PI / 2.0)
                    * row_rotation(t6, s6 * PI / 2.0)
                    * row_rotation(t7, 0.0);
                for sigma in [1.0, -1.0] {
                    let [a, b, c] = wrist_angles(&q, s5, s6, sigma);
                    let back = row_rotation(a, s5 * PI / 2.0)
                        * row_rotation(b, s6 * PI / 2.0)
                        * row_rotation(c, 0.0);
                    assert!((back - q).norm() < 1e-12, "sigma {sigma}: {back} vs {q}");
                    assert!(sigma * b.sin() >= 0.0);
                }
            }
        }
    }

    #[test]
    fn every_vertex_reaches_the_pose() {
        let robot = arm(vec![Arc::FULL; 7]);
        let solver = WristSolver::new(&robot).expect("spherical wrist");
        let kin = robot.kinematics();
        let mut found = 0;
        for k in 0..20 {
            let x = k as f64;
            let theta: Vec<f64> = (0..7)
                .map(|j| 3.0 * (1.3 * x + 0.7 * j as f64).sin())
                .collect();
            let t = kin.forward(&theta);
            // Into the ray frame of the end effector: rotate by -beta.
            let beta = t.translation.y.atan2(t.translation.x);
            let back = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -beta);
            let rot = back * t.rotation;
            let p = back * t.translation.vector;
            let pre = solver.at(p.x, p.z, &rot);
            assert!(pre.reachable(), "f(theta) is reachable");
            let g = pre.graph();
            assert_eq!(pre.manifold_count() % 2, 0);
            for v in &g.vertices {
                let f = kin.forward(&v[..7]);
                assert!((f.translation.vector - p).norm() < 1e-7, "position");
                assert!(f.rotation.angle_to(&rot) < 1e-7, "orientation");
            }
            found += g.vertices.len();
            // The generating configuration's base angle, shifted into the ray
            // frame, lies in the projection of joint 1.
            assert!(pre.projection(0).contains(theta[0] - beta));
        }
        assert!(found > 0);
    }

    #[test]
    fn too_many_joints_are_rejected_not_a_panic() {
        let rows = vec![
            DhJoint {
                alpha: 0.5,
                l: 0.3,
                d: 0.1
            };
            MAX_POSE_JOINTS + 1
        ];
        let n = rows.len();
        let robot = Robot::new(
            DhRobot::new(rows),
            TaskKind::SpatialPose,
            vec![Arc::FULL; n],
            Robot::all_joints(n),
        )
        .expect("valid robot");
        assert_eq!(
            PoseSolver::new(&robot).unwrap_err(),
            PoseError::JointCount(n)
        );
    }

    #[test]
    fn eight_joint_vertices_reach_the_pose() {
        let mut rows = arm(vec![Arc::FULL; 7]).kinematics().joints().to_vec();
        rows.insert(
            2,
            DhJoint {
                alpha: 0.7,
                l: 0.3,
                d: 0.1,
            },
        );
        let robot = Robot::new(
            DhRobot::new(rows),
            TaskKind::SpatialPose,
            vec![Arc::FULL; 8],
            Robot::all_joints(8),
        )
        .expect("valid robot");
        let solver = WristSolver::new(&robot).expect("spherical wrist");
        let kin = robot.kinematics();
        let theta: Vec<f64> = (0..8).map(|j| 2.0 * (0.9 * j as f64 + 0.3).sin()).collect();
        let t = kin.forward(&theta);
        let beta = t.translation.y.atan2(t.translation.x);
        let back = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -beta);
        let (rot, p) = (back * t.rotation, back * t.translation.vector);
        let pre = solver.at(p.x, p.z, &rot);
        assert!(pre.reachable());
        let g = pre.graph();
        assert!(!g.vertices.is_empty());
        for v in &g.vertices {
            let f = kin.forward(&v[..8]);
            assert!((f.translation.vector - p).norm() < 1e-7, "position");
            assert!(f.rotation.angle_to(&rot) < 1e-7, "orientation");
        }
    }

    #[test]
    fn orientation_samples_are_unit_deterministic_and_per_cell() {
        let a = orientation_samples(7, 3, 200);
        assert_eq!(a, orientation_samples(7, 3, 200));
        assert_ne!(a, orientation_samples(7, 4, 200));
        assert_ne!(a, orientation_samples(8, 3, 200));
        assert!(a.iter().all(|q| (q.norm() - 1.0).abs() < 1e-12));
        // Uniform on SO(3): the mean rotation matrix vanishes (E[R] = 0);
        // with 20000 samples each entry is within 4 standard errors 4/sqrt(3 N).
        let many = orientation_samples(1, 0, 20_000);
        let mean = many
            .iter()
            .fold(Matrix3::zeros(), |m, q| m + q.to_rotation_matrix().matrix())
            / many.len() as f64;
        assert!(mean.amax() < 4.0 / (3.0 * 20_000f64).sqrt(), "{mean}");
    }

    #[test]
    fn seven_joint_arms_without_a_spherical_wrist_take_the_general_route() {
        let wrist = PoseSolver::new(&arm(vec![Arc::FULL; 7])).expect("spherical wrist");
        assert!(!wrist.is_general());
        for (row, field) in [(5, "l"), (4, "alpha")] {
            let mut rows = arm(vec![Arc::FULL; 7]).kinematics().joints().to_vec();
            if field == "l" {
                rows[row].l = 0.1;
            } else {
                rows[row].alpha = 0.5;
            }
            let robot = Robot::new(
                DhRobot::new(rows),
                TaskKind::SpatialPose,
                vec![Arc::FULL; 7],
                Robot::all_joints(7),
            )
            .unwrap();
            // The wrist route still names the defect; the pose solver routes.
            let e = WristSolver::new(&robot).unwrap_err();
            assert!(
                e.to_string()
                    .starts_with(&format!("joint[{}].{field}: ", row + 1)),
                "{e}"
            );
            assert!(PoseSolver::new(&robot).expect("general route").is_general());
        }
    }

    #[test]
    fn eight_joint_arms_without_a_spherical_wrist_are_rejected_by_name() {
        let mut rows = arm(vec![Arc::FULL; 7]).kinematics().joints().to_vec();
        rows.insert(
            2,
            DhJoint {
                alpha: 0.7,
                l: 0.3,
                d: 0.1,
            },
        );
        rows[6].l = 0.1;
        let robot = Robot::new(
            DhRobot::new(rows),
            TaskKind::SpatialPose,
            vec![Arc::FULL; 8],
            Robot::all_joints(8),
        )
        .unwrap();
        let e = PoseSolver::new(&robot).unwrap_err();
        assert!(matches!(e, PoseError::GeneralRouteJoints { joints: 8, .. }));
        let msg = e.to_string();
        assert!(msg.starts_with("joint[7].l: "), "{msg}");
        assert!(msg.contains("covers 7 joints"), "{msg}");
    }
}
