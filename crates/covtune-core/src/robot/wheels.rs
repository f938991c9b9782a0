//! The per-wheel differential-drive base (`robot.model = "diff_drive"`): the command split into
//! left and right wheel speeds, which share one speed and acceleration budget, each wheel
//! behind its own first-order motor lag; command latency and timeout; odometry from quantised
//! wheel encoders, with optional noise and wheel slip.
//!
//! Typical values of real cleaning robots (the defaults are a Kobuki-class home base):
//!
//! | parameter | home cleaner (Kobuki, Roomba) | commercial scrubber |
//! |---|---|---|
//! | `wheel_separation` | 0.23-0.24 m | 0.45-0.6 m |
//! | `wheel_radius` | 0.035-0.036 m | 0.08-0.125 m |
//! | `max_wheel_speed` | 0.5-0.7 m/s | 1.0-1.5 m/s |
//! | `max_wheel_acc` | 0.5-1.5 m/s² | 0.5-1.0 m/s² |
//! | `tau_wheel` | 0.03-0.1 s | 0.1-0.3 s |
//! | `encoder_ticks` | 508.8 (Roomba), 2578 (Kobuki) per revolution | 1000-4096 per revolution |
//! | `wheel_slip` | 0-3 % on hard floors, up to 10 % on carpet | 0-5 % |

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{Plant, RealisticParams, Twist};
use crate::geom::Pose2;

/// Parameters of the per-wheel base (with the command latency, timeout, odometry noise and
/// seed of [`RealisticParams`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelParams {
    /// Distance between the wheels' contact points \[m\].
    pub wheel_separation: f64,
    /// Wheel radius \[m\].
    pub wheel_radius: f64,
    /// Largest surface speed of a wheel \[m/s\].
    pub max_wheel_speed: f64,
    /// Largest change of a wheel's surface speed \[m/s^2\].
    pub max_wheel_acc: f64,
    /// Time constant of each wheel's motor lag \[s\]; 0 disables it.
    pub tau_wheel: f64,
    /// Encoder ticks per wheel revolution; 0 for exact odometry.
    pub encoder_ticks: f64,
    /// Fraction of each wheel's speed lost between the wheel and the floor (the odometry counts
    /// the wheel, the robot moves with the floor) \[-\].
    pub wheel_slip: f64,
}

impl Default for WheelParams {
    fn default() -> Self {
        Self {
            wheel_separation: 0.23,
            wheel_radius: 0.035,
            max_wheel_speed: 0.7,
            max_wheel_acc: 1.0,
            tau_wheel: 0.05,
            encoder_ticks: 2578.0,
            wheel_slip: 0.0,
        }
    }
}

impl WheelParams {
    /// The wheels' target surface speeds for a command (left, right) \[m/s\], scaled down
    /// together (keeping the command's curvature) when one would exceed `max_wheel_speed`;
    /// and whether they were.
    pub fn wheel_targets(&self, cmd: Twist) -> ((f64, f64), bool) {
        let half = 0.5 * self.wheel_separation;
        let (left, right) = (cmd.v - cmd.w * half, cmd.v + cmd.w * half);
        let largest = left.abs().max(right.abs());
        if largest > self.max_wheel_speed {
            let s = self.max_wheel_speed / largest;
            ((left * s, right * s), true)
        } else {
            ((left, right), false)
        }
    }

    /// The body's forward speed and yaw rate for wheel surface speeds (left, right).
    pub fn body(&self, (left, right): (f64, f64)) -> Twist {
        Twist {
            v: 0.5 * (left + right),
            vy: 0.0,
            w: (right - left) / self.wheel_separation,
        }
    }
}

