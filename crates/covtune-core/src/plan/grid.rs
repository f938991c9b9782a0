//! The coarse tile grid the generators walk on: FCPP's `parseGrid`, with its unit and
//! unsigned-arithmetic bugs guarded. Sizes and positions are computed in `f32` where FCPP
//! computes them in `float` (its radii are float parameters, its tile size and grid origin
//! float members, and nav_msgs' resolution a float32), so they match FCPP's to the bit.

use crate::map::OccupancyGrid;

/// Occupancy values above this count as occupied, as in FCPP (`data > 65`).
pub const OCCUPIED_THRESHOLD: i8 = 65;

/// The coarse grid of tiles, one tool diameter wide, aligned to the map origin.
#[derive(Clone, Debug, PartialEq)]
pub struct TileGrid {
    /// Number of tile columns (along x) \[tiles\].
    pub cols: usize,
    /// Number of tile rows (along y) \[tiles\].
    pub rows: usize,
    /// Tile edge length \[m\]: `nodeSize * resolution` in `f32`, as FCPP's `tile_size_`.
    /// Typical 0.25..1.0.
    pub tile_size: f64,
    /// World x of the lower-left corner of tile (0, 0) \[m\]; the map origin.
    pub origin_x: f64,
    /// World y of the lower-left corner of tile (0, 0) \[m\]; the map origin.
    pub origin_y: f64,
    /// Whether each tile is blocked, row-major from the bottom row: index `iy * cols + ix`.
    pub blocked: Vec<bool>,
}

impl TileGrid {
    /// World coordinates of the centre of tile (`ix`, `iy`) \[m\], as FCPP places its waypoints:
    /// `ix * tile_size_ + grid_origin_.x` in `float` (its origin is a float member), then
    /// `+ tile_size_ * 0.5` in `double`.
    pub fn tile_center(&self, ix: usize, iy: usize) -> (f64, f64) {
        let tile = self.tile_size as f32;
        let center = |i: usize, origin: f64| {
            f64::from(i as f32 * tile + origin as f32) + f64::from(tile) * 0.5
        };
        (center(ix, self.origin_x), center(iy, self.origin_y))
    }

    /// Whether tile (`ix`, `iy`) is blocked; tiles outside the grid count as blocked.
    pub fn is_blocked(&self, ix: usize, iy: usize) -> bool {
        ix >= self.cols || iy >= self.rows || self.blocked[iy * self.cols + ix]
    }

    /// The tile containing world point (`x`, `y`) \[m\]: `floor((p - origin) / tile)` with FCPP's
    /// float origin and tile size, clamped into the grid (FCPP clamps to
    /// `floor(width_px / tile_m)`, mixing units; we clamp to the last tile instead).
    pub fn tile_at(&self, x: f64, y: f64) -> (usize, usize) {
        let clamp = |v: f64, n: usize| -> usize {
            let f = v.floor();
            if f.is_nan() || f < 0.0 || n == 0 {
                0
            } else if f >= n as f64 {
                n - 1
            } else {
                f as usize
            }
        };
        let origin = |o: f64| f64::from(o as f32);
        (
            clamp((x - origin(self.origin_x)) / self.tile_size, self.cols),
            clamp((y - origin(self.origin_y)) / self.tile_size, self.rows),
        )
    }

    /// Number of tiles that are not blocked.
    pub fn free_tiles(&self) -> usize {
        self.blocked.iter().filter(|b| !**b).count()
    }
}

/// FCPP's node size in map pixels, `dmax(floor(radius * 2 / resolution), 1)`, computed in
/// `f32` as FCPP does: the radius is a float parameter doubled in float, the resolution is
/// nav_msgs' float32. (So a 0.325 m radius at 0.05 m/px is 12 px, where f64 gives 13.)
pub(crate) fn size_in_pixels(radius: f64, resolution: f64) -> usize {
    let px = (radius as f32 * 2.0 / resolution as f32).floor();
    if px >= 1.0 { px as usize } else { 1 }
}

