//! The window: the eframe app that draws the panel and hosts the embedded viewer, the viewer
//! feed, the `--rrd` file, and start-up.

use std::path::Path;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use anyhow::{Context as _, Result};
use rerun::RecordingStream;

use super::options::GuiOptions;
use super::panel::Panel;
use super::preview::Previewer;
use super::session::{Action, RunStreams, Session, Sink, Speed, StreamFactory, Worker};
use covtune_core::atomic::AtomicFile;
use covtune_core::preset::Preset;
use covtune_rerun::stream_builder;

/// Preset files under `presets/` next to the working directory, for the picker.
fn known_presets() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir("presets")
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .filter(|p| !covtune_core::check::is_expectation_file(p))
        .map(|p| p.display().to_string())
        .collect();
    names.sort();
    names
}

/// The `.rrd` file of `--rrd`: every message shown goes to it too; it is written to a temporary
/// file and put in place on exit, only if everything reached the disk.
struct RrdFile {
    sink: Arc<rerun::sink::FileSink>,
    file: AtomicFile,
}

impl RrdFile {
    fn create(path: &Path) -> Result<Self> {
        let file = AtomicFile::new(path)?;
        let sink = rerun::sink::FileSink::new(file.tmp_path())
            .with_context(|| format!("{}: cannot write the recording", path.display()))?;
        Ok(Self {
            sink: Arc::new(sink),
            file,
        })
    }

    /// Flushes the recording and puts it in place. A failed flush is an error and leaves no
    /// file under `path`: a truncated recording must not look like a whole one.
    fn finish(self) -> Result<()> {
        let path = self.file.path().display().to_string();
        self.sink
            .flush_blocking(Duration::from_secs(10))
            .with_context(|| format!("{path}: writing the recording failed"))?;
        // Closing the last handle writes the footer. Were a handle still held elsewhere, the
        // flushed file would be renamed all the same and its footer written on that drop.
        drop(self.sink);
        self.file.commit()?;
        Ok(())
    }
}

/// A recording stream whose messages go to `forward`.
fn callback_stream(
    run_id: u64,
    forward: impl Fn(&rerun::log::LogMsg) + Send + Sync + 'static,
) -> Result<RecordingStream, rerun::RecordingStreamError> {
    let stream = stream_builder(Some(run_recording_id(run_id))).buffered()?;
    stream.set_sink(Box::new(rerun::sink::CallbackSink::new(move |msgs| {
        for msg in msgs {
            forward(msg);
        }
    })));
    Ok(stream)
}

/// Where each run's recordings go: the embedded viewer's channel or an external viewer at
/// `connect` (thinned at high speed by the session), and the `--rrd` file (every tick).
fn stream_factory(
    connect: Option<String>,
    viewer_tx: re_log_channel::LogSender,
    file: Option<Arc<rerun::sink::FileSink>>,
) -> StreamFactory {
    let viewer_tx = Arc::new(Mutex::new(viewer_tx));
    Box::new(move |run_id| {
        let viewer = match &connect {
            None => {
                let tx = viewer_tx.clone();
                callback_stream(run_id, move |msg| {
                    let tx = tx.lock().unwrap_or_else(PoisonError::into_inner);
                    // The viewer drops its receiver only as the window closes; a message it no
                    // longer takes has nowhere to be shown.
                    let _ = tx.send(re_log_channel::DataSourceMessage::LogMsg(msg.clone()));
                })?
            }
            Some(url) => {
                stream_builder(Some(run_recording_id(run_id))).connect_grpc_opts(url.as_str())?
            }
        };
        let file = file
            .clone()
            .map(|file| callback_stream(run_id, move |msg| file.send(msg.clone())))
            .transpose()?;
        Ok(RunStreams { viewer, file })
    })
}

/// Pause the viewer's playback of the active recording and move its time cursor to `t_s`
/// \[s\] of `sim_time`.
fn seek(viewer: &re_viewer::App, t_s: f64) {
    use re_viewer::SystemCommandSender as _;
    use re_viewer::external::re_log_types::TimeReal;
    use re_viewer::external::re_viewer_context::TimeControlCommand;
    let Some(store_id) = viewer.active_recording_id() else {
        return;
    };
    viewer
        .command_sender
        .send_system(re_viewer::SystemCommand::TimeControlCommands {
            store_id: store_id.clone(),
            time_commands: vec![
                TimeControlCommand::Pause,
                TimeControlCommand::SetTime(TimeReal::from_secs(t_s)),
            ],
        });
}

