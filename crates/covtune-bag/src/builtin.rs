//! Built-in message definitions, for bags that carry none (rosbag2 SQLite before Jazzy) or
//! carry an incomplete one.
//!
//! The texts are those of the ROS packages (comments and constants dropped). ROS 1 and ROS 2
//! differ only in `std_msgs/Header` (ROS 1: `uint32 seq` and a `time` stamp; ROS 2: a
//! `builtin_interfaces/Time` stamp, no `seq`) and in `builtin_interfaces`, which only ROS 2
//! has; every other text names `Header` and so takes the dialect's. tracking_pid's messages
//! are those of nobleo/tracking_pid (ROS 1, `msg/traj_point.msg` and `msg/PidDebug.msg`); the
//! ROS 2 variant has the same fields with the ROS 2 header.

use crate::schema::Dialect;

/// `(name, text)` of the definitions that are the same in both dialects.
const COMMON: &[(&str, &str)] = &[
    ("std_msgs/Float64", "float64 data\n"),
    ("std_msgs/Int8", "int8 data\n"),
    ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
    (
        "geometry_msgs/Quaternion",
        "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
    ),
    (
        "geometry_msgs/Pose",
        "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
    ),
    (
        "geometry_msgs/PoseStamped",
        "Header header\ngeometry_msgs/Pose pose\n",
    ),
    (
        "geometry_msgs/PoseWithCovariance",
        "geometry_msgs/Pose pose\nfloat64[36] covariance\n",
    ),
    (
        "geometry_msgs/PoseWithCovarianceStamped",
        "Header header\ngeometry_msgs/PoseWithCovariance pose\n",
    ),
    (
        "geometry_msgs/Twist",
        "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n",
    ),
    (
        "geometry_msgs/TwistStamped",
        "Header header\ngeometry_msgs/Twist twist\n",
    ),
    (
        "geometry_msgs/TwistWithCovariance",
        "geometry_msgs/Twist twist\nfloat64[36] covariance\n",
    ),
    (
        "geometry_msgs/Transform",
        "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
    ),
    (
        "geometry_msgs/TransformStamped",
        "Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
    ),
    (
        "nav_msgs/Odometry",
        "Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n\
         geometry_msgs/TwistWithCovariance twist\n",
    ),
    (
        "nav_msgs/Path",
        "Header header\ngeometry_msgs/PoseStamped[] poses\n",
    ),
    (
        "tf2_msgs/TFMessage",
        "geometry_msgs/TransformStamped[] transforms\n",
    ),
    (
        "sensor_msgs/JointState",
        "Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
    ),
    (
        "sensor_msgs/Imu",
        "Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\n\
         geometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\n\
         geometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance\n",
    ),
    (
        "sensor_msgs/LaserScan",
        "Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\n\
         float32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\n\
         float32[] ranges\nfloat32[] intensities\n",
    ),
    (
        "tracking_pid/traj_point",
        "std_msgs/Float64 time\nstd_msgs/Int8 controller\ngeometry_msgs/PoseStamped pose\n\
         geometry_msgs/Twist velocity\ngeometry_msgs/Twist acceleration\n",
    ),
    (
        "tracking_pid/PidDebug",
        "geometry_msgs/Twist error\ngeometry_msgs/Twist proportional\n\
         geometry_msgs/Twist integral\ngeometry_msgs/Twist derivative\n\
         geometry_msgs/Twist feedforward\ngeometry_msgs/Twist raw_error\n\
         float32 scale_long_control\n",
    ),
];

/// ROS 1 only.
const ROS1: &[(&str, &str)] = &[
    (
        "std_msgs/Header",
        "uint32 seq\ntime stamp\nstring frame_id\n",
    ),
    // ROS 1's tf (not tf2) publishes the same layout under this name.
    (
        "tf/tfMessage",
        "geometry_msgs/TransformStamped[] transforms\n",
    ),
];

/// ROS 2 only.
const ROS2: &[(&str, &str)] = &[
    (
        "std_msgs/Header",
        "builtin_interfaces/Time stamp\nstring frame_id\n",
    ),
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"),
    ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec\n"),
];

/// The built-in definition text of `name` (`pkg/Type`) in `dialect`, if there is one.
pub fn definition(name: &str, dialect: Dialect) -> Option<&'static str> {
    let own = match dialect {
        Dialect::Ros1 => ROS1,
        Dialect::Ros2 => ROS2,
    };
    own.iter()
        .chain(COMMON)
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}

/// Every type name with a built-in definition in both dialects (`pkg/Type`).
pub fn names() -> impl Iterator<Item = &'static str> {
    COMMON.iter().map(|(n, _)| *n)
}
