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
/// How far beyond the tool's reach of its ends' y a piece's rows are looked at \[m\]: rows
/// farther than the reach cannot be reached, and this keeps the last bits of the rounding out
/// of that bound.
const ROW_MARGIN_M: f64 = 1e-6;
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
    /// Share of the plan's area passed over; `None` without a plan.
    pub plan_pct: Option<f64>,
    /// The length of base_link's track \[m\], found on the way ([`driven_length`]).
    pub driven_m: f64,
}

/// The length of base_link's track: the sum of the distances between consecutive plant
/// samples, in their order \[m\].
pub fn driven_length(plant: &[PlantSample]) -> f64 {
    plant
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0].world_from_robot, w[1].world_from_robot);
            (b.x - a.x).hypot(b.y - a.y)
        })
        .sum()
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
    let mut blocked = vec![true; pw * ph];
    for (padded, row) in blocked[pw..].chunks_exact_mut(pw).zip(free.chunks_exact(w)) {
        for (b, &f) in padded[1..=w].iter_mut().zip(row) {
            *b = !f;
        }
    }
    let mut d2 = Vec::new();
    squared_distance(pw, ph, |k| blocked[k], &mut d2);
    let r_cells = input.robot_radius / map.resolution;
    let mut standable = Vec::with_capacity(w * h);
    for (row, d2_row) in free.chunks_exact(w).zip(d2[pw..].chunks_exact(pw)) {
        standable.extend(
            row.iter()
                .zip(&d2_row[1..=w])
                .map(|(&f, &d)| f && (d as f64) > r_cells * r_cells),
        );
    }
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
    // The tile column of each map column and the tile row of each map row, if inside the grid.
    let tile = |centre: f64, origin: f64, count: usize| {
        let t = ((centre - origin) / grid.tile_size).floor();
        (t >= 0.0 && t < count as f64).then_some(t as usize)
    };
    let tile_cols: Vec<Option<usize>> = (0..map.width)
        .map(|ix| tile(map.cell_center(ix, 0).0, grid.origin_x, grid.cols))
        .collect();
    for iy in 0..map.height {
        let Some(ty) = tile(map.cell_center(0, iy).1, grid.origin_y, grid.rows) else {
            continue;
        };
        for (ix, tx) in tile_cols.iter().enumerate() {
            if let Some(tx) = *tx
                && is_free(map.get(ix, iy), input.unknown_is_free)
            {
                area[iy * map.width + ix] = reachable_tile[ty * grid.cols + tx];
            }
        }
    }
    area
}

/// A straight piece of the track: from, to \[m\], and when its end was reached \[s\].
type Piece = ((f64, f64), (f64, f64), f64);

/// The straight pieces of base_link's track the tool is swept along: from the first sample to
/// itself, then to each sample after [`STAMP_SPACING_M`] of travel, then to the last sample;
/// and the track's length, [`driven_length`] (the same sum of the same distances).
fn track(plant: &[PlantSample]) -> (Vec<Piece>, f64) {
    let Some(first) = plant.first() else {
        return (Vec::new(), driven_length(plant));
    };
    let at = |p: &PlantSample| (p.world_from_robot.x, p.world_from_robot.y);
    let mut pieces = vec![(at(first), at(first), first.t_s)];
    let mut last = at(first);
    let mut travelled = 0.0;
    // `Iterator::sum`'s start: adding it changes nothing, as `driven_length`.
    let mut driven = -0.0;
    for w in plant.windows(2) {
        let (a, b) = (w[0].world_from_robot, w[1].world_from_robot);
        let step = (b.x - a.x).hypot(b.y - a.y);
        driven += step;
        travelled += step;
        if travelled >= STAMP_SPACING_M - ROUNDING_TOLERANCE_M {
            pieces.push((last, at(&w[1]), w[1].t_s));
            last = at(&w[1]);
            travelled = 0.0;
        }
    }
    if let [_, .., end] = plant {
        pieces.push((last, at(end), end.t_s));
    }
    (pieces, driven)
}

/// The map cells the disc of radius `reach` swept from `a` to `b` reaches (centre within
/// `reach` of the segment), row by row: on row `j`, the contiguous range of columns (the swept
/// disc is convex) it reaches, if any.
struct Swept<'a> {
    map: &'a OccupancyGrid,
    /// The piece's shape, worked out once for all its rows.
    capsule: Capsule,
    /// Rows and columns of the bounding box.
    rows: (i64, i64),
    cols: (i64, i64),
}

