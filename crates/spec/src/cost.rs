//! Upper bounds on what one design job, and one evaluation, may cost: checked
//! before anything runs, so a job that can never finish (a population of a
//! billion, a grid of a billion cells) is refused with the field and the
//! bound instead of exhausting the memory of the process that runs it (the
//! coordinator restarts every stored job, so such a job would take it down
//! at every start).
//!
//! The key decision: one estimate of an evaluation's cost,
//! [`EvaluationCost::estimate`] (task points, memory, CPU time), used by
//! every front end that bounds one: the farm's jobs and `Evaluate` call,
//! `ftw evaluate` and `ftw convergence`, and Python's `ftw.evaluate`. So the
//! numbers in a refusal are the same wherever it comes from, and only the
//! bound and the way to raise it differ ([`CostBound`]).
//!
//! The bounds lie far beyond any sensible design (the literature's cases use
//! populations of hundreds, a hundred generations, and at most about 250,000
//! task points per evaluation) and are documented in docs/farm.md.

use crate::error::SpecError;
use ftw_kinematics::TaskKind;
use ftw_workspace::{task_point_count, EstimatorSettings};
use std::fmt;

/// Largest `ga.population`.
pub const POPULATION_MAX: usize = 20_000;
/// Largest `ga.max_generations` and `ga.stall_generations`.
pub const GENERATIONS_MAX: usize = 100_000;
/// Largest `ga.refine_max_evaluations`.
pub const REFINE_MAX: usize = 1_000_000;
/// Largest number of evaluations a job may ask for:
/// `population x max_generations + refine_max_evaluations` (`+
/// polish_max_evaluations` when the polish is on).
pub const EVALUATIONS_MAX: u64 = 20_000_000;
/// Largest `estimator.orientations` of a job or of an evaluation.
pub const ORIENTATIONS_MAX: usize = 20_000;
/// Largest number of task points of one of a job's evaluations (its grid's
/// cells times its orientation samples); the job's verification at half the
/// grid costs up to four times as much.
pub const JOB_TASK_POINTS_MAX: u64 = 1_000_000;
/// Largest number of task points of one evaluation on its own (`ftw
/// evaluate`, locally or through the farm's `Evaluate` call, and Python's
/// `ftw.evaluate`, both of which can raise it); about 640 MB of memory at
/// the bound.
pub const EVALUATION_TASK_POINTS_MAX: u64 = 4_000_000;

/// Bytes of memory one task point holds while an evaluation runs: its grid
/// point (72 bytes: cell, `r`, `z`, `phi`, a rotation, a weight) and its
/// result (64 bytes: the coordinates again, the reachable flag and `B(c)`'s
/// vector), plus `B(c)`'s arcs on the heap for the tolerant points; 160
/// rounds that up. Measured: `ftw evaluate examples/t1.toml --grid 0.0001`
/// (2 x 10^8 points) grew past 4 GB in 6 s on its way to about 30 GB.
pub const BYTES_PER_TASK_POINT: u64 = 160;

/// CPU seconds per task point of one thread, by task kind and degree of
/// redundancy (1, and 2 or more): measured with the release build on one
/// thread of the 2-core VM, shared with other work (user time over task
/// points): planar position P3a 70 us (grid 0.0005) and planar4 (DOR 2)
/// 3.4-4.8 ms; planar pose P4 under 4 us; spatial position T1 34-40 us
/// (grids 0.04 to 0.004) and S5 (DOR 2) 2.3 ms; spatial pose arm7 46 us
/// and arm7-general 0.8 ms (grid 0.08, 20 orientations; BENCHMARKS.md has
/// 0.18 and 0.5 ms at the defaults). Spatial pose at DOR 2 has no
/// measurement: four times DOR 1 is assumed. An order of magnitude, not a
/// promise: the cost of a point depends on the arm and on where it is.
fn seconds_per_point(task: TaskKind, dor: usize) -> f64 {
    let redundant = dor >= 2;
    match (task, redundant) {
        (TaskKind::PlanarPosition, false) => 70e-6,
        (TaskKind::PlanarPosition, true) => 4e-3,
        (TaskKind::PlanarPose, false) => 4e-6,
        (TaskKind::PlanarPose, true) => 20e-6,
        (TaskKind::SpatialPosition, false) => 40e-6,
        (TaskKind::SpatialPosition, true) => 2e-3,
        (TaskKind::SpatialPose, false) => 0.5e-3,
        (TaskKind::SpatialPose, true) => 2e-3,
    }
}

