//! Last stage of the pipeline: the differential-drive plant.
//!
//! [`ideal`]: `IdealPlant` integrates each command the moment it arrives, exactly as
//! mobile_robot_simulator (the plant of every upstream test) does. [`realistic`]:
//! `RealisticPlant` adds what a real base does: command latency, a first-order velocity lag,
//! acceleration and speed limits, a command timeout and optional seeded odometry noise,
//! integrated on the simulator's fine clock (`stepper` holds its fast stepping loop).
//! [`wheels`]: `WheelPlant` (`DiffDrive`) splits the command into its two wheels, which share
//! one speed and acceleration budget, each behind a motor lag, with encoder odometry and
//! optional wheel slip.

use crate::geom::{Bounds, Pose2, UnitComplex, Vector2};
use crate::trace::PlantSample;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

pub mod ideal;
pub mod realistic;
mod stepper;
pub mod wheels;

pub use ideal::IdealPlant;
pub use realistic::{RealisticParams, RealisticPlant};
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

/// The plant a run simulates (`[robot]`): the model, its parameters, and the pose feedback
/// the controller reads.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PlantConfig {
    /// Which model.
    pub model: PlantModel,
    /// Parameters of [`PlantModel::Realistic`] (unused by the ideal plant); the command
    /// latency, timeout, odometry noise and seed also of [`PlantModel::DiffDrive`].
    pub realistic: RealisticParams,
    /// The wheels of [`PlantModel::DiffDrive`].
    pub wheels: WheelParams,
    /// The pose feedback: how often the base's pose reaches the controller, how late.
    pub feedback: FeedbackConfig,
}

/// The pose feedback: the odometry pose sampled at `rate` and delivered `latency` later.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeedbackConfig {
    /// Pose feedback rate \[Hz\]. mobile_robot_simulator publishes TF at 10 Hz.
    pub rate: f64,
    /// Delay of the pose feedback \[s\]. Typical localisation delays 0.05..0.2.
    pub latency: f64,
}

impl Default for FeedbackConfig {
    fn default() -> Self {
        Self {
            rate: 10.0,
            latency: 0.0,
        }
    }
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
    /// The base's current velocity (its true motion: the trace, the metrics and the rule that
    /// ends a run at rest read it).
    fn velocity(&self) -> Twist;
    /// The velocity the base's odometry reports now (`nav_msgs/Odometry`'s twist, what Nav2's
    /// controller server passes on to a path tracker): the true velocity unless the model
    /// says otherwise (noise; mobile_robot_simulator's last command).
    fn odom_twist(&self) -> Twist {
        self.velocity()
    }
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
