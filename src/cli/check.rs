//! `covtune check`: a preset's run (or a metrics JSON: a real run's from `covtune score`)
//! against its expectation file.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};

use covtune_core::atomic::write_text;
use covtune_core::check::{self, Expectations};
use covtune_core::metrics::Metrics;

use super::{Input, PresetArgs};

/// Options of `covtune check`.
#[derive(clap::Args)]
pub struct Args {
    /// Preset TOML file to run.
    #[arg(long, value_name = "FILE", required_unless_present = "metrics")]
    preset: Option<PathBuf>,
    /// Override a preset key, e.g. `--set controller.Kp_long=2` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", requires = "preset")]
    overrides: Vec<String>,
    /// Run this path (CSV `x,y,yaw` or nav_msgs/Path YAML) instead of planning one.
    #[arg(long, value_name = "FILE", requires = "preset")]
    path: Option<PathBuf>,
    /// Check this metrics JSON (`covtune score --metrics`, `covtune run --metrics`) instead
    /// of running a preset.
    #[arg(long, value_name = "FILE.json", conflicts_with = "preset")]
    metrics: Option<PathBuf>,
    /// Expectation file [default: NAME.expect.toml beside the preset NAME.toml, or beside
    /// the metrics NAME.json].
    #[arg(long, value_name = "FILE")]
    expect: Option<PathBuf>,
    /// Also write the outcome as a JUnit XML report (for CI systems).
    #[arg(long, value_name = "FILE")]
    junit: Option<PathBuf>,
    /// Write the current values as the new baselines (bounds are kept; a missing file is
    /// created with a baseline for every metric with a direction) instead of checking.
    #[arg(long)]
    update: bool,
}

impl Args {
    /// Whether every expectation held (false: exit 1).
    pub fn run(&self) -> Result<bool> {
        let source = match (&self.metrics, &self.preset) {
            (Some(json), _) => json.clone(),
            (None, Some(preset)) => preset.clone(),
            (None, None) => anyhow::bail!("give --preset or --metrics"),
        };
        let file = self
            .expect
            .as_deref()
            .map_or_else(|| check::beside(&source), Path::to_path_buf);
        let previous = if file.exists() {
            Some(Expectations::load(&file)?)
        } else if self.update {
            None
        } else {
            anyhow::bail!(
                "no expectation file {} (write one, or create it from this run with `covtune check --{} {} --update`)",
                file.display(),
                if self.metrics.is_some() {
                    "metrics"
                } else {
                    "preset"
                },
                source.display()
            );
        };
        let start = std::time::Instant::now();
        let (metrics, suite) = match &self.metrics {
            Some(json) => (read_metrics(json)?, source.display().to_string()),
            None => {
                let input = Input {
                    preset: PresetArgs {
                        preset: source.clone(),
                        overrides: self.overrides.clone(),
                    },
                    path: self.path.clone(),
                };
                let setup = input.setup()?;
                let trace = setup.run(&mut |_| {});
                (setup.metrics(&trace), setup.preset.name())
            }
        };
        let elapsed = start.elapsed().as_secs_f64();
        if self.update {
            let updated = Expectations::updated(previous.as_ref(), &metrics);
            write_text(&file, &updated.to_toml(&source.display().to_string()))?;
            println!(
                "wrote {} expectations to {} (baselines from this run)",
                updated.entries.len(),
                file.display()
            );
            return Ok(true);
        }
        let expectations = previous.unwrap_or_default();
        let outcomes = expectations.evaluate(&metrics);
        print!("{}", check::table(&outcomes));
        if metrics.diverged {
            println!(
                "the run diverged at {:.2} s: {}",
                metrics.diverged_at_s, metrics.diverged_reason
            );
        }
        if let Some(path) = &self.junit {
            write_text(path, &check::junit(&suite, &outcomes, elapsed))?;
        }
        Ok(outcomes.iter().all(|o| o.pass))
    }
}

/// A metrics JSON as `covtune run --metrics` and `covtune score --metrics` write it.
pub fn read_metrics(path: &Path) -> Result<Metrics> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: not a covtune metrics JSON (as `covtune run --metrics` or `covtune score --metrics` write it)",
            path.display()
        )
    })
}
