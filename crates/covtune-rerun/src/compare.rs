//! Several runs in one recording, each under `runs/<name>/` in a colour of its own
//! ([`run_colour`]), with the layout that overlays them ([`compare_blueprint`]):
//! [`write_compare_rrd`].

use std::path::Path;

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintPanel, Grid, Horizontal, SelectionPanel, Spatial2DView, Tabs,
    TextDocumentView, TimePanel, TimeSeriesView,
};
use rerun::{Color, RecordingStreamBuilder, TextDocument};

use covtune_core::metrics::Metrics;
use covtune_core::trace::Trace;

use crate::file::write_atomically;
use crate::style::rgb;
use crate::{APPLICATION_ID, RecordError, Recorder, SceneInfo, TIMELINE};

/// The series [`write_compare_rrd`] overlays across runs: measured velocities and the errors.
pub(crate) fn is_compared(path: &str) -> bool {
    path.ends_with("/measured") || path.starts_with("plots/errors/")
}

/// Colours of compared runs, in order (then again from the first).
const RUN_COLOURS: [Color; 8] = [
    rgb(31, 119, 180),
    rgb(214, 39, 40),
    rgb(44, 160, 44),
    rgb(255, 127, 14),
    rgb(148, 103, 189),
    rgb(23, 190, 207),
    rgb(140, 86, 75),
    rgb(227, 119, 194),
];

/// The colour of the `index`-th compared run.
pub fn run_colour(index: usize) -> Color {
    RUN_COLOURS[index % RUN_COLOURS.len()]
}

/// One run of several in one recording (see [`write_compare_rrd`]).
pub struct ComparedRun<'a> {
    /// Its name in entity paths and legends: letters, digits, `_`, `-`, `.` only (see
    /// [`entity_name`]), unique among the runs.
    pub name: String,
    /// Its scene.
    pub scene: SceneInfo<'a>,
    /// Its trace.
    pub trace: &'a Trace,
    /// Its metrics.
    pub metrics: &'a Metrics,
}

/// `name` made fit for one part of an entity path: every character other than a letter, a
/// digit, `_`, `-` or `.` becomes `_`.
pub fn entity_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The layout of a recording of several runs: their maps, plans and trails in one 2-D view;
/// their measured velocities and their errors overlaid, one plot per quantity (the first run's
/// target velocities with them); the comparison table.
pub fn compare_blueprint(names: &[String]) -> Blueprint {
    let each = |suffix: &str| -> Vec<String> {
        names
            .iter()
            .map(|n| format!("/runs/{n}/{suffix}"))
            .collect()
    };
    let with_target = |quantity: &str| {
        let mut contents = each(&format!("plots/{quantity}/measured"));
        if let Some(first) = names.first() {
            contents.push(format!("/runs/{first}/plots/{quantity}/target"));
        }
        contents
    };
    let plot = |name: &str, contents: Vec<String>| {
        TimeSeriesView::new(name)
            .with_origin("/")
            .with_contents(contents)
            .into()
    };
    let plots = Grid::new([
        plot("Linear velocity [m/s]", with_target("linear_velocity")),
        plot("Angular velocity [rad/s]", with_target("angular_velocity")),
        plot("Along-track error e_long [m]", each("plots/errors/long")),
        plot("Cross-track error e_lat [m]", each("plots/errors/lat")),
        plot("Heading error e_ang [rad]", each("plots/errors/ang")),
    ])
    .with_grid_columns(2)
    .with_name("Runs");
    let table = TextDocumentView::new("Comparison")
        .with_origin("compare/table")
        .into();
    Blueprint::new(
        Horizontal::new([
            Spatial2DView::new("Map")
                .with_origin("/")
                .with_contents(each("world/**"))
                .into(),
            Tabs::new([plots.into(), table]).into(),
        ])
        .with_column_shares([0.55, 0.45]),
    )
    .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
    .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
    .with_time_panel(TimePanel::new().with_timeline(TIMELINE))
}

/// Writes several runs into one `.rrd` file at `path`: each run's scene, ticks, sections and
/// metrics under `runs/<name>/` (its trail and compared series in [`run_colour`] of its
/// index), `table` (markdown: the comparison) at `compare/table`, and [`compare_blueprint`].
/// Written and committed as [`write_rrd`] does: `path` never holds a half-written recording.
///
/// [`write_rrd`]: crate::write_rrd
pub fn write_compare_rrd(
    path: &Path,
    runs: &[ComparedRun],
    table: &str,
) -> Result<(), RecordError> {
    let names: Vec<String> = runs.iter().map(|r| r.name.clone()).collect();
    let builder =
        RecordingStreamBuilder::new(APPLICATION_ID).with_blueprint(compare_blueprint(&names));
    write_atomically(path, builder, |stream| {
        Recorder::new(stream.clone()).static_(
            "compare/table",
            &TextDocument::from_markdown(table.to_owned()),
        )?;
        for (index, run) in runs.iter().enumerate() {
            let recorder = Recorder::for_run(stream.clone(), &run.name, run_colour(index));
            recorder.log_scene(&run.scene)?;
            recorder.log_ticks(&run.trace.ticks, &run.trace.plant)?;
            recorder.log_mppi(&run.trace.mppi)?;
            recorder.log_sections(&run.trace.sections)?;
            recorder.log_metrics(run.metrics, run.trace.end_s)?;
        }
        Ok(())
    })
}
