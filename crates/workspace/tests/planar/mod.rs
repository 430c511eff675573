//! The planar estimator (`ftw_workspace::planar`): against the brute-force
//! membership oracle ([`brute_force`]) and by its invariants on random robots
//! ([`properties`]).

mod brute_force;
mod properties;

use ftw_workspace::Robot;

/// The joint whose values the planar solver samples on a grid for DOR 2: the
/// narrowest of joints `2..n`, the lower index on a tie.
fn sampled_outer_joint(robot: &Robot) -> usize {
    let limits = robot.limits();
    (1..robot.dof())
        .min_by(|&a, &b| {
            limits[a]
                .width()
                .total_cmp(&limits[b].width())
                .then(a.cmp(&b))
        })
        .expect("n >= 2")
}
