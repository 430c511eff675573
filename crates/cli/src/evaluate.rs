//! `ftw evaluate`: one estimate of `S_F`, `S_0max` and their ratio.

use crate::progress::point_progress;
use crate::shared::{load_robot, shown, with_threads, EstimatorArgs};
use anyhow::{bail, Context};
use ftw_report::{short, sig, EvaluationReport};
use ftw_spec::{check_settings, RobotSpec, SpecError};
use ftw_workspace::{EstimatorSettings, WorkspaceEstimate, WorkspaceMap};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Arguments of `ftw evaluate`.
#[derive(Debug, clap::Args)]
pub struct EvaluateArgs {
    /// The robot file (TOML, or JSON by extension or content), or a URDF
    /// serial chain of revolute joints (`.urdf`, or XML with `<robot>`).
    #[arg(value_name = "ROBOT.toml")]
    robot: PathBuf,
    /// The task of a URDF, which names none: planar-position, planar-pose,
    /// spatial-position or spatial-pose (a robot file has its own `task`).
    #[arg(long, value_name = "KIND")]
    task: Option<String>,
    /// Cell side as a fraction of the reach (default: the robot file's
    /// `[estimator]` value, else 0.04).
    #[arg(long, value_name = "G")]
    grid: Option<f64>,
    #[command(flatten)]
    estimator: EstimatorArgs,
    /// Seed of the orientation samples of pose tasks (default: the robot
    /// file's `[estimator] orientation_seed`, else 0): a design checked on
    /// orientations its search never saw.
    #[arg(long, value_name = "N")]
    orientation_seed: Option<u64>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Also draw the workspaces (planar: top views; spatial: r-z cross-sections) to this SVG file.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    /// Also report where the time goes (spatial tasks): cells, manifolds,
    /// rows solved, time in pre-images and in the conditions, measured in the same evaluation (CPU seconds over its threads).
    #[arg(long)]
    cost: bool,
}

/// The robot file's settings with the command-line flags on top, checked.
pub fn settings(
    spec: &RobotSpec,
    grid: Option<f64>,
    orientations: Option<usize>,
) -> Result<EstimatorSettings, SpecError> {
    let mut s = spec.settings;
    if let Some(g) = grid {
        s.grid = g;
    }
    if let Some(o) = orientations {
        s.orientations = o;
    }
    check_settings(&s, "--")?;
    Ok(s)
}

/// Fails early, before the computation, for a plot that cannot be written.
/// Every task kind can be drawn (planar: top views, spatial: half-plane
/// cross-sections), so only the file name is checked.
fn check_plottable(path: &Path) -> anyhow::Result<()> {
    if path.as_os_str().is_empty() {
        bail!("--plot: the file name is empty");
    }
    Ok(())
}

/// Draws the workspace figure of `map` (ftw-report) and writes it to `path`.
fn write_plot(path: &Path, spec: &RobotSpec, map: &WorkspaceMap) -> anyhow::Result<()> {
    let svg = ftw_report::workspace_svg(spec, map)?;
    std::fs::write(path, svg).with_context(|| "cannot write the file".to_string())?;
    Ok(())
}

