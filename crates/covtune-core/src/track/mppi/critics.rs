//! Nav2 MPPI's critics (`src/critics/*.cpp`) that need no sensor data, each scoring one
//! trajectory at a time so the batch can be scored in parallel: the batch-wide quantities
//! (the furthest path point any trajectory reaches, which path points are free, which critics
//! are active this cycle) are found once per iteration ([`Critics::prepare`]).
//!
//! Defaults are those of Nav2's shipped configuration (`nav2_bringup/params/nav2_params.yaml`,
//! `FollowPath`), where it sets the key, else the critic's code default; the field docs give
//! both where they differ. The critics run in that configuration's order ([`Critic::ALL`]),
//! TwirlingCritic (commented out there) and ObstaclesCritic (the README's alternative to
//! CostCritic) off by default.

use std::sync::Arc;

use super::utils::{
    find_closest_path_pt, normalize_yaw_between_points, normalize_yaw_to_goal, pose_point_angle,
    pose_point_angle_oriented, shortest_angular_distance_f32, within_position_goal_tolerance,
};
use crate::costmap::{Costmap, INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION};

/// The critics, in the order they score (nav2_params.yaml's `critics` list, with
/// ObstaclesCritic after CostCritic and TwirlingCritic last).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Critic {
    /// `ConstraintCritic`: speeds outside the limits.
    Constraint,
    /// `CostCritic`: the costmap's cost along the trajectory; collisions.
    Cost,
    /// `ObstaclesCritic`: the distance to obstacles backed out of the costmap; collisions.
    Obstacles,
    /// `GoalCritic`: distance to the goal, near it.
    Goal,
    /// `GoalAngleCritic`: heading error to the goal's, near it.
    GoalAngle,
    /// `PathAlignCritic`: distance of the trajectory's points to the path.
    PathAlign,
    /// `PathFollowCritic`: distance of the trajectory's end to a path point ahead.
    PathFollow,
    /// `PathAngleCritic`: heading of the trajectory's end toward a path point ahead.
    PathAngle,
    /// `PreferForwardCritic`: reversing.
    PreferForward,
    /// `TwirlingCritic`: yaw rate.
    Twirling,
}

/// The number of critics.
pub const CRITICS: usize = 10;

impl Critic {
    /// Every critic, in scoring order.
    pub const ALL: [Critic; CRITICS] = [
        Critic::Constraint,
        Critic::Cost,
        Critic::Obstacles,
        Critic::Goal,
        Critic::GoalAngle,
        Critic::PathAlign,
        Critic::PathFollow,
        Critic::PathAngle,
        Critic::PreferForward,
        Critic::Twirling,
    ];

    /// Nav2's plugin name.
    pub fn name(self) -> &'static str {
        match self {
            Critic::Constraint => "ConstraintCritic",
            Critic::Cost => "CostCritic",
            Critic::Obstacles => "ObstaclesCritic",
            Critic::Goal => "GoalCritic",
            Critic::GoalAngle => "GoalAngleCritic",
            Critic::PathAlign => "PathAlignCritic",
            Critic::PathFollow => "PathFollowCritic",
            Critic::PathAngle => "PathAngleCritic",
            Critic::PreferForward => "PreferForwardCritic",
            Critic::Twirling => "TwirlingCritic",
        }
    }
}

/// With `goal_distance_along_path` (`off` false), whether the plan left, `remaining` \[m\],
/// is shorter than `threshold` \[m\]; always true when the option is off.
fn along_ok(off: bool, remaining: f64, threshold: f64) -> bool {
    off || remaining < threshold
}

/// `(x * weight)^power` as Nav2's critics apply their weight: the power only above 1 (Eigen's
/// `pow` of a float array, `std::pow(float, float)`).
fn weighted(x: f32, weight: f32, power: u32) -> f32 {
    if power > 1 {
        (x * weight).powf(power as f32)
    } else {
        x * weight
    }
}

/// `ConstraintCritic` (`[mppi]` `constraint_critic_*`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstraintCriticConfig {
    /// Whether it scores (`enabled`). Default true.
    pub enabled: bool,
    /// Exponent of the weighted term (`cost_power`). Nav2 default 1.
    pub cost_power: u32,
    /// Weight (`cost_weight`) \[1/m\]. Nav2 default 4.0.
    pub cost_weight: f64,
}

impl Default for ConstraintCriticConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            cost_power: 1,
            cost_weight: 4.0,
        }
    }
}

/// `CostCritic` (`cost_critic_*`), for a circular robot: Nav2 refuses `consider_footprint`
/// with a radius footprint, so the trajectory point's own cell is checked, and an inscribed
/// cell counts as a collision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CostCriticConfig {
    /// Whether it scores (`enabled`). Default true.
    pub enabled: bool,
    /// Exponent (`cost_power`). Nav2 default 1.
    pub cost_power: u32,
    /// Weight (`cost_weight`), divided by 254 before use \[dimensionless\]. Nav2 default 3.81.
    pub cost_weight: f64,
    /// Cost added per point at or above `near_collision_cost` (`critical_cost`)
    /// \[cost units\]. Nav2 default 300.0.
    pub critical_cost: f64,
    /// Costmap cost from which a point counts as near a collision (`near_collision_cost`)
    /// \[0..255\]. Nav2 default 253.
    pub near_collision_cost: u32,
    /// A colliding trajectory's whole cost (`collision_cost`) \[cost units\]. Nav2 default
    /// 1000000.0.
    pub collision_cost: f64,
    /// Within this distance of the goal the robot is, the plain cost of points is not added
    /// (`near_goal_distance`) \[m\]. nav2_params.yaml 1.0 (code default 0.5).
    pub near_goal_distance: f64,
    /// Every this many trajectory points is checked (`trajectory_point_step`) \[points\]. Nav2
    /// default 2.
    pub trajectory_point_step: usize,
}

impl Default for CostCriticConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            cost_power: 1,
            cost_weight: 3.81,
            critical_cost: 300.0,
            near_collision_cost: 253,
            collision_cost: 1_000_000.0,
            near_goal_distance: 1.0,
            trajectory_point_step: 2,
        }
    }
}

/// `ObstaclesCritic` (`obstacles_critic_*`), for a circular robot (no `consider_footprint`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstaclesCriticConfig {
    /// Whether it scores. Default false: nav2_params.yaml uses CostCritic instead.
    pub enabled: bool,
    /// Exponent (`cost_power`). Nav2 default 1.
    pub cost_power: u32,
    /// Weight of the preference for distance from obstacles (`repulsion_weight`)
    /// \[1/m\]. Nav2 default 1.5.
    pub repulsion_weight: f64,
    /// Weight of the near-collision and collision term (`critical_weight`) \[1/m\]. Nav2
    /// default 20.0.
    pub critical_weight: f64,
    /// A colliding trajectory's raw cost (`collision_cost`) \[m\]. Nav2 default 100000.0.
    pub collision_cost: f64,
    /// Distance to an obstacle under which points are punished severely
    /// (`collision_margin_distance`) \[m\]. Nav2 default 0.10.
    pub collision_margin_distance: f64,
    /// Within this distance of the goal the repulsion is not added (`near_goal_distance`)
    /// \[m\]. Nav2 default 0.5.
    pub near_goal_distance: f64,
}

impl Default for ObstaclesCriticConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            cost_power: 1,
            repulsion_weight: 1.5,
            critical_weight: 20.0,
            collision_cost: 100_000.0,
            collision_margin_distance: 0.10,
            near_goal_distance: 0.5,
        }
    }
}

/// `GoalCritic` (`goal_critic_*`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalCriticConfig {
    /// Whether it scores. Default true.
    pub enabled: bool,
    /// Exponent (`cost_power`). Nav2 default 1.
    pub cost_power: u32,
    /// Weight (`cost_weight`) \[1/m\]. Nav2 default 5.0.
    pub cost_weight: f64,
    /// It scores only when the robot is closer than this to the goal
    /// (`threshold_to_consider`) \[m\]. Nav2 default 1.4.
    pub threshold_to_consider: f64,
}

impl Default for GoalCriticConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            cost_power: 1,
            cost_weight: 5.0,
            threshold_to_consider: 1.4,
        }
    }
}

