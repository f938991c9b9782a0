//! A logged run made into a trace, on logs whose answers are derived by hand: the robot's
//! offset from the path, its speed against the set speed, a turn's overshoot across the ±pi
//! seam, a reversal, the target's lag, and what is dropped or bridged.

use std::f64::consts::{FRAC_PI_2, PI};

use super::*;
use crate::metrics::{METRICS, MetricKey, MetricValue, Metrics, MetricsInput, compute};

fn cfg(set_speed: f64) -> ScoreConfig {
    ScoreConfig {
        interp: InterpConfig {
            target_x_vel: set_speed,
            ..InterpConfig::default()
        },
        look_ahead_m: 1.0,
        steered_ahead_m: 0.0,
    }
}

fn pose(t_s: f64, x: f64, y: f64, yaw: f64) -> LoggedPose {
    LoggedPose {
        t_s,
        pose: Pose2::new(x, y, yaw),
    }
}

/// Metrics of a trace on `path`, without a map: tool radius 0.1 m (lanes from 0.4 m),
/// base_link steered (l = 0).
fn metrics(trace: &Trace, path: &[Pose2]) -> Metrics {
    compute(&MetricsInput {
        track_base_link: true,
        ..crate::metrics::tests::input_without_map(trace, path)
    })
}

fn straight() -> Vec<Pose2> {
    vec![Pose2::new(0.0, 0.0, 0.0), Pose2::new(10.0, 0.0, 0.0)]
}

/// The robot `offset` beside the straight path at `speed`, logged at `rate_hz` from t0.
fn beside(t0: f64, rate_hz: f64, speed: f64, offset: f64) -> Vec<LoggedPose> {
    let n = (10.0 / speed * rate_hz).round() as usize;
    (0..=n)
        .map(|i| {
            let t = i as f64 / rate_hz;
            pose(t0 + t, speed * t, offset, 0.0)
        })
        .collect()
}

#[test]
fn a_logged_drive_beside_the_path_deviates_by_its_offset_at_any_log_rate_and_clock() {
    for (t0, rate, offset) in [
        (0.0, 100.0, 0.03),
        (1.7e9, 20.0, -0.05),
        (112.5, 33.0, 0.01),
    ] {
        let log = LoggedRun {
            poses: beside(t0, rate, 0.5, offset),
            ..LoggedRun::default()
        };
        let (trace, report) = logged_trace(&log, &straight(), &cfg(0.4)).unwrap();
        assert_eq!(report.origin_s, t0);
        // Resampled every 10 ms over the 20 s of the log.
        assert_eq!(trace.plant.len(), 2001, "{rate} Hz");
        assert!(
            trace
                .plant
                .iter()
                .enumerate()
                .all(|(i, s)| s.t_s == i as f64 * 0.01)
        );
        let m = metrics(&trace, &straight());
        for v in [m.path_deviation_max_m, m.lane_deviation_p95_m] {
            assert!((v - offset.abs()).abs() < 1e-12, "{rate} Hz: {v}");
        }
        // 0.5 m/s against a set speed of 0.4 m/s: 25 % over.
        // (Times near 1.7e9 s carry 0.24 us steps: the speeds from their differences 1e-5.)
        assert!((m.speed_max_mps - 0.5).abs() < 1e-5, "{}", m.speed_max_mps);
        assert!((m.speed_over_set_pct - 25.0).abs() < 1e-3);
        assert!((m.driven_length_m - 10.0).abs() < 1e-9);
        assert!(m.completed && !m.diverged);
        let finished = report.finished_at_s.unwrap();
        assert!((finished - 19.9).abs() < 1e-9, "{finished}");
        assert!((m.path_progress_pct - 100.0).abs() < 1e-9);
        assert_eq!(m.reversing_events, 0);
        // Constant speed: no jerk (but for the times' steps near 1.7e9 s).
        assert!(m.jerk_max_mps3 < 1e-3, "{}", m.jerk_max_mps3);
    }
}

