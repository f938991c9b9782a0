//! Nav2's Graceful Motion Controller (`nav2_graceful_controller`, kilted), a path tracker:
//! point stabilisation on a motion target taken from the plan, with Park and Kuipers' smooth
//! control law (ICRA 2011) in egocentric polar coordinates.
//!
//! On every tick ([`Graceful::update`]) the plan is pruned and transformed into the robot frame
//! ([`PathHandler::transform`]), given orientations where it has none
//! ([`validate_orientations`]), and then:
//! - within `goal_dist_tolerance` of plan length from the goal (latched), the robot turns in
//!   place to the goal's heading ([`rotate_to_target`]);
//! - otherwise the motion target is the farthest plan pose at most `max_lookahead` along the
//!   plan; the robot turns in place toward it first if it lies far to a side (once per plan),
//!   and else drives by the control law ([`regular_velocity`]).
//!
//! Departures from Nav2, each because covtune has no costmap:
//! - No collision checks. Nav2 simulates the trajectory to each candidate target and takes the
//!   first collision-free one; here the first candidate (the farthest within `max_lookahead`)
//!   is always taken, and the simulation, which changes nothing else, is not run.
//! - The plan is densified to `path_spacing` before the controller sees it: Nav2's targets are
//!   plan vertices only, and a coverage plan's long straight segments would leave no vertex
//!   between `min_lookahead` and `max_lookahead` (Nav2 then aborts).
//! - The local plan's Euclidean cut and the default closest-pose search distance come from
//!   the size of a costmap covtune does not build (`[local_costmap]`, as Nav2 derives them);
//!   `local_plan_extent` can set the cut instead.

use std::f64::consts::PI;

use super::{
    LocalCostmapConfig, LocalPlan, Mode, PathHandler, PathTracker, TrackerConfig, TrackerError,
    TrackerInput, TrackerOutput, cpp_clamp, in_world_frame,
};
use crate::geom::{Pose2, normalize_angle};

/// Settings of the Graceful controller (`[graceful]`): Nav2's parameters under their Nav2 names
/// and defaults, and covtune's three of its own (`path_spacing`, `local_plan_extent`,
/// `goal_dist_tolerance`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GracefulConfig {
    /// While the goal is farther than `max_lookahead` along the plan, a candidate target closer
    /// than this (along the plan) ends the search without a target \[m\]. Nav2 default 0.25.
    pub min_lookahead: f64,
    /// Largest distance along the plan of the motion target, and the "near the goal" threshold
    /// on the plan's length \[m\]. Nav2 default 1.0. Typical 0.5..2.
    pub max_lookahead: f64,
    /// Integrated distance along the plan, from the first unpruned pose, within which the pose
    /// closest to the robot is searched \[m\]; negative searches the whole plan (Nav2's
    /// startup rule); `None` is Nav2's default, half the local costmap's x size
    /// ([`LocalCostmapConfig::default_search_dist`], 1.4875 for Nav2's default costmap). Read
    /// at construction only: Nav2 does not update it dynamically.
    pub max_robot_pose_search_dist: Option<f64>,
    /// Control-law gain on phi, the target's orientation relative to the line of sight (k1 in
    /// Park and Kuipers) \[dimensionless\]. Nav2 default 2.0.
    pub k_phi: f64,
    /// Control-law gain on delta, the robot's heading relative to the line of sight (k2)
    /// \[dimensionless\]. Nav2 default 1.0.
    pub k_delta: f64,
    /// Rate at which the speed drops with the curvature \[dimensionless\]. Nav2 default 0.4.
    pub beta: f64,
    /// Sharpness (exponent) of the speed drop with the curvature \[dimensionless\]. Nav2
    /// default 2.0.
    pub lambda: f64,
    /// Lower clamp of the control law's speed \[m/s\] (the speed can still drop below it when
    /// the yaw rate saturates). Nav2 default 0.1.
    pub v_linear_min: f64,
    /// Upper clamp of the control law's speed \[m/s\]. Nav2 default 0.5.
    pub v_linear_max: f64,
    /// Clamp of the control law's yaw rate, and the scale of the in-place rotations
    /// \[rad/s\]. Nav2 default 1.0.
    pub v_angular_max: f64,
    /// Smallest yaw rate of an in-place rotation \[rad/s\]. Nav2 default 0.25.
    pub v_angular_min_in_place: f64,
    /// Distance to the target under which the speed is scaled down, `v <= v_linear_max * r /
    /// slowdown_radius` \[m\]. Nav2 default 1.5 (with `max_lookahead` 1.0 it always binds).
    pub slowdown_radius: f64,
    /// Turn in place toward the first motion target while it lies more than
    /// `initial_rotation_tolerance` to a side (once per plan). Nav2 default true. Cannot be on
    /// together with `allow_backward`.
    pub initial_rotation: bool,
    /// Bearing of the target above which the initial rotation runs, and below which it ends
    /// \[rad\]. Nav2 default 0.75.
    pub initial_rotation_tolerance: f64,
    /// Near the goal (plan shorter than `max_lookahead`), aim each target along the line of
    /// sight instead of its own heading, and leave the goal's heading to the final rotation.
    /// Nav2 default true.
    pub prefer_final_rotation: bool,
    /// In-place rotations command `rotation_scaling_factor * angle * v_angular_max`
    /// \[1/s\]. Nav2 default 0.5.
    pub rotation_scaling_factor: f64,
    /// Reverse to targets behind the robot (x < 0 in the robot frame). Nav2 default false.
    /// Cannot be on together with `initial_rotation`.
    pub allow_backward: bool,
    /// covtune: the plan is densified to at most this spacing before the controller sees it
    /// (Nav2's targets are plan vertices only) \[m\]; 0 or less leaves it as it is. Default
    /// 0.05. Applies at restart only: a running tracker keeps its densified plan.
    pub path_spacing: f64,
    /// covtune: the transformed plan ends before its first pose farther than this from the
    /// robot \[m\]; `None` is Nav2's rule, half the local costmap's larger side
    /// ([`LocalCostmapConfig::max_extent`], 1.4875 for Nav2's default costmap).
    pub local_plan_extent: Option<f64>,
    /// The local costmap whose size the two above default to. Set from `[local_costmap]`
    /// ([`TrackerConfig::wired`]).
    pub costmap: LocalCostmapConfig,
    /// The goal checker's `xy_goal_tolerance`, as Nav2 reads it each cycle: a plan shorter
    /// than this starts the final rotation \[m\]. Default 0.25 (SimpleGoalChecker's).
    pub goal_dist_tolerance: f64,
}

