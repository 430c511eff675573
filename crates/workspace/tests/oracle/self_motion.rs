//! Limits of a test robot taken from a self-motion manifold (the designer's
//! seeding of DESIGN.md section 4), so that `W_F` is not empty: the planar and
//! the spatial comparisons draw their robots this way.
//!
//! A walk along the pre-image of `f(theta*)` by null-space steps of the task
//! Jacobian, each step corrected back onto the pre-image by the oracle's own
//! solve; each joint's range over the walk becomes its limit, cut to
//! `[60, 200]` degrees of width around `theta*_i`. Then `f(theta*)` satisfies C1
//! and, where no range was widened to 60 degrees, C2.

use super::ik::{ManyStartIk, REACH_TOL};
use super::param::Param;
use ftw_kinematics::{null_space_basis, DhRobot, TaskKind};
use ftw_workspace::Arc;
use nalgebra::DVector;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The limits of the walk from `star` (`theta*`) along its self-motion
/// manifold; `ik` solves towards `f(theta*)`. Draws the walk's direction and
/// length from `rng`.
pub(crate) fn limits_along_self_motion<I: ManyStartIk>(
    kin: &DhRobot,
    task: TaskKind,
    star: &[f64],
    ik: &I,
    rng: &mut ChaCha8Rng,
) -> Vec<Arc> {
    let n = star.len();
    let dor = n - task.dimension();
    let (min_w, max_w) = (60f64.to_radians(), 200f64.to_radians());
    let free = vec![Param::Free; n];
    let (mut lo, mut hi) = (star.to_vec(), star.to_vec());
    let mut theta = star.to_vec();
    let mut dir = DVector::<f64>::from_fn(n, |_, _| rng.gen_range(-1.0..1.0));
    // Walk until every joint has swept `min_w` (or for at most 1500 steps).
    let extra = rng.gen_range(0..60);
    let mut after = None;
    for step in 0..1500 {
        if after.is_none() && (0..n).all(|k| hi[k] - lo[k] >= min_w) {
            after = Some(step + extra);
        }
        if after == Some(step) {
            break;
        }
        let j = kin.task_jacobian(task, &theta);
        let basis = null_space_basis(&j, 1e-9);
        if basis.ncols() != dor {
            break;
        }
        // Keep heading the same way, with a little noise for DOR >= 2.
        let noise = DVector::<f64>::from_fn(n, |_, _| rng.gen_range(-0.3..0.3));
        let mut d = &basis * (basis.transpose() * (&dir + noise * (dor as f64 - 1.0)));
        if d.norm() < 1e-9 {
            break;
        }
        d.normalize_mut();
        let mut next: Vec<f64> = theta
            .iter()
            .zip(d.iter())
            .map(|(t, s)| t + 0.04 * s)
            .collect();
        if ik.solve(&free, &mut next) > REACH_TOL {
            break;
        }
        // Keep the walk's angles continuous (the solve adds increments only).
        theta = next;
        dir = d;
        for k in 0..n {
            lo[k] = lo[k].min(theta[k]);
            hi[k] = hi[k].max(theta[k]);
        }
    }
    (0..n)
        .map(|k| {
            let (mut a, mut b) = (lo[k], hi[k]);
            if b - a > max_w {
                // A window of width max_w inside [a, b] holding theta*_k.
                let start = (star[k] - 0.5 * max_w).clamp(a, b - max_w);
                a = start;
                b = start + max_w;
            }
            if b - a < min_w {
                let c = 0.5 * (a + b);
                a = c - 0.5 * min_w;
                b = c + 0.5 * min_w;
            }
            Arc::new(a, b)
        })
        .collect()
}
