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

/// The progress count of a watched evaluation (what `ftw evaluate` shows
/// on its progress line) ends at the task points, and watching changes no
/// size: both are `estimate`'s bit for bit.
#[test]
fn a_watched_evaluation_counts_every_task_point_and_gives_the_same_sizes() {
    use ftw_workspace::{task_point_count, workspace_map_watched};
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    for (robot, grid, orientations) in [(p3b(), 0.0123, 1), (p4(), 0.05, 7), (t1(), 0.07, 1)] {
        let settings = EstimatorSettings {
            grid,
            orientations,
            ..EstimatorSettings::for_task(robot.task())
        };
        let done = AtomicUsize::new(0);
        let watched =
            workspace_map_watched(&robot, &settings, false, &AtomicBool::new(false), &done)
                .expect("estimate");
        assert_eq!(
            done.load(Ordering::Relaxed) as u64,
            task_point_count(robot.task(), &settings),
            "{:?}",
            robot.task()
        );
        let plain = estimate(&robot, &settings).expect("estimate");
        assert_eq!(watched.estimate, plain);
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

/// A shifted grid (`grid_shift`, the GA's `shift_grid`) is a Riemann sum
/// with the sample points moved inside their cells. For P3b (reach 3; the
/// unrestricted workspace is the disk, every point with the full circle of
/// base rotations) `S_0max = 2 pi g^2 sum_{i<25} (i + 1/2 + s_r)` at grid
/// 0.04, written out here for four shifts (-1/2 puts the first point on the
/// axis, `r = 0`). The `k`-th of `m` evenly spread shifts puts the points on
/// the centres of the grid `m` times finer, so the mean of the `m` sums is
/// that grid's sum: P3b (4 shifts along `r`) and the spatial T1 (4 x 4
/// shifts along `r` and `z`, the corner row on the axis) at grid 0.04 are
/// their grid-0.01 sums to 1e-12. Averaged over 64 shifts, P3b's `S_F` is
/// within 0.5% of the closed form `3 pi`, where the cell centres alone are 8%
/// above it.
#[test]
fn shifted_grids_are_riemann_sums_with_moved_points() {
    let at = |robot: &Robot, grid: f64, shift: [f64; 2]| {
        let settings = EstimatorSettings {
            grid,
            grid_shift: shift,
            ..EstimatorSettings::for_task(robot.task())
        };
        estimate(robot, &settings).expect("estimate")
    };
    let p3b = p3b();
    let g = 0.04 * p3b.reach();
    for s_r in [-0.5, -0.3, 0.25, 0.49] {
        let by_hand: f64 = (0..25)
            .map(|i| 2.0 * PI * g * g * (i as f64 + 0.5 + s_r))
            .sum();
        let e = at(&p3b, 0.04, [s_r, 0.3]);
        assert_rel(e.s_0max, by_hand, 1e-12, &format!("S_0max, shift {s_r}"));
    }
    let spread = |k: usize, m: usize| (k as f64 + 0.5) / m as f64 - 0.5;
    for (robot, name, m_z) in [(p3b.clone(), "P3b", 1), (t1(), "T1", 4)] {
        let (mut s_f, mut s_0) = (0.0, 0.0);
        for k in 0..4 {
            for l in 0..m_z {
                let e = at(&robot, 0.04, [spread(k, 4), spread(l, m_z)]);
                assert!(e.ratio.is_finite() && (0.0..=1.0).contains(&e.ratio));
                s_f += e.s_f / (4 * m_z) as f64;
                s_0 += e.s_0max / (4 * m_z) as f64;
            }
        }
        let fine = at(&robot, 0.01, [0.0, 0.0]);
        assert_rel(s_f, fine.s_f, 1e-12, &format!("{name} S_F"));
        assert_rel(s_0, fine.s_0max, 1e-12, &format!("{name} S_0max"));
        // The corner lattice (every point of the first row on the axis).
        let corner = at(&robot, 0.04, [-0.5, -0.5]);
        assert!(
            corner.ratio.is_finite() && corner.s_0max > 0.0,
            "{name}: {corner:?}"
        );
    }
    let mean = (0..64)
        .map(|k| at(&p3b, 0.04, [spread(k, 64), 0.0]).s_f)
        .sum::<f64>()
        / 64.0;
    assert_rel(mean, 3.0 * PI, 5e-3, "mean S_F over 64 shifts");
    assert!(
        at(&p3b, 0.04, [0.0, 0.0]).s_f > 1.07 * 3.0 * PI,
        "the centres' sum"
    );
    let bad = EstimatorSettings {
        grid_shift: [0.0, 0.5],
        ..EstimatorSettings::for_task(p3b.task())
    };
    assert_eq!(
        estimate(&p3b, &bad).unwrap_err().to_string(),
        "grid_shift: must be in [-0.5, 0.5) (fraction of a cell), got 0.5"
    );
}
