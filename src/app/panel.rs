//! The control panel: a widget for every preset key (from the schema that validates presets),
//! run controls, progress, metrics with pinned-run and what-if columns, preset load and save.
//! It only reads and changes its own state and returns [`Action`]s.

use egui::{Color32, RichText, Ui};

use super::session::{Action, MAX_PINS, SPEEDS, Status};
use covtune_core::atomic::write_text;
use covtune_core::metrics::{Better, METRICS, MetricGroup, Metrics, TurnReport};
use covtune_core::preset::{CUTOFF_UNSET, Group, Kind, Param, Preset, SCHEMA, Value};
use covtune_rerun::PlotWindow;

/// Red of errors and worse metrics.
const BAD: Color32 = Color32::from_rgb(220, 60, 60);
/// Green of better metrics.
const GOOD: Color32 = Color32::from_rgb(60, 170, 80);
/// Orange of a setting that differs from the loaded preset.
const CHANGED: Color32 = Color32::from_rgb(230, 160, 40);

/// What-if preview state for the edited settings.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Preview {
    /// Nothing asked yet.
    #[default]
    None,
    /// Being simulated.
    Pending,
    /// Final metrics of a whole run with the edited settings.
    Done(Box<Metrics>),
    /// The settings cannot be run.
    Failed(String),
}

/// The panel's state.
pub struct Panel {
    /// The values the widgets show and the session runs.
    pub edited: Preset,
    /// The preset as loaded: reset target and reference of the "changed" marks.
    pub loaded: Preset,
    /// Path field for loading and saving presets.
    pub preset_path: String,
    /// Last message of a load or save.
    pub message: Option<String>,
    /// Latest session status.
    pub status: Status,
    /// What-if preview of `edited`.
    pub preview: Preview,
    /// Preset files offered in the picker.
    pub known_presets: Vec<String>,
    /// Why the last change of a setting was refused, if it was.
    pub setting_error: Option<String>,
    /// Text of the map path field (applied on Enter or focus loss).
    map_text: String,
    /// Simulated time \[s\] the viewer's time cursor should move to (a clicked turn); the
    /// window takes it.
    pub seek_s: Option<f64>,
    /// The Sweep panel.
    pub sweep: super::sweep::SweepPanel,
    /// The Tune panel.
    pub tune: super::tune::TunePanel,
    /// Width of the settings' name and value columns \[points\]: the widest cell seen in
    /// any group, so that every group's grid puts its columns at the same x.
    columns: [f32; 2],
    /// How many times a loop's Bode plots have been built (they are skipped while scrolled
    /// out of sight: the frame-cost tests count them).
    pub bode_builds: u64,
}

impl Panel {
    /// A panel showing `preset` (loaded from `path`).
    pub fn new(preset: Preset, path: &str) -> Self {
        let map_text = preset.settings.map.file.clone();
        Self {
            edited: preset.clone(),
            loaded: preset,
            preset_path: path.to_owned(),
            message: None,
            status: Status::default(),
            preview: Preview::None,
            known_presets: Vec::new(),
            setting_error: None,
            map_text,
            seek_s: None,
            sweep: super::sweep::SweepPanel::default(),
            tune: super::tune::TunePanel::default(),
            columns: [0.0; 2],
            bode_builds: 0,
        }
    }

