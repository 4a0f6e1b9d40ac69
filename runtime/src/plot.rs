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
    /// Points drawn as markers, not values on a line (a bound: "stable to the limit").
    pub markers: Vec<Markers>,
}

/// The shape of a [`Markers`] set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// A triangle pointing up (a lower bound: the value is above).
    Up,
    /// A triangle pointing down (an upper bound: the value is below).
    Down,
}

/// A set of marker points with one legend entry (drawn in black); each point is
/// `(series index, x, y)` and takes that series' colour.
pub struct Markers {
    pub label: String,
    pub shape: Marker,
    pub points: Vec<(usize, f64, f64)>,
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
        for &(_, x, y) in chart.markers.iter().flat_map(|m| &m.points) {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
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
        // Room above the markers (often at the top: a bound) for the legend: about 20 px
        // per entry of a plot area about 460 px high.
        let top = if chart.markers.is_empty() {
            pad
        } else {
            let entries = chart.series.len() + chart.markers.len() + chart.hlines.len();
            let f = ((entries * 20 + 24) as f64 / 460.0).min(0.8);
            (f * (y1 - y0 + pad) / (1.0 - f)).max(pad)
        };
        let (y0, y1) = (y0 - pad, y1 + top);
        // Markers at the ends of the x range stay whole.
        let (x0, x1) = if chart.markers.is_empty() {
            (x0, x1)
        } else {
            let p = (x1 - x0) * 0.02;
            (x0 - p, x1 + p)
        };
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
            // A non-finite value breaks the line; a point alone between breaks is a dot.
            let mut runs: Vec<Vec<(f64, f64)>> = vec![vec![]];
            for (&x, &y) in s.x.iter().zip(s.y) {
                if x.is_finite() && y.is_finite() {
                    runs.last_mut().expect("one run at least").push((x, y));
                } else if !runs.last().expect("one run at least").is_empty() {
                    runs.push(vec![]);
                }
            }
            let mut legend = Some(s.label.clone());
            for run in runs {
                if run.len() == 1 {
                    ctx.draw_series(run.iter().map(|&p| Circle::new(p, 3, style.filled())))
                        .map_err(plot_error)?;
                    continue;
                }
                let drawn = ctx
                    .draw_series(LineSeries::new(run, style))
                    .map_err(plot_error)?;
                if let Some(label) = legend.take() {
                    drawn
                        .label(label)
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                }
            }
            if let Some(label) = legend {
                // No line was drawn: the legend entry still names the series.
                ctx.draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                    .map_err(plot_error)?
                    .label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            }
        }
        for m in &chart.markers {
            let shape = m.shape;
            let tri = move |(x, y): (i32, i32), size: i32, style: ShapeStyle| {
                let s = if shape == Marker::Up { -size } else { size };
                Polygon::new(
                    vec![(x - size, y - s / 2), (x + size, y - s / 2), (x, y + s)],
                    style,
                )
            };
            // Side by side when several series share a point: a few pixels apart.
            let n = chart.series.len().max(1) as i32;
            ctx.draw_series(m.points.iter().map(|&(k, x, y)| {
                let color = COLORS[k % COLORS.len()];
                let dx = (2 * (k as i32 % n) - (n - 1)) * 5;
                EmptyElement::at((x, y)) + tri((dx, 0), 6, color.filled())
            }))
            .map_err(plot_error)?
            .label(m.label.clone())
            .legend(move |(x, y)| tri((x + 10, y), 6, BLACK.filled()));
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
        markers: vec![],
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

/// The value of one bar of a [`BarChart`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bar {
    /// A number (drawn as a bar of that height).
    Value(f64),
    /// Stable through the search limit: drawn to the limit, hollow, not as a number.
    StableToLimit,
    /// No value (the contingency islands the network): no bar, an `x` on the axis.
    None,
}

/// Grouped bars: one group per category (x), one bar per series (colour).
pub struct BarChart {
    pub title: String,
    pub y_label: String,
    /// Category labels along x.
    pub categories: Vec<String>,
    /// (legend label, one bar per category).
    pub series: Vec<(String, Vec<Bar>)>,
    /// The search limit (height of a [`Bar::StableToLimit`] bar).
    pub limit: f64,
}

/// `title` split into lines at word boundaries so that each fits `width` px at `size` px.
pub(crate) fn wrap_title(
    title: &str,
    size: u32,
    width: u32,
    measure: impl Fn(&str, u32) -> u32,
) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for word in title.split_whitespace() {
        let trial = if cur.is_empty() {
            word.to_string()
        } else {
            format!("{cur} {word}")
        };
        if !cur.is_empty() && measure(&trial, size) > width {
            lines.push(std::mem::replace(&mut cur, word.to_string()));
        } else {
            cur = trial;
        }
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

/// Draw `title` centred at the top of `root`, wrapped to the area's width less `margin`
/// on each side (a single-line caption wider than a narrow chart is clipped at both
/// edges); returns the area below it.
fn title_lines<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    size: u32,
    margin: u32,
) -> std::io::Result<DrawingArea<DB, plotters::coord::Shift>> {
    let (w, _) = root.dim_in_pixel();
    let style = TextStyle::from(("sans-serif", size).into_font()).pos(
        plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Top,
        ),
    );
    let measure = |t: &str, _| root.estimate_text_size(t, &style).map_or(u32::MAX, |s| s.0);
    let lines = wrap_title(title, size, w.saturating_sub(2 * margin), measure);
    let line_h = size + size / 4;
    for (k, line) in lines.iter().enumerate() {
        root.draw(&Text::new(
            line.clone(),
            ((w / 2) as i32, (margin + k as u32 * line_h) as i32),
            style.clone(),
        ))
        .map_err(plot_error)?;
    }
    let top = margin + lines.len() as u32 * line_h;
    Ok(root.clone().split_vertically(top).1)
}

