//! Fourth stage of the pipeline: the tracking PID of nobleo tracking_pid (`controller.cpp`),
//! reproduced from its code (not its README).
//!
//! Three loops (longitudinal, lateral, angular) act on the error of a control point `l` ahead
//! of base_link. Each error goes through a second-order low-pass (a prewarped-bilinear
//! Butterworth), the P term uses the filtered error, the D term a separately filtered raw
//! backward difference, the I term the raw error. On a differential-drive robot the lateral loop
//! is computed but unused: the yaw rate is `sign(l)` times the angular loop, whose error is the
//! *bearing* from base_link to the goal point.
//!
//! Where each setting acts: the gains are read in [`TrackingPid::update`] (`kp` on the filtered
//! error, `ki` on the integral, `kd` on the filtered error rate); [`TrackingPid::reconfigure`] is
//! how a live change arrives (upstream's dynamic-reconfigure callback).

use crate::geom::{Isometry2, Point2, Pose2, Vector2, normalize_angle};

/// Clamp on each loop's summed effort (upstream hard-codes +-10).
pub const OUTPUT_LIMIT: f64 = 10.0;
/// Clamp on each integral (upstream's windup limit) [error * s].
pub const WINDUP_LIMIT: f64 = 1000.0;
/// Upstream's Butterworth constant (an approximation of sqrt(2)).
const BUTTERWORTH: f64 = 1.414;
/// Upstream's approximation of 2*pi in its (dead) cutoff formula, kept for fidelity.
#[allow(clippy::approx_constant)]
const TWO_PI_UPSTREAM: f64 = 6.2832;

/// Gains of one loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// Proportional gain on the filtered error [1/s]. Typical 0.5..4.
    pub kp: f64,
    /// Integral gain on the raw error integral [1/s^2]. Typical 0..0.5.
    pub ki: f64,
    /// Derivative gain on the filtered error rate \[dimensionless\]. Typical 0..1.
    pub kd: f64,
}

/// Settings of the tracking PID: upstream `Pid.cfg` plus the node's static parameters and
/// covtune's two documented extensions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidConfig {
    /// Distance of the control point ahead of base_link \[m\]. Default 0.5, range [-10, 10];
    /// negative tracks backwards.
    pub l: f64,
    /// Longitudinal gains. Defaults 1 / 0 / 0.
    pub long: Gains,
    /// Lateral gains (used on holonomic robots only). Defaults 1 / 0 / 0.3.
    pub lat: Gains,
    /// Angular gains. Defaults 1 / 0 / 0.3.
    pub ang: Gains,
    /// Include the P+I+D of each loop (long, lat, ang). Default all true.
    pub feedback: [bool; 3],
    /// Upstream's feedforward flags (long, lat, ang): accepted and without effect, because
    /// upstream's feedforward computation is commented out. Defaults true, true, false.
    pub feedforward: [bool; 3],
    /// Scale the forward command down with the angular error. Default false.
    pub coupling_ang_long: bool,
    /// Angular error below which the coupling does not scale \[rad\]. Default 0.06.
    pub dead_zone_yaw_error_cal: f64,
    /// Angular error at which the coupling scales the forward command to 0 \[rad\]. Default 0.25.
    pub max_yaw_error_cal: f64,
    /// Shift the goal by `l` along its heading so that base_link ends on the goal. Default false.
    pub track_base_link: bool,
    /// Output a lateral velocity from the lateral loop and no `sign(l)` on the yaw rate.
    pub holonomic_robot: bool,
    /// Extension: per-loop low-pass cutoff (long, lat, ang) \[Hz\]; `None` (a preset's -1) is
    /// upstream's c = 1, a cutoff at a quarter of the loop rate.
    pub cutoff_frequency: [Option<f64>; 3],
    /// Extension: add the carrot's speed and yaw rate to the efforts (upstream's feedforward
    /// is dead code). Default false.
    pub velocity_feedforward: bool,
}

