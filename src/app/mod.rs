//! The desktop tuning app (feature `viewer`): one window with the control panel on the left and
//! the embedded Rerun viewer in the rest, fed in-process from the running simulation. A thin
//! front end: the simulation runs in [`session::Worker`] off the UI thread, the what-if preview
//! in [`preview::Previewer`]; nothing here computes control or planning.

pub mod panel;
pub mod preview;
pub mod session;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context as _, Result};

use crate::preset::Preset;
use crate::record::default_blueprint;
use panel::Panel;
use preview::Previewer;
use session::{Action, Session, Sink, Speed, Worker};

/// How the app is started.
#[derive(Clone, Debug, Default)]
pub struct GuiOptions {
    /// Preset to open.
    pub preset: PathBuf,
    /// Stream to an external Rerun viewer at this URL instead of the embedded one.
    pub connect: Option<String>,
    /// Also record what is shown to this `.rrd` file.
    pub rrd: Option<PathBuf>,
    /// Start playing at once.
    pub play: bool,
    /// Start at this speed [x real time].
    pub speed: Option<f64>,
    /// Close the window once this much time is simulated [s] (smoke tests, benchmarks).
    pub exit_after: Option<f64>,
    /// Print the frame rate on exit.
    pub report_fps: bool,
}

/// Preset files under `presets/` next to the working directory, for the picker.
fn known_presets() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir("presets")
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| p.display().to_string())
        .collect();
    names.sort();
    names
}

/// A recording stream whose messages go to `forward`.
fn callback_stream(
    run_id: u64,
    forward: Arc<dyn Fn(&rerun::log::LogMsg) + Send + Sync>,
) -> Option<rerun::RecordingStream> {
    let stream = rerun::RecordingStreamBuilder::new(crate::record::APPLICATION_ID)
        .recording_id(format!("covtune-run-{run_id}"))
        .with_blueprint(default_blueprint())
        .buffered()
        .ok()?;
    stream.set_sink(Box::new(rerun::sink::CallbackSink::new(move |msgs| {
        for msg in msgs {
            forward(msg);
        }
    })));
    Some(stream)
}

/// The `.rrd` file of `--rrd`: written to a temporary file, renamed into place on exit.
struct RrdFile {
    sink: Arc<rerun::sink::FileSink>,
    tmp: PathBuf,
    path: PathBuf,
}

impl RrdFile {
    fn create(path: &Path) -> Result<Self> {
        let tmp = path.with_extension("rrd.tmp");
        let sink = rerun::sink::FileSink::new(&tmp)
            .with_context(|| format!("{}: cannot write", path.display()))?;
        Ok(Self {
            sink: Arc::new(sink),
            tmp,
            path: path.to_owned(),
        })
    }

    fn finish(self) -> Result<()> {
        self.sink
            .flush_blocking(std::time::Duration::from_secs(10))
            .ok();
        drop(self.sink);
        std::fs::rename(&self.tmp, &self.path)
            .with_context(|| format!("{}: cannot write", self.path.display()))
    }
}

/// The eframe app: panel + worker + preview + viewer.
pub struct CovtuneApp {
    panel: Panel,
    worker: Worker,
    previewer: Previewer,
    viewer: Option<re_viewer::App>,
    connect: Option<String>,
    exit_after: Option<f64>,
    frames: u64,
    started: std::time::Instant,
    report_fps: bool,
}

impl eframe::App for CovtuneApp {
    fn logic(&mut self, ctx: &egui::Context, frame: &mut eframe::Frame) {
        if let Some(viewer) = &mut self.viewer {
            viewer.logic(ctx, frame);
        }
    }

    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        self.frames += 1;
        self.panel.status = self.worker.status();
        self.panel.preview = self.previewer.latest();
        let mut actions = Vec::new();
        egui::Panel::left("covtune controls")
            .default_size(430.0)
            .resizable(true)
            .show(ui, |ui| {
                actions = self.panel.ui(ui);
            });
        for action in actions {
            if let Action::Settings(preset) = &action {
                self.previewer.request(preset.clone());
            }
            self.worker.send(action);
        }
        match &mut self.viewer {
            Some(viewer) => viewer.ui(ui, frame),
            None => {
                egui::CentralPanel::default().show(ui, |ui| {
                    ui.label(format!(
                        "Streaming to the Rerun viewer at {}",
                        self.connect.as_deref().unwrap_or("?")
                    ));
                });
            }
        }
        if let Some(limit) = self.exit_after
            && self.panel.status.sim_time_s >= limit
        {
            ui.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        if let Some(viewer) = &mut self.viewer {
            viewer.save(storage);
        }
    }

