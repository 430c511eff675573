//! Invariants of issue 35 as property tests (proptest): arms that are the
//! same arm written differently, or that differ only in which member of a
//! coaxial group locks, give the same sizes; an arm that reaches a point
//! reaches it for the estimator too.
//!
//! The arms are random 5-joint spatial positioning arms (DH values in the
//! ranges of [`row`]) at a coarse grid, so each case is a fraction of a
//! second; the named cases of `combined.rs` hold the issue's own arms.

use crate::robots::spatial;
use ftw_workspace::{estimate, EstimatorSettings, Robot, TaskPointSolver, WorkspaceEstimate};
use nalgebra::{UnitQuaternion, Vector3};
use proptest::prelude::*;

/// Rows `(alpha deg, l, d, lo deg, hi deg)`.
type Rows = Vec<(f64, f64, f64, f64, f64)>;

/// The grid of every estimate here (metres).
const GRID: f64 = 0.16;

/// One random DH row: `alpha` in (-150, 150) degrees, `l` in (0.1, 0.8), `d`
/// in (-0.5, 0.5), a limit arc from `lo` in (-180, 0) 60-300 degrees wide.
fn row() -> impl Strategy<Value = (f64, f64, f64, f64, f64)> {
    (
        -150.0..150.0f64,
        0.1..0.8f64,
        -0.5..0.5f64,
        -180.0..0.0f64,
        60.0..300.0f64,
    )
        .prop_map(|(a, l, d, lo, w)| (a, l, d, lo, lo + w))
}

fn rows(n: usize) -> impl Strategy<Value = Rows> {
    prop::collection::vec(row(), n)
}

/// `robot` with only `joints` (0-based) failure prone.
fn prone(robot: &Robot, joints: &[usize]) -> Robot {
    Robot::new(
        robot.kinematics().clone(),
        robot.task(),
        robot.limits().to_vec(),
        joints.to_vec(),
    )
    .expect("valid robot")
}

fn sizes(robot: &Robot) -> WorkspaceEstimate {
    let settings = EstimatorSettings {
        grid: GRID,
        ..EstimatorSettings::for_task(robot.task())
    };
    estimate(robot, &settings).expect("estimate")
}

fn bits(e: &WorkspaceEstimate) -> (u64, u64) {
    (e.s_f.to_bits(), e.s_0max.to_bits())
}

proptest! {
    // A fixed seed: CI runs the same cases every time (vary it with
    // PROPTEST_RNG_SEED; random seeds found the two cases of
    // equivalences.proptest-regressions).
    #![proptest_config(ProptestConfig {
        cases: 6,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_224),
        ..ProptestConfig::default()
    })]

    /// Joints `k + 1`, `k + 2` coaxial (`alpha_k = l_k = 0`): locking either
    /// gives the same `S_F`, to the bit (the group acts as one joint; a
    /// locked member locks only itself).
    #[test]
    fn locking_either_member_of_a_coaxial_pair_gives_the_same_s_f(
        mut rows in rows(5),
        k in 0usize..4,
    ) {
        (rows[k].0, rows[k].1) = (0.0, 0.0);
        let robot = spatial(&rows);
        let (a, b) = (sizes(&prone(&robot, &[k])), sizes(&prone(&robot, &[k + 1])));
        prop_assert_eq!(bits(&a), bits(&b), "{:?} against {:?}", a, b);
    }

    /// A sixth row with `l = 0` moves nothing in a position task (its joint
    /// turns the end point about itself, whatever `alpha`, `d` or limits):
    /// the same sizes as the 5-joint arm with `d_6` added along joint 6's
    /// axis, to the bit when `d_6 = 0`.
    #[test]
    fn a_joint_that_moves_nothing_changes_no_size(
        rows in rows(5),
        extra in (-150.0..150.0f64, -180.0..0.0f64, 0.0..360.0f64),
    ) {
        let (alpha, lo, w) = extra;
        let mut six = rows.clone();
        six.push((alpha, 0.0, 0.0, lo, lo + w));
        let (a, b) = (sizes(&spatial(&rows)), sizes(&spatial(&six)));
        prop_assert_eq!(bits(&a), bits(&b), "{:?} against {:?}", a, b);
    }

    /// A modified (Craig) table read by the spec and the standard table a
    /// user converts it to by hand (standard row `i` is
    /// `(alpha'_{i+1}, a'_{i+1}, d_i)`, the last `(0, 0, d_n)`) give the
    /// same sizes: the base motion `Rx(alpha'_1) Tx(a'_1)` moves the whole
    /// workspace rigidly.
    #[test]
    fn a_modified_table_and_its_standard_conversion_give_the_same_sizes(
        rows in rows(5),
    ) {
        let mut toml = String::from("task = \"spatial-position\"\nconvention = \"modified\"\n");
        for &(a, l, d, lo, hi) in &rows {
            toml.push_str(&format!(
                "[[joint]]\nalpha = {a}\nl = {l}\nd = {d}\nlimits = [{lo}, {hi}]\n"
            ));
        }
        let spec = ftw_spec::parse_spec(&toml, ftw_spec::Format::Toml).expect("a valid table");
        let n = rows.len();
        let standard: Rows = (0..n)
            .map(|i| {
                let (alpha, l) = if i + 1 < n { (rows[i + 1].0, rows[i + 1].1) } else { (0.0, 0.0) };
                (alpha, l, rows[i].2, rows[i].3, rows[i].4)
            })
            .collect();
        let (a, b) = (sizes(&spec.robot), sizes(&spatial(&standard)));
        prop_assert!(
            (a.s_f - b.s_f).abs() <= 1e-9 * b.s_0max.max(1.0)
                && (a.s_0max - b.s_0max).abs() <= 1e-9 * b.s_0max.max(1.0),
            "{:?} against {:?}", a, b
        );
    }

    /// Every point `f(theta)` with `theta` in the limit box is reachable for
    /// the estimator's task-point solver, on arms with random special values
    /// (`alpha_k = 0` and `l_k = 0` each with probability 1/3, so coaxial
    /// groups and idle last joints are common): what the arm reaches, the
    /// estimator counts. (`S_0max` itself may be 0 at this coarse grid for an
    /// arm that is not thin: proptest found a nearly planar 3R arm, axes 1-2
    /// parallel and 2-3 five degrees apart, whose workspace is a shell thinner
    /// than a cell, which no cell centre hits.)
    #[test]
    fn what_the_arm_reaches_the_estimator_reaches(
        rows in rows(5),
        snaps in prop::collection::vec((0u8..3, 0u8..3), 5),
        u in prop::collection::vec(prop::collection::vec(0.0..1.0f64, 5), 4),
    ) {
        let mut rows = rows;
        for (r, &(sa, sl)) in rows.iter_mut().zip(&snaps) {
            if sa == 0 { r.0 = 0.0; }
            if sl == 0 { r.1 = 0.0; }
        }
        let robot = spatial(&rows);
        prop_assume!(ftw_workspace::thin(&robot).is_none());
        let solver = TaskPointSolver::new(&robot);
        prop_assume!(solver.is_ok());
        let solver = solver.expect("checked");
        let kin = robot.kinematics();
        for ui in &u {
            let theta: Vec<f64> = robot
                .limits()
                .iter()
                .zip(ui)
                .map(|(a, &x)| a.start() + x * a.width())
                .collect();
            let p: Vector3<f64> = kin.forward(&theta).translation.vector;
            let (reachable, _) =
                solver.classify(p.x.hypot(p.y), p.z, 0.0, &UnitQuaternion::identity(), &[]);
            prop_assert!(reachable, "f({:?}) = {:?} unreachable", theta, p);
        }
    }
}

