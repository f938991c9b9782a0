//! The running simulation behind the GUI: settings, run controls, pacing and what goes to the
//! viewer. No egui here: the panel produces [`Action`]s, the session carries them out, so the
//! same logic runs in the worker thread and, synchronously, in tests.

use std::sync::{Arc, Mutex, PoisonError, mpsc};

use covtune_core::metrics::Metrics;
use covtune_core::preset::{Apply, Preset, SCHEMA};
use covtune_core::setup::{Setup, SetupError};
use covtune_core::sim::Sim;
use covtune_rerun::{MapHistory, PinnedRun, PlotWindow, RecordError, Recorder, SceneInfo};
use rerun::{RecordingStream, RecordingStreamError};

/// Simulation speed relative to real time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Speed {
    /// `n` simulated seconds per wall-clock second.
    Times(f64),
    /// As fast as the core runs.
    Max,
}

/// The speeds the panel offers.
pub const SPEEDS: [Speed; 6] = [
    Speed::Times(1.0),
    Speed::Times(2.0),
    Speed::Times(5.0),
    Speed::Times(10.0),
    Speed::Times(50.0),
    Speed::Max,
];

impl Speed {
    /// Label for buttons.
    pub fn label(self) -> String {
        match self {
            Speed::Times(f) => format!("{f}x"),
            Speed::Max => "max".to_owned(),
        }
    }
}

/// What the panel asks the session to do.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// New settings. Live keys apply at the next tick; a change of any restart key restarts.
    Settings(Box<Preset>),
    /// Start or continue the run.
    Play,
    /// Hold the run (the simulated clock stops; nothing is reset).
    Pause,
    /// Advance exactly one controller tick, then hold.
    Step,
    /// Restart the run from t = 0 with the current settings.
    Reset,
    /// Change the speed.
    SetSpeed(Speed),
    /// Keep the current run's metrics and series as a pinned run (at most [`MAX_PINS`]; the
    /// oldest goes when one more is pinned).
    Pin,
    /// Drop the pinned run with this index.
    Unpin(usize),
    /// Show this much history in the plots: the current run's layout is sent again (and what
    /// the user changed in it is reset).
    SetPlotWindow(PlotWindow),
    /// Show or hide the centreline trail over the swath (the layout is sent again).
    ShowTrail(bool),
    /// How far behind the viewer is: its end-to-end latency (log call to its store), the
    /// median of the last frames \[s\]. Over [`BEHIND_S`] the viewer's feed is thinned more
    /// (see [`Session::thinning_s`]), under [`CAUGHT_UP_S`] less again.
    ViewerLatency(f64),
}

/// How many runs can be pinned at once.
pub const MAX_PINS: usize = 4;

/// A pinned run as the panel shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct PinInfo {
    /// `pin N`, counted over the session.
    pub name: String,
    /// Its colour in the table and the plots (RGB).
    pub colour: [u8; 3],
    /// Run and simulated time it was pinned at, for the tooltip.
    pub origin: String,
    /// Its metrics at that time.
    pub metrics: Metrics,
}

/// A pinned run.
struct Pinned {
    /// Its number (from 1), which names its entities in the recording.
    number: usize,
    info: PinInfo,
    /// Its colour.
    colour: rerun::Color,
    /// Its series and path, re-logged into every new recording.
    run: PinnedRun,
}

/// Snapshot of the session for the panel.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Status {
    /// Simulated time \[s\].
    pub sim_time_s: f64,
    /// Planned duration of the whole path \[s\].
    pub planned_s: f64,
    /// Controller ticks so far.
    pub ticks: usize,
    /// Whether the run is advancing.
    pub playing: bool,
    /// Whether the run has stopped (finished or `max_time`).
    pub done: bool,
    /// Speed setting.
    pub speed: Option<Speed>,
    /// How much history the plots show.
    pub plot_window: PlotWindow,
    /// Whether the map shows the centreline trail.
    pub show_trail: bool,
    /// Metrics of the run so far.
    pub metrics: Option<Metrics>,
    /// Pinned runs, oldest first: the metrics table shows each one's difference from the live
    /// run.
    pub pins: Vec<PinInfo>,
    /// Runs started (1 + restarts and resets).
    pub run_id: u64,
    /// The last error (a restart that could not be set up), if any.
    pub error: Option<String>,
    /// The first failure to send the run to the viewer (or the `--rrd` file), if any: the run
    /// goes on, but what is shown is incomplete.
    pub recording_error: Option<String>,
}

