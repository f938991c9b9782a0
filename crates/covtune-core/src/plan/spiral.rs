//! FCPP's coverage sequence (`spiral_stc`): a greedy left-hand spiral on the tile grid, and when
//! it gets stuck, FCPP's best-first escape search (`a_star_to_open_space`) to the nearest
//! unvisited tile, then a new spiral from there.

/// A cell sequence over a tile grid, with FCPP's counters. Both generators return it.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SpiralResult {
    /// Tiles in driving order, `(x = column, y = row)`, including FCPP's junction repeats.
    pub cells: Vec<(usize, usize)>,
    /// FCPP's `visited_counter`: cell-list entries, minus one per escape attempt (the escape's
    /// start tile is already counted).
    pub visited_counter: usize,
    /// FCPP's `multiple_pass_counter`: tiles entered again on escape paths (per escape, the
    /// repeated junction tile once plus every already-visited tile crossed).
    pub multiple_pass_counter: usize,
    /// Number of successful escapes (spiral) or transit jumps (lanes).
    pub escapes: usize,
    /// Whether the generator stopped with free tiles left that it could not reach (FCPP's
    /// "resign").
    pub resigned: bool,
}

impl SpiralResult {
    /// Number of distinct tiles in [`Self::cells`].
    pub fn unique_cells(&self) -> usize {
        let mut seen: Vec<(usize, usize)> = self.cells.clone();
        seen.sort_unstable();
        seen.dedup();
        seen.len()
    }
}

/// A flat, row-major tile grid borrowed for a generator run (row 0 at the bottom).
#[derive(Clone, Copy)]
pub(crate) struct Flat<'a> {
    pub cols: usize,
    pub rows: usize,
    pub blocked: &'a [bool],
}

impl Flat<'_> {
    /// The index of (x, y) if it is inside the grid.
    pub fn index(&self, x: i64, y: i64) -> Option<usize> {
        (x >= 0 && y >= 0 && (x as usize) < self.cols && (y as usize) < self.rows)
            .then(|| y as usize * self.cols + x as usize)
    }

    /// (x, y) of a flat index.
    pub fn xy(&self, index: usize) -> (i64, i64) {
        ((index % self.cols) as i64, (index / self.cols) as i64)
    }
}

/// Flattens `[row][col]` rows; rows shorter than the first read as blocked beyond their end.
/// Returns `None` for an empty grid or a start outside it.
pub(crate) fn flatten(
    blocked: &[Vec<bool>],
    start: (usize, usize),
) -> Option<(usize, usize, Vec<bool>)> {
    let rows = blocked.len();
    let cols = blocked.first().map_or(0, Vec::len);
    if rows == 0 || cols == 0 || start.0 >= cols || start.1 >= rows {
        return None;
    }
    let flat = blocked
        .iter()
        .flat_map(|row| (0..cols).map(move |c| row.get(c).copied().unwrap_or(true)))
        .collect();
    Some((cols, rows, flat))
}

/// FCPP's `spiral_stc` on a bare grid (`blocked[row][col]`, true = blocked; start `(x, y)`).
///
/// Returns an empty result for an empty grid or a start outside it. A blocked start is walked
/// from anyway, as upstream does.
pub fn spiral_stc(blocked: &[Vec<bool>], start: (usize, usize)) -> SpiralResult {
    match flatten(blocked, start) {
        Some((cols, rows, flat)) => spiral_flat(
            Flat {
                cols,
                rows,
                blocked: &flat,
            },
            start,
        ),
        None => SpiralResult::default(),
    }
}

