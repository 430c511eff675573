//! [`SixRChain`], the driver of the method (module documentation of `ik6r`): `new`
//! checks the chain, scales it and keeps the best-scored formulation that recovers
//! three test configurations; `solve` rules out targets by the joint-origin bound,
//! then eliminates, finds the roots of `det M`, back-substitutes and polishes each
//! candidate, and keeps the distinct verified solutions in a fixed order.
//!
//! Key decision: `new` tests each formulation on configurations with known solutions
//! rather than trusting its score alone, so an order that scores well but loses
//! solutions for this geometry is never chosen.

use std::f64::consts::{PI, TAU};
use std::sync::OnceLock;

use nalgebra::{Isometry3, Vector3};

use super::determinant::{fourier, NSAMPLES};
use super::equations::Formulation;
use super::error::SixRError;
use super::polish::polish;
use super::product_form::{forward_links, scaled_iso};
use super::roots::trig_roots;
use super::score::{config_score, score, score_above, MIN_SCORE, TEST_CONFIGS};
use super::Path;
use crate::angle::wrap_to_pi;
use crate::origin_bound::JointOriginBound;

/// Solutions closer than this in every joint are one.
const DUPLICATE_TOL: f64 = 1e-7;
/// Roots of `det M` closer than this (radians) are a close pair: where the start of
/// one of them polishes into no solution, the backup formulation is asked too.
const CLOSE_ROOTS: f64 = 1e-3;
/// Imaginary part (in angle) above which a candidate root whose real part polishes into
/// a solution also starts the back substitution at `Re + Im` (see [`trig_roots`]).
const NEAR_REAL_PAIR: f64 = 1e-12;

/// A 6R chain in product form
/// `T(theta) = L_0 Rz(theta_1) L_1 Rz(theta_2) ... Rz(theta_6) L_6`,
/// with the pose-independent data of its inverse kinematics (module documentation).
#[derive(Debug, Clone)]
pub struct SixRChain {
    /// The links `L_0..L_6` as given.
    links: [Isometry3<f64>; 7],
    /// The links with translations divided by `scale`.
    pub(super) scaled: [Isometry3<f64>; 7],
    /// Characteristic length: the sum of the link translations (1 if all are zero).
    scale: f64,
    /// The elimination order chosen in `new`.
    form: Formulation,
    /// A second order, eliminating another joint, for the targets where the first
    /// may have lost a solution to a close pair of roots ([`SixRChain::solve`]);
    /// built on first use.
    backup: OnceLock<Option<Box<Formulation>>>,
    /// `L_0^{-1}` and the joint-origin bound of `Rz(t_1) L_1 ... Rz(t_6) L_6`
    /// ([`JointOriginBound`]): a target it excludes has no solution, without
    /// the elimination.
    origin_bound: (Isometry3<f64>, JointOriginBound),
}

/// Whether two configurations are one: every joint within `tol` on the circle.
pub(super) fn same_solution(a: &[f64; 6], b: &[f64; 6], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| wrap_to_pi(x - y).abs() <= tol)
}

/// Distance between two axes given as lines `(point, unit direction)`, and the angle
/// between them (`[0, pi/2]`, undirected).
fn line_geometry(
    p1: &Vector3<f64>,
    z1: &Vector3<f64>,
    p2: &Vector3<f64>,
    z2: &Vector3<f64>,
) -> (f64, f64) {
    let n = z1.cross(z2);
    let sin = n.norm();
    let cos = z1.dot(z2).abs();
    let angle = sin.atan2(cos);
    let d = p2 - p1;
    let dist = if sin > 1e-9 {
        (d.dot(&n) / sin).abs()
    } else {
        (d - z1 * d.dot(z1)).norm()
    };
    (dist, angle)
}

