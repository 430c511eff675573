//! Trigonometric polynomials of degree 1 and 2 in one angle, and all real roots
//! of the degree-2 ones.
//!
//! The spatial pre-image reduces, row by row, to `h(theta) = 0` with
//! `h(theta) = k0 + k1c cos theta + k1s sin theta + k2c cos 2theta + k2s sin 2theta`,
//! which has at most four roots on the circle (it is a quartic in
//! `tan(theta / 2)`). Roots are found on the circle directly, so no angle is a
//! special case: sign changes on a fixed sample ring bracket simple roots, and
//! the local extrema of `|h|` between samples (at most four, since `h'` is of the
//! same kind) are located by Newton's method on `h'` to catch close root pairs.

use std::f64::consts::TAU;

/// `c0 + cc cos theta + cs sin theta`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinTrig {
    /// Constant term.
    pub c0: f64,
    /// Coefficient of `cos theta`.
    pub cc: f64,
    /// Coefficient of `sin theta`.
    pub cs: f64,
}

impl LinTrig {
    /// Value at `(cos theta, sin theta)`.
    pub fn at(&self, c: f64, s: f64) -> f64 {
        self.c0 + self.cc * c + self.cs * s
    }

    /// `self * k`.
    pub fn scale(&self, k: f64) -> LinTrig {
        LinTrig {
            c0: self.c0 * k,
            cc: self.cc * k,
            cs: self.cs * k,
        }
    }

    /// `self + other`.
    pub fn add(&self, o: &LinTrig) -> LinTrig {
        LinTrig {
            c0: self.c0 + o.c0,
            cc: self.cc + o.cc,
            cs: self.cs + o.cs,
        }
    }

    /// The product of two degree-1 polynomials, with
    /// `cos^2 = (1 + cos 2t)/2`, `sin^2 = (1 - cos 2t)/2`, `cos sin = sin 2t / 2`.
    pub fn mul(&self, o: &LinTrig) -> Trig2 {
        Trig2 {
            k0: self.c0 * o.c0 + 0.5 * (self.cc * o.cc + self.cs * o.cs),
            k1c: self.c0 * o.cc + self.cc * o.c0,
            k1s: self.c0 * o.cs + self.cs * o.c0,
            k2c: 0.5 * (self.cc * o.cc - self.cs * o.cs),
            k2s: 0.5 * (self.cc * o.cs + self.cs * o.cc),
        }
    }
}

/// `k0 + k1c cos t + k1s sin t + k2c cos 2t + k2s sin 2t`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Trig2 {
    /// Constant term.
    pub k0: f64,
    /// Coefficient of `cos t`.
    pub k1c: f64,
    /// Coefficient of `sin t`.
    pub k1s: f64,
    /// Coefficient of `cos 2t`.
    pub k2c: f64,
    /// Coefficient of `sin 2t`.
    pub k2s: f64,
}

/// Bounds used by the root scan: the first derivative of `h` is at most
/// `h1`, the second at most `h2` and the fourth at most `h4` in magnitude
/// (amplitudes of the harmonics times powers of their order), and `eps` is
/// the scale of zero.
struct Bounds {
    h1: f64,
    h2: f64,
    h4: f64,
    eps: f64,
}

/// Samples of the root-bracketing ring.
const RING: usize = 12;

/// `(cos t, sin t, cos 2t, sin 2t)` on the sample ring, computed once.
fn ring() -> &'static [(f64, f64, f64, f64); RING] {
    use std::sync::OnceLock;
    static RING_TABLE: OnceLock<[(f64, f64, f64, f64); RING]> = OnceLock::new();
    RING_TABLE.get_or_init(|| {
        let mut t = [(0.0, 0.0, 0.0, 0.0); RING];
        for (k, e) in t.iter_mut().enumerate() {
            let a = TAU * k as f64 / RING as f64;
            *e = (a.cos(), a.sin(), (2.0 * a).cos(), (2.0 * a).sin());
        }
        t
    })
}