impl Default for PidConfig {
    fn default() -> Self {
        Self {
            l: 0.5,
            long: Gains {
                kp: 1.0,
                ki: 0.0,
                kd: 0.0,
            },
            lat: Gains {
                kp: 1.0,
                ki: 0.0,
                kd: 0.3,
            },
            ang: Gains {
                kp: 1.0,
                ki: 0.0,
                kd: 0.3,
            },
            feedback: [true; 3],
            feedforward: [true, true, false],
            coupling_ang_long: false,
            dead_zone_yaw_error_cal: 0.06,
            max_yaw_error_cal: 0.25,
            track_base_link: false,
            holonomic_robot: false,
            cutoff_frequency: [None; 3],
            velocity_feedforward: false,
        }
    }
}

/// What the controller is given on one update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlInput {
    /// base_link pose in the map frame, as the controller sees it [m, m, rad].
    pub world_from_robot: Pose2,
    /// The setpoint (carrot) pose in the map frame [m, m, rad].
    pub world_from_goal: Pose2,
    /// The setpoint's velocity in the map frame \[m/s\]: its speed along its section, in the
    /// section's direction (read only by the feedforward extension).
    pub goal_velocity_in_world: Vector2<f64>,
    /// The setpoint's yaw rate \[rad/s\] (read only by the feedforward extension).
    pub goal_w: f64,
    /// Time since the previous update, as roscpp's `toSec()` gives it \[s\].
    pub dt: f64,
    /// The node's nominal loop period, `1 / loop_rate` \[s\] (read only by the cutoff
    /// extension).
    pub loop_period: f64,
}

/// Per-loop diagnostic terms, after their gains (what is summed).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LoopTerms {
    /// Raw error [m or rad].
    pub error: f64,
    /// Proportional term [m/s, or rad/s for the angular loop].
    pub p: f64,
    /// Integral term [m/s, or rad/s].
    pub i: f64,
    /// Derivative term [m/s, or rad/s].
    pub d: f64,
}

/// A velocity command and the controller's diagnostics (upstream's `PidDebug`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlOutput {
    /// Forward speed command [m/s].
    pub v: f64,
    /// Lateral speed command (holonomic only) [m/s].
    pub vy: f64,
    /// Yaw rate command [rad/s].
    pub w: f64,
    /// Longitudinal, lateral and angular terms.
    pub terms: [LoopTerms; 3],
    /// Coupling scale applied to the forward command, 0..=1.
    pub scale_long: f64,
    /// The robot's control point in the map frame \[m\].
    pub control_point_in_world: Point2<f64>,
    /// The point the control point is steered to, in the map frame \[m\].
    pub goal_point_in_world: Point2<f64>,
    /// Whether a used effort hit its clamp.
    pub saturated: bool,
}

/// Three-sample histories of one loop (index 0 newest), as upstream keeps them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct LoopState {
    error: [f64; 3],
    filtered_error: [f64; 3],
    error_deriv: [f64; 3],
    filtered_error_deriv: [f64; 3],
    integral: f64,
}

/// Upstream's second-order low-pass step: shifts the histories and returns the new output.
/// `c = 1/tan(pi f_c T)`; `c = 1` is a Butterworth at a quarter of the sample rate.
fn lowpass(raw: &mut [f64; 3], filtered: &mut [f64; 3], sample: f64, c: f64) -> f64 {
    raw[2] = raw[1];
    raw[1] = raw[0];
    raw[0] = sample;
    filtered[2] = filtered[1];
    filtered[1] = filtered[0];
    filtered[0] = (1.0 / (1.0 + c * c + BUTTERWORTH * c))
        * (raw[2] + 2.0 * raw[1] + raw[0]
            - (c * c - BUTTERWORTH * c + 1.0) * filtered[2]
            - (-2.0 * c * c + 2.0) * filtered[1]);
    filtered[0]
}

/// The filter constant for a cutoff, with upstream's formula and its clamp on the tangent.
pub fn filter_constant(cutoff_hz: Option<f64>, dt: f64) -> f64 {
    let Some(fc) = cutoff_hz else {
        return 1.0;
    };
    let mut tan_filt = (fc * TWO_PI_UPSTREAM * dt / 2.0).tan();
    // Upstream's order: a tangent of exactly 0 becomes -0.01.
    if tan_filt <= 0.0 && tan_filt > -0.01 {
        tan_filt = -0.01;
    }
    if (0.0..0.01).contains(&tan_filt) {
        tan_filt = 0.01;
    }
    1.0 / tan_filt
}