/// What one evaluation will cost, estimated before it runs: the one
/// estimate behind every bound on an evaluation (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvaluationCost {
    /// Task points: cells times orientation samples
    /// ([`ftw_workspace::task_point_count`], exact).
    pub task_points: u64,
    /// Memory while it runs, bytes ([`BYTES_PER_TASK_POINT`] per point).
    pub bytes: u64,
    /// CPU time on one thread, seconds (an order of magnitude).
    pub cpu_seconds: f64,
}

impl EvaluationCost {
    /// The cost of evaluating a `joints`-joint `task` robot under `settings`.
    ///
    /// ```
    /// use ftw_kinematics::TaskKind;
    /// use ftw_workspace::EstimatorSettings;
    /// let mut s = EstimatorSettings::for_task(TaskKind::SpatialPosition);
    /// s.grid = 0.0001;
    /// let c = ftw_spec::EvaluationCost::estimate(TaskKind::SpatialPosition, 4, &s);
    /// assert_eq!(c.task_points, 200_000_000);
    /// assert_eq!(c.to_string(), "200000000 task points, about 32 GB of memory and 2.2 h of CPU");
    /// ```
    pub fn estimate(task: TaskKind, joints: usize, settings: &EstimatorSettings) -> EvaluationCost {
        let task_points = task_point_count(task, settings);
        let dor = joints.saturating_sub(task.dimension());
        EvaluationCost {
            task_points,
            bytes: task_points.saturating_mul(BYTES_PER_TASK_POINT),
            cpu_seconds: task_points as f64 * seconds_per_point(task, dor),
        }
    }

    /// Wall time on `threads` threads, seconds.
    pub fn wall_seconds(&self, threads: usize) -> f64 {
        self.cpu_seconds / threads.max(1) as f64
    }

    /// As the [`Display`](fmt::Display) form, with the time on `threads`
    /// threads when known: `..., about 32 GB of memory and 2.2 h of CPU
    /// (67 min on 2 threads)`.
    pub fn describe(&self, threads: Option<usize>) -> String {
        match threads {
            Some(n) if n > 1 => {
                format!("{self} ({} on {n} threads)", duration(self.wall_seconds(n)))
            }
            _ => self.to_string(),
        }
    }
}

impl fmt::Display for EvaluationCost {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} task points, about {} of memory and {} of CPU",
            self.task_points,
            bytes(self.bytes),
            duration(self.cpu_seconds)
        )
    }
}

/// `640 MB`, `32 GB`: two significant figures at most, decimal units.
fn bytes(b: u64) -> String {
    let b = b as f64;
    let (value, unit) = if b >= 1e9 {
        (b / 1e9, "GB")
    } else if b >= 1e6 {
        (b / 1e6, "MB")
    } else {
        (b / 1e3, "kB")
    };
    if value >= 10.0 {
        format!("{value:.0} {unit}")
    } else {
        format!("{value:.1} {unit}")
    }
}

/// `0.4 s`, `12 s`, `5.2 min`, `67 min`, `5.6 h`, `3.1 days`.
fn duration(s: f64) -> String {
    if s < 10.0 {
        format!("{s:.1} s")
    } else if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 600.0 {
        format!("{:.1} min", s / 60.0)
    } else if s < 7200.0 {
        format!("{:.0} min", s / 60.0)
    } else if s < 2.0 * 86400.0 {
        format!("{:.1} h", s / 3600.0)
    } else {
        format!("{:.1} days", s / 86400.0)
    }
}

/// How one front end bounds an evaluation's cost and says so.
#[derive(Debug, Clone, Copy)]
pub struct CostBound<'a> {
    /// The most task points allowed.
    pub max_points: u64,
    /// The fields' table in messages: `estimator.`, `--` for command-line
    /// flags, empty for keyword arguments.
    pub prefix: &'a str,
    /// How the user raises the bound (`--max-points N`), when they can.
    pub raise_with: Option<&'a str>,
    /// The threads the evaluation will run on, when known (for the time).
    pub threads: Option<usize>,
}

