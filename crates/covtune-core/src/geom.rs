//! Planar geometry shared by every stage of the pipeline: poses as rigid transforms on
//! nalgebra, angle wrapping, and the quaternion <-> yaw conversions that upstream (ROS tf)
//! applies to every pose it passes on.
//!
//! # Frames
//! Names follow rerun's CODE_STYLE: a transform is named after the frames it maps between
//! (`world_from_robot`), a point after the frame it is expressed in (`goal_in_robot`), so
//! `world_from_robot * goal_in_robot` is a point in `world`. The frames:
//! - `world`: the map frame (ROS `map`): x right, y up, yaw counter-clockwise from x, metres.
//! - `robot`: base_link, x forward.
//! - `control_point`: the robot frame moved `l` forward (tracking_pid's control point).
//! - `goal`, `carrot`: the setpoint the interpolator publishes; `start`, `end`: a section's
//!   endpoints on the path.

use std::f64::consts::PI;

pub use nalgebra::{Isometry2, Point2, UnitComplex, Vector2};

/// A planar pose: the rigid transform `parent_from_child` of a frame, as position \[m\] and
/// heading \[rad\] in the parent frame.
///
/// The heading is kept as a number, not as a rotation: it is *unwrapped* wherever upstream keeps
/// it so (mobile_robot_simulator integrates `th` freely, the interpolator adds yaw changes to the
/// section's start yaw), and a rotation would wrap it. Frame algebra goes through
/// [`Pose2::isometry`], whose rotation is built from the heading's sine and cosine as tf does.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Pose2 {
    /// Position along the parent frame's x axis \[m\].
    pub x: f64,
    /// Position along the parent frame's y axis \[m\].
    pub y: f64,
    /// Heading, counter-clockwise from the parent frame's x axis \[rad\], not wrapped.
    pub yaw: f64,
}

impl Pose2 {
    /// A pose from its position \[m\] and heading \[rad\].
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }

    /// The pose as the rigid transform `parent_from_child`.
    pub fn isometry(&self) -> Isometry2<f64> {
        Isometry2::new(Vector2::new(self.x, self.y), self.yaw)
    }

    /// The child frame's origin in the parent frame \[m\].
    pub fn position(&self) -> Point2<f64> {
        Point2::new(self.x, self.y)
    }

    /// The rotation of the child frame in the parent frame.
    pub fn rotation(&self) -> UnitComplex<f64> {
        UnitComplex::new(self.yaw)
    }
}

/// A rectangle of the map frame \[m\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Smallest x \[m\].
    pub min_x: f64,
    /// Smallest y \[m\].
    pub min_y: f64,
    /// Largest x \[m\].
    pub max_x: f64,
    /// Largest y \[m\].
    pub max_y: f64,
}

impl Bounds {
    /// Whether (`x`, `y`) lies inside \[m\].
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.min_x && x <= self.max_x && y >= self.min_y && y <= self.max_y
    }
}

/// Wraps an angle \[rad\] into (-pi, pi], bit for bit as ROS Noetic's
/// `angles::normalize_angle` (angles 1.9.13): `fmod(a + pi, 2pi)`, then shifted by pi. (The
/// older form, `fmod(fmod(a, 2pi) + 2pi, 2pi)`, differs by up to 9e-16 on a third of inputs.)
pub fn normalize_angle(angle: f64) -> f64 {
    // Rust's `%` on floats is C's fmod.
    let result = (angle + PI) % (2.0 * PI);
    if result <= 0.0 {
        result + PI
    } else {
        result - PI
    }
}

/// Wraps an angle difference into [-pi, pi) the way upstream's Python interpolator does:
/// `((d + pi) % 2pi) - pi` with Python's floored modulo, so a turn of exactly pi becomes -pi.
pub fn wrap_floored(delta: f64) -> f64 {
    (delta + PI).rem_euclid(2.0 * PI) - PI
}

/// A unit quaternion (x, y, z, w) for a rotation of `yaw` \[rad\] about the z axis, as
/// `tf::createQuaternionMsgFromYaw` builds it.
pub fn quaternion_from_yaw(yaw: f64) -> [f64; 4] {
    let half = 0.5 * yaw;
    [0.0, 0.0, half.sin(), half.cos()]
}

