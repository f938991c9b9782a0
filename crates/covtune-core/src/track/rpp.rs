//! Nav2's Regulated Pure Pursuit (`nav2_regulated_pure_pursuit_controller`, kilted), from its
//! code: a carrot on the look-ahead circle (radius fixed, or the measured speed times
//! `lookahead_time`), interpolated between the plan's poses; the curvature to it, `2 y / d^2`;
//! the speed regulated down on tight curvature (`regulated_linear_scaling_min_radius`) and near
//! the goal (`approach_velocity_scaling_dist`); an in-place rotation toward the carrot when it
//! is far off the heading and to the goal's heading at the end, acceleration-limited; with
//! `allow_reversing`, the look-ahead stops at a cusp and the carrot behind the robot drives it
//! backwards.
//!
//! On the run's costmap ([`Rpp::with_costmap`], the map's static and inflation layers), as
//! Nav2 does by default: the speed is also regulated down by the cost under the robot
//! (`use_cost_regulated_linear_velocity_scaling`: the distance to the nearest obstacle backed
//! out of the cost with `inflation_cost_scaling_factor`, below `cost_scaling_dist` the speed
//! scaled by `cost_scaling_gain` times that distance over `cost_scaling_dist`, [`cost_constraint`]),
//! and the command is refused when the footprint collides now or on the commanded arc up to
//! the carrot within `max_allowed_time_to_collision_up_to_carrot` (`use_collision_detection`,
//! [`collision_imminent`]; Nav2's NoValidControl, which aborts the run as Nav2's controller
//! server aborts the task). Without a costmap (a scenario made in code) neither applies.
//! Cancel deceleration and the speed-limit topic have no counterpart in a coverage run.

use super::{
    LocalCostmapConfig, LocalPlan, Mode, PathHandler, PathTracker, TrackerConfig, TrackerError,
    TrackerInput, TrackerOutput, cpp_clamp, in_world_frame, path_length,
};
use std::sync::Arc;

use crate::costmap::{Costmap, FREE_SPACE, LETHAL_OBSTACLE, NO_INFORMATION};
use crate::geom::{Point2, Pose2, normalize_angle};

/// The settings of `[regulated_pure_pursuit]`, with Nav2's names and defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RppConfig {
    /// Cruise (and largest) forward speed \[m/s\]. Default 0.5.
    pub desired_linear_vel: f64,
    /// Fixed look-ahead distance \[m\]. Default 0.6.
    pub lookahead_dist: f64,
    /// Lower bound of the speed-scaled look-ahead \[m\]. Default 0.3.
    pub min_lookahead_dist: f64,
    /// Upper bound of the speed-scaled look-ahead \[m\]. Default 0.9.
    pub max_lookahead_dist: f64,
    /// Look-ahead = measured speed times this, when speed-scaled \[s\]. Default 1.5.
    pub lookahead_time: f64,
    /// Yaw rate of the in-place rotations \[rad/s\]. Default 1.8.
    pub rotate_to_heading_angular_vel: f64,
    /// Scale the look-ahead with the measured speed. Default false.
    pub use_velocity_scaled_lookahead_dist: bool,
    /// Floor of the approach slowdown \[m/s\]. Default 0.05.
    pub min_approach_linear_velocity: f64,
    /// Remaining plan length below which the robot slows toward the goal \[m\]. Default 0.6.
    /// Read at start-up only: kilted's parameter callback has no branch for it.
    pub approach_velocity_scaling_dist: f64,
    /// Slow down on curvature tighter than `regulated_linear_scaling_min_radius`. Default true.
    pub use_regulated_linear_velocity_scaling: bool,
    /// Turning radius below which the speed is scaled by radius / this \[m\]. Default 0.9.
    pub regulated_linear_scaling_min_radius: f64,
    /// Floor of the curvature regulation \[m/s\]. Default 0.25.
    pub regulated_linear_scaling_min_speed: f64,
    /// Take the curvature (and the rotate-to-path angle) from a carrot at
    /// `curvature_lookahead_dist` instead. Default false.
    pub use_fixed_curvature_lookahead: bool,
    /// Look-ahead of the curvature carrot \[m\]. Default 0.6.
    pub curvature_lookahead_dist: f64,
    /// Rotate in place toward the path and to the goal's heading. Default true.
    pub use_rotate_to_heading: bool,
    /// Bearing of the carrot above which the robot rotates in place \[rad\]. Default 0.785.
    pub rotate_to_heading_min_angle: f64,
    /// Angular acceleration limit of the in-place rotations \[rad/s^2\]. Default 3.2.
    pub max_angular_accel: f64,
    /// Drive backwards to a carrot behind the robot; the look-ahead stops at cusps. Default
    /// false. Kilted accepts it at start-up together with `use_rotate_to_heading`, but refuses
    /// to turn it on live while `use_rotate_to_heading` is on ([`live_refusal`]).
    pub allow_reversing: bool,
    /// Integrated plan length searched for the closest pose \[m\]; `None` is Nav2's default,
    /// half the local costmap's x size ([`LocalCostmapConfig::default_search_dist`], 1.4875
    /// for Nav2's default costmap). See [`RppConfig::search_dist`].
    pub max_robot_pose_search_dist: Option<f64>,
    /// Extrapolate the curvature carrot past the plan's end. Default false. At start-up kilted
    /// turns it off unless `use_fixed_curvature_lookahead` is on (a live change sets it as
    /// given); while it is on, a plan of a single pose is refused (`InvalidPath`).
    pub interpolate_curvature_after_goal: bool,
    /// Latch "within the goal tolerance" for the goal rotation. Default true.
    pub stateful: bool,
    /// covtune: the path is densified to a pose at most this far apart before the controller
    /// gets it \[m\] (Nav2's planners give a pose per costmap cell, 0.05 m by default; RPP
    /// picks its carrot and prunes by poses, so a coverage plan's 30 m lanes would leave it
    /// with no pose in reach). Applies at restart. Default 0.05.
    pub path_spacing: f64,
    /// covtune: the local plan ends at the first pose farther than this from the robot \[m\];
    /// `None` is Nav2's rule, half the local costmap's larger side
    /// ([`LocalCostmapConfig::max_extent`], 1.4875 for Nav2's default costmap). See
    /// [`RppConfig::plan_extent`].
    pub local_plan_extent: Option<f64>,
    /// The local costmap whose size the two above default to. Set from `[local_costmap]`
    /// ([`TrackerConfig::wired`]).
    pub costmap: LocalCostmapConfig,
    /// The goal checker's `xy_goal_tolerance`, which Nav2's RPP reads every cycle \[m\]. Set from
    /// `[goal_checker]`.
    pub goal_dist_tolerance: f64,
    /// Slow down near obstacles by the cost under the robot
    /// (`use_cost_regulated_linear_velocity_scaling`). Nav2 default true.
    pub use_cost_regulated_linear_velocity_scaling: bool,
    /// Distance to the nearest obstacle below which the cost regulation slows the robot
    /// (`cost_scaling_dist`) \[m\]. Nav2 default 0.6. Typical 0.3..1.
    pub cost_scaling_dist: f64,
    /// Factor on the cost regulation's distance ratio (`cost_scaling_gain`) \[dimensionless\].
    /// Nav2 default 1.0 (at most 1).
    pub cost_scaling_gain: f64,
    /// The inflation layer's exponential rate the cost is read back with
    /// (`inflation_cost_scaling_factor`; should equal `costmap.cost_scaling_factor`) \[1/m\].
    /// Nav2 default 3.0.
    pub inflation_cost_scaling_factor: f64,
    /// Refuse a command whose arc collides before the carrot (`use_collision_detection`).
    /// Nav2 default true.
    pub use_collision_detection: bool,
    /// How far ahead in time the commanded arc is checked for collisions
    /// (`max_allowed_time_to_collision_up_to_carrot`) \[s\]. Nav2 default 1.0.
    pub max_allowed_time_to_collision_up_to_carrot: f64,
    /// Check at least this far ahead, at the command's speed, when positive
    /// (`min_distance_to_obstacle`) \[m\]. Nav2 default -1 (off).
    pub min_distance_to_obstacle: f64,
}

