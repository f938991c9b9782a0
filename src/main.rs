//! The covtune command line: a thin front end over the simulation core, one module per command
//! under `cli/`.

use std::process::ExitCode;

use clap::Parser as _;

mod cli;
mod plot;

fn main() -> ExitCode {
    cli::Cli::parse().run()
}