/// FCPP's `spiral_stc` on a flat grid. `start` must lie inside the grid.
pub(crate) fn spiral_flat(grid: Flat<'_>, start: (usize, usize)) -> SpiralResult {
    let mut visited = grid.blocked.to_vec();
    let start = start.1 * grid.cols + start.0;
    let mut remaining = visited.iter().filter(|v| !**v).count();
    if !visited[start] {
        remaining -= 1;
    }
    visited[start] = true;

    let mut segment = vec![start];
    remaining -= spiral(grid, &mut visited, &mut segment);
    let mut out = SpiralResult {
        visited_counter: segment.len(),
        ..SpiralResult::default()
    };
    let mut cells = segment.clone();
    let mut search = EscapeSearch::new(grid.cols * grid.rows);

    while remaining > 0 {
        // Upstream keeps only the last spiral tile and lets the search append its path, which
        // starts with that same tile again: the junction tile is listed three times in all.
        let last = *segment.last().unwrap_or(&start); // segments are never empty
        out.visited_counter = out.visited_counter.saturating_sub(1);
        let Some(path) = search.run(grid, &visited, last) else {
            out.resigned = true;
            break;
        };
        out.escapes += 1;
        segment.clear();
        segment.push(last);
        segment.extend_from_slice(&path);
        let mut again = 0;
        for &t in &segment {
            if visited[t] {
                again += 1;
            } else {
                remaining -= 1;
            }
            visited[t] = true;
        }
        out.multiple_pass_counter += again - 1; // the first tile is already counted
        remaining -= spiral(grid, &mut visited, &mut segment);
        out.visited_counter += segment.len();
        cells.extend_from_slice(&segment);
    }

    out.cells = cells.iter().map(|&i| to_cell(grid, i)).collect();
    out
}

fn to_cell(grid: Flat<'_>, index: usize) -> (usize, usize) {
    (index % grid.cols, index / grid.cols)
}

/// Extends `segment` with one spiral (FCPP `spiral`); returns the number of tiles added.
///
/// From the last tile, the first candidate is the last step turned 90° counter-clockwise (+y
/// when the segment has a single tile), then the candidates step clockwise: left, straight,
/// right, back. The first free, unvisited, in-grid neighbour is taken.
fn spiral(grid: Flat<'_>, visited: &mut [bool], segment: &mut Vec<usize>) -> usize {
    let before = segment.len();
    loop {
        let n = segment.len();
        let (x, y) = grid.xy(segment[n - 1]);
        let (mut dx, mut dy) = if n >= 2 {
            let (px, py) = grid.xy(segment[n - 2]);
            (-(y - py), x - px)
        } else {
            (0, 1)
        };
        let mut next = None;
        for _ in 0..4 {
            if let Some(i) = grid.index(x + dx, y + dy)
                && !visited[i]
            {
                next = Some(i);
                break;
            }
            (dx, dy) = (dy, -dx);
        }
        match next {
            Some(i) => {
                visited[i] = true;
                segment.push(i);
            }
            None => return segment.len() - before,
        }
    }
}

/// Reusable buffers for FCPP's escape search.
struct EscapeSearch {
    /// Generation stamp per tile: equal to `generation` when the tile is closed.
    closed: Vec<u32>,
    generation: u32,
    /// Search tree: (tile, parent node or `u32::MAX`, path cost `g`).
    nodes: Vec<(usize, u32, i32)>,
    /// Squared distance to the nearest unvisited tile, valid while `d2_ready`.
    d2: Vec<i64>,
    d2_ready: bool,
    /// Tiles scanned by ring searches in the current search.
    scanned: usize,
}

impl EscapeSearch {
    fn new(len: usize) -> Self {
        Self {
            closed: vec![0; len],
            generation: 0,
            nodes: Vec::new(),
            d2: Vec::new(),
            d2_ready: false,
            scanned: 0,
        }
    }

    /// FCPP's `a_star_to_open_space` from `init`: the path `[init, ..., goal]` to the first
    /// unvisited tile it pops, or `None` (resign) if none is reachable. The heuristic's goals
    /// are the unvisited tiles, as FCPP's `spiral_stc` passes them.
    fn run(&mut self, grid: Flat<'_>, visited: &[bool], init: usize) -> Option<Vec<usize>> {
        self.search(grid, visited, init, 0, None)
    }

