//! Third stage of the pipeline: the section interpolator of tracking_pid
//! (`path_interpolator.py`), reproduced exactly.
//!
//! Every pair of consecutive path poses is one section. Each section gets two independent
//! trapezoidal (or triangular) speed profiles, one for translation and one for yaw; the section
//! lasts as long as the slower one and the carrot stops at every pose. The timer ticks at `rate`
//! and starts at most one section per tick, so every pose costs up to one tick of standstill and
//! a zero-length section costs exactly one.

use crate::geom::{Pose2, Vector2, normalize_angle, wrap_floored};
use crate::rostime::{genpy_duration_ns, genpy_to_sec};

/// Interpolator settings (upstream `TargetVelocity.cfg` plus the node's private `~rate`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InterpConfig {
    /// Cruise speed of the carrot along a section [m/s]. Range [1e-9, 10].
    pub target_x_vel: f64,
    /// Acceleration and deceleration of the carrot [m/s^2]. Range [1e-9, 100].
    pub target_x_acc: f64,
    /// Cruise yaw rate of the carrot [rad/s]. Range [1e-9, 10].
    pub target_yaw_vel: f64,
    /// Yaw acceleration and deceleration [rad/s^2]. Range [1e-9, 100].
    pub target_yaw_acc: f64,
    /// The interpolator's timer rate \[Hz\] (upstream `~rate`): it publishes a carrot and may
    /// start a section on each tick.
    pub rate: f64,
}

impl Default for InterpConfig {
    /// Upstream's defaults.
    fn default() -> Self {
        Self {
            target_x_vel: 0.5,
            target_x_acc: 0.2,
            target_yaw_vel: 0.5,
            target_yaw_acc: 0.2,
            rate: 50.0,
        }
    }
}

/// One axis (translation or yaw) of a section: a trapezoid, or a triangle when the distance is
/// too short to reach the cruise speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisProfile {
    /// Distance to cover [m or rad], >= 0.
    pub distance: f64,
    /// Acceleration [m/s^2 or rad/s^2].
    pub acc: f64,
    /// Acceleration time \[s\].
    pub t_acc: f64,
    /// Distance covered while accelerating [m or rad].
    pub d_acc: f64,
    /// Cruise time \[s\].
    pub t_cruise: f64,
    /// Cruise distance [m or rad].
    pub d_cruise: f64,
    /// Peak speed [m/s or rad/s].
    pub v_peak: f64,
    /// Speed stored by the previous evaluation (upstream keeps it between calls; see
    /// [`AxisProfile::at`]).
    stored_speed: f64,
}

impl AxisProfile {
    /// The profile covering `distance` with cruise speed `vel` and acceleration `acc`, in
    /// upstream's operation order (which decides the last bit, and so the truncated
    /// nanoseconds): `d_acc = 0.5*a*(t*t)`, `d_cruise = L - d_acc - d_acc`.
    pub fn new(distance: f64, vel: f64, acc: f64) -> Self {
        let mut t_acc = vel / acc;
        let mut d_acc = 0.5 * acc * (t_acc * t_acc);
        let mut d_cruise = distance - d_acc - d_acc;
        let mut t_cruise = d_cruise / vel;
        let mut v_peak = vel;
        if t_cruise < 0.0 {
            // Triangle: accelerate over half the distance, then brake.
            d_acc = 0.5 * distance;
            t_acc = (2.0 * d_acc / acc).sqrt();
            v_peak = acc * t_acc;
            d_cruise = 0.0;
            t_cruise = 0.0;
        }
        Self {
            distance,
            acc,
            t_acc,
            d_acc,
            t_cruise,
            d_cruise,
            v_peak,
            stored_speed: 0.0,
        }
    }

    /// Duration of the profile \[s\]: `t_acc + t_cruise + t_acc`, as upstream sums it.
    pub fn duration(&self) -> f64 {
        self.t_acc + self.t_cruise + self.t_acc
    }