/// `GoalAngleCritic` (`goal_angle_critic_*`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalAngleCriticConfig {
    /// Whether it scores. Default true.
    pub enabled: bool,
    /// Exponent (`cost_power`). Nav2 default 1.
    pub cost_power: u32,
    /// Weight (`cost_weight`) \[1/rad\]. Nav2 default 3.0.
    pub cost_weight: f64,
    /// It scores only when the robot is closer than this to the goal
    /// (`threshold_to_consider`) \[m\]. Nav2 default 0.5.
    pub threshold_to_consider: f64,
    /// The goal's heading reversed counts as well (`symmetric_yaw_tolerance`). Nav2 default
    /// false.
    pub symmetric_yaw_tolerance: bool,
}

impl Default for GoalAngleCriticConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            cost_power: 1,
            cost_weight: 3.0,
            threshold_to_consider: 0.5,
            symmetric_yaw_tolerance: false,
        }
    }
}

/// `PathAlignCritic` (`path_align_critic_*`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathAlignCriticConfig {
    /// Whether it scores. Default true.
    pub enabled: bool,
    /// Exponent (`cost_power`). Nav2 default 1.
    pub cost_power: u32,
    /// Weight (`cost_weight`) \[1/m\]. nav2_params.yaml 14.0 (code default 10.0).
    pub cost_weight: f64,
    /// It stops scoring when more than this share of the path up to the furthest reached
    /// point is blocked (and more than 2 points) (`max_path_occupancy_ratio`)
    /// \[dimensionless\]. nav2_params.yaml 0.05 (code default 0.07).
    pub max_path_occupancy_ratio: f64,
    /// It scores only once the furthest reached path point is at least this far along the
    /// local path (`offset_from_furthest`) \[points\]. Nav2 default 20.
    pub offset_from_furthest: usize,
    /// Every this many trajectory points is compared (`trajectory_point_step`) \[points\].
    /// Nav2 default 4.
    pub trajectory_point_step: usize,
    /// It does not score within this distance of the goal (`threshold_to_consider`) \[m\].
    /// Nav2 default 0.5.
    pub threshold_to_consider: f64,
    /// Include the heading difference to the path point (`use_path_orientations`). Nav2
    /// default false.
    pub use_path_orientations: bool,
}

impl Default for PathAlignCriticConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            cost_power: 1,
            cost_weight: 14.0,
            max_path_occupancy_ratio: 0.05,
            offset_from_furthest: 20,
            trajectory_point_step: 4,
            threshold_to_consider: 0.5,
            use_path_orientations: false,
        }
    }
}

/// `PathFollowCritic` (`path_follow_critic_*`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathFollowCriticConfig {
    /// Whether it scores. Default true.
    pub enabled: bool,
    /// Exponent (`cost_power`). Nav2 default 1.
    pub cost_power: u32,
    /// Weight (`cost_weight`) \[1/m\]. Nav2 default 5.0.
    pub cost_weight: f64,
    /// The point driven to is this many path points past the furthest reached one
    /// (`offset_from_furthest`) \[points\]. nav2_params.yaml 5 (code default 6).
    pub offset_from_furthest: usize,
    /// It does not score within this distance of the goal (`threshold_to_consider`) \[m\].
    /// Nav2 default 1.4.
    pub threshold_to_consider: f64,
}

impl Default for PathFollowCriticConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            cost_power: 1,
            cost_weight: 5.0,
            offset_from_furthest: 5,
            threshold_to_consider: 1.4,
        }
    }
}

/// `PathAngleCritic`'s `mode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PathAngleMode {
    /// 0: the heading toward the path point ahead.
    #[default]
    ForwardPreference,
    /// 1: the heading or its reverse, whichever is closer (needs reversing, `vx_min < 0`).
    NoDirectionalPreference,
    /// 2: the direction the path's own orientation asks for.
    ConsiderFeasiblePathOrientations,
}

/// `PathAngleCritic` (`path_angle_critic_*`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathAngleCriticConfig {
    /// Whether it scores. Default true.
    pub enabled: bool,
    /// Exponent (`cost_power`). Nav2 default 1.
    pub cost_power: u32,
    /// Weight (`cost_weight`) \[1/rad\]. nav2_params.yaml 2.0 (code default 2.2).
    pub cost_weight: f64,
    /// The path point aimed at is this many points past the furthest reached one
    /// (`offset_from_furthest`) \[points\]. Nav2 default 4.
    pub offset_from_furthest: usize,
    /// It does not score within this distance of the goal (`threshold_to_consider`) \[m\].
    /// Nav2 default 0.5.
    pub threshold_to_consider: f64,
    /// It scores only when the robot's heading is at least this far from the point
    /// (`max_angle_to_furthest`) \[rad\]. nav2_params.yaml 1.0 (code default 0.785398).
    pub max_angle_to_furthest: f64,
    /// Which headings count (`mode`, 0..=2). Nav2 default 0. Read at construction only (Nav2
    /// binds it to a local).
    pub mode: PathAngleMode,
}

impl Default for PathAngleCriticConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            cost_power: 1,
            cost_weight: 2.0,
            offset_from_furthest: 4,
            threshold_to_consider: 0.5,
            max_angle_to_furthest: 1.0,
            mode: PathAngleMode::ForwardPreference,
        }
    }
}

/// `PreferForwardCritic` (`prefer_forward_critic_*`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreferForwardCriticConfig {
    /// Whether it scores. Default true.
    pub enabled: bool,
    /// Exponent (`cost_power`). Nav2 default 1.
    pub cost_power: u32,
    /// Weight (`cost_weight`) \[1/m\]. Nav2 default 5.0.
    pub cost_weight: f64,
    /// It does not score within this distance of the goal (`threshold_to_consider`) \[m\].
    /// Nav2 default 0.5.
    pub threshold_to_consider: f64,
}

impl Default for PreferForwardCriticConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            cost_power: 1,
            cost_weight: 5.0,
            threshold_to_consider: 0.5,
        }
    }
}

/// `TwirlingCritic` (`twirling_critic_*`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwirlingCriticConfig {
    /// Whether it scores. Default false (commented out in nav2_params.yaml).
    pub enabled: bool,
    /// Exponent (`cost_power`). Nav2 default 1.
    pub cost_power: u32,
    /// Weight (`cost_weight`) \[s/rad\]. Nav2 default 10.0.
    pub cost_weight: f64,
}

impl Default for TwirlingCriticConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            cost_power: 1,
            cost_weight: 10.0,
        }
    }
}

/// Every critic's settings.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CriticsConfig {
    /// covtune: the critics' near-goal tests (each `threshold_to_consider`, the
    /// `near_goal_distance`s, TwirlingCritic's goal tolerance) also require the plan left to
    /// the goal to be shorter than the threshold, not only the straight distance. A coverage
    /// plan passes within 1.4 m of its own end on the lane beside it, where kilted (default
    /// false) hands over from the path critics to the goal critics. This is Nav2's own rule
    /// since 1.5.0 (navigation2 #5495, commit c0da22a1: the local path's length against each
    /// threshold), to the boundary: the local path is at most `prune_distance` long, longer
    /// than the thresholds, so the plan left is shorter than a threshold exactly when the local
    /// path is. Default false (kilted).
    pub goal_distance_along_path: bool,
    /// `ConstraintCritic`.
    pub constraint: ConstraintCriticConfig,
    /// `CostCritic`.
    pub cost: CostCriticConfig,
    /// `ObstaclesCritic`.
    pub obstacles: ObstaclesCriticConfig,
    /// `GoalCritic`.
    pub goal: GoalCriticConfig,
    /// `GoalAngleCritic`.
    pub goal_angle: GoalAngleCriticConfig,
    /// `PathAlignCritic`.
    pub path_align: PathAlignCriticConfig,
    /// `PathFollowCritic`.
    pub path_follow: PathFollowCriticConfig,
    /// `PathAngleCritic`.
    pub path_angle: PathAngleCriticConfig,
    /// `PreferForwardCritic`.
    pub prefer_forward: PreferForwardCriticConfig,
    /// `TwirlingCritic`.
    pub twirling: TwirlingCriticConfig,
}

