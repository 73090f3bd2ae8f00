//! Line and scatter charts of run results (plotters), rendered to SVG text and PNG bytes.
//!
//! Labels need a TrueType font: DejaVu Sans from Debian's fonts-dejavu-core (or the file named
//! by `$PORETRAP_FONT`), loaded once.

use plotters::coord::Shift;
use plotters::prelude::*;
use std::sync::OnceLock;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    Line,
    Points,
    LineAndPoints,
}

/// One named series of (x, y) points.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub mark: Mark,
    /// Vertical error bars (low, high) of the points, one per point; empty for none.
    pub y_range: Vec<(f64, f64)>,
}

impl Series {
    /// A series without error bars.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, mark: Mark) -> Self {
        Series {
            label: label.into(),
            points,
            mark,
            y_range: Vec::new(),
        }
    }
}

/// A chart: title, axis labels (with units), series; y optionally logarithmic.
#[derive(Clone, Debug)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Logarithmic x axis (non-positive x values are left out).
    pub log_x: bool,
    pub log_y: bool,
    /// Where the legend box goes (put it where the data are not).
    pub legend_at: Corner,
}

/// A corner of the plotting area.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Corner {
    UpperLeft,
    #[default]
    UpperRight,
    LowerLeft,
    LowerRight,
}

impl Corner {
    fn position(self) -> SeriesLabelPosition {
        match self {
            Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
            Corner::UpperRight => SeriesLabelPosition::UpperRight,
            Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
            Corner::LowerRight => SeriesLabelPosition::LowerRight,
        }
    }
}

/// Tick label: plain for ordinary magnitudes (up to 4 significant digits, no trailing zeros),
/// scientific for very small or very large ones.
pub fn tick_label(v: &f64) -> String {
    let a = v.abs();
    // Below 1e-14 a tick is round-off around zero (no plotted quantity is that small).
    if a < 1e-14 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.2e}");
    }
    let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("no TrueType font for plot labels: install Debian's fonts-dejavu-core or set PORETRAP_FONT to a .ttf file")]
    NoFont,
    #[error("chart '{0}' has no finite points to draw")]
    Empty(String),
    #[error("drawing chart '{title}': {message}")]
    Draw { title: String, message: String },
}

const FONT_CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// Register the label font with plotters once per process.
fn ensure_font() -> Result<(), PlotError> {
    static FONT: OnceLock<bool> = OnceLock::new();
    let ok = *FONT.get_or_init(|| {
        let path = std::env::var("PORETRAP_FONT")
            .ok()
            .into_iter()
            .chain(FONT_CANDIDATES.iter().map(|s| s.to_string()))
            .find(|p| std::path::Path::new(p).is_file());
        let Some(path) = path else { return false };
        let Ok(bytes) = std::fs::read(&path) else {
            return false;
        };
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::NoFont)
    }
}

const WIDTH: u32 = 800;
const HEIGHT: u32 = 560;

/// The chart as an SVG document.
pub fn render_svg(chart: &Chart) -> Result<String, PlotError> {
    ensure_font()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        draw(chart, &root)?;
        root.present().map_err(|e| draw_error(chart, e))?;
    }
    Ok(svg)
}

/// The chart as PNG bytes.
pub fn render_png(chart: &Chart) -> Result<Vec<u8>, PlotError> {
    ensure_font()?;
    let mut rgb = vec![0u8; (WIDTH * HEIGHT * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (WIDTH, HEIGHT)).into_drawing_area();
        draw(chart, &root)?;
        root.present().map_err(|e| draw_error(chart, e))?;
    }
    let mut png = Vec::new();
    use image::ImageEncoder;
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&rgb, WIDTH, HEIGHT, image::ColorType::Rgb8)
        .map_err(|e| PlotError::Draw {
            title: chart.title.clone(),
            message: e.to_string(),
        })?;
    Ok(png)
}

fn draw_error<E: std::fmt::Display>(chart: &Chart, e: E) -> PlotError {
    PlotError::Draw {
        title: chart.title.clone(),
        message: e.to_string(),
    }
}

/// Padded data range; a degenerate range is widened so that it can be drawn.
fn range(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return None;
    }
    if log {
        // Whole decades, so that a narrow range still has labelled ticks.
        let lo = 10f64.powf((lo / 1.5).log10().floor());
        let hi = 10f64.powf((hi * 1.5).log10().ceil());
        return Some((lo, hi));
    }
    let span = if hi > lo {
        hi - lo
    } else {
        lo.abs().max(1e-300)
    };
    Some((lo - 0.05 * span, hi + 0.05 * span))
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

