//! `covtune compare`: several presets run, their metrics side by side.

use std::path::PathBuf;

use anyhow::Result;

use covtune_core::atomic::write_text;
use covtune_core::compare;
use covtune_core::preset::Preset;
use covtune_core::setup::Setup;

use super::{ThreadsArg, progress};

/// Options of `covtune compare`.
#[derive(clap::Args)]
pub struct Args {
    /// Preset TOML files (the first is the reference).
    #[arg(required = true, num_args = 2.., value_name = "PRESET")]
    presets: Vec<PathBuf>,
    /// Override a key in every preset, e.g. `--set sim.max_time=600` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
    /// Also write one Rerun recording (.rrd) of every run, each under `runs/<name>/`, with
    /// a layout that overlays their velocities and errors and draws their trails on one
    /// map.
    #[arg(long, value_name = "FILE")]
    rrd: Option<PathBuf>,
    /// Also write a Markdown table of the runs (one row each: controller, the path, turn,
    /// speed, reversing and coverage metrics, completion time, how the run ended).
    #[arg(long, value_name = "FILE.md")]
    markdown: Option<PathBuf>,
    #[command(flatten)]
    threads: ThreadsArg,
}

impl Args {
    /// Every preset run (with the overrides applied to each), the table printed.
    pub fn run(&self) -> Result<()> {
        let threads = self.threads.start()?;
        eprintln!("compare of {} presets on {threads}", self.presets.len());
        let (presets, rrd, markdown) =
            (&self.presets, self.rrd.as_deref(), self.markdown.as_deref());
        let mut names = Vec::new();
        let mut setups = Vec::new();
        for path in presets {
            let preset = Preset::load_with(path, &self.overrides)?;
            names.push(preset.name());
            setups.push(Setup::build(preset, None)?);
        }
        // Two presets of the same name (from different folders) are told apart by their paths.
        let unique: Vec<String> = names
            .iter()
            .zip(presets)
            .map(|(name, path)| {
                if names.iter().filter(|n| *n == name).count() > 1 {
                    path.display().to_string()
                } else {
                    name.clone()
                }
            })
            .collect();
        let bar = progress(setups.len() as u64, "runs");
        let runs: Vec<_> = {
            use rayon::prelude::*;
            setups
                .par_iter()
                .map(|setup| {
                    let trace = setup.run(&mut |_| {});
                    let metrics = setup.metrics(&trace);
                    bar.inc(1);
                    (trace, metrics)
                })
                .collect()
        };
        bar.finish_and_clear();
        let metrics: Vec<_> = runs.iter().map(|(_, m)| m.clone()).collect();
        let table = compare::table(&unique, &metrics);
        print!("{table}");
        if let Some(path) = markdown {
            let rows: Vec<_> = unique
                .iter()
                .zip(&setups)
                .zip(&metrics)
                .map(|((name, setup), m)| compare::MarkdownRow {
                    name: name.clone(),
                    controller: setup.scenario.run.controller.kind.name().to_owned(),
                    metrics: m.clone(),
                })
                .collect();
            write_text(path, &compare::markdown(&rows, compare::COMPARISON_KEYS))?;
            eprintln!("wrote {}", path.display());
        }
        if let Some(path) = rrd {
            let compared: Vec<_> = recording_names(&unique)
                .into_iter()
                .zip(&setups)
                .zip(&runs)
                .map(
                    |((name, setup), (trace, metrics))| covtune_rerun::ComparedRun {
                        name,
                        scene: covtune_rerun::SceneInfo::of(setup),
                        trace,
                        metrics,
                    },
                )
                .collect();
            covtune_rerun::write_compare_rrd(path, &compared, &format!("```text\n{table}```\n"))?;
            eprintln!(
                "wrote {} ({} runs under runs/)",
                path.display(),
                compared.len()
            );
        }
        Ok(())
    }
}

/// The runs' names as entity path parts: made fit ([`covtune_rerun::entity_name`]), and told
/// apart by `_2`, `_3`, ... where that makes two the same.
fn recording_names(names: &[String]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for name in names {
        let base = covtune_rerun::entity_name(name);
        let mut candidate = base.clone();
        let mut k = 2;
        while out.contains(&candidate) {
            candidate = format!("{base}_{k}");
            k += 1;
        }
        out.push(candidate);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recording_names_are_fit_for_entity_paths_and_unique() {
        let names = ["default", "default", "presets/a b.toml", "default_2"].map(String::from);
        assert_eq!(
            recording_names(&names),
            ["default", "default_2", "presets_a_b.toml", "default_2_2"]
        );
    }
}
