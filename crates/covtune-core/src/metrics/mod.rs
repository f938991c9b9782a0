//! Observer of the pipeline: the numbers that say whether a tuning change helped.
//!
//! [`METRICS`] is the one table of the metrics: key, unit, group, definition, which direction
//! is better, and how to read the value from [`Metrics`]. The JSON, the printed table, the Rerun
//! recording and the app all read it. To add a metric: add its line to the `metrics!` list
//! below (doc comment = definition, key, type, unit, group, direction), compute it in
//! [`compute`], and give it a unit test on an input whose answer is derived by hand.
//!
//! The parts: [`path`] (the robot's progress along the planned path, deviation, heading),
//! [`motion`] (tracking, speed, reversing, smoothness, limits), [`turns`] (in-place turns),
//! [`coverage`] (of the floor and of the plan).

pub mod coverage;
pub mod motion;
pub mod path;
pub mod turns;

use crate::geom::Pose2;
use crate::map::OccupancyGrid;
use crate::plan::TileGrid;
use crate::trace::Trace;

pub use turns::TurnReport;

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

impl Better {
    /// Whether a change of `delta` (new less old, in the metric's unit) is an improvement:
    /// `None` for no change (below 1e-9) or a metric without a direction.
    pub fn verdict(self, delta: f64) -> Option<bool> {
        match self {
            _ if delta.abs() < 1e-9 => None,
            Better::Lower => Some(delta < 0.0),
            Better::Higher => Some(delta > 0.0),
            Better::Neither => None,
        }
    }
}

/// The groups the metrics are shown in, in display order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MetricGroup {
    /// The robot against the planned path.
    Path,
    /// The steered point against the target.
    Tracking,
    /// In-place turns.
    Turns,
    /// Speed against the target's and the set speed.
    Speed,
    /// Driving backwards.
    Reversing,
    /// Jerk and limits.
    Smoothness,
    /// Coverage of the floor and of the plan.
    Coverage,
    /// The run as a whole.
    Run,
}

impl MetricGroup {
    /// Every group, in display order.
    pub const ALL: [MetricGroup; 8] = [
        MetricGroup::Path,
        MetricGroup::Tracking,
        MetricGroup::Turns,
        MetricGroup::Speed,
        MetricGroup::Reversing,
        MetricGroup::Smoothness,
        MetricGroup::Coverage,
        MetricGroup::Run,
    ];

    /// The group's title.
    pub const fn title(self) -> &'static str {
        match self {
            MetricGroup::Path => "Path",
            MetricGroup::Tracking => "Tracking",
            MetricGroup::Turns => "Turns",
            MetricGroup::Speed => "Speed",
            MetricGroup::Reversing => "Reversing",
            MetricGroup::Smoothness => "Smoothness and limits",
            MetricGroup::Coverage => "Coverage",
            MetricGroup::Run => "Run",
        }
    }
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
    /// No value: the metric does not apply to the run (plan coverage of a path file whose
    /// start the planner cannot plan from). Shown as `n/a`, null in the JSON, an empty cell
    /// in a CSV.
    NotApplicable,
}

impl MetricValue {
    /// The value as a number (a flag as 0 or 1; NaN where it does not apply), for plots and
    /// differences.
    pub fn as_f64(self) -> f64 {
        match self {
            MetricValue::Real(v) => v,
            MetricValue::Count(n) => n as f64,
            MetricValue::Flag(b) => f64::from(u8::from(b)),
            MetricValue::NotApplicable => f64::NAN,
        }
    }

    /// The value as the table prints it: quantities to 4 decimals, counts and flags as they are.
    pub fn text(self) -> String {
        match self {
            MetricValue::Real(v) => format!("{v:.4}"),
            MetricValue::Count(n) => n.to_string(),
            MetricValue::Flag(b) => b.to_string(),
            MetricValue::NotApplicable => "n/a".to_owned(),
        }
    }
}

impl From<f64> for MetricValue {
    fn from(v: f64) -> Self {
        MetricValue::Real(v)
    }
}