impl Default for RppConfig {
    fn default() -> Self {
        Self {
            desired_linear_vel: 0.5,
            lookahead_dist: 0.6,
            min_lookahead_dist: 0.3,
            max_lookahead_dist: 0.9,
            lookahead_time: 1.5,
            rotate_to_heading_angular_vel: 1.8,
            use_velocity_scaled_lookahead_dist: false,
            min_approach_linear_velocity: 0.05,
            approach_velocity_scaling_dist: 0.6,
            use_regulated_linear_velocity_scaling: true,
            regulated_linear_scaling_min_radius: 0.9,
            regulated_linear_scaling_min_speed: 0.25,
            use_fixed_curvature_lookahead: false,
            curvature_lookahead_dist: 0.6,
            use_rotate_to_heading: true,
            rotate_to_heading_min_angle: 0.785,
            max_angular_accel: 3.2,
            allow_reversing: false,
            max_robot_pose_search_dist: None,
            interpolate_curvature_after_goal: false,
            stateful: true,
            path_spacing: 0.05,
            local_plan_extent: None,
            costmap: LocalCostmapConfig::default(),
            goal_dist_tolerance: 0.25,
            use_cost_regulated_linear_velocity_scaling: true,
            cost_scaling_dist: 0.6,
            cost_scaling_gain: 1.0,
            inflation_cost_scaling_factor: 3.0,
            use_collision_detection: true,
            max_allowed_time_to_collision_up_to_carrot: 1.0,
            min_distance_to_obstacle: -1.0,
        }
    }
}

impl RppConfig {
    /// The search distance in force \[m\]: `max_robot_pose_search_dist`, or half the local
    /// costmap's x size where the preset leaves it unset (Nav2's default).
    pub fn search_dist(&self) -> f64 {
        self.costmap.search_dist(self.max_robot_pose_search_dist)
    }

    /// The local plan's extent in force \[m\]: `local_plan_extent`, or half the local
    /// costmap's larger side (Nav2's `getCostmapMaxExtent`).
    pub fn plan_extent(&self) -> f64 {
        self.costmap.plan_extent(self.local_plan_extent)
    }
}

/// The look-ahead distance at measured speed `v` \[m\] (`getLookAheadDistance`).
pub fn lookahead_distance(cfg: &RppConfig, v: f64) -> f64 {
    if cfg.use_velocity_scaled_lookahead_dist {
        cpp_clamp(
            v.abs() * cfg.lookahead_time,
            cfg.min_lookahead_dist,
            cfg.max_lookahead_dist,
        )
    } else {
        cfg.lookahead_dist
    }
}

/// The curvature of the arc from the robot through `carrot` (robot frame) \[1/m\]: `2 y / d^2`,
/// 0 when the carrot is within sqrt(0.001) m.
pub fn curvature(carrot: Point2<f64>) -> f64 {
    let d2 = carrot.x * carrot.x + carrot.y * carrot.y;
    if d2 > 0.001 { 2.0 * carrot.y / d2 } else { 0.0 }
}

/// Where the segment `p1 -> p2` (p1 inside, p2 outside) crosses the circle of radius `r` about
/// the origin (`circleSegmentIntersection`).
pub fn circle_segment_intersection(p1: Point2<f64>, p2: Point2<f64>, r: f64) -> Point2<f64> {
    let (x1, y1, x2, y2) = (p1.x, p1.y, p2.x, p2.y);
    let (dx, dy) = (x2 - x1, y2 - y1);
    let dr2 = dx * dx + dy * dy;
    let d = x1 * y2 - x2 * y1;
    let dd = (x2 * x2 + y2 * y2) - (x1 * x1 + y1 * y1);
    let sqrt_term = (r * r * dr2 - d * d).sqrt();
    let s = 1.0f64.copysign(dd);
    Point2::new(
        (d * dy + s * dx * sqrt_term) / dr2,
        (-d * dx + s * dy * sqrt_term) / dr2,
    )
}

/// The carrot at look-ahead `l` on `poses` (robot frame; `getLookAheadPoint`): the first pose
/// at least `l` from the robot, or the crossing of the circle with the segment before it; past
/// the plan's end the last pose, or with `after_goal` the crossing with the last segment
/// extended. A crossing's yaw is the direction of its segment (Nav2 leaves it unset; it only
/// reads the plan's last pose's).
pub fn lookahead_point(l: f64, poses: &[Pose2], after_goal: bool) -> Pose2 {
    let pt = |p: &Pose2| Point2::new(p.x, p.y);
    let along =
        |a: &Pose2, b: &Pose2, p: Point2<f64>| Pose2::new(p.x, p.y, (b.y - a.y).atan2(b.x - a.x));
    match poses.iter().position(|p| p.x.hypot(p.y) >= l) {
        None => {
            let n = poses.len();
            if after_goal && n >= 2 {
                let (prev, last) = (&poses[n - 2], &poses[n - 1]);
                let yaw = (last.y - prev.y).atan2(last.x - prev.x);
                let projected = Point2::new(last.x + l * yaw.cos(), last.y + l * yaw.sin());
                let p = circle_segment_intersection(pt(last), projected, l);
                Pose2::new(p.x, p.y, yaw)
            } else {
                poses.last().copied().unwrap_or_default()
            }
        }
        Some(0) => poses[0],
        Some(i) => {
            let (a, b) = (&poses[i - 1], &poses[i]);
            along(a, b, circle_segment_intersection(pt(a), pt(b), l))
        }
    }
}

