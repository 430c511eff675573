#[path = "../tests/common/mod.rs"]
mod common;
use ftw_workspace::spatial::SpatialSolver;
use ftw_workspace::TaskPreimage;
use rand::{Rng, SeedableRng};
fn main() {
    let robot = common::t1();
    let coarse = SpatialSolver::new(&robot).unwrap();
    let fine = SpatialSolver::new(&robot).unwrap().with_rows_per_turn(1440);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let reach = robot.reach();
    let (mut n, mut bad_reach, mut bad_mani) = (0, 0, 0);
    let mut worst = vec![0.0f64; 4];
    let mut outer_excess = vec![0.0f64; 4];
    for _ in 0..2000 {
        let r: f64 = rng.gen_range(0.0..reach);
        let z: f64 = rng.gen_range(-reach..reach);
        let (pc, pf) = (coarse.at(r, z), fine.at(r, z));
        if pc.reachable() != pf.reachable() {
            bad_reach += 1;
            continue;
        }
        if !pf.reachable() {
            continue;
        }
        n += 1;
        if pc.manifolds().len() != pf.manifolds().len() {
            bad_mani += 1;
            if bad_mani < 5 {
                println!(
                    "manifolds {} vs {} at r={r:.3} z={z:.3}",
                    pc.manifolds().len(),
                    pf.manifolds().len()
                );
            }
        }
        for i in 0..4 {
            let (a, b) = (pc.projection(i).measure(), pf.projection(i).measure());
            worst[i] = worst[i].max(b - a);
            outer_excess[i] = f64::max(outer_excess[i], a - b);
            if b - a > 1e-2 {
                println!(
                    "DEFICIT joint {i}: coarse {a:.5} < fine {b:.5} at r={r} z={z} manifolds {} {}",
                    pc.manifolds().len(),
                    pf.manifolds().len()
                );
            }
            if a - b > 1e-3 {
                println!("joint {i}: coarse {a:.5} > fine {b:.5} at r={r:.3} z={z:.3}");
            }
        }
    }
    println!("reachable {n}, reach mismatch {bad_reach}, manifold-count mismatch {bad_mani}, worst inner deficit {worst:?}, worst excess {outer_excess:?}");
}
