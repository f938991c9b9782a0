//! `covtune import`: a robot's parameter YAML as a preset.

use std::path::PathBuf;

use anyhow::Result;

use covtune_core::atomic::write_text;

/// Options of `covtune import`.
#[derive(clap::Args)]
pub struct Args {
    /// The parameter YAML file.
    #[arg(value_name = "FILE.yaml")]
    file: PathBuf,
    /// The preset TOML to write.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
}

impl Args {
    /// Writes the preset; lists the keys covtune does not know.
    pub fn run(&self) -> Result<()> {
        let (file, out) = (&self.file, &self.out);
        let text = std::fs::read_to_string(file)
            .map_err(|e| anyhow::anyhow!("{}: cannot read: {e}", file.display()))?;
        let imported = covtune_core::rosparams::import_ros(&text, &file.display().to_string())?;
        let mut preset_text = format!(
            "# Imported from {} by covtune import {}.\n",
            file.display(),
            env!("CARGO_PKG_VERSION")
        );
        if !imported.unknown.is_empty() {
            preset_text.push_str("# Keys covtune does not know (not imported):\n");
            for key in &imported.unknown {
                preset_text.push_str(&format!("#   {key}\n"));
            }
        }
        preset_text.push_str(&imported.preset.to_toml());
        write_text(out, &preset_text)?;
        let changed = imported.preset.differences_from_defaults();
        println!(
            "wrote {}: {} setting(s) differ from covtune's defaults",
            out.display(),
            changed.len()
        );
        if !imported.unknown.is_empty() {
            eprintln!(
                "{} key(s) not known to covtune, not imported:",
                imported.unknown.len()
            );
            for key in &imported.unknown {
                eprintln!("  {key}");
            }
        }
        Ok(())
    }
}