    /// Draw the panel; returns what the session should do.
    pub fn ui(&mut self, ui: &mut Ui) -> Vec<Action> {
        let mut actions = Vec::new();
        self.shortcuts(ui, &mut actions);
        ui.heading("covtune");
        self.run_controls_ui(ui, &mut actions);
        ui.separator();
        egui::ScrollArea::vertical()
            .auto_shrink([false, false])
            .show(ui, |ui| {
                self.metrics_ui(ui, &mut actions);
                ui.separator();
                if let Some(point) = self.sweep.ui(ui, &self.edited) {
                    // A clicked point of the sweep: its values on the edited settings.
                    self.edited = point;
                    actions.push(Action::Settings(Box::new(self.edited.clone())));
                }
                if let Some(tuned) = self.tune.ui(ui, &self.edited) {
                    // Apply: the values found on the edited settings.
                    self.edited = tuned;
                    actions.push(Action::Settings(Box::new(self.edited.clone())));
                }
                ui.separator();
                self.presets_ui(ui, &mut actions);
                ui.separator();
                ui.label(
                    RichText::new("live: applies at the next tick · restart: restarts the run")
                        .weak(),
                );
                if let Some(error) = &self.setting_error {
                    ui.colored_label(BAD, error);
                }
                let mut changed = false;
                // Only the chosen controller's settings (and the shared ones) are shown.
                let kind = self.edited.settings.run.controller.kind;
                for group in Group::ALL {
                    if !SCHEMA
                        .iter()
                        .any(|p| p.group == group && p.applies_to(kind))
                    {
                        continue;
                    }
                    egui::CollapsingHeader::new(group.title())
                        .default_open(true)
                        .show(ui, |ui| {
                            egui::Grid::new(group.title())
                                .num_columns(4)
                                .striped(true)
                                .show(ui, |ui| {
                                    for param in SCHEMA
                                        .iter()
                                        .filter(|p| p.group == group && p.applies_to(kind))
                                    {
                                        changed |= self.param_ui(ui, param);
                                        ui.end_row();
                                    }
                                });
                        });
                }
                if changed {
                    actions.push(Action::Settings(Box::new(self.edited.clone())));
                }
            });
        actions
    }

    fn shortcuts(&mut self, ui: &mut Ui, actions: &mut Vec<Action>) {
        if ui.ctx().egui_wants_keyboard_input() {
            return;
        }
        ui.input(|i| {
            if i.key_pressed(egui::Key::Space) {
                actions.push(if self.status.playing {
                    Action::Pause
                } else {
                    Action::Play
                });
            }
            if i.key_pressed(egui::Key::N) || i.key_pressed(egui::Key::ArrowRight) {
                actions.push(Action::Step);
            }
            if i.key_pressed(egui::Key::R) {
                actions.push(Action::Reset);
            }
            let keys = [
                egui::Key::Num1,
                egui::Key::Num2,
                egui::Key::Num3,
                egui::Key::Num4,
                egui::Key::Num5,
                egui::Key::Num6,
            ];
            for (key, speed) in keys.into_iter().zip(SPEEDS) {
                if i.key_pressed(key) {
                    actions.push(Action::SetSpeed(speed));
                }
            }
        });
    }

    fn run_controls_ui(&mut self, ui: &mut Ui, actions: &mut Vec<Action>) {
        ui.horizontal(|ui| {
            let playing = self.status.playing;
            if ui
                .button(if playing { "⏸ Pause" } else { "▶ Play" })
                .on_hover_text("Space")
                .clicked()
            {
                actions.push(if playing { Action::Pause } else { Action::Play });
            }
            if ui
                .button("⏭ Step")
                .on_hover_text("N or →: one controller tick")
                .clicked()
            {
                actions.push(Action::Step);
            }
            if ui
                .button("⟲ Reset")
                .on_hover_text("R: restart at t = 0")
                .clicked()
            {
                actions.push(Action::Reset);
            }
        });
        ui.horizontal(|ui| {
            ui.label("Speed");
            for (n, speed) in SPEEDS.into_iter().enumerate() {
                let selected = self.status.speed == Some(speed);
                if ui
                    .selectable_label(selected, speed.label())
                    .on_hover_text(format!("key {}", n + 1))
                    .clicked()
                {
                    actions.push(Action::SetSpeed(speed));
                }
            }
        });
        ui.horizontal(|ui| {
            ui.label("Plots show").on_hover_text(
                "How much simulated time the plots show, the time cursor at their right edge \
                 (choosing one resets the plots' zoom)",
            );
            for window in PlotWindow::ALL {
                let label = match window.seconds() {
                    Some(s) if s < 60.0 => format!("last {s:.0} s"),
                    Some(s) => format!("last {:.0} min", s / 60.0),
                    None => "whole run".to_owned(),
                };
                if ui
                    .selectable_label(self.status.plot_window == window, label)
                    .clicked()
                {
                    actions.push(Action::SetPlotWindow(window));
                }
            }
            let mut trail = self.status.show_trail;
            if ui
                .checkbox(&mut trail, "centreline trail")
                .on_hover_text("The thin line of the robot's path over the swath")
                .changed()
            {
                actions.push(Action::ShowTrail(trail));
            }
        });
        let s = &self.status;
        let fraction = if s.planned_s > 0.0 {
            (s.sim_time_s / s.planned_s).clamp(0.0, 1.0) as f32
        } else {
            0.0
        };
        let coverage = s
            .metrics
            .as_ref()
            .map(|m| format!(", floor coverage {:.1} %", m.floor_coverage_pct))
            .unwrap_or_default();
        ui.add(egui::ProgressBar::new(fraction).text(format!(
            "{:.1} / {:.1} s simulated{coverage}",
            s.sim_time_s, s.planned_s
        )));
        ui.label(format!(
            "run {} · {} controller ticks{}",
            s.run_id,
            s.ticks,
            if s.done { " · finished" } else { "" }
        ));
        for error in [&s.error, &s.recording_error].into_iter().flatten() {
            ui.colored_label(BAD, error);
        }
    }

