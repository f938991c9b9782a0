//! What a run logs as it goes: the per-tick series, the sections and the metrics.

use std::sync::PoisonError;

use covtune_core::geom::quaternion_from_yaw;
use covtune_core::metrics::{METRICS, Metrics};
use covtune_core::trace::{PlantSample, SectionRecord, TickRecord};
use covtune_core::track::mppi::critics::CRITICS;
use rerun::{
    Arrows2D, Color, LineStrips2D, Points2D, Scalars, SeriesPoints, TextDocument, TextLog,
    TimeColumn, Transform3D,
};

use crate::style::{ANG, COMMANDED, LAT, LONG, MEASURED, SECTION, TARGET};
use crate::{RecordError, Recorder, TIMELINE, last_per_bucket, min_max_per_bucket, xy};

/// One scalar series: entity path, legend name, colour, value of a tick.
pub(crate) type Series = (&'static str, &'static str, Color, fn(&TickRecord) -> f64);

/// Every per-tick scalar series. Each plot is one subtree under `plots/`.
pub(crate) const SERIES: &[Series] =
    &crate::mppi::with_critic_series::<{ OWN_SERIES.len() + CRITICS }>(OWN_SERIES);

/// The series of every controller but MPPI's critics ([`crate::mppi::with_critic_series`]).
const OWN_SERIES: &[Series] = &[
    (
        "plots/linear_velocity/target",
        "goal_v [m/s]",
        TARGET,
        |t| t.goal_v,
    ),
    (
        "plots/linear_velocity/commanded",
        "v_cmd [m/s]",
        COMMANDED,
        |t| t.v_cmd,
    ),
    ("plots/linear_velocity/measured", "v [m/s]", MEASURED, |t| {
        t.v
    }),
    (
        "plots/angular_velocity/target",
        "goal_w [rad/s]",
        TARGET,
        |t| t.goal_w,
    ),
    (
        "plots/angular_velocity/commanded",
        "w_cmd [rad/s]",
        COMMANDED,
        |t| t.w_cmd,
    ),
    (
        "plots/angular_velocity/measured",
        "w [rad/s]",
        MEASURED,
        |t| t.w,
    ),
    ("plots/errors/long", "e_long [m]", LONG, |t| t.e_long),
    ("plots/errors/lat", "e_lat [m]", LAT, |t| t.e_lat),
    ("plots/errors/ang", "e_ang [rad]", ANG, |t| t.e_ang),
    ("plots/pid/long/p", "P long [m/s]", LONG, |t| t.p_long),
    ("plots/pid/long/i", "I long [m/s]", LAT, |t| t.i_long),
    ("plots/pid/long/d", "D long [m/s]", ANG, |t| t.d_long),
    ("plots/pid/lat/p", "P lat [m/s]", LONG, |t| t.p_lat),
    ("plots/pid/lat/i", "I lat [m/s]", LAT, |t| t.i_lat),
    ("plots/pid/lat/d", "D lat [m/s]", ANG, |t| t.d_lat),
    ("plots/pid/ang/p", "P ang [rad/s]", LONG, |t| t.p_ang),
    ("plots/pid/ang/i", "I ang [rad/s]", LAT, |t| t.i_ang),
    ("plots/pid/ang/d", "D ang [rad/s]", ANG, |t| t.d_ang),
    (
        "plots/coupling_scale",
        "scale_long [0..1]",
        COMMANDED,
        |t| t.scale_long,
    ),
    // Path trackers only (NaN, so not logged, on a PID run).
    (
        "plots/linear_velocity/regulated",
        "regulated_v [m/s]",
        LAT,
        |t| t.regulated_v,
    ),
    (
        "plots/tracker/curvature",
        "curvature [1/m]",
        COMMANDED,
        |t| t.curvature,
    ),
];

/// Entity paths of the scalar series logged once per controller tick.
pub fn tick_series_paths() -> impl Iterator<Item = &'static str> {
    SERIES.iter().map(|s| s.0)
}

