//! Observer of the pipeline: the numbers that say whether a tuning change helped.
//! Every definition is documented on its field and in the README.

/// Per-run metrics, serialised to JSON under exactly these keys.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Metrics {
    pub cross_track_rms_m: f64,
    pub cross_track_max_m: f64,
    pub cross_track_p95_m: f64,
    pub heading_rms_rad: f64,
    pub heading_max_rad: f64,
    pub lag_mean_m: f64,
    pub lag_max_m: f64,
    pub target_speed_max_mps: f64,
    pub speed_max_mps: f64,
    pub speed_overshoot_pct: f64,
    pub reverse_events: u64,
    pub reverse_time_s: f64,
    pub reverse_distance_m: f64,
    pub jerk_rms_mps3: f64,
    pub angular_jerk_rms_radps3: f64,
    pub saturation_pct: f64,
    pub coverage_pct: f64,
    pub overlap_pct: f64,
    pub path_length_m: f64,
    pub driven_length_m: f64,
    pub completion_time_s: f64,
    pub sections: u64,
    pub zero_length_sections: u64,
    pub completed: bool,
    /// Name of the preset file the run came from.
    pub preset: String,
    /// covtune version that produced the numbers.
    pub version: String,
}

use crate::geom::{Pose2, normalize_angle};
use crate::map::OccupancyGrid;
use crate::plan::TileGrid;
use crate::trace::Trace;

/// Plant speeds below this do not count as reverse motion [m/s].
pub const REVERSE_EPS: f64 = 1e-3;
/// A cell counts as covered again (overlap) when the tool returns to it after at least this
/// long away [s].
pub const OVERLAP_GAP_S: f64 = 1.0;

/// What the metrics are computed from.
pub struct MetricsInput<'a> {
    /// The finished run.
    pub trace: &'a Trace,
    /// The path that was run.
    pub path: &'a [Pose2],
    /// The map and the planner's tile grid, for coverage; `None` skips coverage (0 %).
    pub area: Option<(&'a OccupancyGrid, &'a TileGrid)>,
    /// Tool radius, the coverage footprint [m].
    pub tool_radius: f64,
    /// Whether unknown map cells count as free.
    pub unknown_is_free: bool,
    /// The interpolator's set speed, reference of the overshoot [m/s].
    pub target_x_vel: f64,
    /// Preset name for the report.
    pub preset: String,
}

/// Distance from `p` to segment `a`-`b` [m].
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
            let p = [tick.true_pose.x, tick.true_pose.y];
            let d = (window_start(path, section)..=section)
                .map(|i| segment_distance(p, path[i], path[i + 1]))
                .fold(f64::INFINITY, f64::min);
            cross.push(d);
        }
    }
    // Heading error: true yaw minus the yaw of the setpoint the controller used, wrapped.
    let heading: Vec<f64> = ticks
        .iter()
        .map(|t| normalize_angle(t.true_pose.yaw - t.goal.yaw).abs())
        .collect();
    // Lag: distance from the true base_link position to the setpoint the controller used.
    let lag: Vec<f64> = ticks
        .iter()
        .map(|t| (t.goal.x - t.true_pose.x).hypot(t.goal.y - t.true_pose.y))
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
        driven += (b.pose.x - a.pose.x).hypot(b.pose.y - a.pose.y);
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
    let Some(start) = trace.plant.first().map(|s| s.pose) else {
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
        let p = sample.pose;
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

/// Units of each metric, for tables.
pub const UNITS: &[(&str, &str)] = &[
    ("cross_track_rms_m", "m"),
    ("cross_track_max_m", "m"),
    ("cross_track_p95_m", "m"),
    ("heading_rms_rad", "rad"),
    ("heading_max_rad", "rad"),
    ("lag_mean_m", "m"),
    ("lag_max_m", "m"),
    ("target_speed_max_mps", "m/s"),
    ("speed_max_mps", "m/s"),
    ("speed_overshoot_pct", "%"),
    ("reverse_events", ""),
    ("reverse_time_s", "s"),
    ("reverse_distance_m", "m"),
    ("jerk_rms_mps3", "m/s^3"),
    ("angular_jerk_rms_radps3", "rad/s^3"),
    ("saturation_pct", "%"),
    ("coverage_pct", "%"),
    ("overlap_pct", "%"),
    ("path_length_m", "m"),
    ("driven_length_m", "m"),
    ("completion_time_s", "s"),
    ("sections", ""),
    ("zero_length_sections", ""),
    ("completed", ""),
];

impl Metrics {
    /// The metrics as (key, value text, unit) rows, in JSON order.
    pub fn rows(&self) -> Vec<(&'static str, String, &'static str)> {
        let json = serde_json::to_value(self).unwrap_or_default();
        UNITS
            .iter()
            .map(|(key, unit)| {
                let value = match &json[*key] {
                    serde_json::Value::Number(n) if n.is_f64() => {
                        format!("{:.4}", n.as_f64().unwrap_or(f64::NAN))
                    }
                    other => other.to_string(),
                };
                (*key, value, *unit)
            })
            .collect()
    }

    /// A plain-text table: metric, value, unit.
    pub fn table(&self) -> String {
        let mut out = format!("{:<26} {:>14}  unit\n", "metric", "value");
        for (key, value, unit) in self.rows() {
            out.push_str(&format!("{key:<26} {value:>14}  {unit}\n"));
        }
        out
    }
}
