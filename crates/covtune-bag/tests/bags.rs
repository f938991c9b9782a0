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

// Helpers of tests: a panic there is the failure report.
#![allow(clippy::unwrap_used, clippy::expect_used)]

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
    let (t0, cpu0) = (Instant::now(), thread_cpu());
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
    let cpu = thread_cpu().zip(cpu0).map(|(b, a)| b - a);
    println!("open + decode all: {took:?} ({cpu:?} of CPU)");
    // The CPU time where the system gives it: the wall clock of a test sharing the machine's
    // cores with other builds says little (only that nothing hangs).
    match cpu {
        Some(cpu) => assert!(cpu < Duration::from_secs(1), "{cpu:?} of CPU"),
        None => assert!(took < Duration::from_secs(3), "{took:?}"),
    }
    assert!(took < Duration::from_secs(60), "{took:?}");
}

/// CPU time of the calling thread (user + system), from Linux's /proc; `None` elsewhere.
fn thread_cpu() -> Option<Duration> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    // Fields after the command name (which is in parentheses): utime and stime are the 12th
    // and 13th, in clock ticks of 10 ms (USER_HZ, 100 on Linux).
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split(' ').collect();
    let ticks: u64 = fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?;
    Some(Duration::from_millis(ticks * 10))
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

// ---- Bags written by an independent writer (tests/write_bags.py) ----

use std::sync::OnceLock;

use covtune_bag::{PathSelect, Value};

/// `COVTUNE_ROSBAGS_PYTHON`, else the venv `~/.cache/covtune-rosbags` (README, Set-up).
fn rosbags_python() -> Option<PathBuf> {
    let path = std::env::var_os("COVTUNE_ROSBAGS_PYTHON")
        .map(PathBuf::from)
        .or_else(|| {
            std::env::var_os("HOME")
                .map(|h| Path::new(&h).join(".cache/covtune-rosbags/bin/python"))
        })?;
    require(
        path,
        "Python with rosbags and mcap (python3 -m venv ~/.cache/covtune-rosbags; \
         pip install rosbags==0.11.9 mcap==1.6.0; or set COVTUNE_ROSBAGS_PYTHON)",
    )
}

/// The folder of bags `write_bags.py` writes, once per test run (in cargo's temporary folder
/// for integration tests, emptied first).
fn written() -> Option<&'static Path> {
    static DIR: OnceLock<Option<PathBuf>> = OnceLock::new();
    DIR.get_or_init(|| {
        let python = rosbags_python()?;
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("covtune-bag-written");
        let _ = std::fs::remove_dir_all(&dir);
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/write_bags.py");
        let out = std::process::Command::new(&python)
            .arg(&script)
            .arg(&dir)
            .output()
            .unwrap_or_else(|e| panic!("running {} {}: {e}", python.display(), script.display()));
        assert!(
            out.status.success(),
            "write_bags.py failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        Some(dir)
    })
    .as_deref()
}

// The script's constants and formulas (see write_bags.py).
const T0: u64 = 1_700_000_000_000_000_000;
const MS: u64 = 1_000_000;

fn secs(ns: u64) -> f64 {
    // As RosTime::as_secs_f64 and Message::time_s compute it.
    (ns / 1_000_000_000) as f64 + (ns % 1_000_000_000) as f64 * 1e-9
}

