//! Inverse kinematics of general 6R chains ([`SixRChain`]): round trips, completeness
//! against a many-start numerical IK, known cases and error cases.

use std::f64::consts::{FRAC_PI_2, PI};

use ftw_kinematics::{SixRChain, SixRError};
use nalgebra::{Isometry3, Matrix6, Translation3, UnitQuaternion, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `Tz(d) Tx(a) Rx(alpha)`: the constant part of a standard DH row.
fn dh_link(alpha: f64, a: f64, d: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(0.0, 0.0, d), UnitQuaternion::identity())
        * Isometry3::from_parts(
            Translation3::new(a, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha),
        )
}

fn rz(t: f64) -> Isometry3<f64> {
    Isometry3::rotation(Vector3::z() * t)
}

/// Product-form links of a DH chain `A_i = Rz(theta_i + offset_i) Tz(d_i) Tx(a_i)
/// Rx(alpha_i)` between `base` and `tool`.
fn dh_chain(
    rows: &[(f64, f64, f64, f64); 6],
    base: Isometry3<f64>,
    tool: Isometry3<f64>,
) -> [Isometry3<f64>; 7] {
    let mut links = [Isometry3::identity(); 7];
    links[0] = base * rz(rows[0].3);
    for i in 0..6 {
        let (alpha, a, d, _) = rows[i];
        let next = if i < 5 { rz(rows[i + 1].3) } else { tool };
        links[i + 1] = dh_link(alpha, a, d) * next;
    }
    links
}

fn random_pose(rng: &mut ChaCha8Rng, reach: f64) -> Isometry3<f64> {
    let axis = Vector3::new(
        rng.gen_range(-PI..PI),
        rng.gen_range(-PI..PI),
        rng.gen_range(-PI..PI),
    );
    let t = Vector3::new(
        rng.gen_range(-reach..reach),
        rng.gen_range(-reach..reach),
        rng.gen_range(-reach..reach),
    );
    Isometry3::new(t, axis)
}

/// A random general chain: DH `alpha in [-pi, pi]`, `a in [0, 1]`, `d in [-1, 1]`,
/// random offsets and random base and tool transforms.
fn random_chain(rng: &mut ChaCha8Rng) -> [Isometry3<f64>; 7] {
    let rows: [(f64, f64, f64, f64); 6] = std::array::from_fn(|_| {
        (
            rng.gen_range(-PI..PI),
            rng.gen_range(0.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-PI..PI),
        )
    });
    let base = random_pose(rng, 1.0);
    let tool = random_pose(rng, 0.5);
    dh_chain(&rows, base, tool)
}

fn random_theta(rng: &mut ChaCha8Rng) -> [f64; 6] {
    std::array::from_fn(|_| rng.gen_range(-PI..PI))
}

fn wrap(t: f64) -> f64 {
    let w = t.rem_euclid(2.0 * PI);
    if w > PI {
        w - 2.0 * PI
    } else {
        w
    }
}

fn angle_distance(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| wrap(x - y).abs())
        .fold(0.0, f64::max)
}

fn contains(set: &[[f64; 6]], theta: &[f64; 6], tol: f64) -> bool {
    set.iter().any(|s| angle_distance(s, theta) <= tol)
}

fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let dp = (a.translation.vector - b.translation.vector).norm();
    let dr = (a.rotation * b.rotation.inverse()).angle();
    (dp, dr)
}

fn scale(links: &[Isometry3<f64>; 7]) -> f64 {
    links.iter().map(|l| l.translation.vector.norm()).sum()
}

#[test]
fn round_trip_general_chains() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut failures = 0;
    let mut counts = [0usize; 17];
    let n = 300;
    for case in 0..n {
        let links = random_chain(&mut rng);
        let chain = SixRChain::new(links).expect("general chain");
        let theta = random_theta(&mut rng);
        let target = chain.forward(&theta);
        let sols = chain.solve(&target);
        for s in &sols {
            let (dp, dr) = pose_error(&chain.forward(s), &target);
            assert!(
                dp <= 1e-9 * scale(&links) && dr <= 1e-9,
                "case {case}: {dp} {dr}"
            );
        }
        assert!(
            sols.len() <= 16 && sols.len().is_multiple_of(2),
            "case {case}: {}",
            sols.len()
        );
        counts[sols.len()] += 1;
        if !contains(&sols, &theta.map(wrap), 1e-6) {
            failures += 1;
            eprintln!(
                "case {case}: theta {theta:?} not among {} solutions",
                sols.len()
            );
        }
    }
    eprintln!("solution counts: {counts:?}");
    assert_eq!(failures, 0);
}