/// Distance to the first cusp (the direction of travel reverses) or in-place rotation of
/// `poses` (robot frame) \[m\]; infinite if there is none (`findVelocitySignChange`).
pub fn velocity_sign_change(poses: &[Pose2]) -> f64 {
    for i in 1..poses.len().saturating_sub(1) {
        let (a, b, c) = (poses[i - 1], poses[i], poses[i + 1]);
        let (oax, oay, abx, aby) = (b.x - a.x, b.y - a.y, c.x - b.x, c.y - b.y);
        let turns = |len: f64, y0: f64, y1: f64| len == 0.0 && normalize_angle(y1 - y0) != 0.0;
        if oax * abx + oay * aby < 0.0
            || turns(oax.hypot(oay), a.yaw, b.yaw)
            || turns(abx.hypot(aby), b.yaw, c.yaw)
        {
            return b.x.hypot(b.y);
        }
    }
    f64::INFINITY
}

/// Whether to rotate in place toward `carrot` (robot frame), and the angle to it
/// (`shouldRotateToPath`).
pub fn should_rotate_to_path(cfg: &RppConfig, carrot: Point2<f64>, sign: f64) -> (bool, f64) {
    let mut angle = carrot.y.atan2(carrot.x);
    if sign < 0.0 {
        angle = normalize_angle(angle + std::f64::consts::PI);
    }
    (
        cfg.use_rotate_to_heading && angle.abs() > cfg.rotate_to_heading_min_angle,
        angle,
    )
}

/// The in-place rotation toward `angle` \[rad\] from measured yaw rate `w` \[rad/s\], over one
/// controller period `dt` \[s\] (`rotateToHeading`): the set rate, limited to what
/// `max_angular_accel` reaches from `w` in `dt`, then to what can still stop on the heading.
pub fn rotate_to_heading(cfg: &RppConfig, angle: f64, w: f64, dt: f64) -> f64 {
    let sign = if angle > 0.0 { 1.0 } else { -1.0 };
    let dw = cfg.max_angular_accel * dt;
    let mut out = cpp_clamp(sign * cfg.rotate_to_heading_angular_vel, w - dw, w + dw);
    let stop = (2.0 * cfg.max_angular_accel * angle.abs()).sqrt();
    if out.abs() > stop {
        out = sign * stop;
    }
    out
}

/// `curvatureConstraint`: `raw` scaled by radius / `min_radius` below `min_radius` \[m/s\].
pub fn curvature_constraint(raw: f64, curvature: f64, min_radius: f64) -> f64 {
    let radius = (1.0 / curvature).abs();
    if radius < min_radius {
        raw * (1.0 - (radius - min_radius).abs() / min_radius)
    } else {
        raw
    }
}

/// `approachVelocityScalingFactor`: below `approach_dist` of remaining plan, the straight
/// distance to its last pose over `approach_dist`; else 1.
pub fn approach_factor(poses: &[Pose2], approach_dist: f64) -> f64 {
    if path_length(poses) < approach_dist {
        poses.last().map_or(0.0, |p| p.x.hypot(p.y)) / approach_dist
    } else {
        1.0
    }
}

/// `applyConstraints` without a costmap: the speed \[m/s\] from `linear_vel` on curvature
/// `kappa` \[1/m\] with the plan `poses` (robot frame) left, signed by `sign`.
pub fn apply_constraints(
    cfg: &RppConfig,
    kappa: f64,
    poses: &[Pose2],
    linear_vel: f64,
    sign: f64,
) -> f64 {
    apply_constraints_with_cost(cfg, kappa, linear_vel, poses, linear_vel, sign)
}

/// `costConstraint`: `raw` \[m/s\] scaled down by the cost `pose_cost` under the robot on a
/// costmap whose footprint has `inscribed_radius` \[m\]. The distance to the nearest obstacle
/// is read back from the cost as kilted does, `(k r - ln(cost) + ln(253f)) / k` with `k` =
/// `inflation_cost_scaling_factor`; below `cost_scaling_dist` the speed is scaled by
/// `cost_scaling_gain` times that distance over `cost_scaling_dist`. Free and unknown cells
/// leave `raw` as it is.
pub fn cost_constraint(cfg: &RppConfig, raw: f64, pose_cost: u8, inscribed_radius: f64) -> f64 {
    if pose_cost == NO_INFORMATION || pose_cost == FREE_SPACE {
        return raw;
    }
    let k = cfg.inflation_cost_scaling_factor;
    // `log(253.0f)`: the float overload of std::log.
    let min_distance =
        (k * inscribed_radius - f64::from(pose_cost).ln() + f64::from(253.0f32.ln())) / k;
    if min_distance < cfg.cost_scaling_dist {
        raw * (cfg.cost_scaling_gain * min_distance / cfg.cost_scaling_dist)
    } else {
        raw
    }
}

/// `applyConstraints`: the speed \[m/s\] from `linear_vel` on curvature `kappa` \[1/m\], the
/// lower of the curvature regulation and `cost_vel` (the cost regulation's speed,
/// [`cost_constraint`], or `linear_vel` without it), at least
/// `regulated_linear_scaling_min_speed`, then slowed on the approach to the goal with the plan
/// `poses` (robot frame) left, signed by `sign`.
pub fn apply_constraints_with_cost(
    cfg: &RppConfig,
    kappa: f64,
    cost_vel: f64,
    poses: &[Pose2],
    linear_vel: f64,
    sign: f64,
) -> f64 {
    let curvature_vel = if cfg.use_regulated_linear_velocity_scaling {
        curvature_constraint(linear_vel, kappa, cfg.regulated_linear_scaling_min_radius)
    } else {
        linear_vel
    };
    let mut v = cost_vel
        .min(curvature_vel)
        .max(cfg.regulated_linear_scaling_min_speed);
    let approach = (v * approach_factor(poses, cfg.approach_velocity_scaling_dist))
        .max(cfg.min_approach_linear_velocity);
    v = v.min(approach);
    sign * cpp_clamp(v.abs(), 0.0, cfg.desired_linear_vel)
}

/// `CollisionChecker::inCollision`: whether the footprint at (`x`, `y`, `theta`) [m, m, rad]
/// touches a lethal cell ([`Costmap::footprint_cost_at`]); a centre off the costmap is not a
/// collision (Nav2 warns and goes on), an unknown footprint cost neither when the costmap
/// tracks unknown space.
pub fn in_collision(costmap: &Costmap, x: f64, y: f64, theta: f64) -> bool {
    if costmap.world_to_map(x, y).is_none() {
        return false;
    }
    let cost = costmap.footprint_cost_at(x, y, theta);
    if cost == NO_INFORMATION && costmap.tracks_unknown() {
        return false;
    }
    cost >= LETHAL_OBSTACLE
}