impl Recorder {
    /// Logs one batch of controller ticks and plant samples. Batches must be consecutive and in
    /// time order; the trail continues from the previous batch.
    pub fn log_ticks(
        &self,
        ticks: &[TickRecord],
        plant: &[PlantSample],
    ) -> Result<(), RecordError> {
        self.log_ticks_thinned(ticks, plant, 0.0)
    }

    /// [`Self::log_ticks`] thinned for a viewer to buckets of `bucket_s` of simulated time
    /// \[s\] (0: every tick): each scalar series keeps its smallest and its largest value of
    /// each bucket ([`min_max_per_bucket`], so a peak is never lost), the robot, the target and
    /// the control points their last tick of each bucket ([`last_per_bucket`]). The trail is
    /// not thinned (it is already one vertex per [`TRAIL_MIN_STEP_M`](crate::TRAIL_MIN_STEP_M)).
    pub fn log_ticks_thinned(
        &self,
        ticks: &[TickRecord],
        plant: &[PlantSample],
        bucket_s: f64,
    ) -> Result<(), RecordError> {
        let all = ticks;
        let kept: Vec<TickRecord>;
        let ticks = if bucket_s > 0.0 {
            kept = last_per_bucket(all, bucket_s).map(|i| all[i]).collect();
            &kept
        } else {
            all
        };
        if !ticks.is_empty() {
            let times = || TimeColumn::new_duration_secs(TIMELINE, ticks.iter().map(|t| t.t_s));

            // The robot at its true pose; footprint and heading follow as children.
            let translations: Vec<[f32; 3]> = ticks
                .iter()
                .map(|t| {
                    let p = t.world_from_robot_true;
                    [p.x as f32, p.y as f32, 0.0]
                })
                .collect();
            let rotations: Vec<[f32; 4]> = ticks
                .iter()
                .map(|t| quaternion_from_yaw(t.world_from_robot_true.yaw).map(|c| c as f32))
                .collect();
            self.columns(
                "world/robot",
                times(),
                Transform3D::update_fields()
                    .with_many_translation(translations)
                    .with_many_quaternion(rotations)
                    .columns_of_unit_batches(),
            )?;

            let points = |path: &'static str, f: fn(&TickRecord) -> [f32; 2]| {
                self.columns(
                    path,
                    times(),
                    Points2D::new(ticks.iter().map(f)).columns_of_unit_batches(),
                )
            };
            points("world/carrot", |t| {
                xy(t.world_from_goal.x, t.world_from_goal.y)
            })?;
            points("world/control_point", |t| {
                xy(t.control_point_in_world.x, t.control_point_in_world.y)
            })?;
            points("world/goal_point", |t| {
                xy(t.goal_point_in_world.x, t.goal_point_in_world.y)
            })?;
            points("world/pose_feedback", |t| {
                xy(t.world_from_robot_feedback.x, t.world_from_robot_feedback.y)
            })?;
            self.columns(
                "world/carrot/heading",
                times(),
                Arrows2D::from_vectors(ticks.iter().map(|t| {
                    let yaw = t.world_from_goal.yaw;
                    xy(0.15 * yaw.cos(), 0.15 * yaw.sin())
                }))
                .with_origins(
                    ticks
                        .iter()
                        .map(|t| xy(t.world_from_goal.x, t.world_from_goal.y)),
                )
                .columns_of_unit_batches(),
            )?;

            for &(path, _, _, value) in SERIES {
                // A value that does not apply to the run's controller (NaN) is not logged.
                let (t, v): (Vec<f64>, Vec<f64>) = all
                    .iter()
                    .map(|t| (t.t_s, value(t)))
                    .filter(|(_, v)| !v.is_nan())
                    .unzip();
                // Unthinned (a file, a whole run): no copy of every series.
                let (t, v) = if bucket_s > 0.0 {
                    min_max_per_bucket(&t, &v, bucket_s)
                } else {
                    (t, v)
                };
                if v.is_empty() {
                    continue;
                }
                self.columns(
                    path,
                    TimeColumn::new_duration_secs(TIMELINE, t),
                    Scalars::new(v).columns_of_unit_batches(),
                )?;
            }
        }

