//! The wiring of the pipeline: a fixed-step scheduler on an integer microsecond clock.
//!
//! At every instant that is a multiple of the base step, in this order:
//! 1. the plant integrates up to the instant (realistic plant, `plant_rate`; the steps between
//!    the instants at which anything else is due in one call);
//! 2. the plant's state is sampled for the trace (every 10 ms);
//! 3. pose feedback is sampled (`feedback_rate`) and delivered after `feedback_latency`;
//! 4. the interpolator ticks (`rate`, 50 Hz);
//! 5. the controller node ticks (`loop_rate`, 20 Hz): it updates with the setpoint it took in
//!    on its previous tick, publishes the command to the plant, then takes in the newest
//!    setpoint (upstream's `spinOnce()` after the update).
//!
//! The run stops when the interpolator has finished, the controller has gone idle
//! (`controller_timeout` after the last setpoint) and the plant is at rest, or at `max_time`.
//!
//! With a path tracker (`controller.kind` other than tracking_pid, see [`crate::track`]) the
//! interpolator does not run: on every controller tick the tracker takes the newest pose
//! feedback and the base's measured velocity and commands the plant, and the goal checker
//! decides when the path is done (a zero command is sent then, as Nav2's controller server
//! does); the run stops once the plant is at rest after that. The trace gets the same records:
//! a tick per command (the look-ahead point or motion target as its goal, the PID's terms not
//! applicable), a carrot sample per tick (the target, the regulated speed, the tracker's set
//! speed) and the path's sections, each started when the tracker's pruned plan reaches it.
//!
//! The scheduler knows the stages by their types only; [`crate::setup`] builds a [`Scenario`]
//! from a preset.

use std::collections::VecDeque;
use std::sync::Arc;

use crate::control::{ControlInput, PidConfig, TrackingPid};
use crate::costmap::Costmap;
pub use crate::geom::Bounds;
use crate::geom::{Pose2, normalize_angle};
use crate::interp::{InterpConfig, Interpolator, Setpoint, TickOutcome};
use crate::robot::{Plant, PlantConfig, Samples, Twist};
use crate::rostime::roscpp_to_sec;
use crate::trace::{
    CarrotSample, Divergence, MPPI_POINT_STEP, MPPI_ROLLOUTS, MPPI_ROLLOUTS_EVERY, MppiCycle,
    SectionRecord, TickRecord, Trace,
};
use crate::track::mppi::Mppi;
use crate::track::mppi::critics::CRITICS;
use crate::track::{
    ControllerKind, GoalChecker, MIN_VELOCITY_THRESHOLD, PathTracker, ProgressChecker,
    TrackerConfig, TrackerInput, TrackerOutput, TrackerWorld, thresholded,
};

/// The scheduler's own settings (`[sim]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimConfig {
    /// The run stops at this simulated time \[s\].
    pub max_time: f64,
    /// Plant integration rate \[Hz\], >= 1000.
    pub plant_rate: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            max_time: 7200.0,
            plant_rate: 1000.0,
        }
    }
}

/// The controller node's settings (upstream's `controller_node.cpp`; for a path tracker,
/// Nav2's controller server).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NodeConfig {
    /// Controller loop rate \[Hz\] (upstream `loop_rate`; Nav2's `controller_frequency`).
    pub loop_rate: f64,
    /// tracking_pid's node goes idle when its setpoint is older than this \[s\] (a `Pid.cfg`
    /// parameter: its change reconfigures the controller as any other does).
    pub controller_timeout: f64,
}

impl Default for NodeConfig {
    fn default() -> Self {
        Self {
            loop_rate: 20.0,
            controller_timeout: 0.2,
        }
    }
}

/// `[controller]`: which controller drives the robot, its node, and tracking_pid's settings.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControllerConfig {
    /// `controller.kind`: tracking_pid or one of the path trackers.
    pub kind: ControllerKind,
    /// The node: its loop rate and tracking_pid's timeout.
    pub node: NodeConfig,
    /// tracking_pid's controller (its `Pid.cfg` and static parameters).
    pub pid: PidConfig,
}

/// Every stage's settings: what a run wires (all but the map and the planner).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunConfig {
    /// `[interpolator]`.
    pub interp: InterpConfig,
    /// `[controller]`.
    pub controller: ControllerConfig,
    /// `[regulated_pure_pursuit]`, `[pure_pursuit]`, `[graceful]`, `[mppi]`, `[goal_checker]`,
    /// `[progress_checker]`.
    pub trackers: TrackerConfig,
    /// `[robot]`: the plant and its pose feedback.
    pub plant: PlantConfig,
    /// `[sim]`.
    pub sim: SimConfig,
}

/// Everything a run needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// The path; the robot starts on its first pose.
    pub path: Vec<Pose2>,
    /// The stages' settings.
    pub run: RunConfig,
    /// The map's extent: a robot that leaves it has diverged. `None`: no bound.
    pub bounds: Option<Bounds>,
    /// The map's costmap, for the path trackers that read one
    /// ([`ControllerKind::reads_costmap`]); shared, not copied, between the runs of a setup.
    /// `None`: MPPI on an obstacle-free costmap around the path, RPP without its cost
    /// regulation and collision detection.
    pub costmap: Option<Arc<Costmap>>,
}

/// A robot farther than this from every segment of its path has diverged \[m\].
pub const DIVERGED_DISTANCE_M: f64 = 5.0;

/// How often the distance to the path is checked \[us\].
const STRAY_CHECK_US: i64 = 1_000_000;

/// Distance from (`x`, `y`) to the nearest segment of `path` \[m\] (to its only pose if it has
/// one; infinite if it has none).
fn distance_to_path(path: &[Pose2], x: f64, y: f64) -> f64 {
    if let [only] = path {
        return (only.x - x).hypot(only.y - y);
    }
    path.windows(2)
        .map(|w| squared_distance_to_segment(w[0], w[1], x, y))
        .fold(f64::INFINITY, f64::min)
        .sqrt()
}

/// The squared distance from (`x`, `y`) to the segment from `a` to `b` \[m^2\].
fn squared_distance_to_segment(a: Pose2, b: Pose2, x: f64, y: f64) -> f64 {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((x - a.x) * dx + (y - a.y) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a.x + t * dx - x).powi(2) + (a.y + t * dy - y).powi(2)
}

/// Whether [`distance_to_path`] is more than `limit` \[m\]: whether no segment lies within
/// `limit` (the square root of the smallest squared distance is the smallest square root).
/// The segments are tried from `*near`, the one found within `limit` the time before, which
/// the robot has seldom left, and `*near` is set to the one found.
fn farther_than(path: &[Pose2], near: &mut usize, x: f64, y: f64, limit: f64) -> bool {
    if path.len() < 2 {
        return distance_to_path(path, x, y) > limit;
    }
    let segments = path.len() - 1;
    let start = (*near).min(segments - 1);
    let found = (start..segments)
        .chain(0..start)
        .find(|&k| squared_distance_to_segment(path[k], path[k + 1], x, y).sqrt() <= limit);
    match found {
        Some(k) => {
            *near = k;
            false
        }
        None => true,
    }
}

/// Period of a rate on the microsecond clock (at least 1 us): exact for a preset's rates, which
/// the preset refuses unless their period is a whole number of microseconds.
fn period_us(rate_hz: f64) -> i64 {
    ((1e6 / rate_hz).round() as i64).max(1)
}