    fn metrics_ui(&mut self, ui: &mut Ui, actions: &mut Vec<Action>) {
        egui::CollapsingHeader::new("Metrics")
            .default_open(true)
            .show(ui, |ui| {
                ui.horizontal(|ui| {
                    if ui
                        .button("📌 Pin this run")
                        .on_hover_text(format!(
                            "keep its metrics and plots to compare with (up to {MAX_PINS}; \
                             the oldest goes first)"
                        ))
                        .clicked()
                    {
                        actions.push(Action::Pin);
                    }
                    for (index, pin) in self.status.pins.iter().enumerate() {
                        let [r, g, b] = pin.colour;
                        ui.label(RichText::new("■").color(Color32::from_rgb(r, g, b)));
                        ui.label(&pin.name).on_hover_text(&pin.origin);
                        if ui
                            .small_button("✖")
                            .on_hover_text(format!("unpin {}", pin.name))
                            .clicked()
                        {
                            actions.push(Action::Unpin(index));
                        }
                    }
                    match &self.preview {
                        Preview::Pending => {
                            ui.spinner();
                            ui.label("what-if: simulating…");
                        }
                        Preview::Failed(e) => {
                            ui.colored_label(BAD, e);
                        }
                        _ => {}
                    }
                });
                let Some(live) = self.status.metrics.clone() else {
                    ui.label("(metrics appear once the run goes)");
                    return;
                };
                let what_if = match &self.preview {
                    Preview::Done(m) => Some(m.as_ref().clone()),
                    _ => None,
                };
                let pins = &self.status.pins;
                egui::Grid::new("metrics").striped(true).show(ui, |ui| {
                    ui.strong("metric");
                    ui.strong("live");
                    ui.strong("unit");
                    for pin in pins {
                        let [r, g, b] = pin.colour;
                        ui.label(
                            RichText::new(format!("Δ {}", pin.name))
                                .strong()
                                .color(Color32::from_rgb(r, g, b)),
                        )
                        .on_hover_text(format!(
                            "live minus {} ({}): green better, red worse",
                            pin.name, pin.origin
                        ));
                    }
                    if pins.is_empty() {
                        ui.strong("Δ pin");
                    }
                    ui.strong("what-if (end)");
                    ui.end_row();
                    for group in MetricGroup::ALL {
                        ui.strong(group.title());
                        ui.end_row();
                        for info in METRICS.iter().filter(|m| m.group == group) {
                            let now = info.of(&live);
                            ui.label(info.key).on_hover_text(info.definition());
                            ui.label(now.text());
                            ui.label(info.unit);
                            for pin in pins {
                                let then = info.of(&pin.metrics).as_f64();
                                diff_label(ui, info.better, now.as_f64() - then);
                            }
                            if pins.is_empty() {
                                ui.label("");
                            }
                            ui.label(
                                what_if
                                    .as_ref()
                                    .map(|m| info.of(m).text())
                                    .unwrap_or_default(),
                            );
                            ui.end_row();
                        }
                    }
                });
                if let Some(t_s) = turns_ui(ui, &live.turn_list) {
                    self.seek_s = Some(t_s);
                }
            });
    }

