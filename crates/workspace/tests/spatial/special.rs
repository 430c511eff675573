//! Membership in `W_F` of arms with special geometry against the brute-force
//! oracle: coaxial consecutive joints at every position (with and without an
//! offset along the shared axis), near-coaxial pairs, parallel and
//! intersecting axes, three axes through a point, zero-length rows, limits
//! across 180 degrees, zero-width and full limits. Every point is judged for
//! every failure-prone set the issue names: all joints, and each joint alone.
//!
//! Points are reachable by construction (`f(theta)` with `theta` in the limit
//! box, over the whole torus, or near a boundary cell of the estimator's own
//! map), at a random azimuth. The oracle ([`brute_per_joint`]) is numerical IK
//! on the forward kinematics alone; where its quick pass disagrees with the
//! estimator on any failure set, a thorough pass decides.
//!
//! `cargo test` runs [`SMOKE_POINTS`] points per arm; the full comparison
//! (200 points per arm, the table of `docs/validation.md`) is
//! `cargo test --release -p ftw-workspace --test workspace special_geometry_full -- --ignored --nocapture`.

use super::cases::rotated_target;
use super::family::{run_family, Member};
use crate::oracle::spatial::{Arm, Ik};
use crate::robots::{spatial, S5_ROWS as S5, T1_ROWS as T1};
use ftw_workspace::spatial::SpatialSolver;
use ftw_workspace::{beta_set, EstimatorSettings, Robot};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Points per arm in `cargo test`.
const SMOKE_POINTS: usize = 12;
/// Points per arm in the full comparison.
const FULL_POINTS: usize = 200;
/// The agreement every arm must reach in the full run, over all its (point,
/// failure set) pairs, and the family in every run.
const MIN_AGREEMENT: f64 = 0.99;

/// One member of the family: a name and its rows.
struct Special {
    name: String,
    rows: Vec<(f64, f64, f64, f64, f64)>,
}

/// `base` with row `k` (0-based) given `(alpha, l, d)`.
fn with_row(
    base: &[(f64, f64, f64, f64, f64)],
    k: usize,
    alpha: f64,
    l: f64,
    d: f64,
) -> Vec<(f64, f64, f64, f64, f64)> {
    let mut rows = base.to_vec();
    rows[k].0 = alpha;
    rows[k].1 = l;
    rows[k].2 = d;
    rows
}

/// `base` with joint `k`'s limits `[lo, hi]` degrees.
fn with_limits(
    base: &[(f64, f64, f64, f64, f64)],
    k: usize,
    lo: f64,
    hi: f64,
) -> Vec<(f64, f64, f64, f64, f64)> {
    let mut rows = base.to_vec();
    rows[k].3 = lo;
    rows[k].4 = hi;
    rows
}

/// The family of special arms (DOR 2 on S5 unless named `t1-`).
fn family() -> Vec<Special> {
    let s = |name: &str, rows: Vec<(f64, f64, f64, f64, f64)>| Special {
        name: name.to_string(),
        rows,
    };
    let mut f = vec![
        // Coaxial consecutive pairs (row k: alpha = 0, l = 0), d = 0 and d != 0.
        s("coax12", with_row(&S5, 0, 0.0, 0.0, 0.0)),
        s("coax12-d", with_row(&S5, 0, 0.0, 0.0, 0.3)),
        s("coax23", with_row(&S5, 1, 0.0, 0.0, 0.0)),
        s("coax23-d", with_row(&S5, 1, 0.0, 0.0, 0.2)),
        s("coax34", with_row(&S5, 2, 0.0, 0.0, 0.0)),
        s("coax34-d", with_row(&S5, 2, 0.0, 0.0, 0.3)),
        s("coax45", with_row(&S5, 3, 0.0, 0.0, 0.0)),
        s("coax45-d", with_row(&S5, 3, 0.0, 0.0, 0.5)),
    ];
    // Near-coaxial joints 1 and 2.
    for a in [0.1, 1.0, 5.0, 10.0] {
        f.push(s(
            &format!("near-coax12-{a}deg"),
            with_row(&S5, 0, a, 0.0, 0.0),
        ));
    }
    f.extend([
        // Parallel axes 3 and 4 (alpha_3 = 0, l_3 != 0).
        s("parallel34", with_row(&S5, 2, 0.0, 0.76, 0.05)),
        // Axes 2 and 3 meet (row 2 of zero length).
        s("zero-row2", with_row(&S5, 1, -53.0, 0.0, 0.0)),
        // Axes 4 and 5 meet (l_4 = 0, d_4 != 0).
        s("intersect45", with_row(&S5, 3, 68.0, 0.0, 0.5)),
        // Axes 2, 3 and 4 through one point (rows 2 and 3 of zero length).
        s(
            "point234",
            with_row(&with_row(&S5, 1, -53.0, 0.0, 0.0), 2, -89.0, 0.0, 0.0),
        ),
        // Limits across 180 degrees, a zero-width limit, full limits.
        s("limits-across-180", with_limits(&S5, 2, 100.0, 300.0)),
        s("zero-width4", with_limits(&S5, 3, 30.0, 30.0)),
        s("full-limits2", with_limits(&S5, 1, -180.0, 180.0)),
        // DOR 1: a coaxial pair and a zero-length row.
        s("t1-coax12", with_row(&T1, 0, 0.0, 0.0, 0.0)),
        s("t1-zero-row2", with_row(&T1, 1, -53.0, 0.0, 0.0)),
    ]);
    f
}

