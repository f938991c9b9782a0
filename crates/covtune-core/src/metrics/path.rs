//! The robot against the planned path: its progress along the path (arc length), its signed
//! deviation from the path there, and its heading against the path's tangent.
//!
//! Progress is found once per plant sample and is monotone: each sample is projected onto the
//! part of the path from the previous progress to a look-ahead beyond it ([`look_ahead`]: 1 m
//! plus twice the control point's offset `l`), and the nearest point there is its progress.
//! The window is long enough that a robot cutting a corner, or stopping `l` short of the tip of
//! a spike (carrot mode steers the control point, not base_link, to the path), moves on to the
//! next segment, and short enough that a lane is matched only once the progress has come within
//! the look-ahead of it along the path: a robot in the middle of a lane is never matched to the
//! next lane, however close to it it drives (a nearest-point projection onto the whole path
//! would put a robot nearer the next lane there). Near a lane's end, within the look-ahead of
//! the next lane along the path, a robot nearer the next lane than its own is matched to it.
//! A robot that cuts off more
//! than the look-ahead of path (the tip of a long narrow spike) stays matched to the tip
//! until it comes back near the path beyond it.

use crate::geom::{Pose2, normalize_angle};
use crate::trace::{PlantSample, Trace};

use super::{max_of, percentile, rms};

/// How far beyond the previous progress a plant sample is matched to the path, besides twice
/// the control point's offset \[m\].
pub const LOOK_AHEAD_M: f64 = 1.0;

/// The look-ahead of [`follow`] for a control point `l` ahead of base_link \[m\].
pub fn look_ahead(l: f64) -> f64 {
    LOOK_AHEAD_M + 2.0 * l.abs()
}

/// How long after an in-place turn's planned end its window lasts \[s\].
pub const TURN_TAIL_S: f64 = 1.0;

/// One translating segment of the path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Start point, map frame \[m\].
    pub a: [f64; 2],
    /// Unit direction.
    pub dir: [f64; 2],
    /// Length \[m\].
    pub len: f64,
    /// Arc length of the path at the segment's start \[m\].
    pub s0: f64,
    /// Index of the section (pose pair) in the path.
    pub section: usize,
    /// Whether the segment is a lane (at least the lane length long) rather than a transit.
    pub lane: bool,
}

/// The path's translating segments with their arc lengths.
#[derive(Clone, Debug, PartialEq)]
pub struct PathLine {
    /// Translating segments, in path order.
    pub segments: Vec<Segment>,
}

impl PathLine {
    /// The segments of `path` that translate; those at least `lane_min` \[m\] long are lanes.
    pub fn new(path: &[Pose2], lane_min: f64) -> Self {
        let mut segments = Vec::new();
        let mut s0 = 0.0;
        for (i, w) in path.windows(2).enumerate() {
            let (dx, dy) = (w[1].x - w[0].x, w[1].y - w[0].y);
            let len = dx.hypot(dy);
            if len > 0.0 {
                segments.push(Segment {
                    a: [w[0].x, w[0].y],
                    dir: [dx / len, dy / len],
                    len,
                    s0,
                    section: i,
                    lane: len >= lane_min,
                });
                s0 += len;
            }
        }
        Self { segments }
    }

    /// Length of the path: the sum of its segments \[m\].
    pub fn length(&self) -> f64 {
        self.segments.last().map_or(0.0, |s| s.s0 + s.len)
    }
}

/// Where a plant sample is on the path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Arc length along the path \[m\].
    pub s: f64,
    /// Index into [`PathLine::segments`] of the segment the sample was matched to.
    pub segment: usize,
    /// Signed distance from base_link to the path at `s`, positive to the left of the path's
    /// direction \[m\].
    pub deviation: f64,
}

/// The progress of every plant sample, matched within `look_ahead` \[m\] beyond the previous
/// progress (empty when the path has no translating segment).
pub fn follow(line: &PathLine, plant: &[PlantSample], look_ahead: f64) -> Vec<Progress> {
    let segs = &line.segments;
    if segs.is_empty() {
        return Vec::new();
    }
    let mut out = Vec::with_capacity(plant.len());
    let (mut s_prev, mut k_prev) = (0.0, 0usize);
    for sample in plant {
        let p = sample.world_from_robot;
        // The nearest point of segment `k` inside the window, with its distance.
        let project = |k: usize| {
            let seg = segs[k];
            let (rx, ry) = (p.x - seg.a[0], p.y - seg.a[1]);
            let along = rx * seg.dir[0] + ry * seg.dir[1];
            let cross = seg.dir[0] * ry - seg.dir[1] * rx;
            // The part of this segment inside the window, as distances along it.
            let lo = (s_prev - seg.s0).max(0.0);
            let hi = (s_prev + look_ahead - seg.s0).min(seg.len).max(lo);
            let t = along.clamp(lo, hi);
            (along, t, cross)
        };
        // The projection's progress and its distance from the path.
        let progress = |k: usize, (along, t, cross): (f64, f64, f64)| {
            let deviation = if t == along {
                cross
            } else {
                (along - t).hypot(cross).copysign(cross)
            };
            let progress = Progress {
                s: segs[k].s0 + t,
                segment: k,
                deviation,
            };
            (deviation.abs(), progress)
        };
        // The previous progress's segment is always in the window; later ones while they
        // start inside it.
        let mut best = progress(k_prev, project(k_prev));
        let mut k = k_prev + 1;
        while k < segs.len() && segs[k].s0 <= s_prev + look_ahead {
            let (along, t, cross) = project(k);
            // The distance is at least either leg (so is `hypot`'s, rounded): a candidate
            // no nearer by a leg cannot be nearer, and its `hypot` is skipped.
            if (along - t).abs().max(cross.abs()) < best.0 {
                let candidate = progress(k, (along, t, cross));
                if candidate.0 < best.0 {
                    best = candidate;
                }
            }
            k += 1;
        }
        let progress = best.1;
        s_prev = progress.s;
        k_prev = progress.segment;
        out.push(progress);
    }
    out
}

