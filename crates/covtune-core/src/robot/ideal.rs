//! mobile_robot_simulator's plant: each command integrated on arrival, no dynamics.

use super::{Plant, Twist};
use crate::geom::Pose2;
use crate::rostime::roscpp_to_sec;

/// Explicit Euler with the heading from before the step, as mobile_robot_simulator.
fn euler(world_from_robot: &mut Pose2, v: Twist, dt: f64) {
    let linear_in_world = v.linear_in_world(world_from_robot.yaw);
    world_from_robot.x += linear_in_world.x * dt;
    world_from_robot.y += linear_in_world.y * dt;
    world_from_robot.yaw += v.w * dt;
}

/// mobile_robot_simulator: a command is integrated when it arrives, over the time since the
/// previous command (0.1 s instead if that gap is 0.5 s or more). No command, no motion.
///
/// Its odometry keeps the last command as its twist (`odom.twist.twist = vel` in
/// `update_odom_from_vel`, republished by `update_loop` with a new stamp and no timeout), and
/// so does [`Plant::odom_twist`] here. [`Plant::velocity`], the motion the trace records, drops
/// to zero once no command came for 0.5 s, covtune's own rule: the base does not move between
/// commands, and a run must end at rest although tracking_pid's node, going idle, sends no
/// zero command.
#[derive(Clone, Debug)]
pub struct IdealPlant {
    pose: Pose2,
    velocity: Twist,
    /// The last command received (the odometry's twist).
    last_command: Twist,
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
            last_command: Twist::default(),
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
        self.last_command = cmd;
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

    /// The last command, held however long ago it came (mobile_robot_simulator's odometry).
    fn odom_twist(&self) -> Twist {
        self.last_command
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
    fn the_odometry_keeps_the_last_command_after_the_motion_stops() {
        let mut plant = IdealPlant::new(Pose2::default());
        assert_eq!(plant.odom_twist(), Twist::default());
        let turn = Twist {
            v: 0.3,
            vy: 0.0,
            w: -0.2,
        };
        plant.command(100_000, turn);
        plant.advance(400_000);
        assert_eq!((plant.velocity(), plant.odom_twist()), (turn, turn));
        // 0.5 s and more after it: mobile_robot_simulator still publishes it as the twist.
        plant.advance(700_000);
        plant.advance(60_000_000);
        assert_eq!(plant.velocity(), Twist::default());
        assert_eq!(plant.odom_twist(), turn);
    }

    #[test]
    fn ideal_plant_replaces_long_gaps_with_a_tenth_of_a_second() {
        let mut plant = IdealPlant::new(Pose2::default());
        plant.command(100_000, forward(1.0));
        plant.command(2_000_000, forward(1.0));
        assert_eq!(plant.true_pose().x, 0.2);
    }
}