impl CriticsConfig {
    /// Whether `critic` scores.
    pub fn enabled(&self, critic: Critic) -> bool {
        match critic {
            Critic::Constraint => self.constraint.enabled,
            Critic::Cost => self.cost.enabled,
            Critic::Obstacles => self.obstacles.enabled,
            Critic::Goal => self.goal.enabled,
            Critic::GoalAngle => self.goal_angle.enabled,
            Critic::PathAlign => self.path_align.enabled,
            Critic::PathFollow => self.path_follow.enabled,
            Critic::PathAngle => self.path_angle.enabled,
            Critic::PreferForward => self.prefer_forward.enabled,
            Critic::Twirling => self.twirling.enabled,
        }
    }
}

/// What the critics of a cycle see: the robot, the goal and the local path (Nav2's
/// `CriticData` without the trajectories).
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// base_link in the map frame: x, y \[m\] (double, as Nav2's pose) and its yaw in (-pi,
    /// pi] \[rad\].
    pub robot: (f64, f64, f64),
    /// The plan's last pose (Nav2's goal) [m, m, rad].
    pub goal: (f64, f64, f64),
    /// The local path (map frame, single precision as Nav2's `models::Path`) \[m\].
    pub path_x: Vec<f32>,
    /// See `path_x` \[m\].
    pub path_y: Vec<f32>,
    /// The local path's yaws \[rad\].
    pub path_yaw: Vec<f32>,
    /// The time step of the trajectories \[s\].
    pub model_dt: f32,
    /// The plan's length from the pose closest to the robot to the goal \[m\] (read with
    /// `goal_distance_along_path`).
    pub remaining: f64,
}

/// One trajectory and the velocities that made it (a row of Nav2's `State` and
/// `Trajectories`).
#[derive(Clone, Copy, Debug)]
pub struct Rollout<'a> {
    /// Forward speed per step \[m/s\].
    pub vx: &'a [f32],
    /// Yaw rate per step \[rad/s\].
    pub wz: &'a [f32],
    /// Position per step (map frame) \[m\].
    pub x: &'a [f32],
    /// See `x` \[m\].
    pub y: &'a [f32],
    /// Yaw per step (unwrapped) \[rad\].
    pub yaw: &'a [f32],
}

/// What the batch-wide work of a cycle leaves for scoring each trajectory.
#[derive(Clone, Debug, Default)]
pub struct Prepared {
    /// Each critic scores this cycle (enabled and its threshold test passed).
    pub active: [bool; CRITICS],
    /// `furthest_reached_path_point`.
    pub furthest: usize,
    /// `path_pts_valid` (one per path point but the last).
    pub path_valid: Vec<bool>,
    /// PathAlign: the integrated distance at each of the first `furthest` path points \[m\].
    align_distances: Vec<f32>,
    /// PathFollow: the path point driven to.
    follow_idx: usize,
    /// PathAngle: the path point aimed at.
    angle_idx: usize,
    /// CostCritic and ObstaclesCritic: within `near_goal_distance` of the goal.
    cost_near_goal: bool,
    obstacles_near_goal: bool,
}

/// One trajectory's raw ObstaclesCritic terms (the repulsion is normalised over the batch).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ObstacleTerms {
    /// `collision_cost` if it collides, else the summed near-collision margins \[m\].
    pub raw: f32,
    /// The summed repulsion `inflation_radius - distance` \[m\].
    pub repulsive: f32,
}

/// One trajectory's scores: each critic's addition to its cost (in [`Critic::ALL`]'s order;
/// ObstaclesCritic's still to be normalised), and whether the costmap critics found it
/// colliding.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Scores {
    /// Each critic's term.
    pub terms: [f32; CRITICS],
    /// ObstaclesCritic's raw terms.
    pub obstacles: ObstacleTerms,
    /// CostCritic found a collision.
    pub cost_collides: bool,
    /// ObstaclesCritic found a collision.
    pub obstacles_collide: bool,
}

/// The critics with what Nav2 fixes at their construction.
#[derive(Clone, Debug)]
pub struct Critics {
    /// The settings in force.
    pub cfg: CriticsConfig,
    costmap: Arc<Costmap>,
    /// ConstraintCritic's speed bounds, from `vx_max`, `vx_min` and `vy_max` at construction
    /// (Nav2 reads them once; `vy_max` counts even for DiffDrive) \[m/s\].
    max_vel: f32,
    min_vel: f32,
    /// PathAngleCritic's mode after its rule that no-preference needs reversing.
    path_angle_mode: PathAngleMode,
    /// The goal checker's tolerance TwirlingCritic reads \[m\].
    goal_tolerance: f64,
}

impl Critics {
    /// The critics for speed limits `vx_max`, `vx_min`, `vy_max` \[m/s\] (as Nav2's
    /// ConstraintCritic and PathAngleCritic read them at construction), on `costmap`, with the
    /// goal checker's `goal_tolerance` \[m\].
    pub fn new(
        cfg: CriticsConfig,
        vx_max: f64,
        vx_min: f64,
        vy_max: f64,
        goal_tolerance: f64,
        costmap: Arc<Costmap>,
    ) -> Self {
        let (vx_max, vx_min, vy_max) = (vx_max as f32, vx_min as f32, vy_max as f32);
        let min_sgn = if vx_min > 0.0 { 1.0 } else { -1.0 };
        // PathAngleCritic: reversing allowed unless |vx_min| < 1e-6 (a positive vx_min keeps
        // the header's default, true).
        let reversing_allowed = vx_min.abs() >= 1e-6;
        let mut path_angle_mode = cfg.path_angle.mode;
        if !reversing_allowed && path_angle_mode == PathAngleMode::NoDirectionalPreference {
            path_angle_mode = PathAngleMode::ForwardPreference;
        }
        Self {
            cfg,
            costmap,
            max_vel: (vx_max * vx_max + vy_max * vy_max).sqrt(),
            min_vel: min_sgn * (vx_min * vx_min + vy_max * vy_max).sqrt(),
            path_angle_mode,
            goal_tolerance,
        }
    }

    /// Live settings: everything but PathAngleCritic's `mode` (Nav2 reads it once).
    pub fn reconfigure(&mut self, cfg: CriticsConfig, goal_tolerance: f64) {
        self.cfg = cfg;
        self.goal_tolerance = goal_tolerance;
    }

    /// The costmap the costmap critics read.
    pub fn costmap(&self) -> &Costmap {
        &self.costmap
    }

    /// The batch-wide part of scoring: each critic's threshold test, and (when a path critic
    /// is active) the furthest reached path point over the trajectories' last points
    /// `last_x`, `last_y` \[m\] (in trajectory order) and the path's free points.
    pub fn prepare(
        &self,
        scene: &Scene,
        last_x: impl Iterator<Item = f32>,
        last_y: impl Iterator<Item = f32>,
    ) -> Prepared {
        let c = &self.cfg;
        let path_critic = (c.path_align.enabled || c.path_follow.enabled || c.path_angle.enabled)
            && !scene.path_x.is_empty();
        let furthest = if path_critic {
            super::utils::find_path_furthest_reached_point(
                last_x,
                last_y,
                &scene.path_x,
                &scene.path_y,
            )
        } else {
            0
        };
        self.prepare_from(scene, furthest)
    }

