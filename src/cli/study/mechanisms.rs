//! Section 1's second half: the mechanisms that could make the seed's overshoot (speed over the
//! set value at 0.85 m/s, little at 0.25 m/s), each one key varied on the plant it needs at both
//! seed speeds, and a search of the `realistic` and `diff_drive` plants within the ranges of
//! real cleaning robots for the plant that shows the seed's pattern most. The runs are the
//! first lanes of the hall only (`SHORT_RUN_S`): the overshoot is a lane's, and a lane of the
//! hall is as long at the start as later.

use std::fmt::Write as _;

use anyhow::{Context as _, Result};
use rayon::prelude::*;

use covtune_core::metrics::Metrics;
use covtune_core::metrics::path::is_turn;
use covtune_core::preset::Preset;
use covtune_core::trace::Trace;
use covtune_core::tune::{CMAES_SIGMA0, TunedKey, cmaes::Cmaes};

use super::{Study, shows_seed_overshoot, table_header, traced, with};
use crate::cli::progress;
use crate::plot::{Panel, Series, panels_png};

/// The simulated time of the mechanisms' and the search's runs \[s\]: two lanes of 28.75 m at
/// 0.25 m/s, seven at 0.85 m/s.
pub const SHORT_RUN_S: f64 = 300.0;

/// What one short run at a seed speed measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    /// `lane_speed_over_set_pct` of the plant's (true) speed \[%\].
    pub plant_pct: f64,
    /// The same of the commanded speed (`v_cmd`, what a `cmd_vel` plot shows) \[%\].
    pub cmd_pct: f64,
    /// Whether the run diverged (left the map or stopped being finite).
    pub diverged: bool,
    /// When it did \[s\].
    pub diverged_at_s: f64,
    /// Whether it diverged by leaving the map (rather than by a state that is not finite).
    pub left_map: bool,
}

/// The largest commanded forward speed while the carrot is on a lane section (a straight one
/// of at least `lane_min_m`, as the metrics' lanes) over `set_speed`, in percent of it (0 if
/// never over).
pub fn lane_cmd_over_set_pct(trace: &Trace, set_speed: f64, lane_min_m: f64) -> f64 {
    let mut best = 0.0f64;
    for tick in &trace.ticks {
        let k = trace.sections.partition_point(|s| s.start_s <= tick.t_s);
        let Some(section) = k.checked_sub(1).map(|i| &trace.sections[i]) else {
            continue;
        };
        let on_lane = !is_turn(section.length_m, section.yaw_change_rad)
            && section.length_m >= lane_min_m
            && tick.t_s <= section.start_s + section.duration_s;
        if on_lane && set_speed > 0.0 {
            best = best.max(100.0 * (tick.v_cmd - set_speed).max(0.0) / set_speed);
        }
    }
    best
}

/// Runs `preset` for [`SHORT_RUN_S`] and measures it.
fn measure(preset: &Preset) -> Result<Measured> {
    let short = with(preset, &[format!("sim.max_time={SHORT_RUN_S}")])?;
    let (trace, m) = traced(&short)?;
    Ok(measured(&short, &trace, &m))
}

fn measured(preset: &Preset, trace: &Trace, m: &Metrics) -> Measured {
    let s = &preset.settings;
    Measured {
        plant_pct: m.lane_speed_over_set_pct,
        cmd_pct: lane_cmd_over_set_pct(
            trace,
            s.run.interp.target_x_vel,
            4.0 * s.planner.tool_radius,
        ),
        diverged: m.diverged,
        diverged_at_s: m.diverged_at_s,
        left_map: trace
            .diverged
            .as_ref()
            .is_some_and(|d| d.reason.contains("left the map")),
    }
}

/// A candidate mechanism: one key varied on the plant it needs, from both seed presets.
pub struct Mechanism {
    /// Its plot's name, `mechanism-SLUG.png`.
    pub slug: &'static str,
    /// What it is, in the report's words.
    pub name: &'static str,
    /// The settings, on top of each seed preset, of the plant it needs.
    pub plant: &'static [&'static str],
    /// The key varied, `section.key`.
    pub key: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// Its values, in increasing order.
    pub values: &'static [f64],
    /// How it could make the seed's pattern, and what the plant settings are.
    pub why: &'static str,
}

