//! Parameter sweeps: a grid over preset keys, its deterministic shards, one CSV row per point
//! with every metric, the best point of an objective, and the merge of shards' CSVs into the
//! file one unsharded sweep writes, byte for byte.
//!
//! Points are numbered row-major (the last axis varies fastest). Shard `K/N` holds the points
//! whose number is `K` modulo `N`, so every shard gets a share of each region of the grid. A row
//! carries its point's number and the grid's size, so that a merge can tell a missing shard.

use std::fmt::Write as _;

use rayon::prelude::*;

use crate::metrics::{METRICS, MetricKey, MetricValue, Metrics};
use crate::preset::{Kind, Param, Preset, Value, find};
use crate::setup::Setup;

/// Why a sweep could not be set up, run or merged.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// `--vary` text that is not `SECTION.KEY=LO:HI:N[:log]`.
    #[error("--vary {text:?}: {reason} (expected SECTION.KEY=LO:HI:N or SECTION.KEY=LO:HI:N:log)")]
    Axis {
        /// The text given.
        text: String,
        /// What is wrong with it.
        reason: String,
    },
    /// `--shard` text or environment that does not name a shard.
    #[error("shard: {0}")]
    Shard(String),
    /// A point of the grid could not be set up.
    #[error("point {index} ({values}): {reason}")]
    Point {
        /// The point's number.
        index: usize,
        /// Its values, `key=value` joined by commas.
        values: String,
        /// Why.
        reason: String,
    },
    /// A varied key that has no effect at any point of the grid.
    #[error(
        "--vary {key}: {reason}; varying it cannot change a run (set what it needs with --set, \
         or vary a key that acts)"
    )]
    Inactive {
        /// The key.
        key: String,
        /// Why it has no effect, with the condition under which it would.
        reason: String,
    },
    /// A CSV given to merge that is not a sweep's, or that does not fit the others.
    #[error("{file}: {reason}")]
    Merge {
        /// The file.
        file: String,
        /// What is wrong.
        reason: String,
    },
}

/// One varied key: `count` values from `lo` to `hi` (both included), evenly spaced, or evenly
/// spaced in their logarithm.
#[derive(Clone, Debug)]
pub struct Axis {
    /// The key.
    pub param: &'static Param,
    /// First value, in the key's unit.
    pub lo: f64,
    /// Last value, in the key's unit.
    pub hi: f64,
    /// Number of values (>= 1).
    pub count: usize,
    /// Spaced evenly in the logarithm (`lo` and `hi` > 0).
    pub log: bool,
}