/// Whether `h` keeps the sign of its ends `f0`, `f1` on an interval of
/// width `w`, so that [`Trig2::scan`] reports nothing there:
/// - `|h'| <= |k1| + 2 |k2|`, and both ends are farther from zero than that
///   slope allows;
/// - or from the chord: `|h - chord| <= h2 w^2 / 8`, and both ends exceed
///   that by far more than the rounding (and than the `1e-13` of a double
///   root in `scan`).
#[inline(always)]
fn keeps_its_sign(f0: f64, f1: f64, w: f64, bounds: &Bounds) -> bool {
    let nearest = f0.abs().min(f1.abs());
    f0 * f1 > 0.0
        && (nearest > 0.5 * bounds.h1 * w
            || nearest > bounds.h2 * w * w * 0.125 * (1.0 + 1e-9) + 20.0 * bounds.eps)
}

impl Trig2 {
    /// `self + other`.
    pub fn add(&self, o: &Trig2) -> Trig2 {
        Trig2 {
            k0: self.k0 + o.k0,
            k1c: self.k1c + o.k1c,
            k1s: self.k1s + o.k1s,
            k2c: self.k2c + o.k2c,
            k2s: self.k2s + o.k2s,
        }
    }

    /// `self * k`.
    pub fn scale(&self, k: f64) -> Trig2 {
        Trig2 {
            k0: self.k0 * k,
            k1c: self.k1c * k,
            k1s: self.k1s * k,
            k2c: self.k2c * k,
            k2s: self.k2s * k,
        }
    }

    /// `self + p` for a degree-1 polynomial `p`.
    pub fn add_lin(&self, p: &LinTrig) -> Trig2 {
        Trig2 {
            k0: self.k0 + p.c0,
            k1c: self.k1c + p.cc,
            k1s: self.k1s + p.cs,
            ..*self
        }
    }

    /// Value at `t`.
    pub fn eval(&self, t: f64) -> f64 {
        let (s, c) = t.sin_cos();
        let (s2, c2) = (2.0 * s * c, c * c - s * s);
        self.k0 + self.k1c * c + self.k1s * s + self.k2c * c2 + self.k2s * s2
    }

    /// Value, first and second derivative at `t`.
    fn eval3(&self, t: f64) -> (f64, f64, f64) {
        let (s, c) = t.sin_cos();
        let (s2, c2) = (2.0 * s * c, c * c - s * s);
        let v = self.k0 + self.k1c * c + self.k1s * s + self.k2c * c2 + self.k2s * s2;
        let d1 = -self.k1c * s + self.k1s * c - 2.0 * self.k2c * s2 + 2.0 * self.k2s * c2;
        let d2 = -self.k1c * c - self.k1s * s - 4.0 * self.k2c * c2 - 4.0 * self.k2s * s2;
        (v, d1, d2)
    }

    /// Size of the coefficients, the scale of "zero".
    fn magnitude(&self) -> f64 {
        self.k0.abs() + self.k1c.abs() + self.k1s.abs() + self.k2c.abs() + self.k2s.abs()
    }

    /// The root in `[a, b]` where `h(a) = fa` and `h(b) = fb` differ in sign
    /// (`da`, `db` the derivatives there): a start from the cubic Hermite
    /// interpolant, then Newton's method safeguarded by bisection.
    fn bracketed_root(&self, a: f64, b: f64, ends: [f64; 4]) -> f64 {
        let [fa, fb, da, db] = ends;
        let w = b - a;
        // Hermite cubic in u in [0, 1]; its root by a few Newton steps (no trig).
        let (p0, p1, m0, m1) = (fa, fb, da * w, db * w);
        let cubic = |u: f64| {
            let (u2, u3) = (u * u, u * u * u);
            let v = (2.0 * u3 - 3.0 * u2 + 1.0) * p0
                + (u3 - 2.0 * u2 + u) * m0
                + (-2.0 * u3 + 3.0 * u2) * p1
                + (u3 - u2) * m1;
            let d = (6.0 * u2 - 6.0 * u) * p0
                + (3.0 * u2 - 4.0 * u + 1.0) * m0
                + (-6.0 * u2 + 6.0 * u) * p1
                + (3.0 * u2 - 2.0 * u) * m1;
            (v, d)
        };
        let mut u = fa / (fa - fb);
        for _ in 0..6 {
            let (v, d) = cubic(u);
            if d == 0.0 {
                break;
            }
            let next = (u - v / d).clamp(0.0, 1.0);
            if (next - u).abs() < 1e-12 {
                u = next;
                break;
            }
            u = next;
        }
        let (mut lo, mut hi) = (a, b);
        let sa = fa < 0.0;
        let mut x = a + u * w;
        for _ in 0..60 {
            let (v, d, _) = self.eval3(x);
            if v == 0.0 {
                return x;
            }
            if (v < 0.0) == sa {
                lo = x;
            } else {
                hi = x;
            }
            let newton = x - v / d;
            if d != 0.0 && newton > lo && newton < hi {
                // Quadratic convergence: a step below 1e-8 leaves an error
                // far below 1e-13 after it.
                if (newton - x).abs() <= 1e-8 {
                    return newton;
                }
                x = newton;
            } else {
                x = 0.5 * (lo + hi);
            }
            if hi - lo <= 1e-14 {
                return x;
            }
        }
        x
    }

