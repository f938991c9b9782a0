//! Observer of the pipeline: the numbers that say whether a tuning change helped.
//!
//! [`METRICS`] is the one table of the metrics: key, unit, definition, which direction is
//! better, and how to read the value from [`Metrics`]. The JSON, the printed table, the Rerun
//! recording and the app's colours all read it. To add a metric: add its line to the
//! `metrics!` list below (doc comment = definition, key, type, unit, direction), compute it in
//! [`compute`], and give it a unit test on an input whose answer is derived by hand.

/// Which way a metric improves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Better {
    /// Smaller is better (errors, overshoot, reversing, jerk, time).
    Lower,
    /// Larger is better (coverage).
    Higher,
    /// Neither: a description of the run (lengths, counts, flags).
    Neither,
}

/// A metric's value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MetricValue {
    /// A measured quantity, in the metric's unit.
    Real(f64),
    /// A count.
    Count(u64),
    /// A yes/no outcome.
    Flag(bool),
}

impl MetricValue {
    /// The value as a number (a flag as 0 or 1), for plots and differences.
    pub fn as_f64(self) -> f64 {
        match self {
            MetricValue::Real(v) => v,
            MetricValue::Count(n) => n as f64,
            MetricValue::Flag(b) => f64::from(u8::from(b)),
        }
    }

    /// The value as the table prints it: quantities to 4 decimals, counts and flags as they are.
    pub fn text(self) -> String {
        match self {
            MetricValue::Real(v) => format!("{v:.4}"),
            MetricValue::Count(n) => n.to_string(),
            MetricValue::Flag(b) => b.to_string(),
        }
    }
}

impl From<f64> for MetricValue {
    fn from(v: f64) -> Self {
        MetricValue::Real(v)
    }
}

impl From<u64> for MetricValue {
    fn from(n: u64) -> Self {
        MetricValue::Count(n)
    }
}

impl From<bool> for MetricValue {
    fn from(b: bool) -> Self {
        MetricValue::Flag(b)
    }
}

/// One metric: its key (in the JSON, the table and the recording's `metrics/<key>`), unit,
/// definition and direction.
#[derive(Clone, Copy, Debug)]
pub struct MetricInfo {
    /// Key, with the unit in its suffix where it has one.
    pub key: &'static str,
    /// Unit, for tables ("" for counts and flags).
    pub unit: &'static str,
    /// Which way it improves.
    pub better: Better,
    /// The definition: the field's doc comment, its lines joined.
    doc: &'static str,
    value: fn(&Metrics) -> MetricValue,
}

impl MetricInfo {
    /// The definition: what is measured, against what, when.
    pub fn definition(&self) -> &'static str {
        self.doc.trim_start()
    }

    /// This metric's value in `metrics`.
    pub fn of(&self, metrics: &Metrics) -> MetricValue {
        (self.value)(metrics)
    }
}

