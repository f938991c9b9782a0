//! The other answers to the same question: path trackers, which follow the plan itself at a
//! speed of their own instead of chasing the interpolator's timed carrot.
//!
//! - [`rpp`]: Nav2's Regulated Pure Pursuit (`nav2_regulated_pure_pursuit_controller`).
//! - [`pursuit`]: plain pure pursuit as the seed describes it (fixed look-ahead, fixed speed).
//! - [`graceful`]: Nav2's Graceful controller, point stabilisation on motion targets taken
//!   from the densified path (Park and Kuipers, ICRA 2011).
//! - [`mppi`]: Nav2's Model Predictive Path Integral controller, sampled trajectories scored
//!   by critics on the map's [`Costmap`].
//!
//! Each is given the whole plan at construction and, on every controller tick, the robot's
//! pose feedback and its measured velocity (Nav2's `computeVelocityCommands(pose, velocity)`).
//! The plan is kept and pruned as Nav2 kilted's `PathHandler` does ([`PathHandler`]); the run
//! ends when the goal checker ([`GoalChecker`], Nav2's `SimpleGoalChecker`) says the last pose
//! is reached, not when a carrot arrives. The trackers that read Nav2's costmap get the run's
//! ([`crate::costmap`], built from the map once per run): MPPI's critics, RPP's cost regulation
//! and collision detection. Graceful's footprint checks are left out (the coverage plan keeps
//! clear of the obstacles by construction).
//!
//! Frames: `robot` is base_link (x forward, y left); the plan is transformed into it on every
//! tick, as Nav2 does, so the formulas read as in Nav2's code.

pub mod graceful;
pub mod mppi;
pub mod pursuit;
pub mod rpp;

use std::sync::Arc;

use crate::costmap::Costmap;
use crate::geom::{Pose2, normalize_angle};

/// Which controller drives the robot (`controller.kind`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ControllerKind {
    /// nobleo tracking_pid on the interpolator's carrot (covtune's default, upstream's pair).
    #[default]
    TrackingPid,
    /// Nav2's Regulated Pure Pursuit.
    RegulatedPurePursuit,
    /// Pure pursuit as the seed describes it.
    PurePursuit,
    /// Nav2's Graceful controller (point stabilisation).
    Graceful,
    /// Nav2's MPPI controller (sampled trajectories scored by critics on the costmap).
    Mppi,
}

impl ControllerKind {
    /// Every kind, in the order of [`ControllerKind::NAMES`].
    pub const ALL: [ControllerKind; 5] = [
        ControllerKind::TrackingPid,
        ControllerKind::RegulatedPurePursuit,
        ControllerKind::PurePursuit,
        ControllerKind::Graceful,
        ControllerKind::Mppi,
    ];
    /// The kinds' names in a preset, in the order of [`ControllerKind::ALL`].
    pub const NAMES: [&'static str; 5] = [
        "tracking_pid",
        "regulated_pure_pursuit",
        "pure_pursuit",
        "graceful",
        "mppi",
    ];

    /// The kind's name in a preset.
    pub fn name(self) -> &'static str {
        // ALL and NAMES are in the enum's order (a test checks it).
        Self::NAMES[self as usize]
    }

    /// Whether the kind follows the plan itself (everything but tracking_pid).
    pub fn is_path_tracker(self) -> bool {
        self != ControllerKind::TrackingPid
    }

    /// Whether the kind reads the run's costmap (MPPI's critics, RPP's cost regulation and
    /// collision detection): the run builds one from its map only then.
    pub fn reads_costmap(self) -> bool {
        matches!(
            self,
            ControllerKind::RegulatedPurePursuit | ControllerKind::Mppi
        )
    }
}

/// What a path tracker is doing on a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Following the plan (RPP's and pure pursuit's `w = v * curvature`, Graceful's control
    /// law).
    Track,
    /// RPP: turning in place toward the look-ahead point (`rotate_to_heading_min_angle`).
    RotateToPath,
    /// RPP: turning in place to the goal's heading once within the goal tolerance.
    RotateToGoal,
    /// Graceful: the initial rotation toward the first motion target.
    InitialRotation,
    /// Graceful: the final rotation to the goal's heading.
    FinalRotation,
    /// Pure pursuit: no point of the path ahead on the look-ahead circle (the robot is farther
    /// from the path than the look-ahead); steering to the path's nearest point instead.
    OffPath,
}

impl Mode {
    /// The mode in words, for the CSV and the recording.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Track => "track",
            Mode::RotateToPath => "rotate_to_path",
            Mode::RotateToGoal => "rotate_to_goal",
            Mode::InitialRotation => "initial_rotation",
            Mode::FinalRotation => "final_rotation",
            Mode::OffPath => "off_path",
        }
    }
}

/// Nav2's controller server's `min_x_velocity_threshold`, `min_y_velocity_threshold` and
/// `min_theta_velocity_threshold` (kilted's defaults) [m/s, rad/s]: an odometry velocity of
/// at most this magnitude reaches the controller as zero.
pub const MIN_VELOCITY_THRESHOLD: f64 = 1e-4;

/// The controller server's `getThresholdedVelocity`: `velocity` when its magnitude is above
/// `threshold`, else 0.
pub fn thresholded(velocity: f64, threshold: f64) -> f64 {
    if velocity.abs() > threshold {
        velocity
    } else {
        0.0
    }
}