/// The recording streams of one run.
pub struct RunStreams {
    /// To the viewer (in-process channel, gRPC, ...): thinned at high speed
    /// ([`Session::thinning_s`]).
    pub viewer: RecordingStream,
    /// To the `--rrd` file, if any: every tick.
    pub file: Option<RecordingStream>,
}

/// Makes the recording streams of run `n`.
pub type StreamFactory = Box<dyn FnMut(u64) -> Result<RunStreams, RecordingStreamError> + Send>;

/// Above this speed \[x real time\] the viewer gets the run thinned: it cannot show more.
pub const THIN_ABOVE_SPEED: f64 = 10.0;

/// Buckets of simulated time per plot window when the viewer's feed is thinned: each series
/// keeps two samples a bucket, more than a plot is pixels wide.
pub const BUCKETS_PER_WINDOW: f64 = 500.0;

/// A viewer this far behind the run (its end-to-end latency) gets a thinner feed \[s\].
pub const BEHIND_S: f64 = 0.5;

/// A viewer back under this latency gets the feed the speed asks for again, step by step \[s\].
pub const CAUGHT_UP_S: f64 = 0.2;

/// The most the feed is thinned beyond what the speed asks for.
pub const MAX_BACKLOG_FACTOR: f64 = 64.0;

/// The feed's extra thinning after the viewer reported `latency_s` \[s\], from `factor`: doubled
/// while the viewer is behind, halved once it has caught up, 1 (none) at the least.
pub fn backlog_factor(factor: f64, latency_s: f64) -> f64 {
    if latency_s > BEHIND_S {
        (factor * 2.0).min(MAX_BACKLOG_FACTOR)
    } else if latency_s < CAUGHT_UP_S {
        (factor / 2.0).max(1.0)
    } else {
        factor
    }
}

/// One destination of a run's recording.
struct Feed {
    recorder: Recorder,
    /// Whether it is the viewer's (thinned at high speed) rather than the file's.
    viewer: bool,
}

/// Where the viewer data goes.
pub enum Sink {
    /// Nowhere (tests, headless checks).
    None,
    /// A new recording stream per run.
    Streams(StreamFactory),
}

/// The session: settings in force, the simulation, and the viewer feed.
pub struct Session {
    preset: Preset,
    setup: Setup,
    sim: Sim,
    playing: bool,
    speed: Speed,
    plot_window: PlotWindow,
    show_trail: bool,
    /// Simulated time owed to the run by the pacing \[us\].
    budget_us: f64,
    sink: Sink,
    /// The current run's recordings: the viewer's, the `--rrd` file's (none without a sink).
    feeds: Vec<Feed>,
    /// How much of the trace went to the recorder (ticks, plant samples, sections, MPPI
    /// cycles).
    logged: (usize, usize, usize, usize),
    run_id: u64,
    pins: Vec<Pinned>,
    /// Pins made so far (names them).
    pins_made: usize,
    metrics: Option<Metrics>,
    error: Option<String>,
    recording_error: Option<String>,
    /// Planned duration of the path at the current speeds \[s\]; computed when settings change,
    /// not on every status snapshot.
    planned_s: f64,
    /// How much more the viewer's feed is thinned because the viewer is behind (1: not).
    backlog: f64,
}

impl Session {
    /// A session on `preset`, paused at t = 0.
    pub fn new(preset: Preset, sink: Sink) -> Result<Self, SetupError> {
        let setup = Setup::build(preset.clone(), None)?;
        let sim = Sim::new(setup.scenario.clone());
        let mut session = Self {
            preset,
            setup,
            sim,
            playing: false,
            speed: Speed::Times(10.0),
            plot_window: PlotWindow::default(),
            show_trail: true,
            budget_us: 0.0,
            sink,
            feeds: Vec::new(),
            logged: (0, 0, 0, 0),
            run_id: 0,
            pins: Vec::new(),
            pins_made: 0,
            metrics: None,
            error: None,
            recording_error: None,
            planned_s: 0.0,
            backlog: 1.0,
        };
        session.planned_s = session.setup.planned_duration_s();
        session.open_recording();
        Ok(session)
    }

    /// The simulation.
    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    /// Whether the run is advancing.
    pub fn is_playing(&self) -> bool {
        self.playing
    }

    /// The speed setting.
    pub fn speed(&self) -> Speed {
        self.speed
    }

