//! The layout a run's recording opens with, written into the recording's blueprint by hand.
//!
//! rerun 0.36's `Blueprint` builder cannot set a property on a 2-D or a time-series view (its
//! `View::add_property` is crate-private; only `GraphView` gets visual bounds), and those
//! properties are what make the views useful: the 2-D view's `VisualBounds2D` frames the map,
//! a time series' `TimeAxis` puts the time cursor at the right edge of a window of recent
//! history, its `ScalarAxis` gives the y axis a span fixed from the plotted quantity, so that a
//! flat signal is drawn flat rather than auto-ranged into its rounding noise. [`Layout`] logs
//! the same archetypes the builder logs (containers, views, their contents, the panels, the
//! viewport), plus these properties, into a blueprint store of its own and sends it with the
//! recording ([`Layout::send`]).
//!
//! The viewer keeps what the user does on top of it: a zoom or pan is written into the active
//! blueprint and stays until the next run's layout arrives.

use std::fmt;
use std::str::FromStr;

use rerun::blueprint::components::{
    ColumnShare, ContainerKind, GridColumns, IncludedContent, LinkAxis, LoopMode, PanelState,
    PlayState, QueryExpression, RootContainer, TimelineName, ViewClass,
};
use rerun::components::{Name, Range1D};
use rerun::datatypes::{Range2D, TimeInt, TimeRange, TimeRangeBoundary};
use rerun::external::re_log_types::{BlueprintActivationCommand, LogMsg};
use rerun::external::re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, PanelBlueprint, ScalarAxis, TimeAxis, TimePanelBlueprint, ViewBlueprint,
    ViewContents, ViewportBlueprint, VisualBounds2D,
};
use rerun::{RecordingStream, RecordingStreamBuilder, RecordingStreamError};

use covtune_core::map::OccupancyGrid;
use covtune_core::sim::Scenario;
use covtune_core::trace::TickRecord;
use covtune_core::track::ControllerKind;

use crate::ticks::SERIES;
use crate::{APPLICATION_ID, TIMELINE};

/// Margin around the map in the framed 2-D view, as a fraction of the map's larger side.
pub const MAP_MARGIN: f64 = 0.05;

/// Margin above and below a plot's y range, as a fraction of its span (what the viewer adds to
/// an automatic range).
pub const PLOT_MARGIN: f64 = 0.05;

/// Factor on the run's set speeds that gives the velocity plots' span: room for a 25 %
/// overshoot, and as much below zero for reversing.
pub const SPEED_HEADROOM: f64 = 1.25;

/// Half span of the errors plot \[m, m, rad\]: a few centimetres, a few degrees.
pub const ERROR_HALF_SPAN: f64 = 0.1;

/// Top of MPPI's critic costs plot \[cost units\]: the path critics' share of a trajectory a
/// few centimetres off the path (a file's plot widens to hold the run's values).
pub const CRITIC_COSTS_SPAN: f64 = 10.0;

/// How much history the time-series plots show, the time cursor at their right edge.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PlotWindow {
    /// The last 30 s of simulated time.
    Last30s,
    /// The last 2 min of simulated time.
    #[default]
    Last2min,
    /// Everything from the start of the run to the cursor.
    WholeRun,
}

impl PlotWindow {
    /// Every window, in the order the app offers them.
    pub const ALL: [Self; 3] = [Self::Last30s, Self::Last2min, Self::WholeRun];

    /// The window's length \[s\]; `None`: from the start of the run.
    pub fn seconds(self) -> Option<f64> {
        match self {
            Self::Last30s => Some(30.0),
            Self::Last2min => Some(120.0),
            Self::WholeRun => None,
        }
    }

    /// The name on the command line and in the app (`30s`, `2min`, `run`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Last30s => "30s",
            Self::Last2min => "2min",
            Self::WholeRun => "run",
        }
    }

    /// The time axis of a plot: from `seconds()` before the cursor (or the start) to the cursor.
    fn time_range(self) -> TimeRange {
        let start = match self.seconds() {
            Some(s) => TimeRangeBoundary::CursorRelative(TimeInt((-s * 1e9).round() as i64)),
            None => TimeRangeBoundary::Infinite,
        };
        TimeRange {
            start,
            end: TimeRangeBoundary::AT_CURSOR,
        }
    }
}

impl fmt::Display for PlotWindow {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PlotWindow {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|w| w.name() == s)
            .ok_or_else(|| format!("unknown plot window `{s}`: expected 30s, 2min or run"))
    }
}

