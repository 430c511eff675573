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

/// The size of a chart and of its text.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChartLayout {
    /// Width and height in SVG units.
    pub size: (u32, u32),
    /// Caption font size, in SVG units.
    pub caption: u32,
    /// Tick labels, axis descriptions and legend, in SVG units.
    pub text: u32,
}

impl ChartLayout {
    /// The result files' layout (`convergence.svg`): 900 x 560 for a page
    /// or a report.
    pub const FILE: ChartLayout = ChartLayout {
        size: (900, 560),
        caption: 20,
        text: 12,
    };
    /// A chart on a screen from a phone's width up (the dashboard): 600 x
    /// 380 with text of size 22, which plotters writes as `font-size`
    /// 22 / 1.24 = 17.7 units, so that scaled to the 358 CSS px a 390 px
    /// phone leaves it, the text is still 17.7 x 358 / 600 = 10.6 px.
    pub const SCREEN: ChartLayout = ChartLayout {
        size: (600, 380),
        caption: 23,
        text: 22,
    };
}

/// Best and mean fitness per generation of one run, as SVG text (the
/// `convergence.svg` of a design).
pub fn convergence_svg(
    title: &str,
    history: &[GenerationStats],
) -> Result<String, Box<dyn std::error::Error>> {
    convergence_chart(
        title,
        ChartLayout::FILE,
        &[Series {
            best_label: "best".into(),
            mean_label: "mean".into(),
            history,
        }],
    )
}

/// Best (solid) and mean (faded) fitness per generation of one or more runs,
/// one colour per run, as SVG text, drawn at `layout`. The x axis counts
/// generations from 1, as every progress display does (`generation 3 of
/// 10` is the third finished generation; [`GenerationStats::generation`]
/// counts from 0).
pub fn convergence_chart(
    title: &str,
    layout: ChartLayout,
    runs: &[Series<'_>],
) -> Result<String, Box<dyn std::error::Error>> {
    const COLOURS: [RGBColor; 4] = [BLUE, RED, GREEN, MAGENTA];
    let all = || runs.iter().flat_map(|r| r.history.iter());
    let last = all().map(|s| s.generation + 1).max().unwrap_or(2).max(2);
    // In percent, as every front end writes a ratio (`ftw_report::percent`).
    let top = all()
        .map(|s| 100.0 * s.best)
        .fold(0.0f64, f64::max)
        .max(1e-4)
        * 1.1;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, layout.size).into_drawing_area();
        root.fill(&WHITE)?;
        let text = ("sans-serif", layout.text);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", layout.caption))
            .margin(16)
            .x_label_area_size(layout.text * 3 + 4)
            .y_label_area_size(layout.text * 5 + 4)
            .build_cartesian_2d(1u64..last, 0.0..top)?;
        chart
            .configure_mesh()
            .label_style(text)
            .axis_desc_style(text)
            .x_labels(if layout.size.0 < 700 { 6 } else { 10 })
            .x_desc("generation")
            .y_desc("search fitness S_F / S_0max, % (job grid)")
            .draw()?;
        for (i, run) in runs.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            chart
                .draw_series(LineSeries::new(
                    run.history
                        .iter()
                        .map(|s| (s.generation + 1, 100.0 * s.best)),
                    colour.stroke_width(2),
                ))?
                .label(run.best_label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart
                .draw_series(LineSeries::new(
                    run.history
                        .iter()
                        .map(|s| (s.generation + 1, 100.0 * s.mean)),
                    colour.mix(0.5).stroke_width(1),
                ))?
                .label(run.mean_label.as_str())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.mix(0.5)));
        }
        chart
            .configure_series_labels()
            .label_font(text)
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }
    Ok(svg)
}
