//! A real run scored as a user scores it: `covtune score` on a bag the `rosbags` library wrote
//! (tests/it/write_run_bag.py: its run is known, its metrics derived here by hand), on the
//! shipped TurtleBot3 bag, and on a CSV; the metrics JSON gated by `check --metrics` and put
//! beside a simulation by `compare --real`; bad inputs refused with nothing written.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::common::{covtune, ok, or_skip, p};

// The run write_run_bag.py writes (its constants).
const OFFSET: f64 = 0.03;
const SPEED: f64 = 0.4;
const AHEAD: f64 = 0.25;
const OVERSHOOT: f64 = 0.12;

/// `COVTUNE_ROSBAGS_PYTHON`, else the venv `scripts/test` makes; `None` (skipped, said on the
/// terminal) where it is missing outside CI.
fn rosbags_python() -> Option<PathBuf> {
    let path = std::env::var_os("COVTUNE_ROSBAGS_PYTHON")
        .map(PathBuf::from)
        .or_else(|| {
            std::env::var_os("HOME")
                .map(|h| Path::new(&h).join(".cache/covtune-rosbags/bin/python"))
        })?;
    let msg = format!(
        "Python with rosbags not found at {} (scripts/test installs it)",
        path.display()
    );
    or_skip(path.exists().then_some(path), &msg)
}

