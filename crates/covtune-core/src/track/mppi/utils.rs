//! Nav2 MPPI's `tools/utils.hpp`: angles in single precision, the path helpers the critics
//! share, and the Savitzky-Golay filter of the control sequence.

use crate::costmap::{Costmap, INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION};
use crate::geom::normalize_angle;

/// Nav2's `M_PIF` \[rad\].
pub const PI_F: f32 = std::f32::consts::PI;
/// Nav2's `M_PIF_2` \[rad\].
pub const FRAC_PI_2_F: f32 = std::f32::consts::FRAC_PI_2;

/// `utils::normalize_angles` on one angle: `fmod(a + pi, 2 pi)` in single precision, shifted
/// back by pi, into [-pi, pi) \[rad\] (a remainder of exactly 0 gives -pi, unlike
/// `angles::normalize_angle`).
pub fn normalize_angle_f32(angle: f32) -> f32 {
    // Rust's `%` on floats is C's fmodf.
    let remainder = (angle + PI_F) % (2.0 * PI_F);
    if remainder < 0.0 {
        remainder + PI_F
    } else {
        remainder - PI_F
    }
}

/// `utils::shortest_angular_distance(from, to)`: `normalize_angles(to - from)` \[rad\].
pub fn shortest_angular_distance_f32(from: f32, to: f32) -> f32 {
    normalize_angle_f32(to - from)
}

/// `angles::shortest_angular_distance` in double precision, as Nav2 calls it on floats.
fn shortest_angular_distance(from: f64, to: f64) -> f64 {
    normalize_angle(to - from)
}

/// `utils::posePointAngle(pose, x, y, forward_preference)`: the angle between the pose's
/// heading and the direction from the pose to the point (the smaller of the heading's and its
/// reverse's when `forward_preference` is false) \[rad\].
pub fn pose_point_angle(pose: (f32, f32, f32), x: f32, y: f32, forward_preference: bool) -> f32 {
    let (px, py, yaw) = pose;
    let to_point = (y - py).atan2(x - px);
    let d = shortest_angular_distance(f64::from(to_point), f64::from(yaw)).abs();
    if forward_preference {
        return d as f32;
    }
    let reverse = normalize_angle(f64::from(yaw + PI_F));
    d.min(shortest_angular_distance(f64::from(to_point), reverse).abs()) as f32
}

/// `utils::posePointAngle(pose, x, y, point_yaw)`: as [`pose_point_angle`], the direction
/// to the point reversed when it points against the point's own yaw by more than pi/2 \[rad\].
pub fn pose_point_angle_oriented(pose: (f32, f32, f32), x: f32, y: f32, point_yaw: f32) -> f32 {
    let (px, py, yaw) = pose;
    let mut to_point = (y - py).atan2(x - px);
    if shortest_angular_distance(f64::from(to_point), f64::from(point_yaw)).abs()
        > f64::from(FRAC_PI_2_F)
    {
        to_point = normalize_angle(f64::from(to_point + PI_F)) as f32;
    }
    shortest_angular_distance(f64::from(to_point), f64::from(yaw)).abs() as f32
}

/// `utils::normalize_yaws_between_points(last_yaw, yaw_between_points)`: the direction
/// reversed when it is more than pi/2 from the trajectory's last yaw \[rad\].
pub fn normalize_yaw_between_points(last_yaw: f32, yaw_between_points: f32) -> f32 {
    if shortest_angular_distance_f32(last_yaw, yaw_between_points).abs() < FRAC_PI_2_F {
        yaw_between_points
    } else {
        normalize_angle(f64::from(yaw_between_points + PI_F)) as f32
    }
}

/// `utils::normalize_yaws_between_points(goal_yaw, yaw_between_points)`: the direction
/// reversed when it is more than pi/2 from the goal's yaw \[rad\].
pub fn normalize_yaw_to_goal(goal_yaw: f32, yaw_between_points: f32) -> f32 {
    if normalize_angle(f64::from(yaw_between_points - goal_yaw)).abs() < f64::from(FRAC_PI_2_F) {
        yaw_between_points
    } else {
        normalize_angle(f64::from(yaw_between_points + PI_F)) as f32
    }
}

/// `utils::withinPositionGoalTolerance(float tolerance, robot, goal)`: the robot strictly
/// closer than `tolerance` \[m\] to the goal (the squares compared, the distance in double
/// precision, the tolerance squared in single).
pub fn within_position_goal_tolerance(tolerance: f32, robot: (f64, f64), goal: (f64, f64)) -> bool {
    let dist_sq = (goal.0 - robot.0).powi(2) + (goal.1 - robot.1).powi(2);
    dist_sq < f64::from(tolerance * tolerance)
}

