//! `--plot`: the failure-tolerant and the unrestricted workspace of a robot,
//! side by side, as SVG.
//!
//! Planar robots get top views. The estimator's map holds, for every cell of
//! the ray and every orientation sample `k`, the set `B_k` of base rotations for
//! which the rotated point is failure tolerant. Rotating the ray by `beta` sweeps
//! the plane, so the top view is a polar raster: cell `i` (radii
//! `[i g, (i + 1) g]`) times `BINS` angle bins. A bin's value is the share of
//! orientation samples whose `B_k` covers it (the covered fraction of the bin, so
//! arc ends are anti-aliased); in the unrestricted panel it is the share of
//! reachable samples. Runs of equal value are drawn as annular-sector polygons,
//! merged across cells where they repeat.
//!
//! Spatial robots get cross-sections of the `(r, z)` half-plane through the
//! joint-1 axis, which is all the estimator samples (DESIGN.md section 3). A
//! cell's colour is, averaged over its orientation samples (one for position
//! tasks), the share `|B_k| / 2 pi` of the full turn about joint 1 that is
//! failure tolerant (left), and the share of samples that are reachable
//! (right; position tasks: 100% or nothing). Runs of equal value along `z` are
//! drawn as one rectangle.

use anyhow::{bail, Context};
use ftw_spec::RobotSpec;
use ftw_workspace::{WorkspaceEstimate, WorkspaceMap};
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

/// Fails early, before the computation, for a plot that cannot be written.
/// Every task kind can be drawn (planar: top views, spatial: half-plane
/// cross-sections), so only the file name is checked.
pub fn check_plottable(_spec: &RobotSpec, path: &Path) -> anyhow::Result<()> {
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

/// Writes the two-panel SVG: top views (planar robots) or half-plane
/// cross-sections (spatial robots).
pub fn write_svg(path: &Path, spec: &RobotSpec, map: &WorkspaceMap) -> anyhow::Result<()> {
    let mut svg = String::new();
    let (size, display) = if spec.robot.task().is_planar() {
        let raster = Raster::new(map);
        draw(&mut svg, spec, map, &raster).map_err(|e| anyhow::anyhow!("drawing failed: {e}"))?;
        (SIZE, DISPLAY)
    } else {
        let plane = HalfPlane::new(map);
        draw_half_plane(&mut svg, spec, map, &plane)
            .map_err(|e| anyhow::anyhow!("drawing failed: {e}"))?;
        (HALF_PLANE_SIZE, HALF_PLANE_DISPLAY)
    };
    // Display at `display`; the viewBox keeps the drawing units.
    let (from, to) = (
        format!("width=\"{}\" height=\"{}\"", size.0, size.1),
        format!("width=\"{}\" height=\"{}\"", display.0, display.1),
    );
    let svg = svg.replacen(&from, &to, 1);
    std::fs::write(path, svg).with_context(|| "cannot write the file".to_string())?;
    Ok(())
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// The title (robot name and sizes) and the subtitle (robot and grid, then
/// `cells`, which follows the cell count), both centred above the panels.
fn titled<'a>(
    root: Area<'a>,
    spec: &RobotSpec,
    e: &WorkspaceEstimate,
    cells: &str,
) -> Result<Area<'a>, Box<dyn std::error::Error>> {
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
        "{}, {} joints, reach {} m; grid {} (cell side {} m, {} cells{cells})",
        spec.robot.task(),
        spec.robot.dof(),
        crate::short(spec.robot.reach(), 6),
        e.grid,
        crate::short(e.cell_side, 4),
        e.cells
    );
    if spec.robot.task().has_orientation() {
        subtitle.push_str(&format!(", {} orientations per cell", e.orientations));
    }
    let root = root.titled(
        &subtitle,
        ("sans-serif", px(18))
            .into_font()
            .color(&RGBColor(90, 90, 90)),
    )?;
    Ok(root)
}

fn draw(svg: &mut String, spec: &RobotSpec, map: &WorkspaceMap, raster: &Raster) -> DrawResult {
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

/// A vertical colour bar of the share ramp, 0% to 100%, with `caption` lines
/// above it and `notes` below.
fn colour_bar(area: &Area, caption: &[&str], notes: &[&str]) -> DrawResult {
    let h = area.dim_in_pixel().1 as i32;
    let text = |size: i32| ("sans-serif", ipx(size)).into_font().color(&BLACK);
    let outline = BLACK.stroke_width(px(1));
    let (x0, x1) = (ipx(30), ipx(62));
    let lines = caption.len() as i32;
    let (top, bottom) = (ipx(50 + 20 * lines), h - ipx(110));
    for (k, line) in caption.iter().enumerate() {
        // The last line 38 px above the bar, the others 20 px apart above it.
        let y = top - ipx(18 + 20 * (lines - k as i32));
        area.draw_text(line, &text(16), (x0 - ipx(6), y))?;
    }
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
    for (k, line) in notes.iter().enumerate() {
        let y = bottom + ipx(24) + ipx(20 * k as i32);
        area.draw_text(line, &text(14), (x0 - ipx(6), y))?;
    }
    Ok(())
}

/// The colour bar (pose tasks: share of orientation samples) or a swatch
/// (position tasks: in or out).
fn draw_legend(area: &Area, pose: bool) -> DrawResult {
    let h = area.dim_in_pixel().1 as i32;
    let text = |size: i32| ("sans-serif", ipx(size)).into_font().color(&BLACK);
    let outline = BLACK.stroke_width(px(1));
    if pose {
        colour_bar(area, &["share of", "orientations"], &["white: none"])?;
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

// Spatial robots: cross-sections of the (r, z) half-plane.

/// Displayed size of a spatial figure (each half-plane is twice as tall as wide).
const HALF_PLANE_DISPLAY: (u32, u32) = (1200, 900);
/// [`HALF_PLANE_DISPLAY`] in drawing units.
const HALF_PLANE_SIZE: (u32, u32) = (HALF_PLANE_DISPLAY.0 * SCALE, HALF_PLANE_DISPLAY.1 * SCALE);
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
struct HalfPlane {
    cell_side: f64,
    /// Lower `z` edge of row 0.
    z_lo: f64,
    columns: usize,
    rows: usize,
    /// Every cell that has task points, ordered by column then row.
    cells: Vec<CellShare>,
}

impl HalfPlane {
    fn new(map: &WorkspaceMap) -> HalfPlane {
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

fn draw_half_plane(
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
    chart
        .configure_mesh()
        .x_desc("r (m)")
        .y_desc("z (m)")
        .label_style(("sans-serif", px(15)))
        .axis_desc_style(("sans-serif", px(17)))
        .light_line_style(RGBColor(245, 245, 245))
        .bold_line_style(RGBColor(225, 225, 225))
        .x_label_formatter(&|v| crate::short(*v, 3))
        .y_label_formatter(&|v| crate::short(*v, 3))
        .draw()?;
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
        .label(format!("reach R = {} m", crate::short(reach, 4)))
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

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_workspace::{Arc, ArcSet, PointResult};
    use std::f64::consts::PI;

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

    #[test]
    fn ramp_hits_its_ends() {
        assert_eq!(ramp(&BLUE, 0.0), RGBColor(255, 255, 255));
        assert_eq!(ramp(&BLUE, 1.0), RGBColor(33, 84, 160));
        assert_eq!(ramp(&VIRIDIS_R, 1.0), RGBColor(40, 0, 50));
    }
}