impl SixRChain {
    /// Checks the chain, divides lengths by the scale `sum_i |t(L_i)|` and chooses the
    /// elimination order (module documentation): the forward or inverse chain with
    /// dropped joint 4, 5 or 6, the best conditioned that recovers three test
    /// configurations. Computes `F` (the 14 x 27 Raghavan-Roth coefficients of the
    /// pose-independent side) for it.
    pub fn new(links: [Isometry3<f64>; 7]) -> Result<SixRChain, SixRError> {
        for (index, l) in links.iter().enumerate() {
            let finite = l.translation.vector.iter().all(|v| v.is_finite())
                && l.rotation.coords.iter().all(|v| v.is_finite());
            if !finite {
                return Err(SixRError::NonFiniteLink { index });
            }
        }
        let scale_sum: f64 = links.iter().map(|l| l.translation.vector.norm()).sum();
        let scale = if scale_sum > 0.0 { scale_sum } else { 1.0 };
        let scaled: [Isometry3<f64>; 7] = std::array::from_fn(|i| scaled_iso(&links[i], scale));

        // Axes at theta = 0 (their relative geometry does not depend on theta for
        // consecutive joints: axis i+1 is fixed in the frame of joint i).
        let mut frame = scaled[0];
        let mut axes = [(Vector3::zeros(), Vector3::zeros()); 6];
        for (i, axis) in axes.iter_mut().enumerate() {
            *axis = (frame.translation.vector, frame.rotation * Vector3::z());
            frame *= scaled[i + 1];
        }
        let mut all_parallel = true;
        for i in 0..5 {
            let (dist, angle) =
                line_geometry(&axes[i].0, &axes[i].1, &axes[i + 1].0, &axes[i + 1].1);
            if dist < 1e-9 && angle < 1e-9 {
                return Err(SixRError::CoincidentAxes {
                    first: i + 1,
                    second: i + 2,
                });
            }
            all_parallel &= angle < 1e-9;
        }
        if all_parallel {
            return Err(SixRError::AllAxesParallel);
        }

        let make = |form: Formulation| SixRChain {
            links,
            scaled,
            scale,
            form,
            backup: OnceLock::new(),
            origin_bound: (
                links[0].inverse(),
                JointOriginBound::new(&links[1..]).expect("six joints"),
            ),
        };
        // The best scored formulation, found without scoring every one in full; if
        // it loses a test configuration, the others in the order of their scores.
        if let Some(form) = best_formulation(&scaled) {
            let chain = make(form);
            if chain.recovers_test_configs(&chain.form) {
                return Ok(chain);
            }
        }
        let scored = scored_formulations(&scaled);
        let best = scored[0].0;
        for (score, form) in scored {
            if score.is_nan() || score < MIN_SCORE {
                break;
            }
            let chain = make(form);
            if chain.recovers_test_configs(&chain.form) {
                return Ok(chain);
            }
        }
        Err(SixRError::IllPosed {
            best: if best.is_finite() { best } else { 0.0 },
        })
    }

    /// Whether `form` finds each of the three test configurations among the
    /// solutions of its pose.
    fn recovers_test_configs(&self, form: &Formulation) -> bool {
        TEST_CONFIGS.iter().all(|theta| {
            let target = forward_links(&self.scaled, theta);
            let wrapped = theta.map(wrap_to_pi);
            self.solve_with(form, &target, Path::Fast, false)
                .0
                .iter()
                .any(|s| same_solution(s, &wrapped, 1e-6))
        })
    }

    /// The second formulation (module documentation, "Formulations"): the best
    /// scored well-posed one other than the chosen one, which eliminates another
    /// joint; built on first use, `None` if there is none.
    fn backup(&self) -> Option<&Formulation> {
        self.backup
            .get_or_init(|| {
                scored_formulations(&self.scaled)
                    .into_iter()
                    .take_while(|(score, _)| *score >= MIN_SCORE)
                    .map(|(_, form)| form)
                    .filter(|f| (f.reversed, f.drop) != (self.form.reversed, self.form.drop))
                    .find(|f| self.recovers_test_configs(f))
                    .map(Box::new)
            })
            .as_deref()
    }

    /// `T(theta) = L_0 Rz(theta_1) L_1 ... Rz(theta_6) L_6`.
    pub fn forward(&self, theta: &[f64; 6]) -> Isometry3<f64> {
        forward_links(&self.links, theta)
    }

    /// Every real solution of `T(theta) = target` (module documentation): roots of
    /// `det M(a) = 0` for the eliminated joint, back substitution, damped Newton
    /// polishing on the 6D residual, verification by forward kinematics (position
    /// within `1e-9 * scale`, rotation within `1e-9` rad); angles in `(-pi, pi]`,
    /// duplicates within `1e-7` rad in every joint removed; where two roots lead to
    /// one solution, also the solutions of a second formulation (module
    /// documentation, "Back substitution"). Empty for an unreachable (or non-finite)
    /// target.
    pub fn solve(&self, target: &Isometry3<f64>) -> Vec<[f64; 6]> {
        match self.scaled_target(target) {
            Some(t) => self.solve_scaled(&t),
            None => Vec::new(),
        }
    }

