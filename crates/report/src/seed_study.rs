//! The plots of the seed study (`ftw seed-study`): `histogram.svg`, the
//! initial fitness of the random and the seeded group, and
//! `convergence.svg`, the GA run from each.
//!
//! Both take the measurements of [`ftw_designer::seed_study`] and return SVG
//! text; the command writes the files. The key decision: the convergence plot
//! is the design's [`convergence_chart`] with two runs, so the two charts of
//! a run and of a study read alike.

use crate::convergence_chart::{convergence_chart, Series};
use ftw_designer::seed_study::{GroupStats, RunStats, Runs, HISTOGRAM_BINS as BINS};
use plotters::prelude::*;

/// Side-by-side bars of the share of each group per fitness bin of width
/// `w`; the bin left of 0 is fitness exactly 0.
pub fn histogram_svg(
    title: &str,
    random: &GroupStats,
    seeded: &GroupStats,
    w: f64,
) -> Result<String, Box<dyn std::error::Error>> {
    let share = |g: &GroupStats, k: usize| 100.0 * g.histogram[k] as f64 / g.samples as f64;
    let top = (0..=BINS)
        .flat_map(|k| [share(random, k), share(seeded, k)])
        .fold(1.0f64, f64::max)
        * 1.1;
    let caption = format!(
        "{title}: initial fitness of {} random and {} seeded chromosomes",
        random.samples, seeded.samples
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 560)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(-w..(BINS as f64) * w, 0.0..top)?;
        chart
            .configure_mesh()
            .x_desc("fitness S_F / S_0max (the bar left of 0: fitness exactly 0)")
            .y_desc("share of the group (%)")
            .draw()?;
        let bars = |g: &GroupStats, left: bool| {
            (0..=BINS)
                .map(|k| {
                    let x0 = (k as f64 - 1.0) * w + if left { 0.05 * w } else { 0.5 * w };
                    let x1 = x0 + 0.45 * w;
                    (x0, x1, share(g, k))
                })
                .collect::<Vec<_>>()
        };
        for (g, left, color, label) in [
            (random, true, RED, "random"),
            (seeded, false, BLUE, "seeded"),
        ] {
            let label = format!(
                "{label}: {:.1}% at 0, best {:.4}",
                100.0 * g.zero_share,
                g.best
            );
            chart
                .draw_series(
                    bars(g, left)
                        .into_iter()
                        .map(|(x0, x1, y)| Rectangle::new([(x0, 0.0), (x1, y)], color.filled())),
                )?
                .label(label)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.filled())
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }
    Ok(svg)
}

/// Best and mean fitness per generation of the seeded and the random run.
pub fn runs_convergence_svg(
    title: &str,
    runs: &Runs,
) -> Result<String, Box<dyn std::error::Error>> {
    let caption = format!(
        "{title}: GA from a seeded vs a random population ({})",
        runs.population
    );
    fn series<'a>(run: &'a RunStats, name: &str) -> Series<'a> {
        Series {
            best_label: format!("{name}: best ({})", crate::number::percent(run.best)),
            mean_label: format!("{name}: mean"),
            history: &run.history,
        }
    }
    convergence_chart(
        &caption,
        crate::ChartLayout::FILE,
        &[
            series(&runs.seeded, "seeded"),
            series(&runs.random, "random"),
        ],
    )
}
