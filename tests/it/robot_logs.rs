//! A real robot's log as a user feeds it to covtune: `bag info` on the shipped TurtleBot3 bag,
//! `fit-plant --log BAG` fitting both plant models to it with their held-out validation, the
//! replay recording, and bad inputs refused with nothing written.
//!
//! The bag (`fuse-turtlebot3.bag`, recorded in Gazebo) is read from `COVTUNE_REAL_DATA`, else
//! `../shared/real-data`; without it these tests say SKIPPED on the terminal, and fail under
//! CI.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::common::{covtune, ok, p, value};

/// The shipped real bag, if it is there (see the module's documentation).
fn real_bag() -> Option<PathBuf> {
    let dir = std::env::var_os("COVTUNE_REAL_DATA").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/real-data"),
        PathBuf::from,
    );
    let path = dir.join("fuse-turtlebot3.bag");
    if path.exists() {
        return Some(path);
    }
    let msg = format!(
        "the real bag fuse-turtlebot3.bag not found at {} (set COVTUNE_REAL_DATA to its folder)",
        path.display()
    );
    if std::env::var_os("CI").is_some() {
        panic!("{msg} (CI is set: the test cannot be skipped)");
    }
    // Straight to stderr: `eprintln!` would be captured and shown only on failure.
    let _ = writeln!(std::io::stderr(), "SKIPPED: {msg}");
    None
}

#[test]
fn bag_info_lists_the_turtlebot_bags_topics_types_counts_and_duration() {
    let Some(bag) = real_bag() else { return };
    let out = ok(&covtune(&["bag", "info", p(&bag)]));
    // The counts and times as Python rosbags reads the same file (crates/covtune-bag's
    // tests): 91.340780307 s from 112.54 s.
    for (topic, ty, count) in [
        ("/cmd_vel", "geometry_msgs/Twist", "2335"),
        ("/imu", "sensor_msgs/Imu", "2253"),
        ("/joint_states", "sensor_msgs/JointState", "2741"),
        ("/odom", "nav_msgs/Odometry", "2741"),
        ("/scan", "sensor_msgs/LaserScan", "457"),
    ] {
        let line = out
            .lines()
            .find(|l| l.split_whitespace().next() == Some(topic))
            .unwrap_or_else(|| panic!("no {topic} in\n{out}"));
        assert!(line.contains(ty) && line.contains(count), "{line}");
    }
    assert!(out.contains("duration:    91.341 s"), "{out}");
    assert!(out.contains("messages:    10527"), "{out}");
}

#[test]
fn bag_info_on_a_file_that_is_not_a_bag_fails_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("notes.bag");
    std::fs::write(&file, "not a bag at all\n").unwrap();
    let run = covtune(&["bag", "info", p(&file)]);
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("notes.bag"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn fit_plant_on_the_turtlebot_bag_reports_its_cleaning_and_validates_on_the_held_out_part() {
    let Some(bag) = real_bag() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("robot.toml");
    let rrd = dir.path().join("fit.rrd");
    let run = covtune(&[
        "fit-plant",
        "--log",
        p(&bag),
        "--out",
        p(&out),
        "--rrd",
        p(&rrd),
    ]);
    let report = String::from_utf8_lossy(&run.stderr).into_owned();
    assert!(run.status.success(), "{report}");
    // Every cleaning step is reported, with its counts and thresholds.
    for what in [
        "outliers         v ",
        "gaps ",
        "time jumps ",
        "rest ",
        "duplicate times ",
    ] {
        assert!(report.contains(what), "no {what:?} in\n{report}");
    }
    // The validation: a row per channel and part, with the units.
    for row in [
        "v        fit (70 %)",
        "v        held out (30 %)",
        "w        held out (30 %)",
    ] {
        assert!(report.contains(row), "no {row:?} in\n{report}");
    }
    assert!(
        report.contains(" m/s ") && report.contains(" rad/s "),
        "{report}"
    );
    assert!(report.contains("verdict: "), "{report}");
    // The section is the realistic plant's, with its held-out numbers.
    let section = std::fs::read_to_string(&out).unwrap();
    assert!(section.contains("model = \"realistic\""), "{section}");
    assert!(section.contains("# Held-out check"), "{section}");
    // The speed limit was not reached: it is the largest speed seen, a lower bound. Python
    // rosbags reads the largest /odom twist.twist.linear.x of the bag as 0.502860750619582
    // m/s (in the fit's part); the grid interpolates between samples, so a hair less.
    let max_vel = value(&section, "max_vel");
    assert!(
        section.contains("max_vel = 0.5028  # [m/s] the speed limit not reached"),
        "{section}"
    );
    assert!(
        max_vel <= 0.502_860_750_619_582 && max_vel > 0.5018,
        "{section}"
    );
    // The recording's settings are the preset with the fitted section.
    let preset = dir.path().join("fitted.toml");
    ok(&covtune(&[
        "preset",
        "--from",
        p(&rrd),
        "--out",
        p(&preset),
    ]));
    let text = std::fs::read_to_string(&preset).unwrap();
    let tau_v = value(&section, "tau_v");
    assert!(
        text.lines()
            .any(|l| l.starts_with("tau_v = ") && (value(l, "tau_v") - tau_v).abs() < 1e-9),
        "{text}"
    );
}

#[test]
fn fit_plant_diff_drive_finds_the_turtlebot3_waffles_wheels_from_its_joint_states() {
    let Some(bag) = real_bag() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("robot.toml");
    let run = covtune(&[
        "fit-plant",
        "--log",
        p(&bag),
        "--model",
        "diff_drive",
        "--out",
        p(&out),
    ]);
    let report = String::from_utf8_lossy(&run.stderr).into_owned();
    assert!(run.status.success(), "{report}");
    let section = std::fs::read_to_string(&out).unwrap();
    // turtlebot3_waffle.gazebo.xacro (the robot of fuse's Gazebo bag): wheelSeparation
    // 0.287 m, wheelDiameter 0.066 m. The fit finds them from the joints within 1 % and 3 %.
    let separation = value(&section, "wheel_separation");
    let radius = value(&section, "wheel_radius");
    assert!((separation - 0.287).abs() < 0.005, "{section}");
    assert!((radius - 0.033).abs() < 0.001, "{section}");
    assert!(report.contains("/joint_states position["), "{report}");
}

#[test]
fn fit_plant_on_a_bag_without_the_topic_lists_the_topics_and_writes_nothing() {
    let Some(bag) = real_bag() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("robot.toml");
    let rrd = dir.path().join("fit.rrd");
    let run = covtune(&[
        "fit-plant",
        "--log",
        p(&bag),
        "--cmd",
        "/cmd_vel_nav",
        "--out",
        p(&out),
        "--rrd",
        p(&rrd),
    ]);
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("fuse-turtlebot3.bag") && err.contains("/cmd_vel_nav"),
        "{err}"
    );
    assert!(
        err.contains("/odom") && err.contains("/joint_states"),
        "{err}"
    );
    assert!(!out.exists() && !rrd.exists());
}