    /// `target` with lengths divided by the scale, or `None` when it is not finite
    /// or the joint-origin bound excludes it (no solution, without the elimination).
    fn scaled_target(&self, target: &Isometry3<f64>) -> Option<Isometry3<f64>> {
        let finite = target.translation.vector.iter().all(|v| v.is_finite())
            && target.rotation.coords.iter().all(|v| v.is_finite());
        let (l0_inv, bound) = &self.origin_bound;
        (finite && !bound.excludes(&(l0_inv * target))).then(|| scaled_iso(target, self.scale))
    }

    fn solve_scaled(&self, target: &Isometry3<f64>) -> Vec<[f64; 6]> {
        self.solve_scaled_with(target, Path::Fast)
    }

    /// Whether `target` has a solution: `!self.solve(target).is_empty()`, stopping at
    /// the first verified solution (the back substitution and polishing of the other
    /// roots, and their order, are skipped). The held-joint proofs of a 7R estimator
    /// ask only this.
    pub fn has_solution(&self, target: &Isometry3<f64>) -> bool {
        let Some(scaled) = self.scaled_target(target) else {
            return false;
        };
        let (out, lost) = self.solve_with(&self.form, &scaled, Path::Fast, true);
        // With no solution, `lost` can only be a close pair (two roots leading to one
        // solution needs a solution): then `solve` asks the backup too.
        !out.is_empty()
            || (lost
                && self
                    .backup()
                    .is_some_and(|b| !self.solve_with(b, &scaled, Path::Fast, true).0.is_empty()))
    }

