//! `ftw convergence`: the estimate over a sequence of grids, as the Markdown
//! table of docs/validation.md.

use crate::evaluate::settings;
use crate::{load, short, shown, sig, with_threads, EstimatorArgs};
use anyhow::Context;
use ftw_workspace::WorkspaceEstimate;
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

/// One row of the table.
struct Row {
    estimate: WorkspaceEstimate,
    seconds: f64,
    /// Boundary-located S_F and its time, with `--refined`.
    refined: Option<(f64, f64)>,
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
    let mut rows = Vec::with_capacity(args.grids.len());
    for &grid in &args.grids {
        let s = settings(&spec, Some(grid), args.estimator.orientations).map_err(|e| match e {
            ftw_spec::SpecError::Field { field, reason, .. } if field == "--grid" => {
                anyhow::anyhow!("--grids: {reason}")
            }
            other => other.into(),
        })?;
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
        rows.push(Row {
            estimate,
            seconds,
            refined,
        });
    }

    let units = spec.robot.task().size_units();
    let mut header = vec![
        "grid".to_string(),
        "cell side (m)".to_string(),
        "cells".to_string(),
        format!("S_F ({units})"),
        format!("S_0max ({units})"),
        "ratio".to_string(),
    ];
    if let Some(r) = args.reference {
        header.push(format!("error vs {}", short(r, 6)));
    }
    header.push("seconds".to_string());
    if args.refined {
        header.push(format!("S_F located ({units})"));
        if let Some(r) = args.reference {
            header.push(format!("located error vs {}", short(r, 6)));
        }
        header.push("located seconds".to_string());
    }
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|row| {
            let e = &row.estimate;
            let mut cells = vec![
                format!("{}", e.grid),
                short(e.cell_side, 6),
                e.cells.to_string(),
                sig(e.s_f, 6),
                sig(e.s_0max, 6),
                format!("{:.2}%", 100.0 * e.ratio),
            ];
            if let Some(r) = args.reference {
                cells.push(format!("{:+.2}%", 100.0 * (e.s_f - r) / r));
            }
            cells.push(short(row.seconds, 2));
            if let Some((s_f, seconds)) = row.refined {
                cells.push(sig(s_f, 6));
                if let Some(r) = args.reference {
                    cells.push(format!("{:+.2}%", 100.0 * (s_f - r) / r));
                }
                cells.push(short(seconds, 2));
            }
            cells
        })
        .collect();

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
    write_table(&mut out, &header, &body)?;
    out.flush()?;
    Ok(())
}

/// A Markdown table with padded columns: text left, numbers right aligned.
fn write_table(
    out: &mut impl Write,
    header: &[String],
    body: &[Vec<String>],
) -> std::io::Result<()> {
    let widths: Vec<usize> = (0..header.len())
        .map(|c| {
            body.iter()
                .map(|r| r[c].len())
                .chain([header[c].len(), 3])
                .max()
                .unwrap_or(3)
        })
        .collect();
    let line = |cells: Vec<String>| format!("| {} |", cells.join(" | "));
    writeln!(
        out,
        "{}",
        line(
            header
                .iter()
                .zip(&widths)
                .map(|(h, &w)| format!("{h:<w$}"))
                .collect()
        )
    )?;
    writeln!(
        out,
        "{}",
        line(
            widths
                .iter()
                .map(|&w| format!("{}:", "-".repeat(w - 1)))
                .collect()
        )
    )?;
    for row in body {
        writeln!(
            out,
            "{}",
            line(
                row.iter()
                    .zip(&widths)
                    .map(|(c, &w)| format!("{c:>w$}"))
                    .collect()
            )
        )?;
    }
    Ok(())
}
