//! From the estimator's task points to plottable grids (pure functions, no
//! Python): the `(r, z)` half-plane of a spatial workspace and the `(x, y)`
//! plane of a planar one.

use ftw_workspace::WorkspaceMap;
use std::f64::consts::TAU;

/// A workspace on a regular grid: `tolerant[i * x.len() + j]` and
/// `reachable[...]` belong to the point `(x[j], y[i])`.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// `"r-z"` (spatial: the half-plane through the joint-1 axis) or `"x-y"` (planar).
    pub kind: &'static str,
    /// Column centres, metres.
    pub x: Vec<f64>,
    /// Row centres, metres.
    pub y: Vec<f64>,
    /// Failure-tolerant share, row-major `y.len() x x.len()`.
    pub tolerant: Vec<f64>,
    /// Reachable share, same layout.
    pub reachable: Vec<f64>,
    /// Cell side, metres.
    pub cell_side: f64,
}

impl Grid {
    /// `(x_min, x_max, y_min, y_max)` of the cell edges (matplotlib's `extent`).
    pub fn extent(&self) -> (f64, f64, f64, f64) {
        let h = 0.5 * self.cell_side;
        let first_last = |v: &[f64]| match (v.first(), v.last()) {
            (Some(a), Some(b)) => (a - h, b + h),
            _ => (0.0, 0.0),
        };
        let (x0, x1) = first_last(&self.x);
        let (y0, y1) = first_last(&self.y);
        (x0, x1, y0, y1)
    }
}

/// The half-plane of a spatial map. A cell's value is, averaged over its
/// orientation samples, the share `|B(c)| / 2 pi` of the full turn about
/// joint 1 that is failure tolerant, and the share of samples reachable.
pub fn half_plane(map: &WorkspaceMap) -> Grid {
    let g = map.estimate.cell_side;
    let z_lo = map.points.iter().map(|p| p.z).fold(f64::INFINITY, f64::min) - 0.5 * g;
    let col = |r: f64| (r / g - 0.5).round().max(0.0) as usize;
    let row = |z: f64| ((z - z_lo) / g - 0.5).round().max(0.0) as usize;
    let cols = map.points.iter().map(|p| col(p.r) + 1).max().unwrap_or(0);
    let rows = map.points.iter().map(|p| row(p.z) + 1).max().unwrap_or(0);
    let mut tolerant = vec![0.0; rows * cols];
    let mut reachable = vec![0.0; rows * cols];
    let mut samples = vec![0usize; rows * cols];
    for p in &map.points {
        let k = row(p.z) * cols + col(p.r);
        tolerant[k] += p.beta.measure() / TAU;
        if p.reachable {
            reachable[k] += 1.0;
        }
        samples[k] += 1;
    }
    for k in 0..rows * cols {
        if samples[k] > 0 {
            tolerant[k] /= samples[k] as f64;
            reachable[k] /= samples[k] as f64;
        }
    }
    Grid {
        kind: "r-z",
        x: (0..cols).map(|i| (i as f64 + 0.5) * g).collect(),
        y: (0..rows).map(|j| z_lo + (j as f64 + 0.5) * g).collect(),
        tolerant,
        reachable,
        cell_side: g,
    }
}

/// The plane of a planar map, sampled at the cell side: the point `(x, y)`
/// lies in cell `floor(|(x, y)| / g)` of the ray turned by `beta =
/// atan2(y, x)`; its value is the share of the cell's orientation samples
/// whose `B_k` holds `beta`, and the share that is reachable.
pub fn plane(map: &WorkspaceMap) -> Grid {
    let e = &map.estimate;
    let g = e.cell_side;
    let n = 2 * e.cells;
    let half = e.cells as f64 * g;
    let centres: Vec<f64> = (0..n).map(|k| -half + (k as f64 + 0.5) * g).collect();
    let mut by_cell: Vec<Vec<usize>> = vec![Vec::new(); e.cells];
    for (k, p) in map.points.iter().enumerate() {
        if p.cell < e.cells {
            by_cell[p.cell].push(k);
        }
    }
    let mut tolerant = vec![0.0; n * n];
    let mut reachable = vec![0.0; n * n];
    for (i, &y) in centres.iter().enumerate() {
        for (j, &x) in centres.iter().enumerate() {
            let r = x.hypot(y);
            let cell = (r / g).floor() as usize;
            let Some(samples) = by_cell.get(cell).filter(|s| !s.is_empty()) else {
                continue;
            };
            let beta = y.atan2(x).rem_euclid(TAU);
            let (mut t, mut q) = (0usize, 0usize);
            for &k in samples {
                let p = &map.points[k];
                q += usize::from(p.reachable);
                let covered = p
                    .beta
                    .intervals()
                    .iter()
                    .any(|&(a, b)| a <= beta && beta <= b);
                t += usize::from(covered);
            }
            // Counts, then one division: a share of every sample is exactly 1.
            tolerant[i * n + j] = t as f64 / samples.len() as f64;
            reachable[i * n + j] = q as f64 / samples.len() as f64;
        }
    }
    Grid {
        kind: "x-y",
        x: centres.clone(),
        y: centres,
        tolerant,
        reachable,
        cell_side: g,
    }
}
