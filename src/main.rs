//! The covtune command line: a thin front end over the simulation core.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context as _, Result};
use clap::{Parser, Subcommand, ValueEnum};

use covtune::preset::Preset;
use covtune::sim::Setup;

/// Tune the tracking PID of a coverage robot on a simulated coverage run.
#[derive(Parser)]
#[command(name = "covtune", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Open the desktop tuning app (the default without a subcommand).
    Gui {
        /// Preset TOML file to open.
        #[arg(long, value_name = "FILE", default_value = "presets/default.toml")]
        preset: PathBuf,
        /// Stream to an external Rerun viewer (e.g. rerun+http://127.0.0.1:9876/proxy) instead
        /// of the embedded one.
        #[arg(long, value_name = "URL")]
        connect: Option<String>,
        /// Also record what is shown to this .rrd file.
        #[arg(long, value_name = "FILE")]
        rrd: Option<PathBuf>,
        /// Start playing at once.
        #[arg(long)]
        play: bool,
        /// Start at this speed [x real time].
        #[arg(long, value_name = "FACTOR")]
        speed: Option<f64>,
        /// Close the window once this much time is simulated [s] (smoke tests, benchmarks).
        #[arg(long, value_name = "SECONDS")]
        exit_after: Option<f64>,
        /// Print the frame rate when the window closes.
        #[arg(long)]
        report_fps: bool,
    },
    /// Run a coverage simulation headless: print the metrics, write recording, JSON and CSV.
    Run {
        #[command(flatten)]
        input: Input,
        /// Write a Rerun recording (.rrd) of the run.
        #[arg(long, value_name = "FILE")]
        rrd: Option<PathBuf>,
        /// Write the metrics as JSON.
        #[arg(long, value_name = "FILE")]
        metrics: Option<PathBuf>,
        /// Write one CSV row per controller tick.
        #[arg(long, value_name = "FILE")]
        csv: Option<PathBuf>,
    },
    /// Print the path's poses and the interpolator's section schedule.
    Plan {
        #[command(flatten)]
        input: Input,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// List every preset key: section, type and range, default, unit, live or restart.
    Keys,
    /// Time full runs without recording (wall-clock speed of the core).
    Bench {
        #[command(flatten)]
        input: Input,
        /// Number of timed runs.
        #[arg(long, default_value_t = 5)]
        runs: usize,
    },
}

#[derive(clap::Args)]
struct Input {
    /// Preset TOML file.
    #[arg(long, value_name = "FILE")]
    preset: PathBuf,
    /// Run this path (CSV `x,y,yaw` or nav_msgs/Path YAML) instead of planning one.
    #[arg(long, value_name = "FILE")]
    path: Option<PathBuf>,
    /// Override a preset key, e.g. `--set controller.Kp_long=2` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
}

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    Text,
    Csv,
    Json,
}

impl Input {
    fn setup(&self) -> Result<Setup> {
        let mut preset = Preset::load(&self.preset)?;
        for text in &self.overrides {
            preset.set_from_str(text)?;
        }
        Ok(Setup::build(preset, self.path.as_deref())?)
    }
}

/// Write a file through a temporary sibling and a rename, so a failure leaves no half file.
fn write_atomic(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .with_context(|| format!("{}: not a file name", path.display()))?;
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = write(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path).with_context(|| format!("{}: cannot write", path.display()))
    });
    if result.is_err() {
        std::fs::remove_file(&tmp).ok();
    }
    result
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    write_atomic(path, |tmp| {
        std::fs::write(tmp, text).with_context(|| format!("{}: cannot write", path.display()))
    })
}

fn run(
    input: &Input,
    rrd: Option<&Path>,
    metrics_out: Option<&Path>,
    csv: Option<&Path>,
) -> Result<()> {
    let setup = input.setup()?;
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
    let metrics = setup.metrics(&trace);
    print!("{}", metrics.table());
    if let Some(path) = metrics_out {
        let json = serde_json::to_string_pretty(&metrics)?;
        write_text(path, &(json + "\n"))?;
    }
    if let Some(path) = csv {
        write_atomic(path, |tmp| {
            let file = std::fs::File::create(tmp)
                .with_context(|| format!("{}: cannot write", path.display()))?;
            let mut out = std::io::BufWriter::new(file);
            trace.write_csv(&mut out)?;
            out.flush()?;
            Ok(())
        })?;
    }
    if let Some(path) = rrd {
        let scene = covtune::record::SceneInfo {
            map: &setup.map,
            plan: &setup.path,
            robot_radius: setup.preset.f64("planner", "robot_radius"),
            tool_radius: setup.preset.f64("planner", "tool_radius"),
            l: setup.scenario.pid.l,
        };
        covtune::record::write_rrd(path, &scene, &trace, &metrics)?;
    }
    Ok(())
}

