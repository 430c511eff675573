//! Convergence charts: best and mean fitness per generation of one or more
//! GA runs, as SVG text.
//!
//! [`convergence_svg`] is the `convergence.svg` of a design (one run);
//! [`convergence_chart`] draws several runs in one chart (the seed study's
//! seeded and random runs). The key decision: the chart is returned as text,
//! not written, so the embedded designer and the farm produce the same bytes.

use ftw_designer::GenerationStats;
use plotters::prelude::*;

/// One run's curves on a convergence plot.
pub struct Series<'a> {
    /// Legend of the best-fitness curve.
    pub best_label: String,
    /// Legend of the mean-fitness curve.
    pub mean_label: String,
    /// Best and mean fitness per generation.
    pub history: &'a [GenerationStats],
}

/// Best and mean fitness per generation of one run, as SVG text (the
/// `convergence.svg` of a design).
pub fn convergence_svg(
    title: &str,
    history: &[GenerationStats],
) -> Result<String, Box<dyn std::error::Error>> {
    convergence_chart(
        title,
        &[Series {
            best_label: "best".into(),
            mean_label: "mean".into(),
            history,
        }],
    )
}

/// Best (solid) and mean (faded) fitness per generation of one or more runs,
/// one colour per run, as SVG text.
pub fn convergence_chart(
    title: &str,
    runs: &[Series<'_>],
) -> Result<String, Box<dyn std::error::Error>> {
    const COLOURS: [RGBColor; 4] = [BLUE, RED, GREEN, MAGENTA];
    let all = || runs.iter().flat_map(|r| r.history.iter());
    let last = all().map(|s| s.generation).max().unwrap_or(1).max(1);
    let top = all().map(|s| s.best).fold(0.0f64, f64::max).max(1e-6) * 1.1;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 560)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(0u64..last, 0.0..top)?;
        chart
            .configure_mesh()
            .x_desc("generation")
            .y_desc("search fitness S_F / S_0max (job grid)")
            .draw()?;
        for (i, run) in runs.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(
                    run.history.iter().map(|s| (s.generation, s.best)),
                    colour.stroke_width(2),
                ))?
                .label(run.best_label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart
                .draw_series(LineSeries::new(
                    run.history.iter().map(|s| (s.generation, s.mean)),
                    colour.mix(0.5).stroke_width(1),
                ))?
                .label(run.mean_label.as_str())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.mix(0.5)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }
    Ok(svg)
}
