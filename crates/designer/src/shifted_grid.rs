//! The search grid moved between generations (`ga.shift_grid`).
//!
//! A GA scored on one fixed grid learns the grid: it keeps designs whose
//! workspace boundary happens to fall between the cell centres in its
//! favour, and its best fitness overstates what a finer grid measures
//! (docs/designer.md, "One headline"). With `shift_grid`, every cell's
//! sample point moves, every `shift_interval` generations, to the next of
//! four places ([`generation_shift`]): the centre, the corner and the two
//! edge midpoints. Together the four lattices are the grid of half the cell
//! side (on the ray, the two distinct ones are), so over four intervals the
//! search sees the points of a grid twice as fine. Within an interval the
//! fitness cache works as on one grid; at each move every chromosome,
//! elites included, is scored again on the new lattice, so a design stays
//! on top only while it is good on the lattices it meets; within one
//! generation every fitness is on the same lattice, so selection compares
//! like with like. Generation 0 uses the cell centres.
//!
//! With `shift_orientations` the orientation samples move with the lattice:
//! the `j`-th lattice change (`j = floor(t / k)`, from 1) scores on the
//! orientation samples of seed [`moved_orientation_seed`], a seed of its
//! own, far from the search's and the verification's (the search's + 1),
//! so a design is kept only while it is good on orientations it has not
//! been fitted to. For planar pose tasks consecutive `j` turn the evenly
//! spaced samples by golden-ratio fractions of a step (a low-discrepancy
//! sequence of turns; `planar_orientation_shift`), for spatial ones each
//! cell draws new random orientations.

use crate::settings::GaSettings;
use ftw_workspace::EstimatorSettings;

/// The four sample points of a cell, as shifts from its centre in
/// fractions of the cell side along `r` and `z`: centre, corner, the
/// midpoint of the edge at the lower `r`, that of the edge at the lower `z`.
pub const SUBLATTICES: [[f64; 2]; 4] = [[0.0, 0.0], [-0.5, -0.5], [-0.5, 0.0], [0.0, -0.5]];

/// The grid shift of generation `t` with `k` generations per lattice:
/// [`SUBLATTICES`]`[floor(t / k) mod 4]`, `[0, 0]` (the cell centres) for
/// the first `k`. `k = 0` is taken as 1.
pub fn generation_shift(generation: u64, interval: usize) -> [f64; 2] {
    let k = interval.max(1) as u64;
    SUBLATTICES[((generation / k) % 4) as usize]
}

/// Added to the search's orientation seed for the moved orientations:
/// 2^63, so the moved seeds are never the search's, its verification's
/// (the search's + 1), or a small seed a user checks with.
pub const MOVED_ORIENTATION_SEEDS: u64 = 1 << 63;

/// The orientation seed of generation `t` with `k` generations per lattice
/// when the orientations move: the search's `seed` on the first lattice,
/// then `seed + 2^63 + floor(t / k)` (wrapping). `k = 0` is taken as 1.
pub fn moved_orientation_seed(seed: u64, generation: u64, interval: usize) -> u64 {
    let lattice = generation / interval.max(1) as u64;
    match lattice {
        0 => seed,
        j => seed.wrapping_add(MOVED_ORIENTATION_SEEDS).wrapping_add(j),
    }
}

/// `settings` with the grid shift of `generation` when `ga.shift_grid` is
/// on (and its orientation seed when `ga.shift_orientations` is), as they
/// are otherwise.
pub fn shifted_settings(
    settings: EstimatorSettings,
    generation: u64,
    ga: &GaSettings,
) -> EstimatorSettings {
    if !ga.shift_grid {
        return settings;
    }
    let orientation_seed = match ga.shift_orientations {
        true => moved_orientation_seed(settings.orientation_seed, generation, ga.shift_interval),
        false => settings.orientation_seed,
    };
    EstimatorSettings {
        grid_shift: generation_shift(generation, ga.shift_interval),
        orientation_seed,
        ..settings
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_kinematics::TaskKind;

    #[test]
    fn the_first_interval_is_on_the_cell_centres_and_every_shift_is_in_range() {
        for k in [1, 3, 10] {
            for t in 0..k as u64 {
                assert_eq!(generation_shift(t, k), [0.0, 0.0], "k {k}, t {t}");
            }
            assert_ne!(generation_shift(k as u64, k), [0.0, 0.0], "k {k}");
            for t in 0..10_000 {
                for s in generation_shift(t, k) {
                    assert!((-0.5..0.5).contains(&s), "generation {t}: {s}");
                }
                assert_eq!(generation_shift(t, k), generation_shift(t / k as u64, 1));
            }
        }
        let base = EstimatorSettings::for_task(TaskKind::SpatialPosition);
        let ga = GaSettings {
            shift_interval: 2,
            ..GaSettings::default()
        };
        assert_eq!(shifted_settings(base, 7, &ga), base, "shift_grid off");
        let on = GaSettings {
            shift_grid: true,
            ..ga
        };
        let moved = shifted_settings(base, 7, &on);
        assert_eq!(moved.grid_shift, generation_shift(7, 2));
        assert_eq!(moved.grid_shift, [0.0, -0.5]);
        assert_eq!(
            moved.orientation_seed, base.orientation_seed,
            "orientations stay"
        );
        assert!(moved.validate().is_ok());
    }

    /// The moved orientations: the search's seed on the first lattice, then
    /// one seed a lattice, none of them the search's, the verification's
    /// (the search's + 1) or a small one.
    #[test]
    fn moved_orientations_have_a_seed_a_lattice_far_from_the_search_and_verification_seeds() {
        let base = EstimatorSettings {
            orientation_seed: 5,
            ..EstimatorSettings::for_task(TaskKind::PlanarPose)
        };
        let ga = GaSettings {
            shift_grid: true,
            shift_orientations: true,
            shift_interval: 3,
            ..GaSettings::default()
        };
        let seed = |t| shifted_settings(base, t, &ga).orientation_seed;
        assert_eq!([seed(0), seed(1), seed(2)], [5; 3], "first lattice");
        assert_eq!(seed(3), seed(5), "one seed a lattice");
        let seeds: std::collections::HashSet<u64> = (1..200).map(|j| seed(3 * j)).collect();
        assert_eq!(seeds.len(), 199, "a new seed each lattice");
        assert!(
            seeds.iter().all(|s| s.wrapping_sub(5) > 1 << 62),
            "{seeds:?}"
        );
        let moved = shifted_settings(base, 3, &ga);
        assert_eq!(moved.grid_shift, generation_shift(3, 3));
        assert!(moved.validate().is_ok());
    }

    #[test]
    fn four_intervals_cover_the_grid_of_half_the_cell_side() {
        // Sample points of cells i, j of side 1 over intervals t..t+4:
        // every point (k / 2, l / 2) of the half grid, once.
        for t in [0, 1, 5, 1_000_003] {
            let mut points: Vec<(i64, i64)> = Vec::new();
            for u in t..t + 4 {
                let [r, z] = generation_shift(u, 1);
                for i in 0..3 {
                    for j in 0..3 {
                        let p = |c: i64, s: f64| (2.0 * (c as f64 + 0.5 + s)) as i64;
                        points.push((p(i, r), p(j, z)));
                    }
                }
            }
            points.sort_unstable();
            let expected: Vec<(i64, i64)> =
                (0..6).flat_map(|k| (0..6).map(move |l| (k, l))).collect();
            assert_eq!(points, expected, "from interval {t}");
        }
    }
}