    /// Distance covered and speed at `t` seconds into the section.
    ///
    /// Reproduces upstream's quirk: in the cruise phase the distance grows with the speed
    /// stored by the *previous* call, so the first cruise tick is slightly short.
    pub fn at(&mut self, t: f64) -> (f64, f64) {
        let (s, w);
        if t < self.t_acc {
            let mut s_acc = 0.5 * self.acc * t * t;
            let mut w_acc = self.acc * t;
            if s_acc > self.d_acc {
                s_acc = self.d_acc;
                w_acc = self.v_peak;
            }
            (s, w) = (s_acc, w_acc);
        } else if t < self.t_acc + self.t_cruise {
            let s_cruise = self.d_acc + self.stored_speed * (t - self.t_acc);
            (s, w) = (s_cruise.min(self.d_acc + self.d_cruise), self.v_peak);
        } else if t < self.t_acc + self.t_cruise + self.t_acc {
            let tau = t - self.t_acc - self.t_cruise;
            let s_dec = self.d_acc + self.d_cruise + self.v_peak * tau - 0.5 * self.acc * tau * tau;
            let w_dec = self.v_peak - self.acc * tau;
            (s, w) = if s_dec > self.distance {
                (self.distance, 0.0)
            } else {
                (s_dec, w_dec)
            };
        } else {
            (s, w) = (self.distance, 0.0);
        }
        self.stored_speed = w;
        (s, w)
    }
}

/// One section: the motion from one path pose to the next.
#[derive(Clone, Debug, PartialEq)]
pub struct Section {
    /// Index of the pose pair in the path (section `i` runs from pose `i` to pose `i + 1`).
    pub index: usize,
    /// Start pose in the map frame; its yaw is what upstream reads back from the pose's
    /// quaternion [m, m, rad].
    pub world_from_start: Pose2,
    /// End pose in the map frame [m, m, rad].
    pub world_from_end: Pose2,
    /// Straight-line length \[m\].
    pub length: f64,
    /// Yaw change, wrapped into [-pi, pi) \[rad\].
    pub yaw_change: f64,
    /// Translation profile.
    pub translation: AxisProfile,
    /// Yaw profile.
    pub rotation: AxisProfile,
    /// Start time [ns of simulated time].
    pub start_ns: i64,
    /// Duration, truncated to whole nanoseconds as `rospy.Duration` \[ns\].
    pub duration_ns: i64,
}

impl Section {
    /// The section from `from` to `to` starting at `start_ns`.
    pub fn new(
        index: usize,
        world_from_start: Pose2,
        world_from_end: Pose2,
        start_ns: i64,
        cfg: &InterpConfig,
    ) -> Self {
        let (from, to) = (world_from_start, world_from_end);
        let dx = to.x - from.x;
        let dy = to.y - from.y;
        let length = (dx * dx + dy * dy).sqrt();
        let yaw_change = wrap_floored(to.yaw - from.yaw);
        let translation = AxisProfile::new(length, cfg.target_x_vel, cfg.target_x_acc);
        let rotation = AxisProfile::new(yaw_change.abs(), cfg.target_yaw_vel, cfg.target_yaw_acc);
        let duration = translation.duration().max(rotation.duration());
        Self {
            index,
            world_from_start,
            world_from_end,
            length,
            yaw_change,
            translation,
            rotation,
            start_ns,
            duration_ns: genpy_duration_ns(duration),
        }
    }

    /// End time \[ns\].
    pub fn end_ns(&self) -> i64 {
        self.start_ns.saturating_add(self.duration_ns)
    }

    /// Planned duration \[s\] (the truncated nanoseconds).
    pub fn duration_s(&self) -> f64 {
        self.duration_ns as f64 / 1e9
    }

    /// The carrot at simulated time `now_ns`: pose, speed along the section [m/s] and yaw
    /// rate [rad/s].
    pub fn interpolate(&mut self, now_ns: i64) -> (Pose2, f64, f64) {
        // `(current_time - section_start_time).to_sec()`.
        let t = genpy_to_sec(now_ns - self.start_ns);
        let (s_x, w_x) = self.translation.at(t);
        let (s_yaw, w_yaw) = self.rotation.at(t);
        let r_x = if self.length == 0.0 {
            1.0
        } else {
            s_x / self.length
        };
        let theta = self.yaw_change.abs();
        let r_yaw = if theta == 0.0 { 1.0 } else { s_yaw / theta };
        let (from, to) = (self.world_from_start, self.world_from_end);
        let world_from_carrot = Pose2::new(
            from.x + (to.x - from.x) * r_x,
            from.y + (to.y - from.y) * r_x,
            from.yaw + self.yaw_change * r_yaw,
        );
        (world_from_carrot, w_x, sign(self.yaw_change) * w_yaw)
    }
}

