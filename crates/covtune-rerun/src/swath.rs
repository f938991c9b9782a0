//! The swath as one image: how often the tool passed over each cell of a raster laid on the
//! map, drawn as that many layers of the swath's translucent colour.
//!
//! A live viewer paints the strip swath (see the crate docs) as thousands of translucent line
//! strips, and with software rendering the cost of a frame grows with the swath until the
//! viewer cannot keep up; its memory grows with it. The raster costs the same to paint at the
//! end of a run as at its start (one textured rectangle) and is re-sent as static data, so the
//! viewer holds one copy. It has no history: scrubbing the timeline back shows the swath as it
//! is now (a file keeps the strips, which do).
//!
//! A cell is passed over when its centre lies within the tool radius of a trail vertex (the
//! vertices are [`TRAIL_MIN_STEP_M`](crate::TRAIL_MIN_STEP_M) apart, much less than any tool
//! radius), and passed over again when the tool comes back after at least
//! [`OVERLAP_GAP_S`] without passing over it, as the coverage metric counts overlap.

use covtune_core::map::OccupancyGrid;
use covtune_core::metrics::coverage::OVERLAP_GAP_S;

/// Largest image cell \[m\]: the image is the map's grid, its cells split until no larger.
pub const SWATH_CELL_MAX_M: f64 = 0.05;

/// Most cells the image has: a large map gets larger cells (the image is re-sent whole).
pub const SWATH_CELLS_MAX: usize = 1_000_000;

/// Samples per side of an image cell: a cell's colour is the mean of its samples', so the
/// swath's edges fall inside cells (a gap of a few millimetres between two lanes shows as a
/// faint line, not as a missed row of cells).
pub const SWATH_SAMPLES_PER_SIDE: usize = 4;

/// Most samples in all (fewer per cell on a large map).
const SAMPLES_MAX: usize = 4_000_000;

/// Passes counted per sample at most (more look the same: the colour is opaque by then).
const PASSES_MAX: u8 = 16;

/// Pass counts of the tool over a raster covering the map.
#[derive(Clone, Debug)]
pub struct SwathRaster {
    /// Map-frame position of the raster's corner (cell (0, 0)'s outer corner) \[m\].
    origin: [f64; 2],
    /// Side of an image cell \[m\].
    cell_m: f64,
    /// Image size \[cells\].
    cols: usize,
    rows: usize,
    /// Samples per side of a cell.
    per_side: usize,
    /// Side of a sample \[m\].
    sample_m: f64,
    /// Tool radius \[m\].
    radius_m: f64,
    /// Passes per sample, row-major from the map's bottom row (`row * cols * per_side + col`
    /// in samples).
    passes: Vec<u8>,
    /// Time each sample was last passed over \[s\]; `-inf` for never.
    last_s: Vec<f32>,
    /// Whether a sample gained a pass since [`Self::take_changed`].
    changed: bool,
}

impl SwathRaster {
    /// An empty raster over `map` for a tool of radius `radius_m` \[m\]: the map's cells split
    /// in `k` x `k`, `k` the smallest that makes them at most [`SWATH_CELL_MAX_M`] wide (fewer
    /// if that would make more than [`SWATH_CELLS_MAX`] cells), each of
    /// [`SWATH_SAMPLES_PER_SIDE`] squared samples (fewer on a map too large for that).
    pub fn new(map: &OccupancyGrid, radius_m: f64) -> Self {
        let (w, h) = (map.width.max(1), map.height.max(1));
        let mut k = (map.resolution / SWATH_CELL_MAX_M).ceil().max(1.0) as usize;
        while k > 1 && w * h * k * k > SWATH_CELLS_MAX {
            k -= 1;
        }
        let (cols, rows) = (w * k, h * k);
        let mut per_side = SWATH_SAMPLES_PER_SIDE;
        while per_side > 1 && cols * rows * per_side * per_side > SAMPLES_MAX {
            per_side -= 1;
        }
        let cell_m = map.resolution / k as f64;
        let samples = cols * rows * per_side * per_side;
        Self {
            origin: [map.origin_x, map.origin_y],
            cell_m,
            cols,
            rows,
            per_side,
            sample_m: cell_m / per_side as f64,
            radius_m,
            passes: vec![0; samples],
            last_s: vec![f32::NEG_INFINITY; samples],
            changed: false,
        }
    }

    /// Size of the image \[cells\]: columns, rows.
    pub fn size(&self) -> [usize; 2] {
        [self.cols, self.rows]
    }

    /// Side of an image cell \[m\].
    pub fn cell_m(&self) -> f64 {
        self.cell_m
    }

    /// Samples per side of an image cell.
    pub fn samples_per_side(&self) -> usize {
        self.per_side
    }

    /// Map-frame position of the raster's corner \[m\].
    pub fn origin(&self) -> [f64; 2] {
        self.origin
    }