    /// `a_star_to_open_space(grid, init, cost = 1, visited, goals, pathNodes)` as upstream
    /// writes it. The open list is a list of paths; each round it is sorted by the `he` of the
    /// paths' last nodes, descending, with libstdc++'s `std::sort` (not stable: ties end where
    /// that algorithm puts them), and the last path is taken: the lowest `he`. `he = cost +
    /// g_parent + d2 + i` in C `int` arithmetic (`g` steps from `init`, which starts at
    /// `init_cost`; `d2` the squared grid distance from the new tile to the nearest goal,
    /// `INT_MAX` if there is none; `i` the neighbour's index 0..4 in the order left, straight,
    /// right, back of the path's last step, or +y, +x, -y, -x from `init`). Tiles are closed
    /// when a path first reaches them. `goals` are the unvisited tiles unless given.
    fn search(
        &mut self,
        grid: Flat<'_>,
        visited: &[bool],
        init: usize,
        init_cost: i32,
        goals: Option<&[(i64, i64)]>,
    ) -> Option<Vec<usize>> {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.closed.fill(0);
            self.generation = 1;
        }
        let generation = self.generation;
        self.d2_ready = false;
        self.scanned = 0;
        self.nodes.clear();
        self.nodes.push((init, u32::MAX, init_cost));
        self.closed[init] = generation;
        // The open paths, by their last node: (he, node).
        let mut open: Vec<(i32, u32)> = vec![(0, 0)];
        loop {
            super::stdsort::sort(&mut open, |a, b| a.0 > b.0);
            let (_, node) = open.pop()?;
            let (tile, parent, g) = self.nodes[node as usize];
            if !visited[tile] {
                return Some(self.path_to(node));
            }
            let (x, y) = grid.xy(tile);
            let (mut dx, mut dy) = if parent == u32::MAX {
                (0, 1)
            } else {
                let (px, py) = grid.xy(self.nodes[parent as usize].0);
                (-(y - py), x - px)
            };
            for i in 0..4 {
                if let Some(t) = grid.index(x + dx, y + dy)
                    && self.closed[t] != generation
                    && !grid.blocked[t]
                {
                    self.closed[t] = generation;
                    let d2 = match goals {
                        None => self.d2_min(grid, visited, t),
                        Some(goals) => nearest_squared(grid.xy(t), goals),
                    };
                    // C int: wraps where upstream's signed overflow would (no goal: INT_MAX).
                    let d2 = i32::try_from(d2).unwrap_or(i32::MAX);
                    let he = 1i32.wrapping_add(g).wrapping_add(d2).wrapping_add(i);
                    self.nodes.push((t, node, g + 1));
                    // Node count is bounded by the tile count, far below u32::MAX.
                    open.push((he, (self.nodes.len() - 1) as u32));
                }
                (dx, dy) = (dy, -dx);
            }
        }
    }

    /// Squared grid distance from `tile` to the nearest unvisited tile: the number upstream
    /// finds by scanning every unvisited tile. We scan square rings around the tile instead
    /// (cheap when open space is near, the common case), and once a search has scanned more
    /// than twice the grid, switch to an exact distance transform for the rest of it, so a
    /// search costs O(tiles) at worst.
    fn d2_min(&mut self, grid: Flat<'_>, visited: &[bool], tile: usize) -> i64 {
        if !self.d2_ready && self.scanned > 2 * visited.len() {
            squared_distance_to_unvisited(grid, visited, &mut self.d2);
            self.d2_ready = true;
        }
        if self.d2_ready {
            return self.d2[tile];
        }
        let (x, y) = grid.xy(tile);
        let (cols, rows) = (grid.cols as i64, grid.rows as i64);
        let mut best = i64::MAX;
        let mut scanned = 0;
        let mut check = |cx: i64, cy: i64, best: &mut i64| {
            if let Some(i) = grid.index(cx, cy) {
                scanned += 1;
                if !visited[i] {
                    *best = (*best).min((cx - x).pow(2) + (cy - y).pow(2));
                }
            }
        };
        let max_r = cols.max(rows);
        let mut r = 0i64;
        while r <= max_r {
            if r == 0 {
                check(x, y, &mut best);
            } else {
                for cx in (x - r).max(0)..=(x + r).min(cols - 1) {
                    check(cx, y - r, &mut best);
                    check(cx, y + r, &mut best);
                }
                for cy in (y - r + 1).max(0)..=(y + r - 1).min(rows - 1) {
                    check(x - r, cy, &mut best);
                    check(x + r, cy, &mut best);
                }
            }
            // Every tile on a farther ring is at least (r + 1)^2 away.
            if best <= (r + 1) * (r + 1) {
                break;
            }
            r += 1;
        }
        self.scanned += scanned;
        best
    }

    fn path_to(&self, mut node: u32) -> Vec<usize> {
        let mut path = Vec::new();
        while node != u32::MAX {
            let (tile, parent, _) = self.nodes[node as usize];
            path.push(tile);
            node = parent;
        }
        path.reverse();
        path
    }
}

