//! Nav2's Model Predictive Path Integral controller (`nav2_mppi_controller`, kilted branch,
//! commit 71a1d84f49dc48e226c96619188ee12054824ff3), a path tracker on a [`Costmap`], for a
//! differential-drive base (Nav2's `DiffDrive` motion model).
//!
//! On every controller tick ([`Mppi::update`], Nav2's `computeVelocityCommands`):
//! 1. **Path handling** (Nav2 MPPI's own `PathHandler`): the plan's pose closest to the robot
//!    within `max_robot_pose_search_dist` of integrated distance from the first unpruned pose
//!    (ties to the later pose) becomes the plan's first ([`PathHandler::prune`], which matches
//!    Nav2's `min_by` and `first_after_integrated_distance`, without RPP's keep-two rule); the
//!    local path runs from it to the first pose past `prune_distance` of integrated distance,
//!    ending early at the first pose off the costmap. It stays in the map frame (Nav2's costmap
//!    frame: covtune's odom is the map). The goal is the plan's last pose.
//! 2. **Optimisation** ([`optimizer`]): `batch_size` noised copies of the control sequence
//!    (Gaussian noise of `vx_std`, `wz_std`), bounded by the acceleration limits and rolled
//!    out over `time_steps` of `model_dt` from the measured speeds; each scored by the
//!    [`critics`] in order, plus the control cost `gamma / std^2 * sum(u * (c - u))`; the new
//!    sequence the softmax (`temperature`) weighted mean of the noised controls, clamped to the
//!    speed and acceleration limits; `iteration_count` times. When every trajectory collides,
//!    Nav2's fallback resets and retries `retry_attempt_limit` times, then fails
//!    ([`TrackerError::NoValidControl`]).
//! 3. **Output**: the Savitzky-Golay filter over the sequence (with the last four commands as
//!    its history), the command at index 1 when the sequence is shifted each cycle (the
//!    controller period equals `model_dt`) and 0 otherwise, then the shift.
//!
//! What the tick reports ([`TrackerOutput`]): the command; as the target, the end of the
//! optimal trajectory (the sequence rolled out from the robot, Nav2's published
//! `optimal_trajectory`); the curvature `w / v` (0 when `v` is 0); `regulated_v = v` (MPPI
//! does not regulate); `set_speed = vx_max`; [`Mode::Track`]. For the recording:
//! [`Mppi::optimal_trajectory`], [`Mppi::rollouts`] (every k-th sampled trajectory),
//! [`Mppi::critic_costs`] (each critic's cost of the optimal trajectory).
//!
//! **Determinism.** Nav2's noise (`std::normal_distribution<float>` over a default-seeded
//! `std::default_random_engine`, on a thread that races the controller when
//! `regenerate_noises`) cannot be reproduced, so no test can match Nav2's sampled numbers.
//! Here the noise is a seeded ChaCha8 stream (`seed`), one stream per noise generation and one
//! offset in it per trajectory, turned into normals by Box-Muller in single precision; every
//! trajectory is rolled out and scored on its own, and every reduction over the batch runs in
//! trajectory order: a run is bit-identical on repeat and whatever the number of threads.
//!
//! **Precision.** As Nav2: single precision for the batch, the sequence and the critics;
//! Eigen's vectorised `cos`/`sin`/`exp` and its sum order differ from the scalar `f32`
//! functions and sums here in the last bits.
//!
//! **What differs from Nav2, and why:**
//! - DiffDrive only (covtune's robot); no `vy_std`, `ay_*`, Omni or Ackermann. `vy_max` is kept
//!   because Nav2's ConstraintCritic reads it even for DiffDrive (its speed bound is
//!   `sqrt(vx_max^2 + vy_max^2)`, 0.707 m/s with the defaults).
//! - The critics list is fixed, in nav2_params.yaml's order, each critic with an `enabled` key
//!   (Nav2: a static `critics` list plus a dynamic `enabled` per critic).
//! - No `enforce_path_inversion` (coverage plans have no cusps), no speed-limit zones, no
//!   `VelocityDeadbandCritic`, no `consider_footprint` (Nav2 refuses it for a radius
//!   footprint: the circle check is the centre cell, inscribed counting as collision).
//! - The costmap is the whole map's (a static costmap) rather than a rolling 3 m window: the
//!   local path is cut by `prune_distance` and the map's edges only, and a trajectory point
//!   beyond the window is not the collision Nav2's CostCritic makes of it (the whole map
//!   stands for a window large enough for the trajectories). The window's size is still
//!   `[local_costmap]`: `max_robot_pose_search_dist` defaults, as in Nav2, to
//!   `getMaxCostmapDist`, half its larger side in cells times the resolution (1.5 m for the
//!   default 3 m at 0.05 m; RPP and Graceful derive 1.4875 m from the same window by
//!   `getSizeInMetersX`).
//! - covtune's own keys: `path_spacing` (the plan densified before MPPI sees it: Nav2's critics
//!   count path points, `offset_from_furthest` assumes a planner's 0.05 m spacing, and a
//!   coverage plan's lanes are single segments), `seed`, `goal_dist_tolerance` (the goal
//!   checker's tolerance TwirlingCritic reads).
//! - The shift is decided from the first tick's `dt` (Nav2: `controller_frequency` at
//!   configure).
//! - An option of covtune's, off by default: `goal_distance_along_path`
//!   ([`critics::CriticsConfig`]) makes the critics' near-goal switches also wait for the
//!   plan left to be shorter than their thresholds. Nav2 measures only the straight distance
//!   to the plan's end, and a coverage plan runs its lane beside the last one within 1.4 m of
//!   the end: there GoalCritic takes over from the path critics and pulls the robot across.
//!   It is the rule Nav2 itself has since 1.5.0 (navigation2 #5495), which the comparison's
//!   presets use.
//!
//! Nav2's behaviours kept as they are, though they surprise: the Savitzky-Golay filter runs
//! after the sequence is clamped, so the command can pass `vx_max` by a fraction of a percent;
//! with `iteration_count` > 1 the costs accumulate over the iterations (Nav2 zeroes them once
//! per cycle); the fallback's retries cannot succeed (the failure flag stays set, so their
//! critics do not run); a live change of the critics' speed bounds, PathAngleCritic's `mode`
//! or the sampling deviations does not reach them (read once at construction).

