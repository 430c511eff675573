//! Top views of a planar robot's workspaces: the polar raster of the
//! estimator's ray, drawn as annular sectors.
//!
//! The estimator's map holds, for every cell of the ray and every orientation
//! sample `k`, the set `B_k` of base rotations for which the rotated point is
//! failure tolerant. Rotating the ray by `beta` sweeps the plane, so the top
//! view is a polar raster: cell `i` (radii `[i g, (i + 1) g]`) times [`BINS`]
//! angle bins. A bin's value is the share of orientation samples whose `B_k`
//! covers it (the covered fraction of the bin, so arc ends are anti-aliased);
//! in the unrestricted panel it is the share of reachable samples. The key
//! decision: runs of equal level are drawn as annular-sector polygons, merged
//! across cells where they repeat, so a uniform annulus is one polygon.

use super::colour::{colour, level, LEVELS};
use super::frame::{ipx, mesh, px, series_labels, titled, Area, DrawResult, SCALE};
use super::legend::draw_legend;
use crate::number::short;
use ftw_spec::RobotSpec;
use ftw_workspace::WorkspaceMap;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use std::f64::consts::TAU;

/// Angle bins of the raster (2 degrees each).
pub(crate) const BINS: usize = 180;
/// Displayed size of the figure, pixels.
pub(crate) const DISPLAY: (u32, u32) = (1500, 800);
/// Canvas size in drawing units.
pub(crate) const SIZE: (u32, u32) = (DISPLAY.0 * SCALE, DISPLAY.1 * SCALE);
/// Width of the legend column, drawing units.
const LEGEND_WIDTH: u32 = 200 * SCALE;

/// The polar raster of a workspace map.
pub(crate) struct Raster {
    cell_side: f64,
    cells: usize,
    /// Failure-tolerant share, `cells x BINS`.
    tolerant: Vec<f64>,
    /// Reachable share per cell (every rotation is reachable alike).
    reachable: Vec<f64>,
}

impl Raster {
    pub(crate) fn new(map: &WorkspaceMap) -> Raster {
        let e = &map.estimate;
        let weight = 1.0 / e.orientations.max(1) as f64;
        let width = TAU / BINS as f64;
        let mut tolerant = vec![0.0; e.cells * BINS];
        let mut reachable = vec![0.0; e.cells];
        for p in map.points.iter().filter(|p| p.cell < e.cells) {
            if p.reachable {
                reachable[p.cell] += weight;
            }
            let row = &mut tolerant[p.cell * BINS..(p.cell + 1) * BINS];
            for &(a, b) in p.beta.intervals() {
                let first = ((a / width).floor() as usize).min(BINS - 1);
                let last = ((b / width).ceil() as usize).clamp(first + 1, BINS);
                for (j, value) in row.iter_mut().enumerate().take(last).skip(first) {
                    let lo = a.max(j as f64 * width);
                    let hi = b.min((j + 1) as f64 * width);
                    if hi > lo {
                        *value += weight * (hi - lo) / width;
                    }
                }
            }
        }
        Raster {
            cell_side: e.cell_side,
            cells: e.cells,
            tolerant,
            reachable,
        }
    }
}

/// An annular sector `[r0, r1] x [bin0, bin1)` of one colour level.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sector {
    r0: f64,
    r1: f64,
    bin0: usize,
    bin1: usize,
    level: u32,
}

/// Sectors of equal level, merged along the angle within a cell and along the
/// radius across cells (so a uniform annulus is one polygon, without seams).
fn sectors(cells: usize, cell_side: f64, value: impl Fn(usize, usize) -> f64) -> Vec<Sector> {
    let mut done = Vec::new();
    let mut open: Vec<Sector> = Vec::new();
    for i in 0..cells {
        let (r0, r1) = (i as f64 * cell_side, (i + 1) as f64 * cell_side);
        let mut runs = Vec::new();
        let mut j = 0;
        while j < BINS {
            let q = level(value(i, j));
            let start = j;
            while j < BINS && level(value(i, j)) == q {
                j += 1;
            }
            if q > 0 {
                runs.push((start, j, q));
            }
        }
        let mut next = Vec::with_capacity(runs.len());
        for (bin0, bin1, q) in runs {
            match open
                .iter()
                .position(|s| s.bin0 == bin0 && s.bin1 == bin1 && s.level == q)
            {
                Some(k) => {
                    let mut s = open.swap_remove(k);
                    s.r1 = r1;
                    next.push(s);
                }
                None => next.push(Sector {
                    r0,
                    r1,
                    bin0,
                    bin1,
                    level: q,
                }),
            }
        }
        done.append(&mut open);
        open = next;
    }
    done.append(&mut open);
    done
}