    /// The extremum of `h` in `(a, b)` near `x0`, by Newton on `h'` kept inside
    /// the interval.
    pub(crate) fn extremum(&self, a: f64, b: f64, x0: f64) -> f64 {
        let mut x = x0;
        for _ in 0..40 {
            let (_, d1, d2) = self.eval3(x);
            if d2 == 0.0 {
                break;
            }
            let mut next = x - d1 / d2;
            if !(next > a && next < b) {
                next = 0.5 * (x + if d1 * d2 > 0.0 { a } else { b });
            }
            if (next - x).abs() < 1e-14 {
                return next;
            }
            x = next;
        }
        x
    }

    /// Every real root in `[0, 2 pi)`, ascending. A double root (a turning
    /// point of the curve it comes from) is reported once per branch, i.e.
    /// twice; an identically zero polynomial has no isolated roots and gives
    /// none.
    ///
    /// Method: on each interval of a fixed ring of samples, the cubic Hermite
    /// interpolant `p` of `h` (from the values and slopes at the ends) is
    /// within `|h|_max w^4 / 384` of `h`, with `|h| <= |k1| + 16 |k2|`.
    /// Where every extremum of `p` is farther than that from zero, `h` and `p`
    /// change sign on the same sub-brackets, each holding one root, found by
    /// safeguarded Newton. Where an extremum is closer, the interval is halved
    /// (the bound shrinks 16 times) until it is decided; at the last level the
    /// extremum of `h` itself is located, which also resolves double roots.
    pub fn roots(&self) -> Vec<f64> {
        self.roots_on(|_| true)
    }

    /// The roots of [`Self::roots`] within `radius` of the angle `center`
    /// (circular distance), and maybe some more: the scan of `roots` on
    /// only the sample intervals that meet that window, so every root it
    /// gives is the same to the bit, in the same order.
    pub fn roots_near(&self, center: f64, radius: f64) -> Vec<f64> {
        let step = TAU / RING as f64;
        // (A NaN radius or centre: every interval.)
        if radius.is_nan() || radius >= 0.5 * (TAU - step) || !center.is_finite() {
            return self.roots();
        }
        // A margin for the rounding of the window's ends.
        let reach = radius + 1e-9;
        let c = center.rem_euclid(TAU);
        self.roots_on(|j| {
            let (a, b) = (step * j as f64, step * (j + 1) as f64);
            let outside = if c < a {
                (a - c).min(TAU - (b - c))
            } else if c > b {
                (c - b).min(TAU - (c - a))
            } else {
                0.0
            };
            outside <= reach
        })
    }

