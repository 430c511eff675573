#[path = "../tests/common/mod.rs"]
mod common;
use ftw_workspace::{estimate, EstimatorSettings};
fn main() {
    for (name, r, no) in [("p3b", common::p3b(), 1), ("p3eq", common::p3eq(), 1), ("p3a", common::p3a(), 1), ("p4", common::p4(), 25), ("p4-100", common::p4(), 100)] {
        for g in [0.04, 0.02, 0.01, 0.005, 0.0025, 0.001] {
            let t = std::time::Instant::now();
            let e = estimate(&r, &EstimatorSettings { grid: g, orientations: no, orientation_seed: 0 }).unwrap();
            println!("{name} g={g} s_f={:.5} s0={:.5} ratio={:.5} {:?}", e.s_f, e.s_0max, e.ratio, t.elapsed());
        }
    }
}
