//! `covtune gui`, `covtune view` and a bare `covtune`: the desktop app and the embedded
//! viewer, where the build has them (feature `viewer`).

use anyhow::Result;

use covtune::app::options::{GuiOptions, ViewOptions};

/// `covtune gui`: the tuning app.
#[cfg(feature = "viewer")]
pub fn run(options: GuiOptions) -> Result<()> {
    covtune::app::run(options)
}

/// `covtune gui` in a build without the app.
#[cfg(not(feature = "viewer"))]
pub fn run(_options: GuiOptions) -> Result<()> {
    anyhow::bail!(
        "this covtune was built without the `viewer` feature: no desktop app (headless commands only)"
    )
}

/// `covtune view`: every file checked (a recording with covtune's settings) before a window
/// opens, notes for other versions on standard error.
pub fn view(options: &ViewOptions) -> Result<()> {
    let replays = covtune::replay::load_replays(&options.files)?;
    for r in &replays {
        if let Some(note) = &r.note {
            eprintln!("note: {}: {note}", r.title());
        }
    }
    open_view(options, replays)
}

#[cfg(feature = "viewer")]
fn open_view(options: &ViewOptions, replays: Vec<covtune::replay::Replay>) -> Result<()> {
    covtune::app::view::run(options, replays)
}

#[cfg(not(feature = "viewer"))]
fn open_view(_options: &ViewOptions, _replays: Vec<covtune::replay::Replay>) -> Result<()> {
    anyhow::bail!(
        "this covtune was built without the `viewer` feature: no embedded viewer (the recordings are valid)"
    )
}

/// Without a subcommand: the app on the default preset, or help in a headless build.
pub fn default_command() -> Result<()> {
    if cfg!(feature = "viewer") {
        run(GuiOptions::bare())
    } else {
        use clap::CommandFactory as _;
        super::Cli::command().print_help().map_err(Into::into)
    }
}