/// The run's bag, written once per test run.
fn run_bag() -> Option<&'static Path> {
    static BAG: OnceLock<Option<PathBuf>> = OnceLock::new();
    BAG.get_or_init(|| {
        let python = rosbags_python()?;
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("covtune-score");
        std::fs::create_dir_all(&dir).unwrap();
        let bag = dir.join("run.bag");
        let _ = std::fs::remove_file(&bag);
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/it/write_run_bag.py");
        let out = std::process::Command::new(&python)
            .arg(&script)
            .arg(&bag)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "write_run_bag.py failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        Some(bag)
    })
    .as_deref()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn num(m: &serde_json::Value, key: &str) -> f64 {
    m[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is {:?}", m[key]))
}

/// `covtune score` of the written bag with base_link steered and a set speed of 0.35 m/s;
/// its metrics JSON.
fn score_run_bag(dir: &Path, extra: &[&str]) -> Option<(PathBuf, String)> {
    let bag = run_bag()?;
    let out = dir.join("real.json");
    let mut args = vec![
        "score",
        "--log",
        p(bag),
        "--pose-topic",
        "tf:map->base_link",
        "--path-topic",
        "/plan",
        "--target-topic",
        "/trajectory",
        "--set",
        "controller.track_base_link=true",
        "--set",
        "interpolator.target_x_vel=0.35",
        "--metrics",
        p(&out),
    ];
    args.extend_from_slice(extra);
    let run = covtune(&args);
    let report = String::from_utf8_lossy(&run.stderr).into_owned();
    assert!(run.status.success(), "{report}");
    Some((out, report))
}

#[test]
fn score_of_a_written_bag_measures_its_offset_turn_overshoot_target_lag_and_speed() {
    let dir = tempfile::tempdir().unwrap();
    let Some((out, report)) = score_run_bag(dir.path(), &[]) else {
        return;
    };
    for line in [
        "poses: 1151 from tf:map->base_link",
        "target: 100 traj_points from /trajectory",
        "path: 4 poses from /plan",
        "sections reached: 3 of 3",
    ] {
        assert!(report.contains(line), "no {line:?} in\n{report}");
    }
    let m = json(&out);
    let near = |key: &str, want: f64, tol: f64| {
        let got = num(&m, key);
        assert!((got - want).abs() <= tol, "{key}: {got}, expected {want}");
    };
    // The first lane driven OFFSET to its left, the second on it.
    near("lane_deviation_max_m", OFFSET, 1e-9);
    near("lane_deviation_p95_m", OFFSET, 1e-9);
    near("path_progress_pct", 100.0, 1e-9);
    near("driven_length_m", 6.0, 1e-9);
    // The target AHEAD in front, the robot OFFSET beside its line; at the robot's speed.
    near("tracking_lag_mean_m", AHEAD, 1e-6);
    near("tracking_cross_max_m", OFFSET, 1e-6);
    near("target_speed_max_mps", SPEED, 0.0);
    // Speeds from the TF poses' differences (times near 1.6e9 s: steps of 0.24 us).
    near("speed_max_mps", SPEED, 1e-4);
    near("speed_over_set_pct", 100.0 * (SPEED - 0.35) / 0.35, 1e-2);
    // One turn, starting where base_link stops at the corner (10 s after the first pose),
    // OVERSHOOT past pi/2 and back: one yaw-rate reversal; within 0.05 rad again
    // (0.12 - 0.05) / 0.12 s after the peak at 2 s.
    assert_eq!(m["turns"], 1);
    let turn = &m["turn_list"][0];
    assert!((num(turn, "start_s") - 10.0).abs() < 1e-9, "{turn}");
    near("turn_overshoot_max_rad", OVERSHOOT, 1e-9);
    assert_eq!(m["turn_rate_reversals_max"], 1);
    let settle = num(turn, "settle_s");
    assert!((settle - (2.0 + 0.07 / 0.12)).abs() < 0.011, "{settle}");
    near("turn_drift_max_m", OFFSET, 1e-9);
    assert_eq!(m["reversing_events"], 0);
    assert_eq!(m["completed"], true);
    // What a log cannot give is null, not 0.
    for key in ["controller_saturation_pct", "plant_limit_pct", "diverged"] {
        assert!(m[key].is_null(), "{key}: {}", m[key]);
    }
}

#[test]
fn check_metrics_passes_a_real_run_that_did_better_and_fails_one_that_did_worse() {
    let dir = tempfile::tempdir().unwrap();
    let Some((out, _)) = score_run_bag(dir.path(), &[]) else {
        return;
    };
    let expect = dir.path().join("real.expect.toml");
    // A baseline above the run's 0.03 m: better, passes and says so.
    std::fs::write(
        &expect,
        "lane_deviation_max_m = { baseline = 0.04, tolerance = 0.1 }\n",
    )
    .unwrap();
    let table = ok(&covtune(&["check", "--metrics", p(&out)]));
    assert!(table.contains("pass (improved)"), "{table}");
    // A baseline the run is more than 10 % worse than: fails, exit 1.
    std::fs::write(
        &expect,
        "lane_deviation_max_m = { baseline = 0.02, tolerance = 0.1 }\n",
    )
    .unwrap();
    let run = covtune(&["check", "--metrics", p(&out), "--expect", p(&expect)]);
    assert_eq!(run.status.code(), Some(1));
    // --update takes the run's values as the baselines.
    ok(&covtune(&["check", "--metrics", p(&out), "--update"]));
    let updated = std::fs::read_to_string(&expect).unwrap();
    assert!(updated.contains("baseline = 0.03"), "{updated}");
}

#[test]
fn compare_puts_a_real_run_beside_its_simulation_with_the_differences() {
    let dir = tempfile::tempdir().unwrap();
    let Some((out, _)) = score_run_bag(dir.path(), &[]) else {
        return;
    };
    let table = ok(&covtune(&[
        "compare",
        "presets/default.toml",
        "--set",
        "sim.max_time=20",
        "--real",
        p(&out),
    ]));
    let header = table.lines().next().unwrap();
    assert!(
        header.contains("default") && header.contains("real:real"),
        "{header}"
    );
    let row = |key: &str| {
        table
            .lines()
            .find(|l| l.split_whitespace().next() == Some(key))
            .unwrap_or_else(|| panic!("no {key} in\n{table}"))
            .to_owned()
    };
    // The real column holds the JSON's values, against the simulation's.
    assert!(row("lane_deviation_max_m").contains("0.0300 ("), "{table}");
    assert!(row("controller_saturation_pct").ends_with("n/a"), "{table}");
}

#[test]
fn score_on_the_turtlebot_bag_matches_its_odometry() {
    let Some(bag) = crate::robot_logs::real_bag() else {
        return;
    };
    // A path through the robot's own odometry, every 90th pose (as read by covtune-bag; the
    // bag's values were checked against rosbags in crates/covtune-bag/tests).
    let reader = covtune_bag::Bag::open(&bag).unwrap();
    let odom = reader.poses("/odom", covtune_bag::Stamp::Header).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("path.csv");
    let mut csv = "x,y,yaw\n".to_owned();
    for q in odom.poses.iter().step_by(90) {
        csv.push_str(&format!("{},{},{}\n", q.x, q.y, q.yaw));
    }
    std::fs::write(&path, csv).unwrap();
    let out = dir.path().join("tb3.json");
    let run = covtune(&[
        "score",
        "--log",
        p(&bag),
        "--path",
        p(&path),
        "--metrics",
        p(&out),
    ]);
    let report = String::from_utf8_lossy(&run.stderr).into_owned();
    assert!(run.status.success(), "{report}");
    assert!(report.contains("poses: 2741 from /odom"), "{report}");
    assert!(
        report.contains("speeds: /odom.twist.twist.linear.x"),
        "{report}"
    );
    // The default preset's map is not where the robot drove: said, not hidden.
    assert!(report.contains("outside the map"), "{report}");
    let m = json(&out);
    // The largest /odom twist.twist.linear.x is 0.502860750619582 m/s as rosbags reads it;
    // resampled at 100 Hz between the 30 Hz messages, a hair less.
    let v = num(&m, "speed_max_mps");
    assert!(v <= 0.502_860_750_619_582 && v > 0.5018, "{v}");
    // The driven length is the sum of the odometry's steps (resampling between them moves
    // along the same straight pieces).
    let steps: f64 = odom
        .poses
        .windows(2)
        .map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y))
        .sum();
    assert!(
        (num(&m, "driven_length_m") - steps).abs() < 1e-3 * steps,
        "{steps}"
    );
    assert!((num(&m, "path_progress_pct") - 100.0).abs() < 1e-6);
    assert!(m["tracking_lag_mean_m"].is_null());
}