/// The polygon of a sector; a full ring is one polygon whose outer and inner
/// loops run in opposite senses (its seam edges cancel).
///
/// `overlap` (metres) widens the sector outward and counter-clockwise: the
/// sectors are drawn inner first and counter-clockwise, so each overlap is
/// covered by its neighbour, and anti-aliasing leaves no hairline between
/// sectors that touch.
fn polygon(s: &Sector, overlap: f64) -> Vec<(f64, f64)> {
    let width = TAU / BINS as f64;
    let steps = s.bin1 - s.bin0;
    let r1 = s.r1 + overlap;
    let stretch = if steps == BINS {
        0.0
    } else {
        (overlap / r1).min(0.5 * width)
    };
    let angle = |k: usize| (s.bin0 + k) as f64 * width + if k == steps { stretch } else { 0.0 };
    let mut points: Vec<(f64, f64)> = (0..=steps)
        .map(|k| (r1 * angle(k).cos(), r1 * angle(k).sin()))
        .collect();
    if s.r0 > 0.0 {
        points.extend(
            (0..=steps)
                .rev()
                .map(|k| (s.r0 * angle(k).cos(), s.r0 * angle(k).sin())),
        );
    } else {
        points.push((0.0, 0.0));
    }
    points
}

/// Draws the two top views and the legend into `svg`.
pub(crate) fn draw(
    svg: &mut String,
    spec: &RobotSpec,
    map: &WorkspaceMap,
    raster: &Raster,
) -> DrawResult {
    let e = &map.estimate;
    let pose = spec.robot.task().has_orientation();
    let root = SVGBackend::with_string(svg, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let root = titled(root, spec, e, "")?;

    let (panels, legend) = root.split_horizontally(SIZE.0 - LEGEND_WIDTH);
    let (left, right) = panels.split_horizontally((SIZE.0 - LEGEND_WIDTH) / 2);
    let reach = spec.robot.reach();
    let tolerant = sectors(raster.cells, raster.cell_side, |i, j| {
        raster.tolerant[i * BINS + j]
    });
    let reachable = sectors(raster.cells, raster.cell_side, |i, _| raster.reachable[i]);
    panel(
        &left,
        "Failure-tolerant workspace W_F",
        reach,
        &tolerant,
        pose,
    )?;
    panel(
        &right,
        "Unrestricted workspace W_0",
        reach,
        &reachable,
        pose,
    )?;
    draw_legend(&legend, pose)?;
    root.present()?;
    Ok(())
}

/// One top view: sectors, reach circle, base.
fn panel(area: &Area, caption: &str, reach: f64, sectors: &[Sector], pose: bool) -> DrawResult {
    let area = area.titled(caption, ("sans-serif", px(22)))?;
    let (margin, x_label, y_label) = (px(14), px(44), px(64));
    let (w, h) = area.dim_in_pixel();
    let plot_w = w.saturating_sub(2 * margin + y_label).max(1) as f64;
    let plot_h = h.saturating_sub(2 * margin + x_label).max(1) as f64;
    // Equal scales on both axes: the longer side gets the wider range.
    let half = 1.06 * reach;
    let (hx, hy) = if plot_w >= plot_h {
        (half * plot_w / plot_h, half)
    } else {
        (half, half * plot_h / plot_w)
    };
    let mut chart = ChartBuilder::on(&area)
        .margin(margin)
        .x_label_area_size(x_label)
        .y_label_area_size(y_label)
        .build_cartesian_2d(-hx..hx, -hy..hy)?;
    mesh(&mut chart, "x (m)", "y (m)")?;
    let overlap = 2.0 * hx / plot_w * f64::from(px(1)) * 0.75;
    let mut order: Vec<&Sector> = sectors.iter().collect();
    order.sort_by(|a, b| a.r0.total_cmp(&b.r0).then(a.bin0.cmp(&b.bin0)));
    chart.draw_series(order.into_iter().map(|s| {
        let share = s.level as f64 / LEVELS;
        Polygon::new(polygon(s, overlap), colour(share, pose).filled())
    }))?;
    let circle: Vec<(f64, f64)> = (0..=360)
        .map(|k| {
            let a = k as f64 * TAU / 360.0;
            (reach * a.cos(), reach * a.sin())
        })
        .collect();
    chart
        .draw_series(std::iter::once(DashedPathElement::new(
            circle,
            px(6),
            px(4),
            RGBColor(120, 120, 120).stroke_width(px(1)),
        )))?
        .label(format!("reach R = {} m", short(reach, 4)))
        .legend(|(x, y)| {
            PathElement::new(
                vec![(x, y), (x + ipx(20), y)],
                RGBColor(120, 120, 120).stroke_width(px(1)),
            )
        });
    chart.draw_series(std::iter::once(Circle::new(
        (0.0, 0.0),
        px(4),
        BLACK.filled(),
    )))?;
    series_labels(&mut chart)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_annulus_is_one_sector() {
        let s = sectors(10, 0.1, |i, _| if (3..7).contains(&i) { 1.0 } else { 0.0 });
        assert_eq!(s.len(), 1);
        let s = s[0];
        assert!((s.r0 - 0.3).abs() < 1e-12 && (s.r1 - 0.7).abs() < 1e-12);
        assert_eq!((s.bin0, s.bin1, s.level), (0, BINS, LEVELS as u32));
    }

    #[test]
    fn runs_split_by_level() {
        let s = sectors(1, 1.0, |_, j| if j < 90 { 0.5 } else { 0.0 });
        assert_eq!(s.len(), 1);
        assert_eq!((s[0].bin0, s[0].bin1), (0, 90));
    }
}
