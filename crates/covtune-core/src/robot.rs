//! Last stage of the pipeline: the differential-drive plant.
//!
//! `Ideal` integrates each command the moment it arrives, exactly as mobile_robot_simulator
//! (the plant of every upstream test) does. `Realistic` adds what a real base does: command
//! latency, a first-order velocity lag, acceleration and speed limits, a command timeout and
//! optional seeded odometry noise, integrated on the simulator's fine clock.

use crate::geom::{Pose2, UnitComplex, Vector2};
use crate::rostime::roscpp_to_sec;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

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
    /// Parameters of [`PlantModel::Realistic`] (unused by the ideal plant).
    pub realistic: RealisticParams,
}

impl PlantConfig {
    /// A plant of this configuration at `start`, at rest, at t = 0.
    pub fn build(&self, start: Pose2) -> Box<dyn Plant> {
        match self.model {
            PlantModel::Ideal => Box::new(IdealPlant::new(start)),
            PlantModel::Realistic => Box::new(RealisticPlant::new(start, self.realistic)),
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
        }
    }

    /// A standard normal sample (Box-Muller on the seeded stream).
    fn gaussian(&mut self) -> f64 {
        let u1: f64 = 1.0 - self.rng.random::<f64>();
        let u2: f64 = self.rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// First-order lag towards `target` over `dt`, `factor` = `1 - exp(-dt / tau)` (1 without a
/// lag, `tau` = 0), then a rate limit; the new value and whether the rate limit acted.
fn lag(current: f64, target: f64, factor: f64, max_rate: f64, dt: f64) -> (f64, bool) {
    let wanted = (target - current) * factor;
    let step = wanted.clamp(-max_rate * dt, max_rate * dt);
    (current + step, step != wanted)
}

impl Plant for RealisticPlant {
    fn command(&mut self, t_us: i64, cmd: Twist) {
        let delay = self.latency_us;
        self.pending.push_back((t_us + delay, cmd));
    }

    fn advance(&mut self, t_us: i64) {
        let dt = (t_us - self.now_us) as f64 * 1e-6;
        if dt <= 0.0 {
            return;
        }
        while let Some(&(at, cmd)) = self.pending.front() {
            // A command acts from its effective time on: on the steps that start at or after it.
            if at > self.now_us {
                break;
            }
            self.target = cmd;
            self.last_cmd_us = Some(at);
            self.pending.pop_front();
        }
        let timeout = self.timeout_us;
        if self.last_cmd_us.is_some_and(|at| t_us - at > timeout) {
            self.target = Twist::default();
        }
        let p = self.params;
        let v_target = self.target.v.clamp(-p.max_vel, p.max_vel);
        let vy_target = self.target.vy.clamp(-p.max_vel, p.max_vel);
        let w_target = self.target.w.clamp(-p.max_ang_vel, p.max_ang_vel);
        let clamped =
            v_target != self.target.v || vy_target != self.target.vy || w_target != self.target.w;
        let before = self.velocity;
        let (fv, fw) = (self.lag_v.get(dt, p.tau_v), self.lag_w.get(dt, p.tau_w));
        let (v, v_limited) = lag(before.v, v_target, fv, p.max_acc, dt);
        let (vy, vy_limited) = lag(before.vy, vy_target, fv, p.max_acc, dt);
        let (w, w_limited) = lag(before.w, w_target, fw, p.max_ang_acc, dt);
        self.velocity = Twist { v, vy, w };
        self.limited = clamped || v_limited || vy_limited || w_limited;
        // Trapezoidal in velocity over the step, Euler in heading: second-order accurate at
        // the 1 kHz default.
        let mean = Twist {
            v: 0.5 * (before.v + self.velocity.v),
            vy: 0.5 * (before.vy + self.velocity.vy),
            w: 0.5 * (before.w + self.velocity.w),
        };
        let before_pose = self.pose;
        let mid_yaw = self.pose.yaw + 0.5 * mean.w * dt;
        let linear_in_world = mean.linear_in_world(mid_yaw);
        self.pose.x += linear_in_world.x * dt;
        self.pose.y += linear_in_world.y * dt;
        self.pose.yaw += mean.w * dt;

        let same_bits = |a: Pose2, b: Pose2| {
            a.x.to_bits() == b.x.to_bits()
                && a.y.to_bits() == b.y.to_bits()
                && a.yaw.to_bits() == b.yaw.to_bits()
        };
        if p.odom_noise_lin <= 0.0 && p.odom_noise_ang <= 0.0 && same_bits(self.odom, before_pose) {
            // Without noise, odometry integrates the same numbers as the true pose did: the
            // same result, without computing it twice.
            self.odom = self.pose;
            self.now_us = t_us;
            return;
        }
        let mut measured = mean;
        if p.odom_noise_lin > 0.0 {
            measured.v += p.odom_noise_lin * self.gaussian();
        }
        if p.odom_noise_ang > 0.0 {
            measured.w += p.odom_noise_ang * self.gaussian();
        }
        let odom_mid_yaw = self.odom.yaw + 0.5 * measured.w * dt;
        let linear_in_odom = measured.linear_in_world(odom_mid_yaw);
        self.odom.x += linear_in_odom.x * dt;
        self.odom.y += linear_in_odom.y * dt;
        self.odom.yaw += measured.w * dt;
        self.now_us = t_us;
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
