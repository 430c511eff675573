//! The validation cases of DESIGN.md section 8.

use crate::robots::{p3a, p3b, p3eq, p4, t1};
use ftw_workspace::{estimate, EstimatorSettings, Robot};
use std::f64::consts::PI;

fn run(robot: &Robot, grid: f64, orientations: usize) -> (f64, f64) {
    let settings = EstimatorSettings {
        grid,
        orientations,
        ..EstimatorSettings::for_task(robot.task())
    };
    let e = estimate(robot, &settings).expect("estimate");
    (e.s_f, e.s_0max)
}

fn assert_rel(got: f64, want: f64, tol: f64, what: &str) {
    let rel = (got - want).abs() / want.abs();
    assert!(
        rel <= tol,
        "{what}: got {got}, want {want} (rel. error {rel:.2e} > {tol:.1e})"
    );
}

#[test]
fn p3b_midpoint_sums_are_exact() {
    assert_rel(run(&p3b(), 0.04, 1).0, 10.1788, 1e-3, "P3b grid 0.04");
    assert_rel(run(&p3b(), 0.01, 1).0, 9.6133, 1e-3, "P3b grid 0.01");
}

#[test]
fn p3eq_midpoint_sums_are_exact() {
    assert_rel(run(&p3eq(), 0.04, 1).0, 0.14074, 1e-3, "P3eq grid 0.04");
    assert_rel(run(&p3eq(), 0.005, 1).0, 0.16399, 1e-3, "P3eq grid 0.005");
}

#[test]
fn p4_midpoint_sums_are_exact() {
    assert_rel(run(&p4(), 0.04, 25).0, 15.8267, 1e-3, "P4 grid 0.04");
    assert_rel(run(&p4(), 0.01, 25).0, 15.7156, 1e-3, "P4 grid 0.01");
}

#[test]
fn p3b_ratio_is_one_third() {
    let (s_f, s_0) = run(&p3b(), 0.001, 1);
    assert_rel(s_f, 3.0 * PI, 5e-3, "P3b S_F");
    assert_rel(s_0, 9.0 * PI, 5e-3, "P3b S_0max");
}

#[test]
fn p3eq_converges_to_closed_form() {
    let exact = PI / 9.0 * (1.0 - (3f64.sqrt() - 1.0).powi(2));
    assert_rel(run(&p3eq(), 0.001, 1).0, exact, 5e-3, "P3eq S_F");
}

#[test]
fn p4_converges_to_closed_form() {
    let (s_f, s_0) = run(&p4(), 0.0025, 100);
    assert_rel(
        s_f,
        2.0 * PI * PI * (1.04f64.powi(2) - 0.5444f64.powi(2)),
        5e-3,
        "P4 S_F",
    );
    assert_rel(s_0, 244.58, 5e-3, "P4 S_0max");
}

fn refined(robot: &Robot, grid: f64, orientations: usize) -> (f64, f64) {
    let settings = EstimatorSettings {
        grid,
        orientations,
        ..EstimatorSettings::for_task(robot.task())
    };
    let e = ftw_workspace::estimate_refined(robot, &settings).expect("estimate");
    (e.s_f, e.s_0max)
}

#[test]
fn boundary_located_quadrature_is_within_one_percent_at_default_grid() {
    let p3eq_exact = PI / 9.0 * (1.0 - (3f64.sqrt() - 1.0).powi(2));
    let p4_exact = 2.0 * PI * PI * (1.04f64.powi(2) - 0.5444f64.powi(2));
    assert_rel(refined(&p3b(), 0.04, 1).0, 3.0 * PI, 1e-2, "P3b refined");
    assert_rel(
        refined(&p3eq(), 0.04, 1).0,
        p3eq_exact,
        1e-2,
        "P3eq refined",
    );
    let (s_f, s_0) = refined(&p4(), 0.04, 25);
    assert_rel(s_f, p4_exact, 1e-2, "P4 refined S_F");
    assert_rel(s_0, 244.58, 1e-2, "P4 refined S_0max");
    // P3a: the independent Cartesian-grid reference 3.562.
    assert_rel(refined(&p3a(), 0.04, 1).0, 3.562, 1e-2, "P3a refined");
}