/// The yaw \[rad\] of a quaternion (x, y, z, w), as `tf.transformations.euler_from_quaternion`
/// with axes `sxyz` computes it (roll and pitch are discarded). A quaternion of (near) zero
/// norm reads as the identity, as upstream's does.
pub fn yaw_from_quaternion(q: [f64; 4]) -> f64 {
    let [x, y, z, w] = q;
    let n = x * x + y * y + z * z + w * w;
    let eps = f64::EPSILON * 4.0;
    if n < eps {
        return 0.0;
    }
    let s = (2.0 / n).sqrt();
    let (x, y, z, w) = (x * s, y * s, z * s, w * s);
    let m00 = 1.0 - y * y - z * z;
    let m10 = x * y + z * w;
    let cy = (m00 * m00 + m10 * m10).sqrt();
    if cy > eps { m10.atan2(m00) } else { 0.0 }
}

/// A yaw \[rad\] as it reaches upstream's interpolator after a round trip through a quaternion
/// message.
pub fn yaw_through_quaternion(yaw: f64) -> f64 {
    yaw_from_quaternion(quaternion_from_yaw(yaw))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floored_wrap_sends_a_half_turn_clockwise() {
        assert_eq!(wrap_floored(PI), -PI);
        assert!((wrap_floored(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_floored(-0.1) + 0.1).abs() < 1e-15);
    }

    #[test]
    fn normalize_angle_is_noetics_to_the_last_bit() {
        // C's fmod (Python's math.fmod) on Noetic's formula gives these; the pre-Noetic form
        // gives 0.001000000000000334 and 0.09999999999999964.
        assert_eq!(normalize_angle(0.001), 0.0009999999999998899);
        assert_eq!(normalize_angle(0.1), 0.10000000000000009);
        assert_eq!(normalize_angle(4.0), -2.2831853071795862);
        assert_eq!(normalize_angle(-0.7), -0.7000000000000002);
        assert_eq!(normalize_angle(2.0 * PI), 0.0);
    }

    #[test]
    fn normalize_angle_keeps_pi_positive() {
        assert_eq!(normalize_angle(PI), PI);
        assert!((normalize_angle(-PI) - PI).abs() < 1e-12);
        assert!((normalize_angle(2.5 * PI) - 0.5 * PI).abs() < 1e-12);
    }

    #[test]
    fn malformed_roll_quaternion_reads_yaw_zero() {
        // tracking_pid's interpolator test starts with (x = 1, w = 0): a half roll, yaw 0.
        assert_eq!(yaw_from_quaternion([1.0, 0.0, 0.0, 0.0]), 0.0);
    }

    #[test]
    fn yaw_round_trip_maps_three_half_pi_to_minus_half_pi() {
        let yaw = yaw_through_quaternion(1.5 * PI);
        assert!((yaw + 0.5 * PI).abs() < 1e-12, "{yaw}");
    }

    #[test]
    fn inverse_transform_is_upstreams_inverse_times_bit_for_bit() {
        // tf's `a.inverseTimes(b)` rotates `b - a` by a's transposed basis; nalgebra's
        // `inverse_transform_point` subtracts first too, so the two agree to the last bit.
        for (robot, goal) in [
            (Pose2::new(1.3, -0.7, 2.9), Pose2::new(-4.1, 2.2, 0.0)),
            (
                Pose2::new(-24.625, 4.125, -PI),
                Pose2::new(-24.5, 4.375, 1.0),
            ),
            (Pose2::new(0.1, 0.2, 123.4), Pose2::new(0.3, 0.1, -7.0)),
        ] {
            let (s, c) = robot.yaw.sin_cos();
            let (dx, dy) = (goal.x - robot.x, goal.y - robot.y);
            let by_hand = [c * dx + s * dy, -s * dx + c * dy];
            let goal_in_robot = robot.isometry().inverse_transform_point(&goal.position());
            assert_eq!([goal_in_robot.x, goal_in_robot.y], by_hand);
        }
    }

    #[test]
    fn a_point_ahead_of_the_robot_lands_along_its_heading() {
        let world_from_robot = Pose2::new(2.0, 1.0, PI / 2.0).isometry();
        let ahead_in_world = world_from_robot * Point2::new(0.5, 0.0);
        assert!((ahead_in_world.x - 2.0).abs() < 1e-15);
        assert!((ahead_in_world.y - 1.5).abs() < 1e-15);
    }
}