fn record_s(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

/// What kind of file each written bag is: (name, format, encoding, a piece of its detail).
const WRITTEN: &[(&str, Format, &str, &str)] = &[
    ("ros1_none.bag", Format::Ros1, "ros1", "chunks: none x"),
    ("ros1_bz2.bag", Format::Ros1, "ros1", "chunks: bz2 x"),
    ("ros1_lz4.bag", Format::Ros1, "ros1", "chunks: lz4 x"),
    (
        "ros2_sqlite",
        Format::Ros2Sqlite,
        "cdr",
        "with message definitions",
    ),
    (
        "ros2_sqlite_zstd_messages",
        Format::Ros2Sqlite,
        "cdr",
        "messages compressed with zstd",
    ),
    (
        "ros2_sqlite_humble",
        Format::Ros2Sqlite,
        "cdr",
        "no message definitions",
    ),
    (
        "ros2_sqlite/ros2_sqlite.db3",
        Format::Ros2Sqlite,
        "cdr",
        "1 database",
    ),
    // The .db3 alone still takes the compression its folder's metadata.yaml states.
    (
        "ros2_sqlite_zstd_messages/ros2_sqlite_zstd_messages.db3",
        Format::Ros2Sqlite,
        "cdr",
        "messages compressed with zstd",
    ),
    (
        "ros2_mcap",
        Format::Ros2Mcap,
        "cdr",
        "1 chunk: none x1, summary",
    ),
    (
        "ros2_mcap_zstd",
        Format::Ros2Mcap,
        "cdr",
        "1 chunk: zstd x1, summary",
    ),
    ("lz4.mcap", Format::Mcap, "cdr", ": lz4 x"),
    ("zstd.mcap", Format::Mcap, "cdr", ": zstd x"),
    ("none.mcap", Format::Mcap, "cdr", ": none x"),
    (
        "unchunked.mcap",
        Format::Mcap,
        "cdr",
        "0 chunks, 40 messages outside chunks",
    ),
    ("ros1.mcap", Format::Mcap, "ros1", "profile ros1"),
    (
        "no_summary.mcap",
        Format::Mcap,
        "cdr",
        "zstd x1, no summary",
    ),
];

fn written_bag(name: &str) -> Option<Bag> {
    let dir = written()?;
    Some(Bag::open(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}")))
}

#[test]
fn written_bags_open_with_their_format_and_storage() {
    if written().is_none() {
        return;
    }
    for &(name, format, encoding, detail) in WRITTEN {
        let bag = written_bag(name).unwrap();
        let info = bag.info();
        assert_eq!(info.format, format, "{name}");
        assert!(info.storage.contains(detail), "{name}: {}", info.storage);
        assert!(info.truncated.is_none(), "{name}: {:?}", info.truncated);
        assert_eq!(info.message_count, 40, "{name}");
        let names: Vec<&str> = bag.topics().iter().map(|t| t.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "/cmd_vel",
                "/cmd_vel_stamped",
                "/joint_states",
                "/mixed",
                "/odom",
                "/plan",
                "/tf",
                "/tf_static"
            ],
            "{name}"
        );
        for t in bag.topics() {
            assert_eq!(t.encoding, encoding, "{name} {}", t.name);
            let expected = match (name, t.name.as_str()) {
                ("ros2_sqlite_humble", "/mixed") => None,
                ("ros2_sqlite_humble", _) => Some(Definition::BuiltIn),
                _ => Some(Definition::Bag),
            };
            match expected {
                Some(d) => assert_eq!(t.definition, d, "{name} {}", t.name),
                None => assert!(
                    matches!(&t.definition, Definition::Unavailable(why) if why.contains("covtune_test/Mixed")),
                    "{name}: {:?}",
                    t.definition
                ),
            }
        }
        assert_eq!(bag.topic("/odom").unwrap().type_name, "nav_msgs/Odometry");
        assert_eq!(info.start_ns, Some(T0), "{name}");
        assert_eq!(info.end_ns, Some(T0 + 2007 * MS), "{name}");
        let text = info.to_string();
        assert!(
            text.contains("start:       1700000000.000000 s (2023-11-14 22:13:20.000 UTC)"),
            "{text}"
        );
    }
}

#[test]
fn written_bags_hold_exactly_the_values_written() {
    if written().is_none() {
        return;
    }
    for &(name, _, encoding, _) in WRITTEN {
        let bag = written_bag(name).unwrap();
        check_written_values(name, &bag, encoding == "ros1");
    }
}

fn check_written_values(name: &str, bag: &Bag, ros1: bool) {
    // /cmd_vel: Twist i at T0 + i * 100 ms.
    let vx = bag.series("/cmd_vel.linear.x", Stamp::Record).unwrap();
    let wz = bag.series("/cmd_vel.angular.z", Stamp::Record).unwrap();
    assert_eq!(vx.t.len(), 10, "{name}");
    for i in 0..10u64 {
        let f = i as f64;
        assert_eq!(vx.t[i as usize], record_s(T0 + i * 100 * MS), "{name}");
        assert_eq!(vx.v[i as usize], 0.1 * f, "{name}");
        assert_eq!(wz.v[i as usize], -0.05 * f, "{name}");
    }
    // /cmd_vel_stamped: header stamps 270 ms before the record times.
    let st = bag
        .series("/cmd_vel_stamped.twist.linear.x", Stamp::Header)
        .unwrap();
    for (i, m) in bag.messages("/cmd_vel_stamped").unwrap().enumerate() {
        let m = m.unwrap();
        let i = i as u64;
        assert_eq!(m.time_ns, T0 + i * 100 * MS + 20 * MS, "{name}");
        let stamp_ns = T0 + i * 100 * MS - 250 * MS;
        let s = m.header_stamp().unwrap();
        assert_eq!(s.as_nanos(), i128::from(stamp_ns), "{name}");
        assert_eq!(st.t[i as usize], secs(stamp_ns), "{name}");
        assert_eq!(st.v[i as usize], 0.1 * i as f64, "{name}");
    }
    // /odom: pose (1.5 i, -0.25 i), yaw 0.3 i - 0.5, covariance k at k.
    let odom = bag.poses("/odom", Stamp::Header).unwrap();
    let qz = bag
        .series("/odom.pose.pose.orientation.z", Stamp::Record)
        .unwrap();
    let cov = bag
        .series("/odom.pose.covariance[35]", Stamp::Record)
        .unwrap();
    let tw = bag
        .series("/odom.twist.twist.linear.x", Stamp::Record)
        .unwrap();
    assert_eq!(odom.poses.len(), 5, "{name}");
    for i in 0..5u64 {
        let f = i as f64;
        let k = i as usize;
        let yaw = 0.3 * f - 0.5;
        assert_eq!(odom.t[k], secs(T0 + i * 200 * MS), "{name}");
        assert_eq!(odom.poses[k].x, f * 1.5, "{name}");
        assert_eq!(odom.poses[k].y, -f * 0.25, "{name}");
        assert!(
            (odom.poses[k].yaw - yaw).abs() < 1e-12,
            "{name}: {}",
            odom.poses[k].yaw
        );
        assert_eq!(qz.v[k], (yaw / 2.0).sin(), "{name}");
        assert_eq!(cov.v[k], 35.0, "{name}");
        assert_eq!(tw.v[k], 0.1 * f, "{name}");
    }
    if ros1 {
        let seq = bag.series("/odom.header.seq", Stamp::Record).unwrap();
        assert!(seq.v.iter().all(|&s| s == 7.0), "{name}");
    } else {
        let e = bag.series("/odom.header.seq", Stamp::Record).unwrap_err();
        assert!(
            e.to_string().contains("stamp (builtin_interfaces/Time)"),
            "{name}: {e}"
        );
    }
    // /joint_states: written newest first, read in time order.
    let p0 = bag
        .series("/joint_states.position[0]", Stamp::Record)
        .unwrap();
    let p1 = bag
        .series("/joint_states.position[1]", Stamp::Record)
        .unwrap();
    let v0 = bag
        .series("/joint_states.velocity[0]", Stamp::Record)
        .unwrap();
    let v1 = bag
        .series("/joint_states.velocity[1]", Stamp::Record)
        .unwrap();
    for i in 0..3u64 {
        let (f, k) = (i as f64, i as usize);
        assert_eq!(p0.t[k], record_s(T0 + i * 300 * MS), "{name}");
        assert_eq!((p0.v[k], p1.v[k]), (f, -f), "{name}");
        assert_eq!((v0.v[k], v1.v[k]), (0.5 * f, 0.25), "{name}");
    }
    let e = bag
        .series("/joint_states.effort[0]", Stamp::Record)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("message 0") && e.contains("`effort` has 0 elements"),
        "{name}: {e}"
    );
    let names = bag
        .messages("/joint_states")
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    assert_eq!(
        names
            .value
            .get(&covtune_bag::value::parse_path("name[1]").unwrap()),
        Some(Value::String("wheel_right_joint".into())),
        "{name}"
    );
    // TF: map->odom static (1, 2) turned 0.5; odom->base_link (0.1 i, 0) turned 0.1 i.
    let tf = bag.poses("tf:map->base_link", Stamp::Record).unwrap();
    let tf_h = bag.poses("tf:/map->/base_link", Stamp::Header).unwrap();
    assert_eq!(tf.poses.len(), 6, "{name}");
    for i in 0..6u64 {
        let (f, k) = (i as f64, i as usize);
        assert_eq!(tf.t[k], record_s(T0 + i * 100 * MS + 50 * MS), "{name}");
        assert_eq!(tf_h.t[k], secs(T0 + i * 100 * MS + 40 * MS), "{name}");
        let p = tf.poses[k];
        assert!(
            (p.x - (1.0 + 0.5f64.cos() * 0.1 * f)).abs() < 1e-12,
            "{name}: {p:?}"
        );
        assert!(
            (p.y - (2.0 + 0.5f64.sin() * 0.1 * f)).abs() < 1e-12,
            "{name}: {p:?}"
        );
        assert!((p.yaw - (0.5 + 0.1 * f)).abs() < 1e-12, "{name}: {p:?}");
    }
    let e = bag
        .poses("tf:map->laser", Stamp::Record)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("map->odom") && e.contains("odom->base_link"),
        "{name}: {e}"
    );
    let tx = bag
        .series("/tf.transforms[0].transform.translation.x", Stamp::Record)
        .unwrap();
    assert_eq!(tx.v[3], 0.1 * 3.0, "{name}");
    // /plan: the last path has 4 poses (j + 0.5, 2 j), yaw 0.25 j.
    let last = bag.path_poses("/plan", PathSelect::Last).unwrap();
    assert_eq!(last.len(), 1, "{name}");
    assert_eq!(last[0].frame_id, "map", "{name}");
    assert_eq!(last[0].time_s, record_s(T0 + 501 * MS), "{name}");
    assert_eq!(last[0].stamp_s, secs(T0 + 500 * MS), "{name}");
    assert_eq!(last[0].poses.len(), 4, "{name}");
    for (j, p) in last[0].poses.iter().enumerate() {
        let f = j as f64;
        assert_eq!((p.x, p.y), (f + 0.5 * 1.0, 2.0 * f), "{name}");
        assert!((p.yaw - 0.25 * f).abs() < 1e-12, "{name}");
    }
    let all = bag.path_poses("/plan", PathSelect::All).unwrap();
    assert_eq!(
        all.iter().map(|p| p.poses.len()).collect::<Vec<_>>(),
        [3, 4],
        "{name}"
    );
    // /mixed: every kind of field (no definition in a pre-Jazzy SQLite bag).
    if name == "ros2_sqlite_humble" {
        let e = bag.messages("/mixed").unwrap().next().unwrap().unwrap_err();
        assert!(e.to_string().contains("covtune_test/Mixed"), "{e}");
        return;
    }
    for (i, m) in bag.messages("/mixed").unwrap().enumerate() {
        let m = m.unwrap();
        let v = &m.value;
        let f = i as f64;
        let get = |p: &str| v.get(&covtune_bag::value::parse_path(p).unwrap()).unwrap();
        assert_eq!(get("label"), Value::String(format!("sample {i}")), "{name}");
        assert_eq!(get("triple[0]"), Value::Float(f + 0.5), "{name}");
        assert_eq!(get("triple[1]"), Value::Float(-1.0), "{name}");
        assert_eq!(get("triple[2]"), Value::Float(1e300), "{name}");
        assert_eq!(get("flag"), Value::Bool(i % 2 == 1), "{name}");
        assert_eq!(get("small"), Value::Int(-100 + i as i64), "{name}");
        assert_eq!(get("medium"), Value::UInt(65535 - i as u64), "{name}");
        assert_eq!(get("big"), Value::Int(-(1i64 << 62) + i as i64), "{name}");
        assert_eq!(
            get("ratio"),
            Value::Float(f64::from((0.1 * f) as f32)),
            "{name}"
        );
        assert_eq!(get("blob"), Value::Bytes(vec![i as u8, 255, 0]), "{name}");
        assert_eq!(get("points").array_len(), Some(i), "{name}");
        for j in 0..i {
            assert_eq!(
                get(&format!("points[{j}].x")),
                Value::Float(j as f64),
                "{name}"
            );
            assert_eq!(get(&format!("points[{j}].y")), Value::Float(f), "{name}");
            assert_eq!(get(&format!("points[{j}].z")), Value::Float(-1.0), "{name}");
        }
    }
    let flag = bag.series("/mixed.flag", Stamp::Record).unwrap();
    assert_eq!(flag.v, [0.0, 1.0, 0.0], "{name}");
    let blob = bag.series("/mixed.blob[1]", Stamp::Record).unwrap();
    assert_eq!(blob.v, [255.0; 3], "{name}");
}

