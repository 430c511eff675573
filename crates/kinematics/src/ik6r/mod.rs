//! Inverse kinematics of a general 6R chain: every real solution (at most 16).
//!
//! # Model
//!
//! A [`SixRChain`] is the product form
//! `T(theta) = L_0 Rz(theta_1) L_1 Rz(theta_2) ... Rz(theta_6) L_6` with constant rigid
//! transforms `L_i`. Closing the chain on a target `T` gives the loop
//!
//! ```text
//! Rz(theta_1) L_1 Rz(theta_2) L_2 ... Rz(theta_6) E = I,    E = L_6 T^-1 L_0,
//! ```
//!
//! in which the pose enters through the single link `E` between joints 6 and 1.
//!
//! # Equations (Raghavan-Roth, as refined by Manocha-Canny 1994)
//!
//! Pick a *dropped* joint `j` and read the loop from the joint after it:
//! `Rz(a) L_a Rz(b) L_b Rz(c) L_c Rz(j) Y = I` with `Y = L_j Rz(e) L_e Rz(f) L_f`
//! (`a, b, c, e, f` the other five joints in loop order). Applied to the axis of
//! joint `j` (the line through the origin along `z`, which `Rz(theta_j)` fixes):
//!
//! ```text
//! X(a, b, c) (z, 0) = Y(e, f)^-1 (z, 0),    X = Rz(a) L_a Rz(b) L_b Rz(c) L_c,
//! ```
//!
//! both sides being the line `(l, p)` of joint `j` in the frame of joint `a`. From it
//! the 14 Raghavan-Roth equations: `l`, `p`, `l.p`, `p.p`, `l x p` and
//! `(p.p) l - 2 (l.p) p`. Because the frame sits on the axis of `a` (rotation
//! invariance of dot and cross products), each side is a trigonometric polynomial of
//! degree at most one in each of its angles:
//!
//! ```text
//! F [1, c_a, s_a] (x) [1, c_b, s_b] (x) [1, c_c, s_c] = G [1, c_e, s_e] (x) [1, c_f, s_f],
//! ```
//!
//! `F` (14 x 27) depends on the geometry only, `G` (14 x 9) also on the pose. The
//! coefficients are obtained by *exact* trigonometric interpolation of the loop on the
//! 3-point grids `{0, 2 pi/3, 4 pi/3}` (a degree-one trigonometric polynomial is fixed
//! by three samples), which is equivalent to the closed-form expansion in DH
//! parameters: an arbitrary link is a DH link up to constant rotations about the
//! adjacent joint axes, i.e. up to constant offsets on the angles, and the
//! interpolation absorbs them. `F` is computed in [`SixRChain::new`].
//!
//! Elimination, per pose: the 8 non-constant columns `Q` of `G` are removed by the
//! Householder QR `Q = H [R; 0]`: the last 6 rows of `H^T F'` (`F'` = `F` with the
//! constant column of `G` moved over) are 6 equations in `(a, b, c)` alone. With the
//! half-angle substitution `x_b = tan(b/2)`, `x_c = tan(c/2)` (multiplying by
//! `(1 + x_b^2)(1 + x_c^2)`), they are linear in the 9 monomials `x_b^i x_c^j`,
//! `i, j <= 2`; together with the same 6 multiplied by `x_b` they form the square
//! system `M(a) v = 0` in the 12 monomials `x_b^i x_c^j` (`i <= 3, j <= 2`), with
//! `M(a) = M_1 + cos(a) M_c + sin(a) M_s`. Its determinant is Manocha-Canny's degree-24
//! polynomial in `x_a = tan(a/2)` divided by `(1 + x_a^2)^12`; the factor
//! `(1 + x_a^2)^4` of their polynomial (the spurious eigenvalues `x_a = +-i` of the
//! 24 x 24 linearization) makes it the trigonometric polynomial of degree 8
//!
//! ```text
//! det M(a) = a_0 + sum_{k=1..8} (a_k cos k a + b_k sin k a).
//! ```
//!
//! Root finding: the Fourier coefficients come from 18 equally spaced samples of the
//! determinant (a unitary transform: no conditioning is lost; the mode-9 coefficient,
//! zero in exact arithmetic, measures the rounding noise). Each sample is the
//! determinant of `M(a) = [P(a) 0; 0 P(a)]` (`P` the 6 x 9 block, the lower copy
//! shifted by 3 columns) by block Gaussian elimination: two 3-step eliminations of
//! 6 x 9 blocks and a 6 x 6 LU instead of a dense 12 x 12 LU. With a shift
//! `a = delta + 2 atan(x)` the real polynomial `g(x) = (1 + x^2)^8 det M` of degree 16
//! has as roots exactly the 16 non-spurious eigenvalues of Manocha-Canny's 24 x 24
//! linearization `[0 I; -M_0 -M_1] - x [I 0; 0 M_2]`: the 8 spurious ones (`+-i`) are
//! removed exactly rather than computed and discarded. `delta` is chosen per pose as
//! the sample of largest `|det M|`, so the leading coefficient (`det M(delta + pi)`) is
//! as large as it can be: no root sits at infinity (a singular leading matrix, i.e.
//! solutions at `theta = pi`, needs no generalized eigensolver). The 16 roots are found
//! by the Aberth-Ehrlich iteration (seeded by the sign changes of `det M` on a
//! 64-point grid and by the circles of the Newton polygon), which was chosen over
//! eigenvalues: nalgebra's 24 x 24 unsymmetric eigensolver alone costs about 60 us,
//! and its 16 x 16 companion eigenvalues (no balancing) merged a close pair of real
//! roots of the PUMA into a complex pair (backward error 3e-4). Roots whose imaginary
//! part is below `2e-3` rad are candidates (close real pairs can come out as
//! near-real complex pairs, which therefore also start at `Re +- Im`; spurious
//! candidates are rejected later). Before the root finder, a certified bound (on each
//! interval of the grid, the smaller end value against the interpolation error, halving
//! the interval up to 4 times where needed, and against the change of `Re f` off the real
//! axis, `sum |c_k| (cosh(k y) - 1)`) proves for most unreachable targets that no root
//! lies within `4e-3` of the real axis: no candidate, no root finding. On the rows of a
//! general 7R arm it decides 37% of the calls (5% with the bound of `|f|` itself used
//! before 2026-12-22), and the root finder runs for a third fewer.
//!
//! Back substitution for each real root `a`: the null vector of `M(a)` (two steps of
//! inverse iteration) gives `x_b`, `x_c` as ratios of its monomials; `R psi = (H^T F')_8
//! phi(a, b, c)` gives `cos e, sin e, cos f, sin f`; the dropped joint follows from the
//! rotation of `X^-1 Y^-1 = Rz(theta_j)`. Every candidate is then polished by damped
//! Newton steps on the 6D residual (position, rotation vector) and kept only if forward
//! kinematics reproduces the target within `1e-9 * scale` and `1e-9` rad.
//!
//! Two solutions that share the eliminated angle (or nearly: a double root of `det M`,
//! where `M(a)` has a two-dimensional null space) cannot both come out of that null
//! vector: both roots give one of them. So wherever two distinct roots polish into one
//! solution, or a root within `1e-3` rad of another polishes into none, the target is
//! solved again by a second well-posed formulation (built on first use), which
//! eliminates another joint, and the union is kept. On a general 7R arm's rows this
//! happens for about 2 solves in 1,000 (docs/validation.md, "Known limits (6D)").
//!
//! # Formulations and degenerate cases
//!
//! `F` must not depend on the pose, so `E` may not lie inside `X`: the usable dropped
//! joints are 4, 5, 6 of the chain and 4, 5, 6 of the inverse chain
//! `T^-1 = L_6^-1 Rz(-theta_6) ... Rz(-theta_1) L_0^-1` (i.e. joints 3, 2, 1): six
//! formulations, in which the eliminated variable `a` is joint 3, 2, 1, 4, 5 or 6.
//! [`SixRChain::new`] scores each on three fixed test configurations (forward
//! kinematics, then the elimination) and keeps the best conditioned one that recovers
//! all three. A score is the minimum over the configurations, so the search scores
//! every formulation on the first one, completes them best first and abandons each as
//! soon as its running minimum falls below the best complete score: the same choice
//! as scoring all six, to the bit, for about half the work. Where the best loses a
//! test configuration, all six are scored in full and tried in order. The scores:
//!
//! - *`Q` rank deficient* (the two eliminated joints cannot be recovered, e.g. their
//!   axes intersect the dropped one): score `sigma_min / sigma_max` of `Q` is small;
//! - *singular leading coefficient / solutions at `theta = pi`*: no special case, the
//!   shift `delta` above;
//! - *`det M` identically zero* (the elimination loses rank for this geometry): the
//!   samples are rounding noise, which shows in their mode 9 (a degree-8 polynomial
//!   has none): score zero;
//! - *multiple roots in `a`*: several solutions share the eliminated angle, e.g. a
//!   spherical wrist (PUMA-like arms, 8 solutions) makes the wrist flip share joints
//!   1-3, so eliminating joint 3 yields double roots and rank-2 null spaces; the score
//!   `|d det M / da|` at the test root (relative to `8 max |det M|`) is then near zero
//!   and a formulation that eliminates a wrist joint wins (for the PUMA-560 only the
//!   inverse chain eliminating joint 5 is well posed; for the UR5, three parallel
//!   axes, only the chain eliminating joint 2; both are tested complete against a
//!   many-start numerical IK);
//! - if no formulation is well posed, [`SixRError::IllPosed`]; coincident consecutive
//!   axes and all-parallel axes are reported by name before that
//!   ([`SixRError::CoincidentAxes`], [`SixRError::AllAxesParallel`]).
//!
//! - *structural roots*: a geometry can add roots of `det M` that are no solution, e.g.
//!   the PUMA's formulation that eliminates joint 5 has 4-fold roots at `theta_5 = 0`
//!   and `pi` (the wrist singularity, where joints 4 and 6 align). Their candidates
//!   repeat (polished once) or start with a residual above `0.5` (rejected), and a
//!   candidate still above `1e-3` after 6 Newton steps is abandoned. True roots beside
//!   such a cluster lose accuracy (`|theta_5| = 0.02` came out `3e-3` rad off) and are
//!   recovered by Newton; closer to the wrist singularity than that, solutions may be
//!   missed (a configuration at the singularity itself has a continuum of solutions).
//!
//! On the DH re-expression: the elimination does not need the chain in DH form
//! (`alpha, a, d` and angle offsets from the common normals), because the
//! interpolation above gives the same coefficients for any product form. [`SixRChain::new`]
//! computes the DH geometry of consecutive axes (twist and common-normal length) only
//! to name the degenerate chains it rejects.
//!
//! Lengths are divided by the chain's scale (the sum of the link translations) so that
//! the 14 equations, which mix powers of length, are balanced.
//!
//! # Files: the steps of the method
//!
//! - `chain.rs`: [`SixRChain`], the driver: checks the chain, picks the formulation
//!   (`new`), and runs the steps below for each target (`solve`);
//! - `error.rs`: [`SixRError`];
//! - `product_form.rs`: the product form itself (forward kinematics, Jacobian,
//!   scaling), shared by every step;
//! - `equations.rs`: the 14 Raghavan-Roth equations of a formulation (`F`) and, per
//!   pose, the elimination to `M(a)`;
//! - `score.rs`: the conditioning score by which `new` picks the formulation;
//! - `determinant.rs`: the samples of `det M(a)` and their Fourier coefficients;
//! - `roots.rs`: the certified no-root test and the real roots of `det M`;
//! - `aberth.rs`: the Aberth-Ehrlich iteration behind `roots.rs`;
//! - `back_substitution.rs` (with `lu.rs`, the 12 x 12 LU): the other five angles
//!   from a root;
//! - `polish.rs`: damped Newton and verification of each candidate;
//! - `reference.rs` (tests only): the straightforward path that the fast one is
//!   tested against; `tests.rs`: unit tests of the steps.

mod aberth;
mod back_substitution;
mod chain;
mod determinant;
mod equations;
mod error;
mod lu;
mod polish;
mod product_form;
#[cfg(test)]
mod reference;
mod roots;
mod score;
#[cfg(test)]
mod tests;

pub use chain::SixRChain;
pub use error::SixRError;

use nalgebra::SMatrix;

/// `M(a)` and the dense matrices of its null vector ([`lu::Lu12`]).
type Mat12 = SMatrix<f64, 12, 12>;
/// A vector of the 12 monomials `x_b^i x_c^j` (`i <= 3, j <= 2`).
type Vec12 = SMatrix<f64, 12, 1>;

/// How [`SixRChain::solve`] computes the determinant samples and their roots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Path {
    /// The production path: [`determinant::det_block`], [`aberth::aberth`].
    Fast,
    /// The straightforward path, the reference of the tests: the dense 12 x 12 LU
    /// and the plain Aberth iteration ([`reference`]).
    #[cfg(test)]
    Reference,
}