impl Default for GracefulConfig {
    fn default() -> Self {
        Self {
            min_lookahead: 0.25,
            max_lookahead: 1.0,
            max_robot_pose_search_dist: None,
            k_phi: 2.0,
            k_delta: 1.0,
            beta: 0.4,
            lambda: 2.0,
            v_linear_min: 0.1,
            v_linear_max: 0.5,
            v_angular_max: 1.0,
            v_angular_min_in_place: 0.25,
            slowdown_radius: 1.5,
            initial_rotation: true,
            initial_rotation_tolerance: 0.75,
            prefer_final_rotation: true,
            rotation_scaling_factor: 0.5,
            allow_backward: false,
            path_spacing: 0.05,
            local_plan_extent: None,
            costmap: LocalCostmapConfig::default(),
            goal_dist_tolerance: 0.25,
        }
    }
}

impl GracefulConfig {
    /// The search distance as set: `max_robot_pose_search_dist`, or half the local costmap's
    /// x size where the preset leaves it unset (Nav2's default) \[m\].
    pub fn search_dist(&self) -> f64 {
        self.costmap.search_dist(self.max_robot_pose_search_dist)
    }

    /// The local plan's extent in force \[m\]: `local_plan_extent`, or half the local
    /// costmap's larger side (Nav2's `PathHandler`).
    pub fn plan_extent(&self) -> f64 {
        self.costmap.plan_extent(self.local_plan_extent)
    }
}

/// Egocentric polar coordinates of a target seen from a pose (Nav2's
/// `EgocentricPolarCoordinates`), in single precision as Nav2 stores them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EgoPolar {
    /// Distance from the pose to the target \[m\].
    pub r: f32,
    /// The target's orientation relative to the line of sight, in (-pi, pi] \[rad\].
    pub phi: f32,
    /// The pose's heading relative to the line of sight, in (-pi, pi] \[rad\].
    pub delta: f32,
}

impl EgoPolar {
    /// The coordinates of `target` seen from `current` (both in one frame); `backward`
    /// measures the line of sight from the rear. Nav2's arithmetic: the offsets, the line of
    /// sight and the results are rounded to f32 where Nav2 stores floats; the angle sums and
    /// their wrapping are in f64. Coincident poses give r = 0, phi = the target's yaw and delta
    /// = the current yaw (wrapped).
    pub fn from_poses(target: Pose2, current: Pose2, backward: bool) -> Self {
        let dx = (target.x - current.x) as f32;
        let dy = (target.y - current.y) as f32;
        // The negated bearing; reversing adds pi in double precision, then rounds.
        let forward = (-dy).atan2(dx);
        let line_of_sight = if backward {
            (f64::from(forward) + PI) as f32
        } else {
            forward
        };
        let los = f64::from(line_of_sight);
        Self {
            r: (dx * dx + dy * dy).sqrt(),
            phi: normalize_angle(target.yaw + los) as f32,
            delta: normalize_angle(current.yaw + los) as f32,
        }
    }
}

/// The control law's curvature for a target at egocentric polar coordinates (`r` \[m\], `phi`
/// \[rad\], `delta` \[rad\]) \[1/m\] (positive: to the left):
/// `-(1/r) (k_delta (delta - atan(-k_phi phi)) + (1 + k_phi / (1 + (k_phi phi)^2)) sin delta)`.
/// As in Nav2 there is no guard for `r = 0`.
pub fn curvature(k_phi: f64, k_delta: f64, r: f64, phi: f64, delta: f64) -> f64 {
    let prop_term = k_delta * (delta - (-k_phi * phi).atan());
    let feedback_term = (1.0 + k_phi / (1.0 + (k_phi * phi).powi(2))) * delta.sin();
    -1.0 / r * (prop_term + feedback_term)
}

/// What the control law commands toward a target.
#[derive(Clone, Copy, Debug, PartialEq)]
struct LawCommand {
    /// Forward speed \[m/s\] (negative when reversing).
    v: f64,
    /// Yaw rate \[rad/s\].
    w: f64,
    /// Curvature after the reversing sign flip \[1/m\].
    curvature: f64,
}

/// `std::min(a, b)`: `a` unless `b < a` (so a NaN `b` gives `a`).
fn cpp_min(a: f64, b: f64) -> f64 {
    if b < a { b } else { a }
}

/// `std::max(a, b)`: `a` unless `a < b`.
fn cpp_max(a: f64, b: f64) -> f64 {
    if a < b { b } else { a }
}

/// Nav2's `calculateRegularVelocity`, step for step, with the curvature it steered by.
fn control_law(cfg: &GracefulConfig, target: Pose2, current: Pose2, backward: bool) -> LawCommand {
    let ego = EgoPolar::from_poses(target, current, backward);
    let r = f64::from(ego.r);
    let mut kappa = curvature(
        cfg.k_phi,
        cfg.k_delta,
        r,
        f64::from(ego.phi),
        f64::from(ego.delta),
    );
    // 1. Reversing drives the mirrored law: the curvature flips before the speed law.
    if backward {
        kappa = -kappa;
    }
    // 2. Slower on sharper curves.
    let mut v = cfg.v_linear_max / (1.0 + cfg.beta * kappa.abs().powf(cfg.lambda));
    // 3. Slower near the target.
    v = cpp_min(cfg.v_linear_max * (r / cfg.slowdown_radius), v);
    // 4.-5. Clamp, then sign.
    v = cpp_clamp(v, cfg.v_linear_min, cfg.v_linear_max);
    if backward {
        v = -v;
    }
    // 6.-8. The yaw rate is clamped and the speed re-derived from it, keeping the curvature.
    let w = cpp_clamp(kappa * v, -cfg.v_angular_max, cfg.v_angular_max);
    if kappa != 0.0 {
        v = w / kappa;
    }
    LawCommand {
        v,
        w,
        curvature: kappa,
    }
}

