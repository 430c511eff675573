//! The conditioning score by which [`SixRChain::new`](super::SixRChain::new) picks
//! one of the six formulations (module documentation of `ik6r`, "Formulations and
//! degenerate cases"): each is eliminated for the poses of three fixed test
//! configurations and scored by the worst of the conditioning of `Q` and the slope
//! of `det M` at the test root.
//!
//! Key decision: the score is measured on the formulation's own numbers rather than
//! derived from a classification of special geometries, so the PUMA's and the UR5's
//! well-posed orders are found without a special case.

use nalgebra::Isometry3;

use super::determinant::{fourier, DEGREE};
use super::equations::Formulation;
use super::product_form::forward_links;

/// A formulation whose score is below this is not well posed.
pub(super) const MIN_SCORE: f64 = 1e-7;
/// Largest mode-9 coefficient of `det M` (relative to its largest sample) for which
/// the samples are taken as a degree-8 polynomial rather than rounding noise.
const NOISE_LIMIT: f64 = 1e-6;

/// Joint configurations on which `new` scores the formulations (generic, fixed).
pub(super) const TEST_CONFIGS: [[f64; 6]; 3] = [
    [0.71, -1.27, 2.13, 0.43, -2.61, 1.89],
    [-2.37, 0.93, -0.51, 2.77, 1.17, -0.29],
    [1.53, 2.41, 0.87, -1.61, 0.37, -2.83],
];

/// The conditioning score of a formulation (module documentation): the minimum over
/// the test configurations of `sigma_min(Q) / sigma_max(Q)` and of
/// `|d det M / da|` at the test root over `8 max |det M|`; zero if the samples of
/// `det M` are rounding noise (their mode 9 is not negligible).
pub(super) fn score(form: &Formulation, scaled: &[Isometry3<f64>; 7]) -> f64 {
    score_above(form, scaled, None, f64::NEG_INFINITY, true).unwrap_or(0.0)
}

/// [`score`], given the first test configuration's part of it if `known_first`
/// ([`config_score`], zero for noise), or `None` as soon as the running minimum
/// shows that the score is below `floor`, or equal to it when `ties_lose` (the
/// minimum over the configurations only falls, so the rest need not be computed).
pub(super) fn score_above(
    form: &Formulation,
    scaled: &[Isometry3<f64>; 7],
    known_first: Option<f64>,
    floor: f64,
    ties_lose: bool,
) -> Option<f64> {
    let beaten = |s: f64| s < floor || (ties_lose && s == floor);
    let mut score = f64::INFINITY;
    for (c, theta) in TEST_CONFIGS.iter().enumerate() {
        let s = match known_first.filter(|_| c == 0) {
            Some(s) => s,
            None => config_score(form, scaled, theta)?,
        };
        score = score.min(s);
        if beaten(score) {
            return None;
        }
    }
    let score = if score.is_finite() { score } else { 0.0 };
    (!beaten(score)).then_some(score)
}

/// One test configuration's part of [`score`]: `min(sigma_min(Q) / sigma_max(Q),
/// root ratio)`, or `None` (a score of zero) when the samples of `det M` are rounding
/// noise.
pub(super) fn config_score(
    form: &Formulation,
    scaled: &[Isometry3<f64>; 7],
    theta: &[f64; 6],
) -> Option<f64> {
    let t = form.target(&forward_links(scaled, theta));
    let elim = form.eliminate(&t, true);
    let samples = elim.det_samples();
    let max = samples.iter().fold(0.0_f64, |m, f| m.max(f.abs()));
    // An identically singular M gives samples that are rounding noise, which
    // shows in the mode that a degree-8 polynomial cannot have.
    let (a, b, nyquist) = fourier(&samples);
    if !(max.is_finite() && max > 0.0 && nyquist.abs() <= NOISE_LIMIT * max) {
        return None;
    }
    let theta_f: [f64; 6] = if form.reversed {
        std::array::from_fn(|k| -theta[5 - k])
    } else {
        *theta
    };
    let ta = theta_f[form.order()[0]];
    let deriv: f64 = (1..=DEGREE)
        .map(|k| {
            let (s, c) = (k as f64 * ta).sin_cos();
            k as f64 * (b[k] * c - a[k] * s)
        })
        .sum();
    let root_ratio = deriv.abs() / (DEGREE as f64 * max);
    Some(elim.q_cond.min(root_ratio))
}