    /// [`Critics::prepare`] with the furthest reached path point given.
    pub fn prepare_from(&self, scene: &Scene, furthest: usize) -> Prepared {
        let c = &self.cfg;
        let robot = (scene.robot.0, scene.robot.1);
        let goal = (scene.goal.0, scene.goal.1);
        let along = !c.goal_distance_along_path || scene.remaining < 0.0;
        let near = |t: f64| {
            within_position_goal_tolerance(t as f32, robot, goal)
                && (along_ok(along, scene.remaining, t))
        };
        let mut p = Prepared::default();
        let n_path = scene.path_x.len();
        let mut active = [false; CRITICS];
        for (a, critic) in active.iter_mut().zip(Critic::ALL) {
            *a = c.enabled(critic)
                && match critic {
                    Critic::Constraint | Critic::Cost | Critic::Obstacles => true,
                    Critic::Goal => near(c.goal.threshold_to_consider),
                    Critic::GoalAngle => near(c.goal_angle.threshold_to_consider),
                    Critic::PathAlign => n_path > 0 && !near(c.path_align.threshold_to_consider),
                    Critic::PathFollow => n_path >= 2 && !near(c.path_follow.threshold_to_consider),
                    Critic::PathAngle => n_path > 0 && !near(c.path_angle.threshold_to_consider),
                    Critic::PreferForward => !near(c.prefer_forward.threshold_to_consider),
                    // withinPositionGoalTolerance(goal_checker, ...): the goal checker's
                    // tolerance, squared in double precision.
                    Critic::Twirling => {
                        let d2 = (robot.0 - goal.0).powi(2) + (robot.1 - goal.1).powi(2);
                        d2 >= self.goal_tolerance * self.goal_tolerance
                            || !along_ok(along, scene.remaining, self.goal_tolerance)
                    }
                };
        }
        p.cost_near_goal = near(c.cost.near_goal_distance);
        p.obstacles_near_goal = near(c.obstacles.near_goal_distance);
        if n_path > 0 {
            p.furthest = furthest;
            p.path_valid =
                super::utils::find_path_costs(&scene.path_x, &scene.path_y, &self.costmap);
        }
        if active[Critic::PathAlign as usize] {
            active[Critic::PathAlign as usize] = self.prepare_align(scene, &mut p);
        }
        if active[Critic::PathFollow as usize] {
            let path_size = n_path - 1;
            let mut idx = (p.furthest + c.path_follow.offset_from_furthest).min(path_size);
            // Drive to the first valid path point past it.
            while idx + 1 < path_size && !p.path_valid[idx] {
                idx += 1;
            }
            p.follow_idx = idx;
        }
        if active[Critic::PathAngle as usize] {
            let idx = (p.furthest + c.path_angle.offset_from_furthest).min(n_path - 1);
            p.angle_idx = idx;
            let pose = (
                scene.robot.0 as f32,
                scene.robot.1 as f32,
                scene.robot.2 as f32,
            );
            let (gx, gy, gyaw) = (scene.path_x[idx], scene.path_y[idx], scene.path_yaw[idx]);
            let angle = match self.path_angle_mode {
                PathAngleMode::ForwardPreference => pose_point_angle(pose, gx, gy, true),
                PathAngleMode::NoDirectionalPreference => pose_point_angle(pose, gx, gy, false),
                PathAngleMode::ConsiderFeasiblePathOrientations => {
                    pose_point_angle_oriented(pose, gx, gy, gyaw)
                }
            };
            active[Critic::PathAngle as usize] = angle >= c.path_angle.max_angle_to_furthest as f32;
        }
        p.active = active;
        p
    }

    /// PathAlignCritic's batch-wide tests and its integrated path distances; whether it
    /// scores.
    fn prepare_align(&self, scene: &Scene, p: &mut Prepared) -> bool {
        let c = &self.cfg.path_align;
        let count = p.furthest;
        if count < c.offset_from_furthest || count == 0 {
            return false;
        }
        // Don't apply when obstacles block much of the local path.
        let count_f = count as f32;
        let mut invalid = 0.0f32;
        for i in 0..count {
            if !p.path_valid.get(i).copied().unwrap_or(false) {
                invalid += 1.0;
            }
            if invalid / count_f > c.max_path_occupancy_ratio as f32 && invalid > 2.0 {
                return false;
            }
        }
        let mut d = vec![0.0f32; count];
        for i in 1..count {
            let dx = scene.path_x[i] - scene.path_x[i - 1];
            let dy = scene.path_y[i] - scene.path_y[i - 1];
            d[i] = d[i - 1] + (dx * dx + dy * dy).sqrt();
        }
        p.align_distances = d;
        true
    }

    /// Every active critic's term for one trajectory (ObstaclesCritic's raw).
    pub fn score(&self, scene: &Scene, p: &Prepared, r: &Rollout) -> Scores {
        let mut s = Scores::default();
        let c = &self.cfg;
        let dt = scene.model_dt;
        let t = r.x.len();
        if t == 0 {
            return s;
        }
        let last = t - 1;
        for (i, critic) in Critic::ALL.into_iter().enumerate() {
            if !p.active[i] {
                continue;
            }
            s.terms[i] = match critic {
                Critic::Constraint => {
                    let over: f32 = r
                        .vx
                        .iter()
                        .map(|&v| ((v - self.max_vel).max(0.0) + (self.min_vel - v).max(0.0)) * dt)
                        .sum();
                    weighted(
                        over,
                        c.constraint.cost_weight as f32,
                        c.constraint.cost_power,
                    )
                }
                Critic::Cost => {
                    let (term, collides) = self.cost_term(p, r);
                    s.cost_collides = collides;
                    term
                }
                Critic::Obstacles => {
                    let (terms, collides) = self.obstacle_terms(p, r);
                    s.obstacles = terms;
                    s.obstacles_collide = collides;
                    0.0
                }
                Critic::Goal => {
                    let (gx, gy) = (scene.goal.0 as f32, scene.goal.1 as f32);
                    let mean =
                        r.x.iter()
                            .zip(r.y)
                            .map(|(&x, &y)| ((x - gx).powi(2) + (y - gy).powi(2)).sqrt())
                            .sum::<f32>()
                            / t as f32;
                    weighted(mean, c.goal.cost_weight as f32, c.goal.cost_power)
                }
                Critic::GoalAngle => {
                    let goal_yaw = scene.goal.2 as f32;
                    let symmetric =
                        crate::geom::normalize_angle(scene.goal.2 + std::f64::consts::PI) as f32;
                    let mean = r
                        .yaw
                        .iter()
                        .map(|&yaw| {
                            let d = shortest_angular_distance_f32(yaw, goal_yaw).abs();
                            if c.goal_angle.symmetric_yaw_tolerance {
                                d.min(shortest_angular_distance_f32(yaw, symmetric).abs())
                            } else {
                                d
                            }
                        })
                        .sum::<f32>()
                        / t as f32;
                    weighted(
                        mean,
                        c.goal_angle.cost_weight as f32,
                        c.goal_angle.cost_power,
                    )
                }
                Critic::PathAlign => self.align_term(scene, p, r),
                Critic::PathFollow => {
                    let (px, py) = (scene.path_x[p.follow_idx], scene.path_y[p.follow_idx]);
                    let d = ((r.x[last] - px).powi(2) + (r.y[last] - py).powi(2)).sqrt();
                    weighted(
                        d,
                        c.path_follow.cost_weight as f32,
                        c.path_follow.cost_power,
                    )
                }
                Critic::PathAngle => {
                    let (gx, gy) = (scene.path_x[p.angle_idx], scene.path_y[p.angle_idx]);
                    let last_yaw = r.yaw[last];
                    let between = (gy - r.y[last]).atan2(gx - r.x[last]);
                    let corrected = match self.path_angle_mode {
                        PathAngleMode::ForwardPreference => between,
                        PathAngleMode::NoDirectionalPreference => {
                            normalize_yaw_between_points(last_yaw, between)
                        }
                        PathAngleMode::ConsiderFeasiblePathOrientations => {
                            normalize_yaw_to_goal(scene.path_yaw[p.angle_idx], between)
                        }
                    };
                    let yaw = shortest_angular_distance_f32(last_yaw, corrected).abs();
                    weighted(
                        yaw,
                        c.path_angle.cost_weight as f32,
                        c.path_angle.cost_power,
                    )
                }
                Critic::PreferForward => {
                    let back: f32 = r.vx.iter().map(|&v| (-v).max(0.0) * dt).sum();
                    weighted(
                        back,
                        c.prefer_forward.cost_weight as f32,
                        c.prefer_forward.cost_power,
                    )
                }
                Critic::Twirling => {
                    let mean = r.wz.iter().map(|w| w.abs()).sum::<f32>() / t as f32;
                    weighted(mean, c.twirling.cost_weight as f32, c.twirling.cost_power)
                }
            };
        }
        s
    }