/// Declares [`Metrics`] (one field per metric, documented by its definition) and [`METRICS`]
/// (one entry per metric, in the same order) from one list.
macro_rules! metrics {
    ($( $(#[doc = $doc:literal])+ $key:ident: $ty:ty, $unit:literal, $better:ident; )+) => {
        /// Per-run metrics. Serialised as a JSON object of [`METRICS`]' keys in table order,
        /// then `preset` and `version`.
        #[derive(Clone, Debug, Default, PartialEq)]
        pub struct Metrics {
            $( $(#[doc = $doc])+ pub $key: $ty, )+
            /// Name of the preset file the run came from.
            pub preset: String,
            /// covtune version that produced the numbers.
            pub version: String,
        }

        /// Every metric, in table and JSON order.
        pub static METRICS: &[MetricInfo] = &[
            $( MetricInfo {
                key: stringify!($key),
                unit: $unit,
                better: Better::$better,
                doc: concat!($($doc),+),
                value: |m| MetricValue::from(m.$key),
            }, )+
        ];
    };
}

metrics! {
    /// RMS over the controller ticks of the cross-track error: the distance from the plant's
    /// true base_link position to the nearest point of the planned path near the target (the
    /// target's section and the sections back to the second-to-last translation before it).
    cross_track_rms_m: f64, "m", Lower;
    /// Largest cross-track error (see `cross_track_rms_m`).
    cross_track_max_m: f64, "m", Lower;
    /// 95th percentile (nearest rank) of the cross-track error (see `cross_track_rms_m`).
    cross_track_p95_m: f64, "m", Lower;
    /// RMS over the controller ticks of the absolute wrapped difference between the true yaw
    /// and the yaw of the setpoint the controller used.
    heading_rms_rad: f64, "rad", Lower;
    /// Largest heading error (see `heading_rms_rad`).
    heading_max_rad: f64, "rad", Lower;
    /// Mean over the controller ticks of the distance from the true base_link position to the
    /// setpoint the controller used.
    lag_mean_m: f64, "m", Lower;
    /// Largest lag (see `lag_mean_m`).
    lag_max_m: f64, "m", Lower;
    /// The target's largest speed along its section (interpolator ticks).
    target_speed_max_mps: f64, "m/s", Neither;
    /// The plant's largest forward speed (true state every 10 ms).
    speed_max_mps: f64, "m/s", Neither;
    /// `max(0, speed_max - target_x_vel) / target_x_vel * 100`.
    speed_overshoot_pct: f64, "%", Lower;
    /// Maximal runs of plant samples (every 10 ms) with forward speed below -0.001 m/s.
    reverse_events: u64, "", Lower;
    /// Total duration of the reversing samples (see `reverse_events`).
    reverse_time_s: f64, "s", Lower;
    /// Distance driven backwards in the reversing samples (see `reverse_events`).
    reverse_distance_m: f64, "m", Lower;
    /// RMS of the second difference of the plant's forward speed at the controller ticks,
    /// divided by the tick intervals.
    jerk_rms_mps3: f64, "m/s^3", Lower;
    /// RMS of the second difference of the plant's yaw rate at the controller ticks, divided
    /// by the tick intervals.
    angular_jerk_rms_radps3: f64, "rad/s^3", Lower;
    /// Share of controller ticks on which a used effort hit its +-10 clamp.
    saturation_pct: f64, "%", Lower;
    /// Share of the reachable free area covered by the tool: free map cells whose centres lie
    /// in a planner tile that is not blocked and is 4-connected to the start tile; a cell is
    /// covered when its centre comes within `tool_radius` of the true base_link position at a
    /// plant sample (every 10 ms).
    coverage_pct: f64, "%", Higher;
    /// Share of the reachable free area covered more than once: the tool came back to the cell
    /// after at least 1 s away.
    overlap_pct: f64, "%", Lower;
    /// Length of the planned path (sum of its segments).
    path_length_m: f64, "m", Neither;
    /// Length of the true driven path (sum of the distances between plant samples).
    driven_length_m: f64, "m", Neither;
    /// Simulated time at which the run stopped.
    completion_time_s: f64, "s", Lower;
    /// Sections the interpolator started.
    sections: u64, "", Neither;
    /// Sections with neither translation nor rotation (duplicate poses; upstream's
    /// "instantaneous completion of 0-length section").
    zero_length_sections: u64, "", Neither;
    /// The path was finished and the robot settled before `sim.max_time`.
    completed: bool, "", Neither;
}

impl serde::Serialize for Metrics {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap as _;
        let mut map = serializer.serialize_map(Some(METRICS.len() + 2))?;
        for info in METRICS {
            match info.of(self) {
                MetricValue::Real(v) => map.serialize_entry(info.key, &v)?,
                MetricValue::Count(n) => map.serialize_entry(info.key, &n)?,
                MetricValue::Flag(b) => map.serialize_entry(info.key, &b)?,
            }
        }
        map.serialize_entry("preset", &self.preset)?;
        map.serialize_entry("version", &self.version)?;
        map.end()
    }
}

use crate::geom::{Pose2, normalize_angle};
use crate::map::OccupancyGrid;
use crate::plan::TileGrid;
use crate::trace::Trace;

/// Plant speeds below this do not count as reverse motion [m/s].
pub const REVERSE_EPS: f64 = 1e-3;
/// A cell counts as covered again (overlap) when the tool returns to it after at least this
/// long away \[s\].
pub const OVERLAP_GAP_S: f64 = 1.0;

/// What the metrics are computed from.
pub struct MetricsInput<'a> {
    /// The finished run.
    pub trace: &'a Trace,
    /// The path that was run.
    pub path: &'a [Pose2],
    /// The map and the planner's tile grid, for coverage; `None` skips coverage (0 %).
    pub area: Option<(&'a OccupancyGrid, &'a TileGrid)>,
    /// Tool radius, the coverage footprint \[m\].
    pub tool_radius: f64,
    /// Whether unknown map cells count as free.
    pub unknown_is_free: bool,
    /// The interpolator's set speed, reference of the overshoot [m/s].
    pub target_x_vel: f64,
    /// Preset name for the report.
    pub preset: String,
}

/// Distance from `p` to segment `a`-`b` \[m\].
fn segment_distance(p: [f64; 2], a: Pose2, b: Pose2) -> f64 {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let len2 = dx * dx + dy * dy;
    let t = if len2 == 0.0 {
        0.0
    } else {
        (((p[0] - a.x) * dx + (p[1] - a.y) * dy) / len2).clamp(0.0, 1.0)
    };
    let (cx, cy) = (a.x + t * dx - p[0], a.y + t * dy - p[1]);
    (cx * cx + cy * cy).sqrt()
}

fn rms(values: impl Iterator<Item = f64>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in values {
        sum += v * v;
        n += 1;
    }
    if n == 0 { 0.0 } else { (sum / n as f64).sqrt() }
}

/// Nearest-rank percentile of unsorted values.
fn percentile(mut values: Vec<f64>, pct: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let rank = ((pct / 100.0) * values.len() as f64).ceil() as usize;
    values[rank.clamp(1, values.len()) - 1]
}

/// Window of path segments a tick is compared with: from the second-to-last translating
/// section before the carrot's section up to that section.
fn window_start(path: &[Pose2], section: usize) -> usize {
    let mut found = 0;
    let mut i = section;
    while i > 0 {
        i -= 1;
        let (a, b) = (path[i], path[i + 1]);
        if a.x != b.x || a.y != b.y {
            found += 1;
            if found == 2 {
                return i;
            }
        }
    }
    0
}

/// Compute every metric of a run. See the README for the definitions; each is also stated
/// here where it is computed.
pub fn compute(input: &MetricsInput) -> Metrics {
    let trace = input.trace;
    let path = input.path;
    let ticks = &trace.ticks;

    // Cross-track error: distance from the true base_link position, at every controller tick,
    // to the nearest point of the planned path near the carrot (the carrot's section and the
    // sections back to the second-to-last translation before it).
    let carrot_section = |t: f64| -> usize {
        let i = trace.sections.partition_point(|s| s.start_s <= t);
        trace.sections[i.saturating_sub(1)].index
    };
    let mut cross = Vec::with_capacity(ticks.len());
    if path.len() >= 2 && !trace.sections.is_empty() {
        for tick in ticks {
            let section = carrot_section(tick.t_s).min(path.len() - 2);
            let p = [tick.world_from_robot_true.x, tick.world_from_robot_true.y];
            let d = (window_start(path, section)..=section)
                .map(|i| segment_distance(p, path[i], path[i + 1]))
                .fold(f64::INFINITY, f64::min);
            cross.push(d);
        }
    }
    // Heading error: true yaw minus the yaw of the setpoint the controller used, wrapped.
    let heading: Vec<f64> = ticks
        .iter()
        .map(|t| normalize_angle(t.world_from_robot_true.yaw - t.world_from_goal.yaw).abs())
        .collect();
    // Lag: distance from the true base_link position to the setpoint the controller used.
    let lag: Vec<f64> = ticks
        .iter()
        .map(|t| {
            let (robot, goal) = (t.world_from_robot_true, t.world_from_goal);
            (goal.x - robot.x).hypot(goal.y - robot.y)
        })
        .collect();

    // Speeds, reverse motion and driven length from the plant's true state (every 10 ms).
    let plant = &trace.plant;
    let speed_max = plant.iter().map(|s| s.v).fold(0.0, f64::max);
    let target_speed_max = trace.carrot.iter().map(|c| c.v).fold(0.0, f64::max);
    let (mut reverse_events, mut reverse_time, mut reverse_distance) = (0u64, 0.0, 0.0);
    let mut reversing = false;
    let mut driven = 0.0;
    for pair in plant.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let dt = b.t_s - a.t_s;
        let (pa, pb) = (a.world_from_robot, b.world_from_robot);
        driven += (pb.x - pa.x).hypot(pb.y - pa.y);
        if b.v < -REVERSE_EPS {
            if !reversing {
                reverse_events += 1;
            }
            reversing = true;
            reverse_time += dt;
            reverse_distance += -b.v * dt;
        } else {
            reversing = false;
        }
    }

    // Jerk: second difference of the plant's speed and yaw rate at the controller ticks.
    let jerk = |f: &dyn Fn(&crate::trace::TickRecord) -> f64| {
        rms(ticks.windows(3).map(|w| {
            let (h1, h2) = (w[1].t_s - w[0].t_s, w[2].t_s - w[1].t_s);
            let a1 = (f(&w[1]) - f(&w[0])) / h1;
            let a2 = (f(&w[2]) - f(&w[1])) / h2;
            (a2 - a1) / (0.5 * (h1 + h2))
        }))
    };
    let jerk_lin = jerk(&|t| t.v);
    let jerk_ang = jerk(&|t| t.w);

    let saturated = ticks.iter().filter(|t| t.saturated).count();
    let (coverage, overlap) = match input.area {
        Some((map, grid)) => coverage(map, grid, trace, input.tool_radius, input.unknown_is_free),
        None => (0.0, 0.0),
    };
    let path_length = path
        .windows(2)
        .map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y))
        .sum();
    let pct = |n: usize, of: usize| {
        if of == 0 {
            0.0
        } else {
            100.0 * n as f64 / of as f64
        }
    };
    Metrics {
        cross_track_rms_m: rms(cross.iter().copied()),
        cross_track_max_m: cross.iter().copied().fold(0.0, f64::max),
        cross_track_p95_m: percentile(cross, 95.0),
        heading_rms_rad: rms(heading.iter().copied()),
        heading_max_rad: heading.iter().copied().fold(0.0, f64::max),
        lag_mean_m: if lag.is_empty() {
            0.0
        } else {
            lag.iter().sum::<f64>() / lag.len() as f64
        },
        lag_max_m: lag.iter().copied().fold(0.0, f64::max),
        target_speed_max_mps: target_speed_max,
        speed_max_mps: speed_max,
        speed_overshoot_pct: (100.0 * (speed_max - input.target_x_vel) / input.target_x_vel)
            .max(0.0),
        reverse_events,
        reverse_time_s: reverse_time,
        reverse_distance_m: reverse_distance,
        jerk_rms_mps3: jerk_lin,
        angular_jerk_rms_radps3: jerk_ang,
        saturation_pct: pct(saturated, ticks.len()),
        coverage_pct: coverage,
        overlap_pct: overlap,
        path_length_m: path_length,
        driven_length_m: driven,
        completion_time_s: trace.end_s,
        sections: trace.sections.len() as u64,
        zero_length_sections: trace
            .sections
            .iter()
            .filter(|s| s.length_m == 0.0 && s.yaw_change_rad == 0.0)
            .count() as u64,
        completed: trace.completed,
        preset: input.preset.clone(),
        version: env!("CARGO_PKG_VERSION").to_owned(),
    }
}

