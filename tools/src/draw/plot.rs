//! A small declarative layer over plotters: a figure is panels of series (markers with
//! error bars, lines, dashed reference lines), drawn the same way to PNG and SVG. Text is
//! rasterised by plotters' pure-Rust ab_glyph path with DejaVu Sans embedded, so no
//! system font library is needed.

use std::path::{Path, PathBuf};
use std::sync::Once;

use image::codecs::png::PngEncoder;
use image::{ColorType, ImageEncoder};
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::{BadInput, ToolError};

/// How a series marks its points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    None,
    Circle,
    Square,
    Triangle,
}

/// How a series joins its points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Line {
    None,
    Solid,
    Dashed,
}

#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub color: RGBColor,
    pub marker: Marker,
    /// Filled markers (RP) or open ones (FCC), as the paper draws them.
    pub filled: bool,
    pub line: Line,
    pub points: Vec<(f64, f64)>,
    /// Symmetric vertical error bars, one per point.
    pub y_err: Option<Vec<f64>>,
}

impl Series {
    pub fn markers(
        label: impl Into<String>,
        color: RGBColor,
        marker: Marker,
        filled: bool,
    ) -> Self {
        Series {
            label: label.into(),
            color,
            marker,
            filled,
            line: Line::None,
            points: Vec::new(),
            y_err: None,
        }
    }
    pub fn line(label: impl Into<String>, color: RGBColor, line: Line) -> Self {
        Series {
            label: label.into(),
            color,
            marker: Marker::None,
            filled: true,
            line,
            points: Vec::new(),
            y_err: None,
        }
    }
}

#[derive(Clone, Debug, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_log: bool,
    pub y_log: bool,
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    pub series: Vec<Series>,
    /// A line of text drawn under the title (for "no data" and similar notes).
    pub note: Option<String>,
}

#[derive(Clone, Debug)]
pub struct Figure {
    /// File stem, e.g. `fig02_restitution`.
    pub name: String,
    pub title: String,
    pub panels: Vec<Panel>,
    pub columns: usize,
}

/// Colours of successive series (matplotlib's tab10, readable on white).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];
/// Colour of the paper's reference values.
pub const PAPER: RGBColor = RGBColor(90, 90, 90);

/// A panel's plotting area with its axes and caption; its legend is drawn in a strip
/// to its right ([`legend_width`]), never over the data.
const PANEL_W: u32 = 640;
const PANEL_H: u32 = 480;
const TITLE_H: u32 = 40;
/// The legend: font size, row height, the sample's length and the padding (pixels).
const LEGEND_FONT: f64 = 13.0;
const LEGEND_ROW: i32 = 18;
const LEGEND_SAMPLE: i32 = 26;
const LEGEND_PAD: i32 = 8;
/// The first legend row's centre below the panel's top: level with the plotting
/// area's top (the margin and the caption above it).
const LEGEND_TOP: i32 = 48;

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .map_err(|_| ())
            .expect("the embedded DejaVu Sans is a valid font");
    });
}

/// Range of the data: on the y axis only the marked series count when there are any,
/// so a fitted curve's far tail does not stretch the axis.
pub(crate) fn data_range(p: &Panel, y: bool) -> (f64, f64) {
    let log = if y { p.y_log } else { p.x_log };
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let any_marked = p
        .series
        .iter()
        .any(|s| s.marker != Marker::None && !s.points.is_empty());
    for s in p
        .series
        .iter()
        .filter(|s| !(y && any_marked && s.marker == Marker::None))
    {
        for (i, &(px, py)) in s.points.iter().enumerate() {
            let (v, e) = if y {
                (py, s.y_err.as_ref().map_or(0.0, |e| e[i]))
            } else {
                (px, 0.0)
            };
            for w in [v - e, v + e] {
                if w.is_finite() && (!log || w > 0.0) {
                    lo = lo.min(w);
                    hi = hi.max(w);
                }
            }
        }
    }
    if !lo.is_finite() {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        if hi <= lo {
            return (lo / 2.0, hi * 2.0);
        }
        let f = (hi / lo).powf(0.05).max(1.5);
        (lo / f, hi * f)
    } else {
        if hi <= lo {
            let w = lo.abs().max(1.0) * 0.1;
            return (lo - w, hi + w);
        }
        let pad = 0.06 * (hi - lo);
        (lo - pad, hi + pad)
    }
}

type DrawErr = String;

