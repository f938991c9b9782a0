//! First stage of the pipeline: ROS map_server occupancy maps (a YAML file naming a PGM or PNG
//! image), read exactly as map_server reads them.

/// Value of a free cell, as in `nav_msgs/OccupancyGrid`.
pub const FREE: i8 = 0;
/// Value of an occupied cell.
pub const OCCUPIED: i8 = 100;
/// Value of an unknown cell.
pub const UNKNOWN: i8 = -1;

/// An occupancy grid in map_server's layout: row 0 is the **bottom** row of the image (lowest y).
#[derive(Clone, Debug, PartialEq)]
pub struct OccupancyGrid {
    /// Number of columns (image width) [cells].
    pub width: usize,
    /// Number of rows (image height) [cells].
    pub height: usize,
    /// Cell edge length [m/cell]. Typical 0.05.
    pub resolution: f64,
    /// World position of the lower-left corner of cell (0, 0) [m].
    pub origin_x: f64,
    /// World position of the lower-left corner of cell (0, 0) [m].
    pub origin_y: f64,
    /// Cell values, row-major from the bottom row: 0 free, 100 occupied, -1 unknown,
    /// 1..=99 in `scale` mode; raw grey values in `raw` mode.
    pub data: Vec<i8>,
}

impl OccupancyGrid {
    /// The value of cell (`ix` column, `iy` row from the bottom).
    pub fn get(&self, ix: usize, iy: usize) -> i8 {
        self.data[iy * self.width + ix]
    }

    /// World coordinates of the centre of cell (`ix`, `iy`) [m].
    pub fn cell_center(&self, ix: usize, iy: usize) -> (f64, f64) {
        (
            self.origin_x + (ix as f64 + 0.5) * self.resolution,
            self.origin_y + (iy as f64 + 0.5) * self.resolution,
        )
    }

    /// The cell containing world point (`x`, `y`) [m], or `None` outside the map.
    pub fn cell_at(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let fx = ((x - self.origin_x) / self.resolution).floor();
        let fy = ((y - self.origin_y) / self.resolution).floor();
        if fx < 0.0 || fy < 0.0 || fx >= self.width as f64 || fy >= self.height as f64 {
            return None;
        }
        Some((fx as usize, fy as usize))
    }

    /// Map extent along x [m].
    pub fn size_x(&self) -> f64 {
        self.width as f64 * self.resolution
    }

    /// Map extent along y [m].
    pub fn size_y(&self) -> f64 {
        self.height as f64 * self.resolution
    }
}