/// Coverage and overlap [%] of the reachable free area.
///
/// The reachable free area is the set of free map cells (value <= 65 and not unknown, or
/// unknown when `unknown_is_free`) whose centres lie in a planner tile that is not blocked and
/// is 4-connected to the tile of the robot's start. A cell is covered when its centre comes
/// within `tool_radius` of the true base_link position at any plant sample (every 10 ms); it is
/// covered again (overlap) when the tool comes back after [`OVERLAP_GAP_S`] away.
fn coverage(
    map: &OccupancyGrid,
    grid: &TileGrid,
    trace: &Trace,
    tool_radius: f64,
    unknown_is_free: bool,
) -> (f64, f64) {
    let Some(start) = trace.plant.first().map(|s| s.world_from_robot) else {
        return (0.0, 0.0);
    };
    let (sx, sy) = grid.tile_at(start.x, start.y);
    if grid.is_blocked(sx, sy) {
        return (0.0, 0.0);
    }
    let mut reachable_tile = vec![false; grid.cols * grid.rows];
    let mut stack = vec![(sx, sy)];
    reachable_tile[sy * grid.cols + sx] = true;
    while let Some((x, y)) = stack.pop() {
        let neighbours = [
            (x.wrapping_sub(1), y),
            (x + 1, y),
            (x, y.wrapping_sub(1)),
            (x, y + 1),
        ];
        for (nx, ny) in neighbours {
            if !grid.is_blocked(nx, ny) && !reachable_tile[ny * grid.cols + nx] {
                reachable_tile[ny * grid.cols + nx] = true;
                stack.push((nx, ny));
            }
        }
    }
    let n = map.width * map.height;
    let mut reachable = vec![false; n];
    let mut area = 0usize;
    for iy in 0..map.height {
        for ix in 0..map.width {
            let v = map.get(ix, iy);
            let free = if v == crate::map::UNKNOWN {
                unknown_is_free
            } else {
                v <= crate::plan::OCCUPIED_THRESHOLD
            };
            if !free {
                continue;
            }
            let (cx, cy) = map.cell_center(ix, iy);
            let tx = ((cx - grid.origin_x) / grid.tile_size).floor();
            let ty = ((cy - grid.origin_y) / grid.tile_size).floor();
            if tx < 0.0 || ty < 0.0 || tx >= grid.cols as f64 || ty >= grid.rows as f64 {
                continue;
            }
            if reachable_tile[ty as usize * grid.cols + tx as usize] {
                reachable[iy * map.width + ix] = true;
                area += 1;
            }
        }
    }
    if area == 0 {
        return (0.0, 0.0);
    }
    let mut last_seen = vec![f64::NEG_INFINITY; n];
    let mut passes = vec![0u8; n];
    let res = map.resolution;
    let r_cells = (tool_radius / res).ceil() as i64 + 1;
    let r2 = tool_radius * tool_radius;
    for sample in &trace.plant {
        let p = sample.world_from_robot;
        let ci = ((p.x - map.origin_x) / res).floor() as i64;
        let cj = ((p.y - map.origin_y) / res).floor() as i64;
        for j in (cj - r_cells).max(0)..=(cj + r_cells).min(map.height as i64 - 1) {
            for i in (ci - r_cells).max(0)..=(ci + r_cells).min(map.width as i64 - 1) {
                let (cx, cy) = map.cell_center(i as usize, j as usize);
                if (cx - p.x).powi(2) + (cy - p.y).powi(2) > r2 {
                    continue;
                }
                let k = j as usize * map.width + i as usize;
                if sample.t_s - last_seen[k] > OVERLAP_GAP_S {
                    passes[k] = passes[k].saturating_add(1);
                }
                last_seen[k] = sample.t_s;
            }
        }
    }
    let covered = (0..n).filter(|&k| reachable[k] && passes[k] >= 1).count();
    let overlapped = (0..n).filter(|&k| reachable[k] && passes[k] >= 2).count();
    (
        100.0 * covered as f64 / area as f64,
        100.0 * overlapped as f64 / area as f64,
    )
}

