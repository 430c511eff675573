//! Special geometry in combination (issue 35): every pair of special features
//! at every position where the pair fits, on a 5-joint arm (DOR 2, S5) and a
//! 4-joint one (DOR 1, T1), and a fuzzer of arms whose DH values are snapped
//! to special values; each against the brute-force oracle by the method of
//! [`super::family`].
//!
//! The features: a coaxial pair, a near-coaxial pair (0.01, 0.1 and 1
//! degree), three axes through a point, three parallel axes, a zero-length
//! row, an intersecting pair, a zero-width limit, a full limit and a limit
//! wrapped across 180 degrees. An arm the reduction leaves with fewer joints
//! than the task's dimension reaches a set of zero volume (`S_0max = 0`, which
//! [`thin_arms_reach_nothing_of_volume`] checks): the family leaves it out,
//! since its points `f(theta)` lie on that set.
//!
//! `cargo test` runs [`SMOKE_POINTS`] points on a fixed sample of the family;
//! the whole family (the table of docs/validation.md section 7) is
//! `cargo test --release -p ftw-workspace --test workspace combined_geometry_full -- --ignored --nocapture`.

use super::family::{run_family, Member};
use crate::robots::{spatial, ARM7_ROWS as ARM7, S5_ROWS as S5, T1_ROWS as T1};
use ftw_workspace::Robot;

/// Rows `(alpha deg, l, d, lo deg, hi deg)`.
type Rows = Vec<(f64, f64, f64, f64, f64)>;

/// Points per arm in `cargo test` (every [`SMOKE_STRIDE`]-th arm of the family).
const SMOKE_POINTS: usize = 6;
/// Arms of the family `cargo test` runs: every this-many-th.
const SMOKE_STRIDE: usize = 23;
/// Points per arm in the full comparison.
const FULL_POINTS: usize = 40;
/// The agreement every arm must reach over its (point, failure set) pairs.
const MIN_AGREEMENT: f64 = 0.99;

/// A special feature at a position (0-based row or joint).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Feature {
    /// Joints `k`, `k + 1` coaxial: row `k` with `alpha = 0`, `l = 0`.
    Coaxial(usize),
    /// Row `k` with `alpha` = the given degrees and `l = 0`.
    NearCoaxial(usize, f64),
    /// Axes of joints `k`, `k + 1`, `k + 2` through one point: `l_k = 0`,
    /// `l_{k+1} = 0`, `d_{k+1} = 0`.
    Point(usize),
    /// Axes of joints `k`, `k + 1`, `k + 2` parallel: `alpha_k = alpha_{k+1} = 0`.
    Parallel(usize),
    /// Row `k` of zero length: `l_k = d_k = 0`.
    ZeroRow(usize),
    /// Axes of joints `k`, `k + 1` intersect: `l_k = 0`, `d_k != 0`.
    Intersect(usize),
    /// Joint `j` held: a zero-width limit at the middle of its limit.
    ZeroWidth(usize),
    /// Joint `j` unrestricted.
    Full(usize),
    /// Joint `j`'s limit across 180 degrees: `[100, 300]`.
    Wrapped(usize),
}

impl Feature {
    /// Every placement of every feature on an `n`-joint arm.
    fn all(n: usize) -> Vec<Feature> {
        let mut f = Vec::new();
        for k in 0..n - 1 {
            f.push(Feature::Coaxial(k));
            for a in [0.01, 0.1, 1.0] {
                f.push(Feature::NearCoaxial(k, a));
            }
        }
        for k in 0..n - 2 {
            f.push(Feature::Point(k));
            f.push(Feature::Parallel(k));
        }
        for k in 0..n - 1 {
            f.push(Feature::ZeroRow(k));
            f.push(Feature::Intersect(k));
        }
        for j in 0..n {
            f.extend([Feature::ZeroWidth(j), Feature::Full(j), Feature::Wrapped(j)]);
        }
        f
    }

    /// The parameters it sets: `(row, 0 alpha | 1 l | 2 d | 3 limits)`.
    fn touches(&self) -> Vec<(usize, usize)> {
        match *self {
            Feature::Coaxial(k) | Feature::NearCoaxial(k, _) => vec![(k, 0), (k, 1)],
            Feature::Point(k) => vec![(k, 1), (k + 1, 1), (k + 1, 2)],
            Feature::Parallel(k) => vec![(k, 0), (k + 1, 0)],
            Feature::ZeroRow(k) | Feature::Intersect(k) => vec![(k, 1), (k, 2)],
            Feature::ZeroWidth(j) | Feature::Full(j) | Feature::Wrapped(j) => vec![(j, 3)],
        }
    }

    fn apply(&self, rows: &mut Rows) {
        match *self {
            Feature::Coaxial(k) => (rows[k].0, rows[k].1) = (0.0, 0.0),
            Feature::NearCoaxial(k, a) => (rows[k].0, rows[k].1) = (a, 0.0),
            Feature::Point(k) => {
                rows[k].1 = 0.0;
                rows[k + 1].1 = 0.0;
                rows[k + 1].2 = 0.0;
            }
            Feature::Parallel(k) => {
                rows[k].0 = 0.0;
                rows[k + 1].0 = 0.0;
            }
            Feature::ZeroRow(k) => (rows[k].1, rows[k].2) = (0.0, 0.0),
            Feature::Intersect(k) => {
                rows[k].1 = 0.0;
                if rows[k].2 == 0.0 {
                    rows[k].2 = 0.3;
                }
            }
            Feature::ZeroWidth(j) => {
                let m = 0.5 * (rows[j].3 + rows[j].4);
                (rows[j].3, rows[j].4) = (m, m);
            }
            Feature::Full(j) => (rows[j].3, rows[j].4) = (-180.0, 180.0),
            Feature::Wrapped(j) => (rows[j].3, rows[j].4) = (100.0, 300.0),
        }
    }

    /// A short name, positions 1-based.
    fn name(&self) -> String {
        match *self {
            Feature::Coaxial(k) => format!("coax{}{}", k + 1, k + 2),
            Feature::NearCoaxial(k, a) => format!("near-coax{}{}-{a}deg", k + 1, k + 2),
            Feature::Point(k) => format!("point{}{}{}", k + 1, k + 2, k + 3),
            Feature::Parallel(k) => format!("parallel{}{}{}", k + 1, k + 2, k + 3),
            Feature::ZeroRow(k) => format!("zero-row{}", k + 1),
            Feature::Intersect(k) => format!("intersect{}{}", k + 1, k + 2),
            Feature::ZeroWidth(j) => format!("zero-width{}", j + 1),
            Feature::Full(j) => format!("full{}", j + 1),
            Feature::Wrapped(j) => format!("wrapped{}", j + 1),
        }
    }
}

/// `base` with `features` applied, named `prefix:a+b`.
fn arm(prefix: &str, base: &[(f64, f64, f64, f64, f64)], features: &[Feature]) -> Member {
    let mut rows: Rows = base.to_vec();
    for f in features {
        f.apply(&mut rows);
    }
    let names: Vec<String> = features.iter().map(Feature::name).collect();
    Member {
        name: format!("{prefix}:{}", names.join("+")),
        robot: spatial(&rows),
    }
}