/// What a path tracker is given on a tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerInput {
    /// base_link in the map frame, as the controller sees it (pose feedback) [m, m, rad].
    pub world_from_robot: Pose2,
    /// The forward speed of the base's odometry, as the controller server passes it on
    /// (thresholded: [`MIN_VELOCITY_THRESHOLD`]) \[m/s\].
    pub v: f64,
    /// The yaw rate of the base's odometry, thresholded alike \[rad/s\].
    pub w: f64,
    /// The controller period, `1 / loop_rate` \[s\] (Nav2's `control_duration_`).
    pub dt: f64,
}

/// A path tracker's command and what it steered by.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerOutput {
    /// Forward speed command \[m/s\].
    pub v: f64,
    /// Yaw rate command \[rad/s\].
    pub w: f64,
    /// The point steered to (RPP's and pure pursuit's look-ahead point, Graceful's motion
    /// target), map frame; its yaw is the target's orientation where the controller has one,
    /// else the direction of the path there [m, m, rad].
    pub world_from_target: Pose2,
    /// The curvature commanded or steered by \[1/m\] (positive: to the left).
    pub curvature: f64,
    /// The speed the controller regulated to on this tick (before an in-place rotation sets
    /// it to 0) \[m/s\].
    pub regulated_v: f64,
    /// The controller's nominal speed (`desired_linear_vel`, `linear_vel`, `v_linear_max`)
    /// \[m/s\].
    pub set_speed: f64,
    /// What the controller is doing.
    pub mode: Mode,
    /// Index in the run's path of the pose the pruned plan starts at (the closest pose; for
    /// Graceful, the path pose before the densified pose).
    pub path_index: usize,
    /// Length of the plan from the pruned plan's first pose to the goal (the whole plan, not
    /// the local part) \[m\].
    pub remaining_m: f64,
}

/// Why a path tracker has no command (Nav2's controller exceptions, which abort the task).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TrackerError {
    /// No pose of the plan lies within the local plan's extent of the robot.
    #[error(
        "no pose of the plan within {extent_m} m of the robot at ({x:.3}, {y:.3}) m \
         (Nav2's InvalidPath)"
    )]
    NoPlanInReach {
        /// The local plan's extent \[m\].
        extent_m: f64,
        /// Robot x \[m\].
        x: f64,
        /// Robot y \[m\].
        y: f64,
    },
    /// RPP with `interpolate_curvature_after_goal` on, on a plan of a single pose.
    #[error(
        "the plan has a single pose, which regulated_pure_pursuit refuses while \
         interpolate_curvature_after_goal is on (Nav2's InvalidPath: Received plan with length \
         of one)"
    )]
    UnitPlan,
    /// Graceful found no motion target between `min_lookahead` and `max_lookahead`.
    #[error(
        "no motion target between min_lookahead {min_m} m and max_lookahead {max_m} m along \
         the plan (Nav2's NoValidControl; densify the path: graceful.path_spacing)"
    )]
    NoTarget {
        /// `min_lookahead` \[m\].
        min_m: f64,
        /// `max_lookahead` \[m\].
        max_m: f64,
    },
    /// MPPI: the plan's pose closest to the robot lies off the costmap, so the local plan is
    /// empty.
    #[error(
        "the plan's pose closest to the robot at ({x:.3}, {y:.3}) m lies off the costmap \
         (Nav2 MPPI's InvalidPath: the transformed plan has 0 poses)"
    )]
    PlanOffCostmap {
        /// Robot x \[m\].
        x: f64,
        /// Robot y \[m\].
        y: f64,
    },
    /// MPPI: every sampled trajectory collides, and the soft resets did not help.
    #[error(
        "every MPPI trajectory collides, after {resets} soft reset(s) (Nav2's NoValidControl: \
         Optimizer fail to compute path; robot at ({x:.3}, {y:.3}) m)"
    )]
    NoValidControl {
        /// Soft resets made (`retry_attempt_limit` + 1).
        resets: usize,
        /// Robot x \[m\].
        x: f64,
        /// Robot y \[m\].
        y: f64,
    },
    /// RPP: the robot is off the costmap (Nav2's ControllerException in `costAtPose`).
    #[error(
        "the robot at ({x:.3}, {y:.3}) m is off the costmap (Nav2 RPP's ControllerException: \
         the costmap is too small to encapsulate the robot footprint)"
    )]
    OffCostmap {
        /// Robot x \[m\].
        x: f64,
        /// Robot y \[m\].
        y: f64,
    },
    /// RPP: the footprint collides now or on the commanded arc before the carrot
    /// (`use_collision_detection`).
    #[error(
        "collision ahead of the robot at ({x:.3}, {y:.3}) m on the command ({v:.3} m/s, \
         {w:.3} rad/s) (Nav2 RPP's NoValidControl: detected collision ahead; \
         regulated_pure_pursuit.use_collision_detection)"
    )]
    CollisionAhead {
        /// Robot x \[m\].
        x: f64,
        /// Robot y \[m\].
        y: f64,
        /// The forward speed that would collide \[m/s\].
        v: f64,
        /// The yaw rate that would collide \[rad/s\].
        w: f64,
    },
    /// MPPI: the controller period is longer than the trajectories' time step.
    #[error(
        "controller period {period_s} s is longer than mppi.model_dt {model_dt_s} s: set \
         controller.loop_rate to 1 / model_dt (Nav2's ControllerException)"
    )]
    ControllerPeriod {
        /// `1 / loop_rate` \[s\].
        period_s: f64,
        /// `model_dt` \[s\].
        model_dt_s: f64,
    },
}

