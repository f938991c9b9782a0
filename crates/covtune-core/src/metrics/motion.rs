//! The robot's motion: tracking of the target, speed against the target's and the set speed,
//! reversing, and jerk.

use crate::trace::{PlantSample, TickRecord, Trace};

use super::path::{CarrotPhase, PathLine, Phase, Progress, on_lane};
use super::{max_of, mean, nan_max, pct, percentile, signed_max};

/// Forward speeds below this count as reversing [m/s].
pub const REVERSE_SPEED_MPS: f64 = -0.01;
/// A reversing event spends at least this long below [`REVERSE_SPEED_MPS`] \[s\].
pub const REVERSE_MIN_S: f64 = 0.1;
/// Forward speeds below this are backward motion: a reversing event lasts while the speed
/// stays below it [m/s].
pub const BACKWARDS_MPS: f64 = -0.001;
/// The plant's speed is above the target's when it exceeds it by this share...
pub const ABOVE_TARGET_SHARE: f64 = 0.02;
/// ...and by at least this much [m/s].
pub const ABOVE_TARGET_MIN_MPS: f64 = 0.001;
/// Width of the centred moving average the speeds are low-passed with before the jerk's second
/// difference \[samples at 100 Hz\] (0.21 s).
pub const JERK_SMOOTHING_SAMPLES: usize = 21;

/// Tracking error of the steered point against the target.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tracking {
    /// Mean signed along-track error, positive when behind \[m\].
    pub lag_mean: f64,
    /// 95th percentile of the absolute along-track error \[m\].
    pub lag_p95: f64,
    /// Largest absolute along-track error \[m\].
    pub lag_max: f64,
    /// Mean absolute cross-track error \[m\].
    pub cross_mean: f64,
    /// 95th percentile of the absolute cross-track error \[m\].
    pub cross_p95: f64,
    /// Largest absolute cross-track error \[m\].
    pub cross_max: f64,
    /// Share of ticks at the controller's clamp \[%\].
    pub saturation_pct: f64,
}

/// The steered point (true pose; the control point `l` ahead of base_link, or base_link itself
/// with `track_base_link`) against the goal at every controller tick, split along and across
/// the goal's direction of travel (its heading, turned by pi when `l` < 0).
pub fn tracking(ticks: &[TickRecord], l: f64, track_base_link: bool) -> Tracking {
    let ahead = if track_base_link { 0.0 } else { l };
    let travel = if l < 0.0 { -1.0 } else { 1.0 };
    let (mut lag, mut cross) = (Vec::with_capacity(ticks.len()), Vec::new());
    for tick in ticks {
        let robot = tick.world_from_robot_true;
        let (sin, cos) = robot.yaw.sin_cos();
        let (px, py) = (robot.x + ahead * cos, robot.y + ahead * sin);
        let goal = tick.world_from_goal;
        let (gs, gc) = goal.yaw.sin_cos();
        let (dx, dy) = (goal.x - px, goal.y - py);
        lag.push(travel * (dx * gc + dy * gs));
        cross.push((dy * gc - dx * gs).abs());
    }
    Tracking {
        lag_mean: mean(lag.iter().copied()),
        lag_max: max_of(lag.iter().map(|v| v.abs())),
        lag_p95: percentile(lag.into_iter().map(f64::abs).collect(), 95.0),
        cross_mean: mean(cross.iter().copied()),
        cross_max: max_of(cross.iter().copied()),
        cross_p95: percentile(cross, 95.0),
        saturation_pct: pct(ticks.iter().filter(|t| t.saturated).count(), ticks.len()),
    }
}

/// Speed against the target's speed and the set speed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Speed {
    /// Largest `v - v_target` [m/s].
    pub over_target_max: f64,
    /// 99th percentile of `v - v_target` [m/s].
    pub over_target_p99: f64,
    /// Time above the target's speed \[s\].
    pub above_target_s: f64,
    /// Largest `v - v_set` [m/s].
    pub over_set_max: f64,
    /// Largest `max(0, v - v_set) / v_set` \[%\].
    pub over_set_pct: f64,
    /// Largest `v - v_target` with the progress on a lane [m/s].
    pub lane_over_target_max: f64,
    /// Largest overshoot over the set speed with the progress on a lane \[%\].
    pub lane_over_set_pct: f64,
}

/// The plant's speed at every sample from the first carrot on, against the speed and set speed
/// of the carrot published last at or before it (target speed 0 once the path has ended).
pub fn speed(trace: &Trace, line: &PathLine, along: &[Progress], phases: &[Phase]) -> Speed {
    let carrot = &trace.carrot;
    let mut k = 0usize;
    let mut over_target = Vec::with_capacity(trace.plant.len());
    let (mut above_s, mut over_set_max, mut over_set_pct) = (0.0, f64::NEG_INFINITY, 0.0f64);
    let (mut lane_over_target, mut lane_over_set_pct) = (f64::NEG_INFINITY, 0.0f64);
    let mut prev_t: Option<f64> = None;
    for (i, sample) in trace.plant.iter().enumerate() {
        let dt = prev_t.map_or(0.0, |p| sample.t_s - p);
        prev_t = Some(sample.t_s);
        while k < carrot.len() && carrot[k].t_s <= sample.t_s {
            k += 1;
        }
        if k == 0 {
            continue;
        }
        let c = carrot[k - 1];
        let v_target = if phases[i].carrot == CarrotPhase::After {
            0.0
        } else {
            c.v
        };
        let over = sample.v - v_target;
        over_target.push(over);
        if over > ABOVE_TARGET_SHARE * v_target.abs() && over > ABOVE_TARGET_MIN_MPS {
            above_s += dt;
        }
        let over_set = sample.v - c.set_speed;
        let share = if c.set_speed > 0.0 {
            100.0 * over_set.max(0.0) / c.set_speed
        } else {
            0.0
        };
        over_set_max = nan_max(over_set_max, over_set);
        over_set_pct = nan_max(over_set_pct, share);
        if on_lane(line, along.get(i)) {
            lane_over_target = nan_max(lane_over_target, over);
            lane_over_set_pct = nan_max(lane_over_set_pct, share);
        }
    }
    let finite_or_zero = |v: f64| if v == f64::NEG_INFINITY { 0.0 } else { v };
    Speed {
        over_target_max: signed_max(over_target.iter().copied()),
        over_target_p99: percentile(over_target, 99.0),
        above_target_s: above_s,
        over_set_max: finite_or_zero(over_set_max),
        over_set_pct,
        lane_over_target_max: finite_or_zero(lane_over_target),
        lane_over_set_pct,
    }
}

