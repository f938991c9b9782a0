//! What a simulated run leaves behind: one record per controller tick, the plant's true pose at
//! a finer rate, the carrot at the interpolator's rate and the section schedule. Produced by
//! [`crate::sim`], read by [`crate::metrics`], the Rerun recorder (crate `covtune-rerun`) and
//! the CSV writer. Every pose and point is in the `world` (map) frame.

use crate::geom::{Point2, Pose2};
use crate::track::Mode;
use crate::track::mppi::critics::CRITICS;

/// One controller tick that computed a command (the CSV row). All terms are after their gains.
/// A number that does not apply to the run's controller is NaN (an empty CSV cell): the PID's
/// errors and terms on a path tracker's tick, the tracker's curvature and regulated speed on a
/// PID tick. Two records are equal when every field is, NaN matching NaN (a not-applicable
/// value is the same in both).
#[derive(Clone, Copy, Debug, Default)]
pub struct TickRecord {
    /// Simulated time of the tick \[s\].
    pub t_s: f64,
    /// Interval the controller used (time since its previous update) \[s\].
    pub dt_s: f64,
    /// Robot pose the controller used (pose feedback, possibly stale or noisy) [m, m, rad].
    pub world_from_robot_feedback: Pose2,
    /// The plant's true robot pose at the tick [m, m, rad].
    pub world_from_robot_true: Pose2,
    /// The setpoint (carrot) the controller used [m, m, rad].
    pub world_from_goal: Pose2,
    /// The setpoint's speed along its section [m/s].
    pub goal_v: f64,
    /// The setpoint's yaw rate [rad/s].
    pub goal_w: f64,
    /// Longitudinal error of the control point \[m\].
    pub e_long: f64,
    /// Lateral error of the control point \[m\].
    pub e_lat: f64,
    /// Angular (bearing) error \[rad\].
    pub e_ang: f64,
    /// Proportional term of the longitudinal loop [m/s].
    pub p_long: f64,
    /// Integral term of the longitudinal loop [m/s].
    pub i_long: f64,
    /// Derivative term of the longitudinal loop [m/s].
    pub d_long: f64,
    /// Proportional term of the lateral loop [m/s].
    pub p_lat: f64,
    /// Integral term of the lateral loop [m/s].
    pub i_lat: f64,
    /// Derivative term of the lateral loop [m/s].
    pub d_lat: f64,
    /// Proportional term of the angular loop [rad/s].
    pub p_ang: f64,
    /// Integral term of the angular loop [rad/s].
    pub i_ang: f64,
    /// Derivative term of the angular loop [rad/s].
    pub d_ang: f64,
    /// Angle-to-speed coupling scale on the longitudinal command, 0..=1.
    pub scale_long: f64,
    /// Commanded forward speed [m/s].
    pub v_cmd: f64,
    /// Commanded lateral speed (holonomic robots only) [m/s].
    pub vy_cmd: f64,
    /// Commanded yaw rate [rad/s].
    pub w_cmd: f64,
    /// The plant's forward speed at the tick [m/s].
    pub v: f64,
    /// The plant's yaw rate at the tick [rad/s].
    pub w: f64,
    /// The robot's control point, `l` ahead of base_link (from the pose feedback) \[m\].
    pub control_point_in_world: Point2<f64>,
    /// The point the control point is steered to (the goal, shifted by `l` along its heading
    /// with `track_base_link`) \[m\].
    pub goal_point_in_world: Point2<f64>,
    /// Whether a longitudinal or angular output hit its +-10 clamp on this tick.
    pub saturated: bool,
    /// Path trackers: the curvature steered by \[1/m\] (NaN on a PID tick).
    pub curvature: f64,
    /// Path trackers: the speed regulated to \[m/s\] (NaN on a PID tick).
    pub regulated_v: f64,
    /// Path trackers: what the tracker was doing (`None` on a PID tick).
    pub mode: Option<Mode>,
    /// MPPI: each critic's cost of the optimal trajectory, in scoring order
    /// ([`crate::track::mppi::critics::Critic::ALL`]); NaN for a disabled critic and on
    /// another controller's tick; 0 for a critic out of its range from the goal \[cost units\].
    pub critics: [f64; CRITICS],
}