/// A controller that follows the plan given at its construction.
pub trait PathTracker: Send {
    /// One control update.
    fn update(&mut self, input: &TrackerInput) -> Result<TrackerOutput, TrackerError>;
    /// Apply new settings live (each tracker reads its own section, `cfg` already
    /// [`TrackerConfig::wired`]; Nav2's dynamic parameters, which take effect at the next
    /// cycle and keep the pruned plan).
    fn reconfigure(&mut self, cfg: &TrackerConfig);
    /// Short name for logs and recordings.
    fn name(&self) -> &'static str;
    /// The MPPI controller, for what its cycles leave beyond the command (the optimal
    /// trajectory, the rollouts, the critics' costs); `None` for the other trackers.
    fn as_mppi(&self) -> Option<&mppi::Mppi> {
        None
    }
}

/// Nav2's `SimpleGoalChecker` (`[goal_checker]`): the goal is reached once base_link is within
/// `xy_goal_tolerance` of the last pose, and then (latched when `stateful`) its heading within
/// `yaw_goal_tolerance`. covtune adds Nav2 main's `path_length_tolerance`: the check is made
/// only once the remaining plan is shorter, so a coverage path that passes near its own end
/// earlier does not end there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalConfig {
    /// Distance to the goal position that counts as reached \[m\]. Nav2 default 0.25.
    pub xy_goal_tolerance: f64,
    /// Heading error to the goal that counts as reached \[rad\]. Nav2 default 0.25.
    pub yaw_goal_tolerance: f64,
    /// The check is made only when the remaining plan is at most this long \[m\]. Nav2 main
    /// default 1.0.
    pub path_length_tolerance: f64,
    /// Latch the position check once it has passed. Nav2 default true.
    pub stateful: bool,
}

impl Default for GoalConfig {
    fn default() -> Self {
        Self {
            xy_goal_tolerance: 0.25,
            yaw_goal_tolerance: 0.25,
            path_length_tolerance: 1.0,
            stateful: true,
        }
    }
}

/// The goal checker's state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GoalChecker {
    xy_reached: bool,
}

impl GoalChecker {
    /// Whether `world_from_robot` has reached `goal`, with `remaining_m` of plan left.
    pub fn is_reached(
        &mut self,
        cfg: &GoalConfig,
        world_from_robot: Pose2,
        goal: Pose2,
        remaining_m: f64,
    ) -> bool {
        if remaining_m > cfg.path_length_tolerance {
            return false;
        }
        if !(cfg.stateful && self.xy_reached) {
            let (dx, dy) = (goal.x - world_from_robot.x, goal.y - world_from_robot.y);
            if dx * dx + dy * dy > cfg.xy_goal_tolerance * cfg.xy_goal_tolerance {
                return false;
            }
            if cfg.stateful {
                self.xy_reached = true;
            }
        }
        normalize_angle(goal.yaw - world_from_robot.yaw).abs() <= cfg.yaw_goal_tolerance
    }
}

/// Nav2's `SimpleProgressChecker` (`[progress_checker]`): the task is aborted when base_link
/// has not moved `required_movement_radius` from where it last had within
/// `movement_time_allowance`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProgressConfig {
    /// Distance that counts as progress \[m\]. Nav2 default 0.5.
    pub required_movement_radius: f64,
    /// Time allowed to make that progress \[s\]. Nav2 default 10.
    pub movement_time_allowance: f64,
}

impl Default for ProgressConfig {
    fn default() -> Self {
        Self {
            required_movement_radius: 0.5,
            movement_time_allowance: 10.0,
        }
    }
}

/// The progress checker's state: the baseline pose and when it was set.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProgressChecker {
    baseline: Option<(Pose2, f64)>,
}

impl ProgressChecker {
    /// `check`: false once base_link at `pose` at `t_s` \[s\] has stayed within the radius of
    /// the baseline for longer than the allowance; a pose outside it becomes the baseline.
    pub fn check(&mut self, cfg: &ProgressConfig, pose: Pose2, t_s: f64) -> bool {
        match self.baseline {
            Some((base, since))
                if (pose.x - base.x).hypot(pose.y - base.y) <= cfg.required_movement_radius =>
            {
                t_s - since <= cfg.movement_time_allowance
            }
            _ => {
                self.baseline = Some((pose, t_s));
                true
            }
        }
    }
}

/// The size of Nav2's local costmap (`[local_costmap]`, Nav2's `local_costmap` node's
/// `width`, `height` and `resolution`), which covtune does not build as a rolling window (the
/// run's costmap, [`crate::costmap`], covers the whole map): RPP, Graceful and MPPI take
/// numbers from it, as Nav2 kilted does. The default of RPP's and Graceful's
/// `max_robot_pose_search_dist` is half its x size (`getSizeInMetersX() / 2`, read at start-up
/// by their parameter handlers), and their local plan ends at the first pose farther from the
/// robot than half its larger side (`max(getSizeInMetersX(), getSizeInMetersY()) / 2`, their
/// `PathHandler`s); MPPI's `max_robot_pose_search_dist` defaults to half its larger side in
/// whole cells ([`LocalCostmapConfig::max_costmap_dist`]). The
/// defaults are nav2_bringup's `nav2_params.yaml` (a 3 m x 3 m rolling window of 0.05 m
/// cells; `Costmap2DROS` itself declares 5, 5 and 0.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalCostmapConfig {
    /// Width of the rolling window \[m\] (an integer, as Nav2 declares it). Default 3.
    pub width: i64,
    /// Height of the rolling window \[m\] (an integer). Default 3.
    pub height: i64,
    /// Cell size \[m\]. Default 0.05.
    pub resolution: f64,
}

