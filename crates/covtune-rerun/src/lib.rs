//! covtune's Rerun recording: turns a run's [`Trace`] and [`Metrics`] (from `covtune-core`)
//! into a Rerun recording, with the layout covtune's recordings open with.
//!
//! A [`Recorder`] wraps any [`rerun::RecordingStream`]: a file (see [`write_rrd`]), a viewer
//! spawned or connected over gRPC, or an in-process channel for a live GUI. The scene (map, plan,
//! robot outline, plot styles) is static; everything the run produces is logged on the duration
//! timeline [`TIMELINE`] with `send_columns`, one column per series per batch, so a 30 000-tick
//! run is logged in a handful of calls. [`Recorder::log_ticks`] may be called repeatedly with
//! consecutive batches while a run goes on.
//!
//! # Frames
//! Everything under `world/` is in the map frame, in metres, as the ROS map frame defines it
//! (x right, y up, yaw counter-clockwise). Rerun's 2-D view draws y pointing **down**, so
//! `world` itself carries a static transform with scale (1, -1, 1): a 2-D view rooted at `/`
//! (as in [`Layout`]) shows the map the way its image file looks, north up. A view
//! rooted at `world` (the viewer's own heuristic layout) shows it mirrored top-to-bottom, with
//! map, plan, robot and trail still coinciding. The map image is placed by a static transform on
//! `world/map` (translation = map origin, scale = resolution) and its pixel row `r` is map row
//! `r`, so row 0, the bottom row of the map, lies at the lowest y. Checked by screenshots of the
//! 0.36.3 viewer: an occupied block in the map's top-left corner shows top-left, and a robot at
//! yaw pi/4 points up and to the right.
//!
//! # The trail
//! The driven path is split into pieces of at most [`TRAIL_PIECE_VERTICES`] vertices, each its
//! own entity `world/trail/NNNN`. A piece is re-logged as one growing strip every
//! [`TRAIL_EMIT_EVERY`] new vertices (and at the end of every batch), so scrubbing the timeline
//! back shows the trail as it was then, while the data stays linear in the run length
//! (`n * TRAIL_PIECE_VERTICES / (2 * TRAIL_EMIT_EVERY)` vertices rather than `n^2 / 2`).
//! The same pieces are the swath, `world/swath/NNNN`: strips as wide as the tool (radius =
//! `tool_radius` in metres), translucent, drawn under the plan, the trail and the robot, so
//! overlap shows darker and a missed strip shows the map (a run of its own only).
//!
//! That is the map with its history ([`MapHistory::Kept`], files). A live viewer gets it
//! without ([`MapHistory::Latest`]): the swath as one image ([`SwathRaster`]) and the trail as
//! static groups of simplified pieces ([`simplify`]), so that what the viewer holds and paints
//! does not grow with the run.

#![warn(missing_docs)]

use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintPanel, Grid, Horizontal, SelectionPanel, Spatial2DView, Tabs,
    TextDocumentView, TimePanel, TimeSeriesView,
};
use rerun::{
    Arrows2D, Color, Image, LineStrips2D, Points2D, RecordingStream, RecordingStreamBuilder,
    RecordingStreamError, Scalars, SeriesLines, SeriesPoints, TextDocument, TextLog, TimeColumn,
    Transform3D,
};

mod layout;
pub use layout::{
    CRITIC_COSTS_SPAN, ERROR_HALF_SPAN, Layout, MAP_MARGIN, PLOT_MARGIN, Plot, PlotScales,
    PlotWindow, SPEED_HEADROOM, Span,
};
mod mppi;
pub use mppi::{MPPI_OPTIMAL, MPPI_ROLLOUTS};
mod simplify;
pub use simplify::{TRAIL_TOLERANCE_M, simplify};
mod swath;
pub use swath::{SWATH_CELL_MAX_M, SWATH_CELLS_MAX, SWATH_SAMPLES_PER_SIDE, SwathRaster};
mod settings;
pub use settings::{
    ReadError, RecordedSettings, SETTINGS_CHANGES, SETTINGS_LIVE, SETTINGS_PRESET,
    SETTINGS_VERSION, VERSION, read_settings,
};

use covtune_core::atomic::{AtomicError, AtomicFile};
use covtune_core::geom::{Pose2, quaternion_from_yaw};
use covtune_core::map::OccupancyGrid;
use covtune_core::metrics::{METRICS, Metrics};
use covtune_core::setup::Setup;
use covtune_core::trace::{PlantSample, SectionRecord, TickRecord, Trace};
use covtune_core::track::ControllerKind;
use covtune_core::track::mppi::critics::CRITICS;

/// Name of the duration timeline everything temporal is logged on (simulated time).
pub const TIMELINE: &str = "sim_time";

/// Application id of covtune's recordings (the viewer keys stored layouts by it).
pub const APPLICATION_ID: &str = "covtune";

/// Smallest distance between two trail vertices \[m\]: the plant runs much faster than the robot
/// moves, so closer samples add data without adding detail.
pub const TRAIL_MIN_STEP_M: f64 = 0.02;