    fn presets_ui(&mut self, ui: &mut Ui, actions: &mut Vec<Action>) {
        egui::CollapsingHeader::new("Presets")
            .default_open(true)
            .show(ui, |ui| {
                ui.horizontal(|ui| {
                    ui.label("file");
                    ui.text_edit_singleline(&mut self.preset_path);
                });
                ui.horizontal(|ui| {
                    egui::ComboBox::from_id_salt("preset picker")
                        .selected_text("presets/…")
                        .show_ui(ui, |ui| {
                            for name in self.known_presets.clone() {
                                if ui.selectable_label(false, &name).clicked() {
                                    self.preset_path = name;
                                }
                            }
                        });
                    if ui.button("Load").clicked() {
                        self.load(actions);
                    }
                    if ui.button("Save").clicked() {
                        self.save();
                    }
                });
                if let Some(message) = &self.message {
                    ui.label(message);
                }
                let diffs = self.edited.differences_from_defaults();
                egui::CollapsingHeader::new(format!(
                    "{} differences from the upstream defaults",
                    diffs.len()
                ))
                .id_salt("differences")
                .show(ui, |ui| {
                    for (param, value) in diffs {
                        ui.label(format!("{} = {value} {}", param.name(), param.unit));
                    }
                });
            });
    }

    /// Load the preset named in the path field; the run restarts on it.
    pub fn load(&mut self, actions: &mut Vec<Action>) {
        match Preset::load(std::path::Path::new(&self.preset_path)) {
            Ok(preset) => {
                self.map_text = preset.settings.map.file.clone();
                self.edited = preset.clone();
                self.loaded = preset.clone();
                self.message = Some(format!("loaded {}", self.preset_path));
                actions.push(Action::Settings(Box::new(preset)));
            }
            Err(e) => self.message = Some(e.to_string()),
        }
    }

    /// Save the edited settings to the path field (temporary file, then rename).
    pub fn save(&mut self) {
        let path = std::path::PathBuf::from(&self.preset_path);
        self.message = Some(match write_text(&path, &self.edited.to_toml()) {
            Ok(()) => {
                self.loaded = self.edited.clone();
                format!("saved {}", path.display())
            }
            Err(e) => e.to_string(),
        });
    }

    /// One row: label, widget, reset button, live/restart tag. Returns whether it changed.
    fn param_ui(&mut self, ui: &mut Ui, p: &'static Param) -> bool {
        let before = self.edited.value(p);
        let loaded = self.loaded.value(p);
        let mut value = before.clone();
        let color = if before != loaded {
            CHANGED
        } else {
            ui.visuals().text_color()
        };
        // A setting that has no effect in the current configuration is greyed out, with the
        // condition under which it would act on hover.
        let inactive = p.acts_in(&self.edited.settings).err();
        let hover = match &inactive {
            None => format!("{}\nupstream default {}", p.doc, p.default_value()),
            Some(why) => format!("{why}\n{}\nupstream default {}", p.doc, p.default_value()),
        };
        // Each group is a grid of its own: the first two columns take the widest cell of any
        // group (from the frames drawn so far), so the columns line up across groups.
        let [name_w, value_w] = self.columns;
        let enabled = inactive.is_none();
        let cell = |ui: &mut Ui, width: f32, add: &mut dyn FnMut(&mut Ui)| {
            ui.scope(|ui| {
                ui.set_min_width(width);
                if !enabled {
                    ui.disable();
                }
                add(ui);
            })
            .response
            .rect
            .width()
        };
        let (name, widget) = if let (Kind::Bool, Value::Bool(v)) = (&p.kind, &mut value) {
            // A checkbox carries its own label (the key) in the first column.
            let name = cell(ui, name_w, &mut |ui| {
                ui.checkbox(v, RichText::new(p.key).color(color))
                    .on_hover_text(hover.clone())
                    .on_disabled_hover_text(hover.clone());
            });
            (
                name,
                cell(ui, value_w, &mut |ui| {
                    ui.label("");
                }),
            )
        } else {
            let mut id = None;
            let name = cell(ui, name_w, &mut |ui| {
                id = Some(
                    ui.label(RichText::new(p.key).color(color))
                        .on_hover_text(hover.clone())
                        .on_disabled_hover_text(hover.clone())
                        .id,
                );
            });
            let id = id.unwrap_or_else(|| egui::Id::new(p.key));
            let widget = ui
                .scope(|ui| {
                    ui.set_min_width(value_w);
                    if !enabled {
                        ui.disable();
                    }
                    self.widget_ui(ui, p, id, &mut value);
                })
                .response
                .rect
                .width();
            (name, widget)
        };
        self.columns = [name_w.max(name), value_w.max(widget)];
        if ui
            .add_enabled(enabled, egui::Button::new("⟲").small())
            .on_hover_text(format!("reset to {loaded}"))
            .clicked()
        {
            if let Value::Text(t) = &loaded
                && p.kind == Kind::File
            {
                self.map_text = t.clone();
            }
            value = loaded;
        }
        ui.label(
            RichText::new(if enabled {
                p.apply.label()
            } else {
                "no effect"
            })
            .small()
            .weak(),
        )
        .on_hover_text(hover);
        if value == before {
            return false;
        }
        match self.edited.set(p, value) {
            Ok(()) => {
                self.setting_error = None;
                true
            }
            Err(e) => {
                self.setting_error = Some(e.to_string());
                false
            }
        }
    }