    /// Carry out one action.
    pub fn apply(&mut self, action: Action) {
        match action {
            Action::Settings(preset) => self.apply_settings(*preset),
            Action::Play => self.playing = !self.sim.is_done(),
            Action::Pause => {
                self.playing = false;
                self.flush();
                self.update_metrics();
            }
            Action::Step => {
                self.playing = false;
                self.sim.step_controller_tick();
                self.flush();
                self.update_metrics();
            }
            Action::Reset => {
                if let Err(e) = self.restart(self.preset.clone()) {
                    self.error = Some(e.to_string());
                }
            }
            Action::SetSpeed(speed) => self.speed = speed,
            Action::Pin => self.pin(),
            Action::Unpin(index) => self.unpin(index),
            Action::SetPlotWindow(window) => {
                if window != self.plot_window {
                    self.plot_window = window;
                    self.send_layout();
                }
            }
            Action::ShowTrail(shown) => {
                if shown != self.show_trail {
                    self.show_trail = shown;
                    self.send_layout();
                }
            }
            Action::ViewerLatency(latency_s) => {
                self.backlog = backlog_factor(self.backlog, latency_s);
            }
        }
    }

    /// Sends the current run's layout again (after a change of the plot window or the trail).
    fn send_layout(&mut self) {
        let layout = self.layout();
        let result = self.to_each(|r| r.log_layout(&layout));
        self.report(result);
    }

    /// The current run's layout, with the plot window and the trail setting in force.
    fn layout(&self) -> covtune_rerun::Layout {
        self.scene().layout().with_trail(self.show_trail)
    }

