//! What several commands share: the estimator's options, the thread pool
//! they run on, and how a file is loaded, named in messages and written.

use anyhow::Context;
use clap::Args;
use std::path::Path;

/// Options shared by the commands that run the estimator.
#[derive(Debug, Args)]
pub(crate) struct EstimatorArgs {
    /// Orientation samples per cell for pose tasks (default: the robot file's
    /// `[estimator]` value, else 25 planar / 200 spatial).
    #[arg(long, value_name = "N")]
    pub(crate) orientations: Option<usize>,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub(crate) threads: Option<u16>,
    /// Refuse an evaluation of more task points than this, before it starts
    /// (default 4000000, about 640 MB; each point holds about 160 bytes).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub(crate) max_points: Option<u64>,
}

impl EstimatorArgs {
    /// The threads an evaluation will run on.
    pub(crate) fn thread_count(&self) -> usize {
        self.threads
            .map_or_else(rayon::current_num_threads, usize::from)
    }

    /// Checks what one evaluation of `spec` under `settings` will cost
    /// against `--max-points` (ftw-spec's one estimate, the farm's too);
    /// the refusal gives the points, memory and time and the flag.
    pub(crate) fn check_cost(
        &self,
        spec: &ftw_spec::RobotSpec,
        settings: &ftw_workspace::EstimatorSettings,
    ) -> Result<ftw_spec::EvaluationCost, ftw_spec::SpecError> {
        ftw_spec::check_evaluation_cost(
            spec.robot.task(),
            spec.robot.dof(),
            settings,
            &ftw_spec::CostBound {
                max_points: self
                    .max_points
                    .unwrap_or(ftw_spec::EVALUATION_TASK_POINTS_MAX),
                prefix: "--",
                raise_with: Some("--max-points N"),
                threads: Some(self.thread_count()),
            },
        )
    }
}

/// Runs `f` on a pool of `threads` workers, or on rayon's global pool.
pub(crate) fn with_threads<T: Send>(
    threads: Option<u16>,
    f: impl FnOnce() -> T + Send,
) -> anyhow::Result<T> {
    match threads {
        None => Ok(f()),
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(usize::from(n))
                .build()
                .map_err(|e| anyhow::anyhow!("--threads: cannot start {n} threads: {e}"))?;
            Ok(pool.install(f))
        }
    }
}

/// A robot file path as the user wrote it, for messages.
pub(crate) fn shown(path: &Path) -> String {
    path.display().to_string()
}

/// Loads and validates a robot file; the error names the file and the field.
pub(crate) fn load(path: &Path) -> anyhow::Result<ftw_spec::RobotSpec> {
    let spec = ftw_spec::load(path)?;
    tracing::info!(
        file = %shown(path),
        task = %spec.robot.task(),
        joints = spec.robot.dof(),
        reach = spec.robot.reach(),
        "loaded robot"
    );
    Ok(spec)
}

/// The task kinds, for messages.
const TASKS: &str = "planar-position, planar-pose, spatial-position or spatial-pose";

/// Loads a robot file, or a URDF serial chain (a `.urdf` name, or XML with
/// a `<robot` element) for the task `--task` names: a URDF has no task, a
/// robot file has its own, so `--task` is required for the one and refused
/// for the other.
pub(crate) fn load_robot(path: &Path, task: Option<&str>) -> anyhow::Result<ftw_spec::RobotSpec> {
    let file = shown(path);
    let urdf = std::fs::read_to_string(path)
        .map(|text| ftw_spec::is_urdf(path, &text))
        .unwrap_or(false);
    if !urdf {
        if task.is_some() {
            anyhow::bail!(
                "--task: only for a URDF, which names no task; {file} is a robot file, whose `task` field says it"
            );
        }
        return load(path);
    }
    let Some(task) = task else {
        anyhow::bail!("{file}: a URDF names no task: add --task KIND, KIND one of {TASKS}");
    };
    let task: ftw_kinematics::TaskKind = task
        .parse()
        .map_err(|_| anyhow::anyhow!("--task: must be {TASKS}, got {task:?}"))?;
    let robot = ftw_spec::load_urdf(path, task)?;
    tracing::info!(
        file = %file,
        task = %task,
        joints = robot.spec.robot.dof(),
        reach = robot.spec.robot.reach(),
        "loaded URDF"
    );
    Ok(robot.spec)
}

/// Writes `text` to `path`; the error names the file.
pub(crate) fn write(path: &Path, text: String) -> anyhow::Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}