impl Axis {
    /// Reads `SECTION.KEY=LO:HI:N[:log]`; the key must be a number (float, integer or cutoff)
    /// and `LO`, `HI` within its range.
    pub fn parse(text: &str) -> Result<Axis, SweepError> {
        let bad = |reason: &str| SweepError::Axis {
            text: text.to_owned(),
            reason: reason.to_owned(),
        };
        let (name, range) = text.split_once('=').ok_or_else(|| bad("no '='"))?;
        let (section, key) = name
            .trim()
            .split_once('.')
            .ok_or_else(|| bad("the key is not SECTION.KEY"))?;
        let param = find(section, key).ok_or_else(|| bad("no such key (see `covtune keys`)"))?;
        if !matches!(
            param.kind,
            Kind::Float { .. } | Kind::Int { .. } | Kind::Cutoff { .. }
        ) {
            return Err(bad(&format!(
                "{} is {}, not a number",
                param.name(),
                param.kind.describe()
            )));
        }
        let parts: Vec<&str> = range.split(':').map(str::trim).collect();
        let log = match parts.as_slice() {
            [_, _, _] => false,
            [_, _, _, "log"] => true,
            _ => return Err(bad("the range is not LO:HI:N or LO:HI:N:log")),
        };
        let number = |s: &str, what: &str| {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(&format!("{what} {s:?} is not a number")))
        };
        let lo = number(parts[0], "LO")?;
        let hi = number(parts[1], "HI")?;
        let count = parts[2]
            .parse::<usize>()
            .ok()
            .filter(|&n| n >= 1)
            .ok_or_else(|| bad(&format!("N {:?} is not a whole number >= 1", parts[2])))?;
        for (what, v) in [("LO", lo), ("HI", hi)] {
            if param.kind.check(Value::Float(v)).is_none() && !integer_in_range(param, v) {
                return Err(bad(&format!(
                    "{what} {v} is out of range: {} is {}",
                    param.name(),
                    param.kind.describe()
                )));
            }
        }
        if log && (lo <= 0.0 || hi <= 0.0) {
            return Err(bad("a log axis needs LO and HI > 0"));
        }
        if matches!(param.kind, Kind::Cutoff { .. }) && (lo == -1.0) != (hi == -1.0) {
            return Err(bad(
                "a cutoff axis cannot run from -1 (unset) to a frequency",
            ));
        }
        Ok(Axis {
            param,
            lo,
            hi,
            count,
            log,
        })
    }

    /// The `i`-th value (`i` < `count`): `lo` at 0, `hi` at `count - 1` exactly; an integer key's
    /// values rounded to the nearest integer.
    pub fn value(&self, i: usize) -> f64 {
        let v = if self.count == 1 || i == 0 {
            self.lo
        } else if i + 1 == self.count {
            self.hi
        } else {
            let (i, last) = (i as f64, (self.count - 1) as f64);
            let v = if self.log {
                ((self.lo.ln() * (last - i) + self.hi.ln() * i) / last).exp()
            } else {
                (self.lo * (last - i) + self.hi * i) / last
            };
            // To 12 significant digits, so that 0.05:0.6:6 reads 0.16, 0.27, ... in the CSV
            // rather than 0.15999999999999998 (a change below 1e-12 of the value).
            format!("{v:.11e}").parse().unwrap_or(v)
        };
        if matches!(self.param.kind, Kind::Int { .. }) {
            v.round()
        } else {
            v
        }
    }

    /// Every value, in order.
    pub fn values(&self) -> Vec<f64> {
        (0..self.count).map(|i| self.value(i)).collect()
    }

    fn setting(&self, v: f64) -> Value {
        match self.param.kind {
            Kind::Int { .. } => Value::Int(v as i64),
            _ => Value::Float(v),
        }
    }
}

/// Whether `v` is a whole number in range of an integer key.
fn integer_in_range(param: &Param, v: f64) -> bool {
    matches!(param.kind, Kind::Int { min, max } if v.fract() == 0.0 && v >= min as f64 && v <= max as f64)
}

/// The grid of a sweep: every combination of its axes' values.
#[derive(Clone, Debug)]
pub struct Grid {
    /// The axes, the last varying fastest.
    pub axes: Vec<Axis>,
}

impl Grid {
    /// A grid of `axes` (at least one).
    pub fn new(axes: Vec<Axis>) -> Result<Grid, SweepError> {
        if axes.is_empty() {
            return Err(SweepError::Axis {
                text: String::new(),
                reason: "no axis: give at least one --vary".to_owned(),
            });
        }
        for (i, a) in axes.iter().enumerate() {
            if axes[..i].iter().any(|b| std::ptr::eq(a.param, b.param)) {
                return Err(SweepError::Axis {
                    text: a.param.name(),
                    reason: "the key is varied twice".to_owned(),
                });
            }
        }
        Ok(Grid { axes })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.axes.iter().map(|a| a.count).product()
    }

    /// Whether the grid has no point (never: every axis has a value).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values of point `index`, one per axis.
    pub fn point(&self, index: usize) -> Vec<f64> {
        let mut rest = index;
        let mut values = vec![0.0; self.axes.len()];
        for (slot, axis) in values.iter_mut().zip(&self.axes).rev() {
            *slot = axis.value(rest % axis.count);
            rest /= axis.count;
        }
        values
    }

