//! Last stage of the pipeline: the differential-drive plant.
//!
//! `Ideal` integrates each command the moment it arrives, exactly as mobile_robot_simulator
//! (the plant of every upstream test) does. `Realistic` adds what a real base does: command
//! latency, a first-order velocity lag, acceleration and speed limits, a command timeout and
//! optional seeded odometry noise, integrated on the simulator's fine clock. `DiffDrive`
//! ([`wheels`]) splits the command into its two wheels, which share one speed and acceleration
//! budget, each behind a motor lag, with encoder odometry and optional wheel slip.

use crate::geom::{Bounds, Pose2, UnitComplex, Vector2};
use crate::rostime::roscpp_to_sec;
use crate::trace::PlantSample;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub mod wheels;
pub use wheels::{WheelParams, WheelPlant};

/// A velocity command (`geometry_msgs/Twist` reduced to the plane).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Twist {
    /// Forward speed [m/s].
    pub v: f64,
    /// Lateral speed (holonomic bases) [m/s].
    pub vy: f64,
    /// Yaw rate [rad/s].
    pub w: f64,
}

/// Which plant model to simulate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PlantModel {
    /// mobile_robot_simulator: each command integrated on arrival, no dynamics.
    #[default]
    Ideal,
    /// Latency, first-order lag, limits and optional odometry noise.
    Realistic,
    /// Two wheels with their own limits and motor lags, encoder odometry, optional slip.
    DiffDrive,
}

/// Parameters of the realistic plant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RealisticParams {
    /// Forward speed limit [m/s]. Typical 0.5..2.
    pub max_vel: f64,
    /// Yaw rate limit [rad/s]. Typical 1..4.
    pub max_ang_vel: f64,
    /// Forward acceleration limit [m/s^2]. Typical 0.5..3.
    pub max_acc: f64,
    /// Yaw acceleration limit [rad/s^2]. Typical 1..10.
    pub max_ang_acc: f64,
    /// Time constant of the forward-speed lag \[s\]; 0 disables the lag. Typical 0.05..0.3.
    pub tau_v: f64,
    /// Time constant of the yaw-rate lag \[s\]; 0 disables the lag.
    pub tau_w: f64,
    /// Delay between a command being sent and the base acting on it \[s\].
    pub cmd_latency: f64,
    /// The base stops (targets zero) when no command arrived for this long \[s\].
    pub cmd_timeout: f64,
    /// Standard deviation of white noise on the odometry's forward speed [m/s].
    pub odom_noise_lin: f64,
    /// Standard deviation of white noise on the odometry's yaw rate [rad/s].
    pub odom_noise_ang: f64,
    /// Seed of the odometry noise (same seed, same noise) [-].
    pub seed: u64,
}

impl Default for RealisticParams {
    fn default() -> Self {
        Self {
            max_vel: 1.0,
            max_ang_vel: 2.0,
            max_acc: 1.0,
            max_ang_acc: 3.0,
            tau_v: 0.1,
            tau_w: 0.1,
            cmd_latency: 0.0,
            cmd_timeout: 0.5,
            odom_noise_lin: 0.0,
            odom_noise_ang: 0.0,
            seed: 0,
        }
    }
}

/// The plant a run simulates: the model, and the realistic model's parameters.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PlantConfig {
    /// Which model.
    pub model: PlantModel,
    /// Parameters of [`PlantModel::Realistic`] (unused by the ideal plant); the command
    /// latency, timeout, odometry noise and seed also of [`PlantModel::DiffDrive`].
    pub realistic: RealisticParams,
    /// The wheels of [`PlantModel::DiffDrive`].
    pub wheels: WheelParams,
}

impl PlantConfig {
    /// A plant of this configuration at `start`, at rest, at t = 0.
    pub fn build(&self, start: Pose2) -> Box<dyn Plant> {
        match self.model {
            PlantModel::Ideal => Box::new(IdealPlant::new(start)),
            PlantModel::Realistic => Box::new(RealisticPlant::new(start, self.realistic)),
            PlantModel::DiffDrive => Box::new(WheelPlant::new(start, self.wheels, self.realistic)),
        }
    }
}

/// A simulated base: commands in, true pose and odometry out.
pub trait Plant: Send {
    /// A command sent at simulated time `t_us`.
    fn command(&mut self, t_us: i64, cmd: Twist);
    /// Integrate the dynamics up to `t_us` (called on the simulator's fine clock).
    fn advance(&mut self, t_us: i64);
    /// The true pose [m, m, rad].
    fn true_pose(&self) -> Pose2;
    /// The pose the base reports (odometry; equals the true pose without noise) [m, m, rad].
    fn odom_pose(&self) -> Pose2;
    /// The base's current velocity.
    fn velocity(&self) -> Twist;
    /// Whether the last step hit one of the base's own limits (speed or acceleration).
    fn at_limit(&self) -> bool {
        false
    }
    /// [`Plant::advance`] at `first_us`, `first_us + step_us`, ... up to `last_us`, stopping
    /// at the first instant after which the base has escaped (see [`escaped`]) `bounds`; that
    /// instant, if it did. Before each step it records the `samples` due before the step ends
    /// (see [`Samples::record_before`]). The simulator calls this for the fine steps between
    /// its other events, so a plant may integrate them in one go.
    fn advance_steps(
        &mut self,
        first_us: i64,
        step_us: i64,
        last_us: i64,
        bounds: Option<&Bounds>,
        samples: &mut Samples,
    ) -> Option<i64> {
        let mut t = first_us;
        while t <= last_us {
            if samples.next_us < t {
                samples.record_before(t, self.true_pose(), self.velocity(), self.at_limit());
            }
            self.advance(t);
            if escaped(&self.true_pose(), &self.velocity(), bounds) {
                return Some(t);
            }
            t += step_us;
        }
        None
    }
}

