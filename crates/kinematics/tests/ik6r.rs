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
    let axis = Vector3::new(rng.gen_range(-PI..PI), rng.gen_range(-PI..PI), rng.gen_range(-PI..PI));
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
    a.iter().zip(b).map(|(x, y)| wrap(x - y).abs()).fold(0.0, f64::max)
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
            assert!(dp <= 1e-9 * scale(&links) && dr <= 1e-9, "case {case}: {dp} {dr}");
        }
        counts[sols.len().min(16)] += 1;
        if !contains(&sols, &theta.map(wrap), 1e-6) {
            failures += 1;
            eprintln!("case {case}: theta {theta:?} not among {} solutions", sols.len());
        }
    }
    eprintln!("solution counts: {counts:?}");
    assert_eq!(failures, 0);
}