/// A tick label: at most three significant digits, trailing zeros dropped; powers of ten
/// on log axes as `1e-3` outside [0.01, 1000].
pub fn tick(v: f64, log: bool) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if log && !(0.01..1000.0).contains(&a) {
        let s = format!("{v:.1e}");
        return s.replace(".0e", "e");
    }
    let digits = (2 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{v:.digits$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    // A rounding error about zero (a residuals axis) is zero, not "-0".
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// An axis of real values with tick labels.
trait Axis: Ranged<ValueType = f64> + ValueFormatter<f64> {}
impl<T: Ranged<ValueType = f64> + ValueFormatter<f64>> Axis for T {}

/// The drawing area of one panel, in data coordinates.
type Chart<'a, DB, X, Y> = ChartContext<'a, DB, Cartesian2d<X, Y>>;

fn draw_err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> DrawErr {
    format!("{e:?}")
}

fn draw_series<'a, DB: DrawingBackend + 'a, X: Axis, Y: Axis>(
    chart: &mut Chart<'a, DB, X, Y>,
    p: &Panel,
    (xlo, xhi): (f64, f64),
    (ylo, yhi): (f64, f64),
) -> Result<(), DrawErr> {
    draw_mesh(chart, p)?;
    let inside = |&(x, y): &(f64, f64)| {
        x.is_finite()
            && y.is_finite()
            && x >= xlo
            && x <= xhi
            && y >= ylo
            && y <= yhi
            && (!p.x_log || x > 0.0)
            && (!p.y_log || y > 0.0)
    };
    for s in &p.series {
        let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(inside).collect();
        // Error bars first, so markers sit on top.
        draw_error_bars(chart, p, s, &inside, (ylo, yhi))?;
        draw_line(chart, s, &pts)?;
        draw_markers(chart, s, &pts)?;
    }
    Ok(())
}

fn draw_mesh<'a, DB: DrawingBackend + 'a, X: Axis, Y: Axis>(
    chart: &mut Chart<'a, DB, X, Y>,
    p: &Panel,
) -> Result<(), DrawErr> {
    let fx = |v: &f64| tick(*v, p.x_log);
    let fy = |v: &f64| tick(*v, p.y_log);
    chart
        .configure_mesh()
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(215, 215, 215))
        .draw()
        .map_err(draw_err)
}

/// One vertical bar per finite, positive error of a point inside the window, clipped to it.
fn draw_error_bars<'a, DB: DrawingBackend + 'a, X: Axis, Y: Axis>(
    chart: &mut Chart<'a, DB, X, Y>,
    p: &Panel,
    s: &Series,
    inside: &impl Fn(&(f64, f64)) -> bool,
    (ylo, yhi): (f64, f64),
) -> Result<(), DrawErr> {
    let Some(errs) = &s.y_err else {
        return Ok(());
    };
    for (&(x, y), &err) in s.points.iter().zip(errs) {
        if !(inside(&(x, y)) && err.is_finite() && err > 0.0) {
            continue;
        }
        let lo = (y - err).max(if p.y_log { y * 1e-3 } else { ylo });
        let hi = (y + err).min(yhi);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(x, lo), (x, hi)],
                s.color.stroke_width(1),
            )))
            .map_err(draw_err)?;
    }
    Ok(())
}

/// The series' line.
fn draw_line<'a, DB: DrawingBackend + 'a, X: Axis, Y: Axis>(
    chart: &mut Chart<'a, DB, X, Y>,
    s: &Series,
    pts: &[(f64, f64)],
) -> Result<(), DrawErr> {
    let style = s.color.stroke_width(2);
    match s.line {
        Line::None => {}
        Line::Solid => {
            chart
                .draw_series(LineSeries::new(pts.to_vec(), style))
                .map_err(draw_err)?;
        }
        Line::Dashed => {
            chart
                .draw_series(DashedLineSeries::new(pts.to_vec(), 8, 5, style))
                .map_err(draw_err)?;
        }
    }
    Ok(())
}

/// The marker style of `s`: filled (RP) or open (FCC).
fn marker_style(s: &Series) -> ShapeStyle {
    if s.filled {
        s.color.filled()
    } else {
        s.color.stroke_width(2)
    }
}

/// The series' markers.
fn draw_markers<'a, DB: DrawingBackend + 'a, X: Axis, Y: Axis>(
    chart: &mut Chart<'a, DB, X, Y>,
    s: &Series,
    pts: &[(f64, f64)],
) -> Result<(), DrawErr> {
    if s.marker == Marker::None {
        return Ok(());
    }
    let st = marker_style(s);
    let at = pts.iter().copied();
    match s.marker {
        Marker::Square => chart
            .draw_series(at.map(|c| EmptyElement::at(c) + Rectangle::new([(-4, -4), (4, 4)], st))),
        Marker::Triangle => {
            chart.draw_series(at.map(|c| EmptyElement::at(c) + TriangleMarker::new((0, 0), 6, st)))
        }
        _ => chart.draw_series(at.map(|c| EmptyElement::at(c) + Circle::new((0, 0), 4, st))),
    }
    .map_err(draw_err)?;
    Ok(())
}