/// The true state's samples a plant takes while it steps, for the trace: at `next_us`, then
/// every `period_us` \[us\], each of the state after the steps that end by then.
#[derive(Debug)]
pub struct Samples {
    /// The next sample's time \[us\].
    pub next_us: i64,
    /// The time between samples \[us\].
    pub period_us: i64,
    /// The samples taken.
    pub out: Vec<PlantSample>,
}

impl Samples {
    /// No samples (the next one never due).
    pub fn none() -> Self {
        Self {
            next_us: i64::MAX,
            period_us: 1,
            out: Vec::new(),
        }
    }

    /// Records the samples due before `end_us` (the end of the step about to be taken), of the
    /// state before that step.
    #[inline]
    pub fn record_before(&mut self, end_us: i64, pose: Pose2, velocity: Twist, at_limit: bool) {
        while self.next_us < end_us {
            self.out.push(PlantSample {
                t_s: self.next_us as f64 / 1e6,
                world_from_robot: pose,
                v: velocity.v,
                vy: velocity.vy,
                w: velocity.w,
                at_limit,
            });
            self.next_us += self.period_us;
        }
    }
}

/// Whether a base at `pose` moving at `velocity` has left the simulation: a state that is not
/// finite, or a position outside `bounds` (if any).
pub fn escaped(pose: &Pose2, velocity: &Twist, bounds: Option<&Bounds>) -> bool {
    let finite = [
        pose.x,
        pose.y,
        pose.yaw,
        velocity.v,
        velocity.vy,
        velocity.w,
    ]
    .iter()
    .all(|c| c.is_finite());
    !finite || bounds.is_some_and(|b| !b.contains(pose.x, pose.y))
}

impl Twist {
    /// The translational velocity in the map frame of a base heading along `yaw` [m/s].
    fn linear_in_world(&self, yaw: f64) -> Vector2<f64> {
        UnitComplex::new(yaw) * Vector2::new(self.v, self.vy)
    }
}

/// Explicit Euler with the heading from before the step, as mobile_robot_simulator.
fn euler(world_from_robot: &mut Pose2, v: Twist, dt: f64) {
    let linear_in_world = v.linear_in_world(world_from_robot.yaw);
    world_from_robot.x += linear_in_world.x * dt;
    world_from_robot.y += linear_in_world.y * dt;
    world_from_robot.yaw += v.w * dt;
}

/// mobile_robot_simulator: a command is integrated when it arrives, over the time since the
/// previous command (0.1 s instead if that gap is 0.5 s or more). No command, no motion.
#[derive(Clone, Debug)]
pub struct IdealPlant {
    pose: Pose2,
    velocity: Twist,
    /// When the last command arrived \[us\]; `None` before the first.
    last_command_us: Option<i64>,
}

/// mobile_robot_simulator replaces a gap between commands of this much or more by
/// [`LONG_GAP_DT_S`] \[us\].
const LONG_GAP_US: i64 = 500_000;
/// The interval a command after a long gap is integrated over (`ros::Duration(0.1)`) \[s\].
const LONG_GAP_DT_S: f64 = 0.1;

impl IdealPlant {
    /// A plant at `start`, waiting for its first command.
    pub fn new(start: Pose2) -> Self {
        Self {
            pose: start,
            velocity: Twist::default(),
            last_command_us: None,
        }
    }
}

impl Plant for IdealPlant {
    /// Integrates `cmd` over the time since the previous command, `toSec()` of the
    /// `ros::Duration` as upstream computes it. mobile_robot_simulator starts its clock at
    /// `now - 0.1 s` and runs long before a path arrives, so the first command, like any after a
    /// gap of 0.5 s or more, is integrated over 0.1 s.
    fn command(&mut self, t_us: i64, cmd: Twist) {
        let gap_us = self.last_command_us.map_or(i64::MAX, |last| t_us - last);
        let dt = if gap_us >= LONG_GAP_US {
            LONG_GAP_DT_S
        } else {
            roscpp_to_sec(gap_us * 1000)
        };
        self.velocity = cmd;
        euler(&mut self.pose, cmd, dt);
        self.last_command_us = Some(t_us);
    }

    /// No motion between commands; the reported velocity drops to zero once no command came
    /// for 0.5 s (the gap mobile_robot_simulator no longer integrates).
    fn advance(&mut self, t_us: i64) {
        if self
            .last_command_us
            .is_none_or(|last| t_us - last >= LONG_GAP_US)
        {
            self.velocity = Twist::default();
        }
    }

    fn true_pose(&self) -> Pose2 {
        self.pose
    }

    fn odom_pose(&self) -> Pose2 {
        self.pose
    }

    fn velocity(&self) -> Twist {
        self.velocity
    }
}

/// A base with latency, lag, limits and optional odometry noise.
#[derive(Clone, Debug)]
pub struct RealisticPlant {
    params: RealisticParams,
    pose: Pose2,
    odom: Pose2,
    velocity: Twist,
    /// Commands not yet acting: (time they take effect \[us\], command).
    pending: std::collections::VecDeque<(i64, Twist)>,
    target: Twist,
    last_cmd_us: Option<i64>,
    now_us: i64,
    rng: ChaCha8Rng,
    /// Whether the last step clamped a target speed or limited an acceleration.
    limited: bool,
    /// The lag factors of the last step, for the speed and the yaw rate: the step is nearly
    /// always the same, so their `exp` is computed once.
    lag_v: LagFactor,
    lag_w: LagFactor,
    /// `cmd_latency` and `cmd_timeout` on the microsecond clock.
    latency_us: i64,
    timeout_us: i64,
    /// The true pose's heading, carried by small rotations, and how many steps ago it was
    /// last computed exactly.
    heading: Heading,
    steps_since_exact: u32,
}

/// The carried heading is computed exactly again after this many steps (1 s at 1 kHz), so its
/// rounding cannot build up over a run.
const EXACT_HEADING_EVERY: u32 = 1000;

