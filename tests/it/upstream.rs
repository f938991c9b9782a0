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
    assert_eq!(setup.scenario.run.controller.pid, PidConfig::default());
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
    let coverage = m.plan_coverage_pct.unwrap();
    assert!(coverage >= 95.0, "coverage {coverage}");
    for t in &trace.ticks {
        let norm = (t.e_long.powi(2) + t.e_lat.powi(2)).sqrt();
        assert!(norm < 0.5, "t = {} s: error norm {norm}", t.t_s);
        assert!(t.e_ang < 0.5, "t = {} s: angular error {}", t.t_s, t.e_ang);
    }
}

/// FCPP's `coverage_progress` node as its system test runs it: a grid of `int(size / res)`
/// cells over a target area in the frame `coverage_map` (its pose in the map given as x, y,
/// yaw); at its rate it looks up base_link in that frame and lowers by `effectivity` the cells
/// of a disc of `int((radius + 2 res) / res)` cells (`x^2 + y^2 < r^2` over the square from -r
/// to r - 1); progress is the share of cells below 100.
struct CoverageProgress {
    frame: (f64, f64, f64),
    width: i64,
    height: i64,
    resolution: f64,
    radius_cells: i64,
    cells: Vec<i64>,
}

impl CoverageProgress {
    fn new(frame: (f64, f64, f64), area: (f64, f64), coverage_radius: f64) -> Self {
        let resolution = 0.05;
        // Python's int(): truncation towards zero, on the same float quotients.
        let width = (area.0 / resolution) as i64;
        let height = (area.1 / resolution) as i64;
        let radius_cells = ((coverage_radius + 2.0 * resolution) / resolution) as i64;
        Self {
            frame,
            width,
            height,
            resolution,
            radius_cells,
            cells: vec![100; (width * height) as usize],
        }
    }

    /// One update with base_link at `p` in the map frame.
    fn update(&mut self, p: Pose2) {
        let (fx, fy, fyaw) = self.frame;
        let (s, c) = fyaw.sin_cos();
        let (dx, dy) = (p.x - fx, p.y - fy);
        let (x, y) = (c * dx + s * dy, -s * dx + c * dy);
        let x_point = (x / self.resolution) as i64;
        let y_point = (y / self.resolution) as i64;
        let r = self.radius_cells;
        for i in 0..2 * r {
            for j in 0..2 * r {
                let (xi, yi) = (j - r, i - r);
                let (cx, cy) = (x_point + xi, y_point + yi);
                let in_circle = xi * xi + yi * yi < r * r;
                let in_grid = (0..self.width).contains(&cx) && (0..self.height).contains(&cy);
                if in_circle && in_grid {
                    let cell = &mut self.cells[(cx + self.width * cy) as usize];
                    *cell = (*cell - 5).max(0);
                }
            }
        }
    }

    fn progress(&self) -> f64 {
        let covered = self.cells.iter().filter(|&&v| v < 100).count();
        covered as f64 / self.cells.len() as f64
    }
}

/// A 7 m x 5 m room at 0.05 m/px with walls 0.25 m thick, as a map_server map in `dir`.
fn room_map(dir: &std::path::Path) -> std::path::PathBuf {
    let (w, h) = (140, 100);
    let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
    for row in 0..h {
        for col in 0..w {
            let wall = row < 5 || row >= h - 5 || col < 5 || col >= w - 5;
            pgm.push(if wall { 0 } else { 254 });
        }
    }
    std::fs::write(dir.join("room.pgm"), pgm).unwrap();
    let yaml = dir.join("room.yaml");
    std::fs::write(
        &yaml,
        "image: room.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n\
         occupied_thresh: 0.65\nfree_thresh: 0.196\n",
    )
    .unwrap();
    yaml
}

/// full_coverage_path_planner's system test as upstream states it
/// (`test_full_coverage_path_planner_system.py` with its launch file): after the first
/// setpoint and 2 s, the trajectory must finish within 140 s, every linear error norm stay
/// below 0.5 m and every (signed) angular error below 0.5 rad, and `coverage_progress` (10 Hz,
/// the tool radius, the frame offset `x y 0 1.57 0 0`) must reach 95 % of its 3 m x 5 m
/// target area. Upstream runs it on its basement map; this runs it on a room of covtune's
/// making that the FCPP stack can cover in that time.
#[test]
fn full_coverage_system_test_as_upstream_states_it() {
    let dir = tempfile::tempdir().unwrap();
    let map = room_map(dir.path());
    let mut p = preset("presets/fcpp-system-test.toml");
    p.set_from_str(&format!("map.file={}", map.display()))
        .unwrap();
    p.set_from_str("planner.start_x=1.5").unwrap();
    p.set_from_str("planner.start_y=1.5").unwrap();
    let setup = Setup::build(p, None).unwrap();
    let trace = run(&setup);

    let first_setpoint = trace.carrot.first().unwrap().t_s;
    let finished = trace.carrot.last().unwrap().t_s;
    assert!(
        finished <= first_setpoint + 2.0 + 140.0,
        "trajectory not finished in 140 s: {finished} s"
    );
    for t in &trace.ticks {
        let norm = (t.e_long.powi(2) + t.e_lat.powi(2)).sqrt();
        assert!(norm < 0.5, "t = {} s: error norm {norm}", t.t_s);
        assert!(t.e_ang < 0.5, "t = {} s: angular error {}", t.t_s, t.e_ang);
    }
    // The area spans x 1..6 m and y 1..4 m of the room: the coverage frame sits at (6, 1),
    // turned by 1.57 rad, so its x axis runs along the map's y and its y axis along -x.
    let mut coverage = CoverageProgress::new((6.0, 1.0, 1.57), (3.0, 5.0), 0.5);
    assert_eq!((coverage.width, coverage.height), (60, 100));
    assert_eq!(coverage.radius_cells, 11);
    for sample in trace.plant.iter().step_by(10) {
        coverage.update(sample.world_from_robot);
    }
    assert!(
        coverage.progress() >= 0.95,
        "coverage {:.3} of the target area",
        coverage.progress()
    );
}

/// Seed document, 0.85 m/s: the measured speed rises above the set 0.85 m/s.
#[test]
fn seed_at_085_overshoots_the_set_speed() {
    let setup = Setup::build(preset("presets/seed-0.85.toml"), None).unwrap();
    let trace = run(&setup);
    let m = setup.metrics(&trace);
    assert_eq!(m.target_speed_max_mps, 0.85);
    assert!(m.speed_max_mps > 0.86, "speed max {}", m.speed_max_mps);
    assert!(m.speed_over_set_pct > 1.0, "{}", m.speed_over_set_pct);
    assert!(m.completed && m.floor_coverage_pct > 95.0, "{m:?}");
}

/// Seed document, 0.25 m/s: the speed goes negative; the robot reverses during the turns.
#[test]
fn seed_at_025_reverses_during_turns() {
    let setup = Setup::build(preset("presets/seed-0.25.toml"), None).unwrap();
    let trace = run(&setup);
    let m = setup.metrics(&trace);
    assert!(m.reversing_events > 10, "{}", m.reversing_events);
    assert!(m.reversing_distance_m > 0.01, "{}", m.reversing_distance_m);
    // The metric places every event in a turn or the second after it.
    assert_eq!(m.reversing_in_turns, m.reversing_events);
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