/// The scales a run's plots are drawn at, from its settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlotScales {
    /// The fastest the run is set to drive \[m/s\].
    pub linear_mps: f64,
    /// The fastest the run is set to turn \[rad/s\].
    pub angular_radps: f64,
    /// The sharpest curvature a path tracker steers along \[1/m\]: two over its look-ahead (a
    /// pure-pursuit arc to a carrot 90 degrees off), or over the robot's radius.
    pub curvature_per_m: f64,
    /// Whether tracking_pid's lateral loop reaches the command (`holonomic_robot`); on a
    /// differential drive its plot is labelled as not in the command.
    pub lateral_in_command: bool,
}

impl PlotScales {
    /// The scales of a run of `scenario` by a robot of `robot_radius` \[m\]: the set speeds of
    /// its controller (tracking_pid: the interpolator's target_x_vel and target_yaw_vel; RPP:
    /// desired_linear_vel and rotate_to_heading_angular_vel; pure pursuit: linear_vel and
    /// goal_rotation_vel; Graceful: v_linear_max and v_angular_max; MPPI: vx_max and wz_max).
    pub fn of(scenario: &Scenario, robot_radius: f64) -> Self {
        let t = &scenario.run.trackers;
        let (linear_mps, angular_radps) = match scenario.run.controller.kind {
            ControllerKind::TrackingPid => (
                scenario.run.interp.target_x_vel,
                scenario.run.interp.target_yaw_vel,
            ),
            ControllerKind::RegulatedPurePursuit => (
                t.rpp.desired_linear_vel,
                t.rpp.rotate_to_heading_angular_vel,
            ),
            ControllerKind::PurePursuit => {
                let p = &t.pure_pursuit;
                // Following an arc of curvature 2/L at linear_vel turns at 2 v / L.
                let arc = 2.0 * p.linear_vel / p.lookahead_dist.max(1e-3);
                (p.linear_vel, p.goal_rotation_vel.max(arc))
            }
            ControllerKind::Graceful => (t.graceful.v_linear_max, t.graceful.v_angular_max),
            ControllerKind::Mppi => (t.mppi.vx_max.max(-t.mppi.vx_min), t.mppi.wz_max),
        };
        let lookahead = t.lookahead_m(scenario.run.controller.kind);
        let reach = if lookahead > 0.0 {
            lookahead
        } else {
            robot_radius
        };
        Self {
            linear_mps: linear_mps.abs(),
            angular_radps: angular_radps.abs(),
            curvature_per_m: 2.0 / reach.max(1e-3),
            lateral_in_command: scenario.run.controller.pid.holonomic_robot,
        }
    }
}

impl Default for PlotScales {
    /// The interpolator's default speeds (0.5 m/s, 0.5 rad/s), curvature 2/(0.3 m).
    fn default() -> Self {
        Self {
            linear_mps: 0.5,
            angular_radps: 0.5,
            curvature_per_m: 2.0 / 0.3,
            lateral_in_command: false,
        }
    }
}

/// A closed interval of a plot's y axis, in the plot's unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Span {
    /// Lower end.
    pub min: f64,
    /// Upper end.
    pub max: f64,
}

impl Span {
    /// `-half ..= half`.
    pub fn symmetric(half: f64) -> Self {
        Self {
            min: -half,
            max: half,
        }
    }

    /// The smallest span holding this one and every finite value of `values`.
    pub fn covering(self, values: impl IntoIterator<Item = f64>) -> Self {
        values
            .into_iter()
            .filter(|v| v.is_finite())
            .fold(self, |s, v| Self {
                min: s.min.min(v),
                max: s.max.max(v),
            })
    }

    /// The span widened by `fraction` of its width at each end.
    pub fn with_margin(self, fraction: f64) -> Self {
        let m = fraction * (self.max - self.min);
        Self {
            min: self.min - m,
            max: self.max + m,
        }
    }
}

/// One time-series plot: its title, the subtree of `plots/` it shows, the span its y axis
/// opens with.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    /// Title, with the unit.
    pub name: &'static str,
    /// Entity path of the subtree it shows.
    pub origin: &'static str,
    /// The y axis' range, before [`PLOT_MARGIN`].
    pub span: Span,
}