impl PartialEq for TickRecord {
    fn eq(&self, o: &Self) -> bool {
        let same = |a: &f64, b: &f64| a == b || (a.is_nan() && b.is_nan());
        self.numbers()
            .iter()
            .zip(&o.numbers())
            .all(|(a, b)| same(a, b))
            && self.control_point_in_world == o.control_point_in_world
            && self.goal_point_in_world == o.goal_point_in_world
            && self.saturated == o.saturated
            && self.mode == o.mode
    }
}

impl TickRecord {
    /// The record's numbers in the CSV's column order ([`CSV_COLUMNS`]: all but `mode`; the
    /// points and `saturated` are not columns).
    pub fn numbers(&self) -> [f64; CSV_COLUMNS.len()] {
        CSV_COLUMNS.map(|(_, value)| value(self))
    }

    /// A path tracker's tick at `t_s` \[s\] before its command: the PID's errors and terms
    /// NaN (not applicable), base_link as the steered point, the target as the goal; the
    /// command, the plant's velocity and the tracker's own fields still 0 / `None`.
    pub fn path_tracker(
        t_s: f64,
        dt_s: f64,
        world_from_robot_feedback: Pose2,
        world_from_robot_true: Pose2,
        world_from_target: Pose2,
    ) -> Self {
        let na = f64::NAN;
        Self {
            t_s,
            dt_s,
            world_from_robot_feedback,
            world_from_robot_true,
            world_from_goal: world_from_target,
            goal_v: na,
            goal_w: na,
            e_long: na,
            e_lat: na,
            e_ang: na,
            p_long: na,
            i_long: na,
            d_long: na,
            p_lat: na,
            i_lat: na,
            d_lat: na,
            p_ang: na,
            i_ang: na,
            d_ang: na,
            scale_long: na,
            v_cmd: 0.0,
            vy_cmd: 0.0,
            w_cmd: 0.0,
            v: 0.0,
            w: 0.0,
            control_point_in_world: world_from_robot_feedback.position(),
            goal_point_in_world: world_from_target.position(),
            saturated: false,
            curvature: na,
            regulated_v: na,
            mode: None,
            critics: [na; CRITICS],
        }
    }
}

/// MPPI cycles between two that keep a sample of the rollouts ([`MppiCycle::rollouts`]): at
/// 20 Hz, two a second.
pub const MPPI_ROLLOUTS_EVERY: usize = 10;
/// Rollouts kept on such a cycle, spread evenly over the batch.
pub const MPPI_ROLLOUTS: usize = 16;
/// A kept trajectory keeps every this many of its points (and its last): 15 of Nav2's 56.
pub const MPPI_POINT_STEP: usize = 4;

/// What one MPPI cycle leaves for the recording: its optimal trajectory and a thinned sample of
/// the trajectories it sampled, map frame \[m\] (positions only, single precision as MPPI
/// computes them). A run of an hour at 20 Hz keeps 72 000 optimal trajectories of 15 points
/// and 7 200 samples of 16 rollouts: about 8.6 + 13.8 MB.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MppiCycle {
    /// Simulated time of the cycle (its controller tick) \[s\].
    pub t_s: f64,
    /// The optimal trajectory (the sequence rolled out from the robot), every
    /// [`MPPI_POINT_STEP`]-th point and the last \[m\].
    pub optimal: Vec<[f32; 2]>,
    /// [`MPPI_ROLLOUTS`] sampled trajectories, thinned as `optimal`, every
    /// [`MPPI_ROLLOUTS_EVERY`]-th cycle; empty on the others \[m\].
    pub rollouts: Vec<Vec<[f32; 2]>>,
}

/// The plant's true state, sampled every 10 ms (100 Hz).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlantSample {
    /// Simulated time \[s\].
    pub t_s: f64,
    /// True robot pose [m, m, rad].
    pub world_from_robot: Pose2,
    /// True forward speed [m/s].
    pub v: f64,
    /// True lateral speed (holonomic robots) [m/s].
    pub vy: f64,
    /// True yaw rate [rad/s].
    pub w: f64,
    /// Whether the plant's last step hit one of its own limits (speed or acceleration; the
    /// realistic plant only).
    pub at_limit: bool,
}

/// The carrot as the interpolator published it, one per interpolator tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CarrotSample {
    /// Simulated time \[s\].
    pub t_s: f64,
    /// Carrot pose [m, m, rad].
    pub world_from_carrot: Pose2,
    /// Speed along the section [m/s].
    pub v: f64,
    /// Yaw rate [rad/s].
    pub w: f64,
    /// The set speed in force (`target_x_vel`, live changes included) \[m/s\].
    pub set_speed: f64,
}

