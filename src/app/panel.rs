//! The control panel: a widget for every preset key (from the schema that validates presets),
//! run controls, progress, metrics with baseline and what-if columns, preset load and save.
//! It only reads and changes its own state and returns [`Action`]s.

use egui::{Color32, RichText, Ui};

use super::session::{Action, SPEEDS, Speed, Status};
use crate::metrics::Metrics;
use crate::preset::{Apply, Kind, Preset, SCHEMA, Value};

/// Whether a setting (section, key) belongs to a group.
pub type GroupFilter = fn(&str, &str) -> bool;

/// Display groups, in order: (title, predicate on section and key).
pub const GROUPS: &[(&str, GroupFilter)] = &[
    ("Interpolator", |s, _| s == "interpolator"),
    ("Controller: longitudinal loop", |s, k| {
        s == "controller" && k.ends_with("_long") && !k.starts_with("cutoff")
    }),
    ("Controller: lateral loop", |s, k| {
        s == "controller" && k.ends_with("_lat") && !k.starts_with("cutoff")
    }),
    ("Controller: angular loop", |s, k| {
        s == "controller" && k.ends_with("_ang") && !k.starts_with("cutoff")
    }),
    ("Coupling", |s, k| {
        s == "controller"
            && matches!(
                k,
                "coupling_ang_long" | "dead_zone_yaw_error_cal" | "max_yaw_error_cal"
            )
    }),
    ("Filter cutoffs (extension)", |s, k| {
        s == "controller" && k.starts_with("cutoff")
    }),
    ("Extensions", |s, k| {
        s == "controller" && k == "velocity_feedforward"
    }),
    ("Controller node", |s, k| {
        s == "controller"
            && matches!(
                k,
                "l" | "track_base_link" | "holonomic_robot" | "loop_rate" | "controller_timeout"
            )
    }),
    ("Robot plant", |s, _| s == "robot"),
    ("Planner and map", |s, _| s == "planner" || s == "map"),
    ("Simulation", |s, _| s == "sim"),
];

/// The group title of a schema entry.
pub fn group_of(index: usize) -> &'static str {
    let p = &SCHEMA[index];
    GROUPS
        .iter()
        .find(|(_, f)| f(p.section, p.key))
        .map(|(title, _)| *title)
        .unwrap_or("Other")
}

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
    /// Text of the map path field (applied on Enter or focus loss).
    map_text: String,
}

/// Metrics where a smaller value is better; `coverage_pct` is the one where larger is better.
fn better_when_lower(key: &str) -> Option<bool> {
    match key {
        "coverage_pct" => Some(false),
        "cross_track_rms_m"
        | "cross_track_max_m"
        | "cross_track_p95_m"
        | "heading_rms_rad"
        | "heading_max_rad"
        | "lag_mean_m"
        | "lag_max_m"
        | "speed_overshoot_pct"
        | "reverse_events"
        | "reverse_time_s"
        | "reverse_distance_m"
        | "jerk_rms_mps3"
        | "angular_jerk_rms_radps3"
        | "saturation_pct"
        | "overlap_pct"
        | "completion_time_s" => Some(true),
        _ => None,
    }
}

/// A metric's value as a number (booleans as 0/1), from the metrics as JSON.
fn metric_number(json: &serde_json::Value, key: &str) -> Option<f64> {
    match &json[key] {
        serde_json::Value::Number(n) => n.as_f64(),
        serde_json::Value::Bool(b) => Some(f64::from(u8::from(*b))),
        _ => None,
    }
}

