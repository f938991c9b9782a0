//! `covtune view FILE.rrd...`: recordings opened in the embedded Rerun viewer (no Python, no
//! separate viewer), with a read-only panel beside it: each run's settings and metrics, what
//! differs between the runs, a note for a recording of another covtune version, and "tune from
//! here", which opens the tuning app on a run's settings (at the end of the run or at the
//! viewer's time cursor, so live changes are respected).

use anyhow::Result;
use egui::{Color32, RichText, Ui};

use super::options::ViewOptions;
use crate::replay::{Replay, shown_settings};

/// Colour of a setting on which the runs differ, and of notes.
const DIFFERS: Color32 = Color32::from_rgb(240, 180, 60);

/// The panel beside the viewer.
pub struct ViewPanel {
    /// The runs shown, in the order of the files.
    pub replays: Vec<Replay>,
    /// The viewer's time cursor on `sim_time` \[s\], when it has one (set by the window).
    pub cursor_s: Option<f64>,
    /// What the last "tune from" did, for the user.
    pub message: Option<String>,
}

impl ViewPanel {
    /// A panel for `replays`.
    pub fn new(replays: Vec<Replay>) -> Self {
        Self {
            replays,
            cursor_s: None,
            message: None,
        }
    }

    /// Draws the panel; returns the arguments of a `covtune gui` to start when a "tune from"
    /// button was pressed.
    pub fn ui(&mut self, ui: &mut Ui) -> Option<Vec<String>> {
        let mut launch = None;
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.heading("covtune view");
            ui.label(format!(
                "{} run(s) in the viewer; settings read-only",
                self.replays.len()
            ));
            if let Some(message) = &self.message {
                ui.label(RichText::new(message).weak());
            }
            ui.separator();
            for replay in &self.replays {
                ui.label(RichText::new(replay.title()).strong());
                if let Some(note) = &replay.note {
                    ui.colored_label(DIFFERS, format!("note: {note}"));
                }
                ui.label(format!(
                    "controller {} · {} live change(s) in the app",
                    replay.preset.settings.run.controller.kind.name(),
                    replay.changes
                ));
                ui.horizontal(|ui| {
                    if ui
                        .button("Tune from the end")
                        .on_hover_text("open the tuning app on the settings at the end of the run")
                        .clicked()
                    {
                        launch = Some(replay.tune_args(None));
                    }
                    let cursor = self.cursor_s;
                    let label = match cursor {
                        Some(t) => format!("Tune from t = {t:.1} s"),
                        None => "Tune from the time cursor".to_owned(),
                    };
                    if ui
                        .add_enabled(cursor.is_some(), egui::Button::new(label))
                        .on_hover_text(
                            "open the tuning app on the settings in force at the viewer's time cursor",
                        )
                        .clicked()
                    {
                        launch = Some(replay.tune_args(cursor));
                    }
                });
                ui.add_space(6.0);
            }
            ui.separator();
            self.settings_ui(ui);
            ui.separator();
            for replay in &self.replays {
                egui::CollapsingHeader::new(format!("Metrics: {}", replay.title()))
                    .default_open(self.replays.len() == 1)
                    .show(ui, |ui| match &replay.metrics {
                        Some(table) => {
                            ui.label(RichText::new(table).monospace());
                        }
                        None => {
                            ui.label("the recording holds no metrics");
                        }
                    });
            }
        });
        launch
    }

    /// The settings that differ from their defaults in any run, one column per run; those on
    /// which the runs differ marked.
    fn settings_ui(&self, ui: &mut Ui) {
        let rows = shown_settings(&self.replays);
        let differing = rows.iter().filter(|(_, _, d)| *d).count();
        ui.label(RichText::new("Settings").strong());
        ui.label(if self.replays.len() > 1 {
            format!(
                "{} setting(s) differ from their defaults; the runs differ on {differing} (marked ≠)",
                rows.len()
            )
        } else {
            format!("{} setting(s) differ from their defaults", rows.len())
        });
        egui::Grid::new("view settings")
            .striped(true)
            .num_columns(1 + self.replays.len())
            .show(ui, |ui| {
                ui.label("key");
                for (i, _) in self.replays.iter().enumerate() {
                    ui.label(format!("run {}", i + 1));
                }
                ui.end_row();
                for (param, values, differ) in rows {
                    let key = if differ {
                        RichText::new(format!("≠ {}", param.name())).color(DIFFERS)
                    } else {
                        RichText::new(param.name())
                    };
                    ui.label(key).on_hover_text(param.doc);
                    for value in values {
                        let text = if param.unit.is_empty() {
                            value.to_string()
                        } else {
                            format!("{value} {}", param.unit)
                        };
                        ui.label(text);
                    }
                    ui.end_row();
                }
            });
    }
}