fn yaw_text(yaw: f64) -> String {
    format!("{yaw:.9}")
}

fn plan(input: &Input, format: Format) -> Result<()> {
    let setup = input.setup()?;
    let sections = covtune::interp::schedule(&setup.path, &setup.scenario.interp);
    let duration = |s: &covtune::interp::Section| {
        format!(
            "{}.{:09}",
            s.duration_ns / 1_000_000_000,
            s.duration_ns % 1_000_000_000
        )
    };
    let mut out = String::new();
    match format {
        Format::Text => {
            out.push_str(&format!("poses: {}\n", setup.path.len()));
            out.push_str(&format!(
                "{:>6} {:>12} {:>12} {:>12}\n",
                "index", "x [m]", "y [m]", "yaw [rad]"
            ));
            for (i, p) in setup.path.iter().enumerate() {
                out.push_str(&format!(
                    "{i:>6} {:>12.6} {:>12.6} {:>12}\n",
                    p.x,
                    p.y,
                    yaw_text(p.yaw)
                ));
            }
            out.push_str(&format!("\nsections: {}\n", sections.len()));
            out.push_str(&format!(
                "{:>6} {:>11} {:>11} {:>12} {:>11} {:>11} {:>12} {:>12} {:>13} {:>16}\n",
                "index",
                "from x",
                "from y",
                "from yaw",
                "to x",
                "to y",
                "to yaw",
                "length [m]",
                "dyaw [rad]",
                "duration [s]"
            ));
            for s in &sections {
                out.push_str(&format!(
                    "{:>6} {:>11.6} {:>11.6} {:>12} {:>11.6} {:>11.6} {:>12} {:>12.6} {:>13} {:>16}\n",
                    s.index, s.from.x, s.from.y, yaw_text(s.from.yaw), s.to.x, s.to.y,
                    yaw_text(s.to.yaw), s.length, yaw_text(s.yaw_change), duration(s)
                ));
            }
            let total: i64 = sections.iter().map(|s| s.duration_ns).sum();
            out.push_str(&format!(
                "total section time: {}.{:09} s; zero-duration sections: {}\n",
                total / 1_000_000_000,
                total % 1_000_000_000,
                sections.iter().filter(|s| s.duration_ns == 0).count()
            ));
        }
        Format::Csv => {
            out.push_str("index,from_x,from_y,from_yaw,to_x,to_y,to_yaw,length_m,yaw_change_rad,duration_s\n");
            for s in &sections {
                out.push_str(&format!(
                    "{},{},{},{},{},{},{},{},{},{}\n",
                    s.index,
                    s.from.x,
                    s.from.y,
                    s.from.yaw,
                    s.to.x,
                    s.to.y,
                    s.to.yaw,
                    s.length,
                    s.yaw_change,
                    duration(s)
                ));
            }
        }
        Format::Json => {
            let poses: Vec<_> = setup
                .path
                .iter()
                .map(|p| serde_json::json!({"x": p.x, "y": p.y, "yaw": p.yaw}))
                .collect();
            let sections: Vec<_> = sections
                .iter()
                .map(|s| {
                    serde_json::json!({
                        "index": s.index,
                        "from": {"x": s.from.x, "y": s.from.y, "yaw": s.from.yaw},
                        "to": {"x": s.to.x, "y": s.to.y, "yaw": s.to.yaw},
                        "length_m": s.length,
                        "yaw_change_rad": s.yaw_change,
                        "duration_s": duration(s),
                    })
                })
                .collect();
            let doc = serde_json::json!({"poses": poses, "sections": sections});
            out.push_str(&serde_json::to_string_pretty(&doc)?);
            out.push('\n');
        }
    }
    std::io::stdout().write_all(out.as_bytes())?;
    Ok(())
}