/// The layout of a run's recording: the map framed on the left, the controller's plots on the
/// right, each with a time window and a y span of its own; the metrics and the section log in
/// a second tab.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// The 2-D view's visual bounds, in the view's coordinates (the map frame with y flipped,
    /// see the crate docs) \[m\]; `None`: the viewer's own framing.
    pub map_bounds: Option<[Span; 2]>,
    /// The plots, in the grid's order.
    pub plots: Vec<Plot>,
    /// How much history the plots show.
    pub window: PlotWindow,
    /// Whether the map shows the centreline trail (`world/trail`) over the swath.
    pub trail: bool,
}

impl Layout {
    /// The layout of a run of `controller` on `map`, at `scales`, showing `window`.
    ///
    /// Velocity plots (and the PID outputs, which are velocities) span +-[`SPEED_HEADROOM`]
    /// times the set speed, errors +-[`ERROR_HALF_SPAN`], the coupling scale 0..1, a path
    /// tracker's curvature +-`scales.curvature_per_m`, MPPI's critic costs 0 to
    /// [`CRITIC_COSTS_SPAN`].
    pub fn new(
        controller: ControllerKind,
        map: Option<&OccupancyGrid>,
        scales: PlotScales,
        window: PlotWindow,
    ) -> Self {
        let v = Span::symmetric(SPEED_HEADROOM * scales.linear_mps);
        let w = Span::symmetric(SPEED_HEADROOM * scales.angular_radps);
        let plot = |name, origin, span| Plot { name, origin, span };
        let mut plots = vec![
            plot("Linear velocity [m/s]", "plots/linear_velocity", v),
            plot("Angular velocity [rad/s]", "plots/angular_velocity", w),
        ];
        if controller.is_path_tracker() {
            plots.push(plot(
                "Path tracker: curvature [1/m]",
                "plots/tracker",
                Span::symmetric(scales.curvature_per_m),
            ));
            if controller == ControllerKind::Mppi {
                plots.push(plot(
                    "MPPI: critic costs of the optimal trajectory",
                    "plots/mppi",
                    Span {
                        min: 0.0,
                        max: CRITIC_COSTS_SPAN,
                    },
                ));
            }
        } else {
            plots.extend([
                plot(
                    "Errors [m, m, rad]",
                    "plots/errors",
                    Span::symmetric(ERROR_HALF_SPAN),
                ),
                plot(
                    "Coupling scale",
                    "plots/coupling_scale",
                    Span { min: 0.0, max: 1.0 },
                ),
                plot("Longitudinal PID [m/s]", "plots/pid/long", v),
                plot(
                    if scales.lateral_in_command {
                        "Lateral PID [m/s]"
                    } else {
                        // Upstream computes (and publishes) the lateral loop on a
                        // differential drive too; only a holonomic base is commanded by it.
                        "Lateral PID [m/s] (not in the command: differential drive)"
                    },
                    "plots/pid/lat",
                    v,
                ),
                plot("Angular PID [rad/s]", "plots/pid/ang", w),
            ]);
        }
        Self {
            map_bounds: map.map(framed),
            plots,
            window,
            trail: true,
        }
    }

    /// The layout with the centreline trail shown or hidden (the swath stays).
    pub fn with_trail(self, trail: bool) -> Self {
        Self { trail, ..self }
    }

    /// The layout with each plot's span widened to hold every value `ticks` logged under it:
    /// for a recording written once the run is over, a minimum span rather than a clip.
    pub fn covering(mut self, ticks: &[TickRecord]) -> Self {
        for plot in &mut self.plots {
            let prefix = format!("{}/", plot.origin);
            for (path, _, _, value) in SERIES {
                if *path == plot.origin || path.starts_with(&prefix) {
                    plot.span = plot.span.covering(ticks.iter().map(value));
                }
            }
        }
        self
    }

    /// Sends the layout to `stream` and makes it the active and the default one.
    pub fn send(&self, stream: &RecordingStream) -> Result<(), RecordingStreamError> {
        let msgs = self.messages()?;
        let Some(blueprint_id) = msgs.first().map(|m| m.store_id().clone()) else {
            return Ok(());
        };
        stream.send_blueprint(
            msgs,
            BlueprintActivationCommand {
                blueprint_id,
                make_active: true,
                make_default: true,
            },
        );
        Ok(())
    }

