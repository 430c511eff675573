//! Upper bounds on what one design job, and one evaluation, may cost: checked
//! before anything runs, so a job that can never finish (a population of a
//! billion, a grid of a billion cells) is refused with the field and the
//! bound instead of exhausting the memory of the process that runs it (the
//! coordinator restarts every stored job, so such a job would take it down
//! at every start).
//!
//! The bounds lie far beyond any sensible design (the literature's cases use
//! populations of hundreds, a hundred generations, and at most about 250,000
//! task points per evaluation) and are documented in docs/farm.md.

use crate::error::SpecError;
use ftw_kinematics::TaskKind;
use ftw_workspace::{task_point_count, EstimatorSettings};

/// Largest `ga.population`.
pub const POPULATION_MAX: usize = 20_000;
/// Largest `ga.max_generations` and `ga.stall_generations`.
pub const GENERATIONS_MAX: usize = 100_000;
/// Largest `ga.refine_max_evaluations`.
pub const REFINE_MAX: usize = 1_000_000;
/// Largest number of evaluations a job may ask for:
/// `population x max_generations + refine_max_evaluations`.
pub const EVALUATIONS_MAX: u64 = 20_000_000;
/// Largest `estimator.orientations` of a job or of an evaluation.
pub const ORIENTATIONS_MAX: usize = 20_000;
/// Largest number of task points of one of a job's evaluations (its grid's
/// cells times its orientation samples); the job's verification at half the
/// grid costs up to four times as much.
pub const JOB_TASK_POINTS_MAX: u64 = 1_000_000;
/// Largest number of task points of one evaluation on its own (`ftw
/// evaluate` through the farm's `Evaluate` call); about 600 MB of memory at
/// the bound.
pub const EVALUATION_TASK_POINTS_MAX: u64 = 4_000_000;

fn too_large(
    field: &str,
    got: impl std::fmt::Display,
    max: impl std::fmt::Display,
    what: &str,
) -> SpecError {
    SpecError::field(field, format!("must be at most {max} ({what}), got {got}"))
}

/// Checks the GA settings of a job with `free` free genes against the bounds.
pub fn check_ga_cost(
    population: usize,
    max_generations: usize,
    stall_generations: usize,
    refine_max_evaluations: usize,
) -> Result<(), SpecError> {
    if population > POPULATION_MAX {
        return Err(too_large(
            "ga.population",
            population,
            POPULATION_MAX,
            "chromosomes per generation",
        ));
    }
    for (field, v) in [
        ("ga.max_generations", max_generations),
        ("ga.stall_generations", stall_generations),
    ] {
        if v > GENERATIONS_MAX {
            return Err(too_large(field, v, GENERATIONS_MAX, "generations"));
        }
    }
    if refine_max_evaluations > REFINE_MAX {
        return Err(too_large(
            "ga.refine_max_evaluations",
            refine_max_evaluations,
            REFINE_MAX,
            "evaluations",
        ));
    }
    let total = (population as u64)
        .saturating_mul(max_generations as u64)
        .saturating_add(refine_max_evaluations as u64);
    if total > EVALUATIONS_MAX {
        return Err(SpecError::field(
            "ga.max_generations",
            format!(
                "population x max_generations + refine_max_evaluations must be at most \
                 {EVALUATIONS_MAX} evaluations, got {population} x {max_generations} + \
                 {refine_max_evaluations} = {total}"
            ),
        ));
    }
    Ok(())
}

/// Checks the estimator settings of one evaluation of a `task` robot:
/// orientations and task points, with `max` task points at most; `prefix`
/// is the fields' table (`estimator.`, or `--` for command-line flags).
pub fn check_evaluation_cost(
    task: TaskKind,
    settings: &EstimatorSettings,
    max: u64,
    prefix: &str,
) -> Result<(), SpecError> {
    if task.has_orientation() && settings.orientations > ORIENTATIONS_MAX {
        return Err(too_large(
            &format!("{prefix}orientations"),
            settings.orientations,
            ORIENTATIONS_MAX,
            "orientation samples per cell",
        ));
    }
    let points = task_point_count(task, settings);
    if points > max {
        let what = if task.has_orientation() {
            "task points, cells x orientations"
        } else {
            "task points"
        };
        return Err(SpecError::field(
            format!("{prefix}grid"),
            format!(
                "grid {} gives {points} {what} for a {task} arm; at most {max} are allowed \
                 (a coarser grid or fewer orientations)",
                settings.grid
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_literature_settings_are_far_inside_the_bounds() {
        for (task, grid, orientations) in [
            (TaskKind::PlanarPosition, 0.001, 1),
            (TaskKind::PlanarPose, 0.005, 100),
            (TaskKind::SpatialPosition, 0.002, 1),
            (TaskKind::SpatialPose, 0.04, 200),
        ] {
            let s = EstimatorSettings {
                grid,
                orientations,
                orientation_seed: 0,
                grid_shift: [0.0, 0.0],
            };
            check_evaluation_cost(task, &s, JOB_TASK_POINTS_MAX, "estimator.").unwrap();
        }
        check_ga_cost(600, 300, 60, 2000).unwrap();
    }

    #[test]
    fn a_billion_chromosomes_is_refused_naming_the_field_and_the_bound() {
        let e = check_ga_cost(1_000_000_000, 100, 20, 200).unwrap_err();
        assert_eq!(
            e.to_string(),
            "ga.population: must be at most 20000 (chromosomes per generation), got 1000000000"
        );
        let e = check_ga_cost(20_000, 100_000, 20, 200).unwrap_err();
        assert_eq!(e.field_path(), Some("ga.max_generations"));
        assert!(
            e.to_string().contains("at most 20000000 evaluations"),
            "{e}"
        );
    }

    #[test]
    fn a_fine_spatial_pose_grid_is_refused_with_its_task_points() {
        let s = EstimatorSettings {
            grid: 0.0001,
            orientations: 200,
            orientation_seed: 0,
            grid_shift: [0.0, 0.0],
        };
        let e = check_evaluation_cost(TaskKind::SpatialPose, &s, JOB_TASK_POINTS_MAX, "estimator.")
            .unwrap_err();
        assert_eq!(e.field_path(), Some("estimator.grid"));
        assert!(e.to_string().contains("40000000000 task points"), "{e}");
    }
}
