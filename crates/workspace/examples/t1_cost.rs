#[path = "../tests/common/mod.rs"]
mod common;
use ftw_workspace::spatial::SpatialSolver;
use ftw_workspace::{beta_set, TaskPreimage};
fn main() {
    let robot = common::t1();
    let s = SpatialSolver::new(&robot).unwrap();
    let g = 0.04 * robot.reach();
    let (mut cells, mut reach, mut rows, mut extra, mut verts, mut man) = (0, 0, 0, 0, 0, 0);
    let t = std::time::Instant::now();
    for i in 0..25 {
        for j in 0..50 {
            let (r, z) = ((i as f64 + 0.5) * g, -robot.reach() + (j as f64 + 0.5) * g);
            let pre = s.at(r, z);
            cells += 1;
            if pre.reachable() {
                reach += 1;
                let _ = beta_set(&pre, robot.limits(), robot.failure_prone());
            }
            let c = pre.cost();
            rows += c.rows;
            extra += c.extra_rows;
            verts += c.vertices;
            man += c.manifolds;
        }
    }
    println!("cells {cells} reachable {reach} rows {rows} extra {extra} vertices {verts} manifolds {man} in {:?}", t.elapsed());
}
