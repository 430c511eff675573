//! The self-motion-manifold seeder of DESIGN.md section 4, for spatial
//! positioning robots and planar robots with one degree of redundancy.
//!
//! A seeded chromosome starts from random feasible kinematics (axes not
//! nearly parallel: `|alpha_i| >= MIN_TWIST`; links not tiny:
//! `l_i >= MIN_LENGTH`; for spatial arms with `DOR >= 2`, a share
//! [`SPECIAL_SHARE`] with one row exactly coaxial or intersecting), picks a
//! random reachable point away from the workspace boundary (the forward
//! kinematics of a random configuration whose task Jacobian is well
//! conditioned; for pose tasks its rows mix metres and radians, and the same
//! bound is applied), computes every self-motion manifold
//! of that point and sets each joint's limits to the range that joint sweeps
//! on the manifold with the largest ranges (`lo_1 = -hi_1` keeps half the
//! width of joint 1's range, since S_F does not depend on where joint 1's
//! range sits). The chosen point then satisfies C1 and C2, so seeded designs
//! have a non-empty failure-tolerant workspace in practice.
//!
//! Planar robots (positioning and pose, `DOR = 1`) take the same steps with
//! the planar pre-image: kinematics with no tiny links (a fixed total length
//! is restored by the repair), a configuration whose task Jacobian is well
//! conditioned, and the manifolds traced by [`PlanarPreimage::manifolds`];
//! their limits are then shrunk about the range's centre ([`PLANAR_SHRINK`])
//! so that the point is inside W_F rather than on its boundary.
//! Spatial pose arms with `DOR = 1` (7 joints, either route of the 6D
//! estimator) take them with the pose pre-image, each joint's range read
//! from the manifold's vertices, and the planar shrink.
//! Arms with `DOR >= 2` in the plane or in 6D (manifolds are surfaces) get
//! uniform samples.

use crate::chromosome::Chromosome;
use crate::genes::{GeneRole, GeneSpace};
use crate::rng::uniform;
use crate::seeding::Seeder;
use ftw_kinematics::TaskKind;
use ftw_workspace::arc::wrap_signed;
use ftw_workspace::spatial::SpatialSolver;
use ftw_workspace::{
    Arc, ArcSet, PlanarManifold, PlanarPreimage, PlanarSolver, PoseSolver, Robot, TaskPreimage,
};
use nalgebra::{DMatrix, UnitQuaternion, Vector3};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha20Rng;
use rayon::prelude::*;
use std::f64::consts::{PI, TAU};
use std::sync::atomic::{AtomicBool, Ordering};

/// Smallest twist |alpha_i| of a seeded design (radians): nearly parallel
/// axes make the 3R sub-problem degenerate.
pub const MIN_TWIST: f64 = 10.0 * PI / 180.0;
/// Smallest link length of a seeded design, as a share of the gene's range.
pub const MIN_LENGTH: f64 = 0.1;
/// Smallest `sigma_min(J_task) / R` of the chosen configuration: keeps the
/// point away from the workspace boundary (where the Jacobian is singular).
pub const MIN_CONDITIONING: f64 = 0.05;
/// Share of the seeded spatial designs with two or more degrees of redundancy
/// that get one row of special geometry ([`special_row`]): the literature's
/// 5-joint optimum has joints 1 and 2 coaxial, and a uniform sample or the
/// floors above never give an exact zero.
pub const SPECIAL_SHARE: f64 = 0.25;
/// Attempts per seeded chromosome before it falls back to a uniform sample.
pub const ATTEMPTS: usize = 50;

/// Seeds from self-motion-manifold critical points (DESIGN.md section 4).
#[derive(Debug, Clone, Copy, Default)]
pub struct ManifoldSeeder;

impl Seeder for ManifoldSeeder {
    /// For spatial-position spaces and planar spaces with one degree of
    /// redundancy, chromosomes whose limits span the widest self-motion
    /// manifold of a random reachable point; for other spaces (and after
    /// [`ATTEMPTS`] failed attempts) uniform samples.
    fn seed(&self, space: &GeneSpace, count: usize, rng: &mut ChaCha20Rng) -> Vec<Chromosome> {
        seed_until(space, count, rng, None)
    }
}

/// [`ManifoldSeeder`] that gives up its manifold search once `stop` is
/// raised (a cancelled farm job): the rest of the population is uniform
/// samples, which cost nothing. While the flag stays down it seeds exactly
/// as [`ManifoldSeeder`] does.
#[derive(Debug, Clone)]
pub struct StoppableManifoldSeeder {
    stop: std::sync::Arc<AtomicBool>,
}