/// The per-wheel base the wheel mechanisms run on: a commercial scrubber's wheel separation
/// (0.5 m, where turning takes the most budget), the seed's lag (`tau_wheel` = the seed's
/// `tau_v`) and acceleration, wheels that can do 1.2 m/s.
const WHEELS: &[&str] = &[
    "robot.model=diff_drive",
    "robot.wheel_separation=0.5",
    "robot.wheel_radius=0.1",
    "robot.tau_wheel=0.3",
    "robot.max_wheel_acc=1.0",
    "robot.max_wheel_speed=1.2",
];

/// The candidate mechanisms, in the report's order.
pub fn mechanisms() -> Vec<Mechanism> {
    vec![
        Mechanism {
            slug: "wheel-budget",
            name: "wheels sharing one speed budget near its limit",
            plant: WHEELS,
            key: "robot.max_wheel_speed",
            unit: "m/s",
            values: &[0.85, 0.9, 0.95, 1.0, 1.1, 1.2],
            why: "`diff_drive` with a scrubber's 0.5 m wheel separation: a lateral correction at 0.85 m/s \
                  takes wheel speed the lane needs, the robot falls behind, and the catch-up could \
                  exceed the set speed by what the budget leaves",
        },
        Mechanism {
            slug: "max-acc",
            name: "base acceleration limits below the P term's catch-up",
            plant: &[],
            key: "robot.max_acc",
            unit: "m/s²",
            values: &[0.1, 0.15, 0.18, 0.2, 0.22, 0.25, 0.3, 0.5, 1.0],
            why: "below the carrot's `target_x_acc` the robot falls behind the ramp by an amount \
                  that grows with the square of the set speed, and the P term then asks for \
                  more to catch up",
        },
        Mechanism {
            slug: "ki-long",
            name: "`Ki_long` winding up over a long lane",
            plant: &[],
            key: "controller.Ki_long",
            unit: "1/s²",
            values: &[0.0, 0.05, 0.1, 0.2, 0.5, 1.0],
            why: "the integral of the distance behind the carrot grows over the ramp and the \
                  lane (v / `Kp_long` behind at cruise), and unwinds past the set speed",
        },
        Mechanism {
            slug: "feedback-rate",
            name: "the pose feedback rate through the derivative term",
            plant: &[],
            key: "robot.feedback_rate",
            unit: "Hz",
            values: &[5.0, 10.0, 20.0, 50.0, 100.0],
            why: "between 10 Hz poses the robot moves 0.085 m at 0.85 m/s and 0.025 m at 0.25 m/s; \
                  the error steps by that much at each new pose and the D term (`Kd_long`) \
                  differentiates the steps",
        },
        Mechanism {
            slug: "feedback-latency",
            name: "the pose feedback latency",
            plant: &[],
            key: "robot.feedback_latency",
            unit: "s",
            values: &[0.0, 0.05, 0.1, 0.2, 0.3],
            why: "a late pose puts the robot further behind than it is by the distance it drives \
                  in the delay, which grows with the speed",
        },
        Mechanism {
            slug: "v-cmd",
            name: "the commanded speed (`v_cmd`) rather than the measured one",
            plant: &[],
            key: "robot.tau_v",
            unit: "s",
            values: &[0.05, 0.1, 0.2, 0.3, 0.45, 0.6],
            why: "a `cmd_vel` plot shows what the controller asks, which runs ahead of the \
                  base's speed by its lag; the second panel of every plot here is `v_cmd`'s \
                  overshoot, this one against the base's speed lag",
        },
        Mechanism {
            slug: "wheel-slip",
            name: "wheel slip",
            plant: WHEELS,
            key: "robot.wheel_slip",
            unit: "-",
            values: &[0.0, 0.01, 0.03, 0.05, 0.1],
            why: "on the same per-wheel base, the odometry counts the wheels while the robot moves \
                  with the floor: the wheels turn faster than the robot moves",
        },
        Mechanism {
            slug: "odom-noise",
            name: "odometry noise",
            plant: &[],
            key: "robot.odom_noise_lin",
            unit: "m/s",
            values: &[0.0, 0.005, 0.01, 0.02, 0.05],
            why: "white noise on the odometry's speed (seeded) moves the pose feedback, and the \
                  loops answer the noise with the base's real speed",
        },
    ]
}

