//! Cross-sections of a spatial robot's workspaces: the `(r, z)` half-plane
//! through the joint-1 axis, which is all the estimator samples (DESIGN.md
//! section 3).
//!
//! A cell's colour is, averaged over its orientation samples (one for
//! position tasks), the share `|B_k| / 2 pi` of the full turn about joint 1
//! that is failure tolerant (left panel), and the share of samples that are
//! reachable (right; position tasks: 100% or nothing). The key decision: runs
//! of equal level along `z` within a column are drawn as one rectangle, each
//! reaching 0.75 px into the neighbours drawn after it, so anti-aliasing
//! leaves no hairlines.

use super::colour::{colour, level, LEVELS};
use super::frame::{ipx, mesh, px, series_labels, titled, Area, DrawResult, SCALE};
use super::legend::colour_bar;
use crate::number::short;
use ftw_spec::RobotSpec;
use ftw_workspace::WorkspaceMap;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use std::f64::consts::TAU;

/// Displayed size of a spatial figure (each half-plane is twice as tall as wide).
pub(crate) const HALF_PLANE_DISPLAY: (u32, u32) = (1200, 900);
/// [`HALF_PLANE_DISPLAY`] in drawing units.
pub(crate) const HALF_PLANE_SIZE: (u32, u32) =
    (HALF_PLANE_DISPLAY.0 * SCALE, HALF_PLANE_DISPLAY.1 * SCALE);
/// Width of the colour-bar column of a spatial figure, drawing units.
const HALF_PLANE_LEGEND_WIDTH: u32 = 240 * SCALE;

/// One cell of the half-plane with its shares, averaged over the cell's
/// orientation samples.
#[derive(Debug, Clone, Copy, PartialEq)]
struct CellShare {
    /// Column, along `r`: the cell spans `[col g, (col + 1) g]`.
    col: usize,
    /// Row, along `z`: the cell spans `z_lo + [row g, (row + 1) g]`.
    row: usize,
    /// Mean over the samples of `|B_k| / 2 pi`, the failure-tolerant share of
    /// the turn about joint 1.
    tolerant: f64,
    /// Share of the samples that are reachable with every joint free.
    reachable: f64,
}

/// The half-plane raster of a spatial workspace map.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct HalfPlane {
    cell_side: f64,
    /// Lower `z` edge of row 0.
    z_lo: f64,
    columns: usize,
    rows: usize,
    /// Every cell that has task points, ordered by column then row.
    cells: Vec<CellShare>,
}

impl HalfPlane {
    pub(crate) fn new(map: &WorkspaceMap) -> HalfPlane {
        let e = &map.estimate;
        let g = e.cell_side;
        /// Running sums of one cell: centre, tolerant shares, reachable samples, samples.
        #[derive(Clone, Copy)]
        struct Sums {
            r: f64,
            z: f64,
            tolerant: f64,
            reachable: f64,
            samples: usize,
        }
        let mut sums: Vec<Option<Sums>> = vec![None; e.cells];
        for p in map.points.iter().filter(|p| p.cell < e.cells) {
            let s = sums[p.cell].get_or_insert(Sums {
                r: p.r,
                z: p.z,
                tolerant: 0.0,
                reachable: 0.0,
                samples: 0,
            });
            s.tolerant += p.beta.measure() / TAU;
            if p.reachable {
                s.reachable += 1.0;
            }
            s.samples += 1;
        }
        let sums: Vec<Sums> = sums.into_iter().flatten().collect();
        let z_min = sums.iter().map(|s| s.z).fold(f64::INFINITY, f64::min);
        let z_lo = if z_min.is_finite() {
            z_min - 0.5 * g
        } else {
            0.0
        };
        let mut cells: Vec<CellShare> = sums
            .iter()
            .map(|s| CellShare {
                col: (s.r / g - 0.5).round().max(0.0) as usize,
                row: ((s.z - z_lo) / g - 0.5).round().max(0.0) as usize,
                tolerant: s.tolerant / s.samples as f64,
                reachable: s.reachable / s.samples as f64,
            })
            .collect();
        cells.sort_by_key(|c| (c.col, c.row));
        HalfPlane {
            cell_side: g,
            z_lo,
            columns: cells.iter().map(|c| c.col + 1).max().unwrap_or(0),
            rows: cells.iter().map(|c| c.row + 1).max().unwrap_or(0),
            cells,
        }
    }