#[test]
fn without_a_target_the_tracking_and_target_speed_metrics_are_not_applicable() {
    let log = LoggedRun {
        poses: beside(0.0, 50.0, 0.5, 0.0),
        ..LoggedRun::default()
    };
    let (trace, _) = logged_trace(&log, &straight(), &cfg(0.5)).unwrap();
    let m = metrics(&trace, &straight());
    let na: Vec<MetricKey> = METRICS
        .iter()
        .filter(|i| i.of(&m) == MetricValue::NotApplicable)
        .map(|i| i.id)
        .collect();
    let mut expected = crate::metrics::not_observed(Origin::Logged { target: false });
    // Plan coverage needs the planner's tiles, which this test has not.
    expected.push(MetricKey::plan_coverage_pct);
    expected.sort_by_key(|k| *k as usize);
    assert_eq!(na, expected);
    let json = serde_json::to_value(&m).unwrap();
    assert!(json["tracking_lag_mean_m"].is_null());
    assert!(json["controller_saturation_pct"].is_null());
    assert!(json["path_deviation_rms_m"].is_number());
}

#[test]
fn a_target_ahead_of_the_robot_is_its_tracking_lag_and_its_speed_the_target_speed() {
    let path = straight();
    for (ahead, target_v) in [(0.2, 0.5), (0.05, 0.45)] {
        let poses = beside(0.0, 30.0, 0.5, 0.02);
        // The target at 10 Hz, `ahead` in front of the robot (the robot's true pose is
        // resampled at 10 ms, and the target's times fall on them).
        let target: Vec<LoggedTarget> = (0..190)
            .map(|i| {
                let t = i as f64 / 10.0;
                LoggedTarget {
                    t_s: t,
                    pose: Pose2::new(0.5 * t + ahead, 0.0, 0.0),
                    v: target_v,
                    w: 0.0,
                }
            })
            .collect();
        let log = LoggedRun {
            poses,
            twists: Vec::new(),
            target: Some(target),
        };
        let (trace, report) = logged_trace(&log, &path, &cfg(0.5)).unwrap();
        assert_eq!(report.targets, Some(190));
        assert_eq!(trace.ticks.len(), 190);
        let m = metrics(&trace, &path);
        assert!(
            (m.tracking_lag_mean_m - ahead).abs() < 1e-9,
            "{}",
            m.tracking_lag_mean_m
        );
        assert!((m.tracking_cross_max_m - 0.02).abs() < 1e-9);
        assert!((m.target_speed_max_mps - target_v).abs() < 1e-12);
        // The robot's 0.5 m/s over the target's speed (in force to the log's end).
        let over = 0.5 - target_v;
        assert!((m.speed_over_target_max_mps - over).abs() < 1e-9);
    }
}

#[test]
fn a_turn_across_the_pi_seam_is_measured_unwrapped_with_its_overshoot() {
    // Along +y to (0, 1), an in-place turn from pi/2 to pi + pi/4 (wrapped: -3pi/4), then on
    // along that heading. The robot overshoots the final yaw by `over` and comes back.
    let end_yaw = PI + PI / 4.0;
    let (dx, dy) = (end_yaw.cos(), end_yaw.sin());
    let path = vec![
        Pose2::new(0.0, 0.0, FRAC_PI_2),
        Pose2::new(0.0, 1.0, FRAC_PI_2),
        Pose2::new(0.0, 1.0, end_yaw),
        Pose2::new(dx, 1.0 + dy, end_yaw),
    ];
    for over in [0.05, 0.2] {
        let mut poses = Vec::new();
        let rate = 50.0;
        // 2 s up the first leg at 0.5 m/s.
        for i in 0..100 {
            let t = i as f64 / rate;
            poses.push(pose(t, 0.0, 0.5 * t, FRAC_PI_2));
        }
        // 3 s turning to end_yaw + over, 1 s back to end_yaw, logged wrapped.
        let turn = end_yaw + over - FRAC_PI_2;
        for i in 0..200 {
            let f = i as f64 / 150.0;
            let yaw = if f <= 1.0 {
                FRAC_PI_2 + turn * f
            } else {
                end_yaw + over - over * (f - 1.0) * 3.0
            };
            poses.push(pose(2.0 + i as f64 / rate, 0.0, 1.0, normalize_angle(yaw)));
        }
        // At the corner until the planned turn (7.2 s at 0.5 rad/s and 0.2 rad/s^2) and its
        // 1 s tail are over, as tracking_pid's interpolator holds it; then 2 s along the
        // last leg.
        for i in 0..250 {
            poses.push(pose(
                6.0 + i as f64 / rate,
                0.0,
                1.0,
                normalize_angle(end_yaw),
            ));
        }
        for i in 0..=100 {
            let t = i as f64 / rate;
            let s = 0.5 * t;
            poses.push(pose(
                11.0 + t,
                s * dx,
                1.0 + s * dy,
                normalize_angle(end_yaw),
            ));
        }
        let log = LoggedRun {
            poses,
            ..LoggedRun::default()
        };
        let (trace, report) = logged_trace(&log, &path, &cfg(0.5)).unwrap();
        assert_eq!(report.sections_reached, (3, 3));
        let m = metrics(&trace, &path);
        assert_eq!(m.turns, 1);
        let turn = &m.turn_list[0];
        // The turn starts where the robot stops at the corner: at 2 s.
        assert!((turn.start_s - 2.0).abs() < 1e-9, "{}", turn.start_s);
        assert!((turn.yaw_change_rad - (end_yaw - FRAC_PI_2)).abs() < 1e-12);
        assert!(
            (m.turn_overshoot_max_rad - over).abs() < 1e-9,
            "{over}: {}",
            m.turn_overshoot_max_rad
        );
        assert!(m.turn_drift_max_m < 1e-12);
        assert_eq!(m.turns_unsettled, 0);
        assert!(m.completed);
    }
}