    /// `key=value` of point `index`, joined by commas (for messages).
    pub fn describe(&self, index: usize) -> String {
        self.axes
            .iter()
            .zip(self.point(index))
            .map(|(a, v)| format!("{}={v}", a.param.name()))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// `base` with point `index`'s values set (checked as any setting is).
    pub fn preset(&self, base: &Preset, index: usize) -> Result<Preset, SweepError> {
        let mut preset = base.clone();
        for (axis, v) in self.axes.iter().zip(self.point(index)) {
            preset
                .set(axis.param, axis.setting(v))
                .map_err(|e| SweepError::Point {
                    index,
                    values: self.describe(index),
                    reason: e.to_string(),
                })?;
        }
        Ok(preset)
    }
}

/// A deterministic slice of a grid: the points whose number is `index` modulo `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard's number, from 0.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// The whole grid.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Reads `K/N` (0 <= K < N).
    pub fn parse(text: &str) -> Result<Shard, SweepError> {
        let bad = || {
            SweepError::Shard(format!(
                "{text:?} is not K/N with 0 <= K < N (or `auto`, from a batch engine's environment)"
            ))
        };
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let index = k.trim().parse::<usize>().map_err(|_| bad())?;
        let count = n.trim().parse::<usize>().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The shard a batch engine assigned, from its environment (`var` reads a variable):
    /// a Slurm job array (`SLURM_ARRAY_TASK_ID` less `SLURM_ARRAY_TASK_MIN`, of
    /// `SLURM_ARRAY_TASK_COUNT`), or a Kubernetes Indexed Job (`JOB_COMPLETION_INDEX`, of
    /// `JOB_COMPLETIONS`, which the Job's manifest sets to its `completions`).
    pub fn from_env(var: impl Fn(&str) -> Option<String>) -> Result<Shard, SweepError> {
        let number = |name: &str| -> Result<Option<usize>, SweepError> {
            match var(name) {
                None => Ok(None),
                Some(text) => text.trim().parse::<usize>().map(Some).map_err(|_| {
                    SweepError::Shard(format!("{name}={text:?} is not a whole number"))
                }),
            }
        };
        let (index, count, engine) = if let Some(id) = number("SLURM_ARRAY_TASK_ID")? {
            let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let count = number("SLURM_ARRAY_TASK_COUNT")?.ok_or_else(|| {
                SweepError::Shard(
                    "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not".into(),
                )
            })?;
            let index = id.checked_sub(min).ok_or_else(|| {
                SweepError::Shard(format!(
                    "SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}"
                ))
            })?;
            (index, count, "Slurm")
        } else if let Some(index) = number("JOB_COMPLETION_INDEX")? {
            let count = number("JOB_COMPLETIONS")?.ok_or_else(|| {
                SweepError::Shard(
                    "JOB_COMPLETION_INDEX is set but JOB_COMPLETIONS is not: set it in the Job's \
                     manifest to the Job's `completions` (see docs/compare-sweep-tune.md)"
                        .into(),
                )
            })?;
            (index, count, "Kubernetes")
        } else {
            return Err(SweepError::Shard(
                "--shard auto: neither SLURM_ARRAY_TASK_ID (Slurm job array) nor \
                 JOB_COMPLETION_INDEX (Kubernetes Indexed Job) is set"
                    .into(),
            ));
        };
        if count == 0 || index >= count {
            return Err(SweepError::Shard(format!(
                "{engine} gives shard {index} of {count}: not 0 <= index < count"
            )));
        }
        Ok(Shard { index, count })
    }

    /// The numbers of this shard's points in a grid of `total`.
    pub fn points(&self, total: usize) -> impl Iterator<Item = usize> + use<> {
        (self.index..total).step_by(self.count)
    }
}

/// One finished point: its number and its run's metrics.
#[derive(Clone, Debug)]
pub struct PointResult {
    /// The point's number in the grid.
    pub index: usize,
    /// The run's metrics.
    pub metrics: Metrics,
}

/// Runs `shard`'s points of `grid` on `base` (each set up as `covtune run` would, the path file
/// if any in place of the plan) on every core, in order of their numbers; `progress` is called
/// after each point with the number done and the shard's total (from any thread).
pub fn run(
    base: &Preset,
    path_file: Option<&std::path::Path>,
    grid: &Grid,
    shard: Shard,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<PointResult>, SweepError> {
    check_acts(base, grid)?;
    let points: Vec<usize> = shard.points(grid.len()).collect();
    let total = points.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    points
        .par_iter()
        .map(|&index| {
            let preset = grid.preset(base, index)?;
            let setup = Setup::build(preset, path_file).map_err(|e| SweepError::Point {
                index,
                values: grid.describe(index),
                reason: e.to_string(),
            })?;
            let trace = setup.run(&mut |_| {});
            let metrics = setup.metrics(&trace);
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, total);
            Ok(PointResult { index, metrics })
        })
        .collect()
}

/// `Err` for a varied key that acts at no point of the grid on `base` (see
/// [`crate::preset::Acts`]): every run would be the same whatever its value.
pub fn check_acts(base: &Preset, grid: &Grid) -> Result<(), SweepError> {
    for axis in &grid.axes {
        let mut reason = None;
        let acts_somewhere = (0..grid.len()).any(|index| match grid.preset(base, index) {
            Ok(preset) => match axis.param.acts_in(&preset.settings) {
                Ok(()) => true,
                Err(why) => {
                    reason.get_or_insert(why);
                    false
                }
            },
            // A point the presets refuse is reported when it is run.
            Err(_) => true,
        });
        if !acts_somewhere {
            return Err(SweepError::Inactive {
                key: axis.param.name(),
                reason: reason.unwrap_or_default(),
            });
        }
    }
    Ok(())
}

/// The CSV's header: `point`, `points`, the varied keys, then every metric key.
pub fn csv_header(grid: &Grid) -> String {
    let mut line = String::from("point,points");
    for axis in &grid.axes {
        line.push(',');
        line.push_str(&axis.param.name());
    }
    for m in METRICS {
        line.push(',');
        line.push_str(m.key);
    }
    line
}

/// A metric's value as the CSV writes it: the shortest text that reads back to the same
/// number, counts as integers, flags as `true`/`false`.
fn csv_value(v: MetricValue) -> String {
    match v {
        MetricValue::Real(x) => format!("{x}"),
        MetricValue::Count(n) => n.to_string(),
        MetricValue::Flag(b) => b.to_string(),
        MetricValue::NotApplicable => String::new(),
    }
}

/// The CSV's row of one point.
pub fn csv_row(grid: &Grid, result: &PointResult) -> String {
    let mut line = format!("{},{}", result.index, grid.len());
    for v in grid.point(result.index) {
        let _ = write!(line, ",{v}");
    }
    for m in METRICS {
        line.push(',');
        line.push_str(&csv_value(m.of(&result.metrics)));
    }
    line
}

/// The whole CSV of `results` (header, then one row per point in order of number).
pub fn csv(grid: &Grid, results: &[PointResult]) -> String {
    let mut text = csv_header(grid);
    text.push('\n');
    for r in results {
        text.push_str(&csv_row(grid, r));
        text.push('\n');
    }
    text
}

/// The number of the best point of `results` by metric `key`: the smallest value, or the
/// largest with `maximise`; diverged runs and values that are NaN or do not apply are never
/// best; the lower number wins a tie. `None` when no point qualifies.
pub fn best(results: &[PointResult], key: MetricKey, maximise: bool) -> Option<usize> {
    let info = key.info();
    let mut best: Option<(usize, f64)> = None;
    for r in results {
        if r.metrics.diverged {
            continue;
        }
        let v = info.of(&r.metrics).as_f64();
        if v.is_nan() {
            continue;
        }
        let better = match best {
            None => true,
            Some((_, b)) => {
                if maximise {
                    v > b
                } else {
                    v < b
                }
            }
        };
        if better {
            best = Some((r.index, v));
        }
    }
    best.map(|(i, _)| i)
}

/// Joins the CSVs of a sweep's shards (`(file name, text)`) into the CSV the unsharded sweep
/// writes: the same header in every file, every point from 0 to `points - 1` exactly once.
pub fn merge(files: &[(String, String)]) -> Result<String, SweepError> {
    let Some((first_name, first)) = files.first() else {
        return Err(SweepError::Merge {
            file: "(none)".to_owned(),
            reason: "no file to merge".to_owned(),
        });
    };
    let header = first.lines().next().unwrap_or_default();
    if !header.starts_with("point,points,") {
        return Err(SweepError::Merge {
            file: first_name.clone(),
            reason: "not a covtune sweep CSV (its header does not start with point,points,)"
                .to_owned(),
        });
    }
    let mut points: Option<usize> = None;
    let mut rows: Vec<Option<(String, &str)>> = Vec::new();
    for (name, text) in files {
        let bad = |line: usize, reason: String| SweepError::Merge {
            file: format!("{name}:{line}"),
            reason,
        };
        let mut lines = text.lines();
        if lines.next() != Some(header) {
            return Err(bad(
                1,
                format!("its header differs from {first_name}'s: not a shard of the same sweep"),
            ));
        }
        for (i, line) in lines.enumerate() {
            let line_no = i + 2;
            if line.is_empty() {
                continue;
            }
            let mut fields = line.splitn(3, ',');
            let index = fields.next().and_then(|f| f.parse::<usize>().ok());
            let total = fields.next().and_then(|f| f.parse::<usize>().ok());
            let (Some(index), Some(total)) = (index, total) else {
                return Err(bad(
                    line_no,
                    "the row does not start with point,points".to_owned(),
                ));
            };
            match points {
                None => {
                    points = Some(total);
                    rows = vec![None; total];
                }
                Some(p) if p != total => {
                    return Err(bad(
                        line_no,
                        format!("the row is of a grid of {total} points, not {p}"),
                    ));
                }
                Some(_) => {}
            }
            let Some(slot) = rows.get_mut(index) else {
                return Err(bad(
                    line_no,
                    format!("point {index} is beyond the grid's {total} points"),
                ));
            };
            if let Some((other, _)) = slot {
                return Err(bad(
                    line_no,
                    format!("point {index} is also in {other}: shards overlap"),
                ));
            }
            *slot = Some((name.clone(), line));
        }
    }
    let missing: Vec<usize> = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.is_none())
        .map(|(i, _)| i)
        .collect();
    if let Some(&first_missing) = missing.first() {
        return Err(SweepError::Merge {
            file: "merge".to_owned(),
            reason: format!(
                "{} of {} points missing (first: point {first_missing}): a shard is missing",
                missing.len(),
                rows.len()
            ),
        });
    }
    let mut out = String::with_capacity(files.iter().map(|(_, t)| t.len()).sum());
    out.push_str(header);
    out.push('\n');
    for (_, line) in rows.into_iter().flatten() {
        out.push_str(line);
        out.push('\n');
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(text: &str) -> Axis {
        Axis::parse(text).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn axes_run_from_lo_to_hi_evenly_or_evenly_in_the_logarithm() {
        let lin = axis("controller.Kp_long=1:3:5");
        assert_eq!(lin.values(), vec![1.0, 1.5, 2.0, 2.5, 3.0]);
        let log = axis("controller.Kp_lat=0.1:10:3:log");
        let v = log.values();
        assert_eq!((v[0], v[2]), (0.1, 10.0));
        assert!((v[1] - 1.0).abs() < 1e-12, "{v:?}");
        assert_eq!(axis("controller.Kp_long=2:2:1").values(), vec![2.0]);
        assert_eq!(
            axis("controller.l=0.05:0.6:6").values(),
            vec![0.05, 0.16, 0.27, 0.38, 0.49, 0.6]
        );
    }

    #[test]
    fn bad_axes_name_the_text_and_what_is_wrong() {
        for (text, expected) in [
            ("controller.Kp_long", "no '='"),
            ("Kp_long=1:2:3", "SECTION.KEY"),
            ("controller.nope=1:2:3", "no such key"),
            ("controller.Kp_long=1:2", "LO:HI:N"),
            ("controller.Kp_long=a:2:3", "LO \"a\""),
            ("controller.Kp_long=1:2:0", "N \"0\""),
            ("controller.Kp_long=0:2:3:log", "LO and HI > 0"),
            ("controller.Kp_long=-5:2:3", "out of range"),
            ("controller.track_base_link=0:1:2", "not a number"),
        ] {
            let e = Axis::parse(text).unwrap_err().to_string();
            assert!(e.contains(expected) && e.contains(text), "{text}: {e}");
        }
    }

    #[test]
    fn a_key_that_acts_at_no_point_is_refused_and_one_that_acts_at_some_is_not() {
        let base = Preset::default();
        // On a differential drive the lateral loop never reaches the command.
        let grid = Grid::new(vec![axis("controller.Kp_lat=1:8:3")]).unwrap();
        let err = check_acts(&base, &grid).unwrap_err().to_string();
        assert!(
            err.starts_with("--vary controller.Kp_lat: controller.Kp_lat has no effect here")
                && err.contains("holonomic_robot = true"),
            "{err}"
        );
        // run refuses it before any run.
        assert!(matches!(
            run(&base, None, &grid, Shard::ALL, &|_, _| {}),
            Err(SweepError::Inactive { .. })
        ));
        let mut holonomic = base.clone();
        holonomic
            .set_from_str("controller.holonomic_robot=true")
            .unwrap();
        assert!(check_acts(&holonomic, &grid).is_ok());
        // The conditions come from the base (the varied keys are numbers): Kp_long acts with
        // tracking_pid, not with a path tracker.
        let grid = Grid::new(vec![axis("controller.Kp_long=1:2:2")]).unwrap();
        assert!(check_acts(&base, &grid).is_ok());
        let mut rpp = base;
        rpp.set_from_str("controller.kind=regulated_pure_pursuit")
            .unwrap();
        assert!(check_acts(&rpp, &grid).is_err());
    }

    #[test]
    fn points_are_numbered_row_major_with_the_last_axis_fastest() {
        let grid = Grid::new(vec![
            axis("controller.Kp_long=1:2:2"),
            axis("controller.Kp_lat=1:9:3"),
        ])
        .unwrap();
        assert_eq!(grid.len(), 6);
        let all: Vec<_> = (0..6).map(|i| grid.point(i)).collect();
        assert_eq!(
            all,
            vec![
                vec![1.0, 1.0],
                vec![1.0, 5.0],
                vec![1.0, 9.0],
                vec![2.0, 1.0],
                vec![2.0, 5.0],
                vec![2.0, 9.0]
            ]
        );
        let preset = grid.preset(&Preset::default(), 5).unwrap();
        assert_eq!(preset.settings.run.controller.pid.long.kp, 2.0);
        assert_eq!(preset.settings.run.controller.pid.lat.kp, 9.0);
        assert!(
            Grid::new(vec![
                axis("controller.Kp_long=1:2:2"),
                axis("controller.Kp_long=1:2:2")
            ])
            .is_err()
        );
    }

    #[test]
    fn shards_split_the_points_round_robin_and_cover_each_once() {
        let s = Shard::parse("1/3").unwrap();
        assert_eq!(s.points(8).collect::<Vec<_>>(), vec![1, 4, 7]);
        let mut all: Vec<usize> = (0..3)
            .flat_map(|k| Shard { index: k, count: 3 }.points(8))
            .collect();
        all.sort();
        assert_eq!(all, (0..8).collect::<Vec<_>>());
        for bad in ["3/3", "1", "a/2", "0/0"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_shard_comes_from_slurm_or_kubernetes() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |name: &str| {
                pairs
                    .iter()
                    .find(|(k, _)| *k == name)
                    .map(|(_, v)| (*v).to_owned())
            }
        };
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
        ]);
        assert_eq!(
            Shard::from_env(slurm).unwrap(),
            Shard { index: 4, count: 8 }
        );
        let k8s = env(&[("JOB_COMPLETION_INDEX", "2"), ("JOB_COMPLETIONS", "4")]);
        assert_eq!(Shard::from_env(k8s).unwrap(), Shard { index: 2, count: 4 });
        let e = Shard::from_env(env(&[("JOB_COMPLETION_INDEX", "2")])).unwrap_err();
        assert!(e.to_string().contains("JOB_COMPLETIONS"), "{e}");
        let e = Shard::from_env(env(&[])).unwrap_err();
        assert!(e.to_string().contains("SLURM_ARRAY_TASK_ID"), "{e}");
        let e = Shard::from_env(env(&[
            ("JOB_COMPLETION_INDEX", "4"),
            ("JOB_COMPLETIONS", "4"),
        ]))
        .unwrap_err();
        assert!(e.to_string().contains("4 of 4"), "{e}");
    }