/// Number of new vertices after which the current trail piece is logged again.
pub const TRAIL_EMIT_EVERY: usize = 5;

/// Number of vertices of one trail piece (one entity under `world/trail`).
pub const TRAIL_PIECE_VERTICES: usize = 100;

/// Segments of the polygons that draw the footprint and tool circles.
const CIRCLE_SEGMENTS: usize = 48;

/// What the recording needs about the run's setting, beyond the trace.
#[derive(Clone, Debug)]
pub struct SceneInfo<'a> {
    /// The map the run drove on.
    pub map: &'a OccupancyGrid,
    /// The planned coverage path, in the map frame [m, m, rad].
    pub plan: &'a [Pose2],
    /// Radius of the robot's footprint \[m\]. Typical 0.2..0.5.
    pub robot_radius: f64,
    /// Radius of the coverage tool \[m\]. Typical 0.1..0.5.
    pub tool_radius: f64,
    /// Distance of the control point ahead of base_link \[m\]. Typical 0..0.5.
    pub l: f64,
    /// The preset the run starts with, as TOML, for [`SETTINGS_PRESET`]; `None` logs none.
    pub preset_toml: Option<String>,
    /// The run's controller: its plots make the layout ([`Layout`]).
    pub controller: ControllerKind,
    /// The scales of the run's plots, from its set speeds.
    pub scales: PlotScales,
    /// How much history the run's plots show.
    pub window: PlotWindow,
}

impl<'a> SceneInfo<'a> {
    /// The scene of a run set up from a preset.
    pub fn of(setup: &'a Setup) -> Self {
        let planner = &setup.preset.settings.planner;
        Self {
            map: &setup.map,
            plan: &setup.path,
            robot_radius: planner.robot_radius,
            tool_radius: planner.tool_radius,
            l: setup.scenario.run.controller.pid.l,
            preset_toml: Some(setup.preset.to_toml()),
            controller: setup.scenario.run.controller.kind,
            scales: PlotScales::of(&setup.scenario, planner.robot_radius),
            window: PlotWindow::default(),
        }
    }

    /// The scene with its plots showing `window`.
    pub fn with_window(self, window: PlotWindow) -> Self {
        Self { window, ..self }
    }

    /// The layout a recording of this run opens with ([`Layout::new`]).
    pub fn layout(&self) -> Layout {
        Layout::new(self.controller, Some(self.map), self.scales, self.window)
    }
}

/// The builder of every covtune recording stream: covtune's application id and `recording_id`
/// if given (the app gives each run its own). The layout follows with the scene
/// ([`Recorder::log_layout`]).
pub fn stream_builder(recording_id: Option<String>) -> RecordingStreamBuilder {
    let builder = RecordingStreamBuilder::new(APPLICATION_ID);
    match recording_id {
        Some(id) => builder.recording_id(id),
        None => builder,
    }
}

/// Errors from writing a recording. Each names what failed: the file, or the entity path.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The recording could not be opened for writing.
    #[error("{}: cannot create the recording: {source}", path.display())]
    Create {
        /// The file the user asked for.
        path: PathBuf,
        /// What Rerun reported.
        source: RecordingStreamError,
    },
    /// Data could not be flushed to the file.
    #[error("{}: writing the recording failed: {source}", path.display())]
    Flush {
        /// The file the user asked for.
        path: PathBuf,
        /// What Rerun reported.
        source: rerun::sink::SinkFlushError,
    },
    /// The recording could not be put in place (a path that names no file, a failed
    /// rename).
    #[error(transparent)]
    File(#[from] AtomicError),
    /// Logging one entity failed (serialisation or chunk construction).
    #[error("logging {entity}: {source}")]
    Log {
        /// The entity path that was being logged.
        entity: String,
        /// What Rerun reported.
        source: RecordingStreamError,
    },
}

/// Logs a run into a Rerun recording stream. See the module docs for the layout.
pub struct Recorder {
    stream: RecordingStream,
    /// Trail and section state carried from one batch to the next.
    state: Mutex<BatchState>,
    /// Put before every entity path: empty for a run of its own, `runs/<name>/` for one of
    /// several in one recording.
    prefix: String,
    /// The run's name and colour when it is one of several: its trail and its measured and
    /// error series are drawn in that colour and named after it.
    run: Option<(String, Color)>,
    /// Whether the map keeps its history.
    history: MapHistory,
}

/// Whether a recording's map (trail and swath) keeps its history.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MapHistory {
    /// Trail and swath as strips on the timeline (`world/trail/NNNN`, `world/swath/NNNN`, see
    /// the crate docs): scrubbing back shows them as they were then; what a viewer holds and
    /// paints grows with the run (files).
    #[default]
    Kept,
    /// Only the map as it is now, at a cost that does not grow with the run (live viewers):
    /// the swath one image, `world/swath` ([`SwathRaster`]); the trail its pieces in groups of
    /// [`TRAIL_GROUP_PIECES`], `world/trail/NNNN`, each piece simplified to within
    /// [`TRAIL_TOLERANCE_M`] (a straight lane is a few vertices); both static, re-sent once a
    /// batch where they changed, so the viewer holds one copy of each.
    Latest,
}