pub mod critics;
pub mod optimizer;
pub mod utils;

use std::sync::Arc;

use self::critics::{CRITICS, Critic, Critics, CriticsConfig, Rollout, Scene};
use self::optimizer::{Optimizer, Settings, Start, integrate};
use super::{
    LocalCostmapConfig, Mode, PathHandler, PathTracker, TrackerConfig, TrackerError, TrackerInput,
    TrackerOutput,
};
use crate::costmap::Costmap;
use crate::geom::{Pose2, normalize_angle};

/// Settings of the MPPI controller (`[mppi]`): Nav2's parameters under their Nav2 names, with
/// the defaults of Nav2 kilted's shipped configuration (`nav2_params.yaml`, `FollowPath`) where
/// it sets the key and the code defaults elsewhere (each field says where they differ), and
/// covtune's `path_spacing`, `seed`, `goal_dist_tolerance`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MppiConfig {
    /// Trajectories sampled per iteration (`batch_size`) \[count\]. nav2_params.yaml 2000 (code
    /// default 1000). Typical 500..4000.
    pub batch_size: usize,
    /// Steps per trajectory (`time_steps`) \[count\]. Nav2 default 56 (2.8 s at 0.05 s).
    pub time_steps: usize,
    /// Time step of the trajectories (`model_dt`) \[s\]. Nav2 default 0.05. Should equal the
    /// controller period (then the sequence shifts each cycle); it may be longer, not shorter.
    /// A run sets it to the controller period, `1 / controller.loop_rate`
    /// ([`crate::track::build`]; not a preset key): Nav2's README asks for exactly that, and
    /// one key derived from the other cannot disagree with it.
    pub model_dt: f64,
    /// Optimisation iterations per cycle (`iteration_count`) \[count\]. Nav2 default 1.
    pub iteration_count: usize,
    /// Softmax temperature: lower picks the best trajectories more sharply (`temperature`)
    /// \[cost units\]. Nav2 default 0.3.
    pub temperature: f64,
    /// Weight of the control cost, smoothness against energy (`gamma`) \[cost units\]. Nav2
    /// default 0.015.
    pub gamma: f64,
    /// Largest forward speed (`vx_max`) \[m/s\]. Nav2 default 0.5.
    pub vx_max: f64,
    /// Smallest forward speed, negative for reversing (`vx_min`) \[m/s\]. Nav2 default -0.35.
    pub vx_min: f64,
    /// Largest lateral speed (`vy_max`) \[m/s\]: with DiffDrive read only by ConstraintCritic,
    /// whose bound it widens, at construction. Nav2 default 0.5.
    pub vy_max: f64,
    /// Largest yaw rate magnitude (`wz_max`) \[rad/s\]. Nav2 default 1.9.
    pub wz_max: f64,
    /// Largest forward acceleration (`ax_max`; its magnitude is used) \[m/s^2\]. Nav2 default
    /// 3.0.
    pub ax_max: f64,
    /// Largest deceleration (`ax_min`; a positive value is negated, as Nav2 does with a
    /// warning) \[m/s^2\]. Nav2 default -3.0.
    pub ax_min: f64,
    /// Largest angular acceleration (`az_max`) \[rad/s^2\]. Nav2 default 3.5.
    pub az_max: f64,
    /// Standard deviation of the forward-speed noise (`vx_std`) \[m/s\], > 0. Nav2 default
    /// 0.2. The sampling keeps the value of construction (Nav2 sets its distributions once);
    /// a live change reaches the control cost only.
    pub vx_std: f64,
    /// Standard deviation of the yaw-rate noise (`wz_std`) \[rad/s\]. Nav2 default 0.4.
    /// Sampling as for `vx_std`; 0 drops the yaw-rate control cost.
    pub wz_std: f64,
    /// Soft resets on a cycle where every trajectory collides before it fails
    /// (`retry_attempt_limit`) \[count\]. Nav2 default 1.
    pub retry_attempt_limit: usize,
    /// New noise every iteration rather than only at resets (`regenerate_noises`).
    /// nav2_params.yaml true (code default false). Restart: Nav2 starts its noise thread at
    /// configure.
    pub regenerate_noises: bool,
    /// Integrated distance along the plan, from its first unpruned pose, within which the
    /// closest pose is searched (`max_robot_pose_search_dist`) \[m\]. `None`: Nav2's
    /// default, MPPI's `PathHandler::getMaxCostmapDist` of the local costmap
    /// ([`LocalCostmapConfig::max_costmap_dist`]: 1.5 for nav2_params.yaml's 3 m at 0.05 m).
    pub max_robot_pose_search_dist: Option<f64>,
    /// Length of plan ahead of the closest pose given to the critics (`prune_distance`)
    /// \[m\]. nav2_params.yaml 1.7 (code default 1.5).
    pub prune_distance: f64,
    /// covtune: the plan is densified to at most this spacing before MPPI sees it \[m\]; 0
    /// or less leaves it. Default 0.05 (a Nav2 planner's resolution). Restart.
    pub path_spacing: f64,
    /// covtune: seed of the noise stream. Default 0. Restart.
    pub seed: u64,
    /// The goal checker's `xy_goal_tolerance`, which TwirlingCritic reads \[m\]. Default 0.25.
    pub goal_dist_tolerance: f64,
    /// `[local_costmap]`, the size the search distance derives from while unset (set by
    /// [`TrackerConfig::wired`]).
    pub costmap: LocalCostmapConfig,
    /// The critics' settings.
    pub critics: CriticsConfig,
}