    /// The value widget of a non-boolean setting, labelled by the key label `id`.
    fn widget_ui(&mut self, ui: &mut Ui, p: &'static Param, id: egui::Id, value: &mut Value) {
        // Every widget is labelled by the key label in the first column (one label per key).
        match (&p.kind, value) {
            (Kind::Float { min, max, log }, Value::Float(v)) => {
                let old = *v;
                ui.spacing_mut().slider_width = SLIDER_WIDTH;
                let r = ui
                    .add(
                        egui::Slider::new(v, *min..=*max)
                            .logarithmic(*log)
                            .smallest_positive(SMALLEST_POSITIVE)
                            .suffix(format!(" {}", p.unit)),
                    )
                    .labelled_by(id);
                // Fine mode: with Shift held a drag moves the value by a tenth of what the
                // same drag moves it without (from where it was, not to the pointer).
                let touched = r.is_pointer_button_down_on()
                    || r.dragged()
                    || r.drag_started()
                    || r.drag_stopped()
                    || r.clicked();
                if ui.input(|i| i.modifiers.shift) && touched {
                    *v = fine_drag(old, r.drag_delta().x, (*min, *max), *log);
                }
            }
            (Kind::Cutoff { max }, Value::Float(v)) => {
                let loop_rate = self.edited.settings.run.controller.node.loop_rate;
                ui.vertical(|ui| {
                    ui.horizontal(|ui| {
                        let mut set = *v != CUTOFF_UNSET;
                        if ui
                        .checkbox(&mut set, "set")
                        .on_hover_text(
                            "unset (-1) is upstream's fixed filter at a quarter of the loop rate",
                        )
                        .changed()
                    {
                        *v = if set { 2.0 } else { CUTOFF_UNSET };
                    }
                        let mut shown = if set { *v } else { 2.0 };
                        let slider = ui
                            .add_enabled(
                                set,
                                egui::Slider::new(&mut shown, 0.1..=*max)
                                    .logarithmic(true)
                                    .suffix(" Hz"),
                            )
                            .labelled_by(id);
                        if set && slider.changed() {
                            *v = shown;
                        }
                    });
                    let cutoff = (*v != CUTOFF_UNSET).then_some(*v);
                    if bode_ui(ui, p.key, cutoff, loop_rate) {
                        self.bode_builds += 1;
                    }
                });
            }
            (Kind::Int { min, max }, Value::Int(v)) => {
                ui.add(egui::DragValue::new(v).range(*min..=*max))
                    .labelled_by(id);
            }
            (Kind::Choice(options), Value::Text(v)) => {
                egui::ComboBox::from_id_salt(p.key)
                    .selected_text(v.clone())
                    .show_ui(ui, |ui| {
                        for option in *options {
                            ui.selectable_value(v, (*option).to_owned(), *option);
                        }
                    })
                    .response
                    .labelled_by(id);
            }
            (Kind::File, Value::Text(v)) => {
                let r = ui
                    .add(egui::TextEdit::singleline(&mut self.map_text).desired_width(180.0))
                    .labelled_by(id);
                let commit = r.lost_focus() || ui.input(|i| i.key_pressed(egui::Key::Enter));
                if commit && self.map_text != *v {
                    *v = self.map_text.clone();
                }
            }
            _ => {
                ui.label("?");
            }
        }
    }
}