/// `CollisionChecker::isCollisionImminent`: whether the robot at `world_from_robot` collides
/// now, or on the arc of (`v`, `w`) [m/s, rad/s] projected in steps of one cell's travel
/// (`resolution / |v|`; turning in place, the angle that moves the circumscribed radius by half
/// a cell, over `|w|`) while within `max_allowed_time_to_collision_up_to_carrot` (or
/// `min_distance_to_obstacle` at the speed, when that is positive and longer) and within
/// `carrot_dist` \[m\] of the robot.
pub fn collision_imminent(
    cfg: &RppConfig,
    costmap: &Costmap,
    world_from_robot: Pose2,
    v: f64,
    w: f64,
    carrot_dist: f64,
) -> bool {
    let robot = world_from_robot;
    if in_collision(costmap, robot.x, robot.y, robot.yaw) {
        return true;
    }
    let resolution = costmap.resolution();
    let projection_time = if v.abs() < 0.01 && w.abs() > 0.01 {
        let max_radius = costmap.circumscribed_radius();
        2.0 * ((resolution / 2.0) / max_radius).sin() / w.abs()
    } else {
        resolution / v.abs()
    };
    let mut horizon = cfg.max_allowed_time_to_collision_up_to_carrot;
    if cfg.min_distance_to_obstacle > 0.0 {
        horizon = horizon
            .max(cfg.min_distance_to_obstacle / v.abs().max(cfg.min_approach_linear_velocity));
    }
    let (mut x, mut y, mut theta) = (robot.x, robot.y, robot.yaw);
    let mut i = 1.0;
    while i * projection_time < horizon {
        i += 1.0;
        x += projection_time * (v * theta.cos());
        y += projection_time * (v * theta.sin());
        theta += projection_time * w;
        if (x - robot.x).hypot(y - robot.y) > carrot_dist {
            break;
        }
        if in_collision(costmap, x, y, theta) {
            return true;
        }
    }
    false
}

/// Why kilted's `validateParameterUpdatesCallback` refuses a live change of RPP's settings
/// from `current` to `next`, if it does: `allow_reversing` turned on while
/// `use_rotate_to_heading` is on. (Its other refusal, a negative number, is outside every
/// range of the schema.) Nav2 checks each parameter set against the settings in force; of a
/// whole new configuration, the change is let through where some order of setting its
/// parameters one by one would pass: turning `use_rotate_to_heading` off, or turning it on
/// after `allow_reversing`, which has no check.
pub fn live_refusal(current: &RppConfig, next: &RppConfig) -> Option<&'static str> {
    let turns_reversing_on = next.allow_reversing && !current.allow_reversing;
    (turns_reversing_on && current.use_rotate_to_heading && next.use_rotate_to_heading).then_some(
        "refused while regulated_pure_pursuit.use_rotate_to_heading is true (Nav2 kilted \
         rejects this live change; turn use_rotate_to_heading off first)",
    )
}

/// Regulated Pure Pursuit on a plan.
#[derive(Clone, Debug)]
pub struct Rpp {
    /// The settings in force (after kilted's start-up rules and live-change semantics).
    cfg: RppConfig,
    /// The settings as last given (`new` or `reconfigure`): a live change is what differs
    /// from them.
    requested: RppConfig,
    handler: PathHandler,
    has_reached_xy_tolerance: bool,
    /// The costmap the cost regulation and the collision detection read.
    costmap: Option<Arc<Costmap>>,
}

impl Rpp {
    /// The controller holding `path` (map frame), as after Nav2's `setPlan`, with kilted's
    /// start-up rule: `interpolate_curvature_after_goal` is turned off unless
    /// `use_fixed_curvature_lookahead` is on.
    pub fn new(path: &[Pose2], cfg: RppConfig) -> Self {
        let requested = cfg;
        let mut cfg = cfg;
        if !cfg.use_fixed_curvature_lookahead {
            cfg.interpolate_curvature_after_goal = false;
        }
        Self {
            cfg,
            requested,
            handler: PathHandler::densified(path, cfg.path_spacing),
            has_reached_xy_tolerance: false,
            costmap: None,
        }
    }

    /// The controller reading `costmap` for its cost regulation and collision detection.
    pub fn with_costmap(self, costmap: Arc<Costmap>) -> Self {
        Self {
            costmap: Some(costmap),
            ..self
        }
    }

    /// The cost regulation's speed from `linear_vel` \[m/s\] for the robot at
    /// `world_from_robot` (`costAtPose`, then [`cost_constraint`]); `linear_vel` without a
    /// costmap or with the regulation off.
    fn cost_regulated(
        &self,
        world_from_robot: Pose2,
        linear_vel: f64,
    ) -> Result<f64, TrackerError> {
        let (Some(costmap), true) = (
            &self.costmap,
            self.cfg.use_cost_regulated_linear_velocity_scaling,
        ) else {
            return Ok(linear_vel);
        };
        let pose_cost = costmap
            .cost_at(world_from_robot.x, world_from_robot.y)
            .ok_or(TrackerError::OffCostmap {
                x: world_from_robot.x,
                y: world_from_robot.y,
            })?;
        Ok(cost_constraint(
            &self.cfg,
            linear_vel,
            pose_cost,
            costmap.inscribed_radius(),
        ))
    }

    /// `use_collision_detection`: `Err` when the command (`v`, `w`) collides before the carrot
    /// (robot frame) ([`collision_imminent`]).
    fn check_collision(
        &self,
        world_from_robot: Pose2,
        v: f64,
        w: f64,
        carrot: Pose2,
    ) -> Result<(), TrackerError> {
        let (Some(costmap), true) = (&self.costmap, self.cfg.use_collision_detection) else {
            return Ok(());
        };
        let carrot_dist = carrot.x.hypot(carrot.y);
        if collision_imminent(&self.cfg, costmap, world_from_robot, v, w, carrot_dist) {
            return Err(TrackerError::CollisionAhead {
                x: world_from_robot.x,
                y: world_from_robot.y,
                v,
                w,
            });
        }
        Ok(())
    }

    /// The settings in force.
    pub fn config(&self) -> &RppConfig {
        &self.cfg
    }

    /// `shouldRotateToGoalHeading`: whether the carrot (robot frame) is within the goal
    /// tolerance (latched when `stateful`).
    pub fn should_rotate_to_goal(&mut self, carrot: Point2<f64>) -> bool {
        if !self.cfg.use_rotate_to_heading {
            return false;
        }
        let near = carrot.x.hypot(carrot.y) < self.cfg.goal_dist_tolerance;
        if self.cfg.stateful {
            self.has_reached_xy_tolerance |= near;
            return self.has_reached_xy_tolerance;
        }
        near
    }

