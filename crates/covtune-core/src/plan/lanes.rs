//! Our boustrophedon generator on FCPP's tile grid: greedy back-and-forth lanes with no cell
//! decomposition, and a breadth-first jump to the nearest unvisited tile whenever the sweep
//! gets stuck (FCPP's escape idea applied to lanes).

use std::collections::VecDeque;

use super::spiral::{Flat, SpiralResult, flatten};

/// The map axis lanes run along.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LaneAxis {
    /// Lanes along x; the sweep steps in y.
    #[default]
    X,
    /// Lanes along y; the sweep steps in x.
    Y,
}

/// Boustrophedon lanes along x on a bare grid (`blocked[row][col]`, true = blocked; start
/// `(x, y)`). Returns an empty result for an empty grid or a start outside it.
pub fn boustrophedon(blocked: &[Vec<bool>], start: (usize, usize)) -> SpiralResult {
    boustrophedon_along(blocked, start, LaneAxis::X)
}

/// Boustrophedon lanes along `axis` on a bare grid; see [`boustrophedon`].
pub fn boustrophedon_along(
    blocked: &[Vec<bool>],
    start: (usize, usize),
    axis: LaneAxis,
) -> SpiralResult {
    match flatten(blocked, start) {
        Some((cols, rows, flat)) => lanes_flat(
            Flat {
                cols,
                rows,
                blocked: &flat,
            },
            start,
            axis,
        ),
        None => SpiralResult::default(),
    }
}

struct Sweep<'a> {
    grid: Flat<'a>,
    visited: Vec<bool>,
    cells: Vec<usize>,
    remaining: usize,
}

impl Sweep<'_> {
    /// The neighbour of `tile` one step along `dir`, if it is in the grid, free and unvisited.
    fn open(&self, tile: usize, dir: (i64, i64)) -> Option<usize> {
        let (x, y) = self.grid.xy(tile);
        self.grid
            .index(x + dir.0, y + dir.1)
            .filter(|&i| !self.visited[i])
    }

    /// Number of consecutive free, unvisited tiles from `tile` (exclusive) along `dir`.
    fn run(&self, mut tile: usize, dir: (i64, i64)) -> usize {
        let mut n = 0;
        while let Some(next) = self.open(tile, dir) {
            n += 1;
            tile = next;
        }
        n
    }

    fn enter(&mut self, tile: usize) {
        if !self.visited[tile] {
            self.visited[tile] = true;
            self.remaining -= 1;
        }
        self.cells.push(tile);
    }
}

fn neg(d: (i64, i64)) -> (i64, i64) {
    (-d.0, -d.1)
}

/// Boustrophedon lanes on a flat grid. `start` must lie inside the grid.
///
/// Rules (all ties are broken the same way every run):
/// - At the start, and after every jump, the lane direction is the one (+axis or -axis) with
///   the longer run of free unvisited tiles; a tie keeps the current direction (+axis at the
///   start).
/// - The robot drives to the end of the run, then steps one tile across in the sweep direction
///   (initially +y for x lanes, +x for y lanes) if that tile is free and unvisited, else in the
///   opposite direction (which becomes the sweep direction), and reverses the lane direction;
///   if the reversed lane is empty but the other one is not, it keeps its direction.
/// - With no across step, a non-empty run behind the robot is driven next (a turn in place).
/// - Otherwise a breadth-first search (4-connected, neighbours in the order +x, +y, -x, -y,
///   through visited tiles, never blocked ones) finds the nearest unvisited tile; its path is
///   appended. No path left means the rest is unreachable (`resigned`).
pub(crate) fn lanes_flat(grid: Flat<'_>, start: (usize, usize), axis: LaneAxis) -> SpiralResult {
    let (along, across) = match axis {
        LaneAxis::X => ((1, 0), (0, 1)),
        LaneAxis::Y => ((0, 1), (1, 0)),
    };
    let visited = grid.blocked.to_vec();
    let remaining = visited.iter().filter(|v| !**v).count();
    let mut s = Sweep {
        grid,
        visited,
        cells: Vec::new(),
        remaining,
    };
    let mut out = SpiralResult::default();
    let start = start.1 * grid.cols + start.0;
    s.enter(start);
    let mut cur = start;
    let mut lane = along;
    if s.run(cur, neg(along)) > s.run(cur, along) {
        lane = neg(along);
    }
    let mut sweep = across;
    let mut bfs = Bfs::new(grid.cols * grid.rows);

    loop {
        while let Some(next) = s.open(cur, lane) {
            s.enter(next);
            cur = next;
        }
        if s.remaining == 0 {
            break;
        }
        let step = match s.open(cur, sweep) {
            Some(t) => Some(t),
            None => {
                let t = s.open(cur, neg(sweep));
                if t.is_some() {
                    sweep = neg(sweep);
                }
                t
            }
        };
        if let Some(t) = step {
            s.enter(t);
            cur = t;
            lane = neg(lane);
            if s.open(cur, lane).is_none() && s.open(cur, neg(lane)).is_some() {
                lane = neg(lane);
            }
            continue;
        }
        if s.open(cur, neg(lane)).is_some() {
            lane = neg(lane);
            continue;
        }
        let Some(path) = bfs.nearest_unvisited(grid, &s.visited, cur) else {
            out.resigned = true;
            break;
        };
        out.escapes += 1;
        // Every tile but the target was visited before.
        out.multiple_pass_counter += path.len() - 1;
        for &t in &path {
            s.enter(t);
        }
        cur = *path.last().unwrap_or(&cur); // a found path has at least its target
        if s.run(cur, neg(lane)) > s.run(cur, lane) {
            lane = neg(lane);
        }
    }

    out.visited_counter = s.cells.len();
    out.cells = s
        .cells
        .iter()
        .map(|&i| (i % grid.cols, i / grid.cols))
        .collect();
    out
}