    /// CostCritic on one trajectory: its term and whether it collides.
    fn cost_term(&self, p: &Prepared, r: &Rollout) -> (f32, bool) {
        let c = &self.cfg.cost;
        let map = &*self.costmap;
        let (ox, oy) = map.origin();
        let (ox, oy, res) = (ox as f32, oy as f32, map.resolution() as f32);
        let (w, h) = (map.width(), map.height());
        let step = c.trajectory_point_step.max(1);
        let strided = (r.x.len() - 1) / step + 1;
        let mut traj_cost = 0.0f32;
        let mut collides = false;
        for j in (0..strided).map(|j| j * step) {
            let (tx, ty) = (r.x[j], r.y[j]);
            // worldToMapFloat: single precision, truncation.
            let pose_cost = if tx < ox || ty < oy {
                f32::from(NO_INFORMATION)
            } else {
                let (mx, my) = (((tx - ox) / res) as usize, ((ty - oy) / res) as usize);
                if mx < w && my < h {
                    let cost = f32::from(map.cost(mx, my));
                    if cost < 1.0 {
                        continue;
                    }
                    cost
                } else {
                    f32::from(NO_INFORMATION)
                }
            };
            if self.in_collision(pose_cost) {
                traj_cost = c.collision_cost as f32;
                collides = true;
                break;
            }
            if pose_cost >= c.near_collision_cost as f32 {
                traj_cost += c.critical_cost as f32;
            } else if !p.cost_near_goal {
                traj_cost += pose_cost;
            }
        }
        let weight = c.cost_weight as f32 / 254.0;
        let term = if c.cost_power > 1 {
            (traj_cost * (weight / strided as f32)).powf(c.cost_power as f32)
        } else {
            traj_cost * (weight / strided as f32)
        };
        (term, collides)
    }

    /// The circular robot's collision test (`inCollision` without `consider_footprint`).
    fn in_collision(&self, cost: f32) -> bool {
        match cost as u8 {
            LETHAL_OBSTACLE | INSCRIBED_INFLATED_OBSTACLE => true,
            NO_INFORMATION => !self.costmap.tracks_unknown(),
            _ => false,
        }
    }

    /// ObstaclesCritic's raw terms on one trajectory and whether it collides.
    fn obstacle_terms(&self, p: &Prepared, r: &Rollout) -> (ObstacleTerms, bool) {
        let c = &self.cfg.obstacles;
        let map = &*self.costmap;
        let inflation = map.config();
        let (radius, scale) = (
            inflation.inflation_radius as f32,
            inflation.cost_scaling_factor as f32,
        );
        let min_radius = map.inscribed_radius() as f32;
        let margin = c.collision_margin_distance as f32;
        let mut terms = ObstacleTerms::default();
        let mut traj_cost = 0.0f32;
        let mut collides = false;
        for (&x, &y) in r.x.iter().zip(r.y) {
            let cost = match map.cost_at(f64::from(x), f64::from(y)) {
                None => f32::from(NO_INFORMATION),
                Some(v) => f32::from(v),
            };
            if cost < 1.0 {
                continue;
            }
            if self.in_collision(cost) {
                collides = true;
                break;
            }
            if radius == 0.0 || scale == 0.0 {
                continue;
            }
            // distanceToObstacle, centre-point cost: less the inscribed radius.
            let dist = (scale * min_radius - cost.ln() + 253.0f32.ln()) / scale - min_radius;
            if dist < margin {
                traj_cost += margin - dist;
            }
            if !p.obstacles_near_goal {
                terms.repulsive += radius - dist;
            }
        }
        terms.raw = if collides {
            c.collision_cost as f32
        } else {
            traj_cost
        };
        (terms, collides)
    }

    /// ObstaclesCritic's term from a trajectory's raw terms, the batch's smallest repulsion
    /// and the trajectory length \[points\].
    pub fn obstacles_term(&self, terms: ObstacleTerms, min_repulsive: f32, len: usize) -> f32 {
        let c = &self.cfg.obstacles;
        let normalized = (terms.repulsive - min_repulsive) / len as f32;
        let x = c.critical_weight as f32 * terms.raw + c.repulsion_weight as f32 * normalized;
        if c.cost_power > 1 {
            x.powf(c.cost_power as f32)
        } else {
            x
        }
    }

    /// PathAlignCritic on one trajectory.
    fn align_term(&self, scene: &Scene, p: &Prepared, r: &Rollout) -> f32 {
        let c = &self.cfg.path_align;
        let step = c.trajectory_point_step.max(1);
        let sampled = (r.x.len() - 1) / step + 1;
        let mut summed = 0.0f32;
        let mut samples = 0u32;
        let mut path_pt = 0usize;
        let mut traj_dist = 0.0f32;
        let (mut tx_m1, mut ty_m1) = (r.x[0], r.y[0]);
        for k in 1..sampled {
            let (tx, ty) = (r.x[k * step], r.y[k * step]);
            let (dx, dy) = (tx - tx_m1, ty - ty_m1);
            (tx_m1, ty_m1) = (tx, ty);
            traj_dist += (dx * dx + dy * dy).sqrt();
            path_pt = find_closest_path_pt(&p.align_distances, traj_dist, path_pt);
            if p.path_valid.get(path_pt).copied().unwrap_or(false) {
                let (dx, dy) = (scene.path_x[path_pt] - tx, scene.path_y[path_pt] - ty);
                samples += 1;
                summed += if c.use_path_orientations {
                    let dyaw =
                        shortest_angular_distance_f32(scene.path_yaw[path_pt], r.yaw[k * step]);
                    (dx * dx + dy * dy + dyaw * dyaw).sqrt()
                } else {
                    (dx * dx + dy * dy).sqrt()
                };
            }
        }
        let cost = if samples > 0 {
            summed / samples as f32
        } else {
            0.0
        };
        weighted(cost, c.cost_weight as f32, c.cost_power)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::costmap::InflationConfig;

    /// Nav2's test costmap: `Costmap2DROS("dummy_costmap")`, 5 x 5 m at 0.1 m, free.
    fn dummy_costmap() -> Arc<Costmap> {
        free_costmap(vec![0; 2500])
    }

    fn free_costmap(costs: Vec<u8>) -> Arc<Costmap> {
        let cfg = InflationConfig::default();
        Arc::new(Costmap::from_master(50, 50, 0.1, (0.0, 0.0), costs, &cfg).unwrap())
    }

    /// The critics with Nav2's code defaults where the tests read them (the tests' node has
    /// no YAML), each critic alone.
    fn only(critic: Critic, cfg: CriticsConfig, costmap: Arc<Costmap>) -> Critics {
        let mut cfg = cfg;
        cfg.constraint.enabled = critic == Critic::Constraint;
        cfg.cost.enabled = critic == Critic::Cost;
        cfg.obstacles.enabled = critic == Critic::Obstacles;
        cfg.goal.enabled = critic == Critic::Goal;
        cfg.goal_angle.enabled = critic == Critic::GoalAngle;
        cfg.path_align.enabled = critic == Critic::PathAlign;
        cfg.path_follow.enabled = critic == Critic::PathFollow;
        cfg.path_angle.enabled = critic == Critic::PathAngle;
        cfg.prefer_forward.enabled = critic == Critic::PreferForward;
        cfg.twirling.enabled = critic == Critic::Twirling;
        // The tests' fresh node: vy_max undeclared, 0.
        Critics::new(cfg, 0.5, -0.35, 0.0, 0.25, costmap)
    }

    /// A trajectory of `t` steps, all zeros (Nav2's `reset` trajectories).
    struct Traj {
        vx: Vec<f32>,
        wz: Vec<f32>,
        x: Vec<f32>,
        y: Vec<f32>,
        yaw: Vec<f32>,
    }

    impl Traj {
        fn zeros(t: usize) -> Self {
            Self {
                vx: vec![0.0; t],
                wz: vec![0.0; t],
                x: vec![0.0; t],
                y: vec![0.0; t],
                yaw: vec![0.0; t],
            }
        }

        fn rollout(&self) -> Rollout<'_> {
            Rollout {
                vx: &self.vx,
                wz: &self.wz,
                x: &self.x,
                y: &self.y,
                yaw: &self.yaw,
            }
        }
    }

    fn scene(robot_x: f64, goal: (f64, f64, f64), path_len: usize) -> Scene {
        Scene {
            robot: (robot_x, 0.0, 0.0),
            goal,
            path_x: vec![0.0; path_len],
            path_y: vec![0.0; path_len],
            path_yaw: vec![0.0; path_len],
            model_dt: 0.1,
            remaining: 0.0,
        }
    }

    /// The term of `critic` for `traj`, with the furthest reached point `furthest`.
    fn term(c: &Critics, s: &Scene, traj: &Traj, critic: Critic, furthest: usize) -> f32 {
        let p = c.prepare_from(s, furthest);
        c.score(s, &p, &traj.rollout()).terms[critic as usize]
    }

