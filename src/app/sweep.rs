//! The Sweep panel: one or two keys over a range, an objective, the grid run in the background
//! (`covtune_core::sweep::run`, on every core) with progress; the curve (one key) or the map of
//! cells (two keys) of the objective, where a click applies that point's values to the live run.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use egui::{Color32, RichText, Ui};

use super::background::Background;
use egui_plot::{Line, Plot, PlotPoint, Points, Polygon};

use covtune_core::metrics::{Better, METRICS, MetricInfo, MetricKey};
use covtune_core::preset::{Kind, Param, Preset, SCHEMA};
use covtune_core::sweep::{self, Axis, Grid, PointResult, Shard};

/// Most values per key (a grid of at most 20 x 20 runs).
pub const MAX_VALUES: usize = 20;

/// One key of the sweep as the panel edits it.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisEdit {
    /// The key (`section.key`).
    pub key: String,
    /// First and last value, in the key's unit.
    pub lo: f64,
    /// See `lo`.
    pub hi: f64,
    /// Number of values.
    pub count: usize,
    /// Spaced evenly in the logarithm.
    pub log: bool,
}

impl AxisEdit {
    /// The axis `covtune sweep --vary` would read from the same values (checked there).
    fn axis(&self) -> Result<Axis, String> {
        let log = if self.log { ":log" } else { "" };
        let text = format!("{}={}:{}:{}{log}", self.key, self.lo, self.hi, self.count);
        Axis::parse(&text).map_err(|e| e.to_string())
    }
}

/// A sweep running on its own thread.
struct Job {
    done: Arc<AtomicUsize>,
    grid: Grid,
    work: Background<Vec<PointResult>>,
}

/// A finished sweep.
pub struct Finished {
    /// Its grid.
    pub grid: Grid,
    /// Every point's metrics, in order of number.
    pub results: Vec<PointResult>,
    /// The objective it was run for.
    pub objective: &'static MetricInfo,
}

/// The Sweep panel's state.
pub struct SweepPanel {
    /// The first key.
    pub first: AxisEdit,
    /// The second key, when `two`.
    pub second: AxisEdit,
    /// Whether the sweep has two keys.
    pub two: bool,
    /// The metric to minimise (or maximise, if larger is better).
    pub objective: MetricKey,
    job: Option<Job>,
    /// The last finished sweep.
    pub finished: Option<Finished>,
    /// Why the last sweep could not start or failed.
    pub error: Option<String>,
}

impl Default for SweepPanel {
    fn default() -> Self {
        Self {
            first: AxisEdit {
                key: "controller.Kp_long".to_owned(),
                lo: 0.5,
                hi: 4.0,
                count: 8,
                log: true,
            },
            second: AxisEdit {
                key: "controller.Kp_ang".to_owned(),
                lo: 0.5,
                hi: 4.0,
                count: 6,
                log: true,
            },
            two: false,
            objective: MetricKey::path_deviation_rms_m,
            job: None,
            finished: None,
            error: None,
        }
    }
}

/// The keys a sweep can vary: the numbers.
fn numeric(p: &Param) -> bool {
    matches!(
        p.kind,
        Kind::Float { .. } | Kind::Int { .. } | Kind::Cutoff { .. }
    )
}

impl SweepPanel {
    /// Whether a sweep is running.
    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// Starts the sweep of the edited keys on `base` in the background.
    pub fn start(&mut self, base: &Preset) {
        self.error = None;
        let mut edits = vec![&self.first];
        if self.two {
            edits.push(&self.second);
        }
        let grid = edits
            .into_iter()
            .map(AxisEdit::axis)
            .collect::<Result<Vec<_>, _>>()
            .and_then(|axes| Grid::new(axes).map_err(|e| e.to_string()));
        let grid = match grid {
            Ok(grid) => grid,
            Err(e) => {
                self.error = Some(e);
                return;
            }
        };
        let done = Arc::new(AtomicUsize::new(0));
        let (counter, base, run_grid) = (done.clone(), base.clone(), grid.clone());
        let spawned = Background::spawn("sweep", move || {
            let progress = |n: usize, _total: usize| counter.store(n, Ordering::Relaxed);
            sweep::run(&base, None, &run_grid, Shard::ALL, &progress).map_err(|e| e.to_string())
        });
        match spawned {
            Ok(work) => self.job = Some(Job { done, grid, work }),
            Err(e) => self.error = Some(e),
        }
    }

    /// Collects a finished sweep, if the running one has finished.
    pub fn poll(&mut self) {
        if !self.job.as_ref().is_some_and(|j| j.work.is_finished()) {
            return;
        }
        let Some(job) = self.job.take() else {
            return;
        };
        match job.work.join() {
            Ok(results) => {
                self.finished = Some(Finished {
                    grid: job.grid,
                    results,
                    objective: self.objective.info(),
                });
            }
            Err(e) => self.error = Some(e),
        }
    }

