//! Upstream's system tests reproduced on covtune's own maps and paths, and the seed
//! document's two observations, judged by the metrics.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use covtune_core::control::PidConfig;
use covtune_core::geom::Pose2;
use covtune_core::preset::Preset;
use covtune_core::setup::Setup;
use covtune_core::trace::Trace;

fn preset(path: &str) -> Preset {
    Preset::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path)).unwrap()
}

fn run(setup: &Setup) -> Trace {
    setup.run(&mut |_| {})
}

/// tracking_pid's rostest: zigzag_short, 0.7 m/s with 100 m/s^2, default gains, carrot mode,
/// mobile_robot_simulator at 10 Hz: every error norm below 1.0 m, finished within 30 s.
#[test]
fn zigzag_system_test_keeps_every_error_below_one_metre() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("zigzag_short.csv");
    std::fs::write(&path, "x,y,yaw\n0,0,0\n3,0,0\n0,-3,0\n3,-3,0\n").unwrap();
    let mut p = preset("presets/default.toml");
    p.set_from_str("interpolator.target_x_vel=0.7").unwrap();
    p.set_from_str("interpolator.target_x_acc=100").unwrap();
    let setup = Setup::build(p, Some(&path)).unwrap();
    assert_eq!(setup.scenario.pid, PidConfig::default());
    let trace = run(&setup);
    assert!(!trace.ticks.is_empty());
    // The carrot moves within 0.5 s, and so does the robot.
    assert!(
        trace
            .carrot
            .iter()
            .any(|c| c.t_s <= 0.5 && c.world_from_carrot.x > 0.0)
    );
    // (The control point starts 0.5 m ahead of the carrot, so the robot first backs up.)
    assert!(
        trace
            .ticks
            .iter()
            .any(|t| t.t_s <= 1.0 && t.world_from_robot_true.x != 0.0)
    );
    let worst = trace
        .ticks
        .iter()
        .map(|t| (t.e_long.powi(2) + t.e_lat.powi(2)).sqrt())
        .fold(0.0, f64::max);
    assert!(worst < 1.0, "worst error norm {worst}");
    // Section times 4.29, 6.07, 4.29 s: finished well within 30 s.
    let last_carrot = trace.carrot.last().unwrap().t_s;
    assert!(
        last_carrot < 30.0 && (last_carrot - 14.7).abs() < 0.3,
        "{last_carrot}"
    );
    assert!(trace.completed);
}

/// full_coverage_path_planner's system test stack on the office map: coverage >= 95 %, every
/// linear error norm < 0.5 m and every (signed) angular error < 0.5 rad.
#[test]
fn full_coverage_system_test_covers_the_office() {
    let setup = Setup::build(preset("presets/fcpp-system-test.toml"), None).unwrap();
    let trace = run(&setup);
    let m = setup.metrics(&trace);
    assert!(m.completed);
    assert!(m.coverage_pct >= 95.0, "coverage {}", m.coverage_pct);
    for t in &trace.ticks {
        let norm = (t.e_long.powi(2) + t.e_lat.powi(2)).sqrt();
        assert!(norm < 0.5, "t = {} s: error norm {norm}", t.t_s);
        assert!(t.e_ang < 0.5, "t = {} s: angular error {}", t.t_s, t.e_ang);
    }
}

/// Seed document, 0.85 m/s: the measured speed rises above the set 0.85 m/s.
#[test]
fn seed_at_085_overshoots_the_set_speed() {
    let setup = Setup::build(preset("presets/seed-0.85.toml"), None).unwrap();
    let trace = run(&setup);
    let m = setup.metrics(&trace);
    assert_eq!(m.target_speed_max_mps, 0.85);
    assert!(m.speed_max_mps > 0.86, "speed max {}", m.speed_max_mps);
    assert!(m.speed_overshoot_pct > 1.0, "{}", m.speed_overshoot_pct);
    assert!(m.completed && m.coverage_pct > 95.0, "{m:?}");
}

/// Seed document, 0.25 m/s: the speed goes negative; the robot reverses during the turns.
#[test]
fn seed_at_025_reverses_during_turns() {
    let setup = Setup::build(preset("presets/seed-0.25.toml"), None).unwrap();
    let trace = run(&setup);
    let m = setup.metrics(&trace);
    assert!(m.reverse_events > 10, "{}", m.reverse_events);
    assert!(m.reverse_distance_m > 0.01, "{}", m.reverse_distance_m);
    // Reversing happens while the carrot turns in place (a rotation-only section) or within a
    // few seconds after it.
    let rotating = |t: f64| {
        trace.sections.iter().any(|s| {
            s.length_m == 0.0
                && s.yaw_change_rad != 0.0
                && t >= s.start_s
                && t <= s.start_s + s.duration_s + 3.0
        })
    };
    let reversing: Vec<f64> = trace
        .plant
        .iter()
        .filter(|s| s.v < -1e-3)
        .map(|s| s.t_s)
        .collect();
    let in_turns = reversing.iter().filter(|&&t| rotating(t)).count();
    assert!(
        in_turns as f64 >= 0.9 * reversing.len() as f64,
        "{in_turns} of {} reversing samples in turns",
        reversing.len()
    );
}

/// The seed log's path structure on the hall: start prefix, first lane of 28.75 m.
#[test]
fn seed_plan_matches_the_seed_log() {
    let setup = Setup::build(preset("presets/seed-0.25.toml"), None).unwrap();
    let path = &setup.path;
    assert_eq!(path[0], Pose2::new(4.0, 4.0, 0.0));
    assert_eq!((path[2].x, path[2].y), (4.125, 4.125));
    assert_eq!((path[5].x, path[5].y), (-24.625, 4.125));
    assert_eq!((path[7].x, path[7].y), (-24.625, 4.375));
}