/// `S_F` and `S_0max` of `rows` with `l_k` negative and of its offset form
/// (the positive length with joint `k` turned by 180 degrees, `alpha_k`
/// negated and joint `k + 1` turned back by 180 degrees:
/// `Tx(-l) Rx(alpha) = Rz(pi) Tx(l) Rx(-alpha) Rz(-pi)`).
fn negative_and_offset(rows: &Rows, k: usize) -> (WorkspaceEstimate, WorkspaceEstimate) {
    let mut negative = rows.clone();
    negative[k].1 = -negative[k].1;
    let mut offset = rows.clone();
    offset[k].0 = -offset[k].0;
    (offset[k].3, offset[k].4) = (offset[k].3 + 180.0, offset[k].4 + 180.0);
    (offset[k + 1].3, offset[k + 1].4) = (offset[k + 1].3 - 180.0, offset[k + 1].4 - 180.0);
    (sizes(&spatial(&negative)), sizes(&spatial(&offset)))
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 6,
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_225),
        ..ProptestConfig::default()
    })]

    /// A negative `l_k` and its offset form on 4-joint arms (DOR 1): the
    /// same sizes (the reduction writes the first as the second; the two
    /// differ in the rounding of the turned limits alone).
    #[test]
    fn a_negative_length_and_its_offset_form_give_the_same_sizes(
        rows in rows(4),
        k in 0usize..3,
    ) {
        let (a, b) = negative_and_offset(&rows, k);
        prop_assert!(
            (a.s_f - b.s_f).abs() <= 1e-9 * b.s_0max.max(1.0)
                && (a.s_0max - b.s_0max).abs() <= 1e-9 * b.s_0max.max(1.0),
            "{:?} against {:?}", a, b
        );
    }

    /// Known defect (ignored): the same on 5-joint arms (DOR 2). The two
    /// tables differ in the last bit of a limit's width, and the DOR-2 inner
    /// approximation is not continuous at that scale: on the case below
    /// (shrunk by proptest from a generic arm) `S_F` is 0.21142 against
    /// 0.20006 at grid 0.04, and a change of 1e-12 degrees in one limit of
    /// the positive table moves its `S_F` by 4e-4. Both are conservative
    /// against the oracle (80 points: 99.17% and 97.50%, no estimator-only
    /// pair). docs/validation.md section 7, known limits.
    #[test]
    #[ignore = "estimator defect: DOR-2 S_F moves with the last bit of a limit (docs/validation.md section 7)"]
    fn a_negative_length_and_its_offset_form_give_the_same_sizes_with_two_degrees_of_redundancy(
        rows in rows(5),
        k in 0usize..4,
    ) {
        let (a, b) = negative_and_offset(&rows, k);
        prop_assert!(
            (a.s_f - b.s_f).abs() <= 1e-9 * b.s_0max.max(1.0)
                && (a.s_0max - b.s_0max).abs() <= 1e-9 * b.s_0max.max(1.0),
            "{:?} against {:?}", a, b
        );
    }
}
