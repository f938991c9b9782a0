//! The run's settings inside its recording, and reading them back.
//!
//! Every recording holds, for each run in it (under its prefix: none for a run of its own,
//! `runs/<name>/` in a comparison):
//! - [`SETTINGS_PRESET`], static: the whole preset the run started with, as TOML;
//! - [`SETTINGS_VERSION`], static: the covtune version that wrote it;
//! - [`SETTINGS_LIVE`], on the `sim_time` timeline: the whole preset again after each live
//!   change in the app, at the simulated time it took effect, and a line naming the changed
//!   keys at [`SETTINGS_CHANGES`].

use std::path::{Path, PathBuf};

use re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use rerun::{TextDocument, TextLog, TimeColumn};

use crate::{RecordError, Recorder, TIMELINE};

/// The preset a run started with, as TOML (static).
pub const SETTINGS_PRESET: &str = "settings/preset";
/// The covtune version that wrote the recording (static).
pub const SETTINGS_VERSION: &str = "settings/version";
/// The preset after each live change, at its time.
pub const SETTINGS_LIVE: &str = "settings/live";
/// The keys each live change changed, at its time.
pub const SETTINGS_CHANGES: &str = "settings/changes";
/// The run's metrics table (Markdown), at the time they were computed.
pub const METRICS_TABLE: &str = "metrics/table";

/// The version of covtune this crate belongs to (the workspace's).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

impl Recorder {
    /// Logs the preset a run starts with (`toml`) and covtune's version, static.
    pub fn log_settings(&self, toml: &str) -> Result<(), RecordError> {
        self.static_(SETTINGS_PRESET, &TextDocument::new(toml))?;
        self.static_(SETTINGS_VERSION, &TextDocument::new(VERSION))
    }

    /// Logs a live change at simulated time `t_s` \[s\]: the whole preset after it (`toml`)
    /// and what changed (`summary`, e.g. `controller.Kp_long 2 -> 3`).
    pub fn log_settings_change(
        &self,
        t_s: f64,
        toml: &str,
        summary: &str,
    ) -> Result<(), RecordError> {
        let time = || TimeColumn::new_duration_secs(TIMELINE, [t_s]);
        self.columns(
            SETTINGS_LIVE,
            time(),
            TextDocument::update_fields()
                .with_many_text([toml])
                .columns_of_unit_batches(),
        )?;
        self.columns(
            SETTINGS_CHANGES,
            time(),
            TextLog::update_fields()
                .with_many_text([summary])
                .columns_of_unit_batches(),
        )
    }
}

/// The settings of one run of a recording.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordedSettings {
    /// The run's name in a comparison; empty for a recording of one run.
    pub run: String,
    /// The covtune version that wrote it, if the recording says.
    pub version: Option<String>,
    /// The preset it started with, as TOML.
    pub initial: String,
    /// The preset after each live change: (simulated time \[s\], TOML), in time order.
    pub changes: Vec<(f64, String)>,
    /// The run's last metrics table (Markdown), if the recording has one.
    pub metrics: Option<String>,
}

impl RecordedSettings {
    /// The settings in force at simulated time `t_s` \[s\] (`None`: at the end): the last live
    /// change at or before it, else the initial preset.
    pub fn at(&self, t_s: Option<f64>) -> &str {
        self.changes
            .iter()
            .rev()
            .find(|(t, _)| t_s.is_none_or(|at| *t <= at))
            .map_or(self.initial.as_str(), |(_, toml)| toml.as_str())
    }
}

/// Why a recording's settings could not be read. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not a Rerun recording (or is damaged).
    #[error("{}: not a Rerun recording (.rrd): {reason}", path.display())]
    NotARecording {
        /// The file.
        path: PathBuf,
        /// What the decoder reported.
        reason: String,
    },
    /// A recording without covtune's settings (another program's, or covtune before 0.1).
    #[error("{}: a recording without covtune's settings (no {SETTINGS_PRESET} entity)", path.display())]
    NoSettings {
        /// The file.
        path: PathBuf,
    },
}

