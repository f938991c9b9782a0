//! A real run scored: a robot's logged poses (with its measured speeds, and the target it was
//! steered to where the log has one) made into a [`Trace`] that [`crate::metrics`] reads as
//! it reads a simulated one, so that a robot's run and its simulation are measured by the
//! same definitions.
//!
//! What the log gives and how it becomes a trace:
//! - **Poses** are resampled to the plant's 100 Hz (every [`SAMPLE_S`] from the first pose):
//!   positions linearly, the yaw unwrapped first (the simulator's yaw is continuous too), so
//!   that every metric defined on 100 Hz plant samples (the jerk's smoothing window, the
//!   coverage track) means the same on a log. Samples are taken in time order: a time that
//!   does not increase (a duplicate, a clock jump backwards) drops the sample and is counted;
//!   gaps longer than [`GAP_S`] are bridged linearly and reported.
//! - **Speeds** are the log's measured forward speed and yaw rate (odometry's twist) where it
//!   has them, resampled the same way; else they are the poses' differences (the displacement
//!   along the heading over each interval, the yaw change over it), at the intervals'
//!   midpoints.
//! - **The section schedule** (which the path, turn and speed metrics read: the simulator's
//!   is the interpolator's) comes from the robot's progress along the path
//!   ([`crate::metrics::path::follow`]): a translating section starts when the robot's
//!   progress enters its segment (after a turn: once the steered point has left the turn's
//!   corner by [`ARRIVAL_M`]), an in-place turn when the steered point (base_link, or the
//!   control point `l` ahead of it in carrot mode) arrives at its corner (its closest
//!   approach once within [`ARRIVAL_M`]: see `corner_arrival`), a turn the path starts with
//!   at t = 0; it lasts its planned duration (the interpolator's, from the preset); the last translating section
//!   lasts to the log's end. The path is finished when the progress comes within
//!   [`ARRIVAL_M`] of its end.
//! - **The target** (tracking_pid's `traj_point`, or any pose topic), where given, is the
//!   carrot: the tracking metrics compare the robot's pose at each target message's time (the
//!   log's poses and speeds interpolated there) with it, and the speed metrics compare the robot's speed with its speed.
//!   Without it those metrics are not applicable ([`crate::metrics::not_observed`]).

use crate::geom::{Pose2, normalize_angle};
use crate::interp::{InterpConfig, schedule};
use crate::metrics::path::{PathLine, follow};
use crate::trace::{CarrotSample, Origin, PlantSample, SectionRecord, TickRecord, Trace};

/// Spacing of the resampled poses \[s\]: the simulator's plant rate (100 Hz).
pub const SAMPLE_S: f64 = 0.01;
/// An interval between two logged poses longer than this is a gap, reported \[s\].
pub const GAP_S: f64 = 0.25;
/// The robot has reached a corner (or the path's end) when its progress along the path is
/// within this of it \[m\].
pub const ARRIVAL_M: f64 = 0.05;

/// One logged pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoggedPose {
    /// Time \[s\] (any origin: the log's clock).
    pub t_s: f64,
    /// The robot's pose in the path's frame [m, m, rad].
    pub pose: Pose2,
}

/// One logged speed measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoggedTwist {
    /// Time \[s\], on the poses' clock.
    pub t_s: f64,
    /// Forward speed \[m/s\].
    pub v: f64,
    /// Yaw rate \[rad/s\].
    pub w: f64,
}

/// One target message: where the robot was being steered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoggedTarget {
    /// Time \[s\], on the poses' clock.
    pub t_s: f64,
    /// The target pose in the path's frame [m, m, rad].
    pub pose: Pose2,
    /// The target's speed along its path \[m/s\].
    pub v: f64,
    /// The target's yaw rate \[rad/s\].
    pub w: f64,
}

/// What a robot's log holds of a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoggedRun {
    /// The robot's poses, in the order logged.
    pub poses: Vec<LoggedPose>,
    /// Its measured speeds, in the order logged; empty: the speeds come from the poses.
    pub twists: Vec<LoggedTwist>,
    /// The target, in the order logged; `None`: the log has none.
    pub target: Option<Vec<LoggedTarget>>,
}

