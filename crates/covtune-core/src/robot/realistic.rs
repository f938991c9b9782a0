//! The realistic plant: command latency, a first-order velocity lag, acceleration and speed
//! limits, a command timeout and optional seeded odometry noise, integrated on the simulator's
//! fine clock (its stepping loop in `stepper`).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::stepper::Heading;
use super::{LagFactor, Plant, Samples, Twist, standard_normal};
use crate::geom::{Bounds, Pose2};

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

/// A base with latency, lag, limits and optional odometry noise.
#[derive(Clone, Debug)]
pub struct RealisticPlant {
    pub(super) params: RealisticParams,
    pub(super) pose: Pose2,
    pub(super) odom: Pose2,
    pub(super) velocity: Twist,
    /// The odometry noise of the last step, as velocities (zero without noise).
    pub(super) odom_noise: Twist,
    /// Commands not yet acting: (time they take effect \[us\], command).
    pub(super) pending: std::collections::VecDeque<(i64, Twist)>,
    pub(super) target: Twist,
    pub(super) last_cmd_us: Option<i64>,
    pub(super) now_us: i64,
    pub(super) rng: ChaCha8Rng,
    /// Whether the last step clamped a target speed or limited an acceleration.
    pub(super) limited: bool,
    /// The lag factors of the last step, for the speed and the yaw rate: the step is nearly
    /// always the same, so their `exp` is computed once.
    pub(super) lag_v: LagFactor,
    pub(super) lag_w: LagFactor,
    /// `cmd_latency` and `cmd_timeout` on the microsecond clock.
    pub(super) latency_us: i64,
    pub(super) timeout_us: i64,
    /// The true pose's heading, carried by small rotations, and how many steps ago it was
    /// last computed exactly.
    pub(super) heading: Heading,
    pub(super) steps_since_exact: u32,
}

impl RealisticPlant {
    /// A plant at `start`, at rest, at t = 0.
    pub fn new(start: Pose2, params: RealisticParams) -> Self {
        Self {
            params,
            pose: start,
            odom: start,
            velocity: Twist::default(),
            odom_noise: Twist::default(),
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
    pub(super) fn timeout_at(&self, target: Twist) -> i64 {
        match self.last_cmd_us {
            Some(at) if target != Twist::default() => at + self.timeout_us,
            _ => i64::MAX,
        }
    }

    /// A standard normal sample from the plant's seeded stream.
    pub(super) fn gaussian(&mut self) -> f64 {
        standard_normal(&mut self.rng)
    }
}

/// A commanded velocity within the base's speed limits, and whether a limit cut it.
#[derive(Clone, Copy, Debug)]
pub(super) struct Limits {
    pub(super) target: Twist,
    pub(super) clamped: bool,
}

impl Limits {
    pub(super) fn of(cmd: Twist, p: &RealisticParams) -> Self {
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

    /// The velocity with the last step's odometry noise on it (the noise that step added to
    /// the odometry's pose); the velocity itself without noise.
    fn odom_twist(&self) -> Twist {
        let p = &self.params;
        if p.odom_noise_lin <= 0.0 && p.odom_noise_ang <= 0.0 {
            return self.velocity;
        }
        Twist {
            v: self.velocity.v + self.odom_noise.v,
            vy: self.velocity.vy,
            w: self.velocity.w + self.odom_noise.w,
        }
    }

    fn at_limit(&self) -> bool {
        self.limited
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn the_odometry_twist_carries_the_odometry_noise() {
        let forward = Twist {
            v: 0.5,
            vy: 0.0,
            w: 0.0,
        };
        let run = |params: RealisticParams| {
            let mut plant = RealisticPlant::new(Pose2::default(), params);
            plant.command(0, forward);
            for t in 1..=500 {
                plant.advance(t * 1000);
            }
            (plant.velocity(), plant.odom_twist())
        };
        let (velocity, twist) = run(RealisticParams::default());
        assert_eq!(twist, velocity, "no noise: the true velocity");
        let noisy = RealisticParams {
            odom_noise_lin: 0.05,
            odom_noise_ang: 0.02,
            seed: 3,
            ..RealisticParams::default()
        };
        let (velocity, twist) = run(noisy);
        assert_ne!(twist.v, velocity.v);
        assert_ne!(twist.w, velocity.w);
        // One draw of each: within five standard deviations.
        assert!((twist.v - velocity.v).abs() < 0.25 && (twist.w - velocity.w).abs() < 0.1);
        assert_eq!(run(noisy), (velocity, twist), "seeded");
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
