//! The recording of a plant fit (`covtune fit-plant --rrd`): the logged commands, the logged
//! speeds and the fitted plant's open-loop replay on one timeline, the fit's and the
//! held-out parts marked, the report, and the fitted settings as the recording's preset (so
//! `covtune view` opens it, and "tune from" starts the app on the fitted base).
//!
//! Entities (time on [`TIMELINE`], seconds from the log's first grid point):
//!
//! | entity path | what |
//! |---|---|
//! | `plots/linear_velocity/{commanded,measured,predicted}` | v_cmd held, v measured, the replay's v [m/s] |
//! | `plots/angular_velocity/{commanded,measured,predicted}` | the same for the yaw rate [rad/s] |
//! | `plots/part` | 0 on the fit's part, 1 on the held-out part (steps at the split) |
//! | `plots/compared` | 1 where a point is compared, 0 where it is not (rest, gaps, outliers) |
//! | `log/fit` | a line where each part starts |
//! | `metrics/table` | the fit report (Markdown) |
//! | `settings/preset`, `settings/version` | the fitted preset, covtune's version |

use std::path::Path;

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintPanel, Grid, Horizontal, SelectionPanel, Tabs, TextDocumentView,
    TextLogView, TimePanel, TimeSeriesView,
};
use rerun::{
    Color, RecordingStreamBuilder, Scalars, SeriesLines, TextDocument, TextLog, TimeColumn,
};

use covtune_core::fit::validate::Fitted;

use crate::file::write_atomically;
use crate::style::rgb;
use crate::{APPLICATION_ID, RecordError, Recorder, TIMELINE};

/// What a fit recording holds besides the fit.
pub struct FitRecording<'a> {
    /// The fit.
    pub fitted: &'a Fitted,
    /// The preset with the fitted `[robot]` section, as TOML.
    pub preset_toml: &'a str,
    /// The fit's report (Markdown), shown beside the plots.
    pub report: &'a str,
}

const COMMANDED: Color = rgb(150, 150, 150);
const MEASURED: Color = rgb(31, 119, 180);
const PREDICTED: Color = rgb(255, 127, 14);

/// The layout: the two velocity plots and the parts, the report and the part log in tabs.
fn fit_blueprint() -> Blueprint {
    let plot = |name: &str, origin: &str| TimeSeriesView::new(name).with_origin(origin).into();
    let plots = Grid::new([
        plot("Linear velocity [m/s]", "plots/linear_velocity"),
        plot("Angular velocity [rad/s]", "plots/angular_velocity"),
        TimeSeriesView::new("Part (0 fit, 1 held out) and compared points")
            .with_origin("plots")
            .with_contents(["/plots/part", "/plots/compared"])
            .into(),
    ])
    .with_grid_columns(1)
    .with_name("Replay");
    Blueprint::new(
        Horizontal::new([
            plots.into(),
            Tabs::new([
                TextDocumentView::new("Fit")
                    .with_origin("metrics/table")
                    .into(),
                TextLogView::new("Parts").with_origin("log").into(),
            ])
            .into(),
        ])
        .with_column_shares([0.65, 0.35]),
    )
    .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
    .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
    .with_time_panel(TimePanel::new().with_timeline(TIMELINE))
}

/// Writes the recording of a fit to `path`, whole or not at all (as [`crate::write_rrd`]).
pub fn write_fit_rrd(path: &Path, rec: &FitRecording) -> Result<(), RecordError> {
    let builder = RecordingStreamBuilder::new(APPLICATION_ID).with_blueprint(fit_blueprint());
    write_atomically(path, builder, |stream| {
        let r = Recorder::new(stream.clone());
        r.log_settings(rec.preset_toml)?;
        let f = rec.fitted;
        let g = &f.grid;
        let t0 = g.t.first().copied().unwrap_or(0.0);
        let times: Vec<f64> = g.t.iter().map(|t| t - t0).collect();
        let time = || TimeColumn::new_duration_secs(TIMELINE, times.iter().copied());
        let v = &f.validation;
        for (quantity, series) in [
            (
                "linear_velocity",
                [
                    (&g.v_cmd, "commanded"),
                    (&g.v, "measured"),
                    (&v.predicted_v, "predicted"),
                ],
            ),
            (
                "angular_velocity",
                [
                    (&g.w_cmd, "commanded"),
                    (&g.w, "measured"),
                    (&v.predicted_w, "predicted"),
                ],
            ),
        ] {
            for (values, name) in series {
                let path = format!("plots/{quantity}/{name}");
                let colour = match name {
                    "commanded" => COMMANDED,
                    "measured" => MEASURED,
                    _ => PREDICTED,
                };
                r.static_(
                    &path,
                    &SeriesLines::new()
                        .with_names([name])
                        .with_colors([colour])
                        .with_widths([1.5]),
                )?;
                r.columns(
                    &path,
                    time(),
                    Scalars::new(values.iter().copied()).columns_of_unit_batches(),
                )?;
            }
        }
        let part: Vec<f64> = (0..g.len())
            .map(|k| if k >= v.split { 1.0 } else { 0.0 })
            .collect();
        let compared: Vec<f64> = g.usable.iter().map(|u| f64::from(u8::from(*u))).collect();
        for (path, values, name, colour) in [
            ("plots/part", &part, "part", PREDICTED),
            ("plots/compared", &compared, "compared", MEASURED),
        ] {
            r.static_(
                path,
                &SeriesLines::new()
                    .with_names([name])
                    .with_colors([colour])
                    .with_widths([1.0]),
            )?;
            r.columns(
                path,
                time(),
                Scalars::new(values.iter().copied()).columns_of_unit_batches(),
            )?;
        }
        let split_s = times.get(v.split).copied().unwrap_or(f64::NAN);
        let mut lines = vec![(
            0.0,
            format!(
                "fit part: the first {:.0} % of the usable steps (log time {t0:.3} s)",
                100.0 * (1.0 - v.holdout)
            ),
        )];
        if split_s.is_finite() {
            lines.push((
                split_s,
                format!(
                    "held-out part from here: the last {:.0} % (log time {:.3} s)",
                    100.0 * v.holdout,
                    v.split_t
                ),
            ));
        }
        r.columns(
            "log/fit",
            TimeColumn::new_duration_secs(TIMELINE, lines.iter().map(|l| l.0)),
            TextLog::update_fields()
                .with_many_text(lines.iter().map(|l| l.1.clone()))
                .columns_of_unit_batches(),
        )?;
        r.static_(
            crate::settings::METRICS_TABLE,
            &TextDocument::from_markdown(rec.report.to_owned()),
        )
    })
}
