//! `covtune study`: the seed study. It runs the seed presets over the plant lags, latencies,
//! set speeds and controller settings that decide the seed's two observations (the speed over
//! its set value at 0.85 m/s, the robot reversing in the turns at 0.25 m/s) and the turns'
//! smoothness, draws the runs' own curves where a mechanism shows, and writes the report
//! (`docs/seed-study.md`) with its plots beside it (`docs/seed-study/*.png`). Every number in the
//! report comes from these runs: the same build writes the same report.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context as _, Result, anyhow};
use rayon::prelude::*;

use covtune_core::atomic::write_text;
use covtune_core::geom::normalize_angle;
use covtune_core::metrics::path::is_turn;
use covtune_core::metrics::{MetricKey, Metrics};
use covtune_core::preset::Preset;
use covtune_core::setup::Setup;
use covtune_core::trace::{SectionRecord, TickRecord, Trace};

use super::progress;
use crate::plot::{Panel, Series, panels_png};

mod mechanisms;
use mechanisms::{Family, Mechanism, MechanismRuns, Searched};

/// The set speeds of the overshoot study: 0.25 to 1.0 m/s in steps of 0.05 [m/s].
fn set_speeds() -> Vec<f64> {
    (0..16).map(|i| f64::from(25 + 5 * i) / 100.0).collect()
}

/// A plant of the overshoot study: the ideal one, or the realistic one with a speed lag and a
/// latency (the same for the command and the pose feedback).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantCase {
    /// The realistic plant's `tau_v` [s]; `None` for the ideal plant.
    pub tau_v: Option<f64>,
    /// `cmd_latency` = `feedback_latency` [s].
    pub latency: f64,
}

impl PlantCase {
    /// The ideal plant and the realistic one at every lag and latency studied.
    fn all() -> Vec<PlantCase> {
        let mut cases = vec![PlantCase {
            tau_v: None,
            latency: 0.0,
        }];
        for tau_v in [0.1, 0.3, 0.6] {
            for latency in [0.0, 0.1, 0.2] {
                cases.push(PlantCase {
                    tau_v: Some(tau_v),
                    latency,
                });
            }
        }
        cases
    }

    fn name(&self) -> String {
        match self.tau_v {
            None => "ideal".to_owned(),
            Some(tau) => format!("tau_v {tau} s, latency {} s", self.latency),
        }
    }

    fn settings(&self) -> Vec<String> {
        match self.tau_v {
            None => vec!["robot.model=ideal".to_owned()],
            Some(tau) => vec![
                "robot.model=realistic".to_owned(),
                format!("robot.tau_v={tau}"),
                format!("robot.cmd_latency={}", self.latency),
                format!("robot.feedback_latency={}", self.latency),
            ],
        }
    }
}

/// `base` with `settings` (`section.key=value`) applied.
fn with(base: &Preset, settings: &[String]) -> Result<Preset> {
    let mut preset = base.clone();
    for s in settings {
        preset
            .set_from_str(s)
            .map_err(|e| anyhow!("{}: {s}: {e}", base.name()))?;
    }
    Ok(preset)
}

/// Runs every preset (on every core, a progress bar on stderr) and returns their metrics.
fn metrics_of(presets: &[Preset], what: &str) -> Result<Vec<Metrics>> {
    let bar = progress(presets.len() as u64, what);
    let out = presets
        .par_iter()
        .map(|preset| {
            let (_, metrics) = traced(preset)?;
            bar.inc(1);
            Ok(metrics)
        })
        .collect();
    bar.finish_and_clear();
    out
}

/// One run with its trace, for the curves.
fn traced(preset: &Preset) -> Result<(Trace, Metrics)> {
    let setup =
        Setup::build(preset.clone(), None).map_err(|e| anyhow!("{}: {e}", preset.name()))?;
    let trace = setup.run(&mut |_| {});
    let metrics = setup.metrics(&trace);
    Ok((trace, metrics))
}

/// The longitudinal error of a `track_base_link` tick split into its two parts: the goal's
/// base_link ahead of the robot's along the robot's heading, and the part the heading
/// difference adds, `-l (1 - cos(goal yaw - robot yaw))` [m]. With the goal point `l` ahead of
/// the goal and the control point `l` ahead of the robot, the two add up to `e_long` exactly.
pub fn long_error_parts(tick: &TickRecord, l: f64) -> (f64, f64) {
    let robot = tick.world_from_robot_feedback;
    let goal = tick.world_from_goal;
    let offset = (goal.x - robot.x) * robot.yaw.cos() + (goal.y - robot.y) * robot.yaw.sin();
    let geometric = -l * (1.0 - normalize_angle(goal.yaw - robot.yaw).cos());
    (offset, geometric)
}

/// The first in-place turn of a run that starts after `after_s`.
fn first_turn(trace: &Trace, after_s: f64) -> Option<&SectionRecord> {
    trace
        .sections
        .iter()
        .find(|s| s.start_s > after_s && is_turn(s.length_m, s.yaw_change_rad))
}

/// The ticks in `from..=to` [s].
fn ticks_in(trace: &Trace, from: f64, to: f64) -> &[TickRecord] {
    let a = trace.ticks.partition_point(|t| t.t_s < from);
    let b = trace.ticks.partition_point(|t| t.t_s <= to);
    &trace.ticks[a..b.max(a)]
}

/// A curve of `f` over the ticks, against the time since `t0`.
fn tick_series(
    name: &str,
    ticks: &[TickRecord],
    t0: f64,
    f: impl Fn(&TickRecord) -> f64,
) -> Series {
    Series {
        name: name.to_owned(),
        points: ticks.iter().map(|t| (t.t_s - t0, f(t))).collect(),
    }
}

/// The plant's speed or yaw rate (`f`) in `from..=to`, against the time since `t0`.
fn plant_series(
    name: &str,
    trace: &Trace,
    (from, to): (f64, f64),
    t0: f64,
    f: impl Fn(&covtune_core::trace::PlantSample) -> f64,
) -> Series {
    let a = trace.plant.partition_point(|p| p.t_s < from);
    let b = trace.plant.partition_point(|p| p.t_s <= to);
    Series {
        name: name.to_owned(),
        points: trace.plant[a..b.max(a)]
            .iter()
            .map(|p| (p.t_s - t0, f(p)))
            .collect(),
    }
}

/// The largest difference between two curves sampled at the same times after their start (the
/// shorter's length) [their unit].
pub fn largest_difference(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p.1 - q.1).abs())
        .fold(0.0, f64::max)
}

/// Whether a plant case shows the seed's speed observation: more than 1 % over the set speed
/// on the lanes at 0.85 m/s, and less at 0.25 m/s than at 0.85 m/s [%].
pub fn shows_seed_overshoot(pct_at_025: f64, pct_at_085: f64) -> bool {
    pct_at_085 > 1.0 && pct_at_025 < pct_at_085
}

/// Writes a Markdown table's header row and its separator.
fn table_header(w: &mut String, columns: &[&str]) -> std::fmt::Result {
    writeln!(w, "| {} |", columns.join(" | "))?;
    writeln!(w, "|{}", "---|".repeat(columns.len()))
}