/// What the carrot is doing at a plant sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CarrotPhase {
    /// No section has started yet.
    Before,
    /// On a section that translates.
    Translate,
    /// On an in-place turn (rotation only).
    Turn,
    /// On a section with neither translation nor rotation.
    Still,
    /// The last section has ended.
    After,
}

/// A plant sample's place in the schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Phase {
    /// What the carrot is doing.
    pub carrot: CarrotPhase,
    /// Whether the sample lies in an in-place turn or the [`TURN_TAIL_S`] after it.
    pub turn_window: bool,
}

/// The phase of every plant sample, from the section schedule.
pub fn phases(trace: &Trace) -> Vec<Phase> {
    let sections = &trace.sections;
    // The end of the last section, if the interpolator got there.
    let end_s = sections
        .last()
        .map(|s| s.start_s + s.duration_s)
        .filter(|_| trace_finished(trace));
    let mut turn_until = f64::NEG_INFINITY;
    let mut i = 0usize;
    let mut out = Vec::with_capacity(trace.plant.len());
    for sample in &trace.plant {
        let t = sample.t_s;
        while i < sections.len() && sections[i].start_s <= t {
            let s = sections[i];
            if is_turn(s.length_m, s.yaw_change_rad) {
                turn_until = s.start_s + s.duration_s + TURN_TAIL_S;
            }
            i += 1;
        }
        let carrot = if i == 0 {
            CarrotPhase::Before
        } else if end_s.is_some_and(|end| t >= end) {
            CarrotPhase::After
        } else {
            let s = sections[i - 1];
            if s.length_m > 0.0 {
                CarrotPhase::Translate
            } else if s.yaw_change_rad != 0.0 {
                CarrotPhase::Turn
            } else {
                CarrotPhase::Still
            }
        };
        out.push(Phase {
            carrot,
            turn_window: i > 0 && t <= turn_until,
        });
    }
    out
}

/// Whether the interpolator reached the end of the path's last section (every section started).
fn trace_finished(trace: &Trace) -> bool {
    trace.completed
        || trace.end_s
            >= trace
                .sections
                .last()
                .map_or(0.0, |s| s.start_s + s.duration_s)
}

/// Whether a section with this length \[m\] and yaw change \[rad\] is an in-place turn.
pub fn is_turn(length_m: f64, yaw_change_rad: f64) -> bool {
    length_m == 0.0 && yaw_change_rad != 0.0
}

/// RMS, 95th percentile and maximum of absolute values.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Spread {
    /// Root mean square.
    pub rms: f64,
    /// 95th percentile (nearest rank) of the absolute values.
    pub p95: f64,
    /// Largest absolute value.
    pub max: f64,
}

impl Spread {
    fn of(values: Vec<f64>) -> Self {
        Self {
            rms: rms(values.iter().copied()),
            max: max_of(values.iter().map(|v| v.abs())),
            p95: percentile(values.into_iter().map(f64::abs).collect(), 95.0),
        }
    }
}

/// The path metrics of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PathMetrics {
    /// Deviation on every translating section.
    pub all: Spread,
    /// Deviation where the progress is on a lane.
    pub lanes: Spread,
    /// Deviation where the progress is on a transit.
    pub transits: Spread,
    /// RMS heading error against the tangent \[rad\].
    pub heading_rms: f64,
    /// Largest heading error against the tangent \[rad\].
    pub heading_max: f64,
    /// Final progress in percent of the path's length.
    pub progress_pct: f64,
}

/// Deviation and heading at the samples whose carrot translates, and the final progress.
/// `l` < 0 (tracking backwards) turns the tangent by pi.
pub fn path_metrics(
    line: &PathLine,
    along: &[Progress],
    phases: &[Phase],
    plant: &[PlantSample],
    l: f64,
) -> PathMetrics {
    let (mut all, mut lanes, mut transits) = (Vec::new(), Vec::new(), Vec::new());
    let mut heading = super::motion::Streamed::default();
    let flip = if l < 0.0 { std::f64::consts::PI } else { 0.0 };
    // Each segment's tangent, once.
    let tangents: Vec<f64> = line
        .segments
        .iter()
        .map(|seg| seg.dir[1].atan2(seg.dir[0]) + flip)
        .collect();
    for ((progress, phase), sample) in along.iter().zip(phases).zip(plant) {
        if phase.carrot != CarrotPhase::Translate {
            continue;
        }
        let seg = line.segments[progress.segment];
        all.push(progress.deviation);
        if seg.lane {
            lanes.push(progress.deviation);
        } else {
            transits.push(progress.deviation);
        }
        let tangent = tangents[progress.segment];
        heading.add(normalize_angle(sample.world_from_robot.yaw - tangent).abs());
    }
    let length = line.length();
    PathMetrics {
        all: Spread::of(all),
        lanes: Spread::of(lanes),
        transits: Spread::of(transits),
        heading_rms: heading.rms(),
        heading_max: heading.max,
        progress_pct: match along.last() {
            Some(p) if length > 0.0 => 100.0 * p.s / length,
            _ => 0.0,
        },
    }
}

/// Whether the progress at a sample lies on a lane (false without a path).
pub fn on_lane(line: &PathLine, progress: Option<&Progress>) -> bool {
    progress.is_some_and(|p| line.segments[p.segment].lane)
}
