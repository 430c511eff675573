//! The spatial-position estimator (`ftw_workspace::spatial`) against the
//! brute-force oracle of [`crate::oracle::spatial`], which knows nothing of the
//! solver's rows, its quartic or its graph.
//!
//! - [`preimages`]: DOR 1, the manifolds and projections of the pre-image;
//! - [`membership`]: membership in `W_F` for DOR 1 and DOR 2;
//! - [`special`]: membership on arms of special geometry (coaxial, parallel,
//!   intersecting axes, zero-length rows, special limits);
//! - [`early`]: the decisions taken before the graph give the graph's answers;
//! - [`cases`]: the random arms and points both draw.
//!
//! A found configuration is a certificate; the oracle can only miss things (a
//! manifold none of its starts lands on, a gap in a locked projection narrower
//! than its step). Wherever its quick pass disagrees with the estimator a
//! thorough pass (ten times the starts, finer steps) decides. Each module ends
//! with the regression cases of the estimator defects its comparison found
//! (ignored while not fixed).

mod cases;
mod combined;
mod early;
mod equivalences;
mod family;
mod membership;
mod preimages;
mod special;