/// The recording of session run `run_id` in the viewer (the stream's recording id).
fn run_store_id(run_id: u64) -> re_viewer::external::re_log_types::StoreId {
    re_viewer::external::re_log_types::StoreId::recording(
        covtune_rerun::APPLICATION_ID,
        run_recording_id(run_id),
    )
}

/// The recording id of session run `run_id`.
pub fn run_recording_id(run_id: u64) -> String {
    format!("covtune-run-{run_id}")
}

/// The runs whose recordings to close once run `current` is shown: every other open one (a
/// pinned run is drawn inside the current run's recording, so it needs none of its own).
pub fn stale_runs(open: &[u64], current: u64) -> Vec<u64> {
    open.iter().copied().filter(|id| *id != current).collect()
}

/// The eframe app: panel + worker + preview + viewer.
pub struct CovtuneApp {
    panel: Panel,
    worker: Worker,
    previewer: Previewer,
    viewer: Option<re_viewer::App>,
    connect: Option<String>,
    exit_after: Option<f64>,
    /// `--runs`: runs in all, and the runs that ended so far (their ids).
    runs: Option<u32>,
    ended: Vec<u64>,
    frames: u64,
    started: std::time::Instant,
    report_fps: bool,
    /// Wall time spent building the panel and the viewer's UI, over all frames \[s\]
    /// (`--report-fps`).
    panel_s: f64,
    viewer_s: f64,
    /// The viewer's end-to-end latency (log call to its store) sampled each frame \[s\].
    latencies: Vec<f32>,
    /// When the last `--report-fps` progress line was printed, and the frame count then.
    last_report: (std::time::Instant, u64),
    /// When the session was last told the viewer's latency, and the samples then.
    last_latency: (std::time::Instant, usize),
    /// Session runs whose recordings the viewer holds.
    open_runs: Vec<u64>,
}

/// Interval of `--report-fps`'s progress lines \[s of wall time\].
const REPORT_EVERY_S: f64 = 10.0;

/// How often the session is told the viewer's latency \[s of wall time\].
const LATENCY_EVERY_S: f64 = 0.5;

/// The process's resident memory \[MB\], from `/proc/self/statm` (Linux; `None` elsewhere).
fn resident_mb() -> Option<f64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: f64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096.0 / 1e6)
}

/// The `q`-quantile (0..1) of `samples`, which it sorts; NaN when empty.
fn quantile(samples: &mut [f32], q: f64) -> f64 {
    if samples.is_empty() {
        return f64::NAN;
    }
    samples.sort_by(f32::total_cmp);
    let i = ((samples.len() - 1) as f64 * q).round() as usize;
    f64::from(samples[i])
}

impl CovtuneApp {
    /// After a restart, close the earlier runs' recordings, so that a morning of restarts does
    /// not pile recordings (and memory) up in the viewer.
    fn close_stale_recordings(&mut self) {
        use re_viewer::SystemCommandSender as _;
        let current = self.panel.status.run_id;
        if !self.open_runs.contains(&current) {
            self.open_runs.push(current);
        }
        let Some(viewer) = &self.viewer else {
            return;
        };
        // Only once the current run's recording is the one shown: closing the others earlier
        // could close the application's last recording (and its layout) before the new one
        // has arrived.
        if viewer.active_recording_id() != Some(&run_store_id(current)) {
            return;
        }
        for stale in stale_runs(&self.open_runs, current) {
            viewer
                .command_sender
                .send_system(re_viewer::SystemCommand::CloseRecordingOrTable(
                    run_store_id(stale).into(),
                ));
        }
        self.open_runs.retain(|id| *id == current);
    }

    /// `--runs N`: when a run ends, report it (`--report-fps`) and start the next, or close
    /// the window after the `N`th.
    fn repeat_runs(&mut self, ui: &egui::Ui) {
        let status = &self.panel.status;
        let Some(runs) = self.runs else { return };
        if !status.done || self.ended.contains(&status.run_id) {
            return;
        }
        self.ended.push(status.run_id);
        if self.report_fps {
            let store_mb = self.store_mb();
            eprintln!(
                "covtune gui: run {} of {runs} ended at {:.1} s simulated, {:.0} s wall: store {store_mb:.0} MB, \
                 resident {:.0} MB",
                self.ended.len(),
                status.sim_time_s,
                self.started.elapsed().as_secs_f64(),
                resident_mb().unwrap_or(f64::NAN),
            );
        }
        if self.ended.len() >= runs as usize {
            ui.send_viewport_cmd(egui::ViewportCommand::Close);
        } else {
            self.worker.send(Action::Reset);
            self.worker.send(Action::Play);
        }
    }

