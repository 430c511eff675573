//! The self-motion-manifold seeder of DESIGN.md section 4, for spatial
//! positioning robots.
//!
//! A seeded chromosome starts from random feasible kinematics (axes not
//! nearly parallel: `|alpha_i| >= MIN_TWIST`; links not tiny:
//! `l_i >= MIN_LENGTH`), picks a random reachable point away from the
//! workspace boundary (the forward kinematics of a random configuration whose
//! position Jacobian is well conditioned), computes every self-motion manifold
//! of that point and sets each joint's limits to the range that joint sweeps
//! on the manifold with the largest ranges (`lo_1 = -hi_1` keeps half the
//! width of joint 1's range, since S_F does not depend on where joint 1's
//! range sits). The chosen point then satisfies C1 and C2, so seeded designs
//! have a non-empty failure-tolerant workspace in practice.
//!
//! Planar robots are not handled here yet (their pre-image solver does not
//! expose the manifolds); [`ManifoldSeeder::seed`] falls back to uniform
//! samples for them and says so in its documentation.

use crate::chromosome::Chromosome;
use crate::genes::{GeneRole, GeneSpace};
use crate::rng::uniform;
use crate::seeding::Seeder;
use ftw_kinematics::TaskKind;
use ftw_workspace::spatial::SpatialSolver;
use ftw_workspace::{Arc, Robot, TaskPreimage};
use nalgebra::DMatrix;
use rand_chacha::ChaCha20Rng;
use std::f64::consts::{PI, TAU};

/// Smallest twist |alpha_i| of a seeded design (radians): nearly parallel
/// axes make the 3R sub-problem degenerate.
pub const MIN_TWIST: f64 = 10.0 * PI / 180.0;
/// Smallest link length of a seeded design, as a share of the gene's range.
pub const MIN_LENGTH: f64 = 0.1;
/// Smallest `sigma_min(J_pos) / R` of the chosen configuration: keeps the
/// point away from the workspace boundary (where the Jacobian is singular).
pub const MIN_CONDITIONING: f64 = 0.05;
/// Attempts per seeded chromosome before it falls back to a uniform sample.
pub const ATTEMPTS: usize = 50;

/// Seeds from self-motion-manifold critical points (DESIGN.md section 4).
#[derive(Debug, Clone, Copy, Default)]
pub struct ManifoldSeeder;

impl Seeder for ManifoldSeeder {
    /// For spatial-position spaces, chromosomes whose limits span the widest
    /// self-motion manifold of a random reachable point; for other task kinds
    /// (and after [`ATTEMPTS`] failed attempts) uniform samples.
    fn seed(&self, space: &GeneSpace, count: usize, rng: &mut ChaCha20Rng) -> Vec<Chromosome> {
        (0..count)
            .map(|_| {
                if space.task() == TaskKind::SpatialPosition {
                    for _ in 0..ATTEMPTS {
                        if let Some(c) = seed_one(space, rng) {
                            return c;
                        }
                    }
                }
                space.sample_uniform(rng)
            })
            .collect()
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
    let jac = kin.task_jacobian(TaskKind::SpatialPosition, &theta);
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
    let solver = SpatialSolver::new(&free).ok()?;
    let pre = solver.at(p.x.hypot(p.y), p.z);
    let manifolds = pre.manifolds();
    let widest = manifolds.iter().max_by(|a, b| {
        let wa: f64 = a.ranges.iter().map(|r| r.measure()).sum();
        let wb: f64 = b.ranges.iter().map(|r| r.measure()).sum();
        wa.total_cmp(&wb)
    })?;
    if !pre.reachable() {
        return None;
    }
    // Limits from the manifold's ranges (the largest arc of each).
    let range_of = |j: usize| -> Arc {
        widest.ranges[j]
            .arcs()
            .into_iter()
            .max_by(|a, b| a.width().total_cmp(&b.width()))
            .unwrap_or(Arc::point(theta[j]))
    };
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
    fn limit_pairs_stay_inside_the_gene_range() {
        for (start, width) in [(0.0, 1.0), (3.0, 6.0), (6.0, 6.2), (1.0, 0.0)] {
            let (lo, hi) = limit_pair(Arc::from_start_width(start, width));
            assert!(lo >= -TAU && hi <= TAU && lo <= hi, "{lo} {hi}");
            assert!((hi - lo - Arc::from_start_width(start, width).width()).abs() < 1e-12);
        }
    }
}