    /// The current run's scene, with the plot window in force.
    fn scene(&self) -> SceneInfo<'_> {
        SceneInfo::of(&self.setup).with_window(self.plot_window)
    }

    /// The plot window in force.
    pub fn plot_window(&self) -> PlotWindow {
        self.plot_window
    }

    fn apply_settings(&mut self, preset: Preset) {
        let restart = SCHEMA
            .iter()
            .any(|p| p.apply == Apply::Restart && preset.value(p) != self.preset.value(p));
        if restart {
            if let Err(e) = self.restart(preset) {
                // Keep the run going on the old settings; the panel shows why.
                self.error = Some(e.to_string());
            }
            return;
        }
        // A live change the running controller refuses (Nav2's parameter validation) is not
        // made; the panel shows why.
        if let Err(e) = self.preset.check_live_change(&preset.settings) {
            self.error = Some(e.to_string());
            return;
        }
        // Every live change goes to the running simulation in one call, each stage with
        // upstream's semantics.
        self.sim.reconfigure(&preset.settings.run);
        // The recording shows when which setting changed.
        let summary: Vec<String> = SCHEMA
            .iter()
            .filter(|p| preset.value(p) != self.preset.value(p))
            .map(|p| {
                format!(
                    "{} {} -> {}",
                    p.name(),
                    self.preset.value(p),
                    preset.value(p)
                )
            })
            .collect();
        if !summary.is_empty() {
            let t_s = self.sim.now_us() as f64 / 1e6;
            let toml = preset.to_toml();
            let result = self.to_each(|r| r.log_settings_change(t_s, &toml, &summary.join(", ")));
            self.report(result);
        }
        self.setup.preset = preset.clone();
        self.setup.scenario = self.sim.scenario().clone();
        self.planned_s = self.setup.planned_duration_s();
        self.preset = preset;
        self.error = None;
    }

    /// Start a new run (t = 0) with `preset`; the viewer gets a new recording.
    fn restart(&mut self, preset: Preset) -> Result<(), SetupError> {
        let setup = Setup::build(preset.clone(), None)?;
        self.sim = Sim::new(setup.scenario.clone());
        self.planned_s = setup.planned_duration_s();
        self.setup = setup;
        self.preset = preset;
        self.budget_us = 0.0;
        self.metrics = None;
        self.error = None;
        self.open_recording();
        Ok(())
    }

    fn open_recording(&mut self) {
        self.run_id += 1;
        self.logged = (0, 0, 0, 0);
        for old in std::mem::take(&mut self.feeds) {
            if let Err(e) = retire(old.recorder) {
                self.report(Err(e));
            }
        }
        if let Sink::Streams(factory) = &mut self.sink {
            match factory(self.run_id) {
                Ok(streams) => {
                    self.feeds.push(Feed {
                        // The viewer shows the map as it is now, at a cost that does not
                        // grow with the run; the file keeps its history.
                        recorder: Recorder::new(streams.viewer).with_history(MapHistory::Latest),
                        viewer: true,
                    });
                    self.feeds.extend(streams.file.map(|stream| Feed {
                        recorder: Recorder::new(stream),
                        viewer: false,
                    }));
                }
                Err(e) => self.report(Err(e)),
            }
        }
        let scene = self.scene();
        let layout = self.layout();
        let result = self.to_each(|recorder| {
            recorder.log_layout(&layout)?;
            recorder.log_scene(&scene)?;
            for pin in &self.pins {
                log_pin(recorder, pin)?;
            }
            Ok(())
        });
        self.report(result);
    }

    /// `log` into each of the run's recordings; the first failure.
    fn to_each(
        &self,
        log: impl Fn(&Recorder) -> Result<(), RecordError>,
    ) -> Result<(), RecordError> {
        self.feeds.iter().try_for_each(|feed| log(&feed.recorder))
    }

    /// The buckets the viewer's feed is thinned to \[s of simulated time\]: none (0) up to
    /// [`THIN_ABOVE_SPEED`]; above it (and at `max`) the plot window in
    /// [`BUCKETS_PER_WINDOW`] buckets (the whole run: the planned duration, at least 2 min);
    /// times the backlog factor while the viewer is behind ([`backlog_factor`], at any
    /// speed), so a viewer on a loaded machine catches up instead of falling further behind.
    pub fn thinning_s(&self) -> f64 {
        let fast = match self.speed {
            Speed::Times(factor) => factor > THIN_ABOVE_SPEED,
            Speed::Max => true,
        };
        // A viewer that falls behind (a loaded machine) is thinned at any speed.
        if !fast && self.backlog <= 1.0 {
            return 0.0;
        }
        let window_s = self
            .plot_window
            .seconds()
            .unwrap_or_else(|| self.planned_s.max(120.0));
        self.backlog * window_s / BUCKETS_PER_WINDOW
    }

    /// Keeps the first recording failure for the panel. The simulation goes on: a viewer
    /// that went away must not stop the run.
    fn report(&mut self, result: Result<(), impl std::fmt::Display>) {
        if let Err(e) = result
            && self.recording_error.is_none()
        {
            self.recording_error = Some(format!("recording: {e}"));
        }
    }

    /// Send what the run produced since the last flush to the viewer.
    pub fn flush(&mut self) {
        let trace = self.sim.trace();
        let (t0, p0, s0, m0) = self.logged;
        let (ticks, plant, sections, mppi) = (
            &trace.ticks[t0..],
            &trace.plant[p0..],
            &trace.sections[s0..],
            &trace.mppi[m0..],
        );
        if ticks.is_empty() && sections.is_empty() {
            return;
        }
        let thinning_s = self.thinning_s();
        let result = self.feeds.iter().try_for_each(|feed| {
            let bucket_s = if feed.viewer { thinning_s } else { 0.0 };
            feed.recorder.log_ticks_thinned(ticks, plant, bucket_s)?;
            // The viewer's recorder keeps only the newest trajectories (MapHistory::Latest).
            feed.recorder.log_mppi(mppi)?;
            feed.recorder.log_sections(sections)
        });
        self.logged = (
            trace.ticks.len(),
            trace.plant.len(),
            trace.sections.len(),
            trace.mppi.len(),
        );
        self.report(result);
    }

    /// Advance the run by `wall_s` seconds of wall-clock time at the current speed, in at most
    /// `budget` of wall time for the `Max` speed. Returns the simulated seconds advanced.
    pub fn advance(&mut self, wall_s: f64) -> f64 {
        if !self.playing || self.sim.is_done() {
            return 0.0;
        }
        let start_us = self.sim.now_us();
        match self.speed {
            Speed::Times(factor) => {
                self.budget_us += wall_s * factor * 1e6;
                let target = start_us + self.budget_us as i64;
                while self.sim.now_us() < target && self.sim.step() {}
                self.budget_us -= (self.sim.now_us() - start_us) as f64;
            }
            Speed::Max => {
                // Bounded chunks keep the worker responsive to commands.
                let target = start_us + 20_000_000;
                while self.sim.now_us() < target && self.sim.step() {}
            }
        }
        if self.sim.is_done() {
            self.playing = false;
            self.flush();
            self.update_metrics();
            if let Some(m) = &self.metrics {
                let end_s = self.sim.trace().end_s;
                let result = self.to_each(|r| r.log_metrics(m, end_s));
                self.report(result);
            }
        }
        (self.sim.now_us() - start_us) as f64 / 1e6
    }

    /// Recompute the metrics of the run so far.
    pub fn update_metrics(&mut self) {
        self.metrics = Some(self.setup.metrics(self.sim.trace()));
    }

    fn pin(&mut self) {
        self.update_metrics();
        let Some(metrics) = self.metrics.clone() else {
            return;
        };
        if self.pins.len() == MAX_PINS {
            self.unpin(0);
        }
        self.pins_made += 1;
        let number = self.pins_made;
        let colour = covtune_rerun::run_colour(number - 1);
        let trace = self.sim.trace();
        self.pins.push(Pinned {
            number,
            info: PinInfo {
                name: format!("pin {number}"),
                colour: {
                    let [r, g, b, _] = colour.0.to_array();
                    [r, g, b]
                },
                origin: format!(
                    "run {} at {:.1} s",
                    self.run_id,
                    self.sim.now_us() as f64 / 1e6
                ),
                metrics,
            },
            colour,
            run: PinnedRun::of(&trace.ticks, &trace.plant),
        });
        if let Some(pin) = self.pins.last() {
            let result = self.to_each(|r| log_pin(r, pin));
            self.report(result);
        }
    }

    /// Drops pin `index` (of the list) and hides it in the current recording.
    fn unpin(&mut self, index: usize) {
        if index >= self.pins.len() {
            return;
        }
        let pin = self.pins.remove(index);
        let result = self.to_each(|r| r.hide_pin(pin.number));
        self.report(result);
    }

    /// A snapshot for the panel.
    pub fn status(&self) -> Status {
        Status {
            sim_time_s: self.sim.now_us() as f64 / 1e6,
            planned_s: self.planned_s,
            ticks: self.sim.trace().ticks.len(),
            playing: self.playing,
            done: self.sim.is_done(),
            speed: Some(self.speed),
            plot_window: self.plot_window,
            show_trail: self.show_trail,
            metrics: self.metrics.clone(),
            pins: self.pins.iter().map(|p| p.info.clone()).collect(),
            run_id: self.run_id,
            error: self.error.clone(),
            recording_error: self.recording_error.clone(),
        }
    }
}

