//! `covtune tune`: the best values of some keys on a weighted cost over scenarios.

use std::path::PathBuf;

use anyhow::{Context as _, Result};

use covtune_core::atomic::write_text;
use covtune_core::metrics::{MetricInfo, MetricKey};
use covtune_core::preset::Preset;
use covtune_core::tune;

/// Options of `covtune tune`.
#[derive(clap::Args)]
pub struct Args {
    /// The preset whose keys are tuned (its values are the start).
    #[arg(long, value_name = "FILE")]
    preset: PathBuf,
    /// Override a key in the preset and every scenario (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
    /// The keys to tune, comma-separated: SECTION.KEY,SECTION.KEY...
    #[arg(long, value_delimiter = ',', required = true, value_name = "KEYS")]
    params: Vec<String>,
    /// The scenarios the cost is taken over, comma-separated presets (the tuned keys are
    /// set in each) [default: the preset alone].
    #[arg(long, value_delimiter = ',', value_name = "FILES")]
    scenarios: Vec<PathBuf>,
    /// The cost file ([weights] metric = weight, [penalties]) [default: the seed study's
    /// cost, see docs/compare-sweep-tune.md].
    #[arg(long, value_name = "FILE")]
    cost: Option<PathBuf>,
    /// The preset to write.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Evaluations allowed (each runs every scenario).
    #[arg(long, default_value_t = 60)]
    evals: usize,
    /// Seed of the first simplex, or of the CMA-ES's samples (the same seed, the same search,
    /// on any number of threads).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The search: `nelder-mead` (one setting at a time, its scenarios in parallel) or `cmaes`
    /// (a CMA-ES: a population of settings at a time, every run of it in parallel).
    #[arg(long, value_enum, default_value_t = MethodArg::NelderMead)]
    method: MethodArg,
    #[command(flatten)]
    threads: super::ThreadsArg,
}

/// `--method`'s values.
#[derive(Clone, Copy, clap::ValueEnum)]
enum MethodArg {
    /// argmin's Nelder-Mead.
    NelderMead,
    /// A (mu/mu_w, lambda)-CMA-ES.
    Cmaes,
}

impl MethodArg {
    /// The core's method.
    fn method(self) -> tune::Method {
        match self {
            MethodArg::NelderMead => tune::Method::NelderMead,
            MethodArg::Cmaes => tune::Method::Cmaes,
        }
    }

    /// Its name in the first line.
    fn name(self) -> &'static str {
        match self {
            MethodArg::NelderMead => "Nelder-Mead",
            MethodArg::Cmaes => "CMA-ES",
        }
    }
}

/// The metrics the tuned preset's comments report for each scenario: the cost's, then floor
/// coverage, reversing, completion and divergence.
fn reported(spec: &tune::CostSpec) -> Vec<&'static MetricInfo> {
    let mut keys: Vec<&'static MetricInfo> = spec.weights.iter().map(|(m, _)| *m).collect();
    for key in [
        MetricKey::floor_coverage_pct,
        MetricKey::reversing_events,
        MetricKey::lane_speed_over_set_pct,
        MetricKey::completion_time_s,
        MetricKey::diverged,
    ] {
        if !keys.iter().any(|k| k.id == key) {
            keys.push(key.info());
        }
    }
    keys
}

impl Args {
    /// Searches the keys' values, writes the tuned preset with the before/after metrics.
    pub fn run(&self) -> Result<()> {
        let args = self;
        let threads = args.threads.start()?;
        let base = Preset::load_with(&args.preset, &args.overrides)?;
        let keys = args
            .params
            .iter()
            .map(|k| tune::TunedKey::parse(k))
            .collect::<Result<Vec<_>, _>>()?;
        let scenarios = args
            .scenarios
            .iter()
            .map(|path| {
                let preset = Preset::load_with(path, &args.overrides)?;
                Ok(tune::Scenario {
                    name: preset.name(),
                    preset,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let spec = match &args.cost {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("{}: cannot read", path.display()))?;
                tune::CostSpec::parse(&text, &path.display().to_string())?
            }
            None => tune::CostSpec::default(),
        };
        let names: Vec<String> = keys.iter().map(|k| k.param.name()).collect();
        eprintln!(
            "tuning {} of {} over {} scenario(s) by {}, at most {} evaluations, seed {}, on {threads}",
            names.join(", "),
            base.name(),
            scenarios.len().max(1),
            args.method.name(),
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
        let tuned = tune::tune_with(
            args.method.method(),
            &base,
            &keys,
            &scenarios,
            &spec,
            args.evals,
            args.seed,
            &progress,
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
        write_text(&args.out, &text).with_context(|| format!("writing {}", args.out.display()))?;
        println!(
            "cost {:.4} -> {:.4} in {} evaluations; wrote {}",
            tuned.cost_before,
            tuned.cost_after,
            tuned.evals,
            args.out.display()
        );
        Ok(())
    }
}
