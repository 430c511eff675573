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

    /// The joint angle for the variable `u`.
    pub(crate) fn theta(self, u: f64) -> f64 {
        match self {
            Param::Free => u,
            Param::Fixed(q) => q,
            Param::Within { mid, half } => mid + half * u.sin(),
        }
    }

    /// `d theta / d u`, the factor of the joint's Jacobian column.
    pub(crate) fn dtheta(self, u: f64) -> f64 {
        match self {
            Param::Free => 1.0,
            Param::Fixed(_) => 0.0,
            Param::Within { half, .. } => half * u.cos(),
        }
    }

    /// A variable for the joint angle `theta` (inverse of [`Param::theta`],
    /// clamped onto the arc).
    pub(crate) fn variable_for(self, theta: f64) -> f64 {
        match self {
            Param::Free => theta,
            Param::Fixed(_) => 0.0,
            Param::Within { mid, half } => (wrap(theta - mid) / half).clamp(-1.0, 1.0).asin(),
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
