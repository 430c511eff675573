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
//! candidates are rejected later). Before the root finder, a certified bound (the grid
//! minimum against the interpolation error and the growth of `|f|` off the real axis)
//! proves for most clearly unreachable targets that no root lies within `4e-3` of the
//! real axis: no candidate, no root finding.
//!
//! Back substitution for each real root `a`: the null vector of `M(a)` (two steps of
//! inverse iteration) gives `x_b`, `x_c` as ratios of its monomials; `R psi = (H^T F')_8
//! phi(a, b, c)` gives `cos e, sin e, cos f, sin f`; the dropped joint follows from the
//! rotation of `X^-1 Y^-1 = Rz(theta_j)`. Every candidate is then polished by damped
//! Newton steps on the 6D residual (position, rotation vector) and kept only if forward
//! kinematics reproduces the target within `1e-9 * scale` and `1e-9` rad.
//!
//! # Formulations and degenerate cases
//!
//! `F` must not depend on the pose, so `E` may not lie inside `X`: the usable dropped
//! joints are 4, 5, 6 of the chain and 4, 5, 6 of the inverse chain
//! `T^-1 = L_6^-1 Rz(-theta_6) ... Rz(-theta_1) L_0^-1` (i.e. joints 3, 2, 1): six
//! formulations, in which the eliminated variable `a` is joint 3, 2, 1, 4, 5 or 6.
//! [`SixRChain::new`] scores each on three fixed test configurations (forward
//! kinematics, then the elimination) and keeps the best conditioned one that recovers
//! all three:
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

use std::f64::consts::{PI, TAU};
use std::sync::OnceLock;

use nalgebra::{Complex, DMatrix, Isometry3, Matrix6, SMatrix, Translation3, Vector3, Vector6};

use crate::jacobian::wrap_to_pi;
use crate::origin_bound::JointOriginBound;

/// Number of Raghavan-Roth equations.
const NEQ: usize = 14;
/// Samples of `det M(a)` (modes 0..=8 exactly, mode 9 as an aliasing check).
const NSAMPLES: usize = 18;
/// Degree of `det M(a)` as a trigonometric polynomial.
const DEGREE: usize = 8;
/// Relative tolerance of the verification, on position (times scale) and rotation (rad).
const VERIFY_TOL: f64 = 1e-9;
/// Solutions closer than this in every joint are one.
const DUPLICATE_TOL: f64 = 1e-7;
/// Newton iterations at most per candidate.
const MAX_NEWTON: usize = 24;
/// A formulation whose score is below this is not well posed.
const MIN_SCORE: f64 = 1e-7;
/// Largest mode-9 coefficient of `det M` (relative to its largest sample) for which
/// the samples are taken as a degree-8 polynomial rather than rounding noise.
const NOISE_LIMIT: f64 = 1e-6;
/// Maximum imaginary part (in angle) of an eigenvalue taken as a real root.
const MAX_IMAG_ANGLE: f64 = 2e-3;
/// Imaginary part (in angle) above which a candidate root whose real part polishes into
/// a solution also starts the back substitution at `Re + Im` (see [`trig_roots`]).
const NEAR_REAL_PAIR: f64 = 1e-12;
/// A back-substituted candidate whose residual (scaled position plus rotation) is
/// larger than this is spurious: a root's back substitution is accurate to the root's
/// error times the chain's lever arms (at most the scale, 1 after scaling).
const MAX_START_RESIDUAL: f64 = 0.5;
/// Newton iterations after which a candidate with a residual above
/// [`ABANDON_RESIDUAL`] is given up.
const ABANDON_AFTER: usize = 6;
/// See [`ABANDON_AFTER`].
const ABANDON_RESIDUAL: f64 = 1e-3;
/// Grid on which sign changes of `det M` seed the root finder.
const SEED_GRID: usize = 64;
/// Aberth-Ehrlich iterations after which a root at the rounding level is final.
const ABERTH_NOISE_AFTER: usize = 20;
/// Aberth-Ehrlich iterations at most.
const ABERTH_ITERATIONS: usize = 100;

type Mat12 = SMatrix<f64, 12, 12>;
/// A 6 x 9 block, row-major.
type Block = [[f64; 9]; 6];
type Vec12 = SMatrix<f64, 12, 1>;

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

/// A 6R chain in product form
/// `T(theta) = L_0 Rz(theta_1) L_1 Rz(theta_2) ... Rz(theta_6) L_6`,
/// with the pose-independent data of its inverse kinematics (module documentation).
#[derive(Debug, Clone)]
pub struct SixRChain {
    /// The links `L_0..L_6` as given.
    links: [Isometry3<f64>; 7],
    /// The links with translations divided by `scale`.
    scaled: [Isometry3<f64>; 7],
    /// Characteristic length: the sum of the link translations (1 if all are zero).
    scale: f64,
    /// The elimination order chosen in `new`.
    form: Formulation,
    /// `L_0^{-1}` and the joint-origin bound of `Rz(t_1) L_1 ... Rz(t_6) L_6`
    /// ([`JointOriginBound`]): a target it excludes has no solution, without
    /// the elimination.
    origin_bound: (Isometry3<f64>, JointOriginBound),
}

/// One elimination order: a chain (the given one or its inverse), the dropped joint
/// and the pose-independent coefficients `F`.
#[derive(Debug, Clone)]
struct Formulation {
    /// True for the inverse chain: `theta'_k = -theta_{5-k}`, target `T^-1`.
    reversed: bool,
    /// The dropped joint `j` (0-based, 3..=5) in this chain.
    drop: usize,
    /// The scaled links of this chain.
    links: [Isometry3<f64>; 7],
    /// `F`: row per equation, column `9 k_a + 3 k_b + k_c` with `k` in `{1, cos, sin}`.
    lhs: SMatrix<f64, NEQ, 27>,
}

/// The pose-dependent result of the elimination.
struct Elimination {
    /// The 6 x 9 blocks `P_1`, `P_c`, `P_s` of `M_1`, `M_c`, `M_s`: the 6 equations in
    /// the monomials `x_b^i x_c^j` (`i, j <= 2`, column `3 i + j`). `M` is
    /// `[P 0; 0 P]` with the lower copy shifted by 3 columns (multiplied by `x_b`).
    p: [Block; 3],
    /// The first 8 rows of `H^T F'`.
    top: SMatrix<f64, 8, 27>,
    /// `R` of `Q = H [R; 0]`.
    r: SMatrix<f64, 8, 8>,
    /// The loop link `E = L_6 T^-1 L_0`.
    e: Isometry3<f64>,
    /// Singular-value ratio of `Q` (only computed on request).
    q_cond: f64,
}

/// How [`SixRChain::solve`] computes the determinant samples and their roots.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Path {
    /// The production path: [`det_block`], [`aberth`].
    Fast,
    /// The straightforward path, the reference of the tests: the dense 12 x 12 LU
    /// ([`Elimination::det_samples_dense`]) and [`aberth_reference`].
    #[cfg(test)]
    Reference,
}

/// Interpolation nodes `{0, 2 pi/3, 4 pi/3}`.
const NODES: [f64; 3] = [0.0, TAU / 3.0, 2.0 * TAU / 3.0];

/// Weights taking the samples of `A + B cos(t) + C sin(t)` at [`NODES`] to `(A, B, C)`.
fn interp_weights() -> [[f64; 3]; 3] {
    let s = 1.0 / 3f64.sqrt();
    [
        [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
        [2.0 / 3.0, -1.0 / 3.0, -1.0 / 3.0],
        [0.0, s, -s],
    ]
}

/// Half-angle form of the basis `{1, cos, sin}` times `(1 + x^2)`: `1 + x^2`,
/// `1 - x^2`, `2x`, as coefficients of `x^0, x^1, x^2`.
const HALF_ANGLE: [[f64; 3]; 3] = [[1.0, 0.0, 1.0], [1.0, 0.0, -1.0], [0.0, 2.0, 0.0]];

fn rz(theta: f64) -> Isometry3<f64> {
    Isometry3::rotation(Vector3::z() * theta)
}

/// The 14 Raghavan-Roth quantities of the line `(l, p)`:
/// `l, p, l.p, p.p, l x p, (p.p) l - 2 (l.p) p`.
fn rr14(iso: &Isometry3<f64>) -> [f64; NEQ] {
    let l = iso.rotation * Vector3::z();
    let p = iso.translation.vector;
    let lp = l.dot(&p);
    let pp = p.dot(&p);
    let lxp = l.cross(&p);
    let q = l * pp - p * (2.0 * lp);
    [
        l.x, l.y, l.z, p.x, p.y, p.z, lp, pp, lxp.x, lxp.y, lxp.z, q.x, q.y, q.z,
    ]
}

/// `phi(a, b, c) = [1, c_a, s_a] (x) [1, c_b, s_b] (x) [1, c_c, s_c]`, entry
/// `9 k_a + 3 k_b + k_c`.
fn trig3(ta: f64, tb: f64, tc: f64) -> SMatrix<f64, 27, 1> {
    let (ca, cb, cc) = (trig(ta), trig(tb), trig(tc));
    SMatrix::<f64, 27, 1>::from_fn(|i, _| ca[i / 9] * cb[(i / 3) % 3] * cc[i % 3])
}

/// `[1, cos t, sin t]`.
fn trig(t: f64) -> [f64; 3] {
    let (s, c) = t.sin_cos();
    [1.0, c, s]
}

fn scaled_iso(iso: &Isometry3<f64>, scale: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(iso.translation.vector / scale),
        iso.rotation,
    )
}

