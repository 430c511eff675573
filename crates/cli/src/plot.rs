//! `--plot`: top views of a planar robot's failure-tolerant and unrestricted
//! workspaces, side by side, as SVG.
//!
//! The estimator's map holds, for every cell of the ray and every orientation
//! sample `k`, the set `B_k` of base rotations for which the rotated point is
//! failure tolerant. Rotating the ray by `beta` sweeps the plane, so the top view
//! is a polar raster: cell `i` (radii `[i g, (i + 1) g]`) times `BINS` angle
//! bins. A bin's value is the share of orientation samples whose `B_k` covers it
//! (the covered fraction of the bin, so arc ends are anti-aliased); in the
//! unrestricted panel it is the share of reachable samples. Runs of equal value
//! are drawn as annular-sector polygons, merged across cells where they repeat.

use anyhow::{bail, Context};
use ftw_spec::RobotSpec;
use ftw_workspace::WorkspaceMap;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use std::f64::consts::TAU;
use std::path::Path;

/// Angle bins of the raster (2 degrees each).
const BINS: usize = 180;
/// Distinct colour levels; runs of bins with the same level become one polygon.
const LEVELS: f64 = 64.0;
/// Displayed size of the figure, pixels.
const DISPLAY: (u32, u32) = (1500, 800);
/// The drawing is made at this multiple of the displayed size and scaled down
/// by the SVG `viewBox`: the backend rounds coordinates to whole units, and
/// finer units keep circles round.
const SCALE: u32 = 2;
/// Canvas size in drawing units.
const SIZE: (u32, u32) = (DISPLAY.0 * SCALE, DISPLAY.1 * SCALE);
/// Width of the legend column, drawing units.
const LEGEND_WIDTH: u32 = 200 * SCALE;

/// A length given in displayed pixels, in drawing units.
fn px(v: u32) -> u32 {
    v * SCALE
}

/// As [`px`], signed.
fn ipx(v: i32) -> i32 {
    v * SCALE as i32
}

/// Fails early for robots this module cannot draw.
pub fn check_plottable(spec: &RobotSpec, path: &Path) -> anyhow::Result<()> {
    if !spec.robot.task().is_planar() {
        bail!(
            "--plot: only planar robots can be plotted, this one is {}",
            spec.robot.task()
        );
    }
    if path.as_os_str().is_empty() {
        bail!("--plot: the file name is empty");
    }
    Ok(())
}

/// The polar raster of a workspace map.
struct Raster {
    cell_side: f64,
    cells: usize,
    /// Failure-tolerant share, `cells x BINS`.
    tolerant: Vec<f64>,
    /// Reachable share per cell (every rotation is reachable alike).
    reachable: Vec<f64>,
}

