//! Operations on row-major grids of cells (index `y * cols + x`), shared by the planner and the
//! metrics: the exact squared Euclidean distance transform (the escape search's heuristic, the
//! floor coverage's erosion and growth) and the 4-connected flood fill (the planner's reachable
//! tiles, the floor and plan areas of the coverage metrics).

/// The cells 4-connected to `start` through cells where `passable` holds (`start` included if
/// it is passable; nothing otherwise), on a `cols` x `rows` grid.
pub(crate) fn flood_fill(
    cols: usize,
    rows: usize,
    start: usize,
    passable: impl Fn(usize) -> bool,
) -> Vec<bool> {
    let mut reached = vec![false; cols * rows];
    if start >= cols * rows || !passable(start) {
        return reached;
    }
    reached[start] = true;
    let mut stack = vec![start];
    while let Some(k) = stack.pop() {
        let (x, y) = (k % cols, k / cols);
        let neighbours = [
            (x > 0).then(|| k - 1),
            (x + 1 < cols).then_some(k + 1),
            (y > 0).then(|| k - cols),
            (y + 1 < rows).then_some(k + cols),
        ];
        for n in neighbours.into_iter().flatten() {
            if !reached[n] && passable(n) {
                reached[n] = true;
                stack.push(n);
            }
        }
    }
    reached
}

/// Squared Euclidean distance, in cells, from every cell of a `cols` x `rows` grid (row-major)
/// to the nearest cell where `is_target` holds, by the two-pass exact transform of Felzenszwalb
/// and Huttenlocher, into `out`. Cells with no target at all get `i64::MAX / 4`.
pub(crate) fn squared_distance(
    cols: usize,
    rows: usize,
    is_target: impl Fn(usize) -> bool,
    out: &mut Vec<i64>,
) {
    // Stands in for "no goal in this column": larger than any real squared distance on the
    // grid, yet small enough that all the arithmetic below stays exact in f64.
    let big = 4.0 * ((cols + rows) as f64).powi(2) + 1.0;
    let target: Vec<bool> = (0..cols * rows).map(is_target).collect();
    // Pass 1: distance along each column to the nearest goal in that column, row by row (down,
    // then up) with each column's nearest goal so far.
    let mut col_d2 = vec![big; cols * rows];
    let mut nearest: Vec<Option<usize>> = vec![None; cols];
    for down in [true, false] {
        nearest.fill(None);
        let ys: Box<dyn Iterator<Item = usize>> = if down {
            Box::new(0..rows)
        } else {
            Box::new((0..rows).rev())
        };
        for y in ys {
            let row = y * cols..(y + 1) * cols;
            for ((n, &t), d2) in nearest
                .iter_mut()
                .zip(&target[row.clone()])
                .zip(&mut col_d2[row])
            {
                if t {
                    *n = Some(y);
                }
                if let Some(l) = *n {
                    let d = (y.abs_diff(l) as f64).powi(2);
                    if d < *d2 {
                        *d2 = d;
                    }
                }
            }
        }
    }
    // Pass 2: lower envelope of the parabolas `(x - p)^2 + f(p)` along each row.
    out.clear();
    out.resize(cols * rows, i64::MAX / 4);
    let mut v = vec![0usize; cols];
    let mut z = vec![0.0f64; cols + 1];
    for y in 0..rows {
        let f = &col_d2[y * cols..(y + 1) * cols];
        let intersect = |q: usize, p: usize| {
            ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q - p) as f64)
        };
        let mut k = 0usize;
        v[0] = 0;
        z[0] = f64::NEG_INFINITY;
        z[1] = f64::INFINITY;
        for q in 1..cols {
            let mut s = intersect(q, v[k]);
            // z[0] is -inf, so this stops at k = 0 at the latest.
            while s <= z[k] {
                k -= 1;
                s = intersect(q, v[k]);
            }
            k += 1;
            v[k] = q;
            z[k] = s;
            z[k + 1] = f64::INFINITY;
        }
        k = 0;
        for q in 0..cols {
            while z[k + 1] < q as f64 {
                k += 1;
            }
            let p = v[k];
            let val = (q as f64 - p as f64).powi(2) + f[p];
            if val < big {
                // Exact: small integers.
                out[y * cols + q] = val as i64;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flood_fill_reaches_the_4_connected_passable_cells_only() {
        // 4 x 3, a wall in column 2 but for its top cell; a diagonal-only cell at (0, 2)
        // is cut off by (0, 1) and (1, 2).
        //   y=2: . # . .      (1, 2) blocked
        //   y=1: # . # .
        //   y=0: . . # .
        let blocked = [(2, 0), (0, 1), (2, 1), (1, 2)];
        let passable = |k: usize| !blocked.contains(&(k % 4, k / 4));
        let reached = flood_fill(4, 3, 0, passable);
        let got: Vec<(usize, usize)> = (0..12)
            .filter(|&k| reached[k])
            .map(|k| (k % 4, k / 4))
            .collect();
        assert_eq!(got, [(0, 0), (1, 0), (1, 1)]);
        let right = flood_fill(4, 3, 3, passable);
        assert_eq!(right.iter().filter(|&&r| r).count(), 4, "{right:?}");
        assert!(
            flood_fill(4, 3, 4, passable).iter().all(|&r| !r),
            "blocked start"
        );
    }

    #[test]
    fn distances_are_exact_squares_to_the_nearest_target() {
        // 5 x 3, targets at (0, 0) and (4, 2).
        let targets = [0, 14];
        let mut out = Vec::new();
        squared_distance(5, 3, |i| targets.contains(&i), &mut out);
        let expected = [0, 1, 4, 5, 4, 1, 2, 5, 2, 1, 4, 5, 4, 1, 0];
        assert_eq!(out, expected);
    }

    #[test]
    fn no_target_gives_the_sentinel() {
        let mut out = Vec::new();
        squared_distance(3, 2, |_| false, &mut out);
        assert!(out.iter().all(|&d| d == i64::MAX / 4));
    }
}