/// Trail pieces per entity when the map keeps no history ([`MapHistory::Latest`]).
pub const TRAIL_GROUP_PIECES: usize = 20;

/// What consecutive batches share.
#[derive(Debug, Default)]
struct BatchState {
    trail: Trail,
    /// Number of trail pieces whose style has been logged.
    trail_pieces_styled: usize,
    /// The swath strips' half-width, the tool radius of the scene \[m\]; `None` before a
    /// scene and when the swath is a raster.
    swath_radius: Option<f32>,
    /// The swath raster when the map keeps no history ([`MapHistory::Latest`]).
    swath_raster: Option<SwathRaster>,
    /// The strips of the current trail group when the map keeps no history \[m\].
    trail_group: Vec<Vec<[f32; 2]>>,
    /// Index of that group (its entity is `world/trail/{index:04}`).
    trail_group_index: usize,
    /// Start points of every section logged so far \[m\].
    section_starts: Vec<[f32; 2]>,
}

/// The trail piece being built.
#[derive(Debug, Default)]
struct Trail {
    /// Index of the current piece (its entity is `world/trail/{piece:04}`).
    piece: usize,
    /// Vertices of the current piece \[m\].
    vertices: Vec<[f32; 2]>,
    /// Vertices added since the current piece was last logged.
    unsent: usize,
    /// Time of the newest vertex \[s\].
    last_t_s: f64,
    /// The newest vertex, full precision \[m\].
    last: Option<[f64; 2]>,
}

/// One logged state of one trail piece.
struct TrailRow {
    piece: usize,
    t_s: f64,
    strip: Vec<[f32; 2]>,
}

impl Trail {
    /// Adds a true position \[m\] at `t_s` \[s\]; pushes onto `out` the piece states that became due.
    /// Whether the position became a vertex (it is not closer than [`TRAIL_MIN_STEP_M`] to the
    /// last one).
    fn push(&mut self, t_s: f64, x: f64, y: f64, out: &mut Vec<TrailRow>) -> bool {
        if let Some([lx, ly]) = self.last
            && (x - lx).hypot(y - ly) < TRAIL_MIN_STEP_M
        {
            return false;
        }
        self.last = Some([x, y]);
        self.last_t_s = t_s;
        self.vertices.push([x as f32, y as f32]);
        self.unsent += 1;
        if self.vertices.len() >= TRAIL_PIECE_VERTICES {
            self.emit(out);
            // The next piece starts where this one ends, so the trail has no gaps.
            let last = self.vertices[self.vertices.len() - 1];
            self.piece += 1;
            self.vertices = vec![last];
        } else if self.unsent >= TRAIL_EMIT_EVERY {
            self.emit(out);
        }
        true
    }

    /// Logs the current piece if it has vertices not yet logged.
    fn emit(&mut self, out: &mut Vec<TrailRow>) {
        if self.unsent == 0 || self.vertices.len() < 2 {
            return;
        }
        self.unsent = 0;
        out.push(TrailRow {
            piece: self.piece,
            t_s: self.last_t_s,
            strip: self.vertices.clone(),
        });
    }
}

// Colours, so the legend and the 2-D view agree.
const fn rgb(r: u8, g: u8, b: u8) -> Color {
    Color(rerun::Rgba32::from_rgb(r, g, b))
}
const TARGET: Color = rgb(150, 150, 150);
const COMMANDED: Color = rgb(230, 120, 30);
const MEASURED: Color = rgb(40, 110, 220);
const LONG: Color = rgb(220, 60, 60);
const LAT: Color = rgb(50, 160, 60);
const ANG: Color = rgb(60, 90, 220);
const ROBOT: Color = rgb(40, 110, 220);
const TOOL: Color = rgb(120, 200, 255);
const PLAN: Color = rgb(160, 160, 160);
const TRAIL: Color = rgb(20, 60, 160);
/// Width of the centreline trail \[UI points, as a negative radius\]: a thin line over the
/// swath, so that the swath (the floor covered) shows around it; its own entity, so it can be
/// hidden in the viewer.
pub const TRAIL_RADIUS_POINTS: f32 = -0.5;
/// The swath: translucent, so an overlap shows darker and a missed strip shows the map.
const SWATH: Color = Color(rerun::Rgba32::from_unmultiplied_rgba(60, 140, 255, 70));
/// Draw order of the swath: above the map image, below the plan, trail and robot.
const SWATH_DRAW_ORDER: f32 = 5.0;
/// Entity of the swath drawn as one image ([`MapHistory::Latest`]).
pub const SWATH_IMAGE: &str = "world/swath";
const CARROT: Color = rgb(255, 140, 0);
const CONTROL_POINT: Color = rgb(50, 170, 50);
const GOAL_POINT: Color = rgb(220, 40, 40);
const FEEDBACK: Color = rgb(160, 60, 200);
const SECTION: Color = rgb(200, 170, 0);