impl<'a> Swept<'a> {
    fn new(map: &'a OccupancyGrid, a: (f64, f64), b: (f64, f64), reach: f64) -> Self {
        let res = map.resolution;
        let r_cells = (reach / res).ceil() as i64 + 1;
        let cell = |v: f64, origin: f64| ((v - origin) / res).floor() as i64;
        // Rows: those whose centres lie within reach of the ends' y (every point within reach
        // of the segment does), to a margin far above rounding.
        let (y_lo, y_hi) = (
            a.1.min(b.1) - reach - ROW_MARGIN_M,
            a.1.max(b.1) + reach + ROW_MARGIN_M,
        );
        let row = |y: f64| (y - map.origin_y) / res - 0.5;
        Self {
            map,
            capsule: Capsule::new(a, b, reach),
            rows: (
                (row(y_lo).ceil() as i64).max(0),
                (row(y_hi).floor() as i64).min(map.height as i64 - 1),
            ),
            // Columns: one beyond those within reach on either side, so that the ends of a
            // row's reached columns are tested against the columns beyond them.
            cols: (
                (cell(a.0.min(b.0), map.origin_x) - r_cells).max(0),
                (cell(a.0.max(b.0), map.origin_x) + r_cells).min(map.width as i64 - 1),
            ),
        }
    }

    /// Whether the centre of cell (`i`, `j`) is within reach of the segment, `cy` being the
    /// centre's y \[m\].
    fn reaches(&self, i: i64, cy: f64) -> bool {
        let map = self.map;
        self.capsule
            .contains(map.origin_x + (i as f64 + 0.5) * map.resolution, cy)
    }

    /// The columns reached on row `j`, from the row's extent, each end tested.
    fn row(&self, j: i64) -> Span {
        if j < self.rows.0 || j > self.rows.1 {
            return Span::NONE;
        }
        let map = self.map;
        let (_, cy) = map.cell_center(0, j as usize);
        let Some((x_lo, x_hi)) = self.capsule.row(cy) else {
            return Span::NONE;
        };
        // The columns whose centres lie in the extent, then each end moved by the exact test
        // (rounding can put an end cell on the other side of the extent's edge).
        let column = |x: f64| (x - map.origin_x) / map.resolution - 0.5;
        self.settle(
            (column(x_lo).ceil() as i64).max(self.cols.0),
            (column(x_hi).floor() as i64).min(self.cols.1),
            cy,
        )
    }

    /// The columns reached on row `j`, as [`Swept::row`] finds them, found from `near` (a
    /// first guess: the columns the previous piece reached on the row as far from its end as
    /// this row is from this piece's, moved by `shift` columns, as far as the track moved
    /// along x from the previous piece) instead of the row's extent, on a row an end's disc
    /// reaches (where the extent exists: [`Capsule::row`] is never `None` there).
    /// The reached columns are contiguous, so the exact test moves any first guess that
    /// overlaps or touches them onto them, as it moves the extent's; a guess that does not
    /// gives none, and the extent is used.
    fn row_near(&self, j: i64, near: Span, shift: i64) -> Span {
        if j < self.rows.0 || j > self.rows.1 {
            return Span::NONE;
        }
        let (_, cy) = self.map.cell_center(0, j as usize);
        if !self.capsule.an_end_reaches(cy) {
            return self.row(j);
        }
        let (first, last) = (
            near.first.saturating_add(shift),
            near.last.saturating_add(shift),
        );
        let settled = self.settle(first.max(self.cols.0), last.min(self.cols.1), cy);
        if settled.is_empty() {
            self.row(j)
        } else {
            settled
        }
    }

    /// The reached columns of the row whose centres' y is `cy` \[m\], from a first guess
    /// (`first`, `last`): each end moved by the exact test, outwards while the next column is
    /// reached, inwards while the end is not.
    ///
    /// Nearly always the guess is the answer (its ends reached, the columns beyond them not):
    /// those four tests, which do not depend on one another, come first, together (the
    /// loops would make them one after the other), and the loops run only where they fail.
    #[inline]
    fn settle(&self, first: i64, last: i64, cy: f64) -> Span {
        if first > self.cols.0 && first <= last && last < self.cols.1 {
            let map = self.map;
            let x = |i: i64| map.origin_x + (i as f64 + 0.5) * map.resolution;
            let reached = self
                .capsule
                .contains4([x(first - 1), x(first), x(last), x(last + 1)], cy);
            if reached == [false, true, true, false] {
                return Span { first, last };
            }
        }
        self.settle_step_by_step(first, last, cy)
    }

