//! The figure of `ftw evaluate --plot`: the failure-tolerant and the
//! unrestricted workspace of a robot, side by side, as SVG.
//!
//! Planar robots get top views ([`top_view`]: a polar raster of the
//! estimator's ray swept by the base rotation); spatial robots get
//! cross-sections of the `(r, z)` half-plane through the joint-1 axis
//! ([`half_plane`]). [`figure`] picks one; [`frame`], [`colour`] and
//! [`legend`] are what both share.

mod colour;
mod figure;
mod frame;
mod half_plane;
mod legend;
mod top_view;

pub use figure::{workspace_svg, DrawError};