    /// Passes over each sample, row-major from the map's bottom row
    /// (`cols * samples_per_side` samples a row).
    pub fn passes(&self) -> &[u8] {
        &self.passes
    }

    /// Centre of sample (`col`, `row`) in the map frame \[m\].
    pub fn sample_centre(&self, col: usize, row: usize) -> [f64; 2] {
        [
            self.origin[0] + (col as f64 + 0.5) * self.sample_m,
            self.origin[1] + (row as f64 + 0.5) * self.sample_m,
        ]
    }

    /// The tool at (`x`, `y`) \[m\] at `t_s` \[s\]: every sample whose centre is within the
    /// tool radius is passed over (again, if the last time was at least [`OVERLAP_GAP_S`] ago).
    pub fn stamp(&mut self, t_s: f64, x: f64, y: f64) {
        let (c, r) = (self.sample_m, self.radius_m);
        let (scols, srows) = (self.cols * self.per_side, self.rows * self.per_side);
        // Sample centres along one axis: origin + (i + 0.5) c; those within [lo, hi].
        let range = |lo: f64, hi: f64, origin: f64, n: usize| {
            let first = ((lo - origin) / c - 0.5).ceil().max(0.0);
            let last = ((hi - origin) / c - 0.5).floor().min(n as f64 - 1.0);
            (first <= last).then_some((first as usize, last as usize))
        };
        let Some((row0, row1)) = range(y - r, y + r, self.origin[1], srows) else {
            return;
        };
        let t = t_s as f32;
        for row in row0..=row1 {
            let dy = self.origin[1] + (row as f64 + 0.5) * c - y;
            let half = (r * r - dy * dy).max(0.0).sqrt();
            let Some((col0, col1)) = range(x - half, x + half, self.origin[0], scols) else {
                continue;
            };
            for k in row * scols + col0..=row * scols + col1 {
                if t - self.last_s[k] >= OVERLAP_GAP_S as f32 {
                    self.passes[k] = (self.passes[k] + 1).min(PASSES_MAX);
                    self.changed = true;
                }
                self.last_s[k] = t;
            }
        }
    }

    /// Whether a sample gained a pass since the last call (so the image is worth sending
    /// again).
    pub fn take_changed(&mut self) -> bool {
        std::mem::take(&mut self.changed)
    }

