//! The report's figures, each written twice from the same drawing code: a PNG to look
//! at and an SVG to put in a paper. Text is set in DejaVu Sans, shipped with the crate,
//! so drawing needs no font installed on the machine.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// One line of a learning-curve figure: (episode, mean, standard deviation) per point.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// The points; a band is drawn where the deviation is known.
    pub points: Vec<(f64, f64, Option<f64>)>,
}

/// One configuration's values per category, with error bars: (category, low, value, high).
#[derive(Clone, Debug, PartialEq)]
pub struct Bars {
    /// Legend text.
    pub label: String,
    /// Category name, the error bar's bottom, the value marked, the error bar's top.
    pub values: Vec<(String, f64, f64, f64)>,
}

/// One small chart of a grid: lines over a shared x axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// The panel's caption.
    pub title: String,
    /// Legend text and points of each line.
    pub lines: Vec<(String, Vec<(f64, f64)>)>,
}

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const WIDE: (u32, u32) = (960, 600);

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("the shipped DejaVu Sans is a valid font"));
    });
}

fn plot_error(error: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("drawing a figure: {error}")
}

/// The PNG and SVG paths of a figure's stem (which may hold dots, as `force-0.01`).
pub fn files(stem: &Path) -> [PathBuf; 2] {
    ["png", "svg"].map(|extension| {
        let mut path = stem.as_os_str().to_owned();
        path.push(".");
        path.push(extension);
        PathBuf::from(path)
    })
}

/// Draws with `$draw` (a closure taking the root area) into `$stem.png` and `$stem.svg`.
macro_rules! png_and_svg {
    ($stem:expr, $size:expr, $draw:expr) => {{
        register_font();
        let [png, svg] = files($stem);
        {
            let root = BitMapBackend::new(&png, $size).into_drawing_area();
            root.fill(&WHITE).map_err(plot_error)?;
            $draw(&root)?;
            root.present().map_err(plot_error)?;
        }
        {
            let root = SVGBackend::new(&svg, $size).into_drawing_area();
            root.fill(&WHITE).map_err(plot_error)?;
            $draw(&root)?;
            root.present().map_err(plot_error)?;
        }
        Ok(())
    }};
}

/// The range `values` span, widened by a twentieth on each side (and to a unit when flat).
fn span(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (low, high) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !low.is_finite() {
        return 0.0..1.0;
    }
    let margin = if high > low { (high - low) / 20.0 } else { 0.5 };
    low - margin..high + margin
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A chart of the figure's whole area with a caption and room for axis labels.
fn wide_chart<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    title: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
) -> anyhow::Result<Chart<'a, DB>> {
    ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x, y)
        .map_err(plot_error)
}

/// The legend of the labelled series, on a light box.
fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    position: SeriesLabelPosition,
    size: u32,
) -> anyhow::Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font(("sans-serif", size))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(plot_error)
}