/// Geometric Jacobian `[v; omega]` of a product-form chain (test oracle, independent
/// of the crate's own).
fn jacobian(links: &[Isometry3<f64>; 7], theta: &[f64; 6]) -> (Isometry3<f64>, Matrix6<f64>) {
    let mut frame = links[0];
    let mut axes = Vec::with_capacity(6);
    for i in 0..6 {
        axes.push((frame.translation.vector, frame.rotation * Vector3::z()));
        frame = frame * rz(theta[i]) * links[i + 1];
    }
    let p = frame.translation.vector;
    let mut jac = Matrix6::zeros();
    for (i, (o, z)) in axes.iter().enumerate() {
        let v = z.cross(&(p - o));
        for r in 0..3 {
            jac[(r, i)] = v[r];
            jac[(r + 3, i)] = z[r];
        }
    }
    (frame, jac)
}

/// Many-start damped-least-squares IK: the distinct solutions (within `1e-6` rad)
/// reached from `starts` random starts.
fn brute_force(
    links: &[Isometry3<f64>; 7],
    target: &Isometry3<f64>,
    starts: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<[f64; 6]> {
    let tol = 1e-10 * scale(links).max(1.0);
    let mut found: Vec<[f64; 6]> = Vec::new();
    for _ in 0..starts {
        let mut theta = random_theta(rng);
        let mut lambda = 1e-2;
        let mut err = f64::INFINITY;
        for _ in 0..200 {
            let (pose, jac) = jacobian(links, &theta);
            let dp = target.translation.vector - pose.translation.vector;
            let dw = (target.rotation * pose.rotation.inverse()).scaled_axis();
            let r = Vector6::new(dp.x, dp.y, dp.z, dw.x, dw.y, dw.z);
            err = r.norm();
            if err < tol {
                break;
            }
            let jt = jac.transpose();
            let a = jt * jac + Matrix6::identity() * lambda;
            let Some(step) = a.cholesky().map(|c| c.solve(&(jt * r))) else {
                break;
            };
            let n = step.norm();
            let step = if n > 0.3 { step * (0.3 / n) } else { step };
            let mut trial = theta;
            for i in 0..6 {
                trial[i] += step[i];
            }
            let pose2 = jacobian(links, &trial).0;
            let dp2 = target.translation.vector - pose2.translation.vector;
            let dw2 = (target.rotation * pose2.rotation.inverse()).scaled_axis();
            if (dp2.norm_squared() + dw2.norm_squared()).sqrt() < err {
                theta = trial;
                lambda = (lambda * 0.3).max(1e-12);
            } else {
                lambda *= 10.0;
                if lambda > 1e6 {
                    break;
                }
            }
        }
        if err < tol {
            let theta = theta.map(wrap);
            if !contains(&found, &theta, 1e-6) {
                found.push(theta);
            }
        }
    }
    found
}

/// Compares the solver with the many-start oracle on `pairs` random (chain, pose)
/// pairs; returns the number of disagreements, printing each.
fn completeness(pairs: usize, starts: usize, seed: u64) -> usize {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut disagreements = 0;
    let mut counts = [0usize; 17];
    for case in 0..pairs {
        let links = random_chain(&mut rng);
        let chain = SixRChain::new(links)
            .unwrap_or_else(|e| panic!("case {case}: {e} for the general chain {links:?}"));
        let theta = random_theta(&mut rng);
        let target = chain.forward(&theta);
        let sols = chain.solve(&target);
        assert!(sols.len() <= 16);
        counts[sols.len()] += 1;
        let oracle = brute_force(&links, &target, starts, &mut rng);
        let missing: Vec<_> = oracle
            .iter()
            .filter(|o| !contains(&sols, o, 1e-6))
            .collect();
        let extra: Vec<_> = sols
            .iter()
            .filter(|s| !contains(&oracle, s, 1e-6))
            .collect();
        if !missing.is_empty() || !extra.is_empty() || !sols.len().is_multiple_of(2) {
            disagreements += 1;
            eprintln!(
                "case {case}: solver {} solutions, oracle {}; missed by the solver {missing:?}, \
                 missed by the oracle {extra:?}",
                sols.len(),
                oracle.len()
            );
        }
    }
    eprintln!(
        "completeness: {} of {pairs} pairs agree ({:.1}%); solution counts {counts:?}",
        pairs - disagreements,
        100.0 * (pairs - disagreements) as f64 / pairs as f64
    );
    disagreements
}

/// 20 (chain, pose) pairs against 2000 starts: all agree, counts even.
#[test]
fn complete_against_many_start_ik() {
    assert_eq!(completeness(20, 2000, 11), 0);
}

/// 200 pairs against 2000 starts: at least 99% agree.
/// `cargo test -p ftw-kinematics --test ik6r -- --ignored --nocapture`
#[test]
#[ignore]
fn complete_against_many_start_ik_200() {
    let pairs = 200;
    let disagreements = completeness(pairs, 2000, 12);
    assert!(
        disagreements * 100 <= pairs,
        "{disagreements} disagreements"
    );
}

/// PUMA-560 DH rows `(alpha, a, d, offset)` (spherical wrist).
fn puma() -> [Isometry3<f64>; 7] {
    let rows = [
        (FRAC_PI_2, 0.0, 0.0, 0.0),
        (0.0, 0.4318, 0.0, 0.0),
        (-FRAC_PI_2, 0.0203, 0.15005, 0.0),
        (FRAC_PI_2, 0.0, 0.4318, 0.0),
        (-FRAC_PI_2, 0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0, 0.0),
    ];
    dh_chain(&rows, Isometry3::identity(), Isometry3::identity())
}

#[test]
fn puma_has_eight_solutions() {
    let chain = SixRChain::new(puma()).expect("PUMA is supported");
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..50 {
        let theta = random_theta(&mut rng);
        let target = chain.forward(&theta);
        let sols = chain.solve(&target);
        assert_eq!(sols.len(), 8, "theta {theta:?}: {sols:?}");
        assert!(contains(&sols, &theta.map(wrap), 1e-6));
        let oracle = brute_force(&puma(), &target, 300, &mut rng);
        for o in &oracle {
            assert!(contains(&sols, o, 1e-6), "missed {o:?}");
        }
    }
}

#[test]
fn unreachable_pose_has_no_solution() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..20 {
        let links = random_chain(&mut rng);
        let chain = SixRChain::new(links).unwrap();
        let far = Isometry3::translation(10.0 * scale(&links), 0.0, 0.0);
        assert!(chain.solve(&far).is_empty());
    }
    let chain = SixRChain::new(puma()).unwrap();
    assert!(chain
        .solve(&Isometry3::translation(2.0, 0.0, 0.0))
        .is_empty());
}