    fn result(index: usize, kp: f64, diverged: bool) -> PointResult {
        PointResult {
            index,
            metrics: Metrics {
                path_deviation_rms_m: kp,
                diverged,
                ..Metrics::default()
            },
        }
    }

    #[test]
    fn the_best_point_is_the_smallest_or_largest_of_the_runs_that_did_not_diverge() {
        let results = vec![
            result(0, 0.3, false),
            result(1, 0.1, true),
            result(2, 0.2, false),
            result(3, f64::NAN, false),
            result(4, 0.2, false),
        ];
        let key = MetricKey::path_deviation_rms_m;
        assert_eq!(best(&results, key, false), Some(2));
        assert_eq!(best(&results, key, true), Some(0));
        assert_eq!(best(&results[1..2], key, false), None);
    }

    #[test]
    fn merged_shards_are_the_unsharded_csv_and_gaps_or_overlaps_are_errors() {
        let grid = Grid::new(vec![axis("controller.Kp_long=1:5:5")]).unwrap();
        let results: Vec<_> = (0..5).map(|i| result(i, i as f64 * 0.1, false)).collect();
        let whole = csv(&grid, &results);
        let shard = |k: usize| {
            let rows: Vec<_> = Shard { index: k, count: 2 }
                .points(5)
                .map(|i| results[i].clone())
                .collect();
            (format!("s{k}.csv"), csv(&grid, &rows))
        };
        let merged = merge(&[shard(1), shard(0)]).unwrap();
        assert_eq!(merged, whole);
        let e = merge(&[shard(0)]).unwrap_err().to_string();
        assert!(e.contains("2 of 5 points missing (first: point 1)"), "{e}");
        let e = merge(&[shard(0), shard(0)]).unwrap_err().to_string();
        assert!(e.contains("s0.csv:2") && e.contains("overlap"), "{e}");
        let other = Grid::new(vec![axis("controller.Kp_lat=1:5:5")]).unwrap();
        let e = merge(&[shard(0), ("x.csv".into(), csv(&other, &results))])
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.csv:1") && e.contains("header"), "{e}");
        let e = merge(&[("y.csv".into(), "a,b\n".into())])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("y.csv") && e.contains("not a covtune sweep CSV"),
            "{e}"
        );
    }

    #[test]
    fn a_row_holds_the_point_the_values_and_every_metric() {
        let grid = Grid::new(vec![axis("controller.Kp_long=1:2:2")]).unwrap();
        let header = csv_header(&grid);
        let row = csv_row(&grid, &result(1, 0.25, false));
        let (h, r): (Vec<_>, Vec<_>) = (header.split(',').collect(), row.split(',').collect());
        assert_eq!(h.len(), 3 + METRICS.len());
        assert_eq!(h.len(), r.len());
        assert_eq!(&h[..3], &["point", "points", "controller.Kp_long"]);
        assert_eq!(&r[..3], &["1", "2", "2"]);
        let at = h.iter().position(|k| *k == "path_deviation_rms_m").unwrap();
        assert_eq!(r[at], "0.25");
        let at = h.iter().position(|k| *k == "diverged").unwrap();
        assert_eq!(r[at], "false");
    }
}