impl StoppableManifoldSeeder {
    /// Seeds until `stop` is raised.
    pub fn new(stop: std::sync::Arc<AtomicBool>) -> StoppableManifoldSeeder {
        StoppableManifoldSeeder { stop }
    }
}

impl Seeder for StoppableManifoldSeeder {
    fn seed(&self, space: &GeneSpace, count: usize, rng: &mut ChaCha20Rng) -> Vec<Chromosome> {
        seed_until(space, count, rng, Some(&self.stop))
    }
}

/// The seeding loop of both seeders.
fn seed_until(
    space: &GeneSpace,
    count: usize,
    rng: &mut ChaCha20Rng,
    stop: Option<&AtomicBool>,
) -> Vec<Chromosome> {
    let stopped = || stop.is_some_and(|s| s.load(Ordering::Relaxed));
    let one = |rng: &mut ChaCha20Rng| {
        if ManifoldSeeder::supports(space) && !stopped() {
            for _ in 0..ATTEMPTS {
                if let Some(c) = seed_one(space, rng) {
                    return c;
                }
            }
        }
        space.sample_uniform(rng)
    };
    if space.task() == TaskKind::SpatialPose && ManifoldSeeder::supports(space) {
        // An attempt costs a pose pre-image: milliseconds on the
        // spherical-wrist route, up to a few tenths of a second on the
        // general one (20 general 7R seeds: 2.0 s on 2 threads). Each
        // chromosome draws from its own stream, seeded by the next `u64` of
        // `rng`, so they are made in parallel and the population does not
        // depend on the thread count.
        let seeds: Vec<u64> = (0..count).map(|_| rng.next_u64()).collect();
        return seeds
            .par_iter()
            .map(|&s| one(&mut ChaCha20Rng::seed_from_u64(s)))
            .collect();
    }
    (0..count).map(|_| one(rng)).collect()
}

impl ManifoldSeeder {
    /// True when [`ManifoldSeeder::seed`] seeds `space` from manifolds (and
    /// does not fall back to uniform samples): spatial positioning, and planar
    /// and spatial pose tasks with one degree of redundancy.
    pub fn supports(space: &GeneSpace) -> bool {
        match space.task() {
            TaskKind::SpatialPosition => true,
            TaskKind::PlanarPosition | TaskKind::PlanarPose => {
                space.joints() == space.task().dimension() + 1
            }
            TaskKind::SpatialPose => space.joints() == space.task().dimension() + 1,
        }
    }
}

/// One attempt: `None` when the drawn kinematics, point or manifolds do not
/// qualify.
fn seed_one(space: &GeneSpace, rng: &mut ChaCha20Rng) -> Option<Chromosome> {
    let mut c = space.sample_uniform(rng);
    // Feasible kinematics: free twists away from 0, free lengths not tiny.
    for (g, v) in space.genes().iter().zip(c.genes.iter_mut()) {
        if !g.is_free() {
            continue;
        }
        match g.role {
            GeneRole::Alpha(_) if v.abs() < MIN_TWIST => {
                let mag = uniform(rng, MIN_TWIST, g.hi.abs().max(g.lo.abs()).max(MIN_TWIST));
                *v = if *v < 0.0 { -mag } else { mag }.clamp(g.lo, g.hi);
            }
            GeneRole::Length(_) => {
                let floor = g.lo + MIN_LENGTH * (g.hi - g.lo);
                if *v < floor {
                    *v = uniform(rng, floor, g.hi);
                }
            }
            _ => {}
        }
    }
    if space.task() == TaskKind::SpatialPosition
        && space.joints() >= space.task().dimension() + 2
        && uniform(rng, 0.0, 1.0) < SPECIAL_SHARE
    {
        special_row(space, &mut c.genes, rng);
    }
    space.repair(&mut c.genes);
    let robot = space.decode(&c.genes).ok()?;
    let free = Robot::new(
        robot.kinematics().clone(),
        robot.task(),
        vec![Arc::FULL; robot.dof()],
        robot.failure_prone().to_vec(),
    )
    .ok()?;
    let n = free.dof();
    let theta: Vec<f64> = (0..n).map(|_| uniform(rng, -PI, PI)).collect();
    let kin = free.kinematics();
    let jac = kin.task_jacobian(space.task(), &theta);
    let svd = DMatrix::from(jac).svd(false, false);
    let sigma_min = svd
        .singular_values
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    if sigma_min < MIN_CONDITIONING * free.reach() {
        return None;
    }
    let p = kin.forward(&theta).translation.vector;
    // The largest arc of each joint's range on a manifold.
    let largest = |ranges: &[ArcSet], j: usize| -> Arc {
        ranges[j]
            .arcs()
            .into_iter()
            .max_by(|a, b| a.width().total_cmp(&b.width()))
            .unwrap_or(Arc::point(theta[j]))
    };
    let limits: Vec<Arc> = if space.task() == TaskKind::SpatialPose {
        pose_manifold_limits(&free, &theta)?
    } else if space.task().is_planar() {
        let m = planar_widest_manifold(&free, &theta)?;
        let full: Vec<Arc> = (0..n).map(|j| largest(&m.ranges, j)).collect();
        interior_limits(&full, &m.points)?
    } else {
        let solver = SpatialSolver::new(&free).ok()?;
        let pre = solver.at(p.x.hypot(p.y), p.z);
        if !pre.reachable() {
            return None;
        }
        let ranges = pre
            .manifolds()
            .into_iter()
            .map(|m| m.ranges)
            .max_by(|a, b| total_width(a).total_cmp(&total_width(b)))?;
        (0..n).map(|j| largest(&ranges, j)).collect()
    };
    let range_of = |j: usize| limits[j];
    for (g, v) in space.genes().iter().zip(c.genes.iter_mut()) {
        if !g.is_free() {
            continue;
        }
        match g.role {
            GeneRole::Upper(0) => *v = 0.5 * range_of(0).width(),
            GeneRole::Lower(j) | GeneRole::Upper(j) => {
                let (lo, hi) = limit_pair(range_of(j));
                *v = if matches!(g.role, GeneRole::Lower(_)) {
                    lo
                } else {
                    hi
                };
            }
            _ => {}
        }
    }
    Some(c)
}

