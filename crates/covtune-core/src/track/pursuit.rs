//! Pure pursuit as the seed describes it (Coulter's geometric form): a look-ahead circle of
//! fixed radius about base_link meets the path ahead at the pursuit point; the robot drives
//! at a fixed speed on the arc through it, curvature `2 sin(alpha) / L` with `alpha` the
//! bearing of the pursuit point. Lateral and longitudinal control are decoupled: the speed
//! never changes.
//!
//! The seed names the method's failure: when the robot is farther from the path than the
//! look-ahead, the circle meets no path and there is no pursuit point. covtune then steers to
//! the path's nearest point (mode `off_path`, curvature `2 sin(alpha) / d` with `d` its
//! distance), which brings the robot back until the circle meets the path again. At the end of
//! the path, once within the goal tolerance, the robot stops and turns in place to the goal's
//! heading at `goal_rotation_vel` (the seed's method has no heading control; without it the goal
//! checker's heading test could never pass).

use super::{
    Mode, PathHandler, PathTracker, TrackerConfig, TrackerError, TrackerInput, TrackerOutput,
    in_world_frame, rpp::circle_segment_intersection,
};
use crate::geom::{Point2, Pose2, normalize_angle};

/// The settings of `[pure_pursuit]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PurePursuitConfig {
    /// Radius of the look-ahead circle \[m\]. Default 0.6 (Nav2 RPP's `lookahead_dist`).
    pub lookahead_dist: f64,
    /// The fixed forward speed \[m/s\]. Default 0.5.
    pub linear_vel: f64,
    /// Yaw rate of the final in-place turn to the goal's heading \[rad/s\]. Default 0.5.
    pub goal_rotation_vel: f64,
    /// Integrated plan length searched for the closest pose \[m\]. Default 1.5 (as RPP).
    pub max_robot_pose_search_dist: f64,
    /// The path is densified to a pose at most this far apart \[m\] (as RPP's; the closest-pose
    /// search moves by poses). Applies at restart. Default 0.05.
    pub path_spacing: f64,
    /// The goal checker's `xy_goal_tolerance` \[m\]; set from `[goal_checker]`.
    pub goal_dist_tolerance: f64,
}

impl Default for PurePursuitConfig {
    fn default() -> Self {
        Self {
            lookahead_dist: 0.6,
            linear_vel: 0.5,
            goal_rotation_vel: 0.5,
            max_robot_pose_search_dist: 1.5,
            path_spacing: 0.05,
            goal_dist_tolerance: 0.25,
        }
    }
}