/// `utils::findClosestPathPt`: in the increasing `vec` of integrated path distances, the index
/// from `init` on whose distance is nearest `dist` (the earlier one on a tie, the last one if
/// none exceeds `dist`).
pub fn find_closest_path_pt(vec: &[f32], dist: f32, init: usize) -> usize {
    let mut dist_im1 = if init != 0 { vec[init] } else { 0.0 };
    for (i, &dist_i) in vec.iter().enumerate().skip(init + 1) {
        if dist_i > dist {
            if i > 0 && dist - dist_im1 < dist_i - dist {
                return i - 1;
            }
            return i;
        }
        dist_im1 = dist_i;
    }
    vec.len().saturating_sub(1)
}

/// `utils::findPathFurthestReachedPoint`: over the trajectories in order, the path point
/// nearest each one's last point, searched from the furthest found so far; the furthest of
/// them. `last_x`/`last_y`: each trajectory's last point; `path_x`/`path_y`: the path (map
/// frame) \[m\]. Order matters (each search starts at the running maximum), so it runs
/// serially, in trajectory order, as Nav2's loop does.
pub fn find_path_furthest_reached_point(
    last_x: impl Iterator<Item = f32>,
    last_y: impl Iterator<Item = f32>,
    path_x: &[f32],
    path_y: &[f32],
) -> usize {
    let mut max_id = 0usize;
    for (tx, ty) in last_x.zip(last_y) {
        let mut min_id = 0usize;
        let mut min_distance = f32::MAX;
        for j in max_id..path_x.len() {
            let (dx, dy) = (path_x[j] - tx, path_y[j] - ty);
            let d = dx * dx + dy * dy;
            if d < min_distance {
                min_distance = d;
                min_id = j;
            }
        }
        max_id = max_id.max(min_id);
    }
    max_id
}

/// `utils::findPathCosts`: for every path point but the last, whether it is on the costmap and
/// neither lethal nor inscribed (unknown counts as valid only when the costmap tracks unknown
/// space).
pub fn find_path_costs(path_x: &[f32], path_y: &[f32], costmap: &Costmap) -> Vec<bool> {
    let segments = path_x.len().saturating_sub(1);
    (0..segments)
        .map(
            |i| match costmap.cost_at(f64::from(path_x[i]), f64::from(path_y[i])) {
                None | Some(LETHAL_OBSTACLE) | Some(INSCRIBED_INFLATED_OBSTACLE) => false,
                Some(NO_INFORMATION) => costmap.tracks_unknown(),
                Some(_) => true,
            },
        )
        .collect()
}

/// Savitzky-Golay quadratic 9-point coefficients (Nav2's, over 231).
const SG_COEFFS: [f32; 9] = [-21.0, 14.0, 39.0, 54.0, 59.0, 54.0, 39.0, 14.0, -21.0];

/// One control of the history the filter keeps (`models::Control`, without `vy`: DiffDrive).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Control {
    /// Forward speed \[m/s\].
    pub vx: f32,
    /// Yaw rate \[rad/s\].
    pub wz: f32,
}

/// `utils::savitskyGolayFilter`: each control but the last replaced by the 9-point quadratic
/// Savitzky-Golay fit, the four controls before the sequence taken from `history` (oldest
/// first) and the points past its end repeating its last one; then the history moves on by
/// the control at `offset` (1 when the sequence is shifted each cycle, else 0). Sequences of
/// fewer than 21 controls are left as they are.
pub fn savitzky_golay_filter(
    vx: &mut [f32],
    wz: &mut [f32],
    history: &mut [Control; 4],
    offset: usize,
) {
    let n = vx.len();
    if n < 21 {
        return;
    }
    let filter = SG_COEFFS.map(|c| c / 231.0);
    let hist_vx = history.map(|c| c.vx);
    let hist_wz = history.map(|c| c.wz);
    filter_axis(vx, &hist_vx, &filter);
    filter_axis(wz, &hist_wz, &filter);
    history.rotate_left(1);
    history[3] = Control {
        vx: vx[offset],
        wz: wz[offset],
    };
}