#[test]
fn a_reversal_on_the_lane_counts_once_with_its_distance() {
    // Forward at 0.5 m/s for 4 s, back at 0.1 m/s for `back` s, forward to the end.
    for back in [0.5, 2.0] {
        let rate = 40.0;
        let mut poses = Vec::new();
        let mut x: f64 = 0.0;
        let mut t: f64 = 0.0;
        let mut push = |dt: f64, v: f64, poses: &mut Vec<LoggedPose>| {
            for _ in 0..(dt * rate).round() as usize {
                poses.push(pose(t, x, 0.0, 0.0));
                t += 1.0 / rate;
                x += v / rate;
            }
        };
        push(4.0, 0.5, &mut poses);
        push(back, -0.1, &mut poses);
        push(17.0 + back / 5.0, 0.5, &mut poses);
        poses.push(pose(t, x, 0.0, 0.0));
        let log = LoggedRun {
            poses,
            ..LoggedRun::default()
        };
        let (trace, _) = logged_trace(&log, &straight(), &cfg(0.5)).unwrap();
        let m = metrics(&trace, &straight());
        assert_eq!(m.reversing_events, 1, "{back}");
        assert_eq!(m.reversing_on_lanes, 1);
        // Speeds from the pose differences are at the intervals' midpoints: the change of
        // sign is spread over one log interval (25 ms) at each end.
        assert!(
            (m.reversing_distance_m - 0.1 * back).abs() < 0.1 * 0.025,
            "{}",
            m.reversing_distance_m
        );
        assert!(
            (m.reversing_time_s - back).abs() < 0.03,
            "{}",
            m.reversing_time_s
        );
    }
}

#[test]
fn duplicates_clock_jumps_back_and_bad_numbers_are_dropped_and_gaps_reported() {
    let mut poses = beside(100.0, 10.0, 0.5, 0.0);
    // A duplicate time, a time that jumps back, a NaN; and a 1.5 s gap (samples removed).
    poses.insert(5, poses[4]);
    poses.insert(9, pose(100.1, 0.05, 0.0, 0.0));
    poses.insert(12, pose(100.9, f64::NAN, 0.0, 0.0));
    poses.drain(50..65);
    let log = LoggedRun {
        poses,
        ..LoggedRun::default()
    };
    let (trace, report) = logged_trace(&log, &straight(), &cfg(0.5)).unwrap();
    assert_eq!(report.poses_out_of_order, 2);
    assert_eq!(report.poses_not_finite, 1);
    assert_eq!(report.gaps.len(), 1);
    let (at, len) = report.gaps[0];
    assert!(
        (len - 1.6).abs() < 1e-9 && (at - 4.6).abs() < 1e-9,
        "{at} {len}"
    );
    // Bridged: the straight drive at constant speed is still exact.
    let m = metrics(&trace, &straight());
    assert!(m.path_deviation_max_m < 1e-12);
    assert!((m.speed_max_mps - 0.5).abs() < 1e-9);
    let text = report.lines().join("\n");
    assert!(text.contains("2 whose time did not increase"), "{text}");
    assert!(text.contains("gaps: 1 longer than 0.25 s"), "{text}");
}

