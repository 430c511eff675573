//! The table of `ftw convergence`: the estimate over a sequence of grids, as
//! the Markdown tables of docs/validation.md.
//!
//! The caller runs the estimator once per grid (timing each run) and hands
//! the rows to [`ConvergenceTable::new`], which formats every cell;
//! [`ConvergenceTable::write_markdown`] pads the columns. The key decision:
//! the table lives here, with the other renderings of results, and not in
//! `ftw-workspace`, which takes data and returns data and formats nothing;
//! the command line only times the runs and prints.

use crate::number::{short, sig};
use ftw_workspace::WorkspaceEstimate;
use std::io::Write;

/// One grid's row of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvergenceRow {
    /// The estimate at this grid.
    pub estimate: WorkspaceEstimate,
    /// Seconds the estimate took.
    pub seconds: f64,
    /// Boundary-located S_F and its time, when asked for.
    pub refined: Option<(f64, f64)>,
}

/// The formatted cells of the table.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConvergenceTable {
    header: Vec<String>,
    body: Vec<Vec<String>>,
}

impl ConvergenceTable {
    /// The table of `rows` for a task measured in `units`; `reference` (the
    /// exact or reference S_F) adds relative-error columns, `refined` the
    /// columns of the boundary-located quadrature.
    pub fn new(
        units: &str,
        reference: Option<f64>,
        refined: bool,
        rows: &[ConvergenceRow],
    ) -> ConvergenceTable {
        let mut header = vec![
            "grid".to_string(),
            "cell side (m)".to_string(),
            "cells".to_string(),
            format!("S_F ({units})"),
            format!("S_0max ({units})"),
            "ratio".to_string(),
        ];
        if let Some(r) = reference {
            header.push(format!("error vs {}", short(r, 6)));
        }
        header.push("seconds".to_string());
        if refined {
            header.push(format!("S_F located ({units})"));
            if let Some(r) = reference {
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
                if let Some(r) = reference {
                    cells.push(format!("{:+.2}%", 100.0 * (e.s_f - r) / r));
                }
                cells.push(short(row.seconds, 2));
                if let Some((s_f, seconds)) = row.refined {
                    cells.push(sig(s_f, 6));
                    if let Some(r) = reference {
                        cells.push(format!("{:+.2}%", 100.0 * (s_f - r) / r));
                    }
                    cells.push(short(seconds, 2));
                }
                cells
            })
            .collect();
        ConvergenceTable { header, body }
    }

    /// Writes the table in Markdown with padded columns: text left, numbers
    /// right aligned.
    pub fn write_markdown(&self, out: &mut impl Write) -> std::io::Result<()> {
        let (header, body) = (&self.header, &self.body);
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
}