/// Width of a setting's slider \[points\] (egui's default is 100).
pub const SLIDER_WIDTH: f32 = 180.0;
/// The lower end of a logarithmic slider whose range starts at 0.
const SMALLEST_POSITIVE: f64 = 1e-3;
/// How much of the range a drag of the whole slider's width moves in fine mode.
pub const FINE_SHARE: f64 = 0.1;

/// The value after a fine-mode drag of `dx` points from `old`: `dx / SLIDER_WIDTH` of the
/// slider's range (in the logarithm on a logarithmic slider, from `SMALLEST_POSITIVE` where
/// the range starts at 0) times [`FINE_SHARE`], clamped to the range.
pub fn fine_drag(old: f64, dx: f32, (min, max): (f64, f64), log: bool) -> f64 {
    let share = FINE_SHARE * f64::from(dx) / f64::from(SLIDER_WIDTH);
    let new = if log {
        let lo = min.max(SMALLEST_POSITIVE);
        let from = old.max(lo);
        from * (max / lo).powf(share)
    } else {
        old + share * (max - min)
    };
    new.clamp(min, max)
}

/// Width and height of each of a cutoff's two Bode plots \[points\].
const BODE_SIZE: [f32; 2] = [112.0, 56.0];

/// The Bode magnitude and phase of a loop's low-pass filter at `loop_rate` \[Hz\]: the filter
/// `cutoff` \[Hz\] gives (upstream's fixed filter, a quarter of the loop rate, when `None`),
/// from a hundredth of the loop rate to just below half of it, on a logarithmic frequency
/// axis, with the half-power frequency marked.
///
/// Scrolled out of sight, the plots are not built (six egui_plot plots are the costliest part
/// of the panel's frame): the space they took when last drawn is kept, so nothing moves.
/// Whether they were built.
fn bode_ui(ui: &mut Ui, key: &str, cutoff: Option<f64>, loop_rate: f64) -> bool {
    let id = ui.id().with(("bode size", key));
    let last: Option<egui::Vec2> = ui.data(|d| d.get_temp(id));
    let size = last.unwrap_or(egui::vec2(2.0 * BODE_SIZE[0], BODE_SIZE[1]));
    let ahead = egui::Rect::from_min_size(ui.cursor().min, size);
    if last.is_some() && !ui.is_rect_visible(ahead) {
        ui.allocate_space(size);
        return false;
    }
    let drawn = ui
        .scope(|ui| bode_plots_ui(ui, key, cutoff, loop_rate))
        .response
        .rect
        .size();
    ui.data_mut(|d| d.insert_temp(id, drawn));
    true
}