/// A family split by how well the arms span the task ([`ftw_workspace::span`]):
/// the arms compared in full, the nearly thin ones (within a small tilt of a
/// thin arm: compared too, and the estimator may refuse them, naming why),
/// and the thin ones (no volume: left out, checked by
/// [`thin_arms_reach_nothing_of_volume`]).
struct Split {
    arms: Vec<Member>,
    nearly_thin: Vec<Member>,
    thin: Vec<Member>,
}

fn split(members: Vec<Member>) -> Split {
    let mut s = Split {
        arms: Vec::new(),
        nearly_thin: Vec::new(),
        thin: Vec::new(),
    };
    for m in members {
        if ftw_workspace::thin(&m.robot).is_some() || held_thin(&m.robot) {
            s.thin.push(m);
        } else if ftw_workspace::span(&m.robot) < ftw_workspace::NEARLY_THIN {
            s.nearly_thin.push(m);
        } else {
            s.arms.push(m);
        }
    }
    s
}

/// Whether fewer joints of the arm `robot` acts as move within their limits
/// than its task has dimensions (the others held by zero-width limits): its
/// points `f(theta)` with `theta` in the limits lie on a set of no volume, so
/// `S_F = 0` (and the family leaves it out), while `S_0max`, which ignores
/// the limits, is that of the arm with every joint free.
fn held_thin(robot: &Robot) -> bool {
    let arm = ftw_workspace::Reduction::of(robot).map_or_else(|| robot.clone(), |r| r.robot(robot));
    let moving = arm.limits().iter().filter(|a| a.width() > 0.0).count();
    moving < robot.task().dimension()
}

/// Asserts what the issue asks of a family run: every arm at least
/// [`MIN_AGREEMENT`] (`per_arm`), no pair in `W_F` for the estimator alone,
/// no arm refused.
fn assert_family(r: &super::family::FamilyResult, per_arm: bool) {
    if per_arm {
        assert!(r.below.is_empty(), "below {MIN_AGREEMENT}: {:?}", r.below);
    }
    assert!(
        r.estimator_only.is_empty(),
        "estimator-only pairs: {:?}",
        r.estimator_only
    );
    assert!(r.refused.is_empty(), "refused: {:?}", r.refused);
}

/// Runs the nearly thin arms of a family: no estimator-only pair; a refusal
/// must name the arm's near thinness.
fn run_nearly_thin(members: &[Member], points: usize, seed0: u64) {
    println!("nearly thin arms ({}):", members.len());
    let r = run_family(members, points, seed0, MIN_AGREEMENT);
    assert!(
        r.estimator_only.is_empty(),
        "estimator-only pairs: {:?}",
        r.estimator_only
    );
    for e in &r.refused {
        assert!(e.contains("span the task only barely"), "{e}");
    }
}

/// Every pair of features at every pair of positions where they do not set
/// the same parameter, on S5 and on T1, split by [`split`].
fn combinations() -> Split {
    let mut out = Vec::new();
    for (prefix, base) in [("s5", &S5[..]), ("t1", &T1[..])] {
        let features = Feature::all(base.len());
        for (i, a) in features.iter().enumerate() {
            for b in &features[i + 1..] {
                let (ta, tb) = (a.touches(), b.touches());
                if ta.iter().any(|x| tb.contains(x)) {
                    continue;
                }
                out.push(arm(prefix, base, &[*a, *b]));
            }
        }
    }
    split(out)
}

/// The members whose name holds `FTW_COMBINED_ONLY`, if set (a part of the
/// family to look at), from the one named `FTW_COMBINED_FROM`, if set (a
/// long run taken up where an earlier one stopped).
fn selected(members: Vec<Member>) -> Vec<Member> {
    let only: Option<String> = std::env::var("FTW_COMBINED_ONLY").ok();
    let from: Option<String> = std::env::var("FTW_COMBINED_FROM").ok();
    let start = from.map_or(0, |f| {
        members
            .iter()
            .position(|m| m.name == f)
            .unwrap_or_else(|| panic!("FTW_COMBINED_FROM: no arm named {f}"))
    });
    members
        .into_iter()
        .skip(start)
        .filter(|m| only.as_ref().is_none_or(|o| m.name.contains(o.as_str())))
        .collect()
}

#[test]
fn combined_geometry_membership_matches_brute_force() {
    let family = combinations();
    let sample: Vec<Member> = family.arms.into_iter().step_by(SMOKE_STRIDE).collect();
    let r = run_family(&sample, SMOKE_POINTS, 35_000, 0.0);
    assert_family(&r, false);
    assert!(r.total.rate() >= MIN_AGREEMENT, "{:.4}", r.total.rate());
}

#[test]
#[ignore = "the whole combination family of docs/validation.md (release build)"]
fn combined_geometry_full() {
    let family = combinations();
    println!(
        "{} arms, {} nearly thin, {} thin left out",
        family.arms.len(),
        family.nearly_thin.len(),
        family.thin.len()
    );
    let r = run_family(&selected(family.arms), FULL_POINTS, 35_000, MIN_AGREEMENT);
    assert_family(&r, true);
    run_nearly_thin(&selected(family.nearly_thin), FULL_POINTS, 35_000);
}

/// Arms of the fuzzer ([`fuzzed_arms`]).
const FUZZ_ARMS: usize = 100;
/// Arms of the fuzzer `cargo test` runs: every this-many-th.
const FUZZ_SMOKE_STRIDE: usize = 10;

/// `count` random 4- and 5-joint spatial positioning arms (alternately), each
/// DH value snapped with probability 1/3 to a special value: `alpha` to 0,
/// +-90 degrees or its neighbour's, `l` and `d` to 0 or the neighbour's. The
/// limits are random arcs 60-330 degrees wide (held, full and wrapped limits
/// are features of [`combinations`]). Split by [`split`].
fn fuzzed_arms(count: usize, seed: u64) -> Split {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    for i in 0..count {
        let n = if i % 2 == 0 { 5 } else { 4 };
        let mut rows: Rows = Vec::with_capacity(n);
        for _ in 0..n {
            let prev = rows.last().copied();
            let mut alpha: f64 = rng.gen_range(-150.0..150.0);
            let mut l: f64 = rng.gen_range(0.1..0.8);
            let mut d: f64 = rng.gen_range(-0.5..0.5);
            if rng.gen_bool(1.0 / 3.0) {
                alpha = match (rng.gen_range(0..4), prev) {
                    (0, _) => 0.0,
                    (1, _) => 90.0,
                    (2, _) => -90.0,
                    (_, Some(p)) => p.0,
                    (_, None) => 0.0,
                };
            }
            if rng.gen_bool(1.0 / 3.0) {
                l = match prev {
                    Some(p) if rng.gen_bool(0.5) => p.1,
                    _ => 0.0,
                };
            }
            if rng.gen_bool(1.0 / 3.0) {
                d = match prev {
                    Some(p) if rng.gen_bool(0.5) => p.2,
                    _ => 0.0,
                };
            }
            let lo: f64 = rng.gen_range(-180.0..0.0);
            let hi = lo + rng.gen_range(60.0..330.0);
            // Values on a 0.01 grid, so a printed arm is the arm tested.
            let r2 = |x: f64| (x * 100.0).round() / 100.0;
            rows.push((r2(alpha), r2(l), r2(d), r2(lo), r2(hi)));
        }
        out.push(Member {
            name: format!("fuzz{i}:{rows:?}"),
            robot: spatial(&rows),
        });
    }
    split(out)
}