impl Default for MppiConfig {
    fn default() -> Self {
        Self {
            batch_size: 2000,
            time_steps: 56,
            model_dt: 0.05,
            iteration_count: 1,
            temperature: 0.3,
            gamma: 0.015,
            vx_max: 0.5,
            vx_min: -0.35,
            vy_max: 0.5,
            wz_max: 1.9,
            ax_max: 3.0,
            ax_min: -3.0,
            az_max: 3.5,
            vx_std: 0.2,
            wz_std: 0.4,
            retry_attempt_limit: 1,
            regenerate_noises: true,
            max_robot_pose_search_dist: None,
            prune_distance: 1.7,
            path_spacing: 0.05,
            seed: 0,
            goal_dist_tolerance: 0.25,
            costmap: LocalCostmapConfig::default(),
            critics: CriticsConfig::default(),
        }
    }
}

impl MppiConfig {
    /// The search distance in force \[m\]: `max_robot_pose_search_dist`, or half the local
    /// costmap's larger side in cells times the resolution where it is unset (Nav2's default).
    pub fn search_dist(&self) -> f64 {
        self.max_robot_pose_search_dist
            .unwrap_or_else(|| self.costmap.max_costmap_dist())
    }

    /// The optimizer's settings (Nav2's `getParams`: floats, `ax_max` made positive, a
    /// positive `ax_min` negated), sequence shift off until the first tick decides it.
    fn settings(&self, shift: bool) -> Settings {
        let ax_min = if self.ax_min > 0.0 {
            -self.ax_min
        } else {
            self.ax_min
        };
        Settings {
            batch_size: self.batch_size,
            time_steps: self.time_steps,
            iteration_count: self.iteration_count,
            model_dt: self.model_dt as f32,
            temperature: self.temperature as f32,
            gamma: self.gamma as f32,
            vx_max: self.vx_max as f32,
            vx_min: self.vx_min as f32,
            wz_max: self.wz_max as f32,
            ax_max: (self.ax_max as f32).abs(),
            ax_min: ax_min as f32,
            az_max: self.az_max as f32,
            vx_std: self.vx_std as f32,
            wz_std: self.wz_std as f32,
            retry_attempt_limit: self.retry_attempt_limit,
            regenerate_noises: self.regenerate_noises,
            shift_control_sequence: shift,
        }
    }
}

/// Nav2's MPPI controller on one plan.
#[derive(Clone, Debug)]
pub struct Mppi {
    cfg: MppiConfig,
    handler: PathHandler,
    critics: Critics,
    opt: Optimizer,
    /// Whether the sequence shifts each cycle, once the first tick has told the period.
    shift: Option<bool>,
    scene: Scene,
    optimal: Vec<Pose2>,
    critic_costs: [f32; CRITICS],
}

