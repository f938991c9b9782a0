//! A costmap of the map, as Nav2's `nav2_costmap_2d` builds one from a static map with its two
//! standard layers: the **static layer** and then the **inflation layer** (kilted, commit
//! 71a1d84f49dc48e226c96619188ee12054824ff3: `plugins/static_layer.cpp`,
//! `plugins/inflation_layer.cpp`, `include/nav2_costmap_2d/inflation_layer.hpp`,
//! `src/footprint.cpp`). It sits beside the map in the pipeline (`map -> costmap`) and is read
//! by the controllers that look at obstacles (Nav2's MPPI, [`crate::track::mppi`], and RPP's cost
//! regulation and collision detection, [`crate::track::rpp`]). A run builds it once from its map
//! and `[costmap]` ([`CostmapConfig`], the footprint a circle of `planner.robot_radius`).
//!
//! How a cell's cost is made, step by step:
//!
//! 1. **Static layer** (`StaticLayer::interpretValue`, with Nav2's defaults
//!    `lethal_cost_threshold` 100, `unknown_cost_value` -1, `trinary_costmap` true). Each
//!    occupancy value is read as an unsigned byte `v` (so -1 is 255):
//!    - `v == 255` (unknown): [`NO_INFORMATION`] (255) when `track_unknown_space`, else
//!      [`FREE_SPACE`] (0): FCPP's `unknown_is_free` is `track_unknown_space = false`;
//!    - `v >= 100`: [`LETHAL_OBSTACLE`] (254);
//!    - anything else: [`FREE_SPACE`] (trinary: map_server's scale values 1..99 count as free).
//!
//!    The static layer overwrites the master grid (`use_maximum` false), so the master grid is
//!    the static layer's.
//! 2. **Footprint radii.** A circular robot of `robot_radius` is, for Nav2, the 16-gon
//!    `makeFootprintFromRadius` (vertices `r (cos 2 pi i/16, sin 2 pi i/16)`), padded by
//!    `footprint_padding` (Nav2 default 0.01 m: each coordinate moved away from 0 by it,
//!    `padFootprint`, with the sign of the coordinate as computed, so `cos(pi/2) r > 0` pads
//!    too). The inscribed radius is the smallest distance from the centre to a vertex or an edge
//!    of that polygon, the circumscribed one the largest (`calculateMinAndMaxDistances`): for
//!    `r` = 0.5 m and 0.01 m of padding, about 0.5002 m and 0.5141 m.
//! 3. **Inflation layer** (`InflationLayer::updateCosts`, defaults `inflation_radius` 0.55 m,
//!    `cost_scaling_factor` 10.0, `inflate_unknown` false, `inflate_around_unknown` false).
//!    Distances are in **cells**: the inflation radius in cells is
//!    `ceil(inflation_radius / resolution)` (`Costmap2D::cellDistance`), and a cell `d` cells from
//!    its obstacle (the Euclidean distance between the two cell indices, `hypot(dx, dy)`, as
//!    Nav2's distance cache holds it) gets, when `d` is at most the inflation radius in cells,
//!    `computeCost(d)`:
//!    - `d == 0`: [`LETHAL_OBSTACLE`];
//!    - `d * resolution <= inscribed_radius`: [`INSCRIBED_INFLATED_OBSTACLE`] (253);
//!    - otherwise `(unsigned char)((253 - 1) * exp(-cost_scaling_factor * (d * resolution -
//!      inscribed_radius)))`, truncated toward zero as C++'s cast does.
//!
//!    Cells farther than the inflation radius keep their static cost. The inflated cost is
//!    written as `max(old, cost)`, except over an unknown cell, which takes it only when it is
//!    at least [`INSCRIBED_INFLATED_OBSTACLE`] (`inflate_unknown` false) and else stays
//!    [`NO_INFORMATION`]. The obstacles inflated from are the lethal cells (and the unknown ones
//!    too with `inflate_around_unknown`).
//!
//! One departure, for exactness: Nav2 finds each cell's obstacle by a wavefront from all
//! obstacles at once, in bins of increasing cell distance, each cell keeping the obstacle whose
//! wave reached it first. That is the nearest obstacle except for rare shadowing ties of the
//! 4-connected wave; here the nearest obstacle is found exactly, by the squared Euclidean
//! distance transform of the crate's `raster` module, and `d` is `sqrt` of the exact squared
//! cell distance (the same number as Nav2's `hypot(dx, dy)` of that obstacle).
//!
//! The costmap covers the whole map (Nav2's global costmap with a static layer; MPPI's local
//! costmap is a rolling window over the same layers, which changes only where the window ends).