impl From<Option<f64>> for MetricValue {
    fn from(v: Option<f64>) -> Self {
        v.map_or(MetricValue::NotApplicable, MetricValue::Real)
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
/// group, definition and direction.
#[derive(Clone, Copy, Debug)]
pub struct MetricInfo {
    /// The metric as a type, for code that names it.
    pub id: MetricKey,
    /// Key, with the unit in its suffix where it has one.
    pub key: &'static str,
    /// Unit, for tables ("" for counts and flags).
    pub unit: &'static str,
    /// Where it is shown.
    pub group: MetricGroup,
    /// Which way it improves.
    pub better: Better,
    /// The definition: the field's doc comment, its lines joined.
    doc: &'static str,
    value: fn(&Metrics) -> MetricValue,
    set: fn(&mut Metrics, MetricValue) -> Result<(), ()>,
}

impl MetricInfo {
    /// This metric's value in `metrics` ([`MetricValue::NotApplicable`] where the run could
    /// not give it: see [`Metrics::not_applicable`]).
    pub fn of(&self, metrics: &Metrics) -> MetricValue {
        if metrics.not_applicable.contains(&self.id) {
            MetricValue::NotApplicable
        } else {
            (self.value)(metrics)
        }
    }

    /// The definition: what is measured, against what, when.
    pub fn definition(&self) -> &'static str {
        self.doc.trim_start()
    }

    /// Whether the metric is a yes/no outcome.
    pub fn is_flag(&self) -> bool {
        matches!(self.of(&Metrics::default()), MetricValue::Flag(_))
    }
}

/// Declares [`Metrics`] (one field per metric, documented by its definition, then the
/// non-numeric fields) and [`METRICS`] (one entry per metric, in the same order) from one list.
macro_rules! metrics {
    (
        $( $(#[doc = $doc:literal])+ $key:ident: $ty:ty, $unit:literal, $group:ident, $better:ident; )+
        @extra $( $(#[doc = $xdoc:literal])+ $xkey:ident: $xty:ty; )+
    ) => {
        /// Per-run metrics. Serialised as a JSON object of [`METRICS`]' keys in table order,
        /// then `diverged_reason`, `turn_list`, `preset` and `version`.
        #[derive(Clone, Debug, Default, PartialEq)]
        pub struct Metrics {
            $( $(#[doc = $doc])+ pub $key: $ty, )+
            $( $(#[doc = $xdoc])+ pub $xkey: $xty, )+
        }

        /// Every metric, named in code: a variant per metric, in table order, so that a
        /// metric renamed or removed is a compile error wherever code names it (`tune`'s default
        /// cost, `compare`'s table, the study, the tests). Text names it with
        /// [`MetricKey::from_str`](std::str::FromStr), which lists the valid keys when the name
        /// is not one.
        #[allow(non_camel_case_types, missing_docs)]
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum MetricKey {
            $( $key, )+
        }

        /// Every metric, in table and JSON order (the order of [`MetricKey`]).
        pub static METRICS: &[MetricInfo] = &[
            $( MetricInfo {
                id: MetricKey::$key,
                key: stringify!($key),
                unit: $unit,
                group: MetricGroup::$group,
                better: Better::$better,
                doc: concat!($($doc),+),
                value: |m| MetricValue::from(m.$key),
                set: |m, v| {
                    m.$key = FromMetricValue::from_metric_value(v)?;
                    Ok(())
                },
            }, )+
        ];
    };
}

metrics! {
    /// RMS of the signed distance from base_link to the planned path at the robot's progress,
    /// at every plant sample (100 Hz) while the target is on a translating section. (The tool is
    /// centred on base_link, so this is the tool centre's deviation too.)
    path_deviation_rms_m: f64, "m", Path, Lower;
    /// 95th percentile (nearest rank) of the absolute path deviation (see `path_deviation_rms_m`).
    path_deviation_p95_m: f64, "m", Path, Lower;
    /// Largest absolute path deviation (see `path_deviation_rms_m`).
    path_deviation_max_m: f64, "m", Path, Lower;
    /// RMS path deviation where the robot's progress is on a lane: a translating section at
    /// least two tool diameters long.
    lane_deviation_rms_m: f64, "m", Path, Lower;
    /// 95th percentile of the absolute path deviation on lanes.
    lane_deviation_p95_m: f64, "m", Path, Lower;
    /// Largest absolute path deviation on lanes.
    lane_deviation_max_m: f64, "m", Path, Lower;
    /// RMS path deviation where the robot's progress is on a transit: a translating section
    /// shorter than two tool diameters (lane changes, hops, escapes).
    transit_deviation_rms_m: f64, "m", Path, Lower;
    /// 95th percentile of the absolute path deviation on transits.
    transit_deviation_p95_m: f64, "m", Path, Lower;
    /// Largest absolute path deviation on transits.
    transit_deviation_max_m: f64, "m", Path, Lower;
    /// RMS of the absolute wrapped difference between the robot's true yaw and the path's
    /// tangent at its progress (turned by pi when tracking backwards, l < 0), on the samples of
    /// `path_deviation_rms_m`.
    path_heading_rms_rad: f64, "rad", Path, Lower;
    /// Largest heading error against the path tangent (see `path_heading_rms_rad`).
    path_heading_max_rad: f64, "rad", Path, Lower;
    /// The robot's final progress along the planned path, in percent of the path's length.
    path_progress_pct: f64, "%", Path, Higher;
    /// Mean, over the controller ticks, of the signed along-track distance from the steered
    /// point (the control point in carrot mode, base_link with `track_base_link` and for a path
    /// tracker; true pose) to the target (for a path tracker its look-ahead point or motion
    /// target), along the target's heading: positive when the point lags behind.
    tracking_lag_mean_m: f64, "m", Tracking, Lower;
    /// 95th percentile of the absolute along-track error (see `tracking_lag_mean_m`).
    tracking_lag_p95_m: f64, "m", Tracking, Lower;
    /// Largest absolute along-track error (see `tracking_lag_mean_m`).
    tracking_lag_max_m: f64, "m", Tracking, Lower;
    /// Mean, over the controller ticks, of the absolute cross-track distance from the steered
    /// point to the target, across the target's heading.
    tracking_cross_mean_m: f64, "m", Tracking, Lower;
    /// 95th percentile of the absolute cross-track error (see `tracking_cross_mean_m`).
    tracking_cross_p95_m: f64, "m", Tracking, Lower;
    /// Largest absolute cross-track error (see `tracking_cross_mean_m`).
    tracking_cross_max_m: f64, "m", Tracking, Lower;
    /// Share of controller ticks on which a used effort hit the controller's +-10 clamp.
    controller_saturation_pct: f64, "%", Tracking, Lower;
    /// In-place turns: rotation-only sections of the path.
    turns: u64, "", Turns, Neither;
    /// Largest heading overshoot past a turn's final yaw, in the turning direction, within the
    /// turn and the second after it.
    turn_overshoot_max_rad: f64, "rad", Turns, Lower;
    /// Mean heading overshoot of the turns (see `turn_overshoot_max_rad`).
    turn_overshoot_mean_rad: f64, "rad", Turns, Lower;
    /// Largest settle time minus planned duration, over the settled turns: a turn settles when
    /// the yaw stays within 0.05 rad of the final yaw from then until the next turn starts (or
    /// the run ends).
    turn_settle_excess_max_s: f64, "s", Turns, Lower;
    /// Mean settle time minus planned duration over the settled turns.
    turn_settle_excess_mean_s: f64, "s", Turns, Lower;
    /// Turns whose yaw was not within 0.05 rad of their final yaw when the next turn started
    /// (or the run ended).
    turns_unsettled: u64, "", Turns, Lower;
    /// Most sign reversals of the true yaw rate (samples above 0.01 rad/s) within one turn's
    /// window.
    turn_rate_reversals_max: u64, "", Turns, Lower;
    /// Mean yaw-rate sign reversals per turn window.
    turn_rate_reversals_mean: f64, "", Turns, Lower;
    /// Largest distance of base_link from a turn's corner during its window.
    turn_drift_max_m: f64, "m", Turns, Lower;
    /// Mean of the turns' largest drift from their corners.
    turn_drift_mean_m: f64, "m", Turns, Lower;
    /// The target's largest speed along its section (interpolator ticks).
    target_speed_max_mps: f64, "m/s", Speed, Neither;
    /// The plant's largest forward speed (true state every 10 ms).
    speed_max_mps: f64, "m/s", Speed, Neither;
    /// Largest `v - v_target` from the first setpoint on: the plant's forward speed against the
    /// speed of the target published last at that instant (0 after the path ended).
    speed_over_target_max_mps: f64, "m/s", Speed, Lower;
    /// 99th percentile (nearest rank) of `v - v_target` (see `speed_over_target_max_mps`).
    speed_over_target_p99_mps: f64, "m/s", Speed, Lower;
    /// Time the plant spent above the target's speed by more than 2 % (and 1 mm/s).
    speed_above_target_s: f64, "s", Speed, Lower;
    /// Largest `v - v_set` over the set speed in force at the time (`target_x_vel`, live
    /// changes included).
    speed_over_set_max_mps: f64, "m/s", Speed, Lower;
    /// Largest overshoot over the set speed in force, `max(0, v - v_set) / v_set`, in percent.
    speed_over_set_pct: f64, "%", Speed, Lower;
    /// Largest `v - v_target` while the robot's progress is on a lane.
    lane_speed_over_target_max_mps: f64, "m/s", Speed, Lower;
    /// Largest overshoot over the set speed while the robot's progress is on a lane, in percent.
    lane_speed_over_set_pct: f64, "%", Speed, Lower;
    /// Reversing events: runs of backward motion (plant samples below -0.001 m/s) in which the
    /// speed is below -0.01 m/s for at least 0.1 s in all. One backward manoeuvre counts once
    /// however its speed wobbles; dithering around zero never counts.
    reversing_events: u64, "", Reversing, Lower;
    /// Total duration of the reversing events (their whole runs below -0.001 m/s).
    reversing_time_s: f64, "s", Reversing, Lower;
    /// Distance driven backwards in the reversing events.
    reversing_distance_m: f64, "m", Reversing, Lower;
    /// Reversing events that start within a turn or the second after it.
    reversing_in_turns: u64, "", Reversing, Lower;
    /// Reversing events that start elsewhere with the robot's progress on a lane.
    reversing_on_lanes: u64, "", Reversing, Lower;
    /// Reversing events that start elsewhere with the robot's progress on a transit.
    reversing_in_transits: u64, "", Reversing, Lower;
    /// RMS linear jerk: the second difference of the plant's true forward speed at its 100 Hz
    /// samples, low-passed by a centred 0.21 s moving average (21 samples), over 0.01 s squared.
    /// The same meaning on every plant and loop rate.
    jerk_rms_mps3: f64, "m/s^3", Smoothness, Lower;
    /// Largest absolute linear jerk (see `jerk_rms_mps3`).
    jerk_max_mps3: f64, "m/s^3", Smoothness, Lower;
    /// RMS angular jerk, from the true yaw rate as `jerk_rms_mps3` from the speed.
    angular_jerk_rms_radps3: f64, "rad/s^3", Smoothness, Lower;
    /// Largest absolute angular jerk (see `angular_jerk_rms_radps3`).
    angular_jerk_max_radps3: f64, "rad/s^3", Smoothness, Lower;
    /// Share of plant samples at one of the plant's own limits (speed or acceleration; the
    /// realistic plant only).
    plant_limit_pct: f64, "%", Smoothness, Lower;
    /// Share of the floor the tool can reach that it passed over: free map cells within the tool
    /// radius of a base_link position reachable from the start with the robot radius clear of
    /// obstacles (free space eroded by the robot radius, flood-filled from the start, grown
    /// again by the tool radius), independent of the planner's tiles. A cell is passed over
    /// when its centre is within the tool radius (to 1 nm) of base_link's track: the straight
    /// pieces between its positions at the first sample, every 5 cm of travel and the last
    /// sample, so that where along a lane those positions fall does not matter.
    floor_coverage_pct: f64, "%", Coverage, Higher;
    /// Share of the reachable floor (see `floor_coverage_pct`) passed over more than once: the
    /// tool came back to the cell after at least 1 s away.
    floor_overlap_pct: f64, "%", Coverage, Lower;
    /// Share of the plan's area passed over: free cells whose centres lie in a planner tile that
    /// is not blocked and is 4-connected to the start tile (how well the plan was followed, not
    /// how much floor was cleaned). Not applicable to a path file whose start the planner
    /// cannot plan from.
    plan_coverage_pct: Option<f64>, "%", Coverage, Higher;
    /// Length of the planned path (sum of its segments).
    path_length_m: f64, "m", Run, Neither;
    /// Length of the true driven path (sum of the distances between plant samples).
    driven_length_m: f64, "m", Run, Neither;
    /// Simulated time at which the run stopped.
    completion_time_s: f64, "s", Run, Lower;
    /// Sections the interpolator started.
    sections: u64, "", Run, Neither;
    /// Sections with neither translation nor rotation (duplicate poses; upstream's
    /// "instantaneous completion of 0-length section").
    zero_length_sections: u64, "", Run, Neither;
    /// The path was finished and the robot settled before `sim.max_time`.
    completed: bool, "", Run, Higher;
    /// The run was stopped because it diverged: a non-finite state, the robot off the map, or
    /// farther than 5 m from its path (`diverged_reason` says which).
    diverged: bool, "", Run, Lower;
    /// Simulated time of the divergence stop (0 when the run did not diverge).
    diverged_at_s: f64, "s", Run, Neither;
    @extra
    /// Why the run diverged, in words (empty when it did not).
    diverged_reason: String;
    /// Every in-place turn, in order.
    turn_list: Vec<TurnReport>;
    /// Name of the preset file the run came from.
    preset: String;
    /// covtune version that produced the numbers.
    version: String;
    /// The metrics the run could not give (a robot's log without a target has no tracking
    /// error; no log has the controller's clamp or the plant's limits): shown as `n/a`, null
    /// in the JSON. Their fields hold NaN (0 for a count, false for a flag).
    not_applicable: Vec<MetricKey>;
}

/// A metric's field from its [`MetricValue`] (`Err` for a value of another kind).
trait FromMetricValue: Sized {
    fn from_metric_value(v: MetricValue) -> Result<Self, ()>;
}

impl FromMetricValue for f64 {
    fn from_metric_value(v: MetricValue) -> Result<Self, ()> {
        match v {
            MetricValue::Real(x) => Ok(x),
            MetricValue::Count(n) => Ok(n as f64),
            MetricValue::NotApplicable => Ok(f64::NAN),
            MetricValue::Flag(_) => Err(()),
        }
    }
}

impl FromMetricValue for Option<f64> {
    fn from_metric_value(v: MetricValue) -> Result<Self, ()> {
        match v {
            MetricValue::NotApplicable => Ok(None),
            other => f64::from_metric_value(other).map(Some),
        }
    }
}

impl FromMetricValue for u64 {
    fn from_metric_value(v: MetricValue) -> Result<Self, ()> {
        match v {
            MetricValue::Count(n) => Ok(n),
            MetricValue::Real(x) if x >= 0.0 && x.fract() == 0.0 && x < 2f64.powi(53) => {
                Ok(x as u64)
            }
            MetricValue::NotApplicable => Ok(0),
            _ => Err(()),
        }
    }
}

impl FromMetricValue for bool {
    fn from_metric_value(v: MetricValue) -> Result<Self, ()> {
        match v {
            MetricValue::Flag(b) => Ok(b),
            MetricValue::NotApplicable => Ok(false),
            _ => Err(()),
        }
    }
}

impl MetricInfo {
    /// Sets this metric in `metrics` to `value` (as read back from a metrics JSON): a
    /// [`MetricValue::NotApplicable`] of a metric that always has a value is listed in
    /// [`Metrics::not_applicable`]. `Err` names what was expected when `value` is of the
    /// wrong kind.
    pub fn set(&self, metrics: &mut Metrics, value: MetricValue) -> Result<(), String> {
        let kind = (self.value)(&Metrics::default());
        metrics.not_applicable.retain(|k| *k != self.id);
        if value == MetricValue::NotApplicable && kind != MetricValue::NotApplicable {
            metrics.not_applicable.push(self.id);
        }
        (self.set)(metrics, value).map_err(|()| {
            format!(
                "{}: expected {}, found {}",
                self.key,
                match kind {
                    MetricValue::Real(_) | MetricValue::NotApplicable => "a number or null",
                    MetricValue::Count(_) => "a whole number or null",
                    MetricValue::Flag(_) => "true, false or null",
                },
                value.text()
            )
        })
    }
}

impl MetricKey {
    /// The metric's entry in [`METRICS`].
    pub fn info(self) -> &'static MetricInfo {
        &METRICS[self as usize]
    }

    /// The key, as the JSON, the tables and the files write it.
    pub fn name(self) -> &'static str {
        self.info().key
    }
}

impl std::fmt::Display for MetricKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not a metric's key.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{name:?} is not a metric (the metrics: {})", METRICS.iter().map(|m| m.key).collect::<Vec<_>>().join(", "))]
pub struct UnknownMetric {
    /// The name as given.
    pub name: String,
}

impl std::str::FromStr for MetricKey {
    type Err = UnknownMetric;

    fn from_str(name: &str) -> Result<Self, UnknownMetric> {
        METRICS
            .iter()
            .find(|m| m.key == name)
            .map(|m| m.id)
            .ok_or_else(|| UnknownMetric {
                name: name.to_owned(),
            })
    }
}

impl serde::Serialize for Metrics {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap as _;
        let mut map = serializer.serialize_map(Some(METRICS.len() + 4))?;
        for info in METRICS {
            match info.of(self) {
                MetricValue::Real(v) => map.serialize_entry(info.key, &v)?,
                MetricValue::Count(n) => map.serialize_entry(info.key, &n)?,
                MetricValue::Flag(b) => map.serialize_entry(info.key, &b)?,
                MetricValue::NotApplicable => map.serialize_entry(info.key, &None::<f64>)?,
            }
        }
        map.serialize_entry("diverged_reason", &self.diverged_reason)?;
        map.serialize_entry("turn_list", &self.turn_list)?;
        map.serialize_entry("preset", &self.preset)?;
        map.serialize_entry("version", &self.version)?;
        map.end()
    }
}

/// A metric's value as a JSON (or other serde format) holds it.
#[derive(serde::Deserialize)]
#[serde(untagged)]
enum RawValue {
    Flag(bool),
    Count(u64),
    Real(f64),
    Null(()),
}

impl<'de> serde::Deserialize<'de> for Metrics {
    /// Reads back what [`Metrics`]' `Serialize` wrote (the metrics JSON of `run` or `score`):
    /// every metric's key must be there; a null is a metric that did not apply.
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = Metrics;

            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a covtune metrics object")
            }

            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<Metrics, A::Error> {
                use serde::de::Error as _;
                let mut m = Metrics::default();
                let mut seen = vec![false; METRICS.len()];
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "diverged_reason" => m.diverged_reason = map.next_value()?,
                        "turn_list" => m.turn_list = map.next_value()?,
                        "preset" => m.preset = map.next_value()?,
                        "version" => m.version = map.next_value()?,
                        name => {
                            let Ok(id) = name.parse::<MetricKey>() else {
                                return Err(A::Error::custom(format!(
                                    "{name:?} is not a metric of this covtune version"
                                )));
                            };
                            let value = match map.next_value::<RawValue>()? {
                                RawValue::Flag(b) => MetricValue::Flag(b),
                                RawValue::Count(n) => MetricValue::Count(n),
                                RawValue::Real(x) => MetricValue::Real(x),
                                RawValue::Null(()) => MetricValue::NotApplicable,
                            };
                            id.info().set(&mut m, value).map_err(A::Error::custom)?;
                            seen[id as usize] = true;
                        }
                    }
                }
                if let Some(missing) = METRICS.iter().find(|i| !seen[i.id as usize]) {
                    return Err(A::Error::custom(format!(
                        "no {:?}: the metrics of every run have all {} keys",
                        missing.key,
                        METRICS.len()
                    )));
                }
                Ok(m)
            }
        }
        deserializer.deserialize_map(Visitor)
    }
}

impl Metrics {
    /// A plain-text table: metric, value, unit.
    pub fn table(&self) -> String {
        let mut out = format!("{:<31} {:>14}  unit\n", "metric", "value");
        for info in METRICS {
            let value = info.of(self).text();
            out.push_str(&format!("{:<31} {value:>14}  {}\n", info.key, info.unit));
        }
        out
    }
}

/// What the metrics are computed from.
pub struct MetricsInput<'a> {
    /// The run (finished or not).
    pub trace: &'a Trace,
    /// The path that was run, map frame \[m, m, rad\].
    pub path: &'a [Pose2],
    /// The map, for floor coverage; `None` skips coverage (0 %).
    pub map: Option<&'a OccupancyGrid>,
    /// The planner's tile grid, for plan coverage; `None`: plan coverage does not apply.
    pub grid: Option<&'a TileGrid>,
    /// Robot radius: the clearance the robot's centre keeps from obstacles \[m\].
    pub robot_radius: f64,
    /// Tool radius: the coverage footprint \[m\].
    pub tool_radius: f64,
    /// Whether unknown map cells count as free.
    pub unknown_is_free: bool,
    /// Distance of the control point ahead of base_link \[m\]; negative tracks backwards. For
    /// a path tracker (which steers base_link, `track_base_link` true) its look-ahead
    /// ([`crate::track::TrackerConfig::lookahead_m`]), which widens the path-matching window.
    pub l: f64,
    /// Whether the controller steers base_link (true) or the control point (false) to the target.
    pub track_base_link: bool,
    /// Preset name for the report.
    pub preset: String,
}