/// One scalar series: entity path, legend name, colour, value of a tick.
type Series = (&'static str, &'static str, Color, fn(&TickRecord) -> f64);

/// Every per-tick scalar series. Each plot is one subtree under `plots/`.
const SERIES: &[Series] = &mppi::with_critic_series::<{ OWN_SERIES.len() + CRITICS }>(OWN_SERIES);

/// The series of every controller but MPPI's critics ([`mppi::with_critic_series`]).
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

/// A pinned run's series: entity path (`#` stands for the pin's number), quantity, value.
type PinnedColumn = (&'static str, &'static str, fn(&TickRecord) -> f64);
const PINNED: &[PinnedColumn] = &[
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
    /// A recorder logging into `stream`.
    pub fn new(stream: RecordingStream) -> Self {
        Self {
            stream,
            state: Mutex::new(BatchState::default()),
            prefix: String::new(),
            run: None,
            history: MapHistory::default(),
        }
    }

    /// The recorder with the map's `history` kept or not (kept unless told otherwise).
    pub fn with_history(self, history: MapHistory) -> Self {
        Self { history, ..self }
    }

    /// A recorder logging one of several runs into `stream`, everything under
    /// `runs/<name>/`, its trail and its measured velocity and error series in `colour` and
    /// named after it (see [`write_compare_rrd`]).
    pub fn for_run(stream: RecordingStream, name: &str, colour: Color) -> Self {
        Self {
            prefix: format!("runs/{name}/"),
            run: Some((name.to_owned(), colour)),
            ..Self::new(stream)
        }
    }

    /// The stream this recorder logs into.
    pub fn stream(&self) -> &RecordingStream {
        &self.stream
    }

    /// Sends `layout` as the recording's layout, active at once (a second call replaces the
    /// first, and what the user changed in it).
    pub fn log_layout(&self, layout: &Layout) -> Result<(), RecordError> {
        layout
            .send(&self.stream)
            .map_err(|source| log_error("blueprint", source))
    }

    /// Logs what does not change during a run: the y-up flip on `world`, the map, the planned
    /// path, the robot's outline and the styles of every plot.
    pub fn log_scene(&self, scene: &SceneInfo) -> Result<(), RecordError> {
        // Rerun's 2-D view has y down; flip once so the map frame shows y up (module docs).
        self.static_("world", &Transform3D::from_scale([1.0, -1.0, 1.0]))?;
        {
            let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
            // A comparison's runs have their trails in their colours and no swath each.
            let own = self.run.is_none();
            let raster = self.history == MapHistory::Latest;
            state.swath_radius = (own && !raster).then_some(scene.tool_radius as f32);
            state.swath_raster =
                (own && raster).then(|| SwathRaster::new(scene.map, scene.tool_radius));
            if let Some(raster) = &state.swath_raster {
                // Placed like the map: pixel row r is raster row r, from the bottom.
                let [x, y] = raster.origin().map(|v| v as f32);
                let cell = raster.cell_m() as f32;
                self.static_(
                    SWATH_IMAGE,
                    &Transform3D::from_translation_scale([x, y, 0.0], [cell, cell, 1.0]),
                )?;
            }
        }
        if let Some(toml) = &scene.preset_toml {
            self.log_settings(toml)?;
        }
        self.log_map(scene.map)?;

        let plan: Vec<[f32; 2]> = scene.plan.iter().map(|p| xy(p.x, p.y)).collect();
        self.static_(
            "world/plan/path",
            &LineStrips2D::new([plan.clone()])
                .with_colors([PLAN])
                .with_radii([-1.0]),
        )?;
        let headings: Vec<[f32; 2]> = scene
            .plan
            .iter()
            .map(|p| xy(0.1 * p.yaw.cos(), 0.1 * p.yaw.sin()))
            .collect();
        self.static_(
            "world/plan/poses",
            &Points2D::new(plan.clone())
                .with_colors([PLAN])
                .with_radii([-2.0]),
        )?;
        self.static_(
            "world/plan/headings",
            &Arrows2D::from_vectors(headings)
                .with_origins(plan)
                .with_colors([PLAN])
                .with_radii([-0.75]),
        )?;

        // The robot's outline, in the robot frame; `world/robot` carries the pose.
        let r = scene.robot_radius;
        self.static_(
            "world/robot/footprint",
            &LineStrips2D::new([circle(r)])
                .with_colors([ROBOT])
                .with_radii([-1.5]),
        )?;
        self.static_(
            "world/robot/tool",
            &LineStrips2D::new([circle(scene.tool_radius)])
                .with_colors([TOOL])
                .with_radii([-1.0]),
        )?;
        self.static_(
            "world/robot/heading",
            &Arrows2D::from_vectors([xy(r.max(scene.l).max(0.1), 0.0)])
                .with_origins([[0.0, 0.0]])
                .with_colors([ROBOT])
                .with_radii([-1.5]),
        )?;

        // Styles of the per-tick entities; their positions come per tick. Negative radii are
        // in UI points, so lines and markers stay visible at any zoom of any map size.
        let point_style = [
            ("world/carrot", CARROT, -5.0),
            ("world/control_point", CONTROL_POINT, -4.0),
            ("world/goal_point", GOAL_POINT, -4.0),
            ("world/pose_feedback", FEEDBACK, -3.0),
        ];
        for (path, color, radius) in point_style {
            self.static_(
                path,
                &Points2D::update_fields()
                    .with_colors([color])
                    .with_radii([radius]),
            )?;
        }
        self.static_(
            "world/carrot/heading",
            &Arrows2D::update_fields()
                .with_colors([CARROT])
                .with_radii([-1.5]),
        )?;
        self.static_(
            "world/sections/current",
            &LineStrips2D::update_fields()
                .with_colors([SECTION])
                .with_radii([-2.0]),
        )?;
        self.log_mppi_styles()?;

        for &(path, name, color, _) in SERIES {
            // One of several runs: the series compared across runs take the run's colour.
            let (name, color) = match &self.run {
                Some((run, colour)) if is_compared(path) => (format!("{run} {name}"), *colour),
                _ => (name.to_owned(), color),
            };
            self.static_(
                path,
                &SeriesLines::new()
                    .with_names([name])
                    .with_colors([color])
                    .with_widths([1.5]),
            )?;
        }
        Ok(())
    }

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
    /// not thinned (it is already one vertex per [`TRAIL_MIN_STEP_M`]).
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

    /// Extends the trail with the true positions of this batch: the plant samples when there
    /// are any (they are finer), the ticks' true poses otherwise.
    fn log_trail(&self, ticks: &[TickRecord], plant: &[PlantSample]) -> Result<(), RecordError> {
        // Held while logging too, so batches from two threads cannot interleave pieces.
        let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        let mut rows = Vec::new();
        let positions: Box<dyn Iterator<Item = (f64, f64, f64)>> = if plant.is_empty() {
            Box::new(ticks.iter().map(|t| {
                let p = t.world_from_robot_true;
                (t.t_s, p.x, p.y)
            }))
        } else {
            Box::new(plant.iter().map(|s| {
                let p = s.world_from_robot;
                (s.t_s, p.x, p.y)
            }))
        };
        let state = &mut *state;
        for (t_s, x, y) in positions {
            if state.trail.push(t_s, x, y, &mut rows)
                && let Some(raster) = &mut state.swath_raster
            {
                raster.stamp(t_s, x, y);
            }
        }
        // A live view should show the trail up to the end of the batch.
        state.trail.emit(&mut rows);
        if let Some(raster) = &mut state.swath_raster
            && raster.take_changed()
        {
            let [r, g, b, a] = SWATH.0.to_array();
            let [cols, rows] = raster.size().map(|n| n as u32);
            self.static_(
                SWATH_IMAGE,
                &Image::from_rgba32(raster.rgba([r, g, b], a), [cols, rows])
                    .with_draw_order(SWATH_DRAW_ORDER),
            )?;
        }
        if self.history == MapHistory::Latest {
            return self.log_trail_groups(state, rows);
        }

        for piece_rows in rows.chunk_by(|a, b| a.piece == b.piece) {
            let piece = piece_rows[0].piece;
            let path = format!("world/trail/{piece:04}");
            // The swath: the same strips, as wide as the tool, translucent, under the rest.
            let swath = state
                .swath_radius
                .map(|r| (format!("world/swath/{piece:04}"), r));
            if piece >= state.trail_pieces_styled {
                // Sent straight out like the strips below (a static `log` would wait in the
                // stream's batcher, and a long batch's strips would reach a file or a viewer
                // before their styles, drawn in fallback colours until the styles came).
                self.static_columns(
                    &path,
                    LineStrips2D::update_fields()
                        .with_colors([self.run.as_ref().map_or(TRAIL, |r| r.1)])
                        .with_radii([TRAIL_RADIUS_POINTS])
                        .columns_of_unit_batches(),
                )?;
                if let Some((swath_path, radius)) = &swath {
                    self.static_columns(
                        swath_path,
                        LineStrips2D::update_fields()
                            .with_colors([SWATH])
                            .with_radii([*radius])
                            .with_draw_order(SWATH_DRAW_ORDER)
                            .columns_of_unit_batches(),
                    )?;
                }
                state.trail_pieces_styled = piece + 1;
            }
            let times =
                || TimeColumn::new_duration_secs(TIMELINE, piece_rows.iter().map(|r| r.t_s));
            // Serialised once, sent to the swath and the trail.
            let strips: Vec<rerun::SerializedComponentColumn> =
                LineStrips2D::new(piece_rows.iter().map(|r| r.strip.clone()))
                    .columns_of_unit_batches()
                    .map_err(|e| log_error(&path, e.into()))?
                    .collect();
            if let Some((swath_path, _)) = &swath {
                self.columns(swath_path, times(), Ok(strips.clone()))?;
            }
            self.columns(&path, times(), Ok(strips))?;
        }
        Ok(())
    }

    /// The trail without history ([`MapHistory::Latest`]): each group of
    /// [`TRAIL_GROUP_PIECES`] pieces that `rows` touch, as it is after them, static.
    fn log_trail_groups(
        &self,
        state: &mut BatchState,
        rows: Vec<TrailRow>,
    ) -> Result<(), RecordError> {
        let colour = self.run.as_ref().map_or(TRAIL, |r| r.1);
        let mut rows = rows.into_iter().peekable();
        while let Some(row) = rows.next() {
            let group = row.piece / TRAIL_GROUP_PIECES;
            if group != state.trail_group_index {
                // The previous group is complete: it went out as it ended.
                state.trail_group.clear();
                state.trail_group_index = group;
            }
            let k = row.piece % TRAIL_GROUP_PIECES;
            if state.trail_group.len() <= k {
                state.trail_group.resize(k + 1, Vec::new());
            }
            state.trail_group[k] = simplify(&row.strip, TRAIL_TOLERANCE_M);
            // Sent once the group's last row of this batch is in.
            if rows
                .peek()
                .is_none_or(|next| next.piece / TRAIL_GROUP_PIECES != group)
            {
                self.static_(
                    &format!("world/trail/{group:04}"),
                    &LineStrips2D::new(state.trail_group.iter().cloned())
                        .with_colors([colour])
                        .with_radii([TRAIL_RADIUS_POINTS]),
                )?;
            }
        }
        Ok(())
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

    /// Logs the map as a grey image placed on the world by a static transform.
    fn log_map(&self, map: &OccupancyGrid) -> Result<(), RecordError> {
        // Pixel row r of the image is map row r: row 0 (bottom) lands at the lowest y.
        let pixels: Vec<u8> = map.data.iter().map(|&v| grey(v)).collect();
        let res = map.resolution as f32;
        self.static_(
            "world/map",
            &Transform3D::from_translation_scale(
                [map.origin_x as f32, map.origin_y as f32, 0.0],
                [res, res, 1.0],
            ),
        )?;
        self.static_(
            "world/map",
            &Image::from_l8(pixels, [map.width as u32, map.height as u32]).with_draw_order(-10.0),
        )
    }

    /// `log_static`, with the entity named in the error.
    fn static_<AS: ?Sized + rerun::AsComponents>(
        &self,
        path: &str,
        data: &AS,
    ) -> Result<(), RecordError> {
        let path = format!("{}{path}", self.prefix);
        self.stream
            .log_static(path.as_str(), data)
            .map_err(|source| log_error(&path, source))
    }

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

    /// Static data as one row of `columns`, sent at once (not through the batcher).
    fn static_columns<C>(
        &self,
        path: &str,
        columns: rerun::SerializationResult<C>,
    ) -> Result<(), RecordError>
    where
        C: IntoIterator<Item = rerun::SerializedComponentColumn>,
    {
        self.send_columns(path, None, columns)
    }

    /// `send_columns` on one time column, with the entity named in the error.
    fn columns<C>(
        &self,
        path: &str,
        time: TimeColumn,
        columns: rerun::SerializationResult<C>,
    ) -> Result<(), RecordError>
    where
        C: IntoIterator<Item = rerun::SerializedComponentColumn>,
    {
        self.send_columns(path, Some(time), columns)
    }

    /// `send_columns` under the recorder's prefix, on `time` (static without), the entity
    /// named in the error.
    fn send_columns<C>(
        &self,
        path: &str,
        time: Option<TimeColumn>,
        columns: rerun::SerializationResult<C>,
    ) -> Result<(), RecordError>
    where
        C: IntoIterator<Item = rerun::SerializedComponentColumn>,
    {
        let path = format!("{}{path}", self.prefix);
        let columns = columns.map_err(|e| log_error(&path, e.into()))?;
        self.stream
            .send_columns(path.as_str(), time, columns)
            .map_err(|source| log_error(&path, source))
    }
}

/// The bucket of simulated time `t_s` \[s\] falls in, buckets `bucket_s` long from t = 0.
fn bucket_of(t_s: f64, bucket_s: f64) -> i64 {
    (t_s / bucket_s).floor() as i64
}

/// Indices of the last of `ticks` (in time order) in each bucket of `bucket_s` \[s\] of
/// simulated time from t = 0; every index when `bucket_s` is not positive.
pub fn last_per_bucket(ticks: &[TickRecord], bucket_s: f64) -> impl Iterator<Item = usize> + '_ {
    (0..ticks.len()).filter(move |&i| {
        bucket_s.is_nan()
            || bucket_s <= 0.0
            || ticks.get(i + 1).is_none_or(|next| {
                bucket_of(next.t_s, bucket_s) != bucket_of(ticks[i].t_s, bucket_s)
            })
    })
}