/// A PlotJuggler-style CSV of a 4 m lane driven OFFSET to the left of its line at SPEED: the
/// robot's poses at 20 Hz and the target (AHEAD in front, on the line) at 10 Hz in rows of
/// their own, each row's other cells empty; the time `__time` \[s\] or `%time` \[ns\].
fn sparse_csv(time: &str) -> String {
    let scale = if time == "%time" { 1e9 } else { 1.0 };
    let stamp = |t: f64| format!("{}", (1.7e9 + t) * scale);
    let mut csv = format!("{time},x,y,yaw,goal_x,goal_y,goal_yaw,goal_v,goal_w\n");
    // 10 s: 200 pose rows, then the target's 100 rows between them (at 0.025 s past each
    // tenth of a second, so that no row has both).
    for k in 0..=200 {
        let t = f64::from(k) * 0.05;
        csv.push_str(&format!("{},{},{OFFSET},0,,,,,\n", stamp(t), SPEED * t));
        if k % 2 == 0 && k < 200 {
            let t = t + 0.025;
            csv.push_str(&format!(
                "{},,,,{},0,0,{SPEED},0\n",
                stamp(t),
                SPEED * t + AHEAD
            ));
        }
    }
    csv
}

#[test]
fn score_of_a_sparse_csv_log_reads_each_channel_from_its_own_rows() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("lane.csv");
    std::fs::write(&path, "x,y,yaw\n0,0,0\n4,0,0\n").unwrap();
    for time in ["__time", "%time"] {
        let log = dir.path().join("plotjuggler.csv");
        std::fs::write(&log, sparse_csv(time)).unwrap();
        let out = dir.path().join("m.json");
        let run = covtune(&[
            "score",
            "--log",
            p(&log),
            "--path",
            p(&path),
            // The steered point is base_link (the target is AHEAD of it).
            "--set",
            "controller.track_base_link=true",
            "--metrics",
            p(&out),
        ]);
        let report = String::from_utf8_lossy(&run.stderr).into_owned();
        assert!(run.status.success(), "{time}: {report}");
        let line = format!(
            "CSV: 201 poses (time {time}); speeds from the poses; target from goal_* (100 rows)"
        );
        assert!(report.contains(&line), "{time}: no {line:?} in\n{report}");
        let m = json(&out);
        let near = |key: &str, want: f64, tol: f64| {
            let got = num(&m, key);
            assert!(
                (got - want).abs() <= tol,
                "{time}: {key}: {got}, expected {want}"
            );
        };
        near("lane_deviation_max_m", OFFSET, 1e-9);
        near("driven_length_m", 4.0, 1e-6);
        near("path_progress_pct", 100.0, 1e-6);
        near("speed_max_mps", SPEED, 1e-4);
        // The target AHEAD on the line, the robot OFFSET beside it, at the same speed.
        near("tracking_lag_mean_m", AHEAD, 1e-6);
        near("tracking_cross_max_m", OFFSET, 1e-6);
        near("target_speed_max_mps", SPEED, 0.0);
    }
}

/// `score` of a CSV log `robot.csv` holding `text`: it fails and writes nothing; its stderr.
fn score_error_of_csv(text: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("robot.csv");
    std::fs::write(&log, text).unwrap();
    let out = dir.path().join("m.json");
    let run = covtune(&["score", "--log", p(&log), "--metrics", p(&out)]);
    assert!(!run.status.success());
    assert!(!out.exists());
    String::from_utf8_lossy(&run.stderr).into_owned()
}

#[test]
fn score_of_a_csv_row_with_part_of_a_channel_names_the_line_and_columns() {
    let err = score_error_of_csv("t,x,y,yaw\n0,0,0,0\n0.1,0.04,,0\n");
    assert!(
        err.contains("robot.csv:3") && err.contains("columns x, y, yaw: some cells empty"),
        "{err}"
    );
}

#[test]
fn score_of_a_csv_log_without_a_pose_column_names_the_file_and_column() {
    let err = score_error_of_csv("t_s,x,heading\n0,0,0\n1,1,0\n");
    assert!(
        err.contains("robot.csv") && err.contains("no column y"),
        "{err}"
    );
}

#[test]
fn score_with_a_path_topic_the_bag_lacks_lists_its_topics_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let Some(bag) = run_bag() else { return };
    let out = dir.path().join("m.json");
    let run = covtune(&[
        "score",
        "--log",
        p(bag),
        "--path-topic",
        "/coverage_path",
        "--metrics",
        p(&out),
    ]);
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("/coverage_path") && err.contains("/plan (nav_msgs/Path)"),
        "{err}"
    );
    assert!(!out.exists());
}