    /// Rectangles of equal level: runs of cells along `z` within a column.
    /// Ordered by column, then `z`.
    fn rects(&self, value: impl Fn(&CellShare) -> f64) -> Vec<Rect> {
        let g = self.cell_side;
        let mut rects: Vec<Rect> = Vec::new();
        // The cell that ended the last rectangle, while it can still grow.
        let mut last: Option<(usize, usize)> = None;
        for c in &self.cells {
            let q = level(value(c));
            if q == 0 {
                last = None;
                continue;
            }
            let z1 = self.z_lo + (c.row + 1) as f64 * g;
            match rects.last_mut() {
                Some(r) if last == Some((c.col, c.row.wrapping_sub(1))) && r.level == q => {
                    r.z1 = z1;
                }
                _ => rects.push(Rect {
                    r0: c.col as f64 * g,
                    r1: (c.col + 1) as f64 * g,
                    z0: z1 - g,
                    z1,
                    level: q,
                }),
            }
            last = Some((c.col, c.row));
        }
        rects
    }
}

/// A rectangle `[r0, r1] x [z0, z1]` of the half-plane of one colour level.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    r0: f64,
    r1: f64,
    z0: f64,
    z1: f64,
    level: u32,
}

/// Draws the two cross-sections and the colour bar into `svg`.
pub(crate) fn draw_half_plane(
    svg: &mut String,
    spec: &RobotSpec,
    map: &WorkspaceMap,
    plane: &HalfPlane,
) -> DrawResult {
    let e = &map.estimate;
    let pose = spec.robot.task().has_orientation();
    let root = SVGBackend::with_string(svg, HALF_PLANE_SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let cells = format!(
        ": {} in r x {} in z, half-plane through the joint-1 axis",
        plane.columns, plane.rows
    );
    let root = titled(root, spec, e, &cells)?;
    let width = HALF_PLANE_SIZE.0 - HALF_PLANE_LEGEND_WIDTH;
    let (panels, legend) = root.split_horizontally(width);
    let (left, right) = panels.split_horizontally(width / 2);
    let reach = spec.robot.reach();
    let tolerant = plane.rects(|c| c.tolerant);
    let reachable = plane.rects(|c| c.reachable);
    half_plane_panel(&left, "Failure-tolerant workspace W_F", reach, &tolerant)?;
    half_plane_panel(&right, "Unrestricted workspace W_0", reach, &reachable)?;
    if pose {
        colour_bar(
            &legend,
            &[
                "W_F: share of the",
                "orientations (and turns",
                "about joint 1) that are",
                "failure tolerant",
                "W_0: share of",
                "orientations reached",
            ],
            &["white: none"],
        )?;
    } else {
        colour_bar(
            &legend,
            &[
                "share of the full turn",
                "about joint 1 that is",
                "failure tolerant",
            ],
            &["white: none", "W_0: a reachable cell", "has the full turn"],
        )?;
    }
    root.present()?;
    Ok(())
}

/// One cross-section: cells, reach semicircle, joint-1 axis, base origin.
fn half_plane_panel(area: &Area, caption: &str, reach: f64, rects: &[Rect]) -> DrawResult {
    let area = area.titled(caption, ("sans-serif", px(22)))?;
    let (margin, x_label, y_label) = (px(14), px(44), px(64));
    let (w, h) = area.dim_in_pixel();
    let plot_w = w.saturating_sub(2 * margin + y_label).max(1) as f64;
    let plot_h = h.saturating_sub(2 * margin + x_label).max(1) as f64;
    // At least r in [-pad, R + pad], z in [-R - pad, R + pad], at equal scales:
    // the spare width goes to the right (r < 0 is not in the half-plane), the
    // spare height to both ends.
    let pad = 0.06 * reach;
    let (r_lo, mut r_hi) = (-pad, reach + pad);
    let (mut z_lo, mut z_hi) = (-reach - pad, reach + pad);
    let per_metre = (plot_w / (r_hi - r_lo)).min(plot_h / (z_hi - z_lo));
    r_hi = r_lo + plot_w / per_metre;
    let spare = plot_h / per_metre - (z_hi - z_lo);
    z_lo -= 0.5 * spare;
    z_hi += 0.5 * spare;
    let mut chart = ChartBuilder::on(&area)
        .margin(margin)
        .x_label_area_size(x_label)
        .y_label_area_size(y_label)
        .build_cartesian_2d(r_lo..r_hi, z_lo..z_hi)?;
    mesh(&mut chart, "r (m)", "z (m)")?;
    // Each rectangle reaches 0.75 px past its upper and outer edges, into the
    // neighbours drawn after it, so anti-aliasing leaves no hairline between them.
    let overlap = f64::from(px(1)) * 0.75 / per_metre;
    chart.draw_series(rects.iter().map(|s| {
        let share = s.level as f64 / LEVELS;
        Rectangle::new(
            [(s.r0, s.z0), (s.r1 + overlap, s.z1 + overlap)],
            colour(share, true).filled(),
        )
    }))?;
    let grey = RGBColor(120, 120, 120);
    let semicircle: Vec<(f64, f64)> = (0..=180)
        .map(|k| {
            let a = (k as f64 / 180.0 - 0.5) * std::f64::consts::PI;
            (reach * a.cos(), reach * a.sin())
        })
        .collect();
    chart
        .draw_series(std::iter::once(DashedPathElement::new(
            semicircle,
            px(6),
            px(4),
            grey.stroke_width(px(1)),
        )))?
        .label(format!("reach R = {} m", short(reach, 4)))
        .legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + ipx(20), y)], grey.stroke_width(px(1)))
        });
    let axis = RGBColor(200, 30, 30);
    chart
        .draw_series(std::iter::once(DashedPathElement::new(
            vec![(0.0, z_lo), (0.0, z_hi)],
            px(10),
            px(4),
            axis.stroke_width(px(1) + 1),
        )))?
        .label("joint-1 axis (r = 0)")
        .legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + ipx(20), y)], axis.stroke_width(px(1) + 1))
        });
    chart
        .draw_series(std::iter::once(Circle::new(
            (0.0, 0.0),
            px(4),
            BLACK.filled(),
        )))?
        .label("base origin")
        .legend(|(x, y)| Circle::new((x + ipx(10), y), px(4), BLACK.filled()));
    series_labels(&mut chart)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_workspace::{Arc, ArcSet, PointResult, WorkspaceEstimate};
    use std::f64::consts::PI;

    /// A half-plane map of `cols x rows` cells, `samples` task points each,
    /// `point(col, row, k)` giving reachability and `B_k`.
    fn half_plane_map(
        cols: usize,
        rows: usize,
        samples: usize,
        point: impl Fn(usize, usize, usize) -> (bool, ArcSet),
    ) -> WorkspaceMap {
        let g = 0.5;
        let mut points = Vec::new();
        for i in 0..cols {
            for j in 0..rows {
                for k in 0..samples {
                    let (reachable, beta) = point(i, j, k);
                    points.push(PointResult {
                        cell: i * rows + j,
                        r: (i as f64 + 0.5) * g,
                        z: -1.0 + (j as f64 + 0.5) * g,
                        phi: 0.0,
                        reachable,
                        beta,
                    });
                }
            }
        }
        WorkspaceMap {
            estimate: WorkspaceEstimate {
                s_f: 0.0,
                s_0max: 0.0,
                ratio: 0.0,
                units: "m^3".into(),
                grid: 0.5,
                cell_side: g,
                cells: cols * rows,
                orientations: samples,
                task_points: cols * rows * samples,
            },
            points,
        }
    }

    #[test]
    fn half_plane_cells_average_their_samples() {
        // Cell (1, 2): sample 0 tolerant over a quarter turn, sample 1 over half
        // a turn, sample 2 unreachable; every other cell reachable, not tolerant.
        let map = half_plane_map(2, 4, 3, |i, j, k| match (i, j, k) {
            (1, 2, 0) => (true, ArcSet::from_arc(Arc::new(-0.25 * PI, 0.25 * PI))),
            (1, 2, 1) => (true, ArcSet::from_arc(Arc::new(0.0, PI))),
            (1, 2, 2) => (false, ArcSet::empty()),
            _ => (true, ArcSet::empty()),
        });
        let plane = HalfPlane::new(&map);
        assert_eq!((plane.columns, plane.rows, plane.cells.len()), (2, 4, 8));
        assert!((plane.z_lo + 1.0).abs() < 1e-12);
        let c = plane
            .cells
            .iter()
            .find(|c| (c.col, c.row) == (1, 2))
            .unwrap();
        assert!((c.tolerant - 0.25).abs() < 1e-12, "{c:?}");
        assert!((c.reachable - 2.0 / 3.0).abs() < 1e-12, "{c:?}");
        let tolerant = plane.rects(|c| c.tolerant);
        assert_eq!(tolerant.len(), 1);
        let t = tolerant[0];
        assert_eq!(t.level, (0.25 * LEVELS) as u32);
        assert!((t.r0 - 0.5).abs() < 1e-12 && (t.r1 - 1.0).abs() < 1e-12);
        assert!(t.z0.abs() < 1e-12 && (t.z1 - 0.5).abs() < 1e-12);
    }

    #[test]
    fn half_plane_runs_merge_along_z_within_a_column() {
        // Column 0 reachable in rows 0..3 and 4..6, column 1 in rows 0..6.
        let map = half_plane_map(2, 6, 1, |i, j, _| (i == 1 || j != 3, ArcSet::empty()));
        let rects = HalfPlane::new(&map).rects(|c| c.reachable);
        let spans: Vec<(usize, f64, f64)> = rects
            .iter()
            .map(|r| ((r.r0 / 0.5).round() as usize, r.z0, r.z1))
            .collect();
        assert_eq!(spans, vec![(0, -1.0, 0.5), (0, 1.0, 2.0), (1, -1.0, 2.0)]);
        assert!(rects.iter().all(|r| r.level == LEVELS as u32));
    }
}
