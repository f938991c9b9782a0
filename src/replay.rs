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
