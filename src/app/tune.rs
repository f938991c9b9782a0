//! The Tune panel: `covtune tune` on the current settings from the app: the keys, the budget
//! and the seed; the search runs in the background with a progress bar and the best cost and
//! values so far; at the end **Apply** puts the values found on the live run.

use std::sync::{Arc, Mutex, PoisonError};

use egui::{Color32, RichText, Ui};

use super::background::Background;

use covtune_core::preset::Preset;
use covtune_core::tune::{self, CostSpec, Progress, Tuned, TunedKey};

/// A search running on its own thread.
struct Job {
    /// The newest progress report.
    progress: Arc<Mutex<Option<Progress>>>,
    work: Background<Tuned>,
}

/// The Tune panel's state.
pub struct TunePanel {
    /// The keys to tune, `SECTION.KEY` separated by commas.
    pub keys: String,
    /// Evaluations allowed.
    pub evals: usize,
    /// Seed of the first simplex.
    pub seed: u64,
    job: Option<Job>,
    /// The last search's result.
    pub tuned: Option<Tuned>,
    /// Why the last search could not start or failed.
    pub error: Option<String>,
}

impl Default for TunePanel {
    fn default() -> Self {
        Self {
            keys: "controller.Kp_long,controller.Kd_long,controller.Kp_ang".to_owned(),
            evals: 40,
            seed: 1,
            job: None,
            tuned: None,
            error: None,
        }
    }
}

impl TunePanel {
    /// Whether a search is running.
    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// The newest progress of the running search.
    pub fn progress(&self) -> Option<Progress> {
        let job = self.job.as_ref()?;
        // A poisoned lock (the search panicked while reporting) still holds the last
        // progress; the search's own result says it failed.
        job.progress
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// Starts tuning the keys on `base` (the one scenario) with the documented default cost.
    pub fn start(&mut self, base: &Preset) {
        self.error = None;
        self.tuned = None;
        let keys: Result<Vec<TunedKey>, String> = self
            .keys
            .split(',')
            .filter(|k| !k.trim().is_empty())
            .map(|k| TunedKey::parse(k).map_err(|e| e.to_string()))
            .collect();
        let keys = match keys {
            Ok(keys) => keys,
            Err(e) => {
                self.error = Some(e);
                return;
            }
        };
        let progress = Arc::new(Mutex::new(None));
        let (shared, base, evals, seed) = (progress.clone(), base.clone(), self.evals, self.seed);
        let spawned = Background::spawn("tune", move || {
            let report = |p: &Progress| {
                *shared.lock().unwrap_or_else(PoisonError::into_inner) = Some(p.clone());
            };
            let spec = CostSpec::default();
            tune::tune(&base, &keys, &[], &spec, evals, seed, &report).map_err(|e| e.to_string())
        });
        match spawned {
            Ok(work) => self.job = Some(Job { progress, work }),
            Err(e) => self.error = Some(e),
        }
    }

    /// Collects the result once the running search has finished.
    pub fn poll(&mut self) {
        if !self.job.as_ref().is_some_and(|j| j.work.is_finished()) {
            return;
        }
        let Some(job) = self.job.take() else {
            return;
        };
        match job.work.join() {
            Ok(tuned) => self.tuned = Some(tuned),
            Err(e) => self.error = Some(e),
        }
    }

    /// The panel; returns `base` with the values found when **Apply** was clicked.
    pub fn ui(&mut self, ui: &mut Ui, base: &Preset) -> Option<Preset> {
        self.poll();
        let mut apply = None;
        egui::CollapsingHeader::new("Tune")
            .default_open(false)
            .show(ui, |ui| {
                ui.label(
                    RichText::new(
                        "Nelder-Mead over the keys within their ranges, on the documented cost \
                         (see covtune tune) of the current settings",
                    )
                    .weak(),
                );
                ui.add_enabled_ui(!self.running(), |ui| {
                    ui.horizontal(|ui| {
                        ui.label("keys");
                        ui.add(egui::TextEdit::singleline(&mut self.keys).desired_width(300.0));
                    });
                    ui.horizontal(|ui| {
                        ui.add(
                            egui::DragValue::new(&mut self.evals)
                                .range(2..=2000)
                                .suffix(" evaluations"),
                        );
                        ui.add(egui::DragValue::new(&mut self.seed).prefix("seed "));
                        if ui.button("🎯 Tune").clicked() {
                            self.start(base);
                        }
                    });
                });
                if self.running() {
                    match self.progress() {
                        Some(p) => {
                            ui.add(
                                egui::ProgressBar::new(p.evals as f32 / p.budget as f32)
                                    .text(format!("{} / {} evaluations", p.evals, p.budget)),
                            );
                            ui.label(format!(
                                "best so far: cost {:.4} at {}",
                                p.best_cost,
                                values_text(&self.keys, &p.best)
                            ));
                        }
                        None => {
                            ui.spinner();
                        }
                    }
                    ui.ctx()
                        .request_repaint_after(std::time::Duration::from_millis(100));
                }
                if let Some(e) = &self.error {
                    ui.colored_label(Color32::from_rgb(220, 60, 60), e);
                }
                if let Some(tuned) = &self.tuned {
                    ui.label(format!(
                        "cost {:.4} -> {:.4} in {} evaluations",
                        tuned.cost_before, tuned.cost_after, tuned.evals
                    ));
                    for (param, before, after) in &tuned.keys {
                        ui.label(format!(
                            "{}: {before:.4} -> {after:.4} {}",
                            param.name(),
                            param.unit
                        ));
                    }
                    if ui.button("✔ Apply").clicked() {
                        let mut preset = base.clone();
                        let set: Result<(), String> =
                            tuned.keys.iter().try_for_each(|(param, _, after)| {
                                preset
                                    .set(param, covtune_core::preset::Value::Float(*after))
                                    .map_err(|e| e.to_string())
                            });
                        match set {
                            Ok(()) => apply = Some(preset),
                            Err(e) => self.error = Some(e),
                        }
                    }
                }
            });
        apply
    }
}

/// `key=value` of each key with its value, for the best-so-far line.
fn values_text(keys: &str, values: &[f64]) -> String {
    keys.split(',')
        .filter(|k| !k.trim().is_empty())
        .zip(values)
        .map(|(k, v)| format!("{}={v:.4}", k.trim()))
        .collect::<Vec<_>>()
        .join(", ")
}
