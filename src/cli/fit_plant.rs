//! `covtune fit-plant`: a plant fitted to a robot's log (a bag or a CSV), checked on a
//! held-out part of it, and written as a preset's `[robot]` section.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context as _, Result, bail};
use clap::ValueEnum;

use covtune_core::atomic::write_text;
use covtune_core::fit::validate::{FitModel, FitOptions, Fitted, ModelFit};
use covtune_core::fit::wheels::GeometrySource;
use covtune_core::fit::{self, ChannelFit, RawLog, TimeoutFinding};
use covtune_core::preset::Preset;

use super::robot_log::{self, LogFile, StampChoice};

/// Options of `covtune fit-plant`.
#[derive(clap::Args)]
pub struct Args {
    /// The log: a ROS 1 bag (`.bag`), a ROS 2 bag (folder or `.db3`), an MCAP file, or a CSV
    /// with a header (covtune's own `--csv`, a PlotJuggler export, `rostopic echo -p`).
    #[arg(long, value_name = "FILE")]
    log: PathBuf,
    /// Bags: the command topic (`geometry_msgs/Twist` or `TwistStamped`).
    #[arg(long, value_name = "TOPIC", default_value = "/cmd_vel")]
    cmd: String,
    /// Bags: the odometry topic (`nav_msgs/Odometry`).
    #[arg(long, value_name = "TOPIC", default_value = "/odom")]
    odom: String,
    /// Bags: a `sensor_msgs/JointState` topic with the wheels' angles (joints named left and
    /// right), for the diff_drive model's wheel separation and radius; used where the bag has
    /// it.
    #[arg(long, value_name = "TOPIC", default_value = "/joint_states")]
    joints: String,
    /// Bags: which time each message is put at: `auto` (header stamps where a message has a
    /// header, record times for the rest), `record` or `header`.
    #[arg(long, value_enum, default_value = "auto")]
    stamp: StampChoice,
    /// CSV: the time column [s] (`%time` is read in nanoseconds) [default: t, t_s, time,
    /// __time or %time].
    #[arg(long, value_name = "NAME")]
    t: Option<String>,
    /// The commanded forward speed [m/s]: a CSV column [default: v_cmd], or a bag field
    /// [default: CMD.linear.x].
    #[arg(long, value_name = "NAME|/TOPIC.FIELD")]
    v_cmd: Option<String>,
    /// The commanded yaw rate [rad/s]: a CSV column [default: w_cmd], or a bag field
    /// [default: CMD.angular.z].
    #[arg(long, value_name = "NAME|/TOPIC.FIELD")]
    w_cmd: Option<String>,
    /// The measured forward speed [m/s]: a CSV column [default: v], or a bag field
    /// [default: ODOM.twist.twist.linear.x].
    #[arg(long, value_name = "NAME|/TOPIC.FIELD")]
    v: Option<String>,
    /// The measured yaw rate [rad/s]: a CSV column [default: w], or a bag field [default:
    /// ODOM.twist.twist.angular.z].
    #[arg(long, value_name = "NAME|/TOPIC.FIELD")]
    w: Option<String>,
    /// The plant to fit: `realistic` (lags per channel, latency, limits) or `diff_drive`
    /// (wheel geometry, one wheel lag, the wheel speed budget).
    #[arg(long, value_enum, default_value = "realistic")]
    model: ModelChoice,
    /// diff_drive: the wheel separation [m], where the log has no wheel joints (it is used
    /// instead of them when given).
    #[arg(long, value_name = "METRES")]
    wheel_separation: Option<f64>,
    /// The share of the log held out of the fit to check it on (its end).
    #[arg(long, value_name = "SHARE", default_value_t = 0.3)]
    holdout: f64,
    /// Stretches at rest at least this long are left out of the fit [s].
    #[arg(long, value_name = "SECONDS", default_value_t = 1.0)]
    rest_min: f64,
    /// Write the `[robot]` section here (a preset fragment) instead of to standard output.
    #[arg(long, value_name = "FILE.toml")]
    out: Option<PathBuf>,
    /// Also write a Rerun recording of the logged commands and speeds and the fitted plant's
    /// replay, fit and held-out parts marked; its settings are the preset with the fitted
    /// section, so `covtune view` opens it.
    #[arg(long, value_name = "FILE.rrd")]
    rrd: Option<PathBuf>,
    /// The preset the recording's settings start from (the fitted `[robot]` section replaces
    /// its own) [default: covtune's defaults].
    #[arg(long, value_name = "FILE", requires = "rrd")]
    preset: Option<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
enum ModelChoice {
    /// The realistic plant.
    Realistic,
    /// The per-wheel base.
    #[value(name = "diff_drive")]
    DiffDrive,
}

/// What was read, for the report.
struct Read {
    raw: RawLog,
    lines: Vec<String>,
    joints: String,
}

impl Args {
    /// The log's channels as series.
    fn read(&self) -> Result<Read> {
        match LogFile::open(&self.log)? {
            LogFile::Csv(path) => {
                let columns = fit::Columns {
                    t: self.t.clone(),
                    v_cmd: self.v_cmd.clone(),
                    w_cmd: self.w_cmd.clone(),
                    v: self.v.clone(),
                    w: self.w.clone(),
                };
                let raw = fit::read_csv(&path, &columns)?;
                Ok(Read {
                    lines: vec![format!(
                        "CSV: {} command rows, {} measured rows",
                        raw.v_cmd.len(),
                        raw.v.len()
                    )],
                    raw,
                    joints: String::new(),
                })
            }
            LogFile::Bag(bag) => self.read_bag(&bag),
        }
    }

