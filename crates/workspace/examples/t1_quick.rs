#[path = "../tests/common/mod.rs"]
mod common;
use ftw_workspace::{estimate, EstimatorSettings};
fn main() {
    let r = common::t1();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    for g in [0.04, 0.02, 0.01] {
        let t = std::time::Instant::now();
        let e = pool.install(|| {
            estimate(
                &r,
                &EstimatorSettings {
                    grid: g,
                    orientations: 1,
                    orientation_seed: 0,
                },
            )
            .unwrap()
        });
        println!(
            "t1 g={g} s_f={:.4} s0={:.4} ratio={:.4} cells={} {:?}",
            e.s_f,
            e.s_0max,
            e.ratio,
            e.cells,
            t.elapsed()
        );
    }
}
