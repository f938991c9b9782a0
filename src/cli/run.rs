//! `covtune run`: one coverage run headless; the metrics table, and the recording, JSON and CSV
//! where asked.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::Result;

use covtune_core::atomic::{AtomicError, write_atomic, write_text};
use covtune_rerun::{SceneInfo, write_rrd};

use super::Input;

/// Options of `covtune run`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    input: Input,
    /// Write a Rerun recording (.rrd) of the run.
    #[arg(long, value_name = "FILE")]
    rrd: Option<PathBuf>,
    /// How much history the recording's plots show, the time cursor at their right edge:
    /// `30s`, `2min` or `run` (from the start).
    #[arg(long, value_name = "WINDOW", default_value = "2min", requires = "rrd")]
    plot_window: covtune_rerun::PlotWindow,
    /// Write the metrics as JSON.
    #[arg(long, value_name = "FILE")]
    metrics: Option<PathBuf>,
    /// Write one CSV row per controller tick.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
}

impl Args {
    /// Runs the preset with a progress bar, then prints and writes what was asked.
    pub fn run(&self) -> Result<()> {
        let setup = self.input.setup()?;
        let total = setup.planned_duration_s();
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(total.ceil() as u64),
            indicatif::ProgressDrawTarget::stderr(),
        );
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} s simulated ({percent} %) {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        let trace = setup.run(&mut |t| bar.set_position(t as u64));
        bar.finish_and_clear();
        if trace.ignored_commands > 0 {
            eprintln!(
                "note: {} controller cycles gave a command with a NaN or an infinity in it; as \
                 Nav2's controller server does, they were not sent to the base, which kept its \
                 last command",
                trace.ignored_commands
            );
        }
        let metrics = setup.metrics(&trace);
        print!("{}", metrics.table());
        if let Some(path) = &self.metrics {
            let json = serde_json::to_string_pretty(&metrics)?;
            write_text(path, &(json + "\n"))?;
        }
        if let Some(path) = &self.csv {
            write_atomic(path, |tmp| {
                let write = || -> std::io::Result<()> {
                    let mut out = std::io::BufWriter::new(std::fs::File::create(tmp)?);
                    trace.write_csv(&mut out)?;
                    out.flush()
                };
                write().map_err(|source| AtomicError::Write {
                    path: path.to_owned(),
                    source,
                })
            })?;
        }
        if let Some(path) = &self.rrd {
            let scene = SceneInfo::of(&setup).with_window(self.plot_window);
            write_rrd(path, &scene, &trace, &metrics)?;
        }
        Ok(())
    }
}
