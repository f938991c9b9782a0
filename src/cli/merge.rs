//! `covtune merge`: the shards' CSVs of a sweep joined into the CSV of the whole sweep.

use std::path::PathBuf;

use anyhow::{Context as _, Result};

use covtune_core::atomic::write_text;
use covtune_core::sweep;

/// Options of `covtune merge`.
#[derive(clap::Args)]
pub struct Args {
    /// The shards' CSV files.
    #[arg(required = true, value_name = "FILE")]
    files: Vec<PathBuf>,
    /// The CSV to write.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
}

impl Args {
    /// Reads the shards, checks they make one sweep, writes it.
    pub fn run(&self) -> Result<()> {
        let (files, out) = (&self.files, &self.out);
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
}