    /// The solutions by the chosen formulation and, where two of its roots led to
    /// one solution or a root next to another led to none (two solutions share the
    /// eliminated angle, or nearly: a double root of `det M`, whose null space the
    /// back substitution cannot split), also by the backup formulation, which
    /// eliminates another joint; the union, duplicates removed, in a fixed order.
    pub(super) fn solve_scaled_with(&self, target: &Isometry3<f64>, path: Path) -> Vec<[f64; 6]> {
        let (mut out, shared_root) = self.solve_with(&self.form, target, path, false);
        if shared_root {
            if let Some(backup) = self.backup() {
                for s in self.solve_with(backup, target, path, false).0 {
                    if !out.iter().any(|o| same_solution(o, &s, DUPLICATE_TOL)) {
                        out.push(s);
                    }
                }
            }
        }
        out.sort_by(|x, y| {
            x.iter()
                .zip(y)
                .map(|(a, b)| a.total_cmp(b))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        out
    }

    /// The solutions by one formulation (unordered), and whether a solution may be
    /// lost to a close pair of roots: two distinct roots of `det M` led to one
    /// solution, or a root within [`CLOSE_ROOTS`] of another led to none.
    fn solve_with(
        &self,
        form: &Formulation,
        target: &Isometry3<f64>,
        path: Path,
        first_only: bool,
    ) -> (Vec<[f64; 6]>, bool) {
        let t = form.target(target);
        let elim = form.eliminate(&t, false);
        let samples = match path {
            Path::Fast => elim.det_samples(),
            #[cfg(test)]
            Path::Reference => elim.det_samples_dense(),
        };
        if !samples.iter().all(|f| f.is_finite()) {
            return (Vec::new(), false);
        }
        let (a, b, _) = fourier(&samples);
        let (imax, _) = samples.iter().enumerate().fold((0, -1.0), |acc, (i, f)| {
            if f.abs() > acc.1 {
                (i, f.abs())
            } else {
                acc
            }
        });
        let delta = TAU * imax as f64 / NSAMPLES as f64 - PI;
        let roots = trig_roots(&a, &b, delta, path);

        let mut out: Vec<[f64; 6]> = Vec::with_capacity(16);
        // Back-substituted starts and whether they polished into a solution.
        let mut starts: Vec<([f64; 6], bool)> = Vec::with_capacity(16);
        // The root of `det M` (real part) each solution of `out` came from, and
        // whether two distinct roots led to the same solution.
        let mut from_root: Vec<f64> = Vec::with_capacity(16);
        let mut shared_root = false;
        let mut try_start = |ta: f64| -> bool {
            let Some(theta) = form.back_substitute(&elim, ta) else {
                return false;
            };
            // A multiple root repeats its candidate: polish it once.
            if let Some((_, found)) = starts.iter().find(|(o, _)| same_solution(o, &theta, 1e-12)) {
                return *found;
            }
            let solution = polish(&self.scaled, target, theta);
            starts.push((theta, solution.is_some()));
            match solution {
                Some(s) => {
                    match out.iter().position(|o| same_solution(o, &s, DUPLICATE_TOL)) {
                        Some(k) => shared_root |= from_root[k] != ta,
                        None => {
                            out.push(s);
                            from_root.push(ta);
                        }
                    }
                    true
                }
                None => false,
            }
        };
        // Roots whose start polished into no solution.
        let mut failed: Vec<f64> = Vec::new();
        for &(re, imag) in &roots {
            // A near-real complex pair may be a close pair of real roots turned
            // complex by rounding ([`trig_roots`]): if its real part reaches one
            // solution, `re + imag` (for the conjugate `re - imag`) may reach the other.
            if try_start(re) {
                if first_only {
                    break;
                }
                if imag.abs() > NEAR_REAL_PAIR && !try_start(re + imag) {
                    failed.push(re + imag);
                }
            } else {
                failed.push(re);
            }
        }
        // A failed start next to another root may be the lost half of a close pair.
        let close_pair = failed.iter().any(|&f| {
            roots
                .iter()
                .any(|&(re, _)| re != f && wrap_to_pi(re - f).abs() < CLOSE_ROOTS)
        });
        (out, shared_root || close_pair)
    }
}

/// The six formulations in their fixed order: forward and inverse chain, dropped
/// joint 6, 5, 4.
fn formulations(scaled: &[Isometry3<f64>; 7]) -> Vec<Formulation> {
    let mut forms = Vec::with_capacity(6);
    for reversed in [false, true] {
        for drop in [5, 4, 3] {
            forms.push(Formulation::new(reversed, drop, scaled));
        }
    }
    forms
}

/// The formulation that [`scored_formulations`] puts first (the highest score, the
/// earliest in the fixed order among equal ones), if its score is at least
/// [`MIN_SCORE`]: every formulation is scored on the first test configuration, then
/// completed best first, each abandoned as soon as its running minimum over the
/// configurations falls below the best complete score (a score is a minimum, so it
/// only falls). About half the work of scoring all six.
pub(super) fn best_formulation(scaled: &[Isometry3<f64>; 7]) -> Option<Formulation> {
    let forms = formulations(scaled);
    let first: Vec<f64> = forms
        .iter()
        .map(|f| config_score(f, scaled, &TEST_CONFIGS[0]).unwrap_or(0.0))
        .collect();
    let mut order: Vec<usize> = (0..forms.len()).collect();
    order.sort_by(|&x, &y| first[y].total_cmp(&first[x]));
    // (score, index) of the best complete score so far.
    let mut best: Option<(f64, usize)> = None;
    for i in order {
        let (floor, ties_lose) = best.map_or((f64::NEG_INFINITY, false), |(s, b)| (s, i > b));
        // A noise config scores zero; `score_above` reports it as beaten, and a
        // zero never reaches MIN_SCORE.
        if let Some(s) = score_above(&forms[i], scaled, Some(first[i]), floor, ties_lose) {
            best = Some((s, i));
        }
    }
    let (score, i) = best?;
    (score >= MIN_SCORE).then(|| forms.into_iter().nth(i).expect("index of a formulation"))
}

/// The six formulations (forward and inverse chain, dropped joint 6, 5, 4), best
/// scored first.
pub(super) fn scored_formulations(scaled: &[Isometry3<f64>; 7]) -> Vec<(f64, Formulation)> {
    let mut scored: Vec<(f64, Formulation)> = formulations(scaled)
        .into_iter()
        .map(|form| (score(&form, scaled), form))
        .collect();
    scored.sort_by(|x, y| y.0.total_cmp(&x.0));
    scored
}