    /// [`Self::roots`] on the sample intervals `j` that `scan_interval`
    /// accepts.
    fn roots_on(&self, scan_interval: impl Fn(usize) -> bool) -> Vec<f64> {
        let mag = self.magnitude();
        let mut out = Vec::with_capacity(4);
        if mag == 0.0 || !mag.is_finite() {
            return out;
        }
        // |h - k0| <= |k1| + |k2| (amplitudes): no root when k0 dominates.
        // (Not `hypot`: its care against overflow costs several times the
        // square root, and these coefficients are far from overflow.)
        let amp1 = (self.k1c * self.k1c + self.k1s * self.k1s).sqrt();
        let amp2 = (self.k2c * self.k2c + self.k2s * self.k2s).sqrt();
        if self.k0.abs() > (amp1 + amp2) * (1.0 + 1e-12) {
            return out;
        }
        let ring = ring();
        let mut vals = [0.0; RING];
        let mut ders = [0.0; RING];
        for ((v, d), &(c, s, c2, s2)) in vals.iter_mut().zip(ders.iter_mut()).zip(ring.iter()) {
            *v = self.k0 + self.k1c * c + self.k1s * s + self.k2c * c2 + self.k2s * s2;
            *d = -self.k1c * s + self.k1s * c - 2.0 * self.k2c * s2 + 2.0 * self.k2s * c2;
        }
        let bounds = Bounds {
            h1: amp1 + 2.0 * amp2,
            h2: amp1 + 4.0 * amp2,
            h4: amp1 + 16.0 * amp2,
            eps: 1e-14 * mag,
        };
        let step = TAU / RING as f64;
        for j in (0..RING).filter(|&j| scan_interval(j)) {
            let k = (j + 1) % RING;
            if vals[j] == 0.0 {
                out.push(step * j as f64);
            }
            // (The first test of `scan`, here to spare the call where it holds.)
            let (a, b) = (step * j as f64, step * (j + 1) as f64);
            if keeps_its_sign(vals[j], vals[k], b - a, &bounds) {
                continue;
            }
            self.scan(
                a,
                b,
                [vals[j], vals[k], ders[j], ders[k]],
                &bounds,
                0,
                &mut out,
            );
        }
        for r in out.iter_mut() {
            *r = r.rem_euclid(TAU);
        }
        out.sort_by(f64::total_cmp);
        out
    }