/// The seed of the fuzzer's arms.
const FUZZ_SEED: u64 = 35_100;

#[test]
fn fuzzed_arms_match_brute_force() {
    let family = fuzzed_arms(FUZZ_ARMS, FUZZ_SEED);
    let sample: Vec<Member> = family.arms.into_iter().step_by(FUZZ_SMOKE_STRIDE).collect();
    let r = run_family(&sample, SMOKE_POINTS, 35_500, 0.0);
    assert_family(&r, false);
    assert!(r.total.rate() >= MIN_AGREEMENT, "{:.4}", r.total.rate());
}

#[test]
#[ignore = "the fuzzer's 100 arms of docs/validation.md (release build)"]
fn fuzzed_arms_full() {
    let family = fuzzed_arms(FUZZ_ARMS, FUZZ_SEED);
    println!(
        "{} arms, {} nearly thin, {} thin left out",
        family.arms.len(),
        family.nearly_thin.len(),
        family.thin.len()
    );
    let r = run_family(&selected(family.arms), FULL_POINTS, 35_500, MIN_AGREEMENT);
    assert_family(&r, true);
    run_nearly_thin(&selected(family.nearly_thin), FULL_POINTS, 35_500);
}

/// The arms of the combination family where the estimator put a point in
/// `W_F` that the oracle's thorough pass refutes (the run of 2026-12-24 over
/// the first 544 arms, docs/validation.md section 7), kept by name: gaps of
/// a projection narrower than the sampling, kept since 2026-12-25 (their
/// points: [`gaps_narrower_than_the_sampling_are_kept`]).
const KNOWN_ESTIMATOR_ONLY: [&str; 13] = [
    "s5:near-coax12-0.01deg+point345",
    "s5:near-coax12-0.01deg+parallel345",
    "s5:near-coax12-0.1deg+parallel345",
    "s5:near-coax23-0.1deg+point345",
    "s5:near-coax23-1deg+parallel345",
    "s5:near-coax34-0.01deg+zero-row1",
    "s5:coax45+parallel123",
    "s5:near-coax45-0.1deg+full2",
    "s5:near-coax45-0.1deg+wrapped3",
    "s5:parallel123+full3",
    "s5:parallel123+full4",
    "s5:parallel123+full5",
    "s5:point234+full2",
];

#[test]
#[ignore = "13 arms of the combination family against the oracle, 53 s in a release build (docs/validation.md section 7)"]
fn combined_geometry_known_false_positives() {
    let members: Vec<Member> = combinations()
        .arms
        .into_iter()
        .filter(|m| KNOWN_ESTIMATOR_ONLY.contains(&m.name.as_str()))
        .collect();
    assert_eq!(members.len(), KNOWN_ESTIMATOR_ONLY.len());
    let r = run_family(&members, FULL_POINTS, 35_000, MIN_AGREEMENT);
    assert_family(&r, true);
}

/// Every point where the 13 arms of [`KNOWN_ESTIMATOR_ONLY`] had an
/// estimator-only pair (the run of 2026-12-25 before the change): `(arm, r,
/// z, joint (1-based), locked value (rad))`, the value at which the oracle's
/// thorough pass found no configuration. Each is a gap of that joint's
/// projection narrower than the sampling: between two outer samples of a
/// DOR-2 arm (joint 4 of the near-coaxial arms, bridged where the pre-image
/// existed halfway), inside a quarter of the outer step across which the
/// cross-linked rows joined (near-coax12-0.1deg+parallel345), or inside one
/// row step where two roots die at a fold and two are born at another with
/// small moves (the rest; coax45+parallel123 is the DOR-1 arm its joints
/// 4-5 act as). The last entry is from the run of the rest of the family on
/// 2026-12-25: a climb at the edge of a gap (89.55, 90.45) of P_5 that moved
/// to another sheet passing close to it (joints 2-4 parallel, joint 5 near
/// 90 degrees), and then went on up (`climb.rs`, `joined`).
#[rustfmt::skip]
const FORMER_FALSE_POSITIVES: [(&str, f64, f64, usize, f64); 18] = [
    ("s5:near-coax12-0.01deg+point345", 0.9781623428409815, -0.3927935649311183, 4, 4.537856055185256),
    ("s5:near-coax12-0.01deg+parallel345", 1.2232846830796957, 0.10266961441155298, 4, 8.1559235945695),
    ("s5:near-coax12-0.1deg+parallel345", 0.971146451314309, 0.29779050411857083, 4, 6.239552075879727),
    ("s5:near-coax23-0.1deg+point345", 0.3521490433551442, -0.05358347830695026, 4, 6.239552075879727),
    ("s5:near-coax23-0.1deg+point345", 0.5979813265031723, -0.7786818544887626, 4, 4.597197249753063),
    ("s5:near-coax23-1deg+parallel345", 1.2348330895117368, -0.45970156507980475, 4, 8.276351312957111),
    ("s5:near-coax23-1deg+parallel345", 1.2213459237114603, 0.15235893408193008, 4, 8.112290363269643),
    ("s5:near-coax34-0.01deg+zero-row1", 0.8521954061741104, 0.22910827537115544, 2, 3.4732052114687155),
    ("s5:coax45+parallel123", 1.4162633068062764, -0.5639447115048277, 2, 3.139847324337799),
    ("s5:near-coax45-0.1deg+full2", 0.9681869530118239, -0.7726298706525516, 2, 3.5308010767845284),
    ("s5:near-coax45-0.1deg+full2", 0.9681869530118239, -0.7726298706525516, 3, 4.85725130830022),
    ("s5:near-coax45-0.1deg+wrapped3", 1.2804905767720083, -0.48542401658582834, 2, 6.138322979264057),
    ("s5:near-coax45-0.1deg+wrapped3", 1.2804905767720083, -0.48542401658582834, 3, 3.3519741706217934),
    ("s5:parallel123+full3", 1.0934480913559723, -0.28757326041438236, 2, 3.118903373313867),
    ("s5:parallel123+full4", 1.7762398211916215, 0.39899788883168086, 2, 3.131120678077827),
    ("s5:parallel123+full5", 1.9128783363820918, -0.6017050708038694, 2, 3.120648702565861),
    ("s5:point234+full2", 0.5870770491947306, -1.0271798342424778, 5, 6.9673543739613635),
    ("s5:parallel234+intersect12", 1.046930677837128, 0.45829716812646976, 5, std::f64::consts::FRAC_PI_2),
];

