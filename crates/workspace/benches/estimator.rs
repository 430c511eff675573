//! Speed of one evaluation of the validation robots (DESIGN.md section 8), on
//! one thread and on every thread of the machine.
//!
//! `cargo bench -p ftw-workspace --bench estimator`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ftw_kinematics::{DhJoint, DhRobot, TaskKind};
use ftw_workspace::{estimate, estimate_refined, Arc, EstimatorSettings, Robot};

fn planar(task: TaskKind, lengths: &[f64], limits: &[Option<(f64, f64)>]) -> Robot {
    Robot::new(
        DhRobot::planar(lengths),
        task,
        limits
            .iter()
            .map(|l| match l {
                None => Arc::FULL,
                Some((lo, hi)) => Arc::new(lo.to_radians(), hi.to_radians()),
            })
            .collect(),
        Robot::all_joints(lengths.len()),
    )
    .expect("valid robot")
}

/// T1 of DESIGN.md section 8 (rows: alpha deg, l, d, lo deg, hi deg).
fn t1() -> Robot {
    let rows = [
        (85.0, 0.50, -0.29, -146.0, 146.0),
        (-53.0, 0.48, 0.0, -234.0, 10.0),
        (-89.0, 0.76, 0.05, -115.0, 132.0),
        (68.0, 0.95, 1.0, -101.0, 118.0),
    ];
    Robot::new(
        DhRobot::new(
            rows.iter()
                .map(|&(a, l, d, _, _)| DhJoint {
                    alpha: f64::to_radians(a),
                    l,
                    d,
                })
                .collect(),
        ),
        TaskKind::SpatialPosition,
        rows.iter()
            .map(|&(_, _, _, lo, hi)| Arc::new(f64::to_radians(lo), f64::to_radians(hi)))
            .collect(),
        Robot::all_joints(4),
    )
    .expect("valid robot")
}

fn cases() -> Vec<(&'static str, Robot)> {
    vec![
        ("t1", t1()),
        (
            "p4",
            planar(
                TaskKind::PlanarPose,
                &[1.14, 1.24, 1.14, 0.48],
                &[None, Some((90.0, 143.0)), Some((90.0, 143.0)), None],
            ),
        ),
        (
            "p3a",
            planar(
                TaskKind::PlanarPosition,
                &[1.0, 1.0, 1.0],
                &[
                    Some((-18.2074, 18.2074)),
                    Some((-111.3415, 111.3415)),
                    Some((-111.3415, 111.3415)),
                ],
            ),
        ),
        (
            "planar4-dor2",
            planar(
                TaskKind::PlanarPosition,
                &[0.8, 0.7, 0.6, 0.5],
                &[
                    Some((-60.0, 60.0)),
                    Some((-100.0, 100.0)),
                    Some((-90.0, 120.0)),
                    Some((-150.0, 80.0)),
                ],
            ),
        ),
        (
            "planar5-pose-dor2",
            planar(
                TaskKind::PlanarPose,
                &[0.9, 0.8, 0.7, 0.6, 0.4],
                &[
                    None,
                    Some((-100.0, 100.0)),
                    Some((-90.0, 120.0)),
                    Some((-150.0, 80.0)),
                    None,
                ],
            ),
        ),
    ]
}

fn bench_default_grid(c: &mut Criterion) {
    let threads_all = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut group = c.benchmark_group("evaluate-default-grid");
    for (name, robot) in cases() {
        let settings = EstimatorSettings::for_task(robot.task());
        for threads in [1, threads_all] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            group.bench_with_input(
                BenchmarkId::new(name, format!("{threads}-threads")),
                &robot,
                |b, r| b.iter(|| pool.install(|| estimate(r, &settings).expect("estimate"))),
            );
        }
    }
    group.finish();
}

fn bench_refined(c: &mut Criterion) {
    let mut group = c.benchmark_group("refined-default-grid");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    for (name, robot) in cases()
        .into_iter()
        .filter(|(_, r)| r.task().is_planar())
        .take(2)
    {
        let settings = EstimatorSettings::for_task(robot.task());
        group.bench_with_input(BenchmarkId::new(name, "1-threads"), &robot, |b, r| {
            b.iter(|| pool.install(|| estimate_refined(r, &settings).expect("estimate")))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_default_grid, bench_refined);
criterion_main!(benches);