/// A row of the turns' table: the metric's key and its value written with its unit.
type MetricRow = (MetricKey, fn(&Metrics) -> String);

/// Options of `covtune study`: what it writes, and where it finds the seed presets.
#[derive(clap::Args)]
pub struct Args {
    /// The folder of seed-0.25.toml, seed-0.85.toml and their tuned versions.
    #[arg(long, value_name = "DIR", default_value = "presets")]
    presets: PathBuf,
    /// The report to write; its plots go to the folder of the same name without `.md`.
    #[arg(long, value_name = "FILE", default_value = "docs/seed-study.md")]
    out: PathBuf,
    #[command(flatten)]
    threads: super::ThreadsArg,
}

impl Args {
    /// Runs the study and writes the report and its plots.
    pub fn run(&self) -> Result<()> {
        let threads = self.threads.start()?;
        eprintln!("seed study of {} on {threads}", self.presets.display());
        study(self)
    }
}

/// The seed presets the study starts from, and where its plots go.
struct Study {
    seed025: Preset,
    seed085: Preset,
    tuned025: Preset,
    tuned085: Preset,
    /// The plots' folder, beside the report.
    plots_dir: PathBuf,
    /// Its name, as the report links it.
    stem: String,
}

/// What section 1 found, for the sections after it.
struct Overshoot {
    /// Every run of the overshoot study (set speeds by plants).
    runs: Vec<Metrics>,
    /// Its verdict, in the report's words (the grid's, then section 1's whole).
    verdict: String,
    /// The grid's plants that show the seed's pattern.
    reproducing: Vec<String>,
    /// The carrot's acceleration of the seed presets [m/s²].
    target_x_acc: f64,
    /// The shipped seed-0.85 run.
    trace085: Trace,
    m085: Metrics,
}

/// What section 2 found.
struct Reversing {
    /// The shipped seed-0.25 run and its first in-place turn.
    trace025: Trace,
    m025: Metrics,
    turn: SectionRecord,
}

/// What section 3 found.
struct Turns {
    /// Whether the turns are the same at both speeds, on the seed plant and the new ones.
    same: bool,
    /// The new plants on which they differ.
    new_differ: Vec<String>,
    /// The tuned presets' runs.
    mt025: Metrics,
    mt085: Metrics,
}

/// `covtune study`: the report's sections in order, each writing its part of `md`.
fn study(args: &Args) -> Result<()> {
    let study = Study::load(args)?;
    let mut md = String::new();
    study.intro(&mut md)?;
    let mut overshoot = study.overshoot(&mut md)?;
    let candidates = study.mechanisms(&mut md)?;
    let searched = study.search(&mut md)?;
    overshoot.verdict = overshoot_verdict(&mut md, &overshoot, &candidates, &searched)?;
    let reversing = study.reversing(&mut md, &overshoot)?;
    let turns = study.turns(&mut md, &overshoot, &reversing, &searched)?;
    study.verdict(&mut md, &overshoot, &reversing, &turns)?;
    write_text(&args.out, &md)?;
    eprintln!(
        "wrote {} and its plots in {}",
        args.out.display(),
        study.plots_dir.display()
    );
    Ok(())
}