/// [`FORMER_FALSE_POSITIVES`]: at each point the oracle (1,000 starts) finds
/// no configuration with the joint locked at the value, and the estimator
/// puts no azimuth of the point in `W_F` for that joint alone.
#[test]
fn gaps_narrower_than_the_sampling_are_kept() {
    use crate::oracle::ik::ManyStartIk;
    use crate::oracle::param::Param;
    use crate::oracle::spatial::{Arm, Ik};
    use ftw_workspace::TaskPointSolver;
    use nalgebra::UnitQuaternion;
    use rand::SeedableRng;
    let family = combinations().arms;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3535);
    for &(name, r, z, joint, q) in &FORMER_FALSE_POSITIVES {
        let robot = &family
            .iter()
            .find(|m| m.name == name)
            .unwrap_or_else(|| panic!("{name} in the family"))
            .robot;
        let arm = Arm::new(robot.kinematics());
        let ik = Ik {
            arm: &arm,
            target: super::cases::rotated_target(r, z, 0.0),
        };
        let mut params = vec![Param::Free; robot.dof()];
        params[joint - 1] = Param::Fixed(q);
        assert!(
            ik.find(&params, None, 1000, &mut rng).is_none(),
            "{name}: the oracle reaches ({r}, {z}) with joint {joint} at {q}"
        );
        let solver = TaskPointSolver::new(robot).expect("handled");
        let (reachable, b) =
            solver.classify(r, z, 0.0, &UnitQuaternion::identity(), &[vec![joint - 1]]);
        assert!(reachable, "{name}: ({r}, {z}) reachable");
        assert!(
            b[0].is_empty(),
            "{name}: ({r}, {z}) in W_F for joint {joint} at azimuths {:?}",
            b[0].arcs()
        );
    }
}

/// s5:intersect45+zero-width2 at `(r, z) = (1.2797, -0.9017)`, from the run
/// of the rest of the family on 2026-12-25: P_1 (ray frame) has a gap of
/// about 1.7 degrees around 274 degrees (the oracle finds nothing there,
/// scipy's least squares the same), which a gap-edge climb jumped over, so
/// C2 of joint 1 held at the azimuth 0.5538 where the locked value 305
/// degrees (in the limit) reaches nothing. The climb's move over the edge
/// is now checked (`climb.rs`, `joined`).
#[test]
fn joint_1_gap_jumped_by_a_climb_is_kept() {
    use crate::oracle::ik::ManyStartIk;
    use crate::oracle::param::Param;
    use crate::oracle::spatial::{Arm, Ik};
    use ftw_workspace::TaskPointSolver;
    use nalgebra::UnitQuaternion;
    use rand::SeedableRng;
    let name = "s5:intersect45+zero-width2";
    let family = combinations().arms;
    let robot = &family.iter().find(|m| m.name == name).expect(name).robot;
    let (r, z, beta) = (1.2796941063582088, -0.9016920197827833, 0.5537643471902284);
    let arm = Arm::new(robot.kinematics());
    let ik = Ik {
        arm: &arm,
        target: super::cases::rotated_target(r, z, 0.0),
    };
    let mut params = vec![Param::Free; robot.dof()];
    params[0] = Param::Fixed(274f64.to_radians());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3536);
    assert!(ik.find(&params, None, 1000, &mut rng).is_none());
    let solver = TaskPointSolver::new(robot).expect("handled");
    let (_, b) = solver.classify(r, z, 0.0, &UnitQuaternion::identity(), &[vec![0]]);
    assert!(!b[0].contains(beta), "B = {:?} holds {beta}", b[0].arcs());
}

/// The fuzzer's arm where the estimator put points in `W_F` that the oracle
/// refutes (4 pairs, the run of 2026-12-24; one point, see
/// [`fuzz64_c1_ends_where_the_pre_image_leaves_the_limits`]).
#[test]
fn fuzzed_arm_64_has_no_false_positive() {
    let members: Vec<Member> = fuzzed_arms(FUZZ_ARMS, FUZZ_SEED)
        .arms
        .into_iter()
        .filter(|m| m.name.starts_with("fuzz64:"))
        .collect();
    assert_eq!(members.len(), 1);
    let r = run_family(&members, FULL_POINTS, 35_500, MIN_AGREEMENT);
    assert_family(&r, true);
}

/// fuzz12 of the fuzzer (DOR 2): at these points `(r, z, beta)` the
/// configurations with every joint inside its limits form a patch about 1.5
/// degrees deep next to a fold of the pre-image surface over the swept
/// coordinates, which no climb along them reached, so `T` was empty and the
/// points out of `W_F` for every failure set (20 oracle-only pairs on the
/// arm, 91.67%); steps in joint space find it (`spatial/patch.rs`). The
/// oracle's thorough pass puts the first two in `W_F` for all joints and
/// the third for joint 2; scipy's bounded least squares reaches the first
/// within the limits from 417 of 2,000 starts, the third from 309.
#[test]
fn c1_patch_next_to_a_fold_is_found() {
    use crate::oracle::membership::brute_per_joint;
    use crate::oracle::spatial::{Arm, Ik};
    use ftw_workspace::TaskPointSolver;
    use nalgebra::UnitQuaternion;
    use rand::SeedableRng;
    let robot = fuzzed_arms(FUZZ_ARMS, FUZZ_SEED)
        .arms
        .into_iter()
        .find(|m| m.name.starts_with("fuzz12:"))
        .expect("fuzz12")
        .robot;
    let all: Vec<usize> = (0..robot.dof()).collect();
    let solver = TaskPointSolver::new(&robot).expect("handled");
    let arm = Arm::new(robot.kinematics());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3538);
    // The third point's patch lies 0.154 rad below the limits at the
    // nearest vertex, beyond the coordinate climb's 0.1.
    for (r, z, beta, set) in [
        (
            0.5349257617910671,
            -0.8313491397787885,
            3.8196372877761458,
            all.clone(),
        ),
        (
            0.6845024595273729,
            -0.4359093415908717,
            3.797856225428608,
            all.clone(),
        ),
        (
            0.6463229963784929,
            -0.5865721985851351,
            -0.791506715436299,
            vec![1],
        ),
    ] {
        let (_, b) = solver.classify(
            r,
            z,
            0.0,
            &UnitQuaternion::identity(),
            std::slice::from_ref(&set),
        );
        assert!(
            b[0].contains(beta),
            "({r}, {z}) at {beta} not in W_F for {set:?}: {:?}",
            b[0].arcs()
        );
        let ik = Ik {
            arm: &arm,
            target: super::cases::rotated_target(r, z, beta),
        };
        let v = brute_per_joint(&robot, &ik, true, &mut rng);
        assert!(
            v.c1_theta.is_some(),
            "({r}, {z}): the oracle finds no C1 configuration"
        );
        assert!(
            set.iter().all(|&i| v.c2_failure[i].is_none()),
            "({r}, {z}): {:?}",
            v.c2_failure
        );
    }
}