/// A session on its own thread: commands in, status snapshots out. The UI never waits on it.
pub struct Worker {
    commands: mpsc::Sender<Action>,
    status: Arc<Mutex<Status>>,
    handle: Option<std::thread::JoinHandle<()>>,
}

impl Worker {
    /// Starts `session` on a thread. `repaint` is called when the status changed.
    pub fn spawn(mut session: Session, repaint: Box<dyn Fn() + Send>) -> std::io::Result<Self> {
        let (commands, rx) = mpsc::channel::<Action>();
        let status = Arc::new(Mutex::new(session.status()));
        let shared = status.clone();
        let handle = std::thread::Builder::new()
            .name("covtune-sim".to_owned())
            .spawn(move || {
                let mut last = std::time::Instant::now();
                let mut last_metrics = last;
                let mut last_flush = last;
                loop {
                    // Commands first; an idle session blocks until one arrives.
                    let wait = if session.is_playing() {
                        std::time::Duration::from_millis(10)
                    } else {
                        std::time::Duration::from_millis(100)
                    };
                    match rx.recv_timeout(wait) {
                        Ok(action) => {
                            session.apply(action);
                            while let Ok(action) = rx.try_recv() {
                                session.apply(action);
                            }
                        }
                        Err(mpsc::RecvTimeoutError::Timeout) => {}
                        Err(mpsc::RecvTimeoutError::Disconnected) => break,
                    }
                    let now = std::time::Instant::now();
                    let wall = (now - last).as_secs_f64().min(0.1);
                    last = now;
                    session.advance(wall);
                    // Batch what goes to the viewer: four times a second, so a fast run sends
                    // a few large chunks instead of floods of small ones.
                    if (now - last_flush).as_secs_f64() >= 0.25 {
                        session.flush();
                        last_flush = now;
                    }
                    if (now - last_metrics).as_secs_f64() >= 1.0 {
                        session.update_metrics();
                        last_metrics = now;
                    }
                    *shared.lock().unwrap_or_else(PoisonError::into_inner) = session.status();
                    repaint();
                }
            })?;
        Ok(Self {
            commands,
            status,
            handle: Some(handle),
        })
    }