    fn on_exit(&mut self) {
        if self.report_fps {
            let secs = self.started.elapsed().as_secs_f64();
            eprintln!(
                "covtune gui: {} frames in {secs:.1} s wall time: {:.1} frames per second; {:.1} s simulated",
                self.frames,
                self.frames as f64 / secs,
                self.panel.status.sim_time_s
            );
        }
    }
}

/// Open the window and run until it is closed.
pub fn run(opts: GuiOptions) -> Result<()> {
    let preset = Preset::load(&opts.preset)?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .context("cannot start the viewer's async runtime")?;
    let _guard = runtime.enter();

    let rrd = opts.rrd.as_deref().map(RrdFile::create).transpose()?;
    let file_sink = rrd.as_ref().map(|f| f.sink.clone());
    let (viewer_tx, viewer_rx) = re_log_channel::log_channel(re_log_channel::LogSource::Sdk);
    let embedded = opts.connect.is_none();
    let viewer_tx = Arc::new(std::sync::Mutex::new(viewer_tx));
    let connect = opts.connect.clone();
    let sink = Sink::Streams(Box::new(move |run_id| {
        let file_sink = file_sink.clone();
        match &connect {
            None => {
                let tx = viewer_tx.clone();
                callback_stream(
                    run_id,
                    Arc::new(move |msg| {
                        if let Ok(tx) = tx.lock() {
                            tx.send(re_log_channel::DataSourceMessage::LogMsg(msg.clone()))
                                .ok();
                        }
                        if let Some(file) = &file_sink {
                            file.send(msg.clone());
                        }
                    }),
                )
            }
            Some(url) => {
                let stream = rerun::RecordingStreamBuilder::new(crate::record::APPLICATION_ID)
                    .recording_id(format!("covtune-run-{run_id}"))
                    .with_blueprint(default_blueprint())
                    .connect_grpc_opts(url.as_str())
                    .ok()?;
                Some(stream)
            }
        }
    }));
    let mut session = Session::new(preset.clone(), sink)?;
    if let Some(speed) = opts.speed {
        session.apply(Action::SetSpeed(Speed::Times(speed)));
    }
    if opts.play {
        session.apply(Action::Play);
    }

    let mut native_options = re_viewer::native::eframe_options(None);
    native_options.viewport = native_options
        .viewport
        .with_app_id("covtune")
        .with_title("covtune")
        // Rerun asks for a transparent window; under Xvfb that captures black.
        .with_transparent(false)
        .with_inner_size([1600.0, 1000.0]);
    let preset_path = opts.preset.display().to_string();
    let exit_after = opts.exit_after;
    let report_fps = opts.report_fps;
    let connect = opts.connect.clone();
    let handle = runtime.handle().clone();
    let result = eframe::run_native(
        "covtune",
        native_options,
        Box::new(move |cc| {
            re_viewer::customize_eframe_and_setup_renderer(cc)?;
            let viewer = embedded.then(|| {
                let mut app = re_viewer::App::new(
                    re_viewer::MainThreadToken::i_promise_i_am_on_the_main_thread(),
                    re_viewer::build_info(),
                    re_viewer::AppEnvironment::Custom("covtune".to_owned()),
                    re_viewer::StartupOptions::default(),
                    cc,
                    None,
                    re_viewer::AsyncRuntimeHandle::new_native(handle),
                );
                app.add_log_receiver(viewer_rx);
                app
            });
            let ctx = cc.egui_ctx.clone();
            let worker = Worker::spawn(session, Box::new(move || ctx.request_repaint()));
            let ctx = cc.egui_ctx.clone();
            let previewer = Previewer::spawn(Box::new(move || ctx.request_repaint()));
            previewer.request(preset.clone());
            let mut panel = Panel::new(preset, &preset_path);
            panel.known_presets = known_presets();
            Ok(Box::new(CovtuneApp {
                panel,
                worker,
                previewer,
                viewer,
                connect,
                exit_after,
                frames: 0,
                started: std::time::Instant::now(),
                report_fps,
            }))
        }),
    );
    result.map_err(|e| anyhow::anyhow!("the window failed: {e}"))?;
    if let Some(rrd) = rrd {
        rrd.finish()?;
    }
    Ok(())
}
