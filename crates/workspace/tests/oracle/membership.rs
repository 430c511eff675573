//! Membership in `W_F` by brute force (DESIGN.md section 2), for any task and
//! any degree of redundancy: the method shared by the planar and the spatial
//! oracles, driven by their [`ManyStartIk`].
//!
//! - C1: a solve in which every limited joint is parametrised inside its arc
//!   ([`Param::inside`]), so any zero of the residual is a configuration with
//!   every joint in `A_i`;
//! - C2: for every failure-prone joint `i` and densely sampled locked values
//!   `q` in `A_i`, ends included, a solve over the other joints (the full
//!   circle), continued from the solution at the previous `q` and restarted at
//!   random where the continuation fails.
//!
//! The oracle can therefore only be wrong within about [`REACH_TOL`] of a
//! boundary, where a locked projection has a gap narrower than the `q` step, or
//! where its random starts miss a configuration. Wherever the quick pass
//! disagrees with the estimator a thorough pass (more starts, finer `q`)
//! decides ([`oracle`]).
//!
//! [`REACH_TOL`]: super::ik::REACH_TOL

use super::ik::ManyStartIk;
use super::param::Param;
use ftw_workspace::{Arc, Robot};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// How hard the oracle tries before it declares a point unreached.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Effort {
    /// Random starts of the constrained C1 solve.
    c1_starts: usize,
    /// Random restarts of a locked-joint solve whose continuation failed.
    c2_restarts: usize,
    /// Step of the locked joint value along `A_i` (radians).
    c2_step: f64,
    /// Steps of the homotopy that a locked value the restarts missed is
    /// tried with last: the locked joint moved from its value in the last
    /// configuration found to the locked value in this many steps, each solve
    /// warm-started from the one before (0: none). On a nearly singular arm
    /// (a near-coaxial elbow: the shoulder-to-wrist distance varies by
    /// `1e-4` m) the damped iteration from random starts stalls where the
    /// continuation does not.
    homotopy_steps: usize,
    /// Whether C1 is also searched with the limits as boxes
    /// ([`Param::boxed`]) where the search with [`Param::inside`] finds no
    /// configuration: another iteration, so it only adds certificates.
    boxed_c1: bool,
}

/// The oracle's first pass: 40 C1 starts, 24 restarts, `q` every 0.5 degrees.
pub(crate) const QUICK: Effort = Effort {
    c1_starts: 40,
    c2_restarts: 24,
    c2_step: PI / 360.0,
    homotopy_steps: 0,
    boxed_c1: false,
};

/// The pass that settles a disagreement with the estimator: ten times the
/// starts, `q` every 0.1 degrees. A found configuration is a certificate, so
/// more effort can only turn a wrong "unreached" into "reached", and a finer
/// `q` step only finds a gap in a projection the quick pass stepped over; the
/// homotopy only adds configurations.
pub(crate) const THOROUGH: Effort = Effort {
    c1_starts: 400,
    c2_restarts: 100,
    c2_step: PI / 1800.0,
    homotopy_steps: 2000,
    boxed_c1: true,
};

/// The brute-force verdict at one task point, with configurations of type `C`.
#[derive(Debug, Clone)]
pub(crate) struct Verdict<C> {
    /// A configuration with every joint inside its limits reaching the point
    /// (the certificate of C1), if one was found.
    pub(crate) c1_theta: Option<C>,
    /// The first joint and locked value found for which the point is not reached.
    pub(crate) c2_failure: Option<(usize, f64)>,
}

impl<C> Verdict<C> {
    pub(crate) fn c1(&self) -> bool {
        self.c1_theta.is_some()
    }

    pub(crate) fn member(&self) -> bool {
        self.c1() && self.c2_failure.is_none()
    }
}

/// Locked values `q` sampled over `A_i` every `step`, both ends included.
fn locked_samples(limit: Arc, step: f64) -> Vec<f64> {
    if limit.width() == 0.0 {
        return vec![limit.start()];
    }
    let steps = (limit.width() / step).ceil().max(1.0) as usize;
    let full = limit.is_full();
    (0..=steps)
        .filter(|&k| !(full && k == steps))
        .map(|k| limit.start() + limit.width() * k as f64 / steps as f64)
        .collect()
}

/// Brute-force membership in `W_F` of the task point `ik` solves towards
/// (base frame). With `complete` false it stops at the first failed condition.
pub(crate) fn brute_member<I: ManyStartIk>(
    robot: &Robot,
    ik: &I,
    effort: Effort,
    complete: bool,
    rng: &mut ChaCha8Rng,
) -> Verdict<I::Config> {
    // C1: a configuration with every joint inside its limits.
    let c1_theta = c1_search(robot, ik, effort, rng);
    let mut verdict = Verdict {
        c1_theta: c1_theta.clone(),
        c2_failure: None,
    };
    if !verdict.c1() && !complete {
        return verdict;
    }
    // C2: every failure-prone joint locked anywhere in its limits.
    let mut warm = c1_theta;
    for &i in robot.failure_prone() {
        if let Some(q) = first_unreached(robot, ik, i, effort, &mut warm, rng) {
            verdict.c2_failure = Some((i, q));
            return verdict;
        }
    }
    verdict
}