#[test]
fn all_parallel_axes_are_an_error() {
    let rows: [(f64, f64, f64, f64); 6] =
        std::array::from_fn(|i| (0.0, 0.3 + 0.1 * i as f64, 0.1, 0.2));
    let links = dh_chain(&rows, Isometry3::identity(), Isometry3::identity());
    assert_eq!(
        SixRChain::new(links).unwrap_err(),
        SixRError::AllAxesParallel
    );
}

#[test]
fn coincident_axes_are_an_error() {
    let mut rows: [(f64, f64, f64, f64); 6] =
        std::array::from_fn(|i| (1.0, 0.3, 0.1 * i as f64, 0.2));
    rows[2] = (0.0, 0.0, 0.4, 0.0);
    let links = dh_chain(&rows, Isometry3::identity(), Isometry3::identity());
    assert_eq!(
        SixRChain::new(links).unwrap_err(),
        SixRError::CoincidentAxes {
            first: 3,
            second: 4
        }
    );
}

#[test]
fn non_finite_link_is_an_error() {
    let mut links = puma();
    links[4].translation.vector.y = f64::NAN;
    assert_eq!(
        SixRChain::new(links).unwrap_err(),
        SixRError::NonFiniteLink { index: 4 }
    );
}

/// Search for a (chain, pose) with 16 real solutions; prints the first found.
/// `cargo test -p ftw-kinematics --test ik6r search_sixteen -- --ignored --nocapture`
#[test]
#[ignore]
fn search_sixteen() {
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    for chain_index in 0..20000 {
        let rows: [(f64, f64, f64, f64); 6] = std::array::from_fn(|_| {
            (
                rng.gen_range(-PI..PI),
                rng.gen_range(0.0..1.0),
                rng.gen_range(-1.0..1.0),
                0.0,
            )
        });
        let links = dh_chain(&rows, Isometry3::identity(), Isometry3::identity());
        let Ok(chain) = SixRChain::new(links) else {
            continue;
        };
        for _ in 0..50 {
            let theta = random_theta(&mut rng);
            let sols = chain.solve(&chain.forward(&theta));
            if sols.len() >= 16 {
                eprintln!(
                    "chain {chain_index}: rows {rows:?} theta {theta:?}: {} solutions",
                    sols.len()
                );
                return;
            }
        }
    }
    panic!("none found");
}