/// Write a bar chart as SVG (or PNG for a `.png` path) atomically.
pub fn write_bar_svg(path: &Path, chart: &BarChart) -> Result<(), IoError> {
    // About 60 px per category, at least 14 px per bar.
    let per = (14 * chart.series.len().max(1)).max(60);
    let width = (160 + per * chart.categories.len()).clamp(900, 8000);
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
    {
        let tmp = path.with_extension("tmp.png");
        let drawn = draw_bars(
            BitMapBackend::new(&tmp, (width as u32, 560)).into_drawing_area(),
            chart,
        )
        .map_err(|e| IoError::new(path, "drawing", e));
        return rename_into_place(&tmp, path, drawn);
    }
    let mut buf = String::new();
    draw_bars(
        SVGBackend::with_string(&mut buf, (width as u32, 560)).into_drawing_area(),
        chart,
    )
    .map_err(|e| IoError::new(path, "rendering", e))?;
    write_atomic(path, buf.as_bytes())
}

fn draw_bars<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    chart: &BarChart,
) -> std::io::Result<()> {
    register_font();
    root.fill(&WHITE).map_err(plot_error)?;
    let n = chart.categories.len().max(1);
    let m = chart.series.len().max(1);
    let y1 = chart.limit * 1.08;
    let plot_area = title_lines(&root, &chart.title, 20, 14)?;
    let mut ctx = ChartBuilder::on(&plot_area)
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(-0.5f64..n as f64 - 0.5, 0f64..y1)
        .map_err(plot_error)?;
    let cats = chart.categories.clone();
    ctx.configure_mesh()
        .disable_x_mesh()
        .x_labels(2 * n + 1)
        .label_style(("sans-serif", 13))
        .x_label_formatter(&|x: &f64| {
            // Category k is centred on x = k.
            if (x - x.round()).abs() < 1e-9 && *x >= 0.0 {
                cats.get(x.round() as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .x_label_style(("sans-serif", 10))
        .y_desc(chart.y_label.as_str())
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(plot_error)?;
    let w = 0.8 / m as f64;
    for (s, (label, bars)) in chart.series.iter().enumerate() {
        let color = COLORS[s % COLORS.len()];
        let filled: Vec<Rectangle<(f64, f64)>> = bars
            .iter()
            .enumerate()
            .filter_map(|(k, b)| {
                let x = k as f64 - 0.4 + s as f64 * w;
                match b {
                    Bar::Value(v) if v.is_finite() => {
                        Some(Rectangle::new([(x, 0.0), (x + w, *v)], color.filled()))
                    }
                    _ => None,
                }
            })
            .collect();
        ctx.draw_series(filled)
            .map_err(plot_error)?
            .label(label.clone())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
        let hollow: Vec<Rectangle<(f64, f64)>> = bars
            .iter()
            .enumerate()
            .filter(|(_, b)| matches!(b, Bar::StableToLimit))
            .map(|(k, _)| {
                let x = k as f64 - 0.4 + s as f64 * w;
                Rectangle::new(
                    [(x, 0.0), (x + w, chart.limit)],
                    ShapeStyle::from(&color).stroke_width(1),
                )
            })
            .collect();
        ctx.draw_series(hollow).map_err(plot_error)?;
        let none: Vec<Cross<(f64, f64), i32>> = bars
            .iter()
            .enumerate()
            .filter(|(_, b)| matches!(b, Bar::None))
            .map(|(k, _)| {
                let x = k as f64 - 0.4 + (s as f64 + 0.5) * w;
                Cross::new((x, chart.limit * 0.02), 4, ShapeStyle::from(&color))
            })
            .collect();
        ctx.draw_series(none).map_err(plot_error)?;
    }
    ctx.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(plot_error)?;
    root.present().map_err(plot_error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn titles_wrap_at_words_to_the_width() {
        let measure = |t: &str, size: u32| t.chars().count() as u32 * size / 2;
        let lines = wrap_title("aaaa bbbb cccc dddd", 10, 50, measure);
        assert_eq!(lines, ["aaaa bbbb", "cccc dddd"]);
        // A word longer than the width stays whole on its own line.
        assert_eq!(wrap_title("x abcdefghijklmnop y", 10, 20, measure).len(), 3);
        assert_eq!(wrap_title("short", 10, 500, measure), ["short"]);
    }

    /// The screening plot's long title on a narrow (900 px) chart comes out on several
    /// lines, each within the chart's width, every word of it kept.
    #[test]
    fn long_bar_chart_title_is_wrapped_not_clipped() {
        let title = "critical clearing time per contingency, op base, fault at t0 = 0.1 s (hollow: stable to t1 = 1.1 s; x: islands)";
        let chart = BarChart {
            title: title.into(),
            y_label: "t1 (s)".into(),
            categories: vec!["7-5 @7".into(), "9-6 @9".into()],
            series: vec![("law none".into(), vec![Bar::Value(0.3), Bar::StableToLimit])],
            limit: 1.1,
        };
        let dir = std::env::temp_dir().join(format!("dfl-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("bars.svg");
        write_bar_svg(&p, &chart).unwrap();
        let svg = std::fs::read_to_string(&p).unwrap();
        let words: Vec<&str> = title.split_whitespace().collect();
        let lines: Vec<String> = svg
            .split("<text")
            .skip(1)
            .filter_map(|t| {
                let body = t.split_once('>')?.1.split_once("</text>")?.0;
                Some(body.trim().to_string())
            })
            .filter(|b| b.starts_with("critical") || b.contains("islands)"))
            .collect();
        assert!(lines.len() >= 2, "{lines:?}");
        let joined = lines.join(" ");
        assert_eq!(joined.split_whitespace().collect::<Vec<_>>(), words);
        register_font();
        let style = TextStyle::from(("sans-serif", 20).into_font());
        let mut buf = String::new();
        let root = SVGBackend::with_string(&mut buf, (900, 560)).into_drawing_area();
        for l in &lines {
            let (w, _) = root.estimate_text_size(l, &style).unwrap();
            assert!(w <= 900 - 28, "{l}: {w} px");
        }
    }
}