use crate::map::OccupancyGrid;
use crate::raster;

/// Nav2's `NO_INFORMATION`: an unknown cell (only with `track_unknown_space`).
pub const NO_INFORMATION: u8 = 255;
/// Nav2's `LETHAL_OBSTACLE`: an occupied cell.
pub const LETHAL_OBSTACLE: u8 = 254;
/// Nav2's `INSCRIBED_INFLATED_OBSTACLE`: the robot's centre here puts its inscribed circle over
/// an obstacle.
pub const INSCRIBED_INFLATED_OBSTACLE: u8 = 253;
/// Nav2's `MAX_NON_OBSTACLE`.
pub const MAX_NON_OBSTACLE: u8 = 252;
/// Nav2's `FREE_SPACE`.
pub const FREE_SPACE: u8 = 0;

/// How the costmap is built: the robot's footprint, the unknown-space rule and the inflation
/// layer's parameters (Nav2's names; `[costmap]` in a preset).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InflationConfig {
    /// Radius of the circular robot (Nav2's costmap `robot_radius`) \[m\]. covtune's default
    /// is the planner's `robot_radius` default, 0.5 (Nav2's costmap default 0.1,
    /// nav2_params.yaml 0.22).
    pub robot_radius: f64,
    /// Padding added to the footprint's coordinates (`footprint_padding`) \[m\]. Nav2 default
    /// 0.01.
    pub footprint_padding: f64,
    /// Unknown cells stay unknown (255) rather than free (`track_unknown_space`). Nav2 default
    /// false (false is FCPP's `unknown_is_free`).
    pub track_unknown_space: bool,
    /// Whether the inflation layer runs (`enabled`). Nav2 default true.
    pub enabled: bool,
    /// Distance from an obstacle up to which cost is added (`inflation_radius`) \[m\]. Nav2
    /// default 0.55. Typical 0.3..1.5.
    pub inflation_radius: f64,
    /// Rate of the exponential decay of the cost beyond the inscribed radius
    /// (`cost_scaling_factor`) \[1/m\]. Nav2 default 10.0. Typical 1..10.
    pub cost_scaling_factor: f64,
    /// Inflated cost may be written over unknown cells whatever its value
    /// (`inflate_unknown`). Nav2 default false.
    pub inflate_unknown: bool,
    /// Unknown cells are inflated from like obstacles (`inflate_around_unknown`). Nav2
    /// default false.
    pub inflate_around_unknown: bool,
}

impl Default for InflationConfig {
    fn default() -> Self {
        Self {
            robot_radius: 0.5,
            footprint_padding: 0.01,
            track_unknown_space: false,
            enabled: true,
            inflation_radius: 0.55,
            cost_scaling_factor: 10.0,
            inflate_unknown: false,
            inflate_around_unknown: false,
        }
    }
}

/// `[costmap]`: how the run's costmap is built from its map, as a preset sets it (Nav2's
/// names and defaults). The footprint is the planner's: a circle of `planner.robot_radius`
/// ([`CostmapConfig::with_robot_radius`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CostmapConfig {
    /// See [`InflationConfig::footprint_padding`] \[m\].
    pub footprint_padding: f64,
    /// See [`InflationConfig::track_unknown_space`].
    pub track_unknown_space: bool,
    /// See [`InflationConfig::enabled`].
    pub enabled: bool,
    /// See [`InflationConfig::inflation_radius`] \[m\].
    pub inflation_radius: f64,
    /// See [`InflationConfig::cost_scaling_factor`] \[1/m\].
    pub cost_scaling_factor: f64,
    /// See [`InflationConfig::inflate_unknown`].
    pub inflate_unknown: bool,
    /// See [`InflationConfig::inflate_around_unknown`].
    pub inflate_around_unknown: bool,
}