/// A chain and pose with 16 real solutions, found by [`search_sixteen`] (chain 13964
/// of seed 16) and kept as a regression: all 16 verify, and the many-start oracle
/// finds no other.
#[test]
fn sixteen_real_solutions() {
    let rows = [
        (
            1.728087023384619,
            0.07539272487586035,
            0.8589220890438956,
            0.0,
        ),
        (
            -1.0497901190641623,
            0.8031925755059459,
            -0.8359447365673711,
            0.0,
        ),
        (
            -1.7595288380625373,
            0.06258960536327107,
            0.033150919946574486,
            0.0,
        ),
        (
            1.2597682639170866,
            0.16209818254288733,
            0.38077078620486926,
            0.0,
        ),
        (
            -1.7129309901583873,
            0.061035476172866865,
            -0.4746171366636638,
            0.0,
        ),
        (
            -0.8577405171257695,
            0.669268235882033,
            -0.004763671769782096,
            0.0,
        ),
    ];
    let theta = [
        2.8638822181804606,
        2.318881627487765,
        1.5709287731078216,
        -1.807844827995654,
        0.2929679213337435,
        2.3374488550467163,
    ];
    let links = dh_chain(&rows, Isometry3::identity(), Isometry3::identity());
    let chain = SixRChain::new(links).unwrap();
    let target = chain.forward(&theta);
    let sols = chain.solve(&target);
    assert_eq!(sols.len(), 16, "{sols:?}");
    assert!(contains(&sols, &theta, 1e-6));
    for s in &sols {
        let (dp, dr) = pose_error(&chain.forward(s), &target);
        assert!(dp <= 1e-9 * scale(&links) && dr <= 1e-9);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let oracle = brute_force(&links, &target, 2000, &mut rng);
    eprintln!("oracle found {} of the 16", oracle.len());
    for o in &oracle {
        assert!(contains(&sols, o, 1e-6), "missed {o:?}");
    }
}

/// A general chain once rejected as ill posed: its `det M` is 1e-14 of the Hadamard
/// bound of `M` (a first noise test compared with that bound). Regression.
#[test]
fn small_determinant_chain_is_accepted() {
    use nalgebra::{Quaternion, Vector4};
    let raw: [([f64; 4], [f64; 3]); 7] = [
        (
            [
                0.25045677952258005,
                0.7676165806008127,
                0.01282727177072962,
                0.5898064495042536,
            ],
            [0.3907646658346158, 0.06265859615079039, -0.6765762551816326],
        ),
        (
            [
                -0.9883212616439092,
                -0.15200950157210807,
                -0.0016244991396830225,
                0.010562017654596172,
            ],
            [0.13543436134196218, 0.0, -0.6017648997642229],
        ),
        (
            [
                -0.6183169090931873,
                0.30668377941654273,
                0.3215364558044314,
                0.648261958594639,
            ],
            [0.13056607163877065, 0.0, -0.21478961981205247],
        ),
        (
            [
                0.5738002384401532,
                -0.6887754087431855,
                0.3404459880686126,
                0.283616381552031,
            ],
            [0.38220112557826535, 0.0, -0.2974593295491994],
        ),
        (
            [
                0.029514925375980296,
                0.04333278611096078,
                -0.8253582186689253,
                0.5621698584089782,
            ],
            [0.33828575503970293, 0.0, -0.578729980832124],
        ),
        (
            [
                0.08105339318016302,
                -0.11658187330306999,
                0.8127416425260839,
                0.5650575517371059,
            ],
            [0.6465505734832606, 0.0, -0.649152216770768],
        ),
        (
            [
                -0.2079072527063832,
                0.32751812084666654,
                0.5369977085981094,
                0.7490927284051905,
            ],
            [1.3376703785809323, 0.042955382661784836, 0.3493510942114082],
        ),
    ];
    let links: [Isometry3<f64>; 7] = std::array::from_fn(|i| {
        Isometry3::from_parts(
            Translation3::from(Vector3::from(raw[i].1)),
            UnitQuaternion::new_normalize(Quaternion::from(Vector4::from(raw[i].0))),
        )
    });
    let chain = SixRChain::new(links).expect("general chain");
    let mut rng = ChaCha8Rng::seed_from_u64(158);
    for _ in 0..20 {
        let theta = random_theta(&mut rng);
        let sols = chain.solve(&chain.forward(&theta));
        assert!(contains(&sols, &theta, 1e-6));
        let oracle = brute_force(&links, &chain.forward(&theta), 300, &mut rng);
        assert!(oracle.iter().all(|o| contains(&sols, o, 1e-6)));
    }
}

/// UR5 DH rows (three parallel axes 2, 3, 4; no spherical wrist): at most 8
/// solutions, all of them found (against 2000 starts), the generating one among them.
#[test]
fn ur5_is_complete() {
    let rows = [
        (FRAC_PI_2, 0.0, 0.089159, 0.0),
        (0.0, -0.425, 0.0, 0.0),
        (0.0, -0.39225, 0.0, 0.0),
        (FRAC_PI_2, 0.0, 0.10915, 0.0),
        (-FRAC_PI_2, 0.0, 0.09465, 0.0),
        (0.0, 0.0, 0.0823, 0.0),
    ];
    let links = dh_chain(&rows, Isometry3::identity(), Isometry3::identity());
    let chain = SixRChain::new(links).expect("UR5 is supported");
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let mut counts = [0usize; 17];
    for _ in 0..30 {
        let theta = random_theta(&mut rng);
        let target = chain.forward(&theta);
        let sols = chain.solve(&target);
        assert!(sols.len() <= 8 && sols.len().is_multiple_of(2), "{sols:?}");
        counts[sols.len()] += 1;
        assert!(contains(&sols, &theta.map(wrap), 1e-6));
        let oracle = brute_force(&links, &target, 2000, &mut rng);
        for o in &oracle {
            assert!(
                contains(&sols, o, 1e-6),
                "theta {theta:?}: missed {o:?} (found {sols:?})"
            );
        }
        assert_eq!(oracle.len(), sols.len(), "theta {theta:?}");
    }
    eprintln!("UR5 solution counts {counts:?}");
}

/// Survey of special geometries (random chains of each class): how many `new`
/// accepts, and for those how many (pose) cases agree with a 1000-start oracle.
/// `cargo test -p ftw-kinematics --test ik6r special_geometry_survey -- --ignored --nocapture`
#[test]
#[ignore]
fn special_geometry_survey() {
    type Rows = [(f64, f64, f64, f64); 6];
    type Class = (&'static str, fn(&mut Rows));
    let classes: [Class; 6] = [
        ("alpha_2 = 0 (axes 2, 3 parallel)", |r| r[1].0 = 0.0),
        ("a_3 = 0 (axes 3, 4 intersect)", |r| r[2].1 = 0.0),
        ("spherical wrist (a_4 = a_5 = d_5 = 0)", |r| {
            r[3].1 = 0.0;
            r[4].1 = 0.0;
            r[4].2 = 0.0;
        }),
        ("three parallel axes 2, 3, 4", |r| {
            r[1].0 = 0.0;
            r[2].0 = 0.0;
        }),
        ("all a_i = 0 (consecutive axes intersect)", |r| {
            for row in r.iter_mut() {
                row.1 = 0.0;
            }
        }),
        ("twists in {0, +-pi/2}", |r| {
            for (i, row) in r.iter_mut().enumerate() {
                row.0 = [FRAC_PI_2, 0.0, -FRAC_PI_2][i % 3];
            }
        }),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    for (name, special) in classes {
        let (mut accepted, mut errors, mut agree, mut cases) = (0, 0, 0, 0);
        for _ in 0..10 {
            let mut rows: Rows = std::array::from_fn(|_| {
                (
                    rng.gen_range(-PI..PI),
                    rng.gen_range(0.0..1.0),
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-PI..PI),
                )
            });
            special(&mut rows);
            let links = dh_chain(
                &rows,
                random_pose(&mut rng, 1.0),
                random_pose(&mut rng, 0.5),
            );
            let Ok(chain) = SixRChain::new(links) else {
                errors += 1;
                continue;
            };
            accepted += 1;
            for _ in 0..3 {
                let theta = random_theta(&mut rng);
                let target = chain.forward(&theta);
                let sols = chain.solve(&target);
                let oracle = brute_force(&links, &target, 1000, &mut rng);
                cases += 1;
                let same = oracle.len() == sols.len()
                    && oracle.iter().all(|o| contains(&sols, o, 1e-6))
                    && contains(&sols, &theta.map(wrap), 1e-6);
                if same {
                    agree += 1;
                }
            }
        }
        eprintln!("{name}: accepted {accepted}/10 (IllPosed {errors}); agree {agree}/{cases}");
    }
}

/// Regression (docs/validation.md, "Known limits (6D)", the general-route
/// defect): a row of `examples/arm7-general.toml` (joint 7 swept, held at `q`,
/// its link folded into `L_6`) whose pose has four solutions, two of which share
/// joint 4 to 4e-5 rad. The chosen formulation eliminates that joint, so the
/// two are a near-double root of `det M`; its back substitution found one of
/// them from both roots, and the row lost a solution (the pre-image graph then
/// joined the wrong roots and covered an angle of joint 5 that no configuration
/// reaches). The backup formulation, which eliminates another joint, finds it.
#[test]
fn two_solutions_sharing_the_eliminated_angle_are_both_found() {
    let dh = [
        (85.0f64, 0.50, -0.29),
        (-53.0, 0.48, 0.0),
        (-89.0, 0.76, 0.05),
        (68.0, 0.55, 0.3),
        (75.0, 0.08, 0.4),
        (-60.0, 0.06, 0.1),
        (30.0, 0.05, 0.15),
    ];
    let c: Vec<Isometry3<f64>> = dh
        .iter()
        .map(|&(alpha, a, d)| dh_link(alpha.to_radians(), a, d))
        .collect();
    let q = 8.905951569844502;
    let mut links = [Isometry3::identity(); 7];
    links[1..6].copy_from_slice(&c[..5]);
    links[6] = c[5] * rz(q) * c[6];
    let chain = SixRChain::new(links).expect("well posed");
    let configs: [[f64; 6]; 4] = [
        [
            -0.1489910038315072,
            -1.029508269394121,
            0.2619413843320775,
            -2.581181434281388,
            0.4300412657657995,
            2.728853584759754,
        ],
        [
            1.321870246183458,
            2.4495643581659157,
            -2.8280681710798232,
            -1.0324987433374773,
            -0.6508092362365598,
            -0.948259375913012,
        ],
        [
            2.285967952412017,
            3.1271771316145927,
            -1.224025068842673,
            -1.048660320931102,
            -1.3703552881571488,
            0.7720581415676905,
        ],
        [
            2.382637355517615,
            3.0847440599896374,
            -1.0889893459210578,
            -1.0324629735973172,
            -1.380329920434697,
            0.8223113147739418,
        ],
    ];
    // The pose as the estimator poses it (ray frame).
    let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        0.28613218882015984,
        0.8712819391088359,
        -0.33966396372323765,
        0.20886489616867243,
    ));
    let target = Isometry3::from_parts(
        Translation3::new(0.9386428463813259, 0.0, -0.5631857078287954),
        rot,
    );
    for theta in &configs {
        let t = chain.forward(theta);
        assert!((t.translation.vector - target.translation.vector).norm() < 1e-9);
        assert!(t.rotation.angle_to(&target.rotation) < 1e-9);
    }
    let solutions = chain.solve(&target);
    for theta in &configs {
        assert!(
            solutions
                .iter()
                .any(|s| s.iter().zip(theta).all(|(x, y)| wrap(x - y).abs() < 1e-6)),
            "{theta:?} missing from {} solutions: {solutions:?}",
            solutions.len()
        );
    }
}

/// `has_solution` is `!solve(..).is_empty()`, on reachable targets (forward
/// kinematics of random configurations) and on random poses within reach
/// (mostly unreachable).
#[test]
fn has_solution_agrees_with_solve() {
    let mut rng = ChaCha8Rng::seed_from_u64(91);
    let (mut with, mut without) = (0, 0);
    for _ in 0..60 {
        let links = random_chain(&mut rng);
        let Ok(chain) = SixRChain::new(links) else {
            continue;
        };
        let reach: f64 = links.iter().map(|l| l.translation.vector.norm()).sum();
        for k in 0..20 {
            let target = if k % 2 == 0 {
                let theta: [f64; 6] = std::array::from_fn(|_| rng.gen_range(-PI..PI));
                chain.forward(&theta)
            } else {
                random_pose(&mut rng, 0.5 * reach)
            };
            let solved = !chain.solve(&target).is_empty();
            assert_eq!(chain.has_solution(&target), solved, "{target:?}");
            if solved {
                with += 1;
            } else {
                without += 1;
            }
        }
    }
    assert!(
        with >= 500 && without >= 200,
        "{with} with, {without} without"
    );
}
