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

/// Samples of the root-bracketing ring.
const RING: usize = 24;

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
    fn extremum(&self, a: f64, b: f64, x0: f64) -> f64 {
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

    /// Whether `h` can reach zero inside an interval of width `w` with end
    /// values `f0`, `f1` of one sign and end slopes `d0`, `d1`: the extreme of
    /// the cubic Hermite interpolant, widened by its error bound `bound4`,
    /// must reach zero.
    fn may_cross_zero(&self, w: f64, f0: f64, f1: f64, d0: f64, d1: f64, bound4: f64) -> bool {
        let sign = if f0 > 0.0 { 1.0 } else { -1.0 };
        let (p0, p1, m0, m1) = (sign * f0, sign * f1, sign * d0 * w, sign * d1 * w);
        // p(u) = (2u^3 - 3u^2 + 1) p0 + (u^3 - 2u^2 + u) m0 + (-2u^3 + 3u^2) p1 + (u^3 - u^2) m1,
        // p'(u) = a u^2 + b u + c.
        let a = 6.0 * p0 + 3.0 * m0 - 6.0 * p1 + 3.0 * m1;
        let b = -6.0 * p0 - 4.0 * m0 + 6.0 * p1 - 2.0 * m1;
        let c = m0;
        let p = |u: f64| {
            let (u2, u3) = (u * u, u * u * u);
            (2.0 * u3 - 3.0 * u2 + 1.0) * p0
                + (u3 - 2.0 * u2 + u) * m0
                + (-2.0 * u3 + 3.0 * u2) * p1
                + (u3 - u2) * m1
        };
        let mut min = p0.min(p1);
        if a.abs() < 1e-300 {
            if b != 0.0 {
                let u = -c / b;
                if u > 0.0 && u < 1.0 {
                    min = min.min(p(u));
                }
            }
        } else {
            let disc = b * b - 4.0 * a * c;
            if disc >= 0.0 {
                let sq = disc.sqrt();
                for u in [(-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)] {
                    if u > 0.0 && u < 1.0 {
                        min = min.min(p(u));
                    }
                }
            }
        }
        min <= bound4 * 1.01 + 1e-15 * self.magnitude()
    }

    /// Every real root in `[0, 2 pi)`, ascending. A double root (a turning
    /// point of the curve it comes from) is reported once per branch, i.e.
    /// twice; an identically zero polynomial has no isolated roots and gives
    /// none.
    pub fn roots(&self) -> Vec<f64> {
        let mag = self.magnitude();
        let mut out = Vec::with_capacity(4);
        if mag == 0.0 || !mag.is_finite() {
            return out;
        }
        let tiny = 1e-13 * mag;
        let ring = ring();
        // Values and derivatives on the ring, from the table.
        let mut vals = [0.0; RING];
        let mut ders = [0.0; RING];
        for ((v, d), &(c, s, c2, s2)) in vals.iter_mut().zip(ders.iter_mut()).zip(ring.iter()) {
            *v = self.k0 + self.k1c * c + self.k1s * s + self.k2c * c2 + self.k2s * s2;
            *d = -self.k1c * s + self.k1s * c - 2.0 * self.k2c * s2 + 2.0 * self.k2s * c2;
        }
        let step = TAU / RING as f64;
        let w = step;
        // The fourth derivative is at most |k1| + 16 |k2|, so the cubic Hermite
        // interpolant on a ring interval is within bound4 = max|h4| w^4 / 384 of h.
        let bound4 = ((self.k1c.abs() + self.k1s.abs()) + 16.0 * (self.k2c.abs() + self.k2s.abs()))
            * w.powi(4)
            / 384.0;
        for j in 0..RING {
            let (f0, f1) = (vals[j], vals[(j + 1) % RING]);
            let (d0, d1) = (ders[j], ders[(j + 1) % RING]);
            let (a, b) = (step * j as f64, step * (j + 1) as f64);
            if f0 == 0.0 {
                out.push(a);
                continue;
            }
            if (f0 < 0.0) != (f1 < 0.0) && f1 != 0.0 {
                out.push(self.bracketed_root(a, b, [f0, f1, d0, d1]));
                continue;
            }
            // No sign change on [a, b]: a pair of roots may hide inside. It
            // needs an extremum of h inside, pointing towards zero.
            let towards_zero_at_a = if f0 > 0.0 { d0 < 0.0 } else { d0 > 0.0 };
            let away_at_b = if f1 > 0.0 { d1 > 0.0 } else { d1 < 0.0 };
            if towards_zero_at_a && away_at_b && self.may_cross_zero(w, f0, f1, d0, d1, bound4) {
                let xm = self.extremum(a, b, a + (b - a) * d0 / (d0 - d1));
                let fm = self.eval(xm);
                if fm.abs() <= tiny {
                    out.push(xm);
                    out.push(xm);
                } else if (fm < 0.0) != (f0 < 0.0) {
                    out.push(self.bracketed_root(a, xm, [f0, fm, d0, 0.0]));
                    out.push(self.bracketed_root(xm, b, [fm, f1, 0.0, d1]));
                }
            }
        }
        for r in out.iter_mut() {
            *r = r.rem_euclid(TAU);
        }
        out.sort_by(f64::total_cmp);
        out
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

    proptest! {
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