fn bench(input: &Input, runs: usize) -> Result<()> {
    let mut setup_times = Vec::new();
    let mut run_times = Vec::new();
    let mut simulated = 0.0;
    let mut name = String::new();
    for _ in 0..runs.max(1) {
        let start = std::time::Instant::now();
        let setup = input.setup()?;
        setup_times.push(start.elapsed().as_secs_f64());
        let start = std::time::Instant::now();
        let trace = setup.run(&mut |_| {});
        run_times.push(start.elapsed().as_secs_f64());
        simulated = trace.end_s;
        name = setup.preset.name();
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (setup_median, run_median) = (median(&mut setup_times), median(&mut run_times));
    println!(
        "{name}: {} runs; map + plan: median {:.4} s; simulation of {:.1} s: min {:.4} s, median {:.4} s, max {:.4} s wall time ({:.0}x real time)",
        run_times.len(),
        setup_median,
        simulated,
        run_times[0],
        run_median,
        run_times[run_times.len() - 1],
        simulated / run_median
    );
    Ok(())
}

fn keys() -> Result<()> {
    use covtune::preset::{Apply, Kind, SCHEMA};
    let mut out = String::from(
        "| key | type / range | default | unit | applies | upstream | meaning |\n|---|---|---|---|---|---|---|\n",
    );
    for p in SCHEMA {
        let kind = match p.kind {
            Kind::Float { min, max, .. } => format!("number [{min}, {max}]"),
            Kind::Int { min, max } => format!("integer [{min}, {max}]"),
            Kind::Bool => "bool".to_owned(),
            Kind::Choice(options) => options.join(" \\| "),
            Kind::File => "path".to_owned(),
            Kind::Cutoff { max } => format!("-1 or (0, {max}]"),
        };
        let default = match p.default {
            covtune::preset::Default::Float(v) => v.to_string(),
            covtune::preset::Default::Int(v) => v.to_string(),
            covtune::preset::Default::Bool(v) => v.to_string(),
            covtune::preset::Default::Text(v) => format!("`{v}`"),
        };
        let apply = if p.apply == Apply::Live {
            "live"
        } else {
            "restart"
        };
        out.push_str(&format!(
            "| `{}.{}` | {kind} | {default} | {} | {apply} | {} | {} |\n",
            p.section,
            p.key,
            p.unit,
            if p.upstream { "yes" } else { "no" },
            p.doc
        ));
    }
    std::io::stdout().write_all(out.as_bytes())?;
    Ok(())
}

/// Arguments of `covtune gui`.
#[cfg_attr(not(feature = "viewer"), allow(dead_code))] // a headless build only reports
struct GuiArgs {
    preset: PathBuf,
    connect: Option<String>,
    rrd: Option<PathBuf>,
    play: bool,
    speed: Option<f64>,
    exit_after: Option<f64>,
    report_fps: bool,
}

/// A preset path as given, or, if it does not exist there, in covtune's own folder (so the
/// built-in default preset is found from any working directory).
#[cfg(feature = "viewer")]
fn resolve_preset(path: PathBuf) -> PathBuf {
    let own = Path::new(env!("CARGO_MANIFEST_DIR")).join(&path);
    if path.exists() || path.is_absolute() || !own.exists() {
        path
    } else {
        own
    }
}

#[cfg(feature = "viewer")]
fn gui(args: GuiArgs) -> Result<()> {
    covtune::app::run(covtune::app::GuiOptions {
        preset: resolve_preset(args.preset),
        connect: args.connect,
        rrd: args.rrd,
        play: args.play,
        speed: args.speed,
        exit_after: args.exit_after,
        report_fps: args.report_fps,
    })
}

#[cfg(not(feature = "viewer"))]
fn gui(_args: GuiArgs) -> Result<()> {
    anyhow::bail!(
        "this covtune was built without the `viewer` feature: no desktop app (headless commands only)"
    )
}

/// Without a subcommand: the app on the default preset, or help in a headless build.
fn default_command() -> Result<()> {
    if cfg!(feature = "viewer") {
        gui(GuiArgs {
            preset: PathBuf::from("presets/default.toml"),
            connect: None,
            rrd: None,
            play: true,
            speed: None,
            exit_after: None,
            report_fps: false,
        })
    } else {
        use clap::CommandFactory as _;
        Cli::command().print_help().map_err(Into::into)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        None => default_command(),
        Some(Command::Gui {
            preset,
            connect,
            rrd,
            play,
            speed,
            exit_after,
            report_fps,
        }) => gui(GuiArgs {
            preset: preset.clone(),
            connect: connect.clone(),
            rrd: rrd.clone(),
            play: *play,
            speed: *speed,
            exit_after: *exit_after,
            report_fps: *report_fps,
        }),
        Some(Command::Run {
            input,
            rrd,
            metrics,
            csv,
        }) => run(input, rrd.as_deref(), metrics.as_deref(), csv.as_deref()),
        Some(Command::Plan { input, format }) => plan(input, *format),
        Some(Command::Bench { input, runs }) => bench(input, *runs),
        Some(Command::Keys) => keys(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