/// Root-mean-square of `values` (0 for none).
pub(crate) fn rms(values: impl IntoIterator<Item = f64>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in values {
        sum += v * v;
        n += 1;
    }
    if n == 0 { 0.0 } else { (sum / n as f64).sqrt() }
}

/// Mean of `values` (0 for none).
pub(crate) fn mean(values: impl IntoIterator<Item = f64>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in values {
        sum += v;
        n += 1;
    }
    if n == 0 { 0.0 } else { sum / n as f64 }
}

/// The larger of two values; NaN if either is, so a bad number is never hidden.
pub(crate) fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// Largest of `values` (0 for none, and never below 0); NaN if any is NaN.
pub(crate) fn max_of(values: impl IntoIterator<Item = f64>) -> f64 {
    values.into_iter().fold(0.0, nan_max)
}

/// Largest of `values`, which may all be negative (0 for none); NaN if any is NaN.
pub(crate) fn signed_max(values: impl IntoIterator<Item = f64>) -> f64 {
    let mut iter = values.into_iter();
    iter.next().map_or(0.0, |first| iter.fold(first, nan_max))
}

/// Nearest-rank percentile `pct` of unsorted values (0 for none), in [`f64::total_cmp`]'s
/// order.
///
/// The values' order as unsigned integers (`total_cmp`'s key), and a radix selection: a count
/// of the keys by their top 16 bits finds the bucket holding the rank, and only the keys in
/// it are selected among (a run's hundreds of thousands of samples: a tenth of the time of a
/// selection among all of them).
pub(crate) fn percentile(values: Vec<f64>, pct: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let rank = ((pct / 100.0) * values.len() as f64).ceil() as usize;
    let k = rank.clamp(1, values.len()) - 1;
    let keys: Vec<u64> = values.into_iter().map(order_key).collect();
    const SHIFT: u32 = 48;
    let mut counts = vec![0u32; 1 << (64 - SHIFT)];
    for &key in &keys {
        counts[(key >> SHIFT) as usize] += 1;
    }
    // The bucket of the k-th key, and how many keys lie in the buckets below it.
    let (mut bucket, mut below) = (0usize, 0usize);
    for (b, &count) in counts.iter().enumerate() {
        if below + count as usize > k {
            bucket = b;
            break;
        }
        below += count as usize;
    }
    let mut inside: Vec<u64> = keys
        .into_iter()
        .filter(|&key| (key >> SHIFT) as usize == bucket)
        .collect();
    let (_, key, _) = inside.select_nth_unstable(k - below);
    from_order_key(*key)
}