/// The labelled series of a panel, in its order.
fn labelled(p: &Panel) -> impl Iterator<Item = &Series> {
    p.series.iter().filter(|s| !s.label.is_empty())
}

/// The width of `text` in the legend's font (pixels).
fn label_width(text: &str) -> u32 {
    register_font();
    ("sans-serif", LEGEND_FONT)
        .into_font()
        .box_size(text)
        .map_or(8 * text.len() as u32, |(w, _)| w)
}

/// Width of the strip right of each panel that holds its legend: the widest label of
/// the figure with its sample; 0 when no series is labelled.
fn legend_width(f: &Figure) -> u32 {
    f.panels
        .iter()
        .flat_map(labelled)
        .map(|s| label_width(&s.label))
        .max()
        .map_or(0, |w| w + (LEGEND_SAMPLE + 3 * LEGEND_PAD) as u32)
}

/// One legend row per labelled series, in `area` (pixel coordinates): its line and
/// marker as drawn, then its label.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel,
) -> Result<(), DrawErr> {
    let font = ("sans-serif", LEGEND_FONT)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let (x0, x1) = (LEGEND_PAD, LEGEND_PAD + LEGEND_SAMPLE);
    let xm = (x0 + x1) / 2;
    for (i, s) in labelled(p).enumerate() {
        let y = LEGEND_TOP + i as i32 * LEGEND_ROW;
        let style = s.color.stroke_width(2);
        match s.line {
            Line::None => {}
            Line::Solid => area
                .draw(&PathElement::new(vec![(x0, y), (x1, y)], style))
                .map_err(draw_err)?,
            Line::Dashed => area
                .draw(&plotters::element::DashedPathElement::new(
                    vec![(x0, y), (x1, y)],
                    5,
                    3,
                    style,
                ))
                .map_err(draw_err)?,
        }
        let st = marker_style(s);
        match s.marker {
            Marker::None => Ok(()),
            Marker::Square => area.draw(&Rectangle::new([(xm - 4, y - 4), (xm + 4, y + 4)], st)),
            Marker::Triangle => area.draw(&TriangleMarker::new((xm, y), 6, st)),
            Marker::Circle => area.draw(&Circle::new((xm, y), 4, st)),
        }
        .map_err(draw_err)?;
        area.draw(&Text::new(
            s.label.clone(),
            (x1 + LEGEND_PAD, y),
            font.clone(),
        ))
        .map_err(draw_err)?;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel,
) -> Result<(), DrawErr> {
    let (xlo, xhi) = p.x_range.unwrap_or_else(|| data_range(p, false));
    let (ylo, yhi) = p.y_range.unwrap_or_else(|| data_range(p, true));
    let caption = match &p.note {
        Some(n) => format!("{} ({n})", p.title),
        None => p.title.clone(),
    };
    let mut b = ChartBuilder::on(area);
    b.caption(caption, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(68);
    let xr = xlo..xhi;
    let yr = ylo..yhi;
    match (p.x_log, p.y_log) {
        (false, false) => {
            let mut c = b
                .build_cartesian_2d::<RangedCoordf64, RangedCoordf64>(xr.into(), yr.into())
                .map_err(draw_err)?;
            draw_series(&mut c, p, (xlo, xhi), (ylo, yhi))
        }
        (false, true) => {
            let mut c = b.build_cartesian_2d(xr, yr.log_scale()).map_err(draw_err)?;
            draw_series(&mut c, p, (xlo, xhi), (ylo, yhi))
        }
        (true, false) => {
            let mut c = b.build_cartesian_2d(xr.log_scale(), yr).map_err(draw_err)?;
            draw_series(&mut c, p, (xlo, xhi), (ylo, yhi))
        }
        (true, true) => {
            let mut c = b
                .build_cartesian_2d(xr.log_scale(), yr.log_scale())
                .map_err(draw_err)?;
            draw_series(&mut c, p, (xlo, xhi), (ylo, yhi))
        }
    }
}

fn draw_figure<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    f: &Figure,
) -> Result<(), DrawErr> {
    root.fill(&WHITE).map_err(draw_err)?;
    let (top, body) = root.split_vertically(TITLE_H);
    // A long title (a partial run's label on a one-panel figure) is set smaller
    // rather than cut at the edge.
    let room = top.dim_in_pixel().0.saturating_sub(24);
    let mut size = 20.0;
    while size > 10.0
        && top
            .estimate_text_size(&f.title, &("sans-serif", size).into_font().into())
            .is_ok_and(|(w, _)| w > room)
    {
        size -= 1.0;
    }
    top.draw(&Text::new(
        f.title.clone(),
        (12, 10),
        ("sans-serif", size).into_font().color(&BLACK),
    ))
    .map_err(draw_err)?;
    let cols = f.columns.max(1);
    let rows = f.panels.len().div_ceil(cols);
    let areas = body.split_evenly((rows, cols));
    for (p, a) in f.panels.iter().zip(areas.iter()) {
        let (chart, legend) = a.split_horizontally(PANEL_W);
        draw_panel(&chart, p)?;
        draw_legend(&legend, p)?;
    }
    root.present().map_err(draw_err)?;
    Ok(())
}

/// Size in pixels of a figure.
pub fn size(f: &Figure) -> (u32, u32) {
    let cols = f.columns.max(1) as u32;
    let rows = f.panels.len().div_ceil(f.columns.max(1)) as u32;
    let w = PANEL_W + legend_width(f);
    (w * cols, PANEL_H * rows.max(1) + TITLE_H)
}

/// Writes `f` to `path`, PNG or SVG by its extension (any other is an error), drawn in
/// memory and written atomically: a reader sees the old figure or the whole new one.
pub fn write_to(f: &Figure, path: &Path) -> Result<(), ToolError> {
    let bytes = match path.extension().and_then(|e| e.to_str()) {
        Some("png") => png(f),
        Some("svg") => svg(f),
        _ => {
            let why = "the file name must end in .png or .svg";
            return Err(BadInput(format!("{}: {why}", path.display())).into());
        }
    };
    let bytes = bytes.map_err(|e| ToolError::Output(format!("{}: {e}", path.display())))?;
    splash_format::store::write_atomic(path, &bytes).map_err(|e| ToolError::write(path, e))
}

/// `f` as a PNG file's bytes.
fn png(f: &Figure) -> Result<Vec<u8>, DrawErr> {
    register_font();
    let (w, h) = size(f);
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    draw_figure(
        BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area(),
        f,
    )?;
    let mut bytes = Vec::new();
    PngEncoder::new(&mut bytes)
        .write_image(&rgb, w, h, ColorType::Rgb8)
        .map_err(|e| format!("cannot encode the PNG: {e}"))?;
    Ok(bytes)
}

/// `f` as an SVG file's bytes.
fn svg(f: &Figure) -> Result<Vec<u8>, DrawErr> {
    register_font();
    let mut text = String::new();
    draw_figure(
        SVGBackend::with_string(&mut text, size(f)).into_drawing_area(),
        f,
    )?;
    Ok(text.into_bytes())
}

/// Writes `DIR/NAME.png` and `DIR/NAME.svg`; returns both paths.
pub fn write(f: &Figure, dir: &Path) -> Result<Vec<PathBuf>, ToolError> {
    let png = dir.join(format!("{}.png", f.name));
    let svg = dir.join(format!("{}.svg", f.name));
    write_to(f, &png)?;
    write_to(f, &svg)?;
    Ok(vec![png, svg])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick(0.09999999999, true), "0.1");
        assert_eq!(tick(1.0000000001e-7, true), "1e-7");
        assert_eq!(tick(25.0, false), "25");
        assert_eq!(tick(0.25, false), "0.25");
        assert_eq!(tick(-4.0, false), "-4");
        assert_eq!(tick(0.0, false), "0");
        assert_eq!(tick(-1.0e-17, false), "0");
    }

    #[test]
    fn a_figure_is_drawn_to_png_and_svg() {
        let dir = std::env::temp_dir().join(format!("splash-tools-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut s = Series::markers("points", PALETTE[0], Marker::Circle, true);
        s.points = vec![(1.0, 1.0), (2.0, 4.0), (3.0, 9.0)];
        s.y_err = Some(vec![0.5, 0.5, 0.5]);
        let mut l = Series::line("curve", PAPER, Line::Dashed);
        l.points = (0..=30)
            .map(|i| (i as f64 / 10.0, (i as f64 / 10.0).powi(2)))
            .collect();
        let f = Figure {
            name: "test".into(),
            title: "test figure".into(),
            panels: vec![
                Panel {
                    title: "linear".into(),
                    x_label: "x (m)".into(),
                    y_label: "y (m)".into(),
                    series: vec![s.clone(), l.clone()],
                    ..Default::default()
                },
                Panel {
                    title: "log-log".into(),
                    x_log: true,
                    y_log: true,
                    series: vec![s, l],
                    ..Default::default()
                },
            ],
            columns: 2,
        };
        let files = write(&f, &dir).unwrap();
        let png = std::fs::read(&files[0]).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(&files[1]).unwrap();
        // The SVG carries the labels as text.
        assert!(svg.contains("log-log") && svg.contains("x (m)"));
        // The PNG is not blank: the markers' colour is in it (a decoded check would need
        // the image crate's decoder; the size of a compressed blank 1280x520 PNG is a few
        // kB, a drawn one tens).
        assert!(png.len() > 10_000, "png of {} bytes", png.len());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