/// `1 - exp(-dt / tau)` (1 without a lag), kept for the `dt` and `tau` it was computed for.
#[derive(Clone, Copy, Debug, Default)]
struct LagFactor {
    dt: f64,
    tau: f64,
    factor: f64,
}

impl LagFactor {
    /// The factor for `dt` and `tau`, recomputed only when either changed (bit for bit the
    /// value the expression gives).
    fn get(&mut self, dt: f64, tau: f64) -> f64 {
        if dt.to_bits() != self.dt.to_bits() || tau.to_bits() != self.tau.to_bits() {
            self.dt = dt;
            self.tau = tau;
            self.factor = if tau > 0.0 {
                1.0 - (-dt / tau).exp()
            } else {
                1.0
            };
        }
        self.factor
    }
}

impl RealisticPlant {
    /// A plant at `start`, at rest, at t = 0.
    pub fn new(start: Pose2, params: RealisticParams) -> Self {
        Self {
            params,
            pose: start,
            odom: start,
            velocity: Twist::default(),
            pending: std::collections::VecDeque::new(),
            target: Twist::default(),
            last_cmd_us: None,
            now_us: 0,
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            limited: false,
            // dt = 0 never occurs, so the first step computes the factors.
            lag_v: LagFactor::default(),
            lag_w: LagFactor::default(),
            latency_us: (params.cmd_latency * 1e6).round() as i64,
            timeout_us: (params.cmd_timeout * 1e6).round() as i64,
            heading: Heading::of(start.yaw),
            steps_since_exact: 0,
        }
    }

    /// The time after which a step ends in the command timeout \[us\]; never once the target
    /// is zero (the timeout has nothing left to do) or before a first command.
    fn timeout_at(&self, target: Twist) -> i64 {
        match self.last_cmd_us {
            Some(at) if target != Twist::default() => at + self.timeout_us,
            _ => i64::MAX,
        }
    }

    /// A standard normal sample from the plant's seeded stream.
    fn gaussian(&mut self) -> f64 {
        standard_normal(&mut self.rng)
    }
}

/// A standard normal sample (Box-Muller) from `rng`.
fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// First-order lag towards `target`, `factor` = `1 - exp(-dt / tau)` (1 without a lag,
/// `tau` = 0), then a rate limit of `max_step` per step; the new value and whether the rate
/// limit acted.
fn lag(current: f64, target: f64, factor: f64, max_step: f64) -> (f64, bool) {
    let wanted = (target - current) * factor;
    let step = wanted.clamp(-max_step, max_step);
    (current + step, step != wanted)
}

/// What a step of one length needs: its length \[s\], the lag factors, and the largest
/// change of speed and yaw rate the acceleration limits allow in it.
#[derive(Clone, Copy, Debug)]
struct StepConstants {
    dt: f64,
    fv: f64,
    fw: f64,
    max_dv: f64,
    max_dw: f64,
}

impl StepConstants {
    fn new(
        step_us: i64,
        p: &RealisticParams,
        lag_v: &mut LagFactor,
        lag_w: &mut LagFactor,
    ) -> Self {
        let dt = step_us as f64 * 1e-6;
        Self {
            dt,
            fv: lag_v.get(dt, p.tau_v),
            fw: lag_w.get(dt, p.tau_w),
            max_dv: p.max_acc * dt,
            max_dw: p.max_ang_acc * dt,
        }
    }
}

/// The cosine and sine of a heading, carried from step to step by small rotations instead of
/// a `sin_cos` per step.
#[derive(Clone, Copy, Debug)]
struct Heading {
    cos: f64,
    sin: f64,
}

impl Heading {
    /// The heading `yaw` \[rad\], exactly.
    fn of(yaw: f64) -> Self {
        let (sin, cos) = yaw.sin_cos();
        Self { cos, sin }
    }

    /// This heading turned by the angle whose sine and cosine `turn` is.
    fn turned(self, turn: (f64, f64)) -> Self {
        let (sin, cos) = turn;
        Self {
            cos: self.cos * cos - self.sin * sin,
            sin: self.sin * cos + self.cos * sin,
        }
    }

    /// `(x, y)` of a robot-frame vector in the parent frame.
    fn rotate(self, x: f64, y: f64) -> (f64, f64) {
        (self.cos * x - self.sin * y, self.sin * x + self.cos * y)
    }
}

/// Whether two poses are the same to the bit.
fn same_bits(a: Pose2, b: Pose2) -> bool {
    a.x.to_bits() == b.x.to_bits()
        && a.y.to_bits() == b.y.to_bits()
        && a.yaw.to_bits() == b.yaw.to_bits()
}

/// A commanded velocity within the base's speed limits, and whether a limit cut it.
#[derive(Clone, Copy, Debug)]
struct Limits {
    target: Twist,
    clamped: bool,
}

impl Limits {
    fn of(cmd: Twist, p: &RealisticParams) -> Self {
        let target = Twist {
            v: cmd.v.clamp(-p.max_vel, p.max_vel),
            vy: cmd.vy.clamp(-p.max_vel, p.max_vel),
            w: cmd.w.clamp(-p.max_ang_vel, p.max_ang_vel),
        };
        Self {
            clamped: target != cmd,
            target,
        }
    }
}

