//! Plots (plotters, bitmap backend, the bundled DejaVu Sans font; no system libraries).

use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

/// Registers the bundled font as "sans-serif" (once).
pub(crate) fn font() {
    FONT.call_once(|| {
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../../assets/fonts/DejaVuSans.ttf"),
        )
        .map_err(|_| ())
        .expect("the bundled font is valid");
    });
}

type PlotResult = Result<(), Box<dyn std::error::Error>>;

/// One named series of (x, y) points.
pub struct Series<'a> {
    pub name: &'a str,
    pub points: Vec<(f64, f64)>,
    pub color: RGBColor,
    pub line: bool,
    /// A label per point, written beside it (empty: none).
    pub labels: &'a [String],
}

/// A log–log (or lin–log) scatter/line plot written as PNG.
pub fn xy_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log_x: bool,
) -> PlotResult {
    font();
    let root = BitMapBackend::new(path, (720, 440)).into_drawing_area();
    root.fill(&WHITE)?;
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|(x, y)| x.is_finite() && y.is_finite() && *y > 0.0 && (!log_x || *x > 0.0))
        .collect();
    let (x0, x1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
        (a.0.min(p.0), a.1.max(p.0))
    });
    let (y0, y1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
        (a.0.min(p.1), a.1.max(p.1))
    });
    let (x0, x1) = if x0.is_finite() {
        (x0, x1.max(x0 * 1.01 + 1e-12))
    } else {
        (1.0, 10.0)
    };
    let (y0, y1) = if y0.is_finite() {
        (y0, y1.max(y0 * 1.01))
    } else {
        (0.1, 1.0)
    };
    let (xl, xh) = if log_x {
        (x0 / 1.5, x1 * 1.5)
    } else {
        (x0 - 0.05 * (x1 - x0) - 0.5, x1 + 0.05 * (x1 - x0) + 0.5)
    };
    let mut builder = ChartBuilder::on(&root);
    let chart = builder
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(64);
    macro_rules! draw {
        ($chart:expr) => {{
            let mut c = $chart;
            c.configure_mesh()
                .x_desc(x_label)
                .y_desc(y_label)
                .x_label_formatter(&|v| tick(*v))
                .y_label_formatter(&|v| tick(*v))
                .label_style(("sans-serif", 13))
                .draw()?;
            for s in series {
                let p: Vec<(f64, f64)> = s
                    .points
                    .iter()
                    .copied()
                    .filter(|(x, y)| {
                        x.is_finite() && y.is_finite() && *y > 0.0 && (!log_x || *x > 0.0)
                    })
                    .collect();
                let color = s.color;
                if s.line {
                    c.draw_series(LineSeries::new(p.clone(), color.stroke_width(2)))?;
                }
                c.draw_series(p.iter().map(|&q| Circle::new(q, 4, color.filled())))?
                    .label(s.name)
                    .legend(move |(x, y)| Circle::new((x + 8, y), 4, color.filled()));
                // Labels beside their points (the same filter as the points, pairwise).
                let labelled = s.points.iter().zip(s.labels).filter(|((x, y), _)| {
                    x.is_finite() && y.is_finite() && *y > 0.0 && (!log_x || *x > 0.0)
                });
                c.draw_series(labelled.map(|(&q, text)| {
                    EmptyElement::at(q)
                        + Text::new(
                            text.clone(),
                            (6, -4),
                            ("sans-serif", 11).into_font().color(&color),
                        )
                }))?;
            }
            c.configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .position(SeriesLabelPosition::UpperRight)
                .draw()?;
        }};
    }
    if log_x {
        draw!(chart.build_cartesian_2d((xl..xh).log_scale(), (y0 / 1.5..y1 * 1.5).log_scale())?);
    } else {
        draw!(chart.build_cartesian_2d(xl..xh, (y0 / 1.5..y1 * 1.5).log_scale())?);
    }
    root.present()?;
    Ok(())
}

/// A tick label: plain for moderate magnitudes, scientific otherwise.
fn tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-2..1e4).contains(&a) {
        format!("{v:.0e}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// A horizontal colour bar for a heatmap scale `[0, max]` with its unit.
pub fn colour_bar(path: &Path, max: f64, unit: &str) -> PlotResult {
    font();
    let root = BitMapBackend::new(path, (420, 70)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .margin(8)
        .x_label_area_size(28)
        .build_cartesian_2d(0.0..max, 0.0..1.0)?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .disable_x_mesh()
        .y_labels(0)
        .x_desc(unit)
        .label_style(("sans-serif", 12))
        .draw()?;
    let n = 200;
    chart.draw_series((0..n).map(|i| {
        let a = max * i as f64 / n as f64;
        let b = max * (i + 1) as f64 / n as f64;
        let c = super::images::viridis((i as f64 + 0.5) / n as f64);
        Rectangle::new([(a, 0.0), (b, 1.0)], RGBColor(c[0], c[1], c[2]).filled())
    }))?;
    root.present()?;
    Ok(())
}