    fn read_bag(&self, bag: &covtune_bag::Bag) -> Result<Read> {
        let field = |given: &Option<String>, default: String| given.clone().unwrap_or(default);
        let (cmd_v, cmd_w) = match (&self.v_cmd, &self.w_cmd) {
            (Some(a), Some(b)) => (a.clone(), b.clone()),
            _ => robot_log::twist_fields(bag, &self.cmd, "--v-cmd and --w-cmd")?,
        };
        let (odom_v, odom_w) = match (&self.v, &self.w) {
            (Some(a), Some(b)) => (a.clone(), b.clone()),
            _ => robot_log::twist_fields(bag, &self.odom, "--v and --w")?,
        };
        let (cmd_v, cmd_w) = (field(&self.v_cmd, cmd_v), field(&self.w_cmd, cmd_w));
        let (odom_v, odom_w) = (field(&self.v, odom_v), field(&self.w, odom_w));
        let (v_cmd, s_cmd) = robot_log::series(bag, &cmd_v, self.stamp)?;
        let (w_cmd, _) = robot_log::series(bag, &cmd_w, self.stamp)?;
        let (v, s_odom) = robot_log::series(bag, &odom_v, self.stamp)?;
        let (w, _) = robot_log::series(bag, &odom_w, self.stamp)?;
        let mut lines = vec![
            format!(
                "commands: {cmd_v}, {cmd_w} at {} ({} messages)",
                robot_log::stamp_words(s_cmd),
                v_cmd.len()
            ),
            format!(
                "measured: {odom_v}, {odom_w} at {} ({} messages)",
                robot_log::stamp_words(s_odom),
                v.len()
            ),
        ];
        let odom_topic = robot_log::topic_of(&odom_v);
        let cmd_topic = robot_log::topic_of(&cmd_v);
        if s_cmd != s_odom || cmd_topic != odom_topic {
            let delay = |topic: &str| robot_log::stamp_delay(bag, topic).ok().flatten();
            let clocks = match (s_cmd, s_odom, delay(odom_topic)) {
                (covtune_bag::Stamp::Record, covtune_bag::Stamp::Header, Some(d)) => format!(
                    "clocks: {odom_topic}'s messages reached the recorder {d:.4} s (median) after their stamps; the commands are at their record times, so the latency found includes that offset (0 to 1 s is searched)"
                ),
                (covtune_bag::Stamp::Record, covtune_bag::Stamp::Record, _) => {
                    "clocks: both at record times (one clock); transport delays are part of the latency found".to_owned()
                }
                _ => "clocks: the commands' and the measurements' stamps are taken as one clock; a constant offset between them is part of the latency found (0 to 1 s is searched)".to_owned(),
            };
            lines.push(clocks);
        }
        let mut raw = RawLog {
            v_cmd,
            w_cmd,
            v,
            w,
            wheels: None,
        };
        let mut joints = String::new();
        let wants_joints =
            matches!(self.model, ModelChoice::DiffDrive) && self.wheel_separation.is_none();
        if wants_joints && bag.topic(&self.joints).is_ok() {
            let (l, r, ln, rn) = robot_log::wheel_joints(bag, &self.joints)?;
            let (left, _) =
                robot_log::series(bag, &format!("{}.position[{l}]", self.joints), self.stamp)?;
            let (right, _) =
                robot_log::series(bag, &format!("{}.position[{r}]", self.joints), self.stamp)?;
            lines.push(format!(
                "wheels: {} position[{l}] ({ln}) and position[{r}] ({rn}), {} messages",
                self.joints,
                left.len()
            ));
            raw.wheels = Some([left, right]);
            joints = self.joints.clone();
        } else if wants_joints {
            bail!(
                "{}: --model diff_drive needs the wheel separation: the bag has no topic {} (name \
                 a sensor_msgs/JointState topic with --joints) or give it with --wheel-separation \
                 METRES; the bag has: {}",
                bag.path().display(),
                self.joints,
                bag.topics()
                    .iter()
                    .map(|t| format!("{} ({})", t.name, t.type_name))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        Ok(Read { raw, lines, joints })
    }

    /// Fits the log; the report on standard error, the section to `--out` or standard output.
    pub fn run(&self) -> Result<()> {
        if let Some(s) = self.wheel_separation
            && !(s.is_finite() && s > 0.0)
        {
            bail!("--wheel-separation {s}: expected a distance > 0 m");
        }
        if !(self.rest_min.is_finite() && self.rest_min > 0.0) {
            bail!("--rest-min {}: expected a duration > 0 s", self.rest_min);
        }
        let read = self.read()?;
        let options = FitOptions {
            clean: fit::CleanOptions {
                rest_min_s: self.rest_min,
            },
            holdout: self.holdout,
            model: match self.model {
                ModelChoice::Realistic => FitModel::Realistic,
                ModelChoice::DiffDrive => FitModel::DiffDrive,
            },
            wheel_separation: self.wheel_separation,
        };
        let fitted = fit::validate::fit_log(&read.raw, &options, &self.log)?;
        let source = self.log.display().to_string();
        let section = fitted.robot_section(&source, &read.joints);
        // The section must load as a preset's (it is checked here, not by the user's run).
        let mut preset = match &self.preset {
            Some(p) => Preset::load(p)?,
            None => Preset::default(),
        };
        apply_section(&mut preset, &section)
            .with_context(|| format!("the fitted section of {source} is not a valid preset"))?;
        let report = report(&self.log.display().to_string(), &read.lines, &fitted);
        eprint!("{report}");
        if let Some(path) = &self.rrd {
            let toml = format!(
                "# covtune fit-plant {source}: {} with the fitted [robot] section.\n{}",
                self.preset
                    .as_ref()
                    .map_or("covtune's defaults".to_owned(), |p| p.display().to_string()),
                preset.to_toml()
            );
            let markdown = format!("```text\n{report}```\n\n```toml\n{section}```\n");
            covtune_rerun::write_fit_rrd(
                path,
                &covtune_rerun::FitRecording {
                    fitted: &fitted,
                    preset_toml: &toml,
                    report: &markdown,
                },
            )?;
            eprintln!("wrote {}", path.display());
        }
        match &self.out {
            Some(path) => {
                write_text(path, &section)?;
                eprintln!("wrote {}", path.display());
            }
            None => print!("{section}"),
        }
        Ok(())
    }
}

/// Sets every `key = value` line of a `[robot]` section on `preset`, checked as `--set` is.
fn apply_section(preset: &mut Preset, section: &str) -> Result<()> {
    let mut in_robot = false;
    for line in section.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.starts_with('[') {
            in_robot = line == "[robot]";
            continue;
        }
        if in_robot && let Some((key, value)) = line.split_once('=') {
            preset.set_from_str(&format!("robot.{}={}", key.trim(), value.trim()))?;
        }
    }
    Ok(())
}

/// `x` as a limit reached, or a lower bound.
fn limit(x: Option<f64>, seen: f64) -> String {
    match x {
        Some(x) => format!("{x:.4} (reached)"),
        None => format!(">= {seen:.4} (not reached)"),
    }
}

fn channel_rows(out: &mut String, name: &str, c: &ChannelFit, unit: &str, keys: [&str; 3]) {
    let [tau, vel, acc] = keys;
    let _ = writeln!(out, "{tau:<16} {:>22}  s", format!("{:.4}", c.tau));
    let _ = writeln!(
        out,
        "{vel:<16} {:>22}  {unit}",
        limit(c.max_vel, c.largest_vel)
    );
    let _ = writeln!(
        out,
        "{acc:<16} {:>22}  {unit}/s",
        limit(c.max_acc, c.largest_acc)
    );
    let _ = writeln!(
        out,
        "{:<16} {:>22}  one-step R2 {:.4}, {} steps at the acceleration limit",
        format!("fit of {name}"),
        "",
        c.r2,
        c.limited_steps
    );
}

/// The whole report: what was read, what the cleaning found, the parameters, the validation
/// and the verdicts.
fn report(log: &str, lines: &[String], f: &Fitted) -> String {
    let mut out = format!("log {log}\n");
    for l in lines {
        let _ = writeln!(out, "  {l}");
    }
    let r = &f.report;
    let _ = writeln!(out, "cleaning (real-data problems found and handled):");
    let _ = writeln!(
        out,
        "  rates            commands every {:.4} s (median; longest gap {:.3} s), held between messages; measured every {:.4} s ({} samples)",
        r.command_interval_s, r.command_longest_gap_s, r.measured_interval_s, r.measured_samples
    );
    let _ = writeln!(
        out,
        "  duplicate times  {} (the later sample kept)",
        r.duplicate_times
    );
    let big = |x: Option<f64>| x.map_or(String::new(), |x| format!(", largest {x:.4}"));
    let _ = writeln!(
        out,
        "  outliers         v {}{}, w {}{} (dropped: farther than {:.4} m/s, {:.4} rad/s from the median of 11 samples: 8 robust deviations, at least half the largest command)",
        r.outliers_v,
        big(r.largest_outliers.0),
        r.outliers_w,
        big(r.largest_outliers.1),
        r.outlier_thresholds.0,
        r.outlier_thresholds.1
    );
    let _ = writeln!(
        out,
        "  gaps             {} ({} messages dropped; their steps left out)",
        r.gaps, r.dropped_messages
    );
    let _ = writeln!(
        out,
        "  time jumps       {} back, {} forward over 1 s: {} segment(s), each gridded on its own (split, not refused)",
        r.backward_jumps, r.forward_jumps, r.segments
    );
    let _ = writeln!(
        out,
        "  rest             {} stretch(es) of at least 1 s, {:.2} s in all, left out",
        r.rest_stretches, r.rest_s
    );
    let v = &f.validation;
    let fit_steps = f.grid.part(v.split, false).iter().filter(|u| **u).count();
    let _ = writeln!(
        out,
        "  grid             {} steps every {:.4} s, {} usable: {} fitted, {} held out (from log time {:.3} s)",
        r.grid_steps,
        f.grid.dt,
        r.usable_steps,
        fit_steps,
        r.usable_steps - fit_steps,
        v.split_t
    );
    let _ = writeln!(out, "{:<16} {:>22}  unit", "parameter", "value");
    match &f.model {
        ModelFit::Realistic(p) => {
            let _ = writeln!(
                out,
                "{:<16} {:>22}  s",
                "cmd_latency",
                format!("{:.4}", p.latency)
            );
            channel_rows(&mut out, "v", &p.v, "m/s", ["tau_v", "max_vel", "max_acc"]);
            channel_rows(
                &mut out,
                "w",
                &p.w,
                "rad/s",
                ["tau_w", "max_ang_vel", "max_ang_acc"],
            );
        }
        ModelFit::DiffDrive(w) => {
            let g = &w.geometry;
            let how = match g.source {
                GeometrySource::Joints { r2_v, r2_w, .. } => {
                    format!("from the wheel joints (R2 of v {r2_v:.4}, of w {r2_w:.4})")
                }
                GeometrySource::Given => "given".to_owned(),
            };
            let _ = writeln!(
                out,
                "{:<16} {:>22}  m  {how}",
                "wheel_separation",
                format!("{:.4}", g.separation)
            );
            if let Some(radius) = g.radius {
                let _ = writeln!(
                    out,
                    "{:<16} {:>22}  m",
                    "wheel_radius",
                    format!("{radius:.4}")
                );
            }
            let _ = writeln!(
                out,
                "{:<16} {:>22}  s",
                "cmd_latency",
                format!("{:.4}", w.latency)
            );
            let _ = writeln!(
                out,
                "{:<16} {:>22}  s  both wheels, one-step R2 {:.4}",
                "tau_wheel",
                format!("{:.4}", w.tau_wheel),
                w.r2
            );
            let _ = writeln!(
                out,
                "{:<16} {:>22}  m/s",
                "max_wheel_speed",
                limit(w.max_wheel_speed, w.largest_wheel_speed)
            );
            let _ = writeln!(
                out,
                "{:<16} {:>22}  m/s^2",
                "max_wheel_acc",
                limit(w.max_wheel_acc, w.largest_wheel_acc)
            );
        }
    }
    let (timeout, how) = match f.timeout {
        TimeoutFinding::NotSeen => (
            "default".to_owned(),
            "no command gap with the base moving".to_owned(),
        ),
        TimeoutFinding::AtLeast { gap_s, gaps } => (
            format!(">= {:.2}", f.timeout.cmd_timeout().unwrap_or(gap_s)),
            format!("the base kept moving through {gaps} command gap(s) of up to {gap_s:.2} s"),
        ),
        TimeoutFinding::About { timeout_s, gap_s } => (
            format!("{:.2}", f.timeout.cmd_timeout().unwrap_or(timeout_s)),
            format!("the base stopped {timeout_s:.2} s into a {gap_s:.2} s command gap"),
        ),
    };
    let _ = writeln!(out, "{:<16} {:>22}  s      {how}", "cmd_timeout", timeout);
    let _ = writeln!(
        out,
        "validation (the fitted plant replayed open-loop on the logged commands):"
    );
    let _ = writeln!(
        out,
        "  {:<8} {:<18} {:>7} {:>12} {:>10}",
        "channel", "part", "points", "RMS error", "R2"
    );
    let r2 = |r: Option<f64>| r.map_or("n/a".to_owned(), |r| format!("{r:.4}"));
    for (name, c, unit) in [("v", &v.v, "m/s"), ("w", &v.w, "rad/s")] {
        for (part, s) in [
            (format!("fit ({:.0} %)", 100.0 * (1.0 - v.holdout)), &c.fit),
            (
                format!("held out ({:.0} %)", 100.0 * v.holdout),
                &c.held_out,
            ),
        ] {
            let _ = writeln!(
                out,
                "  {name:<8} {part:<18} {:>7} {:>8.4} {unit:<5} {:>8}",
                s.samples,
                s.rms,
                r2(s.r2)
            );
        }
    }
    let verdicts = v.verdicts();
    if verdicts.is_empty() && v.samples_any() {
        let _ = writeln!(
            out,
            "verdict: the model predicts the held-out part (held-out R2 >= {} for v and w)",
            fit::validate::POOR_R2
        );
    }
    for line in verdicts {
        let _ = writeln!(out, "verdict: {line}");
    }
    out
}