/// The sine and cosine of `angle` \[rad\], without `sin_cos`'s argument reduction: from their
/// Taylor series to the fifth and fourth order below 2e-3 rad (a step of 1 ms at up to 4 rad/s;
/// first omitted terms below 1e-19 relative), to the seventh and eighth below 0.01 rad (below
/// 3e-22): exact to rounding either way.
fn small_sin_cos(angle: f64) -> (f64, f64) {
    let a2 = angle * angle;
    if angle.abs() < 2e-3 {
        let sin = angle * (1.0 + a2 * (-1.0 / 6.0 + a2 * (1.0 / 120.0)));
        let cos = 1.0 + a2 * (-0.5 + a2 * (1.0 / 24.0));
        return (sin, cos);
    }
    if angle.abs() >= 0.01 {
        return angle.sin_cos();
    }
    let sin = angle * (1.0 + a2 * (-1.0 / 6.0 + a2 * (1.0 / 120.0 - a2 * (1.0 / 5040.0))));
    let cos = 1.0 + a2 * (-0.5 + a2 * (1.0 / 24.0 + a2 * (-1.0 / 720.0 + a2 * (1.0 / 40320.0))));
    (sin, cos)
}

impl RealisticPlant {
    /// [`Plant::advance_steps`] on local copies of the state, the heading carried by small
    /// rotations (computed exactly every [`EXACT_HEADING_EVERY`] steps). What changes rarely (a
    /// command taking effect, the timeout, a step of another length) is behind two integer
    /// comparisons; a base that moves sideways (`LATERAL`) has a lateral lag, one that does
    /// not skips it (its lateral speed stays exactly zero either way).
    fn steps<const LATERAL: bool>(
        &mut self,
        first_us: i64,
        step_us: i64,
        last_us: i64,
        bounds: Option<&Bounds>,
        samples: &mut Samples,
    ) -> Option<i64> {
        let p = self.params;
        let (mut pose, mut odom, mut velocity) = (self.pose, self.odom, self.velocity);
        let (mut target, mut limited, mut now_us) = (self.target, self.limited, self.now_us);
        let mut heading = if self.steps_since_exact < EXACT_HEADING_EVERY {
            self.heading
        } else {
            self.steps_since_exact = 0;
            Heading::of(pose.yaw)
        };
        // Without noise the odometry is the true pose (they start equal and integrate the same
        // numbers): it is copied once at the end.
        let odom_is_pose =
            p.odom_noise_lin <= 0.0 && p.odom_noise_ang <= 0.0 && same_bits(odom, pose);
        let mut limits = Limits::of(target, &p);
        let step = StepConstants::new(step_us, &p, &mut self.lag_v, &mut self.lag_w);
        // The next command acts on the first step starting at or after `command_at`; the
        // timeout zeroes the target on the first step ending after `timeout_at` \[us\].
        let mut command_at = self.pending.front().map_or(i64::MAX, |&(at, _)| at);
        let mut timeout_at = self.timeout_at(target);
        let mut escaped_at = None;
        let mut t_us = first_us;
        while t_us <= last_us {
            if t_us <= now_us {
                t_us += step_us;
                continue;
            }
            samples.record_before(t_us, pose, velocity, limited);
            // The steps from here in which nothing but the motion changes, in a tight loop.
            if odom_is_pose && t_us - now_us == step_us {
                let n = steady_steps(
                    now_us,
                    step_us,
                    last_us.min(samples.next_us),
                    command_at,
                    timeout_at,
                );
                if n > 0 {
                    let mut motion = Motion {
                        pose,
                        velocity,
                        heading,
                    };
                    let run = motion.run::<LATERAL>(n, &step, &limits, bounds);
                    (pose, velocity, heading) = (motion.pose, motion.velocity, motion.heading);
                    now_us += i64::from(run.steps) * step_us;
                    t_us = now_us + step_us;
                    self.steps_since_exact += run.steps;
                    limited = limits.clamped || run.rate_limited;
                    if run.escaped {
                        escaped_at = Some(now_us);
                        break;
                    }
                    continue;
                }
            }
            if now_us >= command_at || t_us > timeout_at {
                while let Some(&(at, cmd)) = self.pending.front() {
                    // A command acts from its effective time on: on the steps that start at or
                    // after it.
                    if at > now_us {
                        break;
                    }
                    target = cmd;
                    self.last_cmd_us = Some(at);
                    self.pending.pop_front();
                }
                if self
                    .last_cmd_us
                    .is_some_and(|at| t_us - at > self.timeout_us)
                {
                    target = Twist::default();
                }
                limits = Limits::of(target, &p);
                command_at = self.pending.front().map_or(i64::MAX, |&(at, _)| at);
                timeout_at = self.timeout_at(target);
            }
            let this = if t_us - now_us == step_us {
                step
            } else {
                StepConstants::new(t_us - now_us, &p, &mut self.lag_v, &mut self.lag_w)
            };
            let dt = this.dt;
            let before = velocity;
            let (v, v_limited) = lag(before.v, limits.target.v, this.fv, this.max_dv);
            let (vy, vy_limited) = if LATERAL {
                lag(before.vy, limits.target.vy, this.fv, this.max_dv)
            } else {
                (0.0, false)
            };
            let (w, w_limited) = lag(before.w, limits.target.w, this.fw, this.max_dw);
            velocity = Twist { v, vy, w };
            limited = limits.clamped || v_limited || vy_limited || w_limited;
            // Trapezoidal in velocity over the step, Euler in heading: second-order accurate
            // at the 1 kHz default. The translation is along the heading at mid-step.
            let mean = Twist {
                v: 0.5 * (before.v + v),
                vy: if LATERAL { 0.5 * (before.vy + vy) } else { 0.0 },
                w: 0.5 * (before.w + w),
            };
            let turn = mean.w * dt;
            let (sin, cos) = small_sin_cos(0.5 * turn);
            let mid = heading.turned((sin, cos));
            let (dx, dy) = if LATERAL {
                mid.rotate(mean.v, mean.vy)
            } else {
                (mid.cos * mean.v, mid.sin * mean.v)
            };
            pose.x += dx * dt;
            pose.y += dy * dt;
            pose.yaw += turn;
            // The whole step's turn from the half's: sin 2a = 2 sin a cos a, cos 2a = 1 - 2 sin^2 a.
            heading = heading.turned((2.0 * sin * cos, 1.0 - 2.0 * sin * sin));
            if !odom_is_pose {
                let mut measured = mean;
                if p.odom_noise_lin > 0.0 {
                    measured.v += p.odom_noise_lin * self.gaussian();
                }
                if p.odom_noise_ang > 0.0 {
                    measured.w += p.odom_noise_ang * self.gaussian();
                }
                let odom_mid_yaw = odom.yaw + 0.5 * measured.w * dt;
                let linear_in_odom = measured.linear_in_world(odom_mid_yaw);
                odom.x += linear_in_odom.x * dt;
                odom.y += linear_in_odom.y * dt;
                odom.yaw += measured.w * dt;
            }
            now_us = t_us;
            self.steps_since_exact += 1;
            // The sum is finite only if every term is; the full test only when it is not.
            let sum = pose.x + pose.y + pose.yaw + v + vy + w;
            let outside = bounds.is_some_and(|b| !b.contains(pose.x, pose.y));
            if outside || (!sum.is_finite() && escaped(&pose, &velocity, bounds)) {
                escaped_at = Some(t_us);
                break;
            }
            t_us += step_us;
        }
        if odom_is_pose {
            odom = pose;
        }
        self.heading = heading;
        (self.pose, self.odom, self.velocity) = (pose, odom, velocity);
        (self.target, self.limited, self.now_us) = (target, limited, now_us);
        escaped_at
    }
}

