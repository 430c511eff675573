//! How the oracles hold a joint inside its limit arc while solving with an
//! unconstrained variable, and the angle wrap they share.
//!
//! The numerical inverse kinematics of [`super::ik`] iterates on free variables
//! `u`; each joint angle is `theta = Param::theta(u)`. A limited joint is
//! `mid + half sin(u)`, so every zero of the residual is a configuration with
//! the joint inside `A_i` (condition C1 needs no projection step and no
//! penalty); a locked joint ignores `u` (condition C2).

use ftw_workspace::Arc;
use std::f64::consts::{PI, TAU};

/// How the brute-force oracles parametrise one joint (the planar and the
/// spatial membership oracles).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Param {
    /// `theta = u`: the joint is free over the full circle.
    Free,
    /// `theta = q`: the joint is locked (a failed joint or a zero-width limit).
    Fixed(f64),
    /// `theta = mid + half sin(u)`: the joint stays inside `[mid - half, mid + half]`.
    Within { mid: f64, half: f64 },
    /// `theta = start + width (clamp(u, -pi, pi) + pi) / (2 pi)`: the joint
    /// stays inside `[start, start + width]`, linear in `u`, with the
    /// iteration's steps projected onto `[-pi, pi]` ([`Param::project`]).
    /// No stationary point at the ends, where `Within` has one (`d theta / d
    /// u = 0`): on a nearly singular arm (two nearly coaxial axes, a third
    /// joint held) `Within`'s damped iteration converged from 2 of 400
    /// starts where this one converges from a quarter of them.
    Box { start: f64, width: f64 },
}

impl Param {
    /// The parametrisation that keeps a joint inside its limit arc.
    pub(crate) fn inside(limit: Arc) -> Param {
        if limit.is_full() {
            Param::Free
        } else if limit.width() == 0.0 {
            Param::Fixed(limit.start())
        } else {
            Param::Within {
                mid: limit.start() + 0.5 * limit.width(),
                half: 0.5 * limit.width(),
            }
        }
    }

    /// The box parametrisation of a limit arc ([`Param::Box`]): like
    /// [`Param::inside`], but linear inside the arc.
    pub(crate) fn boxed(limit: Arc) -> Param {
        if limit.is_full() {
            Param::Free
        } else if limit.width() == 0.0 {
            Param::Fixed(limit.start())
        } else {
            Param::Box {
                start: limit.start(),
                width: limit.width(),
            }
        }
    }

    /// The joint angle for the variable `u`.
    pub(crate) fn theta(self, u: f64) -> f64 {
        match self {
            Param::Free => u,
            Param::Fixed(q) => q,
            Param::Within { mid, half } => mid + half * u.sin(),
            Param::Box { start, width } => start + width * (u.clamp(-PI, PI) + PI) / TAU,
        }
    }

    /// `d theta / d u`, the factor of the joint's Jacobian column.
    pub(crate) fn dtheta(self, u: f64) -> f64 {
        match self {
            Param::Free => 1.0,
            Param::Fixed(_) => 0.0,
            Param::Within { half, .. } => half * u.cos(),
            Param::Box { width, .. } => width / TAU,
        }
    }

    /// The variable after a step of the iteration: `u` clamped onto `[-pi,
    /// pi]` for [`Param::Box`] (a projected step), unchanged otherwise.
    pub(crate) fn project(self, u: f64) -> f64 {
        match self {
            Param::Box { .. } => u.clamp(-PI, PI),
            _ => u,
        }
    }

    /// A variable for the joint angle `theta` (inverse of [`Param::theta`],
    /// clamped onto the arc).
    pub(crate) fn variable_for(self, theta: f64) -> f64 {
        match self {
            Param::Free => theta,
            Param::Fixed(_) => 0.0,
            Param::Within { mid, half } => (wrap(theta - mid) / half).clamp(-1.0, 1.0).asin(),
            Param::Box { start, width } => {
                let offset = (theta - start).rem_euclid(TAU);
                // An angle outside the arc goes to its nearer end.
                let s = if offset <= width {
                    offset
                } else if offset - width < TAU - offset {
                    width
                } else {
                    0.0
                };
                s / width * TAU - PI
            }
        }
    }
}

/// `theta mod 2 pi` in `(-pi, pi]`.
pub(crate) fn wrap(t: f64) -> f64 {
    let w = t.rem_euclid(TAU);
    if w > PI {
        w - TAU
    } else {
        w
    }
}
