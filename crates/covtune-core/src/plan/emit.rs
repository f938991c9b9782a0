//! From a tile sequence to the pose list the interpolator receives: FCPP's
//! `parsePointlist2Plan`, corner pairs, f32 headings and start prefix included.

use std::f64::consts::PI;

use super::grid::TileGrid;
use crate::geom::Pose2;

/// Distance below which the start counts as already on the first point, per axis \[m\]
/// (FCPP: `100 * FLT_EPSILON`).
pub const START_TOLERANCE: f64 = 100.0 * f32::EPSILON as f64;

/// FCPP's direction code of a step: `dx + 2 * dy` (1 +x, 2 +y, -1 -x, -2 -y, 0 none).
fn direction_code(from: (usize, usize), to: (usize, usize)) -> i64 {
    (to.0 as i64 - from.0 as i64) + 2 * (to.1 as i64 - from.1 as i64)
}

/// The heading FCPP stores for a direction code, kept in an `f32` as upstream's
/// `float orientation` is (pi/2 reads 1.5707963705062866). Code 0, or any code of a
/// non-adjacent step, keeps the previous heading.
fn heading_f32(code: i64, previous: f32) -> f32 {
    match code {
        1 => 0.0,
        2 => (PI / 2.0) as f32,
        -1 => PI as f32,
        -2 => (PI * 1.5) as f32,
        _ => previous,
    }
}

/// Turns a tile sequence into poses, as FCPP's `parsePointlist2Plan` does.
///
/// - A tile is written if it is the first, the last, or the direction code changes there; its
///   heading follows the incoming step (the first tile takes the step to the second).
/// - Each written tile after the first is preceded by the previously written tile again with
///   the new heading: every corner becomes a pure rotation.
/// - A single tile is written with heading 0.
/// - Prefix: the start pose as given; then, if the start is more than [`START_TOLERANCE`] off
///   the first point in x or y, the start facing the first point (`atan2`, f64) and the first
///   point with that heading.
///
/// An empty `cells` gives the start pose only (FCPP would read past its list).
pub fn emit_poses(cells: &[(usize, usize)], grid: &TileGrid, start: Pose2) -> Vec<Pose2> {
    let center = |c: (usize, usize)| grid.tile_center(c.0, c.1);
    let mut body: Vec<Pose2> = Vec::with_capacity(cells.len());
    match cells {
        [] => return vec![start],
        [only] => {
            let (x, y) = center(*only);
            body.push(Pose2::new(x, y, 0.0));
        }
        _ => {
            let mut heading = 0.0f32;
            let mut previous: Option<Pose2> = None;
            let last = cells.len() - 1;
            for i in 0..cells.len() {
                let incoming = if i == 0 {
                    direction_code(cells[0], cells[1])
                } else {
                    direction_code(cells[i - 1], cells[i])
                };
                let write =
                    i == 0 || i == last || direction_code(cells[i], cells[i + 1]) != incoming;
                if !write {
                    continue;
                }
                heading = heading_f32(incoming, heading);
                let (x, y) = center(cells[i]);
                let pose = Pose2::new(x, y, f64::from(heading));
                if let Some(p) = previous {
                    body.push(Pose2 { yaw: pose.yaw, ..p });
                }
                body.push(pose);
                previous = Some(pose);
            }
        }
    }
    let first = body[0];
    let (dx, dy) = (first.x - start.x, first.y - start.y);
    let mut out = Vec::with_capacity(body.len() + 3);
    out.push(start);
    if !(dy.abs() < START_TOLERANCE && dx.abs() < START_TOLERANCE) {
        let yaw = dy.atan2(dx);
        out.push(Pose2 { yaw, ..start });
        out.push(Pose2 { yaw, ..first });
    }
    out.extend(body);
    out
}