/// The settings a run is scored with (from the preset).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScoreConfig {
    /// The interpolator's settings: the turns' planned durations and the set speed
    /// (`target_x_vel`).
    pub interp: InterpConfig,
    /// Matching window of the robot's progress along the path: the look-ahead of the
    /// metrics (see [`crate::metrics::path::look_ahead`]) \[m\].
    pub look_ahead_m: f64,
    /// How far ahead of base_link the controller's steered point is (tracking_pid's `l` in
    /// carrot mode; 0 where base_link itself is steered): the point that arrives at a
    /// corner \[m\].
    pub steered_ahead_m: f64,
}

impl ScoreConfig {
    /// The settings of `input`'s metrics, with the interpolator's `interp`.
    pub fn of(input: &crate::metrics::MetricsInput, interp: InterpConfig) -> Self {
        Self {
            interp,
            look_ahead_m: crate::metrics::path::look_ahead(input.l),
            steered_ahead_m: if input.track_base_link { 0.0 } else { input.l },
        }
    }
}

/// What was done with the log, for the report.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScoreReport {
    /// The log's time of the trace's t = 0 (the first pose kept) \[s\].
    pub origin_s: f64,
    /// Poses kept.
    pub poses: usize,
    /// Poses dropped because their time did not increase (duplicates, clock jumps back).
    pub poses_out_of_order: usize,
    /// Poses dropped because a number was not finite.
    pub poses_not_finite: usize,
    /// The gaps longer than [`GAP_S`]: (start on the trace's clock, length) \[s\].
    pub gaps: Vec<(f64, f64)>,
    /// Speed measurements used (0: from the poses' differences).
    pub twists: usize,
    /// Target messages used (`None`: no target).
    pub targets: Option<usize>,
    /// Sections of the path the robot reached, of all.
    pub sections_reached: (usize, usize),
    /// When the robot reached the path's end, on the trace's clock \[s\].
    pub finished_at_s: Option<f64>,
}

impl ScoreReport {
    /// The report as lines of text, with units.
    pub fn lines(&self) -> Vec<String> {
        let mut out = vec![format!(
            "poses: {} kept, t = 0 at {:.6} s of the log; resampled every {SAMPLE_S} s",
            self.poses, self.origin_s
        )];
        if self.poses_out_of_order > 0 {
            out.push(format!(
                "poses dropped: {} whose time did not increase (duplicates or clock jumps back)",
                self.poses_out_of_order
            ));
        }
        if self.poses_not_finite > 0 {
            out.push(format!(
                "poses dropped: {} with a number not finite",
                self.poses_not_finite
            ));
        }
        if let Some(longest) = self.gaps.iter().map(|g| g.1).max_by(f64::total_cmp) {
            out.push(format!(
                "gaps: {} longer than {GAP_S} s, {:.3} s in all, longest {longest:.3} s \
                 (bridged linearly)",
                self.gaps.len(),
                self.gaps.iter().map(|g| g.1).sum::<f64>()
            ));
        }
        out.push(if self.twists > 0 {
            format!("speeds: {} measurements of the log", self.twists)
        } else {
            "speeds: from the poses' differences (the log has no measured speeds)".to_owned()
        });
        out.push(match self.targets {
            Some(n) => format!("target: {n} messages"),
            None => "target: none (tracking and speed-against-target metrics are n/a)".to_owned(),
        });
        out.push(format!(
            "sections reached: {} of {}; {}",
            self.sections_reached.0,
            self.sections_reached.1,
            match self.finished_at_s {
                Some(t) => format!("the path's end reached at {t:.2} s"),
                None => "the path's end not reached".to_owned(),
            }
        ));
        out
    }
}

/// Why a log could not be scored.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ScoreError {
    /// Fewer than two usable poses.
    #[error("the log has {0} usable poses: at least two are needed")]
    TooFewPoses(usize),
    /// The path has fewer than two poses.
    #[error("the path has {0} poses: at least two are needed")]
    ShortPath(usize),
}