    /// The size of the viewer's store of the shown recording \[MB\]; NaN without one.
    fn store_mb(&self) -> f64 {
        self.viewer
            .as_ref()
            .and_then(|v| v.recording_db())
            .map_or(f64::NAN, |db| {
                db.byte_size_of_physical_chunks() as f64 / 1e6
            })
    }

    /// Samples the viewer's latency each frame; twice a second tells the session the median of
    /// the frames since, so that it thins the viewer's feed while the viewer is behind.
    fn sample_latency(&mut self) {
        let db = self.viewer.as_ref().and_then(|v| v.recording_db());
        if let Some(e2e) = db.and_then(|db| db.ingestion_stats().latency_snapshot().e2e()) {
            self.latencies.push(e2e);
        }
        let (since, count) = self.last_latency;
        if since.elapsed().as_secs_f64() >= LATENCY_EVERY_S && self.latencies.len() > count {
            let median = quantile(&mut self.latencies[count..].to_vec(), 0.5);
            self.worker.send(Action::ViewerLatency(median));
            self.last_latency = (std::time::Instant::now(), self.latencies.len());
        }
        // Without `--report-fps` no one reads the older samples.
        if !self.report_fps && self.latencies.len() > 10_000 {
            self.latencies.clear();
            self.last_latency.1 = 0;
        }
    }

    /// `--report-fps`: every [`REPORT_EVERY_S`]
    /// prints simulated time, frame rate, latency, the viewer's store of the shown recording
    /// and the process's resident memory.
    fn sample_report(&mut self) {
        let (since, frames) = self.last_report;
        let wall_s = since.elapsed().as_secs_f64();
        if wall_s < REPORT_EVERY_S {
            return;
        }
        let store_mb = self.store_mb();
        let recent = self
            .latencies
            .len()
            .saturating_sub((self.frames - frames) as usize);
        let latency = quantile(&mut self.latencies[recent..].to_vec(), 0.5);
        eprintln!(
            "covtune gui: t = {:.0} s wall, {:.1} s simulated: {:.1} frames/s, viewer latency {:.0} ms \
             (median), store {store_mb:.0} MB, resident {:.0} MB",
            self.started.elapsed().as_secs_f64(),
            self.panel.status.sim_time_s,
            (self.frames - frames) as f64 / wall_s,
            1e3 * latency,
            resident_mb().unwrap_or(f64::NAN),
        );
        self.last_report = (std::time::Instant::now(), self.frames);
    }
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
        self.close_stale_recordings();
        let mut actions = Vec::new();
        let panel_start = std::time::Instant::now();
        egui::Panel::left("covtune controls")
            .default_size(600.0)
            .resizable(true)
            .show(ui, |ui| {
                actions = self.panel.ui(ui);
            });
        self.panel_s += panel_start.elapsed().as_secs_f64();
        if let (Some(t_s), Some(viewer)) = (self.panel.seek_s.take(), &self.viewer) {
            seek(viewer, t_s);
        }
        for action in actions {
            if let Action::Settings(preset) = &action {
                self.previewer.request(preset.as_ref().clone());
            }
            self.worker.send(action);
        }
        let viewer_start = std::time::Instant::now();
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
        self.viewer_s += viewer_start.elapsed().as_secs_f64();
        self.sample_latency();
        if self.report_fps {
            self.sample_report();
        }
        if let Some(limit) = self.exit_after
            && self.panel.status.sim_time_s >= limit
        {
            ui.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        self.repeat_runs(ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        if let Some(viewer) = &mut self.viewer {
            viewer.save(storage);
        }
    }

    fn on_exit(&mut self) {
        if self.report_fps {
            let secs = self.started.elapsed().as_secs_f64();
            let per_frame_ms = |s: f64| 1e3 * s / self.frames.max(1) as f64;
            eprintln!(
                "covtune gui: {} frames in {secs:.1} s wall time: {:.1} frames per second; {:.1} s simulated; \
                 per frame: panel {:.2} ms, viewer {:.2} ms (building the UI, before painting); \
                 viewer latency median {:.0} ms, p95 {:.0} ms",
                self.frames,
                self.frames as f64 / secs,
                self.panel.status.sim_time_s,
                per_frame_ms(self.panel_s),
                per_frame_ms(self.viewer_s),
                1e3 * quantile(&mut self.latencies, 0.5),
                1e3 * quantile(&mut self.latencies, 0.95),
            );
        }
    }
}

/// The viewer's async runtime (one worker thread).
pub(super) fn viewer_runtime() -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .context("cannot start the viewer's async runtime")
}