impl Panel {
    /// A panel showing `preset` (loaded from `path`).
    pub fn new(preset: Preset, path: &str) -> Self {
        let map_text = preset.text("map", "file").to_owned();
        Self {
            edited: preset.clone(),
            loaded: preset,
            preset_path: path.to_owned(),
            message: None,
            status: Status::default(),
            preview: Preview::None,
            known_presets: Vec::new(),
            map_text,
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
                self.presets_ui(ui, &mut actions);
                ui.separator();
                ui.label(
                    RichText::new("live: applies at the next tick · restart: restarts the run")
                        .weak(),
                );
                let mut changed = false;
                for (title, _) in GROUPS {
                    egui::CollapsingHeader::new(*title)
                        .default_open(true)
                        .show(ui, |ui| {
                            egui::Grid::new(*title)
                                .num_columns(4)
                                .striped(true)
                                .show(ui, |ui| {
                                    for index in 0..SCHEMA.len() {
                                        if group_of(index) == *title {
                                            changed |= self.param_ui(ui, index);
                                            ui.end_row();
                                        }
                                    }
                                });
                        });
                }
                if changed {
                    actions.push(Action::Settings(self.edited.clone()));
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
        let s = &self.status;
        let fraction = if s.planned_s > 0.0 {
            (s.sim_time_s / s.planned_s).clamp(0.0, 1.0) as f32
        } else {
            0.0
        };
        let coverage = s
            .metrics
            .as_ref()
            .map(|m| format!(", coverage {:.1} %", m.coverage_pct))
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
        if let Some(error) = &s.error {
            ui.colored_label(Color32::from_rgb(220, 60, 60), error);
        }
    }

    fn metrics_ui(&mut self, ui: &mut Ui, actions: &mut Vec<Action>) {
        egui::CollapsingHeader::new("Metrics")
            .default_open(true)
            .show(ui, |ui| {
                ui.horizontal(|ui| {
                    if ui.button("📌 Pin as baseline").clicked() {
                        actions.push(Action::PinBaseline);
                    }
                    match &self.preview {
                        Preview::Pending => {
                            ui.spinner();
                            ui.label("what-if: simulating…");
                        }
                        Preview::Failed(e) => {
                            ui.colored_label(Color32::from_rgb(220, 60, 60), e);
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
                let baseline = self.status.baseline.clone();
                // Serialised once per frame, not once per metric.
                let live_json = serde_json::to_value(&live).unwrap_or_default();
                let baseline_json = baseline
                    .as_ref()
                    .map(|b| serde_json::to_value(b).unwrap_or_default());
                let what_if_rows = what_if.as_ref().map(Metrics::rows);
                egui::Grid::new("metrics").striped(true).show(ui, |ui| {
                    ui.strong("metric");
                    ui.strong("live");
                    ui.strong("unit");
                    ui.strong("Δ baseline");
                    ui.strong("what-if (end)");
                    ui.end_row();
                    for (key, value, unit) in live.rows() {
                        ui.label(key);
                        ui.label(value);
                        ui.label(unit);
                        match (&baseline_json, metric_number(&live_json, key)) {
                            (Some(b), Some(now)) => {
                                let before = metric_number(b, key).unwrap_or(now);
                                diff_label(ui, key, now - before);
                            }
                            _ => {
                                ui.label("");
                            }
                        }
                        let text = what_if_rows
                            .as_ref()
                            .and_then(|rows| rows.iter().find(|(k, _, _)| *k == key))
                            .map(|(_, v, _)| v.as_str())
                            .unwrap_or("");
                        ui.label(text);
                        ui.end_row();
                    }
                });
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
                    for (index, value) in diffs {
                        let p = &SCHEMA[index];
                        ui.label(format!("{}.{} = {value} {}", p.section, p.key, p.unit));
                    }
                });
            });
    }

    /// Load the preset named in the path field; the run restarts on it.
    pub fn load(&mut self, actions: &mut Vec<Action>) {
        match Preset::load(std::path::Path::new(&self.preset_path)) {
            Ok(preset) => {
                self.map_text = preset.text("map", "file").to_owned();
                self.edited = preset.clone();
                self.loaded = preset.clone();
                self.message = Some(format!("loaded {}", self.preset_path));
                actions.push(Action::Settings(preset));
            }
            Err(e) => self.message = Some(e.to_string()),
        }
    }

    /// Save the edited settings to the path field (temporary file, then rename).
    pub fn save(&mut self) {
        let path = std::path::PathBuf::from(&self.preset_path);
        let tmp = path.with_extension("toml.tmp");
        let result =
            std::fs::write(&tmp, self.edited.to_toml()).and_then(|()| std::fs::rename(&tmp, &path));
        self.message = Some(match result {
            Ok(()) => {
                self.loaded = self.edited.clone();
                format!("saved {}", path.display())
            }
            Err(e) => {
                std::fs::remove_file(&tmp).ok();
                format!("{}: cannot write: {e}", path.display())
            }
        });
    }

    /// One row: label, widget, reset button, live/restart tag. Returns whether it changed.
    fn param_ui(&mut self, ui: &mut Ui, index: usize) -> bool {
        let p = &SCHEMA[index];
        let before = self.edited.value(index).clone();
        let differs = before != *self.loaded.value(index);
        let mut value = before.clone();
        let color = if differs {
            Color32::from_rgb(230, 160, 40)
        } else {
            ui.visuals().text_color()
        };
        let hover = format!(
            "{}\nupstream default {}",
            p.doc,
            SCHEMA[index].default_text()
        );
        if let (Kind::Bool, Value::Bool(v)) = (&p.kind, &mut value) {
            // A checkbox carries its own label (the key) in the first column.
            ui.checkbox(v, RichText::new(p.key).color(color))
                .on_hover_text(hover);
            ui.label("");
        } else {
            let label = ui
                .label(RichText::new(p.key).color(color))
                .on_hover_text(hover);
            self.widget_ui(ui, index, label.id, &mut value);
        }
        if ui
            .small_button("⟲")
            .on_hover_text(format!("reset to {}", self.loaded.value(index)))
            .clicked()
        {
            value = self.loaded.value(index).clone();
            if let Value::Text(t) = &value
                && p.kind == Kind::File
            {
                self.map_text = t.clone();
            }
        }
        ui.label(
            RichText::new(match p.apply {
                Apply::Live => "live",
                Apply::Restart => "restart",
            })
            .small()
            .weak(),
        );
        if value != before && self.edited.set(index, value).is_ok() {
            return true;
        }
        false
    }

    /// The value widget of a non-boolean setting, labelled by the key label `id`.
    fn widget_ui(&mut self, ui: &mut Ui, index: usize, id: egui::Id, value: &mut Value) {
        let p = &SCHEMA[index];
        // Every widget is labelled by the key label in the first column (one label per key).
        match (&p.kind, value) {
            (Kind::Float { min, max, log }, Value::Float(v)) => {
                ui.add(
                    egui::Slider::new(v, *min..=*max)
                        .logarithmic(*log)
                        .smallest_positive(1e-3)
                        .suffix(format!(" {}", p.unit)),
                )
                .labelled_by(id);
            }
            (Kind::Cutoff { max }, Value::Float(v)) => {
                ui.horizontal(|ui| {
                    let mut set = *v != -1.0;
                    if ui
                        .checkbox(&mut set, "set")
                        .on_hover_text(
                            "unset (-1) is upstream's fixed filter at a quarter of the loop rate",
                        )
                        .changed()
                    {
                        *v = if set { 2.0 } else { -1.0 };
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

fn diff_label(ui: &mut Ui, key: &str, delta: f64) {
    let text = format!("{delta:+.4}");
    let color = match better_when_lower(key) {
        _ if delta.abs() < 1e-9 => ui.visuals().weak_text_color(),
        Some(lower) if (delta < 0.0) == lower => Color32::from_rgb(60, 170, 80),
        Some(_) => Color32::from_rgb(220, 60, 60),
        None => ui.visuals().text_color(),
    };
    ui.colored_label(color, text);
}

/// Speed labels for tests and the UI.
pub fn speed_labels() -> Vec<String> {
    SPEEDS.iter().map(|s: &Speed| s.label()).collect()
}