/// numpy's `sign`: -1, 0 or +1.
fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// A carrot published by the interpolator (upstream's `traj_point`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// Carrot pose in the map frame, yaw wrapped into (-pi, pi] as the controller reads it
    /// [m, m, rad].
    pub world_from_carrot: Pose2,
    /// Speed along the section (`velocity.linear.x`) [m/s].
    pub v: f64,
    /// Yaw rate (`velocity.angular.z`) [rad/s].
    pub w: f64,
    /// The carrot's velocity in the map frame: `v` along the section's direction (zero on a
    /// section without translation) \[m/s\]. Upstream publishes the speed only.
    pub velocity_in_world: Vector2<f64>,
    /// The set speed in force, `target_x_vel` \[m/s\].
    pub set_speed: f64,
    /// Publication time [us of simulated time].
    pub stamp_us: i64,
    /// Index of the section it belongs to.
    pub section: usize,
}

/// What one interpolator tick did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TickOutcome {
    /// A carrot was published.
    Published(Setpoint),
    /// The last section ended on this tick: `trajectory_finished` was published.
    Finished,
    /// Nothing was published (paused, finished earlier, or no path).
    Idle,
}

/// The interpolator node's state.
#[derive(Clone, Debug)]
pub struct Interpolator {
    cfg: InterpConfig,
    poses: Vec<Pose2>,
    next_pair: usize,
    current: Option<Section>,
    paused: bool,
    finished: bool,
    latest: Option<Setpoint>,
    /// The latest setpoint's yaw as interpolated, before the quaternion it is published as
    /// wraps it \[rad\].
    latest_yaw: f64,
    started: Vec<Section>,
}

impl Interpolator {
    /// An interpolator on `path`. Yaws are read back through a quaternion as upstream's node
    /// does (`euler_from_quaternion`), so 1.5*pi arrives as -pi/2.
    pub fn new(path: &[Pose2], cfg: InterpConfig) -> Self {
        let poses = path
            .iter()
            .map(|p| Pose2::new(p.x, p.y, crate::geom::yaw_through_quaternion(p.yaw)))
            .collect();
        Self {
            cfg,
            poses,
            next_pair: 0,
            current: None,
            paused: false,
            finished: false,
            latest: None,
            latest_yaw: 0.0,
            started: Vec::new(),
        }
    }

    /// Whether `trajectory_finished` has been published.
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// The section in progress, if any.
    pub fn current(&self) -> Option<&Section> {
        self.current.as_ref()
    }

    /// Sections started so far, in order (restarts from pause or re-tuning are not included).
    pub fn started_sections(&self) -> &[Section] {
        &self.started
    }

    /// The most recently published carrot.
    pub fn latest(&self) -> Option<&Setpoint> {
        self.latest.as_ref()
    }

    /// One timer tick at simulated time `now_us` (upstream `_update_target`).
    pub fn tick(&mut self, now_us: i64) -> TickOutcome {
        if self.finished || self.poses.is_empty() || self.paused {
            return TickOutcome::Idle;
        }
        let now_ns = now_us * 1000;
        let needs_section = match &self.current {
            None => true,
            // Strictly later: the next section starts on the first tick after the end time.
            Some(section) => now_ns > section.end_ns(),
        };
        if needs_section {
            if self.next_pair + 1 >= self.poses.len() {
                self.finished = true;
                self.current = None;
                return TickOutcome::Finished;
            }
            let i = self.next_pair;
            let section = Section::new(i, self.poses[i], self.poses[i + 1], now_ns, &self.cfg);
            self.started.push(section.clone());
            self.current = Some(section);
            self.next_pair += 1;
        }
        let Some(section) = self.current.as_mut() else {
            return TickOutcome::Idle;
        };
        let (carrot, v, w) = section.interpolate(now_ns);
        let (from, to) = (section.world_from_start, section.world_from_end);
        let velocity_in_world = if section.length > 0.0 {
            Vector2::new(to.x - from.x, to.y - from.y) * (v / section.length)
        } else {
            Vector2::zeros()
        };
        let setpoint = Setpoint {
            world_from_carrot: Pose2::new(carrot.x, carrot.y, normalize_angle(carrot.yaw)),
            v,
            w,
            velocity_in_world,
            set_speed: self.cfg.target_x_vel,
            stamp_us: now_us,
            section: section.index,
        };
        self.latest = Some(setpoint);
        self.latest_yaw = carrot.yaw;
        TickOutcome::Published(setpoint)
    }

