//! Boundary-located quadrature: the cell sum of DESIGN.md section 3 with the
//! boundary of `W_F` (and of the reachable workspace) located inside the cells
//! it crosses.
//!
//! The plain midpoint sum misclassifies whole cells along a boundary, an `O(g)`
//! error whose sign depends on where the boundary falls between centres. Here,
//! along each ray (one per orientation sample for pose tasks), every pair of
//! neighbouring centres whose state differs (reachable or not; `B` empty or
//! not) brackets a boundary point, which bisection locates to `1e-9 g`. A cell
//! holding boundary points is cut there and each piece `[a, b]` contributes
//! `((a + b) / 2) |B((a + b) / 2)| (b - a)`: exact for a piecewise constant
//! `|B|`, and of second order elsewhere. The orientation stays on its uniform
//! periodic samples, where the midpoint rule converges fast for a smooth
//! integrand.
//!
//! A state change that goes and comes back between two centres is not seen
//! (as on the plain grid). This is an opt-in estimate for accuracy studies; the
//! designer's fitness uses the plain sum that DESIGN.md fixes.

use crate::estimator::{
    check_planar, classify_point, EstimatorError, EstimatorSettings, PlanarGrid, Solver,
};
use crate::robot::Robot;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// Bisection steps for a boundary point: the bracket `g` shrinks below `1e-9 g`.
const LOCATE_STEPS: usize = 30;

/// Sizes from the boundary-located quadrature.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RefinedEstimate {
    /// Failure-tolerant workspace size `S_F`.
    pub s_f: f64,
    /// Unrestricted workspace size `S_0max`.
    pub s_0max: f64,
    /// `S_F / S_0max`.
    pub ratio: f64,
    /// Boundary points located (over all rays).
    pub boundary_points: usize,
    /// Pre-images computed in all (centres, bisection steps, pieces).
    pub task_points: usize,
}

/// State of a task point: reachable at all, and in `W_F` for some rotation.
fn state(reachable: bool, measure: f64) -> (bool, bool) {
    (reachable, measure > 0.0)
}

/// `S_F` and `S_0max` by the boundary-located quadrature.
pub fn estimate_refined(
    robot: &Robot,
    settings: &EstimatorSettings,
) -> Result<RefinedEstimate, EstimatorError> {
    check_planar(robot, settings)?;
    let grid = PlanarGrid::new(robot, settings);
    let solver = Solver::new(robot)?;
    let n_phi = grid.phis.len();
    let g = grid.cell_side;
    let w_phi = if robot.task().has_orientation() {
        TAU / n_phi as f64
    } else {
        1.0
    };
    let value = |r: f64, phi: f64| {
        let (reach, beta) = classify_point(&solver, r, phi);
        (reach, beta.measure())
    };
    // One ray per orientation sample, in parallel; each returns
    // (S_F part, S_0max part, boundary points, pre-images).
    let rays: Vec<(f64, f64, usize, usize)> = grid
        .phis
        .par_iter()
        .map(|&phi| {
            let centres: Vec<(bool, f64)> =
                (0..grid.cells).map(|c| value(grid.r(c), phi)).collect();
            let mut evals = grid.cells;
            // Boundary points between neighbouring centres, by bisection.
            let mut cuts: Vec<Vec<f64>> = vec![Vec::new(); grid.cells];
            let mut located = 0;
            for c in 0..grid.cells.saturating_sub(1) {
                let (s0, s1) = (
                    state(centres[c].0, centres[c].1),
                    state(centres[c + 1].0, centres[c + 1].1),
                );
                for which in 0..2 {
                    let pick = |s: (bool, bool)| if which == 0 { s.0 } else { s.1 };
                    if pick(s0) == pick(s1) {
                        continue;
                    }
                    let (mut lo, mut hi) = (grid.r(c), grid.r(c + 1));
                    for _ in 0..LOCATE_STEPS {
                        let mid = 0.5 * (lo + hi);
                        let v = value(mid, phi);
                        evals += 1;
                        if pick(state(v.0, v.1)) == pick(s0) {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    let x = 0.5 * (lo + hi);
                    located += 1;
                    // The point belongs to the cell whose extent holds it.
                    let owner = if x < grid.r(c) + 0.5 * g { c } else { c + 1 };
                    cuts[owner].push(x);
                }
            }
            let (mut f, mut z) = (0.0, 0.0);
            for c in 0..grid.cells {
                let r_c = grid.r(c);
                if cuts[c].is_empty() {
                    let (reach, m) = centres[c];
                    f += r_c * g * m;
                    if reach {
                        z += r_c * g * TAU;
                    }
                    continue;
                }
                let mut edges = vec![r_c - 0.5 * g];
                let mut inner = cuts[c].clone();
                inner.sort_by(f64::total_cmp);
                edges.extend(inner);
                edges.push(r_c + 0.5 * g);
                for w in edges.windows(2) {
                    let (a, b) = (w[0], w[1]);
                    if b <= a {
                        continue;
                    }
                    let mid = 0.5 * (a + b);
                    let (reach, m) = value(mid, phi);
                    evals += 1;
                    f += mid * (b - a) * m;
                    if reach {
                        z += mid * (b - a) * TAU;
                    }
                }
            }
            (f * w_phi, z * w_phi, located, evals)
        })
        .collect();
    let (mut s_f, mut s_0max, mut boundary_points, mut task_points) = (0.0, 0.0, 0, 0);
    for (f, z, b, e) in rays {
        s_f += f;
        s_0max += z;
        boundary_points += b;
        task_points += e;
    }
    Ok(RefinedEstimate {
        s_f,
        s_0max,
        ratio: if s_0max > 0.0 { s_f / s_0max } else { 0.0 },
        boundary_points,
        task_points,
    })
}
