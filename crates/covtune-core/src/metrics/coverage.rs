//! Coverage: of the floor the tool can reach (independent of the planner's tiles), and of the
//! plan's area.
//!
//! The tool is a disc of the tool radius centred on base_link. base_link's track is taken at
//! the first plant sample, then each time it has travelled [`STAMP_SPACING_M`] since the last
//! point, and at the last sample; the tool sweeps the disc along the straight pieces between
//! those points, so a cell is passed over when its centre lies within the tool radius of the
//! track, to [`ROUNDING_TOLERANCE_M`] (where along a lane the points fall does not matter).
//! It is passed over again (overlap) when the sweep reaches it after at least
//! [`OVERLAP_GAP_S`] without one.

use crate::map::OccupancyGrid;
use crate::plan::{TileGrid, value_blocks};
use crate::raster::{flood_fill, squared_distance};
use crate::trace::PlantSample;

/// Travel between two footprint stamps \[m\].
pub const STAMP_SPACING_M: f64 = 0.05;
/// Lengths this close count as equal \[m\]: a cell centre this far outside the tool's edge is
/// still reached, and a track point is taken once base_link has travelled the spacing less
/// this. Coverage runs meet both ties exactly (a converged robot moves exactly 2.5 mm per
/// sample at 0.25 m/s, twenty of them are the 5 cm spacing; cell centres lie exactly one tool
/// radius from a lane), so without it the last bit of the track's rounding would decide.
pub const ROUNDING_TOLERANCE_M: f64 = 1e-9;
/// A cell counts as passed over again when the tool returns after at least this long \[s\].
pub const OVERLAP_GAP_S: f64 = 1.0;

/// What coverage is computed from.
pub struct CoverageInput<'a> {
    /// The map.
    pub map: &'a OccupancyGrid,
    /// The planner's tiles, for plan coverage (`None`: 0 %).
    pub grid: Option<&'a TileGrid>,
    /// The plant's true states.
    pub plant: &'a [PlantSample],
    /// Clearance base_link keeps from obstacles \[m\].
    pub robot_radius: f64,
    /// Radius of the tool's footprint \[m\].
    pub tool_radius: f64,
    /// Whether unknown cells are free.
    pub unknown_is_free: bool,
}

/// Coverage figures \[%\].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Coverage {
    /// Share of the reachable floor passed over.
    pub floor_pct: f64,
    /// Share of the reachable floor passed over more than once.
    pub floor_overlap_pct: f64,
    /// Share of the plan's area passed over.
    pub plan_pct: f64,
}

/// Whether a map cell value is free floor: not blocking, by the planner's own rule.
fn is_free(value: i8, unknown_is_free: bool) -> bool {
    !value_blocks(value, unknown_is_free)
}

/// The reachable floor: free cells whose centres lie within the tool radius of the centre of a
/// cell base_link can reach. base_link can stand on a free cell whose centre is farther than the
/// robot radius from the centre of every cell that is not free (the map's border counts as not
/// free), and reach it when it is 4-connected to the start's cell through such cells. (If the
/// start's cell is too close to an obstacle, the standable cell nearest the start is used.)
pub fn reachable_floor(input: &CoverageInput, start: (f64, f64)) -> Vec<bool> {
    let map = input.map;
    let (w, h) = (map.width, map.height);
    let free: Vec<bool> = map
        .data
        .iter()
        .map(|&v| is_free(v, input.unknown_is_free))
        .collect();
    // Distances to the nearest non-free cell, on the map padded by a non-free border.
    let (pw, ph) = (w + 2, h + 2);
    let mut d2 = Vec::new();
    squared_distance(
        pw,
        ph,
        |k| {
            let (x, y) = (k % pw, k / pw);
            x == 0 || y == 0 || x == pw - 1 || y == ph - 1 || !free[(y - 1) * w + (x - 1)]
        },
        &mut d2,
    );
    let r_cells = input.robot_radius / map.resolution;
    let standable: Vec<bool> = (0..w * h)
        .map(|k| {
            let (x, y) = (k % w, k / w);
            free[k] && (d2[(y + 1) * pw + x + 1] as f64) > r_cells * r_cells
        })
        .collect();
    let Some(seed) = start_cell(map, &standable, start) else {
        return vec![false; w * h];
    };
    let reached = flood_fill(w, h, seed, |k| standable[k]);
    let mut to_reached = Vec::new();
    squared_distance(w, h, |k| reached[k], &mut to_reached);
    let t_cells = input.tool_radius / map.resolution;
    (0..w * h)
        .map(|k| free[k] && (to_reached[k] as f64) <= t_cells * t_cells)
        .collect()
}