impl Default for CostmapConfig {
    /// [`InflationConfig`]'s defaults (Nav2's).
    fn default() -> Self {
        let d = InflationConfig::default();
        Self {
            footprint_padding: d.footprint_padding,
            track_unknown_space: d.track_unknown_space,
            enabled: d.enabled,
            inflation_radius: d.inflation_radius,
            cost_scaling_factor: d.cost_scaling_factor,
            inflate_unknown: d.inflate_unknown,
            inflate_around_unknown: d.inflate_around_unknown,
        }
    }
}

impl CostmapConfig {
    /// The settings for a circular robot of `robot_radius` \[m\].
    pub fn with_robot_radius(&self, robot_radius: f64) -> InflationConfig {
        InflationConfig {
            robot_radius,
            footprint_padding: self.footprint_padding,
            track_unknown_space: self.track_unknown_space,
            enabled: self.enabled,
            inflation_radius: self.inflation_radius,
            cost_scaling_factor: self.cost_scaling_factor,
            inflate_unknown: self.inflate_unknown,
            inflate_around_unknown: self.inflate_around_unknown,
        }
    }
}

/// Why a costmap could not be made from given costs.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CostmapError {
    /// The cost vector does not hold `width * height` cells.
    #[error("a {width} x {height} costmap needs {} costs, got {got}", width * height)]
    Size {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
        /// Costs given.
        got: usize,
    },
    /// The resolution is not a positive number.
    #[error("costmap resolution {0} m/cell: must be > 0")]
    Resolution(f64),
}

/// A 2-D costmap (Nav2's `Costmap2D` master grid), row-major from the bottom row like the
/// [`OccupancyGrid`] it is made from.
#[derive(Clone, Debug, PartialEq)]
pub struct Costmap {
    width: usize,
    height: usize,
    resolution: f64,
    origin_x: f64,
    origin_y: f64,
    costs: Vec<u8>,
    cfg: InflationConfig,
    inscribed_radius: f64,
    circumscribed_radius: f64,
}

impl Costmap {
    /// The costmap of `grid`: its static layer, then its inflation layer (see the module doc).
    pub fn from_grid(grid: &OccupancyGrid, cfg: &InflationConfig) -> Self {
        let costs = grid
            .data
            .iter()
            .map(|&v| static_cost(v as u8, cfg.track_unknown_space))
            .collect();
        let mut map = Self::bare(
            grid.width,
            grid.height,
            grid.resolution,
            (grid.origin_x, grid.origin_y),
            costs,
            cfg,
        );
        map.inflate();
        map
    }

    /// A costmap holding `costs` as its master grid as they are (no layer runs: Nav2's tests'
    /// `costmap->setCost`), `width` x `height` cells of `resolution` \[m\] with cell (0, 0)'s
    /// lower-left corner at `origin` \[m\]; `cfg` gives the footprint and the unknown rule the
    /// critics read.
    pub fn from_master(
        width: usize,
        height: usize,
        resolution: f64,
        origin: (f64, f64),
        costs: Vec<u8>,
        cfg: &InflationConfig,
    ) -> Result<Self, CostmapError> {
        if costs.len() != width * height {
            return Err(CostmapError::Size {
                width,
                height,
                got: costs.len(),
            });
        }
        if resolution.is_nan() || resolution <= 0.0 {
            return Err(CostmapError::Resolution(resolution));
        }
        Ok(Self::bare(width, height, resolution, origin, costs, cfg))
    }

    /// An obstacle-free costmap of `width` x `height` cells of `resolution` \[m\] with cell
    /// (0, 0)'s lower-left corner at `origin` \[m\], the default footprint.
    pub fn free(width: usize, height: usize, resolution: f64, origin: (f64, f64)) -> Self {
        let costs = vec![FREE_SPACE; width * height];
        Self::bare(
            width,
            height,
            resolution,
            origin,
            costs,
            &InflationConfig::default(),
        )
    }

    fn bare(
        width: usize,
        height: usize,
        resolution: f64,
        origin: (f64, f64),
        costs: Vec<u8>,
        cfg: &InflationConfig,
    ) -> Self {
        let (inscribed_radius, circumscribed_radius) =
            footprint_radii(cfg.robot_radius, cfg.footprint_padding);
        Self {
            width,
            height,
            resolution,
            origin_x: origin.0,
            origin_y: origin.1,
            costs,
            cfg: *cfg,
            inscribed_radius,
            circumscribed_radius,
        }
    }