// ---- Files cut short and bytes flipped: an error or a result, never a panic or a hang ----

/// Opens `path` and decodes every message of `topics` (all topics if empty), inside
/// `catch_unwind`; returns how many messages decoded, or the error text. Panics (failing the
/// test) with `case` if the reader panicked or took longer than `limit` of CPU time.
fn read_all(path: &Path, topics: &[&str], case: &str, limit: Duration) -> Result<usize, String> {
    let (t0, cpu0) = (Instant::now(), thread_cpu());
    let result = std::panic::catch_unwind(|| -> Result<usize, String> {
        let bag = Bag::open(path).map_err(|e| e.to_string())?;
        let _ = bag.info().to_string();
        let names: Vec<String> = if topics.is_empty() {
            bag.topics().iter().map(|t| t.name.clone()).collect()
        } else {
            topics.iter().map(|t| t.to_string()).collect()
        };
        let mut n = 0;
        for t in &names {
            let Ok(msgs) = bag.messages(t) else { continue };
            for m in msgs {
                if m.is_ok() {
                    n += 1;
                }
            }
        }
        let _ = bag.poses("tf:map->base_link", Stamp::Record);
        Ok(n)
    });
    // CPU time bounds the work; the wall clock (shared cores) only catches a hang.
    let took = t0.elapsed();
    if let Some(cpu) = thread_cpu().zip(cpu0).map(|(b, a)| b - a) {
        assert!(cpu < limit, "{case}: took {cpu:?} of CPU");
    }
    assert!(took < 6 * limit, "{case}: took {took:?}");
    match result {
        Ok(r) => r,
        Err(_) => panic!("{case}: the reader panicked"),
    }
}

