//! The real and near-real roots of `det M(a)` from its Fourier coefficients (module
//! documentation of `ik6r`, "Root finding"), driven by [`trig_roots`]: shift by
//! `delta` so that no root sits at infinity, the half-angle polynomial of degree 16,
//! seeds from the sign changes on a 64-point grid, the certified no-root test
//! ([`no_root_near_real_axis`]) and then the Aberth-Ehrlich iteration
//! ([`aberth`]).
//!
//! Key decision: the no-root test runs before the root finder because most targets
//! of a 7R workspace estimator are unreachable, and for most clearly unreachable ones it
//! proves that no candidate exists, at the cost of the 64-point grid already evaluated
//! for the seeds.

use std::f64::consts::{PI, TAU};
use std::sync::OnceLock;

use super::aberth::aberth;
use super::determinant::DEGREE;
#[cfg(test)]
use super::reference::aberth_reference;
use super::Path;

/// Maximum imaginary part (in angle) of an eigenvalue taken as a real root.
const MAX_IMAG_ANGLE: f64 = 2e-3;
/// Grid on which sign changes of `det M` seed the root finder.
pub(super) const SEED_GRID: usize = 64;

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
pub(super) fn seed_angle(i: usize) -> f64 {
    -PI + TAU * (i as f64 + 0.5) / SEED_GRID as f64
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
pub(super) fn trig_roots(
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
    let mut grid = [0.0; SEED_GRID];
    for (i, &(c1, s1)) in seed_circle().iter().enumerate() {
        let phi = seed_angle(i);
        let f = trig_value(&shifted, c1, s1);
        grid[i] = f;
        if i > 0 && nseeds < 16 && (f < 0.0) != (previous.1 < 0.0) {
            let root = previous.0 + (phi - previous.0) * previous.1 / (previous.1 - f);
            seeds[nseeds] = (root / 2.0).tan() / rho;
            nseeds += 1;
        }
        previous = (phi, f);
    }
    // The common case of an unreachable target: no candidate, proved without the
    // root finder (not in the reference path).
    if path == Path::Fast && no_root_near_real_axis(&shifted, &grid) {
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
pub(super) const CERTIFIED_STRIP: f64 = 2.0 * MAX_IMAG_ANGLE;

/// A proof that `f(theta) = sum_k (a_k cos k theta + b_k sin k theta)` has no root with
/// `|Im theta| <= CERTIFIED_STRIP` (so that [`trig_roots`] has no candidate), from its
/// minimum `fmin` and maximum `fmax` on the 64-point seed grid (spacing `h`):
///
/// - on the real line, between two grid points `f >= min(f_i, f_i+1) - h^2/8 max |f''|`
///   (linear interpolation error), `max |f''| <= sum_k k^2 |c_k|`, `|c_k| =
///   sqrt(a_k^2 + b_k^2)`;
/// - off it, the real part: `cos(k (t + i y)) = cos kt cosh ky - i sin kt sinh ky` and
///   `sin(k (t + i y)) = sin kt cosh ky + i cos kt sinh ky`, so
///   `Re f(t + i y) = f(t) + sum_{k >= 1} (a_k cos kt + b_k sin kt) (cosh ky - 1)`, and
///   `|Re f(t + i y) - f(t)| <= sum_k |c_k| (cosh(k |y|) - 1)`. A root needs `Re f = 0`.
///
/// So if the grid values have one sign and, on every grid interval, `min(|f_i|,
/// |f_i+1|) > h^2/8 sum k^2 |c_k| + sum |c_k| (cosh(k eta) - 1) + rounding`, then `Re f`,
/// hence `f`, has no zero on the strip `|Im theta| <= eta`. An interval where that
/// fails is halved (one more value of `f`, the bound with `h / 2`), at most
/// [`CERTIFY_DEPTH`] times. (Before 2026-12-22 the strip term was `sum |c_k| sinh(k eta)`,
/// a bound on `|f(t + i y) - f(t)|`: about `eta sum k |c_k|` against
/// `eta^2 / 2 sum k^2 |c_k|`; with it and without the halvings, 37% of the root
/// finder's calls on a general 7R arm's rows ended with no candidate.)
pub(super) fn no_root_near_real_axis(
    c: &[(f64, f64); DEGREE + 1],
    grid: &[f64; SEED_GRID],
) -> bool {
    let (fmin, fmax) = grid
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let sign = if fmin > 0.0 {
        1.0
    } else if fmax < 0.0 {
        -1.0
    } else {
        return false;
    };
    let (mut curvature, mut strip, mut total) = (0.0, 0.0, c[0].0.abs());
    for (k, &(ak, bk)) in c.iter().enumerate().skip(1) {
        let ck = (ak * ak + bk * bk).sqrt();
        let kf = k as f64;
        curvature += kf * kf * ck;
        // cosh x - 1 = 2 sinh^2(x / 2), without the cancellation.
        let half = (0.5 * kf * CERTIFIED_STRIP).sinh();
        strip += ck * 2.0 * half * half;
        total += ck;
    }
    let bound = StripBound {
        c,
        sign,
        curvature,
        floor: strip + 1e-12 * total,
    };
    let h = TAU / SEED_GRID as f64;
    (0..SEED_GRID).all(|i| {
        let ends = (sign * grid[i], sign * grid[(i + 1) % SEED_GRID]);
        bound.clears(seed_angle(i), h, ends, CERTIFY_DEPTH)
    })
}

/// Halvings of a grid interval by which [`no_root_near_real_axis`] may tighten its
/// interpolation bound (`h^2/8` falls by 4 with each).
const CERTIFY_DEPTH: usize = 4;

/// What [`no_root_near_real_axis`] checks each grid interval against: the
/// coefficients, the sign of `f` on the grid, the bound of `|f''|` and the floor
/// (strip term plus rounding) that `sign f` must stay above.
struct StripBound<'a> {
    c: &'a [(f64, f64); DEGREE + 1],
    sign: f64,
    curvature: f64,
    floor: f64,
}

impl StripBound<'_> {
    /// Whether `sign f > floor` on `[t, t + h]` given `sign f` at both ends (`ends`):
    /// `f >= min(ends) - h^2/8 max |f''|`, halving the interval at most `depth` times
    /// where that is not enough.
    fn clears(&self, t: f64, h: f64, ends: (f64, f64), depth: usize) -> bool {
        let low = ends.0.min(ends.1);
        if low - h * h / 8.0 * self.curvature > self.floor {
            return true;
        }
        if depth == 0 || low <= self.floor {
            return false;
        }
        let mid = t + 0.5 * h;
        let (s1, c1) = mid.sin_cos();
        let fm = self.sign * trig_value(self.c, c1, s1);
        self.clears(t, 0.5 * h, (ends.0, fm), depth - 1)
            && self.clears(mid, 0.5 * h, (fm, ends.1), depth - 1)
    }
}

/// `sum_k (a_k cos k t + b_k sin k t)` from `cos t`, `sin t` (the angle-addition
/// recurrence).
fn trig_value(c: &[(f64, f64); DEGREE + 1], c1: f64, s1: f64) -> f64 {
    let (mut ck, mut sk) = (1.0, 0.0);
    let mut f = 0.0;
    for &(ak, bk) in c {
        f += ak * ck + bk * sk;
        (ck, sk) = (ck * c1 - sk * s1, sk * c1 + ck * s1);
    }
    f
}