    /// The blueprint store's messages: its store info first, then every entry.
    pub fn messages(&self) -> Result<Vec<LogMsg>, RecordingStreamError> {
        let (bp, storage) = RecordingStreamBuilder::new(APPLICATION_ID)
            .blueprint()
            .memory()?;
        // The viewer reads blueprints on this timeline.
        bp.set_time_sequence("blueprint", 0);
        let mut ids = Ids::default();

        let map_contents: &[&str] = if self.trail {
            &["+ /world/**"]
        } else {
            &["+ /world/**", "- /world/trail/**"]
        };
        let map = log_view(&bp, &mut ids, ("2D", "Map", "/"), map_contents)?;
        if let Some([x, y]) = self.map_bounds {
            bp.log(
                format!("{map}/VisualBounds2D"),
                &VisualBounds2D::new(Range2D {
                    x_range: *range(x),
                    y_range: *range(y),
                }),
            )?;
        }

        let mut plots = Vec::new();
        for plot in &self.plots {
            let id = log_view(
                &bp,
                &mut ids,
                ("TimeSeries", plot.name, plot.origin),
                &["$origin/**"],
            )?;
            bp.log(
                format!("{id}/TimeAxis"),
                &TimeAxis::new()
                    .with_link(LinkAxis::Independent)
                    .with_view_range(self.window.time_range()),
            )?;
            bp.log(
                format!("{id}/ScalarAxis"),
                &ScalarAxis::new().with_range(range(plot.span.with_margin(PLOT_MARGIN))),
            )?;
            plots.push(id);
        }
        let grid = ids.next("container");
        bp.log(
            grid.as_str(),
            &container(ContainerKind::Grid, "Tracking", &plots)
                .with_grid_columns(GridColumns(2.into())),
        )?;

        let metrics = log_view(
            &bp,
            &mut ids,
            ("TextDocument", "Metrics", "metrics/table"),
            &["$origin/**"],
        )?;
        let sections = log_view(
            &bp,
            &mut ids,
            ("TextLog", "Sections", "log"),
            &["$origin/**"],
        )?;
        let report = ids.next("container");
        bp.log(
            report.as_str(),
            &container(
                ContainerKind::Vertical,
                "Metrics",
                &[metrics.clone(), sections.clone()],
            ),
        )?;

        let tabs = ids.next("container");
        bp.log(
            tabs.as_str(),
            &ContainerBlueprint::new(ContainerKind::Tabs)
                .with_contents([content(&grid), content(&report)]),
        )?;
        let (root, root_uuid) = ids.next_with_uuid("container");
        bp.log(
            root.as_str(),
            &ContainerBlueprint::new(ContainerKind::Horizontal)
                .with_contents([content(&map), content(&tabs)])
                .with_col_shares([ColumnShare(0.55.into()), ColumnShare(0.45.into())]),
        )?;
        bp.log(
            "viewport",
            &ViewportBlueprint::new().with_root_container(RootContainer(root_uuid)),
        )?;

        // Room for the views; the timeline follows the newest data of a live run.
        bp.log(
            "blueprint_panel",
            &PanelBlueprint::new().with_state(PanelState::Collapsed),
        )?;
        bp.log(
            "selection_panel",
            &PanelBlueprint::new().with_state(PanelState::Collapsed),
        )?;
        bp.log(
            "time_panel",
            &TimePanelBlueprint::new()
                .with_timeline(TimelineName(TIMELINE.into()))
                .with_play_state(PlayState::Following)
                // Looping would switch following off.
                .with_loop_mode(LoopMode::Off),
        )?;
        // Taking the messages flushes the stream's batcher first.
        Ok(storage.take())
    }
}

/// The map's extent in the 2-D view's coordinates (x, -y), with [`MAP_MARGIN`] around it.
fn framed(map: &OccupancyGrid) -> [Span; 2] {
    let (w, h) = (
        map.width as f64 * map.resolution,
        map.height as f64 * map.resolution,
    );
    let m = MAP_MARGIN * w.max(h);
    [
        Span {
            min: map.origin_x - m,
            max: map.origin_x + w + m,
        },
        Span {
            min: -(map.origin_y + h) - m,
            max: -map.origin_y + m,
        },
    ]
}

fn range(s: Span) -> Range1D {
    Range1D::new(s.min, s.max)
}

/// Logs a view (`class`, display name, space origin) showing `contents` (query expressions,
/// `+`/`-` entity path patterns) into `bp`; its path.
fn log_view(
    bp: &RecordingStream,
    ids: &mut Ids,
    (class, name, origin): (&str, &str, &str),
    contents: &[&str],
) -> Result<String, RecordingStreamError> {
    let id = ids.next("view");
    bp.log(
        format!("{id}/ViewContents"),
        &ViewContents::new(contents.iter().map(|&c| QueryExpression(c.into()))),
    )?;
    bp.log(
        id.as_str(),
        &ViewBlueprint::new(ViewClass(class.into()))
            .with_display_name(Name(name.into()))
            .with_space_origin(origin),
    )?;
    Ok(id)
}