impl Formulation {
    /// `(a, b, c, j, e, f)`: the loop read from the joint after the dropped one.
    fn order(&self) -> [usize; 6] {
        let j = self.drop;
        [j - 3, j - 2, j - 1, j, (j + 1) % 6, (j + 2) % 6]
    }

    /// The link after joint `i` in the loop (`E` after joint 6).
    fn link_after(&self, i: usize, e: &Isometry3<f64>) -> Isometry3<f64> {
        if i == 5 {
            *e
        } else {
            self.links[i + 1]
        }
    }

    fn new(reversed: bool, drop: usize, scaled: &[Isometry3<f64>; 7]) -> Formulation {
        let links = if reversed {
            std::array::from_fn(|k| scaled[6 - k].inverse())
        } else {
            *scaled
        };
        let mut form = Formulation {
            reversed,
            drop,
            links,
            lhs: SMatrix::zeros(),
        };
        let [a, b, c, ..] = form.order();
        let (la, lb, lc) = (links[a + 1], links[b + 1], links[c + 1]);
        let w = interp_weights();
        let mut samples = [[0.0; NEQ]; 27];
        for (ma, &ta) in NODES.iter().enumerate() {
            for (mb, &tb) in NODES.iter().enumerate() {
                for (mc, &tc) in NODES.iter().enumerate() {
                    let x = rz(ta) * la * rz(tb) * lb * rz(tc) * lc;
                    samples[9 * ma + 3 * mb + mc] = rr14(&x);
                }
            }
        }
        for ka in 0..3 {
            for kb in 0..3 {
                for kc in 0..3 {
                    for ma in 0..3 {
                        for mb in 0..3 {
                            for mc in 0..3 {
                                let wt = w[ka][ma] * w[kb][mb] * w[kc][mc];
                                let s = &samples[9 * ma + 3 * mb + mc];
                                for (k, v) in s.iter().enumerate() {
                                    form.lhs[(k, 9 * ka + 3 * kb + kc)] += wt * v;
                                }
                            }
                        }
                    }
                }
            }
        }
        form
    }

    /// Back substitution for a root `a` of `det M` (module documentation): `x_b`,
    /// `x_c` from the null vector of `M(a)`, `cos e, sin e, cos f, sin f` from
    /// `R psi = (H^T F')_8 phi(a, b, c)`, the dropped joint from `Rz(theta_j) = X^-1
    /// Y^-1`; the angles of the given chain (`None` if `R` is singular).
    fn back_substitute(&self, elim: &Elimination, ta: f64) -> Option<[f64; 6]> {
        let v = null_vector(&elim.matrix(ta));
        // Monomial x_b^i x_c^j at 3 i + j.
        let tb = ratio_angle(
            &v,
            (0..3).flat_map(|i| (0..3).map(move |j| (3 * i + j, 3 * (i + 1) + j))),
        );
        let tc = ratio_angle(
            &v,
            (0..4).flat_map(|i| (0..2).map(move |j| (3 * i + j, 3 * i + j + 1))),
        );
        let rhs = elim.top * trig3(ta, tb, tc);
        let psi = elim.r.solve_upper_triangular(&rhs)?;
        let te = psi[5].atan2(psi[2]);
        let tf = psi[1].atan2(psi[0]);
        let [ia, ib, ic, ij, ie, if_] = self.order();
        let x =
            rz(ta) * self.links[ia + 1] * rz(tb) * self.links[ib + 1] * rz(tc) * self.links[ic + 1];
        let y = self.link_after(ij, &elim.e)
            * rz(te)
            * self.link_after(ie, &elim.e)
            * rz(tf)
            * self.link_after(if_, &elim.e);
        let zj = (x.inverse() * y.inverse()).rotation.to_rotation_matrix();
        let tj = zj[(1, 0)].atan2(zj[(0, 0)]);
        let mut theta_f = [0.0; 6];
        theta_f[ia] = ta;
        theta_f[ib] = tb;
        theta_f[ic] = tc;
        theta_f[ij] = tj;
        theta_f[ie] = te;
        theta_f[if_] = tf;
        Some(if self.reversed {
            std::array::from_fn(|k| -theta_f[5 - k])
        } else {
            theta_f
        })
    }

    /// This formulation's target for the scaled target of the given chain.
    fn target(&self, target: &Isometry3<f64>) -> Isometry3<f64> {
        if self.reversed {
            target.inverse()
        } else {
            *target
        }
    }

    /// Steps 1-2 of the module documentation for the formulation's target `t`.
    fn eliminate(&self, t: &Isometry3<f64>, with_cond: bool) -> Elimination {
        let e = self.links[6] * t.inverse() * self.links[0];
        let [_, _, _, j, ei, fi] = self.order();
        let lj_inv = self.link_after(j, &e).inverse();
        let le_inv = self.link_after(ei, &e).inverse();
        let lf_inv = self.link_after(fi, &e).inverse();
        let mut samples = [[0.0; NEQ]; 9];
        for (me, &te) in NODES.iter().enumerate() {
            let inner = le_inv * rz(-te) * lj_inv;
            for (mf, &tf) in NODES.iter().enumerate() {
                samples[3 * me + mf] = rr14(&(lf_inv * rz(-tf) * inner));
            }
        }
        let w = interp_weights();
        let mut g = SMatrix::<f64, NEQ, 9>::zeros();
        for ke in 0..3 {
            for kf in 0..3 {
                for me in 0..3 {
                    for mf in 0..3 {
                        let wt = w[ke][me] * w[kf][mf];
                        for (k, v) in samples[3 * me + mf].iter().enumerate() {
                            g[(k, 3 * ke + kf)] += wt * v;
                        }
                    }
                }
            }
        }
        let mut fm = self.lhs;
        for k in 0..NEQ {
            fm[(k, 0)] -= g[(k, 0)];
        }
        let q: SMatrix<f64, NEQ, 8> = g.fixed_columns::<8>(1).into_owned();
        let q_cond = if with_cond {
            let sv = DMatrix::from_column_slice(NEQ, 8, q.as_slice())
                .svd(false, false)
                .singular_values;
            let max = sv.max();
            if max > 0.0 {
                sv.min() / max
            } else {
                0.0
            }
        } else {
            f64::NAN
        };
        let qr = q.qr();
        qr.q_tr_mul(&mut fm);
        let r = qr.r();
        let top = fm.fixed_rows::<8>(0).into_owned();
        let mut p = [[[0.0; 9]; 6]; 3];
        for (ka, pk) in p.iter_mut().enumerate() {
            for row in 0..6 {
                let mut poly = [[0.0; 3]; 3];
                for kb in 0..3 {
                    for kc in 0..3 {
                        let s = fm[(8 + row, 9 * ka + 3 * kb + kc)];
                        if s == 0.0 {
                            continue;
                        }
                        for ib in 0..3 {
                            for ic in 0..3 {
                                poly[ib][ic] += s * HALF_ANGLE[kb][ib] * HALF_ANGLE[kc][ic];
                            }
                        }
                    }
                }
                for ib in 0..3 {
                    for ic in 0..3 {
                        pk[row][3 * ib + ic] = poly[ib][ic];
                    }
                }
            }
        }
        Elimination {
            p,
            top,
            r,
            e,
            q_cond,
        }
    }
}

