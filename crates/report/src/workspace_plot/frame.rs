//! The canvas that every workspace figure shares: drawing units, the title
//! block and the styling of axes and series labels.
//!
//! The figures are drawn at [`SCALE`] times their displayed size and scaled
//! down by the SVG `viewBox` (the backend rounds to whole units); [`px`]
//! converts a displayed length. The key decision: the axes and the legend
//! box of every panel are styled here once ([`mesh`], [`series_labels`]), so
//! the top views and the half-plane cross-sections look alike.

use crate::number::short;
use ftw_spec::RobotSpec;
use ftw_workspace::WorkspaceEstimate;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The drawing is made at this multiple of the displayed size and scaled down
/// by the SVG `viewBox`: the backend rounds coordinates to whole units, and
/// finer units keep circles round.
pub(crate) const SCALE: u32 = 2;

/// A length given in displayed pixels, in drawing units.
pub(crate) fn px(v: u32) -> u32 {
    v * SCALE
}

/// As [`px`], signed.
pub(crate) fn ipx(v: i32) -> i32 {
    v * SCALE as i32
}

/// A drawing area of a figure.
pub(crate) type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
/// The result of drawing one part of a figure.
pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// The title (robot name and sizes) and the subtitle (robot and grid, then
/// `cells`, which follows the cell count), both centred above the panels.
pub(crate) fn titled<'a>(
    root: Area<'a>,
    spec: &RobotSpec,
    e: &WorkspaceEstimate,
    cells: &str,
) -> Result<Area<'a>, Box<dyn std::error::Error>> {
    let name = spec.name.as_deref().unwrap_or("robot");
    let title = format!(
        "{name}: S_F = {} {u}, S_0max = {} {u}, ratio {}",
        short(e.s_f, 5),
        short(e.s_0max, 5),
        crate::number::percent(e.ratio),
        u = e.units,
    );
    let root = root.titled(&title, ("sans-serif", px(30)).into_font().color(&BLACK))?;
    let mut subtitle = format!(
        "{}, {} joints, reach {} m; grid {} (cell side {} m, {} cells{cells})",
        spec.robot.task(),
        spec.robot.dof(),
        short(spec.robot.reach(), 6),
        e.grid,
        short(e.cell_side, 4),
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

/// A panel's chart: metres on both axes.
pub(crate) type Chart<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws a panel's axes and light grid, ticks labelled in metres.
pub(crate) fn mesh(chart: &mut Chart, x_desc: &str, y_desc: &str) -> DrawResult {
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", px(18)))
        .axis_desc_style(("sans-serif", px(19)))
        .light_line_style(RGBColor(245, 245, 245))
        .bold_line_style(RGBColor(225, 225, 225))
        .x_label_formatter(&|v| short(*v, 3))
        .y_label_formatter(&|v| short(*v, 3))
        .draw()?;
    Ok(())
}

/// Draws a panel's box of series labels (reach circle, axis, base) in its
/// upper right corner.
pub(crate) fn series_labels<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>) -> DrawResult {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(200, 200, 200))
        .legend_area_size(px(28))
        .margin(px(8))
        .label_font(("sans-serif", px(18)))
        .draw()?;
    Ok(())
}