impl Raster {
    fn new(map: &WorkspaceMap) -> Raster {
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

fn level(value: f64) -> u32 {
    (value.clamp(0.0, 1.0) * LEVELS).round() as u32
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

/// Interpolates the colour ramp at `t` in `[0, 1]`.
fn ramp(stops: &[(u8, u8, u8)], t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
    let k = (t.floor() as usize).min(stops.len() - 2);
    let f = t - k as f64;
    let mix = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
    let (a, b) = (stops[k], stops[k + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Viridis, reversed (light = few samples, dark = all): readable on white.
const VIRIDIS_R: [(u8, u8, u8); 9] = [
    (253, 231, 37),
    (160, 218, 57),
    (74, 193, 109),
    (31, 161, 135),
    (39, 127, 142),
    (54, 92, 141),
    (70, 51, 127),
    (68, 1, 84),
    (40, 0, 50),
];
/// Position tasks: white to a deep blue, so partly covered bins read as edges.
const BLUE: [(u8, u8, u8); 2] = [(255, 255, 255), (33, 84, 160)];

/// The colour of a share, by task kind.
fn colour(share: f64, pose: bool) -> RGBColor {
    if pose {
        ramp(&VIRIDIS_R, share)
    } else {
        ramp(&BLUE, share)
    }
}

/// Writes the two-panel SVG.
pub fn write_svg(path: &Path, spec: &RobotSpec, map: &WorkspaceMap) -> anyhow::Result<()> {
    let raster = Raster::new(map);
    let mut svg = String::new();
    draw(&mut svg, spec, map, &raster).map_err(|e| anyhow::anyhow!("drawing failed: {e}"))?;
    // Display at DISPLAY; the viewBox keeps the drawing units.
    let (from, to) = (
        format!("width=\"{}\" height=\"{}\"", SIZE.0, SIZE.1),
        format!("width=\"{}\" height=\"{}\"", DISPLAY.0, DISPLAY.1),
    );
    let svg = svg.replacen(&from, &to, 1);
    std::fs::write(path, svg).with_context(|| "cannot write the file".to_string())?;
    Ok(())
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn draw(svg: &mut String, spec: &RobotSpec, map: &WorkspaceMap, raster: &Raster) -> DrawResult {
    let e = &map.estimate;
    let pose = spec.robot.task().has_orientation();
    let root = SVGBackend::with_string(svg, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let name = spec.name.as_deref().unwrap_or("robot");
    let title = format!(
        "{name}: S_F = {} {u}, S_0max = {} {u}, ratio {:.2}%",
        crate::short(e.s_f, 5),
        crate::short(e.s_0max, 5),
        100.0 * e.ratio,
        u = e.units,
    );
    let root = root.titled(&title, ("sans-serif", px(30)).into_font().color(&BLACK))?;
    let mut subtitle = format!(
        "{}, {} joints, reach {} m; grid {} (cell side {} m, {} cells)",
        spec.robot.task(),
        spec.robot.dof(),
        crate::short(spec.robot.reach(), 6),
        e.grid,
        crate::short(e.cell_side, 4),
        e.cells
    );
    if pose {
        subtitle.push_str(&format!(", {} orientations per cell", e.orientations));
    }
    let root = root.titled(
        &subtitle,
        ("sans-serif", px(18))
            .into_font()
            .color(&RGBColor(90, 90, 90)),
    )?;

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
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", px(15)))
        .axis_desc_style(("sans-serif", px(17)))
        .light_line_style(RGBColor(245, 245, 245))
        .bold_line_style(RGBColor(225, 225, 225))
        .x_label_formatter(&|v| crate::short(*v, 3))
        .y_label_formatter(&|v| crate::short(*v, 3))
        .draw()?;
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
        .label(format!("reach R = {} m", crate::short(reach, 4)))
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
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(200, 200, 200))
        .legend_area_size(px(28))
        .margin(px(8))
        .label_font(("sans-serif", px(14)))
        .draw()?;
    Ok(())
}

/// The colour bar (pose tasks: share of orientation samples) or a swatch
/// (position tasks: in or out).
fn draw_legend(area: &Area, pose: bool) -> DrawResult {
    let h = area.dim_in_pixel().1 as i32;
    let text = |size: i32| ("sans-serif", ipx(size)).into_font().color(&BLACK);
    let outline = BLACK.stroke_width(px(1));
    if pose {
        let (x0, x1) = (ipx(30), ipx(62));
        let (top, bottom) = (ipx(90), h - ipx(110));
        area.draw_text("share of", &text(16), (x0 - ipx(6), top - ipx(58)))?;
        area.draw_text("orientations", &text(16), (x0 - ipx(6), top - ipx(38)))?;
        let steps = 100;
        let y = |t: f64| bottom - ((bottom - top) as f64 * t).round() as i32;
        for k in 0..steps {
            let (t0, t1) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
            let c = colour((k as f64 + 0.5) / steps as f64, true);
            // One unit taller than its share, so that no background shows between steps.
            area.draw(&Rectangle::new([(x0, y(t1) - 1), (x1, y(t0))], c.filled()))?;
        }
        area.draw(&Rectangle::new([(x0, top), (x1, bottom)], outline))?;
        for pct in [0, 25, 50, 75, 100] {
            let yp = y(f64::from(pct) / 100.0);
            area.draw(&PathElement::new(
                vec![(x1, yp), (x1 + ipx(6), yp)],
                outline,
            ))?;
            area.draw_text(&format!("{pct}%"), &text(15), (x1 + ipx(10), yp - ipx(7)))?;
        }
        area.draw_text("white: none", &text(14), (x0 - ipx(6), bottom + ipx(24)))?;
    } else {
        let (x0, y0) = (ipx(24), h / 2 - ipx(40));
        let (sw, sh) = (ipx(28), ipx(20));
        area.draw(&Rectangle::new(
            [(x0, y0), (x0 + sw, y0 + sh)],
            colour(1.0, false).filled(),
        ))?;
        area.draw(&Rectangle::new([(x0, y0), (x0 + sw, y0 + sh)], outline))?;
        area.draw_text("in the workspace", &text(15), (x0 + ipx(38), y0 + ipx(3)))?;
        let y1 = y0 + ipx(40);
        area.draw(&Rectangle::new([(x0, y1), (x0 + sw, y1 + sh)], outline))?;
        area.draw_text("outside", &text(15), (x0 + ipx(38), y1 + ipx(3)))?;
    }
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

    #[test]
    fn ramp_hits_its_ends() {
        assert_eq!(ramp(&BLUE, 0.0), RGBColor(255, 255, 255));
        assert_eq!(ramp(&BLUE, 1.0), RGBColor(33, 84, 160));
        assert_eq!(ramp(&VIRIDIS_R, 1.0), RGBColor(40, 0, 50));
    }
}