    /// The inflation layer over the master grid (step 3 of the module doc).
    fn inflate(&mut self) {
        let cell_radius = self.cell_distance(self.cfg.inflation_radius);
        if !self.cfg.enabled || cell_radius == 0 {
            return;
        }
        let around_unknown = self.cfg.inflate_around_unknown;
        let costs = &self.costs;
        let mut d2 = Vec::new();
        raster::squared_distance(
            self.width,
            self.height,
            |i| costs[i] == LETHAL_OBSTACLE || (around_unknown && costs[i] == NO_INFORMATION),
            &mut d2,
        );
        let r2 = i64::from(cell_radius) * i64::from(cell_radius);
        for (old, &d2) in self.costs.iter_mut().zip(&d2) {
            // Nav2's enqueue: only cells within the inflation radius (in cells) of their
            // obstacle are visited.
            if d2 > r2 {
                continue;
            }
            let cost = compute_cost(
                (d2 as f64).sqrt(),
                self.resolution,
                self.inscribed_radius,
                self.cfg.cost_scaling_factor,
            );
            let takes_over_unknown = if self.cfg.inflate_unknown {
                cost > FREE_SPACE
            } else {
                cost >= INSCRIBED_INFLATED_OBSTACLE
            };
            *old = if *old == NO_INFORMATION && takes_over_unknown {
                cost
            } else {
                (*old).max(cost)
            };
        }
    }

    /// `Costmap2D::cellDistance`: `ceil(world_dist / resolution)`, at least 0 \[cells\].
    pub fn cell_distance(&self, world_dist: f64) -> u32 {
        (world_dist / self.resolution).ceil().max(0.0) as u32
    }

    /// Number of columns \[cells\].
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows \[cells\].
    pub fn height(&self) -> usize {
        self.height
    }

    /// Cell edge length [m/cell].
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// World position of the lower-left corner of cell (0, 0) \[m\].
    pub fn origin(&self) -> (f64, f64) {
        (self.origin_x, self.origin_y)
    }

    /// Every cell's cost, row-major from the bottom row.
    pub fn costs(&self) -> &[u8] {
        &self.costs
    }

    /// The cost of cell (`mx`, `my`) (`mx` < width, `my` < height).
    pub fn cost(&self, mx: usize, my: usize) -> u8 {
        self.costs[my * self.width + mx]
    }

    /// The settings the costmap was built with.
    pub fn config(&self) -> &InflationConfig {
        &self.cfg
    }

    /// Whether unknown space is kept as [`NO_INFORMATION`] (Nav2's `isTrackingUnknown`).
    pub fn tracks_unknown(&self) -> bool {
        self.cfg.track_unknown_space
    }

    /// The padded footprint's inscribed radius \[m\].
    pub fn inscribed_radius(&self) -> f64 {
        self.inscribed_radius
    }

    /// The padded footprint's circumscribed radius \[m\].
    pub fn circumscribed_radius(&self) -> f64 {
        self.circumscribed_radius
    }

    /// `Costmap2D::worldToMap`: the cell of world point (`wx`, `wy`) \[m\] by truncation, or
    /// `None` left of or below the origin or past the last cell.
    pub fn world_to_map(&self, wx: f64, wy: f64) -> Option<(usize, usize)> {
        if wx < self.origin_x || wy < self.origin_y {
            return None;
        }
        let mx = ((wx - self.origin_x) / self.resolution) as usize;
        let my = ((wy - self.origin_y) / self.resolution) as usize;
        (mx < self.width && my < self.height).then_some((mx, my))
    }

    /// The cost at world point (`wx`, `wy`) \[m\], `None` off the map.
    pub fn cost_at(&self, wx: f64, wy: f64) -> Option<u8> {
        self.world_to_map(wx, wy).map(|(mx, my)| self.cost(mx, my))
    }

