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

/// ROS tf's C++ arithmetic, as a yardstick: tracking_pid's controller reads every heading
/// through a `tf::Transform` (a quaternion turned into a matrix and back), which covtune does
/// not; the tests here measure what that costs (ARCHITECTURE.md, "The last ulp").
#[cfg(test)]
mod tf_reference {
    use super::*;

    /// A rotation as ROS tf's C++ `tf::Transform` holds it: its `Matrix3x3` basis, rows
    /// `[m_el[0], m_el[1], m_el[2]]`, with tf's arithmetic to the last bit (`LinearMath`,
    /// geometry noetic-devel). tracking_pid's controller reads every heading through one.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub(super) struct TfBasis(pub [[f64; 3]; 3]);

    impl TfBasis {
        /// `Matrix3x3::setRotation` of a quaternion (x, y, z, w): `s = 2 / length2`, then
        /// `1 - (yy + zz)`, `xy - wz`, ... (tf's `tf::Transform(q, origin)`,
        /// `Transform::setRotation`).
        pub(super) fn from_quaternion(q: [f64; 4]) -> Self {
            let [x, y, z, w] = q;
            let d = x * x + y * y + z * z + w * w;
            let s = 2.0 / d;
            let (xs, ys, zs) = (x * s, y * s, z * s);
            let (wx, wy, wz) = (w * xs, w * ys, w * zs);
            let (xx, xy, xz) = (x * xs, x * ys, x * zs);
            let (yy, yz, zz) = (y * ys, y * zs, z * zs);
            Self([
                [1.0 - (yy + zz), xy - wz, xz + wy],
                [xy + wz, 1.0 - (xx + zz), yz - wx],
                [xz - wy, yz + wx, 1.0 - (xx + yy)],
            ])
        }

        /// `Matrix3x3::getRotation`: the quaternion (x, y, z, w) back from the matrix, by its
        /// trace (`tf::Transform::getRotation`).
        pub(super) fn rotation(&self) -> [f64; 4] {
            let m = &self.0;
            let trace = m[0][0] + m[1][1] + m[2][2];
            let mut q = [0.0; 4];
            if trace > 0.0 {
                let s = (trace + 1.0).sqrt();
                q[3] = s * 0.5;
                let s = 0.5 / s;
                q[0] = (m[2][1] - m[1][2]) * s;
                q[1] = (m[0][2] - m[2][0]) * s;
                q[2] = (m[1][0] - m[0][1]) * s;
            } else {
                let i = if m[0][0] < m[1][1] {
                    if m[1][1] < m[2][2] { 2 } else { 1 }
                } else if m[0][0] < m[2][2] {
                    2
                } else {
                    0
                };
                let (j, k) = ((i + 1) % 3, (i + 2) % 3);
                let s = (m[i][i] - m[j][j] - m[k][k] + 1.0).sqrt();
                q[i] = s * 0.5;
                let s = 0.5 / s;
                q[3] = (m[k][j] - m[j][k]) * s;
                q[j] = (m[j][i] + m[i][j]) * s;
                q[k] = (m[k][i] + m[i][k]) * s;
            }
            q
        }

        /// The yaw of `getRPY` (`getEulerYPR`, solution 1) \[rad\]: `atan2(m10 / cos(pitch), m00 /
        /// cos(pitch))` with `pitch = -asin(m20)`, and 0 at the gimbal lock `|m20| >= 1`. This is
        /// `tf::getYaw` of the basis's quaternion.
        pub(super) fn yaw(&self) -> f64 {
            let m = &self.0;
            if m[2][0].abs() >= 1.0 {
                return 0.0;
            }
            let pitch = -m[2][0].asin();
            (m[1][0] / pitch.cos()).atan2(m[0][0] / pitch.cos())
        }

        /// `v * m_basis` (`Matrix3x3::tdotx`, `tdoty`, `tdotz`): `v` in the basis's frame, as
        /// `Transform::inverseTimes` rotates the difference of the origins.
        pub(super) fn transpose_times(&self, v: [f64; 3]) -> [f64; 3] {
            let m = &self.0;
            [
                m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
                m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
                m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
            ]
        }
    }

