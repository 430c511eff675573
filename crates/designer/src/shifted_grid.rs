//! The search grid moved between generations (`ga.shift_grid`).
//!
//! A GA scored on one fixed grid learns the grid: it keeps designs whose
//! workspace boundary happens to fall between the cell centres in its
//! favour, and its best fitness overstates what a finer grid measures
//! (docs/designer.md, "One headline"). With `shift_grid`, generation `t` is
//! scored with every cell's sample point moved to one of four places, in
//! turn ([`generation_shift`]): the centre, the corner and the two edge
//! midpoints. Together the four lattices are the grid of half the cell side
//! (on the ray, the two distinct ones are), so over any four generations
//! the search sees the points of a grid twice as fine; a chromosome that
//! lives on is scored once per lattice (the fitness cache keeps the
//! others). The elites are scored again on each lattice, so a design stays
//! on top only while it is good on the lattices it meets; within one
//! generation every fitness is on the same lattice, so selection compares
//! like with like. Generation 0 uses the cell centres.

use ftw_workspace::EstimatorSettings;

/// The four sample points of a cell, as shifts from its centre in
/// fractions of the cell side along `r` and `z`: centre, corner, the
/// midpoint of the edge at the lower `r`, that of the edge at the lower `z`.
pub const SUBLATTICES: [[f64; 2]; 4] = [[0.0, 0.0], [-0.5, -0.5], [-0.5, 0.0], [0.0, -0.5]];

/// The grid shift of generation `t`: [`SUBLATTICES`]`[t mod 4]`, `[0, 0]`
/// (the cell centres) for `t = 0`.
pub fn generation_shift(generation: u64) -> [f64; 2] {
    SUBLATTICES[(generation % 4) as usize]
}

/// `settings` with the grid shift of `generation` when `shift` is on, as
/// they are otherwise.
pub fn shifted_settings(
    settings: EstimatorSettings,
    generation: u64,
    shift: bool,
) -> EstimatorSettings {
    if !shift {
        return settings;
    }
    EstimatorSettings {
        grid_shift: generation_shift(generation),
        ..settings
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_kinematics::TaskKind;

    #[test]
    fn generation_zero_is_the_cell_centres_and_every_shift_is_in_range() {
        assert_eq!(generation_shift(0), [0.0, 0.0]);
        for t in 0..10_000 {
            for s in generation_shift(t) {
                assert!((-0.5..0.5).contains(&s), "generation {t}: {s}");
            }
        }
        let base = EstimatorSettings::for_task(TaskKind::SpatialPosition);
        assert_eq!(shifted_settings(base, 7, false), base);
        let moved = shifted_settings(base, 7, true);
        assert_eq!(moved.grid_shift, generation_shift(7));
        assert!(moved.validate().is_ok());
    }

    #[test]
    fn four_generations_cover_the_grid_of_half_the_cell_side() {
        // Sample points of cells i, j of side 1 over generations t..t+4:
        // every point (k / 2, l / 2) of the half grid, once.
        for t in [0, 1, 5, 1_000_003] {
            let mut points: Vec<(i64, i64)> = Vec::new();
            for u in t..t + 4 {
                let [r, z] = generation_shift(u);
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
            assert_eq!(points, expected, "from generation {t}");
        }
    }
}