/// A mechanism's runs: at each value, (0.25 m/s, 0.85 m/s).
pub struct MechanismRuns {
    /// At each of the mechanism's values, the run from seed-0.25 and from seed-0.85.
    pub runs: Vec<(Measured, Measured)>,
}

impl MechanismRuns {
    /// The values at which the seed's pattern shows.
    pub fn reproducing(&self, mechanism: &Mechanism) -> Vec<f64> {
        mechanism
            .values
            .iter()
            .zip(&self.runs)
            .filter(|(_, (a, b))| !a.diverged && !b.diverged)
            .filter(|(_, (a, b))| shows_seed_overshoot(a.plant_pct, b.plant_pct))
            .map(|(v, _)| *v)
            .collect()
    }
}

/// A search of one plant family: keys within ranges of real cleaning robots.
pub struct Family {
    /// Its name in the report.
    pub name: &'static str,
    /// The settings that make the family's plant, on top of each seed preset.
    pub plant: &'static [&'static str],
    /// The keys searched and their ranges (documented ranges of real bases).
    pub keys: &'static [(&'static str, f64, f64)],
}

/// The families whose keys stay within the ranges of real cleaning bases.
pub const IN_REAL_RANGES: [&str; 2] = ["realistic", "diff_drive"];

/// The forward acceleration limits of real cleaning bases (`RealisticParams::max_acc`'s
/// typical range; `robot/wheels.rs`' table has 0.5 to 1.5 m/s² per wheel) [m/s²].
pub const REAL_MAX_ACC: (f64, f64) = (0.5, 3.0);

/// The families searched (the pose feedback rate is not searched: a rate must have a
/// whole-microsecond period; its mechanism above runs it at 5 to 100 Hz). Ranges: `robot/wheels.rs`' table of home cleaners and
/// commercial scrubbers, `RealisticParams`' typical ranges, and localisation delays up to
/// 0.2 s.
pub fn families() -> Vec<Family> {
    vec![
        Family {
            name: "realistic",
            plant: &[],
            keys: &[
                ("robot.tau_v", 0.05, 0.3),
                ("robot.max_acc", REAL_MAX_ACC.0, REAL_MAX_ACC.1),
                ("robot.tau_w", 0.05, 0.3),
                ("robot.cmd_latency", 0.0, 0.2),
                ("robot.feedback_latency", 0.0, 0.2),
            ],
        },
        Family {
            name: "realistic, max_acc 0.1-0.3 m/s²",
            plant: &[],
            keys: &[
                ("robot.tau_v", 0.05, 0.3),
                ("robot.max_acc", 0.1, 0.3),
                ("robot.tau_w", 0.05, 0.3),
                ("robot.cmd_latency", 0.0, 0.2),
                ("robot.feedback_latency", 0.0, 0.2),
            ],
        },
        Family {
            name: "diff_drive",
            plant: WHEELS,
            keys: &[
                ("robot.max_wheel_speed", 0.85, 1.5),
                ("robot.max_wheel_acc", 0.5, 1.5),
                ("robot.tau_wheel", 0.03, 0.3),
                ("robot.wheel_separation", 0.23, 0.6),
                ("robot.wheel_slip", 0.0, 0.1),
                ("robot.cmd_latency", 0.0, 0.2),
                ("robot.feedback_latency", 0.0, 0.2),
            ],
        },
    ]
}

/// The seed pattern's cost of a plant, to minimise: `max(p025 - p085, 1 - p085)` of the lane
/// overshoots at 0.25 and 0.85 m/s in percent, below 0 exactly where the seed's pattern shows
/// (over 1 % at 0.85 m/s and less at 0.25 m/s; see [`shows_seed_overshoot`]), 1 where neither
/// speed overshoots; a run that diverged costs [`DIVERGED_COST`].
pub fn seed_pattern_cost(at025: &Measured, at085: &Measured) -> f64 {
    if at025.diverged || at085.diverged {
        DIVERGED_COST
    } else {
        (at025.plant_pct - at085.plant_pct).max(1.0 - at085.plant_pct)
    }
}

/// The cost of a plant whose run diverged at either speed.
pub const DIVERGED_COST: f64 = 100.0;

/// The evaluations of a family's search, in order, and the best one.
pub struct Searched {
    /// Each evaluation: the key values and the runs at both speeds.
    pub evals: Vec<(Vec<f64>, Measured, Measured)>,
    /// Index of the best (lowest cost) evaluation.
    pub best: usize,
}

