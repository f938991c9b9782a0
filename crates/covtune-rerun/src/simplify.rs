//! Polyline simplification for the live trail: the Ramer–Douglas–Peucker algorithm keeps the
//! fewest vertices that leave every dropped vertex within a tolerance of the line drawn.

/// How far the live trail may lie from the driven path \[m\] ([`MapHistory::Latest`]): far
/// less than the thin line is wide at any zoom that shows a lane's length, so a straight lane
/// of 1 400 vertices is drawn with a handful.
///
/// [`MapHistory::Latest`]: crate::MapHistory::Latest
pub const TRAIL_TOLERANCE_M: f32 = 0.005;

/// The vertices of `strip` that Ramer–Douglas–Peucker keeps for `tolerance` \[m\]: the first and
/// the last, and recursively the farthest from the chord between two kept vertices while it is
/// farther than `tolerance`. Every vertex dropped lies within `tolerance` of the segment
/// between the kept vertices around it.
pub fn simplify(strip: &[[f32; 2]], tolerance: f32) -> Vec<[f32; 2]> {
    if strip.len() <= 2 {
        return strip.to_vec();
    }
    let mut keep = vec![false; strip.len()];
    keep[0] = true;
    keep[strip.len() - 1] = true;
    let mut spans = vec![(0, strip.len() - 1)];
    while let Some((a, b)) = spans.pop() {
        let farthest = (a + 1..b)
            .map(|k| (k, distance_to_segment(strip[k], strip[a], strip[b])))
            .max_by(|p, q| p.1.total_cmp(&q.1));
        if let Some((k, d)) = farthest
            && d > tolerance
        {
            keep[k] = true;
            spans.push((a, k));
            spans.push((k, b));
        }
    }
    strip
        .iter()
        .zip(keep)
        .filter_map(|(&v, kept)| kept.then_some(v))
        .collect()
}

/// Distance of `p` from the segment `a`-`b` (from `a` if they coincide).
fn distance_to_segment(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let (px, py) = (p[0] - a[0], p[1] - a[1]);
    let length2 = dx * dx + dy * dy;
    let s = if length2 > 0.0 {
        ((px * dx + py * dy) / length2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (px - s * dx).hypot(py - s * dy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_straight_lane_with_wobble_below_the_tolerance_keeps_its_ends() {
        // 1 m along x in 2 cm steps, wobbling +-2 mm across it (so within 4 mm of any chord).
        let lane: Vec<[f32; 2]> = (0..=50)
            .map(|k| [k as f32 * 0.02, 0.002 * (k as f32 * 1.3).sin()])
            .collect();
        assert_eq!(simplify(&lane, 0.005), [lane[0], lane[50]]);
    }

    #[test]
    fn a_corner_is_kept_and_the_legs_are_not() {
        // An L: 1 m along x, then 1 m along y, in 5 cm steps.
        let mut l: Vec<[f32; 2]> = (0..=20).map(|k| [k as f32 * 0.05, 0.0]).collect();
        l.extend((1..=20).map(|k| [1.0, k as f32 * 0.05]));
        assert_eq!(simplify(&l, 0.005), [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]);
    }

    #[test]
    fn every_dropped_vertex_lies_within_the_tolerance_of_the_line_kept() {
        // Random walks of several lengths, deterministic (a small LCG).
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 33) as f32 / (1u64 << 31) as f32) - 0.5
        };
        for n in [3, 10, 100, 500] {
            let mut p = [0.0f32, 0.0];
            let walk: Vec<[f32; 2]> = (0..n)
                .map(|_| {
                    p = [p[0] + 0.02 + 0.01 * next(), p[1] + 0.02 * next()];
                    p
                })
                .collect();
            for tolerance in [0.001, 0.005, 0.05] {
                let kept = simplify(&walk, tolerance);
                assert_eq!(kept.first(), walk.first());
                assert_eq!(kept.last(), walk.last());
                // Kept vertices are a subsequence of the walk; each dropped one lies within the
                // tolerance of the segment between the kept ones around it.
                let mut k = 0;
                for pair in kept.windows(2) {
                    assert_eq!(walk[k], pair[0]);
                    k += 1;
                    while walk[k] != pair[1] {
                        let d = distance_to_segment(walk[k], pair[0], pair[1]);
                        assert!(d <= tolerance, "n {n}, tolerance {tolerance}: {d}");
                        k += 1;
                    }
                }
                assert!(kept.len() <= walk.len());
            }
            // A tolerance of zero drops only vertices exactly on the line (none of these).
            assert_eq!(simplify(&walk, 0.0), walk);
        }
    }

    #[test]
    fn distance_to_a_segment_is_to_its_nearest_point_ends_included() {
        let (a, b) = ([0.0, 0.0], [2.0, 0.0]);
        assert_eq!(distance_to_segment([1.0, 0.5], a, b), 0.5);
        assert_eq!(distance_to_segment([3.0, 0.0], a, b), 1.0);
        assert_eq!(distance_to_segment([-3.0, 4.0], a, b), 5.0);
        assert_eq!(distance_to_segment([3.0, 4.0], a, a), 5.0);
    }
}