/// Removes consecutive poses with exactly equal x, y and yaw (keeps the first of each run).
pub fn drop_consecutive_duplicates(poses: &mut Vec<Pose2>) {
    poses.dedup_by(|b, a| a.x == b.x && a.y == b.y && a.yaw == b.yaw);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_grid() -> TileGrid {
        TileGrid {
            cols: 4,
            rows: 4,
            tile_size: 1.0,
            origin_x: 0.0,
            origin_y: 0.0,
            blocked: vec![false; 16],
        }
    }

    fn p(x: f64, y: f64, yaw: f64) -> Pose2 {
        Pose2::new(x, y, yaw)
    }

    #[test]
    fn l_shaped_list_gives_fcpp_structure() {
        let start = p(0.0, 0.0, 0.3);
        let cells = [(0, 0), (1, 0), (2, 0), (2, 1)];
        let got = emit_poses(&cells, &unit_grid(), start);
        let half_pi = f64::from((PI / 2.0) as f32);
        assert_eq!(half_pi, 1.5707963705062866);
        let d = (0.5f64).atan2(0.5);
        let expected = vec![
            p(0.0, 0.0, 0.3),     // start as given
            p(0.0, 0.0, d),       // turn to the first point
            p(0.5, 0.5, d),       // hop to it
            p(0.5, 0.5, 0.0),     // turn to the path heading
            p(0.5, 0.5, 0.0),     // corner-pair duplicate of P0
            p(2.5, 0.5, 0.0),     // P1 arriving
            p(2.5, 0.5, half_pi), // P1 leaving
            p(2.5, 1.5, half_pi), // P2
        ];
        assert_eq!(got, expected);
    }

    #[test]
    fn minus_y_heading_is_three_half_pi_in_f32() {
        let cells = [(0, 1), (0, 0)];
        let got = emit_poses(&cells, &unit_grid(), p(0.5, 1.5, 0.0));
        assert_eq!(
            got.last().map(|q| q.yaw),
            Some(f64::from((PI * 1.5) as f32))
        );
        // Start on the first point: only the start itself is prepended.
        assert_eq!(got.len(), 1 + 3);
        assert_eq!(got[0], p(0.5, 1.5, 0.0));
    }

    #[test]
    fn single_cell_gives_prefix_and_one_pose_with_yaw_zero() {
        let got = emit_poses(&[(1, 1)], &unit_grid(), p(1.0, 1.0, 2.0));
        let d = (0.5f64).atan2(0.5);
        assert_eq!(
            got,
            vec![
                p(1.0, 1.0, 2.0),
                p(1.0, 1.0, d),
                p(1.5, 1.5, d),
                p(1.5, 1.5, 0.0)
            ]
        );
        let on = emit_poses(&[(1, 1)], &unit_grid(), p(1.5, 1.5, 2.0));
        assert_eq!(on, vec![p(1.5, 1.5, 2.0), p(1.5, 1.5, 0.0)]);
    }

    #[test]
    fn duplicate_point_keeps_previous_heading() {
        // Junction repeat: (1,0) three times, then up.
        let cells = [(0, 0), (1, 0), (1, 0), (1, 0), (1, 1)];
        let got = emit_poses(&cells, &unit_grid(), p(0.5, 0.5, 0.0));
        let half_pi = f64::from((PI / 2.0) as f32);
        let expected = vec![
            // Start, already on the first point: no turn-and-hop prefix.
            p(0.5, 0.5, 0.0),
            // (0,0), heading of the step to (1,0).
            p(0.5, 0.5, 0.0),
            // (1,0) first entry (code 1 in, 0 out): corner pair with yaw 0.
            p(0.5, 0.5, 0.0),
            p(1.5, 0.5, 0.0),
            // (1,0) third entry (code 0 in, 2 out): written, code 0 keeps yaw 0.
            p(1.5, 0.5, 0.0),
            p(1.5, 0.5, 0.0),
            // (1,1), the last: yaw pi/2.
            p(1.5, 0.5, half_pi),
            p(1.5, 1.5, half_pi),
        ];
        assert_eq!(got, expected);
    }

    #[test]
    fn straight_run_shrinks_to_its_ends() {
        let cells = [(0, 0), (1, 0), (2, 0), (3, 0)];
        let got = emit_poses(&cells, &unit_grid(), p(0.5, 0.5, 0.0));
        assert_eq!(
            got,
            vec![
                p(0.5, 0.5, 0.0),
                p(0.5, 0.5, 0.0),
                p(0.5, 0.5, 0.0),
                p(3.5, 0.5, 0.0)
            ]
        );
    }

    #[test]
    fn dropping_duplicates_removes_only_exact_repeats() {
        let mut poses = vec![
            p(0.0, 0.0, 0.0),
            p(0.0, 0.0, 0.0),
            p(0.0, 0.0, 1.0),
            p(0.0, 0.0, 0.0),
        ];
        drop_consecutive_duplicates(&mut poses);
        assert_eq!(
            poses,
            vec![p(0.0, 0.0, 0.0), p(0.0, 0.0, 1.0), p(0.0, 0.0, 0.0)]
        );
    }

    #[test]
    fn empty_list_gives_start_only() {
        assert_eq!(
            emit_poses(&[], &unit_grid(), p(1.0, 2.0, 3.0)),
            vec![p(1.0, 2.0, 3.0)]
        );
    }
}
