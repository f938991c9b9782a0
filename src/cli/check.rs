//! `covtune check`: a preset's run against its expectation file.

use std::path::{Path, PathBuf};

use anyhow::Result;

use covtune_core::atomic::write_text;
use covtune_core::check::{self, Expectations};

use super::Input;

/// Options of `covtune check`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: Input,
    /// Expectation file [default: NAME.expect.toml beside the preset NAME.toml].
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
        let preset = &self.input.preset.preset;
        let file = self
            .expect
            .as_deref()
            .map_or_else(|| check::beside(preset), Path::to_path_buf);
        let previous = if file.exists() {
            Some(Expectations::load(&file)?)
        } else if self.update {
            None
        } else {
            anyhow::bail!(
                "no expectation file {} (write one, or create it from this run with `covtune check --preset {} --update`)",
                file.display(),
                preset.display()
            );
        };
        let start = std::time::Instant::now();
        let setup = self.input.setup()?;
        let trace = setup.run(&mut |_| {});
        let metrics = setup.metrics(&trace);
        let elapsed = start.elapsed().as_secs_f64();
        if self.update {
            let updated = Expectations::updated(previous.as_ref(), &metrics);
            write_text(&file, &updated.to_toml(&preset.display().to_string()))?;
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
            write_text(
                path,
                &check::junit(&setup.preset.name(), &outcomes, elapsed),
            )?;
        }
        Ok(outcomes.iter().all(|o| o.pass))
    }
}