/// The per-wheel base.
#[derive(Clone, Debug)]
pub struct WheelPlant {
    wheels: WheelParams,
    base: RealisticParams,
    pose: Pose2,
    odom: Pose2,
    /// The wheels' surface speeds (left, right) \[m/s\].
    speed: (f64, f64),
    /// Their targets, and whether the wheels' speed budget scaled them down.
    target: (f64, f64),
    clamped: bool,
    /// Commands not yet acting: (time they take effect \[us\], command).
    pending: std::collections::VecDeque<(i64, Twist)>,
    last_cmd_us: Option<i64>,
    now_us: i64,
    /// Each wheel's travel since the start \[m\] and the encoder ticks counted from it.
    travel: (f64, f64),
    ticks: (i64, i64),
    rng: ChaCha8Rng,
    /// The odometry noise of the last step, as velocities (zero without noise).
    odom_noise: Twist,
    limited: bool,
    /// `cmd_latency` and `cmd_timeout` on the microsecond clock.
    latency_us: i64,
    timeout_us: i64,
    /// The motor lag's factor for the step length last used (nearly always the same).
    lag: super::LagFactor,
}

impl WheelPlant {
    /// A base at `start`, at rest, at t = 0.
    pub fn new(start: Pose2, wheels: WheelParams, base: RealisticParams) -> Self {
        Self {
            wheels,
            base,
            pose: start,
            odom: start,
            speed: (0.0, 0.0),
            target: (0.0, 0.0),
            clamped: false,
            pending: std::collections::VecDeque::new(),
            last_cmd_us: None,
            now_us: 0,
            travel: (0.0, 0.0),
            ticks: (0, 0),
            rng: ChaCha8Rng::seed_from_u64(base.seed),
            odom_noise: Twist::default(),
            limited: false,
            latency_us: (base.cmd_latency * 1e6).round() as i64,
            timeout_us: (base.cmd_timeout * 1e6).round() as i64,
            lag: super::LagFactor::default(),
        }
    }

    /// The length of one encoder tick on the floor \[m\]; 0 for exact odometry.
    fn tick_length(&self) -> f64 {
        if self.wheels.encoder_ticks > 0.0 {
            2.0 * std::f64::consts::PI * self.wheels.wheel_radius / self.wheels.encoder_ticks
        } else {
            0.0
        }
    }

    /// A standard normal sample from the base's seeded stream.
    fn gaussian(&mut self) -> f64 {
        super::standard_normal(&mut self.rng)
    }
}

/// Moves `pose` by a forward distance `ds` and a turn `dyaw`, along the heading at mid-step.
fn drive(pose: &mut Pose2, ds: f64, dyaw: f64) {
    let mid = pose.yaw + 0.5 * dyaw;
    pose.x += ds * mid.cos();
    pose.y += ds * mid.sin();
    pose.yaw += dyaw;
}

impl Plant for WheelPlant {
    fn command(&mut self, t_us: i64, cmd: Twist) {
        self.pending.push_back((t_us + self.latency_us, cmd));
    }

