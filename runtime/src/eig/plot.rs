//! Eigenvalues on the complex plane with constant-damping lines (plotters, the bundled
//! font of [`crate::plot`]).

use crate::error::IoError;
use crate::output::{rename_into_place, write_atomic};
use num_complex::Complex64;
use plotters::prelude::*;
use std::path::Path;

/// One set of eigenvalues (one law).
pub struct EigSeries {
    pub label: String,
    pub eigenvalues: Vec<Complex64>,
}

/// Damping ratios drawn as lines through the origin.
pub const DAMPING_LINES: [f64; 2] = [0.05, 0.10];

const COLORS: [RGBColor; 4] = [
    RGBColor(0, 90, 181),
    RGBColor(220, 50, 32),
    RGBColor(0, 140, 70),
    RGBColor(150, 80, 180),
];

/// Write the plot as SVG (or PNG when the path ends in `.png`), atomically: on failure no
/// file is left at `path`.
pub fn write_eig_plot(path: &Path, title: &str, series: &[EigSeries]) -> Result<(), IoError> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
    {
        let tmp = path.with_extension("tmp.png");
        let drawn = draw(
            BitMapBackend::new(&tmp, (900, 640)).into_drawing_area(),
            title,
            series,
        )
        .map_err(|e| IoError::new(path, "drawing", e));
        return rename_into_place(&tmp, path, drawn);
    }
    let mut buf = String::new();
    draw(
        SVGBackend::with_string(&mut buf, (900, 640)).into_drawing_area(),
        title,
        series,
    )
    .map_err(|e| IoError::new(path, "rendering", e))?;
    write_atomic(path, buf.as_bytes())
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    series: &[EigSeries],
) -> std::io::Result<()> {
    crate::plot::register_font();
    let err = |e: &dyn std::fmt::Display| std::io::Error::other(format!("plot: {e}"));
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let all = series.iter().flat_map(|s| s.eigenvalues.iter());
    let (mut x0, mut x1, mut ymax) = (0.0_f64, 0.0_f64, 0.0_f64);
    for l in all.filter(|l| l.re.is_finite() && l.im.is_finite()) {
        x0 = x0.min(l.re);
        x1 = x1.max(l.re);
        ymax = ymax.max(l.im.abs());
    }
    let w = (x1 - x0).max(1.0);
    // Room on the left for the legend (upper left), clear of the leftmost eigenvalues.
    let (x0, x1) = (x0 - 0.35 * w, x1 + 0.06 * w);
    let ymax = if ymax > 0.0 { ymax * 1.12 } else { 1.0 };
    let mut ctx = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, -ymax..ymax)
        .map_err(|e| err(&e))?;
    ctx.configure_mesh()
        .x_desc("real part (1/s)")
        .y_desc("imaginary part (rad/s)")
        .label_style(("sans-serif", 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| err(&e))?;
    let axis = ShapeStyle::from(&RGBColor(120, 120, 120)).stroke_width(1);
    ctx.draw_series(LineSeries::new([(0.0, -ymax), (0.0, ymax)], axis))
        .map_err(|e| err(&e))?;
    for (k, z) in DAMPING_LINES.iter().enumerate() {
        // λ = ω_n (-ζ ± j sqrt(1 - ζ²)): Re = -ζ/sqrt(1 - ζ²) |Im|.
        let slope = z / (1.0 - z * z).sqrt();
        let style = ShapeStyle::from(&RGBColor(150, 150, 150).mix(if k == 0 { 1.0 } else { 0.6 }))
            .stroke_width(1);
        let end = |sign: f64| {
            // Stop at the left border or the top/bottom border, whichever comes first.
            let im = ymax.min(if slope > 0.0 { -x0 / slope } else { ymax });
            (-slope * im, sign * im)
        };
        ctx.draw_series(LineSeries::new([(0.0, 0.0), end(1.0)], style))
            .map_err(|e| err(&e))?
            .label(format!("damping {:.0} %", z * 100.0))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        ctx.draw_series(LineSeries::new([(0.0, 0.0), end(-1.0)], style))
            .map_err(|e| err(&e))?;
    }
    for (k, s) in series.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        let pts: Vec<(f64, f64)> = s
            .eigenvalues
            .iter()
            .filter(|l| l.re.is_finite() && l.im.is_finite())
            .map(|l| (l.re, l.im))
            .collect();
        let style = ShapeStyle::from(&color).stroke_width(2);
        let anno = match k % 4 {
            0 => ctx.draw_series(pts.iter().map(|&p| Circle::new(p, 5, style))),
            1 => ctx.draw_series(pts.iter().map(|&p| Cross::new(p, 6, style))),
            2 => ctx.draw_series(pts.iter().map(|&p| TriangleMarker::new(p, 6, style))),
            _ => ctx.draw_series(
                pts.iter()
                    .map(|&p| Circle::new(p, 3, ShapeStyle::from(&color).filled())),
            ),
        }
        .map_err(|e| err(&e))?;
        let marker = k % 4;
        anno.label(s.label.clone()).legend(move |(x, y)| {
            let c = (x + 10, y);
            match marker {
                0 => Circle::new(c, 5, style).into_dyn(),
                1 => Cross::new(c, 6, style).into_dyn(),
                2 => TriangleMarker::new(c, 6, style).into_dyn(),
                _ => Circle::new(c, 3, ShapeStyle::from(&color).filled()).into_dyn(),
            }
        });
    }
    ctx.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