    /// Sends an action (never blocks). If the simulation thread has stopped, the status says
    /// so instead.
    pub fn send(&self, action: Action) {
        if self.commands.send(action).is_err() {
            let mut s = self.status.lock().unwrap_or_else(PoisonError::into_inner);
            s.playing = false;
            s.error = Some("the simulation thread stopped; restart covtune".to_owned());
        }
    }

    /// The latest status.
    pub fn status(&self) -> Status {
        match self.status.lock() {
            Ok(s) => s.clone(),
            // The simulation thread panicked while publishing its status: the last status,
            // saying so, rather than a default one that reads as a fresh run.
            Err(poisoned) => {
                let mut s = poisoned.into_inner().clone();
                s.playing = false;
                s.error = Some(
                    "the simulation thread stopped (it panicked; the terminal says why); restart \
                     covtune"
                        .to_owned(),
                );
                s
            }
        }
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        // Closing the channel ends the thread's loop.
        let (dead, _) = mpsc::channel();
        self.commands = dead;
        if let Some(handle) = self.handle.take() {
            // A panic in the thread was printed by the panic hook when it happened; the app
            // is closing, so there is no one left to tell.
            let _ = handle.join();
        }
    }
}

/// How long a run's recording may take to go out when it is closed (a restart, the app closing)
/// \[s\].
const RETIRE_TIMEOUT_S: u64 = 5;

/// Closes a run's recording: flushes it, waiting at most [`RETIRE_TIMEOUT_S`]. A recording that
/// cannot go out in that time (an external viewer at `--connect` that is not there, or went
/// away) is left open rather than dropped: Rerun's gRPC sink waits forever on drop for a viewer
/// to take its messages, which would hang the restart or the app's exit. Its memory stays taken
/// until the app exits.
fn retire(recorder: Recorder) -> Result<(), String> {
    let timeout = std::time::Duration::from_secs(RETIRE_TIMEOUT_S);
    match recorder.stream().flush_with_timeout(timeout) {
        Ok(()) => Ok(()),
        Err(e) => {
            std::mem::forget(recorder);
            Err(format!(
                "the run's recording did not go out within {RETIRE_TIMEOUT_S} s ({e}): is the \
                 viewer there?"
            ))
        }
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        for feed in std::mem::take(&mut self.feeds) {
            if let Err(e) = retire(feed.recorder) {
                eprintln!("covtune: {e}");
            }
        }
    }
}

/// Logs a pinned run into `recorder`.
fn log_pin(recorder: &Recorder, pin: &Pinned) -> Result<(), RecordError> {
    recorder.log_pin(pin.number, &pin.info.name, pin.colour, &pin.run)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_viewer_behind_the_run_gets_a_thinner_feed_until_it_catches_up() {
        let mut factor = 1.0;
        // Behind: doubled at each report, up to the largest factor.
        for expected in [2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 64.0] {
            factor = backlog_factor(factor, 2.0);
            assert_eq!(factor, expected);
        }
        // Between the two thresholds: kept.
        assert_eq!(backlog_factor(factor, 0.3), factor);
        // Caught up: halved at each report, back to none.
        for expected in [32.0, 16.0, 8.0, 4.0, 2.0, 1.0, 1.0] {
            factor = backlog_factor(factor, 0.1);
            assert_eq!(factor, expected);
        }
    }

    #[test]
    fn the_feed_is_thinned_at_any_speed_while_the_viewer_is_behind() {
        let preset = Preset::default();
        let mut session = Session::new(preset, Sink::None).unwrap();
        session.apply(Action::SetSpeed(Speed::Times(5.0)));
        assert_eq!(session.thinning_s(), 0.0, "5x: every tick");
        session.apply(Action::ViewerLatency(1.0));
        let window = PlotWindow::default().seconds().unwrap();
        assert_eq!(session.thinning_s(), 2.0 * window / BUCKETS_PER_WINDOW);
        session.apply(Action::ViewerLatency(0.05));
        assert_eq!(session.thinning_s(), 0.0, "caught up");
        session.apply(Action::SetSpeed(Speed::Times(50.0)));
        session.apply(Action::ViewerLatency(1.0));
        assert_eq!(session.thinning_s(), 2.0 * window / BUCKETS_PER_WINDOW);
    }
}