/// The control law's command `(v, w)` (forward speed \[m/s\], yaw rate \[rad/s\]) from
/// `current` toward `target` (one frame), reversing when `backward` (Nav2's
/// `calculateRegularVelocity`). Reads `k_phi`,
/// `k_delta`, `beta`, `lambda`, `slowdown_radius`, `v_linear_min`, `v_linear_max` and
/// `v_angular_max`. When the yaw rate saturates, the speed drops with it (possibly below
/// `v_linear_min`) so that the curvature is kept.
pub fn regular_velocity(
    cfg: &GracefulConfig,
    target: Pose2,
    current: Pose2,
    backward: bool,
) -> (f64, f64) {
    let law = control_law(cfg, target, current, backward);
    (law.v, law.w)
}

/// `current` after `dt` \[s\] of the control law's command toward `target` (Nav2's
/// `calculateNextPose`): one explicit Euler step, the position moved along the pre-step yaw.
pub fn next_pose(
    cfg: &GracefulConfig,
    dt: f64,
    target: Pose2,
    current: Pose2,
    backward: bool,
) -> Pose2 {
    let (v, w) = regular_velocity(cfg, target, current, backward);
    let yaw = current.yaw;
    Pose2::new(
        current.x + v * dt * yaw.cos(),
        current.y + v * dt * yaw.sin(),
        yaw + w * dt,
    )
}

/// The in-place yaw rate toward a heading `angle` \[rad\] away \[rad/s\] (Nav2's
/// `rotateToTarget`): `rotation_scaling_factor * angle * v_angular_max`, raised to at least
/// `v_angular_min_in_place` in magnitude and not capped (it exceeds `v_angular_max` when
/// `rotation_scaling_factor * |angle| > 1`). An angle of +0 turns left at the minimum.
pub fn rotate_to_target(cfg: &GracefulConfig, angle: f64) -> f64 {
    let w = cfg.rotation_scaling_factor * angle * cfg.v_angular_max;
    1.0_f64.copysign(w) * cpp_max(w.abs(), cfg.v_angular_min_in_place)
}

/// Nav2's `validateOrientations`: when no interior pose's yaw is below `path[1]`'s by more
/// than 1e-6 \[rad\] (Nav2's test is signed: interior yaws *above* `path[1]`'s do not count),
/// every pose but the last is turned toward the next one. Paths of fewer than three poses are
/// left alone; the last pose (the goal) always keeps its yaw.
pub fn validate_orientations(path: &mut [Pose2]) {
    let n = path.len();
    if n < 3 {
        return;
    }
    let initial_yaw = path[1].yaw;
    // angles::shortest_angular_distance(this, initial) = normalize(initial - this).
    if path[2..n - 1]
        .iter()
        .any(|p| normalize_angle(initial_yaw - p.yaw) > 1e-6)
    {
        return;
    }
    for i in 0..n - 1 {
        let (dx, dy) = (path[i + 1].x - path[i].x, path[i + 1].y - path[i].y);
        path[i].yaw = dy.atan2(dx);
    }
}

/// Distance along the plan from the robot to each pose \[m\]: the first is the straight line
/// from the robot (Nav2's `computeDistanceAlongPath`).
fn distances_along(poses: &[Pose2]) -> Vec<f64> {
    let mut d = Vec::with_capacity(poses.len());
    let Some(first) = poses.first() else {
        return d;
    };
    let mut sum = first.x.hypot(first.y);
    d.push(sum);
    for w in poses.windows(2) {
        sum += (w[1].x - w[0].x).hypot(w[1].y - w[0].y);
        d.push(sum);
    }
    d
}

/// The flags after a live change, as Nav2's dynamic parameters apply it: turning
/// `initial_rotation` on while `allow_backward` is on is ignored, and the other way round.
/// Nav2 applies one parameter at a time in the order given; from a whole new configuration the
/// flags are applied in the order that lets the request through where some order would:
/// turning a flag off before turning the other on, and `initial_rotation` (declared first)
/// before `allow_backward` when both are turned on at once.
fn exclusive_flags(current: &GracefulConfig, requested: &GracefulConfig) -> (bool, bool) {
    let mut initial_rotation = current.initial_rotation && requested.initial_rotation;
    let mut allow_backward = current.allow_backward && requested.allow_backward;
    if requested.initial_rotation && !allow_backward {
        initial_rotation = true;
    }
    if requested.allow_backward && !initial_rotation {
        allow_backward = true;
    }
    (initial_rotation, allow_backward)
}

/// Nav2's Graceful controller on one plan (what `setPlan` starts: a fresh goal latch and a
/// pending initial rotation).
#[derive(Clone, Debug)]
pub struct Graceful {
    /// The settings in effect (`allow_backward` possibly forced off, the search distance
    /// resolved at construction and made infinite when negative, `path_spacing` the one the
    /// plan was densified with).
    cfg: GracefulConfig,
    /// The densified plan, pruned as the robot goes (map frame).
    handler: PathHandler,
    /// Nav2's `goal_reached_`: once the final rotation starts, it is all the controller does.
    goal_reached: bool,
    /// Nav2's `do_initial_rotation_`: cleared for good the first time a target's bearing is
    /// within `initial_rotation_tolerance`.
    do_initial_rotation: bool,
}

impl Graceful {
    /// The controller on `path` (map frame), densified to `cfg.path_spacing`. As at Nav2's
    /// startup, `allow_backward` is turned off when `initial_rotation` is on too, and the
    /// search distance is resolved once (half the costmap's x size when unset; a negative one
    /// searches the whole plan).
    pub fn new(path: &[Pose2], cfg: GracefulConfig) -> Self {
        let mut cfg = cfg;
        if cfg.initial_rotation && cfg.allow_backward {
            cfg.allow_backward = false;
        }
        let search = cfg.search_dist();
        cfg.max_robot_pose_search_dist = Some(if search < 0.0 { f64::MAX } else { search });
        Self {
            handler: PathHandler::densified(path, cfg.path_spacing),
            cfg,
            goal_reached: false,
            do_initial_rotation: true,
        }
    }

