//! Planar geometry shared by every stage of the pipeline: poses, angle wrapping and the
//! quaternion <-> yaw conversions that upstream (ROS tf) applies to every pose it passes on.

use std::f64::consts::PI;

/// A planar pose in the map frame.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Pose2 {
    /// Position along the map x axis [m].
    pub x: f64,
    /// Position along the map y axis [m].
    pub y: f64,
    /// Heading, counter-clockwise from the map x axis [rad].
    pub yaw: f64,
}

impl Pose2 {
    /// A pose from its position [m] and heading [rad].
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }
}

/// Wraps an angle into (-pi, pi], as ROS `angles::normalize_angle` does.
pub fn normalize_angle(angle: f64) -> f64 {
    // angles::normalize_angle_positive, then shift the upper half down.
    let two_pi = 2.0 * PI;
    let positive = ((angle % two_pi) + two_pi) % two_pi;
    if positive > PI {
        positive - two_pi
    } else {
        positive
    }
}

/// Wraps an angle difference into [-pi, pi) the way upstream's Python interpolator does:
/// `((d + pi) % 2pi) - pi` with Python's floored modulo, so a turn of exactly pi becomes -pi.
pub fn wrap_floored(delta: f64) -> f64 {
    (delta + PI).rem_euclid(2.0 * PI) - PI
}

/// A unit quaternion (x, y, z, w) for a rotation of `yaw` about the z axis, as
/// `tf::createQuaternionMsgFromYaw` builds it.
pub fn quaternion_from_yaw(yaw: f64) -> [f64; 4] {
    let half = 0.5 * yaw;
    [0.0, 0.0, half.sin(), half.cos()]
}

/// The yaw of a quaternion (x, y, z, w), as `tf.transformations.euler_from_quaternion` with
/// axes `sxyz` computes it (roll and pitch are discarded). A quaternion of (near) zero norm
/// reads as the identity, as upstream's does.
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

/// A yaw as it reaches upstream's interpolator after a round trip through a quaternion message.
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
}