/// A series (`t` in time order \[s\], `v`) thinned to buckets of `bucket_s` \[s\] from t = 0:
/// of each bucket, the sample with the smallest value and the one with the largest, in time
/// order (one sample where they are the same; the first of equal values). Unchanged when
/// `bucket_s` is not positive.
pub fn min_max_per_bucket(t: &[f64], v: &[f64], bucket_s: f64) -> (Vec<f64>, Vec<f64>) {
    if bucket_s.is_nan() || bucket_s <= 0.0 {
        return (t.to_vec(), v.to_vec());
    }
    let mut kept = Vec::new();
    let mut start = 0;
    while start < t.len() {
        let bucket = bucket_of(t[start], bucket_s);
        let end = (start..t.len())
            .find(|&i| bucket_of(t[i], bucket_s) != bucket)
            .unwrap_or(t.len());
        let (mut lo, mut hi) = (start, start);
        for i in start..end {
            if v[i] < v[lo] {
                lo = i;
            }
            if v[i] > v[hi] {
                hi = i;
            }
        }
        kept.push(lo.min(hi));
        if lo != hi {
            kept.push(lo.max(hi));
        }
        start = end;
    }
    kept.into_iter().map(|i| (t[i], v[i])).unzip()
}

/// Writes a whole run to an `.rrd` file at `path`, with the scene's [`Layout`], each plot's span
/// widened to hold the run's values ([`Layout::covering`]).
///
/// The recording goes to a temporary file next to `path` that is renamed into place only once
/// everything has been written and flushed, so `path` never holds a half-written recording; on
/// failure the temporary file is removed and the error names `path`.
pub fn write_rrd(
    path: &Path,
    scene: &SceneInfo,
    trace: &Trace,
    metrics: &Metrics,
) -> Result<(), RecordError> {
    write_atomically(path, stream_builder(None), |stream| {
        let recorder = Recorder::new(stream.clone());
        recorder.log_layout(&scene.layout().covering(&trace.ticks))?;
        recorder.log_scene(scene)?;
        recorder.log_ticks(&trace.ticks, &trace.plant)?;
        recorder.log_mppi(&trace.mppi)?;
        recorder.log_sections(&trace.sections)?;
        recorder.log_metrics(metrics, trace.end_s)
    })
}