/// Reusable breadth-first search buffers.
struct Bfs {
    /// Generation stamp per tile: equal to `generation` once discovered.
    seen: Vec<u32>,
    parent: Vec<usize>,
    generation: u32,
    queue: VecDeque<usize>,
}

impl Bfs {
    fn new(len: usize) -> Self {
        Self {
            seen: vec![0; len],
            parent: vec![usize::MAX; len],
            generation: 0,
            queue: VecDeque::new(),
        }
    }

    /// The shortest 4-connected path from `from` (exclusive) to the nearest unvisited free
    /// tile (inclusive), or `None` if there is none.
    fn nearest_unvisited(
        &mut self,
        grid: Flat<'_>,
        visited: &[bool],
        from: usize,
    ) -> Option<Vec<usize>> {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.seen.fill(0);
            self.generation = 1;
        }
        let g = self.generation;
        self.queue.clear();
        self.queue.push_back(from);
        self.seen[from] = g;
        while let Some(t) = self.queue.pop_front() {
            let (x, y) = grid.xy(t);
            for (dx, dy) in [(1, 0), (0, 1), (-1, 0), (0, -1)] {
                let Some(n) = grid.index(x + dx, y + dy) else {
                    continue;
                };
                if self.seen[n] == g || grid.blocked[n] {
                    continue;
                }
                self.seen[n] = g;
                self.parent[n] = t;
                if !visited[n] {
                    let mut path = vec![n];
                    let mut at = n;
                    while self.parent[at] != from {
                        at = self.parent[at];
                        path.push(at);
                    }
                    path.reverse();
                    return Some(path);
                }
                self.queue.push_back(n);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::super::spiral::tests::{
        XorShift, assert_steps_are_adjacent, flood_fill, grid, random_case,
    };
    use super::*;

    #[test]
    fn empty_room_gives_straight_lanes_one_tile_apart() {
        let r = boustrophedon(&grid(4, 3, &[]), (0, 0));
        let expected = [
            (0, 0),
            (1, 0),
            (2, 0),
            (3, 0),
            (3, 1),
            (2, 1),
            (1, 1),
            (0, 1),
            (0, 2),
            (1, 2),
            (2, 2),
            (3, 2),
        ];
        assert_eq!(r.cells, expected);
        assert_eq!(r.escapes, 0);
        assert_eq!(r.multiple_pass_counter, 0);
    }

    #[test]
    fn start_at_right_end_of_row_heads_minus_x() {
        let r = boustrophedon(&grid(4, 2, &[]), (3, 0));
        assert_eq!(&r.cells[..5], &[(3, 0), (2, 0), (1, 0), (0, 0), (0, 1)]);
    }

    #[test]
    fn start_on_top_row_sweeps_down() {
        let r = boustrophedon(&grid(3, 2, &[]), (0, 1));
        assert_eq!(r.cells, [(0, 1), (1, 1), (2, 1), (2, 0), (1, 0), (0, 0)]);
    }

    #[test]
    fn y_lanes_run_along_y() {
        let r = boustrophedon_along(&grid(2, 3, &[]), (0, 0), LaneAxis::Y);
        assert_eq!(r.cells, [(0, 0), (0, 1), (0, 2), (1, 2), (1, 1), (1, 0)]);
    }

    #[test]
    fn wall_with_gap_jumps_through_visited_tiles() {
        let r = boustrophedon(&grid(4, 4, &[(2, 0), (2, 1), (2, 2)]), (0, 0));
        assert_eq!(r.unique_cells(), 13);
        assert!(!r.resigned);
        assert_steps_are_adjacent(&r.cells);
    }

    #[test]
    fn unreachable_half_resigns() {
        let r = boustrophedon(&grid(4, 4, &[(2, 0), (2, 1), (2, 2), (2, 3)]), (0, 0));
        assert_eq!(r.unique_cells(), 8);
        assert!(r.resigned);
    }

    #[test]
    fn random_maps_cover_exactly_the_reachable_cells() {
        let mut rng = XorShift(0x1234_5678_9ABC_DEF1);
        for axis in [LaneAxis::X, LaneAxis::Y] {
            for _ in 0..6 {
                let (g, start) = random_case(&mut rng);
                let r = boustrophedon_along(&g, start, axis);
                let mut unique = r.cells.clone();
                unique.sort_unstable();
                unique.dedup();
                assert_eq!(unique, flood_fill(&g, start));
                assert_steps_are_adjacent(&r.cells);
                assert_eq!(
                    r.visited_counter - r.multiple_pass_counter,
                    r.unique_cells()
                );
            }
        }
    }
}
