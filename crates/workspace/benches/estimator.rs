//! Speed of one evaluation of the validation robots (DESIGN.md section 8), on
//! one thread and on every thread of the machine.
//!
//! `cargo bench -p ftw-workspace --bench estimator`

#[path = "../tests/robots.rs"]
mod robots;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ftw_kinematics::TaskKind;
use ftw_workspace::{estimate, estimate_refined, EstimatorSettings, Robot};
use robots::{arm7, arm7_general, p3a, p4, planar, s5, t1};

fn cases() -> Vec<(&'static str, Robot)> {
    vec![
        ("t1", t1()),
        ("p4", p4()),
        ("p3a", p3a()),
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

/// The 5-joint spatial arm (DOR 2): seconds per evaluation, so few samples.
fn bench_spatial_dor2(c: &mut Criterion) {
    let mut group = c.benchmark_group("evaluate-default-grid-dor2");
    group.sample_size(10);
    let robot = s5();
    let settings = EstimatorSettings::for_task(robot.task());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    group.bench_function("s5/1-threads", |b| {
        b.iter(|| pool.install(|| estimate(&robot, &settings).expect("estimate")))
    });
    group.finish();
}

/// The 7-joint spatial-pose arms at grid 0.04 and `N_o` = 200: tens of
/// seconds per evaluation, so the fewest samples criterion allows.
/// `examples/arm7.toml` (spherical wrist) on all cores and on one thread,
/// `examples/arm7-general.toml` (the general 7R route) on all cores. Alone:
/// `cargo bench -p ftw-workspace --bench estimator -- evaluate-default-grid-pose`.
fn bench_spatial_pose(c: &mut Criterion) {
    let mut group = c.benchmark_group("evaluate-default-grid-pose");
    group.sample_size(10);
    let threads_all = std::thread::available_parallelism().map_or(1, |n| n.get());
    for (name, robot, threads) in [
        ("arm7", arm7(), vec![threads_all, 1]),
        ("arm7-general", arm7_general(), vec![threads_all]),
    ] {
        let settings = EstimatorSettings::for_task(robot.task());
        for threads in threads {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            group.bench_function(format!("{name}/{threads}-threads"), |b| {
                b.iter(|| pool.install(|| estimate(&robot, &settings).expect("estimate")))
            });
        }
    }
    group.finish();
}

criterion_group!(
    benches,
    bench_default_grid,
    bench_refined,
    bench_spatial_dor2,
    bench_spatial_pose
);
criterion_main!(benches);