fn too_large(
    field: &str,
    got: impl std::fmt::Display,
    max: impl std::fmt::Display,
    what: &str,
) -> SpecError {
    SpecError::field(field, format!("must be at most {max} ({what}), got {got}"))
}

/// Checks the GA settings of a job against the bounds; `polish_max_evaluations`
/// is `None` when the polish is off (its candidates count only when it runs).
pub fn check_ga_cost(
    population: usize,
    max_generations: usize,
    stall_generations: usize,
    refine_max_evaluations: usize,
    polish_max_evaluations: Option<usize>,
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
    let polish = polish_max_evaluations.unwrap_or(0);
    let total = (population as u64)
        .saturating_mul(max_generations as u64)
        .saturating_add(refine_max_evaluations as u64)
        .saturating_add(polish as u64);
    if total > EVALUATIONS_MAX {
        let (terms, values) = match polish_max_evaluations {
            Some(p) => (
                " + polish_max_evaluations",
                format!("{refine_max_evaluations} + {p}"),
            ),
            None => ("", refine_max_evaluations.to_string()),
        };
        return Err(SpecError::field(
            "ga.max_generations",
            format!(
                "population x max_generations + refine_max_evaluations{terms} must be at most \
                 {EVALUATIONS_MAX} evaluations, got {population} x {max_generations} + \
                 {values} = {total}"
            ),
        ));
    }
    Ok(())
}