/// The family as [`Member`]s.
fn members() -> Vec<Member> {
    family()
        .into_iter()
        .map(|s| Member {
            robot: spatial(&s.rows),
            name: s.name,
        })
        .collect()
}

/// Runs the family on `points` points per arm; every arm must agree on at
/// least `per_arm` of its (point, failure set) pairs, the family on
/// [`MIN_AGREEMENT`] of all, and no pair may be in `W_F` for the estimator
/// alone.
fn run(points: usize, per_arm: f64) {
    let r = run_family(&members(), points, 14_000, per_arm);
    assert!(r.below.is_empty(), "below {per_arm}: {:?}", r.below);
    assert!(
        r.total.rate() >= MIN_AGREEMENT,
        "family agreement {:.4}",
        r.total.rate()
    );
    assert!(
        r.estimator_only.is_empty(),
        "estimator-only pairs: {:?}",
        r.estimator_only
    );
    assert!(r.refused.is_empty(), "refused: {:?}", r.refused);
}

#[test]
fn special_geometry_membership_matches_brute_force() {
    // 72 pairs per arm: one disagreement is already 98.6%; the DOR-2
    // inner approximation misses about 1 in 100 near boundaries.
    run(SMOKE_POINTS, 0.97);
}

#[test]
#[ignore = "the full comparison of docs/validation.md (release build, about 2 minutes)"]
fn special_geometry_full() {
    run(FULL_POINTS, MIN_AGREEMENT);
}

/// The reproducer of `examples/special/coax12-f5.toml` with `alpha_1`
/// degrees: joints 1 and 2 coaxial at 0, only joint 5 failure prone.
fn coax12_f5(alpha_1: f64) -> Robot {
    let mut rows = with_row(&S5, 0, alpha_1, 0.0, 0.0);
    rows[0].3 = -146.0;
    rows[0].4 = 146.0;
    let robot = spatial(&rows);
    Robot::new(
        robot.kinematics().clone(),
        robot.task(),
        robot.limits().to_vec(),
        vec![4],
    )
    .expect("valid robot")
}

/// `S_F` is continuous as a coaxial pair separates: no cliff between the
/// exact case and its neighbours (it was 0 up to 1 degree, then jumped).
/// The table at the default grid is `tests/special/continuity.sh`.
#[test]
fn coaxial_reproducer_is_continuous_in_alpha_1() {
    let settings = EstimatorSettings {
        grid: 0.08,
        ..EstimatorSettings::for_task(ftw_kinematics::TaskKind::SpatialPosition)
    };
    let alphas = [0.0, 0.01, 0.1, 1.0, 5.0, 10.0];
    let s_f: Vec<f64> = alphas
        .iter()
        .map(|&a| {
            ftw_workspace::estimate(&coax12_f5(a), &settings)
                .expect("estimate")
                .s_f
        })
        .collect();
    println!("alpha_1 {alphas:?}: S_F {s_f:?}");
    assert!(
        s_f[0] > 0.0,
        "the coaxial arm has a failure-tolerant workspace"
    );
    // Within 1% between 0, 0.01 and 0.1 degrees; steps of at most 15% of
    // S_F(0) per step of the sequence beyond.
    for k in 1..3 {
        assert!((s_f[k] - s_f[0]).abs() <= 0.01 * s_f[0], "{s_f:?}");
    }
    for k in 3..alphas.len() {
        assert!((s_f[k] - s_f[k - 1]).abs() <= 0.15 * s_f[0], "{s_f:?}");
    }
}