/// How many steps of `step_us` after `now_us` (the end of the last step) end by `last_us`,
/// start before `command_at` and end by `timeout_at` \[us\]: the steps in which no command
/// takes effect and the timeout does not act.
fn steady_steps(now_us: i64, step_us: i64, last_us: i64, command_at: i64, timeout_at: i64) -> u32 {
    // Step j (1, 2, ...) starts at now + (j - 1) step and ends at now + j step: it may end by
    // `last_us` and `timeout_at`, and start before `command_at`, i.e. end before
    // `command_at + step`. Each bound is a floor of a quotient by `step_us`, and the floor is
    // monotone: one division of the smallest numerator.
    let span = (last_us - now_us)
        .min(
            command_at
                .saturating_sub(now_us)
                .saturating_add(step_us - 1),
        )
        .min(timeout_at.saturating_sub(now_us));
    if span < step_us {
        return 0;
    }
    // Nearly always a few steps: a 32-bit division where it fits.
    match (u32::try_from(span), u32::try_from(step_us)) {
        (Ok(span), Ok(step)) => span / step,
        _ => (span / step_us).min(i64::from(u32::MAX)) as u32,
    }
}

/// The state a step without commands, timeout or noise changes.
#[derive(Clone, Copy, Debug)]
struct Motion {
    pose: Pose2,
    velocity: Twist,
    heading: Heading,
}

/// What [`Motion::run`] did: how many steps, whether the last one hit an acceleration limit,
/// and whether the base escaped at the last one.
#[derive(Clone, Copy, Debug)]
struct Run {
    steps: u32,
    rate_limited: bool,
    escaped: bool,
}

impl Motion {
    /// `n` steps towards `limits.target`, the same arithmetic as the general step of
    /// [`RealisticPlant::steps`]; stops after a step at which the base escaped `bounds`.
    ///
    /// When the base cannot reach the bounds in `n` steps (its speed only moves between its
    /// present value and the target) the steps run without a test each; a state that became
    /// non-finite stays so, so one test at the end finds it, and the steps are then run again
    /// with a test each, to stop at the first.
    #[inline]
    fn run<const LATERAL: bool>(
        &mut self,
        n: u32,
        c: &StepConstants,
        limits: &Limits,
        bounds: Option<&Bounds>,
    ) -> Run {
        if self.cannot_leave::<LATERAL>(n, c, limits, bounds) {
            let start = *self;
            let done = self.run_steps::<LATERAL, false>(n, c, limits, bounds);
            if self.is_finite() {
                return done;
            }
            *self = start;
        }
        self.run_steps::<LATERAL, true>(n, c, limits, bounds)
    }

    /// Whether `n` steps cannot take the base out of `bounds`: the farthest it can travel,
    /// at the larger of its present and its target speed, is less than its distance to every
    /// edge.
    fn cannot_leave<const LATERAL: bool>(
        &self,
        n: u32,
        c: &StepConstants,
        limits: &Limits,
        bounds: Option<&Bounds>,
    ) -> bool {
        let Some(b) = bounds else {
            return true;
        };
        let v = self.velocity.v.abs().max(limits.target.v.abs());
        let vy = if LATERAL {
            self.velocity.vy.abs().max(limits.target.vy.abs())
        } else {
            0.0
        };
        // With room for the rounding of the carried heading's length.
        let reach = (v + vy) * c.dt * f64::from(n) * (1.0 + 1e-9) + 1e-9;
        let (x, y) = (self.pose.x, self.pose.y);
        let margin = (x - b.min_x)
            .min(b.max_x - x)
            .min(y - b.min_y)
            .min(b.max_y - y);
        // NaN anywhere makes the comparison false: the checked steps then run.
        margin > reach
    }

    fn is_finite(&self) -> bool {
        !escaped(&self.pose, &self.velocity, None)
    }

