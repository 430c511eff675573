//! `ftw convergence`: the estimate over a sequence of grids, as the Markdown
//! table of docs/validation.md. This file runs and times the estimates; the
//! table is `ftw_report::ConvergenceTable`.

use crate::evaluate::settings;
use crate::shared::{load, shown, with_threads, EstimatorArgs};
use anyhow::Context;
use ftw_report::{ConvergenceRow, ConvergenceTable};
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `ftw convergence`.
#[derive(Debug, clap::Args)]
pub struct ConvergenceArgs {
    /// The robot file (TOML, or JSON by extension or content).
    #[arg(value_name = "ROBOT.toml")]
    robot: PathBuf,
    /// Grids (cell side as a fraction of the reach), comma separated, coarse first.
    #[arg(
        long,
        value_name = "G,G,...",
        value_delimiter = ',',
        default_value = "0.04,0.02,0.01,0.005,0.001"
    )]
    grids: Vec<f64>,
    #[command(flatten)]
    estimator: EstimatorArgs,
    /// The exact or reference S_F: adds a column with the relative error.
    #[arg(long, value_name = "VALUE")]
    reference: Option<f64>,
    /// Adds the boundary-located quadrature (planar tasks): S_F with the
    /// W_F boundary found inside the cells it crosses, and its time.
    #[arg(long)]
    refined: bool,
}

/// Runs `ftw convergence`.
pub fn run(args: &ConvergenceArgs) -> anyhow::Result<()> {
    let spec = load(&args.robot)?;
    if let Some(r) = args.reference {
        if !(r.is_finite() && r > 0.0) {
            anyhow::bail!("--reference: must be a finite positive number, got {r}");
        }
    }
    let file = shown(&args.robot);
    // Every grid's settings and cost are checked before the first runs.
    let mut checked = Vec::with_capacity(args.grids.len());
    for &grid in &args.grids {
        let as_grids = |e: ftw_spec::SpecError| match e {
            ftw_spec::SpecError::Field { field, reason, .. } if field == "--grid" => {
                anyhow::anyhow!("{file}: --grids: {reason}")
            }
            other => other.in_file(&file).into(),
        };
        let s = settings(&spec, Some(grid), args.estimator.orientations).map_err(as_grids)?;
        args.estimator.check_cost(&spec, &s).map_err(as_grids)?;
        checked.push(s);
    }
    let mut rows = Vec::with_capacity(args.grids.len());
    for s in checked {
        let grid = s.grid;
        let start = Instant::now();
        let estimate = with_threads(args.estimator.threads, || {
            ftw_workspace::estimate(&spec.robot, &s)
        })?
        .with_context(|| file.clone())?;
        let seconds = start.elapsed().as_secs_f64();
        tracing::info!(grid, seconds, s_f = estimate.s_f, "grid done");
        let refined = if args.refined {
            let start = Instant::now();
            let r = with_threads(args.estimator.threads, || {
                ftw_workspace::estimate_refined(&spec.robot, &s)
            })?
            .with_context(|| format!("{file}: --refined"))?;
            Some((r.s_f, start.elapsed().as_secs_f64()))
        } else {
            None
        };
        rows.push(ConvergenceRow {
            estimate,
            seconds,
            refined,
        });
    }

    let units = spec.robot.task().size_units();
    let table = ConvergenceTable::new(units, args.reference, args.refined, &rows);

    let mut out = std::io::stdout().lock();
    let name = spec
        .name
        .as_deref()
        .map(|n| format!("{n} ({file})"))
        .unwrap_or(file);
    let orientations = rows
        .first()
        .map_or(spec.settings.orientations, |r| r.estimate.orientations);
    write!(
        out,
        "{name}: {}, {} joints",
        spec.robot.task(),
        spec.robot.dof()
    )?;
    if spec.robot.task().has_orientation() {
        write!(out, ", {orientations} orientations per cell")?;
    }
    writeln!(out, "; ftw {}", env!("CARGO_PKG_VERSION"))?;
    writeln!(out)?;
    table.write_markdown(&mut out)?;
    out.flush()?;
    Ok(())
}