/// A recording from `builder` written by `log` into a temporary file next to `path`, flushed,
/// closed and renamed into place; on failure the temporary file is removed and the error
/// names `path`.
fn write_atomically(
    path: &Path,
    builder: RecordingStreamBuilder,
    log: impl FnOnce(&RecordingStream) -> Result<(), RecordError>,
) -> Result<(), RecordError> {
    let file = AtomicFile::new(path)?;
    let stream = builder
        // An explicitly requested file is written even when RERUN=off is set.
        .enabled(true)
        .save(file.tmp_path())
        .map_err(|source| RecordError::Create {
            path: path.to_owned(),
            source,
        })?;
    log(&stream)?;
    stream
        .flush_blocking()
        .map_err(|source| RecordError::Flush {
            path: path.to_owned(),
            source,
        })?;
    // Dropping the last handle closes the file sink, which writes the footer.
    drop(stream);
    Ok(file.commit()?)
}

/// The series [`write_compare_rrd`] overlays across runs: measured velocities and the errors.
fn is_compared(path: &str) -> bool {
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

fn log_error(path: &str, source: RecordingStreamError) -> RecordError {
    RecordError::Log {
        entity: path.to_owned(),
        source,
    }
}

/// A point of the map frame as Rerun takes it \[m\].
fn xy(x: f64, y: f64) -> [f32; 2] {
    [x as f32, y as f32]
}

/// A closed polygon approximating a circle of `radius` \[m\] about the origin.
fn circle(radius: f64) -> Vec<[f32; 2]> {
    (0..=CIRCLE_SEGMENTS)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / CIRCLE_SEGMENTS as f64;
            xy(radius * a.cos(), radius * a.sin())
        })
        .collect()
}