/// The frequency response of upstream's second-order low-pass (the controller's `lowpass`)
/// with filter constant `c` (from [`filter_constant`]) sampled every `dt` \[s\], at `f_hz`
/// \[Hz\]: the magnitude \[dB\] and the phase \[rad\], in (-pi, 0]. The filter is
/// `H(z) = (1 + 2 z^-1 + z^-2) / (a0 + a1 z^-1 + a2 z^-2)` with `a0 = 1 + c^2 + 1.414 c`,
/// `a1 = 2 - 2 c^2`, `a2 = 1 + c^2 - 1.414 c`: 0 dB at 0 Hz, -20 log10(1.414) = -3.01 dB and
/// -90 degrees where `tan(pi f dt) = 1 / c`, no output at all (-inf dB) at half the sample rate.
pub fn filter_response(c: f64, dt: f64, f_hz: f64) -> (f64, f64) {
    use nalgebra::Complex;
    let z1 = Complex::from_polar(1.0, -std::f64::consts::TAU * f_hz * dt);
    let z2 = z1 * z1;
    let (a0, a1, a2) = (
        1.0 + c * c + BUTTERWORTH * c,
        -2.0 * c * c + 2.0,
        c * c - BUTTERWORTH * c + 1.0,
    );
    let h = (1.0 + 2.0 * z1 + z2) / (a0 + a1 * z1 + a2 * z2);
    let phase = h.arg();
    (
        20.0 * h.norm().log10(),
        if phase > 0.0 {
            phase - std::f64::consts::TAU
        } else {
            phase
        },
    )
}

/// The tracking PID of nobleo tracking_pid.
#[derive(Clone, Debug)]
pub struct TrackingPid {
    cfg: PidConfig,
    loops: [LoopState; 3],
}

impl TrackingPid {
    /// A controller with `cfg`, as after upstream's start-up `configure()`.
    pub fn new(cfg: PidConfig) -> Self {
        Self {
            cfg,
            loops: [LoopState::default(); 3],
        }
    }

    /// The three integrals (long, lat, ang) [error * s].
    pub fn integrals(&self) -> [f64; 3] {
        [
            self.loops[0].integral,
            self.loops[1].integral,
            self.loops[2].integral,
        ]
    }
}