/// Writes `bytes` as `name` into a fresh folder (a copy of `folder` when the file is part of a
/// ROS 2 bag folder) and returns what to open.
fn damaged(dir: &Path, name: &str, folder: Option<&Path>, bytes: &[u8]) -> PathBuf {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    match folder {
        Some(src) => {
            for e in std::fs::read_dir(src).unwrap() {
                let p = e.unwrap().path();
                std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
            }
            std::fs::write(dir.join(name), bytes).unwrap();
            dir.to_path_buf()
        }
        None => {
            std::fs::write(dir.join(name), bytes).unwrap();
            dir.join(name)
        }
    }
}

/// Cuts `file` at several lengths and flips bytes at spread positions, reading each.
fn cut_and_flip(label: &str, file: &Path, folder: Option<&Path>, topics: &[&str], flips: usize) {
    let bytes = std::fs::read(file).unwrap();
    let name = file.file_name().unwrap().to_str().unwrap();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("damaged-{label}"));
    let n = bytes.len();
    let limit = Duration::from_secs(10);
    let mut cuts = vec![0, 1, 8, 13, 20, 100, n / 4, n / 2, 3 * n / 4, n - 9, n - 1];
    cuts.retain(|&c| c < n);
    for cut in cuts {
        let p = damaged(&dir, name, folder, &bytes[..cut]);
        let _ = read_all(&p, topics, &format!("{label} cut at {cut} of {n}"), limit);
    }
    for k in 0..flips {
        // Spread over the file, and more densely over the first kilobyte (headers).
        let at = if k % 2 == 0 {
            (k * 7919 + 13) % n
        } else {
            (k * 37) % n.min(1024)
        };
        let mut b = bytes.clone();
        b[at] ^= 0xff;
        let p = damaged(&dir, name, folder, &b);
        let _ = read_all(&p, topics, &format!("{label} byte {at} flipped"), limit);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn written_bags_cut_short_or_flipped_give_errors_or_results_never_panics() {
    let Some(dir) = written() else { return };
    for (label, file, folder) in [
        ("ros1_none", dir.join("ros1_none.bag"), None),
        ("ros1_bz2", dir.join("ros1_bz2.bag"), None),
        ("ros1_lz4", dir.join("ros1_lz4.bag"), None),
        ("lz4_mcap", dir.join("lz4.mcap"), None),
        ("zstd_mcap", dir.join("zstd.mcap"), None),
        ("unchunked_mcap", dir.join("unchunked.mcap"), None),
        ("no_summary_mcap", dir.join("no_summary.mcap"), None),
        (
            "ros2_sqlite",
            dir.join("ros2_sqlite/ros2_sqlite.db3"),
            Some(dir.join("ros2_sqlite")),
        ),
        (
            "ros2_mcap_zstd",
            dir.join("ros2_mcap_zstd/ros2_mcap_zstd.mcap"),
            Some(dir.join("ros2_mcap_zstd")),
        ),
    ] {
        cut_and_flip(label, &file, folder.as_deref(), &[], 48);
    }
}

#[test]
fn real_bag_cut_short_or_flipped_gives_errors_or_results_never_panics() {
    let Some(path) = real_bag() else { return };
    cut_and_flip("real", &path, None, &["/cmd_vel", "/odom"], 16);
}

#[test]
fn a_ros1_bag_cut_short_keeps_its_intact_chunks_and_says_how_far_it_got() {
    let Some(path) = real_bag() else { return };
    let full = Bag::open(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cut-real");
    let cut = damaged(&dir, "cut.bag", None, &bytes[..bytes.len() * 6 / 10]);
    let bag = Bag::open(&cut).unwrap();
    let why = bag.truncated().unwrap();
    assert!(why.contains("intact chunks before it"), "{why}");
    assert!(bag.info().to_string().contains("truncated:"));
    let n: u64 = bag.topics().iter().map(|t| t.count).sum();
    assert!(n > 3000 && n < 10_527, "{n}: {why}");
    let a = full
        .series("/odom.pose.pose.position.x", Stamp::Record)
        .unwrap();
    let b = bag
        .series("/odom.pose.pose.position.x", Stamp::Record)
        .unwrap();
    assert!(!b.v.is_empty() && b.v.len() < a.v.len());
    assert_eq!(b.v[..], a.v[..b.v.len()]);
    assert_eq!(b.t[..], a.t[..b.t.len()]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_mcap_cut_short_keeps_its_intact_chunks_and_says_how_far_it_got() {
    let Some(dir) = written() else { return };
    let path = dir.join("lz4.mcap");
    let full = Bag::open(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cut-mcap");
    // A quarter in: inside the data section (the summary repeats every schema: it is long).
    let cut = damaged(&tmp, "cut.mcap", None, &bytes[..bytes.len() / 4]);
    let bag = Bag::open(&cut).unwrap();
    let why = bag.truncated().unwrap();
    assert!(why.contains("intact chunks before it"), "{why}");
    // The file holds its topics one after the other: some are whole, the rest missing.
    let n: u64 = bag.topics().iter().map(|t| t.count).sum();
    assert!(n > 0 && n < 40, "{n}: {why}");
    let a = full.series("/cmd_vel.linear.x", Stamp::Record).unwrap();
    let b = bag.series("/cmd_vel.linear.x", Stamp::Record).unwrap();
    assert!(!b.v.is_empty());
    assert_eq!(b.v[..], a.v[..b.v.len()]);
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn a_length_claiming_4_gib_in_a_small_file_is_an_error_naming_the_file_and_offset() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("huge-length");
    // A ROS 1 bag whose first record claims a 4 GiB header.
    let mut ros1 = b"#ROSBAG V2.0\n".to_vec();
    ros1.extend(u32::MAX.to_le_bytes());
    ros1.extend([0u8; 64]);
    let p = damaged(&dir, "huge.bag", None, &ros1);
    let e = Bag::open(&p).err().unwrap().to_string();
    assert!(
        e.contains("huge.bag") && e.contains("byte 13") && e.contains("4294967295"),
        "{e}"
    );
    // An MCAP whose first record claims 2^64 - 1 bytes.
    let mut mcap = vec![0x89, b'M', b'C', b'A', b'P', 0x30, b'\r', b'\n', 0x01];
    mcap.extend(u64::MAX.to_le_bytes());
    mcap.extend([0u8; 64]);
    let p = damaged(&dir, "huge.mcap", None, &mcap);
    let e = Bag::open(&p).err().unwrap().to_string();
    assert!(e.contains("huge.mcap") && e.contains("byte 8"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_file_of_no_known_format_is_an_error_saying_what_was_expected() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("not-a-bag");
    let p = damaged(&dir, "notes.bag", None, b"hello, I am text");
    let e = Bag::open(&p).err().unwrap().to_string();
    assert!(
        e.contains("notes.bag") && e.contains("expected a ROS 1 bag"),
        "{e}"
    );
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let e = Bag::open(&empty).err().unwrap().to_string();
    assert!(e.contains("without .db3 or .mcap files"), "{e}");
    let e = Bag::open(dir.join("missing.bag"))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("missing.bag"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