impl Default for LocalCostmapConfig {
    fn default() -> Self {
        Self {
            width: 3,
            height: 3,
            resolution: 0.05,
        }
    }
}

impl LocalCostmapConfig {
    /// Cells along one side `meters` long: `Costmap2DROS`'s `(unsigned int)(meters /
    /// resolution)`, the quotient truncated.
    fn cells(&self, meters: i64) -> u32 {
        (meters as f64 / self.resolution) as u32
    }

    /// `Costmap2D::getSizeInMetersX`: `(size_x - 1 + 0.5) * resolution` \[m\], half a cell
    /// short of the width (2.975 m for the default 3 m at 0.05 m).
    pub fn size_in_meters_x(&self) -> f64 {
        (f64::from(self.cells(self.width)) - 1.0 + 0.5) * self.resolution
    }

    /// `Costmap2D::getSizeInMetersY` \[m\].
    pub fn size_in_meters_y(&self) -> f64 {
        (f64::from(self.cells(self.height)) - 1.0 + 0.5) * self.resolution
    }

    /// Nav2's default `max_robot_pose_search_dist` of RPP and Graceful: half the x size
    /// \[m\] (1.4875 for the default costmap).
    pub fn default_search_dist(&self) -> f64 {
        self.size_in_meters_x() / 2.0
    }

    /// A tracker's search distance \[m\]: `set`, or [`Self::default_search_dist`] unset.
    pub fn search_dist(&self, set: Option<f64>) -> f64 {
        set.unwrap_or_else(|| self.default_search_dist())
    }

    /// A tracker's local plan extent \[m\]: `set`, or [`Self::max_extent`] unset.
    pub fn plan_extent(&self, set: Option<f64>) -> f64 {
        set.unwrap_or_else(|| self.max_extent())
    }

    /// Nav2's default `max_robot_pose_search_dist` of MPPI (its `PathHandler::getMaxCostmapDist`):
    /// the larger side in cells times the resolution, halved, `max(size_x, size_y) *
    /// resolution * 0.5` \[m\] (1.5 for the default costmap: whole cells, not
    /// `getSizeInMetersX`'s half cell short).
    pub fn max_costmap_dist(&self) -> f64 {
        let cells = self.cells(self.width).max(self.cells(self.height));
        f64::from(cells) * self.resolution * 0.5
    }

    /// The local plan's extent of RPP and Graceful (`getCostmapMaxExtent`): half the larger
    /// side, `std::max(x, y) / 2` \[m\] (1.4875 for the default costmap).
    pub fn max_extent(&self) -> f64 {
        let (x, y) = (self.size_in_meters_x(), self.size_in_meters_y());
        (if x < y { y } else { x }) / 2.0
    }
}

/// The settings of every path tracker and the goal checker (the run reads its kind's).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrackerConfig {
    /// `[regulated_pure_pursuit]`.
    pub rpp: rpp::RppConfig,
    /// `[pure_pursuit]`.
    pub pure_pursuit: pursuit::PurePursuitConfig,
    /// `[graceful]`.
    pub graceful: graceful::GracefulConfig,
    /// `[mppi]`.
    pub mppi: mppi::MppiConfig,
    /// `[goal_checker]`.
    pub goal: GoalConfig,
    /// `[progress_checker]`.
    pub progress: ProgressConfig,
    /// `[local_costmap]`: the size RPP's, Graceful's and MPPI's search distance and RPP's and
    /// Graceful's local plan extent derive from.
    pub local_costmap: LocalCostmapConfig,
}

impl TrackerConfig {
    /// The settings as the trackers read them: each tracker's `goal_dist_tolerance` set to the
    /// goal checker's `xy_goal_tolerance` (Nav2's controllers read it every cycle), and RPP's
    /// and Graceful's `costmap` to `[local_costmap]` (the costmap they are given).
    pub fn wired(mut self) -> Self {
        let tol = self.goal.xy_goal_tolerance;
        self.rpp.goal_dist_tolerance = tol;
        self.pure_pursuit.goal_dist_tolerance = tol;
        self.graceful.goal_dist_tolerance = tol;
        self.mppi.goal_dist_tolerance = tol;
        self.rpp.costmap = self.local_costmap;
        self.graceful.costmap = self.local_costmap;
        self.mppi.costmap = self.local_costmap;
        self
    }

