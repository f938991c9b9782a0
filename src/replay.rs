//! Runs taken up again from their recordings: the settings a recording holds (see
//! `covtune_rerun::read_settings`) as a preset, for `covtune preset --from` and
//! `covtune gui --from`.

use std::path::Path;

use anyhow::{Result, anyhow, bail};

use covtune_core::preset::Preset;

/// The settings taken from a recording.
pub struct Recalled {
    /// They, as a preset.
    pub preset: Preset,
    /// Where they came from, for a comment or a title: the file, the run, the time.
    pub origin: String,
}

/// The settings of `run` (the only one if `None`) of the recording at `from`, at simulated
/// time `at` \[s\] (the end if `None`: every live change applied), checked as a preset. A
/// recording from another covtune version is read with a note on standard error.
pub fn settings_from(from: &Path, at: Option<f64>, run: Option<&str>) -> Result<Recalled> {
    if let Some(t) = at
        && !(t.is_finite() && t >= 0.0)
    {
        bail!("--at {t}: expected a simulated time >= 0 s");
    }
    let runs = covtune_rerun::read_settings(from)?;
    let names = || {
        runs.iter()
            .map(|r| r.run.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let chosen = match run {
        Some(name) => runs.iter().find(|r| r.run == name).ok_or_else(|| {
            anyhow!(
                "{}: no run {name:?} (it holds: {})",
                from.display(),
                names()
            )
        })?,
        None if runs.len() == 1 => &runs[0],
        None => bail!(
            "{}: a recording of {} runs ({}): choose one with --run NAME",
            from.display(),
            runs.len(),
            names()
        ),
    };
    match chosen.version.as_deref() {
        Some(v) if v == covtune_rerun::VERSION => {}
        Some(v) => eprintln!(
            "note: {} was written by covtune {v}, this is covtune {}; keys this version does not know are refused",
            from.display(),
            covtune_rerun::VERSION
        ),
        None => eprintln!(
            "note: {} does not say which covtune wrote it",
            from.display()
        ),
    }
    let source = format!("{} (settings/preset)", from.display());
    let preset = Preset::parse(chosen.at(at), &source)?;
    let changes = chosen
        .changes
        .iter()
        .filter(|(t, _)| at.is_none_or(|a| *t <= a))
        .count();
    let origin = format!(
        "{}{} {} ({changes} live change(s) applied)",
        from.display(),
        if chosen.run.is_empty() {
            String::new()
        } else {
            format!(", run {}", chosen.run)
        },
        match at {
            Some(t) => format!("at t = {t} s"),
            None => "at the end of the run".to_owned(),
        }
    );
    Ok(Recalled { preset, origin })
}

/// One run of a recording opened by `covtune view`: where it is, what wrote it, its settings
/// at the end of the run and its metrics.
#[derive(Clone, Debug)]
pub struct Replay {
    /// The recording file.
    pub file: std::path::PathBuf,
    /// The run's name in a comparison; empty for a recording of one run.
    pub run: String,
    /// A note when another covtune version (or none named) wrote it.
    pub note: Option<String>,
    /// The settings at the end of the run (every live change applied).
    pub preset: Preset,
    /// Live changes the run had.
    pub changes: usize,
    /// The run's metrics table (Markdown), if the recording has one.
    pub metrics: Option<String>,
}

impl Replay {
    /// The run's name for headings: the file name, and the run's in a comparison.
    pub fn title(&self) -> String {
        let file = self.file.file_name().map_or_else(
            || self.file.display().to_string(),
            |f| f.to_string_lossy().into_owned(),
        );
        if self.run.is_empty() {
            file
        } else {
            format!("{file}: {}", self.run)
        }
    }

    /// The arguments of `covtune gui` that take this run's settings (at simulated time `at`
    /// \[s\], else the end) into the live app.
    pub fn tune_args(&self, at: Option<f64>) -> Vec<String> {
        let mut args = vec![
            "gui".to_owned(),
            "--from".to_owned(),
            self.file.display().to_string(),
        ];
        if !self.run.is_empty() {
            args.extend(["--run".to_owned(), self.run.clone()]);
        }
        if let Some(t) = at {
            args.extend(["--at".to_owned(), format!("{t}")]);
        }
        args
    }
}

/// Every run of every recording in `files`, checked: a file that cannot be read, is not a
/// recording or has no covtune settings is an error naming it, as are settings that are not a
/// valid preset.
pub fn load_replays(files: &[std::path::PathBuf]) -> Result<Vec<Replay>> {
    let mut out = Vec::new();
    for file in files {
        for recorded in covtune_rerun::read_settings(file)? {
            let note = match recorded.version.as_deref() {
                Some(v) if v == covtune_rerun::VERSION => None,
                Some(v) => Some(format!(
                    "written by covtune {v}; this is covtune {}: keys it does not know are refused",
                    covtune_rerun::VERSION
                )),
                None => Some("the recording does not say which covtune wrote it".to_owned()),
            };
            let source = format!("{} (settings/preset)", file.display());
            let preset = Preset::parse(recorded.at(None), &source)?;
            out.push(Replay {
                file: file.clone(),
                run: recorded.run.clone(),
                note,
                preset,
                changes: recorded.changes.len(),
                metrics: recorded.metrics.clone(),
            });
        }
    }
    Ok(out)
}

/// The settings shown for a set of runs: every key that differs from its default in any of
/// them, with each run's value and whether the runs differ on it.
pub fn shown_settings(
    replays: &[Replay],
) -> Vec<(
    &'static covtune_core::preset::Param,
    Vec<covtune_core::preset::Value>,
    bool,
)> {
    covtune_core::preset::SCHEMA
        .iter()
        .filter_map(|p| {
            let values: Vec<_> = replays.iter().map(|r| r.preset.value(p)).collect();
            let differ = values.windows(2).any(|w| w[0] != w[1]);
            let changed = values.iter().any(|v| *v != p.default_value());
            (changed || differ).then_some((p, values, differ))
        })
        .collect()
}