/// fuzz54 of the fuzzer (DOR 2): at `(r, z) = (0.8299, -0.0544)` the graph's
/// `P_5` (a union over slices 12 degrees apart in the outer joint 2) had a
/// gap of 0.29 rad inside `A_5`, wider than the 0.2 below which its edges
/// were climbed, so C2 of joint 5 failed there; the oracle finds a
/// configuration at every sampled locked value of joint 5. Gaps below 0.4
/// rad are now climbed for `DOR >= 2`, which closes it.
#[test]
fn projection_gap_between_outer_slices_is_climbed() {
    use crate::oracle::membership::brute_per_joint;
    use crate::oracle::spatial::{Arm, Ik};
    use ftw_workspace::TaskPointSolver;
    use nalgebra::UnitQuaternion;
    use rand::SeedableRng;
    let robot = fuzzed_arms(FUZZ_ARMS, FUZZ_SEED)
        .arms
        .into_iter()
        .find(|m| m.name.starts_with("fuzz54:"))
        .expect("fuzz54")
        .robot;
    let (r, z, beta) = (
        0.8299094357825443,
        -0.054365632726647795,
        0.1632284292650831,
    );
    let solver = TaskPointSolver::new(&robot).expect("handled");
    let (_, b) = solver.classify(r, z, 0.0, &UnitQuaternion::identity(), &[vec![4]]);
    assert!(
        b[0].contains(beta),
        "({r}, {z}) at {beta} not in W_F for joint 5: {:?}",
        b[0].arcs()
    );
    let arm = Arm::new(robot.kinematics());
    let ik = Ik {
        arm: &arm,
        target: super::cases::rotated_target(r, z, beta),
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3539);
    let v = brute_per_joint(&robot, &ik, true, &mut rng);
    assert!(v.c1_theta.is_some(), "the oracle finds no C1 configuration");
    assert_eq!(v.c2_failure[4], None, "the oracle's C2 of joint 5");
}

/// The KUKA LBR iiwa 7 R800 (`examples/arms/`): spherical shoulder (joints
/// 1-3) and wrist (5-7).
const IIWA7: [(f64, f64, f64, f64, f64); 7] = [
    (-90.0, 0.0, 0.34, -170.0, 170.0),
    (90.0, 0.0, 0.0, -120.0, 120.0),
    (90.0, 0.0, 0.4, -170.0, 170.0),
    (-90.0, 0.0, 0.0, -120.0, 120.0),
    (-90.0, 0.0, 0.4, -170.0, 170.0),
    (90.0, 0.0, 0.0, -120.0, 120.0),
    (0.0, 0.0, 0.126, -175.0, 175.0),
];

/// 7-joint 6D arms with a coaxial pair (exact, and 0.01 and 1 degree from it)
/// at every position, on arm7 (a spherical wrist) and on the iiwa (a
/// spherical shoulder and wrist): reduced to 6R arms without redundancy
/// whose solutions come in closed form, or (near-coaxial) on the routes of
/// `pose`.
fn pose_combinations() -> Split {
    let mut out = Vec::new();
    for (prefix, base) in [("arm7", &ARM7), ("iiwa7", &IIWA7)] {
        for k in 0..6 {
            for tilt in [0.0, 0.01, 1.0] {
                let mut rows: Rows = base.to_vec();
                rows[k].0 = tilt;
                rows[k].1 = 0.0;
                let name = if tilt == 0.0 {
                    format!("{prefix}:coax{}{}", k + 1, k + 2)
                } else {
                    format!("{prefix}:near-coax{}{}-{tilt}deg", k + 1, k + 2)
                };
                out.push(Member {
                    name,
                    robot: crate::robots::pose_arm(&rows.try_into().expect("7 rows")),
                });
            }
        }
    }
    split(out)
}

/// Points per 6D arm in the full comparison (the 6D oracle sweeps seven
/// locked joints at every point).
const POSE_POINTS: usize = 24;

#[test]
fn combined_pose_geometry_matches_brute_force() {
    let members: Vec<Member> = pose_combinations()
        .arms
        .into_iter()
        .filter(|m| m.name == "arm7:coax12" || m.name == "iiwa7:coax67")
        .collect();
    let r = run_family(&members, 3, 36_000, 0.0);
    assert_family(&r, false);
}

#[test]
#[ignore = "the 6D arms with a coaxial pair of docs/validation.md (release build)"]
fn combined_pose_geometry_full() {
    let family = pose_combinations();
    let thin: Vec<&str> = family.thin.iter().map(|m| m.name.as_str()).collect();
    println!(
        "{} arms, {} nearly thin, thin arms left out: {thin:?}",
        family.arms.len(),
        family.nearly_thin.len()
    );
    let r = run_family(&selected(family.arms), POSE_POINTS, 36_000, MIN_AGREEMENT);
    assert_family(&r, true);
    run_nearly_thin(&selected(family.nearly_thin), POSE_POINTS, 36_000);
}

// Regression cases of issue 35: the reproducers, each with the oracle's figures.

/// The reproducer: joints 1-2 coaxial (row 1 all zero) and axes 3, 4,
/// 5 through one point (`l_3 = l_4 = d_4 = 0`), with joint 1 tilted by
/// `alpha_1` degrees, `l_1` and `l_3` metres.
fn coax12_sph345(alpha_1: f64, l_1: f64, l_3: f64) -> Robot {
    spatial(&[
        (alpha_1, l_1, 0.0, -60.0, 60.0),
        (45.0, 0.5, 0.8, 0.0, 270.0),
        (90.0, l_3, -0.8, -90.0, 200.0),
        (60.0, 0.0, 0.0, 120.0, 280.0),
        (-70.0, 0.9, -0.4, -10.0, 170.0),
    ])
}

/// `robot` with only `joints` (1-based) failure prone.
fn prone(robot: &Robot, joints: &[usize]) -> Robot {
    Robot::new(
        robot.kinematics().clone(),
        robot.task(),
        robot.limits().to_vec(),
        joints.iter().map(|j| j - 1).collect(),
    )
    .expect("valid robot")
}

fn s_f(robot: &Robot, grid: f64) -> ftw_workspace::WorkspaceEstimate {
    let settings = ftw_workspace::EstimatorSettings {
        grid,
        ..ftw_workspace::EstimatorSettings::for_task(robot.task())
    };
    ftw_workspace::estimate(robot, &settings).expect("estimate")
}

/// `S_F` was 0 for joint 3 or 5 alone (and all joints), at the exact
/// geometry and at 0.01 and 0.1 degrees of tilt. Now the exact arm is
/// reduced (joints 1-2 act as one) and the near-coaxial ones link their
/// rows across the outer samples; each agrees with the oracle (at least 99%
/// of its pairs on 30 points, none in `W_F` for the estimator alone), and
/// `S_F` moves by less than 1% from the exact value up to 0.1 degrees.
#[test]
fn coax12_sph345_keeps_joints_3_and_5_failure_tolerant() {
    let exact = coax12_sph345(0.0, 0.0, 0.0);
    let base3 = s_f(&prone(&exact, &[3]), 0.08).s_f;
    let base5 = s_f(&prone(&exact, &[5]), 0.08).s_f;
    assert!(base3 > 0.0 && base5 > 0.0, "{base3} {base5}");
    for tilt in [0.0, 0.01, 0.1, 1.0] {
        let robot = coax12_sph345(tilt, 0.0, 0.0);
        let member = Member {
            name: format!("coax12-sph345-{tilt}deg"),
            robot: robot.clone(),
        };
        let r = run_family(&[member], 30, 35_035, 0.99);
        assert_family(&r, true);
        if tilt <= 0.1 {
            let (f3, f5) = (
                s_f(&prone(&robot, &[3]), 0.08).s_f,
                s_f(&prone(&robot, &[5]), 0.08).s_f,
            );
            assert!(
                (f3 - base3).abs() <= 0.01 * base3,
                "{tilt}: S_F[3] {f3} against {base3}"
            );
            assert!(
                (f5 - base5).abs() <= 0.01 * base5,
                "{tilt}: S_F[5] {f5} against {base5}"
            );
        }
    }
}