/// `v`'s place in [`f64::total_cmp`]'s order as an unsigned integer: the bits of a negative
/// value but its sign flipped, those of a positive one with the sign bit set.
fn order_key(v: f64) -> u64 {
    let bits = v.to_bits();
    if bits >> 63 == 1 {
        !bits
    } else {
        bits | 1 << 63
    }
}

/// The value of an [`order_key`].
fn from_order_key(key: u64) -> f64 {
    f64::from_bits(if key >> 63 == 1 {
        key & !(1 << 63)
    } else {
        !key
    })
}

/// `100 * n / of` (0 when `of` is 0).
pub(crate) fn pct(n: usize, of: usize) -> f64 {
    if of == 0 {
        0.0
    } else {
        100.0 * n as f64 / of as f64
    }
}

/// What the metrics of runs on one map, plan and path share, worked out once: the coverage's
/// areas (the reachable floor, with the free space eroded by the robot radius it is grown
/// from, and the plan's area) and the path's segments. A sweep builds it once for all its
/// points ([`crate::setup::Setup::shared_metrics`]). [`compute_shared`] uses each part only
/// for a run it is the part of (the same map, tiles, radii, path and start) and works it out
/// for the run otherwise, so the metrics are [`compute`]'s either way.
#[derive(Clone, Debug)]
pub struct Shared {
    /// The coverage's areas for runs starting on the path's first pose (`None` without a map
    /// or a path).
    areas: Option<coverage::Areas>,
    /// The path, the shortest lane \[m\] and the path's segments.
    path: Vec<Pose2>,
    lane_min: f64,
    line: path::PathLine,
}