impl Mppi {
    /// The controller on `path` (map frame), densified to `cfg.path_spacing`, on `costmap`.
    pub fn new(path: &[Pose2], cfg: MppiConfig, costmap: Arc<Costmap>) -> Self {
        let critics = Critics::new(
            cfg.critics,
            cfg.vx_max,
            cfg.vx_min,
            cfg.vy_max,
            cfg.goal_dist_tolerance,
            costmap,
        );
        Self {
            handler: PathHandler::densified(path, cfg.path_spacing),
            critics,
            opt: Optimizer::new(cfg.settings(false), cfg.seed),
            shift: None,
            scene: Scene::default(),
            optimal: Vec::new(),
            critic_costs: [0.0; CRITICS],
            cfg,
        }
    }

    /// The settings in force.
    pub fn config(&self) -> &MppiConfig {
        &self.cfg
    }

    /// The densified plan the controller follows, pruned poses included (map frame).
    pub fn plan(&self) -> &[Pose2] {
        self.handler.plan()
    }

    /// Nav2's dynamic parameters: every key takes effect at the next cycle, followed, as in
    /// Nav2 (its parameter handler's post-callback), by the optimizer's reset (the sequence,
    /// the filter history and the costs zeroed, new noise drawn). Kept from construction, as
    /// Nav2 reads them only then: `seed`, `path_spacing`, `regenerate_noises`, the sampling's
    /// `vx_std` / `wz_std` (the control cost takes the new ones), ConstraintCritic's speed
    /// bounds (`vx_max`, `vx_min`, `vy_max` at construction) and PathAngleCritic's `mode` and
    /// reversing rule. Nothing happens when `cfg` equals the settings in force.
    pub fn set_config(&mut self, cfg: MppiConfig) {
        let mut next = cfg;
        next.seed = self.cfg.seed;
        next.path_spacing = self.cfg.path_spacing;
        next.regenerate_noises = self.cfg.regenerate_noises;
        next.critics.path_angle.mode = self.cfg.critics.path_angle.mode;
        if next == self.cfg {
            return;
        }
        self.cfg = next;
        self.critics
            .reconfigure(next.critics, next.goal_dist_tolerance);
        self.opt.s = next.settings(self.shift.unwrap_or(false));
        self.opt.reset();
    }

    /// The optimal trajectory of the last cycle: the control sequence (after the filter and
    /// the shift) rolled out from the robot's pose, one pose per `model_dt` (map frame, the
    /// yaw unwrapped from the robot's wrapped one) [m, m, rad]. Empty before the first cycle.
    pub fn optimal_trajectory(&self) -> &[Pose2] {
        &self.optimal
    }

    /// The optimal control sequence: forward speeds \[m/s\] and yaw rates \[rad/s\] per
    /// step.
    pub fn control_sequence(&self) -> (&[f32], &[f32]) {
        (&self.opt.seq_vx, &self.opt.seq_wz)
    }

    /// Every `every`-th trajectory sampled in the last iteration (0, `every`, `2 every`, ...),
    /// as poses (map frame) [m, m, rad].
    pub fn rollouts(&self, every: usize) -> Vec<Vec<Pose2>> {
        let step = every.max(1);
        (0..self.opt.s.batch_size)
            .step_by(step)
            .map(|k| {
                let r = self.opt.rollout(k);
                (0..r.x.len())
                    .map(|j| Pose2::new(f64::from(r.x[j]), f64::from(r.y[j]), f64::from(r.yaw[j])))
                    .collect()
            })
            .collect()
    }

    /// Each sampled trajectory's total cost in the last iteration (critics and control cost)
    /// \[cost units\].
    pub fn rollout_costs(&self) -> &[f32] {
        &self.opt.costs
    }

    /// Each critic's cost of the optimal trajectory (its term as it would score a trajectory
    /// equal to [`Mppi::optimal_trajectory`], with the cycle's batch-wide data: the furthest
    /// reached path point, the free path points, ObstaclesCritic's smallest repulsion), in
    /// scoring order; 0 for a critic that did not score this cycle \[cost units\].
    pub fn critic_costs(&self) -> [(Critic, f32); CRITICS] {
        let mut out = [(Critic::Constraint, 0.0); CRITICS];
        for (i, (o, critic)) in out.iter_mut().zip(Critic::ALL).enumerate() {
            *o = (critic, self.critic_costs[i]);
        }
        out
    }

    /// The local path the critics saw in the last cycle (map frame) \[m\].
    pub fn local_path(&self) -> (&[f32], &[f32]) {
        (&self.scene.path_x, &self.scene.path_y)
    }