        self.log_trail(all, plant)
    }

    /// Logs sections at their start times: a text line under `log/sections`, the section as a
    /// line from start to end under `world/sections/current`, and all start points so far
    /// (static) under `world/sections/starts`.
    pub fn log_sections(&self, sections: &[SectionRecord]) -> Result<(), RecordError> {
        if sections.is_empty() {
            return Ok(());
        }
        let times = || TimeColumn::new_duration_secs(TIMELINE, sections.iter().map(|s| s.start_s));
        let lines: Vec<String> = sections.iter().map(section_text).collect();
        self.columns(
            "log/sections",
            times(),
            TextLog::update_fields()
                .with_many_text(lines)
                .with_many_level(sections.iter().map(|_| rerun::TextLogLevel::INFO))
                .columns_of_unit_batches(),
        )?;
        self.columns(
            "world/sections/current",
            times(),
            LineStrips2D::new(sections.iter().map(|s| {
                let (a, b) = (s.world_from_start, s.world_from_end);
                vec![xy(a.x, a.y), xy(b.x, b.y)]
            }))
            .with_labels(sections.iter().map(|s| format!("s{}", s.index)))
            .columns_of_unit_batches(),
        )?;

        let starts = {
            let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
            state.section_starts.extend(
                sections
                    .iter()
                    .map(|s| xy(s.world_from_start.x, s.world_from_start.y)),
            );
            state.section_starts.clone()
        };
        self.static_(
            "world/sections/starts",
            &Points2D::new(starts)
                .with_colors([SECTION])
                .with_radii([-1.5]),
        )
    }

    /// Logs the metrics at time `t_s` \[s\]: each numeric metric as a scalar under
    /// `metrics/<key>` (booleans as 0/1), and the whole table as markdown at `metrics/table`.
    pub fn log_metrics(&self, metrics: &Metrics, t_s: f64) -> Result<(), RecordError> {
        let time = || TimeColumn::new_duration_secs(TIMELINE, [t_s]);
        for info in METRICS {
            let path = format!("metrics/{}", info.key);
            // One value per run: a line would need two points, a marker shows one.
            self.static_(&path, &SeriesPoints::new().with_names([info.key]))?;
            self.columns(
                &path,
                time(),
                Scalars::single(info.of(metrics).as_f64()).columns_of_unit_batches(),
            )?;
        }
        self.columns(
            "metrics/table",
            time(),
            TextDocument::update_fields()
                .with_many_text([metrics_markdown(metrics)])
                .with_many_media_type([rerun::MediaType::markdown()])
                .columns_of_unit_batches(),
        )
    }
}

/// The text line of a section in `log/sections`.
pub(crate) fn section_text(s: &SectionRecord) -> String {
    format!(
        "section {}: ({:.3}, {:.3}) -> ({:.3}, {:.3}) m, length {:.3} m, turn {:.1} deg, planned {:.3} s",
        s.index,
        s.world_from_start.x,
        s.world_from_start.y,
        s.world_from_end.x,
        s.world_from_end.y,
        s.length_m,
        s.yaw_change_rad.to_degrees(),
        s.duration_s
    )
}

/// The metrics as a two-column markdown table, in [`METRICS`] order, then preset and version.
pub(crate) fn metrics_markdown(metrics: &Metrics) -> String {
    let mut md = String::from("| metric | value |\n|---|---|\n");
    for info in METRICS {
        md.push_str(&format!(
            "| `{}` | {} |\n",
            info.key,
            info.of(metrics).text()
        ));
    }
    md.push_str(&format!("| `preset` | {} |\n", metrics.preset));
    md.push_str(&format!("| `version` | {} |\n", metrics.version));
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_markdown_has_a_row_per_metric_in_table_order() {
        let md = metrics_markdown(&Metrics {
            path_deviation_rms_m: 0.25,
            sections: 12,
            preset: "hall".to_owned(),
            ..Metrics::default()
        });
        let rows: Vec<&str> = md.lines().skip(2).collect();
        assert_eq!(rows.len(), METRICS.len() + 2);
        assert_eq!(rows[0], "| `path_deviation_rms_m` | 0.2500 |");
        assert!(rows.contains(&"| `sections` | 12 |"));
        assert_eq!(rows[rows.len() - 2], "| `preset` | hall |");
    }
}