    /// One cycle on an already transformed plan (`computeVelocityCommands` after
    /// `transformGlobalPlan`); `path_index` is filled in by the caller.
    fn command(
        &mut self,
        local: &LocalPlan,
        input: &TrackerInput,
    ) -> Result<TrackerOutput, TrackerError> {
        let remaining_m = self.handler.remaining_from(local.first);
        let cfg = self.cfg;
        let poses = &local.poses;
        let mut l = lookahead_distance(&cfg, input.v);
        let mut lc = cfg.curvature_lookahead_dist;
        if cfg.allow_reversing {
            let cusp = velocity_sign_change(poses);
            l = l.min(cusp);
            lc = lc.min(cusp);
        }
        let carrot = lookahead_point(l, poses, false);
        let mut rotate_carrot = carrot;
        let mut kappa = curvature(Point2::new(carrot.x, carrot.y));
        if cfg.use_fixed_curvature_lookahead {
            let after_goal = cfg.interpolate_curvature_after_goal && poses.len() >= 2;
            let c = lookahead_point(lc, poses, after_goal);
            rotate_carrot = c;
            kappa = curvature(Point2::new(c.x, c.y));
        }
        let sign = if cfg.allow_reversing && carrot.x < 0.0 {
            -1.0
        } else {
            1.0
        };
        let (rotate, angle_to_path) =
            should_rotate_to_path(&cfg, Point2::new(rotate_carrot.x, rotate_carrot.y), sign);
        let (v, w, regulated, mode) = if self.should_rotate_to_goal(Point2::new(carrot.x, carrot.y))
        {
            let goal = poses.last().map_or(0.0, |p| normalize_angle(p.yaw));
            let w = rotate_to_heading(&cfg, goal, input.w, input.dt);
            (0.0, w, 0.0, Mode::RotateToGoal)
        } else if rotate {
            let w = rotate_to_heading(&cfg, angle_to_path, input.w, input.dt);
            (0.0, w, 0.0, Mode::RotateToPath)
        } else {
            let cost_vel = self.cost_regulated(input.world_from_robot, cfg.desired_linear_vel)?;
            let v = apply_constraints_with_cost(
                &cfg,
                kappa,
                cost_vel,
                poses,
                cfg.desired_linear_vel,
                sign,
            );
            (v, v * kappa, v, Mode::Track)
        };
        self.check_collision(input.world_from_robot, v, w, carrot)?;
        Ok(TrackerOutput {
            v,
            w,
            world_from_target: in_world_frame(input.world_from_robot, carrot),
            curvature: kappa,
            regulated_v: regulated,
            set_speed: cfg.desired_linear_vel,
            mode,
            path_index: self.handler.source_index(local.first),
            remaining_m,
        })
    }
}

impl PathTracker for Rpp {
    fn update(&mut self, input: &TrackerInput) -> Result<TrackerOutput, TrackerError> {
        // transformGlobalPlan's `reject_unit_path`: the plan as pruned so far (which keeps at
        // least two poses of a longer one).
        let left = self
            .handler
            .plan()
            .len()
            .saturating_sub(self.handler.begin());
        if self.cfg.interpolate_curvature_after_goal && left == 1 {
            return Err(TrackerError::UnitPlan);
        }
        let local = self.handler.transform(
            input.world_from_robot,
            self.cfg.search_dist(),
            self.cfg.plan_extent(),
            true,
        )?;
        self.command(&local, input)
    }

    /// Kilted's `updateParametersCallback` for the settings that changed from those last
    /// given: every one but `approach_velocity_scaling_dist` (which the callback has no
    /// branch for) and `path_spacing` (covtune's, applied at restart) is taken as it is, the
    /// search distance included (the path handler takes it on the next cycle); a change
    /// [`live_refusal`] refuses is not applied; `interpolate_curvature_after_goal` keeps its
    /// start-up value until it is itself changed. The pruned plan and the goal latch stay.
    fn reconfigure(&mut self, cfg: &TrackerConfig) {
        let next = cfg.rpp;
        let mut in_force = next;
        in_force.approach_velocity_scaling_dist = self.cfg.approach_velocity_scaling_dist;
        in_force.path_spacing = self.cfg.path_spacing;
        if next.interpolate_curvature_after_goal == self.requested.interpolate_curvature_after_goal
        {
            in_force.interpolate_curvature_after_goal = self.cfg.interpolate_curvature_after_goal;
        }
        if live_refusal(&self.cfg, &next).is_some() {
            in_force.allow_reversing = self.cfg.allow_reversing;
        }
        self.cfg = in_force;
        self.requested = next;
    }

    fn name(&self) -> &'static str {
        "regulated_pure_pursuit"
    }
}

#[cfg(test)]
mod tests {
    //! The numbers of Nav2 kilted's `test_regulated_pp.cpp`, case by case.
    use super::*;

    fn p(x: f64, y: f64) -> Point2<f64> {
        Point2::new(x, y)
    }

    fn poses(xy: &[(f64, f64)]) -> Vec<Pose2> {
        xy.iter().map(|&(x, y)| Pose2::new(x, y, 0.0)).collect()
    }

    #[test]
    fn the_circle_crossings_are_nav2s() {
        let cases = [
            ((0.0, 0.0), (2.0, 0.0), 1.0, (1.0, 0.0)),
            ((0.0, 0.0), (-2.0, 0.0), 1.0, (-1.0, 0.0)),
            ((0.0, 0.0), (0.0, 2.0), 1.0, (0.0, 1.0)),
            ((0.0, 0.0), (0.0, -2.0), 1.0, (0.0, -1.0)),
            ((4.0, 0.0), (-1.0, 0.0), 2.0, (2.0, 0.0)),
            ((0.0, 4.0), (0.0, -0.5), 2.0, (0.0, 2.0)),
            ((2.0, 0.0), (0.0, 0.0), 2.0, (2.0, 0.0)),
            ((0.0, 0.0), (0.0, 2.0), 2.0, (0.0, 2.0)),
            ((0.0, 0.0), (6.0, 8.0), 5.0, (3.0, 4.0)),
            ((0.0, 0.0), (-6.0, -8.0), 5.0, (-3.0, -4.0)),
            ((0.0, 0.0), (-6.0, 8.0), 5.0, (-3.0, 4.0)),
            ((0.0, 0.0), (6.0, -8.0), 5.0, (3.0, -4.0)),
        ];
        for ((x1, y1), (x2, y2), r, (ex, ey)) in cases {
            let q = circle_segment_intersection(p(x1, y1), p(x2, y2), r);
            // EXPECT_DOUBLE_EQ: within 4 ulps.
            let close = |a: f64, b: f64| (a - b).abs() <= 4.0 * f64::EPSILON * b.abs().max(1.0);
            assert!(
                close(q.x, ex) && close(q.y, ey),
                "{x1},{y1}->{x2},{y2} r {r}: {q}"
            );
            assert!(close(q.x.hypot(q.y), r));
        }
    }

