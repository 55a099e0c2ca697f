//! Plots for the report: a small, typed description of a figure (panels of series, reference
//! lines, an optional inset) drawn with `plotters` to PNG and SVG. Logarithmic axes are drawn as
//! linear axes of log₁₀ of the data with tick labels in the data's units, so that one code path
//! serves every panel.

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// Markers only (measurements).
    Markers,
    /// A solid line.
    Line,
    /// A solid line with markers.
    LineMarkers,
    /// A dashed line (fits, laws, reference values).
    Dashed,
}

/// One curve or set of points.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend entry (empty: no entry).
    pub label: String,
    /// The points (non-finite ones, and non-positive ones on a log axis, are left out).
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub style: Style,
    /// Index into the palette.
    pub color: usize,
}

impl Series {
    /// A series.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: Style, color: usize) -> Series {
        Series { label: label.into(), points, style, color }
    }
}

/// One chart.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    /// Title above the chart.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// The series.
    pub series: Vec<Series>,
    /// Horizontal reference lines (value, label).
    pub hlines: Vec<(f64, String)>,
    /// The legend in the lower left (default: upper left).
    pub legend_lower: bool,
}

/// A figure: panels side by side, an optional inset over the first.
#[derive(Clone, Debug)]
pub struct Figure {
    /// File stem (`fig_energy_lambda` → `fig_energy_lambda.png`, `.svg`).
    pub name: String,
    /// What it shows (the report's caption).
    pub caption: String,
    /// The panels, left to right.
    pub panels: Vec<Panel>,
    /// An inset drawn in the upper right of the first panel.
    pub inset: Option<Panel>,
}

/// The palette (Tableau 10), cycled.
const PALETTE: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

fn color(i: usize) -> RGBColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b)
}

/// The font every label is drawn with (DejaVu Sans, embedded: figures look the same on every
/// machine and need no system fonts; its licence is in `assets/fonts/`).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn register_font() -> Result<(), String> {
    static REGISTERED: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).map_err(|_| "the embedded font is invalid".to_string())
        })
        .clone()
}

/// Pixel size of a figure with `panels` panels.
fn size(panels: usize) -> (u32, u32) {
    (if panels > 1 { 700 * panels as u32 } else { 900 }, 620)
}

/// Draw `figure` as `dir/NAME.png` and `dir/NAME.svg` (each written atomically); returns the
/// two paths.
pub fn write_figure(figure: &Figure, dir: &Path) -> Result<Vec<PathBuf>, crate::Error> {
    register_font().map_err(crate::Error::Failed)?;
    let (w, h) = size(figure.panels.len());
    let failed = |e: String| crate::Error::Failed(format!("figure {}: {e}", figure.name));
    let png = dir.join(format!("{}.png", figure.name));
    let svg = dir.join(format!("{}.svg", figure.name));
    let mut buf = vec![0u8; 3 * w as usize * h as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        paint(&root, figure).map_err(failed)?;
        root.present().map_err(|e| failed(e.to_string()))?;
    }
    let bytes = crate::render::encode_png(&buf, w, h).map_err(failed)?;
    crate::io::write_atomic(&png, &bytes).map_err(|e| crate::Error::io(&png, e))?;
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (w, h)).into_drawing_area();
        paint(&root, figure).map_err(failed)?;
        root.present().map_err(|e| failed(e.to_string()))?;
    }
    crate::io::write_atomic(&svg, text.as_bytes()).map_err(|e| crate::Error::io(&svg, e))?;
    Ok(vec![png, svg])
}

fn paint<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, figure: &Figure) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((1, figure.panels.len().max(1)));
    for (panel, area) in figure.panels.iter().zip(&areas) {
        draw_panel(area, panel, 1.0)?;
    }
    if let (Some(inset), Some(area)) = (&figure.inset, areas.into_iter().next()) {
        let (w, h) = area.dim_in_pixel();
        let sub = area.shrink(((w as f64 * 0.53) as u32, (h as f64 * 0.09) as u32), ((w as f64 * 0.44) as u32, (h as f64 * 0.40) as u32));
        sub.fill(&WHITE).map_err(|e| e.to_string())?;
        draw_panel(&sub, inset, 0.75)?;
    }
    Ok(())
}

/// The coordinate of a value on an axis: log₁₀ on a log axis (None where not positive).
fn axis_value(v: f64, log: bool) -> Option<f64> {
    if !v.is_finite() {
        return None;
    }
    if log { (v > 0.0).then(|| v.log10()) } else { Some(v) }
}

fn transformed(points: &[(f64, f64)], panel: &Panel) -> Vec<(f64, f64)> {
    points.iter().filter_map(|&(x, y)| Some((axis_value(x, panel.log_x)?, axis_value(y, panel.log_y)?))).collect()
}

/// The data range with a margin (a fraction of the span; a decade's tenth on log axes).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 0.0 { 0.06 * span } else { 0.1 * lo.abs().max(1e-3) };
    (lo - pad, hi + pad)
}