/// Section 1's verdict on the seed's overshoot, from the grid, the mechanisms and the search;
/// written as the section's last paragraph and returned for section 4.
fn overshoot_verdict(
    w: &mut String,
    overshoot: &Overshoot,
    candidates: &[(Mechanism, MechanismRuns)],
    searched: &[(Family, Searched)],
) -> Result<String> {
    let target_acc = overshoot.target_x_acc;
    // What shows the pattern, each with whether its base accelerates more slowly than the
    // carrot (`max_acc` below `target_x_acc`).
    let mut found: Vec<(String, bool)> = Vec::new();
    if !overshoot.reproducing.is_empty() {
        found.push((
            format!("the grid's {}", overshoot.reproducing.join("; ")),
            false,
        ));
    }
    for (m, runs) in candidates {
        let values = runs.reproducing(m);
        if !values.is_empty() {
            let slow = m.key == "robot.max_acc" && values.iter().all(|v| *v < target_acc);
            found.push((
                format!(
                    "{} (`{}` = {})",
                    m.name,
                    m.key,
                    values
                        .iter()
                        .map(|v| v.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                slow,
            ));
        }
    }
    for (family, s) in searched {
        let (values, a, b) = &s.evals[s.best];
        if !a.diverged && !b.diverged && shows_seed_overshoot(a.plant_pct, b.plant_pct) {
            let slow = family
                .keys
                .iter()
                .zip(values)
                .any(|((k, _, _), v)| *k == "robot.max_acc" && *v < target_acc);
            found.push((
                format!(
                    "the search's best {} plant ({:.2} % at 0.25 m/s, {:.2} % at 0.85 m/s)",
                    family.name, a.plant_pct, b.plant_pct
                ),
                slow,
            ));
        }
    }
    let slow_only = found.iter().all(|(_, slow)| *slow);
    let found: Vec<String> = found.into_iter().map(|(what, _)| what).collect();
    // Over every short run of the mechanisms and the search that did not diverge: where the
    // lanes overshoot more than 1 % at 0.85 m/s, and how often 0.25 m/s overshoots more.
    let pairs: Vec<(f64, f64)> = candidates
        .iter()
        .flat_map(|(_, r)| r.runs.iter().map(|(a, b)| (*a, *b)))
        .chain(
            searched
                .iter()
                .flat_map(|(_, s)| s.evals.iter().map(|(_, a, b)| (*a, *b))),
        )
        .filter(|(a, b)| !a.diverged && !b.diverged)
        .map(|(a, b)| (a.plant_pct, b.plant_pct))
        .collect();
    let over_1 = pairs.iter().filter(|p| p.1 > 1.0).count();
    let larger_at_025 = pairs.iter().filter(|p| p.1 > 1.0 && p.0 >= p.1).count();
    let top_085 = pairs.iter().map(|p| p.1).fold(0.0, f64::max);
    // The mechanism's run closest to the pattern (the most overshoot at 0.85 m/s over that at
    // 0.25 m/s), diverged or not: where the pattern would come from, if anywhere.
    let closest = candidates
        .iter()
        .flat_map(|(m, r)| {
            m.values
                .iter()
                .zip(&r.runs)
                .map(move |(v, run)| (m, *v, run))
        })
        .max_by(|a, b| {
            (a.2.1.plant_pct - a.2.0.plant_pct).total_cmp(&(b.2.1.plant_pct - b.2.0.plant_pct))
        })
        .map(|(m, v, (a, b))| {
            format!(
                " The mechanisms' run closest to it is {} at `{}` = {v}: {:.2} % at 0.25 m/s, \
                 {:.2} % at 0.85 m/s{}.",
                m.name,
                m.key,
                a.plant_pct,
                b.plant_pct,
                if a.diverged || b.diverged {
                    format!(
                        ", but the run at {} m/s diverges ({} at {:.1} s)",
                        if b.diverged { "0.85" } else { "0.25" },
                        if if b.diverged { b.left_map } else { a.left_map } {
                            "the robot leaves the map"
                        } else {
                            "its state stops being finite"
                        },
                        if b.diverged {
                            b.diverged_at_s
                        } else {
                            a.diverged_at_s
                        }
                    )
                } else {
                    String::new()
                }
            )
        })
        .unwrap_or_default();
    // The acceleration limit against the carrot's acceleration, where it shows the pattern.
    let acc = candidates
        .iter()
        .find(|(m, _)| m.key == "robot.max_acc")
        .and_then(|(m, r)| {
            // The first value that shows the pattern, and its runs.
            let values = r.reproducing(m);
            let i = m.values.iter().position(|v| Some(v) == values.first())?;
            Some((values, r.runs[i]))
        });
    let acc_note = match acc {
        Some((values, (a, b))) => {
            let below = values.iter().all(|v| *v < target_acc);
            format!(
                " The base's acceleration limit shows it {} the carrot's `target_x_acc` ({target_acc} \
                 m/s²): the base cannot follow the carrot's ramp, so it falls behind by an amount \
                 that grows with the square of the set speed, and the P term's catch-up exceeds \
                 the set speed by more, in percent, the faster the lane (at `max_acc` = {}: {:.4} \
                 m/s over the set speed at 0.25 m/s, {:.4} m/s at 0.85 m/s; `v_cmd` {:.2} % and \
                 {:.2} %). Real cleaning bases accelerate at {} m/s² or more{}. To see it in the \
                 app: `robot.max_acc` below `interpolator.target_x_acc` on seed-0.85, and the \
                 speed and `v_cmd` at the end of a lane's ramp.",
                if below { "only below" } else { "at or above" },
                values[0],
                a.plant_pct / 100.0 * 0.25,
                b.plant_pct / 100.0 * 0.85,
                a.cmd_pct,
                b.cmd_pct,
                mechanisms::REAL_MAX_ACC.0,
                if searched
                    .iter()
                    .filter(|(f, _)| mechanisms::IN_REAL_RANGES.contains(&f.name))
                    .all(|(_, s)| s.with_pattern() == 0)
                {
                    " (the searches within real bases' ranges), where none of their plants shows \
                     the pattern: no plausible plant of these families shows it, and the study \
                     ships no overshoot preset"
                } else {
                    ", yet the searches within real bases' ranges found plants that show it (the \
                     table above)"
                }
            )
        }
        _ => String::new(),
    };
    let verdict = if found.is_empty() {
        format!(
            "**Not reproduced.** No plant of the grid, no mechanism at any value studied and no \
             plant of the search shows the seed's pattern: of the {} plants run at both speeds \
             for the mechanisms and the search, {over_1} overshoot more than 1 % at 0.85 m/s (at \
             most {top_085:.2} %), and {larger_at_025} of those overshoot as much or more, in \
             percent, at 0.25 m/s.{closest}",
            pairs.len()
        )
    } else {
        format!(
            "{} (over 1 % at 0.85 m/s and less at 0.25 m/s) by: {}. Of the {} plants \
             run at both speeds for the mechanisms and the search, {over_1} overshoot more than \
             1 % at 0.85 m/s (at most {top_085:.2} %), {larger_at_025} of them as much or more at \
             0.25 m/s.{acc_note}{closest}",
            if slow_only {
                "**Reproduced, only by a base that accelerates more slowly than the carrot**"
            } else {
                "**Reproduced**"
            },
            found.join("; "),
            pairs.len()
        )
    };
    writeln!(w, "{verdict}")?;
    writeln!(w)?;
    Ok(verdict)
}

impl Study {
    /// The seed presets from `args.presets`, the plots' folder made.
    fn load(args: &Args) -> Result<Self> {
        let load = |name: &str| -> Result<Preset> {
            let path = args.presets.join(format!("{name}.toml"));
            Preset::load(&path).with_context(|| format!("the seed study needs {}", path.display()))
        };
        // Every preset first: a study that cannot run writes nothing, not even its folder.
        let (seed025, seed085) = (load("seed-0.25")?, load("seed-0.85")?);
        let (tuned025, tuned085) = (load("seed-0.25-tuned")?, load("seed-0.85-tuned")?);
        let stem = args
            .out
            .file_stem()
            .context("--out: expected a file name such as docs/seed-study.md")?;
        let plots_dir = args.out.with_file_name(stem);
        std::fs::create_dir_all(&plots_dir)
            .with_context(|| format!("cannot create {}", plots_dir.display()))?;
        Ok(Self {
            seed025,
            seed085,
            tuned025,
            tuned085,
            plots_dir,
            stem: stem.to_string_lossy().into_owned(),
        })
    }

    /// A plot's file, and its link from the report.
    fn plot(&self, name: &str) -> (PathBuf, String) {
        (self.plots_dir.join(name), format!("{}/{name}", self.stem))
    }

    /// The title and what the study starts from (the seed presets' own values).
    fn intro(&self, w: &mut String) -> Result<()> {
        let s = &self.seed085.settings;
        let (pid, plant) = (&s.run.controller.pid, &s.run.plant);
        let latency = if plant.realistic.cmd_latency == plant.feedback.latency {
            format!("{} s command and pose latency", plant.realistic.cmd_latency)
        } else {
            format!(
                "{} s command latency, {} s pose latency",
                plant.realistic.cmd_latency, plant.feedback.latency
            )
        };
        writeln!(w, "# The seed study")?;
        writeln!(w)?;
        writeln!(
            w,
            "Written by `covtune study --out docs/seed-study.md` (covtune {}) from the runs it makes; \
             every number below comes from those runs. The seed document saw, at a set speed of \
             0.85 m/s, the speed rise above 0.85 m/s and turns that were \"not silky\"; at 0.25 m/s no \
             large overshoot and a smoother heading, but the speed negative for a while: the robot \
             reversing in the turns. The study starts from `presets/seed-0.85.toml` and \
             `presets/seed-0.25.toml` (boustrophedon lanes {} m apart on the hall, FCPP's gains with \
             `track_base_link`, `l` = {} m, a realistic base: {} s speed lag, {latency}, {} Hz pose \
             feedback) and varies one thing at a time. \"Lane overshoot\" is \
             `lane_speed_over_set_pct`: the largest speed on the lanes over the set speed, in percent \
             of it; a reversal is a run of 10 ms plant samples below -1 mm/s.",
            env!("CARGO_PKG_VERSION"),
            2.0 * s.planner.tool_radius,
            pid.l,
            plant.realistic.tau_v,
            plant.feedback.rate
        )?;
        writeln!(w)?;
        Ok(())
    }

    /// Section 1: the speed over the set speed against the set speed, on ten plants; the
    /// transient behind it; the verdict.
    fn overshoot(&self, w: &mut String) -> Result<Overshoot> {
        // 1. Overshoot against set speed, for plant lags and latencies.
        let seed085 = &self.seed085;
        let speeds = set_speeds();
        let cases = PlantCase::all();
        let mut presets = Vec::new();
        for case in &cases {
            let plant = with(seed085, &case.settings())?;
            for v in &speeds {
                presets.push(with(&plant, &[format!("interpolator.target_x_vel={v}")])?);
            }
        }
        let runs = metrics_of(&presets, "overshoot runs")?;
        let per_case: Vec<&[Metrics]> = runs.chunks(speeds.len()).collect();
        // The three speeds the text quotes: each is one of the set speeds run.
        let index_of = |v: f64| -> Result<usize> {
            speeds
                .iter()
                .position(|s| (s - v).abs() < 1e-9)
                .with_context(|| format!("the overshoot study ran no set speed of {v} m/s"))
        };
        let (i025, i085, i100) = (index_of(0.25)?, index_of(0.85)?, index_of(1.0)?);
        let at = |ms: &[Metrics], i: usize| -> f64 { ms[i].lane_speed_over_set_pct };
        writeln!(w, "## 1. Speed over the set speed, against the set speed")?;
        writeln!(w)?;
        writeln!(
            w,
            "`presets/seed-0.85.toml` with `interpolator.target_x_vel` from 0.25 to 1.0 m/s in steps \
             of 0.05, on the ideal plant and on the realistic plant with `robot.tau_v` 0.1, 0.3 and \
             0.6 s and both latencies 0, 0.1 and 0.2 s ({} runs, the whole coverage each).",
            presets.len()
        )?;
        writeln!(w)?;
        let mut pct_series = Vec::new();
        let mut mps_series = Vec::new();
        for (case, ms) in cases.iter().zip(&per_case) {
            pct_series.push(Series {
                name: case.name(),
                points: speeds
                    .iter()
                    .zip(ms.iter())
                    .map(|(v, m)| (*v, m.lane_speed_over_set_pct))
                    .collect(),
            });
            mps_series.push(Series {
                name: case.name(),
                points: speeds
                    .iter()
                    .zip(ms.iter())
                    .map(|(v, m)| (*v, m.lane_speed_over_set_pct / 100.0 * v))
                    .collect(),
            });
        }
        let (file, link) = self.plot("overshoot-vs-set-speed.png");
        panels_png(
            &file,
            "Lane speed over the set speed (seed-0.85 at every set speed)",
            "interpolator.target_x_vel [m/s]",
            &[
                Panel {
                    y_label: "lane_speed_over_set_pct [%]".to_owned(),
                    series: pct_series,
                },
                Panel {
                    y_label: "largest lane speed - set speed [m/s]".to_owned(),
                    series: mps_series,
                },
            ],
        )?;
        writeln!(w, "![overshoot against set speed]({link})")?;
        writeln!(w)?;
        write!(w, "| plant |")?;
        for v in &speeds {
            if ((v * 100.0).round() as i64) % 25 == 0 || (v - 0.85).abs() < 1e-9 {
                write!(w, " {v:.2} m/s |")?;
            }
        }
        writeln!(w, " over set at 0.25 / 0.85 / 1.0 [m/s] |")?;
        write!(w, "|---|")?;
        for v in &speeds {
            if ((v * 100.0).round() as i64) % 25 == 0 || (v - 0.85).abs() < 1e-9 {
                write!(w, "---|")?;
            }
        }
        writeln!(w, "---|")?;
        for (case, ms) in cases.iter().zip(&per_case) {
            write!(w, "| {} |", case.name())?;
            for (v, m) in speeds.iter().zip(ms.iter()) {
                if ((v * 100.0).round() as i64) % 25 == 0 || (v - 0.85).abs() < 1e-9 {
                    write!(w, " {:.2} % |", m.lane_speed_over_set_pct)?;
                }
            }
            writeln!(
                w,
                " {:.4} / {:.4} / {:.4} |",
                at(ms, i025) / 100.0 * 0.25,
                at(ms, i085) / 100.0 * 0.85,
                at(ms, i100) / 100.0
            )?;
        }
        writeln!(w)?;

        // The transient behind it, from the shipped seed-0.85 run.
        let (trace085, m085) = traced(seed085)?;
        let peak = trace085
            .plant
            .iter()
            .filter(|p| p.t_s < 600.0)
            .max_by(|a, b| a.v.total_cmp(&b.v))
            .context("seed-0.85 left no plant samples")?;
        let window = (peak.t_s - 14.0, peak.t_s + 6.0);
        let ticks = ticks_in(&trace085, window.0, window.1);
        let t0 = peak.t_s;
        let (file, link) = self.plot("overshoot-transient.png");
        panels_png(
            &file,
            "seed-0.85: where the speed goes over 0.85 m/s (time 0 = the largest speed of the first 600 s)",
            "time from the peak [s]",
            &[
                Panel {
                    y_label: "speed [m/s]".to_owned(),
                    series: vec![
                        plant_series("robot speed (plant)", &trace085, window, t0, |p| p.v),
                        tick_series("carrot speed", ticks, t0, |t| t.goal_v),
                        tick_series("v_cmd", ticks, t0, |t| t.v_cmd),
                    ],
                },
                Panel {
                    y_label: "longitudinal loop [m, m/s]".to_owned(),
                    series: vec![
                        tick_series("e_long [m]", ticks, t0, |t| t.e_long),
                        tick_series("P term [m/s]", ticks, t0, |t| t.p_long),
                        tick_series("D term [m/s]", ticks, t0, |t| t.d_long),
                    ],
                },
            ],
        )?;
        let e_peak = ticks
            .iter()
            .map(|t| t.e_long)
            .fold(f64::NEG_INFINITY, f64::max);
        let tail = ticks_in(&trace085, window.1 - 2.0, window.1);
        let e_steady = tail.iter().map(|t| t.e_long).sum::<f64>() / tail.len().max(1) as f64;
        // How much the overshoot in m/s changes from 0.25 to 1.0 m/s where the lanes overshoot.
        let spread = cases
            .iter()
            .zip(&per_case)
            .filter(|(c, ms)| c.tau_v.is_some() && at(ms, i100) / 100.0 > 0.001)
            .map(|(_, ms)| {
                let mps = [
                    at(ms, i025) / 100.0 * 0.25,
                    at(ms, i085) / 100.0 * 0.85,
                    at(ms, i100) / 100.0,
                ];
                let hi = mps.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let lo = mps.iter().copied().fold(f64::INFINITY, f64::min);
                hi / lo
            })
            .fold(1.0, f64::max);
        let carrot_at_peak = ticks
            .iter()
            .min_by(|a, b| (a.t_s - t0).abs().total_cmp(&(b.t_s - t0).abs()))
            .map_or(f64::NAN, |t| t.goal_v);
        writeln!(w, "![the overshoot transient of seed-0.85]({link})")?;
        writeln!(w)?;
        writeln!(
            w,
            "The mechanism, from the curves of the shipped seed-0.85 run: the robot's largest speed \
             in its first 600 s is {:.4} m/s at t = {:.2} s, while the carrot moves at {:.4} m/s. \
             tracking_pid has no velocity feedforward (upstream's is dead code), so the forward \
             command is the P and D of the distance to the carrot: the robot falls behind while the \
             carrot accelerates, to about v / `Kp_long` at the cruise speed ({:.3} m here). With the \
             base's speed lag and the latencies the robot's speed trails the command, so while the \
             carrot accelerates the error grows past that value (to {:.3} m), and the P term, \
             proportional to it, asks for more than the set speed when the carrot reaches it; the D \
             term adds `Kd_long` times the error's growth during the ramp. The size of this \
             overshoot in m/s is set by the acceleration transient (the carrot accelerates at \
             `target_x_acc` = {} m/s² whatever the set speed) and the delays, not by the set speed: \
             on every realistic plant that overshoots, the overshoot in m/s changes by a factor of at \
             most {:.2} from 0.25 to 1.0 m/s (the last column) while the speed quadruples, so in \
             percent it is largest at the slowest speed.",
            peak.v,
            peak.t_s,
            carrot_at_peak,
            e_steady,
            e_peak,
            seed085.settings.run.interp.target_x_acc,
            spread
        )?;
        writeln!(w)?;
        let reproducing: Vec<String> = cases
            .iter()
            .zip(&per_case)
            .filter(|(_, ms)| shows_seed_overshoot(at(ms, i025), at(ms, i085)))
            .map(|(c, _)| c.name())
            .collect();
        let larger_at_025 = per_case
            .iter()
            .filter(|ms| at(ms, i085) > 0.01)
            .all(|ms| at(ms, i025) >= at(ms, i085));
        let overshoot_verdict = if reproducing.is_empty() {
            format!(
                "**Not reproduced.** No plant of the {} studied shows the seed's pattern (over 1 % at \
                 0.85 m/s and less at 0.25 m/s){}",
                cases.len(),
                if larger_at_025 {
                    ": wherever the lanes overshoot at 0.85 m/s, they overshoot more, in percent, at \
                     0.25 m/s."
                } else {
                    "."
                }
            )
        } else {
            format!(
                "**Reproduced** (over 1 % at 0.85 m/s and less at 0.25 m/s) by: {}.",
                reproducing.join("; ")
            )
        };
        writeln!(w, "{overshoot_verdict}")?;
        writeln!(w)?;
        Ok(Overshoot {
            runs,
            verdict: overshoot_verdict,
            reproducing,
            target_x_acc: seed085.settings.run.interp.target_x_acc,
            trace085,
            m085,
        })
    }

    /// Section 2: reversing in the turns, its mechanism, and the settings it depends on.
    fn reversing(&self, w: &mut String, overshoot: &Overshoot) -> Result<Reversing> {
        writeln!(w, "## 2. Reversing in the turns")?;
        writeln!(w)?;
        let (seed025, seed085) = (&self.seed025, &self.seed085);
        let (trace025, m025) = traced(seed025)?;
        let turn = *first_turn(&trace025, 10.0).context("seed-0.25 has no in-place turn")?;
        let l = seed025.settings.run.controller.pid.l;
        let window = (turn.start_s - 3.0, turn.start_s + turn.duration_s + 3.0);
        let ticks = ticks_in(&trace025, window.0, window.1);
        let t0 = turn.start_s;
        let (file, link) = self.plot("reversing-turn.png");
        panels_png(
            &file,
            &format!(
                "seed-0.25: the first in-place turn after the first lane ({:.1} deg, time 0 = its start)",
                turn.yaw_change_rad.to_degrees()
            ),
            "time from the turn's start [s]",
            &[
                Panel {
                    y_label: "speed [m/s]".to_owned(),
                    series: vec![
                        plant_series("robot speed (plant)", &trace025, window, t0, |p| p.v),
                        tick_series("v_cmd", ticks, t0, |t| t.v_cmd),
                    ],
                },
                Panel {
                    y_label: "longitudinal error [m]".to_owned(),
                    series: vec![
                        tick_series("e_long", ticks, t0, |t| t.e_long),
                        tick_series("-l (1 - cos(goal yaw - yaw))", ticks, t0, |t| {
                            long_error_parts(t, l).1
                        }),
                        tick_series("goal base_link ahead of base_link", ticks, t0, |t| {
                            long_error_parts(t, l).0
                        }),
                    ],
                },
                Panel {
                    y_label: "heading [rad]".to_owned(),
                    series: vec![tick_series("goal yaw - yaw", ticks, t0, |t| {
                        normalize_angle(t.world_from_goal.yaw - t.world_from_robot_feedback.yaw)
                    })],
                },
            ],
        )?;
        let min_v = trace025
            .plant
            .iter()
            .filter(|p| p.t_s >= window.0 && p.t_s <= window.1)
            .map(|p| p.v)
            .fold(f64::INFINITY, f64::min);
        let lag = ticks
            .iter()
            .map(|t| normalize_angle(t.world_from_goal.yaw - t.world_from_robot_feedback.yaw).abs())
            .fold(0.0, f64::max);
        let parts: Vec<(f64, f64, f64)> = ticks
            .iter()
            .map(|t| {
                let (offset, geometric) = long_error_parts(t, l);
                (t.t_s - t0, offset, geometric)
            })
            .collect();
        let overrun = parts.iter().map(|p| -p.1).fold(0.0, f64::max);
        let backed_up = parts
            .iter()
            .filter(|p| p.0 > 0.0 && p.0 < turn.duration_s)
            .map(|p| p.1)
            .fold(0.0, f64::max);
        let deepest = parts.iter().map(|p| p.2).fold(0.0, f64::min);
        writeln!(w, "![the first turn of seed-0.25]({link})")?;
        writeln!(w)?;
        writeln!(
            w,
            "The mechanism, from the curves of the shipped seed-0.25 run ({} reversals, {} of them in \
             turns, {:.2} m driven backwards in all). With `track_base_link` the controller chases a \
             goal point `l` ahead of the carrot with a control point `l` ahead of the robot, so the \
             longitudinal error is the carrot's base_link ahead of the robot's plus \
             `-l (1 - cos(goal yaw - yaw))` (the two curves add up to `e_long`, a test checks it). In \
             an in-place turn the carrot only rotates; the robot's heading lags it (here by up to \
             {:.3} rad, about `target_yaw_vel` / `Kp_ang` plus the base's lag), the second term goes \
             negative (to {:.4} m) and the longitudinal loop backs the robot up (down to {:.4} m/s \
             in this turn), until the robot's base_link is {:.4} m behind the carrot's. The reversal \
             starts before the rotation: the robot runs past the carrot that stopped at the lane's \
             end by up to {:.4} m (the speed lag and the latencies again) and the loop pulls it \
             back.",
            m025.reversing_events,
            m025.reversing_in_turns,
            m025.reversing_distance_m,
            lag,
            deepest,
            min_v,
            backed_up,
            overrun
        )?;
        writeln!(w)?;

        // The sweeps: l, target_yaw_vel, Kp_ang, Kp_long at both speeds.
        let sweeps: [(&str, &str, Vec<f64>); 4] = [
            (
                "controller.l",
                "m",
                (1..=10).map(|i| f64::from(i) / 10.0).collect(),
            ),
            (
                "interpolator.target_yaw_vel",
                "rad/s",
                (1..=10).map(|i| f64::from(i) / 10.0).collect(),
            ),
            (
                "controller.Kp_ang",
                "1/s",
                (1..=10).map(|i| f64::from(i) / 2.0).collect(),
            ),
            (
                "controller.Kp_long",
                "1/s",
                (1..=10).map(|i| f64::from(i) * 0.3).collect(),
            ),
        ];
        let bases = [("seed-0.25", seed025), ("seed-0.85", seed085)];
        writeln!(
            w,
            "Reversing against `l`, `target_yaw_vel` and the two gains the mechanism names, each \
             varied alone from both seed presets:"
        )?;
        writeln!(w)?;
        let mut summary = Vec::new();
        for (key, unit, values) in &sweeps {
            let mut presets = Vec::new();
            for (_, base) in &bases {
                for v in values {
                    presets.push(with(base, &[format!("{key}={v}")])?);
                }
            }
            let swept = metrics_of(&presets, key)?;
            let halves: Vec<&[Metrics]> = swept.chunks(values.len()).collect();
            let series = |f: fn(&Metrics) -> f64| -> Vec<Series> {
                bases
                    .iter()
                    .zip(&halves)
                    .map(|((name, _), ms)| Series {
                        name: (*name).to_owned(),
                        points: values
                            .iter()
                            .zip(ms.iter())
                            .map(|(v, m)| (*v, f(m)))
                            .collect(),
                    })
                    .collect()
            };
            let short = key.split('.').nth(1).unwrap_or(key);
            let (file, link) = self.plot(&format!("reversing-vs-{short}.png"));
            panels_png(
                &file,
                &format!("Reversing against {key} (each seed preset, the rest as shipped)"),
                &format!("{key} [{unit}]"),
                &[
                    Panel {
                        y_label: "reversing_distance_m [m]".to_owned(),
                        series: series(|m| m.reversing_distance_m),
                    },
                    Panel {
                        y_label: "reversing_events".to_owned(),
                        series: series(|m| m.reversing_events as f64),
                    },
                ],
            )?;
            writeln!(w, "![reversing against {key}]({link})")?;
            writeln!(w)?;
            for ((name, _), ms) in bases.iter().zip(&halves) {
                let none: Vec<String> = values
                    .iter()
                    .zip(ms.iter())
                    .filter(|(_, m)| m.reversing_events == 0)
                    .map(|(v, _)| format!("{v}"))
                    .collect();
                summary.push(format!(
                    "| `{key}` | {name} | {:.3} .. {:.3} m | {} .. {} | {} |",
                    ms.iter()
                        .map(|m| m.reversing_distance_m)
                        .fold(f64::INFINITY, f64::min),
                    ms.iter()
                        .map(|m| m.reversing_distance_m)
                        .fold(0.0, f64::max),
                    ms.iter()
                        .map(|m| m.reversing_events)
                        .min()
                        .context("a sweep without values")?,
                    ms.iter()
                        .map(|m| m.reversing_events)
                        .max()
                        .context("a sweep without values")?,
                    if none.is_empty() {
                        "none".to_owned()
                    } else {
                        none.join(", ")
                    }
                ));
            }
        }
        // The switches: track_base_link and the coupling.
        let switches = [
            ("as shipped", vec![]),
            (
                "track_base_link = false",
                vec!["controller.track_base_link=false".to_owned()],
            ),
            (
                "coupling_ang_long = true (0.06 .. 0.25 rad)",
                vec!["controller.coupling_ang_long=true".to_owned()],
            ),
        ];
        let mut presets = Vec::new();
        for (_, base) in &bases {
            for (_, settings) in &switches {
                presets.push(with(base, settings)?);
            }
        }
        let bar = progress(presets.len() as u64, "switches");
        let switched: Vec<(Trace, Metrics)> = presets
            .par_iter()
            .map(|p| {
                let out = traced(p);
                bar.inc(1);
                out
            })
            .collect::<Result<_>>()?;
        bar.finish_and_clear();
        table_header(
            w,
            &[
                "key",
                "from",
                "reversing distance",
                "reversals",
                "values without reversing",
            ],
        )?;
        for line in &summary {
            writeln!(w, "{line}")?;
        }
        writeln!(w)?;
        table_header(
            w,
            &[
                "setting",
                "preset",
                "reversals",
                "in turns",
                "reversing distance [m]",
                "reversing time [s]",
                "floor coverage [%]",
                "lane deviation rms [m]",
                "the run",
            ],
        )?;
        for (b, (name, _)) in bases.iter().enumerate() {
            for (s, (what, _)) in switches.iter().enumerate() {
                let (trace, m) = &switched[b * switches.len() + s];
                let outcome = match &trace.diverged {
                    Some(d) => format!("diverged at {:.2} s: {}", d.t_s, d.reason),
                    None if m.completed => format!("completed in {:.1} s", m.completion_time_s),
                    None => "stopped at max_time".to_owned(),
                };
                writeln!(
                    w,
                    "| {what} | {name} | {} | {} | {:.3} | {:.1} | {:.2} | {:.4} | {outcome} |",
                    m.reversing_events,
                    m.reversing_in_turns,
                    m.reversing_distance_m,
                    m.reversing_time_s,
                    m.floor_coverage_pct,
                    m.lane_deviation_rms_m
                )?;
            }
        }
        writeln!(w)?;
        let (runs, m085) = (&overshoot.runs, &overshoot.m085);
        let both = m025.reversing_in_turns > 0 && m085.reversing_in_turns > 0;
        writeln!(
            w,
            "{} At 0.25 m/s the robot reverses in {} of {} turns (as the seed saw); at 0.85 m/s in \
             {} of {}, which the seed did not report: the reversal does not depend on the lane \
             speed, because the turn is a rotation in place whatever the set speed; of the {} runs \
             of section 1 (every set speed and plant), {} reverse in their turns. Without \
             `track_base_link` (carrot mode) the goal's yaw is ignored and the rotation sections are \
             a pause, so the turn's reversal goes; but these presets start the robot 0.25 m from the \
             map's edge facing away from the first lane, and in carrot mode it swings round through \
             that edge and leaves the map (the last column). The coupling scales the forward command down while the heading error is \
             large, which shortens the reversals but does not remove them.",
            if both {
                "**Reproduced, at both speeds.**"
            } else {
                "**Not reproduced at both speeds.**"
            },
            m025.reversing_in_turns,
            m025.turns,
            m085.reversing_in_turns,
            m085.turns,
            runs.len(),
            runs.iter().filter(|m| m.reversing_in_turns > 0).count()
        )?;
        writeln!(w)?;
        Ok(Reversing {
            trace025,
            m025,
            turn,
        })
    }

    /// Section 3: the turns at 0.25 m/s against 0.85 m/s, and on the tuned presets.
    fn turns(
        &self,
        w: &mut String,
        overshoot: &Overshoot,
        reversing: &Reversing,
        searched: &[(Family, Searched)],
    ) -> Result<Turns> {
        // 3. Turn smoothness at 0.25 against 0.85.
        writeln!(w, "## 3. The turns at 0.25 m/s against 0.85 m/s")?;
        writeln!(w)?;
        let (trace085, m085) = (&overshoot.trace085, &overshoot.m085);
        let (trace025, m025, turn) = (&reversing.trace025, &reversing.m025, &reversing.turn);
        let turn085 = first_turn(trace085, 10.0).context("seed-0.85 has no in-place turn")?;
        let (trace_t025, mt025) = traced(&self.tuned025)?;
        let (trace_t085, mt085) = traced(&self.tuned085)?;
        let turn_series = |name: &str, trace: &Trace, turn: &SectionRecord| {
            let window = (turn.start_s - 2.0, turn.start_s + turn.duration_s + 4.0);
            plant_series(name, trace, window, turn.start_s, |p| p.w)
        };
        let w025 = turn_series("seed-0.25", trace025, turn);
        let w085 = turn_series("seed-0.85", trace085, turn085);
        let difference = largest_difference(&w025.points, &w085.points);
        let carrot_ticks = ticks_in(
            trace025,
            turn.start_s - 2.0,
            turn.start_s + turn.duration_s + 4.0,
        );
        let carrot_w = tick_series("carrot yaw rate", carrot_ticks, turn.start_s, |t| t.goal_w);
        let tw025 = first_turn(&trace_t025, 10.0)
            .map(|t| turn_series("seed-0.25-tuned", &trace_t025, t))
            .context("seed-0.25-tuned has no in-place turn")?;
        let tw085 = first_turn(&trace_t085, 10.0)
            .map(|t| turn_series("seed-0.85-tuned", &trace_t085, t))
            .context("seed-0.85-tuned has no in-place turn")?;
        let (file, link) = self.plot("turn-yaw-rate.png");
        panels_png(
            &file,
            "The yaw rate through the first in-place turn after the first lane (time 0 = its start)",
            "time from the turn's start [s]",
            &[
                Panel {
                    y_label: "yaw rate [rad/s]".to_owned(),
                    series: vec![w025, w085, carrot_w.clone()],
                },
                Panel {
                    y_label: "yaw rate, tuned presets [rad/s]".to_owned(),
                    series: vec![tw025, tw085, carrot_w],
                },
            ],
        )?;
        writeln!(w, "![the yaw rate in a turn at both speeds]({link})")?;
        writeln!(w)?;
        table_header(
            w,
            &[
                "metric",
                "seed-0.25",
                "seed-0.85",
                "seed-0.25-tuned",
                "seed-0.85-tuned",
            ],
        )?;
        let rows: [MetricRow; 7] = [
            (MetricKey::turn_overshoot_max_rad, |m| {
                format!("{:.4} rad", m.turn_overshoot_max_rad)
            }),
            (MetricKey::turn_rate_reversals_mean, |m| {
                format!("{:.4}", m.turn_rate_reversals_mean)
            }),
            (MetricKey::turn_settle_excess_mean_s, |m| {
                format!("{:.3} s", m.turn_settle_excess_mean_s)
            }),
            (MetricKey::turn_drift_mean_m, |m| {
                format!("{:.4} m", m.turn_drift_mean_m)
            }),
            (MetricKey::turns_unsettled, |m| {
                format!("{} of {}", m.turns_unsettled, m.turns)
            }),
            (MetricKey::angular_jerk_rms_radps3, |m| {
                format!("{:.4} rad/s³", m.angular_jerk_rms_radps3)
            }),
            (MetricKey::jerk_rms_mps3, |m| {
                format!("{:.4} m/s³", m.jerk_rms_mps3)
            }),
        ];
        for (key, f) in rows {
            writeln!(
                w,
                "| `{key}` | {} | {} | {} | {} |",
                f(m025),
                f(m085),
                f(&mt025),
                f(&mt085)
            )?;
        }
        writeln!(w)?;
        let same_turns = difference < 0.01;
        // The text quotes the interpolator's yaw settings and the heading gain of both presets.
        let yaw = self.seed025.settings.run.interp;
        let (other, kp) = (
            self.seed085.settings.run.interp,
            self.seed085.settings.run.controller.pid.ang.kp,
        );
        anyhow::ensure!(
            (yaw.target_yaw_vel, yaw.target_yaw_acc)
                == (other.target_yaw_vel, other.target_yaw_acc)
                && kp == self.seed025.settings.run.controller.pid.ang.kp,
            "the seed presets differ in target_yaw_vel, target_yaw_acc or Kp_ang: the turns' text \
             assumes they do not"
        );
        writeln!(
            w,
            "{} The yaw rate of the two runs through their first in-place turn differs by at most \
             {difference:.4} rad/s at the same time after the turn's start (10 ms samples). The \
             interpolator turns the carrot with `target_yaw_vel` and `target_yaw_acc` alone ({} rad/s \
             and {} rad/s² in both presets) and the carrot stops at the lane's end before it turns, so \
             the turn does not know the lane speed. The heading loop's own lag (`Kp_ang` = {}) makes \
             every turn settle {:.2} s (0.25 m/s) and {:.2} s (0.85 m/s) after the carrot on average. \
             Where the faster run differs is on the lanes (its jerk) and in how far behind the carrot \
             it arrives at a lane's end. The same turn on section 1's new plants (the tightest wheel \
             budget, and the search's best plants) follows.",
            if same_turns {
                "**Not reproduced: the turns are the same at both speeds.**"
            } else {
                "**The turns differ between the speeds.**"
            },
            yaw.target_yaw_vel,
            yaw.target_yaw_acc,
            self.seed025.settings.run.controller.pid.ang.kp,
            m025.turn_settle_excess_mean_s,
            m085.turn_settle_excess_mean_s
        )?;
        writeln!(w)?;
        // The turns on section 1's new plants: the tightest wheel budget and the search's best.
        let plants = mechanisms::turn_plants(searched);
        let mut panels = Vec::new();
        let mut lines = Vec::new();
        let mut new_differ = Vec::new();
        for plant in &plants {
            let (a, b, ma, mb) = self.turn_of(plant)?;
            let difference = largest_difference(&a.points, &b.points);
            if difference >= 0.01 {
                new_differ.push(plant.name.clone());
            }
            lines.push(format!(
                "| {} | {difference:.4} rad/s | {:.3} / {:.3} s | {:.4} / {:.4} | {:.4} / {:.4} rad/s³ |",
                plant.name,
                ma.turn_settle_excess_mean_s,
                mb.turn_settle_excess_mean_s,
                ma.turn_rate_reversals_mean,
                mb.turn_rate_reversals_mean,
                ma.angular_jerk_rms_radps3,
                mb.angular_jerk_rms_radps3
            ));
            panels.push(Panel {
                y_label: format!("{} [rad/s]", plant.name),
                series: vec![a, b],
            });
        }
        let (file, link) = self.plot("turn-yaw-rate-new-plants.png");
        panels_png(
            &file,
            &format!(
                "The yaw rate through the first in-place turn on section 1's new plants ({} s runs, time 0 = its start)",
                mechanisms::SHORT_RUN_S
            ),
            "time from the turn's start [s]",
            &panels,
        )?;
        writeln!(w, "![the yaw rate in a turn on the new plants]({link})")?;
        writeln!(w)?;
        table_header(
            w,
            &[
                "plant",
                "yaw rate 0.25 vs 0.85, largest difference",
                "`turn_settle_excess_mean_s` 0.25 / 0.85",
                "`turn_rate_reversals_mean` 0.25 / 0.85",
                "`angular_jerk_rms_radps3` 0.25 / 0.85",
            ],
        )?;
        for line in &lines {
            writeln!(w, "{line}")?;
        }
        writeln!(w)?;
        writeln!(
            w,
            "{} (the first {} s of each run; the metrics over those runs). The turn starts when \
             the carrot has stopped at the lane's end, so a plant makes the turn depend on the lane \
             speed only through the state the robot arrives in.",
            if new_differ.is_empty() {
                "On section 1's new plants too the first turn is the same at both speeds, to 0.01 \
                 rad/s: a heading less smooth at 0.85 m/s needs a turn that starts while the robot \
                 still moves (a carrot that does not stop at the lane's end, or a path with arcs \
                 instead of in-place turns), which covtune's lanes and interpolator do not have"
                    .to_owned()
            } else {
                format!(
                    "On {} the first turn differs between the speeds by 0.01 rad/s or more",
                    new_differ.join(" and ")
                )
            },
            mechanisms::SHORT_RUN_S
        )?;
        writeln!(w)?;
        Ok(Turns {
            same: same_turns && new_differ.is_empty(),
            new_differ,
            mt025,
            mt085,
        })
    }

    /// Section 4: what reproduces the seed, and what does not.
    fn verdict(
        &self,
        w: &mut String,
        overshoot: &Overshoot,
        reversing: &Reversing,
        turns: &Turns,
    ) -> Result<()> {
        // 4. What it comes to.
        let (runs, m025, m085) = (&overshoot.runs, &reversing.m025, &overshoot.m085);
        let (mt025, mt085) = (&turns.mt025, &turns.mt085);
        writeln!(w, "## 4. What reproduces the seed, and what does not")?;
        writeln!(w)?;
        writeln!(
            w,
            "- *Reversing in the turns* (seen at 0.25 m/s): reproduced, in {} of the {} runs of \
             section 1 and at both seed speeds; it is the geometry of `track_base_link` in-place turns (section 2) plus \
             the overrun where the carrot stops, not a property of 0.25 m/s.",
            runs.iter().filter(|m| m.reversing_in_turns > 0).count(),
            runs.len()
        )?;
        writeln!(
            w,
            "- *The speed over the set value at 0.85 m/s, little at 0.25 m/s*: {}",
            overshoot.verdict.replace("**", "")
        )?;
        writeln!(
            w,
            "- *Turns less smooth at 0.85 m/s*: {}",
            if turns.same {
                "not reproduced: the simulated turns are the same at both speeds, on the seed's \
                 plant and on section 1's new ones (section 3)."
                    .to_owned()
            } else if turns.new_differ.is_empty() {
                "the turns differ between the speeds (section 3).".to_owned()
            } else {
                format!(
                    "the turns differ between the speeds on {} (section 3).",
                    turns.new_differ.join(", ")
                )
            }
        )?;
        writeln!(
            w,
            "- *The fix*: `presets/seed-0.85-tuned.toml` and `presets/seed-0.25-tuned.toml` (found by \
             `covtune tune`, the command in their comments) have {} and {} reversals, {:.2} % and \
             {:.2} % lane overshoot, {:.2} % and {:.2} % floor coverage (the twins: {:.2} % and \
             {:.2} %), in {:.1} s and {:.1} s (the twins: {:.1} s and {:.1} s).",
            mt085.reversing_events,
            mt025.reversing_events,
            mt085.lane_speed_over_set_pct,
            mt025.lane_speed_over_set_pct,
            mt085.floor_coverage_pct,
            mt025.floor_coverage_pct,
            m085.floor_coverage_pct,
            m025.floor_coverage_pct,
            mt085.completion_time_s,
            mt025.completion_time_s,
            m085.completion_time_s,
            m025.completion_time_s
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_speeds_run_from_025_to_1_in_steps_of_005_and_hit_085_exactly() {
        let v = set_speeds();
        assert_eq!(v.len(), 16);
        assert_eq!(v[0], 0.25);
        assert_eq!(v[15], 1.0);
        assert_eq!(v[12], 0.85);
        assert!(v.windows(2).all(|p| (p[1] - p[0] - 0.05).abs() < 1e-12));
    }

    #[test]
    fn the_seed_overshoot_pattern_needs_more_than_1_pct_at_085_and_less_at_025() {
        assert!(shows_seed_overshoot(0.2, 3.0));
        assert!(!shows_seed_overshoot(7.4, 2.1), "larger at 0.25");
        assert!(!shows_seed_overshoot(0.0, 0.9), "too small at 0.85");
        assert!(!shows_seed_overshoot(3.0, 3.0), "not less at 0.25");
    }

    #[test]
    fn long_error_parts_add_up_to_the_controllers_e_long_through_a_turn() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("presets/seed-0.25.toml");
        let preset = with(
            &Preset::load(&path).unwrap(),
            &["sim.max_time=140".to_owned()],
        )
        .unwrap();
        let (trace, _) = traced(&preset).unwrap();
        let turn = first_turn(&trace, 10.0).unwrap();
        let ticks = ticks_in(&trace, turn.start_s - 3.0, turn.start_s + turn.duration_s);
        assert!(ticks.len() > 50);
        let mut geometric_seen = 0.0f64;
        for t in ticks {
            let (offset, geometric) = long_error_parts(t, 0.5);
            assert!((offset + geometric - t.e_long).abs() < 1e-9, "{t:?}");
            geometric_seen = geometric_seen.min(geometric);
        }
        // The turn does make the heading term negative.
        assert!(geometric_seen < -0.005, "{geometric_seen}");
    }

    #[test]
    fn long_error_parts_of_a_hand_placed_goal() {
        use covtune_core::geom::Pose2;
        // Robot at the origin facing +x; carrot at (1, 0.5) facing 60 deg; l = 0.5: the goal
        // point is (1.25, 0.933), the control point (0.5, 0), so e_long = 0.75 = 1 - 0.25.
        let tick = TickRecord {
            world_from_robot_feedback: Pose2 {
                x: 0.0,
                y: 0.0,
                yaw: 0.0,
            },
            world_from_goal: Pose2 {
                x: 1.0,
                y: 0.5,
                yaw: std::f64::consts::FRAC_PI_3,
            },
            ..TickRecord::default()
        };
        let (offset, geometric) = long_error_parts(&tick, 0.5);
        assert!((offset - 1.0).abs() < 1e-12);
        assert!((geometric + 0.25).abs() < 1e-12);
    }

    #[test]
    fn largest_difference_compares_samples_in_order_over_the_shorter_curve() {
        let a = [(0.0, 1.0), (0.1, 2.0), (0.2, 3.0)];
        let b = [(5.0, 1.5), (5.1, 1.0)];
        assert_eq!(largest_difference(&a, &b), 1.0);
        assert_eq!(largest_difference(&a, &[]), 0.0);
    }
}
