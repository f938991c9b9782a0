//! Second stage of the pipeline: from an occupancy map and a start pose to the pose list the
//! interpolator follows, as nobleo's full_coverage_path_planner (FCPP) builds it.
//!
//! `map -> [tile grid (grid) -> cell sequence (spiral | lanes) -> poses (emit)] -> interp`.
//! The tile grid and the pose emission follow FCPP exactly, with its arithmetic bugs guarded;
//! the spiral reproduces FCPP's `spiral_stc`; the lanes are our own generator on the same grid.

mod emit;
mod grid;
mod lanes;
mod spiral;
mod stdsort;

pub use emit::{START_TOLERANCE, drop_consecutive_duplicates, emit_poses};
pub(crate) use grid::value_blocks;
pub use grid::{OCCUPIED_THRESHOLD, TileGrid};
pub use lanes::{LaneAxis, boustrophedon, boustrophedon_along};
pub use spiral::{SpiralResult, spiral_stc};

use crate::geom::Pose2;
use crate::map::OccupancyGrid;
use spiral::Flat;

/// Which generator orders the tiles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Algorithm {
    /// FCPP's spiral with best-first escapes (`spiral_stc`), as upstream plans.
    #[default]
    Spiral,
    /// Our boustrophedon lanes along [`PlannerConfig::lane_axis`], with BFS jumps.
    Lanes,
}

/// Planner settings. Changing any of them restarts the run.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannerConfig {
    /// Which generator orders the tiles.
    pub algorithm: Algorithm,
    /// Robot radius: half the side of the square collision window \[m\]. FCPP default 0.5;
    /// typical 0.15..0.5.
    pub robot_radius: f64,
    /// Tool radius: half the tile size, floored to whole map cells \[m\]. FCPP default 0.5;
    /// typical 0.1..0.5.
    pub tool_radius: f64,
    /// Robot start pose in the map frame [m, m, rad]. Default (0, 5, 0): inside covtune's
    /// default map, the hall.
    pub start: Pose2,
    /// Whether unknown map cells (-1) count as free, as ROS1 FCPP reads them (only values
    /// > 65 block). Default true.
    pub unknown_is_free: bool,
    /// Drop consecutive exactly-equal poses from the output (FCPP keeps them). Default false.
    pub drop_duplicates: bool,
    /// Lane direction, for [`Algorithm::Lanes`] only. Default x.
    pub lane_axis: LaneAxis,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            algorithm: Algorithm::Spiral,
            robot_radius: 0.5,
            tool_radius: 0.5,
            start: Pose2::new(0.0, 5.0, 0.0),
            unknown_is_free: true,
            drop_duplicates: false,
            lane_axis: LaneAxis::X,
        }
    }
}

/// Counters describing a plan.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PlanStats {
    /// Tiles that are not blocked \[tiles\].
    pub free_tiles: usize,
    /// Free tiles 4-connected to the start tile \[tiles\].
    pub reachable_tiles: usize,
    /// Distinct tiles the cell sequence visits \[tiles\].
    pub visited_tiles: usize,
    /// FCPP's `visited_counter` (cell-list entries minus one per escape attempt).
    pub visited_counter: usize,
    /// FCPP's `multiple_pass_counter`: tiles driven over again on escape/transit paths.
    pub multiple_pass: usize,
    /// Escapes (spiral) or transit jumps (lanes) taken.
    pub escapes: usize,
    /// Whether free tiles were left that the generator could not reach.
    pub resigned: bool,
}

/// A coverage plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Poses in driving order, map frame [m, m, rad], starting with the start pose.
    pub poses: Vec<Pose2>,
    /// Tile sequence before pose emission, `(column, row)`, junction repeats included.
    pub cells: Vec<(usize, usize)>,
    /// The tile grid the plan was made on.
    pub grid: TileGrid,
    /// Counters.
    pub stats: PlanStats,
}

/// Why no plan could be made.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PlanError {
    /// The map has no cells.
    #[error("the map is empty ({width} x {height} cells): load a map with at least one cell")]
    EmptyMap {
        /// Map width \[cells\].
        width: usize,
        /// Map height \[cells\].
        height: usize,
    },
    /// The map's data does not match its size.
    #[error("the map data has {len} values but the map is {width} x {height} cells")]
    DataSize {
        /// Number of values in the data.
        len: usize,
        /// Map width \[cells\].
        width: usize,
        /// Map height \[cells\].
        height: usize,
    },
    /// The map resolution is not a positive finite number.
    #[error("map resolution = {0}: must be a finite number > 0 [m/cell]")]
    Resolution(f64),
    /// A radius is not a positive finite number.
    #[error("planner.{name} = {value}: must be a finite number > 0 [m]")]
    Radius {
        /// Which setting: `robot_radius` or `tool_radius`.
        name: &'static str,
        /// The value given \[m\].
        value: f64,
    },
    /// The start pose is not finite.
    #[error("start pose ({x}, {y}, {yaw}) is not finite")]
    StartNotFinite {
        /// Start x \[m\].
        x: f64,
        /// Start y \[m\].
        y: f64,
        /// Start yaw \[rad\].
        yaw: f64,
    },
    /// The start position lies outside the map.
    #[error(
        "start ({x}, {y}) m lies outside the map, which spans x {min_x}..{max_x} m and \
         y {min_y}..{max_y} m: move the start inside the map"
    )]
    StartOutsideMap {
        /// Start x \[m\].
        x: f64,
        /// Start y \[m\].
        y: f64,
        /// Map lower x bound \[m\].
        min_x: f64,
        /// Map lower y bound \[m\].
        min_y: f64,
        /// Map upper x bound \[m\].
        max_x: f64,
        /// Map upper y bound \[m\].
        max_y: f64,
    },
    /// The start tile is blocked.
    #[error(
        "start ({x}, {y}) m lies in tile ({ix}, {iy}), which is blocked (an obstacle{unknown} \
         within the {window} m robot window): move the start into free space or reduce \
         robot_radius"
    )]
    StartBlocked {
        /// Start x \[m\].
        x: f64,
        /// Start y \[m\].
        y: f64,
        /// Tile column.
        ix: usize,
        /// Tile row.
        iy: usize,
        /// Side of the square robot window \[m\].
        window: f64,
        /// " or unknown cell" when unknown cells block, else empty.
        unknown: &'static str,
    },
}

