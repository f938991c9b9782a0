//! The command line: one module per command, each with its clap `Args` and a `run`, over the
//! simulation core. Where a command starts from a preset, it names it with [`PresetArgs`] (the
//! file and its `--set` overrides), or with [`Input`] (that, and a path file to run instead of
//! planning).

use std::num::NonZeroUsize;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context as _, Result};
use clap::{Parser, Subcommand};

use covtune::app::options::{GuiOptions, ViewOptions};
use covtune_core::preset::Preset;
use covtune_core::setup::Setup;
use covtune_core::threads::Threads;

mod bag;
mod bench;
mod check;
mod compare;
mod export;
mod fit_plant;
mod gui;
mod import;
mod keys;
mod merge;
mod plan;
mod preset;
mod robot_log;
mod run;
mod study;
mod sweep;
mod tune;

/// Tune the tracking PID of a coverage robot on a simulated coverage run.
#[derive(Parser)]
#[command(name = "covtune", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Open the desktop tuning app (the default without a subcommand).
    Gui(GuiOptions),
    /// Open recordings (.rrd) in the embedded viewer, with each run's settings (read-only),
    /// metrics and what differs between them; "tune from here" opens the app on a run's
    /// settings.
    View(ViewOptions),
    /// Run a coverage simulation headless: print the metrics, write recording, JSON and CSV.
    Run(run::Args),
    /// Print the path's poses and the interpolator's section schedule.
    Plan(plan::Args),
    /// Run a preset headless and check its metrics against an expectation file: print a
    /// pass/fail table with the margins; exit 1 if any expectation fails.
    Check(check::Args),
    /// Run several presets and show their metrics side by side: the difference of each from
    /// the first, marked better or worse by the metric's direction.
    Compare(compare::Args),
    /// Run a grid of settings on every core: one CSV row per point with every metric.
    Sweep(sweep::Args),
    /// Write a preset's settings as the parameter file of a real robot's nodes.
    Export(export::Args),
    /// Turn a robot's parameter YAML (a `rosparam dump`, or a file `covtune export` wrote) into a
    /// preset; every key covtune does not know is listed.
    Import(import::Args),
    /// Search the best values of some keys (Nelder-Mead within their ranges) on a weighted cost
    /// over several scenarios; write the preset with them, and the before/after metrics of every
    /// scenario as comments.
    Tune(tune::Args),
    /// Join the CSVs of a sharded sweep into the CSV of the whole sweep.
    Merge(merge::Args),
    /// List every preset key: section, type and range, default, unit, live or restart.
    Keys,
    /// Write the settings a recording ran with as a preset file (at its end, or at a time).
    Preset(preset::Args),
    /// What a robot's log (ROS 1 bag, ROS 2 bag, MCAP) holds: `covtune bag info FILE` lists
    /// its topics, types, message counts, rates and duration.
    Bag(bag::Args),
    /// Fit a plant (realistic or diff_drive) to a robot's log (a bag or a CSV) of commanded
    /// and measured velocities, check it on a held-out part of the log, and write a
    /// `[robot]` section.
    FitPlant(fit_plant::Args),
    /// The seed study: run the seed presets over set speeds, plant lags and latencies and the
    /// settings behind reversing; write the report and its plots.
    Study(study::Args),
    /// Time full runs without recording (wall-clock speed of the core) and their metrics.
    Bench(bench::Args),
}

impl Cli {
    /// Runs the command; an error is printed on standard error and exits 1.
    pub fn run(self) -> ExitCode {
        let result = match self.command {
            None => gui::default_command(),
            Some(Command::Gui(options)) => gui::run(options),
            Some(Command::View(options)) => gui::view(&options),
            Some(Command::Run(args)) => args.run(),
            Some(Command::Plan(args)) => args.run(),
            Some(Command::Check(args)) => match args.run() {
                Ok(true) => Ok(()),
                Ok(false) => return ExitCode::FAILURE,
                Err(e) => Err(e),
            },
            Some(Command::Compare(args)) => args.run(),
            Some(Command::Sweep(args)) => args.run(),
            Some(Command::Export(args)) => args.run(),
            Some(Command::Import(args)) => args.run(),
            Some(Command::Tune(args)) => args.run(),
            Some(Command::Merge(args)) => args.run(),
            Some(Command::Keys) => keys::run(),
            Some(Command::Preset(args)) => args.run(),
            Some(Command::Bag(args)) => args.run(),
            Some(Command::FitPlant(args)) => args.run(),
            Some(Command::Study(args)) => args.run(),
            Some(Command::Bench(args)) => args.run(),
        };
        match result {
            Ok(()) => ExitCode::SUCCESS,
            Err(err) => {
                eprintln!("error: {err:#}");
                ExitCode::FAILURE
            }
        }
    }
}

/// The preset a command starts from, and the overrides applied to it.
#[derive(clap::Args)]
pub struct PresetArgs {
    /// Preset TOML file.
    #[arg(long, value_name = "FILE")]
    pub preset: PathBuf,
    /// Override a preset key, e.g. `--set controller.Kp_long=2` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
}

impl PresetArgs {
    /// The preset with the overrides applied.
    pub fn load(&self) -> Result<Preset> {
        Ok(Preset::load_with(&self.preset, &self.overrides)?)
    }
}

/// A run's input: the preset (with its overrides) and, instead of the planner, a path file.
#[derive(clap::Args)]
pub struct Input {
    #[command(flatten)]
    pub preset: PresetArgs,
    /// Run this path (CSV `x,y,yaw` or nav_msgs/Path YAML) instead of planning one.
    #[arg(long, value_name = "FILE")]
    pub path: Option<PathBuf>,
}

impl Input {
    /// The run put together: the preset loaded, its map, the plan or the path file.
    pub fn setup(&self) -> Result<Setup> {
        Ok(Setup::build(self.preset.load()?, self.path.as_deref())?)
    }
}

/// `--threads N` of the many-run commands: how many threads their runs share.
#[derive(clap::Args)]
pub struct ThreadsArg {
    /// Threads to run on [default: SLURM_CPUS_PER_TASK when set, else the CPUs this process
    /// may use (its affinity mask, capped by its cgroup's CPU quota)].
    #[arg(long, value_name = "N", value_parser = parse_threads)]
    pub threads: Option<NonZeroUsize>,
}

/// `--threads`' value: a positive integer.
fn parse_threads(text: &str) -> Result<NonZeroUsize, String> {
    text.parse()
        .map_err(|_| "expected a positive integer (the number of threads)".to_owned())
}

impl ThreadsArg {
    /// Sizes rayon's global pool (once, before any run) and says how, for the command's
    /// first line.
    pub fn start(&self) -> Result<Threads> {
        let threads = Threads::of_process(self.threads)?;
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads.count.get())
            .thread_name(|i| format!("covtune-run-{i}"))
            .build_global()
            .context("starting the thread pool")?;
        Ok(threads)
    }
}

/// A progress bar on stderr with the count, the elapsed time and the time left.
pub fn progress(total: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(total),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {what} ({{percent}} %), {{elapsed}} elapsed, ETA {{eta}}"
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}