    #[test]
    fn the_carrot_projects_past_the_goal_on_the_circle() {
        let d = 10.0 * std::f64::consts::FRAC_1_SQRT_2;
        type Case<'a> = (&'a [(f64, f64)], (f64, f64));
        let cases: [Case; 9] = [
            (
                &[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0)],
                (10.0, 0.0),
            ),
            (&[(2.0, 0.0), (3.0, 0.0)], (10.0, 0.0)),
            (&[(2.0, 2.0), (3.0, 3.0)], (d, d)),
            (&[(0.0, 2.0), (0.0, 3.0)], (0.0, 10.0)),
            (&[(-2.0, 2.0), (-3.0, 3.0)], (-d, d)),
            (&[(-2.0, 0.0), (-3.0, 0.0)], (-10.0, 0.0)),
            (&[(-2.0, -2.0), (-3.0, -3.0)], (-d, -d)),
            (&[(0.0, -2.0), (0.0, -3.0)], (0.0, -10.0)),
            (&[(2.0, -2.0), (3.0, -3.0)], (d, -d)),
        ];
        for (path, (ex, ey)) in cases {
            let c = lookahead_point(10.0, &poses(path), true);
            let tol = f32::EPSILON as f64 * 10.0;
            assert!(
                (c.x - ex).abs() < tol && (c.y - ey).abs() < tol,
                "{path:?}: {c:?}"
            );
        }
    }

    #[test]
    fn the_lookahead_is_fixed_or_speed_scaled_and_clamped() {
        let mut cfg = RppConfig::default();
        assert_eq!(lookahead_distance(&cfg, 0.0), 0.6);
        assert_eq!(lookahead_distance(&cfg, 10.0), 0.6);
        cfg.use_velocity_scaled_lookahead_dist = true;
        assert_eq!(lookahead_distance(&cfg, 10.0), 0.9);
        assert!((lookahead_distance(&cfg, 0.35) - 0.525).abs() < 1e-4);
        assert_eq!(lookahead_distance(&cfg, 0.0), 0.3);
        let path: Vec<Pose2> = (0..10).map(|i| Pose2::new(i as f64, 0.0, 0.0)).collect();
        assert_eq!(lookahead_point(1.0, &path, false).x, 1.0);
        assert_eq!(lookahead_point(3.8, &path, false).x, 3.8);
    }

    #[test]
    fn a_cusp_is_found_at_its_distance() {
        let cusp = poses(&[(1.0, 1.0), (2.0, 2.0), (-1.0, -1.0)]);
        assert_eq!(velocity_sign_change(&cusp), 8.0f64.sqrt());
        let straight = poses(&[(1.0, 1.0), (2.0, 2.0), (3.0, 3.0)]);
        assert_eq!(velocity_sign_change(&straight), f64::INFINITY);
        // An in-place rotation counts as one.
        let turn = vec![
            Pose2::new(1.0, 0.0, 0.0),
            Pose2::new(2.0, 0.0, 0.0),
            Pose2::new(2.0, 0.0, 1.0),
        ];
        assert_eq!(velocity_sign_change(&turn), 2.0);
    }

    #[test]
    fn the_rotations_start_where_nav2s_do_and_take_nav2s_rates() {
        let cfg = RppConfig::default();
        assert!(!should_rotate_to_path(&cfg, p(0.0, 0.0), 1.0).0);
        assert!(!should_rotate_to_path(&cfg, p(0.5, 0.25), 1.0).0);
        assert!(should_rotate_to_path(&cfg, p(0.5, 1.0), 1.0).0);
        let stateless = RppConfig {
            stateful: false,
            ..cfg
        };
        let mut rpp = Rpp::new(&[], stateless);
        assert!(rpp.should_rotate_to_goal(p(0.0, 0.0)));
        assert!(rpp.should_rotate_to_goal(p(0.0, 0.24)));
        assert!(!rpp.should_rotate_to_goal(p(0.0, 0.26)));
        let dt = 0.05;
        assert_eq!(rotate_to_heading(&cfg, 0.4, 1.75, dt), 1.6);
        assert_eq!(rotate_to_heading(&cfg, -0.4, -1.75, dt), -1.6);
        assert!((rotate_to_heading(&cfg, 0.4, 0.0, dt) - 0.16).abs() < 0.01);
        assert!((rotate_to_heading(&cfg, 0.4, 1.0, dt) - 1.16).abs() < 0.01);
        assert!((rotate_to_heading(&cfg, -0.4, 1.0, dt) - 0.84).abs() < 0.01);
        let mut stateful = Rpp::new(&[], cfg);
        assert!(!stateful.should_rotate_to_goal(p(0.0, 0.26)));
        assert!(stateful.should_rotate_to_goal(p(0.0, 0.24)));
        assert!(stateful.should_rotate_to_goal(p(0.0, 0.26)), "latched");
    }

    #[test]
    fn the_constraints_give_nav2s_speeds() {
        let cfg = RppConfig::default();
        // generate_path(origin, 0.1, Straight(1.6)): 17 poses, x = 0 .. 1.6.
        let no_approach: Vec<Pose2> = (0..17)
            .map(|i| Pose2::new(0.1 * i as f64, 0.0, 0.0))
            .collect();
        assert_eq!(apply_constraints(&cfg, 0.5, &no_approach, 0.0, 1.0), 0.25);
        assert!((apply_constraints(&cfg, 0.7407, &no_approach, 1.0, 1.0) - 0.5).abs() < 0.01);
        assert!((apply_constraints(&cfg, 1000.0, &no_approach, 1.0, 1.0) - 0.25).abs() < 0.01);
        let approach = [Pose2::new(0.0, 0.0, 0.0)];
        assert!((apply_constraints(&cfg, 0.0, &approach, 1.0, 1.0) - 0.05).abs() < 0.01);
        // By hand: radius 0.5 < 0.9 scales 0.5 m/s by 0.5 / 0.9.
        assert!((curvature_constraint(0.5, 2.0, 0.9) - 0.5 * 0.5 / 0.9).abs() < 1e-15);
        // Halfway into the approach distance, half the speed; reversing keeps the sign.
        let half = [Pose2::new(0.0, 0.0, 0.0), Pose2::new(0.3, 0.0, 0.0)];
        assert!((apply_constraints(&cfg, 0.0, &half, 0.5, -1.0) + 0.25).abs() < 1e-12);
    }

    #[test]
    fn the_cost_regulation_reads_the_distance_back_from_the_cost() {
        let cfg = RppConfig::default();
        // By hand, inscribed radius 0.5, k = 3: cost 100 -> 0.5 + ln(253 / 100) / 3 = 0.8094 m,
        // beyond cost_scaling_dist 0.6: no slowdown. Cost 253 -> 0.5 m: 0.5 / 0.6 of the speed.
        assert_eq!(cost_constraint(&cfg, 0.5, 100, 0.5), 0.5);
        let v = cost_constraint(&cfg, 0.5, 253, 0.5);
        assert!((v - 0.5 * 0.5 / 0.6).abs() < 1e-6, "{v}");
        // Cost 200 -> 0.5 + ln(1.265) / 3 = 0.5784 m.
        let d = 0.5 + (253.0f64 / 200.0).ln() / 3.0;
        assert!((cost_constraint(&cfg, 0.5, 200, 0.5) - 0.5 * d / 0.6).abs() < 1e-6);
        // Free and unknown cells leave the speed.
        assert_eq!(cost_constraint(&cfg, 0.5, FREE_SPACE, 0.5), 0.5);
        assert_eq!(cost_constraint(&cfg, 0.5, NO_INFORMATION, 0.5), 0.5);
        // The lower of cost and curvature, floored at regulated_linear_scaling_min_speed.
        let path = [Pose2::new(0.0, 0.0, 0.0), Pose2::new(5.0, 0.0, 0.0)];
        assert_eq!(
            apply_constraints_with_cost(&cfg, 0.0, 0.3, &path, 0.5, 1.0),
            0.3
        );
        assert_eq!(
            apply_constraints_with_cost(&cfg, 0.0, 0.1, &path, 0.5, 1.0),
            0.25
        );
    }

    /// A 10 x 4 m room at 0.05 m with a wall row at y = 0 (cells y < 0.1 m) and at x >= 9.5.
    fn walled(robot_radius: f64) -> Arc<Costmap> {
        let (w, h) = (200, 80);
        let mut data = vec![0i8; w * h];
        for y in 0..h {
            for x in 0..w {
                if y < 2 || x >= 190 {
                    data[y * w + x] = 100;
                }
            }
        }
        let grid = crate::map::OccupancyGrid {
            width: w,
            height: h,
            resolution: 0.05,
            origin_x: 0.0,
            origin_y: 0.0,
            data,
        };
        let cfg = crate::costmap::InflationConfig {
            robot_radius,
            ..crate::costmap::InflationConfig::default()
        };
        Arc::new(Costmap::from_grid(&grid, &cfg))
    }

    fn along(y: f64, x_end: f64) -> Vec<Pose2> {
        along_from(1.0, y, x_end)
    }

    /// A plan along y from `x_start` to `x_end` heading +x.
    fn along_from(x_start: f64, y: f64, x_end: f64) -> Vec<Pose2> {
        vec![Pose2::new(x_start, y, 0.0), Pose2::new(x_end, y, 0.0)]
    }

    fn cruising(x: f64, y: f64) -> TrackerInput {
        TrackerInput {
            world_from_robot: Pose2::new(x, y, 0.0),
            v: 0.5,
            w: 0.0,
            dt: 0.05,
        }
    }

    #[test]
    fn near_a_wall_the_cost_regulation_slows_the_robot() {
        // 0.23 m off the wall's face (0.1 m) with a 0.2 m robot (padded: 0.21 m): its cell is 5
        // cells from the wall, cost 162, read back as 0.36 m (< 0.6); 2 m away the cost is 0.
        let near = 0.33;
        let mut rpp = Rpp::new(&along(near, 8.0), RppConfig::default()).with_costmap(walled(0.2));
        let out = rpp.update(&cruising(2.0, near)).unwrap();
        assert!(out.v < 0.5 && out.v >= 0.25, "{}", out.v);
        let mut far = Rpp::new(&along(2.0, 8.0), RppConfig::default()).with_costmap(walled(0.2));
        assert_eq!(far.update(&cruising(2.0, 2.0)).unwrap().v, 0.5);
        // Off: full speed by the wall too.
        let off = RppConfig {
            use_cost_regulated_linear_velocity_scaling: false,
            ..RppConfig::default()
        };
        let mut rpp = Rpp::new(&along(near, 8.0), off).with_costmap(walled(0.2));
        assert_eq!(rpp.update(&cruising(2.0, near)).unwrap().v, 0.5);
    }

    #[test]
    fn a_wall_ahead_within_the_time_to_collision_is_nav2s_no_valid_control() {
        // Heading for the wall at x = 9.5 along y = 2: the arc is checked 0.45 m ahead (nine
        // steps of a cell within 1 s at 0.5 m/s, inside the carrot's 0.6 m), so the footprint
        // (0.21 m) meets the wall from 0.66 m away. The plan starts within the pruning's
        // search distance of both robot poses.
        let mut rpp =
            Rpp::new(&along_from(7.5, 2.0, 9.8), RppConfig::default()).with_costmap(walled(0.2));
        assert!(rpp.update(&cruising(8.0, 2.0)).is_ok(), "1.5 m away");
        let err = rpp.update(&cruising(8.9, 2.0)).unwrap_err();
        assert!(
            matches!(err, TrackerError::CollisionAhead { .. }),
            "0.6 m away: {err}"
        );
        assert!(err.to_string().contains("use_collision_detection"), "{err}");
        // Without the check, or without a costmap, the command stands.
        let off = RppConfig {
            use_collision_detection: false,
            ..RppConfig::default()
        };
        let mut rpp = Rpp::new(&along_from(7.5, 2.0, 9.8), off).with_costmap(walled(0.2));
        assert!(rpp.update(&cruising(8.9, 2.0)).is_ok());
        assert!(
            Rpp::new(&along_from(7.5, 2.0, 9.8), RppConfig::default())
                .update(&cruising(8.9, 2.0))
                .is_ok()
        );
        // A footprint over the wall now is a collision whatever the command.
        let mut touching =
            Rpp::new(&along(0.25, 8.0), RppConfig::default()).with_costmap(walled(0.2));
        assert!(touching.update(&cruising(2.0, 0.25)).is_err());
    }

    #[test]
    fn on_a_straight_plan_it_cruises_with_the_carrot_on_the_circle() {
        let path: Vec<Pose2> = (0..40)
            .map(|i| Pose2::new(0.1 * i as f64, 0.0, 0.0))
            .collect();
        let mut rpp = Rpp::new(&path, RppConfig::default());
        // 0.1 m left of the line, heading along it.
        let input = TrackerInput {
            world_from_robot: Pose2::new(1.0, 0.1, 0.0),
            v: 0.5,
            w: 0.0,
            dt: 0.05,
        };
        let out = rpp.update(&input).unwrap();
        let dx = (0.36f64 - 0.01).sqrt();
        assert!((out.world_from_target.x - (1.0 + dx)).abs() < 1e-12);
        assert!(out.world_from_target.y.abs() < 1e-12);
        // kappa = 2 y / L^2 with y = -0.1, L = 0.6; radius 1.8 > 0.9: full speed.
        assert!((out.curvature + 0.2 / 0.36).abs() < 1e-12);
        assert_eq!(out.v, 0.5);
        assert!((out.w - 0.5 * out.curvature).abs() < 1e-15);
        assert_eq!(out.mode, Mode::Track);
        assert_eq!(out.path_index, 10);
    }

    #[test]
    fn a_carrot_far_off_the_heading_turns_the_robot_in_place() {
        let path: Vec<Pose2> = (0..20)
            .map(|i| Pose2::new(0.0, 0.1 * i as f64, 0.0))
            .collect();
        let mut rpp = Rpp::new(&path, RppConfig::default());
        // Facing +x, the path runs along +y: the carrot is 90 degrees to the left.
        let input = TrackerInput {
            world_from_robot: Pose2::new(0.0, 0.0, 0.0),
            v: 0.0,
            w: 0.0,
            dt: 0.05,
        };
        let out = rpp.update(&input).unwrap();
        assert_eq!(out.mode, Mode::RotateToPath);
        assert_eq!(out.v, 0.0);
        // From rest: 3.2 rad/s^2 for 0.05 s.
        assert!((out.w - 0.16).abs() < 1e-12);
    }

    fn straight(n: usize) -> Vec<Pose2> {
        (0..n)
            .map(|i| Pose2::new(0.1 * i as f64, 0.0, 0.0))
            .collect()
    }

    fn at_start() -> TrackerInput {
        TrackerInput {
            world_from_robot: Pose2::new(0.0, 0.0, 0.0),
            v: 0.0,
            w: 0.0,
            dt: 0.05,
        }
    }

    #[test]
    fn the_default_search_distance_and_extent_are_half_nav2s_default_costmap() {
        let c = RppConfig::default();
        // 3 m of 0.05 m cells: (60 - 1 + 0.5) * 0.05 = 2.975 m, half of it.
        assert_eq!((c.search_dist(), c.plan_extent()), (1.4875, 1.4875));
        let set = RppConfig {
            max_robot_pose_search_dist: Some(2.0),
            local_plan_extent: Some(0.7),
            ..c
        };
        assert_eq!((set.search_dist(), set.plan_extent()), (2.0, 0.7));
    }

    #[test]
    fn start_up_turns_interpolate_curvature_after_goal_off_without_fixed_curvature_lookahead() {
        let asked = RppConfig {
            interpolate_curvature_after_goal: true,
            ..RppConfig::default()
        };
        let rpp = Rpp::new(&straight(5), asked);
        assert!(!rpp.config().interpolate_curvature_after_goal);
        let fixed = RppConfig {
            use_fixed_curvature_lookahead: true,
            ..asked
        };
        assert!(
            Rpp::new(&straight(5), fixed)
                .config()
                .interpolate_curvature_after_goal
        );
    }

    #[test]
    fn a_single_pose_plan_is_refused_while_interpolate_curvature_after_goal_is_on() {
        let on = RppConfig {
            use_fixed_curvature_lookahead: true,
            interpolate_curvature_after_goal: true,
            ..RppConfig::default()
        };
        let one = straight(1);
        assert_eq!(
            Rpp::new(&one, on).update(&at_start()),
            Err(TrackerError::UnitPlan)
        );
        let off = RppConfig {
            interpolate_curvature_after_goal: false,
            ..on
        };
        assert_ne!(
            Rpp::new(&one, off).update(&at_start()),
            Err(TrackerError::UnitPlan)
        );
        // A longer plan is never pruned below two poses: not refused at its end.
        let mut rpp = Rpp::new(&straight(3), on);
        let at_end = TrackerInput {
            world_from_robot: Pose2::new(0.2, 0.0, 0.0),
            ..at_start()
        };
        assert!(rpp.update(&at_end).is_ok());
        assert!(rpp.update(&at_end).is_ok());
    }

    #[test]
    fn a_live_change_keeps_approach_velocity_scaling_dist_and_takes_the_search_distance() {
        let mut rpp = Rpp::new(&straight(20), RppConfig::default());
        let mut cfg = TrackerConfig::default();
        cfg.rpp.approach_velocity_scaling_dist = 2.0;
        cfg.rpp.max_robot_pose_search_dist = Some(3.0);
        cfg.rpp.desired_linear_vel = 0.7;
        rpp.reconfigure(&cfg);
        let c = rpp.config();
        assert_eq!(
            c.approach_velocity_scaling_dist, 0.6,
            "kilted has no branch for it"
        );
        assert_eq!((c.search_dist(), c.desired_linear_vel), (3.0, 0.7));
    }

    #[test]
    fn turning_allow_reversing_on_live_is_refused_while_use_rotate_to_heading_is_on() {
        let now = RppConfig::default();
        let reversing = RppConfig {
            allow_reversing: true,
            ..now
        };
        assert!(live_refusal(&now, &reversing).is_some());
        let mut rpp = Rpp::new(&straight(20), now);
        let mut cfg = TrackerConfig {
            rpp: reversing,
            ..TrackerConfig::default()
        };
        cfg.rpp.desired_linear_vel = 0.7;
        rpp.reconfigure(&cfg);
        assert!(!rpp.config().allow_reversing, "refused");
        assert_eq!(rpp.config().desired_linear_vel, 0.7, "the rest taken");
        // Both on from the start is accepted (kilted's start-up has no check).
        assert!(Rpp::new(&straight(20), reversing).config().allow_reversing);
        // With use_rotate_to_heading turned off, it passes.
        cfg.rpp.use_rotate_to_heading = false;
        assert_eq!(live_refusal(&now, &cfg.rpp), None);
        rpp.reconfigure(&cfg);
        assert!(rpp.config().allow_reversing && !rpp.config().use_rotate_to_heading);
    }

    #[test]
    fn interpolate_curvature_after_goal_keeps_its_start_up_value_until_it_is_changed() {
        let asked = RppConfig {
            interpolate_curvature_after_goal: true,
            ..RppConfig::default()
        };
        let mut rpp = Rpp::new(&straight(20), asked);
        let mut cfg = TrackerConfig {
            rpp: asked,
            ..TrackerConfig::default()
        };
        cfg.rpp.desired_linear_vel = 0.7;
        rpp.reconfigure(&cfg);
        assert!(
            !rpp.config().interpolate_curvature_after_goal,
            "not changed: still off"
        );
        cfg.rpp.interpolate_curvature_after_goal = false;
        rpp.reconfigure(&cfg);
        cfg.rpp.interpolate_curvature_after_goal = true;
        rpp.reconfigure(&cfg);
        // Changed live: set as given (kilted's callback has no start-up rule).
        assert!(rpp.config().interpolate_curvature_after_goal);
    }

    #[test]
    fn reversing_drives_backwards_to_a_carrot_behind() {
        let path: Vec<Pose2> = (0..20)
            .map(|i| Pose2::new(-0.1 * i as f64, 0.0, 0.0))
            .collect();
        let cfg = RppConfig {
            allow_reversing: true,
            use_rotate_to_heading: false,
            ..RppConfig::default()
        };
        let mut rpp = Rpp::new(&path, cfg);
        let input = TrackerInput {
            world_from_robot: Pose2::new(0.0, 0.0, 0.0),
            v: 0.0,
            w: 0.0,
            dt: 0.05,
        };
        let out = rpp.update(&input).unwrap();
        assert_eq!(out.v, -0.5);
        assert_eq!(out.w, 0.0);
    }
}