fn gcd(a: i64, b: i64) -> i64 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// The smallest multiple of `step` at or after `t` (`step` > 0, `t` >= 0).
fn round_up(t: i64, step: i64) -> i64 {
    t.saturating_add(step - 1) / step * step
}

const TRACE_PERIOD_US: i64 = 10_000;
/// Below this the plant counts as at rest [m/s, rad/s].
const REST_SPEED: f64 = 1e-3;

/// An empty trace with room for a run that keeps to its plan: the path's planned duration,
/// with a quarter and 30 s to spare, up to `max_time`, at the trace's rates (a carrot per
/// interpolator tick, `interp_us` \[us\], 0 for a path tracker, whose carrot comes with each
/// controller tick, `loop_us`). The stepping loop then never grows (and copies) the trace's
/// vectors; a longer run grows them as any vector grows.
fn reserved_trace(scenario: &Scenario, interp_us: i64, loop_us: i64) -> Trace {
    let run = &scenario.run;
    let tick_s = 1.0 / run.interp.rate;
    let planned_s: f64 = crate::interp::schedule(&scenario.path, &run.interp)
        .iter()
        .map(|s| s.duration_s() + tick_s)
        .sum();
    let expected_us = ((planned_s * 1.25 + 30.0).min(run.sim.max_time) * 1e6).max(0.0);
    // Room for at most 8 h: beyond that a vector grows as it needs.
    let count = |period_us: i64| (expected_us.min(28_800e6) / period_us.max(1) as f64) as usize + 2;
    let carrot_us = if interp_us > 0 { interp_us } else { loop_us };
    Trace {
        ticks: Vec::with_capacity(count(loop_us)),
        plant: Vec::with_capacity(count(TRACE_PERIOD_US)),
        carrot: Vec::with_capacity(count(carrot_us)),
        sections: Vec::with_capacity(scenario.path.len()),
        ..Trace::default()
    }
}

/// The controller node around the controller (upstream `controller_node.cpp`).
#[derive(Clone, Debug, Default)]
struct Node {
    waiting: bool,
    prev_time_us: Option<i64>,
    held: Option<Setpoint>,
}

/// A periodic event on the microsecond clock: due at 0, `period`, 2 `period`, ... (the base step
/// divides every period, so each multiple is stepped on).
#[derive(Clone, Copy, Debug)]
struct Every {
    period: i64,
    next: i64,
}

impl Every {
    fn new(period: i64) -> Self {
        Self { period, next: 0 }
    }

    /// Whether the event is due at `t` (`t % period == 0`); moves on to the next one if so.
    fn due(&mut self, t: i64) -> bool {
        if t == self.next {
            self.next += self.period;
            true
        } else {
            false
        }
    }
}

/// What drives the robot: tracking_pid behind its interpolator and node, or a path tracker
/// with Nav2's checkers. Only the parts of the chosen one exist. (One per run: the PID's
/// state, read on every tick, stays inline rather than boxed.)
#[allow(clippy::large_enum_variant)]
enum Drive {
    /// tracking_pid on the interpolator's timed carrot.
    Pid(PidDrive),
    /// A path tracker on the whole plan.
    Tracker(TrackerDrive),
}

/// tracking_pid's stages: the interpolator (its timer), the controller node and the controller.
struct PidDrive {
    interp: Interpolator,
    interp_due: Every,
    node: Node,
    pid: TrackingPid,
    /// How many of the interpolator's started sections the trace has.
    sections_logged: usize,
}

/// A path tracker and Nav2's goal and progress checkers around it.
struct TrackerDrive {
    tracker: Box<dyn PathTracker>,
    goal_checker: GoalChecker,
    progress_checker: ProgressChecker,
    /// The goal checker has passed: the tracker has stopped.
    done: bool,
    /// The next path section the tracker has not reached.
    next_section: usize,
}

/// One odometry message as the controller receives it: the base's pose and twist, sampled
/// together (mobile_robot_simulator publishes TF and `/odom` from one message) and delivered
/// together, `feedback_latency` after the sample.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Odometry {
    /// The pose the base reports ([`Plant::odom_pose`]) [m, m, rad].
    pose: Pose2,
    /// The twist the base reports ([`Plant::odom_twist`]).
    twist: Twist,
}

/// A running simulation.
pub struct Sim {
    scenario: Scenario,
    now_us: i64,
    next_us: i64,
    base_us: i64,
    loop_us: i64,
    /// When the plant, trace, feedback and controller are due.
    plant_due: Every,
    trace_due: Every,
    feedback_due: Every,
    loop_due: Every,
    /// The check for a robot that strayed from its path, and the path's segment (its first
    /// pose's index) the last check found near the robot.
    stray_due: Every,
    near_segment: usize,
    feedback_delay_us: i64,
    max_us: i64,
    /// `max_us` on the base step's grid (rounded up).
    max_on_grid_us: i64,
    drive: Drive,
    plant: Box<dyn Plant>,
    /// Odometry on its way to the node: the instant it arrives (on the base step's grid) and
    /// what it reports.
    feedback_queue: VecDeque<(i64, Odometry)>,
    /// The newest odometry that has arrived.
    feedback: Option<Odometry>,
    trace: Trace,
    done: bool,
}

impl Sim {
    /// A simulation at t = 0 with the robot on the path's first pose.
    pub fn new(scenario: Scenario) -> Self {
        let run = scenario.run;
        let start = scenario.path.first().copied().unwrap_or_default();
        let plant = run.plant.build(start);
        let interp_us = period_us(run.interp.rate);
        let loop_us = period_us(run.controller.node.loop_rate);
        let feedback_us = period_us(run.plant.feedback.rate);
        let plant_us = period_us(run.sim.plant_rate);
        let world = TrackerWorld {
            costmap: scenario.costmap.clone(),
            // Nav2's controllers use the nominal period (`1 / controller_frequency`).
            period_s: roscpp_to_sec(loop_us * 1000),
        };
        let kind = run.controller.kind;
        let drive = match crate::track::build(kind, &scenario.path, &run.trackers, &world) {
            Some(tracker) => Drive::Tracker(TrackerDrive {
                tracker,
                goal_checker: GoalChecker::default(),
                progress_checker: ProgressChecker::default(),
                done: false,
                next_section: 0,
            }),
            None => Drive::Pid(PidDrive {
                interp: Interpolator::new(&scenario.path, run.interp),
                interp_due: Every::new(interp_us),
                node: Node {
                    // Upstream's node always starts waiting for a setpoint.
                    waiting: true,
                    ..Node::default()
                },
                pid: TrackingPid::new(run.controller.pid),
                sections_logged: 0,
            }),
        };
        // The base step divides every period that runs (the interpolator's with tracking_pid).
        let interp_period = match drive {
            Drive::Pid(_) => interp_us,
            Drive::Tracker(_) => 0,
        };
        let base_us = [
            interp_period,
            loop_us,
            feedback_us,
            plant_us,
            TRACE_PERIOD_US,
        ]
        .into_iter()
        .fold(0, gcd);
        let max_us = (run.sim.max_time * 1e6).round() as i64;
        let trace = reserved_trace(&scenario, interp_period, loop_us);
        Self {
            drive,
            plant,
            now_us: 0,
            next_us: 0,
            base_us,
            loop_us,
            plant_due: Every::new(plant_us),
            trace_due: Every::new(TRACE_PERIOD_US),
            feedback_due: Every::new(feedback_us),
            loop_due: Every::new(loop_us),
            stray_due: Every::new(STRAY_CHECK_US),
            near_segment: 0,
            feedback_delay_us: (run.plant.feedback.latency * 1e6).round() as i64,
            max_us,
            max_on_grid_us: round_up(max_us, base_us),
            feedback_queue: VecDeque::new(),
            feedback: None,
            trace,
            done: false,
            scenario,
        }
    }