/// Issue 14, item 4 (the one overestimate found): S5 with row 2 of zero
/// length, at `(r, z) = (0.3, 0.8456)`. Brute force finds two gaps in joint
/// 4's projection, (42, 94) and (173.5, 240) degrees; the first lies inside
/// joint 4's limits [-101, 118], so C2 fails for joint 4 on the whole ring.
/// The estimator lost that gap for r above 0.26: a curve piece between two
/// vertices across the fast-turning region near the joint-1 axis, moving
/// joint 4 by 117 degrees, filled it. Such pieces are left out now.
#[test]
fn near_axis_gap_of_joint_4_is_kept() {
    let robot = spatial(&with_row(&S5, 1, -53.0, 0.0, 0.0));
    let solver = SpatialSolver::new(&robot).expect("well-posed");
    for r in [0.1, 0.2, 0.26, 0.3] {
        let pre = solver.at(r, 0.8456);
        let p4 = ftw_workspace::TaskPreimage::projection(&pre, 3);
        let gap = ftw_workspace::Arc::new(50f64.to_radians(), 85f64.to_radians());
        assert!(
            p4.intersection(&ftw_workspace::ArcSet::from_arc(gap)).is_empty(),
            "r = {r}: P_4 covers part of (50, 85) degrees, where brute force finds no configuration"
        );
        assert!(
            beta_set(&pre, robot.limits(), robot.failure_prone()).is_empty(),
            "r = {r}: the ring is not failure tolerant (joint 4)"
        );
    }
}

/// The last estimator-only disagreement of the special-geometry family
/// (t1-zero-row2, F = {3} and F = {4}): between two rows of the swept joint
/// 3 (0.9163 and 1.0472 rad) every root dies at a fold and is born again at
/// another, a gap (0.9418, 1.0086) of P_3. The roots move at most 0.16 rad
/// between the rows, under the 0.2 rad from which the middle row was asked,
/// so the match bridged the gap and C2 held where it fails. The middle row
/// is now asked from 0.1 rad.
#[test]
fn t1_zero_row2_gap_of_the_swept_joint_between_two_rows_is_kept() {
    use crate::oracle::ik::ManyStartIk;
    use crate::oracle::param::Param;
    use ftw_workspace::TaskPreimage;
    let robot = spatial(&with_row(&T1, 1, -53.0, 0.0, 0.0));
    let solver = SpatialSolver::new(&robot).expect("well posed");
    let (r, z, beta) = (1.5214793501225532, 1.1548998697448973, -1.3077586542959927);
    let pre = solver.at(r, z);
    let arm = Arm::new(robot.kinematics());
    let ik = Ik {
        arm: &arm,
        target: rotated_target(r, z, beta),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(511);
    let q = 0.975;
    let mut params = vec![Param::Free; 4];
    params[2] = Param::Fixed(q);
    assert!(ik.find(&params, None, 3000, &mut rng).is_none());
    let p = pre.projection(2);
    assert!(!p.contains(q), "P_3 = {:?} holds {q}", p.arcs());
    assert!(!beta_set(&pre, robot.limits(), &[2]).contains(beta));
}

/// near-coax12-1deg at `(r, z) = (1.0331, 0.1587)`: P_5 has a gap of about
/// 1.1 degrees, (300.27, 301.4), inside joint 5's limit (the oracle; scipy's
/// least squares, which shares no code with it, the same). Between the rows
/// 270 and 271.875 degrees of the swept joint 4 (an outer sample of joint
/// 2), two roots die at a fold and two are born at another; the roots move
/// about 0.07 rad, under the move from which the middle row was asked, and
/// the match bridged the gap. Two roots of one row that lie closer to each
/// other than twice the match's move now make the middle row be asked.
#[test]
fn near_coax12_gap_of_joint_5_inside_one_row_step_is_kept() {
    use crate::oracle::ik::ManyStartIk;
    use crate::oracle::param::Param;
    use ftw_workspace::TaskPreimage;
    let robot = spatial(&with_row(&S5, 0, 1.0, 0.0, 0.0));
    let solver = SpatialSolver::new(&robot).expect("well posed");
    let (r, z) = (1.033109348695875, 0.1586725140298612);
    let pre = solver.at(r, z);
    let arm = Arm::new(robot.kinematics());
    let ik = Ik {
        arm: &arm,
        target: rotated_target(r, z, 0.0),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(512);
    let q = 300.8f64.to_radians();
    let mut params = vec![Param::Free; 5];
    params[4] = Param::Fixed(q);
    assert!(ik.find(&params, None, 1000, &mut rng).is_none());
    let p = pre.projection(4);
    assert!(!p.contains(q), "P_5 = {:?} holds {q}", p.arcs());
    assert!(beta_set(&pre, robot.limits(), &[4]).is_empty());
}