/// One section of the interpolator's schedule as it actually ran.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SectionRecord {
    /// Index of the section (pose pair) in the path.
    pub index: usize,
    /// Simulated time the section started \[s\].
    pub start_s: f64,
    /// Start pose [m, m, rad] (yaw as the interpolator read it).
    pub world_from_start: Pose2,
    /// End pose [m, m, rad].
    pub world_from_end: Pose2,
    /// Straight-line length \[m\].
    pub length_m: f64,
    /// Wrapped yaw change \[rad\].
    pub yaw_change_rad: f64,
    /// Planned duration \[s\], truncated to whole nanoseconds as upstream's `rospy.Duration`.
    pub duration_s: f64,
}

/// Everything a run produced.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// One record per controller tick that produced a command.
    pub ticks: Vec<TickRecord>,
    /// The plant's true state at its integration rate.
    pub plant: Vec<PlantSample>,
    /// The carrot at every interpolator tick that published.
    pub carrot: Vec<CarrotSample>,
    /// Sections in the order they started.
    pub sections: Vec<SectionRecord>,
    /// MPPI: one record per controller tick ([`MppiCycle`]); empty for other controllers.
    pub mppi: Vec<MppiCycle>,
    /// Simulated time at which the run stopped \[s\].
    pub end_s: f64,
    /// Whether the path was finished and the robot settled before `max_time`.
    pub completed: bool,
    /// Why the run was stopped early, if it diverged.
    pub diverged: Option<Divergence>,
    /// Path-tracker cycles whose command had a NaN or an infinity in it: Nav2's controller
    /// server does not publish such a command (the base keeps the last one), and the cycle
    /// has no tick record.
    pub ignored_commands: usize,
    /// Where the trace came from: the simulator, or a robot's log.
    pub origin: Origin,
}

/// Where a [`Trace`] came from, and so which metrics it can give.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Origin {
    /// covtune's simulator: every quantity the metrics read is in the trace.
    #[default]
    Simulated,
    /// A robot's log ([`crate::score`]): the robot's poses and speeds resampled to the
    /// plant's 100 Hz, the section schedule from its progress along the path. A log has no
    /// controller clamp, no plant limit and no divergence stop; it has a target only where
    /// `target` says so (with it, `ticks` holds one record per target message and `carrot`
    /// the target).
    Logged {
        /// Whether the log had the target the robot was steered to.
        target: bool,
    },
}

/// A run that went wrong: it stops at the first sign, and says when and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Divergence {
    /// Simulated time of the stop \[s\].
    pub t_s: f64,
    /// What happened, in words, with the numbers.
    pub reason: String,
}

