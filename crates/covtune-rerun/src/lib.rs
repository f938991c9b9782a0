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
//!
//! [`Trace`]: covtune_core::trace::Trace
//! [`Metrics`]: covtune_core::metrics::Metrics

#![warn(missing_docs)]

use std::path::PathBuf;
use std::sync::Mutex;

use rerun::{Color, RecordingStream, RecordingStreamBuilder, RecordingStreamError, TimeColumn};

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
mod fit;
pub use fit::{FitRecording, write_fit_rrd};
mod settings;
pub use settings::{
    ReadError, RecordedSettings, SETTINGS_CHANGES, SETTINGS_LIVE, SETTINGS_PRESET,
    SETTINGS_VERSION, VERSION, read_settings,
};
mod thin;
pub use thin::{last_per_bucket, min_max_per_bucket};
mod file;
pub use file::write_rrd;
mod compare;
use compare::is_compared;
pub use compare::{ComparedRun, compare_blueprint, entity_name, run_colour, write_compare_rrd};
mod pin;
pub use pin::PinnedRun;
mod scene;
pub use scene::SceneInfo;
mod style;
pub use style::{SWATH_IMAGE, TRAIL_RADIUS_POINTS};
mod ticks;
pub use ticks::tick_series_paths;
mod trail;
use trail::Trail;

use covtune_core::atomic::AtomicError;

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
