//! PNG plots (plotters, drawn into a buffer, encoded by `image`, written whole or not at all):
//! a sweep's metric against one varied key or as a heatmap over two, and panels of named
//! curves over a shared x axis (the seed study's plots).

use std::path::Path;
use std::sync::Once;

use anyhow::{Result, bail};
use image::ImageEncoder as _;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

use covtune_core::atomic::write_atomic;
use covtune_core::metrics::{MetricInfo, MetricKey};
use covtune_core::sweep::{Axis, Grid, PointResult};

/// Size of a plot [px].
const SIZE: (u32, u32) = (1000, 700);

/// The one font plots use: the app's own (egui's Ubuntu Light), so no system font is needed.
fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font, shipped with egui.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

/// `key [unit]`, the label of an axis.
fn label(key: &str, unit: &str) -> String {
    if unit.is_empty() {
        key.to_owned()
    } else {
        format!("{key} [{unit}]")
    }
}

fn axis_label(axis: &Axis) -> String {
    label(&axis.param.name(), axis.param.unit)
}

/// Writes the plot of `metric` over `grid`'s points (`results`, in any order) to `path`: a
/// curve for one axis, a heatmap for two. Diverged runs and NaN values are left out (a curve's
/// gap, a grey cell).
pub fn sweep_png(
    path: &Path,
    grid: &Grid,
    results: &[PointResult],
    metric: MetricKey,
) -> Result<()> {
    let info = metric.info();
    register_font();
    let (w, h) = SIZE;
    let mut buffer = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        match grid.axes.as_slice() {
            [axis] => curve(&root, axis, grid, results, info)?,
            [x, y] => heatmap(&root, x, y, results, info)?,
            _ => bail!(
                "--plot draws one or two varied keys, not {}",
                grid.axes.len()
            ),
        }
        root.present()?;
    }
    write_png(path, &buffer, SIZE)
}

/// Encodes an RGB buffer of `size` as PNG and writes it to `path` whole or not at all.
fn write_png(path: &Path, buffer: &[u8], (w, h): (u32, u32)) -> Result<()> {
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png).write_image(
        buffer,
        w,
        h,
        image::ExtendedColorType::Rgb8,
    )?;
    write_atomic(path, |tmp| {
        std::fs::write(tmp, &png).map_err(|source| covtune_core::atomic::AtomicError::Write {
            path: path.to_owned(),
            source,
        })
    })?;
    Ok(())
}

/// The metric's value at each point that did not diverge.
fn value(info: &MetricInfo, r: &PointResult) -> Option<f64> {
    let v = info.of(&r.metrics).as_f64();
    (!r.metrics.diverged && v.is_finite()).then_some(v)
}

/// A range around `lo..hi` that is never empty.
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        let pad = if lo == 0.0 { 1.0 } else { 0.05 * lo.abs() };
        (lo - pad, hi + pad)
    }
}