    /// Simulated time \[us\].
    pub fn now_us(&self) -> i64 {
        self.now_us
    }

    /// Whether the run has stopped (finished and settled, or `max_time`).
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// The scenario the run was built from, with live changes applied.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The trace so far.
    pub fn trace(&self) -> &Trace {
        &self.trace
    }

    /// The finished trace.
    pub fn into_trace(self) -> Trace {
        self.trace
    }

    /// The plant's true pose now [m, m, rad].
    pub fn true_pose(&self) -> Pose2 {
        self.plant.true_pose()
    }

    /// Applies a live change of the stages' settings at the next tick, each stage as upstream
    /// applies its own: new interpolator speeds restart the current section from the carrot,
    /// from standstill (upstream's reconfigure); a change of tracking_pid's `Pid.cfg` (its
    /// gains, switches, cutoffs and `controller_timeout`) is upstream's dynamic-reconfigure
    /// callback, `configure()` (filter histories reset, integrals kept) and the new timeout;
    /// new path-tracker and checker settings are Nav2's dynamic parameters (the pruned plan and
    /// the trackers' latches kept). A change of a setting that restarts a run (the schema's
    /// `Apply::Restart`: rates, the plant, the controller's kind, ...) is the caller's to make
    /// by building a new `Sim`; here it is recorded in [`Sim::scenario`] but not acted on.
    pub fn reconfigure(&mut self, run: &RunConfig) {
        let old = self.scenario.run;
        self.scenario.run = *run;
        match &mut self.drive {
            Drive::Pid(d) => {
                if run.interp != old.interp {
                    d.interp.reconfigure(run.interp);
                }
                let pid_cfg =
                    |r: &RunConfig| (r.controller.pid, r.controller.node.controller_timeout);
                if pid_cfg(run) != pid_cfg(&old) {
                    d.pid.reconfigure(&run.controller.pid);
                }
            }
            Drive::Tracker(d) => {
                if run.trackers != old.trackers {
                    d.tracker.reconfigure(&run.trackers.wired());
                }
            }
        }
    }

    /// Pause or resume the interpolator (upstream's `pause` topic; a path tracker has none).
    pub fn set_paused(&mut self, paused: bool) {
        if let Drive::Pid(d) = &mut self.drive {
            d.interp
                .set_paused(paused, self.now_us, self.scenario.run.interp.rate);
        }
    }

    /// Advance to the next instant at which anything but the plant is due (feedback, an
    /// interpolator or controller tick, a stray check, the end), the plant's fine steps up to
    /// it included. Returns false once the run has stopped.
    ///
    /// Between those instants nothing but the plant changes, so its steps there are integrated
    /// in one call ([`Plant::advance_steps`]), which also records the trace's plant samples
    /// that fall between its steps (the state after the last step at or before each sample's
    /// time, as if the run had stopped there); once the run can settle (the path done and the
    /// controller idle) every plant step is an instant of its own, since the run stops at the
    /// first step at rest.
    pub fn step(&mut self) -> bool {
        if self.done {
            return false;
        }
        let t = self.next_instant();
        self.now_us = t;
        self.next_us = t + self.base_us;
        let stray_check = self.stray_due.due(t);
        if self.plant_due.next <= t {
            let period = self.plant_due.period;
            // The last plant step by `t` (`t` itself when the plant steps on every instant).
            let last = if period == self.base_us {
                t
            } else {
                t - (t - self.plant_due.next) % period
            };
            // The plant takes the trace's samples between its steps.
            let mut samples = self.take_samples();
            let escaped = self.plant.advance_steps(
                self.plant_due.next,
                period,
                last,
                self.scenario.bounds.as_ref(),
                &mut samples,
            );
            self.put_samples(samples);
            self.plant_due.next = last + period;
            let check = match escaped {
                Some(at) => Some(at),
                None => (last == t && stray_check).then_some(t),
            };
            if let Some(at) = check
                && let Some(reason) = self.divergence(at)
            {
                self.now_us = at;
                self.done = true;
                self.trace.end_s = at as f64 / 1e6;
                self.trace.diverged = Some(Divergence {
                    t_s: self.trace.end_s,
                    reason,
                });
                return false;
            }
        }
        // The samples due by now that no later step has taken.
        if self.trace_due.next <= t {
            let mut samples = self.take_samples();
            let (pose, velocity) = (self.plant.true_pose(), self.plant.velocity());
            samples.record_before(t + 1, pose, velocity, self.plant.at_limit());
            self.put_samples(samples);
        }
        if self.feedback_due.due(t) {
            // It acts at the first instant at or after its arrival.
            let arrival = round_up(t + self.feedback_delay_us, self.base_us);
            let odometry = Odometry {
                pose: self.plant.odom_pose(),
                twist: self.plant.odom_twist(),
            };
            self.feedback_queue.push_back((arrival, odometry));
        }
        while let Some(&(at, odometry)) = self.feedback_queue.front() {
            if at > t {
                break;
            }
            self.feedback = Some(odometry);
            self.feedback_queue.pop_front();
        }
        if let Drive::Pid(d) = &mut self.drive
            && d.interp_due.due(t)
        {
            self.interp_tick(t);
        }
        if self.loop_due.due(t) {
            match self.drive {
                Drive::Tracker(_) => {
                    self.tracker_tick(t);
                    if self.done {
                        return false;
                    }
                }
                Drive::Pid(_) => self.controller_tick(t),
            }
        }
        let settled = self.can_settle() && self.at_rest();
        if settled || t >= self.max_us {
            self.done = true;
            self.trace.end_s = t as f64 / 1e6;
            self.trace.completed = settled;
        }
        !self.done
    }

    /// Run until the next controller tick that produced a command (or the end).
    pub fn step_controller_tick(&mut self) {
        let n = self.trace.ticks.len();
        while self.step() && self.trace.ticks.len() == n {}
    }

    /// Run to the end, reporting progress (simulated time \[s\]) every simulated second.
    pub fn run(&mut self, progress: &mut dyn FnMut(f64)) {
        let mut next_report = 1_000_000;
        while self.step() {
            if self.now_us >= next_report {
                progress(self.now_us as f64 / 1e6);
                next_report += 1_000_000;
            }
        }
    }

