//! The driver of a workspace figure: top views for planar robots,
//! half-plane cross-sections for spatial ones, as SVG text.
//!
//! `ftw evaluate --plot FILE.svg` calls [`workspace_svg`] with the map the
//! estimator kept and writes the text. The key decision: the drawing is made
//! in drawing units of [`SCALE`](super::frame::SCALE) per pixel and only the
//! SVG's `width`/`height` are set to the displayed size (the `viewBox` keeps
//! the drawing units), so circles stay round after the backend's rounding.

use super::half_plane::{draw_half_plane, HalfPlane, HALF_PLANE_DISPLAY, HALF_PLANE_SIZE};
use super::top_view::{draw, Raster, DISPLAY, SIZE};
use ftw_spec::RobotSpec;
use ftw_workspace::WorkspaceMap;
use thiserror::Error;

/// Why a workspace figure could not be drawn (the plotting backend's
/// message).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("drawing failed: {0}")]
pub struct DrawError(String);

/// The two-panel SVG of a workspace map: top views (planar robots) or
/// half-plane cross-sections (spatial robots).
pub fn workspace_svg(spec: &RobotSpec, map: &WorkspaceMap) -> Result<String, DrawError> {
    let mut svg = String::new();
    let (size, display) = if spec.robot.task().is_planar() {
        let raster = Raster::new(map);
        draw(&mut svg, spec, map, &raster).map_err(|e| DrawError(e.to_string()))?;
        (SIZE, DISPLAY)
    } else {
        let plane = HalfPlane::new(map);
        draw_half_plane(&mut svg, spec, map, &plane).map_err(|e| DrawError(e.to_string()))?;
        (HALF_PLANE_SIZE, HALF_PLANE_DISPLAY)
    };
    // Display at `display`; the viewBox keeps the drawing units.
    let (from, to) = (
        format!("width=\"{}\" height=\"{}\"", size.0, size.1),
        format!("width=\"{}\" height=\"{}\"", display.0, display.1),
    );
    Ok(svg.replacen(&from, &to, 1))
}