fn check_radius(name: &'static str, value: f64) -> Result<(), PlanError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(PlanError::Radius { name, value })
    }
}

/// Plans full coverage of `map` from `cfg.start`.
///
/// Builds FCPP's tile grid (tile = `floor(2 * tool_radius / res)` cells, square robot window of
/// `floor(2 * robot_radius / res)` cells), orders the tiles with the chosen generator and
/// emits FCPP-style poses. Unlike FCPP, a start outside the map or on a blocked tile is an
/// error.
pub fn plan(map: &OccupancyGrid, cfg: &PlannerConfig) -> Result<Plan, PlanError> {
    if map.width == 0 || map.height == 0 {
        return Err(PlanError::EmptyMap {
            width: map.width,
            height: map.height,
        });
    }
    if map.data.len() != map.width * map.height {
        return Err(PlanError::DataSize {
            len: map.data.len(),
            width: map.width,
            height: map.height,
        });
    }
    if !(map.resolution.is_finite() && map.resolution > 0.0) {
        return Err(PlanError::Resolution(map.resolution));
    }
    check_radius("robot_radius", cfg.robot_radius)?;
    check_radius("tool_radius", cfg.tool_radius)?;
    let s = cfg.start;
    if !(s.x.is_finite() && s.y.is_finite() && s.yaw.is_finite()) {
        return Err(PlanError::StartNotFinite {
            x: s.x,
            y: s.y,
            yaw: s.yaw,
        });
    }
    let (max_x, max_y) = (map.origin_x + map.size_x(), map.origin_y + map.size_y());
    if s.x < map.origin_x || s.y < map.origin_y || s.x >= max_x || s.y >= max_y {
        return Err(PlanError::StartOutsideMap {
            x: s.x,
            y: s.y,
            min_x: map.origin_x,
            min_y: map.origin_y,
            max_x,
            max_y,
        });
    }

    let node = grid::size_in_pixels(cfg.tool_radius, map.resolution);
    let robot = grid::size_in_pixels(cfg.robot_radius, map.resolution);
    let tiles = grid::build_tile_grid(map, node, robot, cfg.unknown_is_free);
    let start = tiles.tile_at(s.x, s.y);
    if tiles.is_blocked(start.0, start.1) {
        return Err(PlanError::StartBlocked {
            x: s.x,
            y: s.y,
            ix: start.0,
            iy: start.1,
            window: robot as f64 * map.resolution,
            unknown: if cfg.unknown_is_free {
                ""
            } else {
                " or unknown cell"
            },
        });
    }

    let flat = Flat {
        cols: tiles.cols,
        rows: tiles.rows,
        blocked: &tiles.blocked,
    };
    let seq = match cfg.algorithm {
        Algorithm::Spiral => spiral::spiral_flat(flat, start),
        Algorithm::Lanes => lanes::lanes_flat(flat, start, cfg.lane_axis),
    };
    let stats = PlanStats {
        free_tiles: tiles.free_tiles(),
        reachable_tiles: reachable_from(flat, start),
        visited_tiles: seq.unique_cells(),
        visited_counter: seq.visited_counter,
        multiple_pass: seq.multiple_pass_counter,
        escapes: seq.escapes,
        resigned: seq.resigned,
    };
    let mut poses = emit_poses(&seq.cells, &tiles, s);
    if cfg.drop_duplicates {
        drop_consecutive_duplicates(&mut poses);
    }
    Ok(Plan {
        poses,
        cells: seq.cells,
        grid: tiles,
        stats,
    })
}

/// Number of free tiles 4-connected to `start` (flood fill).
fn reachable_from(grid: Flat<'_>, start: (usize, usize)) -> usize {
    let first = start.1 * grid.cols + start.0;
    crate::raster::flood_fill(grid.cols, grid.rows, first, |t| !grid.blocked[t])
        .iter()
        .filter(|&&r| r)
        .count()
}

#[cfg(test)]
mod tests;