    /// Why the run must stop now, if it must: a non-finite state, a robot off the map, or one
    /// farther than [`DIVERGED_DISTANCE_M`] from its path (checked every second).
    fn divergence(&mut self, t: i64) -> Option<String> {
        let p = self.plant.true_pose();
        let v = self.plant.velocity();
        let finite = [p.x, p.y, p.yaw, v.v, v.vy, v.w]
            .iter()
            .all(|c| c.is_finite());
        if !finite {
            return Some(format!(
                "the robot's state is not finite: pose ({}, {}, {}), velocity ({}, {}, {})",
                p.x, p.y, p.yaw, v.v, v.vy, v.w
            ));
        }
        if let Some(b) = self.scenario.bounds
            && !b.contains(p.x, p.y)
        {
            return Some(format!(
                "the robot left the map at ({:.3}, {:.3}) m (map x {}..{} m, y {}..{} m)",
                p.x, p.y, b.min_x, b.max_x, b.min_y, b.max_y
            ));
        }
        if t % STRAY_CHECK_US == 0 {
            let path = &self.scenario.path;
            if farther_than(path, &mut self.near_segment, p.x, p.y, DIVERGED_DISTANCE_M) {
                let d = distance_to_path(path, p.x, p.y);
                return Some(format!(
                    "the robot is {d:.3} m from its path at ({:.3}, {:.3}) m (more than \
                     {DIVERGED_DISTANCE_M} m)",
                    p.x, p.y
                ));
            }
        }
        None
    }

    /// The trace's plant samples and when the next is due, for the plant to add to.
    fn take_samples(&mut self) -> Samples {
        Samples {
            next_us: self.trace_due.next,
            period_us: self.trace_due.period,
            out: std::mem::take(&mut self.trace.plant),
        }
    }

    /// Puts back what [`Sim::take_samples`] took, with the samples added.
    fn put_samples(&mut self, samples: Samples) {
        self.trace.plant = samples.out;
        self.trace_due.next = samples.next_us;
    }

    /// The next instant, on the base step's grid, at which anything but the plant is due (and
    /// the plant's next step too once the run can settle).
    fn next_instant(&self) -> i64 {
        let from = self.next_us;
        let interp_next = match &self.drive {
            Drive::Pid(d) => d.interp_due.next,
            Drive::Tracker(_) => i64::MAX,
        };
        let mut t = [
            self.feedback_due.next,
            interp_next,
            self.loop_due.next,
            self.stray_due.next,
            self.max_on_grid_us,
        ]
        .into_iter()
        .min()
        .unwrap_or(from)
        .max(from);
        // The feedback queue holds its arrival times on the grid.
        if let Some(&(at, _)) = self.feedback_queue.front() {
            t = t.min(at.max(from));
        }
        if self.can_settle() {
            t = t.min(self.plant_due.next);
        }
        t
    }

    /// Whether the run stops once the plant is at rest: the path is done and nothing commands
    /// the plant any more.
    fn can_settle(&self) -> bool {
        match &self.drive {
            Drive::Tracker(d) => d.done,
            Drive::Pid(d) => d.interp.is_finished() && d.node.waiting,
        }
    }

    /// A path tracker's controller tick: command, trace records, goal check.
    fn tracker_tick(&mut self, t: i64) {
        let Drive::Tracker(d) = &mut self.drive else {
            return;
        };
        if d.done {
            return;
        }
        // No pose yet is a TF lookup failure: skip the cycle.
        let Some(Odometry {
            pose: world_from_robot,
            twist: odom,
        }) = self.feedback
        else {
            return;
        };
        // The odometry's twist, as late as its pose, as Nav2's controller server hands it on:
        // each component of magnitude at most 1e-4 zeroed (`getThresholdedTwist`).
        let (v, w) = (
            thresholded(odom.v, MIN_VELOCITY_THRESHOLD),
            thresholded(odom.w, MIN_VELOCITY_THRESHOLD),
        );
        // Nav2's controllers use the nominal period (`1 / controller_frequency`).
        let dt = roscpp_to_sec(self.loop_us * 1000);
        let t_s = t as f64 / 1e6;
        let progress = self.scenario.run.trackers.progress;
        if !d.progress_checker.check(&progress, world_from_robot, t_s) {
            abort(
                &mut self.done,
                &mut self.trace,
                t,
                format!(
                    "aborted: no progress (base_link moved less than {} m in {} s: Nav2's \
                     progress checker)",
                    progress.required_movement_radius, progress.movement_time_allowance
                ),
            );
            return;
        }
        let out = match d.tracker.update(&TrackerInput {
            world_from_robot,
            v,
            w,
            dt,
        }) {
            Ok(out) => out,
            Err(e) => {
                let reason = format!("aborted: the {} controller failed: {e}", d.tracker.name());
                abort(&mut self.done, &mut self.trace, t, reason);
                return;
            }
        };
        reach_sections(
            &mut d.next_section,
            &self.scenario.path,
            &mut self.trace,
            t,
            out.path_index,
        );
        // Nav2's controller server does not publish a command with a NaN or an infinity in it
        // (`publishVelocity`: "Velocity message contains NaNs or Infs! Ignoring as invalid!"):
        // the base keeps the last command it received, and the cycle goes on to the goal check.
        if out.v.is_finite() && out.w.is_finite() {
            self.plant.command(
                t,
                Twist {
                    v: out.v,
                    vy: 0.0,
                    w: out.w,
                },
            );
            record_tracker_tick(&mut self.trace, &*self.plant, t, dt, world_from_robot, &out);
            if let Some(mppi) = d.tracker.as_mppi() {
                let tick = self.trace.ticks.len() - 1;
                self.trace.ticks[tick].critics = critic_costs(mppi);
                let cycle = mppi_cycle(mppi, t as f64 / 1e6, self.trace.mppi.len());
                self.trace.mppi.push(cycle);
            }
        } else {
            self.trace.ignored_commands += 1;
        }
        let goal = self.scenario.path.last().copied().unwrap_or_default();
        if d.goal_checker.is_reached(
            &self.scenario.run.trackers.goal,
            world_from_robot,
            goal,
            out.remaining_m,
        ) {
            // Nav2's controller server publishes a zero command on success.
            self.plant.command(t, Twist::default());
            d.done = true;
            let path = &self.scenario.path;
            reach_sections(&mut d.next_section, path, &mut self.trace, t, path.len());
            if let Some(last) = self.trace.sections.last_mut() {
                last.duration_s = t as f64 / 1e6 - last.start_s;
            }
        }
    }

    fn at_rest(&self) -> bool {
        let v = self.plant.velocity();
        v.v.abs() < REST_SPEED && v.vy.abs() < REST_SPEED && v.w.abs() < REST_SPEED
    }

    fn interp_tick(&mut self, t: i64) {
        let Drive::Pid(d) = &mut self.drive else {
            return;
        };
        let outcome = d.interp.tick(t);
        let started = d.interp.started_sections();
        for section in &started[d.sections_logged..] {
            self.trace.sections.push(SectionRecord {
                index: section.index,
                start_s: section.start_ns as f64 / 1e9,
                world_from_start: section.world_from_start,
                world_from_end: section.world_from_end,
                length_m: section.length,
                yaw_change_rad: section.yaw_change,
                duration_s: section.duration_s(),
            });
        }
        d.sections_logged = started.len();
        if let TickOutcome::Published(setpoint) = outcome {
            self.trace.carrot.push(CarrotSample {
                t_s: t as f64 / 1e6,
                world_from_carrot: setpoint.world_from_carrot,
                v: setpoint.v,
                w: setpoint.w,
                set_speed: setpoint.set_speed,
            });
        }
    }