    /// `tf::getYaw` of a quaternion (x, y, z, w) \[rad\]: the yaw of its `Matrix3x3` (C++ tf;
    /// the Python `euler_from_quaternion`, [`yaw_from_quaternion`], rounds differently).
    pub(super) fn tf_get_yaw(q: [f64; 4]) -> f64 {
        TfBasis::from_quaternion(q).yaw()
    }

    /// The rotation of base_link as tracking_pid's node receives it, for a base heading `yaw`
    /// \[rad\]: mobile_robot_simulator's `createQuaternionMsgFromYaw(th)`, held in a tf1
    /// `StampedTransform` (a matrix) and broadcast as that matrix's quaternion
    /// (`transformStampedTFToMsg` calls `getRotation`); tf2's lookup through the identity
    /// map -> odom leaves it as it is.
    pub(super) fn tf_broadcast_quaternion(yaw: f64) -> [f64; 4] {
        TfBasis::from_quaternion(quaternion_from_yaw(yaw)).rotation()
    }

    /// The heading \[rad\] tracking_pid's controller reads from a setpoint published with yaw
    /// `yaw`: the interpolator's `quaternion_from_euler(0, 0, yaw)`, held in the node's
    /// `tf::Transform`, read back with `tf::getYaw(goal.getRotation())` (matrix, quaternion,
    /// matrix again). Within (-pi, pi].
    pub(super) fn tf_goal_yaw(yaw: f64) -> f64 {
        tf_get_yaw(TfBasis::from_quaternion(quaternion_from_yaw(yaw)).rotation())
    }

    /// Yaws over four turns either way, 20001 of them.
    fn sweep() -> Vec<f64> {
        (0..=20_000)
            .map(|i| -4.0 * PI + 8.0 * PI * f64::from(i) / 20_000.0)
            .collect()
    }

    /// The largest of `f` over `yaws`.
    fn largest(yaws: &[f64], f: impl Fn(f64) -> f64) -> f64 {
        yaws.iter().map(|&y| f(y)).fold(0.0, f64::max)
    }

    #[test]
    fn reading_headings_through_tfs_matrices_moves_them_by_at_most_a_few_ulps() {
        let yaws = sweep();
        // The setpoint's heading as the controller reads it, against covtune's wrapped yaw
        // (equal angles: compared modulo 2 pi, so pi and -pi agree).
        let goal = largest(&yaws, |y| {
            normalize_angle(tf_goal_yaw(y) - normalize_angle(y)).abs()
        });
        // The base's heading through mobile_robot_simulator's broadcast and tf's getYaw.
        let pose = largest(&yaws, |y| {
            normalize_angle(tf_get_yaw(tf_broadcast_quaternion(y)) - y).abs()
        });
        // `inverseTimes` of an offset of 0.8 m through the broadcast basis, against
        // covtune's cos/sin rotation [m].
        let (dx, dy) = (0.7, -0.4);
        let inverse = largest(&yaws, |y| {
            let basis = TfBasis::from_quaternion(tf_broadcast_quaternion(y));
            let tf = basis.transpose_times([dx, dy, 0.0]);
            let (s, c) = y.sin_cos();
            (tf[0] - (c * dx + s * dy))
                .abs()
                .max((tf[1] - (-s * dx + c * dy)).abs())
        });
        eprintln!("goal {goal:e} rad, pose {pose:e} rad, inverseTimes {inverse:e} m");
        // ARCHITECTURE.md, "The last ulp": the sizes stated there. The headings differ (on
        // some yaws) by at most 4 ulps of pi, 2^-49 rad; the rotated offset by under 1e-15 m.
        let four_ulps_of_pi = 8.0 * f64::EPSILON;
        assert!(goal > 0.0 && goal <= four_ulps_of_pi, "{goal:e}");
        assert!(pose > 0.0 && pose <= four_ulps_of_pi, "{pose:e}");
        assert!(inverse > 0.0 && inverse < 1e-15, "{inverse:e}");
    }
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
