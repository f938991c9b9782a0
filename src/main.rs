//! The covtune command line: a thin front end over the simulation core.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand, ValueEnum};

use covtune::app::options::{GuiOptions, ViewOptions};
use covtune_core::atomic::{AtomicError, write_atomic, write_text};
use covtune_core::check::{self, Expectations};
use covtune_core::interp::{Section, schedule};
use covtune_core::preset::{Preset, SCHEMA};
use covtune_core::setup::Setup;
use covtune_rerun::{SceneInfo, write_rrd};

mod plot;
mod study;
mod sweep_cmd;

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
    Gui(GuiOptions),
    /// Open recordings (.rrd) in the embedded viewer, with each run's settings (read-only),
    /// metrics and what differs between them; "tune from here" opens the app on a run's
    /// settings.
    View(ViewOptions),
    /// Run a coverage simulation headless: print the metrics, write recording, JSON and CSV.
    Run {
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
    },
    /// Print the path's poses and the interpolator's section schedule.
    Plan {
        #[command(flatten)]
        input: Input,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Run a preset headless and check its metrics against an expectation file: print a
    /// pass/fail table with the margins; exit 1 if any expectation fails.
    Check {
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
    },
    /// Run several presets and show their metrics side by side: the difference of each from
    /// the first, marked better or worse by the metric's direction.
    Compare {
        /// Preset TOML files (the first is the reference).
        #[arg(required = true, num_args = 2.., value_name = "PRESET")]
        presets: Vec<PathBuf>,
        /// Override a key in every preset, e.g. `--set sim.max_time=600` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// Also write one Rerun recording (.rrd) of every run, each under `runs/<name>/`, with
        /// a layout that overlays their velocities and errors and draws their trails on one
        /// map.
        #[arg(long, value_name = "FILE")]
        rrd: Option<PathBuf>,
        /// Also write a Markdown table of the runs (one row each: controller, the path, turn,
        /// speed, reversing and coverage metrics, completion time, how the run ended).
        #[arg(long, value_name = "FILE.md")]
        markdown: Option<PathBuf>,
    },
    /// Run a grid of settings on every core: one CSV row per point with every metric.
    Sweep {
        #[command(flatten)]
        input: Input,
        /// A key and its values: SECTION.KEY=LO:HI:N (N values from LO to HI), or
        /// SECTION.KEY=LO:HI:N:log (evenly in the logarithm). Repeat for a 2-D (or larger)
        /// grid of every combination.
        #[arg(long = "vary", required = true, value_name = "KEY=LO:HI:N[:log]")]
        vary: Vec<String>,
        /// The CSV to write.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        /// Print the best point by this metric: the smallest, or with `:max` the largest.
        #[arg(long, value_name = "METRIC[:max]")]
        objective: Option<String>,
        /// Draw the objective over the grid as a PNG: a curve for one key, a heatmap for two.
        #[arg(long, value_name = "FILE.png", requires = "objective")]
        plot: Option<PathBuf>,
        /// Run only one shard of the grid: K/N (the points numbered K modulo N, K from 0), or
        /// `auto` (from a Slurm job array's or a Kubernetes Indexed Job's environment).
        /// `covtune merge` joins the shards' CSVs.
        #[arg(long, value_name = "K/N|auto")]
        shard: Option<String>,
    },
    /// Write a preset's settings as the parameter file of a real robot's nodes.
    Export {
        #[command(flatten)]
        input: Input,
        /// Output format: `ros`, the parameter YAML of tracking_pid's `controller` and
        /// `interpolator` nodes with upstream's names, for `rosparam load`.
        #[arg(long, value_enum)]
        format: ExportFormat,
        /// Write to this file instead of standard output.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Turn a robot's parameter YAML (a `rosparam dump`, or a file `covtune export` wrote) into a
    /// preset; every key covtune does not know is listed.
    Import {
        /// The parameter YAML file.
        #[arg(value_name = "FILE.yaml")]
        file: PathBuf,
        /// The preset TOML to write.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// Search the best values of some keys (Nelder-Mead within their ranges) on a weighted cost
    /// over several scenarios; write the preset with them, and the before/after metrics of every
    /// scenario as comments.
    Tune {
        /// The preset whose keys are tuned (its values are the start).
        #[arg(long, value_name = "FILE")]
        preset: PathBuf,
        /// Override a key in the preset and every scenario (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// The keys to tune, comma-separated: SECTION.KEY,SECTION.KEY...
        #[arg(long, value_delimiter = ',', required = true, value_name = "KEYS")]
        params: Vec<String>,
        /// The scenarios the cost is taken over, comma-separated presets (the tuned keys are
        /// set in each) [default: the preset alone].
        #[arg(long, value_delimiter = ',', value_name = "FILES")]
        scenarios: Vec<PathBuf>,
        /// The cost file ([weights] metric = weight, [penalties]) [default: the seed study's
        /// cost, see docs/compare-sweep-tune.md].
        #[arg(long, value_name = "FILE")]
        cost: Option<PathBuf>,
        /// The preset to write.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        /// Evaluations allowed (each runs every scenario).
        #[arg(long, default_value_t = 60)]
        evals: usize,
        /// Seed of the first simplex (the same seed, the same search).
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Join the CSVs of a sharded sweep into the CSV of the whole sweep.
    Merge {
        /// The shards' CSV files.
        #[arg(required = true, value_name = "FILE")]
        files: Vec<PathBuf>,
        /// The CSV to write.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// List every preset key: section, type and range, default, unit, live or restart.
    Keys,
    /// Write the settings a recording ran with as a preset file (at its end, or at a time).
    Preset {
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
    },
    /// Estimate the realistic plant's lags, command latency and limits from a robot's log of
    /// commanded and measured velocities; print the fit and write a `[robot]` section.
    FitPlant {
        /// The log: CSV with a header (covtune's own `--csv`, a PlotJuggler export, or
        /// `rostopic echo -p` output).
        #[arg(long, value_name = "FILE.csv")]
        log: PathBuf,
        /// The time column [s] (`%time` is read in nanoseconds) [default: t, t_s, time,
        /// __time or %time].
        #[arg(long, value_name = "NAME")]
        t: Option<String>,
        /// The commanded forward speed column [m/s] [default: v_cmd].
        #[arg(long, value_name = "NAME")]
        v_cmd: Option<String>,
        /// The commanded yaw rate column [rad/s] [default: w_cmd].
        #[arg(long, value_name = "NAME")]
        w_cmd: Option<String>,
        /// The measured forward speed column [m/s] [default: v].
        #[arg(long, value_name = "NAME")]
        v: Option<String>,
        /// The measured yaw rate column [rad/s] [default: w].
        #[arg(long, value_name = "NAME")]
        w: Option<String>,
        /// Write the `[robot]` section here (a preset fragment) instead of to standard output.
        #[arg(long, value_name = "FILE.toml")]
        out: Option<PathBuf>,
    },
    /// The seed study: run the seed presets over set speeds, plant lags and latencies and the
    /// settings behind reversing; write the report and its plots.
    Study {
        /// The folder of seed-0.25.toml, seed-0.85.toml and their tuned versions.
        #[arg(long, value_name = "DIR", default_value = "presets")]
        presets: PathBuf,
        /// The report to write; its plots go to the folder of the same name without `.md`.
        #[arg(long, value_name = "FILE", default_value = "docs/seed-study.md")]
        out: PathBuf,
    },
    /// Time full runs without recording (wall-clock speed of the core) and their metrics.
    Bench {
        #[command(flatten)]
        input: Input,
        /// Number of timed runs.
        #[arg(long, default_value_t = 5)]
        runs: usize,
        /// Also time a sweep of this many runs of the preset on every core (as `covtune sweep`
        /// runs them) and report its throughput in runs per second.
        #[arg(long, value_name = "N")]
        sweep: Option<usize>,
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
    /// The path as a `nav_msgs/Path` YAML file, the layout of tracking_pid's trajectory files.
    PathYaml,
}

#[derive(Clone, Copy, ValueEnum)]
enum ExportFormat {
    /// tracking_pid's parameter YAML.
    Ros,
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

fn run(
    input: &Input,
    rrd: Option<(&Path, covtune_rerun::PlotWindow)>,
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
    if let Some((path, window)) = rrd {
        let scene = SceneInfo::of(&setup).with_window(window);
        write_rrd(path, &scene, &trace, &metrics)?;
    }
    Ok(())
}

/// `covtune check`: whether every expectation held (false: exit 1).
fn check(input: &Input, expect: Option<&Path>, junit: Option<&Path>, update: bool) -> Result<bool> {
    let file = expect.map_or_else(|| check::beside(&input.preset), Path::to_path_buf);
    let previous = if file.exists() {
        Some(Expectations::load(&file)?)
    } else if update {
        None
    } else {
        anyhow::bail!(
            "no expectation file {} (write one, or create it from this run with `covtune check --preset {} --update`)",
            file.display(),
            input.preset.display()
        );
    };
    let start = std::time::Instant::now();
    let setup = input.setup()?;
    let trace = setup.run(&mut |_| {});
    let metrics = setup.metrics(&trace);
    let elapsed = start.elapsed().as_secs_f64();
    if update {
        let updated = Expectations::updated(previous.as_ref(), &metrics);
        write_text(&file, &updated.to_toml(&input.preset.display().to_string()))?;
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
    if let Some(path) = junit {
        write_text(
            path,
            &check::junit(&setup.preset.name(), &outcomes, elapsed),
        )?;
    }
    Ok(outcomes.iter().all(|o| o.pass))
}

fn yaw_text(yaw: f64) -> String {
    format!("{yaw:.9}")
}

fn plan(input: &Input, format: Format) -> Result<()> {
    let setup = input.setup()?;
    let sections = schedule(&setup.path, &setup.scenario.interp);
    let duration = |s: &Section| {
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
                    s.index, s.world_from_start.x, s.world_from_start.y,
                    yaw_text(s.world_from_start.yaw), s.world_from_end.x, s.world_from_end.y,
                    yaw_text(s.world_from_end.yaw), s.length, yaw_text(s.yaw_change), duration(s)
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
        Format::PathYaml => {
            out.push_str(&covtune_core::pathfile::write_path_yaml(&setup.path, "map"));
        }
        Format::Csv => {
            out.push_str("index,from_x,from_y,from_yaw,to_x,to_y,to_yaw,length_m,yaw_change_rad,duration_s\n");
            for s in &sections {
                out.push_str(&format!(
                    "{},{},{},{},{},{},{},{},{},{}\n",
                    s.index,
                    s.world_from_start.x,
                    s.world_from_start.y,
                    s.world_from_start.yaw,
                    s.world_from_end.x,
                    s.world_from_end.y,
                    s.world_from_end.yaw,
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
                    let (from, to) = (s.world_from_start, s.world_from_end);
                    serde_json::json!({
                        "index": s.index,
                        "from": {"x": from.x, "y": from.y, "yaw": from.yaw},
                        "to": {"x": to.x, "y": to.y, "yaw": to.yaw},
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
    let (mut setup_times, mut run_times, mut metric_times) = (Vec::new(), Vec::new(), Vec::new());
    let mut simulated = 0.0;
    let mut name = String::new();
    for _ in 0..runs.max(1) {
        let start = std::time::Instant::now();
        let setup = input.setup()?;
        setup_times.push(start.elapsed().as_secs_f64());
        let start = std::time::Instant::now();
        let trace = setup.run(&mut |_| {});
        run_times.push(start.elapsed().as_secs_f64());
        let start = std::time::Instant::now();
        let metrics = setup.metrics(&trace);
        metric_times.push(start.elapsed().as_secs_f64());
        std::hint::black_box(metrics);
        simulated = trace.end_s;
        name = setup.preset.name();
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let setup_median = median(&mut setup_times);
    let run_median = median(&mut run_times);
    let metrics_median = median(&mut metric_times);
    println!(
        "{name}: {} runs; map + plan: median {setup_median:.4} s; simulation of {simulated:.1} s: min {:.4} s, median {run_median:.4} s, max {:.4} s wall time ({:.0}x real time); metrics: median {metrics_median:.4} s ({:.0} % of the simulation)",
        run_times.len(),
        run_times[0],
        run_times[run_times.len() - 1],
        simulated / run_median,
        100.0 * metrics_median / run_median
    );
    Ok(())
}

fn export(input: &Input, format: ExportFormat, out: Option<&Path>) -> Result<()> {
    let mut preset = Preset::load(&input.preset)?;
    for text in &input.overrides {
        preset.set_from_str(text)?;
    }
    let text = match format {
        ExportFormat::Ros => covtune_core::rosparams::export_ros(&preset),
    };
    match out {
        Some(path) => write_text(path, &text)?,
        None => std::io::stdout().write_all(text.as_bytes())?,
    }
    Ok(())
}

fn import(file: &Path, out: &Path) -> Result<()> {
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

/// `covtune preset --from`: the settings of a recording (see [`covtune::replay`]) written
/// to `out`.
fn preset_from_recording(
    from: &Path,
    at: Option<f64>,
    run: Option<&str>,
    out: &Path,
) -> Result<()> {
    let recalled = covtune::replay::settings_from(from, at, run)?;
    let header = format!(
        "# The settings of {}, by covtune {}.\n",
        recalled.origin,
        covtune_rerun::VERSION
    );
    write_text(out, &format!("{header}{}", recalled.preset.to_toml()))?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

/// `covtune fit-plant`: the fit's table on standard error, the `[robot]` section to `out` or
/// standard output.
fn fit_plant(log: &Path, columns: &covtune_core::fit::Columns, out: Option<&Path>) -> Result<()> {
    use covtune_core::fit;
    let data = fit::Log::load(log, columns)?;
    let f = fit::fit(&data, log)?;
    let limit = |x: Option<f64>, seen: f64| match x {
        Some(x) => format!("{x:.4} (reached)"),
        None => format!(">= {seen:.4} (not reached)"),
    };
    eprintln!(
        "fitted {} samples every {:.4} s from {}",
        f.samples,
        f.dt,
        log.display()
    );
    eprintln!("{:<14} {:>22}  unit", "parameter", "value");
    eprintln!(
        "{:<14} {:>22}  s",
        "cmd_latency",
        format!("{:.4}", f.latency)
    );
    for (name, c, unit) in [("v", &f.v, "m/s"), ("w", &f.w, "rad/s")] {
        let (tau, vel, acc) = if name == "v" {
            ("tau_v", "max_vel", "max_acc")
        } else {
            ("tau_w", "max_ang_vel", "max_ang_acc")
        };
        eprintln!("{tau:<14} {:>22}  s", format!("{:.4}", c.tau));
        eprintln!("{vel:<14} {:>22}  {unit}", limit(c.max_vel, c.largest_vel));
        eprintln!(
            "{acc:<14} {:>22}  {unit}/s",
            limit(c.max_acc, c.largest_acc)
        );
        eprintln!(
            "{:<14} {:>22}  R2 {:.4}, replay RMS {:.4} {unit}, {} steps at the acceleration limit",
            format!("fit of {name}"),
            "",
            c.r2,
            c.replay_rms,
            c.limited_steps
        );
    }
    let section = f.robot_section(&log.display().to_string());
    match out {
        Some(path) => {
            write_text(path, &section)?;
            eprintln!("wrote {}", path.display());
        }
        None => print!("{section}"),
    }
    Ok(())
}

fn keys() -> Result<()> {
    let mut out = String::from(
        "| key | type / range | default | unit | applies | origin | meaning |\n|---|---|---|---|---|---|---|\n",
    );
    for p in SCHEMA {
        let default = match p.default.value() {
            covtune_core::preset::Value::Text(v) => format!("`{v}`"),
            other => other.to_string(),
        };
        out.push_str(&format!(
            "| `{}` | {} | {default} | {} | {} | {} | {} |\n",
            p.name(),
            p.kind.describe(),
            p.unit,
            p.apply.label(),
            p.origin.label(),
            p.doc
        ));
    }
    std::io::stdout().write_all(out.as_bytes())?;
    Ok(())
}

#[cfg(feature = "viewer")]
fn gui(options: GuiOptions) -> Result<()> {
    covtune::app::run(options)
}

#[cfg(not(feature = "viewer"))]
fn gui(_options: GuiOptions) -> Result<()> {
    anyhow::bail!(
        "this covtune was built without the `viewer` feature: no desktop app (headless commands only)"
    )
}

/// `covtune view`: every file checked (a recording with covtune's settings) before a window
/// opens, notes for other versions on standard error.
fn view(options: &ViewOptions) -> Result<()> {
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
fn default_command() -> Result<()> {
    if cfg!(feature = "viewer") {
        gui(GuiOptions::bare())
    } else {
        use clap::CommandFactory as _;
        Cli::command().print_help().map_err(Into::into)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        None => default_command(),
        Some(Command::Gui(options)) => gui(options.clone()),
        Some(Command::View(options)) => view(options),
        Some(Command::Run {
            input,
            rrd,
            plot_window,
            metrics,
            csv,
        }) => run(
            input,
            rrd.as_deref().map(|p| (p, *plot_window)),
            metrics.as_deref(),
            csv.as_deref(),
        ),
        Some(Command::Plan { input, format }) => plan(input, *format),
        Some(Command::Bench { input, runs, sweep }) => {
            bench(input, *runs).and_then(|()| match sweep {
                Some(n) => sweep_cmd::bench(
                    input.preset.as_path(),
                    input.path.as_deref(),
                    &input.overrides,
                    *n,
                ),
                None => Ok(()),
            })
        }
        Some(Command::Keys) => keys(),
        Some(Command::Preset { from, at, run, out }) => {
            preset_from_recording(from, *at, run.as_deref(), out)
        }
        Some(Command::FitPlant {
            log,
            t,
            v_cmd,
            w_cmd,
            v,
            w,
            out,
        }) => fit_plant(
            log,
            &covtune_core::fit::Columns {
                t: t.clone(),
                v_cmd: v_cmd.clone(),
                w_cmd: w_cmd.clone(),
                v: v.clone(),
                w: w.clone(),
            },
            out.as_deref(),
        ),
        Some(Command::Study { presets, out }) => study::study(&study::StudyArgs {
            presets: presets.as_path(),
            out: out.as_path(),
        }),
        Some(Command::Compare {
            presets,
            overrides,
            rrd,
            markdown,
        }) => sweep_cmd::compare(presets, overrides, rrd.as_deref(), markdown.as_deref()),
        Some(Command::Sweep {
            input,
            vary,
            out,
            objective,
            plot,
            shard,
        }) => sweep_cmd::sweep(
            &input.preset,
            input.path.as_deref(),
            &input.overrides,
            &sweep_cmd::SweepArgs {
                vary,
                out,
                objective: objective.as_deref(),
                plot: plot.as_deref(),
                shard: shard.as_deref(),
            },
        ),
        Some(Command::Merge { files, out }) => sweep_cmd::merge(files, out),
        Some(Command::Tune {
            preset,
            overrides,
            params,
            scenarios,
            cost,
            out,
            evals,
            seed,
        }) => sweep_cmd::tune(&sweep_cmd::TuneArgs {
            preset,
            overrides,
            params,
            scenarios,
            cost: cost.as_deref(),
            out,
            evals: *evals,
            seed: *seed,
        }),
        Some(Command::Export { input, format, out }) => export(input, *format, out.as_deref()),
        Some(Command::Import { file, out }) => import(file, out),
        Some(Command::Check {
            input,
            expect,
            junit,
            update,
        }) => match check(input, expect.as_deref(), junit.as_deref(), *update) {
            Ok(true) => Ok(()),
            Ok(false) => return ExitCode::FAILURE,
            Err(e) => Err(e),
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