    /// The image as RGBA pixels, row-major from the map's bottom row: `n` passes over a sample
    /// are `n` layers of `colour` (RGB) at opacity `alpha` each, opaque to `1 - (1 - alpha)^n`
    /// as `n` translucent strips drawn over each other would be, and a cell has the mean
    /// opacity of its samples (a cell never passed over is transparent).
    pub fn rgba(&self, colour: [u8; 3], alpha: u8) -> Vec<u8> {
        let a = f64::from(alpha) / 255.0;
        let opacity: Vec<f64> = (0..=PASSES_MAX)
            .map(|n| 255.0 * (1.0 - (1.0 - a).powi(i32::from(n))))
            .collect();
        let [r, g, b] = colour;
        let (n, scols) = (self.per_side, self.cols * self.per_side);
        let mut sums = vec![0.0; self.cols];
        let mut out = Vec::with_capacity(self.cols * self.rows * 4);
        for rows in self.passes.chunks_exact(scols * n) {
            sums.fill(0.0);
            for sample_row in rows.chunks_exact(scols) {
                for (sum, cell) in sums.iter_mut().zip(sample_row.chunks_exact(n)) {
                    *sum += cell.iter().map(|&p| opacity[usize::from(p)]).sum::<f64>();
                }
            }
            let samples = (n * n) as f64;
            out.extend(
                sums.iter()
                    .flat_map(|sum| [r, g, b, (sum / samples).round() as u8]),
            );
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A free map of `w` x `h` cells of `resolution` \[m\] at (`ox`, `oy`).
    fn map(w: usize, h: usize, resolution: f64, ox: f64, oy: f64) -> OccupancyGrid {
        OccupancyGrid {
            width: w,
            height: h,
            resolution,
            origin_x: ox,
            origin_y: oy,
            data: vec![0; w * h],
        }
    }

    #[test]
    fn image_cells_split_the_map_cells_until_no_larger_than_the_maximum() {
        for (res, k) in [(0.05, 1), (0.1, 2), (0.2, 4), (0.12, 3), (0.01, 1)] {
            let raster = SwathRaster::new(&map(10, 4, res, 0.0, 0.0), 0.2);
            assert_eq!(raster.size(), [10 * k, 4 * k], "resolution {res}");
            assert!((raster.cell_m() - res / k as f64).abs() < 1e-12);
            assert_eq!(raster.samples_per_side(), SWATH_SAMPLES_PER_SIDE);
            assert_eq!(raster.passes().len(), 40 * k * k * 16);
        }
        // A map too large for that keeps fewer, larger cells and fewer samples a cell.
        let big = SwathRaster::new(&map(2000, 1000, 0.1, 0.0, 0.0), 0.2);
        assert_eq!(big.size(), [2000, 1000]);
        assert_eq!(big.samples_per_side(), 1);
        let mid = SwathRaster::new(&map(500, 500, 0.05, 0.0, 0.0), 0.2);
        assert_eq!(mid.samples_per_side(), 4);
        let wide = SwathRaster::new(&map(1000, 500, 0.05, 0.0, 0.0), 0.2);
        assert_eq!(wide.samples_per_side(), 2);
    }

    #[test]
    fn a_stamp_passes_over_exactly_the_samples_whose_centres_are_within_the_radius() {
        // 0.1 m map cells from (-1, -2): 0.05 m image cells of 0.0125 m samples; the tool of
        // radius 0.25 m at several points, some near the edge of the map.
        for (x, y) in [(0.0, 0.0), (0.37, -0.61), (-0.95, -1.9), (1.2, 0.45)] {
            let mut raster = SwathRaster::new(&map(25, 30, 0.1, -1.0, -2.0), 0.25);
            assert_eq!(raster.cell_m(), 0.05);
            raster.stamp(0.0, x, y);
            let (cols, rows) = (25 * 2 * 4, 30 * 2 * 4);
            assert_eq!(raster.passes().len(), cols * rows);
            for row in 0..rows {
                for col in 0..cols {
                    let [cx, cy] = raster.sample_centre(col, row);
                    assert!((cx - (-1.0 + (col as f64 + 0.5) * 0.0125)).abs() < 1e-12);
                    let inside = (cx - x).hypot(cy - y) <= 0.25 + 1e-9;
                    assert_eq!(
                        raster.passes()[row * cols + col],
                        u8::from(inside),
                        "({x}, {y}): sample ({col}, {row}) at ({cx}, {cy})"
                    );
                }
            }
        }
    }

    #[test]
    fn a_sample_counts_a_new_pass_only_after_the_overlap_gap_without_one() {
        // One 0.05 m cell of 4 x 4 samples; a tool smaller than a sample on sample (1, 1).
        let mut raster = SwathRaster::new(&map(1, 1, 0.05, 0.0, 0.0), 0.001);
        let (x, y) = (1.5 * 0.0125, 1.5 * 0.0125);
        let sample = |r: &SwathRaster| r.passes()[4 + 1];
        raster.stamp(0.0, x, y);
        assert_eq!(sample(&raster), 1);
        assert_eq!(
            raster.passes().iter().map(|&p| u32::from(p)).sum::<u32>(),
            1
        );
        assert!(raster.take_changed());
        // Staying on it, or coming back within the gap, is the same pass.
        raster.stamp(0.5, x, y);
        raster.stamp(0.5 + OVERLAP_GAP_S * 0.99, x, y);
        assert_eq!(sample(&raster), 1);
        assert!(!raster.take_changed());
        // A gap of the overlap time since the last pass over it is a second pass.
        raster.stamp(0.5 + OVERLAP_GAP_S * 1.99, x, y);
        assert_eq!(sample(&raster), 2);
        assert!(raster.take_changed());
    }

    #[test]
    fn a_cells_colour_layers_the_colour_per_pass_averaged_over_its_samples() {
        // Two 0.05 m cells side by side; samples 0.0125 m.
        let mut raster = SwathRaster::new(&map(2, 1, 0.05, 0.0, 0.0), 0.001);
        let at =
            |col: usize, row: usize| ((col as f64 + 0.5) * 0.0125, (row as f64 + 0.5) * 0.0125);
        // Cell 0: one sample passed over twice, two once, thirteen never. Cell 1: all 16 once.
        let (x, y) = at(0, 0);
        raster.stamp(0.0, x, y);
        raster.stamp(5.0, x, y);
        for (col, row) in [(1, 0), (3, 3)] {
            let (x, y) = at(col, row);
            raster.stamp(0.0, x, y);
        }
        for row in 0..4 {
            for col in 4..8 {
                let (x, y) = at(col, row);
                raster.stamp(0.0, x, y);
            }
        }
        let rgba = raster.rgba([10, 20, 30], 64);
        // Opacity of n layers of 64/255: 255 (1 - (191/255)^n).
        let layers = |n: i32| 255.0 * (1.0 - (191.0f64 / 255.0).powi(n));
        assert!((layers(1) - 64.0).abs() < 1e-9);
        let cell0 = ((layers(2) + 2.0 * layers(1)) / 16.0).round() as u8;
        assert_eq!(rgba, [10, 20, 30, cell0, 10, 20, 30, 64]);
        // A cell never passed over is transparent.
        let empty = SwathRaster::new(&map(2, 1, 0.05, 0.0, 0.0), 0.001);
        assert_eq!(empty.rgba([1, 2, 3], 64), [1, 2, 3, 0, 1, 2, 3, 0]);
    }
}