impl Elimination {
    /// `P(a) = P_1 + cos(a) P_c + sin(a) P_s` from `(cos a, sin a)`.
    fn block(&self, (c, s): (f64, f64)) -> Block {
        let [p1, pc, ps] = &self.p;
        std::array::from_fn(|r| std::array::from_fn(|j| p1[r][j] + c * pc[r][j] + s * ps[r][j]))
    }

    /// `M(a) = M_1 + cos(a) M_c + sin(a) M_s = [P(a) 0; 0 P(a)]` (lower copy shifted by
    /// 3 columns).
    fn matrix(&self, a: f64) -> Mat12 {
        let (s, c) = a.sin_cos();
        let p = self.block((c, s));
        let mut m = Mat12::zeros();
        for (r, row) in p.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                m[(r, j)] = *v;
                m[(r + 6, j + 3)] = *v;
            }
        }
        m
    }

    /// Samples `det M(2 pi n / 18)` ([`det_block`]).
    fn det_samples(&self) -> [f64; NSAMPLES] {
        let circle = sample_circle();
        std::array::from_fn(|n| det_block(&self.block(circle[n])))
    }

    /// Samples `det M(2 pi n / 18)` by the dense LU of the 12 x 12 matrix: the
    /// reference for [`Elimination::det_samples`].
    #[cfg(test)]
    fn det_samples_dense(&self) -> [f64; NSAMPLES] {
        std::array::from_fn(|n| Lu12::new(self.matrix(TAU * n as f64 / NSAMPLES as f64)).det())
    }
}

/// `det [P 0; 0 P]` (the lower copy shifted by 3 columns) for `P = [A_0 A_1 A_2]`
/// (6 x 3 blocks): columns 0..3 of `M` are nonzero only in the upper rows, columns
/// 9..12 only in the lower ones. Gaussian elimination with partial pivoting of the
/// upper rows on `A_0` and of the lower rows on `A_2` leaves the 3 x 6 Schur complements
/// `S_u`, `S_l` on the shared columns 3..9, and
///
/// ```text
/// det M = -det(pivots on A_0) det(pivots on A_2) det [S_u; S_l]
/// ```
///
/// (the sign: moving the 3 lower pivot rows before the 3 remaining upper rows). This is
/// Gaussian elimination with partial pivoting of `M` with columns ordered
/// `0..3, 9..12, 3..9`, i.e. as stable as the dense LU, at about half the work.
fn det_block(p: &Block) -> f64 {
    let mut upper = *p;
    let mut lower: Block = std::array::from_fn(|r| std::array::from_fn(|j| p[r][(j + 6) % 9]));
    let du = gepp(&mut upper, 3);
    let dl = gepp(&mut lower, 3);
    if du == 0.0 || dl == 0.0 {
        return 0.0;
    }
    let mut s: [[f64; 6]; 6] = std::array::from_fn(|r| {
        let row = if r < 3 { &upper[r + 3] } else { &lower[r] };
        std::array::from_fn(|j| row[j + 3])
    });
    -du * dl * gepp(&mut s, 6)
}

/// `steps` steps of Gaussian elimination with partial pivoting on the 6 rows of `a`:
/// returns the signed product of the pivots (the determinant of the leading
/// `steps x steps` block of the row-permuted matrix); rows `steps..6`, columns
/// `steps..N` then hold the Schur complement. Zero at the first zero pivot column.
fn gepp<const N: usize>(a: &mut [[f64; N]; 6], steps: usize) -> f64 {
    let mut det = 1.0;
    for k in 0..steps {
        let mut p = k;
        for i in k + 1..6 {
            if a[i][k].abs() > a[p][k].abs() {
                p = i;
            }
        }
        if p != k {
            a.swap(k, p);
            det = -det;
        }
        let pivot = a[k][k];
        if pivot == 0.0 {
            return 0.0;
        }
        det *= pivot;
        let inv = 1.0 / pivot;
        let pivot_row = a[k];
        for row in a.iter_mut().skip(k + 1) {
            let f = row[k] * inv;
            for j in k + 1..N {
                row[j] -= f * pivot_row[j];
            }
        }
    }
    det
}

/// `(cos, sin)` of the sample angles `2 pi m / 18`, `m = 0..18`.
fn sample_circle() -> &'static [(f64, f64); NSAMPLES] {
    static TABLE: OnceLock<[(f64, f64); NSAMPLES]> = OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|m| {
            let (s, c) = (TAU * m as f64 / NSAMPLES as f64).sin_cos();
            (c, s)
        })
    })
}

/// `(cos, sin)` of the seed grid angles `-pi + 2 pi (i + 1/2) / 64`.
fn seed_circle() -> &'static [(f64, f64); SEED_GRID] {
    static TABLE: OnceLock<[(f64, f64); SEED_GRID]> = OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|i| {
            let (s, c) = seed_angle(i).sin_cos();
            (c, s)
        })
    })
}

/// The seed grid angle `-pi + 2 pi (i + 1/2) / 64`.
fn seed_angle(i: usize) -> f64 {
    -PI + TAU * (i as f64 + 0.5) / SEED_GRID as f64
}

/// `(cos, sin)` of `k t_i`, `t_i = 2 pi i / 18`, at `[i][k]`, `k = 0..=8` (computed as
/// `k * t_i`, not reduced mod 18: the Fourier coefficients are bit for bit those of the
/// direct evaluation).
#[allow(clippy::type_complexity)]
fn fourier_table() -> &'static [[(f64, f64); DEGREE + 1]; NSAMPLES] {
    static TABLE: OnceLock<[[(f64, f64); DEGREE + 1]; NSAMPLES]> = OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|i| {
            let t = TAU * i as f64 / NSAMPLES as f64;
            std::array::from_fn(|k| {
                let (s, c) = (k as f64 * t).sin_cos();
                (c, s)
            })
        })
    })
}

/// Fourier coefficients `(a_k, b_k)`, `k = 0..=8`, of the samples, and the mode-9
/// (aliasing) coefficient: `a_k = 2/18 sum_i f_i cos(2 pi k i / 18)` (`1/18` for
/// `k = 0`), `b_k` likewise with `sin` (the angles from [`fourier_table`]).
fn fourier(samples: &[f64; NSAMPLES]) -> ([f64; DEGREE + 1], [f64; DEGREE + 1], f64) {
    let mut a = [0.0; DEGREE + 1];
    let mut b = [0.0; DEGREE + 1];
    let n = NSAMPLES as f64;
    let table = fourier_table();
    for (i, &f) in samples.iter().enumerate() {
        for k in 0..=DEGREE {
            let (c, s) = table[i][k];
            a[k] += f * c;
            b[k] += f * s;
        }
    }
    a[0] /= n;
    for k in 1..=DEGREE {
        a[k] *= 2.0 / n;
        b[k] *= 2.0 / n;
    }
    let nyquist = samples
        .iter()
        .enumerate()
        .map(|(i, f)| if i % 2 == 0 { *f } else { -*f })
        .sum::<f64>()
        / n;
    (a, b, nyquist)
}

/// `cos(k phi) (1 + x^2)^8` and `sin(k phi) (1 + x^2)^8` as polynomials in
/// `x = tan(phi / 2)` (coefficients of `x^0..x^16`), `k = 0..=8`:
/// `e^{i k phi} (1 + x^2)^8 = (1 + i x)^{2k} (1 + x^2)^{8-k}`.
#[allow(clippy::type_complexity)]
fn half_angle_table() -> &'static ([[f64; 17]; 9], [[f64; 17]; 9]) {
    static TABLE: OnceLock<([[f64; 17]; 9], [[f64; 17]; 9])> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut cos_t = [[0.0; 17]; 9];
        let mut sin_t = [[0.0; 17]; 9];
        for k in 0..=DEGREE {
            // (1 + i x)^{2k}: real and imaginary coefficients.
            let n = 2 * k;
            let mut re = [0.0; 17];
            let mut im = [0.0; 17];
            let mut binom = 1.0;
            for m in 0..=n {
                if m > 0 {
                    binom = binom * (n + 1 - m) as f64 / m as f64;
                }
                match m % 4 {
                    0 => re[m] = binom,
                    1 => im[m] = binom,
                    2 => re[m] = -binom,
                    _ => im[m] = -binom,
                }
            }
            // (1 + x^2)^{8-k}.
            let p = DEGREE - k;
            let mut w = [0.0; 17];
            let mut binom = 1.0;
            for q in 0..=p {
                if q > 0 {
                    binom = binom * (p + 1 - q) as f64 / q as f64;
                }
                w[2 * q] = binom;
            }
            for i in 0..=n {
                for q in 0..=2 * p {
                    cos_t[k][i + q] += re[i] * w[q];
                    sin_t[k][i + q] += im[i] * w[q];
                }
            }
        }
        (cos_t, sin_t)
    })
}