fn draw<DB: DrawingBackend>(chart: &Chart, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let pts = || chart.series.iter().flat_map(|s| s.points.iter());
    let xr = range(pts().map(|p| p.0), chart.log_x)
        .ok_or_else(|| PlotError::Empty(chart.title.clone()))?;
    let bars = || chart.series.iter().flat_map(|s| s.y_range.iter());
    let yr = range(
        pts().map(|p| p.1).chain(bars().flat_map(|b| [b.0, b.1])),
        chart.log_y,
    )
    .ok_or_else(|| PlotError::Empty(chart.title.clone()))?;
    root.fill(&WHITE).map_err(|e| draw_error(chart, e))?;
    let mut builder = ChartBuilder::on(root);
    builder
        .caption(&chart.title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(80);
    macro_rules! body {
        ($ctx:expr) => {{
            let mut ctx = $ctx;
            ctx.configure_mesh()
                .x_desc(chart.x_label.as_str())
                .y_desc(chart.y_label.as_str())
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 16))
                .x_label_formatter(&tick_label)
                .y_label_formatter(&tick_label)
                .draw()
                .map_err(|e| draw_error(chart, e))?;
            for (i, s) in chart.series.iter().enumerate() {
                let color = PALETTE[i % PALETTE.len()];
                let finite: Vec<(f64, f64)> = s
                    .points
                    .iter()
                    .copied()
                    .filter(|p| {
                        p.0.is_finite()
                            && p.1.is_finite()
                            && (!chart.log_y || p.1 > 0.0)
                            && (!chart.log_x || p.0 > 0.0)
                    })
                    .collect();
                let label = s.label.clone();
                if matches!(s.mark, Mark::Line | Mark::LineAndPoints) {
                    ctx.draw_series(LineSeries::new(finite.clone(), color.stroke_width(2)))
                        .map_err(|e| draw_error(chart, e))?
                        .label(label.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
                }
                if matches!(s.mark, Mark::Points | Mark::LineAndPoints) {
                    let series = ctx
                        .draw_series(finite.iter().map(|&p| Circle::new(p, 4, color.filled())))
                        .map_err(|e| draw_error(chart, e))?;
                    if s.mark == Mark::Points {
                        series
                            .label(label)
                            .legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled()));
                    }
                }
                let bars: Vec<(f64, f64, f64, f64)> = s
                    .points
                    .iter()
                    .zip(&s.y_range)
                    .map(|(p, r)| (p.0, r.0, p.1, r.1))
                    .filter(|b| {
                        [b.0, b.1, b.2, b.3].iter().all(|v| v.is_finite())
                            && (!chart.log_y || b.1 > 0.0)
                            && (!chart.log_x || b.0 > 0.0)
                    })
                    .collect();
                if !bars.is_empty() {
                    ctx.draw_series(bars.iter().map(|&(x, lo, y, hi)| {
                        ErrorBar::new_vertical(x, lo, y, hi, color.stroke_width(1), 8)
                    }))
                    .map_err(|e| draw_error(chart, e))?;
                }
            }
            ctx.configure_series_labels()
                .position(chart.legend_at.position())
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()
                .map_err(|e| draw_error(chart, e))?;
        }};
    }
    match (chart.log_x, chart.log_y) {
        (true, true) => body!(builder
            .build_cartesian_2d((xr.0..xr.1).log_scale(), (yr.0..yr.1).log_scale())
            .map_err(|e| draw_error(chart, e))?),
        (true, false) => body!(builder
            .build_cartesian_2d((xr.0..xr.1).log_scale(), yr.0..yr.1)
            .map_err(|e| draw_error(chart, e))?),
        (false, true) => body!(builder
            .build_cartesian_2d(xr.0..xr.1, (yr.0..yr.1).log_scale())
            .map_err(|e| draw_error(chart, e))?),
        (false, false) => {
            body!(builder
                .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
                .map_err(|e| draw_error(chart, e))?)
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart(log_y: bool) -> Chart {
        Chart {
            title: "effluent".into(),
            x_label: "pore volumes injected".into(),
            y_label: "c_out / c_in".into(),
            series: vec![
                Series::new(
                    "model",
                    (0..50)
                        .map(|i| (i as f64 * 0.1, (-(i as f64) * 0.05).exp()))
                        .collect(),
                    Mark::Line,
                ),
                Series {
                    y_range: (0..10)
                        .map(|i| (0.85 - 0.05 * i as f64, 0.95 - 0.05 * i as f64))
                        .collect(),
                    ..Series::new(
                        "simulation",
                        (0..10)
                            .map(|i| (i as f64 * 0.5, 0.9 - 0.05 * i as f64))
                            .collect(),
                        Mark::Points,
                    )
                },
            ],
            log_x: log_y,
            log_y,
            legend_at: Corner::UpperRight,
        }
    }

    #[test]
    fn charts_render_to_svg_and_png() {
        if ensure_font().is_err() {
            println!("skipping: no TrueType font (install fonts-dejavu-core)");
            return;
        }
        for log_y in [false, true] {
            let svg = render_svg(&chart(log_y)).unwrap();
            assert!(svg.starts_with("<svg") && svg.contains("pore volumes injected"));
            let png = render_png(&chart(log_y)).unwrap();
            assert_eq!(&png[1..4], b"PNG");
        }
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(&0.0), "0");
        assert_eq!(tick_label(&-6.78e-21), "0");
        assert_eq!(tick_label(&0.25), "0.25");
        assert_eq!(tick_label(&1000.0), "1000");
        assert_eq!(tick_label(&0.00035), "3.50e-4");
        assert_eq!(tick_label(&2.95e-8), "2.95e-8");
    }

    #[test]
    fn an_empty_chart_is_an_error() {
        let mut c = chart(false);
        for s in &mut c.series {
            s.points = vec![(f64::NAN, 1.0)];
        }
        if ensure_font().is_err() {
            return;
        }
        assert_eq!(
            render_svg(&c).unwrap_err().to_string(),
            "chart 'effluent' has no finite points to draw"
        );
    }
}