#[test]
fn measured_speeds_are_used_where_the_log_has_them() {
    // The poses say 0.5 m/s; the odometry's twist says 0.55 m/s (wheel slip): the twist wins.
    let poses = beside(0.0, 30.0, 0.5, 0.0);
    let twists = poses
        .iter()
        .map(|p| LoggedTwist {
            t_s: p.t_s,
            v: 0.55,
            w: 0.0,
        })
        .collect();
    let log = LoggedRun {
        poses,
        twists,
        target: None,
    };
    let (trace, report) = logged_trace(&log, &straight(), &cfg(0.5)).unwrap();
    assert_eq!(report.twists, 601);
    let m = metrics(&trace, &straight());
    assert_eq!(m.speed_max_mps, 0.55);
    assert!((m.speed_over_set_pct - 10.0).abs() < 1e-9);
}

#[test]
fn too_few_poses_or_a_one_pose_path_are_errors() {
    let one = LoggedRun {
        poses: vec![pose(0.0, 0.0, 0.0, 0.0), pose(0.0, 1.0, 0.0, 0.0)],
        ..LoggedRun::default()
    };
    assert_eq!(
        logged_trace(&one, &straight(), &cfg(0.5)).unwrap_err(),
        ScoreError::TooFewPoses(1)
    );
    let log = LoggedRun {
        poses: beside(0.0, 10.0, 0.5, 0.0),
        ..LoggedRun::default()
    };
    assert_eq!(
        logged_trace(&log, &straight()[..1], &cfg(0.5)).unwrap_err(),
        ScoreError::ShortPath(1)
    );
}

#[test]
fn a_simulated_run_scored_from_its_own_log_has_the_simulations_motion_and_coverage() {
    // The default preset's run, cut at 120 s, logged as a robot would log it: its true poses
    // and speeds at 100 Hz, on the log's clock. What depends only on the motion comes out
    // as the simulation's own numbers.
    let mut preset = crate::preset::Preset::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../presets/default.toml"
    )))
    .unwrap();
    preset.settings.run.sim.max_time = 120.0;
    let setup = crate::setup::Setup::build(preset, None).unwrap();
    let sim = setup.run(&mut |_| {});
    let simulated = setup.metrics(&sim);
    let t0 = 1_700_000_000.0;
    let log = LoggedRun {
        poses: sim
            .plant
            .iter()
            .map(|s| LoggedPose {
                t_s: t0 + s.t_s,
                pose: Pose2::new(
                    s.world_from_robot.x,
                    s.world_from_robot.y,
                    normalize_angle(s.world_from_robot.yaw),
                ),
            })
            .collect(),
        twists: sim
            .plant
            .iter()
            .map(|s| LoggedTwist {
                t_s: t0 + s.t_s,
                v: s.v,
                w: s.w,
            })
            .collect(),
        target: None,
    };
    let score_cfg = ScoreConfig::of(&setup.metrics_input(&sim), setup.scenario.run.interp);
    let (trace, _) = logged_trace(&log, &setup.path, &score_cfg).unwrap();
    let scored = setup.metrics(&trace);
    let same = |key: &str, a: f64, b: f64, tol: f64| {
        assert!((a - b).abs() <= tol, "{key}: simulated {a}, scored {b}");
    };
    same(
        "driven_length_m",
        simulated.driven_length_m,
        scored.driven_length_m,
        1e-6,
    );
    same(
        "speed_max_mps",
        simulated.speed_max_mps,
        scored.speed_max_mps,
        1e-9,
    );
    same(
        "floor_coverage_pct",
        simulated.floor_coverage_pct,
        scored.floor_coverage_pct,
        1e-6,
    );
    same(
        "jerk_rms_mps3",
        simulated.jerk_rms_mps3,
        scored.jerk_rms_mps3,
        1e-3,
    );
    same(
        "speed_over_set_max_mps",
        simulated.speed_over_set_max_mps,
        scored.speed_over_set_max_mps,
        1e-9,
    );
    assert_eq!(simulated.reversing_events, scored.reversing_events);
    // The path's progress is the robot's own in both.
    same(
        "path_progress_pct",
        simulated.path_progress_pct,
        scored.path_progress_pct,
        1e-6,
    );
    assert!(
        simulated.driven_length_m > 20.0,
        "the run drove {}",
        simulated.driven_length_m
    );
}