    /// The steps of [`Motion::run`], with (`CHECKED`) or without a test for an escape after
    /// each.
    #[inline(always)]
    fn run_steps<const LATERAL: bool, const CHECKED: bool>(
        &mut self,
        n: u32,
        c: &StepConstants,
        limits: &Limits,
        bounds: Option<&Bounds>,
    ) -> Run {
        let target = limits.target;
        let dt = c.dt;
        let mut done = Run {
            steps: 0,
            rate_limited: false,
            escaped: false,
        };
        let mut before = self.velocity;
        for _ in 0..n {
            before = self.velocity;
            let v = before.v + ((target.v - before.v) * c.fv).clamp(-c.max_dv, c.max_dv);
            let vy = if LATERAL {
                before.vy + ((target.vy - before.vy) * c.fv).clamp(-c.max_dv, c.max_dv)
            } else {
                0.0
            };
            let w = before.w + ((target.w - before.w) * c.fw).clamp(-c.max_dw, c.max_dw);
            self.velocity = Twist { v, vy, w };
            let mean_v = 0.5 * (before.v + v);
            let mean_vy = if LATERAL { 0.5 * (before.vy + vy) } else { 0.0 };
            let turn = 0.5 * (before.w + w) * dt;
            let (sin, cos) = small_sin_cos(0.5 * turn);
            let mid = self.heading.turned((sin, cos));
            let (dx, dy) = if LATERAL {
                mid.rotate(mean_v, mean_vy)
            } else {
                (mid.cos * mean_v, mid.sin * mean_v)
            };
            self.pose.x += dx * dt;
            self.pose.y += dy * dt;
            self.pose.yaw += turn;
            self.heading = self
                .heading
                .turned((2.0 * sin * cos, 1.0 - 2.0 * sin * sin));
            done.steps += 1;
            if CHECKED {
                let sum = self.pose.x + self.pose.y + self.pose.yaw + v + vy + w;
                let outside = bounds.is_some_and(|b| !b.contains(self.pose.x, self.pose.y));
                if outside || (!sum.is_finite() && escaped(&self.pose, &self.velocity, bounds)) {
                    done.escaped = true;
                    break;
                }
            }
        }
        if done.steps > 0 {
            // Only the last step's limit counts: found again from its start.
            let limited = |before: f64, target: f64, f: f64, max: f64| {
                let wanted = (target - before) * f;
                wanted.clamp(-max, max) != wanted
            };
            done.rate_limited = limited(before.v, target.v, c.fv, c.max_dv)
                || (LATERAL && limited(before.vy, target.vy, c.fv, c.max_dv))
                || limited(before.w, target.w, c.fw, c.max_dw);
        }
        done
    }
}

impl Plant for RealisticPlant {
    fn command(&mut self, t_us: i64, cmd: Twist) {
        let delay = self.latency_us;
        self.pending.push_back((t_us + delay, cmd));
    }

    fn advance(&mut self, t_us: i64) {
        self.advance_steps(t_us, 1, t_us, None, &mut Samples::none());
    }

    /// The steps in one tight loop on local copies of the state, the heading carried by small
    /// rotations (exact again every 1000 steps).
    fn advance_steps(
        &mut self,
        first_us: i64,
        step_us: i64,
        last_us: i64,
        bounds: Option<&Bounds>,
        samples: &mut Samples,
    ) -> Option<i64> {
        let lateral = self.velocity.vy != 0.0
            || self.target.vy != 0.0
            || self.pending.iter().any(|(_, cmd)| cmd.vy != 0.0);
        if lateral {
            self.steps::<true>(first_us, step_us, last_us, bounds, samples)
        } else {
            self.steps::<false>(first_us, step_us, last_us, bounds, samples)
        }
    }

    fn true_pose(&self) -> Pose2 {
        self.pose
    }

    fn odom_pose(&self) -> Pose2 {
        self.odom
    }

    fn velocity(&self) -> Twist {
        self.velocity
    }