    /// How far ahead of base_link the tracker of `kind` steers at most \[m\] (0 for
    /// tracking_pid): RPP's look-ahead (its largest when speed-scaled, the curvature carrot's
    /// if farther), pure pursuit's, Graceful's `max_lookahead`, MPPI's `prune_distance` (the
    /// local path its critics pull toward). The metrics widen their
    /// path-matching window by it, as they do by tracking_pid's `l`, since a tracker cuts
    /// corners by up to that much.
    pub fn lookahead_m(&self, kind: ControllerKind) -> f64 {
        match kind {
            ControllerKind::TrackingPid => 0.0,
            ControllerKind::RegulatedPurePursuit => {
                let r = &self.rpp;
                let carrot = if r.use_velocity_scaled_lookahead_dist {
                    r.max_lookahead_dist
                } else {
                    r.lookahead_dist
                };
                if r.use_fixed_curvature_lookahead {
                    carrot.max(r.curvature_lookahead_dist)
                } else {
                    carrot
                }
            }
            ControllerKind::PurePursuit => self.pure_pursuit.lookahead_dist,
            ControllerKind::Graceful => self.graceful.max_lookahead,
            ControllerKind::Mppi => self.mppi.prune_distance,
        }
    }
}

/// What a path tracker is built on besides its settings and the plan.
#[derive(Clone, Debug, Default)]
pub struct TrackerWorld {
    /// The run's costmap (built from its map), for the trackers that read one
    /// ([`ControllerKind::reads_costmap`]). Without one RPP regulates and checks nothing by
    /// cost, and MPPI gets an obstacle-free costmap around the plan ([`free_costmap`]).
    pub costmap: Option<Arc<Costmap>>,
    /// The controller period, `1 / controller.loop_rate` \[s\]: MPPI's `model_dt` (see
    /// [`mppi::MppiConfig::model_dt`]).
    pub period_s: f64,
}

/// Margin of [`free_costmap`] around the plan: the distance at which the run counts a robot as
/// diverged from its path \[m\].
pub const FREE_COSTMAP_MARGIN_M: f64 = crate::sim::DIVERGED_DISTANCE_M;

/// An obstacle-free costmap at 0.05 m covering `path` and [`FREE_COSTMAP_MARGIN_M`] around it,
/// for an MPPI run without a map (a scenario made in code).
pub fn free_costmap(path: &[Pose2]) -> Costmap {
    const RESOLUTION: f64 = 0.05;
    let (mut lo, mut hi) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for p in path {
        lo = (lo.0.min(p.x), lo.1.min(p.y));
        hi = (hi.0.max(p.x), hi.1.max(p.y));
    }
    if path.is_empty() {
        (lo, hi) = ((0.0, 0.0), (0.0, 0.0));
    }
    let m = FREE_COSTMAP_MARGIN_M;
    let origin = (lo.0 - m, lo.1 - m);
    let cells = |span: f64| ((span + 2.0 * m) / RESOLUTION).ceil() as usize;
    let (width, height) = (cells(hi.0 - lo.0), cells(hi.1 - lo.1));
    Costmap::free(width, height, RESOLUTION, origin)
}

/// The tracker of `kind` on `path` in `world` (`None` for tracking_pid, which is not a path
/// tracker).
pub fn build(
    kind: ControllerKind,
    path: &[Pose2],
    cfg: &TrackerConfig,
    world: &TrackerWorld,
) -> Option<Box<dyn PathTracker>> {
    let cfg = cfg.wired();
    match kind {
        ControllerKind::TrackingPid => None,
        ControllerKind::RegulatedPurePursuit => {
            let rpp = rpp::Rpp::new(path, cfg.rpp);
            Some(Box::new(match &world.costmap {
                Some(costmap) => rpp.with_costmap(costmap.clone()),
                None => rpp,
            }))
        }
        ControllerKind::PurePursuit => {
            Some(Box::new(pursuit::PurePursuit::new(path, cfg.pure_pursuit)))
        }
        ControllerKind::Graceful => Some(Box::new(graceful::Graceful::new(path, cfg.graceful))),
        ControllerKind::Mppi => {
            let costmap = world
                .costmap
                .clone()
                .unwrap_or_else(|| Arc::new(free_costmap(path)));
            let mppi_cfg = mppi::MppiConfig {
                model_dt: world.period_s,
                ..cfg.mppi
            };
            Some(Box::new(mppi::Mppi::new(path, mppi_cfg, costmap)))
        }
    }
}

/// The plan in the robot frame, from the pruned plan's first pose up to (not including) the
/// first pose outside the local extent.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LocalPlan {
    /// Poses in the robot frame [m, m, rad].
    pub poses: Vec<Pose2>,
    /// Index of `poses[0]` in the handler's plan.
    pub first: usize,
}

impl LocalPlan {
    /// Sum of the segment lengths (Nav2's `calculate_path_length`; 0 below two poses) \[m\].
    pub fn length(&self) -> f64 {
        path_length(&self.poses)
    }
}

/// `std::clamp(v, lo, hi)`, as Nav2's C++ computes it: `lo` if `v < lo`, else `hi` if `hi < v`,
/// else `v` (no panic when a preset sets `lo > hi`, where Rust's `f64::clamp` would panic).
pub(crate) fn cpp_clamp(v: f64, lo: f64, hi: f64) -> f64 {
    if v < lo {
        lo
    } else if hi < v {
        hi
    } else {
        v
    }
}

/// Sum of the segment lengths of `poses` \[m\].
pub fn path_length(poses: &[Pose2]) -> f64 {
    poses
        .windows(2)
        .map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y))
        .sum()
}