    /// [`Swept::settle`], one test after the other.
    fn settle_step_by_step(&self, mut first: i64, mut last: i64, cy: f64) -> Span {
        while first > self.cols.0 && self.reaches(first - 1, cy) {
            first -= 1;
        }
        while first <= last && !self.reaches(first, cy) {
            first += 1;
        }
        while last < self.cols.1 && self.reaches(last + 1, cy) {
            last += 1;
        }
        while last >= first && !self.reaches(last, cy) {
            last -= 1;
        }
        Span::between(first, last)
    }
}

/// The columns a piece reaches on a row, first to last; none when `first > last`. (Two
/// integers, returned in registers: an `Option` of them is returned through memory, and
/// reading it back whole stalls the processor.)
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Span {
    first: i64,
    last: i64,
}

impl Span {
    const NONE: Span = Span { first: 0, last: -1 };

    /// The columns `first` to `last`; none when `first > last`.
    fn between(first: i64, last: i64) -> Span {
        if first <= last {
            Span { first, last }
        } else {
            Span::NONE
        }
    }

    fn is_empty(self) -> bool {
        self.first > self.last
    }

    /// The columns of this span that are not in `other` (at most two spans, maybe empty).
    fn minus(self, other: Span) -> [Span; 2] {
        if self.is_empty() {
            return [Span::NONE; 2];
        }
        if other.is_empty() {
            return [self, Span::NONE];
        }
        [
            Span {
                first: self.first,
                last: (other.first - 1).min(self.last),
            },
            Span {
                first: (other.last + 1).max(self.first),
                last: self.last,
            },
        ]
    }
}

/// How many separate passes of the tool reached each map cell (saturating at 255).
///
/// Each piece of the track reaches its cells at its time; a cell is passed again when reached
/// at least [`OVERLAP_GAP_S`] after it was last reached. Consecutive pieces overlap almost
/// wholly, so a piece visits only the cells that enter (not reached by the piece before) and
/// that leave (reached by the piece before, not by this one: last reached then); the cells in
/// both are reached again less than the gap after the piece before, which changes nothing
/// until they leave, unless the pieces are the gap apart (then each counts a pass).
pub fn passes(input: &CoverageInput) -> Vec<u8> {
    passes_along(input, &track(input.plant).0)
}

/// [`passes`] of the track's `pieces`.
fn passes_along(input: &CoverageInput, pieces: &[Piece]) -> Vec<u8> {
    let map = input.map;
    let n = map.width * map.height;
    let mut last_seen = vec![f64::NEG_INFINITY; n];
    let mut passes = vec![0u8; n];
    // A cell centre at the tool's edge counts whichever way the last bit of the track rounded.
    let reach = input.tool_radius + ROUNDING_TOLERANCE_M;
    // Row by row, the columns the previous piece reached; its rows and time.
    let mut previous = vec![Span::NONE; map.height];
    let mut previous_rows = (0i64, -1i64);
    let mut previous_t = f64::NEG_INFINITY;
    let mut previous_end = (f64::NAN, f64::NAN);
    for &(a, b, t_s) in pieces {
        let swept = Swept::new(map, a, b, reach);
        // How many columns and rows the track moved since the previous piece: the cells a
        // piece reaches are about the previous piece's, moved by as much (a first guess
        // only: 0 where it is not a number). Row `j`'s guess is the previous piece's row
        // `j - rows_moved`, moved by `columns`: the rows are visited against the move, so
        // that row is still the previous piece's when row `j` reads it.
        let cells = |d: f64| (d / map.resolution).round() as i64;
        let (columns, rows_moved) = (cells(b.0 - previous_end.0), cells(b.1 - previous_end.1));
        previous_end = b;
        let long_gap = t_s - previous_t >= OVERLAP_GAP_S;
        let rows = if previous_rows.0 <= previous_rows.1 {
            (
                swept.rows.0.min(previous_rows.0),
                swept.rows.1.max(previous_rows.1),
            )
        } else {
            swept.rows
        };
        let mut visit = |j: i64| {
            let before = previous[j as usize];
            let guess = usize::try_from(j - rows_moved)
                .ok()
                .and_then(|g| previous.get(g).copied())
                .filter(|near| !near.is_empty());
            let now = match guess {
                Some(near) => swept.row_near(j, near, columns),
                None => swept.row(j),
            };
            let index = |i: i64| j as usize * map.width + i as usize;
            for leaving in before.minus(now) {
                for i in leaving.first..=leaving.last {
                    last_seen[index(i)] = previous_t;
                }
            }
            for entering in now.minus(before) {
                for i in entering.first..=entering.last {
                    let k = index(i);
                    if t_s - last_seen[k] >= OVERLAP_GAP_S {
                        passes[k] = passes[k].saturating_add(1);
                    }
                    last_seen[k] = t_s;
                }
            }
            if long_gap {
                for i in now.first.max(before.first)..=now.last.min(before.last) {
                    passes[index(i)] = passes[index(i)].saturating_add(1);
                }
            }
            previous[j as usize] = now;
        };
        if rows_moved > 0 {
            (rows.0..=rows.1).rev().for_each(&mut visit);
        } else {
            (rows.0..=rows.1).for_each(&mut visit);
        }
        previous_rows = swept.rows;
        previous_t = t_s;
    }
    passes
}