/// The real and near-real roots `theta` of the trigonometric polynomial with
/// coefficients `(a, b)`, with `delta + pi` the angle of its largest sample (module
/// documentation), as `(Re theta, Im theta)` to first order, `|Im theta| <=
/// MAX_IMAG_ANGLE`. A near-real complex pair `re +- i imag` may be a close pair of real
/// roots `re +- d` turned complex by the rounding of the determinant (`d` and `imag`
/// both of the order of the square root of that error).
fn trig_roots(
    a: &[f64; DEGREE + 1],
    b: &[f64; DEGREE + 1],
    delta: f64,
    path: Path,
) -> Vec<(f64, f64)> {
    let (cos_t, sin_t) = half_angle_table();
    // Coefficients of f(delta + phi) in cos(k phi), sin(k phi).
    let mut g = [0.0; 17];
    let mut shifted = [(0.0, 0.0); DEGREE + 1];
    for k in 0..=DEGREE {
        let (s, c) = (k as f64 * delta).sin_cos();
        let ak = a[k] * c + b[k] * s;
        let bk = b[k] * c - a[k] * s;
        shifted[k] = (ak, bk);
        for m in 0..17 {
            g[m] += ak * cos_t[k][m] + bk * sin_t[k][m];
        }
    }
    let lead = g[16];
    if lead == 0.0 || !lead.is_finite() {
        return Vec::new();
    }
    // Scale x = rho y so that the monic coefficients are at most one (Fujiwara).
    let mut rho: f64 = 0.0;
    for (m, gm) in g.iter().enumerate().take(16) {
        rho = rho.max((gm / lead).abs().powf(1.0 / (16 - m) as f64));
    }
    if rho == 0.0 || !rho.is_finite() {
        rho = 1.0;
    }
    let mut monic = [0.0; 17];
    for m in 0..16 {
        monic[m] = g[m] / lead * rho.powi(m as i32 - 16);
    }
    monic[16] = 1.0;
    // Seeds: the sign changes of f(delta + phi) on a grid of phi in (-pi, pi).
    let mut seeds = [0.0; 16];
    let mut nseeds = 0;
    let mut previous = (0.0, 0.0);
    let (mut fmin, mut fmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for (i, &(c1, s1)) in seed_circle().iter().enumerate() {
        let phi = seed_angle(i);
        let (mut ck, mut sk) = (1.0, 0.0);
        let mut f = 0.0;
        for &(ak, bk) in &shifted {
            f += ak * ck + bk * sk;
            (ck, sk) = (ck * c1 - sk * s1, sk * c1 + ck * s1);
        }
        if i > 0 && nseeds < 16 && (f < 0.0) != (previous.1 < 0.0) {
            let root = previous.0 + (phi - previous.0) * previous.1 / (previous.1 - f);
            seeds[nseeds] = (root / 2.0).tan() / rho;
            nseeds += 1;
        }
        previous = (phi, f);
        fmin = fmin.min(f);
        fmax = fmax.max(f);
    }
    // The common case of an unreachable target: no candidate, proved without the
    // root finder (not in the reference path).
    if path == Path::Fast && no_root_near_real_axis(&shifted, fmin, fmax) {
        return Vec::new();
    }
    let eig = match path {
        Path::Fast => aberth(&monic, &seeds[..nseeds]),
        #[cfg(test)]
        Path::Reference => aberth_reference(&monic, &seeds[..nseeds]),
    };
    let mut roots = Vec::with_capacity(16);
    for z in eig.iter() {
        let (xr, xi) = (z.re * rho, z.im * rho);
        // d theta = 2 dx / (1 + x^2).
        let imag = 2.0 * xi / (1.0 + xr * xr);
        if imag.abs() <= MAX_IMAG_ANGLE {
            roots.push((delta + 2.0 * xr.atan(), imag));
        }
    }
    roots
}

/// Strip half-width (in angle) in which [`no_root_near_real_axis`] excludes roots:
/// twice [`MAX_IMAG_ANGLE`] (whose roots have `|Im theta| <= atanh(2e-3) < 2.0001e-3`),
/// the margin covering the rounding of the root finder's polynomial.
const CERTIFIED_STRIP: f64 = 2.0 * MAX_IMAG_ANGLE;

/// A proof that `f(theta) = sum_k (a_k cos k theta + b_k sin k theta)` has no root with
/// `|Im theta| <= CERTIFIED_STRIP` (so that [`trig_roots`] has no candidate), from its
/// minimum `fmin` and maximum `fmax` on the 64-point seed grid (spacing `h`):
///
/// - on the real line, between two grid points `f >= min(f_i, f_i+1) - h^2/8 max |f''|`
///   (linear interpolation error), `max |f''| <= sum_k k^2 |c_k|`, `|c_k| =
///   sqrt(a_k^2 + b_k^2)`;
/// - off it, `|f(t + i y) - f(t)| <= sum_k |c_k| sinh(k |y|)` (`|cos(u + i v) - cos u|
///   <= sinh |v|`).
///
/// So if the grid values have one sign and `min |f_i| > h^2/8 sum k^2 |c_k| + sum |c_k|
/// sinh(k eta) + rounding`, then `|f| > 0` on the strip `|Im theta| <= eta`.
fn no_root_near_real_axis(c: &[(f64, f64); DEGREE + 1], fmin: f64, fmax: f64) -> bool {
    let low = if fmin > 0.0 {
        fmin
    } else if fmax < 0.0 {
        -fmax
    } else {
        return false;
    };
    let h = TAU / SEED_GRID as f64;
    let (mut curvature, mut strip, mut total) = (0.0, 0.0, c[0].0.abs());
    for (k, &(ak, bk)) in c.iter().enumerate().skip(1) {
        let ck = (ak * ak + bk * bk).sqrt();
        let kf = k as f64;
        curvature += kf * kf * ck;
        strip += ck * (kf * CERTIFIED_STRIP).sinh();
        total += ck;
    }
    let bound = h * h / 8.0 * curvature + strip + 1e-12 * total;
    low > bound
}

/// All 16 complex roots of the monic polynomial `sum_m c_m y^m` (`|c_m| <= 1`) by the
/// Aberth-Ehrlich simultaneous iteration: `y_k -= w / (1 - w sum_{j != k} 1/(y_k -
/// y_j))`, `w = p(y_k) / p'(y_k)`. Unlike Newton from the companion eigenvalues, it
/// keeps close pairs of real roots apart (the repulsion term), and with the backward
/// stable Horner evaluation its roots are exact roots of a nearby polynomial.
///
/// `seeds` are real starting points (the sign changes of the polynomial); the other
/// iterates start on a circle.
///
/// Moduli are `sqrt(|z|^2)` rather than `hypot` (the scaling puts the roots in
/// `|y| <= 2`; an iterate far enough out for `|z|^2` to overflow overflows `p(z)`
/// anyway), and `1 / d = conj(d) / |d|^2` with one division: the same iteration as
/// `aberth_reference` (the test reference) to rounding, at a fraction of the cost.
fn aberth(c: &[f64; 17], seeds: &[f64]) -> [Complex<f64>; 16] {
    // Starting points on the circles of the Newton polygon (upper convex hull of
    // (m, log |c_m|)): a segment from i to j holds j - i roots of modulus
    // (|c_i| / |c_j|)^(1 / (j - i)).
    let logc: [f64; 17] = std::array::from_fn(|m| {
        if c[m] == 0.0 {
            f64::NEG_INFINITY
        } else {
            c[m].abs().ln()
        }
    });
    let mut hull = [0usize; 17];
    let mut nh = 0;
    for m in 0..17 {
        if logc[m] == f64::NEG_INFINITY {
            continue;
        }
        while nh >= 2 {
            let (i, j) = (hull[nh - 2], hull[nh - 1]);
            // Remove j if it lies on or below the segment from i to m.
            let cross = (logc[j] - logc[i]) * (m - i) as f64 - (logc[m] - logc[i]) * (j - i) as f64;
            if cross <= 0.0 {
                nh -= 1;
            } else {
                break;
            }
        }
        hull[nh] = m;
        nh += 1;
    }
    let mut y = [Complex::new(0.0, 0.0); 16];
    let mut filled = 0;
    for w in hull[..nh].windows(2) {
        let (i, j) = (w[0], w[1]);
        let radius = ((logc[i] - logc[j]) / (j - i) as f64)
            .exp()
            .clamp(1e-12, 1e12);
        for k in 0..j - i {
            if filled < 16 {
                let angle = TAU * k as f64 / (j - i) as f64 + 0.4 + 0.1 * filled as f64;
                y[filled] = Complex::from_polar(radius, angle);
                filled += 1;
            }
        }
    }
    for (k, yk) in y.iter_mut().enumerate().skip(filled) {
        *yk = Complex::from_polar(1.0, TAU * k as f64 / 16.0 + 0.4);
    }
    // Each real seed replaces the nearest starting point not yet replaced.
    let mut replaced = [false; 16];
    for &x in seeds {
        let seed = Complex::new(x, 0.0);
        let mut best = (usize::MAX, f64::INFINITY);
        for (k, yk) in y.iter().enumerate() {
            let d = (yk - seed).norm_sqr();
            if !replaced[k] && d < best.1 {
                best = (k, d);
            }
        }
        if best.0 < 16 {
            y[best.0] = seed;
            replaced[best.0] = true;
        }
    }
    let mut done = [false; 16];
    for iteration in 0..ABERTH_ITERATIONS {
        let mut all_done = true;
        for k in 0..16 {
            if done[k] {
                continue;
            }
            let z = y[k];
            let mut p = Complex::new(c[16], 0.0);
            let mut dp = Complex::new(0.0, 0.0);
            let mut bound = c[16].abs();
            let zn = z.norm_sqr().sqrt();
            for m in (0..16).rev() {
                dp = dp * z + p;
                p = p * z + c[m];
                bound = bound * zn + c[m].abs();
            }
            // At the rounding level of Horner's rule no step can improve the root
            // (this also stops the slow, linear convergence on multiple roots); not
            // in the first iterations, in which an iterate may cross a cluster of
            // roots on its way to a root beside it.
            let pn = p.norm_sqr().sqrt();
            if pn == 0.0 || (iteration >= ABERTH_NOISE_AFTER && pn <= 1024.0 * f64::EPSILON * bound)
            {
                done[k] = true;
                continue;
            }
            let ratio = p / dp;
            let mut sum = Complex::new(0.0, 0.0);
            for (j, yj) in y.iter().enumerate() {
                if j != k {
                    // 1 / d = conj(d) / |d|^2, one division.
                    let d = z - yj;
                    let inv = 1.0 / d.norm_sqr();
                    sum += Complex::new(d.re * inv, -d.im * inv);
                }
            }
            let w = ratio / (Complex::new(1.0, 0.0) - ratio * sum);
            if !(w.re.is_finite() && w.im.is_finite()) {
                done[k] = true;
                continue;
            }
            y[k] = z - w;
            if w.norm_sqr().sqrt() <= 1e-15 * (z.norm_sqr().sqrt() + 1e-300) {
                done[k] = true;
            } else {
                all_done = false;
            }
        }
        if all_done {
            break;
        }
    }
    y
}

/// The straightforward [`aberth`] (complex moduli by `hypot`), kept as the test
/// reference: all 16 complex roots of the monic polynomial `sum_m c_m y^m` (`|c_m| <= 1`) by the
/// Aberth-Ehrlich simultaneous iteration: `y_k -= w / (1 - w sum_{j != k} 1/(y_k -
/// y_j))`, `w = p(y_k) / p'(y_k)`. Unlike Newton from the companion eigenvalues, it
/// keeps close pairs of real roots apart (the repulsion term), and with the backward
/// stable Horner evaluation its roots are exact roots of a nearby polynomial.
///
/// `seeds` are real starting points (the sign changes of the polynomial); the other
/// iterates start on a circle.
#[cfg(test)]
fn aberth_reference(c: &[f64; 17], seeds: &[f64]) -> [Complex<f64>; 16] {
    // Starting points on the circles of the Newton polygon (upper convex hull of
    // (m, log |c_m|)): a segment from i to j holds j - i roots of modulus
    // (|c_i| / |c_j|)^(1 / (j - i)).
    let logc: [f64; 17] = std::array::from_fn(|m| {
        if c[m] == 0.0 {
            f64::NEG_INFINITY
        } else {
            c[m].abs().ln()
        }
    });
    let mut hull = [0usize; 17];
    let mut nh = 0;
    for m in 0..17 {
        if logc[m] == f64::NEG_INFINITY {
            continue;
        }
        while nh >= 2 {
            let (i, j) = (hull[nh - 2], hull[nh - 1]);
            // Remove j if it lies on or below the segment from i to m.
            let cross = (logc[j] - logc[i]) * (m - i) as f64 - (logc[m] - logc[i]) * (j - i) as f64;
            if cross <= 0.0 {
                nh -= 1;
            } else {
                break;
            }
        }
        hull[nh] = m;
        nh += 1;
    }
    let mut y = [Complex::new(0.0, 0.0); 16];
    let mut filled = 0;
    for w in hull[..nh].windows(2) {
        let (i, j) = (w[0], w[1]);
        let radius = ((logc[i] - logc[j]) / (j - i) as f64)
            .exp()
            .clamp(1e-12, 1e12);
        for k in 0..j - i {
            if filled < 16 {
                let angle = TAU * k as f64 / (j - i) as f64 + 0.4 + 0.1 * filled as f64;
                y[filled] = Complex::from_polar(radius, angle);
                filled += 1;
            }
        }
    }
    for (k, yk) in y.iter_mut().enumerate().skip(filled) {
        *yk = Complex::from_polar(1.0, TAU * k as f64 / 16.0 + 0.4);
    }
    // Each real seed replaces the nearest starting point not yet replaced.
    let mut replaced = [false; 16];
    for &x in seeds {
        let seed = Complex::new(x, 0.0);
        let mut best = (usize::MAX, f64::INFINITY);
        for (k, yk) in y.iter().enumerate() {
            let d = (yk - seed).norm();
            if !replaced[k] && d < best.1 {
                best = (k, d);
            }
        }
        if best.0 < 16 {
            y[best.0] = seed;
            replaced[best.0] = true;
        }
    }
    let mut done = [false; 16];
    for iteration in 0..ABERTH_ITERATIONS {
        let mut all_done = true;
        for k in 0..16 {
            if done[k] {
                continue;
            }
            let z = y[k];
            let mut p = Complex::new(c[16], 0.0);
            let mut dp = Complex::new(0.0, 0.0);
            let mut bound = c[16].abs();
            let zn = z.norm();
            for m in (0..16).rev() {
                dp = dp * z + p;
                p = p * z + c[m];
                bound = bound * zn + c[m].abs();
            }
            // At the rounding level of Horner's rule no step can improve the root
            // (this also stops the slow, linear convergence on multiple roots); not
            // in the first iterations, in which an iterate may cross a cluster of
            // roots on its way to a root beside it.
            if p.norm() == 0.0
                || (iteration >= ABERTH_NOISE_AFTER && p.norm() <= 1024.0 * f64::EPSILON * bound)
            {
                done[k] = true;
                continue;
            }
            let ratio = p / dp;
            let mut sum = Complex::new(0.0, 0.0);
            for (j, yj) in y.iter().enumerate() {
                if j != k {
                    sum += (z - yj).inv();
                }
            }
            let w = ratio / (Complex::new(1.0, 0.0) - ratio * sum);
            if !(w.re.is_finite() && w.im.is_finite()) {
                done[k] = true;
                continue;
            }
            y[k] = z - w;
            if w.norm() <= 1e-15 * (z.norm() + 1e-300) {
                done[k] = true;
            } else {
                all_done = false;
            }
        }
        if all_done {
            break;
        }
    }
    y
}

/// Gaussian elimination with partial pivoting of a 12 x 12 matrix (row-major arrays),
/// for the null vector of `M(a)` at each root ([`null_vector`]); the determinant
/// samples use the block structure instead ([`det_block`]).
struct Lu12 {
    lu: [[f64; 12]; 12],
    perm: [usize; 12],
    /// The permutation's sign (for the determinant of the dense reference in tests).
    #[cfg_attr(not(test), allow(dead_code))]
    sign: f64,
}

impl Lu12 {
    fn new(m: Mat12) -> Lu12 {
        let mut lu = [[0.0; 12]; 12];
        for (c, col) in m.column_iter().enumerate() {
            for (r, v) in col.iter().enumerate() {
                lu[r][c] = *v;
            }
        }
        let mut perm: [usize; 12] = std::array::from_fn(|i| i);
        let mut sign = 1.0;
        for k in 0..12 {
            let mut p = k;
            let mut best = lu[k][k].abs();
            for (i, row) in lu.iter().enumerate().skip(k + 1) {
                if row[k].abs() > best {
                    best = row[k].abs();
                    p = i;
                }
            }
            if p != k {
                lu.swap(k, p);
                perm.swap(k, p);
                sign = -sign;
            }
            let pivot = lu[k][k];
            if pivot == 0.0 {
                continue;
            }
            let (upper, lower) = lu.split_at_mut(k + 1);
            let pivot_row = &upper[k];
            for row in lower.iter_mut() {
                let f = row[k] / pivot;
                row[k] = f;
                if f != 0.0 {
                    for (x, y) in row[k + 1..].iter_mut().zip(&pivot_row[k + 1..]) {
                        *x -= f * y;
                    }
                }
            }
        }
        Lu12 { lu, perm, sign }
    }

    #[cfg(test)]
    fn det(&self) -> f64 {
        (0..12).map(|k| self.lu[k][k]).product::<f64>() * self.sign
    }

    /// Solves `M x = b`, replacing zero pivots by a tiny one (inverse iteration only
    /// needs the direction).
    fn solve(&self, b: &Vec12) -> Vec12 {
        let amax = self
            .lu
            .iter()
            .flatten()
            .fold(0.0_f64, |m, v| m.max(v.abs()));
        let tiny = 1e-300_f64.max(amax * 1e-17);
        let mut x = [0.0; 12];
        for i in 0..12 {
            x[i] = b[self.perm[i]];
            for k in 0..i {
                x[i] -= self.lu[i][k] * x[k];
            }
        }
        for i in (0..12).rev() {
            for k in i + 1..12 {
                x[i] -= self.lu[i][k] * x[k];
            }
            let p = self.lu[i][i];
            x[i] /= if p.abs() < tiny { tiny } else { p };
        }
        Vec12::from_column_slice(&x)
    }
}

/// Null vector of a (nearly) singular `M` by two steps of inverse iteration.
fn null_vector(m: &Mat12) -> Vec12 {
    let lu = Lu12::new(*m);
    let mut v = Vec12::from_fn(|i, _| 1.0 + 0.1 * i as f64);
    for _ in 0..2 {
        v = lu.solve(&v);
        let n = v.norm();
        if !(n.is_finite() && n > 0.0) {
            break;
        }
        v /= n;
    }
    v
}

/// Angle `t` with `tan(t/2) = num/den` read from the best-scaled consecutive pair of
/// monomials `(den, num)` of `v`.
fn ratio_angle(v: &Vec12, pairs: impl Iterator<Item = (usize, usize)>) -> f64 {
    let mut best = (0.0, 0.0, -1.0);
    for (den, num) in pairs {
        let w = v[den] * v[den] + v[num] * v[num];
        if w > best.2 {
            best = (v[num], v[den], w);
        }
    }
    2.0 * best.0.atan2(best.1)
}

/// Forward kinematics of a product-form chain and its geometric Jacobian `[v; omega]`.
fn fk_jacobian(links: &[Isometry3<f64>; 7], theta: &[f64; 6]) -> (Isometry3<f64>, Matrix6<f64>) {
    let mut frame = links[0];
    let mut axes = [(Vector3::zeros(), Vector3::zeros()); 6];
    for i in 0..6 {
        axes[i] = (frame.translation.vector, frame.rotation * Vector3::z());
        frame = frame * rz(theta[i]) * links[i + 1];
    }
    let p = frame.translation.vector;
    let mut jac = Matrix6::zeros();
    for (i, (o, z)) in axes.iter().enumerate() {
        let v = z.cross(&(p - o));
        jac.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
        jac.fixed_view_mut::<3, 1>(3, i).copy_from(z);
    }
    (frame, jac)
}

fn forward_links(links: &[Isometry3<f64>; 7], theta: &[f64; 6]) -> Isometry3<f64> {
    let mut frame = links[0];
    for i in 0..6 {
        frame = frame * rz(theta[i]) * links[i + 1];
    }
    frame
}

/// The 6D residual `[p_t - p; rotation vector of R_t R^T]`.
fn residual(target: &Isometry3<f64>, pose: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - pose.translation.vector;
    let dw = (target.rotation * pose.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dw.x, dw.y, dw.z)
}

/// Damped Newton on the 6D residual; the polished angles if they verify.
fn polish(
    links: &[Isometry3<f64>; 7],
    target: &Isometry3<f64>,
    mut theta: [f64; 6],
) -> Option<[f64; 6]> {
    let mut converged = false;
    for iteration in 0..MAX_NEWTON {
        let (pose, jac) = fk_jacobian(links, &theta);
        let r = residual(target, &pose);
        let (ep, ew) = (r.fixed_rows::<3>(0).norm(), r.fixed_rows::<3>(3).norm());
        if !(ep.is_finite() && ew.is_finite()) || (iteration == 0 && ep + ew > MAX_START_RESIDUAL) {
            return None;
        }
        if ep <= 1e-13 && ew <= 1e-13 {
            converged = true;
            break;
        }
        // Newton converges quadratically from a root's back substitution; a
        // candidate still far after a few steps is spurious.
        if iteration >= ABANDON_AFTER && ep + ew > ABANDON_RESIDUAL {
            return None;
        }
        let step = match jac.lu().solve(&r) {
            Some(s) if s.iter().all(|v| v.is_finite()) && s.norm() < 1.0 => s,
            _ => {
                // Levenberg-Marquardt step near a singularity, at most 0.5 rad.
                let jt = jac.transpose();
                let lambda = 1e-6 * (1.0 + r.norm());
                let a = jt * jac + Matrix6::identity() * lambda;
                let s = a.cholesky()?.solve(&(jt * r));
                let n = s.norm();
                if n > 0.5 {
                    s * (0.5 / n)
                } else {
                    s
                }
            }
        };
        for i in 0..6 {
            theta[i] += step[i];
        }
    }
    if !converged {
        let r = residual(target, &forward_links(links, &theta));
        if r.fixed_rows::<3>(0).norm() > VERIFY_TOL || r.fixed_rows::<3>(3).norm() > VERIFY_TOL {
            return None;
        }
    }
    Some(theta.map(wrap_to_pi))
}

fn same_solution(a: &[f64; 6], b: &[f64; 6], tol: f64) -> bool {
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

/// Joint configurations on which `new` scores the formulations (generic, fixed).
const TEST_CONFIGS: [[f64; 6]; 3] = [
    [0.71, -1.27, 2.13, 0.43, -2.61, 1.89],
    [-2.37, 0.93, -0.51, 2.77, 1.17, -0.29],
    [1.53, 2.41, 0.87, -1.61, 0.37, -2.83],
];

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

        let mut scored = Vec::with_capacity(6);
        for reversed in [false, true] {
            for drop in [5, 4, 3] {
                let form = Formulation::new(reversed, drop, &scaled);
                let score = score(&form, &scaled);
                scored.push((score, form));
            }
        }
        scored.sort_by(|x, y| y.0.total_cmp(&x.0));
        let best = scored[0].0;
        for (score, form) in scored {
            if score.is_nan() || score < MIN_SCORE {
                break;
            }
            let chain = SixRChain {
                links,
                scaled,
                scale,
                form,
                origin_bound: (
                    links[0].inverse(),
                    JointOriginBound::new(&links[1..]).expect("six joints"),
                ),
            };
            let recovers = TEST_CONFIGS.iter().all(|theta| {
                let target = forward_links(&scaled, theta);
                let wrapped = theta.map(wrap_to_pi);
                chain
                    .solve_scaled(&target)
                    .iter()
                    .any(|s| same_solution(s, &wrapped, 1e-6))
            });
            if recovers {
                return Ok(chain);
            }
        }
        Err(SixRError::IllPosed {
            best: if best.is_finite() { best } else { 0.0 },
        })
    }

    /// `T(theta) = L_0 Rz(theta_1) L_1 ... Rz(theta_6) L_6`.
    pub fn forward(&self, theta: &[f64; 6]) -> Isometry3<f64> {
        forward_links(&self.links, theta)
    }

    /// Every real solution of `T(theta) = target` (module documentation): roots of
    /// `det M(a) = 0` for the eliminated joint, back substitution, damped Newton
    /// polishing on the 6D residual, verification by forward kinematics (position
    /// within `1e-9 * scale`, rotation within `1e-9` rad); angles in `(-pi, pi]`,
    /// duplicates within `1e-7` rad in every joint removed. Empty for an unreachable
    /// (or non-finite) target.
    pub fn solve(&self, target: &Isometry3<f64>) -> Vec<[f64; 6]> {
        let finite = target.translation.vector.iter().all(|v| v.is_finite())
            && target.rotation.coords.iter().all(|v| v.is_finite());
        if !finite {
            return Vec::new();
        }
        let (l0_inv, bound) = &self.origin_bound;
        if bound.excludes(&(l0_inv * target)) {
            return Vec::new();
        }
        self.solve_scaled(&scaled_iso(target, self.scale))
    }

    fn solve_scaled(&self, target: &Isometry3<f64>) -> Vec<[f64; 6]> {
        self.solve_scaled_with(target, Path::Fast)
    }

    fn solve_scaled_with(&self, target: &Isometry3<f64>, path: Path) -> Vec<[f64; 6]> {
        let form = &self.form;
        let t = form.target(target);
        let elim = form.eliminate(&t, false);
        let samples = match path {
            Path::Fast => elim.det_samples(),
            #[cfg(test)]
            Path::Reference => elim.det_samples_dense(),
        };
        if !samples.iter().all(|f| f.is_finite()) {
            return Vec::new();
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
                    if !out.iter().any(|o| same_solution(o, &s, DUPLICATE_TOL)) {
                        out.push(s);
                    }
                    true
                }
                None => false,
            }
        };
        for (re, imag) in roots {
            // A near-real complex pair may be a close pair of real roots turned
            // complex by rounding ([`trig_roots`]): if its real part reaches one
            // solution, `re + imag` (for the conjugate `re - imag`) may reach the other.
            if try_start(re) && imag.abs() > NEAR_REAL_PAIR {
                try_start(re + imag);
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
}

/// The conditioning score of a formulation (module documentation): the minimum over
/// the test configurations of `sigma_min(Q) / sigma_max(Q)` and of
/// `|d det M / da|` at the test root over `8 max |det M|`; zero if the samples of
/// `det M` are rounding noise (their mode 9 is not negligible).
fn score(form: &Formulation, scaled: &[Isometry3<f64>; 7]) -> f64 {
    let mut score = f64::INFINITY;
    for theta in &TEST_CONFIGS {
        let t = form.target(&forward_links(scaled, theta));
        let elim = form.eliminate(&t, true);
        let samples = elim.det_samples();
        let max = samples.iter().fold(0.0_f64, |m, f| m.max(f.abs()));
        // An identically singular M gives samples that are rounding noise, which
        // shows in the mode that a degree-8 polynomial cannot have.
        let (a, b, nyquist) = fourier(&samples);
        if !(max.is_finite() && max > 0.0 && nyquist.abs() <= NOISE_LIMIT * max) {
            return 0.0;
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
        score = score.min(elim.q_cond).min(root_ratio);
    }
    if score.is_finite() {
        score
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_links(seed: u64) -> [Isometry3<f64>; 7] {
        let mut s = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut r = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        std::array::from_fn(|_| {
            Isometry3::new(
                Vector3::new(r(), r(), r()),
                Vector3::new(r() * 3.0, r() * 3.0, r() * 3.0),
            )
        })
    }

    /// The 14 equations of each side are trigonometric polynomials of degree one in
    /// each angle: the interpolated `F` reproduces the loop at random angles.
    #[test]
    fn lhs_interpolation_is_exact() {
        let links = random_links(3);
        let scaled: [Isometry3<f64>; 7] = std::array::from_fn(|i| scaled_iso(&links[i], 5.0));
        for drop in [3, 4, 5] {
            let form = Formulation::new(false, drop, &scaled);
            let [a, b, c, ..] = form.order();
            for (ta, tb, tc) in [(0.3, -1.1, 2.5), (2.9, 0.4, -0.7)] {
                let x = rz(ta) * scaled[a + 1] * rz(tb) * scaled[b + 1] * rz(tc) * scaled[c + 1];
                let exact = rr14(&x);
                let phi = trig3(ta, tb, tc);
                for (k, e) in exact.iter().enumerate() {
                    let v = form.lhs.row(k).dot(&phi.transpose());
                    assert!((v - e).abs() < 1e-12, "drop {drop} eq {k}: {v} vs {e}");
                }
            }
        }
    }

    /// `det M(a)` is a trigonometric polynomial of degree 8 (not 12): the spurious
    /// factor `(1 + x^2)^4` of Manocha-Canny. Checked with 32 samples.
    #[test]
    fn block_determinant_matches_dense_lu() {
        for seed in 0..20 {
            let links = random_links(seed);
            let scaled: [Isometry3<f64>; 7] = std::array::from_fn(|i| scaled_iso(&links[i], 6.0));
            let form = Formulation::new(seed % 2 == 0, 3 + (seed as usize % 3), &scaled);
            let t = forward_links(&scaled, &TEST_CONFIGS[seed as usize % 3]);
            let elim = form.eliminate(&form.target(&t), false);
            let fast = elim.det_samples();
            let dense = elim.det_samples_dense();
            let max = dense.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            for (f, d) in fast.iter().zip(&dense) {
                assert!((f - d).abs() <= 1e-12 * max, "seed {seed}: {f} vs {d}");
            }
        }
    }

    /// The PUMA-560 in DH form (`alpha, a, d` per joint).
    fn puma_links() -> [Isometry3<f64>; 7] {
        let rows = [
            (PI / 2.0, 0.0, 0.0),
            (0.0, 0.4318, 0.0),
            (-PI / 2.0, 0.0203, 0.15005),
            (PI / 2.0, 0.0, 0.4318),
            (-PI / 2.0, 0.0, 0.0),
            (0.0, 0.0, 0.0),
        ];
        let mut links = [Isometry3::identity(); 7];
        for (i, (alpha, a, d)) in rows.into_iter().enumerate() {
            links[i + 1] = Isometry3::translation(0.0, 0.0, d)
                * Isometry3::translation(a, 0.0, 0.0)
                * Isometry3::rotation(Vector3::x() * alpha);
        }
        links
    }

    /// Uniform numbers in `[-1, 1)` (xorshift).
    fn uniform(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    /// A configuration of `links` at which the 6R Jacobian is singular (a sign change
    /// of `det J` along joint `k` from `theta`, bisected), if the scan finds one.
    fn singular_config(links: &[Isometry3<f64>; 7], theta: [f64; 6], k: usize) -> Option<[f64; 6]> {
        let det = |t: f64| {
            let mut th = theta;
            th[k] = t;
            fk_jacobian(links, &th).1.determinant()
        };
        let n = 64;
        let mut prev = (-PI, det(-PI));
        for i in 1..=n {
            let t = -PI + TAU * i as f64 / n as f64;
            let f = det(t);
            if (f < 0.0) != (prev.1 < 0.0) {
                let (mut lo, mut hi, flo) = (prev.0, t, prev.1);
                for _ in 0..80 {
                    let mid = 0.5 * (lo + hi);
                    if (det(mid) < 0.0) == (flo < 0.0) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let mut th = theta;
                th[k] = 0.5 * (lo + hi);
                return Some(th);
            }
            prev = (t, f);
        }
        None
    }

    /// Targets near the workspace boundary: the pose of a singular configuration moved
    /// by `eps` along the left null vector `u` of the Jacobian (position by
    /// `eps u_p`, rotation by `exp(eps u_w)`), for `eps = +-1e-3 .. +-1e-8`: on one
    /// side two real solutions `~sqrt(eps)` apart (a turning point of a 7R arm's
    /// self-motion), on the other a near-real complex pair. Not closer than `1e-8`: a
    /// target within the verification tolerance (`1e-9`) outside the boundary has
    /// approximate solutions that pass it.
    fn near_boundary(links: &[Isometry3<f64>; 7], sing: &[f64; 6]) -> Vec<(f64, Isometry3<f64>)> {
        let (pose, jac) = fk_jacobian(links, sing);
        let svd = jac.svd(true, false);
        let (imin, _) = svd.singular_values.argmin();
        let u = svd.u.expect("U").column(imin).into_owned();
        [1e-3, 1e-5, 1e-6, 1e-7, 1e-8]
            .into_iter()
            .flat_map(|e| [e, -e])
            .map(|eps| {
                let t = Translation3::from(pose.translation.vector + u.fixed_rows::<3>(0) * eps);
                let w = nalgebra::UnitQuaternion::from_scaled_axis(u.fixed_rows::<3>(3) * eps);
                (eps, Isometry3::from_parts(t, w * pose.rotation))
            })
            .collect()
    }

    /// `fast` and `reference` are the same set of solutions: every solution of one is
    /// within `max(1e-9, 1e-13 / sigma_min(J))` of one of the other (a solution near a
    /// singularity is only determined to the polishing residual, 1e-13, over the
    /// smallest singular value of the Jacobian).
    fn assert_same_solutions(
        links: &[Isometry3<f64>; 7],
        fast: &[[f64; 6]],
        reference: &[[f64; 6]],
        what: &str,
    ) {
        assert_eq!(
            fast.len(),
            reference.len(),
            "{what}: {fast:?} vs {reference:?}"
        );
        for (set, other) in [(fast, reference), (reference, fast)] {
            for f in set {
                let smin = fk_jacobian(links, f).1.singular_values().min();
                let tol = 1e-9_f64.max(1e-13 / smin);
                assert!(
                    other.iter().any(|g| same_solution(f, g, tol)),
                    "{what}: {f:?} not in {other:?} (tol {tol:e})"
                );
            }
        }
    }

    /// The fast path (block determinant, `aberth`) returns the same solutions as the
    /// straightforward reference path (dense LU, `aberth_reference`): random chains
    /// with reachable targets, random (mostly unreachable) targets and targets near
    /// the workspace boundary ([`near_boundary`]); the PUMA-560 (structural 4-fold
    /// roots at `theta_5 = 0, pi`) with reachable and random targets. Not the PUMA near
    /// its boundary: there the reference itself changes its solution count under a
    /// `1e-14` perturbation of the target as often as it differs from the fast path
    /// (`rounding_sensitivity_survey`).
    #[test]
    fn fast_path_matches_reference() {
        let mut r = uniform(12345);
        let (mut cases, mut empty, mut near) = (0, 0, 0);
        let seeds: u64 = std::env::var("FAST_PATH_SEEDS").map_or(40, |v| v.parse().unwrap());
        for seed in 100..100 + seeds + 10 {
            let puma = seed >= 100 + seeds;
            let links = if puma {
                puma_links()
            } else {
                random_links(seed)
            };
            let Ok(chain) = SixRChain::new(links) else {
                continue;
            };
            let links = chain.scaled;
            let mut targets = Vec::new();
            for _ in 0..3 {
                let th: [f64; 6] = std::array::from_fn(|_| r() * PI);
                targets.push((0.0, forward_links(&links, &th)));
            }
            for _ in 0..4 {
                let p = Vector3::new(r(), r(), r()) * 0.6;
                let w = Vector3::new(r(), r(), r()) * 3.0;
                targets.push((1.0, Isometry3::new(p, w)));
            }
            let th: [f64; 6] = std::array::from_fn(|_| r() * PI);
            let k = ((r() + 1.0) * 3.0) as usize % 6;
            if let Some(sing) = singular_config(&links, th, k).filter(|_| !puma) {
                let b = near_boundary(&links, &sing);
                near += b.len();
                targets.extend(b);
            }
            for (eps, target) in &targets {
                let fast = chain.solve_scaled_with(target, Path::Fast);
                let reference = chain.solve_scaled_with(target, Path::Reference);
                let what = format!("seed {seed} eps {eps:e} target {target:?}");
                assert_same_solutions(&links, &fast, &reference, &what);
                cases += 1;
                empty += usize::from(fast.is_empty());
            }
        }
        eprintln!("{cases} targets ({empty} without solution, {near} near the boundary)");
        assert!(cases > 400 && empty > 100 && near > 200);
    }

    /// How often the solution count changes under a `1e-14` perturbation of the target
    /// (reference path) and between the fast and reference paths, for targets near
    /// the workspace boundary of random chains and of the PUMA-560 (not at its wrist
    /// singularity, a continuum of solutions). With 300 of each: random chains 0 and
    /// 0 of 2070; PUMA 5 and 5 of 1350 (a double root beside the structural cluster at
    /// `theta_5 = pi` whose computed imaginary part straddles `MAX_IMAG_ANGLE`).
    #[test]
    #[ignore]
    fn rounding_sensitivity_survey() {
        let mut r = uniform(999);
        for puma in [true, false] {
            let (mut n, mut fast_ref, mut ref_ref) = (0, 0, 0);
            for seed in 0..300u64 {
                let links = if puma {
                    puma_links()
                } else {
                    random_links(5000 + seed)
                };
                let Ok(chain) = SixRChain::new(links) else {
                    continue;
                };
                let links = chain.scaled;
                let th: [f64; 6] = std::array::from_fn(|_| r() * PI);
                let k = ((r() + 1.0) * 3.0) as usize % 6;
                let mut targets = vec![forward_links(&links, &th)];
                let sing =
                    singular_config(&links, th, k).filter(|t| !puma || t[4].sin().abs() > 0.05);
                if let Some(sing) = sing {
                    targets.extend(near_boundary(&links, &sing).into_iter().map(|(_, t)| t));
                }
                for t in &targets {
                    let mut moved = *t;
                    moved.translation.vector.x += 1e-14;
                    let f = chain.solve_scaled_with(t, Path::Fast).len();
                    let g = chain.solve_scaled_with(t, Path::Reference).len();
                    let g2 = chain.solve_scaled_with(&moved, Path::Reference).len();
                    n += 1;
                    fast_ref += usize::from(f != g);
                    ref_ref += usize::from(g != g2);
                }
            }
            eprintln!(
                "{}: {n} targets, count differs: fast vs reference {fast_ref}, reference vs \
                 reference of the moved target {ref_ref}",
                if puma { "PUMA" } else { "random chains" }
            );
        }
    }

    /// `no_root_near_real_axis` never claims a polynomial root-free when it has a root
    /// in the strip, and does prove it for polynomials whose roots are all far from
    /// the real axis. `f(theta) = prod_j (cosh y_j - cos(theta - x_j))` has the roots
    /// `x_j +- i y_j`.
    #[test]
    fn no_root_certificate() {
        let mut r = uniform(77);
        let mut proved = 0;
        for case in 0..2000 {
            let near = case % 2 == 0;
            let roots: [(f64, f64); DEGREE] = std::array::from_fn(|j| {
                let y = if near && j == 0 {
                    CERTIFIED_STRIP * (r() + 1.0) / 2.0
                } else {
                    0.05 + 1.5 * (r() + 1.0)
                };
                (r() * PI, y)
            });
            let scale = 10f64.powf(3.0 * r());
            let f = |t: f64| -> f64 {
                scale
                    * roots
                        .iter()
                        .map(|(x, y)| y.cosh() - (t - x).cos())
                        .product::<f64>()
            };
            let samples: [f64; NSAMPLES] =
                std::array::from_fn(|i| f(TAU * i as f64 / NSAMPLES as f64));
            let (a, b, _) = fourier(&samples);
            let c: [(f64, f64); DEGREE + 1] = std::array::from_fn(|k| (a[k], b[k]));
            let grid = (0..SEED_GRID).map(|i| {
                let t = seed_angle(i);
                c.iter()
                    .enumerate()
                    .map(|(k, (ak, bk))| ak * (k as f64 * t).cos() + bk * (k as f64 * t).sin())
                    .sum::<f64>()
            });
            let (fmin, fmax) = grid.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
            let certified = no_root_near_real_axis(&c, fmin, fmax);
            assert!(!(near && certified), "case {case}: roots {roots:?}");
            proved += usize::from(certified);
        }
        assert!(proved > 300, "proved {proved} of 1000");
    }

    #[test]
    fn det_has_degree_eight() {
        let links = random_links(7);
        let scaled: [Isometry3<f64>; 7] = std::array::from_fn(|i| scaled_iso(&links[i], 6.0));
        let form = Formulation::new(false, 5, &scaled);
        let t = forward_links(&scaled, &TEST_CONFIGS[0]);
        let elim = form.eliminate(&t, false);
        let n = 32;
        let f: Vec<f64> = (0..n)
            .map(|i| Lu12::new(elim.matrix(TAU * i as f64 / n as f64)).det())
            .collect();
        let max = f.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for k in 9..=12 {
            let (mut c, mut s) = (0.0, 0.0);
            for (i, v) in f.iter().enumerate() {
                let t = TAU * (k * i) as f64 / n as f64;
                c += v * t.cos();
                s += v * t.sin();
            }
            let mag = c.hypot(s) * 2.0 / n as f64;
            assert!(mag < 1e-9 * max, "mode {k}: {mag} vs max {max}");
        }
    }
}
