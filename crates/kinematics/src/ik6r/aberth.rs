//! All 16 complex roots of a monic polynomial of degree 16 by the Aberth-Ehrlich
//! simultaneous iteration, the root finder of `roots.rs`.
//!
//! It was chosen over eigenvalues (module documentation of `ik6r`): nalgebra's
//! unsymmetric eigensolvers are slower and merged a close pair of real roots of the
//! PUMA into a complex pair; the repulsion term of Aberth-Ehrlich keeps such pairs
//! apart. [`aberth`] is the production iteration (moduli without `hypot`, one division
//! per inverse); `reference.rs` keeps the straightforward one for the tests, both
//! starting from [`starting_points`].

use std::f64::consts::TAU;

use nalgebra::Complex;

/// Aberth-Ehrlich iterations after which a root at the rounding level is final.
pub(super) const ABERTH_NOISE_AFTER: usize = 20;
/// Aberth-Ehrlich iterations at most.
pub(super) const ABERTH_ITERATIONS: usize = 100;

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
pub(super) fn aberth(c: &[f64; 17], seeds: &[f64]) -> [Complex<f64>; 16] {
    let mut y = starting_points(c);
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

/// The iterates before the real seeds: points on the circles of the Newton polygon
/// (upper convex hull of `(m, log |c_m|)`): a segment from `i` to `j` holds `j - i`
/// roots of modulus `(|c_i| / |c_j|)^(1 / (j - i))`; the points left over (if the
/// hull holds fewer than 16 roots) on the unit circle. Shared by [`aberth`] and the
/// test reference `aberth_reference`.
pub(super) fn starting_points(c: &[f64; 17]) -> [Complex<f64>; 16] {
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
    y
}