    fn advance(&mut self, t_us: i64) {
        if t_us <= self.now_us {
            return;
        }
        // Commands act on the steps that start at or after their effective time.
        while let Some(&(at, cmd)) = self.pending.front() {
            if at > self.now_us {
                break;
            }
            (self.target, self.clamped) = self.wheels.wheel_targets(cmd);
            self.last_cmd_us = Some(at);
            self.pending.pop_front();
        }
        if self
            .last_cmd_us
            .is_some_and(|at| t_us - at > self.timeout_us)
        {
            (self.target, self.clamped) = ((0.0, 0.0), false);
        }
        let dt = (t_us - self.now_us) as f64 * 1e-6;
        let p = self.wheels;
        let factor = self.lag.get(dt, p.tau_wheel);
        let max_step = p.max_wheel_acc * dt;
        let before = self.speed;
        let (left, l_limited) = super::lag(before.0, self.target.0, factor, max_step);
        let (right, r_limited) = super::lag(before.1, self.target.1, factor, max_step);
        self.speed = (left, right);
        self.limited = self.clamped || l_limited || r_limited;
        // The wheels' travel over the step (trapezoidal); the floor takes (1 - slip) of it.
        let wheel_travel = (0.5 * (before.0 + left) * dt, 0.5 * (before.1 + right) * dt);
        let grip = 1.0 - p.wheel_slip;
        let ground = (wheel_travel.0 * grip, wheel_travel.1 * grip);
        drive(
            &mut self.pose,
            0.5 * (ground.0 + ground.1),
            (ground.1 - ground.0) / p.wheel_separation,
        );
        // Odometry from the encoders: whole ticks of each wheel's travel.
        self.travel.0 += wheel_travel.0;
        self.travel.1 += wheel_travel.1;
        let tick = self.tick_length();
        let counted = if tick > 0.0 {
            let ticks = (
                (self.travel.0 / tick).floor() as i64,
                (self.travel.1 / tick).floor() as i64,
            );
            let moved = (
                (ticks.0 - self.ticks.0) as f64 * tick,
                (ticks.1 - self.ticks.1) as f64 * tick,
            );
            self.ticks = ticks;
            moved
        } else {
            wheel_travel
        };
        let mut ds = 0.5 * (counted.0 + counted.1);
        let mut dyaw = (counted.1 - counted.0) / p.wheel_separation;
        if self.base.odom_noise_lin > 0.0 {
            self.odom_noise.v = self.base.odom_noise_lin * self.gaussian();
            ds += self.odom_noise.v * dt;
        }
        if self.base.odom_noise_ang > 0.0 {
            self.odom_noise.w = self.base.odom_noise_ang * self.gaussian();
            dyaw += self.odom_noise.w * dt;
        }
        drive(&mut self.odom, ds, dyaw);
        self.now_us = t_us;
    }

    fn true_pose(&self) -> Pose2 {
        self.pose
    }

    fn odom_pose(&self) -> Pose2 {
        self.odom
    }

    /// The body's velocity over the floor (the wheels' speeds less the slip).
    fn velocity(&self) -> Twist {
        let grip = 1.0 - self.wheels.wheel_slip;
        self.wheels.body((self.speed.0 * grip, self.speed.1 * grip))
    }

    /// The wheels' speeds as the body's (the odometry counts the wheels, slip and all), with
    /// the last step's odometry noise on them.
    fn odom_twist(&self) -> Twist {
        let counted = self.wheels.body(self.speed);
        Twist {
            v: counted.v + self.odom_noise.v,
            vy: counted.vy,
            w: counted.w + self.odom_noise.w,
        }
    }