/// Splits an entity path into its run prefix and the settings entity it names, if it is one.
fn settings_entity(path: &str) -> Option<(String, &'static str)> {
    let path = path.trim_start_matches('/');
    for name in [
        SETTINGS_PRESET,
        SETTINGS_VERSION,
        SETTINGS_LIVE,
        METRICS_TABLE,
    ] {
        if let Some(prefix) = path.strip_suffix(name) {
            let run = match prefix.strip_prefix("runs/") {
                Some(run) => run.trim_end_matches('/').to_owned(),
                None if prefix.is_empty() => String::new(),
                None => continue,
            };
            return Some((run, name));
        }
    }
    None
}

/// Reads the settings of every run in the recording at `path`, in the order their runs first
/// appear.
pub fn read_settings(path: &Path) -> Result<Vec<RecordedSettings>, ReadError> {
    let file = std::fs::File::open(path).map_err(|source| ReadError::Io {
        path: path.to_owned(),
        source,
    })?;
    let not_a_recording = |reason: String| ReadError::NotARecording {
        path: path.to_owned(),
        reason,
    };
    let text = TextDocument::descriptor_text().component;
    let timeline = rerun::TimelineName::from(TIMELINE);
    let mut runs: Vec<RecordedSettings> = Vec::new();
    let mut any = false;
    for msg in DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
        let msg = msg.map_err(|e| not_a_recording(e.to_string()))?;
        any = true;
        let LogMsg::ArrowMsg(store_id, arrow_msg) = msg else {
            continue;
        };
        if !store_id.is_recording() {
            continue;
        }
        let chunk =
            Chunk::from_arrow_msg(&arrow_msg).map_err(|e| not_a_recording(e.to_string()))?;
        let Some((run, entity)) = settings_entity(&chunk.entity_path().to_string()) else {
            continue;
        };
        let index = match runs.iter().position(|r| r.run == run) {
            Some(i) => i,
            None => {
                runs.push(RecordedSettings {
                    run,
                    ..RecordedSettings::default()
                });
                runs.len() - 1
            }
        };
        let settings = &mut runs[index];
        let rows: Vec<String> = chunk
            .iter_slices::<String>(text)
            .filter_map(|row| row.first().map(|s| s.as_str().to_owned()))
            .collect();
        match entity {
            SETTINGS_PRESET => {
                if let Some(toml) = rows.into_iter().last() {
                    settings.initial = toml;
                }
            }
            SETTINGS_VERSION => settings.version = rows.into_iter().last(),
            METRICS_TABLE => {
                if let Some(table) = rows.into_iter().last() {
                    settings.metrics = Some(table);
                }
            }
            _ => {
                let times = chunk
                    .iter_component_indices(timeline, text)
                    .map(|(t, _)| t.as_i64() as f64 / 1e9);
                settings.changes.extend(times.zip(rows));
            }
        }
    }
    if !any {
        return Err(not_a_recording("no messages".to_owned()));
    }
    runs.retain(|r| !r.initial.is_empty());
    if runs.is_empty() {
        return Err(ReadError::NoSettings {
            path: path.to_owned(),
        });
    }
    for r in &mut runs {
        r.changes.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    Ok(runs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_entities_are_found_with_their_run() {
        assert_eq!(
            settings_entity("/settings/preset"),
            Some((String::new(), SETTINGS_PRESET))
        );
        assert_eq!(
            settings_entity("/runs/tuned/settings/live"),
            Some(("tuned".to_owned(), SETTINGS_LIVE))
        );
        assert_eq!(settings_entity("/world/settings/preset"), None);
        assert_eq!(
            settings_entity("/metrics/table"),
            Some((String::new(), METRICS_TABLE))
        );
        assert_eq!(settings_entity("/world/metrics/table"), None);
    }

    #[test]
    fn the_settings_at_a_time_are_the_last_change_at_or_before_it() {
        let s = RecordedSettings {
            initial: "a".into(),
            changes: vec![(5.0, "b".into()), (9.0, "c".into())],
            ..RecordedSettings::default()
        };
        assert_eq!(s.at(Some(1.0)), "a");
        assert_eq!(s.at(Some(5.0)), "b");
        assert_eq!(s.at(Some(8.9)), "b");
        assert_eq!(s.at(Some(9.0)), "c");
        assert_eq!(s.at(None), "c");
    }
}