/// Makes one random row `k < n` (linking joints `k` and `k + 1`) special,
/// where its genes are free and their ranges hold 0: coaxial axes
/// (`alpha_k = 0, l_k = 0`) or, with equal odds, axes that meet (`l_k = 0`).
fn special_row(space: &GeneSpace, genes: &mut [f64], rng: &mut ChaCha20Rng) {
    let rows = space.joints() - 1;
    let k = ((uniform(rng, 0.0, 1.0) * rows as f64) as usize).min(rows - 1);
    let coaxial = uniform(rng, 0.0, 1.0) < 0.5;
    for (g, v) in space.genes().iter().zip(genes.iter_mut()) {
        let zero_ok = g.is_free() && g.lo <= 0.0 && g.hi >= 0.0;
        match g.role {
            GeneRole::Length(j) if j == k && zero_ok => *v = 0.0,
            GeneRole::Alpha(j) if j == k && coaxial && zero_ok => *v = 0.0,
            _ => {}
        }
    }
}

/// The sum of the joints' range widths: what "the manifold with the largest
/// joint ranges" compares.
fn total_width(ranges: &[ArcSet]) -> f64 {
    ranges.iter().map(ArcSet::measure).sum()
}

/// The widest self-motion manifold of the task point of `theta` (planar arm,
/// `DOR = 1`), in the ray frame of the point.
fn planar_widest_manifold(free: &Robot, theta: &[f64]) -> Option<PlanarManifold> {
    let p = free.kinematics().forward(theta).translation.vector;
    let heading = p.y.atan2(p.x);
    // The orientation relative to the ray (ignored by positioning tasks).
    let phi = wrap_signed(theta.iter().sum::<f64>() - heading);
    let solver = PlanarSolver::new(free);
    let pre: PlanarPreimage<'_> = solver.at(p.x.hypot(p.y), phi);
    if !pre.reachable() {
        return None;
    }
    pre.manifolds()?
        .into_iter()
        .max_by(|a, b| total_width(&a.ranges).total_cmp(&total_width(&b.ranges)))
}