/// Learning curves: each series' mean with a shaded band of ±1 standard deviation.
///
/// # Errors
/// If a file cannot be written.
pub fn curves(stem: &Path, title: &str, y_label: &str, series: &[Series]) -> anyhow::Result<()> {
    let x = span(series.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
    let y = span(series.iter().flat_map(|s| {
        s.points.iter().flat_map(|&(_, m, sd)| [m - sd.unwrap_or(0.0), m + sd.unwrap_or(0.0)])
    }));
    png_and_svg!(stem, WIDE, |root: &DrawingArea<_, Shift>| -> anyhow::Result<()> {
        let mut chart = wide_chart(root, title, x.clone(), y.clone())?;
        chart
            .configure_mesh()
            .x_desc("training episode")
            .y_desc(y_label)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(plot_error)?;
        for (k, s) in series.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            if s.points.iter().all(|p| p.2.is_some()) && s.points.len() > 1 {
                let upper = s.points.iter().map(|&(x, m, sd)| (x, m + sd.unwrap_or(0.0)));
                let lower = s.points.iter().rev().map(|&(x, m, sd)| (x, m - sd.unwrap_or(0.0)));
                let band = Polygon::new(upper.chain(lower).collect::<Vec<_>>(), color.mix(0.18).filled());
                chart.draw_series(std::iter::once(band)).map_err(plot_error)?;
            }
            chart
                .draw_series(LineSeries::new(s.points.iter().map(|&(x, m, _)| (x, m)), color.stroke_width(2)))
                .map_err(plot_error)?
                .label(s.label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        legend(&mut chart, SeriesLabelPosition::LowerRight, 14)
    })
}

/// Values with error bars per category, the configurations side by side in each.
///
/// # Errors
/// If a file cannot be written.
pub fn bars(stem: &Path, title: &str, x_label: &str, y_label: &str, bars: &[Bars]) -> anyhow::Result<()> {
    let categories: Vec<String> =
        bars.first().map_or_else(Vec::new, |b| b.values.iter().map(|v| v.0.clone()).collect());
    let y = span(bars.iter().flat_map(|b| b.values.iter().flat_map(|&(_, low, _, high)| [low, high])));
    let x = -0.5..categories.len() as f64 - 0.5;
    let offset = |k: usize| (k as f64 - (bars.len() as f64 - 1.0) / 2.0) * 0.15;
    png_and_svg!(stem, WIDE, |root: &DrawingArea<_, Shift>| -> anyhow::Result<()> {
        let mut chart = wide_chart(root, title, x.clone(), y.clone())?;
        let name = |v: &f64| {
            let k = v.round();
            if (v - k).abs() < 1e-6 && k >= 0.0 {
                categories.get(k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .x_labels(categories.len() * 2 + 1)
            .x_label_formatter(&name)
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(plot_error)?;
        for (k, b) in bars.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            let at = |j: usize| j as f64 + offset(k);
            chart
                .draw_series(b.values.iter().enumerate().map(|(j, &(_, low, m, high))| {
                    ErrorBar::new_vertical(at(j), low, m, high, color.filled(), 8)
                }))
                .map_err(plot_error)?
                .label(b.label.as_str())
                .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
            chart
                .draw_series(
                    b.values
                        .iter()
                        .enumerate()
                        .map(|(j, &(_, _, m, _))| Circle::new((at(j), m), 4, color.filled())),
                )
                .map_err(plot_error)?;
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight, 14)
    })
}

/// Small charts in a grid of `columns`, each with its own lines over a shared x label.
///
/// # Errors
/// If a file cannot be written.
pub fn grid(
    stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    panels: &[Panel],
    columns: usize,
) -> anyhow::Result<()> {
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns).max(1);
    let size = (320 * columns as u32, 60 + 240 * rows as u32);
    png_and_svg!(stem, size, |root: &DrawingArea<_, Shift>| -> anyhow::Result<()> {
        let body = root.titled(title, ("sans-serif", 22)).map_err(plot_error)?;
        for (panel, area) in panels.iter().zip(body.split_evenly((rows, columns))) {
            let x = span(panel.lines.iter().flat_map(|(_, p)| p.iter().map(|q| q.0)));
            let y = span(panel.lines.iter().flat_map(|(_, p)| p.iter().map(|q| q.1)));
            let mut chart = ChartBuilder::on(&area)
                .caption(&panel.title, ("sans-serif", 14))
                .margin(6)
                .x_label_area_size(30)
                .y_label_area_size(44)
                .build_cartesian_2d(x, y)
                .map_err(plot_error)?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(y_label)
                .label_style(("sans-serif", 11))
                .x_labels(5)
                .y_labels(5)
                .draw()
                .map_err(plot_error)?;
            for (k, (label, points)) in panel.lines.iter().enumerate() {
                let color = Palette99::pick(k).to_rgba();
                let series = chart
                    .draw_series(LineSeries::new(points.iter().copied(), color.stroke_width(1)))
                    .map_err(plot_error)?;
                if panel.lines.len() > 1 {
                    series.label(label.as_str()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 14, y)], color.stroke_width(2))
                    });
                }
            }
            if panel.lines.len() > 1 {
                legend(&mut chart, SeriesLabelPosition::UpperRight, 10)?;
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_figure_is_written_as_png_and_svg() {
        let dir = tempfile::tempdir().unwrap();
        let series = vec![
            Series {
                label: "a".into(),
                points: vec![(50.0, -200.0, Some(10.0)), (100.0, -150.0, Some(20.0))],
            },
            Series { label: "b".into(), points: vec![(50.0, -190.0, None), (100.0, -120.0, None)] },
        ];
        curves(&dir.path().join("curves"), "Curves", "reward", &series).unwrap();
        let values = |m| {
            vec![
                ("[-0.6, -0.55)".to_owned(), m - 2.0, m, m + 2.0),
                ("[-0.55, -0.5)".to_owned(), m, m + 5.0, m + 6.0),
            ]
        };
        bars(
            &dir.path().join("bars"),
            "Bars",
            "start position",
            "steps",
            &[Bars { label: "a".into(), values: values(-120.0) }],
        )
        .unwrap();
        let panel =
            |t: &str| Panel { title: t.into(), lines: vec![("x".into(), vec![(0.0, 1.0), (1.0, 2.0)])] };
        grid(&dir.path().join("grid"), "Grid", "t", "x", &[panel("1"), panel("2"), panel("3")], 2).unwrap();
        for stem in ["curves", "bars", "grid"] {
            for file in files(&dir.path().join(stem)) {
                let size = std::fs::metadata(&file).unwrap().len();
                assert!(size > 1000, "{} has {size} bytes", file.display());
            }
        }
        let svg = std::fs::read_to_string(dir.path().join("curves.svg")).unwrap();
        assert!(svg.contains("<svg") && svg.contains("training episode"));
    }
}