    /// Nav2's `FootprintCollisionChecker::footprintCostAtPose` for the costmap's own footprint
    /// (the padded 16-gon of [`footprint`]) at (`x`, `y`) \[m\] heading `theta` \[rad\]: the
    /// highest cost under the polygon's edges (Bresenham lines between the vertices' cells,
    /// the last vertex joined to the first), [`LETHAL_OBSTACLE`] as soon as a cell is lethal
    /// or a vertex is off the map. The inside of the polygon is not looked at, as in Nav2.
    pub fn footprint_cost_at(&self, x: f64, y: f64, theta: f64) -> u8 {
        let lethal = LETHAL_OBSTACLE;
        let (sin, cos) = theta.sin_cos();
        let mut cells = Vec::with_capacity(16);
        for (fx, fy) in footprint(self.cfg.robot_radius, self.cfg.footprint_padding) {
            let (wx, wy) = (x + (fx * cos - fy * sin), y + (fx * sin + fy * cos));
            let Some((mx, my)) = self.world_to_map(wx, wy) else {
                return lethal;
            };
            cells.push((mx as i64, my as i64));
        }
        let line = |a: (i64, i64), b: (i64, i64)| {
            let mut cost = 0u8;
            for (cx, cy) in line_cells(a.0, a.1, b.0, b.1) {
                // Every cell of a line between two cells of the map is on the map.
                let c = self.cost(cx as usize, cy as usize);
                if c == lethal {
                    return lethal;
                }
                cost = cost.max(c);
            }
            cost
        };
        let mut cost = 0u8;
        for w in cells.windows(2) {
            cost = cost.max(line(w[0], w[1]));
            if cost == lethal {
                return lethal;
            }
        }
        match (cells.first(), cells.last()) {
            (Some(&first), Some(&last)) => cost.max(line(first, last)),
            _ => cost,
        }
    }
}

/// `StaticLayer::interpretValue` with `trinary_costmap`, `lethal_cost_threshold` 100 and
/// `unknown_cost_value` 255.
fn static_cost(value: u8, track_unknown: bool) -> u8 {
    if value == 255 {
        if track_unknown {
            NO_INFORMATION
        } else {
            FREE_SPACE
        }
    } else if value >= 100 {
        LETHAL_OBSTACLE
    } else {
        FREE_SPACE
    }
}

/// `InflationLayer::computeCost` of a cell `distance` cells from its obstacle, on a grid of
/// `resolution` \[m/cell\], for a footprint of `inscribed_radius` \[m\] and
/// `cost_scaling_factor` \[1/m\].
pub fn compute_cost(
    distance: f64,
    resolution: f64,
    inscribed_radius: f64,
    cost_scaling_factor: f64,
) -> u8 {
    if distance == 0.0 {
        LETHAL_OBSTACLE
    } else if distance * resolution <= inscribed_radius {
        INSCRIBED_INFLATED_OBSTACLE
    } else {
        let factor = (-cost_scaling_factor * (distance * resolution - inscribed_radius)).exp();
        // C++'s double -> unsigned char truncates toward zero; the value is in [0, 252].
        (f64::from(INSCRIBED_INFLATED_OBSTACLE - 1) * factor) as u8
    }
}

/// Nav2's footprint of a circular robot of `robot_radius` \[m\] padded by `padding` \[m\], in
/// the robot frame: the 16-gon of `makeFootprintFromRadius` (vertex `i` at angle
/// `i * 2 * pi / 16`), each coordinate moved away from 0 by `padding` (`padFootprint`, with the
/// sign of the coordinate as computed) \[m\]. The padding goes through single precision
/// first: `Costmap2DROS` holds `footprint_padding_` as a `float` (declared `0.01f`), so Nav2
/// pads by 0.009999999776482582 m, not 0.01 m.
pub fn footprint(robot_radius: f64, padding: f64) -> Vec<(f64, f64)> {
    let padding = f64::from(padding as f32);
    let sign0 = |x: f64| {
        if x < 0.0 {
            -1.0
        } else if x > 0.0 {
            1.0
        } else {
            0.0
        }
    };
    (0..16)
        .map(|i| {
            // `i * 2 * M_PI / N`: the integer product first.
            let angle = f64::from(i * 2) * std::f64::consts::PI / 16.0;
            let (x, y) = (angle.cos() * robot_radius, angle.sin() * robot_radius);
            (x + sign0(x) * padding, y + sign0(y) * padding)
        })
        .collect()
}