/// The start's cell if base_link can stand there, else the nearest cell where it can.
fn start_cell(map: &OccupancyGrid, standable: &[bool], start: (f64, f64)) -> Option<usize> {
    if let Some((ix, iy)) = map.cell_at(start.0, start.1)
        && standable[iy * map.width + ix]
    {
        return Some(iy * map.width + ix);
    }
    (0..standable.len())
        .filter(|&k| standable[k])
        .min_by(|&a, &b| {
            let d = |k: usize| {
                let (cx, cy) = map.cell_center(k % map.width, k / map.width);
                (cx - start.0).powi(2) + (cy - start.1).powi(2)
            };
            d(a).total_cmp(&d(b))
        })
}

/// The plan's area: free cells whose centres lie in a tile that is not blocked and is
/// 4-connected to the start's tile.
pub fn plan_area(input: &CoverageInput, grid: &TileGrid, start: (f64, f64)) -> Vec<bool> {
    let map = input.map;
    let mut area = vec![false; map.width * map.height];
    let (sx, sy) = grid.tile_at(start.0, start.1);
    let reachable_tile = flood_fill(grid.cols, grid.rows, sy * grid.cols + sx, |t| {
        !grid.blocked[t]
    });
    for iy in 0..map.height {
        for ix in 0..map.width {
            if !is_free(map.get(ix, iy), input.unknown_is_free) {
                continue;
            }
            let (cx, cy) = map.cell_center(ix, iy);
            let tx = ((cx - grid.origin_x) / grid.tile_size).floor();
            let ty = ((cy - grid.origin_y) / grid.tile_size).floor();
            if tx < 0.0 || ty < 0.0 || tx >= grid.cols as f64 || ty >= grid.rows as f64 {
                continue;
            }
            area[iy * map.width + ix] = reachable_tile[ty as usize * grid.cols + tx as usize];
        }
    }
    area
}