/// The limits of a seeded spatial-pose design (`DOR = 1`): the joint ranges
/// of the widest self-motion manifold of the pose `f(theta)`, shrunk about
/// their centres as for planar arms ([`interior_limits`]).
///
/// The pose is turned about the base axis into the ray frame, `x' = R_z(-psi)
/// f(theta)` with `psi = atan2(y, x)`; only joint 1's range moves, by `-psi`,
/// and only its width is used. Each joint's range on a manifold is taken from
/// the manifold's vertices ([`vertex_range`]).
fn pose_manifold_limits(free: &Robot, theta: &[f64]) -> Option<Vec<Arc>> {
    let n = free.dof();
    let pose = free.kinematics().forward(theta);
    let p = pose.translation.vector;
    let psi = p.y.atan2(p.x);
    let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -psi);
    let rot = turn * pose.rotation;
    let solver = PoseSolver::new(free).ok()?;
    let pre = solver.at(p.x.hypot(p.y), p.z, &rot);
    if !pre.reachable() {
        return None;
    }
    let (ranges, points) = pre
        .manifolds()
        .into_iter()
        .map(|vertices| {
            let points: Vec<Vec<f64>> = vertices.iter().map(|q| q[..n].to_vec()).collect();
            let ranges: Vec<Arc> = (0..n).map(|j| vertex_range(&points, j)).collect();
            (ranges, points)
        })
        .max_by(|a, b| {
            let width = |r: &[Arc]| r.iter().map(|a| a.width()).sum::<f64>();
            width(&a.0).total_cmp(&width(&b.0))
        })?;
    interior_limits(&ranges, &points)
}

/// The range joint `j` sweeps over a manifold's vertices `points`: the
/// circle less the largest gap between the sorted angles, `[theta_(k+1),
/// theta_k + 2 pi]` where `theta_(k+1) - theta_k` is the largest gap.
fn vertex_range(points: &[Vec<f64>], j: usize) -> Arc {
    let mut angles: Vec<f64> = points.iter().map(|q| q[j].rem_euclid(TAU)).collect();
    angles.sort_by(f64::total_cmp);
    let Some(&first) = angles.first() else {
        return Arc::point(0.0);
    };
    // The wrap-around gap, from the last angle to the first one a turn on.
    let mut gap = (first + TAU - angles[angles.len() - 1], first);
    for w in angles.windows(2) {
        if w[1] - w[0] > gap.0 {
            gap = (w[1] - w[0], w[1]);
        }
    }
    Arc::from_start_width(gap.1, TAU - gap.0)
}

/// Shares of a manifold's joint ranges tried as planar limits, largest first.
///
/// Limits equal to the whole ranges (DESIGN.md section 4 as written) put the
/// chosen point on the boundary of W_F: each range ends where the joint's
/// projection ends, and for planar arms the conditions that end tightens in
/// opposite directions often meet at that point only (measured: 29 of 40
/// seeded 3R designs and 21 of 40 4R pose designs with S_F > 0 at grid 0.04,
/// none of the others above 1e-4 even at grid 0.005). Limits shrunk about
/// the range's centre leave C2 with slack; with a manifold configuration
/// strictly inside every shrunk limit, C1 has slack too, so a neighbourhood
/// of the point is in W_F.
pub const PLANAR_SHRINK: [f64; 3] = [0.9, 0.75, 0.5];

/// The first limits of [`PLANAR_SHRINK`] with a configuration of `points`
/// strictly inside the limits of joints 2..n (joint 1 only needs its width:
/// a rotation of the point shifts `theta_1`); `None` if no share has one.
fn interior_limits(full: &[Arc], points: &[Vec<f64>]) -> Option<Vec<Arc>> {
    PLANAR_SHRINK.iter().find_map(|&share| {
        let limits: Vec<Arc> = full
            .iter()
            .map(|a| {
                let w = share * a.width();
                Arc::from_start_width(a.start() + 0.5 * (a.width() - w), w)
            })
            .collect();
        points
            .iter()
            .any(|q| (1..q.len()).all(|i| limits[i].margin(q[i]) > 0.0))
            .then_some(limits)
    })
}