/// The continuity table of docs/validation.md section 7: `S_F` for joints 3
/// and 5 alone and `S_0max` as joint 1 tilts (0 to 10 degrees) and as `l_1`
/// or `l_3` grows from 0 to 0.1 m, each step checked against the oracle.
#[test]
#[ignore = "the continuity table of docs/validation.md (release build, several minutes)"]
fn coax12_sph345_continuity_table() {
    println!("| geometry | S_F joint 3 (m^3) | S_F joint 5 (m^3) | S_0max (m^3) | oracle agreement | estimator-only |");
    println!("| --- | --- | --- | --- | --- | --- |");
    let steps: Vec<(String, Robot)> = [0.0, 0.01, 0.1, 1.0, 5.0, 10.0]
        .iter()
        .map(|&a| (format!("alpha_1 = {a} deg"), coax12_sph345(a, 0.0, 0.0)))
        .chain(
            [1e-4, 1e-3, 0.01, 0.05, 0.1]
                .iter()
                .map(|&l| (format!("l_1 = {l} m"), coax12_sph345(0.0, l, 0.0))),
        )
        .chain(
            [1e-4, 1e-3, 0.01, 0.05, 0.1]
                .iter()
                .map(|&l| (format!("l_3 = {l} m"), coax12_sph345(0.0, 0.0, l))),
        )
        .collect();
    let mut estimator_only = 0;
    for (name, robot) in steps {
        let e3 = s_f(&prone(&robot, &[3]), 0.04);
        let e5 = s_f(&prone(&robot, &[5]), 0.04);
        let r = run_family(
            &[Member {
                name: name.clone(),
                robot,
            }],
            60,
            35_100,
            0.0,
        );
        estimator_only += r.total.estimator_only;
        println!(
            "| {name} | {:.4} | {:.4} | {:.4} | {:.2}% | {} |",
            e3.s_f,
            e5.s_f,
            e3.s_0max,
            100.0 * r.total.rate(),
            r.total.estimator_only
        );
    }
    assert_eq!(estimator_only, 0);
}

/// The oracle's `S_0max` on the estimator's grid: the cells whose sample
/// point (the centre) many-start IK reaches, each with its ring `2 pi r g^2`.
fn oracle_s_0max(robot: &Robot, grid: f64) -> f64 {
    use crate::oracle::ik::ManyStartIk;
    use crate::oracle::param::Param;
    use crate::oracle::spatial::{Arm, Ik};
    use rand::SeedableRng;
    let arm = Arm::new(robot.kinematics());
    let reach = robot.reach();
    let g = grid * reach;
    let n_r = (1.0 / grid - 1e-9).ceil() as usize;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1250);
    let free = vec![Param::Free; robot.dof()];
    let mut s = 0.0;
    for i in 0..n_r {
        let r = (i as f64 + 0.5) * g;
        for j in 0..2 * n_r {
            let z = -reach + (j as f64 + 0.5) * g;
            if r * r + z * z > reach * reach {
                continue;
            }
            let ik = Ik {
                arm: &arm,
                target: nalgebra::Vector3::new(r, 0.0, z),
            };
            if ik.find(&free, None, 60, &mut rng).is_some() {
                s += std::f64::consts::TAU * r * g * g;
            }
        }
    }
    s
}

/// Two coaxial pairs gave `S_0max = 0` silently (joints 1-2 and 3-4: the
/// oracle's 11.49 on the same grid; 1-2 and 4-5: 13.70), and the pairs 0.1
/// degree from coaxial 1.59 against 11.61: the 3R sub-problem chosen still
/// held a coaxial pair. Now the exact arms act as 3R arms without
/// redundancy and the near one sweeps a member of each pair; each `S_0max`
/// is within 1% of the oracle's.
#[test]
fn two_coaxial_pairs_reach_what_the_oracle_reaches() {
    let pair_12_34 = |tilt: f64| {
        spatial(&[
            (tilt, 0.0, 0.0, -146.0, 146.0),
            (-53.0, 0.48, 0.0, -234.0, 10.0),
            (tilt, 0.0, 0.0, -115.0, 132.0),
            (68.0, 0.55, 0.5, -101.0, 118.0),
            (45.0, 0.4, 0.5, -120.0, 120.0),
        ])
    };
    let pair_12_45 = spatial(&[
        (0.0, 0.0, 0.0, -146.0, 146.0),
        (-53.0, 0.48, 0.0, -234.0, 10.0),
        (-89.0, 0.76, 0.05, -115.0, 132.0),
        (0.0, 0.0, 0.0, -101.0, 118.0),
        (45.0, 0.4, 0.5, -120.0, 120.0),
    ]);
    for (name, robot) in [
        ("1-2 and 3-4", pair_12_34(0.0)),
        ("1-2 and 3-4 at 0.1 deg", pair_12_34(0.1)),
        ("1-2 and 4-5", pair_12_45),
    ] {
        let estimate = s_f(&robot, 0.04).s_0max;
        let oracle = oracle_s_0max(&robot, 0.04);
        println!("{name}: S_0max {estimate:.4}, oracle {oracle:.4}");
        assert!(
            (estimate - oracle).abs() <= 0.01 * oracle,
            "{name}: S_0max {estimate} against the oracle's {oracle}"
        );
    }
}

/// Where joints 2 and 3 are coaxial, locking either must give the same
/// `S_F` (it was 47.65 against 49.52 where the partner was the sampled
/// swept joint, a comb in the other's projection; 46.17 against 46.62 and,
/// with a zero-width limit on one member, 44.73 against 45.22 on the arms
/// the issue tried): now both leave the failure-prone set of the merged arm,
/// the same to the bit.
#[test]
fn locking_either_member_of_a_coaxial_pair_gives_the_same_s_f() {
    let coax23 = |held: bool| {
        let mut rows: Rows = S5.to_vec();
        (rows[1].0, rows[1].1) = (0.0, 0.0);
        if held {
            (rows[1].3, rows[1].4) = (-40.0, -40.0);
        }
        spatial(&rows)
    };
    for held in [false, true] {
        let robot = coax23(held);
        let (a, b) = (
            s_f(&prone(&robot, &[2]), 0.08),
            s_f(&prone(&robot, &[3]), 0.08),
        );
        assert_eq!(
            a.s_f.to_bits(),
            b.s_f.to_bits(),
            "held {held}: {} against {}",
            a.s_f,
            b.s_f
        );
        assert!(a.s_f > 0.0);
    }
}