    /// Upstream's node loop body, then its `spinOnce()`.
    fn controller_tick(&mut self, t: i64) {
        self.update_controller(t);
        let Drive::Pid(d) = &mut self.drive else {
            return;
        };
        // spinOnce: take in the newest setpoint, if a new one was published.
        if let Some(latest) = d.interp.latest().copied() {
            let is_new = d.node.held.is_none_or(|h| latest.stamp_us > h.stamp_us);
            if is_new {
                d.node.held = Some(latest);
                d.node.waiting = false;
            }
        }
    }

    fn update_controller(&mut self, t: i64) {
        let Drive::Pid(d) = &mut self.drive else {
            return;
        };
        let node = &mut d.node;
        if node.waiting {
            return;
        }
        let Some(prev) = node.prev_time_us else {
            // Very first pass: only the time is taken.
            node.prev_time_us = Some(t);
            return;
        };
        let dt_us = t - prev;
        node.prev_time_us = Some(t);
        if dt_us == 0 {
            return;
        }
        let Some(goal) = node.held else {
            return;
        };
        let timeout_us =
            (self.scenario.run.controller.node.controller_timeout * 1e6).round() as i64;
        if t - goal.stamp_us > timeout_us {
            // Idle until a new setpoint arrives; no zero command is sent.
            node.waiting = true;
            return;
        }
        // No pose yet is upstream's TF lookup failure: skip the update.
        let Some(world_from_robot_feedback) = self.feedback.map(|o| o.pose) else {
            return;
        };
        // `delta_t.toSec()` of the ros::Duration between loop passes.
        let dt = roscpp_to_sec(dt_us * 1000);
        let out = d.pid.update(&ControlInput {
            world_from_robot: world_from_robot_feedback,
            world_from_goal: goal.world_from_carrot,
            goal_velocity_in_world: goal.velocity_in_world,
            goal_w: goal.w,
            dt,
            loop_period: roscpp_to_sec(self.loop_us * 1000),
        });
        self.plant.command(
            t,
            Twist {
                v: out.v,
                vy: out.vy,
                w: out.w,
            },
        );
        let vel = self.plant.velocity();
        let [long, lat, ang] = out.terms;
        self.trace.ticks.push(TickRecord {
            t_s: t as f64 / 1e6,
            dt_s: dt,
            world_from_robot_feedback,
            world_from_robot_true: self.plant.true_pose(),
            world_from_goal: goal.world_from_carrot,
            goal_v: goal.v,
            goal_w: goal.w,
            e_long: long.error,
            e_lat: lat.error,
            e_ang: ang.error,
            p_long: long.p,
            i_long: long.i,
            d_long: long.d,
            p_lat: lat.p,
            i_lat: lat.i,
            d_lat: lat.d,
            p_ang: ang.p,
            i_ang: ang.i,
            d_ang: ang.d,
            scale_long: out.scale_long,
            v_cmd: out.v,
            vy_cmd: out.vy,
            w_cmd: out.w,
            v: vel.v,
            w: vel.w,
            control_point_in_world: out.control_point_in_world,
            goal_point_in_world: out.goal_point_in_world,
            saturated: out.saturated,
            curvature: f64::NAN,
            regulated_v: f64::NAN,
            mode: None,
            critics: [f64::NAN; CRITICS],
        });
    }
}

/// Each critic's cost of MPPI's optimal trajectory on its last cycle, NaN for a disabled
/// critic (0 for one that is enabled but did not score: out of its range from the goal).
fn critic_costs(mppi: &Mppi) -> [f64; CRITICS] {
    let enabled = &mppi.config().critics;
    mppi.critic_costs().map(|(critic, cost)| {
        if enabled.enabled(critic) {
            f64::from(cost)
        } else {
            f64::NAN
        }
    })
}

/// What MPPI's cycle number `index` at `t_s` \[s\] leaves for the recording: its optimal
/// trajectory and, every [`MPPI_ROLLOUTS_EVERY`]-th cycle, [`MPPI_ROLLOUTS`] of its sampled
/// trajectories spread over the batch, each thinned to every [`MPPI_POINT_STEP`]-th point and
/// its last.
fn mppi_cycle(mppi: &Mppi, t_s: f64, index: usize) -> MppiCycle {
    let thin = |poses: &[Pose2]| -> Vec<[f32; 2]> {
        let n = poses.len();
        (0..n)
            .filter(|&j| j % MPPI_POINT_STEP == 0 || j + 1 == n)
            .map(|j| [poses[j].x as f32, poses[j].y as f32])
            .collect()
    };
    let rollouts = if index.is_multiple_of(MPPI_ROLLOUTS_EVERY) {
        let every = (mppi.config().batch_size / MPPI_ROLLOUTS).max(1);
        mppi.rollouts(every)
            .iter()
            .take(MPPI_ROLLOUTS)
            .map(|r| thin(r))
            .collect()
    } else {
        Vec::new()
    };
    MppiCycle {
        t_s,
        optimal: thin(mppi.optimal_trajectory()),
        rollouts,
    }
}

/// Stops the run at `t` as Nav2's controller server aborts a task (recorded as the run's
/// divergence, with `reason`).
fn abort(done: &mut bool, trace: &mut Trace, t: i64, reason: String) {
    *done = true;
    trace.end_s = t as f64 / 1e6;
    trace.diverged = Some(Divergence {
        t_s: trace.end_s,
        reason,
    });
}

/// Starts, at `t`, the path's sections up to the one starting at pose `path_index`
/// (clamped to the last), and ends the one before each at its start.
fn reach_sections(
    next_section: &mut usize,
    path: &[Pose2],
    trace: &mut Trace,
    t: i64,
    path_index: usize,
) {
    let Some(last) = path.len().checked_sub(2) else {
        return;
    };
    let t_s = t as f64 / 1e6;
    while *next_section <= path_index.min(last) {
        let k = *next_section;
        if let Some(prev) = trace.sections.last_mut() {
            prev.duration_s = t_s - prev.start_s;
        }
        let (a, b) = (path[k], path[k + 1]);
        trace.sections.push(SectionRecord {
            index: k,
            start_s: t_s,
            world_from_start: a,
            world_from_end: b,
            length_m: (b.x - a.x).hypot(b.y - a.y),
            yaw_change_rad: normalize_angle(b.yaw - a.yaw),
            duration_s: 0.0,
        });
        *next_section += 1;
    }
}

