//! `covtune export`: a preset as the parameter file of a real robot's nodes.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::Result;
use clap::ValueEnum;

use covtune_core::atomic::write_text;

use super::Input;

/// Options of `covtune export`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: Input,
    /// Output format: `ros`, the parameter YAML of tracking_pid's `controller` and
    /// `interpolator` nodes with upstream's names, for `rosparam load`.
    #[arg(long, value_enum)]
    format: ExportFormat,
    /// Write to this file instead of standard output.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
enum ExportFormat {
    /// tracking_pid's parameter YAML.
    Ros,
}

impl Args {
    /// Writes the parameter file.
    pub fn run(&self) -> Result<()> {
        let preset = self.input.preset.load()?;
        let text = match self.format {
            ExportFormat::Ros => covtune_core::rosparams::export_ros(&preset),
        };
        match &self.out {
            Some(path) => write_text(path, &text)?,
            None => std::io::stdout().write_all(text.as_bytes())?,
        }
        Ok(())
    }
}