/// The plots and the note of [`bode_ui`].
fn bode_plots_ui(ui: &mut Ui, key: &str, cutoff: Option<f64>, loop_rate: f64) {
    use covtune_core::control::{filter_constant, filter_response};
    use egui_plot::{Line, Plot, VLine};
    let dt = 1.0 / loop_rate;
    let c = filter_constant(cutoff, dt);
    let (lo, hi) = ((0.01 * loop_rate).log10(), (0.499 * loop_rate).log10());
    let response: Vec<(f64, (f64, f64))> = (0..=120)
        .map(|k| {
            let x = lo + (hi - lo) * f64::from(k) / 120.0;
            (x, filter_response(c, dt, 10f64.powf(x)))
        })
        .collect();
    // Where tan(pi f dt) = 1 / c: -3.01 dB, -90 degrees.
    let half_power = ((1.0 / c).atan() / (std::f64::consts::PI * dt)).log10();
    let hz = |mark: egui_plot::GridMark, _: &std::ops::RangeInclusive<f64>| {
        format!("{:.2} Hz", 10f64.powf(mark.value))
    };
    let plot = |name: &str, unit: &'static str| {
        Plot::new((key, name))
            .width(BODE_SIZE[0])
            .height(BODE_SIZE[1])
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .allow_boxed_zoom(false)
            .show_x(false)
            .x_axis_formatter(hz)
            .y_axis_formatter(move |mark, _| format!("{:.0} {unit}", mark.value))
            .y_axis_min_width(34.0)
            .default_x_bounds(lo, hi)
    };
    ui.horizontal(|ui| {
        plot("magnitude", "dB")
            .default_y_bounds(-40.0, 3.0)
            .show(ui, |p| {
                let points: Vec<[f64; 2]> = response
                    .iter()
                    .map(|&(x, (db, _))| [x, db.max(-40.0)])
                    .collect();
                p.line(Line::new("|H| [dB]", points));
                p.vline(VLine::new("half power", half_power));
            })
            .response
            .on_hover_text(format!(
                "{key}: filter magnitude [dB] against frequency [Hz, log] at the {loop_rate} Hz \
                 loop; -3 dB at {:.2} Hz",
                10f64.powf(half_power)
            ));
        plot("phase", "°")
            .default_y_bounds(-180.0, 0.0)
            .show(ui, |p| {
                let points: Vec<[f64; 2]> = response
                    .iter()
                    .map(|&(x, (_, phase))| [x, phase.to_degrees()])
                    .collect();
                p.line(Line::new("phase [deg]", points));
                p.vline(VLine::new("half power", half_power));
            })
            .response
            .on_hover_text(format!(
                "{key}: filter phase [degrees] against frequency [Hz, log]; -90° at {:.2} Hz",
                10f64.powf(half_power)
            ));
    });
    let what = if cutoff.is_some() {
        "".to_owned()
    } else {
        format!(" (upstream's fixed filter: a quarter of the {loop_rate} Hz loop)")
    };
    ui.label(
        RichText::new(format!(
            "-3 dB, -90° at {:.2} Hz{what}",
            10f64.powf(half_power)
        ))
        .small()
        .weak(),
    );
}

/// A change from the baseline, green when better and red when worse.
/// The per-turn list; the start time of the turn whose button was clicked, if one was.
fn turns_ui(ui: &mut Ui, turns: &[TurnReport]) -> Option<f64> {
    let mut clicked = None;
    egui::CollapsingHeader::new(format!("In-place turns ({})", turns.len()))
        .id_salt("turn list")
        .show(ui, |ui| {
            ui.label("Click a start time to move the viewer's time cursor there.");
            egui::ScrollArea::vertical()
                .id_salt("turn list rows")
                .min_scrolled_height(240.0)
                .max_height(240.0)
                .show(ui, |ui| {
                    egui::Grid::new("turns").striped(true).show(ui, |ui| {
                        for title in [
                            "start [s]",
                            "planned [s]",
                            "Δyaw [°]",
                            "overshoot [rad]",
                            "settle [s]",
                            "yaw-rate reversals",
                            "drift [m]",
                        ] {
                            ui.strong(title);
                        }
                        ui.end_row();
                        for turn in turns {
                            if ui
                                .button(format!("{:.2}", turn.start_s))
                                .on_hover_text(format!("section {}", turn.section))
                                .clicked()
                            {
                                clicked = Some(turn.start_s);
                            }
                            ui.label(format!("{:.2}", turn.planned_s));
                            ui.label(format!("{:+.1}", turn.yaw_change_rad.to_degrees()));
                            ui.label(format!("{:.4}", turn.overshoot_rad));
                            match turn.settle_s {
                                Some(s) => ui.label(format!("{s:.2}")),
                                None => ui.colored_label(BAD, "unsettled"),
                            };
                            ui.label(turn.rate_reversals.to_string());
                            ui.label(format!("{:.3}", turn.drift_m));
                            ui.end_row();
                        }
                    });
                });
        });
    clicked
}

/// Whether a change `delta` of a metric is an improvement (`Some(true)`), a worsening
/// (`Some(false)`) or neither (no change, or a metric without a direction).
pub fn verdict(better: Better, delta: f64) -> Option<bool> {
    better.verdict(delta)
}

fn diff_label(ui: &mut Ui, better: Better, delta: f64) {
    let text = format!("{delta:+.4}");
    let color = match verdict(better, delta) {
        Some(true) => GOOD,
        Some(false) => BAD,
        None if delta.abs() < 1e-9 => ui.visuals().weak_text_color(),
        None => ui.visuals().text_color(),
    };
    ui.colored_label(color, text);
}