/// A numeric column of the per-controller-tick CSV: its name and its value in a tick.
pub type CsvColumn = (&'static str, fn(&TickRecord) -> f64);

/// The per-controller-tick CSV's numeric columns, in order (the header and every row are made
/// from this one list; `mode` follows them).
pub const CSV_COLUMNS: [CsvColumn; 43] = [
    ("t_s", |t| t.t_s),
    ("dt_s", |t| t.dt_s),
    ("x", |t| t.world_from_robot_feedback.x),
    ("y", |t| t.world_from_robot_feedback.y),
    ("yaw", |t| t.world_from_robot_feedback.yaw),
    ("true_x", |t| t.world_from_robot_true.x),
    ("true_y", |t| t.world_from_robot_true.y),
    ("true_yaw", |t| t.world_from_robot_true.yaw),
    ("goal_x", |t| t.world_from_goal.x),
    ("goal_y", |t| t.world_from_goal.y),
    ("goal_yaw", |t| t.world_from_goal.yaw),
    ("goal_v", |t| t.goal_v),
    ("goal_w", |t| t.goal_w),
    ("e_long", |t| t.e_long),
    ("e_lat", |t| t.e_lat),
    ("e_ang", |t| t.e_ang),
    ("p_long", |t| t.p_long),
    ("i_long", |t| t.i_long),
    ("d_long", |t| t.d_long),
    ("p_lat", |t| t.p_lat),
    ("i_lat", |t| t.i_lat),
    ("d_lat", |t| t.d_lat),
    ("p_ang", |t| t.p_ang),
    ("i_ang", |t| t.i_ang),
    ("d_ang", |t| t.d_ang),
    ("scale_long", |t| t.scale_long),
    ("v_cmd", |t| t.v_cmd),
    ("vy_cmd", |t| t.vy_cmd),
    ("w_cmd", |t| t.w_cmd),
    ("v", |t| t.v),
    ("w", |t| t.w),
    ("curvature", |t| t.curvature),
    ("regulated_v", |t| t.regulated_v),
    ("constraint_critic", |t| t.critics[0]),
    ("cost_critic", |t| t.critics[1]),
    ("obstacles_critic", |t| t.critics[2]),
    ("goal_critic", |t| t.critics[3]),
    ("goal_angle_critic", |t| t.critics[4]),
    ("path_align_critic", |t| t.critics[5]),
    ("path_follow_critic", |t| t.critics[6]),
    ("path_angle_critic", |t| t.critics[7]),
    ("prefer_forward_critic", |t| t.critics[8]),
    ("twirling_critic", |t| t.critics[9]),
];

/// The per-controller-tick CSV's header: the columns of [`CSV_COLUMNS`], then `mode`.
pub fn csv_header() -> String {
    let mut names: Vec<&str> = CSV_COLUMNS.iter().map(|(name, _)| *name).collect();
    names.push("mode");
    names.join(",")
}

impl Trace {
    /// Write one row per controller tick, values printed to round-trip (`{}` of f64); a value
    /// that does not apply to the run's controller (NaN: the PID's on a path tracker's tick,
    /// the tracker's on a PID tick) is an empty cell.
    pub fn write_csv(&self, out: &mut impl std::io::Write) -> std::io::Result<()> {
        writeln!(out, "{}", csv_header())?;
        for t in &self.ticks {
            // A number that does not apply to the run's controller is an empty cell.
            let mut row: Vec<String> = t
                .numbers()
                .iter()
                .map(|v| {
                    if v.is_nan() {
                        String::new()
                    } else {
                        v.to_string()
                    }
                })
                .collect();
            row.push(t.mode.map_or("", |m| m.name()).to_owned());
            writeln!(out, "{}", row.join(","))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_csv_header_and_rows_come_from_one_column_list() {
        // The header as docs/recording.md documents it.
        assert_eq!(
            csv_header(),
            "t_s,dt_s,x,y,yaw,true_x,true_y,true_yaw,goal_x,goal_y,goal_yaw,goal_v,goal_w,e_long,\
             e_lat,e_ang,p_long,i_long,d_long,p_lat,i_lat,d_lat,p_ang,i_ang,d_ang,scale_long,\
             v_cmd,vy_cmd,w_cmd,v,w,curvature,regulated_v,constraint_critic,cost_critic,\
             obstacles_critic,goal_critic,goal_angle_critic,path_align_critic,\
             path_follow_critic,path_angle_critic,prefer_forward_critic,twirling_critic,mode"
        );
        // Each column reads its own field: a tick whose fields are all different numbers
        // comes out as those numbers, in the header's order.
        let tick = TickRecord {
            t_s: 1.0,
            dt_s: 2.0,
            world_from_robot_feedback: Pose2::new(3.0, 4.0, 5.0),
            world_from_robot_true: Pose2::new(6.0, 7.0, 8.0),
            world_from_goal: Pose2::new(9.0, 10.0, 11.0),
            goal_v: 12.0,
            goal_w: 13.0,
            e_long: 14.0,
            e_lat: 15.0,
            e_ang: 16.0,
            p_long: 17.0,
            i_long: 18.0,
            d_long: 19.0,
            p_lat: 20.0,
            i_lat: 21.0,
            d_lat: 22.0,
            p_ang: 23.0,
            i_ang: 24.0,
            d_ang: 25.0,
            scale_long: 26.0,
            v_cmd: 27.0,
            vy_cmd: 28.0,
            w_cmd: 29.0,
            v: 30.0,
            w: 31.0,
            curvature: 32.0,
            regulated_v: 33.0,
            mode: Some(Mode::Track),
            critics: std::array::from_fn(|k| 34.0 + k as f64),
            ..TickRecord::path_tracker(
                0.0,
                0.0,
                Pose2::default(),
                Pose2::default(),
                Pose2::default(),
            )
        };
        let trace = Trace {
            ticks: vec![tick],
            ..Trace::default()
        };
        let mut out = Vec::new();
        trace.write_csv(&mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let row = text.lines().nth(1).unwrap();
        let expected: Vec<String> = (1..=43).map(|k| k.to_string()).collect();
        assert_eq!(row, format!("{},track", expected.join(",")));
    }
}
