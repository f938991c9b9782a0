//! How the desktop app is started: the options of `covtune gui`. They parse in every build, so
//! that a build without the `viewer` feature can say it has no app.

use std::path::PathBuf;

/// The preset the app opens unless told otherwise.
pub const DEFAULT_PRESET: &str = "presets/default.toml";

/// Options of `covtune gui` (and of a bare `covtune`).
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct GuiOptions {
    /// Preset TOML file to open.
    #[arg(long, value_name = "FILE", default_value = DEFAULT_PRESET)]
    pub preset: PathBuf,
    /// Stream to an external Rerun viewer (e.g. rerun+http://127.0.0.1:9876/proxy) instead
    /// of the embedded one.
    #[arg(long, value_name = "URL")]
    pub connect: Option<String>,
    /// Also record what is shown to this .rrd file.
    #[arg(long, value_name = "FILE")]
    pub rrd: Option<PathBuf>,
    /// Start playing at once.
    #[arg(long)]
    pub play: bool,
    /// Start at this speed [x real time].
    #[arg(long, value_name = "FACTOR")]
    pub speed: Option<f64>,
    /// Close the window once this much time is simulated \[s\] (smoke tests, benchmarks).
    #[arg(long, value_name = "SECONDS")]
    pub exit_after: Option<f64>,
    /// Run N times in a row, restarting as each run ends, then close the window (benchmarks:
    /// memory over a day of restarts; with `--report-fps` each run's end is reported).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub runs: Option<u32>,
    /// Print the frame rate, the viewer's latency and memory every 10 s and when the window
    /// closes.
    #[arg(long)]
    pub report_fps: bool,
    /// Start the Sweep panel's sweep (two keys, on the preset) as the window opens: the app
    /// under its own background load (benchmarks, with `--report-fps`).
    #[arg(long)]
    pub start_sweep: bool,
    /// Start from the settings a recording (.rrd) ran with instead of `--preset`.
    #[arg(long, value_name = "FILE.rrd")]
    pub from: Option<PathBuf>,
    /// With `--from`: the settings at this simulated time \[s\] (live changes up to it)
    /// [default: the end of the run].
    #[arg(long, value_name = "SECONDS", requires = "from")]
    pub at: Option<f64>,
    /// With `--from`: the run to take, in a recording of several.
    #[arg(long, value_name = "NAME", requires = "from")]
    pub run: Option<String>,
    /// Memory budget of the embedded viewer: a share of the machine's memory (`25%`), a size
    /// (`2GB`, `800MB`) or `unlimited`. Over it, the viewer drops the oldest data of the
    /// recordings it shows (the `--rrd` file keeps everything).
    #[arg(long, value_name = "LIMIT", default_value = DEFAULT_MEMORY_LIMIT)]
    pub memory_limit: String,
    /// How much history the plots show, the time cursor at their right edge: `30s`, `2min`
    /// or `run` (from the start); also a setting in the panel.
    #[arg(long, value_name = "WINDOW", default_value = "2min")]
    pub plot_window: covtune_rerun::PlotWindow,
}

/// The embedded viewer's memory budget unless told otherwise: a quarter of the machine's
/// memory.
pub const DEFAULT_MEMORY_LIMIT: &str = "25%";

impl Default for GuiOptions {
    /// The app on the default preset, paused.
    fn default() -> Self {
        Self {
            preset: PathBuf::from(DEFAULT_PRESET),
            connect: None,
            rrd: None,
            play: false,
            speed: None,
            exit_after: None,
            runs: None,
            report_fps: false,
            start_sweep: false,
            from: None,
            at: None,
            run: None,
            memory_limit: DEFAULT_MEMORY_LIMIT.to_owned(),
            plot_window: covtune_rerun::PlotWindow::default(),
        }
    }
}

impl GuiOptions {
    /// What a bare `covtune` opens: the default preset, playing.
    pub fn bare() -> Self {
        Self {
            play: true,
            ..Self::default()
        }
    }

    /// The preset path as given or, if it does not exist there, in covtune's own folder (so the
    /// built-in default preset is found from any working directory).
    pub fn preset_path(&self) -> PathBuf {
        covtune_core::preset::locate(&self.preset)
    }
}

/// Options of `covtune view`.
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct ViewOptions {
    /// Recordings (.rrd) written by covtune.
    #[arg(required = true, value_name = "FILE.rrd")]
    pub files: Vec<PathBuf>,
    /// Close the window after this many seconds of wall time (smoke tests, screenshots).
    #[arg(long, value_name = "SECONDS")]
    pub exit_after: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_preset_is_found_from_anywhere() {
        let path = GuiOptions::bare().preset_path();
        assert!(path.is_file(), "{}", path.display());
        let missing = GuiOptions {
            preset: PathBuf::from("presets/none-such.toml"),
            ..GuiOptions::default()
        };
        assert_eq!(
            missing.preset_path(),
            PathBuf::from("presets/none-such.toml")
        );
    }
}
