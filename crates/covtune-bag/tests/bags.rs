//! covtune-bag against real and independently written bags, and against broken ones.
//!
//! - The real bag: `shared/real-data/fuse-turtlebot3.bag` beside the workspace (never copied
//!   into it), a ROS 1 bag of a TurtleBot3 in Gazebo.
//! - Bags written at test time by the Python `rosbags` library (and, for what it cannot
//!   write, the Python `mcap` package) from `tests/write_bags.py`, with known values.
//! - Both cut at several lengths and with flipped bytes: an error or a result, never a panic
//!   or a hang.
//!
//! Missing inputs (the real bag, the Python venv) skip a test with a visible message, unless
//! the environment variable `CI` is set: then they fail it.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use covtune_bag::{Bag, Definition, Format, Stamp};

/// The workspace root (two levels above this crate).
fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Returns the path if it exists; else skips (saying why on the terminal, past the test
/// harness's capture) or, under CI, fails.
fn require(path: PathBuf, what: &str) -> Option<PathBuf> {
    if path.exists() {
        return Some(path);
    }
    let msg = format!("{what} not found at {}", path.display());
    if std::env::var_os("CI").is_some() {
        panic!("{msg} (CI is set: the test cannot be skipped)");
    }
    // Straight to stderr: `eprintln!` would be captured and shown only on failure.
    let _ = writeln!(std::io::stderr(), "SKIPPED: {msg}");
    None
}

/// `COVTUNE_REAL_DATA`, else `shared/real-data` beside the workspace (where CI and the main
/// checkout have it).
fn real_data() -> PathBuf {
    std::env::var_os("COVTUNE_REAL_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join("../shared/real-data"))
}

fn real_bag() -> Option<PathBuf> {
    require(
        real_data().join("fuse-turtlebot3.bag"),
        "the real bag fuse-turtlebot3.bag (set COVTUNE_REAL_DATA to its folder)",
    )
}

// Expected numbers of the real bag, read with Python rosbags 0.11.9 (`rosbags.rosbag1.Reader`
// and the Noetic typestore's `deserialize_ros1`) from the same file; `repr()` of the floats,
// so they are exact.
const START_NS: u64 = 112_540_000_000;
// rosbags' `end_time` is 203880780308: one past the last message, which is at ...307.
const END_NS: u64 = 203_880_780_307;

#[test]
fn real_bag_lists_its_topics_with_counts_types_and_times() {
    let Some(path) = real_bag() else { return };
    let t0 = Instant::now();
    let bag = Bag::open(&path).unwrap();
    assert_eq!(bag.format(), Format::Ros1);
    assert!(bag.truncated().is_none());
    let got: Vec<(&str, &str, u64)> = bag
        .topics()
        .iter()
        .map(|t| (t.name.as_str(), t.type_name.as_str(), t.count))
        .collect();
    assert_eq!(
        got,
        [
            ("/cmd_vel", "geometry_msgs/Twist", 2335),
            ("/imu", "sensor_msgs/Imu", 2253),
            ("/joint_states", "sensor_msgs/JointState", 2741),
            ("/odom", "nav_msgs/Odometry", 2741),
            ("/scan", "sensor_msgs/LaserScan", 457),
        ]
    );
    for t in bag.topics() {
        assert_eq!(t.definition, Definition::Bag, "{}", t.name);
        assert_eq!(t.encoding, "ros1");
    }
    let info = bag.info();
    assert_eq!(info.message_count, 10_527);
    assert_eq!(info.start_ns, Some(START_NS));
    assert_eq!(info.end_ns, Some(END_NS));
    assert!((info.duration_s() - 91.340_780_307).abs() < 1e-9);
    let odom = bag.topic("/odom").unwrap();
    assert_eq!(odom.first_ns, Some(112_540_000_000));
    assert_eq!(odom.last_ns, Some(203_880_780_307));
    let text = info.to_string();
    assert!(
        text.contains("ROS 1 bag (format 2.0, 7 chunks: bz2 x7)"),
        "{text}"
    );
    assert!(text.contains("duration:    91.341 s"), "{text}");
    assert!(text.contains("start:       112.540000 s"), "{text}");
    println!("{text}");
    // Everything, decoded: well under a second in the dev profile.
    let mut n = 0;
    for t in bag.topics() {
        for m in bag.messages(&t.name).unwrap() {
            m.unwrap();
            n += 1;
        }
    }
    assert_eq!(n, 10_527);
    let took = t0.elapsed();
    println!("open + decode all: {took:?}");
    assert!(took < Duration::from_secs(3), "{took:?}");
}

#[test]
fn real_bag_values_match_an_independent_reader() {
    let Some(path) = real_bag() else { return };
    let bag = Bag::open(&path).unwrap();
    let v = bag.series("/cmd_vel.linear.x", Stamp::Record).unwrap();
    assert_eq!(v.t.len(), 2335);
    assert_eq!(v.v[0], 0.0);
    assert_eq!(v.t[100], 114.992_849_594);
    assert_eq!(v.v[100], 0.203_536_778_688_430_8);
    let w = bag.series("/cmd_vel.angular.z", Stamp::Record).unwrap();
    assert_eq!(w.v[100], -0.5);
    // Odometry message 1000: header seq 4364, stamp 145.872 s, record time 145.898465068 s.
    let odom: Vec<_> = bag.messages("/odom").unwrap().collect();
    let m = odom[1000].as_ref().unwrap();
    assert_eq!(m.time_ns, 145_898_465_068);
    let stamp = m.header_stamp().unwrap();
    assert_eq!((stamp.sec, stamp.nsec), (145, 872_000_000));
    let x = bag
        .series("/odom.pose.pose.position.x", Stamp::Header)
        .unwrap();
    assert_eq!(x.v[1000], 0.451_622_028_779_874_84);
    assert_eq!(x.t[1000], 145.872);
    let wz = bag
        .series("/odom.twist.twist.angular.z", Stamp::Record)
        .unwrap();
    assert_eq!(wz.v[1000], 0.055_815_000_867_388_04);
    let seq = bag.series("/odom.header.seq", Stamp::Record).unwrap();
    assert_eq!(seq.v[0], 3364.0);
    assert_eq!(seq.v[2740], 6104.0);
    let poses = bag.poses("/odom", Stamp::Record).unwrap();
    assert_eq!(poses.poses.len(), 2741);
    let p = poses.poses[1000];
    assert_eq!(p.y, 1.306_793_977_687_982_4);
    // rosbags' atan2 of the same quaternion, with Python's floats: 1.9035196261161187.
    assert!((p.yaw - 1.903_519_626_116_118_7).abs() < 1e-15, "{}", p.yaw);
    let right = bag
        .series("/joint_states.position[1]", Stamp::Record)
        .unwrap();
    assert_eq!(right.v[2740], 762.310_941_994_546_6);
    let scan = bag.series("/scan.ranges[0]", Stamp::Record).unwrap();
    assert_eq!(scan.v[0], f64::from(0.743_858_4_f32));
    let imu = bag
        .series("/imu.angular_velocity.z", Stamp::Record)
        .unwrap();
    assert_eq!(imu.v[0], 0.001_462_349_746_988_955_9);
}

#[test]
fn real_bag_errors_list_what_the_bag_has() {
    let Some(path) = real_bag() else { return };
    let bag = Bag::open(&path).unwrap();
    let e = bag.series("/cmd_vell.linear.x", Stamp::Record).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("fuse-turtlebot3.bag"), "{msg}");
    assert!(
        msg.contains("/cmd_vel (geometry_msgs/Twist)") && msg.contains("/odom"),
        "{msg}"
    );
    let msg = bag
        .series("/cmd_vel.linear.q", Stamp::Record)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("no field `q`") && msg.contains("x (float64)"),
        "{msg}"
    );
    // The bag's joint states have positions only: velocity[0] is past the end of message 0.
    let msg = bag
        .series("/joint_states.velocity[0]", Stamp::Record)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("message 0") && msg.contains("`velocity` has 0 elements"),
        "{msg}"
    );
    let msg = bag
        .series("/cmd_vel.linear.x", Stamp::Header)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("header"), "{msg}");
}
