//! `covtune compare`, `covtune sweep` and `covtune merge`: many runs at once, over the core's
//! `compare` and `sweep` modules.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};

use covtune_core::atomic::write_text;
use covtune_core::compare;
use covtune_core::preset::Preset;
use covtune_core::setup::Setup;
use covtune_core::sweep::{self, Axis, Grid, Shard};
use covtune_core::tune;

/// `covtune compare`: every preset run (with `overrides` applied to each), the table printed.
pub fn compare(
    presets: &[PathBuf],
    overrides: &[String],
    rrd: Option<&Path>,
    markdown: Option<&Path>,
) -> Result<()> {
    let mut names = Vec::new();
    let mut setups = Vec::new();
    for path in presets {
        let mut preset = Preset::load(path)?;
        for text in overrides {
            preset.set_from_str(text)?;
        }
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
                controller: setup.scenario.controller.name().to_owned(),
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

/// The options of `covtune sweep` beyond the preset.
pub struct SweepArgs<'a> {
    /// `--vary` texts.
    pub vary: &'a [String],
    /// `--out`.
    pub out: &'a Path,
    /// `--objective METRIC[:max]`.
    pub objective: Option<&'a str>,
    /// `--plot FILE.png`.
    pub plot: Option<&'a Path>,
    /// `--shard K/N|auto`.
    pub shard: Option<&'a str>,
}

/// A progress bar on stderr with the count, the elapsed time and the time left.
pub(crate) fn progress(total: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(total),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {what} ({{percent}} %), {{elapsed}} elapsed, ETA {{eta}}"
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// `covtune sweep`.
pub fn sweep(
    preset_path: &Path,
    path_file: Option<&Path>,
    overrides: &[String],
    args: &SweepArgs,
) -> Result<()> {
    let mut base = Preset::load(preset_path)?;
    for text in overrides {
        base.set_from_str(text)?;
    }
    let axes = args
        .vary
        .iter()
        .map(|text| Axis::parse(text))
        .collect::<Result<Vec<_>, _>>()?;
    let grid = Grid::new(axes)?;
    let shard = match args.shard {
        None => Shard::ALL,
        Some("auto") => Shard::from_env(|name| std::env::var(name).ok())?,
        Some(text) => Shard::parse(text)?,
    };
    let objective = args.objective.map(|text| match text.strip_suffix(":max") {
        Some(key) => (key, true),
        None => (text, false),
    });
    // An unknown objective is an error before the runs, not after.
    if let Some((key, maximise)) = objective {
        sweep::best(&[], key, maximise)?;
    }
    let points = shard.points(grid.len()).count();
    eprintln!(
        "sweep of {} ({} points{}) on {} threads",
        base.name(),
        grid.len(),
        if shard == Shard::ALL {
            String::new()
        } else {
            format!("; shard {}/{}: {points} of them", shard.index, shard.count)
        },
        rayon::current_num_threads()
    );
    let bar = progress(points as u64, "points");
    let results = sweep::run(&base, path_file, &grid, shard, &|done, _| {
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    write_text(args.out, &sweep::csv(&grid, &results))
        .with_context(|| format!("writing {}", args.out.display()))?;
    println!("wrote {} rows to {}", results.len(), args.out.display());
    if let Some((key, maximise)) = objective {
        match sweep::best(&results, key, maximise)? {
            Some(index) => {
                let result = results
                    .iter()
                    .find(|r| r.index == index)
                    .context("the best point is among the results")?;
                let info = covtune_core::metrics::METRICS
                    .iter()
                    .find(|m| m.key == key)
                    .context("the objective is a metric")?;
                println!(
                    "best by {key} ({}): point {index}: {} -> {} {}",
                    if maximise { "largest" } else { "smallest" },
                    grid.describe(index),
                    info.of(&result.metrics).text(),
                    info.unit
                );
            }
            None => println!("best by {key}: no point (every run diverged or gave no value)"),
        }
        if let Some(path) = args.plot {
            crate::plot::sweep_png(path, &grid, &results, key)?;
            println!("wrote the plot to {}", path.display());
        }
    }
    Ok(())
}

/// `covtune merge`.
pub fn merge(files: &[PathBuf], out: &Path) -> Result<()> {
    let texts = files
        .iter()
        .map(|f| {
            std::fs::read_to_string(f)
                .map(|text| (f.display().to_string(), text))
                .with_context(|| format!("reading {}", f.display()))
        })
        .collect::<Result<Vec<_>>>()?;
    let merged = sweep::merge(&texts)?;
    write_text(out, &merged).with_context(|| format!("writing {}", out.display()))?;
    println!(
        "merged {} files: {} rows to {}",
        files.len(),
        merged.lines().count().saturating_sub(1),
        out.display()
    );
    Ok(())
}

/// `covtune bench --sweep N`: `n` runs of the preset (a grid of `n` equal points) on every
/// core; their throughput.
pub fn bench(
    preset_path: &Path,
    path_file: Option<&Path>,
    overrides: &[String],
    n: usize,
) -> Result<()> {
    let base = load_with(preset_path, overrides)?;
    let kp = base.settings.pid.long.kp;
    let grid = Grid::new(vec![Axis::parse(&format!(
        "controller.Kp_long={kp}:{kp}:{}",
        n.max(1)
    ))?])?;
    let start = std::time::Instant::now();
    let results = sweep::run(&base, path_file, &grid, Shard::ALL, &|_, _| {})?;
    let elapsed = start.elapsed().as_secs_f64();
    println!(
        "sweep of {} runs of {} on {} threads: {elapsed:.2} s wall time, {:.1} runs per second",
        results.len(),
        base.name(),
        rayon::current_num_threads(),
        results.len() as f64 / elapsed
    );
    Ok(())
}

/// The options of `covtune tune`.
pub struct TuneArgs<'a> {
    /// `--preset`.
    pub preset: &'a Path,
    /// `--set`.
    pub overrides: &'a [String],
    /// `--params`.
    pub params: &'a [String],
    /// `--scenarios`.
    pub scenarios: &'a [PathBuf],
    /// `--cost`.
    pub cost: Option<&'a Path>,
    /// `--out`.
    pub out: &'a Path,
    /// `--evals`.
    pub evals: usize,
    /// `--seed`.
    pub seed: u64,
}

/// A preset with the overrides applied.
fn load_with(path: &Path, overrides: &[String]) -> Result<Preset> {
    let mut preset = Preset::load(path)?;
    for text in overrides {
        preset.set_from_str(text)?;
    }
    Ok(preset)
}

/// The metrics the tuned preset's comments report for each scenario: the cost's, then floor
/// coverage, reversing, completion and divergence.
fn reported(spec: &tune::CostSpec) -> Vec<&'static covtune_core::metrics::MetricInfo> {
    let mut keys: Vec<&'static covtune_core::metrics::MetricInfo> =
        spec.weights.iter().map(|(m, _)| *m).collect();
    for key in [
        "floor_coverage_pct",
        "reversing_events",
        "lane_speed_over_set_pct",
        "completion_time_s",
        "diverged",
    ] {
        if let Some(m) = covtune_core::metrics::METRICS.iter().find(|m| m.key == key)
            && !keys.iter().any(|k| k.key == key)
        {
            keys.push(m);
        }
    }
    keys
}

/// `covtune tune`.
pub fn tune(args: &TuneArgs) -> Result<()> {
    let base = load_with(args.preset, args.overrides)?;
    let keys = args
        .params
        .iter()
        .map(|k| tune::TunedKey::parse(k))
        .collect::<Result<Vec<_>, _>>()?;
    let scenarios = args
        .scenarios
        .iter()
        .map(|path| {
            let preset = load_with(path, args.overrides)?;
            Ok(tune::Scenario {
                name: preset.name(),
                preset,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let spec = match args.cost {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("{}: cannot read", path.display()))?;
            tune::CostSpec::parse(&text, &path.display().to_string())?
        }
        None => tune::CostSpec::default(),
    };
    let names: Vec<String> = keys.iter().map(|k| k.param.name()).collect();
    eprintln!(
        "tuning {} of {} over {} scenario(s), at most {} evaluations, seed {}",
        names.join(", "),
        base.name(),
        scenarios.len().max(1),
        args.evals,
        args.seed
    );
    let progress = |p: &tune::Progress| {
        let best: Vec<String> = names
            .iter()
            .zip(&p.best)
            .map(|(n, v)| format!("{n}={v:.4}"))
            .collect();
        eprintln!(
            "eval {}/{}: cost {:.4}, best {:.4} ({})",
            p.evals,
            p.budget,
            p.cost,
            p.best_cost,
            best.join(", ")
        );
    };
    let tuned = tune::tune(
        &base, &keys, &scenarios, &spec, args.evals, args.seed, &progress,
    )?;
    let command: Vec<String> = std::iter::once("covtune".to_owned())
        .chain(std::env::args().skip(1))
        .collect();
    let mut text = format!(
        "# Tuned by covtune {}: {}\n# Cost {:.6} -> {:.6} (mean over {} scenario(s)) in {} evaluations.\n",
        env!("CARGO_PKG_VERSION"),
        command.join(" "),
        tuned.cost_before,
        tuned.cost_after,
        tuned.before.len(),
        tuned.evals
    );
    for (param, before, after) in &tuned.keys {
        let line = format!("# {}: {before} -> {after} {}", param.name(), param.unit);
        text.push_str(line.trim_end());
        text.push('\n');
    }
    let scenario_names: Vec<String> = if scenarios.is_empty() {
        vec![base.name()]
    } else {
        scenarios.iter().map(|s| s.name.clone()).collect()
    };
    for ((name, before), after) in scenario_names.iter().zip(&tuned.before).zip(&tuned.after) {
        text.push_str(&format!("# scenario {name}: before -> after\n"));
        for m in reported(&spec) {
            let line = format!(
                "#   {}: {} -> {} {}",
                m.key,
                m.of(before).text(),
                m.of(after).text(),
                m.unit
            );
            text.push_str(line.trim_end());
            text.push('\n');
        }
    }
    text.push_str(&tuned.preset.to_toml());
    write_text(args.out, &text).with_context(|| format!("writing {}", args.out.display()))?;
    println!(
        "cost {:.4} -> {:.4} in {} evaluations; wrote {}",
        tuned.cost_before,
        tuned.cost_after,
        tuned.evals,
        args.out.display()
    );
    Ok(())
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