/// Checks the estimator settings of one evaluation of a `joints`-joint
/// `task` robot against `bound`: orientations, then task points. Returns the
/// estimated cost; the refusal gives it (points, memory, time) and the way
/// to a cheaper evaluation or to a larger bound, on one line.
pub fn check_evaluation_cost(
    task: TaskKind,
    joints: usize,
    settings: &EstimatorSettings,
    bound: &CostBound<'_>,
) -> Result<EvaluationCost, SpecError> {
    let prefix = bound.prefix;
    if task.has_orientation() && settings.orientations > ORIENTATIONS_MAX {
        return Err(too_large(
            &format!("{prefix}orientations"),
            settings.orientations,
            ORIENTATIONS_MAX,
            "orientation samples per cell",
        ));
    }
    let cost = EvaluationCost::estimate(task, joints, settings);
    if cost.task_points > bound.max_points {
        let settings_text = if task.has_orientation() {
            format!(
                "grid {} and {} orientations give",
                settings.grid, settings.orientations
            )
        } else {
            format!("grid {} gives", settings.grid)
        };
        let fewer = if task.has_orientation() {
            "a coarser grid or fewer orientations"
        } else {
            "a coarser grid"
        };
        let raise = bound
            .raise_with
            .map_or(String::new(), |r| format!(", or {r} to allow more"));
        return Err(SpecError::field(
            format!("{prefix}grid"),
            format!(
                "{settings_text} a {task} arm {}; at most {} task points are allowed \
                 ({fewer}{raise})",
                cost.describe(bound.threads),
                bound.max_points
            ),
        ));
    }
    Ok(cost)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job_bound() -> CostBound<'static> {
        CostBound {
            max_points: JOB_TASK_POINTS_MAX,
            prefix: "estimator.",
            raise_with: None,
            threads: None,
        }
    }

    fn spatial_position(grid: f64) -> EstimatorSettings {
        EstimatorSettings {
            grid,
            ..EstimatorSettings::for_task(TaskKind::SpatialPosition)
        }
    }

    #[test]
    fn the_cost_is_points_times_the_per_point_memory_and_time() {
        // T1 at the default grid: n = 25, 2 n^2 = 1,250 half-plane cells.
        let c = EvaluationCost::estimate(TaskKind::SpatialPosition, 4, &spatial_position(0.04));
        assert_eq!(c.task_points, 1250);
        assert_eq!(c.bytes, 1250 * BYTES_PER_TASK_POINT);
        assert!((c.cpu_seconds - 1250.0 * 40e-6).abs() < 1e-12);
        // A second degree of redundancy costs more per point.
        let s5 = EvaluationCost::estimate(TaskKind::SpatialPosition, 5, &spatial_position(0.04));
        assert_eq!(s5.task_points, 1250);
        assert!(s5.cpu_seconds > 10.0 * c.cpu_seconds);
        assert_eq!(c.wall_seconds(2), c.cpu_seconds / 2.0);
    }

    #[test]
    fn a_grid_of_two_hundred_million_points_is_refused_with_its_cost_and_the_flag() {
        let bound = CostBound {
            max_points: EVALUATION_TASK_POINTS_MAX,
            prefix: "--",
            raise_with: Some("--max-points N"),
            threads: Some(2),
        };
        let e = check_evaluation_cost(
            TaskKind::SpatialPosition,
            4,
            &spatial_position(0.0001),
            &bound,
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "--grid: grid 0.0001 gives a spatial-position arm 200000000 task points, about 32 GB \
             of memory and 2.2 h of CPU (67 min on 2 threads); at most 4000000 task points are \
             allowed (a coarser grid, or --max-points N to allow more)"
        );
        // A bound the user raised lets it through, and returns the same cost.
        let raised = CostBound {
            max_points: 200_000_000,
            ..bound
        };
        let c = check_evaluation_cost(
            TaskKind::SpatialPosition,
            4,
            &spatial_position(0.0001),
            &raised,
        )
        .unwrap();
        assert_eq!(
            c,
            EvaluationCost::estimate(TaskKind::SpatialPosition, 4, &spatial_position(0.0001))
        );
    }

    #[test]
    fn sizes_and_durations_read_in_their_own_units() {
        assert_eq!(bytes(640_000_000), "640 MB");
        assert_eq!(bytes(32_000_000_000), "32 GB");
        assert_eq!(bytes(200_000), "200 kB");
        assert_eq!(bytes(1_500_000), "1.5 MB");
        assert_eq!(duration(0.125), "0.1 s");
        assert_eq!(duration(45.0), "45 s");
        assert_eq!(duration(312.0), "5.2 min");
        assert_eq!(duration(4000.0), "67 min");
        assert_eq!(duration(20_000.0), "5.6 h");
        assert_eq!(duration(3.0 * 86400.0), "3.0 days");
    }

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
            check_evaluation_cost(task, 7, &s, &job_bound()).unwrap();
        }
        check_ga_cost(600, 300, 60, 2000, Some(8000)).unwrap();
    }

    #[test]
    fn a_billion_chromosomes_is_refused_naming_the_field_and_the_bound() {
        let e = check_ga_cost(1_000_000_000, 100, 20, 200, None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "ga.population: must be at most 20000 (chromosomes per generation), got 1000000000"
        );
        let e = check_ga_cost(20_000, 100_000, 20, 200, None).unwrap_err();
        assert_eq!(e.field_path(), Some("ga.max_generations"));
        assert!(
            e.to_string().contains("at most 20000000 evaluations"),
            "{e}"
        );
        // The polish's candidates count when it is on: one over the bound.
        check_ga_cost(20_000, 999, 20, 0, Some(20_000)).unwrap();
        let e = check_ga_cost(20_000, 999, 20, 0, Some(20_001)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "ga.max_generations: population x max_generations + refine_max_evaluations + \
             polish_max_evaluations must be at most 20000000 evaluations, got 20000 x 999 + \
             0 + 20001 = 20000001"
        );
        check_ga_cost(20_000, 999, 20, 0, None).unwrap();
    }

    #[test]
    fn a_fine_spatial_pose_grid_is_refused_with_its_task_points() {
        let s = EstimatorSettings {
            grid: 0.0001,
            orientations: 200,
            orientation_seed: 0,
            grid_shift: [0.0, 0.0],
        };
        let e = check_evaluation_cost(TaskKind::SpatialPose, 7, &s, &job_bound()).unwrap_err();
        assert_eq!(e.field_path(), Some("estimator.grid"));
        assert!(e.to_string().contains("40000000000 task points"), "{e}");
    }
}