fn container(kind: ContainerKind, name: &str, contents: &[String]) -> ContainerBlueprint {
    ContainerBlueprint::new(kind)
        .with_display_name(Name(name.into()))
        .with_contents(contents.iter().map(|c| content(c)))
}

fn content(path: &str) -> IncludedContent {
    IncludedContent(path.into())
}

/// Ids of the layout's views and containers: UUIDs (the viewer parses them from the entity
/// paths), the same for the same layout, so that the viewer's per-view state (a plot's zoom
/// memory) carries over from one run to the next.
#[derive(Default)]
struct Ids(u64);

impl Ids {
    /// The next entity path under `kind` (`view` or `container`).
    fn next(&mut self, kind: &str) -> String {
        self.next_with_uuid(kind).0
    }

    fn next_with_uuid(&mut self, kind: &str) -> (String, rerun::datatypes::Uuid) {
        self.0 += 1;
        // A version-4, variant-1 UUID with covtune's prefix and the counter in its last bytes.
        let mut bytes = *b"covtune-layout\0\0";
        bytes[14..].copy_from_slice(&(self.0 as u16).to_be_bytes());
        bytes[6] = (bytes[6] & 0x0f) | 0x40;
        bytes[8] = (bytes[8] & 0x3f) | 0x80;
        let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
        let text = format!(
            "{}-{}-{}-{}-{}",
            &hex[..8],
            &hex[8..12],
            &hex[12..16],
            &hex[16..20],
            &hex[20..]
        );
        (format!("{kind}/{text}"), rerun::datatypes::Uuid { bytes })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plot_window_names_round_trip_and_windows_end_at_the_cursor() {
        for w in PlotWindow::ALL {
            assert_eq!(w.name().parse::<PlotWindow>(), Ok(w));
            assert_eq!(w.time_range().end, TimeRangeBoundary::AT_CURSOR);
        }
        assert_eq!(
            PlotWindow::Last30s.time_range().start,
            TimeRangeBoundary::CursorRelative(TimeInt(-30_000_000_000))
        );
        assert_eq!(
            PlotWindow::WholeRun.time_range().start,
            TimeRangeBoundary::Infinite
        );
        assert!(
            "1h".parse::<PlotWindow>()
                .unwrap_err()
                .contains("30s, 2min or run")
        );
    }

    #[test]
    fn map_is_framed_in_flipped_view_coordinates_with_a_margin() {
        // 20 x 10 cells at 0.5 m: 10 m x 5 m from (-2, 1); margin 5 % of 10 m.
        let map = OccupancyGrid {
            width: 20,
            height: 10,
            resolution: 0.5,
            origin_x: -2.0,
            origin_y: 1.0,
            data: vec![0; 200],
        };
        let [x, y] = framed(&map);
        assert_eq!((x.min, x.max), (-2.5, 8.5));
        // y in the map from 1 to 6 m; in the view (y flipped) from -6 to -1, plus 0.5 m.
        assert_eq!((y.min, y.max), (-6.5, -0.5));
    }

    #[test]
    fn spans_cover_the_data_and_keep_their_minimum() {
        let s = Span::symmetric(1.0);
        assert_eq!(s.covering([0.2, -0.5, f64::NAN]), s);
        assert_eq!(
            s.covering([3.0, f64::INFINITY, -1.5]),
            Span {
                min: -1.5,
                max: 3.0
            }
        );
        assert_eq!(
            Span { min: 0.0, max: 1.0 }.with_margin(0.05),
            Span {
                min: -0.05,
                max: 1.05
            }
        );
    }

    #[test]
    fn the_lateral_plot_says_when_its_loop_does_not_reach_the_command() {
        let name = |lateral_in_command| {
            let scales = PlotScales {
                lateral_in_command,
                ..PlotScales::default()
            };
            let layout = Layout::new(
                ControllerKind::TrackingPid,
                None,
                scales,
                PlotWindow::Last2min,
            );
            layout
                .plots
                .iter()
                .find(|p| p.origin == "plots/pid/lat")
                .map(|p| p.name)
        };
        assert_eq!(name(true), Some("Lateral PID [m/s]"));
        assert_eq!(
            name(false),
            Some("Lateral PID [m/s] (not in the command: differential drive)")
        );
    }

    #[test]
    fn plot_spans_follow_the_set_speeds() {
        let scales = PlotScales {
            linear_mps: 0.8,
            angular_radps: 0.4,
            curvature_per_m: 5.0,
            lateral_in_command: false,
        };
        let pid = Layout::new(
            ControllerKind::TrackingPid,
            None,
            scales,
            PlotWindow::Last30s,
        );
        let span = |layout: &Layout, origin: &str| {
            layout
                .plots
                .iter()
                .find(|p| p.origin == origin)
                .map(|p| p.span)
        };
        assert_eq!(
            span(&pid, "plots/linear_velocity"),
            Some(Span::symmetric(1.0))
        );
        assert_eq!(span(&pid, "plots/pid/lat"), Some(Span::symmetric(1.0)));
        assert_eq!(
            span(&pid, "plots/angular_velocity"),
            Some(Span::symmetric(0.5))
        );
        assert_eq!(span(&pid, "plots/pid/ang"), Some(Span::symmetric(0.5)));
        assert_eq!(
            span(&pid, "plots/coupling_scale"),
            Some(Span { min: 0.0, max: 1.0 })
        );
        assert_eq!(span(&pid, "plots/tracker"), None);
        let rpp = Layout::new(
            ControllerKind::RegulatedPurePursuit,
            None,
            scales,
            PlotWindow::Last30s,
        );
        assert_eq!(span(&rpp, "plots/tracker"), Some(Span::symmetric(5.0)));
        assert_eq!(span(&rpp, "plots/errors"), None);
    }

    #[test]
    fn covering_widens_only_the_plots_whose_series_leave_their_span() {
        let ticks = [TickRecord {
            v: 2.0,
            e_lat: -0.3,
            ..TickRecord::default()
        }];
        let layout = Layout::new(
            ControllerKind::TrackingPid,
            None,
            PlotScales::default(),
            PlotWindow::Last30s,
        )
        .covering(&ticks);
        let span = |origin: &str| {
            layout
                .plots
                .iter()
                .find(|p| p.origin == origin)
                .unwrap()
                .span
        };
        assert_eq!(
            span("plots/linear_velocity"),
            Span {
                min: -0.625,
                max: 2.0
            }
        );
        assert_eq!(
            span("plots/errors"),
            Span {
                min: -0.3,
                max: 0.1
            }
        );
        assert_eq!(span("plots/angular_velocity"), Span::symmetric(0.625));
    }

    /// Every query expression of the layout's views, as logged.
    fn queries(layout: &Layout) -> Vec<String> {
        use rerun::log::Chunk;
        let component = ViewContents::descriptor_query().component;
        layout
            .messages()
            .unwrap()
            .into_iter()
            .filter_map(|msg| match msg {
                LogMsg::ArrowMsg(_, arrow) => Some(Chunk::from_arrow_msg(&arrow).unwrap()),
                _ => None,
            })
            .flat_map(|chunk| {
                (0..chunk.num_rows())
                    .filter_map(|row| chunk.component_batch::<QueryExpression>(component, row))
                    .flat_map(|batch| batch.unwrap())
                    .map(|q| q.0.to_string())
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    #[test]
    fn the_trail_can_be_left_out_of_the_map_and_the_swath_stays() {
        let layout = Layout::new(
            ControllerKind::TrackingPid,
            None,
            PlotScales::default(),
            PlotWindow::Last2min,
        );
        let shown = queries(&layout);
        assert!(shown.contains(&"+ /world/**".to_owned()), "{shown:?}");
        assert!(!shown.iter().any(|q| q.contains("trail")), "{shown:?}");
        let hidden = queries(&layout.with_trail(false));
        assert!(hidden.contains(&"+ /world/**".to_owned()));
        assert!(
            hidden.contains(&"- /world/trail/**".to_owned()),
            "{hidden:?}"
        );
        assert!(!hidden.iter().any(|q| q.contains("swath")));
    }

    #[test]
    fn ids_are_distinct_uuids_and_the_same_for_the_same_layout() {
        let mut a = Ids::default();
        let first: Vec<String> = (0..20).map(|_| a.next("view")).collect();
        let mut b = Ids::default();
        let again: Vec<String> = (0..20).map(|_| b.next("view")).collect();
        assert_eq!(first, again);
        let mut sorted = first.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), 20);
        for id in &first {
            let uuid = id.strip_prefix("view/").unwrap();
            let groups: Vec<usize> = uuid.split('-').map(str::len).collect();
            assert_eq!(groups, [8, 4, 4, 4, 12], "{uuid}");
            assert_eq!(&uuid[14..15], "4", "version 4: {uuid}");
        }
    }
}