/// Driving backwards.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reversing {
    /// Events (see [`reversing`]).
    pub events: u64,
    /// Their total duration \[s\].
    pub time_s: f64,
    /// Distance driven backwards in them \[m\].
    pub distance_m: f64,
    /// Events starting in a turn's window.
    pub in_turns: u64,
    /// Events starting elsewhere with the progress on a lane.
    pub on_lanes: u64,
    /// The other events (progress on a transit, or no path).
    pub in_transits: u64,
}

/// Reversing events of the plant. An event is a run of backward motion (samples below
/// [`BACKWARDS_MPS`]) during which the speed is below [`REVERSE_SPEED_MPS`] for at least
/// [`REVERSE_MIN_S`] in all: one backward manoeuvre counts once however its speed wobbles, and
/// dithering around zero counts never. Each sample stands for the interval before it; an
/// event's time is its run's (from the sample before its first to its last) and its distance
/// the sum of `-v * dt` over the run.
pub fn reversing(
    plant: &[PlantSample],
    line: &PathLine,
    along: &[Progress],
    phases: &[Phase],
) -> Reversing {
    let mut out = Reversing::default();
    let mut i = 1;
    while i < plant.len() {
        if plant[i].v >= BACKWARDS_MPS {
            i += 1;
            continue;
        }
        let first = i;
        let (mut distance, mut below) = (0.0, 0.0);
        while i < plant.len() && plant[i].v < BACKWARDS_MPS {
            let dt = plant[i].t_s - plant[i - 1].t_s;
            distance += -plant[i].v * dt;
            if plant[i].v < REVERSE_SPEED_MPS {
                below += dt;
            }
            i += 1;
        }
        // 1 us of slack for the sum of sample intervals.
        if below >= REVERSE_MIN_S - 1e-6 {
            out.events += 1;
            out.time_s += plant[i - 1].t_s - plant[first - 1].t_s;
            out.distance_m += distance;
            if phases[first].turn_window {
                out.in_turns += 1;
            } else if on_lane(line, along.get(first)) {
                out.on_lanes += 1;
            } else {
                out.in_transits += 1;
            }
        }
    }
    out
}

/// Linear and angular jerk.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Jerk {
    /// RMS linear jerk [m/s^3].
    pub linear_rms: f64,
    /// Largest absolute linear jerk [m/s^3].
    pub linear_max: f64,
    /// RMS angular jerk [rad/s^3].
    pub angular_rms: f64,
    /// Largest absolute angular jerk [rad/s^3].
    pub angular_max: f64,
}

/// Jerk from the plant's true speed and yaw rate at its 100 Hz samples: a centred moving
/// average over [`JERK_SMOOTHING_SAMPLES`], then the second difference over the squared
/// sample interval. A cubic speed profile (constant jerk) gives its jerk exactly: the moving
/// average of a quadratic is the same quadratic shifted by a constant.
pub fn jerk(plant: &[PlantSample]) -> Jerk {
    let n = JERK_SMOOTHING_SAMPLES;
    let (mut linear, mut angular) = (Streamed::default(), Streamed::default());
    if plant.len() >= n + 2 {
        let h = (plant[plant.len() - 1].t_s - plant[0].t_s) / (plant.len() - 1) as f64;
        // One pass over the samples (a run's trace is larger than the cache: each pass costs
        // its reading), the last three averages of each channel kept for the difference.
        let (mut v, mut w) = ([0.0; 3], [0.0; 3]);
        for (k, window) in plant.windows(n).enumerate() {
            v = [
                v[1],
                v[2],
                window.iter().map(|s| s.v).sum::<f64>() / n as f64,
            ];
            w = [
                w[1],
                w[2],
                window.iter().map(|s| s.w).sum::<f64>() / n as f64,
            ];
            if k >= 2 {
                linear.add((v[2] - 2.0 * v[1] + v[0]) / (h * h));
                angular.add((w[2] - 2.0 * w[1] + w[0]) / (h * h));
            }
        }
    }
    Jerk {
        linear_rms: linear.rms(),
        linear_max: linear.max,
        angular_rms: angular.rms(),
        angular_max: angular.max,
    }
}

/// The root mean square and the largest absolute value of values seen one at a time: the
/// same sums, in the same order, as [`super::rms`] and [`max_of`] of them all.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Streamed {
    squares: f64,
    count: usize,
    /// Largest absolute value so far (0 for none; NaN once one is NaN).
    pub(super) max: f64,
}

impl Streamed {
    pub(super) fn add(&mut self, v: f64) {
        self.squares += v * v;
        self.count += 1;
        self.max = nan_max(self.max, v.abs());
    }

    pub(super) fn rms(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            (self.squares / self.count as f64).sqrt()
        }
    }
}