impl Shared {
    /// What runs of `input`'s map, plan, path and settings share, for runs that start on the
    /// path's first pose (as every run of a [`crate::sim::Sim`] does). `input.trace` is not
    /// read.
    pub fn new(input: &MetricsInput) -> Self {
        let lane_min = lane_min(input.tool_radius);
        let areas = match (input.map, input.path.first()) {
            (Some(map), Some(start)) => Some(coverage::Areas::new(
                &coverage_input(input, map),
                (start.x, start.y),
            )),
            _ => None,
        };
        Self {
            areas,
            path: input.path.to_vec(),
            lane_min,
            line: path::PathLine::new(input.path, lane_min),
        }
    }

    /// Whether every part of this is the run's own, so that [`compute_shared`] works out
    /// none of them again for it.
    pub fn covers(&self, input: &MetricsInput) -> bool {
        let areas = match (&self.areas, input.map, input.trace.plant.first()) {
            (Some(areas), Some(map), Some(first)) => areas.fit(
                &coverage_input(input, map),
                (first.world_from_robot.x, first.world_from_robot.y),
            ),
            _ => false,
        };
        areas && matches!(self.line(input), std::borrow::Cow::Borrowed(_))
    }

    /// The path's segments for `input`: the shared ones if they are its own.
    fn line(&self, input: &MetricsInput) -> std::borrow::Cow<'_, path::PathLine> {
        let lane_min = lane_min(input.tool_radius);
        if lane_min.to_bits() == self.lane_min.to_bits() && self.path == input.path {
            std::borrow::Cow::Borrowed(&self.line)
        } else {
            std::borrow::Cow::Owned(path::PathLine::new(input.path, lane_min))
        }
    }
}