fn record_tracker_tick(
    trace: &mut Trace,
    plant: &dyn Plant,
    t: i64,
    dt: f64,
    world_from_robot: Pose2,
    out: &TrackerOutput,
) {
    let t_s = t as f64 / 1e6;
    let target = out.world_from_target;
    trace.carrot.push(CarrotSample {
        t_s,
        world_from_carrot: target,
        v: out.regulated_v,
        w: out.w,
        set_speed: out.set_speed,
    });
    let vel = plant.velocity();
    trace.ticks.push(TickRecord {
        v_cmd: out.v,
        vy_cmd: 0.0,
        w_cmd: out.w,
        v: vel.v,
        w: vel.w,
        goal_v: out.regulated_v,
        curvature: out.curvature,
        regulated_v: out.regulated_v,
        mode: Some(out.mode),
        ..TickRecord::path_tracker(t_s, dt, world_from_robot, plant.true_pose(), target)
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::robot::PlantModel;
    use crate::track::{GoalConfig, TrackerError};

    fn straight(model: PlantModel) -> Scenario {
        let mut run = RunConfig::default();
        run.plant.model = model;
        Scenario {
            path: vec![Pose2::new(0.0, 0.0, 0.0), Pose2::new(5.0, 0.0, 0.0)],
            run,
            bounds: None,
            costmap: None,
        }
    }

    #[test]
    fn a_path_tracker_drives_the_path_and_stops_once_the_goal_checker_passes() {
        use std::f64::consts::FRAC_PI_2;
        for kind in [
            ControllerKind::RegulatedPurePursuit,
            ControllerKind::PurePursuit,
            ControllerKind::Graceful,
            ControllerKind::Mppi,
        ] {
            let mut scenario = straight(PlantModel::Ideal);
            scenario.run.controller.kind = kind;
            // MPPI on 100 trajectories of 28 steps (Nav2's 2000 of 56 would make this the
            // crate's longest test; what is checked here is the tracker's wiring, not its
            // optimum).
            scenario.run.trackers.mppi.batch_size = 100;
            scenario.run.trackers.mppi.time_steps = 28;
            // Five metres, then a quarter turn in place at the end.
            scenario.path.push(Pose2::new(5.0, 0.0, FRAC_PI_2));
            let mut sim = Sim::new(scenario);
            sim.run(&mut |_| {});
            let trace = sim.into_trace();
            assert!(trace.completed && trace.diverged.is_none(), "{kind:?}");
            let end = trace.plant.last().unwrap().world_from_robot;
            let goal = GoalConfig::default();
            assert!(
                (end.x - 5.0).hypot(end.y) <= goal.xy_goal_tolerance,
                "{kind:?} {end:?}"
            );
            assert!(
                (end.yaw - FRAC_PI_2).abs() <= goal.yaw_goal_tolerance,
                "{kind:?}"
            );
            // Both sections, started in order, the first at the first tick; the last ends at
            // the tick the goal was reached.
            let s = &trace.sections;
            assert_eq!(
                s.iter().map(|r| r.index).collect::<Vec<_>>(),
                [0, 1],
                "{kind:?}"
            );
            assert_eq!(s[0].start_s, trace.ticks[0].t_s);
            assert!(s[1].start_s >= s[0].start_s + s[0].duration_s - 1e-9);
            let last_tick = trace.ticks.last().unwrap().t_s;
            assert!((s[1].start_s + s[1].duration_s - last_tick).abs() < 1e-9);
            // No interpolator: one carrot sample (the tracker's target) per tick, at the
            // tracker's own speed; the PID's terms do not apply.
            assert_eq!(trace.carrot.len(), trace.ticks.len());
            assert!(trace.carrot.iter().all(|c| c.set_speed == 0.5));
            assert!(
                trace
                    .ticks
                    .iter()
                    .all(|t| t.e_long.is_nan() && t.mode.is_some())
            );
        }
    }

    /// A path tracker that answers NaN on the cycles in `nan_cycles` (counted from 0) and is
    /// `inner` on the others.
    struct NanOn {
        inner: Box<dyn PathTracker>,
        nan_cycles: std::ops::Range<usize>,
        cycle: usize,
    }

    impl PathTracker for NanOn {
        fn update(&mut self, input: &TrackerInput) -> Result<TrackerOutput, TrackerError> {
            let mut out = self.inner.update(input)?;
            if self.nan_cycles.contains(&self.cycle) {
                (out.v, out.w) = if self.cycle.is_multiple_of(2) {
                    (f64::NAN, out.w)
                } else {
                    (out.v, f64::INFINITY)
                };
            }
            self.cycle += 1;
            Ok(out)
        }
        fn reconfigure(&mut self, cfg: &crate::track::TrackerConfig) {
            self.inner.reconfigure(cfg);
        }
        fn name(&self) -> &'static str {
            "nan-on"
        }
    }

    #[test]
    fn a_command_that_is_not_finite_is_not_sent_and_the_base_keeps_the_last_one() {
        for nan_cycles in [3..4, 10..17, 0..2] {
            let mut scenario = straight(PlantModel::Ideal);
            scenario.run.controller.kind = ControllerKind::RegulatedPurePursuit;
            let mut sim = Sim::new(scenario.clone());
            let Drive::Tracker(d) = &mut sim.drive else {
                panic!("a path tracker's drive")
            };
            // The tracker Sim::new built, again, inside the wrapper.
            let world = TrackerWorld {
                costmap: None,
                period_s: roscpp_to_sec(period_us(scenario.run.controller.node.loop_rate) * 1000),
            };
            let run = &scenario.run;
            let inner =
                crate::track::build(run.controller.kind, &scenario.path, &run.trackers, &world)
                    .unwrap();
            d.tracker = Box::new(NanOn {
                inner,
                nan_cycles: nan_cycles.clone(),
                cycle: 0,
            });
            sim.run(&mut |_| {});
            let trace = sim.into_trace();
            // The run goes on to the goal: refused commands stop nothing.
            assert!(
                trace.completed && trace.diverged.is_none(),
                "{nan_cycles:?}"
            );
            assert_eq!(trace.ignored_commands, nan_cycles.len());
            // No tick record of a refused cycle: every recorded command is finite, and the
            // ticks skip the refused cycles' times.
            assert!(
                trace
                    .ticks
                    .iter()
                    .all(|t| t.v_cmd.is_finite() && t.w_cmd.is_finite())
            );
            let period = trace.ticks[1].t_s - trace.ticks[0].t_s;
            let gaps: Vec<usize> = trace
                .ticks
                .windows(2)
                .map(|w| ((w[1].t_s - w[0].t_s) / period).round() as usize)
                .filter(|&n| n > 1)
                .collect();
            if nan_cycles.start == 0 {
                // The first cycles refused: the base stands still until the first command.
                assert!(gaps.is_empty(), "{gaps:?}");
                let first = trace.ticks[0].t_s;
                assert!(
                    trace
                        .plant
                        .iter()
                        .take_while(|p| p.t_s < first)
                        .all(|p| p.v == 0.0)
                );
            } else {
                assert_eq!(gaps, [nan_cycles.len() + 1], "{nan_cycles:?}");
                // Meanwhile the ideal base drives the last command it was sent.
                let (before, after) = trace
                    .ticks
                    .windows(2)
                    .map(|w| (w[0], w[1]))
                    .find(|(a, b)| b.t_s - a.t_s > 1.5 * period)
                    .unwrap();
                let held: Vec<_> = trace
                    .plant
                    .iter()
                    .filter(|p| p.t_s > before.t_s + 0.01 && p.t_s < after.t_s - 1e-9)
                    .collect();
                assert!(!held.is_empty());
                assert!(held.iter().all(|p| p.v == before.v_cmd), "{nan_cycles:?}");
            }
        }
    }

    fn mppi_straight() -> Scenario {
        let mut scenario = straight(PlantModel::Realistic);
        scenario.run.controller.kind = ControllerKind::Mppi;
        // 100 trajectories of 28 steps: the wiring and the recording, not the optimum, are
        // checked on it.
        scenario.run.trackers.mppi.batch_size = 100;
        scenario.run.trackers.mppi.time_steps = 28;
        scenario
    }

    #[test]
    fn an_mppi_run_repeats_bit_for_bit_at_one_and_two_threads() {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut sim = Sim::new(mppi_straight());
                sim.run(&mut |_| {});
                sim.into_trace()
            })
        };
        let one = run(1);
        assert!(
            one.completed && one.diverged.is_none(),
            "{:?}",
            one.diverged
        );
        assert_eq!(one, run(1), "repeat");
        assert_eq!(one, run(2), "two threads");
        // Bit for bit: the trace's equality reads floats by value; their bits too.
        let bits = |t: &Trace| -> Vec<u64> {
            t.ticks
                .iter()
                .flat_map(|k| [k.v_cmd.to_bits(), k.w_cmd.to_bits(), k.critics[5].to_bits()])
                .collect()
        };
        assert_eq!(bits(&one), bits(&run(2)));
    }

    #[test]
    fn an_mppi_run_records_its_trajectories_and_critic_costs_on_every_tick() {
        use crate::trace::{MPPI_POINT_STEP, MPPI_ROLLOUTS, MPPI_ROLLOUTS_EVERY};
        use crate::track::mppi::critics::Critic;
        let scenario = mppi_straight();
        let steps = scenario.run.trackers.mppi.time_steps;
        let mut sim = Sim::new(scenario);
        sim.run(&mut |_| {});
        let trace = sim.into_trace();
        assert_eq!(trace.mppi.len(), trace.ticks.len());
        let points = steps.div_ceil(MPPI_POINT_STEP);
        for (k, (cycle, tick)) in trace.mppi.iter().zip(&trace.ticks).enumerate() {
            assert_eq!(cycle.t_s, tick.t_s);
            // Every 4th of the points and the last.
            assert_eq!(cycle.optimal.len(), points + 1, "{k}");
            let expected = if k.is_multiple_of(MPPI_ROLLOUTS_EVERY) {
                MPPI_ROLLOUTS
            } else {
                0
            };
            assert_eq!(cycle.rollouts.len(), expected, "{k}");
            // The target is the optimal trajectory's end.
            let end = cycle.optimal[cycle.optimal.len() - 1];
            assert_eq!(
                end,
                [tick.world_from_goal.x as f32, tick.world_from_goal.y as f32]
            );
            // The enabled critics have a cost; ObstaclesCritic and TwirlingCritic are off.
            for (i, critic) in Critic::ALL.iter().enumerate() {
                let off = matches!(critic, Critic::Obstacles | Critic::Twirling);
                assert_eq!(tick.critics[i].is_nan(), off, "{k} {critic:?}");
            }
        }
        // Far from the goal the path critics score, near it the goal critic.
        assert!(trace.ticks[20].critics[Critic::PathFollow as usize] > 0.0);
        assert_eq!(trace.ticks[20].critics[Critic::Goal as usize], 0.0);
        let last = trace.ticks.last().unwrap();
        assert!(last.critics[Critic::Goal as usize] > 0.0);
        // Other controllers record none.
        let mut pid = Sim::new(straight(PlantModel::Ideal));
        pid.run(&mut |_| {});
        let pid = pid.into_trace();
        assert!(pid.mppi.is_empty());
        assert!(
            pid.ticks
                .iter()
                .all(|t| t.critics.iter().all(|c| c.is_nan()))
        );
    }

    #[test]
    fn a_path_tracker_gets_the_odometrys_twist_as_late_as_its_pose() {
        let mut scenario = straight(PlantModel::Realistic);
        scenario.run.controller.kind = ControllerKind::RegulatedPurePursuit;
        scenario.run.plant.feedback.latency = 0.1;
        let mut sim = Sim::new(scenario);
        // What the base's odometry said at each instant, pose and twist.
        let mut said: Vec<(i64, Odometry)> = Vec::new();
        let mut late = 0;
        while sim.now_us() < 2_000_000 && sim.step() {
            let now = sim.now_us();
            said.push((
                now,
                Odometry {
                    pose: sim.plant.odom_pose(),
                    twist: sim.plant.odom_twist(),
                },
            ));
            let Some(got) = sim.feedback else { continue };
            // The message in force was said at least the latency ago, pose and twist together.
            let (at, _) = said
                .iter()
                .find(|(_, o)| *o == got)
                .expect("a message said");
            assert!(now - at >= 100_000, "at {now} us: said at {at} us");
            if got.twist != sim.plant.odom_twist() {
                late += 1;
            }
        }
        // While the base speeds up, what the tracker sees lags what the base does.
        assert!(late > 0);
    }

    #[test]
    fn first_command_comes_on_the_third_controller_tick() {
        // t = 0: waiting, takes in the first setpoint; 50 ms: first pass sets the time;
        // 100 ms: first update with dt = 50 ms.
        let mut sim = Sim::new(straight(PlantModel::Ideal));
        sim.step_controller_tick();
        let first = sim.trace().ticks[0];
        assert_eq!(first.t_s, 0.1);
        assert!((first.dt_s - 0.05).abs() < 1e-12);
        // The setpoint used at 100 ms is the one taken in at 50 ms (published at 40 ms).
        let carrot_40ms = sim.trace().carrot[2];
        assert!((carrot_40ms.t_s - 0.04).abs() < 1e-12);
        assert_eq!(first.world_from_goal, carrot_40ms.world_from_carrot);
    }

    #[test]
    fn run_finishes_settles_and_is_deterministic() {
        let run = |plant| {
            let mut sim = Sim::new(straight(plant));
            sim.run(&mut |_| {});
            sim.into_trace()
        };
        for plant in [PlantModel::Ideal, PlantModel::Realistic] {
            let a = run(plant);
            assert!(a.completed, "{plant:?}");
            // Carrot mode: the control point, l = 0.5 m ahead, chases the goal; the controller
            // goes idle 0.2 s after the carrot stops, with the lag not quite gone.
            let end = a.plant.last().unwrap().world_from_robot;
            assert!((end.x - 4.5).abs() < 0.2, "{plant:?} {end:?}");
            assert_eq!(a, run(plant));
        }
    }

    #[test]
    fn a_robot_that_leaves_the_map_stops_the_run_as_diverged() {
        // The 5 m path runs off a map that ends at x = 2 m: the robot crosses x = 2 and the run
        // stops there, at the first plant step outside.
        let mut scenario = straight(PlantModel::Ideal);
        scenario.bounds = Some(Bounds {
            min_x: -1.0,
            min_y: -1.0,
            max_x: 2.0,
            max_y: 1.0,
        });
        let mut sim = Sim::new(scenario);
        sim.run(&mut |_| {});
        let trace = sim.into_trace();
        let d = trace.diverged.as_ref().expect("diverged");
        assert!(d.reason.contains("left the map"), "{}", d.reason);
        assert!(!trace.completed);
        assert_eq!(trace.end_s, d.t_s);
        let last = trace.plant.last().unwrap().world_from_robot;
        assert!(last.x <= 2.0 && last.x > 1.9, "{last:?}");
    }

    #[test]
    fn a_realistic_base_that_leaves_the_map_stops_at_its_first_step_outside() {
        // The realistic plant integrates its 1 ms steps between the simulator's events in one
        // call: the run still stops at the step that crossed x = 2 m, not at the next event.
        let mut scenario = straight(PlantModel::Realistic);
        scenario.bounds = Some(Bounds {
            min_x: -1.0,
            min_y: -1.0,
            max_x: 2.0,
            max_y: 1.0,
        });
        let mut sim = Sim::new(scenario);
        sim.run(&mut |_| {});
        let end_us = sim.now_us();
        let x = sim.true_pose().x;
        let trace = sim.into_trace();
        assert!(trace.diverged.is_some());
        assert_eq!(end_us % 1000, 0);
        // One step of at most 1 m/s moves at most 1 mm (the 10 ms to the next trace sample
        // would be 5 mm at the path's 0.5 m/s).
        assert!(x > 2.0 && x - 2.0 < 1e-3, "{x}");
        assert_eq!(trace.end_s, end_us as f64 / 1e6);
    }

    #[test]
    fn a_robot_far_from_its_path_stops_the_run_as_diverged() {
        // A gain of the wrong sign drives the robot away from the goal: once it is more than
        // 5 m from the path (checked every second) the run stops.
        let mut scenario = straight(PlantModel::Ideal);
        scenario.run.controller.pid.long.kp = -2.0;
        scenario.run.controller.pid.track_base_link = true;
        let mut sim = Sim::new(scenario);
        sim.run(&mut |_| {});
        let trace = sim.into_trace();
        let d = trace.diverged.as_ref().expect("diverged");
        assert!(d.reason.contains("from its path"), "{}", d.reason);
        let p = trace.plant.last().unwrap().world_from_robot;
        assert!(
            distance_to_path(
                &[Pose2::new(0.0, 0.0, 0.0), Pose2::new(5.0, 0.0, 0.0)],
                p.x,
                p.y
            ) > DIVERGED_DISTANCE_M
        );
        assert_eq!(d.t_s.fract(), 0.0, "checked on whole seconds: {}", d.t_s);
    }

    #[test]
    fn a_robot_is_farther_than_a_limit_from_its_path_as_its_distance_says() {
        // A zigzag path; points all over and around it, each tried from every segment as
        // the one found near the time before: the same verdict as the distance's, to the bit.
        let path: Vec<Pose2> = (0..12)
            .map(|k| Pose2::new(k as f64 * 1.5, if k % 2 == 0 { 0.0 } else { 2.0 }, 0.0))
            .chain([Pose2::new(16.5, 2.0, 1.0), Pose2::new(16.5, 2.0, 1.0)])
            .collect();
        for i in -40..=60 {
            for j in -30..=30 {
                let (x, y) = (i as f64 * 0.4 - 3.0, j as f64 * 0.37);
                for limit in [0.5, 2.0, 5.0] {
                    let far = distance_to_path(&path, x, y) > limit;
                    for start in 0..path.len() + 2 {
                        let mut near = start;
                        assert_eq!(farther_than(&path, &mut near, x, y, limit), far);
                        if !far {
                            let (a, b) = (path[near], path[near + 1]);
                            assert!(squared_distance_to_segment(a, b, x, y).sqrt() <= limit);
                        }
                    }
                }
            }
        }
        for short in [&path[..1], &[]] {
            assert_eq!(
                farther_than(short, &mut 0, 3.0, 4.0, 5.0),
                distance_to_path(short, 3.0, 4.0) > 5.0
            );
        }
    }

    #[test]
    fn distance_to_path_is_to_the_nearest_segment() {
        let path = [
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(4.0, 0.0, 0.0),
            Pose2::new(4.0, 3.0, 0.0),
        ];
        assert_eq!(distance_to_path(&path, 2.0, -1.5), 1.5);
        assert_eq!(distance_to_path(&path, 7.0, 7.0), 5.0);
        assert_eq!(distance_to_path(&path[..1], 3.0, 4.0), 5.0);
        assert_eq!(distance_to_path(&[], 0.0, 0.0), f64::INFINITY);
    }

    #[test]
    fn steady_lag_is_speed_over_kp() {
        let mut scenario = straight(PlantModel::Ideal);
        scenario.path[1].x = 30.0;
        scenario.run.controller.pid.long.kp = 2.0;
        scenario.run.controller.pid.track_base_link = true;
        scenario.run.plant.feedback.rate = 20.0;
        let mut sim = Sim::new(scenario);
        while sim.now_us() < 30_000_000 {
            sim.step();
        }
        let tick = *sim.trace().ticks.last().unwrap();
        assert!((tick.goal_v - 0.5).abs() < 1e-9);
        // e_x -> v / Kp_long within about 3 % (reference re-implementation: 0.242 m).
        assert!((tick.e_long - 0.25).abs() < 0.0125, "{}", tick.e_long);
    }

    #[test]
    fn controller_goes_idle_after_the_path_and_the_plant_stops() {
        let mut sim = Sim::new(straight(PlantModel::Ideal));
        sim.run(&mut |_| {});
        let trace = sim.trace();
        let last_carrot = trace.carrot.last().unwrap().t_s;
        let last_tick = trace.ticks.last().unwrap().t_s;
        assert!(last_tick > last_carrot && last_tick <= last_carrot + 0.2 + 0.05 + 1e-9);
    }

    #[test]
    fn a_new_controller_timeout_resets_the_filters_as_any_pid_cfg_change_does() {
        let mut sim = Sim::new(straight(PlantModel::Ideal));
        while sim.now_us() < 3_000_000 {
            sim.step();
        }
        let mut run = sim.scenario().run;
        let pid = run.controller.pid;
        run.controller.node.controller_timeout = 0.4;
        sim.reconfigure(&run);
        sim.step_controller_tick();
        let tick = *sim.trace().ticks.last().unwrap();
        // The first filter sample after configure(): P = Kp * e / (1 + 1 + 1.414).
        assert!(tick.e_long.abs() > 0.1);
        assert!((tick.p_long - pid.long.kp * tick.e_long / 3.414).abs() < 1e-12);
        assert_eq!(sim.scenario().run.controller.node.controller_timeout, 0.4);
    }

    #[test]
    fn the_controller_sees_roscpp_seconds() {
        // 20 Hz: every update's dt is toSec() of 50 ms, exactly 0.05.
        let mut sim = Sim::new(straight(PlantModel::Ideal));
        while sim.now_us() < 2_000_000 {
            sim.step();
        }
        assert!(sim.trace().ticks[1..].iter().all(|t| t.dt_s == 0.05));
    }

    #[test]
    fn pause_times_out_the_controller_and_resume_continues() {
        let mut sim = Sim::new(straight(PlantModel::Ideal));
        while sim.now_us() < 3_000_000 {
            sim.step();
        }
        sim.set_paused(true);
        while sim.now_us() < 5_000_000 {
            sim.step();
        }
        let ticks = sim.trace().ticks.len();
        let last = sim.trace().ticks.last().unwrap().t_s;
        assert!(last < 3.3, "idle 0.2 s after the last setpoint, {last}");
        sim.set_paused(false);
        sim.run(&mut |_| {});
        assert!(sim.trace().ticks.len() > ticks);
        assert!(sim.trace().completed);
        // The first update after the idle time sees the whole waiting time as dt.
        let resumed = sim.trace().ticks[ticks];
        assert!(resumed.dt_s > 1.0, "{}", resumed.dt_s);
    }
}