/// The eframe app of `covtune view`: the panel and the viewer.
struct ViewApp {
    panel: ViewPanel,
    viewer: re_viewer::App,
    exit_at: Option<std::time::Instant>,
}

impl eframe::App for ViewApp {
    fn logic(&mut self, ctx: &egui::Context, frame: &mut eframe::Frame) {
        self.viewer.logic(ctx, frame);
    }

    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        self.panel.cursor_s = self
            .viewer
            .current_query()
            .filter(|q| {
                q.timeline()
                    .is_some_and(|t| t.as_str() == covtune_rerun::TIMELINE)
            })
            .map(|q| q.at().as_i64() as f64 / 1e9);
        let mut launch = None;
        egui::Panel::left("covtune view")
            .default_size(460.0)
            .resizable(true)
            .show(ui, |ui| {
                launch = self.panel.ui(ui);
            });
        if let Some(args) = launch {
            self.panel.message = Some(
                match std::env::current_exe()
                    .and_then(|exe| std::process::Command::new(exe).args(&args).spawn())
                {
                    Ok(_) => format!("started covtune {}", args.join(" ")),
                    Err(e) => format!("cannot start covtune {}: {e}", args.join(" ")),
                },
            );
        }
        self.viewer.ui(ui, frame);
        if self
            .exit_at
            .is_some_and(|at| std::time::Instant::now() >= at)
        {
            ui.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        if self.exit_at.is_some() {
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(100));
        }
    }
}

/// Opens `replays` (loaded from `opts.files`) in a window until it is closed.
pub fn run(opts: &ViewOptions, replays: Vec<Replay>) -> Result<()> {
    let runtime = super::window::viewer_runtime()?;
    let _guard = runtime.enter();
    let native_options = super::window::native_options("covtune view");
    let files: Vec<String> = opts
        .files
        .iter()
        .map(|f| {
            std::path::absolute(f)
                .unwrap_or_else(|_| f.clone())
                .display()
                .to_string()
        })
        .collect();
    let exit_after = opts.exit_after;
    let handle = runtime.handle().clone();
    eframe::run_native(
        "covtune view",
        native_options,
        Box::new(move |cc| {
            re_viewer::customize_eframe_and_setup_renderer(cc)?;
            let viewer = re_viewer::App::new(
                re_viewer::MainThreadToken::i_promise_i_am_on_the_main_thread(),
                re_viewer::build_info(),
                re_viewer::AppEnvironment::Custom("covtune".to_owned()),
                // Each recording's own layout, not one remembered from an earlier session.
                re_viewer::StartupOptions {
                    persist_state: false,
                    ..re_viewer::StartupOptions::default()
                },
                cc,
                None,
                re_viewer::AsyncRuntimeHandle::new_native(handle),
            );
            for file in &files {
                viewer.open_url_or_file(file);
            }
            Ok(Box::new(ViewApp {
                panel: ViewPanel::new(replays),
                viewer,
                exit_at: exit_after.map(|s| {
                    std::time::Instant::now() + std::time::Duration::from_secs_f64(s.max(0.0))
                }),
            }))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the window failed: {e}"))
}