/// The disc of radius `r` swept from `a` to `b`, with what every row's extent needs of the
/// segment (its length and direction) worked out once.
struct Capsule {
    a: (f64, f64),
    b: (f64, f64),
    r: f64,
    /// `b - a` and its squared length \[m, m^2\].
    d: (f64, f64),
    len2: f64,
    /// Unit direction and length of the segment, if it has a length.
    axis: Option<((f64, f64), f64)>,
}

impl Capsule {
    fn new(a: (f64, f64), b: (f64, f64), r: f64) -> Self {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = dx.hypot(dy);
        let axis = (len > 0.0).then(|| ((dx / len, dy / len), len));
        Self {
            a,
            b,
            r,
            d: (dx, dy),
            len2: dx * dx + dy * dy,
            axis,
        }
    }

    /// Whether the point (`x`, `y`) \[m\] is within `r` of the segment: of `a` where it
    /// projects before the segment, of `b` where beyond it, of the line between (compared
    /// squared and without a division: `cross^2 <= r^2 len^2`).
    #[inline]
    fn contains(&self, x: f64, y: f64) -> bool {
        let (a, b, (dx, dy), len2) = (self.a, self.b, self.d, self.len2);
        let r2 = self.r * self.r;
        let (ax, ay) = (x - a.0, y - a.1);
        let dot = ax * dx + ay * dy;
        if dot <= 0.0 {
            ax * ax + ay * ay <= r2
        } else if dot >= len2 {
            let (bx, by) = (x - b.0, y - b.1);
            bx * bx + by * by <= r2
        } else {
            let cross = ax * dy - ay * dx;
            cross * cross <= r2 * len2
        }
    }

    /// [`Capsule::contains`] of four points on the line y = `y`, the same arithmetic side by
    /// side (two or four at a time where the processor can): all three tests of each worked
    /// out, then the one its projection calls for taken. (One form for both was measured
    /// slower: the one-by-one walks then pay for all three tests.)
    #[inline]
    fn contains4(&self, xs: [f64; 4], y: f64) -> [bool; 4] {
        let (a, b, (dx, dy), len2) = (self.a, self.b, self.d, self.len2);
        let r2 = self.r * self.r;
        let (ay, by) = (y - a.1, y - b.1);
        let mut inside = [false; 4];
        for (inside, x) in inside.iter_mut().zip(xs) {
            let (ax, bx) = (x - a.0, x - b.0);
            let dot = ax * dx + ay * dy;
            let cross = ax * dy - ay * dx;
            let to_a = ax * ax + ay * ay <= r2;
            let to_b = bx * bx + by * by <= r2;
            let to_line = cross * cross <= r2 * len2;
            *inside = if dot <= 0.0 {
                to_a
            } else if dot >= len2 {
                to_b
            } else {
                to_line
            };
        }
        inside
    }

    /// Whether the disc at either end reaches the line y = `y` \[m\] (then [`Capsule::row`]
    /// has an extent: the same test as its own).
    fn an_end_reaches(&self, y: f64) -> bool {
        (y - self.a.1).abs() <= self.r || (y - self.b.1).abs() <= self.r
    }