impl Searched {
    /// How many of its plants show the seed's pattern (neither run diverged).
    pub fn with_pattern(&self) -> usize {
        self.evals
            .iter()
            .filter(|(_, a, b)| {
                !a.diverged && !b.diverged && shows_seed_overshoot(a.plant_pct, b.plant_pct)
            })
            .count()
    }
}

/// Evaluations of each family's search.
pub const SEARCH_BUDGET: usize = 40;

impl Study {
    /// The two seed presets with `settings`.
    fn both(&self, settings: &[String]) -> Result<[Preset; 2]> {
        Ok([
            with(&self.seed025, settings)?,
            with(&self.seed085, settings)?,
        ])
    }

    /// Section 1's mechanisms: each with its plot, its sentence, and the table.
    pub(super) fn mechanisms(&self, w: &mut String) -> Result<Vec<(Mechanism, MechanismRuns)>> {
        writeln!(w, "### The candidate mechanisms, each at 0.25 and 0.85 m/s")?;
        writeln!(w)?;
        writeln!(
            w,
            "Each mechanism is one key varied on the plant it needs, from both seed presets (the \
             rest as shipped), over the first {SHORT_RUN_S} s of the coverage (the first lanes of \
             the hall at each speed). The first panel of each plot is the plant's \
             `lane_speed_over_set_pct`, the second the same of the commanded speed `v_cmd` (the \
             largest `v_cmd` while the carrot is on a lane, over the set speed)."
        )?;
        writeln!(w)?;
        let all = mechanisms();
        let mut presets = Vec::new();
        for m in &all {
            let plant: Vec<String> = m.plant.iter().map(|s| (*s).to_owned()).collect();
            for v in m.values {
                let mut settings = plant.clone();
                settings.push(format!("{}={v}", m.key));
                presets.extend(self.both(&settings)?);
            }
        }
        let bar = progress(presets.len() as u64, "mechanisms");
        let measured: Vec<Measured> = presets
            .par_iter()
            .map(|p| {
                let out = measure(p);
                bar.inc(1);
                out
            })
            .collect::<Result<_>>()?;
        bar.finish_and_clear();
        let mut out = Vec::new();
        let mut k = 0;
        let mut rows = Vec::new();
        for m in all {
            let runs: Vec<(Measured, Measured)> = (0..m.values.len())
                .map(|i| (measured[k + 2 * i], measured[k + 2 * i + 1]))
                .collect();
            k += 2 * m.values.len();
            let runs = MechanismRuns { runs };
            let series = |f: fn(&Measured) -> f64| -> Vec<Series> {
                ["seed-0.25", "seed-0.85"]
                    .iter()
                    .enumerate()
                    .map(|(s, name)| Series {
                        name: (*name).to_owned(),
                        points: m
                            .values
                            .iter()
                            .zip(&runs.runs)
                            .map(|(v, r)| (*v, f(if s == 0 { &r.0 } else { &r.1 })))
                            .collect(),
                    })
                    .collect()
            };
            let (file, link) = self.plot(&format!("mechanism-{}.png", m.slug));
            panels_png(
                &file,
                &format!(
                    "{}: lane overshoot against {}",
                    m.name.replace('`', ""),
                    m.key
                ),
                &format!("{} [{}]", m.key, m.unit),
                &[
                    Panel {
                        y_label: "plant lane_speed_over_set_pct [%]".to_owned(),
                        series: series(|r| r.plant_pct),
                    },
                    Panel {
                        y_label: "v_cmd on lanes over set [%]".to_owned(),
                        series: series(|r| r.cmd_pct),
                    },
                ],
            )?;
            writeln!(w, "**{}** ({}).", capitalised(m.name), m.why)?;
            writeln!(w)?;
            writeln!(w, "![{}]({link})", m.name.replace('`', ""))?;
            writeln!(w)?;
            let span = |pick: fn(&(Measured, Measured)) -> &Measured| -> String {
                let kept: Vec<(f64, &Measured)> = m
                    .values
                    .iter()
                    .zip(&runs.runs)
                    .map(|(v, r)| (*v, pick(r)))
                    .filter(|(_, r)| !r.diverged)
                    .collect();
                let diverged: Vec<String> = m
                    .values
                    .iter()
                    .zip(&runs.runs)
                    .filter(|(_, r)| pick(r).diverged)
                    .map(|(v, r)| {
                        let r = pick(r);
                        let how = if r.left_map {
                            "the robot left the map"
                        } else {
                            "its state stopped being finite"
                        };
                        format!("{v} ({how} at {:.1} s)", r.diverged_at_s)
                    })
                    .collect();
                let gone = if diverged.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; the run diverged at {} = {}",
                        short(m.key),
                        diverged.join(", ")
                    )
                };
                let (Some(first), Some(last)) = (kept.first(), kept.last()) else {
                    return format!("nowhere: every run diverged{gone}");
                };
                let (lo, hi) = kept
                    .iter()
                    .map(|(_, r)| r.plant_pct)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                        (a.min(v), b.max(v))
                    });
                format!(
                    "{:.2} % at {} = {} and {:.2} % at {} (between {:.2} and {:.2} % over the \
                     runs that stayed on the map; `v_cmd` {:.2} % and {:.2} %){gone}",
                    first.1.plant_pct,
                    short(m.key),
                    first.0,
                    last.1.plant_pct,
                    last.0,
                    lo,
                    hi,
                    first.1.cmd_pct,
                    last.1.cmd_pct,
                )
            };
            let reproducing = runs.reproducing(&m);
            writeln!(
                w,
                "At 0.25 m/s the lanes overshoot {}. At 0.85 m/s: {}. {}",
                span(|r| &r.0),
                span(|r| &r.1),
                if reproducing.is_empty() {
                    "The seed's pattern (over 1 % at 0.85 m/s, less at 0.25 m/s) shows at no value."
                        .to_owned()
                } else {
                    format!(
                        "The seed's pattern (over 1 % at 0.85 m/s, less at 0.25 m/s) shows at {} = {}.",
                        short(m.key),
                        reproducing
                            .iter()
                            .map(|v| v.to_string())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                }
            )?;
            writeln!(w)?;
            for (v, (a, b)) in m.values.iter().zip(&runs.runs) {
                rows.push(format!(
                    "| {} | `{}` = {v} | {:.2} % | {:.2} % | {:.2} % | {:.2} % | {} |",
                    m.name,
                    m.key,
                    a.plant_pct,
                    b.plant_pct,
                    a.cmd_pct,
                    b.cmd_pct,
                    if a.diverged || b.diverged {
                        "diverged"
                    } else if shows_seed_overshoot(a.plant_pct, b.plant_pct) {
                        "yes"
                    } else {
                        "no"
                    }
                ));
            }
            out.push((m, runs));
        }
        table_header(
            w,
            &[
                "mechanism",
                "setting",
                "plant 0.25 m/s",
                "plant 0.85 m/s",
                "v_cmd 0.25 m/s",
                "v_cmd 0.85 m/s",
                "seed's pattern",
            ],
        )?;
        for row in rows {
            writeln!(w, "{row}")?;
        }
        writeln!(w)?;
        Ok(out)
    }

    /// Section 1's search: each family's CMA-ES (covtune tune's engine) over its keys within
    /// the ranges of real bases, on the seed pattern's cost.
    pub(super) fn search(&self, w: &mut String) -> Result<Vec<(Family, Searched)>> {
        writeln!(w, "### A search over the plants")?;
        writeln!(w)?;
        let mut out = Vec::new();
        for family in families() {
            let keys: Vec<TunedKey> = family
                .keys
                .iter()
                .map(|(k, lo, hi)| Ok(TunedKey::parse(k)?.within(*lo, *hi)?))
                .collect::<Result<_>>()?;
            let plant: Vec<String> = family.plant.iter().map(|s| (*s).to_owned()).collect();
            let [base025, base085] = self.both(&plant)?;
            // The search starts at the seed's own plant (clamped into the ranges).
            let u0: Vec<f64> = keys
                .iter()
                .map(|k| match base085.value(k.param) {
                    covtune_core::preset::Value::Float(v) => k.coordinate(v),
                    _ => 0.5,
                })
                .collect();
            let run = |u: &[f64]| -> Result<(Vec<f64>, Measured, Measured)> {
                let values: Vec<f64> = keys.iter().zip(u).map(|(k, &x)| k.value(x)).collect();
                let settings: Vec<String> = family
                    .keys
                    .iter()
                    .zip(&values)
                    .map(|((k, _, _), v)| format!("{k}={v}"))
                    .collect();
                let a = measure(&with(&base025, &settings)?)?;
                let b = measure(&with(&base085, &settings)?)?;
                Ok((values, a, b))
            };
            let bar = progress(SEARCH_BUDGET as u64, family.name);
            let mut es = Cmaes::new(&u0, CMAES_SIGMA0, 28);
            let mut evals = vec![run(&u0)?];
            bar.inc(1);
            while evals.len() < SEARCH_BUDGET {
                let points = es.ask();
                let count = points.len().min(SEARCH_BUDGET - evals.len());
                let done: Vec<(Vec<f64>, Measured, Measured)> = points[..count]
                    .par_iter()
                    .map(|u| {
                        let out = run(u);
                        bar.inc(1);
                        out
                    })
                    .collect::<Result<_>>()?;
                let costs: Vec<f64> = points
                    .iter()
                    .zip(&done)
                    .map(|(u, (_, a, b))| {
                        let outside: f64 = u.iter().map(|&x| (x - x.clamp(0.0, 1.0)).powi(2)).sum();
                        seed_pattern_cost(a, b) + 1e4 * outside
                    })
                    .collect();
                evals.extend(done);
                if count < points.len() {
                    break;
                }
                es.tell(&points, &costs);
            }
            bar.finish_and_clear();
            let best = (0..evals.len())
                .min_by(|&i, &j| {
                    seed_pattern_cost(&evals[i].1, &evals[i].2)
                        .total_cmp(&seed_pattern_cost(&evals[j].1, &evals[j].2))
                })
                .context("a search without evaluations")?;
            out.push((family, Searched { evals, best }));
        }
        writeln!(
            w,
            "covtune tune's engine (its CMA-ES, seeded, from the seed's own plant) over the plant \
             keys of each family within the ranges of real cleaning robots (`robot/wheels.rs`' \
             table of home cleaners and scrubbers, the realistic plant's typical ranges, \
             localisation delays up to 0.2 s), {SEARCH_BUDGET} plants per family, each run at \
             both seed speeds for {SHORT_RUN_S} s, minimising `max(p025 - p085, 1 - p085)` of \
             the lane overshoots in percent (below 0 exactly where the seed's pattern shows, 1 \
             where neither speed overshoots; {DIVERGED_COST} for a run that diverged). The third \
             search is the realistic family with `max_acc` below the documented range (0.1 to \
             0.3 m/s², about the carrot's `target_x_acc`), where the acceleration mechanism above \
             changes the overshoot's pattern."
        )?;
        writeln!(w)?;
        let (file, link) = self.plot("search.png");
        let series = |f: fn(&(Vec<f64>, Measured, Measured)) -> f64| -> Vec<Series> {
            out.iter()
                .map(|(family, s)| Series {
                    name: family.name.to_owned(),
                    points: s
                        .evals
                        .iter()
                        .enumerate()
                        .map(|(i, e)| (i as f64, f(e)))
                        .collect(),
                })
                .collect()
        };
        panels_png(
            &file,
            "The search for the seed's pattern: every plant evaluated, in order",
            "evaluation",
            &[
                Panel {
                    y_label: "lane overshoot at 0.85 m/s [%]".to_owned(),
                    series: series(|e| e.2.plant_pct),
                },
                Panel {
                    y_label: "lane overshoot at 0.25 m/s [%]".to_owned(),
                    series: series(|e| e.1.plant_pct),
                },
                Panel {
                    y_label: "cost max(p025 - p085, 1 - p085)".to_owned(),
                    series: series(|e| seed_pattern_cost(&e.1, &e.2).min(DIVERGED_COST)),
                },
            ],
        )?;
        writeln!(w, "![the search]({link})")?;
        writeln!(w)?;
        table_header(
            w,
            &[
                "family",
                "best plant found",
                "0.25 m/s",
                "0.85 m/s",
                "plants with the pattern",
                "diverged",
            ],
        )?;
        for (family, s) in &out {
            let (values, a, b) = &s.evals[s.best];
            let plant = family
                .keys
                .iter()
                .zip(values)
                .map(|((k, _, _), v)| format!("{} = {v:.3}", short(k)))
                .collect::<Vec<_>>()
                .join(", ");
            let with_pattern = s.with_pattern();
            let diverged = s
                .evals
                .iter()
                .filter(|(_, a, b)| a.diverged || b.diverged)
                .count();
            writeln!(
                w,
                "| {} | {plant} | {:.2} % | {:.2} % | {with_pattern} of {} | {diverged} |",
                family.name,
                a.plant_pct,
                b.plant_pct,
                s.evals.len()
            )?;
        }
        writeln!(w)?;
        Ok(out)
    }
}

