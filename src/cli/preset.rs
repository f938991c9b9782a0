//! `covtune preset --from`: the settings a recording ran with, as a preset file.

use std::path::PathBuf;

use anyhow::Result;

use covtune_core::atomic::write_text;

/// Options of `covtune preset`.
#[derive(clap::Args)]
pub struct Args {
    /// The recording (.rrd) written by covtune (`run --rrd`, `gui --rrd`, `compare --rrd`).
    #[arg(long, value_name = "FILE.rrd")]
    from: PathBuf,
    /// The simulated time [s] whose settings to take (live changes up to it included)
    /// [default: the end of the run].
    #[arg(long, value_name = "SECONDS")]
    at: Option<f64>,
    /// The run to take, in a recording of several (`compare --rrd`).
    #[arg(long, value_name = "NAME")]
    run: Option<String>,
    /// The preset to write.
    #[arg(long, value_name = "FILE.toml")]
    out: PathBuf,
}

impl Args {
    /// The settings of the recording (see [`covtune::replay`]) written to `--out`.
    pub fn run(&self) -> Result<()> {
        let recalled = covtune::replay::settings_from(&self.from, self.at, self.run.as_deref())?;
        let header = format!(
            "# The settings of {}, by covtune {}.\n",
            recalled.origin,
            covtune_rerun::VERSION
        );
        write_text(&self.out, &format!("{header}{}", recalled.preset.to_toml()))?;
        eprintln!("wrote {}", self.out.display());
        Ok(())
    }
}
