//! Unit tests of the steps: the interpolated equations are exact, the block
//! determinant and the fast path agree with the dense reference (`reference.rs`), the
//! no-root certificate is never wrong, and `det M` has degree 8.

use std::f64::consts::{PI, TAU};

use nalgebra::{Isometry3, Translation3, Vector3};

use super::chain::same_solution;
use super::determinant::{fourier, DEGREE, NSAMPLES};
use super::equations::{rr14, trig3, Formulation};
use super::lu::Lu12;
use super::product_form::{fk_jacobian, forward_links, rz, scaled_iso};
use super::roots::{no_root_near_real_axis, seed_angle, CERTIFIED_STRIP, SEED_GRID};
use super::score::TEST_CONFIGS;
use super::{Path, SixRChain};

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
            let sing = singular_config(&links, th, k).filter(|t| !puma || t[4].sin().abs() > 0.05);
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
    for case in 0..6000 {
        // Even cases have a root in the strip; every third of them has all the
        // others just outside it (up to ten strip widths away).
        let near = case % 2 == 0;
        let crowded = case % 6 == 0;
        let roots: [(f64, f64); DEGREE] = std::array::from_fn(|j| {
            let y = if near && j == 0 {
                CERTIFIED_STRIP * (r() + 1.0) / 2.0
            } else if crowded {
                CERTIFIED_STRIP * (1.0 + 4.5 * (r() + 1.0))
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
        let samples: [f64; NSAMPLES] = std::array::from_fn(|i| f(TAU * i as f64 / NSAMPLES as f64));
        let (a, b, _) = fourier(&samples);
        let c: [(f64, f64); DEGREE + 1] = std::array::from_fn(|k| (a[k], b[k]));
        let grid: [f64; SEED_GRID] = std::array::from_fn(|i| {
            let t = seed_angle(i);
            c.iter()
                .enumerate()
                .map(|(k, (ak, bk))| ak * (k as f64 * t).cos() + bk * (k as f64 * t).sin())
                .sum::<f64>()
        });
        let certified = no_root_near_real_axis(&c, &grid);
        assert!(!(near && certified), "case {case}: roots {roots:?}");
        proved += usize::from(certified);
    }
    eprintln!("proved {proved} of 3000");
    assert!(proved > 2800, "proved {proved} of 3000");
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

/// The pruned search of `SixRChain::new` picks the formulation that scoring all
/// six puts first, with the same score to the bit: on random chains, on the PUMA
/// (one well-posed order) and on chains with a spherical wrist or parallel axes,
/// where scores tie at zero.
#[test]
fn pruned_formulation_search_picks_the_best_scored() {
    use super::chain::{best_formulation, scored_formulations};
    use super::score::{score, MIN_SCORE};
    let spherical = |seed: u64| {
        let mut l = random_links(seed);
        // Axes 4, 5 and 6 through one point: no offsets between them.
        for link in &mut l[4..6] {
            link.translation.vector = Vector3::zeros();
        }
        l
    };
    let parallel = |seed: u64| {
        let mut l = random_links(seed);
        // Axes 2, 3 and 4 parallel: links 2 and 3 rotate about z only.
        for link in &mut l[2..4] {
            let t = link.translation.vector;
            *link = Isometry3::new(t, Vector3::new(0.0, 0.0, 0.7));
        }
        l
    };
    let mut cases: Vec<[Isometry3<f64>; 7]> = (0..200).map(random_links).collect();
    cases.push(puma_links());
    cases.extend((0..20).map(spherical));
    cases.extend((0..20).map(parallel));
    let mut compared = 0;
    for links in &cases {
        let scale: f64 = links.iter().map(|l| l.translation.vector.norm()).sum();
        let scaled: [Isometry3<f64>; 7] = std::array::from_fn(|i| scaled_iso(&links[i], scale));
        let scored = scored_formulations(&scaled);
        let pruned = best_formulation(&scaled);
        if scored[0].0 >= MIN_SCORE {
            let p = pruned.expect("a well-posed formulation");
            let s = &scored[0].1;
            assert_eq!((p.reversed, p.drop), (s.reversed, s.drop));
            assert_eq!(score(&p, &scaled).to_bits(), scored[0].0.to_bits());
            compared += 1;
        } else {
            assert!(pruned.is_none());
        }
    }
    assert!(compared >= 200, "{compared} chains compared");
}