/// A tick label: three significant digits at most, plain for moderate numbers, scientific
/// otherwise.
fn tick(v: f64, log: bool) -> String {
    let x = if log { 10f64.powf(v) } else { v };
    if x == 0.0 || x.abs() < 1e-12 * (1.0 + v.abs()) && !log {
        return "0".into();
    }
    let a = x.abs();
    if (1e-2..1e4).contains(&a) {
        // Round to 3 significant digits, then drop trailing zeros.
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{x:.digits$}");
        let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
        if s == "-0" { "0".into() } else { s }
    } else {
        format!("{x:.1e}")
    }
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &Panel, scale: f64) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let data: Vec<Vec<(f64, f64)>> = panel.series.iter().map(|s| transformed(&s.points, panel)).collect();
    let hlines: Vec<(f64, &str)> = panel.hlines.iter().filter_map(|(v, l)| Some((axis_value(*v, panel.log_y)?, l.as_str()))).collect();
    let (x0, x1) = range(data.iter().flatten().map(|p| p.0));
    let (y0, y1) = range(data.iter().flatten().map(|p| p.1).chain(hlines.iter().map(|h| h.0)));
    let font = |px: f64| ("sans-serif", (px * scale).round() as u32);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, font(20.0))
        .margin((12.0 * scale) as u32)
        .x_label_area_size((48.0 * scale) as u32)
        .y_label_area_size((78.0 * scale) as u32)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    let (log_x, log_y) = (panel.log_x, panel.log_y);
    let fx = move |v: &f64| tick(*v, log_x);
    let fy = move |v: &f64| tick(*v, log_y);
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_labels(7)
        .y_labels(7)
        .label_style(font(14.0))
        .axis_desc_style(font(16.0))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(err)?;
    let mut any_label = false;
    for (series, pts) in panel.series.iter().zip(&data) {
        if pts.is_empty() {
            continue;
        }
        let c = color(series.color);
        let labelled = !series.label.is_empty();
        any_label |= labelled;
        let line = matches!(series.style, Style::Line | Style::LineMarkers);
        let markers = matches!(series.style, Style::Markers | Style::LineMarkers);
        let r = (4.0 * scale).max(2.0) as i32;
        let legend_path = move |(x, y): (i32, i32)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2));
        let legend_dot = move |(x, y): (i32, i32)| Circle::new((x + 9, y), r, c.filled());
        if series.style == Style::Dashed {
            let a = chart.draw_series(DashedLineSeries::new(pts.clone(), 8, 5, c.stroke_width(2))).map_err(err)?;
            if labelled {
                a.label(&series.label).legend(legend_path);
            }
            continue;
        }
        if line {
            let a = chart.draw_series(LineSeries::new(pts.clone(), c.stroke_width(2))).map_err(err)?;
            if labelled && !markers {
                a.label(&series.label).legend(legend_path);
            }
        }
        if markers {
            let a = chart.draw_series(pts.iter().map(|&p| Circle::new(p, r, c.filled()))).map_err(err)?;
            if labelled {
                a.label(&series.label).legend(legend_dot);
            }
        }
    }
    for (k, &(v, label)) in hlines.iter().enumerate() {
        let c = RGBColor(90, 90, 90);
        let a = chart.draw_series(DashedLineSeries::new(vec![(x0, v), (x1, v)], 6, 6, c.stroke_width(1 + (k == 0) as u32))).map_err(err)?;
        if !label.is_empty() {
            any_label = true;
            a.label(label).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(1)));
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .position(if panel.legend_lower { SeriesLabelPosition::LowerLeft } else { SeriesLabelPosition::UpperLeft })
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font(font(13.0))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_read_as_numbers() {
        assert_eq!(tick(0.5, false), "0.5");
        assert_eq!(tick(-3.0, true), "1.0e-3");
        assert_eq!(tick(2.0, true), "100");
        assert_eq!(tick(0.0, false), "0");
        assert_eq!(tick(1.1f64.log10(), true), "1.1");
        assert_eq!(tick(12.589f64.log10(), true), "12.6");
        assert_eq!(tick(1234.6, false), "1235");
    }

    #[test]
    fn log_axes_drop_what_they_cannot_show() {
        let panel = Panel { log_x: true, log_y: true, ..Default::default() };
        let pts = transformed(&[(1.0, 10.0), (0.0, 1.0), (10.0, -1.0), (f64::NAN, 1.0), (100.0, 1.0)], &panel);
        assert_eq!(pts, vec![(0.0, 1.0), (2.0, 0.0)]);
    }

    #[test]
    fn a_figure_is_written_as_png_and_svg() {
        let dir = std::env::temp_dir().join(format!("ridgesim-fig-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let panel = Panel {
            title: "E against λ".into(),
            x_label: "λ".into(),
            y_label: "E (κ)".into(),
            log_x: true,
            log_y: true,
            series: vec![
                Series::new("rest", vec![(1e-3, 8.0), (1e-4, 17.0)], Style::Markers, 0),
                Series::new("fit", vec![(1e-3, 8.0), (1e-4, 17.0)], Style::Dashed, 1),
            ],
            hlines: vec![(10.0, "ten".into())],
            legend_lower: false,
        };
        let figure = Figure { name: "test".into(), caption: String::new(), panels: vec![panel.clone(), panel.clone()], inset: Some(panel) };
        let files = write_figure(&figure, &dir).unwrap();
        let png = std::fs::read(&files[0]).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        assert!(svg.contains("<svg") && svg.contains("rest"), "the SVG carries its legend");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
