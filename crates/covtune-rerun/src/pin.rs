//! Pinned runs: an earlier run drawn beside the live one.

use covtune_core::trace::{PlantSample, TickRecord};
use rerun::{Color, LineStrips2D, Scalars, SeriesLines, TimeColumn};

use crate::{RecordError, Recorder, TIMELINE, TRAIL_MIN_STEP_M, xy};

/// A pinned run's series: entity path (`#` stands for the pin's number), quantity, value.
pub(crate) type PinnedColumn = (&'static str, &'static str, fn(&TickRecord) -> f64);

pub(crate) const PINNED: &[PinnedColumn] = &[
    ("plots/linear_velocity/pin#", "v [m/s]", |t| t.v),
    ("plots/angular_velocity/pin#", "w [rad/s]", |t| t.w),
    ("plots/errors/pin#_long", "e_long [m]", |t| t.e_long),
    ("plots/errors/pin#_lat", "e_lat [m]", |t| t.e_lat),
    ("plots/errors/pin#_ang", "e_ang [rad]", |t| t.e_ang),
];

/// What a pinned run keeps of its trace for [`Recorder::log_pin`]: the tick times, the series
/// drawn next to the live run, and its driven path (vertices [`TRAIL_MIN_STEP_M`] apart).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PinnedRun {
    t_s: Vec<f64>,
    /// One per entry of `PINNED`.
    series: Vec<Vec<f64>>,
    trail: Vec<[f32; 2]>,
}

impl PinnedRun {
    /// What a run with these ticks and plant samples keeps when pinned.
    pub fn of(ticks: &[TickRecord], plant: &[PlantSample]) -> Self {
        let mut trail: Vec<[f32; 2]> = Vec::new();
        let mut last: Option<[f64; 2]> = None;
        for s in plant {
            let p = s.world_from_robot;
            if last.is_none_or(|[x, y]| (p.x - x).hypot(p.y - y) >= TRAIL_MIN_STEP_M) {
                trail.push(xy(p.x, p.y));
                last = Some([p.x, p.y]);
            }
        }
        Self {
            t_s: ticks.iter().map(|t| t.t_s).collect(),
            series: PINNED
                .iter()
                .map(|&(_, _, value)| ticks.iter().map(value).collect())
                .collect(),
            trail,
        }
    }
}

impl Recorder {
    /// Logs pinned run `number` next to the live series, in `colour` and named `name`: its
    /// measured velocities and errors (`plots/*/pin{number}*`, overlaid on the live plots on
    /// `sim_time`) and its driven path (`world/pins/{number}`, static).
    pub fn log_pin(
        &self,
        number: usize,
        name: &str,
        colour: Color,
        run: &PinnedRun,
    ) -> Result<(), RecordError> {
        for (&(template, quantity, _), values) in PINNED.iter().zip(&run.series) {
            let path = template.replace('#', &number.to_string());
            self.static_(
                &path,
                &SeriesLines::new()
                    .with_names([format!("{name} {quantity}")])
                    .with_colors([colour])
                    .with_widths([1.0]),
            )?;
            if run.t_s.is_empty() {
                continue;
            }
            self.columns(
                &path,
                TimeColumn::new_duration_secs(TIMELINE, run.t_s.iter().copied()),
                Scalars::new(values.iter().copied()).columns_of_unit_batches(),
            )?;
        }
        self.static_(
            &format!("world/pins/{number}"),
            &LineStrips2D::new([run.trail.clone()])
                .with_colors([colour])
                .with_radii([-1.0]),
        )
    }

    /// Hides pinned run `number` (see [`Recorder::log_pin`]): its series are no longer drawn
    /// and its driven path is emptied.
    pub fn hide_pin(&self, number: usize) -> Result<(), RecordError> {
        for &(template, _, _) in PINNED {
            let path = template.replace('#', &number.to_string());
            self.static_(
                &path,
                &SeriesLines::update_fields().with_visible_series([false]),
            )?;
        }
        self.static_(
            &format!("world/pins/{number}"),
            &LineStrips2D::new(Vec::<Vec<[f32; 2]>>::new()),
        )
    }
}