    /// The panel; returns `base` with a clicked point's values set, if one was clicked.
    pub fn ui(&mut self, ui: &mut Ui, base: &Preset) -> Option<Preset> {
        self.poll();
        let mut apply = None;
        egui::CollapsingHeader::new("Sweep")
            .default_open(false)
            .show(ui, |ui| {
                ui.add_enabled_ui(!self.running(), |ui| {
                    axis_ui(ui, "key", &mut self.first, base);
                    ui.checkbox(&mut self.two, "second key");
                    if self.two {
                        axis_ui(ui, "key 2", &mut self.second, base);
                    }
                    ui.horizontal(|ui| {
                        ui.label("objective");
                        egui::ComboBox::from_id_salt("sweep objective")
                            .selected_text(self.objective.name())
                            .show_ui(ui, |ui| {
                                for m in METRICS.iter().filter(|m| m.better != Better::Neither) {
                                    ui.selectable_value(&mut self.objective, m.id, m.key);
                                }
                            });
                        if ui.button("▶ Run sweep").clicked() {
                            self.start(base);
                        }
                    });
                });
                if let Some(job) = &self.job {
                    let total = job.grid.len();
                    let done = job.done.load(Ordering::Relaxed);
                    ui.add(
                        egui::ProgressBar::new(done as f32 / total as f32)
                            .text(format!("{done} / {total} runs")),
                    );
                    ui.ctx()
                        .request_repaint_after(std::time::Duration::from_millis(100));
                }
                if let Some(e) = &self.error {
                    ui.colored_label(Color32::from_rgb(220, 60, 60), e);
                }
                let clicked = self
                    .finished
                    .as_ref()
                    .and_then(|finished| Some((finished, finished_ui(ui, finished)?)))
                    .map(|(finished, index)| finished.grid.preset(base, index));
                match clicked {
                    Some(Ok(preset)) => apply = Some(preset),
                    // The point's values do not go on the live run's settings (a cutoff above
                    // half the loop rate set since, say): say why instead of doing nothing.
                    Some(Err(e)) => self.error = Some(format!("cannot apply that point: {e}")),
                    None => {}
                }
            });
        apply
    }
}

/// One key's row: the key (those that act on `base`), from, to, count, log spacing.
fn axis_ui(ui: &mut Ui, label: &str, edit: &mut AxisEdit, base: &Preset) {
    ui.horizontal(|ui| {
        ui.label(label);
        egui::ComboBox::from_id_salt(("sweep key", label))
            .selected_text(edit.key.clone())
            .show_ui(ui, |ui| {
                for p in SCHEMA
                    .iter()
                    .filter(|p| numeric(p) && p.acts.holds(&base.settings))
                {
                    let name = p.name();
                    if ui.selectable_label(edit.key == name, &name).clicked() {
                        edit.key = name;
                    }
                }
            });
        let unit = SCHEMA
            .iter()
            .find(|p| p.name() == edit.key)
            .map_or("", |p| p.unit);
        ui.add(
            egui::DragValue::new(&mut edit.lo)
                .speed(0.01)
                .prefix("from "),
        );
        ui.add(
            egui::DragValue::new(&mut edit.hi)
                .speed(0.01)
                .prefix("to ")
                .suffix(format!(" {unit}")),
        );
        ui.add(
            egui::DragValue::new(&mut edit.count)
                .range(1..=MAX_VALUES)
                .suffix(" values"),
        );
        ui.checkbox(&mut edit.log, "log");
    });
}

/// The objective's value of every point (NaN for a diverged run).
fn objective_values(finished: &Finished) -> Vec<f64> {
    finished
        .results
        .iter()
        .map(|r| {
            if r.metrics.diverged {
                f64::NAN
            } else {
                finished.objective.of(&r.metrics).as_f64()
            }
        })
        .collect()
}

/// The best point, its value line, and the curve or cell map; the number of a clicked point.
fn finished_ui(ui: &mut Ui, finished: &Finished) -> Option<usize> {
    let objective = finished.objective;
    let values = objective_values(finished);
    let maximise = objective.better == Better::Higher;
    if let Some(best) = sweep::best(&finished.results, objective.id, maximise) {
        ui.label(format!(
            "best: {} gives {} {:.4} {}",
            finished.grid.describe(best),
            objective.key,
            values[best],
            objective.unit
        ));
    }
    ui.label(RichText::new("click a point to apply its values to the live run").weak());
    let axes = &finished.grid.axes;
    if axes.len() == 1 {
        let xs = axes[0].values();
        let points: Vec<[f64; 2]> = xs.iter().zip(&values).map(|(&x, &y)| [x, y]).collect();
        let response = Plot::new("sweep curve")
            .height(180.0)
            .x_axis_label(format!("{} [{}]", axes[0].param.name(), axes[0].param.unit))
            .y_axis_label(format!("{} [{}]", objective.key, objective.unit))
            .show(ui, |p| {
                p.line(Line::new(objective.key, points.clone()));
                p.points(Points::new("points", points).radius(3.0));
                p.pointer_coordinate()
            });
        let at = response.inner.filter(|_| response.response.clicked());
        at.and_then(|at| nearest_value(&xs, at.x))
    } else {
        cells_ui(ui, finished, &values)
    }
}