    /// Nav2's `setOffset` from the controller period \[s\].
    fn decide_shift(&self, period: f64) -> Result<bool, TrackerError> {
        const EPS: f64 = 1e-6;
        let dt = f64::from(self.cfg.model_dt as f32);
        if period + EPS < dt {
            Ok(false)
        } else if (period - dt).abs() < EPS {
            Ok(true)
        } else {
            Err(TrackerError::ControllerPeriod {
                period_s: period,
                model_dt_s: self.cfg.model_dt,
            })
        }
    }

    /// The local path (`transformPath`): from the closest pose to the first past
    /// `prune_distance`, ending at the first pose off the costmap; the index of the closest
    /// pose.
    fn local_plan(&mut self, world_from_robot: Pose2) -> Result<usize, TrackerError> {
        let off = TrackerError::PlanOffCostmap {
            x: world_from_robot.x,
            y: world_from_robot.y,
        };
        let Some(closest) = self
            .handler
            .prune(world_from_robot, self.cfg.search_dist(), false)
        else {
            return Err(off);
        };
        let plan = self.handler.plan();
        let mut end = plan.len();
        let mut dist = 0.0;
        for i in closest..plan.len().saturating_sub(1) {
            dist += (plan[i + 1].x - plan[i].x).hypot(plan[i + 1].y - plan[i].y);
            if dist > self.cfg.prune_distance {
                end = i + 1;
                break;
            }
        }
        let scene = &mut self.scene;
        scene.path_x.clear();
        scene.path_y.clear();
        scene.path_yaw.clear();
        let costmap = self.critics.costmap();
        for p in &plan[closest..end] {
            if costmap.world_to_map(p.x, p.y).is_none() {
                break;
            }
            scene.path_x.push(p.x as f32);
            scene.path_y.push(p.y as f32);
            scene.path_yaw.push(normalize_angle(p.yaw) as f32);
        }
        if scene.path_x.is_empty() {
            return Err(off);
        }
        Ok(closest)
    }

    /// The optimal trajectory and each critic's cost of it; `unwrap` \[rad\] turns the
    /// wrapped yaw the rollout starts from back into the robot's unwrapped one.
    fn record_optimal(&mut self, start: Start, unwrap: f64) {
        let (vx, wz) = (&self.opt.seq_vx, &self.opt.seq_wz);
        let t = vx.len();
        let (mut x, mut y, mut yaw) = (vec![0.0f32; t], vec![0.0f32; t], vec![0.0f32; t]);
        integrate(self.opt.s.model_dt, start, vx, wz, &mut x, &mut y, &mut yaw);
        self.optimal = (0..t)
            .map(|j| Pose2::new(f64::from(x[j]), f64::from(y[j]), f64::from(yaw[j]) + unwrap))
            .collect();
        let rollout = Rollout {
            vx,
            wz,
            x: &x,
            y: &y,
            yaw: &yaw,
        };
        let prepared = &self.opt.prepared;
        let mut scores = self.critics.score(&self.scene, prepared, &rollout);
        let obstacles = Critic::Obstacles as usize;
        if prepared.active[obstacles] {
            scores.terms[obstacles] =
                self.critics
                    .obstacles_term(scores.obstacles, self.opt.min_repulsive, t);
        }
        for (i, term) in scores.terms.iter().enumerate() {
            self.critic_costs[i] = if prepared.active[i] { *term } else { 0.0 };
        }
    }
}

impl PathTracker for Mppi {
    /// Nav2's `computeVelocityCommands`: the local path, the optimisation from the measured
    /// velocity, the filtered command. On the first tick the sequence shift is decided from
    /// `dt` (an error when `dt` is longer than `model_dt`).
    fn update(&mut self, input: &TrackerInput) -> Result<TrackerOutput, TrackerError> {
        if self.shift.is_none() {
            let shift = self.decide_shift(input.dt)?;
            self.shift = Some(shift);
            self.opt.s.shift_control_sequence = shift;
        }
        let pose = input.world_from_robot;
        let closest = self.local_plan(pose)?;
        let Some(goal) = self.handler.plan().last().copied() else {
            return Err(TrackerError::PlanOffCostmap {
                x: pose.x,
                y: pose.y,
            });
        };
        // tf2::getYaw: the wrapped yaw.
        let yaw = normalize_angle(pose.yaw);
        self.scene.robot = (pose.x, pose.y, yaw);
        self.scene.goal = (goal.x, goal.y, normalize_angle(goal.yaw));
        self.scene.model_dt = self.opt.s.model_dt;
        self.scene.remaining = self.handler.remaining_from(closest);
        let start = Start {
            x: pose.x as f32,
            y: pose.y as f32,
            yaw: yaw as f32,
            vx: input.v as f32,
            wz: input.w as f32,
        };
        let (v, w) = self
            .opt
            .eval_control(start, &self.scene, &self.critics)
            .map_err(|resets| TrackerError::NoValidControl {
                resets,
                x: pose.x,
                y: pose.y,
            })?;
        self.record_optimal(start, pose.yaw - yaw);
        let (v, w) = (f64::from(v), f64::from(w));
        let target = self.optimal.last().copied().unwrap_or(pose);
        Ok(TrackerOutput {
            v,
            w,
            world_from_target: target,
            curvature: if v == 0.0 { 0.0 } else { w / v },
            regulated_v: v,
            set_speed: self.cfg.vx_max,
            mode: Mode::Track,
            path_index: self.handler.source_index(closest),
            remaining_m: self.handler.remaining_from(closest),
        })
    }