fn curve(
    root: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    axis: &Axis,
    grid: &Grid,
    results: &[PointResult],
    info: &MetricInfo,
) -> Result<()> {
    let mut points: Vec<(f64, Option<f64>)> = results
        .iter()
        .map(|r| (grid.point(r.index)[0], value(info, r)))
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    let ys: Vec<f64> = points.iter().filter_map(|p| p.1).collect();
    let (y0, y1) = padded(
        ys.iter().copied().fold(f64::INFINITY, f64::min),
        ys.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    let (y0, y1) = if ys.is_empty() { (0.0, 1.0) } else { (y0, y1) };
    let (x0, x1) = (axis.lo.min(axis.hi), axis.lo.max(axis.hi));
    let caption = format!("{} over {}", info.key, axis.param.name());
    let style = ShapeStyle::from(&BLUE).stroke_width(2);
    let segments = segments(&points);
    macro_rules! draw {
        ($x:expr) => {{
            let mut chart = ChartBuilder::on(root)
                .caption(&caption, ("sans-serif", 26))
                .margin(20)
                .x_label_area_size(55)
                .y_label_area_size(90)
                .build_cartesian_2d($x, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc(axis_label(axis))
                .y_desc(label(info.key, info.unit))
                .axis_desc_style(("sans-serif", 20))
                .label_style(("sans-serif", 16))
                .draw()?;
            for run in &segments {
                chart.draw_series(LineSeries::new(run.iter().copied(), style))?;
            }
            chart.draw_series(
                points
                    .iter()
                    .filter_map(|&(x, y)| y.map(|y| Circle::new((x, y), 4, BLUE.filled()))),
            )?;
        }};
    }
    let (x0, x1) = if x1 > x0 { (x0, x1) } else { padded(x0, x1) };
    if axis.log {
        draw!((x0..x1).log_scale());
    } else {
        draw!(x0..x1);
    }
    Ok(())
}

/// The runs of consecutive points that have a value (a diverged point breaks the curve).
fn segments(points: &[(f64, Option<f64>)]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = vec![Vec::new()];
    for &(x, y) in points {
        match y {
            Some(y) => {
                if let Some(run) = runs.last_mut() {
                    run.push((x, y));
                }
            }
            None => runs.push(Vec::new()),
        }
    }
    runs.retain(|r| !r.is_empty());
    runs
}

fn heatmap(
    root: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    x_axis: &Axis,
    y_axis: &Axis,
    results: &[PointResult],
    info: &MetricInfo,
) -> Result<()> {
    let (nx, ny) = (x_axis.count, y_axis.count);
    let mut cells = vec![None; nx * ny];
    for r in results {
        let (i, j) = (r.index / ny, r.index % ny);
        cells[i * ny + j] = value(info, r);
    }
    let known: Vec<f64> = cells.iter().flatten().copied().collect();
    let lo = known.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = known.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (plot, bar) = root.split_horizontally(SIZE.0 - 150);
    let x_values = x_axis.values();
    let y_values = y_axis.values();
    let tick = |values: &[f64], v: f64| {
        let i = v.floor();
        if v - i > 0.4 && v - i < 0.6 && i >= 0.0 && (i as usize) < values.len() {
            format!("{:.4}", values[i as usize])
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_owned()
        } else {
            String::new()
        }
    };
    let mut chart = ChartBuilder::on(&plot)
        .caption(
            format!(
                "{} over {} and {}",
                info.key,
                x_axis.param.name(),
                y_axis.param.name()
            ),
            ("sans-serif", 24),
        )
        .margin(20)
        .x_label_area_size(55)
        .y_label_area_size(90)
        .build_cartesian_2d(0.0..nx as f64, 0.0..ny as f64)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(2 * nx + 1)
        .y_labels(2 * ny + 1)
        .x_label_formatter(&|v| tick(&x_values, *v))
        .y_label_formatter(&|v| tick(&y_values, *v))
        .x_desc(axis_label(x_axis))
        .y_desc(axis_label(y_axis))
        .axis_desc_style(("sans-serif", 20))
        .label_style(("sans-serif", 15))
        .draw()?;
    let colour = |v: f64| {
        let f = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
        ViridisRGB::get_color(f)
    };
    chart.draw_series(
        (0..nx)
            .flat_map(|i| (0..ny).map(move |j| (i, j)))
            .map(|(i, j)| {
                let fill = cells[i * ny + j].map_or(RGBColor(190, 190, 190), colour);
                Rectangle::new(
                    [(i as f64, j as f64), (i as f64 + 1.0, j as f64 + 1.0)],
                    fill.filled(),
                )
            }),
    )?;
    // The colour bar: the metric's range from bottom to top.
    let (b0, b1) = if known.is_empty() {
        (0.0, 1.0)
    } else {
        padded(lo, hi)
    };
    let (b0, b1) = if hi > lo { (lo, hi) } else { (b0, b1) };
    let mut scale = ChartBuilder::on(&bar)
        .margin_top(70)
        .margin_bottom(75)
        .margin_right(10)
        .y_label_area_size(85)
        .build_cartesian_2d(0.0..1.0, b0..b1)?;
    scale
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(label(info.key, info.unit))
        .axis_desc_style(("sans-serif", 16))
        .label_style(("sans-serif", 14))
        .draw()?;
    let steps = 100;
    scale.draw_series((0..steps).map(|k| {
        let a = b0 + (b1 - b0) * k as f64 / steps as f64;
        let b = b0 + (b1 - b0) * (k + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], colour(0.5 * (a + b)).filled())
    }))?;
    Ok(())
}

/// One named curve of a [`Panel`].
#[derive(Clone)]
pub struct Series {
    /// Its name in the legend.
    pub name: String,
    /// Its points, in order of x.
    pub points: Vec<(f64, f64)>,
}

/// One chart of [`panels_png`]: its y axis and curves.
pub struct Panel {
    /// The y axis's label, with its unit.
    pub y_label: String,
    /// The curves.
    pub series: Vec<Series>,
}

/// The colours of a panel's curves, in order (then again from the first).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Writes `panels` stacked top to bottom over one x axis (`x_label`, its range from the data)
/// to `path`, each with its own y range from its data and a legend, under `caption`.
pub fn panels_png(path: &Path, caption: &str, x_label: &str, panels: &[Panel]) -> Result<()> {
    if panels.is_empty() {
        bail!("{}: no panel to draw", path.display());
    }
    register_font();
    let size = (1250, 80 + 300 * panels.len() as u32);
    let mut buffer = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, size).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(caption, ("sans-serif", 26))?;
        let all = panels
            .iter()
            .flat_map(|p| &p.series)
            .flat_map(|s| &s.points);
        let (x0, x1) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(x, _)| {
            (lo.min(x), hi.max(x))
        });
        let (x0, x1) = if x0 < x1 { (x0, x1) } else { padded(x0, x1) };
        for (area, panel) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
            // The chart on the left, its legend in a strip on the right (never over a curve).
            let (chart_area, legend_area) = area.split_horizontally(size.0 - 290);
            let ys = panel.series.iter().flat_map(|s| &s.points).map(|p| p.1);
            let (y0, y1) = ys
                .filter(|y| y.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
                    (lo.min(y), hi.max(y))
                });
            let (y0, y1) = if y0.is_finite() {
                padded(y0, y1)
            } else {
                (0.0, 1.0)
            };
            let mut chart = ChartBuilder::on(&chart_area)
                .margin(15)
                .x_label_area_size(45)
                .y_label_area_size(90)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(&panel.y_label)
                .axis_desc_style(("sans-serif", 18))
                .label_style(("sans-serif", 15))
                .draw()?;
            for (i, series) in panel.series.iter().enumerate() {
                let colour = PALETTE[i % PALETTE.len()];
                let style = ShapeStyle::from(&colour).stroke_width(2);
                chart.draw_series(LineSeries::new(series.points.iter().copied(), style))?;
                let y = 25 + 24 * i as i32;
                legend_area.draw(&PathElement::new(vec![(5, y), (35, y)], style))?;
                legend_area.draw(&Text::new(
                    series.name.clone(),
                    (42, y - 9),
                    ("sans-serif", 16).into_font(),
                ))?;
            }
        }
        root.present()?;
    }
    write_png(path, &buffer, size)
}