/// The value of `xs` nearest `x`: its index.
pub fn nearest_value(xs: &[f64], x: f64) -> Option<usize> {
    (0..xs.len()).min_by(|&a, &b| (xs[a] - x).abs().total_cmp(&(xs[b] - x).abs()))
}

/// The point number of the cell at plot coordinates (`x`, `y`) of a two-key sweep drawn as
/// cells: cell (i, j), value i of the first key and j of the second, covers [i, i + 1) x
/// [j, j + 1); the second key varies fastest.
pub fn cell_at(counts: [usize; 2], x: f64, y: f64) -> Option<usize> {
    let (i, j) = (x.floor(), y.floor());
    let inside = |v: f64, n: usize| v >= 0.0 && v < n as f64;
    (inside(i, counts[0]) && inside(j, counts[1])).then(|| i as usize * counts[1] + j as usize)
}

/// A two-key sweep as cells coloured by the objective (dark blue best, yellow worst; grey a
/// diverged run), the key values at the cells' centres; the number of a clicked cell.
fn cells_ui(ui: &mut Ui, finished: &Finished, values: &[f64]) -> Option<usize> {
    let axes = &finished.grid.axes;
    let counts = [axes[0].count, axes[1].count];
    let finite = values.iter().copied().filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    let good_first = finished.objective.better == Better::Higher;
    let colour = |v: f64| {
        if !v.is_finite() {
            return Color32::GRAY;
        }
        let mut t = if hi > lo { (v - lo) / (hi - lo) } else { 0.0 };
        if good_first {
            t = 1.0 - t;
        }
        let lerp = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * t) as u8;
        Color32::from_rgb(lerp(40, 250), lerp(30, 230), lerp(120, 40))
    };
    let tick = |axis: &Axis| {
        let values = axis.values();
        move |mark: egui_plot::GridMark, _: &std::ops::RangeInclusive<f64>| {
            let k = (mark.value - 0.5).round();
            if (mark.value - 0.5 - k).abs() < 1e-9 && k >= 0.0 && (k as usize) < values.len() {
                format!("{:.3}", values[k as usize])
            } else {
                String::new()
            }
        }
    };
    // One grid mark at each cell's centre, labelled with the key's value there.
    let centres = |n: usize| {
        move |_: egui_plot::GridInput| {
            (0..n)
                .map(|k| egui_plot::GridMark {
                    value: k as f64 + 0.5,
                    step_size: 1.0,
                })
                .collect()
        }
    };
    let response = Plot::new("sweep cells")
        .height(220.0)
        .x_axis_label(format!("{} [{}]", axes[0].param.name(), axes[0].param.unit))
        .y_axis_label(format!("{} [{}]", axes[1].param.name(), axes[1].param.unit))
        .x_grid_spacer(centres(counts[0]))
        .y_grid_spacer(centres(counts[1]))
        .x_axis_formatter(tick(&axes[0]))
        .y_axis_formatter(tick(&axes[1]))
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .show(ui, |p| {
            for (index, &v) in values.iter().enumerate() {
                let (i, j) = ((index / counts[1]) as f64, (index % counts[1]) as f64);
                let square = vec![[i, j], [i + 1.0, j], [i + 1.0, j + 1.0], [i, j + 1.0]];
                p.polygon(
                    Polygon::new(format!("{v:.4}"), square)
                        .fill_color(colour(v))
                        .stroke(egui::Stroke::new(0.5, Color32::BLACK)),
                );
            }
            p.pointer_coordinate()
        });
    let (best, worst) = if good_first { (hi, lo) } else { (lo, hi) };
    ui.label(
        RichText::new(format!(
            "dark blue: best ({best:.4} {unit}), yellow: worst ({worst:.4} {unit}), grey: diverged",
            unit = finished.objective.unit
        ))
        .weak(),
    );
    let at: Option<PlotPoint> = response.inner.filter(|_| response.response.clicked());
    at.and_then(|at| cell_at(counts, at.x, at.y))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cell_is_its_first_keys_value_times_the_second_count_plus_the_second() {
        // 3 x 4 cells: (0, 0) is point 0, (0, 3) point 3, (1, 0) point 4, (2, 3) point 11.
        assert_eq!(cell_at([3, 4], 0.5, 0.5), Some(0));
        assert_eq!(cell_at([3, 4], 0.01, 3.99), Some(3));
        assert_eq!(cell_at([3, 4], 1.0, 0.0), Some(4));
        assert_eq!(cell_at([3, 4], 2.9, 3.2), Some(11));
        for (x, y) in [(-0.1, 0.5), (3.0, 0.5), (0.5, 4.0), (0.5, -2.0)] {
            assert_eq!(cell_at([3, 4], x, y), None, "{x} {y}");
        }
    }

    #[test]
    fn a_click_takes_the_nearest_value() {
        let xs = [0.5, 1.0, 2.0, 4.0];
        assert_eq!(nearest_value(&xs, 0.0), Some(0));
        assert_eq!(nearest_value(&xs, 1.4), Some(1));
        assert_eq!(nearest_value(&xs, 1.6), Some(2));
        assert_eq!(nearest_value(&xs, 9.0), Some(3));
        assert_eq!(nearest_value(&[], 1.0), None);
    }
}