/// `world_from_pose` expressed in the robot frame.
pub fn in_robot_frame(world_from_robot: Pose2, world_from_pose: Pose2) -> Pose2 {
    let (s, c) = world_from_robot.yaw.sin_cos();
    let (dx, dy) = (
        world_from_pose.x - world_from_robot.x,
        world_from_pose.y - world_from_robot.y,
    );
    Pose2::new(
        c * dx + s * dy,
        -s * dx + c * dy,
        world_from_pose.yaw - world_from_robot.yaw,
    )
}

/// `robot_from_pose` expressed in the map frame.
pub fn in_world_frame(world_from_robot: Pose2, robot_from_pose: Pose2) -> Pose2 {
    let (s, c) = world_from_robot.yaw.sin_cos();
    Pose2::new(
        world_from_robot.x + c * robot_from_pose.x - s * robot_from_pose.y,
        world_from_robot.y + s * robot_from_pose.x + c * robot_from_pose.y,
        world_from_robot.yaw + robot_from_pose.yaw,
    )
}

/// Nav2 kilted's `PathHandler`: the plan kept in the map frame and pruned on every call to the
/// pose closest to the robot.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PathHandler {
    plan: Vec<Pose2>,
    /// The poses before this index have been pruned.
    begin: usize,
    /// `to_go[i]`: the plan's length from pose `i` to its end \[m\].
    to_go: Vec<f64>,
    /// `source[i]`: the index in the run's path of the pose whose segment plan pose `i` lies
    /// on (itself for a plan that was not densified).
    source: Vec<usize>,
}

impl PathHandler {
    /// A handler holding `plan` (map frame).
    pub fn new(plan: Vec<Pose2>) -> Self {
        let mut to_go = vec![0.0; plan.len()];
        for i in (0..plan.len().saturating_sub(1)).rev() {
            let (a, b) = (plan[i], plan[i + 1]);
            to_go[i] = to_go[i + 1] + (b.x - a.x).hypot(b.y - a.y);
        }
        let source = (0..plan.len()).collect();
        Self {
            plan,
            begin: 0,
            to_go,
            source,
        }
    }

    /// A handler holding `path` densified to at most `spacing` \[m\] between poses
    /// ([`densify`]).
    pub fn densified(path: &[Pose2], spacing: f64) -> Self {
        let (plan, source) = densify(path, spacing);
        Self {
            source,
            ..Self::new(plan)
        }
    }

    /// The index in the run's path of the pose whose segment plan pose `i` lies on.
    pub fn source_index(&self, i: usize) -> usize {
        self.source.get(i).copied().unwrap_or(i)
    }

    /// The plan's length from pose `i` to its end (0 past the end) \[m\].
    pub fn remaining_from(&self, i: usize) -> f64 {
        self.to_go.get(i).copied().unwrap_or(0.0)
    }

    /// The whole plan, pruned poses included (map frame).
    pub fn plan(&self) -> &[Pose2] {
        &self.plan
    }

    /// Index of the first pose not pruned.
    pub fn begin(&self) -> usize {
        self.begin
    }

    /// `transformGlobalPlan`: the closest pose among those within `search_dist` \[m\] of
    /// integrated distance from the first unpruned pose (ties go to the later pose), kept at
    /// least two poses before that bound when `keep_two` (RPP; Graceful has no such rule); the
    /// plan up to the first pose farther than `extent` \[m\] from the robot, in the robot
    /// frame; the poses before the closest pruned.
    pub fn transform(
        &mut self,
        world_from_robot: Pose2,
        search_dist: f64,
        extent: f64,
        keep_two: bool,
    ) -> Result<LocalPlan, TrackerError> {
        let no_plan = TrackerError::NoPlanInReach {
            extent_m: extent,
            x: world_from_robot.x,
            y: world_from_robot.y,
        };
        let Some(closest) = self.prune(world_from_robot, search_dist, keep_two) else {
            return Err(no_plan);
        };
        let d = |p: &Pose2| (p.x - world_from_robot.x).hypot(p.y - world_from_robot.y);
        let plan = &self.plan;
        let last = plan[closest..]
            .iter()
            .position(|p| d(p) > extent)
            .map_or(plan.len(), |k| closest + k);
        if last == closest {
            return Err(no_plan);
        }
        Ok(LocalPlan {
            poses: plan[closest..last]
                .iter()
                .map(|p| in_robot_frame(world_from_robot, *p))
                .collect(),
            first: closest,
        })
    }

    /// The pruning step of [`PathHandler::transform`]: the closest pose (see there), which
    /// becomes the plan's first; `None` when every pose has been pruned.
    pub fn prune(
        &mut self,
        world_from_robot: Pose2,
        search_dist: f64,
        keep_two: bool,
    ) -> Option<usize> {
        let (begin, end) = (self.begin, self.plan.len());
        if begin >= end {
            return None;
        }
        let plan = &self.plan;
        // first_after_integrated_distance: the pose after the first one past `search_dist`.
        let mut upper = end;
        let mut dist = 0.0;
        for i in begin..end - 1 {
            dist += (plan[i + 1].x - plan[i].x).hypot(plan[i + 1].y - plan[i].y);
            if dist > search_dist {
                upper = i + 1;
                break;
            }
        }
        let d = |p: &Pose2| (p.x - world_from_robot.x).hypot(p.y - world_from_robot.y);
        let mut closest = begin;
        let mut lowest = f64::INFINITY;
        for (i, p) in plan.iter().enumerate().take(upper).skip(begin) {
            let di = d(p);
            if di <= lowest {
                lowest = di;
                closest = i;
            }
        }
        // Keep at least two poses (guarded where Nav2 would step before the plan's start).
        if keep_two && end - begin > 1 && closest + 1 == upper && upper >= begin + 2 {
            closest = upper - 2;
        }
        self.begin = closest;
        Some(closest)
    }
}