/// S5 written with a negative `l_5` (49.170 m^3 for joint 5 alone) and as the
/// positive length with a 180-degree offset (49.177): the same arm. The
/// negative length is turned into the offset form (`reduction.rs`: the limit
/// `A_5 + pi`), so an offset form whose limit is that arc is the same
/// estimator input and gives the same sizes to the bit. The offset form
/// written in degrees, `[60, 300]`, differs from it in the last bit of the
/// limit's start and width (`deg(-120) + pi` against `deg(60)`), and DOR-2
/// sizes move with the last bit of a limit (docs/validation.md section 7,
/// known limits): until the C1 patch descent of 2026-12-25 the two gave the
/// same bits, since then 49.03450 against 49.03284 (3.4e-5 relative), so that
/// pair is held to 1e-4. And S5 with a sixth row that moves nothing was 0.65%
/// below S5 and 30 times slower: now it is S5, to the bit.
#[test]
fn equivalent_tables_give_the_same_sizes() {
    let mut negative: Rows = S5.to_vec();
    negative[4].1 = -0.4;
    let negative = prone(&spatial(&negative), &[5]);
    let mut offset: Rows = S5.to_vec();
    (offset[4].3, offset[4].4) = (60.0, 300.0);
    let offset = prone(&spatial(&offset), &[5]);
    // The offset form with the limit the conversion gives.
    let mut limits = offset.limits().to_vec();
    let a5 = negative.limits()[4];
    limits[4] = ftw_workspace::Arc::from_start_width(a5.start() + std::f64::consts::PI, a5.width());
    let converted = Robot::new(
        offset.kinematics().clone(),
        offset.task(),
        limits,
        offset.failure_prone().to_vec(),
    )
    .expect("valid robot");
    let (a, b, c) = (
        s_f(&negative, 0.04),
        s_f(&converted, 0.04),
        s_f(&offset, 0.04),
    );
    assert_eq!(
        (a.s_f.to_bits(), a.s_0max.to_bits()),
        (b.s_f.to_bits(), b.s_0max.to_bits()),
        "{a:?} {b:?}"
    );
    assert_eq!(a.s_0max.to_bits(), c.s_0max.to_bits());
    assert!(
        (a.s_f - c.s_f).abs() <= 1e-4 * a.s_f,
        "{} against {}",
        a.s_f,
        c.s_f
    );
    let mut six: Rows = S5.to_vec();
    six.push((30.0, 0.0, 0.0, -90.0, 90.0));
    let (s5, s6) = (s_f(&spatial(&S5), 0.08), s_f(&spatial(&six), 0.08));
    assert_eq!(
        (s5.s_f.to_bits(), s5.s_0max.to_bits()),
        (s6.s_f.to_bits(), s6.s_0max.to_bits())
    );
}

/// The one non-conservative point the issue found: a modified-DH 5R table
/// (here its standard rows, as the spec converts them), joint 4 failure
/// prone, at `x = (-0.17405, 0.31375, 0.07406)` (the estimator's frame):
/// with joint 4 locked in 74.1-76.2 degrees the point is not reached (the
/// oracle's best miss with 300 starts is 0.3 mm), yet `P_4` was the whole
/// circle. The table's last joint moves nothing (a modified table's last
/// `Rz(theta_5)` turns the end frame about its own origin): the arm acts as
/// the 4R arm of its first four joints, whose graph has the gap.
#[test]
fn modified_table_point_is_not_failure_tolerant_for_joint_4() {
    use crate::oracle::ik::ManyStartIk;
    use crate::oracle::param::Param;
    use crate::oracle::spatial::{Arm, Ik};
    use ftw_workspace::TaskPointSolver;
    use nalgebra::{UnitQuaternion, Vector3};
    use rand::SeedableRng;
    let robot = spatial(&[
        (-60.0, 0.4, 0.1, 230.0 - 360.0, 530.0 - 360.0),
        (80.0, 0.6, 0.0, -120.0, 100.0),
        (-70.0, -0.5, 0.1, 195.0 - 360.0, 465.0 - 360.0),
        (50.0, 0.35, 0.3, -110.0, 120.0),
        (0.0, 0.0, 0.2, -120.0, 120.0),
    ]);
    let x = Vector3::<f64>::new(-0.17405, 0.31375, 0.07406);
    let (r, z, beta) = (x.x.hypot(x.y), x.z, x.y.atan2(x.x));
    let solver = TaskPointSolver::new(&robot).expect("solver");
    let (reachable, b) = solver.classify(r, z, 0.0, &UnitQuaternion::identity(), &[vec![3]]);
    assert!(reachable);
    assert!(
        !b[0].contains(beta),
        "B = {:?} holds the point's rotation {beta}",
        b[0].arcs()
    );
    // The oracle's certificate of the gap: no configuration with joint 4 at 75 degrees.
    let arm = Arm::new(robot.kinematics());
    let ik = Ik {
        arm: &arm,
        target: x,
    };
    let mut params = vec![Param::Free; 5];
    params[3] = Param::Fixed(75f64.to_radians());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(75);
    assert!(ik.find(&params, None, 300, &mut rng).is_none());
}

/// A KUKA iiwa with joints 6-7 made coaxial was refused as degenerate (the
/// general 6R elimination fails on its spherical shoulder): it acts as a 6R
/// arm without redundancy, solved in closed form, and agrees with the 6D
/// oracle.
#[test]
fn iiwa_with_joints_6_7_coaxial_is_evaluated() {
    let mut rows: Rows = IIWA7.to_vec();
    rows[5].0 = 0.0;
    let robot = crate::robots::pose_arm(&rows.try_into().expect("7 rows"));
    let settings = ftw_workspace::EstimatorSettings {
        grid: 0.2,
        orientations: 8,
        ..ftw_workspace::EstimatorSettings::for_task(robot.task())
    };
    let e = ftw_workspace::estimate(&robot, &settings).expect("evaluated");
    assert!(e.s_0max > 0.0);
    let r = run_family(
        &[Member {
            name: "iiwa7:coax67".into(),
            robot,
        }],
        6,
        36_067,
        0.99,
    );
    assert_family(&r, true);
}

/// An arm the reduction leaves with fewer joints than the task has
/// dimensions, or whose joints span fewer task directions everywhere, has
/// `S_0max = S_F = 0`: every thin arm of the family, and the iiwa whose
/// elbow is made coaxial with a roll joint.
#[test]
fn thin_arms_reach_nothing_of_volume() {
    let (thin, thin6) = (combinations().thin, pose_combinations().thin);
    assert!(!thin.is_empty() && !thin6.is_empty());
    for m in thin.iter().chain(&thin6) {
        let settings = ftw_workspace::EstimatorSettings {
            grid: 0.25,
            orientations: 4,
            ..ftw_workspace::EstimatorSettings::for_task(m.robot.task())
        };
        let e = ftw_workspace::estimate(&m.robot, &settings).expect("estimate");
        if ftw_workspace::thin(&m.robot).is_some() {
            assert_eq!((e.s_0max, e.s_f), (0.0, 0.0), "{}", m.name);
        } else {
            // Held joints: nothing of volume within the limits.
            assert!(held_thin(&m.robot), "{}", m.name);
            assert_eq!(e.s_f, 0.0, "{}", m.name);
        }
    }
}

