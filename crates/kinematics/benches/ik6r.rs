//! Speed of [`SixRChain::solve`] (one target pose, all solutions) and of
//! [`SixRChain::new`], on one thread.
//!
//! `cargo bench -p ftw-kinematics --bench ik6r`

use std::f64::consts::{FRAC_PI_2, PI};

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use ftw_kinematics::SixRChain;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn dh_link(alpha: f64, a: f64, d: f64, next_offset: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(0.0, 0.0, d), UnitQuaternion::identity())
        * Isometry3::from_parts(
            Translation3::new(a, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha),
        )
        * Isometry3::rotation(Vector3::z() * next_offset)
}

/// A general chain: random DH rows, offsets, base and tool.
fn general(rng: &mut ChaCha8Rng) -> [Isometry3<f64>; 7] {
    let mut r = |lo: f64, hi: f64| rng.gen_range(lo..hi);
    let mut links = [Isometry3::identity(); 7];
    links[0] = Isometry3::new(
        Vector3::new(r(-1.0, 1.0), r(-1.0, 1.0), r(-1.0, 1.0)),
        Vector3::new(r(-PI, PI), r(-PI, PI), r(-PI, PI)),
    );
    for link in links.iter_mut().skip(1) {
        *link = dh_link(r(-PI, PI), r(0.0, 1.0), r(-1.0, 1.0), r(-PI, PI));
    }
    links
}

fn puma() -> [Isometry3<f64>; 7] {
    let rows = [
        (FRAC_PI_2, 0.0, 0.0),
        (0.0, 0.4318, 0.0),
        (-FRAC_PI_2, 0.0203, 0.15005),
        (FRAC_PI_2, 0.0, 0.4318),
        (-FRAC_PI_2, 0.0, 0.0),
        (0.0, 0.0, 0.0),
    ];
    let mut links = [Isometry3::identity(); 7];
    for (i, (alpha, a, d)) in rows.into_iter().enumerate() {
        links[i + 1] = dh_link(alpha, a, d, 0.0);
    }
    links
}

fn bench(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let chains: Vec<SixRChain> = (0..16)
        .map(|_| SixRChain::new(general(&mut rng)).expect("general chain"))
        .collect();
    let targets: Vec<Isometry3<f64>> = chains
        .iter()
        .map(|chain| {
            let theta: [f64; 6] = std::array::from_fn(|_| rng.gen_range(-PI..PI));
            chain.forward(&theta)
        })
        .collect();
    let reachable: Vec<(&SixRChain, Isometry3<f64>)> = chains.iter().zip(targets).collect();
    bench_in_turn(c, "solve/general", &reachable, |(chain, target)| {
        chain.solve(black_box(target))
    });
    // Unreachable targets (the common case of a 7R workspace estimator): random poses
    // within the chains' reach for which the solver finds no solution.
    let mut unreachable: Vec<(usize, Isometry3<f64>)> = Vec::new();
    while unreachable.len() < 16 {
        let n = unreachable.len();
        let reach = chains[n].forward(&[0.0; 6]).translation.vector.norm() + 1.0;
        let mut r = |lo: f64, hi: f64| rng.gen_range(lo..hi);
        let target = Isometry3::new(
            Vector3::new(r(-1.0, 1.0), r(-1.0, 1.0), r(-1.0, 1.0)) * reach,
            Vector3::new(r(-PI, PI), r(-PI, PI), r(-PI, PI)),
        );
        if chains[n].solve(&target).is_empty() {
            unreachable.push((n, target));
        }
    }
    bench_in_turn(c, "solve/unreachable", &unreachable, |(n, target)| {
        chains[*n].solve(black_box(target))
    });
    let puma_chain = SixRChain::new(puma()).expect("PUMA");
    let puma_targets: Vec<Isometry3<f64>> = (0..16)
        .map(|_| {
            let theta: [f64; 6] = std::array::from_fn(|_| rng.gen_range(-PI..PI));
            puma_chain.forward(&theta)
        })
        .collect();
    bench_in_turn(c, "solve/puma", &puma_targets, |target| {
        puma_chain.solve(black_box(target))
    });
    let links: Vec<[Isometry3<f64>; 7]> = (0..16).map(|_| general(&mut rng)).collect();
    bench_in_turn(c, "new/general", &links, |links| {
        SixRChain::new(black_box(*links))
    });
}

/// Benchmarks `f` on `items`, one item per iteration, in turn (so that no single
/// case, and no cache state of one case, dominates the figure).
fn bench_in_turn<T, R>(c: &mut Criterion, name: &str, items: &[T], mut f: impl FnMut(&T) -> R) {
    let mut i = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            i = (i + 1) % items.len();
            black_box(f(&items[i]))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