/// The shortest translating segment that counts as a lane, for a tool of radius `tool_radius`
/// \[m\]: four tool radii.
fn lane_min(tool_radius: f64) -> f64 {
    4.0 * tool_radius
}

/// What coverage is computed from, for a run with a map.
fn coverage_input<'a>(
    input: &MetricsInput<'a>,
    map: &'a OccupancyGrid,
) -> coverage::CoverageInput<'a> {
    coverage::CoverageInput {
        map,
        grid: input.grid,
        plant: &input.trace.plant,
        robot_radius: input.robot_radius,
        tool_radius: input.tool_radius,
        unknown_is_free: input.unknown_is_free,
    }
}

/// Computes every metric of a run.
pub fn compute(input: &MetricsInput) -> Metrics {
    compute_with(input, None)
}

/// Computes every metric of a run with what it shares with other runs (a sweep's): the same
/// metrics as [`compute`], without working out again what `shared` holds for the run.
pub fn compute_shared(input: &MetricsInput, shared: &Shared) -> Metrics {
    compute_with(input, Some(shared))
}

fn compute_with(input: &MetricsInput, shared: Option<&Shared>) -> Metrics {
    let trace = input.trace;
    // Coverage works on the map, the rest on the trace: on two threads when there are two.
    let coverage = || match input.map {
        Some(map) => coverage::coverage_with(
            &coverage_input(input, map),
            shared.and_then(|s| s.areas.as_ref()),
        ),
        None => coverage::Coverage::default(),
    };
    let along_the_path = || {
        let line = match shared {
            Some(shared) => shared.line(input),
            None => std::borrow::Cow::Owned(path::PathLine::new(
                input.path,
                lane_min(input.tool_radius),
            )),
        };
        let line = &*line;
        let along = path::follow(line, &trace.plant, path::look_ahead(input.l));
        let phases = path::phases(trace);
        let p = path::path_metrics(line, &along, &phases, &trace.plant, input.l);
        let speed = motion::speed(trace, line, &along, &phases);
        let reversing = motion::reversing(&trace.plant, line, &along, &phases);
        (line.length(), p, speed, reversing)
    };
    let of_the_motion = || {
        let tracking = motion::tracking(&trace.ticks, input.l, input.track_base_link);
        let jerk = motion::jerk(&trace.plant);
        let turn_list = turns::turns(trace);
        // The top speed and the samples at a limit, in one pass (`max_of`'s fold).
        let (speed_max, at_limit) = trace.plant.iter().fold((0.0, 0usize), |(max, n), s| {
            (nan_max(max, s.v), n + usize::from(s.at_limit))
        });
        (tracking, jerk, turn_list, speed_max, at_limit)
    };
    let (
        cov,
        ((path_length, p, speed, reversing), (tracking, jerk, turn_list, speed_max, at_limit)),
    ) = rayon::join(coverage, || rayon::join(along_the_path, of_the_motion));
    let t = turns::summary(&turn_list);
    let plant = &trace.plant;
    // Coverage finds the track's length on its way along the track.
    let driven = match input.map {
        Some(_) => cov.driven_m,
        None => coverage::driven_length(plant),
    };
    let (diverged_at_s, diverged_reason) = trace
        .diverged
        .as_ref()
        .map_or((0.0, String::new()), |d| (d.t_s, d.reason.clone()));
    let mut metrics = Metrics {
        path_deviation_rms_m: p.all.rms,
        path_deviation_p95_m: p.all.p95,
        path_deviation_max_m: p.all.max,
        lane_deviation_rms_m: p.lanes.rms,
        lane_deviation_p95_m: p.lanes.p95,
        lane_deviation_max_m: p.lanes.max,
        transit_deviation_rms_m: p.transits.rms,
        transit_deviation_p95_m: p.transits.p95,
        transit_deviation_max_m: p.transits.max,
        path_heading_rms_rad: p.heading_rms,
        path_heading_max_rad: p.heading_max,
        path_progress_pct: p.progress_pct,
        tracking_lag_mean_m: tracking.lag_mean,
        tracking_lag_p95_m: tracking.lag_p95,
        tracking_lag_max_m: tracking.lag_max,
        tracking_cross_mean_m: tracking.cross_mean,
        tracking_cross_p95_m: tracking.cross_p95,
        tracking_cross_max_m: tracking.cross_max,
        controller_saturation_pct: tracking.saturation_pct,
        turns: turn_list.len() as u64,
        turn_overshoot_max_rad: t.overshoot_max,
        turn_overshoot_mean_rad: t.overshoot_mean,
        turn_settle_excess_max_s: t.settle_excess_max,
        turn_settle_excess_mean_s: t.settle_excess_mean,
        turns_unsettled: t.unsettled,
        turn_rate_reversals_max: t.reversals_max,
        turn_rate_reversals_mean: t.reversals_mean,
        turn_drift_max_m: t.drift_max,
        turn_drift_mean_m: t.drift_mean,
        target_speed_max_mps: max_of(trace.carrot.iter().map(|c| c.v)),
        speed_max_mps: speed_max,
        speed_over_target_max_mps: speed.over_target_max,
        speed_over_target_p99_mps: speed.over_target_p99,
        speed_above_target_s: speed.above_target_s,
        speed_over_set_max_mps: speed.over_set_max,
        speed_over_set_pct: speed.over_set_pct,
        lane_speed_over_target_max_mps: speed.lane_over_target_max,
        lane_speed_over_set_pct: speed.lane_over_set_pct,
        reversing_events: reversing.events,
        reversing_time_s: reversing.time_s,
        reversing_distance_m: reversing.distance_m,
        reversing_in_turns: reversing.in_turns,
        reversing_on_lanes: reversing.on_lanes,
        reversing_in_transits: reversing.in_transits,
        jerk_rms_mps3: jerk.linear_rms,
        jerk_max_mps3: jerk.linear_max,
        angular_jerk_rms_radps3: jerk.angular_rms,
        angular_jerk_max_radps3: jerk.angular_max,
        plant_limit_pct: pct(at_limit, plant.len()),
        floor_coverage_pct: cov.floor_pct,
        floor_overlap_pct: cov.floor_overlap_pct,
        plan_coverage_pct: cov.plan_pct,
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
        diverged: trace.diverged.is_some(),
        diverged_at_s,
        diverged_reason,
        turn_list,
        preset: input.preset.clone(),
        version: env!("CARGO_PKG_VERSION").to_owned(),
        not_applicable: Vec::new(),
    };
    for key in not_observed(trace.origin) {
        key.info()
            .set(&mut metrics, MetricValue::NotApplicable)
            .ok();
    }
    metrics
}

/// The metrics a trace of this origin cannot give: none for a simulated run; for a robot's
/// log, what needs the controller's clamp, the plant's limits or covtune's divergence stop,
/// and, without the target, what needs the target.
pub fn not_observed(origin: crate::trace::Origin) -> Vec<MetricKey> {
    use MetricKey as K;
    match origin {
        crate::trace::Origin::Simulated => Vec::new(),
        crate::trace::Origin::Logged { target } => {
            let mut keys = vec![
                K::controller_saturation_pct,
                K::plant_limit_pct,
                K::diverged,
                K::diverged_at_s,
            ];
            if !target {
                keys.extend([
                    K::tracking_lag_mean_m,
                    K::tracking_lag_p95_m,
                    K::tracking_lag_max_m,
                    K::tracking_cross_mean_m,
                    K::tracking_cross_p95_m,
                    K::tracking_cross_max_m,
                    K::target_speed_max_mps,
                    K::speed_over_target_max_mps,
                    K::speed_over_target_p99_mps,
                    K::speed_above_target_s,
                    K::lane_speed_over_target_max_mps,
                ]);
            }
            keys
        }
    }
}

#[cfg(test)]
pub(crate) mod tests;