/// The inscribed and circumscribed radii \[m\] of Nav2's footprint for a circular robot of
/// `robot_radius` \[m\] padded by `padding` \[m\] ([`footprint`],
/// `calculateMinAndMaxDistances`).
pub fn footprint_radii(robot_radius: f64, padding: f64) -> (f64, f64) {
    let points = footprint(robot_radius, padding);
    let mut min = f64::MAX;
    let mut max = 0.0f64;
    for (i, &a) in points.iter().enumerate() {
        let b = points[(i + 1) % points.len()];
        let vertex = a.0.hypot(a.1);
        let edge = distance_to_segment(a, b);
        min = min.min(vertex.min(edge));
        max = max.max(vertex.max(edge));
    }
    (min, max)
}

/// The cells of Nav2's `LineIterator` (Bresenham) from (`x0`, `y0`) to (`x1`, `y1`), both
/// ends included, in order.
pub fn line_cells(x0: i64, y0: i64, x1: i64, y1: i64) -> impl Iterator<Item = (i64, i64)> {
    let (dx, dy) = ((x1 - x0).abs(), (y1 - y0).abs());
    let (sx, sy) = (if x1 >= x0 { 1 } else { -1 }, if y1 >= y0 { 1 } else { -1 });
    // (xinc1, yinc1) when the numerator overflows, (xinc2, yinc2) on every step.
    let (xinc1, yinc1, xinc2, yinc2, den, numadd, pixels) = if dx >= dy {
        (0, sy, sx, 0, dx, dy, dx)
    } else {
        (sx, 0, 0, sy, dy, dx, dy)
    };
    let mut num = den / 2;
    let (mut x, mut y) = (x0, y0);
    (0..=pixels).map(move |k| {
        if k > 0 {
            num += numadd;
            if num >= den {
                num -= den;
                x += xinc1;
                y += yinc1;
            }
            x += xinc2;
            y += yinc2;
        }
        (x, y)
    })
}