    #[test]
    fn constraint_critic_costs_speed_beyond_the_limits() {
        // Nav2's CriticTests.ConstraintsCritic: 30 steps at 0.4 m/s cost nothing; at 0.6 and
        // at -0.45, 4.0 weight * 0.1 dt * 0.1 excess * 30 steps = 1.2.
        let c = only(
            Critic::Constraint,
            CriticsConfig::default(),
            dummy_costmap(),
        );
        let s = scene(0.0, (0.0, 0.0, 0.0), 0);
        let mut traj = Traj::zeros(30);
        traj.vx.fill(0.4);
        traj.wz.fill(1.0);
        assert_eq!(term(&c, &s, &traj, Critic::Constraint, 0), 0.0);
        traj.vx.fill(0.6);
        assert!((term(&c, &s, &traj, Critic::Constraint, 0) - 1.2).abs() < 0.01);
        traj.vx.fill(-0.45);
        assert!((term(&c, &s, &traj, Critic::Constraint, 0) - 1.2).abs() < 0.01);
        // As Nav2 runs it (vy_max declared 0.5 by the optimizer first): the bound is
        // sqrt(0.5^2 + 0.5^2) = 0.707 m/s, and 0.6 m/s costs nothing.
        let nav2 = Critics::new(c.cfg, 0.5, -0.35, 0.5, 0.25, dummy_costmap());
        traj.vx.fill(0.6);
        assert_eq!(term(&nav2, &s, &traj, Critic::Constraint, 0), 0.0);
        traj.vx.fill(0.8);
        let want = 4.0 * 0.1 * (0.8 - 0.5f32.hypot(0.5)) * 30.0;
        assert!((term(&nav2, &s, &traj, Critic::Constraint, 0) - want).abs() < 1e-4);
    }

    #[test]
    fn goal_angle_critic_scores_the_heading_error_near_the_goal() {
        // Nav2's CriticTests.GoalAngleCritic: goal (10, 0) facing pi; robot at 1 and 9.2:
        // nothing; at 9.7 (within 0.5): pi * 3.0 = 9.42.
        let c = only(Critic::GoalAngle, CriticsConfig::default(), dummy_costmap());
        let traj = Traj::zeros(30);
        let goal = (10.0, 0.0, std::f64::consts::PI);
        for x in [1.0, 9.2] {
            assert_eq!(
                term(&c, &scene(x, goal, 10), &traj, Critic::GoalAngle, 0),
                0.0
            );
        }
        let cost = term(&c, &scene(9.7, goal, 10), &traj, Critic::GoalAngle, 0);
        assert!((cost - 9.42).abs() < 0.02, "{cost}");
        // CriticTests.GoalAngleSymmetricCritic: the reversed goal heading is free.
        let mut cfg = CriticsConfig::default();
        cfg.goal_angle.symmetric_yaw_tolerance = true;
        let sym = only(Critic::GoalAngle, cfg, dummy_costmap());
        assert!(term(&sym, &scene(9.7, goal, 10), &traj, Critic::GoalAngle, 0).abs() < 0.02);
    }

    #[test]
    fn goal_critic_scores_the_mean_distance_to_the_goal() {
        // Nav2's CriticTests.GoalCritic: robot at 1, goal at 10: nothing; goal at 0.5:
        // trajectories at the origin cost 0.5 * 5.0 = 2.5 each (2500 over 1000).
        let c = only(Critic::Goal, CriticsConfig::default(), dummy_costmap());
        let traj = Traj::zeros(30);
        assert_eq!(
            term(
                &c,
                &scene(1.0, (10.0, 0.0, 0.0), 10),
                &traj,
                Critic::Goal,
                0
            ),
            0.0
        );
        let cost = term(&c, &scene(1.0, (0.5, 0.0, 0.0), 10), &traj, Critic::Goal, 0);
        assert!((cost - 2.5).abs() < 1e-6, "{cost}");
    }