/// The path with a pose every `spacing` \[m\] at most along each segment that translates (the
/// segment's end keeps its own yaw, the poses between take the start's), and for each pose the
/// index of the path pose its segment starts at. Rotation-only segments keep their poses.
pub fn densify(path: &[Pose2], spacing: f64) -> (Vec<Pose2>, Vec<usize>) {
    let mut poses = Vec::with_capacity(path.len());
    let mut source = Vec::with_capacity(path.len());
    let Some(first) = path.first() else {
        return (poses, source);
    };
    poses.push(*first);
    source.push(0);
    for (i, w) in path.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let len = (b.x - a.x).hypot(b.y - a.y);
        let n = if spacing > 0.0 {
            (len / spacing).ceil().max(1.0) as usize
        } else {
            1
        };
        for k in 1..n {
            let t = k as f64 / n as f64;
            poses.push(Pose2::new(
                a.x + t * (b.x - a.x),
                a.y + t * (b.y - a.y),
                a.yaw,
            ));
            source.push(i);
        }
        poses.push(b);
        source.push(i + 1);
    }
    (poses, source)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(n: usize, spacing: f64) -> Vec<Pose2> {
        (0..n)
            .map(|i| Pose2::new(i as f64 * spacing, 0.0, 0.0))
            .collect()
    }

    #[test]
    fn velocities_up_to_the_threshold_reach_the_controller_as_zero() {
        let t = MIN_VELOCITY_THRESHOLD;
        // getThresholdedVelocity: `abs(v) > threshold ? v : 0`, so 1e-4 itself is zero.
        for v in [0.0, 1e-4, -1e-4, 5e-5, -1e-9] {
            assert_eq!(thresholded(v, t), 0.0, "{v}");
        }
        for v in [1.0001e-4, -2e-4, 0.5, -1.8] {
            assert_eq!(thresholded(v, t), v, "{v}");
        }
    }

    #[test]
    fn the_handler_prunes_to_the_closest_pose_and_cuts_at_the_extent() {
        // Nav2's costmap_pruning: robot (-0.1, 0), extent 10, search 10, Straight(100)
        // spacing 1 -> 10 poses (x = 0..9; x = 10 is 10.1 m away), starting at (0, 0).
        let mut h = PathHandler::new(line(101, 1.0));
        let local = h
            .transform(Pose2::new(-0.1, 0.0, 0.0), 10.0, 10.0, true)
            .unwrap();
        assert_eq!(local.poses.len(), 10);
        assert_eq!(local.first, 0);
        assert!((local.poses[0].x - 0.1).abs() < 1e-12);
        // The robot moves on to x = 3.4: pose 3 is closest; poses 0..3 are pruned for good.
        let local = h
            .transform(Pose2::new(3.4, 0.0, 0.0), 10.0, 10.0, true)
            .unwrap();
        assert_eq!(local.first, 3);
        assert_eq!(h.begin(), 3);
        let back = h
            .transform(Pose2::new(0.0, 0.0, 0.0), 10.0, 10.0, true)
            .unwrap();
        assert_eq!(back.first, 3, "a pruned pose is never found again");
    }

    #[test]
    fn ties_go_to_the_later_pose_and_two_poses_are_kept_before_the_search_bound() {
        // Robot halfway between poses 1 and 2: equally far, the later one wins.
        let mut h = PathHandler::new(line(5, 1.0));
        let local = h
            .transform(Pose2::new(1.5, 0.0, 0.0), 100.0, 100.0, false)
            .unwrap();
        assert_eq!(local.first, 2);
        // The search bound: 1.5 m of integrated distance from pose 0 ends after pose 2
        // (upper = 2); the robot far ahead is closest to pose 1 = upper - 1, which RPP moves
        // back to pose 0.
        let mut h = PathHandler::new(line(5, 1.0));
        let rpp = h
            .transform(Pose2::new(3.0, 0.0, 0.0), 1.5, 100.0, true)
            .unwrap();
        assert_eq!(rpp.first, 0);
        let mut h = PathHandler::new(line(5, 1.0));
        let graceful = h
            .transform(Pose2::new(3.0, 0.0, 0.0), 1.5, 100.0, false)
            .unwrap();
        assert_eq!(graceful.first, 1);
    }

    #[test]
    fn a_robot_out_of_reach_of_every_pose_is_an_error_naming_the_extent() {
        // Nav2's all_poses_outside_of_costmap: robot (1000, 1000), extent 5.
        let mut h = PathHandler::new(line(10, 0.5));
        let err = h
            .transform(Pose2::new(1000.0, 1000.0, 0.0), 10.0, 5.0, true)
            .unwrap_err();
        assert!(err.to_string().contains("within 5 m"), "{err}");
    }

    #[test]
    fn poses_go_into_the_robot_frame_and_back() {
        let robot = Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2);
        let p = Pose2::new(1.0, 3.0, std::f64::consts::PI);
        let local = in_robot_frame(robot, p);
        // One metre ahead of a robot facing +y, pointing to its left.
        assert!((local.x - 1.0).abs() < 1e-12 && local.y.abs() < 1e-12);
        assert!((local.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        let back = in_world_frame(robot, local);
        assert!((back.x - p.x).abs() < 1e-12 && (back.y - p.y).abs() < 1e-12);
    }

    #[test]
    fn densify_spaces_poses_at_most_the_spacing_apart_and_keeps_their_sources() {
        let path = [
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(1.0, 0.0, 0.0),
            Pose2::new(1.0, 0.0, 1.0),
            Pose2::new(1.0, 0.25, 1.0),
        ];
        let (poses, source) = densify(&path, 0.3);
        // 1 m in 4 pieces of 0.25, the turn as it is, 0.25 m in one piece.
        let xs: Vec<f64> = poses.iter().map(|p| p.x).collect();
        assert_eq!(xs, [0.0, 0.25, 0.5, 0.75, 1.0, 1.0, 1.0]);
        assert_eq!(source, [0, 0, 0, 0, 1, 2, 3]);
        assert_eq!(poses[5].yaw, 1.0);
    }

    #[test]
    fn the_lookahead_is_each_trackers_farthest_steering_point() {
        let mut cfg = TrackerConfig::default();
        assert_eq!(cfg.lookahead_m(ControllerKind::TrackingPid), 0.0);
        assert_eq!(cfg.lookahead_m(ControllerKind::RegulatedPurePursuit), 0.6);
        cfg.rpp.use_velocity_scaled_lookahead_dist = true;
        assert_eq!(cfg.lookahead_m(ControllerKind::RegulatedPurePursuit), 0.9);
        cfg.rpp.use_fixed_curvature_lookahead = true;
        cfg.rpp.curvature_lookahead_dist = 1.2;
        assert_eq!(cfg.lookahead_m(ControllerKind::RegulatedPurePursuit), 1.2);
        cfg.pure_pursuit.lookahead_dist = 0.8;
        assert_eq!(cfg.lookahead_m(ControllerKind::PurePursuit), 0.8);
        assert_eq!(cfg.lookahead_m(ControllerKind::Graceful), 1.0);
    }

    #[test]
    fn every_tracker_reads_the_goal_checkers_tolerance() {
        let cfg = TrackerConfig {
            goal: GoalConfig {
                xy_goal_tolerance: 0.4,
                ..GoalConfig::default()
            },
            ..TrackerConfig::default()
        }
        .wired();
        assert_eq!(cfg.rpp.goal_dist_tolerance, 0.4);
        assert_eq!(cfg.pure_pursuit.goal_dist_tolerance, 0.4);
        assert_eq!(cfg.graceful.goal_dist_tolerance, 0.4);
    }

    #[test]
    fn the_progress_checker_fails_after_the_allowance_without_moving_the_radius() {
        let cfg = ProgressConfig::default();
        let mut p = ProgressChecker::default();
        assert!(p.check(&cfg, Pose2::new(0.0, 0.0, 0.0), 0.0));
        // Turning in place and creeping 0.4 m: still the baseline of t = 0.
        assert!(p.check(&cfg, Pose2::new(0.4, 0.0, 3.0), 9.9));
        assert!(p.check(&cfg, Pose2::new(0.4, 0.0, 3.0), 10.0));
        assert!(!p.check(&cfg, Pose2::new(0.4, 0.0, 3.0), 10.05));
        // Moving 0.5 m and more sets a new baseline: another 10 s allowed.
        let mut q = ProgressChecker::default();
        assert!(q.check(&cfg, Pose2::new(0.0, 0.0, 0.0), 0.0));
        assert!(q.check(&cfg, Pose2::new(0.6, 0.0, 0.0), 9.0));
        assert!(q.check(&cfg, Pose2::new(0.6, 0.1, 0.0), 18.9));
        assert!(!q.check(&cfg, Pose2::new(0.6, 0.1, 0.0), 19.1));
    }

    #[test]
    fn the_goal_checker_latches_the_position_and_then_waits_for_the_heading() {
        let cfg = GoalConfig::default();
        let goal = Pose2::new(0.0, 0.0, 0.0);
        let mut g = GoalChecker::default();
        // 0.24 m away, heading 0.3 rad off: position passes (latched), heading does not.
        assert!(!g.is_reached(&cfg, Pose2::new(0.0, 0.24, 0.3), goal, 0.0));
        // Drifted to 0.26 m, heading now 0.2 rad: latched, so reached.
        assert!(g.is_reached(&cfg, Pose2::new(0.0, 0.26, 0.2), goal, 0.0));
        let mut fresh = GoalChecker::default();
        assert!(!fresh.is_reached(&cfg, Pose2::new(0.0, 0.26, 0.2), goal, 0.0));
        // Too much plan left: not even the position is checked.
        assert!(!fresh.is_reached(&cfg, goal, goal, 1.5));
        let stateless = GoalConfig {
            stateful: false,
            ..cfg
        };
        let mut g = GoalChecker::default();
        assert!(!g.is_reached(&stateless, Pose2::new(0.0, 0.24, 0.3), goal, 0.0));
        assert!(!g.is_reached(&stateless, Pose2::new(0.0, 0.26, 0.2), goal, 0.0));
    }
}