    /// Pause (`true`) or resume (`false`) at `now_us`. Pausing freezes the carrot at once;
    /// resuming restarts the current section from the last published carrot, from standstill,
    /// as upstream does (resume time = now - one tick).
    pub fn set_paused(&mut self, paused: bool, now_us: i64, rate_hz: f64) {
        if paused == self.paused {
            return;
        }
        self.paused = paused;
        if !paused {
            // `rospy.Time.now() - rospy.Duration(1.0 / self._rate)`: genpy truncates.
            let resume_ns = now_us * 1000 - genpy_duration_ns(1.0 / rate_hz);
            self.continue_path(resume_ns);
        }
    }

    /// Apply new target speeds and accelerations. As upstream's reconfigure callback does, the
    /// current section restarts from the last published carrot, from standstill, with its start
    /// time set to that carrot's stamp.
    pub fn reconfigure(&mut self, cfg: InterpConfig) {
        self.cfg = cfg;
        if let Some(latest) = self.latest {
            self.continue_path(latest.stamp_us * 1000);
        }
    }

    fn continue_path(&mut self, start_ns: i64) {
        let (Some(section), Some(latest)) = (self.current.as_ref(), self.latest) else {
            return;
        };
        // The latest sub-goal is the published pose: its yaw is the interpolated one read back
        // through its quaternion (`euler_from_quaternion(quaternion_from_euler(0, 0, yaw))`),
        // wrapped into (-pi, pi] and rounded as tf.transformations rounds it.
        let world_from_start = Pose2::new(
            latest.world_from_carrot.x,
            latest.world_from_carrot.y,
            crate::geom::yaw_through_quaternion(self.latest_yaw),
        );
        self.current = Some(Section::new(
            section.index,
            world_from_start,
            section.world_from_end,
            start_ns,
            &self.cfg,
        ));
    }
}