    fn at_limit(&self) -> bool {
        self.limited
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn forward(v: f64) -> Twist {
        Twist { v, vy: 0.0, w: 0.0 }
    }

    #[test]
    fn ideal_plant_integrates_the_new_command_over_the_past_gap() {
        let mut plant = IdealPlant::new(Pose2::default());
        plant.command(100_000, forward(1.0));
        plant.command(
            150_000,
            Twist {
                v: 0.0,
                vy: 0.0,
                w: 1.0,
            },
        );
        // The turn is integrated over the 50 ms since the previous command, exactly 0.05 s as
        // roscpp's toSec() gives it (not 50_000 * 1e-6 = 0.049999999999999996).
        assert_eq!(plant.true_pose().yaw, 1.0 * 0.05);
        assert_eq!(plant.true_pose().x, 0.1);
    }

    #[test]
    fn the_first_command_is_integrated_over_a_tenth_of_a_second_at_any_loop_rate() {
        // mobile_robot_simulator has run long before the first command: whenever it comes
        // (75 ms at 40 Hz, 250 ms at 8 Hz, 100 ms at 20 Hz), it moves the base for 0.1 s.
        for first_us in [75_000, 250_000, 100_000, 3_000_000] {
            let mut plant = IdealPlant::new(Pose2::default());
            plant.command(first_us, forward(1.0));
            assert_eq!(plant.true_pose().x, 0.1, "first command at {first_us} us");
        }
    }

    #[test]
    fn ideal_plant_replaces_long_gaps_with_a_tenth_of_a_second() {
        let mut plant = IdealPlant::new(Pose2::default());
        plant.command(100_000, forward(1.0));
        plant.command(2_000_000, forward(1.0));
        assert_eq!(plant.true_pose().x, 0.2);
    }

    #[test]
    fn realistic_plant_respects_latency_and_acceleration_limit() {
        let params = RealisticParams {
            cmd_latency: 0.05,
            tau_v: 0.0,
            max_acc: 1.0,
            ..RealisticParams::default()
        };
        let mut plant = RealisticPlant::new(Pose2::default(), params);
        plant.command(
            0,
            Twist {
                v: 1.0,
                vy: 0.0,
                w: 0.0,
            },
        );
        for t in 1..=50 {
            plant.advance(t * 1000);
        }
        assert_eq!(plant.velocity().v, 0.0, "still in the latency");
        for t in 51..=150 {
            plant.advance(t * 1000);
        }
        assert!(
            (plant.velocity().v - 0.1).abs() < 1e-9,
            "{}",
            plant.velocity().v
        );
    }

    #[test]
    fn realistic_plant_lag_reaches_63_percent_after_one_time_constant() {
        let params = RealisticParams {
            tau_v: 0.2,
            max_acc: 100.0,
            ..RealisticParams::default()
        };
        let mut plant = RealisticPlant::new(Pose2::default(), params);
        plant.command(
            0,
            Twist {
                v: 0.5,
                vy: 0.0,
                w: 0.0,
            },
        );
        for t in 1..=200 {
            plant.advance(t * 1000);
        }
        let v = plant.velocity().v;
        assert!((v - 0.5 * (1.0 - (-1.0f64).exp())).abs() < 1e-3, "{v}");
    }

    #[test]
    fn odometry_noise_is_seeded() {
        let params = RealisticParams {
            odom_noise_lin: 0.05,
            seed: 7,
            ..RealisticParams::default()
        };
        let run = || {
            let mut plant = RealisticPlant::new(Pose2::default(), params);
            plant.command(
                0,
                Twist {
                    v: 0.5,
                    vy: 0.0,
                    w: 0.0,
                },
            );
            for t in 1..=1000 {
                plant.advance(t * 1000);
            }
            (plant.odom_pose(), plant.true_pose())
        };
        let (a, truth) = run();
        let (b, _) = run();
        assert_eq!(a, b);
        assert_ne!(a, truth);
    }

    #[test]
    fn small_angle_sine_and_cosine_agree_with_sin_cos_to_rounding() {
        // Over both polynomial ranges and past them: within 2 ulp of the library's values.
        for k in -2000..=2000 {
            let angle = k as f64 * 7.3e-6;
            let (sin, cos) = small_sin_cos(angle);
            let (exact_sin, exact_cos) = angle.sin_cos();
            assert!(
                (sin - exact_sin).abs() <= 2.0 * f64::EPSILON * exact_sin.abs(),
                "sin {angle}: {sin} against {exact_sin}"
            );
            assert!(
                (cos - exact_cos).abs() <= 2.0 * f64::EPSILON,
                "cos {angle}: {cos} against {exact_cos}"
            );
        }
    }

    #[test]
    fn steady_steps_stop_before_a_command_acts_or_the_timeout_fires() {
        // Steps of 1 ms after t = 10 ms, up to 20 ms: ten of them.
        assert_eq!(steady_steps(10_000, 1000, 20_000, i64::MAX, i64::MAX), 10);
        // A command effective at 13.5 ms acts on the step starting at 14 ms: the steps starting
        // at 10..13 ms (four) go first.
        assert_eq!(steady_steps(10_000, 1000, 20_000, 13_500, i64::MAX), 4);
        // Effective at 13 ms exactly: it acts on the step starting at 13 ms, three go first.
        assert_eq!(steady_steps(10_000, 1000, 20_000, 13_000, i64::MAX), 3);
        // Already due: none.
        assert_eq!(steady_steps(10_000, 1000, 20_000, 9_000, i64::MAX), 0);
        // The timeout acts on the first step ending after 12.5 ms: two steps (ending 11, 12 ms).
        assert_eq!(steady_steps(10_000, 1000, 20_000, i64::MAX, 12_500), 2);
    }

    #[test]
    fn steady_steps_count_the_steps_that_end_start_and_end_in_time() {
        // Against counting step by step: step j (from 1) starts at now + (j - 1) step and
        // ends at now + j step; it must end by `last` and by the timeout and start before the
        // command.
        for step in [1, 700, 1000, 3000] {
            for last in (-5..40).map(|k| k * 450) {
                for command in (-5..40).map(|k| k * 530).chain([i64::MAX]) {
                    for timeout in (-5..40).step_by(3).map(|k| k * 610).chain([i64::MAX]) {
                        let now = 0;
                        let counted = (1..)
                            .take_while(|j| {
                                now + j * step <= last
                                    && now + j * step <= timeout
                                    && now + (j - 1) * step < command
                            })
                            .count();
                        assert_eq!(
                            steady_steps(now, step, last, command, timeout) as usize,
                            counted,
                            "step {step}, last {last}, command {command}, timeout {timeout}"
                        );
                    }
                }
            }
        }
    }

    /// A realistic plant driven through turns, speed changes and lateral commands by a 20 Hz
    /// command stream, advanced by `advance` once per step (`batch` 1) or `batch` steps per
    /// `advance_steps` call; its state after each 10 ms, read after the step that ends there.
    fn driven(params: RealisticParams, batch: i64, lateral: bool) -> Vec<(Pose2, Twist, bool)> {
        driven_sampled(params, batch, lateral, false)
    }

    /// [`driven`], the states after each 10 ms read from the samples `advance_steps` takes
    /// between its steps when `sampled` (those due at a call's end taken after it, as the
    /// simulator does).
    fn driven_sampled(
        params: RealisticParams,
        batch: i64,
        lateral: bool,
        sampled: bool,
    ) -> Vec<(Pose2, Twist, bool)> {
        let mut plant = RealisticPlant::new(Pose2::new(1.0, 2.0, 0.3), params);
        let mut samples = Samples {
            next_us: 10_000,
            period_us: 10_000,
            out: Vec::new(),
        };
        let mut states = Vec::new();
        for t_ms in 0..4000i64 {
            if t_ms % 50 == 0 {
                let k = t_ms / 50;
                plant.command(
                    t_ms * 1000,
                    Twist {
                        v: 0.2 + 0.3 * ((k % 7) as f64 / 7.0) - 0.6 * f64::from(k % 11 == 0),
                        vy: if lateral {
                            0.1 * ((k % 3) as f64 - 1.0)
                        } else {
                            0.0
                        },
                        w: 1.5 * ((k % 5) as f64 - 2.0),
                    },
                );
            }
            let t_us = (t_ms + 1) * 1000;
            if batch == 1 {
                plant.advance(t_us);
            } else if (t_ms + 1) % batch == 0 {
                let first = t_us - (batch - 1) * 1000;
                if sampled {
                    plant.advance_steps(first, 1000, t_us, None, &mut samples);
                    let (pose, velocity) = (plant.true_pose(), plant.velocity());
                    samples.record_before(t_us + 1, pose, velocity, plant.at_limit());
                } else {
                    plant.advance_steps(first, 1000, t_us, None, &mut Samples::none());
                }
            }
            if (t_ms + 1) % 10 == 0 {
                states.push((plant.true_pose(), plant.velocity(), plant.at_limit()));
            }
        }
        if sampled {
            for (k, s) in samples.out.iter().enumerate() {
                assert_eq!(s.t_s, ((k as i64 + 1) * 10_000) as f64 / 1e6, "sample {k}");
            }
            let twist = |s: &PlantSample| Twist {
                v: s.v,
                vy: s.vy,
                w: s.w,
            };
            return samples
                .out
                .iter()
                .map(|s| (s.world_from_robot, twist(s), s.at_limit))
                .collect();
        }
        states
    }

    #[test]
    fn samples_taken_between_steps_are_the_states_at_their_times() {
        // Batches of 50 steps (one per command) and of 7 (out of step with both the commands
        // and the 10 ms samples): each sample is the state after the step ending at its time,
        // the same velocity and limit bits as read one step at a time, the pose to rounding.
        let params = acting_limits();
        for lateral in [false, true] {
            let one = driven(params, 1, lateral);
            for batch in [50, 7] {
                let sampled = driven_sampled(params, batch, lateral, true);
                assert!(sampled.len() >= one.len() - 1, "{batch}: {}", sampled.len());
                for (a, b) in one.iter().zip(&sampled) {
                    assert_eq!(a.1, b.1, "{batch}");
                    assert_eq!(a.2, b.2, "{batch}");
                    let d =
                        (a.0.x - b.0.x).abs() + (a.0.y - b.0.y).abs() + (a.0.yaw - b.0.yaw).abs();
                    assert!(d < 1e-12, "{batch}: {a:?} against {b:?}");
                }
            }
        }
    }

    /// Latency, lag, limits that act (2 rad/s commands against a 1 rad/s limit), a timeout
    /// between commands.
    fn acting_limits() -> RealisticParams {
        RealisticParams {
            cmd_latency: 0.012,
            cmd_timeout: 0.03,
            max_ang_vel: 1.0,
            tau_v: 0.2,
            tau_w: 0.05,
            ..RealisticParams::default()
        }
    }

    #[test]
    fn steps_in_one_call_are_the_steps_one_by_one() {
        // Latency, lag, limits that act (2 rad/s commands against a 1 rad/s limit), a timeout
        // between commands: the velocities and limit flags are the same bits whether the steps
        // come one by one or ten per call, the poses agree to rounding.
        let params = acting_limits();
        for lateral in [false, true] {
            let one = driven(params, 1, lateral);
            let ten = driven(params, 10, lateral);
            assert!(one.iter().any(|s| s.2) && one.iter().any(|s| !s.2));
            for (a, b) in one.iter().zip(&ten) {
                assert_eq!(a.1, b.1);
                assert_eq!(a.2, b.2);
                let d = (a.0.x - b.0.x).abs() + (a.0.y - b.0.y).abs() + (a.0.yaw - b.0.yaw).abs();
                assert!(d < 1e-12, "{a:?} against {b:?}");
            }
        }
    }

    #[test]
    fn the_carried_heading_integrates_as_the_exact_one_to_rounding() {
        // A constant turn at 1 rad/s and 0.5 m/s for 20 s (20 000 steps, three circles): the
        // carried heading (exact again every 1000 steps) ends where the exact one does, to
        // 1e-12 m, with the same yaw.
        let params = RealisticParams {
            tau_v: 0.0,
            tau_w: 0.0,
            max_acc: 1e9,
            max_ang_acc: 1e9,
            cmd_timeout: 100.0,
            ..RealisticParams::default()
        };
        let mut plant = RealisticPlant::new(Pose2::default(), params);
        plant.command(
            0,
            Twist {
                v: 0.5,
                vy: 0.0,
                w: 1.0,
            },
        );
        for k in 0..2000 {
            plant.advance_steps(
                1000 + k * 10_000,
                1000,
                10_000 + k * 10_000,
                None,
                &mut Samples::none(),
            );
        }
        let p = plant.true_pose();
        assert!(p.yaw > 19.99 && p.yaw < 20.0, "{p:?}");
        // The same steps with the heading computed exactly at every one.
        let mut exact = RealisticPlant::new(Pose2::default(), params);
        exact.command(
            0,
            Twist {
                v: 0.5,
                vy: 0.0,
                w: 1.0,
            },
        );
        for t in 1..=20_000 {
            exact.heading = Heading::of(exact.pose.yaw);
            exact.steps_since_exact = 0;
            exact.advance(t * 1000);
        }
        let q = exact.true_pose();
        assert!(
            (p.x - q.x).abs() < 1e-12 && (p.y - q.y).abs() < 1e-12,
            "{p:?} {q:?}"
        );
        assert_eq!(p.yaw, q.yaw);
    }

    #[test]
    fn realistic_plant_stops_after_command_timeout() {
        let params = RealisticParams {
            tau_v: 0.0,
            max_acc: 100.0,
            cmd_timeout: 0.2,
            ..RealisticParams::default()
        };
        let mut plant = RealisticPlant::new(Pose2::default(), params);
        plant.command(
            0,
            Twist {
                v: 0.5,
                vy: 0.0,
                w: 0.0,
            },
        );
        for t in 1..=300 {
            plant.advance(t * 1000);
        }
        assert_eq!(plant.velocity().v, 0.0);
    }
}