impl Metrics {
    /// A plain-text table: metric, value, unit.
    pub fn table(&self) -> String {
        let mut out = format!("{:<26} {:>14}  unit\n", "metric", "value");
        for info in METRICS {
            let value = info.of(self).text();
            out.push_str(&format!("{:<26} {value:>14}  {}\n", info.key, info.unit));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::{PlantSample, TickRecord};

    fn input(trace: &Trace) -> MetricsInput<'_> {
        MetricsInput {
            trace,
            path: &[],
            area: None,
            tool_radius: 0.5,
            unknown_is_free: true,
            target_x_vel: 0.5,
            preset: "test".to_owned(),
        }
    }

    fn plant(speeds: &[f64]) -> Vec<PlantSample> {
        speeds
            .iter()
            .enumerate()
            .map(|(i, &v)| PlantSample {
                t_s: i as f64 * 0.01,
                v,
                ..PlantSample::default()
            })
            .collect()
    }

    #[test]
    fn json_holds_every_metric_in_table_order_then_preset_and_version() {
        let json = serde_json::to_string(&Metrics {
            sections: 3,
            completed: true,
            coverage_pct: 97.5,
            ..Metrics::default()
        })
        .unwrap();
        let keys: Vec<&str> = METRICS
            .iter()
            .map(|m| m.key)
            .chain(["preset", "version"])
            .collect();
        let positions: Vec<usize> = keys
            .iter()
            .map(|k| {
                json.find(&format!("\"{k}\":"))
                    .unwrap_or_else(|| panic!("{k}"))
            })
            .collect();
        assert!(positions.windows(2).all(|w| w[0] < w[1]), "{json}");
        assert!(json.contains("\"sections\":3,") && json.contains("\"completed\":true"));
        assert!(json.contains("\"coverage_pct\":97.5,"), "{json}");
    }

    #[test]
    fn table_prints_quantities_to_four_decimals_counts_and_flags_as_they_are() {
        let table = Metrics {
            lag_mean_m: 0.123456,
            reverse_events: 7,
            completed: true,
            ..Metrics::default()
        }
        .table();
        let row = |key: &str| {
            table
                .lines()
                .find(|l| l.starts_with(&format!("{key} ")))
                .unwrap()
                .split_whitespace()
                .skip(1)
                .collect::<Vec<_>>()
        };
        assert_eq!(row("lag_mean_m"), ["0.1235", "m"]);
        assert_eq!(row("reverse_events"), ["7"]);
        assert_eq!(row("completed"), ["true"]);
        assert_eq!(table.lines().count(), 1 + METRICS.len());
    }

    #[test]
    fn every_metric_has_a_definition_and_coverage_alone_improves_upwards() {
        for m in METRICS {
            assert!(m.definition().len() > 20, "{}", m.key);
            assert!(!m.definition().starts_with(' '), "{}", m.key);
        }
        let higher: Vec<&str> = METRICS
            .iter()
            .filter(|m| m.better == Better::Higher)
            .map(|m| m.key)
            .collect();
        assert_eq!(higher, ["coverage_pct"]);
    }

    #[test]
    fn lag_is_the_distance_from_the_true_pose_to_the_setpoint_used() {
        // Two ticks: a 3-4-5 triangle and a 1 m offset: mean 3 m, max 5 m.
        let tick = |robot: Pose2, goal: Pose2| TickRecord {
            world_from_robot_true: robot,
            world_from_goal: goal,
            ..TickRecord::default()
        };
        let trace = Trace {
            ticks: vec![
                tick(Pose2::new(0.0, 0.0, 0.0), Pose2::new(3.0, 4.0, 0.0)),
                tick(Pose2::new(1.0, 1.0, 0.0), Pose2::new(1.0, 2.0, 0.0)),
            ],
            ..Trace::default()
        };
        let m = compute(&input(&trace));
        assert_eq!(m.lag_mean_m, 3.0);
        assert_eq!(m.lag_max_m, 5.0);
    }

    #[test]
    fn reverse_motion_counts_runs_and_integrates_time_and_distance() {
        // Samples every 10 ms; reversing at samples 1-2 (one run) and 4 (a second run); -0.0005
        // is above the -1 mm/s threshold.
        let trace = Trace {
            plant: plant(&[0.1, -0.01, -0.02, 0.1, -0.005, -0.0005, 0.0]),
            ..Trace::default()
        };
        let m = compute(&input(&trace));
        assert_eq!(m.reverse_events, 2);
        assert!(
            (m.reverse_time_s - 0.03).abs() < 1e-12,
            "{}",
            m.reverse_time_s
        );
        let distance = (0.01 + 0.02 + 0.005) * 0.01;
        assert!((m.reverse_distance_m - distance).abs() < 1e-15);
    }

    #[test]
    fn overshoot_is_the_top_speed_above_the_set_speed_in_percent() {
        for (top, pct) in [(0.55, 10.0), (0.5, 0.0), (0.4, 0.0), (0.75, 50.0)] {
            let trace = Trace {
                plant: plant(&[0.0, top, 0.2]),
                ..Trace::default()
            };
            let m = compute(&input(&trace));
            assert_eq!(m.speed_max_mps, top);
            assert!((m.speed_overshoot_pct - pct).abs() < 1e-9, "{top}: {m:?}");
        }
    }

    #[test]
    fn percentile_is_the_nearest_rank() {
        let values: Vec<f64> = (1..=20).rev().map(f64::from).collect();
        // ceil(0.95 * 20) = 19th smallest.
        assert_eq!(percentile(values.clone(), 95.0), 19.0);
        assert_eq!(percentile(values.clone(), 100.0), 20.0);
        assert_eq!(percentile(values, 1.0), 1.0);
        assert_eq!(percentile(Vec::new(), 95.0), 0.0);
    }

    #[test]
    fn path_length_sums_the_segments() {
        let path = [
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(3.0, 4.0, 0.0),
            Pose2::new(3.0, 4.0, 1.0),
            Pose2::new(3.0, 6.0, 0.0),
        ];
        let trace = Trace::default();
        let m = compute(&MetricsInput {
            path: &path,
            ..input(&trace)
        });
        assert_eq!(m.path_length_m, 7.0);
    }
}