/// The sections of `path` as the interpolator will build them (yaws read back through a
/// quaternion), each starting at t = 0; for the `plan` report and progress estimates.
pub fn schedule(path: &[Pose2], cfg: &InterpConfig) -> Vec<Section> {
    let poses: Vec<Pose2> = path
        .iter()
        .map(|p| Pose2::new(p.x, p.y, crate::geom::yaw_through_quaternion(p.yaw)))
        .collect();
    poses
        .windows(2)
        .enumerate()
        .map(|(i, w)| Section::new(i, w[0], w[1], 0, cfg))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn unit_cfg() -> InterpConfig {
        InterpConfig {
            target_x_vel: 1.0,
            target_x_acc: 1.0,
            target_yaw_vel: 1.0,
            target_yaw_acc: 1.0,
            ..InterpConfig::default()
        }
    }

    const TABLE_T: [f64; 7] = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0];
    const TABLE_S: [f64; 7] = [0.0, 0.125, 0.5, 1.0, 1.5, 1.875, 2.0];
    const TABLE_V: [f64; 7] = [0.0, 0.5, 1.0, 1.0, 1.0, 0.5, 0.0];

    fn secs(t: f64) -> i64 {
        (t * 1e9).round() as i64
    }

    #[test]
    fn translation_matches_upstream_time_table() {
        let mut s = Section::new(
            0,
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(2.0, 0.0, 0.0),
            0,
            &unit_cfg(),
        );
        for i in 0..7 {
            let (p, v, w) = s.interpolate(secs(TABLE_T[i]));
            assert!(
                (p.x - TABLE_S[i]).abs() < 1e-7,
                "t={} x={}",
                TABLE_T[i],
                p.x
            );
            assert!((v - TABLE_V[i]).abs() < 1e-7, "t={} v={}", TABLE_T[i], v);
            assert_eq!(w, 0.0);
        }
        assert_eq!(s.interpolate(0).0.x, 0.0);
    }

    #[test]
    fn rotations_match_upstream_time_table_with_signs() {
        for sign in [1.0, -1.0] {
            let mut s = Section::new(
                0,
                Pose2::new(0.0, 0.0, 0.0),
                Pose2::new(0.0, 0.0, 2.0 * sign),
                0,
                &unit_cfg(),
            );
            for i in 0..7 {
                let (p, v, w) = s.interpolate(secs(TABLE_T[i]));
                assert!((p.yaw - sign * TABLE_S[i]).abs() < 1e-7, "yaw {}", p.yaw);
                assert!((w - sign * TABLE_V[i]).abs() < 1e-7, "w {}", w);
                assert_eq!(v, 0.0);
            }
        }
    }

    fn seed_cfg() -> InterpConfig {
        InterpConfig {
            target_x_vel: 0.25,
            target_x_acc: 0.2,
            target_yaw_vel: 0.5,
            target_yaw_acc: 0.2,
            ..InterpConfig::default()
        }
    }

    fn duration_of(from: Pose2, to: Pose2, cfg: &InterpConfig) -> i64 {
        Section::new(0, from, to, 0, cfg).duration_ns
    }

    #[test]
    fn seed_log_rotation_durations_to_the_nanosecond() {
        let cfg = seed_cfg();
        let o = |yaw| Pose2::new(4.0, 4.0, yaw);
        let half_pi_f32 = (PI / 2.0) as f32 as f64;
        let pi_f32 = PI as f32 as f64;
        // Trapezoid: T = |dpsi|/w + w/a.
        assert_eq!(duration_of(o(0.0), o(half_pi_f32), &cfg), 5_641_592_741);
        assert_eq!(duration_of(o(PI / 4.0), o(pi_f32), &cfg), 7_212_389_155);
        // Triangle below w^2/a = 1.25 rad: T = 2 sqrt(|dpsi|/a).
        assert_eq!(duration_of(o(0.0), o(PI / 4.0), &cfg), 3_963_327_297);
    }

    #[test]
    fn seed_log_translation_durations_to_the_nanosecond() {
        let cfg = seed_cfg();
        let p = |x, y| Pose2::new(x, y, 0.0);
        assert_eq!(
            duration_of(p(4.125, 4.125), p(-24.625, 4.125), &cfg),
            116_250_000_000
        );
        // 0.25 m lane change: triangle, T = 2 sqrt(5 L).
        assert_eq!(
            duration_of(p(-24.625, 4.125), p(-24.625, 4.375), &cfg),
            2_236_067_977
        );
        // The start hop of half a tile diagonally.
        assert_eq!(
            duration_of(p(4.0, 4.0), p(4.125, 4.125), &cfg),
            1_880_301_546
        );
        // Trapezoid above 0.3125 m: T = 4 L + 1.25.
        assert_eq!(duration_of(p(0.0, 0.0), p(0.5, 0.0), &cfg), 3_250_000_000);
        assert_eq!(duration_of(p(0.0, 0.0), p(0.2, 0.0), &cfg), 2_000_000_000);
    }

    #[test]
    fn section_durations_follow_upstreams_operation_order() {
        // `0.5*a*(t*t)`, `L - d - d`, `t + tc + t`, then genpy's truncation (Python's values):
        // at 0.4 m/s and 0.2 m/s^2 a 5 m section lasts 14.499999999 s, not 14.5 s; 35 of the
        // 300 lengths on a 5 cm grid up to 15 m lose that nanosecond.
        let cfg = InterpConfig {
            target_x_vel: 0.4,
            target_x_acc: 0.2,
            ..InterpConfig::default()
        };
        let p = |x| Pose2::new(x, 0.0, 0.0);
        for (length, ns) in [
            (5.0, 14_499_999_999),
            (4.5, 13_249_999_999),
            (4.55, 13_374_999_999),
            (4.75, 13_874_999_999),
            (3.0, 9_500_000_000),
        ] {
            assert_eq!(duration_of(p(0.0), p(length), &cfg), ns, "{length} m");
        }
    }

    #[test]
    fn section_time_is_genpys_to_sec() {
        // 1.14 s into a section: genpy's `secs + nsecs / 1e9` is 1.1400000000000001, so the
        // accelerating carrot (0.5 m/s^2) is at 0.3249000000000001 m, not 0.32489999999999997.
        let cfg = InterpConfig {
            target_x_vel: 1.0,
            target_x_acc: 0.5,
            ..InterpConfig::default()
        };
        let mut s = Section::new(0, Pose2::default(), Pose2::new(10.0, 0.0, 0.0), 0, &cfg);
        let (carrot, _, _) = s.interpolate(1_140_000_000);
        assert_eq!(carrot.x, 0.3249000000000001);
    }

    #[test]
    fn resume_goes_back_one_tick_truncated_as_genpy_does() {
        // rospy.Duration(1.0 / 7) is 142857142 ns (rounding would give ...143).
        let mut interp = Interpolator::new(
            &[Pose2::new(0.0, 0.0, 0.0), Pose2::new(10.0, 0.0, 0.0)],
            InterpConfig::default(),
        );
        interp.tick(0);
        interp.tick(142_857);
        interp.set_paused(true, 200_000, 7.0);
        interp.set_paused(false, 1_000_000, 7.0);
        assert_eq!(
            interp.current().map(|s| s.start_ns),
            Some(1_000_000_000 - 142_857_142)
        );
    }

    #[test]
    fn section_lasts_as_long_as_the_slower_axis() {
        let cfg = InterpConfig {
            target_x_vel: 0.5,
            target_x_acc: 0.2,
            target_yaw_vel: 0.4,
            target_yaw_acc: 0.2,
            ..InterpConfig::default()
        };
        // FCPP test values: a 90 degree turn takes pi/2/0.4 + 2 s.
        let turn = duration_of(
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(0.0, 0.0, PI / 2.0),
            &cfg,
        );
        assert!((turn as f64 * 1e-9 - (PI / 2.0 / 0.4 + 2.0)).abs() < 1e-9);
        let both = duration_of(
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(0.1, 0.0, PI / 2.0),
            &cfg,
        );
        assert_eq!(both, turn);
    }

    #[test]
    fn cruise_phase_lags_one_tick_behind_as_upstream() {
        // The first cruise sample uses the speed stored at the last accelerating sample.
        let cfg = InterpConfig {
            target_x_vel: 0.5,
            target_x_acc: 0.2,
            ..Default::default()
        };
        let mut s = Section::new(0, Pose2::default(), Pose2::new(10.0, 0.0, 0.0), 0, &cfg);
        let t_acc = 2.5;
        let last_acc = secs(2.48);
        let first_cruise = secs(2.5 + 0.01);
        s.interpolate(last_acc);
        let (p, _, _) = s.interpolate(first_cruise);
        let ideal = 0.5 * 0.2 * t_acc * t_acc + 0.5 * 0.01;
        let quirk = 0.5 * 0.2 * t_acc * t_acc + 0.2 * 2.48 * 0.01;
        assert!((p.x - quirk).abs() < 1e-12, "{} vs {}", p.x, quirk);
        assert!((p.x - ideal).abs() > 1e-6);
    }

    fn run_ticks(interp: &mut Interpolator, ticks: usize) -> Vec<(i64, TickOutcome)> {
        (0..ticks)
            .map(|k| {
                let t = k as i64 * 20_000;
                (t, interp.tick(t))
            })
            .collect()
    }

    #[test]
    fn zero_length_sections_cost_one_tick_each() {
        let p = Pose2::new(1.0, 1.0, 0.0);
        let q = Pose2::new(1.0, 2.0, 0.0);
        let mut interp = Interpolator::new(&[p, p, p, q], InterpConfig::default());
        let out = run_ticks(&mut interp, 3);
        let sections: Vec<usize> = out
            .iter()
            .map(|(_, o)| match o {
                TickOutcome::Published(s) => s.section,
                _ => usize::MAX,
            })
            .collect();
        assert_eq!(sections, vec![0, 1, 2]);
        assert_eq!(interp.started_sections()[0].duration_ns, 0);
    }

    #[test]
    fn next_section_starts_on_first_tick_strictly_after_end() {
        // A 1 m section at 1 m/s, 1 m/s^2 lasts 2 s: ticks at 0..=2.0 s belong to it,
        // the tick at 2.02 s starts the next one.
        let mut interp = Interpolator::new(
            &[
                Pose2::new(0.0, 0.0, 0.0),
                Pose2::new(1.0, 0.0, 0.0),
                Pose2::new(2.0, 0.0, 0.0),
            ],
            unit_cfg(),
        );
        let out = run_ticks(&mut interp, 220);
        let first_of_second = out
            .iter()
            .find_map(|(t, o)| match o {
                TickOutcome::Published(s) if s.section == 1 => Some(*t),
                _ => None,
            })
            .unwrap();
        assert_eq!(first_of_second, 2_020_000);
        let finished = out
            .iter()
            .find_map(|(t, o)| (*o == TickOutcome::Finished).then_some(*t))
            .unwrap();
        assert_eq!(finished, 4_040_000);
        assert_eq!(interp.tick(5_000_000), TickOutcome::Idle);
    }

    #[test]
    fn pause_freezes_and_resume_restarts_from_standstill() {
        let cfg = InterpConfig::default();
        let mut interp = Interpolator::new(
            &[Pose2::new(0.0, 0.0, 0.0), Pose2::new(10.0, 0.0, 0.0)],
            cfg,
        );
        let mut last = None;
        for k in 0..=300 {
            if let TickOutcome::Published(s) = interp.tick(k * 20_000) {
                last = Some(s);
            }
        }
        let before = last.unwrap();
        assert!((before.v - 0.5).abs() < 1e-12, "cruising before the pause");
        interp.set_paused(true, 6_010_000, 50.0);
        assert_eq!(interp.tick(6_020_000), TickOutcome::Idle);
        interp.set_paused(false, 8_000_000, 50.0);
        let TickOutcome::Published(after) = interp.tick(8_000_000) else {
            panic!("resumed interpolator publishes");
        };
        // Resume time = now - 1/rate: one tick into a fresh profile from the frozen carrot.
        assert!(
            (after.world_from_carrot.x - (before.world_from_carrot.x + 0.5 * 0.2 * 0.02 * 0.02))
                .abs()
                < 1e-12
        );
        assert!((after.v - 0.2 * 0.02).abs() < 1e-12);
    }

    #[test]
    fn a_restarted_section_starts_from_the_yaw_read_back_through_its_quaternion() {
        // A quarter turn in place through pi, from 3 to 3 + pi/2 - 2 pi: the interpolated yaw
        // runs past pi.
        let end = 3.0 + std::f64::consts::FRAC_PI_2 - std::f64::consts::TAU;
        let path = [Pose2::new(1.0, 2.0, 3.0), Pose2::new(1.0, 2.0, end)];
        let mut interp = Interpolator::new(&path, InterpConfig::default());
        let (mut past_pi, mut rounded_apart) = (0, 0);
        for k in 0..200 {
            let TickOutcome::Published(s) = interp.tick(k * 20_000) else {
                continue;
            };
            let raw = interp.latest_yaw;
            assert_eq!(normalize_angle(raw), s.world_from_carrot.yaw);
            let mut restarted = interp.clone();
            restarted.reconfigure(InterpConfig::default());
            let start = restarted.current().unwrap().world_from_start;
            assert_eq!(
                start.yaw,
                crate::geom::yaw_through_quaternion(raw),
                "tick {k}"
            );
            past_pi += usize::from(raw > PI);
            rounded_apart += usize::from(start.yaw != normalize_angle(raw));
        }
        assert!(past_pi > 0, "the turn runs past pi");
        assert!(
            rounded_apart > 0,
            "the quaternion's rounding shows on some tick"
        );
    }

    #[test]
    fn reconfigure_restarts_section_from_the_carrot() {
        let mut interp = Interpolator::new(
            &[Pose2::new(0.0, 0.0, 0.0), Pose2::new(10.0, 0.0, 0.0)],
            InterpConfig::default(),
        );
        let mut last = None;
        for k in 0..=300 {
            if let TickOutcome::Published(s) = interp.tick(k * 20_000) {
                last = Some(s);
            }
        }
        let before = last.unwrap();
        interp.reconfigure(InterpConfig {
            target_x_vel: 1.0,
            ..InterpConfig::default()
        });
        let section = interp.current().unwrap();
        assert_eq!(section.start_ns, before.stamp_us * 1000);
        assert_eq!(section.world_from_start.x, before.world_from_carrot.x);
        let TickOutcome::Published(next) = interp.tick(301 * 20_000) else {
            panic!()
        };
        assert!(
            (next.v - 0.2 * 0.02).abs() < 1e-12,
            "restarted from standstill"
        );
    }

    #[test]
    fn half_turn_rotates_clockwise() {
        let mut s = Section::new(
            0,
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(0.0, 0.0, PI),
            0,
            &InterpConfig::default(),
        );
        assert_eq!(s.yaw_change, -PI);
        let (_, _, w) = s.interpolate(secs(1.0));
        assert!(w < 0.0);
    }
}