/// A configuration with every joint inside its limits (the certificate of
/// C1): `effort.c1_starts` starts with the limits as [`Param::inside`], then,
/// with `effort.boxed_c1`, as many with them as [`Param::boxed`].
fn c1_search<I: ManyStartIk>(
    robot: &Robot,
    ik: &I,
    effort: Effort,
    rng: &mut ChaCha8Rng,
) -> Option<I::Config> {
    let inside: Vec<Param> = robot.limits().iter().map(|&a| Param::inside(a)).collect();
    ik.find(&inside, None, effort.c1_starts, rng).or_else(|| {
        if !effort.boxed_c1 {
            return None;
        }
        let boxed: Vec<Param> = robot.limits().iter().map(|&a| Param::boxed(a)).collect();
        ik.find(&boxed, None, effort.c1_starts, rng)
    })
}

/// The first locked value of joint `i` (sampled over `A_i` every
/// `effort.c2_step`, ends included) at which the point is not reached with
/// the other joints free, or `None`. Each solve starts from `warm`, which is
/// left at the last solution (continuation along the locked values).
fn first_unreached<I: ManyStartIk>(
    robot: &Robot,
    ik: &I,
    i: usize,
    effort: Effort,
    warm: &mut Option<I::Config>,
    rng: &mut ChaCha8Rng,
) -> Option<f64> {
    let mut params = vec![Param::Free; robot.dof()];
    for q in locked_samples(robot.limits()[i], effort.c2_step) {
        params[i] = Param::Fixed(q);
        let found = ik
            .find(&params, warm.as_ref(), effort.c2_restarts, rng)
            .or_else(|| {
                homotopy(
                    ik,
                    robot.dof(),
                    i,
                    q,
                    warm.as_ref()?,
                    effort.homotopy_steps,
                    rng,
                )
            });
        match found {
            Some(theta) => *warm = Some(theta),
            None => return Some(q),
        }
    }
    None
}

/// A configuration of the `n` joints with joint `i` locked at `q`, by moving
/// the locked value from `from`'s in `steps` steps along the shorter arc,
/// each solve warm-started from the last (`None` where a step fails, or with
/// no steps).
fn homotopy<I: ManyStartIk>(
    ik: &I,
    n: usize,
    i: usize,
    q: f64,
    from: &I::Config,
    steps: usize,
    rng: &mut ChaCha8Rng,
) -> Option<I::Config> {
    if steps == 0 {
        return None;
    }
    let q0 = from.as_ref()[i];
    let delta = super::param::wrap(q - q0);
    let mut params = vec![Param::Free; n];
    let mut warm = from.clone();
    for k in 1..=steps {
        params[i] = Param::Fixed(q0 + delta * k as f64 / steps as f64);
        warm = ik.find(&params, Some(&warm), 2, rng)?;
    }
    Some(warm)
}

/// The oracle's verdict: a quick pass, settled by a thorough one where it
/// disagrees with `expected` (the estimator). Returns the final verdict and
/// whether the thorough pass was needed.
pub(crate) fn oracle<I: ManyStartIk>(
    robot: &Robot,
    ik: &I,
    expected: bool,
    rng: &mut ChaCha8Rng,
) -> (Verdict<I::Config>, bool) {
    let quick = brute_member(robot, ik, QUICK, false, rng);
    if quick.member() == expected {
        return (quick, false);
    }
    (brute_member(robot, ik, THOROUGH, true, rng), true)
}

/// The brute-force verdict per joint at one task point: C1, and for every
/// joint `i` (failure prone or not) whether the point is reached with `i`
/// locked at every sampled value of `A_i`. Membership for any failure-prone
/// set `F` follows as `C1 and C2_i for all i in F`, so one pass answers every
/// `F` (the special-geometry comparison asks all of them and each single joint).
#[derive(Debug, Clone)]
pub(crate) struct JointVerdicts<C> {
    /// The certificate of C1, if one was found.
    pub(crate) c1_theta: Option<C>,
    /// Per joint: the first locked value found unreached, or `None` (C2 holds).
    pub(crate) c2_failure: Vec<Option<f64>>,
}

/// [`brute_member`] for every joint at once (see [`JointVerdicts`]), with
/// `effort` ([`QUICK`] or [`THOROUGH`]).
pub(crate) fn brute_per_joint<I: ManyStartIk>(
    robot: &Robot,
    ik: &I,
    thorough: bool,
    rng: &mut ChaCha8Rng,
) -> JointVerdicts<I::Config> {
    let effort = if thorough { THOROUGH } else { QUICK };
    let c1_theta = c1_search(robot, ik, effort, rng);
    let c2_failure = (0..robot.dof())
        .map(|i| {
            let mut warm = c1_theta.clone();
            first_unreached(robot, ik, i, effort, &mut warm, rng)
        })
        .collect();
    JointVerdicts {
        c1_theta,
        c2_failure,
    }
}