    /// The x extent \[m\] of the swept disc on the line y = `y` (`None` if the line misses it):
    /// the union of the two end discs' chords and the band between them, one interval since
    /// the swept disc is convex.
    fn row(&self, y: f64) -> Option<(f64, f64)> {
        let (a, r) = (self.a, self.r);
        let mut extent: Option<(f64, f64)> = None;
        let mut add = |lo: f64, hi: f64| {
            if lo <= hi {
                extent = Some(extent.map_or((lo, hi), |(l, h)| (l.min(lo), h.max(hi))));
            }
        };
        for end in [a, self.b] {
            let dy = y - end.1;
            if dy.abs() <= r {
                let half = (r * r - dy * dy).sqrt();
                add(end.0 - half, end.0 + half);
            }
        }
        if let Some(((ux, uy), len)) = self.axis {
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
}

/// The areas a run's coverage is measured against: the reachable floor and the plan's area,
/// with their sizes in cells. They depend on the map, the plan's tiles, the radii and the
/// start alone, not on how the robot drove: the runs of a sweep on one map and plan all start
/// on the plan's first pose, so a sweep works them out once ([`super::Shared`]) instead of
/// once per run.
#[derive(Clone, Debug, PartialEq)]
pub struct Areas {
    /// What they were worked out from: the map, the tiles, the radii \[m\], whether unknown
    /// cells are free and the start \[m\].
    map: OccupancyGrid,
    grid: Option<TileGrid>,
    robot_radius: f64,
    tool_radius: f64,
    unknown_is_free: bool,
    start: (f64, f64),
    /// The reachable floor ([`reachable_floor`]) and how many cells it has.
    floor: Vec<bool>,
    floor_cells: usize,
    /// The plan's area ([`plan_area`]) and how many cells it has, if there is a plan.
    plan: Option<(Vec<bool>, usize)>,
}

impl Areas {
    /// The areas of runs of `input`'s map, tiles and radii (its plant samples are not read)
    /// that start at `start` \[m\].
    pub fn new(input: &CoverageInput, start: (f64, f64)) -> Self {
        let count = |area: &[bool]| area.iter().filter(|&&a| a).count();
        let floor = reachable_floor(input, start);
        let plan = input.grid.map(|grid| {
            let area = plan_area(input, grid, start);
            let cells = count(&area);
            (area, cells)
        });
        Self {
            map: input.map.clone(),
            grid: input.grid.cloned(),
            robot_radius: input.robot_radius,
            tool_radius: input.tool_radius,
            unknown_is_free: input.unknown_is_free,
            start,
            floor_cells: count(&floor),
            floor,
            plan,
        }
    }

    /// Whether these are the areas of a run of `input` that starts at `start`: the same map,
    /// tiles, radii and rule for unknown cells, and the same start to the bit.
    pub fn fit(&self, input: &CoverageInput, start: (f64, f64)) -> bool {
        self.start.0.to_bits() == start.0.to_bits()
            && self.start.1.to_bits() == start.1.to_bits()
            && self.robot_radius.to_bits() == input.robot_radius.to_bits()
            && self.tool_radius.to_bits() == input.tool_radius.to_bits()
            && self.unknown_is_free == input.unknown_is_free
            && self.grid.as_ref() == input.grid
            && self.map == *input.map
    }
}

/// The start of a run's track: base_link at its first plant sample \[m\].
fn track_start(plant: &[PlantSample]) -> Option<(f64, f64)> {
    plant
        .first()
        .map(|s| (s.world_from_robot.x, s.world_from_robot.y))
}

/// Floor coverage, overlap and plan coverage of a run.
pub fn coverage(input: &CoverageInput) -> Coverage {
    coverage_with(input, None)
}

/// [`coverage`], with the areas of `shared` where they are the run's ([`Areas::fit`]); worked
/// out for the run otherwise. The same figures either way.
pub fn coverage_with(input: &CoverageInput, shared: Option<&Areas>) -> Coverage {
    let Some(start) = track_start(input.plant) else {
        return Coverage {
            driven_m: driven_length(input.plant),
            ..Coverage::default()
        };
    };
    let swept = || {
        let (pieces, driven) = track(input.plant);
        (passes_along(input, &pieces), driven)
    };
    let fresh;
    let ((passes, driven_m), areas) = match shared.filter(|a| a.fit(input, start)) {
        Some(areas) => (swept(), areas),
        None => {
            let (swept, areas) = rayon::join(swept, || Areas::new(input, start));
            fresh = areas;
            (swept, &fresh)
        }
    };
    let hit = |area: &[bool], min_passes: u8| {
        area.iter()
            .zip(&passes)
            .filter(|&(&a, &p)| a && p >= min_passes)
            .count()
    };
    Coverage {
        floor_pct: super::pct(hit(&areas.floor, 1), areas.floor_cells),
        floor_overlap_pct: super::pct(hit(&areas.floor, 2), areas.floor_cells),
        plan_pct: areas
            .plan
            .as_ref()
            .map(|(area, cells)| super::pct(hit(area, 1), *cells)),
        driven_m,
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

    /// Every piece of the track stamped cell by cell: the definition `passes` must equal.
    fn passes_one_by_one(input: &CoverageInput) -> Vec<u8> {
        let map = input.map;
        let mut last_seen = vec![f64::NEG_INFINITY; map.width * map.height];
        let mut passes = vec![0u8; map.width * map.height];
        let reach = input.tool_radius + ROUNDING_TOLERANCE_M;
        for (a, b, t_s) in track(input.plant).0 {
            let swept = Swept::new(map, a, b, reach);
            // Every cell within two radii of the piece's box, beyond the rows and columns
            // `Swept` looks at.
            let cell = |v: f64, origin: f64| ((v - origin) / map.resolution).floor() as i64;
            let r_cells = (2.0 * reach / map.resolution).ceil() as i64;
            let (rows, cols) = (
                (
                    (cell(a.1.min(b.1), map.origin_y) - r_cells).max(0),
                    (cell(a.1.max(b.1), map.origin_y) + r_cells).min(map.height as i64 - 1),
                ),
                (
                    (cell(a.0.min(b.0), map.origin_x) - r_cells).max(0),
                    (cell(a.0.max(b.0), map.origin_x) + r_cells).min(map.width as i64 - 1),
                ),
            );
            for j in rows.0..=rows.1 {
                for i in cols.0..=cols.1 {
                    if swept.reaches(i, map.cell_center(0, j as usize).1) {
                        let k = j as usize * map.width + i as usize;
                        if t_s - last_seen[k] >= OVERLAP_GAP_S {
                            passes[k] = passes[k].saturating_add(1);
                        }
                        last_seen[k] = t_s;
                    }
                }
            }
        }
        passes
    }

    #[test]
    fn passes_visiting_only_entering_and_leaving_cells_equal_stamping_every_cell() {
        use rand::{Rng, SeedableRng};
        // Random drives on a 4 x 3 m map of 5 cm cells: straight runs, turns on the spot,
        // waits of up to 3 s, slow creeping (pieces more than 1 s apart), returns over the
        // same ground, jumps (a log's gaps), and leaving the map; three tool sizes.
        let map = OccupancyGrid {
            width: 80,
            height: 60,
            resolution: 0.05,
            origin_x: 0.0,
            origin_y: 0.0,
            data: vec![0; 80 * 60],
        };
        let mut with_overlap = 0;
        for seed in 0..40u64 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let (mut x, mut y, mut yaw, mut t) = (2.0, 1.5, 0.0f64, 0.0);
            let mut plant = Vec::new();
            for _ in 0..60 {
                if rng.random_range(0..10) == 0 {
                    // A gap in a robot's log: the next sample up to a metre away.
                    x += rng.random_range(-1.0..1.0);
                    y += rng.random_range(-1.0..1.0);
                }
                let (speed, turn, steps) = match rng.random_range(0..4) {
                    0 => (rng.random_range(0.1..1.0), 0.0, rng.random_range(10..200)),
                    1 => (0.0, rng.random_range(-1.5..1.5), rng.random_range(10..100)),
                    2 => (0.0, 0.0, rng.random_range(10..300)),
                    _ => (
                        rng.random_range(0.001..0.04),
                        rng.random_range(-0.3..0.3),
                        200,
                    ),
                };
                for _ in 0..steps {
                    x += speed * yaw.cos() * 0.01;
                    y += speed * yaw.sin() * 0.01;
                    yaw += turn * 0.01;
                    t += 0.01;
                    plant.push(PlantSample {
                        t_s: t,
                        world_from_robot: crate::geom::Pose2::new(x, y, yaw),
                        ..PlantSample::default()
                    });
                }
            }
            for tool in [0.05, 0.125, 0.5] {
                let input = CoverageInput {
                    map: &map,
                    grid: None,
                    plant: &plant,
                    robot_radius: 0.0,
                    tool_radius: tool,
                    unknown_is_free: false,
                };
                let fast = passes(&input);
                with_overlap += usize::from(fast.iter().any(|&p| p > 1));
                assert_eq!(fast, passes_one_by_one(&input), "seed {seed}, tool {tool}");
            }
        }
        // Most drives come back over their own ground.
        assert!(with_overlap > 60, "{with_overlap} of 120 drives overlap");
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
                let extent = Capsule::new(a, b, r).row(y);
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
