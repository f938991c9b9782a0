//! The realistic plant's fast stepping loop: the fine steps between the simulator's events
//! integrated on local copies of the state, the heading carried by small rotations.

use super::realistic::Limits;
use super::{LagFactor, RealisticParams, RealisticPlant, Samples, Twist, escaped, lag};
use crate::geom::{Bounds, Pose2};

/// The carried heading is computed exactly again after this many steps (1 s at 1 kHz), so its
/// rounding cannot build up over a run.
pub(super) const EXACT_HEADING_EVERY: u32 = 1000;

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
pub(super) struct Heading {
    cos: f64,
    sin: f64,
}

impl Heading {
    /// The heading `yaw` \[rad\], exactly.
    pub(super) fn of(yaw: f64) -> Self {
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
    pub(super) fn steps<const LATERAL: bool>(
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
                    self.odom_noise.v = p.odom_noise_lin * self.gaussian();
                    measured.v += self.odom_noise.v;
                }
                if p.odom_noise_ang > 0.0 {
                    self.odom_noise.w = p.odom_noise_ang * self.gaussian();
                    measured.w += self.odom_noise.w;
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

#[cfg(test)]
mod tests {
    use super::super::Plant;
    use super::*;
    use crate::trace::PlantSample;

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
}