impl TrackingPid {
    /// One control update (upstream's `update`).
    pub fn update(&mut self, input: &ControlInput) -> ControlOutput {
        let cfg = &self.cfg;
        let l = cfg.l;
        let world_from_robot = input.world_from_robot.isometry();
        // The control point: the robot frame moved `l` forward.
        let ahead = Point2::new(l, 0.0);
        let control_point_in_world = world_from_robot * ahead;
        let goal_point_in_world = if cfg.track_base_link {
            input.world_from_goal.isometry() * ahead
        } else {
            input.world_from_goal.position()
        };

        // Upstream's `error = control_point.inverseTimes(goal)`: the goal point in the control
        // point's frame (tf subtracts the origins, then rotates, as nalgebra's inverse
        // transform does).
        let world_from_control_point =
            Isometry2::from_parts(control_point_in_world.into(), world_from_robot.rotation);
        let goal_in_control_point =
            world_from_control_point.inverse_transform_point(&goal_point_in_world);
        let (e_long, e_lat) = (goal_in_control_point.x, goal_in_control_point.y);
        // The angular error is the bearing from base_link (not the CP) to the goal point.
        let goal_in_robot = world_from_robot.inverse_transform_point(&goal_point_in_world);
        let mut bearing = goal_in_robot.y.atan2(goal_in_robot.x);
        if l < 0.0 {
            bearing = -(bearing + std::f64::consts::PI);
        }
        let e_ang = normalize_angle(bearing);

        let errors = [e_long, e_lat, e_ang];
        let gains = [cfg.long, cfg.lat, cfg.ang];
        let dt = input.dt;
        let mut terms = [LoopTerms::default(); 3];
        for k in 0..3 {
            let state = &mut self.loops[k];
            // Integral of the raw error, forward rectangle, always accumulating.
            state.integral = (state.integral + errors[k] * dt).clamp(-WINDUP_LIMIT, WINDUP_LIMIT);
            // The cutoff extension designs its filter for the nominal period: after an idle
            // period `dt` is the whole idle time, and `tan` of it could give `c` any sign or
            // size. (Upstream's own filter has c = 1 whatever the period.)
            let c = filter_constant(cfg.cutoff_frequency[k], input.loop_period);
            let filtered = lowpass(&mut state.error, &mut state.filtered_error, errors[k], c);
            let raw_deriv = (state.error[0] - state.error[1]) / dt;
            let filtered_deriv = lowpass(
                &mut state.error_deriv,
                &mut state.filtered_error_deriv,
                raw_deriv,
                c,
            );
            terms[k] = LoopTerms {
                error: errors[k],
                p: gains[k].kp * filtered,
                i: gains[k].ki * state.integral,
                d: gains[k].kd * filtered_deriv,
            };
        }

        let mut effort = [0.0; 3];
        for k in 0..3 {
            if cfg.feedback[k] {
                effort[k] += terms[k].p + terms[k].i + terms[k].d;
            }
            // Upstream adds its feedforward members here; they are never written and stay 0,
            // whatever `feedforward_*` says.
        }
        if cfg.velocity_feedforward {
            // Upstream's commented-out feedforward, revived: the target's velocity in the
            // control point's frame (the robot's axes), so that it pushes backwards when the
            // target moves behind the robot (l < 0) and sideways on a holonomic base.
            let velocity_in_robot = world_from_robot
                .rotation
                .inverse_transform_vector(&input.goal_velocity_in_world);
            effort[0] += velocity_in_robot.x;
            effort[1] += velocity_in_robot.y;
            // The base must turn at the target's yaw rate; a differential drive's output
            // multiplies the angular effort by sign(l), so the term carries sign(l) there.
            effort[2] += if cfg.holonomic_robot {
                input.goal_w
            } else {
                1f64.copysign(l) * input.goal_w
            };
        }
        let saturated = effort[0].abs() > OUTPUT_LIMIT
            || effort[2].abs() > OUTPUT_LIMIT
            || (cfg.holonomic_robot && effort[1].abs() > OUTPUT_LIMIT);
        let effort = effort.map(|u| u.clamp(-OUTPUT_LIMIT, OUTPUT_LIMIT));

        let scale_long = if cfg.coupling_ang_long {
            coupling_scale(e_ang, cfg.dead_zone_yaw_error_cal, cfg.max_yaw_error_cal)
        } else {
            1.0
        };

        let (v, vy, w) = if cfg.holonomic_robot {
            (scale_long * effort[0], effort[1], effort[2])
        } else {
            // copysign(1, l): +0.0 gives +1, -0.0 gives -1.
            (scale_long * effort[0], 0.0, 1f64.copysign(l) * effort[2])
        };
        ControlOutput {
            v,
            vy,
            w,
            terms,
            scale_long,
            control_point_in_world,
            goal_point_in_world,
            saturated,
        }
    }

    /// A live change of the settings, with upstream's dynamic-reconfigure semantics:
    /// `configure()` zeroes all filter histories and keeps the integrals.
    pub fn reconfigure(&mut self, cfg: &PidConfig) {
        self.cfg = *cfg;
        for state in &mut self.loops {
            *state = LoopState {
                integral: state.integral,
                ..LoopState::default()
            };
        }
    }
}