/// How many separate passes of the tool reached each map cell (saturating at 255).
pub fn passes(input: &CoverageInput) -> Vec<u8> {
    let map = input.map;
    let n = map.width * map.height;
    let mut last_seen = vec![f64::NEG_INFINITY; n];
    let mut passes = vec![0u8; n];
    let res = map.resolution;
    let r_cells = (input.tool_radius / res).ceil() as i64 + 1;
    // A cell centre at the tool's edge counts whichever way the last bit of the track rounded.
    let reach = input.tool_radius + ROUNDING_TOLERANCE_M;
    let r2 = reach * reach;
    // The disc swept from `a` to `b` \[m\], reaching its cells at `t_s`.
    let mut sweep = |a: (f64, f64), b: (f64, f64), t_s: f64| {
        let cell = |v: f64, origin: f64| ((v - origin) / res).floor() as i64;
        let i0 = (cell(a.0.min(b.0), map.origin_x) - r_cells).max(0);
        let i1 = (cell(a.0.max(b.0), map.origin_x) + r_cells).min(map.width as i64 - 1);
        let j0 = (cell(a.1.min(b.1), map.origin_y) - r_cells).max(0);
        let j1 = (cell(a.1.max(b.1), map.origin_y) + r_cells).min(map.height as i64 - 1);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        for j in j0..=j1 {
            let (_, cy) = map.cell_center(0, j as usize);
            // Only the cells around the swept disc's extent on this row need the exact test.
            let Some((x_lo, x_hi)) = capsule_row(a, b, reach, cy) else {
                continue;
            };
            let i_lo = (cell(x_lo, map.origin_x) - 1).max(i0);
            let i_hi = (cell(x_hi, map.origin_x) + 1).min(i1);
            // A centre more than a cell inside both ends of the extent is within reach by far
            // more than rounding (by at least res^2 / 2r): no test needed.
            let (sure_lo, sure_hi) = (x_lo + res, x_hi - res);
            for i in i_lo..=i_hi {
                let (cx, _) = map.cell_center(i as usize, 0);
                let k = j as usize * map.width + i as usize;
                if cx > sure_lo && cx < sure_hi {
                    if t_s - last_seen[k] >= OVERLAP_GAP_S {
                        passes[k] = passes[k].saturating_add(1);
                    }
                    last_seen[k] = t_s;
                    continue;
                }
                let along = if len2 > 0.0 {
                    (((cx - a.0) * dx + (cy - a.1) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (px, py) = (a.0 + along * dx, a.1 + along * dy);
                if (cx - px).powi(2) + (cy - py).powi(2) > r2 {
                    continue;
                }
                if t_s - last_seen[k] >= OVERLAP_GAP_S {
                    passes[k] = passes[k].saturating_add(1);
                }
                last_seen[k] = t_s;
            }
        }
    };
    let Some(first) = input.plant.first() else {
        return passes;
    };
    let at = |p: &PlantSample| (p.world_from_robot.x, p.world_from_robot.y);
    let mut last = at(first);
    sweep(last, last, first.t_s);
    let mut travelled = 0.0;
    for w in input.plant.windows(2) {
        let (a, b) = (w[0].world_from_robot, w[1].world_from_robot);
        travelled += (b.x - a.x).hypot(b.y - a.y);
        if travelled >= STAMP_SPACING_M - ROUNDING_TOLERANCE_M {
            sweep(last, at(&w[1]), w[1].t_s);
            last = at(&w[1]);
            travelled = 0.0;
        }
    }
    if let [_, .., end] = input.plant {
        sweep(last, at(end), end.t_s);
    }
    passes
}

/// The x extent \[m\] of the disc of radius `r` swept from `a` to `b` on the line y = `y`
/// (`None` if the line misses it): the union of the two end discs' chords and the band
/// between them, one interval since the swept disc is convex.
fn capsule_row(a: (f64, f64), b: (f64, f64), r: f64, y: f64) -> Option<(f64, f64)> {
    let mut extent: Option<(f64, f64)> = None;
    let mut add = |lo: f64, hi: f64| {
        if lo <= hi {
            extent = Some(extent.map_or((lo, hi), |(l, h)| (l.min(lo), h.max(hi))));
        }
    };
    for end in [a, b] {
        let dy = y - end.1;
        if dy.abs() <= r {
            let half = (r * r - dy * dy).sqrt();
            add(end.0 - half, end.0 + half);
        }
    }
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = dx.hypot(dy);
    if len > 0.0 {
        let (ux, uy) = (dx / len, dy / len);
        // Across: |-uy (x - ax) + ux (y - ay)| <= r; along: 0 <= ux (x - ax) + uy (y - ay) <= len.
        let within = |slope: f64, offset: f64, lo: f64, hi: f64| -> Option<(f64, f64)> {
            if slope == 0.0 {
                (offset >= lo && offset <= hi).then_some((f64::NEG_INFINITY, f64::INFINITY))
            } else {
                let (p, q) = ((lo - offset) / slope, (hi - offset) / slope);
                Some((p.min(q), p.max(q)))
            }
        };
        let across = within(-uy, ux * (y - a.1) + uy * a.0, -r, r);
        let along = within(ux, uy * (y - a.1) - ux * a.0, 0.0, len);
        if let (Some(c), Some(l)) = (across, along) {
            add(c.0.max(l.0), c.1.min(l.1));
        }
    }
    extent
}

/// Floor coverage, overlap and plan coverage of a run.
pub fn coverage(input: &CoverageInput) -> Coverage {
    let Some(first) = input.plant.first() else {
        return Coverage::default();
    };
    let start = (first.world_from_robot.x, first.world_from_robot.y);
    let passes = passes(input);
    let share = |area: &[bool], min_passes: u8| {
        let total = area.iter().filter(|&&a| a).count();
        let hit = area
            .iter()
            .zip(&passes)
            .filter(|&(&a, &p)| a && p >= min_passes)
            .count();
        super::pct(hit, total)
    };
    let floor = reachable_floor(input, start);
    Coverage {
        floor_pct: share(&floor, 1),
        floor_overlap_pct: share(&floor, 2),
        plan_pct: input
            .grid
            .map_or(0.0, |grid| share(&plan_area(input, grid, start), 1)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance from `p` to the segment from `a` to `b` \[m\].
    fn distance(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 {
            (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p.0 - a.0 - t * dx).hypot(p.1 - a.1 - t * dy)
    }

    #[test]
    fn a_rows_extent_of_the_swept_disc_holds_exactly_the_points_within_its_radius() {
        // Horizontal, vertical, diagonal, short, long and degenerate segments; rows through,
        // beside and off them: every x within 0.4 of the segment lies in the row's extent, and
        // every x farther than 0.4 + 1e-9 lies outside it.
        let segments = [
            ((0.0, 0.0), (2.0, 0.0)),
            ((0.0, 0.0), (0.0, 2.0)),
            ((0.0, 0.0), (1.5, 1.0)),
            ((1.0, 1.0), (0.3, -0.7)),
            ((0.5, 0.5), (0.5, 0.5)),
            ((0.0, 0.0), (0.01, 0.002)),
        ];
        let r = 0.4;
        for (a, b) in segments {
            for k in -30..=50 {
                let y = k as f64 * 0.05 - 0.3;
                let extent = capsule_row(a, b, r, y);
                for m in -200..=300 {
                    let x = m as f64 * 0.01 - 0.5;
                    let d = distance((x, y), a, b);
                    let inside = extent.is_some_and(|(lo, hi)| x >= lo - 1e-12 && x <= hi + 1e-12);
                    if d <= r - 1e-9 {
                        assert!(
                            inside,
                            "{a:?}-{b:?} row {y}: x {x} at {d} not in {extent:?}"
                        );
                    }
                    if d > r + 1e-9 {
                        assert!(!inside, "{a:?}-{b:?} row {y}: x {x} at {d} in {extent:?}");
                    }
                }
            }
        }
    }
}