/// The point of the segment `a -> b` nearest to the origin.
fn nearest_on_segment(a: Point2<f64>, b: Point2<f64>) -> Point2<f64> {
    let d = b - a;
    let len2 = d.norm_squared();
    let t = if len2 > 0.0 {
        (-a.coords.dot(&d) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    a + d * t
}

/// The pursuit point on `poses` (robot frame, from the closest pose on) for look-ahead `l`:
/// where the path, from its point nearest the robot on, first leaves the circle; the last pose
/// if the rest of the path lies inside it; `None` when the nearest point is outside the circle
/// (the robot farther from the path than `l`), with that nearest point.
pub fn pursuit_point(l: f64, poses: &[Pose2]) -> Result<(Pose2, usize), Point2<f64>> {
    let pt = |p: &Pose2| Point2::new(p.x, p.y);
    let Some(first) = poses.first() else {
        return Err(Point2::origin());
    };
    // The nearest point over the first two segments (the closest pose and its neighbours).
    let (mut nearest, mut seg) = (pt(first), 0usize);
    for (i, w) in poses.windows(2).take(2).enumerate() {
        let q = nearest_on_segment(pt(&w[0]), pt(&w[1]));
        if q.coords.norm() < nearest.coords.norm() {
            (nearest, seg) = (q, i);
        }
    }
    if nearest.coords.norm() >= l {
        return Err(nearest);
    }
    let mut inside = nearest;
    for (i, w) in poses.windows(2).enumerate().skip(seg) {
        let b = pt(&w[1]);
        if b.coords.norm() >= l {
            let q = circle_segment_intersection(inside, b, l);
            let yaw = (w[1].y - w[0].y).atan2(w[1].x - w[0].x);
            return Ok((Pose2::new(q.x, q.y, yaw), i));
        }
        inside = b;
    }
    Ok((*poses.last().unwrap_or(first), poses.len() - 1))
}

/// The arc's curvature to a point at bearing `alpha` \[rad\] and distance `d` \[m\]:
/// `2 sin(alpha) / d` \[1/m\].
pub fn curvature_to(alpha: f64, d: f64) -> f64 {
    if d > 0.0 { 2.0 * alpha.sin() / d } else { 0.0 }
}

/// Pure pursuit on a plan.
#[derive(Clone, Debug)]
pub struct PurePursuit {
    cfg: PurePursuitConfig,
    handler: PathHandler,
    at_goal: bool,
}

impl PurePursuit {
    /// The controller holding `path` (map frame).
    pub fn new(path: &[Pose2], cfg: PurePursuitConfig) -> Self {
        Self {
            cfg,
            handler: PathHandler::densified(path, cfg.path_spacing),
            at_goal: false,
        }
    }
}

impl PathTracker for PurePursuit {
    fn update(&mut self, input: &TrackerInput) -> Result<TrackerOutput, TrackerError> {
        let cfg = self.cfg;
        // The plan from the closest pose up to the first pose outside the circle, that pose
        // included: enough for the first crossing.
        let Some(first) =
            self.handler
                .prune(input.world_from_robot, cfg.max_robot_pose_search_dist, true)
        else {
            return Err(TrackerError::NoPlanInReach {
                extent_m: f64::INFINITY,
                x: input.world_from_robot.x,
                y: input.world_from_robot.y,
            });
        };
        let mut local = super::LocalPlan {
            poses: Vec::new(),
            first,
        };
        for p in &self.handler.plan()[first..] {
            let q = super::in_robot_frame(input.world_from_robot, *p);
            local.poses.push(q);
            if q.x.hypot(q.y) >= cfg.lookahead_dist && local.poses.len() > 2 {
                break;
            }
        }
        let poses = &local.poses;
        let remaining_m = self.handler.remaining_from(local.first);
        // The closest pose is always in: the plan has a last pose.
        let Some(&goal) = poses.last() else {
            return Err(TrackerError::NoPlanInReach {
                extent_m: f64::INFINITY,
                x: input.world_from_robot.x,
                y: input.world_from_robot.y,
            });
        };
        let (target, mode) = match pursuit_point(cfg.lookahead_dist, poses) {
            Ok((target, _)) => (target, Mode::Track),
            Err(nearest) => {
                let yaw = poses
                    .get(1)
                    .map_or(goal.yaw, |b| (b.y - poses[0].y).atan2(b.x - poses[0].x));
                (Pose2::new(nearest.x, nearest.y, yaw), Mode::OffPath)
            }
        };
        let d = target.x.hypot(target.y);
        let kappa = curvature_to(target.y.atan2(target.x), d);
        self.at_goal |=
            remaining_m <= cfg.lookahead_dist && goal.x.hypot(goal.y) < cfg.goal_dist_tolerance;
        let (v, w, mode) = if self.at_goal {
            let angle = normalize_angle(goal.yaw);
            (
                0.0,
                angle.signum() * cfg.goal_rotation_vel,
                Mode::RotateToGoal,
            )
        } else {
            (cfg.linear_vel, cfg.linear_vel * kappa, mode)
        };
        Ok(TrackerOutput {
            v,
            w,
            world_from_target: in_world_frame(input.world_from_robot, target),
            curvature: kappa,
            regulated_v: cfg.linear_vel,
            set_speed: cfg.linear_vel,
            mode,
            path_index: self.handler.source_index(local.first),
            remaining_m,
        })
    }

    fn reconfigure(&mut self, cfg: &TrackerConfig) {
        self.cfg = cfg.pure_pursuit;
    }

    fn name(&self) -> &'static str {
        "pure_pursuit"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(x: f64, y: f64, yaw: f64) -> TrackerInput {
        TrackerInput {
            world_from_robot: Pose2::new(x, y, yaw),
            v: 0.5,
            w: 0.0,
            dt: 0.05,
        }
    }

    fn line() -> Vec<Pose2> {
        (0..=50)
            .map(|i| Pose2::new(0.1 * i as f64, 0.0, 0.0))
            .collect()
    }

    #[test]
    fn the_arc_runs_through_the_pursuit_point_at_the_fixed_speed() {
        // 0.3 m left of the line: the circle of 0.6 m meets it sqrt(0.36 - 0.09) ahead.
        let mut pp = PurePursuit::new(&line(), PurePursuitConfig::default());
        let out = pp.update(&input(1.0, 0.3, 0.0)).unwrap();
        let ahead = 0.27f64.sqrt();
        assert!((out.world_from_target.x - (1.0 + ahead)).abs() < 1e-12);
        assert!(out.world_from_target.y.abs() < 1e-12);
        // alpha = atan2(-0.3, ahead), sin(alpha) = -0.3 / 0.6: kappa = 2 (-0.5) / 0.6.
        assert!((out.curvature + 1.0 / 0.6).abs() < 1e-12);
        assert_eq!(out.v, 0.5);
        assert!((out.w - 0.5 * out.curvature).abs() < 1e-15);
        assert_eq!(out.mode, Mode::Track);
    }

    #[test]
    fn the_curvature_is_two_sine_over_the_distance_for_any_heading() {
        // The pursuit point at bearing alpha on a circle of radius L lies on the arc of
        // curvature 2 sin(alpha) / L through the robot: the arc's centre is equidistant.
        for alpha in [-2.5, -1.0, -0.2, 0.3, 1.2, 2.9] {
            let l = 0.8;
            let k = curvature_to(alpha, l);
            let (px, py) = (l * f64::cos(alpha), l * f64::sin(alpha));
            let centre_y = 1.0 / k;
            assert!(((px * px + (py - centre_y).powi(2)).sqrt() - centre_y.abs()).abs() < 1e-12);
        }
    }

    #[test]
    fn farther_from_the_path_than_the_lookahead_it_steers_to_the_nearest_point() {
        let mut pp = PurePursuit::new(&line(), PurePursuitConfig::default());
        // 1 m off the line: the circle of 0.6 m meets no path.
        let out = pp.update(&input(0.5, 1.0, 0.0)).unwrap();
        assert_eq!(out.mode, Mode::OffPath);
        assert!((out.world_from_target.x - 0.5).abs() < 1e-12);
        assert!(out.world_from_target.y.abs() < 1e-12);
        // Straight below a robot facing +x: alpha = -pi/2, kappa = 2 (-1) / 1.
        assert!((out.curvature + 2.0).abs() < 1e-12);
        assert_eq!(out.v, 0.5);
        // Back within the look-ahead, it pursues the circle's point again.
        let near = pp.update(&input(1.0, 0.5, -0.5)).unwrap();
        assert_eq!(near.mode, Mode::Track);
    }

    #[test]
    fn at_the_goal_it_stops_and_turns_to_the_goals_heading() {
        let mut path = line();
        path.push(Pose2::new(5.0, 0.0, 1.0));
        let mut pp = PurePursuit::new(&path, PurePursuitConfig::default());
        // Driven along the line (the closest-pose search moves 1.5 m of plan at a time).
        for i in 0..=8 {
            let far = pp.update(&input(0.5 * i as f64, 0.0, 0.0)).unwrap();
            assert_eq!(far.mode, Mode::Track);
        }
        let out = pp.update(&input(4.9, 0.0, 0.0)).unwrap();
        assert_eq!(out.mode, Mode::RotateToGoal);
        assert_eq!((out.v, out.w), (0.0, 0.5));
    }
}