/// The window of covtune's apps, titled `title`: Rerun's eframe options, 1600 x 1000 points,
/// opaque.
pub(super) fn native_options(title: &str) -> eframe::NativeOptions {
    let mut native_options = re_viewer::native::eframe_options(None);
    native_options.viewport = native_options
        .viewport
        .with_app_id("covtune")
        .with_title(title)
        // Rerun asks for a transparent window; under Xvfb that captures black.
        .with_transparent(false)
        .with_inner_size([1600.0, 1000.0]);
    native_options
}

/// Opens the window and runs until it is closed.
pub fn run(opts: GuiOptions) -> Result<()> {
    // A bad budget is a mistake in the command line: said before anything is written.
    let memory_limit = re_viewer::external::re_memory::MemoryLimit::parse(&opts.memory_limit)
        .map_err(|e| anyhow::anyhow!("--memory-limit {}: {e}", opts.memory_limit))?;
    let (preset, shown_path) = match &opts.from {
        Some(rrd) => {
            let recalled = crate::replay::settings_from(rrd, opts.at, opts.run.as_deref())?;
            (recalled.preset, recalled.origin)
        }
        None => {
            let path = opts.preset_path();
            (Preset::load(&path)?, path.display().to_string())
        }
    };
    let runtime = viewer_runtime()?;
    let _guard = runtime.enter();

    let rrd = opts.rrd.as_deref().map(RrdFile::create).transpose()?;
    let (viewer_tx, viewer_rx) = re_log_channel::log_channel(re_log_channel::LogSource::Sdk);
    let embedded = opts.connect.is_none();
    let sink = Sink::Streams(stream_factory(
        opts.connect.clone(),
        viewer_tx,
        rrd.as_ref().map(|f| f.sink.clone()),
    ));
    let mut session = Session::new(preset.clone(), sink)?;
    // A recording that cannot even start (an external viewer's URL that does not parse) is a
    // mistake in the command line: say so before a window opens.
    if let Some(error) = session.status().recording_error {
        match &opts.connect {
            Some(url) => anyhow::bail!("--connect {url}: {error}"),
            None => anyhow::bail!(error),
        }
    }
    if let Some(speed) = opts.speed {
        session.apply(Action::SetSpeed(Speed::Times(speed)));
    }
    session.apply(Action::SetPlotWindow(opts.plot_window));
    if opts.play {
        session.apply(Action::Play);
    }

    let native_options = native_options("covtune");
    let GuiOptions {
        connect,
        exit_after,
        runs,
        report_fps,
        start_sweep,
        ..
    } = opts;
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
                app.app_options_mut().memory_limit = memory_limit;
                app
            });
            let ctx = cc.egui_ctx.clone();
            let worker = Worker::spawn(session, Box::new(move || ctx.request_repaint()))
                .context("cannot start the simulation thread")?;
            let ctx = cc.egui_ctx.clone();
            let previewer = Previewer::spawn(Box::new(move || ctx.request_repaint()))
                .context("cannot start the what-if thread")?;
            previewer.request(preset.clone());
            let mut panel = Panel::new(preset, &shown_path);
            panel.known_presets = known_presets();
            if start_sweep {
                panel.sweep.two = true;
                let base = panel.edited.clone();
                panel.sweep.start(&base);
            }
            Ok(Box::new(CovtuneApp {
                panel,
                worker,
                previewer,
                viewer,
                connect,
                exit_after,
                runs,
                ended: Vec::new(),
                frames: 0,
                started: std::time::Instant::now(),
                report_fps,
                panel_s: 0.0,
                viewer_s: 0.0,
                latencies: Vec::new(),
                last_report: (std::time::Instant::now(), 0),
                last_latency: (std::time::Instant::now(), 0),
                open_runs: Vec::new(),
            }))
        }),
    );
    result.map_err(|e| anyhow::anyhow!("the window failed: {e}"))?;
    if let Some(rrd) = rrd {
        rrd.finish()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn after_a_restart_every_run_but_the_current_one_is_closed() {
        // Three restarts: runs 1..=3 were open, 4 is shown now.
        assert_eq!(stale_runs(&[1, 2, 3, 4], 4), [1, 2, 3]);
        // Nothing to close while the run goes on.
        assert!(stale_runs(&[4], 4).is_empty());
        // The recording id each run's stream gets is the one closed.
        assert_eq!(
            run_store_id(7),
            re_viewer::external::re_log_types::StoreId::recording("covtune", "covtune-run-7")
        );
    }
}