/// A plant whose turns section 3 compares at both speeds: its name and its settings.
pub struct TurnPlant {
    /// Its name in the report.
    pub name: String,
    /// Its settings on top of each seed preset.
    pub settings: Vec<String>,
}

/// The plants of section 1 whose turns section 3 looks at: the tightest wheel budget, and each
/// family's best plant of the search.
pub fn turn_plants(searched: &[(Family, Searched)]) -> Vec<TurnPlant> {
    let mut tight: Vec<String> = WHEELS.iter().map(|s| (*s).to_owned()).collect();
    tight.push("robot.max_wheel_speed=0.85".to_owned());
    let mut plants = vec![TurnPlant {
        name: "diff_drive, max_wheel_speed = 0.85 m/s".to_owned(),
        settings: tight,
    }];
    for (family, s) in searched {
        let mut settings: Vec<String> = family.plant.iter().map(|s| (*s).to_owned()).collect();
        settings.extend(
            family
                .keys
                .iter()
                .zip(&s.evals[s.best].0)
                .map(|((k, _, _), v)| format!("{k}={v}")),
        );
        plants.push(TurnPlant {
            name: format!("the search's best {}", family.name),
            settings,
        });
    }
    plants
}

impl Study {
    /// The yaw rate through the first in-place turn after 10 s of the two seed presets on
    /// `plant` (short runs): the two curves, and the runs' metrics.
    pub(super) fn turn_of(&self, plant: &TurnPlant) -> Result<(Series, Series, Metrics, Metrics)> {
        let mut settings = plant.settings.clone();
        settings.push(format!("sim.max_time={SHORT_RUN_S}"));
        let [a, b] = self.both(&settings)?;
        let runs: Vec<(Trace, Metrics)> = [a, b].par_iter().map(traced).collect::<Result<_>>()?;
        let curve = |name: &str, trace: &Trace| -> Result<Series> {
            let turn = super::first_turn(trace, 10.0)
                .with_context(|| format!("{}: no in-place turn in {SHORT_RUN_S} s", plant.name))?;
            let window = (turn.start_s - 2.0, turn.start_s + turn.duration_s + 4.0);
            Ok(super::plant_series(
                name,
                trace,
                window,
                turn.start_s,
                |p| p.w,
            ))
        };
        let [(ta, ma), (tb, mb)] = <[(Trace, Metrics); 2]>::try_from(runs)
            .map_err(|_| anyhow::anyhow!("two runs expected"))?;
        Ok((curve("0.25 m/s", &ta)?, curve("0.85 m/s", &tb)?, ma, mb))
    }
}