    /// The roots strictly inside `(a, b)`, given `[h(a), h(b), h'(a), h'(b)]`.
    ///
    /// With `p` the cubic Hermite interpolant on the interval and
    /// `M4 >= |h''''|`, `|h - p| <= M4 w^4 / 384` and `|h' - p'| <= M4 w^3 / 96`.
    /// So the interval has no root where `|p|` stays above the first bound,
    /// and exactly one root iff the ends differ in sign where `|p'|` stays
    /// above the second (h is then monotone). Otherwise it is halved; at the
    /// last level the extremum of `h` itself decides (a double root, a close
    /// pair or none).
    fn scan(
        &self,
        a: f64,
        b: f64,
        ends: [f64; 4],
        bounds: &Bounds,
        depth: usize,
        out: &mut Vec<f64>,
    ) {
        const MAX_DEPTH: usize = 6;
        let [f0, f1, d0, d1] = ends;
        let w = b - a;
        if keeps_its_sign(f0, f1, w, bounds) {
            return;
        }
        let h4 = bounds.h4;
        let eps = bounds.eps;
        let bound0 = h4 * w.powi(4) / 384.0 + eps;
        let bound1 = h4 * w.powi(3) / 96.0 + eps;
        let (p0, p1, m0, m1) = (f0, f1, d0 * w, d1 * w);
        // p'(u) = qa u^2 + qb u + qc (per unit u; divide by w for per radian).
        let qa = 6.0 * p0 + 3.0 * m0 - 6.0 * p1 + 3.0 * m1;
        let qb = -6.0 * p0 - 4.0 * m0 + 6.0 * p1 - 2.0 * m1;
        let qc = m0;
        let p = |u: f64| {
            let (u2, u3) = (u * u, u * u * u);
            (2.0 * u3 - 3.0 * u2 + 1.0) * p0
                + (u3 - 2.0 * u2 + u) * m0
                + (-2.0 * u3 + 3.0 * u2) * p1
                + (u3 - u2) * m1
        };
        // Interior critical points of p.
        let mut crit = [0.0f64; 2];
        let mut n_crit = 0;
        if qa.abs() <= 1e-300 {
            if qb != 0.0 {
                let u = -qc / qb;
                if u > 0.0 && u < 1.0 {
                    crit[0] = u;
                    n_crit = 1;
                }
            }
        } else {
            let disc = qb * qb - 4.0 * qa * qc;
            if disc >= 0.0 {
                let sq = disc.sqrt();
                let (u1, u2) = ((-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa));
                for u in [u1.min(u2), u1.max(u2)] {
                    if u > 0.0 && u < 1.0 {
                        crit[n_crit] = u;
                        n_crit += 1;
                    }
                }
            }
        }
        // min |p| on [0, 1].
        let sign_change = f0 * f1 < 0.0;
        let mut min_p = f0.abs().min(f1.abs());
        for &u in &crit[..n_crit] {
            let v = p(u);
            min_p = min_p.min(v.abs());
            if v * f0 < 0.0 {
                min_p = 0.0;
            }
        }
        if sign_change {
            min_p = 0.0;
        }
        if min_p > bound0 {
            return;
        }
        // min |p'| per radian on [0, 1]: p' is a quadratic in u.
        let dp = |u: f64| (qa * u * u + qb * u + qc) / w;
        let mut min_dp = dp(0.0).abs().min(dp(1.0).abs());
        if n_crit > 0 {
            min_dp = 0.0;
        } else if qa.abs() > 1e-300 {
            let uv = -qb / (2.0 * qa);
            if uv > 0.0 && uv < 1.0 {
                min_dp = min_dp.min(dp(uv).abs());
            }
        }
        if min_dp > bound1 {
            if sign_change {
                out.push(self.bracketed_root(a, b, ends));
            }
            return;
        }
        if depth < MAX_DEPTH {
            let m = 0.5 * (a + b);
            let (fm, dm, _) = self.eval3(m);
            if fm == 0.0 {
                out.push(m);
            }
            self.scan(a, m, [f0, fm, d0, dm], bounds, depth + 1, out);
            self.scan(m, b, [fm, f1, dm, d1], bounds, depth + 1, out);
            return;
        }
        // Last level: the extremum of h inside (if its slope changes sign or
        // p has a critical point), else h is taken monotone.
        if d0 * d1 < 0.0 || n_crit > 0 {
            let guess = if n_crit > 0 {
                a + crit[0] * w
            } else {
                a + w * d0 / (d0 - d1)
            };
            let x = self.extremum(a, b, guess);
            let hv = self.eval(x);
            if hv.abs() <= 1e-13 * self.magnitude() {
                out.push(x);
                out.push(x);
                return;
            }
            if f0 * hv < 0.0 {
                out.push(self.bracketed_root(a, x, [f0, hv, d0, 0.0]));
            }
            if hv * f1 < 0.0 {
                out.push(self.bracketed_root(x, b, [hv, f1, 0.0, d1]));
            }
        } else if sign_change {
            out.push(self.bracketed_root(a, b, ends));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn from_roots_product(r: [f64; 2], s: [f64; 2]) -> Trig2 {
        // (cos t - cos r0 ...) is awkward; use sin((t - r0)/2) sin((t - r1)/2) = (cos((r1-r0)/2) - cos(t - (r0+r1)/2)) / 2,
        // a degree-1 polynomial in t with roots r0, r1.
        let lin = |a: f64, b: f64| {
            let m = 0.5 * (a + b);
            LinTrig {
                c0: (0.5 * (b - a)).cos(),
                cc: -m.cos(),
                cs: -m.sin(),
            }
        };
        lin(r[0], r[1]).mul(&lin(s[0], s[1]))
    }

    #[test]
    fn four_roots_are_found() {
        let p = from_roots_product([0.3, 2.0], [3.5, 5.9]);
        let roots = p.roots();
        assert_eq!(roots.len(), 4, "{roots:?}");
        for (got, want) in roots.iter().zip([0.3, 2.0, 3.5, 5.9]) {
            assert!((got - want).abs() < 1e-10, "{roots:?}");
        }
    }

    #[test]
    fn close_root_pair_between_samples_is_found() {
        let p = from_roots_product([1.0, 1.0 + 1e-4], [4.0, 5.0]);
        let roots = p.roots();
        assert_eq!(roots.len(), 4, "{roots:?}");
        assert!((roots[0] - 1.0).abs() < 1e-7 && (roots[1] - 1.0001).abs() < 1e-7);
    }

    /// Reference: every root from a dense ring of sign changes, plus the pairs
    /// hidden between ring samples found from the local minima of |h|
    /// (golden-section refined). Returns None when a local minimum of |h| is
    /// too close to zero to tell a touching root from a near miss.
    fn dense_roots(p: &Trig2) -> Option<usize> {
        let n = 4096;
        let vals: Vec<f64> = (0..n).map(|j| p.eval(TAU * j as f64 / n as f64)).collect();
        let mut count = 0;
        for j in 0..n {
            let (a, b, c) = (vals[(j + n - 1) % n], vals[j], vals[(j + 1) % n]);
            if (b < 0.0) != (c < 0.0) {
                count += 1;
            }
            if b.abs() < a.abs()
                && b.abs() <= c.abs()
                && (a < 0.0) == (b < 0.0)
                && (b < 0.0) == (c < 0.0)
            {
                // Local minimum of |h| at a sample: refine it.
                let (mut lo, mut hi) = (
                    TAU * (j as f64 - 1.0) / n as f64,
                    TAU * (j as f64 + 1.0) / n as f64,
                );
                for _ in 0..100 {
                    let m1 = lo + (hi - lo) / 3.0;
                    let m2 = hi - (hi - lo) / 3.0;
                    if p.eval(m1).abs() < p.eval(m2).abs() {
                        hi = m2
                    } else {
                        lo = m1
                    }
                }
                let m = p.eval(0.5 * (lo + hi));
                if m.abs() < 1e-9 * p.magnitude() {
                    return None;
                }
                if (m < 0.0) != (b < 0.0) {
                    count += 2;
                }
            }
        }
        Some(count)
    }

    fn lin_with_roots(a: f64, b: f64) -> LinTrig {
        let m = 0.5 * (a + b);
        LinTrig {
            c0: (0.5 * (b - a)).cos(),
            cc: -m.cos(),
            cs: -m.sin(),
        }
    }

    proptest! {
        #[test]
        fn roots_near_are_the_roots_in_the_window_bit_for_bit(
            k in prop::array::uniform5(-1.0..1.0f64),
            r0 in 0.0..TAU, gap in 1e-7..0.3f64,
            center in -10.0..10.0f64, radius in 0.0..3.5f64,
        ) {
            // Random polynomials, and ones with a close root pair near the window.
            let random = Trig2 { k0: k[0], k1c: k[1], k1s: k[2], k2c: k[3], k2s: k[4] };
            let paired = lin_with_roots(r0, r0 + gap).mul(&lin_with_roots(center, center + 1.0));
            for p in [random, paired] {
                let all: Vec<u64> = p.roots().iter().map(|r| r.to_bits()).collect();
                let near: Vec<u64> = p.roots_near(center, radius).iter().map(|r| r.to_bits()).collect();
                // A subsequence of the roots, the same bits in the same order ...
                let mut rest = all.iter();
                for r in &near {
                    prop_assert!(rest.any(|x| x == r), "{near:?} not in {all:?}");
                }
                // ... that holds every root within `radius` of the centre.
                for &r in &p.roots() {
                    let d = (r - center).rem_euclid(TAU);
                    if d.min(TAU - d) <= radius {
                        prop_assert!(near.contains(&r.to_bits()), "{r} missing, centre {center}");
                    }
                }
            }
        }

        #[test]
        fn roots_match_dense_reference_near_double_roots(
            r0 in 0.0..TAU, gap in 1e-6..0.5f64, r2 in 0.0..TAU, gap2 in 1e-6..3.0f64,
            eps in -1e-3..1e-3f64, scale in 1e-3..1e3f64,
        ) {
            let mut p = lin_with_roots(r0, r0 + gap).mul(&lin_with_roots(r2, r2 + gap2)).scale(scale);
            p.k0 += eps * scale;
            if let Some(want) = dense_roots(&p) {
                prop_assert_eq!(p.roots().len(), want, "{:?}", p);
            }
        }

        #[test]
        fn roots_are_roots_and_none_missed(k in prop::array::uniform5(-1.0..1.0f64)) {
            let p = Trig2 { k0: k[0], k1c: k[1], k1s: k[2], k2c: k[3], k2s: k[4] };
            let roots = p.roots();
            for &r in &roots {
                prop_assert!(p.eval(r).abs() < 1e-9);
            }
            // Sign changes on a fine ring are all accounted for.
            let n = 20_000;
            let mut changes = 0;
            for j in 0..n {
                let a = p.eval(TAU * j as f64 / n as f64);
                let b = p.eval(TAU * (j + 1) as f64 / n as f64);
                if (a < 0.0) != (b < 0.0) { changes += 1; }
            }
            prop_assert!(roots.len() >= changes, "{} roots, {} sign changes", roots.len(), changes);
            prop_assert!(roots.len() <= 4);
        }
    }
}