    /// The settings in effect (after Nav2's rules on `initial_rotation` and `allow_backward`).
    pub fn config(&self) -> &GracefulConfig {
        &self.cfg
    }

    /// The densified plan the controller follows, pruned poses included (map frame).
    pub fn plan(&self) -> &[Pose2] {
        self.handler.plan()
    }

    /// The command of a tick, in terms of the local plan.
    fn output(
        &self,
        input: &TrackerInput,
        local: &LocalPlan,
        law: LawCommand,
        target_in_robot: Pose2,
        mode: Mode,
    ) -> TrackerOutput {
        TrackerOutput {
            v: law.v,
            w: law.w,
            world_from_target: in_world_frame(input.world_from_robot, target_in_robot),
            curvature: law.curvature,
            regulated_v: law.v,
            set_speed: self.cfg.v_linear_max,
            mode,
            path_index: self.handler.source_index(local.first),
            remaining_m: self.handler.remaining_from(local.first),
        }
    }
}

impl PathTracker for Graceful {
    /// Nav2's `computeVelocityCommands` without collision checks. The measured velocity and
    /// `dt` are not read (nor are they by Nav2).
    fn update(&mut self, input: &TrackerInput) -> Result<TrackerOutput, TrackerError> {
        let cfg = self.cfg;
        let mut local = self.handler.transform(
            input.world_from_robot,
            cfg.search_dist(),
            cfg.plan_extent(),
            false,
        )?;
        validate_orientations(&mut local.poses);
        let dist_to_goal = local.length();
        let rotation = |w| LawCommand {
            v: 0.0,
            w,
            curvature: 0.0,
        };

        if dist_to_goal < cfg.goal_dist_tolerance || self.goal_reached {
            self.goal_reached = true;
            // `transform` returns an error rather than an empty local plan.
            let goal = local.poses[local.poses.len() - 1];
            // Nav2 reads the yaw back from a quaternion: wrapped.
            let w = rotate_to_target(&cfg, normalize_angle(goal.yaw));
            return Ok(self.output(input, &local, rotation(w), goal, Mode::FinalRotation));
        }

        let d = distances_along(&local.poses);
        for i in (0..local.poses.len()).rev() {
            if d[i] > cfg.max_lookahead {
                continue;
            }
            let mut target = local.poses[i];
            if dist_to_goal < cfg.max_lookahead {
                if cfg.prefer_final_rotation {
                    target.yaw = target.y.atan2(target.x);
                }
            } else if d[i] < cfg.min_lookahead {
                break;
            }
            let reversing = cfg.allow_backward && target.x < 0.0;
            if reversing {
                target.yaw = normalize_angle(target.yaw + PI);
            }
            // Nav2's simulateTrajectory: without collision checks the first candidate is
            // valid, and its command is the simulation's first step.
            let bearing = target.y.atan2(target.x);
            if bearing.abs() < cfg.initial_rotation_tolerance {
                self.do_initial_rotation = false;
            }
            let (law, mode) = if self.do_initial_rotation && cfg.initial_rotation {
                (
                    rotation(rotate_to_target(&cfg, bearing)),
                    Mode::InitialRotation,
                )
            } else {
                (
                    control_law(&cfg, target, Pose2::default(), reversing),
                    Mode::Track,
                )
            };
            return Ok(self.output(input, &local, law, target, mode));
        }
        Err(TrackerError::NoTarget {
            min_m: cfg.min_lookahead,
            max_m: cfg.max_lookahead,
        })
    }

    /// Takes `cfg.graceful` from the next tick on, keeping the pruned plan, the goal latch and
    /// the initial-rotation state. `path_spacing` and `max_robot_pose_search_dist` apply at
    /// restart only (the plan stays densified as it was; Nav2 reads the search distance at
    /// startup only), and `initial_rotation` / `allow_backward` follow Nav2's rule that one is
    /// not turned on while the other is on.
    fn reconfigure(&mut self, cfg: &TrackerConfig) {
        let mut next = cfg.graceful;
        next.path_spacing = self.cfg.path_spacing;
        next.max_robot_pose_search_dist = self.cfg.max_robot_pose_search_dist;
        (next.initial_rotation, next.allow_backward) = exclusive_flags(&self.cfg, &next);
        self.cfg = next;
    }