/// The run of `log` along `path` as a trace, and what was done with the log.
pub fn logged_trace(
    log: &LoggedRun,
    path: &[Pose2],
    cfg: &ScoreConfig,
) -> Result<(Trace, ScoreReport), ScoreError> {
    if path.len() < 2 {
        return Err(ScoreError::ShortPath(path.len()));
    }
    let mut report = ScoreReport::default();
    let poses = clean_poses(&log.poses, &mut report);
    if poses.len() < 2 {
        return Err(ScoreError::TooFewPoses(poses.len()));
    }
    let origin = poses[0].t_s;
    report.origin_s = origin;
    report.poses = poses.len();
    for w in poses.windows(2) {
        let dt = w[1].t_s - w[0].t_s;
        if dt > GAP_S {
            report.gaps.push((w[0].t_s - origin, dt));
        }
    }
    let twists: Vec<LoggedTwist> = increasing(&log.twists, |s| s.t_s)
        .filter(|s| s.v.is_finite() && s.w.is_finite())
        .collect();
    report.twists = twists.len();
    // The speeds: measured, or the poses' differences at the intervals' midpoints.
    let speeds: Vec<LoggedTwist> = if twists.is_empty() {
        poses
            .windows(2)
            .map(|w| {
                let (a, b, dt) = (w[0].pose, w[1].pose, w[1].t_s - w[0].t_s);
                let mid = a.yaw + 0.5 * (b.yaw - a.yaw);
                LoggedTwist {
                    t_s: 0.5 * (w[0].t_s + w[1].t_s),
                    v: ((b.x - a.x) * mid.cos() + (b.y - a.y) * mid.sin()) / dt,
                    w: (b.yaw - a.yaw) / dt,
                }
            })
            .collect()
    } else {
        twists
    };
    let last = poses[poses.len() - 1].t_s;
    let count = ((last - origin) / SAMPLE_S).floor() as usize + 1;
    // The robot at log time `t` (not before the previous call's): its pose between the two
    // poses around `t`, its speeds between the two speed samples around it.
    let robot_at = |t: f64, (k, j): &mut (usize, usize)| {
        while *k + 2 < poses.len() && poses[*k + 1].t_s <= t {
            *k += 1;
        }
        while *j + 1 < speeds.len() && speeds[*j + 1].t_s <= t {
            *j += 1;
        }
        let (v, w) = lerp_twist(&speeds, *j, t);
        (lerp_pose(poses[*k], poses[*k + 1], t), v, w)
    };
    let mut cursor = (0usize, 0usize);
    let plant: Vec<PlantSample> = (0..count)
        .map(|i| {
            let t = origin + i as f64 * SAMPLE_S;
            let (pose, v, w) = robot_at(t, &mut cursor);
            PlantSample {
                t_s: i as f64 * SAMPLE_S,
                world_from_robot: pose,
                v,
                vy: 0.0,
                w,
                at_limit: false,
            }
        })
        .collect();
    let end_s = plant.last().map_or(0.0, |s| s.t_s);

    let planned = schedule(path, &cfg.interp);
    let line = PathLine::new(path, 0.0);
    let along = follow(&line, &plant, cfg.look_ahead_m);
    // Arc length of the path at each pose.
    let mut arc = vec![0.0; path.len()];
    for (i, w) in path.windows(2).enumerate() {
        arc[i + 1] = arc[i] + (w[1].x - w[0].x).hypot(w[1].y - w[0].y);
    }
    let length = arc[path.len() - 1];
    let finished = along
        .iter()
        .position(|p| p.s >= length - ARRIVAL_M)
        .map(|i| plant[i].t_s);
    report.finished_at_s = finished;
    let mut sections: Vec<SectionRecord> = Vec::with_capacity(planned.len());
    // The steered point: the control point `l` ahead of base_link, or base_link itself.
    let steered = |i: usize| {
        let p = plant[i].world_from_robot;
        let (sin, cos) = p.yaw.sin_cos();
        (
            p.x + cfg.steered_ahead_m * cos,
            p.y + cfg.steered_ahead_m * sin,
        )
    };
    let near = |i: usize, corner: Pose2| {
        let (x, y) = steered(i);
        (x - corner.x).hypot(y - corner.y) <= ARRIVAL_M
    };
    let mut from = 0usize;
    let mut translated = false;
    // The corner of the last in-place section: the next translating one starts when the
    // robot has left it.
    let mut corner: Option<Pose2> = None;
    for sec in &planned {
        let start = if sec.length > 0.0 {
            translated = true;
            (from..plant.len()).find(|&i| {
                line.segments[along[i].segment].section >= sec.index
                    && corner.is_none_or(|c| !near(i, c))
            })
        } else if !translated {
            // The path starts with this turn: so does the run.
            Some(from)
        } else {
            corner_arrival(
                from,
                sec.index,
                sec.world_from_start,
                &along,
                &line,
                &arc,
                &steered,
            )
        };
        let Some(start) = start else { break };
        from = start;
        corner = (sec.length == 0.0).then_some(sec.world_from_start);
        sections.push(SectionRecord {
            index: sec.index,
            start_s: plant[from].t_s,
            world_from_start: sec.world_from_start,
            world_from_end: sec.world_from_end,
            length_m: sec.length,
            yaw_change_rad: sec.yaw_change,
            duration_s: sec.duration_s(),
        });
    }
    // A translating section lasts until the next one starts; the last until past the log's
    // end (a log has no interpolator that finishes: the target, where there is one, is in
    // force to the end).
    let starts: Vec<f64> = sections.iter().map(|s| s.start_s).collect();
    let n = sections.len();
    for (i, s) in sections.iter_mut().enumerate() {
        if s.length_m > 0.0 {
            let until = match starts.get(i + 1) {
                Some(&next) => next,
                None => end_s + SAMPLE_S,
            };
            s.duration_s = (until - s.start_s).max(0.0);
        }
    }
    report.sections_reached = (n, planned.len());
    let completed = n == planned.len() && finished.is_some();

    let set_speed = cfg.interp.target_x_vel;
    let (carrot, ticks, has_target) = match &log.target {
        Some(targets) => {
            let targets: Vec<LoggedTarget> = increasing(targets, |s| s.t_s)
                .filter(|s| s.t_s >= origin && s.t_s <= last)
                .collect();
            report.targets = Some(targets.len());
            let carrot = targets
                .iter()
                .map(|s| CarrotSample {
                    t_s: s.t_s - origin,
                    world_from_carrot: s.pose,
                    v: s.v,
                    w: s.w,
                    set_speed,
                })
                .collect();
            // Each target beside the robot at the target's own time (not the nearest of the
            // 100 Hz samples, up to 5 ms away).
            let mut cursor = (0usize, 0usize);
            let ticks = targets
                .iter()
                .map(|s| {
                    let (robot, v, w) = robot_at(s.t_s, &mut cursor);
                    let mut tick =
                        TickRecord::path_tracker(s.t_s - origin, f64::NAN, robot, robot, s.pose);
                    (tick.goal_v, tick.goal_w, tick.v, tick.w) = (s.v, s.w, v, w);
                    (tick.v_cmd, tick.vy_cmd, tick.w_cmd) = (f64::NAN, f64::NAN, f64::NAN);
                    tick
                })
                .collect();
            (carrot, ticks, true)
        }
        None => {
            // No target: one carrot for the set speed, its own speed unknown.
            let carrot = vec![CarrotSample {
                t_s: 0.0,
                world_from_carrot: path[0],
                v: f64::NAN,
                w: f64::NAN,
                set_speed,
            }];
            (carrot, Vec::new(), false)
        }
    };
    let trace = Trace {
        ticks,
        plant,
        carrot,
        sections,
        end_s,
        completed,
        diverged: None,
        origin: Origin::Logged { target: has_target },
        // A log has no MPPI cycles, and no command covtune's controller server refused.
        mppi: Vec::new(),
        ignored_commands: 0,
    };
    Ok((trace, report))
}