/// FCPP's tile size `nodeSize * resolution` in `f32` \[m\].
pub(crate) fn tile_size(node: usize, resolution: f64) -> f64 {
    f64::from(node as f32 * resolution as f32)
}

/// Whether a map value blocks the robot: occupied above 65; unknown (any negative value) per
/// `unknown_is_free` (ROS1 FCPP reads -1 as free because only `> 65` blocks).
pub(crate) fn value_blocks(value: i8, unknown_is_free: bool) -> bool {
    if value < 0 {
        !unknown_is_free
    } else {
        value > OCCUPIED_THRESHOLD
    }
}

/// Builds the tile grid from a map, as FCPP's `parseGrid` does.
///
/// `node` and `robot` are the tool and robot diameters in pixels. A tile is blocked if any
/// pixel of a `robot x robot` window is blocked. The window is shifted by
/// `s = ceil((robot - node) / 2)`, computed signed (FCPP computes it unsigned, which wraps when
/// the tool is larger than the robot and makes every tile test pixel 0 only: FCPP issue #58).
pub(crate) fn build_tile_grid(
    map: &OccupancyGrid,
    node: usize,
    robot: usize,
    unknown_is_free: bool,
) -> TileGrid {
    let (w, h) = (map.width, map.height);
    let cols = w.div_ceil(node);
    let rows = h.div_ceil(node);
    let shift = ((robot as f64 - node as f64) / 2.0).ceil() as i64;
    let total = (w * h) as i64;
    let mut blocked = vec![false; cols * rows];
    for ty in 0..rows {
        for tx in 0..cols {
            let (px0, py0) = ((tx * node) as i64, (ty * node) as i64);
            let mut hit = false;
            'window: for r in 0..robot as i64 {
                if py0 + r >= h as i64 {
                    break;
                }
                for c in 0..robot as i64 {
                    if px0 + c >= w as i64 {
                        break;
                    }
                    let (py, px) = (py0 + r - shift, px0 + c - shift);
                    let index = if shift >= 0 {
                        // FCPP: flattened index, clamped at 0 (a negative column reads the
                        // previous row's end); our guard also clamps the top end.
                        (py * w as i64 + px).clamp(0, total - 1)
                    } else {
                        // Our extension (window smaller than the tile, centred in it): skip
                        // pixels beyond the map edge rather than wrapping rows.
                        if px >= w as i64 || py >= h as i64 {
                            continue;
                        }
                        py * w as i64 + px
                    };
                    if value_blocks(map.data[index as usize], unknown_is_free) {
                        hit = true;
                        break 'window;
                    }
                }
            }
            blocked[ty * cols + tx] = hit;
        }
    }
    TileGrid {
        cols,
        rows,
        tile_size: tile_size(node, map.resolution),
        origin_x: map.origin_x,
        origin_y: map.origin_y,
        blocked,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{FREE, OCCUPIED, UNKNOWN};

    fn map(width: usize, height: usize) -> OccupancyGrid {
        OccupancyGrid {
            width,
            height,
            resolution: 0.05,
            origin_x: 0.0,
            origin_y: 0.0,
            data: vec![FREE; width * height],
        }
    }

    #[test]
    fn tool_radius_015_at_005_gives_six_pixel_tiles() {
        assert_eq!(size_in_pixels(0.15, 0.05), 6);
        assert_eq!(size_in_pixels(0.35, 0.05), 14);
        assert_eq!(size_in_pixels(0.125, 0.05), 5);
        assert_eq!(size_in_pixels(0.01, 0.05), 1);
    }

    #[test]
    fn node_sizes_are_floored_in_f32_as_fcpp_does() {
        // FCPP: floor(float(r) * 2 / float32(res)). In f64 each of these is one pixel more.
        for (radius, resolution, px) in [
            (0.325, 0.05, 12),
            (0.525, 0.05, 20),
            (0.65, 0.05, 25),
            (0.775, 0.05, 30),
            (0.225, 0.15, 2),
            (0.45, 0.15, 5),
        ] {
            assert_eq!(
                size_in_pixels(radius, resolution),
                px,
                "{radius} m at {resolution}"
            );
        }
    }

    #[test]
    fn tile_centres_are_placed_in_float_as_fcpp_does() {
        // 0.03 m/px, 10 px tiles (tile_size_ = 10 * 0.03f = 0.29999998f), origin -12.34 (a float
        // member: -12.34000015f). Values worked out with IEEE singles (Python, struct 'f'):
        // x = float(float(3 * tile) + origin) + double(tile) * 0.5.
        let mut m = map(40, 40);
        m.resolution = 0.03;
        assert_eq!(size_in_pixels(0.15, 0.03), 10);
        let mut g = build_tile_grid(&m, 10, 10, true);
        assert_eq!(g.tile_size, 0.29999998211860657);
        g.origin_x = -12.34;
        g.origin_y = 0.0;
        assert_eq!(g.tile_center(3, 0).0, -11.290000542998314);
        assert_eq!(g.tile_center(0, 0).0, -12.190000161528587);
        assert_eq!(g.tile_center(7, 0).0, -10.08999978005886);
    }

    #[test]
    fn partial_edge_tiles_exist() {
        let g = build_tile_grid(&map(13, 7), 5, 5, true);
        assert_eq!((g.cols, g.rows), (3, 2));
        assert!(g.blocked.iter().all(|b| !b));
    }

    #[test]
    fn tool_larger_than_robot_still_sees_obstacles() {
        // tool 0.18 -> 7 px tiles, robot 0.15 -> 6 px window (FCPP would wrap and test pixel 0).
        let mut m = map(21, 21);
        let (node, robot) = (size_in_pixels(0.18, 0.05), size_in_pixels(0.15, 0.05));
        assert_eq!((node, robot), (7, 6));
        m.data[10 * 21 + 10] = OCCUPIED; // inside tile (1, 1)
        let g = build_tile_grid(&m, node, robot, true);
        assert!(g.is_blocked(1, 1));
        assert_eq!(g.free_tiles(), 8);
    }

    #[test]
    fn robot_window_inflates_into_neighbour_tiles() {
        // 5 px tiles, 9 px robot: shift 2, so an obstacle 2 px left of a tile blocks it too.
        let mut m = map(15, 5);
        m.data[3] = OCCUPIED; // pixel (3, 0): tile 0, 2 px left of tile 1
        let g = build_tile_grid(&m, 5, 9, true);
        assert!(g.is_blocked(0, 0));
        assert!(g.is_blocked(1, 0));
        assert!(!g.is_blocked(2, 0));
    }

    #[test]
    fn unknown_cells_block_only_when_unknown_is_not_free() {
        let mut m = map(10, 5);
        m.data[7] = UNKNOWN;
        assert!(!build_tile_grid(&m, 5, 5, true).is_blocked(1, 0));
        assert!(build_tile_grid(&m, 5, 5, false).is_blocked(1, 0));
    }

    #[test]
    fn values_up_to_65_are_free() {
        let mut m = map(5, 5);
        m.data[0] = 65;
        assert!(!build_tile_grid(&m, 5, 5, true).is_blocked(0, 0));
        m.data[0] = 66;
        assert!(build_tile_grid(&m, 5, 5, true).is_blocked(0, 0));
    }

    #[test]
    fn tile_at_clamps_into_the_grid() {
        let g = build_tile_grid(&map(13, 7), 5, 5, true);
        assert_eq!(g.tile_at(0.3, 0.1), (1, 0));
        assert_eq!(g.tile_at(0.6499, 0.3499), (2, 1));
        assert_eq!(g.tile_at(99.0, -1.0), (2, 0));
    }
}
