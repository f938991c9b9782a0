//! The exact squared Euclidean distance transform of a grid: the escape search's heuristic and
//! the floor-coverage metric both measure distances to sets of cells with it.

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
    // Pass 1: distance along each column to the nearest goal in that column.
    let mut col_d2 = vec![big; cols * rows];
    for x in 0..cols {
        let mut last: Option<usize> = None;
        for y in 0..rows {
            if is_target(y * cols + x) {
                last = Some(y);
            }
            if let Some(l) = last {
                col_d2[y * cols + x] = ((y - l) as f64).powi(2);
            }
        }
        last = None;
        for y in (0..rows).rev() {
            if is_target(y * cols + x) {
                last = Some(y);
            }
            if let Some(l) = last {
                let d2 = ((l - y) as f64).powi(2);
                if d2 < col_d2[y * cols + x] {
                    col_d2[y * cols + x] = d2;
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