/// Squared grid distance from `(x, y)` to the nearest of `goals` (`i64::MAX` if there is none):
/// FCPP's `distanceToClosestPoint`.
fn nearest_squared((x, y): (i64, i64), goals: &[(i64, i64)]) -> i64 {
    goals
        .iter()
        .map(|&(gx, gy)| (gx - x).pow(2) + (gy - y).pow(2))
        .min()
        .unwrap_or(i64::MAX)
}

/// Squared Euclidean grid distance from every tile to the nearest unvisited tile (`visited`
/// already includes the blocked tiles, as upstream's goal list does); `i64::MAX / 4` where
/// there is none.
fn squared_distance_to_unvisited(grid: Flat<'_>, visited: &[bool], out: &mut Vec<i64>) {
    crate::raster::squared_distance(grid.cols, grid.rows, |i| !visited[i], out);
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn grid(cols: usize, rows: usize, blocked: &[(usize, usize)]) -> Vec<Vec<bool>> {
        let mut g = vec![vec![false; cols]; rows];
        for &(x, y) in blocked {
            g[y][x] = true;
        }
        g
    }

    /// FCPP's `a_star_to_open_space(grid, start, 1, visited, goals, pathNodes)` on row-major
    /// test grids (`[y][x]`, true = blocked or visited), with the start cost 1 that upstream's
    /// tests give: (resign, path).
    fn a_star(
        grid: &[Vec<bool>],
        visited: &[Vec<bool>],
        start: (usize, usize),
        goals: &[(i64, i64)],
    ) -> (bool, Vec<(usize, usize)>) {
        let (cols, rows) = (grid[0].len(), grid.len());
        let blocked: Vec<bool> = grid.iter().flatten().copied().collect();
        let seen: Vec<bool> = visited.iter().flatten().copied().collect();
        let flat = Flat {
            cols,
            rows,
            blocked: &blocked,
        };
        let mut search = EscapeSearch::new(cols * rows);
        match search.search(flat, &seen, start.1 * cols + start.0, 1, Some(goals)) {
            Some(path) => (false, path.iter().map(|&i| (i % cols, i / cols)).collect()),
            // Upstream leaves the start as the only node of a resigned search.
            None => (true, vec![start]),
        }
    }

    /// Upstream's `map_2_goals(grid, true)`: the true cells, row by row.
    fn true_cells(grid: &[Vec<bool>]) -> Vec<(i64, i64)> {
        let mut out = Vec::new();
        for (y, row) in grid.iter().enumerate() {
            for (x, &v) in row.iter().enumerate() {
                if v {
                    out.push((x as i64, y as i64));
                }
            }
        }
        out
    }

    // Upstream's direct tests of the escape search (test/src/test_common.cpp), map for map.
    // Their goals are `map_2_goals(grid, true)` (the obstacles) or a list of their own.

    #[test]
    fn a_star_on_an_empty_map_steps_to_the_next_cell() {
        let grid = grid(1, 4, &[]);
        let visited = super::tests::grid(1, 4, &[(0, 0)]);
        let (resign, path) = a_star(&grid, &visited, (0, 0), &[(0, 3)]);
        assert!(!resign);
        assert_eq!(path, [(0, 0), (0, 1)]);
    }

    #[test]
    fn a_star_passes_a_single_visited_cell() {
        let grid = grid(1, 4, &[]);
        let visited = super::tests::grid(1, 4, &[(0, 0), (0, 1)]);
        let (resign, path) = a_star(&grid, &visited, (0, 0), &true_cells(&grid));
        assert!(!resign);
        assert_eq!(path, [(0, 0), (0, 1), (0, 2)]);
    }

    #[test]
    fn a_star_leaves_a_visited_block_in_three_nodes() {
        let grid = grid(4, 4, &[]);
        let visited = super::tests::grid(4, 4, &[(0, 0), (0, 1), (1, 0), (1, 1)]);
        let (resign, path) = a_star(&grid, &visited, (0, 0), &true_cells(&grid));
        assert!(!resign);
        assert_eq!(path.len(), 3);
    }

    /// The maze of upstream's maze tests: walls at rows 1 and 3, the corridor visited.
    fn maze(hole: bool) -> (Vec<Vec<bool>>, Vec<Vec<bool>>) {
        let mut walls = vec![(0, 1), (1, 1), (2, 1), (0, 3), (1, 3), (2, 3)];
        if !hole {
            walls.push((3, 3));
        }
        let visited = [
            (0, 0),
            (1, 0),
            (2, 0),
            (3, 0),
            (3, 1),
            (3, 2),
            (2, 2),
            (1, 2),
        ];
        (grid(4, 4, &walls), super::tests::grid(4, 4, &visited))
    }

    #[test]
    fn a_star_runs_the_maze_to_its_one_open_cell() {
        let (grid, visited) = maze(false);
        let (resign, path) = a_star(&grid, &visited, (0, 0), &true_cells(&grid));
        assert!(!resign);
        assert_eq!(path.len(), 9);
        assert_eq!(path.last(), Some(&(0, 2)));
    }

    #[test]
    fn a_star_takes_the_nearer_hole_of_the_maze() {
        let (grid, visited) = maze(true);
        let (resign, path) = a_star(&grid, &visited, (0, 0), &true_cells(&grid));
        assert!(!resign);
        assert_eq!(path.len(), 7);
        assert_eq!(path.last(), Some(&(3, 3)));
    }

    #[test]
    fn a_star_resigns_on_a_blocked_map_keeping_only_the_start() {
        let grid = grid(4, 4, &[(0, 1), (1, 0), (1, 1)]);
        let visited = super::tests::grid(4, 4, &[(0, 0)]);
        let (resign, path) = a_star(&grid, &visited, (0, 0), &true_cells(&grid));
        assert!(resign);
        assert_eq!(path, [(0, 0)]);
    }

    #[test]
    fn escape_ties_resolve_as_upstreams_build_does() {
        // A random 12 x 17 map on which the escape search meets more than 16 open paths
        // with equal he: the cell sequence and counters upstream's spiral_stc gives when built
        // with g++ 12 (libstdc++). With a stable sort of the open list it differs.
        const MAP: [&str; 17] = [
            ".#........#.",
            "........#...",
            "..#.#.......",
            "...##...##.#",
            "..#....#....",
            ".....#...###",
            "..........#.",
            ".#.#...#...#",
            "#...#.##..##",
            "...#.##..##.",
            "##..#.....##",
            ".#.#.##.....",
            "....#......#",
            ".........##.",
            ".#.###...#..",
            ".#........#.",
            "..#.#.#....#",
        ];
        const SEQUENCE: &str = "\
            5,13 5,14 5,15 4,15 3,15 3,14 3,14 3,14 3,15 2,15 1,15 1,14 1,13 2,13 2,13 2,13 \
            1,13 1,12 1,11 2,11 3,11 3,12 4,12 5,12 6,12 6,13 6,14 6,15 6,16 5,16 4,16 3,16 \
            2,16 2,16 2,16 2,15 1,15 0,15 0,14 0,13 0,12 0,11 0,10 1,10 2,10 3,10 4,10 4,11 \
            4,11 4,11 4,10 5,10 6,10 6,11 7,11 8,11 8,12 9,12 10,12 10,13 10,14 9,14 8,14 \
            7,14 7,13 7,13 7,13 7,14 7,15 7,16 8,16 9,16 9,15 10,15 11,15 11,16 11,16 11,16 \
            11,15 11,14 11,14 11,14 10,14 10,13 10,12 11,12 11,12 11,12 10,12 9,12 8,12 8,11 \
            8,10 9,10 9,9 10,9 10,9 10,9 9,9 9,8 8,8 8,7 8,6 9,6 9,5 10,5 11,5 11,5 11,5 \
            10,5 10,4 9,4 8,4 8,3 8,2 8,1 9,1 9,0 10,0 10,0 10,0 9,0 8,0 7,0 7,1 6,1 5,1 5,0 \
            5,0 5,0 5,1 4,1 3,1 3,0 3,0 3,0 3,1 2,1 2,2 2,3 1,3 0,3 0,2 0,1 0,0 1,0 1,0 1,0 \
            0,0 0,1 0,2 0,3 0,4 0,5 0,5 0,5 0,4 1,4 2,4 2,5 2,6 2,7 1,7 0,7 0,7 0,7 1,7 1,8 \
            2,8 2,9 2,9 2,9 2,8 3,8 3,8 3,8 2,8 2,7 2,6 3,6 3,6 3,6 2,6 2,5 2,4 3,4 3,3 4,3 \
            5,3 5,4 6,4 7,4 7,5 7,6 6,6 5,6 5,6 5,6 6,6 7,6 7,7 7,7 7,7 7,6 7,5 7,4 7,3 7,2 \
            6,2 6,3 6,3 6,3 6,4 7,4 7,5 8,5 8,5 8,5 8,6 8,7 8,8 8,9 8,9 8,9 8,10 7,10 7,10 \
            7,10 6,10 6,9 5,9 5,8 5,8 5,8 5,9 4,9 4,9 4,9 4,10 3,10 2,10 1,10 0,10 0,9 0,9 \
            0,9 0,10 0,11 0,12 0,13 0,14 0,15 0,16";
        let g: Vec<Vec<bool>> = MAP
            .iter()
            .rev()
            .map(|r| r.bytes().map(|b| b == b'#').collect())
            .collect();
        let expected: Vec<(usize, usize)> = SEQUENCE
            .split_whitespace()
            .map(|c| {
                let (x, y) = c.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect();
        let got = spiral_stc(&g, (5, 13));
        assert_eq!(got.cells, expected);
        assert_eq!((got.multiple_pass_counter, got.visited_counter), (85, 224));
    }

    /// Tiny deterministic xorshift64* generator.
    pub(crate) struct XorShift(pub u64);
    impl XorShift {
        pub(crate) fn next(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
        }
        pub(crate) fn below(&mut self, n: usize) -> usize {
            (self.next() % n as u64) as usize
        }
    }

    /// A random grid of size 1..=100 x 1..=100 with 20 % of the cells drawn as obstacles (as
    /// upstream's `randomFillTestGrid`) and a random free start.
    pub(crate) fn random_case(rng: &mut XorShift) -> (Vec<Vec<bool>>, (usize, usize)) {
        let cols = 1 + rng.below(100);
        let rows = 1 + rng.below(100);
        let mut g = vec![vec![false; cols]; rows];
        for _ in 0..(cols * rows) / 5 {
            let (x, y) = (rng.below(cols), rng.below(rows));
            g[y][x] = true;
        }
        // Keep at least one free cell.
        let (x, y) = (rng.below(cols), rng.below(rows));
        g[y][x] = false;
        loop {
            let (x, y) = (rng.below(cols), rng.below(rows));
            if !g[y][x] {
                return (g, (x, y));
            }
        }
    }

    /// Cells reachable from `start` by a 4-connected flood fill over free cells.
    pub(crate) fn flood_fill(g: &[Vec<bool>], start: (usize, usize)) -> Vec<(usize, usize)> {
        let (rows, cols) = (g.len(), g[0].len());
        let mut seen = vec![vec![false; cols]; rows];
        let mut stack = vec![start];
        seen[start.1][start.0] = true;
        let mut out = Vec::new();
        while let Some((x, y)) = stack.pop() {
            out.push((x, y));
            let mut push = |nx: usize, ny: usize| {
                if nx < cols && ny < rows && !g[ny][nx] && !seen[ny][nx] {
                    seen[ny][nx] = true;
                    stack.push((nx, ny));
                }
            };
            push(x + 1, y);
            push(x, y + 1);
            if x > 0 {
                push(x - 1, y);
            }
            if y > 0 {
                push(x, y - 1);
            }
        }
        out.sort_unstable();
        out
    }

    pub(crate) fn assert_steps_are_adjacent(cells: &[(usize, usize)]) {
        for w in cells.windows(2) {
            let d = w[0].0.abs_diff(w[1].0) + w[0].1.abs_diff(w[1].1);
            assert!(d <= 1, "jump {:?} -> {:?}", w[0], w[1]);
        }
    }

    #[test]
    fn empty_4x4_map_gives_16_entries() {
        let r = spiral_stc(&grid(4, 4, &[]), (0, 0));
        assert_eq!(r.cells.len(), 16);
        assert_eq!(r.unique_cells(), 16);
        assert!(!r.resigned);
        assert_eq!(r.escapes, 0);
    }

    #[test]
    fn first_spiral_goes_up_then_clockwise_inwards() {
        let r = spiral_stc(&grid(3, 3, &[]), (0, 0));
        let expected = [
            (0, 0),
            (0, 1),
            (0, 2),
            (1, 2),
            (2, 2),
            (2, 1),
            (2, 0),
            (1, 0),
            (1, 1),
        ];
        assert_eq!(r.cells, expected);
    }

    #[test]
    fn one_obstacle_leaves_15_unique_cells() {
        let r = spiral_stc(&grid(4, 4, &[(2, 2)]), (0, 0));
        assert_eq!(r.unique_cells(), 15);
    }

    #[test]
    fn two_obstacles_leave_14_unique_cells() {
        let r = spiral_stc(&grid(4, 4, &[(2, 2), (3, 3)]), (0, 0));
        assert_eq!(r.unique_cells(), 14);
    }

    #[test]
    fn half_blocked_map_covers_8_cells_and_resigns() {
        let r = spiral_stc(&grid(4, 4, &[(2, 0), (2, 1), (2, 2), (2, 3)]), (0, 0));
        assert_eq!(r.unique_cells(), 8);
        assert!(r.resigned);
    }

    #[test]
    fn wall_with_gap_covers_13_cells() {
        let r = spiral_stc(&grid(4, 4, &[(2, 0), (2, 1), (2, 2)]), (0, 0));
        assert_eq!(r.unique_cells(), 13);
        assert!(!r.resigned);
    }

    #[test]
    fn dead_end_1_covers_14_cells() {
        let r = spiral_stc(&grid(4, 4, &[(2, 0), (1, 1)]), (1, 2));
        assert_eq!(r.unique_cells(), 14);
    }

    #[test]
    fn dead_end_1_with_top_row_covers_14_cells() {
        let blocked = [(0, 0), (1, 0), (2, 0), (3, 0), (2, 1), (1, 2)];
        let r = spiral_stc(&grid(4, 5, &blocked), (1, 3));
        assert_eq!(r.unique_cells(), 14);
    }

    #[test]
    fn dead_end_2_covers_14_cells() {
        let r = spiral_stc(&grid(4, 4, &[(0, 0), (1, 1)]), (3, 0));
        assert_eq!(r.unique_cells(), 14);
    }

    #[test]
    fn dead_end_3_covers_48_cells() {
        let blocked = [(6, 0), (0, 1), (2, 1), (4, 1), (5, 1), (4, 2)];
        let r = spiral_stc(&grid(9, 6, &blocked), (5, 2));
        assert_eq!(r.unique_cells(), 48);
    }

    #[test]
    fn dead_end_3_with_top_row_covers_50_cells() {
        let mut blocked: Vec<(usize, usize)> = (0..7).map(|x| (x, 0)).collect();
        blocked.extend([(6, 1), (0, 2), (2, 2), (4, 2), (5, 2), (4, 3)]);
        let r = spiral_stc(&grid(9, 7, &blocked), (5, 3));
        assert_eq!(r.unique_cells(), 50);
    }

    #[test]
    fn escape_junction_tile_appears_three_times() {
        // Wall with a gap: the first spiral ends in a dead end and must escape.
        let r = spiral_stc(&grid(4, 4, &[(2, 0), (2, 1), (2, 2)]), (0, 0));
        assert!(r.escapes >= 1);
        let triple = r.cells.windows(3).any(|w| w[0] == w[1] && w[1] == w[2]);
        assert!(triple, "{:?}", r.cells);
        assert_steps_are_adjacent(&r.cells);
    }

    #[test]
    fn wall_with_gap_sequence_matches_hand_traced_upstream() {
        // Traced by hand through upstream's spiral and a_star_to_open_space: the spiral ends
        // stuck at (3, 0); the escape climbs the right column (he 5, 7, 9, 6, 7, 6) to (1, 2).
        let r = spiral_stc(&grid(4, 4, &[(2, 0), (2, 1), (2, 2)]), (0, 0));
        let expected = [
            (0, 0),
            (0, 1),
            (0, 2),
            (0, 3),
            (1, 3),
            (2, 3),
            (3, 3),
            (3, 2),
            (3, 1),
            (3, 0),
            (3, 0),
            (3, 0),
            (3, 1),
            (3, 2),
            (3, 3),
            (2, 3),
            (1, 3),
            (1, 2),
            (1, 1),
            (1, 0),
        ];
        assert_eq!(r.cells, expected);
        assert_eq!(r.visited_counter, 19);
        assert_eq!(r.multiple_pass_counter, 6);
        assert_eq!(r.escapes, 1);
    }

    #[test]
    fn counters_follow_upstream_bookkeeping() {
        // No resign here: every escape succeeds.
        let r = spiral_stc(&grid(4, 4, &[(2, 0), (2, 1), (2, 2)]), (0, 0));
        // visited - multiple = unique tiles reached (FCPP's "accessible" counter).
        assert_eq!(
            r.visited_counter - r.multiple_pass_counter,
            r.unique_cells()
        );
        assert_eq!(r.visited_counter, r.cells.len() - r.escapes);
    }

    #[test]
    fn random_maps_cover_exactly_the_reachable_cells() {
        let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
        for _ in 0..8 {
            let (g, start) = random_case(&mut rng);
            let r = spiral_stc(&g, start);
            let mut unique = r.cells.clone();
            unique.sort_unstable();
            unique.dedup();
            assert_eq!(unique, flood_fill(&g, start));
            assert_steps_are_adjacent(&r.cells);
            // Upstream decrements visited_counter before a search that then resigns.
            assert_eq!(
                r.visited_counter + usize::from(r.resigned) - r.multiple_pass_counter,
                r.unique_cells()
            );
        }
    }

    #[test]
    fn distance_transform_matches_brute_force() {
        let mut rng = XorShift(7);
        for _ in 0..20 {
            let (cols, rows) = (1 + rng.below(15), 1 + rng.below(15));
            let visited: Vec<bool> = (0..cols * rows).map(|_| rng.below(4) != 0).collect();
            let flat = Flat {
                cols,
                rows,
                blocked: &visited,
            };
            let mut d2 = Vec::new();
            squared_distance_to_unvisited(flat, &visited, &mut d2);
            for (i, &got) in d2.iter().enumerate() {
                let (x, y) = flat.xy(i);
                let brute = (0..cols * rows)
                    .filter(|&j| !visited[j])
                    .map(|j| {
                        let (gx, gy) = flat.xy(j);
                        (gx - x).pow(2) + (gy - y).pow(2)
                    })
                    .min();
                if let Some(b) = brute {
                    assert_eq!(got, b);
                }
            }
        }
    }

    #[test]
    fn ring_scan_matches_distance_transform() {
        let mut rng = XorShift(11);
        for _ in 0..20 {
            let (cols, rows) = (1 + rng.below(20), 1 + rng.below(20));
            let mut visited: Vec<bool> = (0..cols * rows).map(|_| rng.below(10) != 0).collect();
            visited[rng.below(cols * rows)] = false;
            let flat = Flat {
                cols,
                rows,
                blocked: &visited,
            };
            let mut edt = Vec::new();
            squared_distance_to_unvisited(flat, &visited, &mut edt);
            let mut search = EscapeSearch::new(cols * rows);
            for (i, &want) in edt.iter().enumerate() {
                search.scanned = 0;
                assert_eq!(search.d2_min(flat, &visited, i), want);
            }
        }
    }

    #[test]
    fn out_of_grid_start_gives_empty_result() {
        assert_eq!(
            spiral_stc(&grid(2, 2, &[]), (2, 0)),
            SpiralResult::default()
        );
        assert_eq!(spiral_stc(&[], (0, 0)), SpiralResult::default());
    }
}