    fn name(&self) -> &'static str {
        "graceful"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, FRAC_PI_8};

    /// Distance between two floats in units in the last place.
    fn ulps(a: f32, b: f32) -> u32 {
        // Map the sign-magnitude bit patterns onto a monotonic integer line.
        let key = |x: f32| {
            let bits = x.to_bits() as i32;
            if bits < 0 {
                i32::MIN.wrapping_sub(bits)
            } else {
                bits
            }
        };
        key(a).abs_diff(key(b))
    }

    /// gtest's `EXPECT_FLOAT_EQ` (within 4 ULP), against a value written in f64 as Nav2's
    /// tests write it.
    fn assert_float_eq(actual: f32, expected: f64) {
        let expected = expected as f32;
        assert!(
            ulps(actual, expected) <= 4,
            "{actual} is not within 4 ULP of {expected}"
        );
    }

    fn assert_near(actual: f64, expected: f64, tol: f64) {
        assert!(
            (actual - expected).abs() <= tol,
            "{actual} is not within {tol} of {expected}"
        );
    }

    /// Nav2's smooth-control-law fixture `SCL(k_phi 1, k_delta 10, beta 0.2, lambda 2,
    /// slowdown_radius 0.1, v_linear_min 0, v_linear_max 1, v_angular_max 1)`.
    fn scl() -> GracefulConfig {
        GracefulConfig {
            k_phi: 1.0,
            k_delta: 10.0,
            beta: 0.2,
            lambda: 2.0,
            slowdown_radius: 0.1,
            v_linear_min: 0.0,
            v_linear_max: 1.0,
            v_angular_max: 1.0,
            ..GracefulConfig::default()
        }
    }

    /// The settings of Nav2's computeVelocityCommand* tests: defaults on a 10 m costmap (extent
    /// and search distance 5 m), and plans taken as they are (a spacing no segment reaches).
    fn nav2_test_config() -> GracefulConfig {
        GracefulConfig {
            max_robot_pose_search_dist: Some(5.0),
            local_plan_extent: Some(5.0),
            path_spacing: 100.0,
            ..GracefulConfig::default()
        }
    }

    fn at(world_from_robot: Pose2) -> TrackerInput {
        TrackerInput {
            world_from_robot,
            v: 0.0,
            w: 0.0,
            dt: 0.05,
        }
    }

    fn xy(points: &[(f64, f64)]) -> Vec<Pose2> {
        points.iter().map(|&(x, y)| Pose2::new(x, y, 0.0)).collect()
    }

    #[test]
    fn the_defaults_are_nav2s_and_covtunes_documented_ones() {
        let c = GracefulConfig::default();
        assert_eq!((c.min_lookahead, c.max_lookahead), (0.25, 1.0));
        // Half of Nav2's default local costmap (3 m of 0.05 m cells: 2.975 m).
        assert_eq!(c.max_robot_pose_search_dist, None);
        assert_eq!(c.search_dist(), 1.4875);
        assert_eq!((c.k_phi, c.k_delta, c.beta, c.lambda), (2.0, 1.0, 0.4, 2.0));
        assert_eq!((c.v_linear_min, c.v_linear_max), (0.1, 0.5));
        assert_eq!((c.v_angular_max, c.v_angular_min_in_place), (1.0, 0.25));
        assert_eq!(c.slowdown_radius, 1.5);
        assert!(c.initial_rotation && c.prefer_final_rotation && !c.allow_backward);
        assert_eq!(c.initial_rotation_tolerance, 0.75);
        assert_eq!(c.rotation_scaling_factor, 0.5);
        assert_eq!(
            (c.path_spacing, c.plan_extent(), c.goal_dist_tolerance),
            (0.05, 1.4875, 0.25)
        );
    }

    #[test]
    // Nav2's test literals, as written there.
    #[allow(clippy::excessive_precision)]
    fn ego_polar_from_two_poses_matches_nav2s_constructor_from_poses() {
        let e = EgoPolar::from_poses(Pose2::new(3.0, 4.0, 0.8), Pose2::new(1.0, 1.0, -0.2), false);
        assert_float_eq(e.r, 3.6055512428283691);
        assert_float_eq(e.phi, -0.18279374837875384);
        assert_float_eq(e.delta, -1.1827937483787536);
    }

    #[test]
    fn ego_polar_from_the_origin_matches_nav2s_constructor_from_pose() {
        let e = EgoPolar::from_poses(Pose2::new(3.0, 3.0, PI), Pose2::default(), false);
        assert_float_eq(e.r, 4.2426405);
        assert_float_eq(e.phi, 2.3561945);
        assert_float_eq(e.delta, -FRAC_PI_4);
    }

    #[test]
    fn ego_polar_backward_measures_the_line_of_sight_from_the_rear_as_nav2s_test() {
        let e = EgoPolar::from_poses(
            Pose2::new(-3.0, -4.0, 0.8),
            Pose2::new(1.0, 1.0, -0.2),
            true,
        );
        assert_float_eq(e.r, 6.4031243);
        assert_float_eq(e.phi, -0.096055523);
        assert_float_eq(e.delta, -1.0960555);
    }

    #[test]
    fn ego_polar_of_coincident_poses_is_zero_range_and_the_two_yaws() {
        let e = EgoPolar::from_poses(Pose2::new(1.0, 2.0, 0.5), Pose2::new(1.0, 2.0, -0.3), false);
        assert_eq!(e.r, 0.0);
        assert_float_eq(e.phi, 0.5);
        assert_float_eq(e.delta, -0.3);
    }

    #[test]
    fn curvature_matches_nav2s_calculate_curvature() {
        let c = scl();
        let k = |target: Pose2| {
            let e = EgoPolar::from_poses(target, Pose2::default(), false);
            curvature(c.k_phi, c.k_delta, e.r.into(), e.phi.into(), e.delta.into())
        };
        assert_near(k(Pose2::new(0.0, 5.0, 0.0)), 5.407042, 1e-4);
        assert_near(k(Pose2::new(4.5, -2.17, -0.785)), -0.416228, 1e-4);
    }

    #[test]
    fn regular_velocity_matches_nav2s_calculate_regular_velocity() {
        let c = scl();
        let (v, w) = regular_velocity(&c, Pose2::new(0.0, 5.0, 0.0), Pose2::default(), false);
        assert_near(v, 0.1460446, 1e-4);
        assert_near(w, 0.7896695, 1e-4);
        let (v, w) = regular_velocity(&c, Pose2::new(4.5, -2.17, -0.785), Pose2::default(), false);
        assert_near(v, 0.96651200, 1e-4);
        assert_near(w, -0.4022844, 1e-4);
    }

    #[test]
    fn a_saturated_yaw_rate_lowers_the_speed_below_v_linear_min_to_keep_the_curvature() {
        // Default gains, a target 0.2 m to the left facing away: curvature 22.9 1/m, so the
        // clamped 0.1 m/s would turn at 2.3 rad/s.
        let c = GracefulConfig::default();
        let target = Pose2::new(0.0, 0.2, FRAC_PI_2);
        let law = control_law(&c, target, Pose2::default(), false);
        assert!(law.curvature > 2.0, "{law:?}");
        assert_eq!(law.w, c.v_angular_max);
        assert!(law.v < c.v_linear_min, "{law:?}");
        assert_near(law.v * law.curvature, law.w, 1e-12);
    }

    #[test]
    fn a_target_close_ahead_is_approached_at_v_linear_min() {
        // 0.05 m ahead: the slowdown radius gives 0.5 * 0.05 / 1.5 = 0.0167 m/s, clamped up.
        let c = GracefulConfig::default();
        let (v, w) = regular_velocity(&c, Pose2::new(0.05, 0.0, 0.0), Pose2::default(), false);
        assert_eq!(v, c.v_linear_min);
        assert_eq!(w, 0.0);
    }

    #[test]
    fn reversing_to_a_target_straight_behind_drives_backward_at_the_slowdown_speed() {
        // A target 1 m behind, facing forward: the reversed law sees it dead ahead.
        let c = GracefulConfig::default();
        let law = control_law(&c, Pose2::new(-1.0, 0.0, 0.0), Pose2::default(), true);
        assert_near(law.v, -0.5 / 1.5, 1e-9);
        assert!(law.w.abs() < 1e-6, "{law:?}");
    }

    #[test]
    fn next_pose_is_one_euler_step_of_the_regular_velocity() {
        let c = scl();
        let target = Pose2::new(0.0, 5.0, 0.0);
        let next = next_pose(&c, 0.1, target, Pose2::default(), false);
        // Nav2's test asserts (0.1, 0, 0) +- 0.1; the exact step is (v dt, 0, w dt).
        assert_near(next.x, 0.0146045, 1e-6);
        assert_eq!(next.y, 0.0);
        assert_near(next.yaw, 0.0789670, 1e-6);
        let (v, w) = regular_velocity(&c, target, Pose2::default(), false);
        assert_eq!((next.x, next.yaw), (v * 0.1, w * 0.1));
        // The position moves along the yaw before the step.
        let turned = Pose2::new(0.0, 0.0, 1.0);
        let next = next_pose(&c, 0.1, target, turned, false);
        let (v, w) = regular_velocity(&c, target, turned, false);
        assert_eq!(next.x, v * 0.1 * 1.0_f64.cos());
        assert_eq!(next.y, v * 0.1 * 1.0_f64.sin());
        assert_eq!(next.yaw, 1.0 + w * 0.1);
    }

    #[test]
    fn rotate_to_target_matches_nav2s_rotate_to_target() {
        let mut c = GracefulConfig::default();
        assert_eq!(rotate_to_target(&c, 0.5), 0.25);
        assert_eq!(rotate_to_target(&c, -0.5), -0.25);
        c.v_angular_min_in_place = 1.0;
        assert_eq!(rotate_to_target(&c, 0.5), 1.0);
    }

    #[test]
    fn rotate_to_target_has_a_floor_that_turns_left_at_zero_and_no_ceiling() {
        let c = GracefulConfig::default();
        assert_eq!(rotate_to_target(&c, 0.0), 0.25);
        assert_eq!(rotate_to_target(&c, 0.1), 0.25);
        assert_eq!(rotate_to_target(&c, 3.0), 1.5);
    }

    #[test]
    fn validate_orientations_points_an_unoriented_path_at_the_next_pose_and_keeps_the_goal_yaw() {
        let mut path = vec![
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(1.0, 0.0, 0.0),
            Pose2::new(1.0, 1.0, 0.0),
            Pose2::new(0.0, 1.0, 0.0),
            Pose2::new(0.0, 2.0, 0.3),
        ];
        validate_orientations(&mut path);
        let yaws: Vec<f64> = path.iter().map(|p| p.yaw).collect();
        assert_eq!(yaws, [0.0, FRAC_PI_2, PI, FRAC_PI_2, 0.3]);
    }

    #[test]
    fn validate_orientations_keeps_the_yaws_when_an_interior_one_is_below_the_second_poses() {
        let original = vec![
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(1.0, 0.0, 0.5),
            Pose2::new(2.0, 0.0, 0.5),
            Pose2::new(3.0, 0.0, 0.5 - 2e-6),
            Pose2::new(4.0, 0.0, 0.5),
        ];
        let mut path = original.clone();
        validate_orientations(&mut path);
        assert_eq!(path, original);
    }

    #[test]
    fn validate_orientations_overwrites_when_interior_yaws_are_only_above_the_second_poses() {
        // Nav2's signed test: yaws larger than path[1]'s do not mark the path as oriented.
        let mut path = vec![
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(1.0, 0.0, 0.5),
            Pose2::new(2.0, 0.0, 1.5),
            Pose2::new(3.0, 0.0, 0.5 - 0.5e-6),
            Pose2::new(4.0, 0.0, 0.7),
        ];
        validate_orientations(&mut path);
        let yaws: Vec<f64> = path.iter().map(|p| p.yaw).collect();
        assert_eq!(yaws, [0.0, 0.0, 0.0, 0.0, 0.7]);
    }

    #[test]
    fn validate_orientations_leaves_paths_of_two_poses_alone() {
        let original = vec![Pose2::new(0.0, 0.0, 0.0), Pose2::new(0.0, 1.0, 0.0)];
        let mut path = original.clone();
        validate_orientations(&mut path);
        assert_eq!(path, original);
    }

    #[test]
    fn nav2_compute_velocity_command_rotate_turns_in_place_toward_the_first_target() {
        // Target (0.5, 0.5) at 0.707 m (the next pose is 1.414 m along): bearing pi/4 > 0.75.
        let path = xy(&[(0.0, 0.0), (0.5, 0.5), (1.0, 1.0)]);
        let mut g = Graceful::new(&path, nav2_test_config());
        let out = g.update(&at(Pose2::default())).unwrap();
        assert_eq!(out.mode, Mode::InitialRotation);
        assert_eq!(out.v, 0.0);
        // rotation_scaling_factor * pi/4 * v_angular_max = 0.3926991 rad/s.
        assert_near(out.w, FRAC_PI_8, 1e-15);
        assert!(out.w > 0.0 && out.w <= 0.5);
        assert_eq!(
            (out.world_from_target.x, out.world_from_target.y),
            (0.5, 0.5)
        );
        assert_eq!((out.curvature, out.regulated_v), (0.0, 0.0));
    }

    #[test]
    fn nav2_compute_velocity_command_regular_drives_at_the_slowdown_speed() {
        let path = xy(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]);
        let mut g = Graceful::new(&path, nav2_test_config());
        let out = g.update(&at(Pose2::default())).unwrap();
        assert_eq!(out.mode, Mode::Track);
        assert_near(out.v, 1.0 / 3.0, 1e-12);
        assert_eq!(out.w, 0.0);
        assert_eq!(out.world_from_target, Pose2::new(1.0, 0.0, 0.0));
        assert_eq!(out.regulated_v, out.v);
        assert_eq!(out.set_speed, 0.5);
        assert_eq!(out.remaining_m, 2.0);
        assert_eq!(out.path_index, 0);
    }

    #[test]
    fn nav2_compute_velocity_command_regular_backwards_reverses_to_the_target_behind() {
        let cfg = GracefulConfig {
            initial_rotation: false,
            allow_backward: true,
            ..nav2_test_config()
        };
        let path = xy(&[(0.0, 0.0), (-1.0, 0.0), (-2.0, 0.0)]);
        let mut g = Graceful::new(&path, cfg);
        let out = g.update(&at(Pose2::default())).unwrap();
        assert_eq!(out.mode, Mode::Track);
        assert!(out.v < 0.0);
        assert_near(out.v, -1.0 / 3.0, 1e-6);
        assert!(out.w.abs() < 0.01, "{out:?}");
        // validateOrientations aimed the target at pi; reversing flipped it to face forward.
        assert_near(normalize_angle(out.world_from_target.yaw), 0.0, 1e-12);
    }

    #[test]
    fn nav2_compute_velocity_command_final_rotates_at_the_minimum_rate() {
        // A plan of 0.2 m < the goal tolerance 0.25: the goal's heading (0) is already reached,
        // and rotateToTarget(0) still turns left at v_angular_min_in_place.
        let path = xy(&[(0.0, 0.0), (0.1, 0.0), (0.15, 0.0), (0.18, 0.0), (0.2, 0.0)]);
        let mut g = Graceful::new(&path, nav2_test_config());
        let out = g.update(&at(Pose2::default())).unwrap();
        assert_eq!(out.mode, Mode::FinalRotation);
        assert_eq!(out.v, 0.0);
        assert_eq!(out.w, 0.25);
        assert_eq!(out.world_from_target, Pose2::new(0.2, 0.0, 0.0));
    }

    #[test]
    fn the_final_rotation_latches_and_turns_the_short_way_to_the_goals_heading() {
        let mut path = xy(&[(0.0, 0.0), (0.1, 0.0), (0.2, 0.0)]);
        path[2].yaw = 1.0;
        let mut g = Graceful::new(&path, nav2_test_config());
        let out = g.update(&at(Pose2::new(0.2, 0.0, -2.0 * PI))).unwrap();
        // Heading error 1 + 2 pi, wrapped to 1: w = 0.5 * 1 * 1.
        assert_eq!(out.mode, Mode::FinalRotation);
        assert_near(out.w, 0.5, 1e-12);
        // Once latched, the final rotation is all there is, with 2 m of plan left.
        let mut far = Graceful::new(
            &xy(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]),
            nav2_test_config(),
        );
        far.goal_reached = true;
        let out = far.update(&at(Pose2::default())).unwrap();
        assert_eq!(out.mode, Mode::FinalRotation);
        assert_eq!(out.v, 0.0);
    }

    #[test]
    fn the_initial_rotation_ends_within_the_tolerance_and_never_returns_on_the_plan() {
        let path = xy(&[(0.0, 0.0), (0.0, 0.5), (0.0, 1.0), (0.0, 3.0), (0.0, 5.0)]);
        let mut g = Graceful::new(&path, nav2_test_config());
        // Facing +x, the target (0, 1) lies pi/2 to the left: turn in place.
        let out = g.update(&at(Pose2::default())).unwrap();
        assert_eq!(out.mode, Mode::InitialRotation);
        assert_near(out.w, 0.5 * FRAC_PI_2, 1e-12);
        // Turned to 0.9 rad: the bearing 0.67 rad is within 0.75, so the law takes over.
        let out = g.update(&at(Pose2::new(0.0, 0.0, 0.9))).unwrap();
        assert_eq!(out.mode, Mode::Track);
        // Facing -x again: pi/2 to the right, but the initial rotation is done for this plan.
        let out = g.update(&at(Pose2::new(0.0, 0.0, PI))).unwrap();
        assert_eq!(out.mode, Mode::Track);
    }

    #[test]
    fn near_the_goal_the_target_faces_its_line_of_sight() {
        // A plan of 0.9 m < max_lookahead, its goal facing +y: the target is aimed along the
        // line of sight instead.
        let mut path = xy(&[(0.0, 0.0), (0.3, 0.1), (0.6, 0.2), (0.9, 0.3)]);
        path[3].yaw = FRAC_PI_2;
        let mut g = Graceful::new(&path, nav2_test_config());
        let out = g.update(&at(Pose2::default())).unwrap();
        assert_eq!(out.mode, Mode::Track);
        assert_eq!(
            (out.world_from_target.x, out.world_from_target.y),
            (0.9, 0.3)
        );
        assert_near(out.world_from_target.yaw, 0.3_f64.atan2(0.9), 1e-12);
        let off = GracefulConfig {
            prefer_final_rotation: false,
            ..nav2_test_config()
        };
        let out = Graceful::new(&path, off)
            .update(&at(Pose2::default()))
            .unwrap();
        assert_eq!(out.world_from_target.yaw, FRAC_PI_2);
    }

    #[test]
    fn a_sparse_path_with_no_pose_between_the_lookaheads_has_no_target() {
        // Poses 0 m, 2 m and 4 m along: the one within max_lookahead is closer than
        // min_lookahead, while the goal is far (Nav2 throws NoValidControl).
        let path = xy(&[(0.0, 0.0), (2.0, 0.0), (4.0, 0.0)]);
        let mut g = Graceful::new(&path, nav2_test_config());
        let err = g.update(&at(Pose2::default())).unwrap_err();
        assert_eq!(
            err,
            TrackerError::NoTarget {
                min_m: 0.25,
                max_m: 1.0
            }
        );
        // Densified (the default spacing), the same path has its target 1 m ahead.
        let mut g = Graceful::new(&path, GracefulConfig::default());
        let out = g.update(&at(Pose2::default())).unwrap();
        assert_eq!(out.mode, Mode::Track);
    }

    #[test]
    fn initial_rotation_and_allow_backward_together_at_construction_turn_allow_backward_off() {
        let cfg = GracefulConfig {
            allow_backward: true,
            max_robot_pose_search_dist: Some(-2.0),
            ..GracefulConfig::default()
        };
        let g = Graceful::new(&xy(&[(0.0, 0.0), (1.0, 0.0)]), cfg);
        assert!(g.config().initial_rotation && !g.config().allow_backward);
        assert_eq!(g.config().max_robot_pose_search_dist, Some(f64::MAX));
    }

    #[test]
    fn reconfigure_follows_nav2s_dynamic_parameter_sequence() {
        let path = xy(&[(0.0, 0.0), (1.0, 0.0)]);
        let mut g = Graceful::new(&path, GracefulConfig::default());
        let set = |g: &mut Graceful, ir: bool, ab: bool| {
            let cfg = TrackerConfig {
                graceful: GracefulConfig {
                    initial_rotation: ir,
                    allow_backward: ab,
                    ..*g.config()
                },
                ..TrackerConfig::default()
            };
            g.reconfigure(&cfg);
            (g.config().initial_rotation, g.config().allow_backward)
        };
        // Nav2's batch: initial_rotation off, then allow_backward on.
        assert_eq!(set(&mut g, false, true), (false, true));
        // Turning initial_rotation on while allow_backward is on is ignored.
        assert_eq!(set(&mut g, true, true), (false, true));
        assert_eq!(set(&mut g, false, false), (false, false));
        assert_eq!(set(&mut g, true, false), (true, false));
        // And allow_backward while initial_rotation is on.
        assert_eq!(set(&mut g, true, true), (true, false));
        // A whole new configuration swapping the two turns one off before the other on.
        assert_eq!(set(&mut g, false, true), (false, true));
        assert_eq!(set(&mut g, true, false), (true, false));
    }

    #[test]
    fn reconfigure_applies_gains_live_and_keeps_the_plan_the_latches_and_the_restart_settings() {
        let path = xy(&[(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]);
        let mut g = Graceful::new(&path, GracefulConfig::default());
        g.update(&at(Pose2::new(1.0, 0.0, 0.0))).unwrap();
        g.goal_reached = true;
        let (plan, begin) = (g.plan().to_vec(), g.handler.begin());
        let cfg = TrackerConfig {
            graceful: GracefulConfig {
                k_phi: 3.0,
                v_linear_max: 0.8,
                path_spacing: 0.01,
                max_robot_pose_search_dist: Some(10.0),
                ..GracefulConfig::default()
            },
            ..TrackerConfig::default()
        };
        g.reconfigure(&cfg);
        assert_eq!((g.config().k_phi, g.config().v_linear_max), (3.0, 0.8));
        assert_eq!(g.config().path_spacing, 0.05);
        assert_eq!(g.config().max_robot_pose_search_dist, Some(1.4875));
        assert_eq!((g.plan(), g.handler.begin()), (plan.as_slice(), begin));
        assert!(g.goal_reached);
        assert_eq!(g.name(), "graceful");
    }

    #[test]
    fn path_index_names_the_run_path_pose_the_densified_segment_starts_at() {
        let path = xy(&[(0.0, 0.0), (1.0, 0.0), (3.0, 0.0)]);
        let mut g = Graceful::new(&path, GracefulConfig::default());
        let out = g.update(&at(Pose2::new(0.52, 0.0, 0.0))).unwrap();
        assert_eq!(out.path_index, 0);
        let out = g.update(&at(Pose2::new(1.52, 0.0, 0.0))).unwrap();
        assert_eq!(out.path_index, 1);
    }

    /// A straight path along x of `length` metres, in two poses (densified by the tracker).
    fn straight(length: f64) -> Vec<Pose2> {
        vec![Pose2::new(0.0, 0.0, 0.0), Pose2::new(length, 0.0, 0.0)]
    }

    #[test]
    fn on_a_densified_straight_path_the_target_is_the_pose_max_lookahead_ahead() {
        let mut g = Graceful::new(&straight(20.0), GracefulConfig::default());
        assert_eq!(g.plan().len(), 401);
        let out = g.update(&at(Pose2::default())).unwrap();
        assert_eq!(out.mode, Mode::Track);
        assert_eq!(out.world_from_target, g.plan()[20]);
        assert_near(out.world_from_target.x, 1.0, 1e-12);
        assert_near(out.v, 0.5 / 1.5, 1e-12);
        assert_eq!(out.w, 0.0);
    }

    #[test]
    fn a_robot_started_0_2_m_off_a_straight_path_converges_onto_it() {
        let cfg = GracefulConfig::default();
        let mut g = Graceful::new(&straight(20.0), cfg);
        let mut robot = Pose2::new(0.0, 0.2, 0.0);
        let dt = 0.05;
        let mut worst_overshoot: f64 = 0.0;
        for _ in 0..600 {
            let out = g.update(&at(robot)).unwrap();
            assert_eq!(out.mode, Mode::Track);
            // The Euler step of next_pose, on the command.
            robot = Pose2::new(
                robot.x + out.v * dt * robot.yaw.cos(),
                robot.y + out.v * dt * robot.yaw.sin(),
                robot.yaw + out.w * dt,
            );
            worst_overshoot = worst_overshoot.min(robot.y);
        }
        assert!(robot.x > 5.0, "{robot:?}");
        assert!(robot.y.abs() < 1e-6, "{robot:?}");
        assert!(robot.yaw.abs() < 1e-6, "{robot:?}");
        assert!(worst_overshoot > -0.01, "overshoot {worst_overshoot}");
    }
}