/// The angle-to-speed coupling: 1 up to the dead zone, falling linearly to 0 at
/// `max_yaw_error_cal`, on the raw angular error.
///
/// Upstream divides by `max - dead_zone`; when the two are equal that is a division by zero
/// (scale 0 or NaN). covtune guards it as a step at the dead zone.
pub fn coupling_scale(e_ang: f64, dead_zone: f64, max_error: f64) -> f64 {
    let span = max_error - dead_zone;
    if span == 0.0 {
        return if e_ang.abs() <= dead_zone { 1.0 } else { 0.0 };
    }
    let ratio = ((e_ang.abs() - dead_zone) / span).clamp(0.0, 1.0);
    1.0 - ratio
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_filter_passes_dc_halves_power_where_the_tangent_is_one_over_c_and_stops_nyquist() {
        // Upstream's fixed filter (c = 1) and cutoffs of 0.2 to 8 Hz at 20 and 50 Hz loops.
        let mut cases = vec![(1.0, 0.05), (1.0, 0.02)];
        for dt in [0.05, 0.02] {
            for fc in [0.2, 0.5, 1.0, 2.0, 4.0, 8.0] {
                cases.push((filter_constant(Some(fc), dt), dt));
            }
        }
        for (c, dt) in cases {
            let (dc_db, dc_phase) = filter_response(c, dt, 0.0);
            assert!(dc_db.abs() < 1e-12 && dc_phase.abs() < 1e-12, "{c} {dt}");
            // Analogue prototype 1 / (s^2 + 1.414 s + 1) at s = j: 1 / (1.414 j).
            let f_half = (1.0 / c).atan() / (std::f64::consts::PI * dt);
            let (db, phase) = filter_response(c, dt, f_half);
            assert!(
                (db + 20.0 * 1.414f64.log10()).abs() < 1e-9,
                "{c} {dt}: {db}"
            );
            assert!(
                (phase + std::f64::consts::FRAC_PI_2).abs() < 1e-9,
                "{c} {dt}"
            );
            let nyquist = 0.5 / dt;
            let (db, _) = filter_response(c, dt, nyquist * (1.0 - 1e-6));
            assert!(db < -200.0, "{c} {dt}: {db}");
            // From 0 Hz to Nyquist the phase falls to -pi and the magnitude falls too, but for
            // a rise at the lowest frequencies: 1.414 is a little less than sqrt(2), so
            // |H(j W)|^2 = 1 / (1 - (2 - 1.414^2) W^2 + W^4) exceeds 1 below W^2 = 0.000604,
            // by at most 1 / (1 - 0.000302^2) (1e-7 = 4e-7 dB).
            let mut last: (f64, f64) = (1.0, 1.0);
            for k in 1..1000 {
                let r = filter_response(c, dt, nyquist * f64::from(k) / 1000.0);
                assert!(r.0 < 4e-7 && r.0 < last.0.max(1e-6), "{c} {dt} {k}: {r:?}");
                assert!(
                    r.1 < last.1 && r.1 > -std::f64::consts::PI,
                    "{c} {dt} {k}: {r:?}"
                );
                last = r;
            }
        }
        // Upstream's fixed filter has its half-power point at a quarter of the loop rate.
        let (db, _) = filter_response(1.0, 0.05, 5.0);
        assert!((db + 3.0090).abs() < 1e-4, "{db}");
    }

    #[test]
    fn the_response_is_what_the_filter_steps_do_to_a_sine() {
        // A sine through `lowpass` itself: after the transient, its amplitude and phase are
        // the response's (periods of whole samples, averaged over whole periods).
        let dt = 0.05;
        for c in [
            1.0,
            filter_constant(Some(0.7), dt),
            filter_constant(Some(3.0), dt),
        ] {
            for samples_per_period in [8u32, 20, 40, 200] {
                let w = std::f64::consts::TAU / f64::from(samples_per_period);
                let (mut raw, mut filtered) = ([0.0; 3], [0.0; 3]);
                let out: Vec<f64> = (0..6000)
                    .map(|n| lowpass(&mut raw, &mut filtered, (w * f64::from(n)).sin(), c))
                    .collect();
                let tail = 4000u32..6000;
                let len = f64::from(tail.end - tail.start);
                let (mut in_phase, mut quadrature) = (0.0, 0.0);
                for n in tail {
                    let y = out[n as usize];
                    in_phase += 2.0 * y * (w * f64::from(n)).sin() / len;
                    quadrature += 2.0 * y * (w * f64::from(n)).cos() / len;
                }
                let f_hz = 1.0 / (f64::from(samples_per_period) * dt);
                let (db, phase) = filter_response(c, dt, f_hz);
                let gain = in_phase.hypot(quadrature);
                assert!(
                    (20.0 * gain.log10() - db).abs() < 1e-6,
                    "{c} {f_hz}: {gain} {db}"
                );
                let measured = quadrature.atan2(in_phase);
                let d = normalize_angle(measured - phase);
                assert!(d.abs() < 1e-6, "{c} {f_hz}: {measured} against {phase}");
            }
        }
    }

    const DT: f64 = 0.05;

    /// The gtest plant: explicit Euler with the heading from before the step.
    fn step(pose: &mut Pose2, out: &ControlOutput) {
        let (s, c) = pose.yaw.sin_cos();
        pose.x += (out.v * c - out.vy * s) * DT;
        pose.y += (out.v * s + out.vy * c) * DT;
        pose.yaw += out.w * DT;
    }

    fn input(world_from_robot: Pose2, world_from_goal: Pose2) -> ControlInput {
        ControlInput {
            world_from_robot,
            world_from_goal,
            goal_velocity_in_world: Vector2::zeros(),
            goal_w: 0.0,
            dt: DT,
            loop_period: DT,
        }
    }

    #[test]
    fn filter_step_response_at_c_one_matches_reference() {
        let expected = [
            0.292912, 0.878735, 1.121369, 1.020815, 0.979167, 0.996427, 1.003576, 1.000613,
            0.999386, 0.999895,
        ];
        let (mut raw, mut filtered) = ([0.0; 3], [0.0; 3]);
        for want in expected {
            let got = lowpass(&mut raw, &mut filtered, 1.0, 1.0);
            assert!((got - want).abs() < 1e-6, "{got} vs {want}");
        }
    }

    #[test]
    fn zero_output_on_the_goal_in_both_modes() {
        let robot = Pose2::new(1.0, 1.0, 0.0);
        let mut pid = TrackingPid::new(PidConfig::default());
        let out = pid.update(&input(robot, Pose2::new(1.5, 1.0, 0.0)));
        assert_eq!((out.v, out.vy, out.w), (0.0, 0.0, 0.0));

        let mut pid = TrackingPid::new(PidConfig {
            track_base_link: true,
            ..PidConfig::default()
        });
        let out = pid.update(&input(robot, Pose2::new(1.0, 1.0, 0.0)));
        assert_eq!((out.v, out.vy, out.w), (0.0, 0.0, 0.0));
    }

    #[test]
    fn carrot_tracking_converges_to_the_reference_pose() {
        let mut pid = TrackingPid::new(PidConfig::default());
        let mut robot = Pose2::new(0.0, 0.0, 0.0);
        let goal = Pose2::new(1.0, 1.0, 0.0);
        let mut out = ControlOutput::default();
        for _ in 0..1000 {
            out = pid.update(&input(robot, goal));
            step(&mut robot, &out);
        }
        assert!(out.terms[0].error.abs() <= 0.01 && out.terms[1].error.abs() <= 0.01);
        // Reference re-implementation: the robot ends at (0.7943, 0.5443, 1.1469).
        assert!((robot.x - 0.7943).abs() < 1e-4, "{robot:?}");
        assert!((robot.y - 0.5443).abs() < 1e-4, "{robot:?}");
        assert!((robot.yaw - 1.1469).abs() < 1e-4, "{robot:?}");
        assert!(out.terms[0].error.abs() < 1e-6 && out.terms[1].error.abs() < 1e-6);
    }

    #[test]
    fn base_link_tracking_converges_with_a_moving_goal() {
        let mut pid = TrackingPid::new(PidConfig {
            track_base_link: true,
            ..PidConfig::default()
        });
        let mut robot = Pose2::new(0.0, 0.0, 1.0);
        let mut goal = Pose2::new(1.0, 1.0, 0.0);
        for i in 0..1000 {
            let out = pid.update(&input(robot, goal));
            step(&mut robot, &out);
            if i < 500 {
                goal.x += out.v * DT;
            }
        }
        let (ex, ey) = (goal.x - robot.x, goal.y - robot.y);
        let (s, c) = robot.yaw.sin_cos();
        let (bx, by) = (c * ex + s * ey, -s * ex + c * ey);
        let yaw = normalize_angle(goal.yaw - robot.yaw);
        assert!(bx.abs() <= 0.01 && by.abs() <= 0.01 && yaw.abs() <= 1f64.to_radians());
        // Reference re-implementation: errors x 1.9e-11, y -3.9e-6, yaw 7.8e-6; goal x 35.33.
        assert!(bx.abs() < 1e-6, "{bx}");
        assert!((by + 3.9e-6).abs() < 1e-6, "{by}");
        assert!((yaw - 7.8e-6).abs() < 1e-6, "{yaw}");
        assert!((goal.x - 35.33).abs() < 0.01, "{}", goal.x);
    }

    #[test]
    fn reconfigure_resets_filters_but_keeps_integrals() {
        let mut pid = TrackingPid::new(PidConfig::default());
        let robot = Pose2::new(0.0, 0.0, 0.0);
        let goal = Pose2::new(2.0, 0.0, 0.0);
        pid.update(&input(robot, goal));
        let first = pid.update(&input(robot, goal));
        let integrals = pid.integrals();
        assert!(integrals[0] > 0.0);
        pid.reconfigure(&PidConfig::default());
        assert_eq!(pid.integrals(), integrals);
        let after = pid.update(&input(robot, goal));
        // P restarts from the filter's first sample (a dip), as right after start-up.
        assert!((after.terms[0].p - 1.5 / 3.414).abs() < 1e-9);
        assert!(after.terms[0].p < first.terms[0].p);
    }

    #[test]
    fn derivative_kick_after_start() {
        let mut pid = TrackingPid::new(PidConfig {
            long: Gains {
                kp: 2.0,
                ki: 0.0,
                kd: 0.5,
            },
            ..PidConfig::default()
        });
        // CP at 0.5, goal at 1.0: e_long = 0.5, raw derivative 10 m/s, first filtered 10/3.414.
        let out = pid.update(&input(Pose2::default(), Pose2::new(1.0, 0.0, 0.0)));
        assert!((out.terms[0].d - 0.5 * 10.0 / 3.414).abs() < 1e-9);
    }

    #[test]
    fn coupling_scales_between_dead_zone_and_max() {
        assert_eq!(coupling_scale(0.05, 0.06, 0.25), 1.0);
        assert_eq!(coupling_scale(-0.3, 0.06, 0.25), 0.0);
        assert!((coupling_scale(0.155, 0.06, 0.25) - 0.5).abs() < 1e-12);
        // Guarded: max == dead zone is a step, never NaN.
        assert_eq!(coupling_scale(0.1, 0.1, 0.1), 1.0);
        assert_eq!(coupling_scale(0.11, 0.1, 0.1), 0.0);
    }

    #[test]
    fn outputs_clamp_at_ten() {
        let mut pid = TrackingPid::new(PidConfig::default());
        let out = pid.update(&input(Pose2::default(), Pose2::new(100.0, 0.0, 0.0)));
        assert_eq!(out.v, OUTPUT_LIMIT);
        assert!(out.saturated);
    }

    #[test]
    fn negative_l_reverses_yaw_rate_sign_and_tracks_behind() {
        let mut pid = TrackingPid::new(PidConfig {
            l: -0.5,
            ..PidConfig::default()
        });
        // Goal behind-left of the robot: drive backwards, turn clockwise to swing the tail left.
        let out = pid.update(&input(Pose2::default(), Pose2::new(-1.0, 0.2, 0.0)));
        assert!(out.v < 0.0);
        assert!(out.terms[2].error > 0.0);
        assert!(out.w < 0.0);
    }

    #[test]
    fn feedforward_flags_have_no_effect_but_the_extension_does() {
        let inp = ControlInput {
            goal_velocity_in_world: Vector2::new(0.4, 0.0),
            goal_w: 0.2,
            ..input(Pose2::default(), Pose2::new(1.0, 0.0, 0.0))
        };
        let base = TrackingPid::new(PidConfig::default()).update(&inp);
        let flags = TrackingPid::new(PidConfig {
            feedforward: [true; 3],
            ..PidConfig::default()
        })
        .update(&inp);
        assert_eq!(base, flags);
        let ff = TrackingPid::new(PidConfig {
            velocity_feedforward: true,
            ..PidConfig::default()
        })
        .update(&inp);
        assert!((ff.v - base.v - 0.4).abs() < 1e-12);
        assert!((ff.w - base.w - 0.2).abs() < 1e-12);
    }

    /// The command with and without the feedforward extension, for `cfg`.
    fn feedforward_share(cfg: PidConfig, inp: &ControlInput) -> (f64, f64, f64) {
        let base = TrackingPid::new(cfg).update(inp);
        let ff = TrackingPid::new(PidConfig {
            velocity_feedforward: true,
            ..cfg
        })
        .update(inp);
        (ff.v - base.v, ff.vy - base.vy, ff.w - base.w)
    }

    #[test]
    fn feedforward_pushes_backwards_when_tracking_in_reverse() {
        // l < 0: the control point is behind the robot and the target moves along -x.
        let cfg = PidConfig {
            l: -0.5,
            ..PidConfig::default()
        };
        let inp = ControlInput {
            goal_velocity_in_world: Vector2::new(-0.4, 0.0),
            goal_w: 0.0,
            ..input(Pose2::default(), Pose2::new(-0.6, 0.0, 0.0))
        };
        let (dv, _, dw) = feedforward_share(cfg, &inp);
        assert!((dv + 0.4).abs() < 1e-12, "{dv}");
        assert_eq!(dw, 0.0);
    }

    #[test]
    fn feedforward_is_the_target_velocity_in_the_robot_axes() {
        // A robot facing +y, the target moving along +x of the map: for the robot that is
        // sideways to the right (-y), not forwards.
        let robot = Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let inp = ControlInput {
            goal_velocity_in_world: Vector2::new(0.3, 0.0),
            goal_w: 0.0,
            ..input(robot, Pose2::new(0.0, 0.5, std::f64::consts::FRAC_PI_2))
        };
        let holonomic = PidConfig {
            holonomic_robot: true,
            ..PidConfig::default()
        };
        let (dv, dvy, _) = feedforward_share(holonomic, &inp);
        assert!(dv.abs() < 1e-12, "{dv}");
        assert!((dvy + 0.3).abs() < 1e-12, "{dvy}");
    }

    #[test]
    fn feedforward_yaw_rate_is_the_target_yaw_rate_in_every_mode() {
        for (l, holonomic) in [(0.5, false), (-0.5, false), (0.5, true), (-0.5, true)] {
            let cfg = PidConfig {
                l,
                holonomic_robot: holonomic,
                ..PidConfig::default()
            };
            let inp = ControlInput {
                goal_w: 0.2,
                ..input(Pose2::default(), Pose2::new(l, 0.0, 0.0))
            };
            let (_, _, dw) = feedforward_share(cfg, &inp);
            assert!(
                (dw - 0.2).abs() < 1e-12,
                "l = {l}, holonomic {holonomic}: {dw}"
            );
        }
    }

    #[test]
    fn the_cutoff_extension_filters_with_the_nominal_period_after_an_idle_time() {
        // The first update after 2 s idle: the filtered (P) term is what it is after a normal
        // 50 ms period; only the integral and the derivative see the long dt.
        let cfg = PidConfig {
            cutoff_frequency: [Some(3.0), Some(3.0), Some(3.0)],
            ..PidConfig::default()
        };
        let goal = Pose2::new(1.2, 0.3, 0.0);
        let nominal = TrackingPid::new(cfg).update(&input(Pose2::default(), goal));
        let after_idle = TrackingPid::new(cfg).update(&ControlInput {
            dt: 2.0,
            ..input(Pose2::default(), goal)
        });
        for k in 0..3 {
            assert_eq!(after_idle.terms[k].p, nominal.terms[k].p, "loop {k}");
        }
        assert_ne!(after_idle.terms[2].d, nominal.terms[2].d);
    }

    #[test]
    fn cutoff_extension_changes_the_filter_constant() {
        assert_eq!(filter_constant(None, 0.05), 1.0);
        // A quarter of the 20 Hz rate gives c close to 1 (upstream's 2*pi is 6.2832).
        assert!((filter_constant(Some(5.0), 0.05) - 1.0).abs() < 1e-4);
        assert!(filter_constant(Some(1.0), 0.05) > 6.0);
        // The tangent clamp keeps c finite for a tiny cutoff.
        assert!((filter_constant(Some(1e-6), 0.05) - 100.0).abs() < 1e-9);
    }
}