/// The sample at which the robot arrives at the corner of the in-place section `index`
/// (searched from sample `from`, until its progress is on a later section's segment): the
/// steered point's closest approach to the corner after it first comes within
/// [`ARRIVAL_M`] of it; where it never comes that close, its closest approach, provided the
/// robot's progress came within [`ARRIVAL_M`] of the corner along the path. `None`: the
/// robot has not arrived.
fn corner_arrival(
    from: usize,
    index: usize,
    corner: Pose2,
    along: &[crate::metrics::path::Progress],
    line: &PathLine,
    arc: &[f64],
    steered: &dyn Fn(usize) -> (f64, f64),
) -> Option<usize> {
    let end = along[from..]
        .iter()
        .position(|p| line.segments[p.segment].section > index)
        .map_or(along.len(), |offset| from + offset);
    let dist = |i: usize| {
        let (x, y) = steered(i);
        (x - corner.x).hypot(y - corner.y)
    };
    if let Some(mut i) = (from..end).find(|&i| dist(i) <= ARRIVAL_M) {
        // (Past `end` too: a robot beside the path is matched to the next segment before
        // it reaches the corner.)
        while i + 1 < along.len() && dist(i + 1) < dist(i) {
            i += 1;
        }
        return Some(i);
    }
    let came_near = along[from..end]
        .iter()
        .any(|p| p.s >= arc[index] - ARRIVAL_M);
    if !came_near && end == along.len() {
        return None;
    }
    (from..end.max(from + 1).min(along.len())).min_by(|&a, &b| dist(a).total_cmp(&dist(b)))
}