/// `section.key` without its section.
fn short(key: &str) -> &str {
    key.split_once('.').map_or(key, |(_, k)| k)
}

/// `text` with its first letter in upper case.
fn capitalised(text: &str) -> String {
    let mut chars = text.chars();
    chars.next().map_or_else(String::new, |c| {
        c.to_uppercase().chain(chars).collect::<String>()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use covtune_core::geom::Pose2;
    use covtune_core::trace::{SectionRecord, TickRecord};

    fn section(start_s: f64, length_m: f64, yaw_change_rad: f64, duration_s: f64) -> SectionRecord {
        SectionRecord {
            index: 0,
            start_s,
            world_from_start: Pose2::default(),
            world_from_end: Pose2::default(),
            length_m,
            yaw_change_rad,
            duration_s,
        }
    }

    fn tick(t_s: f64, v_cmd: f64) -> TickRecord {
        TickRecord {
            t_s,
            v_cmd,
            ..TickRecord::default()
        }
    }

    #[test]
    fn the_commanded_overshoot_counts_only_ticks_with_the_carrot_on_a_lane() {
        let trace = Trace {
            // A lane of 5 m for 10 s, a turn, a 0.25 m hop.
            sections: vec![
                section(0.0, 5.0, 0.0, 10.0),
                section(10.0, 0.0, 1.5, 3.0),
                section(13.0, 0.25, 0.0, 1.0),
            ],
            ticks: vec![
                tick(5.0, 0.6),  // on the lane: 20 % over 0.5
                tick(11.0, 0.9), // in the turn
                tick(13.5, 0.9), // on the hop, shorter than a lane
            ],
            ..Trace::default()
        };
        assert!((lane_cmd_over_set_pct(&trace, 0.5, 0.5) - 20.0).abs() < 1e-9);
        // Below the set speed is no overshoot.
        let slow = Trace {
            ticks: vec![tick(5.0, 0.4)],
            ..trace.clone()
        };
        assert_eq!(lane_cmd_over_set_pct(&slow, 0.5, 0.5), 0.0);
    }

    #[test]
    fn the_seed_pattern_costs_less_the_more_it_overshoots_at_085_than_at_025() {
        let m = |pct: f64| Measured {
            plant_pct: pct,
            cmd_pct: 0.0,
            diverged: false,
            diverged_at_s: 0.0,
            left_map: false,
        };
        assert!(seed_pattern_cost(&m(0.2), &m(3.0)) < seed_pattern_cost(&m(0.2), &m(1.5)));
        assert!(
            seed_pattern_cost(&m(7.0), &m(2.0)) > 0.0,
            "the studied plants' pattern"
        );
        // Below 0 exactly where the pattern shows.
        for (a, b) in [
            (0.2, 3.0),
            (0.0, 0.5),
            (0.9, 0.95),
            (3.0, 3.0),
            (2.0, 1.5),
            (0.0, 0.0),
        ] {
            assert_eq!(
                seed_pattern_cost(&m(a), &m(b)) < 0.0,
                shows_seed_overshoot(a, b),
                "{a} {b}"
            );
        }
        assert_eq!(seed_pattern_cost(&m(0.0), &m(0.0)), 1.0);
        let gone = Measured {
            diverged: true,
            ..m(0.0)
        };
        assert_eq!(seed_pattern_cost(&gone, &m(5.0)), DIVERGED_COST);
    }

    #[test]
    fn a_base_slower_to_accelerate_than_the_carrot_overshoots_more_in_percent_the_faster_the_lane()
    {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("presets");
        let seed = |name: &str| Preset::load(&dir.join(format!("{name}.toml"))).unwrap();
        let (seed025, seed085) = (seed("seed-0.25"), seed("seed-0.85"));
        let acc = seed085.settings.run.interp.target_x_acc;
        let run = |base: &Preset, max_acc: f64| {
            measure(&with(base, &[format!("robot.max_acc={max_acc}")]).unwrap()).unwrap()
        };
        // A base that follows the carrot's ramp: the overshoot is the ramp's transient, the
        // same in m/s at both speeds, so larger in percent at the slower one.
        let (a, b) = (run(&seed025, 5.0 * acc), run(&seed085, 5.0 * acc));
        assert!(!a.diverged && !b.diverged);
        assert!(a.plant_pct > b.plant_pct, "{a:?} {b:?}");
        // A base slower than the ramp falls behind by more the faster the lane: the seed's
        // pattern.
        let (a, b) = (run(&seed025, 0.9 * acc), run(&seed085, 0.9 * acc));
        assert!(!a.diverged && !b.diverged);
        assert!(
            shows_seed_overshoot(a.plant_pct, b.plant_pct),
            "{a:?} {b:?}"
        );
    }

    #[test]
    fn every_mechanism_and_family_key_acts_on_its_plant_from_both_seed_presets() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("presets");
        for name in ["seed-0.25", "seed-0.85"] {
            let seed = Preset::load(&dir.join(format!("{name}.toml"))).unwrap();
            for m in mechanisms() {
                let mut settings: Vec<String> = m.plant.iter().map(|s| (*s).to_owned()).collect();
                settings.push(format!("{}={}", m.key, m.values[0]));
                let preset = with(&seed, &settings).unwrap();
                let key = TunedKey::parse(m.key).unwrap();
                key.param.acts_in(&preset.settings).unwrap();
            }
            for f in families() {
                let plant: Vec<String> = f.plant.iter().map(|s| (*s).to_owned()).collect();
                let preset = with(&seed, &plant).unwrap();
                for (k, lo, hi) in f.keys {
                    let key = TunedKey::parse(k).unwrap().within(*lo, *hi).unwrap();
                    key.param.acts_in(&preset.settings).unwrap();
                }
            }
        }
    }
}