/// `[lo, hi]` inside `[-2 pi, 2 pi]` for an arc: `lo` in `[-pi, pi)`, shifted
/// down a turn when the arc would end past `2 pi`.
fn limit_pair(a: Arc) -> (f64, f64) {
    let mut lo = ftw_workspace::arc::wrap_signed(a.start());
    let mut hi = lo + a.width();
    if hi > TAU {
        lo -= TAU;
        hi -= TAU;
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{stream, Purpose};
    use crate::seeding::UniformSeeder;
    use ftw_workspace::{estimate, EstimatorSettings};

    #[test]
    fn seeded_spatial_designs_have_positive_fitness() {
        // DESIGN.md section 4: the chosen point satisfies C1 and C2, so a
        // seeded design has S_F > 0 in practice (the literature reports none
        // at 0). Measured here on 12 seeds at a coarse grid.
        let space = GeneSpace::new(4, TaskKind::SpatialPosition).unwrap();
        let mut rng = stream(7, 0, Purpose::Seeding);
        let seeds = ManifoldSeeder.seed(&space, 12, &mut rng);
        let settings = EstimatorSettings {
            grid: 0.04,
            ..EstimatorSettings::for_task(TaskKind::SpatialPosition)
        };
        let positive = seeds
            .iter()
            .filter(|c| {
                let robot = space.decode(&c.genes).unwrap();
                estimate(&robot, &settings).is_ok_and(|e| e.s_f > 0.0)
            })
            .count();
        println!("{positive} of 12 seeded designs have S_F > 0 at grid 0.04");
        assert!(
            positive >= 10,
            "{positive} of 12 seeded designs have S_F > 0"
        );
    }

    #[test]
    fn seeding_gives_coaxial_and_intersecting_designs_that_evaluate() {
        // Issue 14: the seeding does not rule out special geometry; such
        // designs evaluate (the literature's 5-joint optimum has joints 1
        // and 2 coaxial).
        let space = GeneSpace::new(5, TaskKind::SpatialPosition).unwrap();
        let mut rng = stream(3, 0, Purpose::Seeding);
        let seeds = ManifoldSeeder.seed(&space, 40, &mut rng);
        let settings = EstimatorSettings {
            grid: 0.1,
            ..EstimatorSettings::for_task(TaskKind::SpatialPosition)
        };
        let (mut coaxial, mut meeting) = (0, 0);
        for c in &seeds {
            let robot = space.decode(&c.genes).unwrap();
            let rows = robot.kinematics().joints();
            let special = rows[..4].iter().any(|r| r.l == 0.0);
            coaxial += usize::from(rows[..4].iter().any(|r| r.l == 0.0 && r.alpha == 0.0));
            meeting += usize::from(rows[..4].iter().any(|r| r.l == 0.0 && r.alpha != 0.0));
            if special {
                let e = estimate(&robot, &settings).expect("a special design evaluates");
                assert!(e.s_f >= 0.0 && e.s_f <= e.s_0max);
            }
        }
        println!("{coaxial} coaxial and {meeting} intersecting of 40 seeded designs");
        assert!(
            coaxial > 0 && meeting > 0,
            "{coaxial} coaxial, {meeting} intersecting"
        );
    }

    /// How many of `seeds` (of `space`) have S_F > 0 under `settings`.
    fn positive(space: &GeneSpace, seeds: &[Chromosome], settings: &EstimatorSettings) -> usize {
        seeds
            .iter()
            .filter(|c| {
                let robot = space.decode(&c.genes).unwrap();
                estimate(&robot, settings).is_ok_and(|e| e.s_f > 0.0)
            })
            .count()
    }

    /// Seeded designs of a planar space with S_F > 0 at grid 0.04, out of `count`.
    fn planar_positive(space: &GeneSpace, count: usize) -> usize {
        assert!(ManifoldSeeder::supports(space));
        let mut rng = stream(7, 0, Purpose::Seeding);
        let seeds = ManifoldSeeder.seed(space, count, &mut rng);
        positive(space, &seeds, &EstimatorSettings::for_task(space.task()))
    }

    #[test]
    fn seeded_planar_position_designs_have_positive_fitness() {
        // Case 1 of DESIGN.md section 8: 3R, total length 3.
        let space = GeneSpace::new(3, TaskKind::PlanarPosition)
            .unwrap()
            .with_total_length(3.0)
            .unwrap();
        let positive = planar_positive(&space, 40);
        println!("{positive} of 40 seeded planar 3R designs have S_F > 0 at grid 0.04");
        // 37 of 40 measured; the others have S_F > 0 only below the cell size.
        assert!(positive >= 34, "{positive} of 40");
    }

    #[test]
    fn seeded_planar_pose_designs_have_positive_fitness() {
        // Case 4 of DESIGN.md section 8: 4R pose, total length 4.
        let space = GeneSpace::new(4, TaskKind::PlanarPose)
            .unwrap()
            .with_total_length(4.0)
            .unwrap();
        let positive = planar_positive(&space, 40);
        println!("{positive} of 40 seeded planar 4R pose designs have S_F > 0 at grid 0.04");
        // 33 of 40 measured; the others have S_F > 0 only below the cell size.
        assert!(positive >= 30, "{positive} of 40");
    }

    /// The case 6 space: a 7R pose arm whose last three joints are an
    /// orthogonal spherical wrist (fixed), everything else free.
    fn spherical_wrist_space() -> GeneSpace {
        let fixed = [
            ("joint[5].alpha", PI / 2.0),
            ("joint[5].l", 0.0),
            ("joint[6].alpha", -PI / 2.0),
            ("joint[6].l", 0.0),
            ("joint[6].d", 0.0),
            ("joint[7].alpha", 0.0),
        ];
        fixed.iter().fold(
            GeneSpace::new(7, TaskKind::SpatialPose).unwrap(),
            |space, &(name, v)| space.fix(name, v).unwrap(),
        )
    }

    #[test]
    fn seeded_spatial_pose_designs_have_positive_fitness() {
        // Case 6 of DESIGN.md section 8 (7R pose, DOR 1) with a spherical
        // wrist: seeded designs against uniform ones. At grid 0.1 with 10
        // orientations, 4 of the 12 seeded designs read 0 that are positive
        // at grid 0.04 with 40; grid 0.04 with 20 is the compromise.
        let space = spherical_wrist_space();
        assert!(ManifoldSeeder::supports(&space));
        let settings = EstimatorSettings {
            grid: 0.04,
            orientations: 20,
            ..EstimatorSettings::for_task(TaskKind::SpatialPose)
        };
        let count = |seeds: &[Chromosome]| positive(&space, seeds, &settings);
        let seeded = count(&ManifoldSeeder.seed(&space, 12, &mut stream(7, 0, Purpose::Seeding)));
        let uniform = count(&UniformSeeder.seed(&space, 12, &mut stream(7, 0, Purpose::Seeding)));
        println!("S_F > 0: {seeded} of 12 seeded, {uniform} of 12 uniform spherical-wrist designs");
        // 11 of 12 seeded and none of the uniform ones measured.
        assert!(
            seeded >= 9 && seeded > uniform,
            "{seeded} seeded, {uniform} uniform"
        );
    }

    #[test]
    fn pose_seeding_does_not_depend_on_the_thread_count_or_the_chunks() {
        // Spatial-pose chromosomes are made in parallel, each from its own
        // stream; seed-study makes them in chunks of the same stream.
        let space = spherical_wrist_space();
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| ManifoldSeeder.seed(&space, 6, &mut stream(5, 0, Purpose::Seeding)))
        };
        let one = on(1);
        assert_eq!(one, on(3));
        let mut rng = stream(5, 0, Purpose::Seeding);
        let mut chunked = ManifoldSeeder.seed(&space, 2, &mut rng);
        chunked.extend(ManifoldSeeder.seed(&space, 4, &mut rng));
        assert_eq!(one, chunked);
    }

    #[test]
    fn vertex_ranges_leave_out_the_largest_gap() {
        let pts = |a: &[f64]| a.iter().map(|&t| vec![t]).collect::<Vec<_>>();
        // Across the wrap: -0.5 .. 0.5 through 0.
        let r = vertex_range(&pts(&[0.5, -0.5, 0.0, 0.25]), 0);
        assert!((r.width() - 1.0).abs() < 1e-12 && r.margin(0.0) > 0.0 && r.margin(3.0) < 0.0);
        // Not across it.
        let r = vertex_range(&pts(&[1.0, 2.0, 1.5]), 0);
        assert!((r.width() - 1.0).abs() < 1e-12 && r.margin(1.5) > 0.0);
        // One vertex: a point.
        assert_eq!(vertex_range(&pts(&[2.0]), 0).width(), 0.0);
    }

    #[test]
    fn dor2_arms_fall_back_to_uniform() {
        for (n, task) in [(4, TaskKind::PlanarPosition), (8, TaskKind::SpatialPose)] {
            let space = GeneSpace::new(n, task).unwrap();
            assert!(!ManifoldSeeder::supports(&space));
            let a = ManifoldSeeder.seed(&space, 3, &mut stream(1, 0, Purpose::Seeding));
            let b = UniformSeeder.seed(&space, 3, &mut stream(1, 0, Purpose::Seeding));
            assert_eq!(a, b);
        }
    }

    #[test]
    fn limit_pairs_stay_inside_the_gene_range() {
        for (start, width) in [(0.0, 1.0), (3.0, 6.0), (6.0, 6.2), (1.0, 0.0)] {
            let (lo, hi) = limit_pair(Arc::from_start_width(start, width));
            assert!(lo >= -TAU && hi <= TAU && lo <= hi, "{lo} {hi}");
            assert!((hi - lo - Arc::from_start_width(start, width).width()).abs() < 1e-12);
        }
    }
}