#[test]
fn t1_unrestricted_volume_matches_reference() {
    let (_, s_0) = run(&t1(), 0.04, 1);
    assert_rel(s_0, 96.1, 1e-2, "T1 S_0max grid 0.04");
    let (s_f, s_0) = run(&t1(), 0.01, 1);
    assert_rel(s_0, 96.3, 1e-2, "T1 S_0max grid 0.01");
    // Independent reference 15.70 at grid 0.01 (DESIGN.md section 8).
    assert_rel(s_f, 15.70, 2e-2, "T1 S_F grid 0.01");
}

#[test]
fn t1_failure_tolerant_volume_matches_reference_at_default_grid() {
    // Independent reference 15.67 at grid 0.04; the published 18.69 does not
    // reproduce under the definitions (docs/validation.md).
    let (s_f, _) = run(&t1(), 0.04, 1);
    assert_rel(s_f, 15.67, 2e-2, "T1 S_F grid 0.04");
}

/// The cost bound of job files (ftw-spec) counts task points before
/// anything runs: the count must be the estimator's own, for every task kind.
#[test]
fn task_point_count_is_the_estimators() {
    use crate::robots::arm7;
    use ftw_workspace::task_point_count;
    for (robot, grid, orientations) in [
        (p3b(), 0.04, 1),
        (p3b(), 0.0123, 1),
        (p4(), 0.05, 7),
        (t1(), 0.07, 1),
        (arm7(), 0.3, 3),
    ] {
        let settings = EstimatorSettings {
            grid,
            orientations,
            ..EstimatorSettings::for_task(robot.task())
        };
        let e = estimate(&robot, &settings).expect("estimate");
        assert_eq!(
            task_point_count(robot.task(), &settings),
            e.task_points as u64,
            "{:?} at grid {grid}, {orientations} orientations",
            robot.task()
        );
    }
}

/// `ftw evaluate --cost` ran a second, single-threaded evaluation (9 minutes
/// instead of 2 on a general 7R arm). The cost is now measured inside the
/// one evaluation: its sizes are `estimate`'s bit for bit, and its counts
/// are the same on 1 and on 2 threads.
#[test]
fn the_cost_is_measured_in_the_one_evaluation_it_reports() {
    use ftw_workspace::workspace_map_with_cost;
    let cases = [(t1(), 0.08, 1), (crate::robots::arm7_general(), 0.3, 4)];
    for (robot, grid, orientations) in cases {
        let settings = EstimatorSettings {
            grid,
            orientations,
            ..EstimatorSettings::for_task(robot.task())
        };
        let plain = estimate(&robot, &settings).unwrap();
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| workspace_map_with_cost(&robot, &settings, false).unwrap())
        };
        let (one, c1) = on(1);
        let (two, c2) = on(2);
        for m in [&one, &two] {
            assert_eq!(m.estimate.s_f.to_bits(), plain.s_f.to_bits());
            assert_eq!(m.estimate.s_0max.to_bits(), plain.s_0max.to_bits());
        }
        let counts = |c: &ftw_workspace::CostBreakdown| {
            (
                c.task_points,
                c.within_reach,
                c.reachable,
                c.tolerant,
                c.manifolds,
                c.rows_solved,
                c.extra_rows,
                c.vertices,
                c.graphs,
            )
        };
        assert_eq!(counts(&c1), counts(&c2));
        assert_eq!(c1.task_points, plain.task_points);
        assert!(c1.reachable > 0 && c1.reachable <= c1.within_reach);
        assert!(c1.seconds_preimages > 0.0);
        // The classes split the seconds of the points within reach.
        let k = c1.seconds_by_class;
        let classes = k.unreachable + k.without_graph + k.with_graph;
        let total = c1.seconds_preimages + c1.seconds_conditions;
        assert!(classes <= total * (1.0 + 1e-12), "{classes} > {total}");
        assert!(k.unreachable >= 0.0 && k.without_graph >= 0.0 && k.with_graph > 0.0);
    }
}