    fn at_limit(&self) -> bool {
        self.limited
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exact() -> WheelParams {
        WheelParams {
            tau_wheel: 0.0,
            encoder_ticks: 0.0,
            max_wheel_acc: 1e6,
            ..WheelParams::default()
        }
    }

    fn run(plant: &mut WheelPlant, cmd: Twist, seconds: f64) {
        plant.command(plant.now_us, cmd);
        let end = plant.now_us + (seconds * 1e6) as i64;
        while plant.now_us < end {
            let t = plant.now_us + 1000;
            plant.advance(t);
            // Keep the command fresh, as a controller would.
            if (t / 1000) % 50 == 0 {
                plant.command(t, cmd);
            }
        }
    }

    #[test]
    fn a_command_within_the_wheels_budget_is_split_and_rejoined_exactly() {
        let p = WheelParams::default();
        let cmd = Twist {
            v: 0.3,
            vy: 0.0,
            w: 1.0,
        };
        // Left 0.3 - 0.115, right 0.3 + 0.115.
        let ((l, r), clamped) = p.wheel_targets(cmd);
        assert!((l - 0.185).abs() < 1e-12 && (r - 0.415).abs() < 1e-12);
        assert!(!clamped);
        let back = p.body((l, r));
        assert!((back.v - 0.3).abs() < 1e-12 && (back.w - 1.0).abs() < 1e-12);
    }

    #[test]
    fn speed_and_yaw_rate_share_the_wheels_budget_keeping_the_curvature() {
        let p = WheelParams::default();
        // 0.6 m/s and 2 rad/s: the outer wheel would need 0.83 m/s, over 0.7.
        for (v, w) in [(0.6, 2.0), (0.7, -1.0), (0.0, 8.0)] {
            let cmd = Twist { v, vy: 0.0, w };
            let ((l, r), clamped) = p.wheel_targets(cmd);
            assert!(clamped);
            assert!((l.abs().max(r.abs()) - 0.7).abs() < 1e-12);
            let body = p.body((l, r));
            // The same curvature (w / v), or a turn in place for v = 0.
            assert!((body.w * v - w * body.v).abs() < 1e-12, "{body:?}");
            assert!(body.v.abs() <= v.abs() && body.w.abs() < w.abs());
        }
    }

    #[test]
    fn without_lag_quantisation_and_slip_the_base_drives_the_commanded_arc() {
        let mut plant = WheelPlant::new(Pose2::default(), exact(), RealisticParams::default());
        let cmd = Twist {
            v: 0.2,
            vy: 0.0,
            w: 0.5,
        };
        run(&mut plant, cmd, 2.0);
        // An arc of radius 0.4 m through pi/2 * (2 s * 0.5 rad/s) / (pi/2) = 1 rad.
        let pose = plant.true_pose();
        assert!((pose.yaw - 1.0).abs() < 2e-3, "{pose:?}");
        assert!((pose.x - 0.4 * 1f64.sin()).abs() < 1e-3, "{pose:?}");
        assert!((pose.y - 0.4 * (1.0 - 1f64.cos())).abs() < 1e-3, "{pose:?}");
        assert_eq!(plant.odom_pose(), pose);
    }

    #[test]
    fn slip_moves_the_robot_less_than_the_odometry_counts() {
        let wheels = WheelParams {
            wheel_slip: 0.05,
            ..exact()
        };
        let mut plant = WheelPlant::new(Pose2::default(), wheels, RealisticParams::default());
        run(
            &mut plant,
            Twist {
                v: 0.5,
                vy: 0.0,
                w: 0.0,
            },
            2.0,
        );
        let (truth, odom) = (plant.true_pose().x, plant.odom_pose().x);
        assert!((truth / odom - 0.95).abs() < 1e-9, "{truth} {odom}");
        assert!((plant.velocity().v - 0.475).abs() < 1e-12);
    }

    #[test]
    fn the_encoders_count_whole_ticks_and_the_lag_and_limit_shape_the_start() {
        let wheels = WheelParams::default();
        let mut plant = WheelPlant::new(Pose2::default(), wheels, RealisticParams::default());
        let tick = 2.0 * std::f64::consts::PI * 0.035 / 2578.0;
        run(
            &mut plant,
            Twist {
                v: 0.5,
                vy: 0.0,
                w: 0.0,
            },
            1.0,
        );
        // The odometry is a whole number of ticks, within one tick of the truth.
        let (truth, odom) = (plant.true_pose().x, plant.odom_pose().x);
        assert!((odom / tick - (odom / tick).round()).abs() < 1e-6, "{odom}");
        assert!((truth - odom).abs() < tick, "{truth} {odom}");
        // Limited at 1 m/s^2 at first, the lag after: below 0.5 m/s after 1 s, above 0.45.
        let v = plant.velocity().v;
        assert!(v < 0.5 && v > 0.45, "{v}");
    }

    #[test]
    fn latency_delays_and_the_timeout_stops_the_wheels() {
        let base = RealisticParams {
            cmd_latency: 0.1,
            cmd_timeout: 0.3,
            ..RealisticParams::default()
        };
        let mut plant = WheelPlant::new(Pose2::default(), exact(), base);
        plant.command(
            0,
            Twist {
                v: 0.4,
                vy: 0.0,
                w: 0.0,
            },
        );
        for t in 1..=100 {
            plant.advance(t * 1000);
        }
        assert_eq!(plant.velocity().v, 0.0, "still within the latency");
        for t in 101..=300 {
            plant.advance(t * 1000);
        }
        assert!((plant.velocity().v - 0.4).abs() < 1e-12);
        for t in 301..=500 {
            plant.advance(t * 1000);
        }
        assert_eq!(
            plant.velocity().v,
            0.0,
            "stopped 0.3 s after the command took effect"
        );
    }
}