    /// The `[mppi]` settings through [`Mppi::set_config`] (Nav2's dynamic parameters and the
    /// optimizer's reset), `model_dt` kept (the controller period, which restarts a run); a
    /// change of the goal checker's tolerance alone (TwirlingCritic's, not a parameter of
    /// Nav2's controller) without a reset.
    fn reconfigure(&mut self, cfg: &TrackerConfig) {
        let next = MppiConfig {
            model_dt: self.cfg.model_dt,
            ..cfg.mppi
        };
        let tolerance_only = MppiConfig {
            goal_dist_tolerance: self.cfg.goal_dist_tolerance,
            ..next
        };
        if tolerance_only == self.cfg {
            self.cfg.goal_dist_tolerance = next.goal_dist_tolerance;
            self.critics
                .reconfigure(self.cfg.critics, next.goal_dist_tolerance);
        } else {
            self.set_config(next);
        }
    }

    fn name(&self) -> &'static str {
        "mppi"
    }

    fn as_mppi(&self) -> Option<&Mppi> {
        Some(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::costmap::{INSCRIBED_INFLATED_OBSTACLE, InflationConfig};
    use crate::map::OccupancyGrid;
    use crate::track::{GoalChecker, GoalConfig};
    use std::f64::consts::{FRAC_PI_2, PI};

    /// A 7 x 3.5 m room at 0.05 m with 0.1 m walls all round.
    fn room() -> OccupancyGrid {
        let (w, h) = (140, 70);
        let mut data = vec![0i8; w * h];
        for y in 0..h {
            for x in 0..w {
                if x < 2 || y < 2 || x >= w - 2 || y >= h - 2 {
                    data[y * w + x] = 100;
                }
            }
        }
        OccupancyGrid {
            width: w,
            height: h,
            resolution: 0.05,
            origin_x: 0.0,
            origin_y: 0.0,
            data,
        }
    }

    fn costmap() -> Arc<Costmap> {
        let cfg = InflationConfig {
            robot_radius: 0.2,
            ..InflationConfig::default()
        };
        Arc::new(Costmap::from_grid(&room(), &cfg))
    }

    /// Two lanes 1 m apart like the coverage hall's: y = 1 from x = 2 to 5.5, a 180-degree
    /// left turn of radius 0.5, y = 2 back to x = 0.5: the goal is 1.8 m from the start, out
    /// of GoalCritic's 1.4 m while the robot is on the first lane (see
    /// `goal_distance_along_path`).
    fn u_turn() -> Vec<Pose2> {
        let mut path = vec![Pose2::new(2.0, 1.0, 0.0)];
        for i in 0..=16 {
            let a = -FRAC_PI_2 + PI * f64::from(i) / 16.0;
            path.push(Pose2::new(
                5.5 + 0.5 * a.cos(),
                1.5 + 0.5 * a.sin(),
                a + FRAC_PI_2,
            ));
        }
        path.push(Pose2::new(0.5, 2.0, PI));
        path
    }

    fn config(seed: u64, batch_size: usize) -> MppiConfig {
        MppiConfig {
            seed,
            batch_size,
            ..MppiConfig::default()
        }
    }

    /// The plant: a unicycle following the command exactly for `dt`.
    fn step(p: Pose2, v: f64, w: f64, dt: f64) -> Pose2 {
        if w.abs() < 1e-9 {
            Pose2::new(
                p.x + v * dt * p.yaw.cos(),
                p.y + v * dt * p.yaw.sin(),
                p.yaw,
            )
        } else {
            let r = v / w;
            let yaw = p.yaw + w * dt;
            Pose2::new(
                p.x + r * (yaw.sin() - p.yaw.sin()),
                p.y - r * (yaw.cos() - p.yaw.cos()),
                yaw,
            )
        }
    }

    struct Run {
        ticks: usize,
        reached: bool,
        max_cost: u8,
        max_v: f64,
        min_v: f64,
        last: Pose2,
        outputs: Vec<TrackerOutput>,
    }

    /// MPPI driving the plant along the U-turn for at most `max_ticks` of 0.05 s.
    fn drive(cfg: MppiConfig, max_ticks: usize) -> Run {
        let map = costmap();
        let path = u_turn();
        let goal = *path.last().unwrap();
        let mut mppi = Mppi::new(&path, cfg, map.clone());
        let mut pose = path[0];
        let (mut v, mut w) = (0.0, 0.0);
        let mut checker = GoalChecker::default();
        let mut run = Run {
            ticks: 0,
            reached: false,
            max_cost: 0,
            max_v: 0.0,
            min_v: 0.0,
            last: pose,
            outputs: Vec::new(),
        };
        for tick in 0..max_ticks {
            let input = TrackerInput {
                world_from_robot: pose,
                v,
                w,
                dt: 0.05,
            };
            let out = mppi.update(&input).unwrap();
            run.outputs.push(out);
            if checker.is_reached(&GoalConfig::default(), pose, goal, out.remaining_m) {
                run.reached = true;
                run.ticks = tick;
                break;
            }
            (v, w) = (out.v, out.w);
            run.max_v = run.max_v.max(v);
            run.min_v = run.min_v.min(v);
            pose = step(pose, v, w, 0.05);
            let cost = map.cost_at(pose.x, pose.y).unwrap_or(255);
            run.max_cost = run.max_cost.max(cost);
            run.last = pose;
        }
        run
    }

    #[test]
    fn mppi_drives_the_u_turn_to_the_goal_without_touching_the_walls() {
        // 250 trajectories (Nav2's 2000 would take minutes here): enough for the optimum to
        // take the turn, on three noise streams.
        for seed in [0, 1, 2] {
            let run = drive(config(seed, 250), 1200);
            assert!(
                run.reached,
                "seed {seed}: goal not reached in 60 s, at {:?}, {} m to go",
                run.last,
                run.outputs.last().map_or(0.0, |o| o.remaining_m)
            );
            assert!(
                run.max_cost < INSCRIBED_INFLATED_OBSTACLE,
                "seed {seed}: the robot's centre reached cost {}",
                run.max_cost
            );
            // Nav2 filters the sequence (Savitzky-Golay) after clamping it to vx_max, so the
            // command may pass vx_max by the filter's overshoot: a fraction of a percent.
            assert!(run.max_v <= 0.5 * 1.01, "seed {seed}: {} m/s", run.max_v);
            assert!(run.min_v >= -0.35 - 1e-6, "seed {seed}: {} m/s", run.min_v);
            // 10.1 m of plan at no more than 0.5 m/s: at least 20 s.
            assert!(run.ticks >= 400, "seed {seed}: {} ticks", run.ticks);
            eprintln!(
                "seed {seed}: reached in {} ticks, top speed {} m/s, highest cost {}",
                run.ticks, run.max_v, run.max_cost
            );
        }
    }

    #[test]
    fn a_run_repeats_bit_for_bit_whatever_the_thread_count() {
        let outputs = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| drive(config(7, 500), 40).outputs)
        };
        let one = outputs(1);
        assert_eq!(one.len(), 40);
        let bits = |o: &[TrackerOutput]| -> Vec<(u64, u64)> {
            o.iter().map(|o| (o.v.to_bits(), o.w.to_bits())).collect()
        };
        assert_eq!(bits(&one), bits(&outputs(1)), "repeat");
        assert_eq!(bits(&one), bits(&outputs(3)), "three threads");
        assert_eq!(bits(&one), bits(&outputs(4)), "four threads");
        // And another seed drives differently.
        let other = drive(config(8, 500), 40).outputs;
        assert_ne!(bits(&one), bits(&other));
    }

    #[test]
    fn every_trajectory_colliding_fails_after_the_soft_resets() {
        // The robot's centre on an inscribed cell, standing: every trajectory starts there.
        let mut mppi = Mppi::new(&u_turn(), config(0, 100), costmap());
        let input = TrackerInput {
            world_from_robot: Pose2::new(0.2, 1.0, 0.0),
            v: 0.0,
            w: 0.0,
            dt: 0.05,
        };
        let err = mppi.update(&input).unwrap_err();
        assert!(
            matches!(err, TrackerError::NoValidControl { resets: 2, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("NoValidControl"), "{err}");
    }

    #[test]
    fn the_controller_period_decides_the_shift_as_nav2s_set_offset() {
        // Nav2's OptimizerTests.setOffsetTests (model_dt 0.1): period 1 s throws, 1/30 s
        // does not shift, 0.1 s shifts.
        let cfg = MppiConfig {
            model_dt: 0.1,
            ..config(0, 10)
        };
        let mppi = Mppi::new(&u_turn(), cfg, costmap());
        assert!(matches!(
            mppi.decide_shift(1.0),
            Err(TrackerError::ControllerPeriod { .. })
        ));
        assert_eq!(mppi.decide_shift(1.0 / 30.0), Ok(false));
        assert_eq!(mppi.decide_shift(0.1), Ok(true));
        let mut slow = Mppi::new(&u_turn(), config(0, 10), costmap());
        let input = TrackerInput {
            world_from_robot: Pose2::new(2.0, 1.0, 0.0),
            v: 0.0,
            w: 0.0,
            dt: 0.1,
        };
        let err = slow.update(&input).unwrap_err();
        assert!(err.to_string().contains("controller.loop_rate"), "{err}");
    }

    #[test]
    fn the_local_path_starts_at_the_closest_pose_and_spans_the_prune_distance() {
        // Nav2's PathHandlerTests.TestBounds: a path at x = 0..99, the robot at 25, search
        // distance 99999.9: pruned to pose 25 (75 left). Here on a 100 m costmap; the local
        // path runs up to, not including, the first pose past prune_distance (1.7 m: x = 27).
        let grid = OccupancyGrid {
            width: 1000,
            height: 10,
            resolution: 0.1,
            origin_x: -0.5,
            origin_y: -0.5,
            data: vec![0; 10_000],
        };
        let map = Arc::new(Costmap::from_grid(&grid, &InflationConfig::default()));
        let path: Vec<Pose2> = (0..100)
            .map(|i| Pose2::new(f64::from(i), 0.0, 0.0))
            .collect();
        let cfg = MppiConfig {
            max_robot_pose_search_dist: Some(99999.9),
            path_spacing: 0.0,
            ..config(0, 10)
        };
        let mut mppi = Mppi::new(&path, cfg, map);
        let closest = mppi.local_plan(Pose2::new(25.0, 0.0, 0.0)).unwrap();
        assert_eq!(closest, 25);
        assert_eq!(mppi.handler.plan().len() - mppi.handler.begin(), 75);
        assert_eq!(mppi.local_path().0, &[25.0, 26.0]);
        // Past the costmap's end (x = 99.5): the path stops there.
        let far = mppi.local_plan(Pose2::new(98.6, 0.0, 0.0)).unwrap();
        assert_eq!(far, 99);
        assert_eq!(mppi.local_path().0, &[99.0]);
    }

    #[test]
    fn the_recording_accessors_describe_the_last_cycle() {
        let mut mppi = Mppi::new(&u_turn(), config(3, 200), costmap());
        let input = TrackerInput {
            world_from_robot: Pose2::new(2.0, 1.0, 2.0 * PI),
            v: 0.0,
            w: 0.0,
            dt: 0.05,
        };
        let out = mppi.update(&input).unwrap();
        let opt = mppi.optimal_trajectory();
        assert_eq!(opt.len(), 56);
        // The trajectory continues the robot's unwrapped yaw; the target is its end.
        assert!((opt[0].yaw - 2.0 * PI).abs() < 0.2, "{}", opt[0].yaw);
        assert_eq!(out.world_from_target, opt[55]);
        assert_eq!(mppi.rollouts(50).len(), 4);
        assert_eq!(mppi.rollouts(50)[1].len(), 56);
        assert_eq!(mppi.rollout_costs().len(), 200);
        let costs = mppi.critic_costs();
        assert_eq!(costs[0].0.name(), "ConstraintCritic");
        // Far from the goal: the goal critics are off, the path critics on.
        assert_eq!(costs[Critic::Goal as usize].1, 0.0);
        assert!(costs[Critic::PathFollow as usize].1 > 0.0, "{costs:?}");
        assert_eq!(out.set_speed, 0.5);
        assert_eq!(out.mode, Mode::Track);
    }

    #[test]
    fn a_live_change_resets_the_optimizer_and_keeps_the_restart_keys() {
        let mut mppi = Mppi::new(&u_turn(), config(3, 100), costmap());
        let input = TrackerInput {
            world_from_robot: Pose2::new(2.0, 1.0, 0.0),
            v: 0.0,
            w: 0.0,
            dt: 0.05,
        };
        mppi.update(&input).unwrap();
        assert!(mppi.control_sequence().0.iter().any(|&v| v != 0.0));
        // The same settings: nothing happens.
        mppi.set_config(*mppi.config());
        assert!(mppi.control_sequence().0.iter().any(|&v| v != 0.0));
        let next = MppiConfig {
            vx_max: 0.3,
            seed: 99,
            batch_size: 50,
            ..*mppi.config()
        };
        mppi.set_config(next);
        assert!(mppi.control_sequence().0.iter().all(|&v| v == 0.0), "reset");
        assert_eq!(mppi.config().vx_max, 0.3);
        assert_eq!(mppi.config().seed, 3, "seed is a restart key");
        let out = mppi.update(&input).unwrap();
        assert!(out.v <= 0.3 + 1e-6);
        assert_eq!(mppi.rollout_costs().len(), 50);
    }
}