/// fuzz64's point where a piece of the pre-image crosses the limit of joint 2
/// at the end of the base angles `T` of C1 (theta_1 and theta_2 both at a
/// limit): the chord's linear estimate of the crossing put the end of C1's
/// arc of azimuths 7e-4 rad beyond the true one, and the point at azimuth
/// -0.67931, which no configuration within the limits reaches (the
/// oracle's best miss 0.17 mm; scipy's least squares from 3000 starts, the
/// same), in `W_F` for joints 2 to 5. The crossing is now located on the
/// curve: the arc ends within 1e-5 rad of the oracle's end, on the inside.
#[test]
fn fuzz64_c1_ends_where_the_pre_image_leaves_the_limits() {
    use crate::oracle::ik::ManyStartIk;
    use crate::oracle::param::Param;
    use crate::oracle::spatial::{Arm, Ik};
    use ftw_workspace::TaskPointSolver;
    use nalgebra::UnitQuaternion;
    use rand::SeedableRng;
    let rows = [
        (92.31, 0.13, 0.42, -32.85, 227.34),
        (-74.27, 0.13, 0.26, -121.93, -40.79),
        (-74.27, 0.51, 0.47, -82.84, 186.97),
        (68.81, 0.0, 0.47, -42.46, 110.26),
        (-48.84, 0.0, 0.49, -86.88, 168.0),
    ];
    let robot = spatial(&rows);
    let solver = TaskPointSolver::new(&robot).unwrap();
    let (r, z, beta) = (1.1860401611772706, 0.08451609200844235, -0.6793110797420892);
    let (_, c1) = solver.classify(r, z, 0.0, &UnitQuaternion::identity(), &[vec![]]);
    assert!(!c1[0].contains(beta), "C1 holds at beta = {beta}: {c1:?}");
    let arc = c1[0]
        .arcs()
        .iter()
        .copied()
        .find(|a| a.contains(beta + 0.01))
        .expect("C1 holds just beyond");
    let arm = Arm::new(robot.kinematics());
    let params: Vec<Param> = robot.limits().iter().map(|&a| Param::inside(a)).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(35);
    let reached = |b: f64, rng: &mut rand_chacha::ChaCha8Rng| {
        let ik = Ik {
            arm: &arm,
            target: super::cases::rotated_target(r, z, b),
        };
        ik.find(&params, None, 300, rng).is_some()
    };
    assert!(
        reached(arc.start() + 1e-5, &mut rng),
        "the oracle reaches nothing 1e-5 inside the arc's end {}",
        arc.start()
    );
    assert!(!reached(arc.start() - 1e-4, &mut rng));
}

/// Points of T1 arms with a near-coaxial pair and a held joint (zero-width
/// limit) where the estimator had C1 false, since the held joint was solved
/// (its margin 0 at isolated points of the curve only) or swept on rows
/// that the near-coaxial pair posed badly: `(arm, r, z, beta, joint)`, each
/// in `W_F` for `joint` alone by the oracle's thorough pass (run of
/// 2026-12-25, docs/validation.md).
const HELD_SOLVED_C1: [(&str, f64, f64, f64, usize); 5] = [
    (
        "t1:near-coax12-1deg+zero-width3",
        1.210636907711391,
        -1.7367493421730458,
        -2.221863833154767,
        1,
    ),
    (
        "t1:near-coax12-1deg+zero-width3",
        1.8972029357720919,
        -0.5834830902289432,
        1.4058067696672165,
        2,
    ),
    (
        "t1:near-coax12-0.1deg+zero-width3",
        1.0383746806535417,
        -1.709763263618298,
        -2.8505250543366314,
        3,
    ),
    (
        "t1:near-coax12-0.1deg+zero-width3",
        2.2201023007545975,
        -0.896230634765488,
        1.734329217129123,
        1,
    ),
    (
        "t1:near-coax23-0.1deg+zero-width4",
        2.0268866868883535,
        0.9585820726755212,
        -1.45253982569957,
        2,
    ),
];

/// [`HELD_SOLVED_C1`]: the estimator puts each point in `W_F` for its joint
/// alone, and the oracle agrees (C1's certificate within the limits, C2 for
/// the joint at every sampled locked value).
#[test]
fn held_joint_next_to_a_near_coaxial_pair_keeps_c1() {
    use crate::oracle::membership::brute_per_joint;
    use crate::oracle::spatial::{Arm, Ik};
    use ftw_workspace::TaskPointSolver;
    use nalgebra::UnitQuaternion;
    use rand::SeedableRng;
    let family = combinations().arms;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3536);
    for &(name, r, z, beta, joint) in &HELD_SOLVED_C1 {
        let robot = &family
            .iter()
            .find(|m| m.name == name)
            .unwrap_or_else(|| panic!("{name} in the family"))
            .robot;
        let solver = TaskPointSolver::new(robot).expect("handled");
        let (_, b) = solver.classify(r, z, 0.0, &UnitQuaternion::identity(), &[vec![joint - 1]]);
        assert!(
            b[0].contains(beta),
            "{name}: ({r}, {z}) at azimuth {beta} not in W_F for joint {joint}: {:?}",
            b[0].arcs()
        );
        let arm = Arm::new(robot.kinematics());
        let ik = Ik {
            arm: &arm,
            target: super::cases::rotated_target(r, z, beta),
        };
        let v = brute_per_joint(robot, &ik, true, &mut rng);
        assert!(
            v.c1_theta.is_some(),
            "{name}: the oracle finds no C1 configuration"
        );
        assert_eq!(
            v.c2_failure[joint - 1],
            None,
            "{name}: the oracle's C2 of joint {joint}"
        );
    }
}

/// The oracle's C1 search with the limits as boxes ([`Param::boxed`]) finds
/// configurations that its sine parametrisation missed from 400 starts:
/// points of T1 arms with a near-coaxial pair and a held joint that the
/// estimator put in `W_F` (33 such pairs before, docs/validation.md), each
/// reached within the limits by scipy's bounded least squares with a miss
/// below 3e-15 m. Every configuration found is checked here by forward
/// kinematics.
#[test]
fn boxed_c1_search_finds_what_the_sine_parametrisation_missed() {
    use crate::oracle::ik::{ManyStartIk, REACH_TOL};
    use crate::oracle::param::Param;
    use crate::oracle::spatial::{Arm, Ik};
    use rand::SeedableRng;
    let points: [(&str, f64, f64, f64); 4] = [
        (
            "t1:near-coax23-0.01deg+zero-width4",
            0.980849562749159,
            -1.5962853889758306,
            -1.128166818712588,
        ),
        (
            "t1:near-coax34-0.01deg+zero-width1",
            1.5224012395902655,
            -0.2595015815613363,
            -0.9441991087688829,
        ),
        (
            "t1:near-coax34-0.01deg+zero-width2",
            1.3114265930400377,
            -1.7468124687171935,
            2.3340223142601517,
        ),
        (
            "t1:near-coax12-0.01deg+zero-width4",
            1.9949491273720588,
            0.8767510002727211,
            1.008130100972148,
        ),
    ];
    let family = combinations().arms;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3537);
    for (name, r, z, beta) in points {
        let robot = &family.iter().find(|m| m.name == name).expect(name).robot;
        let arm = Arm::new(robot.kinematics());
        let target = super::cases::rotated_target(r, z, beta);
        let ik = Ik { arm: &arm, target };
        let boxed: Vec<Param> = robot.limits().iter().map(|&a| Param::boxed(a)).collect();
        let theta = ik
            .find(&boxed, None, 400, &mut rng)
            .unwrap_or_else(|| panic!("{name}: no configuration within the limits"));
        let n = robot.dof();
        for (k, a) in robot.limits().iter().enumerate() {
            assert!(
                a.margin(theta[k]) >= -1e-12,
                "{name}: joint {} at {}",
                k + 1,
                theta[k]
            );
        }
        let miss = (arm.position(&theta[..n]) - target).norm();
        assert!(miss < REACH_TOL, "{name}: miss {miss}");
    }
}