fn filter_axis(sequence: &mut [f32], hist: &[f32; 4], filter: &[f32; 9]) {
    let initial = sequence.to_vec();
    let num = sequence.len() - 1;
    let mut window = [
        hist[0], hist[1], hist[2], hist[3], initial[0], initial[1], initial[2], initial[3],
        initial[4],
    ];
    for (idx, out) in sequence.iter_mut().enumerate().take(num) {
        // Eigen's (data * filter).sum(): the products, then their sum; summed here from the
        // first coefficient on.
        *out = window.iter().zip(filter).map(|(d, f)| d * f).sum();
        window.rotate_left(1);
        window[8] = if idx + 5 < num {
            initial[idx + 5]
        } else {
            initial[num]
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn normalize_angles_stays_in_range_on_insane_angles() {
        // Nav2's UtilsTests.AnglesTests: angles +-i^2 for i < 100.
        for i in 0..100u32 {
            let mut a = (i * i) as f32;
            if i % 2 == 0 {
                a = -a;
            }
            let n = normalize_angle_f32(a);
            assert!((-PI_F..=PI_F).contains(&n), "{a} -> {n}");
            let d = shortest_angular_distance_f32(a, 0.0);
            assert!((-PI_F..=PI_F).contains(&d), "{a} -> {d}");
        }
        assert_eq!(normalize_angle_f32(PI_F), -PI_F);
        assert!((normalize_angle_f32(3.0 * PI_F / 2.0) + PI_F / 2.0).abs() < 1e-6);
    }

    #[test]
    fn pose_point_angles_match_nav2s_angles_test() {
        // Nav2's UtilsTests.AnglesTests, point-pose angles from the origin facing +x.
        let pose = (0.0, 0.0, 0.0);
        assert!(pose_point_angle(pose, 1.0, 0.0, true).abs() < 1e-6);
        assert!(pose_point_angle(pose, 1.0, 0.0, false).abs() < 1e-6);
        assert!(pose_point_angle(pose, -1.0, 0.0, false).abs() < 1e-6);
        assert!((f64::from(pose_point_angle(pose, -1.0, 0.0, true)) - PI).abs() < 1e-6);
        // With the point's yaw.
        assert!(pose_point_angle_oriented(pose, 1.0, 0.0, 0.0).abs() < 1e-6);
        assert!((f64::from(pose_point_angle_oriented(pose, 1.0, 0.0, PI_F)) - PI).abs() < 1e-6);
        assert!(pose_point_angle_oriented(pose, 1.0, 0.0, 0.1).abs() < 1e-3);
        assert!((f64::from(pose_point_angle_oriented(pose, 1.0, 0.0, 3.04159)) - PI).abs() < 1e-3);
    }

    #[test]
    fn yaws_between_points_flip_beyond_a_quarter_turn() {
        // Nav2's UtilsTests.NormalizeYawsBetweenPointsTest.
        for yaw in [0.0, FRAC_PI_2_F / 2.0, FRAC_PI_2_F] {
            assert!((normalize_yaw_between_points(0.0, yaw) - yaw).abs() < 1e-6);
        }
        let flipped = normalize_yaw_between_points(0.0, 1.2 * FRAC_PI_2_F);
        assert!((flipped + 0.8 * FRAC_PI_2_F).abs() < 1e-3, "{flipped}");
        let to_goal = normalize_yaw_to_goal(0.0, 1.2 * FRAC_PI_2_F);
        assert!((to_goal + 0.8 * FRAC_PI_2_F).abs() < 1e-3, "{to_goal}");
    }

    #[test]
    fn within_tolerance_is_strict_and_euclidean() {
        // Nav2's UtilsTests.WithTolTests: robot (10, 1), tolerance 0.25.
        let robot = (10.0, 1.0);
        assert!(!within_position_goal_tolerance(0.25, robot, (0.0, 0.0)));
        assert!(within_position_goal_tolerance(0.25, robot, (9.8, 0.95)));
        assert!(within_position_goal_tolerance(0.25, robot, (10.0, 0.76)));
        assert!(within_position_goal_tolerance(0.25, robot, (9.76, 1.0)));
        assert!(!within_position_goal_tolerance(0.25, robot, (10.0, 0.75)));
    }

    #[test]
    fn the_furthest_reached_point_is_the_path_point_nearest_the_trajectory_ends() {
        // Nav2's UtilsTests.FurthestAndClosestReachedPoint: 100 trajectories ending at
        // (1, 0), the path at x = 0.2 i for i < 10: point 5.
        let path_x: Vec<f32> = (0..10).map(|i| 0.2 * i as f32).collect();
        let path_y = vec![0.0; 10];
        let ends = || std::iter::repeat_n(1.0f32, 100);
        let zeros = || std::iter::repeat_n(0.0f32, 100);
        assert_eq!(
            find_path_furthest_reached_point(ends(), zeros(), &path_x, &path_y),
            5
        );
        // All trajectories and the path at the origin: point 0.
        assert_eq!(
            find_path_furthest_reached_point(zeros(), zeros(), &[0.0; 10], &[0.0; 10]),
            0
        );
    }

    #[test]
    fn closest_path_points_follow_the_integrated_distance() {
        let d = [0.0, 0.1, 0.2, 0.3, 0.4];
        assert_eq!(find_closest_path_pt(&d, 0.0, 0), 0);
        assert_eq!(find_closest_path_pt(&d, 0.14, 0), 1);
        assert_eq!(find_closest_path_pt(&d, 0.16, 0), 2);
        // From init 3 the first distance past 0.16 is 0.4 (point 4): 0.3 is nearer, point 3.
        assert_eq!(find_closest_path_pt(&d, 0.16, 3), 3, "searched from init");
        assert_eq!(find_closest_path_pt(&d, 9.0, 0), 4);
    }

    #[test]
    fn path_costs_mark_off_map_lethal_and_inscribed_points_invalid() {
        // Nav2's UtilsTests.findPathCosts: a 5 x 5 m costmap at 0.1 m, lethal over cells
        // 10..=30 squared, inscribed over (40..=45, 45); point 1 off the map, point 10 in
        // the lethal square, point 20 at (4.2, 4.2) (a free cell): only 1 and 10 invalid.
        let mut costs = vec![0u8; 50 * 50];
        for i in 10..=30 {
            for j in 10..=30 {
                costs[j * 50 + i] = 254;
            }
        }
        for i in 40..=45 {
            costs[45 * 50 + i] = 253;
        }
        let map = Costmap::from_master(
            50,
            50,
            0.1,
            (0.0, 0.0),
            costs,
            &crate::costmap::InflationConfig::default(),
        )
        .unwrap();
        let mut x = vec![0.0f32; 50];
        let mut y = vec![0.0f32; 50];
        (x[1], y[1]) = (999999999.0, 999999999.0);
        (x[10], y[10]) = (1.5, 1.5);
        (x[20], y[20]) = (4.2, 4.2);
        let valid = find_path_costs(&x, &y, &map);
        assert_eq!(valid.len(), 49);
        for (i, v) in valid.iter().enumerate() {
            assert_eq!(*v, i != 1 && i != 10, "point {i}");
        }
    }

    #[test]
    fn the_smoother_keeps_a_constant_sequence_and_moves_the_history_on() {
        // The coefficients sum to 1: a constant sequence with a constant history stays.
        let mut vx = vec![0.2f32; 30];
        let mut wz = vec![0.3f32; 30];
        let mut history = [Control { vx: 0.2, wz: 0.3 }; 4];
        savitzky_golay_filter(&mut vx, &mut wz, &mut history, 0);
        assert!(vx.iter().all(|v| (v - 0.2).abs() < 1e-6), "{vx:?}");
        assert!(wz.iter().all(|w| (w - 0.3).abs() < 1e-6), "{wz:?}");
        // Nav2's UtilsTests.SmootherTest's history: [0, 0.1, 0.1, 0.1] before a sequence of
        // 0.2: by hand the first output is (-21*0 + 14*0.1 + 39*0.1 + 54*0.1 + (59 + 54 + 39
        // + 14 - 21) * 0.2) / 231 = (10.7 + 29) / 231 = 0.171861.
        let mut vx = vec![0.2f32; 30];
        let mut wz = vec![0.3f32; 30];
        let mut history = [
            Control { vx: 0.0, wz: 0.0 },
            Control { vx: 0.1, wz: 0.3 },
            Control { vx: 0.1, wz: 0.3 },
            Control { vx: 0.1, wz: 0.3 },
        ];
        savitzky_golay_filter(&mut vx, &mut wz, &mut history, 0);
        assert!((vx[0] - 0.171861).abs() < 1e-5, "{}", vx[0]);
        // The history moved back one and took the filtered first control.
        assert_eq!(history[2], Control { vx: 0.1, wz: 0.3 });
        assert_eq!(history[3].vx, vx[0]);
        // The last control is not filtered.
        assert_eq!(vx[29], 0.2);
    }

    #[test]
    fn the_smoother_makes_a_noisy_sequence_smoother() {
        // Nav2's UtilsTests.SmootherTest with a fixed zig-zag for its mt19937 noise.
        let noisy: Vec<f32> = (0..30)
            .map(|i| 0.2 + if i % 2 == 0 { 0.15 } else { -0.15 })
            .collect();
        let mut vx = noisy.clone();
        let mut wz = noisy.clone();
        let mut history = [Control { vx: 0.2, wz: 0.2 }; 4];
        savitzky_golay_filter(&mut vx, &mut wz, &mut history, 0);
        let error = |s: &[f32]| s[1..29].iter().map(|v| (v - 0.2).abs()).sum::<f32>();
        assert!(error(&vx) < 0.5 * error(&noisy), "{vx:?}");
        // Too short (fewer than 21 controls): untouched.
        let mut short = vec![1.0f32, 2.0, 3.0];
        let mut short_w = short.clone();
        savitzky_golay_filter(&mut short, &mut short_w, &mut history, 0);
        assert_eq!(short, [1.0, 2.0, 3.0]);
    }
}