/// Grey level of an occupancy value: free white, occupied black, unknown mid-grey, values in
/// between (map_server's `scale` mode) shaded linearly.
fn grey(value: i8) -> u8 {
    if value < 0 {
        128
    } else {
        let occupancy = i32::from(value.min(100));
        (255 - occupancy * 255 / 100) as u8
    }
}

/// The text line of a section in `log/sections`.
fn section_text(s: &SectionRecord) -> String {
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
fn metrics_markdown(metrics: &Metrics) -> String {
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
    fn occupancy_values_map_to_grey_levels() {
        assert_eq!(grey(0), 255);
        assert_eq!(grey(100), 0);
        assert_eq!(grey(-1), 128);
        assert_eq!(grey(50), 128);
        assert_eq!(grey(127), 0);
    }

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

    #[test]
    fn min_max_thinning_keeps_each_buckets_extremes_in_time_order() {
        // Buckets of 1 s: [0, 1) holds 0.0..0.9, [1, 2) 1.0..1.4, [2, 3) 2.5 alone.
        let t = [0.0, 0.3, 0.6, 0.9, 1.0, 1.2, 1.4, 2.5];
        let v = [5.0, 9.0, -2.0, 1.0, 3.0, 3.0, 3.0, 7.0];
        let (tt, vv) = min_max_per_bucket(&t, &v, 1.0);
        // Bucket 0: max 9 at 0.3, then min -2 at 0.6; bucket 1: flat, its first sample once;
        // bucket 2: its only sample.
        assert_eq!(tt, [0.3, 0.6, 1.0, 2.5]);
        assert_eq!(vv, [9.0, -2.0, 3.0, 7.0]);
        // A minimum before the maximum stays before it.
        let (tt, vv) = min_max_per_bucket(&[0.1, 0.2, 0.3], &[1.0, -1.0, 4.0], 1.0);
        assert_eq!((tt, vv), (vec![0.2, 0.3], vec![-1.0, 4.0]));
        // Not positive: unchanged.
        assert_eq!(min_max_per_bucket(&t, &v, 0.0), (t.to_vec(), v.to_vec()));
    }

    #[test]
    fn min_max_thinning_never_keeps_more_than_two_samples_a_bucket_and_keeps_the_range() {
        for bucket_s in [0.05, 0.1, 0.25, 1.0, 7.0] {
            let t: Vec<f64> = (0..2000).map(|i| i as f64 * 0.02).collect();
            let v: Vec<f64> = t
                .iter()
                .map(|t| (t * 3.0).sin() + 0.1 * (t * 40.0).cos())
                .collect();
            let (tt, vv) = min_max_per_bucket(&t, &v, bucket_s);
            let buckets = (t[t.len() - 1] / bucket_s).floor() as usize + 1;
            assert!(
                vv.len() <= 2 * buckets,
                "{bucket_s}: {} > 2 x {buckets}",
                vv.len()
            );
            assert!(tt.windows(2).all(|w| w[0] < w[1]), "{bucket_s}: time order");
            let max = |x: &[f64]| x.iter().copied().fold(f64::MIN, f64::max);
            let min = |x: &[f64]| x.iter().copied().fold(f64::MAX, f64::min);
            assert_eq!((min(&vv), max(&vv)), (min(&v), max(&v)), "{bucket_s}");
        }
    }

    #[test]
    fn last_per_bucket_keeps_each_buckets_last_tick() {
        let ticks: Vec<TickRecord> = [0.0, 0.4, 0.8, 1.2, 1.6, 2.0, 3.5]
            .into_iter()
            .map(|t_s| TickRecord {
                t_s,
                ..TickRecord::default()
            })
            .collect();
        let kept: Vec<usize> = last_per_bucket(&ticks, 1.0).collect();
        // [0, 1): 0.8; [1, 2): 1.6; [2, 3): 2.0; [3, 4): 3.5.
        assert_eq!(kept, [2, 4, 5, 6]);
        assert_eq!(last_per_bucket(&ticks, 0.0).count(), ticks.len());
    }

    #[test]
    fn trail_is_linear_in_run_length() {
        let mut trail = Trail::default();
        let mut rows = Vec::new();
        let n = 10_000;
        for i in 0..n {
            trail.push(
                i as f64 * 0.05,
                i as f64 * TRAIL_MIN_STEP_M * 1.5,
                0.0,
                &mut rows,
            );
        }
        trail.emit(&mut rows);
        let vertices: usize = rows.iter().map(|r| r.strip.len()).sum();
        // About n * (K + N) / (2 N) for pieces of K vertices logged every N; allow twice that.
        // One growing strip would log about n^2 / (2 N) = 10^7 vertices here.
        let bound = n * (TRAIL_PIECE_VERTICES + TRAIL_EMIT_EVERY) / TRAIL_EMIT_EVERY;
        assert!(vertices <= bound, "{vertices} > {bound}");
        // Pieces are joined: each starts at the previous piece's last vertex.
        let finals: Vec<&TrailRow> = rows
            .windows(2)
            .filter(|w| w[0].piece != w[1].piece)
            .map(|w| &w[0])
            .collect();
        for f in finals {
            let next = rows.iter().find(|r| r.piece == f.piece + 1).unwrap();
            assert_eq!(next.strip[0], *f.strip.last().unwrap());
        }
        // The last logged state ends at the last vertex.
        assert_eq!(
            rows.last().unwrap().strip.last().unwrap()[0],
            ((n - 1) as f64 * TRAIL_MIN_STEP_M * 1.5) as f32
        );
    }

    #[test]
    fn trail_skips_samples_closer_than_the_minimum_step() {
        let mut trail = Trail::default();
        let mut rows = Vec::new();
        for i in 0..100 {
            trail.push(i as f64, i as f64 * 0.001, 0.0, &mut rows);
        }
        trail.emit(&mut rows);
        // 0.099 m in 0.001 m steps: a vertex every 0.02 m.
        assert_eq!(rows.last().unwrap().strip.len(), 5);
    }
}
