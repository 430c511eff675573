//! The legend column of a workspace figure: a colour bar of the share ramp
//! (pose tasks, every half-plane figure) or two swatches (position top views:
//! in the workspace or outside).
//!
//! Drawn by the figure after its panels, in the column to their right. The
//! key decision: the bar is drawn in 100 steps, each one unit taller than its
//! share, so no background shows between steps at any scale.

use super::colour::colour;
use super::frame::{ipx, px, Area, DrawResult};
use plotters::prelude::*;

/// A vertical colour bar of the share ramp, 0% to 100%, with `caption` lines
/// above it and `notes` below.
pub(crate) fn colour_bar(area: &Area, caption: &[&str], notes: &[&str]) -> DrawResult {
    let h = area.dim_in_pixel().1 as i32;
    let text = |size: i32| ("sans-serif", ipx(size)).into_font().color(&BLACK);
    let outline = BLACK.stroke_width(px(1));
    let (x0, x1) = (ipx(30), ipx(62));
    let lines = caption.len() as i32;
    let (top, bottom) = (ipx(50 + 20 * lines), h - ipx(110));
    for (k, line) in caption.iter().enumerate() {
        // The last line 38 px above the bar, the others 20 px apart above it.
        let y = top - ipx(18 + 20 * (lines - k as i32));
        area.draw_text(line, &text(18), (x0 - ipx(6), y))?;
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
        area.draw_text(&format!("{pct}%"), &text(18), (x1 + ipx(10), yp - ipx(7)))?;
    }
    for (k, line) in notes.iter().enumerate() {
        let y = bottom + ipx(24) + ipx(20 * k as i32);
        area.draw_text(line, &text(18), (x0 - ipx(6), y))?;
    }
    Ok(())
}

/// The colour bar (pose tasks: share of orientation samples) or a swatch
/// (position tasks: in or out).
pub(crate) fn draw_legend(area: &Area, pose: bool) -> DrawResult {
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
        area.draw_text("in the workspace", &text(18), (x0 + ipx(38), y0 + ipx(3)))?;
        let y1 = y0 + ipx(40);
        area.draw(&Rectangle::new([(x0, y1), (x0 + sw, y1 + sh)], outline))?;
        area.draw_text("outside", &text(18), (x0 + ipx(38), y1 + ipx(3)))?;
    }
    Ok(())
}
