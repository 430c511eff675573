//! Why [`SixRChain::new`](super::SixRChain::new) rejects a chain: non-finite links,
//! two degenerate geometries named by what is wrong (coincident consecutive axes, all
//! axes parallel), and every other chain for which no formulation is well posed
//! ([`SixRError::IllPosed`], with the best score of `score.rs`).
//!
//! The named cases are checked first, from the axes at `theta = 0`, because the
//! generic verdict would hide a mistake in the caller's model behind a number.

use super::score::MIN_SCORE;

/// Why a chain has no well-posed inverse kinematics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SixRError {
    /// A link transform has a NaN or infinite entry.
    #[error("link {index} is not a finite rigid transform")]
    NonFiniteLink {
        /// Index into `links` (0..=6).
        index: usize,
    },
    /// Two consecutive joint axes are the same line: the two joints are one degree of
    /// freedom and the chain is not a 6R chain.
    #[error("the axes of joints {first} and {second} coincide (twist 0, common normal 0)")]
    CoincidentAxes {
        /// The first joint (1-based).
        first: usize,
        /// The second joint (1-based).
        second: usize,
    },
    /// All six joint axes are parallel: the chain only reaches a 3-dimensional set of
    /// orientations about that direction.
    #[error("all six joint axes are parallel")]
    AllAxesParallel,
    /// No elimination order is well posed for this geometry: every formulation (the
    /// chain or its inverse, eliminating each of the six joints) loses rank or has
    /// multiple roots.
    #[error(
        "no Raghavan-Roth formulation is well posed (best conditioning score {best:.2e}, \
         need {MIN_SCORE:.0e}): special geometry not supported"
    )]
    IllPosed {
        /// The best score found (see the module documentation).
        best: f64,
    },
}