/// A target from its poses alone ((time \[s\], pose) in order): its speed along its heading
/// and its yaw rate from each pose to the next (the last pose keeps the speeds before it;
/// a lone pose is at rest).
pub fn target_from_poses(poses: &[(f64, Pose2)]) -> Vec<LoggedTarget> {
    let mut out: Vec<LoggedTarget> = Vec::with_capacity(poses.len());
    for (i, &(t_s, pose)) in poses.iter().enumerate() {
        let (v, w) = match poses.get(i + 1) {
            Some(&(t1, next)) if t1 > t_s => {
                let dt = t1 - t_s;
                let (sin, cos) = pose.yaw.sin_cos();
                (
                    ((next.x - pose.x) * cos + (next.y - pose.y) * sin) / dt,
                    normalize_angle(next.yaw - pose.yaw) / dt,
                )
            }
            _ => out.last().map_or((0.0, 0.0), |p| (p.v, p.w)),
        };
        out.push(LoggedTarget { t_s, pose, v, w });
    }
    out
}

/// The items of `items` whose time increases strictly, in order.
fn increasing<T: Copy>(items: &[T], time: impl Fn(&T) -> f64) -> impl Iterator<Item = T> {
    let mut last = f64::NEG_INFINITY;
    items.iter().copied().filter(move |s| {
        let t = time(s);
        let keep = t.is_finite() && t > last;
        if keep {
            last = t;
        }
        keep
    })
}

/// The poses with finite numbers and increasing times, the yaw unwrapped.
fn clean_poses(poses: &[LoggedPose], report: &mut ScoreReport) -> Vec<LoggedPose> {
    let mut out: Vec<LoggedPose> = Vec::with_capacity(poses.len());
    for p in poses {
        let finite = [p.t_s, p.pose.x, p.pose.y, p.pose.yaw]
            .iter()
            .all(|v| v.is_finite());
        if !finite {
            report.poses_not_finite += 1;
            continue;
        }
        match out.last() {
            Some(prev) if p.t_s <= prev.t_s => report.poses_out_of_order += 1,
            Some(prev) => {
                let yaw = prev.pose.yaw + normalize_angle(p.pose.yaw - prev.pose.yaw);
                out.push(LoggedPose {
                    t_s: p.t_s,
                    pose: Pose2::new(p.pose.x, p.pose.y, yaw),
                });
            }
            None => out.push(*p),
        }
    }
    out
}

/// The pose at `t` between `a` and `b` (their yaws unwrapped), clamped to them.
fn lerp_pose(a: LoggedPose, b: LoggedPose, t: f64) -> Pose2 {
    let f = ((t - a.t_s) / (b.t_s - a.t_s)).clamp(0.0, 1.0);
    let mix = |x: f64, y: f64| x + (y - x) * f;
    Pose2::new(
        mix(a.pose.x, b.pose.x),
        mix(a.pose.y, b.pose.y),
        mix(a.pose.yaw, b.pose.yaw),
    )
}

/// The speeds at `t` from `speeds[j]` and the next (held before the first and after the last).
fn lerp_twist(speeds: &[LoggedTwist], j: usize, t: f64) -> (f64, f64) {
    let a = speeds[j];
    match speeds.get(j + 1) {
        Some(b) if t > a.t_s => {
            let f = ((t - a.t_s) / (b.t_s - a.t_s)).clamp(0.0, 1.0);
            (a.v + (b.v - a.v) * f, a.w + (b.w - a.w) * f)
        }
        _ => (a.v, a.w),
    }
}

#[cfg(test)]
mod tests;