/// Runs `ftw evaluate`.
pub fn run(args: &EvaluateArgs) -> anyhow::Result<()> {
    let spec = load_robot(&args.robot, args.task.as_deref())?;
    let mut settings = settings(&spec, args.grid, args.estimator.orientations)?;
    if let Some(seed) = args.orientation_seed {
        settings.orientation_seed = seed;
    }
    let file = shown(&args.robot);
    // Before anything is allocated: a grid inside its range can still ask
    // for more memory than the machine has.
    let expected = args
        .estimator
        .check_cost(&spec, &settings)
        .map_err(|e| e.in_file(&file))?;
    tracing::info!(
        task_points = expected.task_points,
        bytes = expected.bytes,
        cpu_seconds = expected.cpu_seconds,
        "estimated cost"
    );
    if let Some(path) = &args.plot {
        // Fail before the computation, not after it.
        check_plottable(path)?;
    }
    let keep_map = args.plot.is_some();
    let start = Instant::now();
    // A progress line once it has run a few seconds (not with --cost, whose
    // measured evaluation has no counter).
    let watched = (!args.cost).then_some(expected.task_points);
    let (result, threads) = point_progress(watched, |done| {
        with_threads(args.estimator.threads, || {
            // With --cost, the one evaluation also measures where its time goes.
            let result = if args.cost {
                ftw_workspace::workspace_map_with_cost(&spec.robot, &settings, keep_map)
                    .map(|(m, c)| (m.estimate.clone(), keep_map.then_some(m), Some(c)))
                    .with_context(|| format!("{file}: --cost"))
            } else {
                let never = AtomicBool::new(false);
                ftw_workspace::workspace_map_watched(&spec.robot, &settings, keep_map, &never, done)
                    .map(|m| (m.estimate.clone(), keep_map.then_some(m), None))
                    .with_context(|| file.clone())
            };
            (result, rayon::current_num_threads())
        })
    })?;
    let (estimate, map, cost) = result?;
    let seconds = start.elapsed().as_secs_f64();
    tracing::info!(
        seconds,
        s_f = estimate.s_f,
        s_0max = estimate.s_0max,
        "estimate done"
    );

    if let (Some(path), Some(map)) = (&args.plot, &map) {
        write_plot(path, &spec, map).with_context(|| format!("--plot: {}", path.display()))?;
        tracing::info!(file = %path.display(), "plot written");
    }

    let mut out = std::io::stdout().lock();
    if args.json {
        let mut report = EvaluationReport::new(file, &spec, &estimate, settings, seconds, threads);
        report.plot = args.plot.as_ref().map(|p| p.display().to_string());
        report.cost = cost;
        serde_json::to_writer_pretty(&mut out, &report)?;
        writeln!(out)?;
    } else {
        print_text(
            &mut out, &file, &spec, &estimate, &settings, seconds, threads,
        )?;
        if let Some(path) = &args.plot {
            writeln!(out, "{:<13}{}", "plot", path.display())?;
        }
        if let Some(c) = &cost {
            let total = c.seconds_preimages + c.seconds_conditions;
            writeln!(
                out,
                "{:<13}{} task points, {} within reach, {} reachable, {} failure tolerant",
                "cost", c.task_points, c.within_reach, c.reachable, c.tolerant
            )?;
            writeln!(
                out,
                "{:<13}{} manifolds, {} rows solved + {} built on the fly, {} configurations, {} full graphs",
                "", c.manifolds, c.rows_solved, c.extra_rows, c.vertices, c.graphs
            )?;
            writeln!(
                out,
                "{:<13}{:.4} s on {threads} threads (CPU): pre-images {:.0}%, conditions {:.0}%",
                "",
                total,
                100.0 * c.seconds_preimages / total.max(1e-300),
                100.0 * c.seconds_conditions / total.max(1e-300)
            )?;
            let k = &c.seconds_by_class;
            writeln!(
                out,
                "{:<13}by class: unreachable {:.4} s ({}), reachable without a full graph {:.4} s ({}), with one {:.4} s ({})",
                "",
                k.unreachable,
                c.within_reach - c.reachable,
                k.without_graph,
                c.reachable - c.graphs,
                k.with_graph,
                c.graphs
            )?;
        }
    }
    out.flush()?;
    Ok(())
}

fn print_text(
    out: &mut impl Write,
    file: &str,
    spec: &RobotSpec,
    e: &WorkspaceEstimate,
    settings: &EstimatorSettings,
    seconds: f64,
    threads: usize,
) -> std::io::Result<()> {
    let robot = &spec.robot;
    let name = spec
        .name
        .as_deref()
        .map(|n| format!("{n} ({file})"))
        .unwrap_or_else(|| file.to_string());
    writeln!(
        out,
        "{name}: {task}, {n} joints, DOR {dor}, reach {reach} m",
        task = robot.task(),
        n = robot.dof(),
        dor = robot.degree_of_redundancy(),
        reach = short(robot.reach(), 6),
    )?;
    for line in ftw_report::acts_as(robot) {
        writeln!(out, "{:<13}{line}", "acts as")?;
    }
    writeln!(out, "{:<13}{} {}", "S_F", sig(e.s_f, 6), e.units)?;
    writeln!(out, "{:<13}{} {}", "S_0max", sig(e.s_0max, 6), e.units)?;
    writeln!(out, "{:<13}{}", "ratio", ftw_report::percent(e.ratio))?;
    writeln!(
        out,
        "{:<13}{} of the reach (cell side {} m), {} cells",
        "grid",
        e.grid,
        short(e.cell_side, 6),
        e.cells
    )?;
    let seed = if robot.task().has_orientation() {
        format!("seed {}, ", settings.orientation_seed)
    } else {
        String::new()
    };
    writeln!(
        out,
        "{:<13}{} per cell ({seed}{} task points)",
        "orientations", e.orientations, e.task_points
    )?;
    writeln!(
        out,
        "{:<13}{} s on {} threads",
        "time",
        short(seconds, 2),
        threads
    )?;
    Ok(())
}
