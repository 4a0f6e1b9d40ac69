//! SVG plots: power-angle responses (the seed's Fig. 4.2, 4.3 style) and CCT against
//! fault location. Uses plotters' SVG backend with a bundled font (DejaVu Sans), so no
//! system fontconfig is needed.

use crate::error::IoError;
use crate::output::{rename_into_place, write_atomic};
use crate::scenario::SimResult;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

pub(crate) fn register_font() {
    FONT.call_once(|| {
        // The font is compiled in; registering it cannot fail for a valid TTF.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../assets/DejaVuSans.ttf"),
        );
    });
}

/// One curve of a line plot.
pub struct Series<'a> {
    pub label: String,
    pub x: &'a [f64],
    pub y: &'a [f64],
}

/// A line chart with a title and axis labels.
pub struct Chart<'a> {
    pub title: String,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub series: Vec<Series<'a>>,
    /// Optional horizontal reference lines (value, label).
    pub hlines: Vec<(f64, String)>,
}

const COLORS: [RGBColor; 6] = [
    RGBColor(0, 90, 181),
    RGBColor(220, 50, 32),
    RGBColor(0, 140, 70),
    RGBColor(150, 80, 180),
    RGBColor(230, 140, 0),
    RGBColor(60, 60, 60),
];

/// A drawing failure of plotters as an I/O error (its backends write files or strings).
fn plot_error(e: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::other(format!("plot: {e}"))
}

/// Render a chart as SVG text.
pub fn render_svg(chart: &Chart) -> std::io::Result<String> {
    let mut buf = String::new();
    draw(
        SVGBackend::with_string(&mut buf, (900, 560)).into_drawing_area(),
        chart,
    )?;
    Ok(buf)
}

/// Write a chart as PNG (for a quick look; SVG is the report format).
pub fn write_png(path: &Path, chart: &Chart) -> Result<(), IoError> {
    let tmp = path.with_extension("tmp.png");
    let drawn = draw(
        BitMapBackend::new(&tmp, (900, 560)).into_drawing_area(),
        chart,
    )
    .map_err(|e| IoError::new(path, "drawing", e));
    rename_into_place(&tmp, path, drawn)
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    chart: &Chart,
) -> std::io::Result<()> {
    register_font();
    {
        root.fill(&WHITE).map_err(plot_error)?;
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for s in &chart.series {
            for (&x, &y) in s.x.iter().zip(s.y) {
                if x.is_finite() && y.is_finite() {
                    x0 = x0.min(x);
                    x1 = x1.max(x);
                    y0 = y0.min(y);
                    y1 = y1.max(y);
                }
            }
        }
        for (v, _) in &chart.hlines {
            y0 = y0.min(*v);
            y1 = y1.max(*v);
        }
        if !x0.is_finite() {
            x0 = 0.0;
            x1 = 1.0;
            y0 = 0.0;
            y1 = 1.0;
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        let pad = ((y1 - y0) * 0.06).max(1e-6);
        let (y0, y1) = (y0 - pad, y1 + pad);
        let mut ctx = ChartBuilder::on(&root)
            .caption(&chart.title, ("sans-serif", 20))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(plot_error)?;
        ctx.configure_mesh()
            .x_desc(chart.x_label)
            .y_desc(chart.y_label)
            .label_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(plot_error)?;
        for (v, label) in &chart.hlines {
            let style = ShapeStyle::from(&RGBColor(150, 150, 150)).stroke_width(1);
            ctx.draw_series(LineSeries::new([(x0, *v), (x1, *v)], style))
                .map_err(plot_error)?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
        for (k, s) in chart.series.iter().enumerate() {
            let color = COLORS[k % COLORS.len()];
            let style = ShapeStyle::from(&color).stroke_width(2);
            ctx.draw_series(LineSeries::new(
                s.x.iter()
                    .zip(s.y)
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .map(|(&x, &y)| (x, y)),
                style,
            ))
            .map_err(plot_error)?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
        ctx.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(plot_error)?;
        root.present().map_err(plot_error)?;
    }
    Ok(())
}

/// Render and write a chart atomically.
pub fn write_svg(path: &Path, chart: &Chart) -> Result<(), IoError> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
    {
        return write_png(path, chart);
    }
    let svg = render_svg(chart).map_err(|e| IoError::new(path, "rendering", e))?;
    write_atomic(path, svg.as_bytes())
}

/// Power-angle plot of a simulation (angles relative to the infinite bus).
pub fn power_angle_chart<'a>(title: String, t: &'a [f64], deltas: &'a [Vec<f64>]) -> Chart<'a> {
    Chart {
        title,
        x_label: "time (s)",
        y_label: "rotor angle relative to the infinite bus (deg)",
        series: deltas
            .iter()
            .enumerate()
            .map(|(i, d)| Series {
                label: format!("δ{} (generator #{})", i + 1, i + 1),
                x: t,
                y: d,
            })
            .collect(),
        hlines: vec![],
    }
}

/// Columns of the angle traces of a simulation: the times and one vector per machine.
pub fn angle_columns(r: &SimResult) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = r.delta0_deg.len();
    let t: Vec<f64> = r.rows.iter().map(|row| row[0]).collect();
    let d = (0..n)
        .map(|i| r.rows.iter().map(|row| row[1 + i]).collect())
        .collect();
    (t, d)
}