    #[test]
    #[allow(
        clippy::approx_constant,
        reason = "Nav2's default is the literal 0.785398"
    )]
    fn path_angle_critic_follows_nav2s_three_modes() {
        // Nav2's CriticTests.PathAngleCritic, with its code defaults (weight 2.2,
        // max_angle_to_furthest 0.785398), the furthest reached point set to 2, so the
        // point aimed at is 2 + 4 = 6.
        let mut cfg = CriticsConfig::default();
        cfg.path_angle.cost_weight = 2.2;
        cfg.path_angle.max_angle_to_furthest = 0.785398;
        let mut c = only(Critic::PathAngle, cfg, dummy_costmap());
        let traj = Traj::zeros(30);
        // Within the goal's 0.5 m: nothing.
        let mut s = scene(0.0, (0.15, 0.0, 0.0), 10);
        s.path_x[9] = 0.15;
        assert_eq!(term(&c, &s, &traj, Critic::PathAngle, 2), 0.0);
        let mut s = scene(0.0, (0.95, 0.0, 0.0), 10);
        s.path_x[9] = 0.95;
        let at = |s: &mut Scene, x: f32, y: f32| {
            s.path_x[6] = x;
            s.path_y[6] = y;
        };
        at(&mut s, 1.0, 0.0);
        assert_eq!(term(&c, &s, &traj, Critic::PathAngle, 2), 0.0);
        at(&mut s, -1.0, 4.0);
        // atan2(4, -1) = 1.8158 * 2.2 = 3.9947.
        let cost = term(&c, &s, &traj, Critic::PathAngle, 2);
        assert!((cost - 3.9947).abs() < 1e-2, "{cost}");
        for mode in [
            PathAngleMode::NoDirectionalPreference,
            PathAngleMode::ConsiderFeasiblePathOrientations,
        ] {
            c.path_angle_mode = mode;
            at(&mut s, 1.0, 0.0);
            assert_eq!(term(&c, &s, &traj, Critic::PathAngle, 2), 0.0, "{mode:?}");
            at(&mut s, -1.0, 0.0);
            assert_eq!(term(&c, &s, &traj, Critic::PathAngle, 2), 0.0, "{mode:?}");
            at(&mut s, -1.0, 4.0);
            // The reversed direction, pi - 1.8158 = 1.3258, * 2.2 = 2.9167.
            let cost = term(&c, &s, &traj, Critic::PathAngle, 2);
            assert!((cost - 2.9167).abs() < 1e-2, "{mode:?}: {cost}");
        }
    }

    #[test]
    fn the_goal_can_be_measured_along_the_plan() {
        // The robot 1.0 m beside the goal with 5 m of plan to go (the lane beside the last
        // one): Nav2 turns GoalCritic on and PathFollowCritic off; measured along the plan,
        // the other way round.
        let mut s = scene(0.0, (0.0, 1.0, 0.0), 10);
        s.remaining = 5.0;
        s.path_x[9] = 1.0;
        let nav2 = Critics::new(
            CriticsConfig::default(),
            0.5,
            -0.35,
            0.0,
            0.25,
            dummy_costmap(),
        );
        let p = nav2.prepare_from(&s, 0);
        assert!(p.active[Critic::Goal as usize]);
        assert!(!p.active[Critic::PathFollow as usize]);
        let cfg = CriticsConfig {
            goal_distance_along_path: true,
            ..CriticsConfig::default()
        };
        let along = Critics::new(cfg, 0.5, -0.35, 0.0, 0.25, dummy_costmap());
        let p = along.prepare_from(&s, 0);
        assert!(!p.active[Critic::Goal as usize]);
        assert!(p.active[Critic::PathFollow as usize]);
        // With 1 m of plan left, the goal critic is on again.
        s.remaining = 1.0;
        assert!(along.prepare_from(&s, 0).active[Critic::Goal as usize]);
    }

    #[test]
    fn no_directional_preference_needs_reversing() {
        let mut cfg = CriticsConfig::default();
        cfg.path_angle.mode = PathAngleMode::NoDirectionalPreference;
        let forward_only = Critics::new(cfg, 0.5, 0.0, 0.0, 0.25, dummy_costmap());
        assert_eq!(
            forward_only.path_angle_mode,
            PathAngleMode::ForwardPreference
        );
        let reversing = Critics::new(cfg, 0.5, -0.35, 0.0, 0.25, dummy_costmap());
        assert_eq!(
            reversing.path_angle_mode,
            PathAngleMode::NoDirectionalPreference
        );
    }

    #[test]
    fn prefer_forward_critic_costs_reversing_away_from_the_goal() {
        // Nav2's CriticTests.PreferForwardCritic: robot at 1, goal at 0.15 (0.85 m off):
        // forward costs nothing; -1 m/s for 30 steps: 1.0 * 0.1 dt * 5.0 * 30 = 15.
        let c = only(
            Critic::PreferForward,
            CriticsConfig::default(),
            dummy_costmap(),
        );
        let mut traj = Traj::zeros(30);
        let s = scene(1.0, (0.15, 0.0, 0.0), 10);
        traj.vx.fill(1.0);
        assert_eq!(term(&c, &s, &traj, Critic::PreferForward, 0), 0.0);
        traj.vx.fill(-1.0);
        let cost = term(&c, &s, &traj, Critic::PreferForward, 0);
        assert!((cost - 15.0).abs() < 1e-3, "{cost}");
        // Within 0.5 m of the goal it does not score.
        let near = scene(0.3, (0.15, 0.0, 0.0), 10);
        assert_eq!(term(&c, &near, &traj, Critic::PreferForward, 0), 0.0);
    }

    #[test]
    fn twirling_critic_costs_the_mean_yaw_rate() {
        // Nav2's CriticTests.TwirlingCritic: 10 rad/s throughout: 10 * 10.0 = 100. (Its last
        // step, mt19937 noise of sigma 0.5, cannot be reproduced.)
        let mut cfg = CriticsConfig::default();
        cfg.twirling.enabled = true;
        let c = only(Critic::Twirling, cfg, dummy_costmap());
        let mut traj = Traj::zeros(30);
        let s = scene(1.0, (0.15, 0.0, 0.0), 10);
        assert_eq!(term(&c, &s, &traj, Critic::Twirling, 0), 0.0);
        traj.wz.fill(10.0);
        let cost = term(&c, &s, &traj, Critic::Twirling, 0);
        assert!((cost - 100.0).abs() < 1e-4, "{cost}");
        // Within the goal checker's 0.25 m: nothing.
        assert_eq!(
            term(
                &c,
                &scene(0.2, (0.15, 0.0, 0.0), 10),
                &traj,
                Critic::Twirling,
                0
            ),
            0.0
        );
    }

    #[test]
    fn path_follow_critic_drives_the_end_to_a_point_ahead() {
        // Nav2's CriticTests.PathFollowCritic (code default offset 6): robot at 2, goal
        // 1.8: within 1.4, nothing; goal 0.15 (path point 5): the end at the origin is 0.15
        // from it: 0.15 * 5.0 = 0.75 (750 over 1000).
        let mut cfg = CriticsConfig::default();
        cfg.path_follow.offset_from_furthest = 6;
        let c = only(Critic::PathFollow, cfg, dummy_costmap());
        let traj = Traj::zeros(30);
        let mut s = scene(2.0, (1.8, 0.0, 0.0), 6);
        s.path_x[5] = 1.8;
        assert_eq!(term(&c, &s, &traj, Critic::PathFollow, 0), 0.0);
        s.goal.0 = 0.15;
        s.path_x[5] = 0.15;
        let p = c.prepare(&s, [0.0f32].into_iter(), [0.0f32].into_iter());
        assert_eq!(p.furthest, 0);
        let cost = c.score(&s, &p, &traj.rollout()).terms[Critic::PathFollow as usize];
        assert!((cost - 0.75).abs() < 1e-5, "{cost}");
    }

    #[test]
    fn path_align_critic_scores_the_distance_to_the_path() {
        // Nav2's CriticTests.PathAlignCritic with its code defaults (weight 10, occupancy
        // 0.07).
        let mut cfg = CriticsConfig::default();
        cfg.path_align.cost_weight = 10.0;
        cfg.path_align.max_path_occupancy_ratio = 0.07;
        let c = only(Critic::PathAlign, cfg, dummy_costmap());
        let mut traj = Traj::zeros(30);
        // Within 0.5 m of the goal: nothing.
        let mut s = scene(1.0, (0.85, 0.0, 0.0), 10);
        s.path_x[9] = 0.85;
        assert_eq!(term(&c, &s, &traj, Critic::PathAlign, 0), 0.0);
        // Far enough, but the furthest reached point (0) is short of offset 20: nothing.
        s.goal.0 = 0.15;
        s.path_x[9] = 0.15;
        let p = c.prepare(&s, [0.0f32].into_iter(), [0.0f32].into_iter());
        assert_eq!(p.furthest, 0);
        assert!(!p.active[Critic::PathAlign as usize]);
        // 22 path points 0, 0.1, ..., 0.9, then 0.9 repeated; furthest 21; the trajectory
        // standing at x = 0.66: its integrated distance stays 0, so every sample aligns to
        // point 0: 0.66 * 10 = 6.6 (6600 over 1000).
        let mut s = scene(0.0, (0.9, 0.0, 0.0), 22);
        for i in 0..22 {
            s.path_x[i] = 0.1 * i.min(9) as f32;
        }
        traj.x.fill(0.66);
        let cost = term(&c, &s, &traj, Critic::PathAlign, 21);
        assert!((cost - 6.6).abs() < 1e-5, "{cost}");
        // The path in a lethal island (cells 11..=30 squared): blocked, nothing.
        let mut costs = vec![0u8; 2500];
        for i in 11..=30 {
            for j in 11..=30 {
                costs[j * 50 + i] = 254;
            }
        }
        let blocked = only(Critic::PathAlign, cfg, free_costmap(costs));
        s.path_x.fill(1.5);
        s.path_y.fill(1.5);
        s.goal = (1.5, 0.0, 0.0);
        assert_eq!(term(&blocked, &s, &traj, Critic::PathAlign, 21), 0.0);
    }

    #[test]
    fn path_align_prefers_waiting_then_driving_to_driving_at_once_off_an_inside_corner() {
        // The office MPPI preset's stall (presets/compare/office-mppi.toml, t = 7.7 s): the
        // robot 0.09 m inside the spiral's first corner, the local path (nav2_params.yaml's
        // 1.7 m, 0.05 m apart) north from (2.5, 3.2) to (2.5, 3.5), west to (1.5, 3.5)
        // (the corners' poses doubled, as the densified plan has them), south to (1.5, 3.1);
        // the furthest reached point 24 (what the cycle's batch gave). Three trajectories
        // heading straight at (1.9, 3.5), 0.584 m away, over Nav2's 56 steps of 0.05 s:
        // at once at 0.2086 m/s; standing for 28 steps, then at 0.4171 m/s (the same end);
        // standing. PathFollow sees only the end; PathAlign matches each sample to the path
        // point at its integrated distance, so the samples a standing start keeps by the
        // robot match point 0, 0.09 m away, while moving ones match points round the corner
        // 0.2-0.4 m away: with Nav2's weights driving at once costs more than standing, and
        // the cheapest is to wait and go later, which the next cycle's sequence again puts
        // off (the command stays near 0 while the optimal trajectory reaches ahead).
        let c = Critics::new(
            CriticsConfig::default(),
            0.5,
            -0.35,
            0.5,
            0.25,
            dummy_costmap(),
        );
        let mut path: Vec<(f32, f32)> = (0..7).map(|i| (2.5, 3.2 + 0.05 * i as f32)).collect();
        path.push((2.5, 3.5));
        path.extend((1..=20).map(|i| (2.5 - 0.05 * i as f32, 3.5)));
        path.push((1.5, 3.5));
        path.extend((1..=8).map(|i| (1.5, 3.5 - 0.05 * i as f32)));
        assert_eq!(path.len(), 37);
        let (rx, ry) = (2.413f32, 3.221f32);
        let (ex, ey) = (1.9f32, 3.5f32);
        let d = (ex - rx).hypot(ey - ry);
        let (ux, uy) = ((ex - rx) / d, (ey - ry) / d);
        let heading = uy.atan2(ux);
        let s = Scene {
            robot: (f64::from(rx), f64::from(ry), f64::from(heading)),
            // The plan's end far away: the goal critics off, the path critics on.
            goal: (10.0, 10.0, 0.0),
            path_x: path.iter().map(|p| p.0).collect(),
            path_y: path.iter().map(|p| p.1).collect(),
            path_yaw: vec![0.0; 37],
            model_dt: 0.05,
            remaining: -1.0,
        };
        let t = 56;
        let drive = |v: &[f32]| {
            let mut traj = Traj::zeros(t);
            let (mut x, mut y) = (rx, ry);
            for (i, &vi) in v.iter().enumerate() {
                x += vi * ux * 0.05;
                y += vi * uy * 0.05;
                (traj.vx[i], traj.x[i], traj.y[i], traj.yaw[i]) = (vi, x, y, heading);
            }
            let p = c.prepare_from(&s, 24);
            assert!(p.active[Critic::PathAlign as usize] && p.active[Critic::PathFollow as usize]);
            let terms = c.score(&s, &p, &traj.rollout()).terms;
            (
                terms[Critic::PathAlign as usize],
                terms[Critic::PathFollow as usize],
            )
        };
        let v = d / 2.8;
        let at_once = drive(&vec![v; t]);
        let mut later = vec![0.0f32; 28];
        later.resize(t, 2.0 * v);
        let later = drive(&later);
        let standing = drive(&vec![0.0; t]);
        // Standing, by hand: 14 * |(2.5, 3.2) - robot| = 14 * 0.08950 = 1.2530, and
        // 5 * |(1.5, 3.45) - robot| (point 24 + 5) = 5 * 0.94128 = 4.7064.
        assert!((standing.0 - 1.2530).abs() < 1e-3, "{standing:?}");
        assert!((standing.1 - 4.7064).abs() < 1e-3, "{standing:?}");
        // The same end, so the same PathFollow, 5 * |(1.5, 3.45) - (1.9, 3.5)| = 2.0156.
        assert!((at_once.1 - 2.0156).abs() < 1e-3, "{at_once:?}");
        assert!((later.1 - 2.0156).abs() < 1e-3, "{later:?}");
        // PathAlign (the samples' mean distance, computed apart in double precision): 4.1456
        // at once, 2.6664 waiting first.
        assert!((at_once.0 - 4.1456).abs() < 1e-3, "{at_once:?}");
        assert!((later.0 - 2.6664).abs() < 1e-3, "{later:?}");
        let total = |(a, f): (f32, f32)| a + f;
        assert!(total(later) < total(standing) && total(standing) < total(at_once));
    }

    #[test]
    fn cost_critic_adds_the_costs_along_the_trajectory() {
        // A 5 m strip at 0.1 m: cost 100 at x in [1.0, 1.1), 253 (inscribed) at [3, 3.1).
        let mut costs = vec![0u8; 2500];
        for j in 0..50 {
            costs[j * 50 + 10] = 100;
            costs[j * 50 + 30] = 253;
        }
        let c = only(Critic::Cost, CriticsConfig::default(), free_costmap(costs));
        let s = Scene {
            robot: (0.05, 0.5, 0.0),
            goal: (4.95, 0.5, 0.0),
            ..Scene::default()
        };
        // 30 points at x = 0.05 + 0.05 j (points 19 and 20 in the 100 cell); every second
        // point is checked (step 2): 15 points, x = 0.05 + 0.1 k, one of them (k = 10,
        // x = 1.05) on the cost: 100 * (3.81 / 254) / 15.
        let mut traj = Traj::zeros(30);
        for j in 0..30 {
            traj.x[j] = 0.05 + 0.05 * j as f32;
            traj.y[j] = 0.5;
        }
        let p = c.prepare_from(&s, 0);
        let scores = c.score(&s, &p, &traj.rollout());
        let want = 100.0 * (3.81f32 / 254.0 / 15.0);
        assert!((scores.terms[Critic::Cost as usize] - want).abs() < 1e-6);
        assert!(!scores.cost_collides);
        // Through the inscribed cell: a collision, the whole cost collision_cost.
        for j in 0..30 {
            traj.x[j] = 2.55 + 0.05 * j as f32;
        }
        let scores = c.score(&s, &p, &traj.rollout());
        assert!(scores.cost_collides);
        let want = 1_000_000.0 * (3.81f32 / 254.0 / 15.0);
        assert!((scores.terms[Critic::Cost as usize] - want).abs() < 1.0);
        // Off the map: unknown, a collision when unknown space is not tracked.
        traj.x.fill(-1.0);
        assert!(c.score(&s, &p, &traj.rollout()).cost_collides);
    }

    #[test]
    fn cost_critic_keeps_only_the_critical_cost_near_the_goal() {
        let mut costs = vec![0u8; 2500];
        for j in 0..50 {
            costs[j * 50 + 5] = 100;
            costs[j * 50 + 6] = 252;
        }
        let mut cfg = CriticsConfig::default();
        cfg.cost.near_collision_cost = 252;
        let c = only(Critic::Cost, cfg, free_costmap(costs));
        let mut traj = Traj::zeros(3);
        traj.x.copy_from_slice(&[0.55, 0.65, 0.05]);
        traj.y.fill(0.5);
        // Step 2 checks points 0 and 2: 100 (plain) and nothing; far from the goal.
        let far = Scene {
            robot: (0.0, 0.5, 0.0),
            goal: (4.0, 0.5, 0.0),
            ..Scene::default()
        };
        let p = c.prepare_from(&far, 0);
        let w = 3.81f32 / 254.0 / 2.0;
        assert!((c.score(&far, &p, &traj.rollout()).terms[1] - 100.0 * w).abs() < 1e-6);
        // Near the goal (within 1.0 m) the plain cost goes; a point at 252 >=
        // near_collision_cost still adds critical_cost.
        let near = Scene {
            goal: (0.5, 0.5, 0.0),
            ..far
        };
        let p = c.prepare_from(&near, 0);
        assert_eq!(c.score(&near, &p, &traj.rollout()).terms[1], 0.0);
        traj.x[0] = 0.65;
        assert!((c.score(&near, &p, &traj.rollout()).terms[1] - 300.0 * w).abs() < 1e-5);
    }

    #[test]
    fn obstacles_critic_backs_the_distance_out_of_the_cost() {
        // A cell of cost 100 for a robot of inscribed radius r (0.5 m radius, 0.01 padding),
        // scaling 10: distance (10 r - ln 100 + ln 253) / 10 - r = ln(2.53) / 10 = 0.0928 m,
        // under the 0.1 m margin: raw 0.1 - 0.0928; repulsion 0.55 - 0.0928.
        let mut costs = vec![0u8; 2500];
        costs[5 * 50 + 5] = 100;
        let mut cfg = CriticsConfig::default();
        cfg.obstacles.enabled = true;
        let c = only(Critic::Obstacles, cfg, free_costmap(costs));
        let s = Scene {
            robot: (0.0, 0.0, 0.0),
            goal: (4.0, 4.0, 0.0),
            ..Scene::default()
        };
        let mut traj = Traj::zeros(4);
        traj.x.copy_from_slice(&[0.55, 1.0, 1.0, 1.0]);
        traj.y.copy_from_slice(&[0.55, 1.0, 1.0, 1.0]);
        let p = c.prepare_from(&s, 0);
        let scores = c.score(&s, &p, &traj.rollout());
        let d = (2.53f32).ln() / 10.0;
        assert!(
            (scores.obstacles.raw - (0.1 - d)).abs() < 1e-5,
            "{:?}",
            scores.obstacles
        );
        assert!((scores.obstacles.repulsive - (0.55 - d)).abs() < 1e-5);
        // The term: 20 * raw + 1.5 * (repulsion - the batch's least) / 4 points.
        let term = c.obstacles_term(scores.obstacles, 0.0, 4);
        let want = 20.0 * (0.1 - d) + 1.5 * (0.55 - d) / 4.0;
        assert!((term - want).abs() < 1e-5);
        // A lethal point: collision_cost, the repulsion so far.
        let mut costs = vec![0u8; 2500];
        costs[10 * 50 + 10] = 254;
        let lethal = only(Critic::Obstacles, cfg, free_costmap(costs));
        let scores = lethal.score(&s, &p, &traj.rollout());
        assert!(scores.obstacles_collide);
        assert_eq!(scores.obstacles.raw, 100_000.0);
    }
}