/// Nav2's `distanceToLine` from the origin to the segment `a`-`b`.
fn distance_to_segment(a: (f64, f64), b: (f64, f64)) -> f64 {
    let (pa, pb) = (-a.0, -a.1);
    let (c, d) = (b.0 - a.0, b.1 - a.1);
    let param = (pa * c + pb * d) / (c * c + d * d);
    let (xx, yy) = if param < 0.0 {
        a
    } else if param > 1.0 {
        b
    } else {
        (a.0 + param * c, a.1 + param * d)
    };
    (-xx).hypot(-yy)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(width: usize, height: usize, data: Vec<i8>) -> OccupancyGrid {
        OccupancyGrid {
            width,
            height,
            resolution: 0.1,
            origin_x: 0.0,
            origin_y: 0.0,
            data,
        }
    }

    #[test]
    fn the_static_layer_reads_occupied_lethal_and_unknown_by_the_flag() {
        // 0 free, 100 occupied, -1 unknown, 50 (scale mode) free in a trinary costmap,
        // 101..127 lethal.
        let g = grid(5, 1, vec![0, 100, -1, 50, 120]);
        let cfg = InflationConfig {
            enabled: false,
            ..InflationConfig::default()
        };
        assert_eq!(Costmap::from_grid(&g, &cfg).costs(), [0, 254, 0, 0, 254]);
        let tracking = InflationConfig {
            track_unknown_space: true,
            ..cfg
        };
        assert_eq!(
            Costmap::from_grid(&g, &tracking).costs(),
            [0, 254, 255, 0, 254]
        );
    }

    #[test]
    fn a_round_robots_footprint_is_a_padded_16_gon() {
        // Unpadded: vertices at r, edges at r cos(pi/16).
        let (inscribed, circumscribed) = footprint_radii(0.5, 0.0);
        assert!((inscribed - 0.5 * (std::f64::consts::PI / 16.0).cos()).abs() < 1e-12);
        assert!((circumscribed - 0.5).abs() < 1e-12);
        // Padded by 0.01: the vertex at 45 degrees moves out by 0.01 sqrt(2); the axis
        // vertices by 0.01 along the axis (and, where cos or sin is a tiny positive number
        // rather than 0, by 0.01 across it too).
        let (inscribed, circumscribed) = footprint_radii(0.5, 0.01);
        assert!(inscribed > 0.5 * (std::f64::consts::PI / 16.0).cos());
        assert!(
            (circumscribed - 0.5141421356).abs() < 1e-6,
            "{circumscribed}"
        );
    }

    #[test]
    fn inflation_costs_follow_nav2s_formula_per_cell_distance() {
        // One obstacle in the middle of a 21 x 1 strip at 0.1 m: a robot of inscribed radius
        // ~0.2 (radius 0.2, no padding: 0.2 cos(pi/16) = 0.19616 m), inflation 0.55 m
        // (ceil(5.5) = 6 cells), scaling 10 /m.
        let mut data = vec![0i8; 21];
        data[10] = 100;
        let cfg = InflationConfig {
            robot_radius: 0.2,
            footprint_padding: 0.0,
            ..InflationConfig::default()
        };
        let map = Costmap::from_grid(&grid(21, 1, data), &cfg);
        let inscribed = 0.2 * (std::f64::consts::PI / 16.0).cos();
        assert!((map.inscribed_radius() - inscribed).abs() < 1e-15);
        // By hand: d = 1 cell: 0.1 <= 0.196: 253. d = 2: 0.2 > 0.19616:
        // 252 exp(-10 (0.2 - 0.19616)) = 252 * 0.96233 = 242.5 -> 242.
        // d = 3: 252 exp(-1.0384) = 89.2 -> 89; d = 4: 252 exp(-2.0384) = 32.8 -> 32;
        // d = 5: 252 exp(-3.0384) = 12.07 -> 12; d = 6: 252 exp(-4.0384) = 4.44 -> 4;
        // d = 7 is past the 6-cell radius: 0.
        let expected = [0u8, 0, 0, 0, 4, 12, 32, 89, 242, 253, 254];
        assert_eq!(&map.costs()[..11], &expected);
        let mirrored: Vec<u8> = map.costs()[10..].iter().rev().copied().collect();
        assert_eq!(mirrored, expected);
        for (d, want) in [(2.0, 242u8), (3.0, 89), (4.0, 32), (5.0, 12), (6.0, 4)] {
            assert_eq!(compute_cost(d, 0.1, inscribed, 10.0), want, "d = {d}");
        }
    }

    #[test]
    fn diagonal_distances_are_euclidean_in_cells_and_the_nearest_obstacle_counts() {
        // 5 x 5 at 0.1 m, obstacles at (0, 0) and (4, 4); cell (3, 1) is sqrt(10) = 3.162
        // cells from both; cell (2, 1) is sqrt(5) from (0, 0) and sqrt(13) from (4, 4).
        let mut data = vec![0i8; 25];
        data[0] = 100;
        data[24] = 100;
        let cfg = InflationConfig {
            robot_radius: 0.2,
            footprint_padding: 0.0,
            ..InflationConfig::default()
        };
        let map = Costmap::from_grid(&grid(5, 5, data), &cfg);
        let inscribed = map.inscribed_radius();
        let by_hand = |d: f64| (252.0 * (-10.0 * (d * 0.1 - inscribed)).exp()) as u8;
        assert_eq!(map.cost(2, 1), by_hand(5f64.sqrt()));
        assert_eq!(map.cost(3, 1), by_hand(10f64.sqrt()));
        // sqrt(2) cells = 0.141 m: inside the inscribed radius.
        assert_eq!(map.cost(1, 1), INSCRIBED_INFLATED_OBSTACLE);
        assert_eq!(map.cost(4, 4), LETHAL_OBSTACLE);
    }

    #[test]
    fn unknown_cells_take_only_inscribed_inflation_unless_inflate_unknown() {
        // Obstacle at 0, unknown at 1 (0.1 m: inscribed) and 3 (0.3 m: 89 by the formula).
        let g = grid(4, 1, vec![100, -1, 0, -1]);
        let cfg = InflationConfig {
            robot_radius: 0.2,
            footprint_padding: 0.0,
            track_unknown_space: true,
            ..InflationConfig::default()
        };
        assert_eq!(Costmap::from_grid(&g, &cfg).costs(), [254, 253, 242, 255]);
        let inflate_unknown = InflationConfig {
            inflate_unknown: true,
            ..cfg
        };
        assert_eq!(
            Costmap::from_grid(&g, &inflate_unknown).costs(),
            [254, 253, 242, 89]
        );
        let around_unknown = InflationConfig {
            inflate_around_unknown: true,
            ..cfg
        };
        // Unknown cells are sources too, at distance 0 from themselves: they become lethal,
        // as in Nav2 (computeCost(0) is LETHAL_OBSTACLE, which overwrites NO_INFORMATION);
        // cell 2 is 1 cell from one.
        assert_eq!(
            Costmap::from_grid(&g, &around_unknown).costs(),
            [254, 254, 253, 254]
        );
    }

    #[test]
    fn the_inflation_radius_is_ceiled_to_cells() {
        // 0.55 / 0.1 = 5.5 -> 6 cells; 0.6 / 0.1 = 5.999999999999999 -> 6; 0.61 -> 7.
        let map = Costmap::from_grid(&grid(1, 1, vec![0]), &InflationConfig::default());
        assert_eq!(map.cell_distance(0.55), 6);
        assert_eq!(map.cell_distance(0.6), 6);
        assert_eq!(map.cell_distance(0.61), 7);
        assert_eq!(map.cell_distance(-1.0), 0);
    }

    #[test]
    fn lines_are_nav2s_bresenham_cells_from_end_to_end() {
        // By hand (LineIterator): 3 across, 1 up: the y step comes when the numerator,
        // starting at 3 / 2 = 1 and adding 1 a step, reaches 3.
        let cells: Vec<(i64, i64)> = line_cells(0, 0, 3, 1).collect();
        assert_eq!(cells, [(0, 0), (1, 0), (2, 1), (3, 1)]);
        let down: Vec<(i64, i64)> = line_cells(0, 0, 0, -2).collect();
        assert_eq!(down, [(0, 0), (0, -1), (0, -2)]);
        assert_eq!(line_cells(4, 4, 4, 4).collect::<Vec<_>>(), [(4, 4)]);
    }

    #[test]
    fn the_footprint_cost_is_the_highest_under_the_polygons_edges() {
        // 20 x 20 at 0.1 m, robot of radius 0.3 (3 cells) unpadded, centred in cell (10, 10).
        let cfg = InflationConfig {
            robot_radius: 0.3,
            footprint_padding: 0.0,
            ..InflationConfig::default()
        };
        let at = |cells: &[((usize, usize), u8)]| {
            let mut costs = vec![0u8; 400];
            for &((x, y), c) in cells {
                costs[y * 20 + x] = c;
            }
            Costmap::from_master(20, 20, 0.1, (0.0, 0.0), costs, &cfg)
                .unwrap()
                .footprint_cost_at(1.05, 1.05, 0.0)
        };
        assert_eq!(at(&[]), 0);
        // Vertex 0 is 0.3 m ahead: (1.35, 1.05), cell (13, 10).
        assert_eq!(at(&[((13, 10), LETHAL_OBSTACLE)]), LETHAL_OBSTACLE);
        assert_eq!(at(&[((13, 10), 100), ((7, 10), 200)]), 200);
        // Inside the polygon, not under an edge: not looked at (Nav2's footprintCost).
        assert_eq!(at(&[((10, 10), LETHAL_OBSTACLE)]), 0);
        // Beyond it: nothing either.
        assert_eq!(at(&[((14, 10), LETHAL_OBSTACLE)]), 0);
        // A vertex off the map is a collision.
        let edge = Costmap::from_master(20, 20, 0.1, (0.0, 0.0), vec![0; 400], &cfg).unwrap();
        assert_eq!(edge.footprint_cost_at(0.2, 1.0, 0.0), LETHAL_OBSTACLE);
    }

    #[test]
    fn world_to_map_truncates_and_rejects_points_off_the_map() {
        let map = Costmap::from_master(
            3,
            2,
            0.5,
            (-1.0, 0.0),
            vec![0, 1, 2, 3, 4, 5],
            &InflationConfig::default(),
        )
        .unwrap();
        assert_eq!(map.world_to_map(-1.0, 0.0), Some((0, 0)));
        assert_eq!(map.world_to_map(0.49, 0.99), Some((2, 1)));
        assert_eq!(map.cost_at(0.49, 0.99), Some(5));
        assert_eq!(map.world_to_map(0.5, 0.0), None);
        assert_eq!(map.world_to_map(-1.01, 0.0), None);
        assert!(matches!(
            Costmap::from_master(
                2,
                2,
                0.5,
                (0.0, 0.0),
                vec![0; 3],
                &InflationConfig::default()
            ),
            Err(CostmapError::Size { got: 3, .. })
        ));
    }
}
