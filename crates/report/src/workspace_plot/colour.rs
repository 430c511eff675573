//! The colour scales of the workspace figures: a share in `[0, 1]` becomes
//! one of [`LEVELS`] levels and a colour of a ramp.
//!
//! Pose tasks (and every half-plane cell) use reversed viridis, position top
//! views white to blue. The key decision: shares are quantised to levels
//! before drawing, so neighbouring bins or cells of one level merge into one
//! polygon and the SVG stays small and seamless.

use plotters::prelude::*;

/// Distinct colour levels; runs of bins with the same level become one polygon.
pub(crate) const LEVELS: f64 = 64.0;

/// The level of a share: `round(share x LEVELS)`, the share clamped to `[0, 1]`.
pub(crate) fn level(value: f64) -> u32 {
    (value.clamp(0.0, 1.0) * LEVELS).round() as u32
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
pub(crate) fn colour(share: f64, pose: bool) -> RGBColor {
    if pose {
        ramp(&VIRIDIS_R, share)
    } else {
        ramp(&BLUE, share)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_hits_its_ends() {
        assert_eq!(ramp(&BLUE, 0.0), RGBColor(255, 255, 255));
        assert_eq!(ramp(&BLUE, 1.0), RGBColor(33, 84, 160));
        assert_eq!(ramp(&VIRIDIS_R, 1.0), RGBColor(40, 0, 50));
    }
}
