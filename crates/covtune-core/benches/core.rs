//! Speed of the core, on the default preset (the hall, FCPP's spiral, upstream's defaults):
//! a whole coverage run and its metrics, planning the hall, and one controller tick; and the
//! seed's 0.25 m/s run on the realistic plant (6266 s simulated at 1 kHz) and its metrics;
//! one MPPI control cycle at Nav2's default 2000 x 56 trajectories and at smaller batches.
//! `cargo bench -p covtune-core`; `docs/numbers.md` states the numbers.

use std::hint::black_box;
use std::time::Duration;

use std::sync::Arc;

use covtune_core::control::{ControlInput, PidConfig, TrackingPid};
use covtune_core::costmap::{Costmap, InflationConfig};
use covtune_core::geom::{Pose2, Vector2};
use covtune_core::map::OccupancyGrid;
use covtune_core::plan::plan;
use covtune_core::preset::Preset;
use covtune_core::setup::Setup;
use covtune_core::track::mppi::{Mppi, MppiConfig};
use covtune_core::track::{PathTracker, TrackerInput};
use criterion::{Criterion, criterion_group, criterion_main};

fn default_setup() -> Setup {
    match Setup::build(Preset::default(), None) {
        Ok(setup) => setup,
        Err(e) => panic!("the default preset does not set up: {e}"),
    }
}

fn whole_default_run(c: &mut Criterion) {
    let setup = default_setup();
    let mut group = c.benchmark_group("run");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(10));
    group.bench_function(
        "default preset, whole coverage run (1160 s simulated)",
        |b| {
            b.iter(|| black_box(setup.run(&mut |_| {})));
        },
    );
    group.finish();
}

/// The metrics must take no longer than the simulation they measure.
fn metrics_against_the_run(c: &mut Criterion) {
    let seed = Preset::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../presets/seed-0.25.toml"
    )))
    .unwrap_or_else(|e| panic!("{e}"));
    let seed = Setup::build(seed, None).unwrap_or_else(|e| panic!("{e}"));
    let default = default_setup();
    let mut group = c.benchmark_group("metrics");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(15));
    group.bench_function(
        "seed-0.25, whole run (realistic plant, 6266 s simulated)",
        |b| {
            b.iter(|| black_box(seed.run(&mut |_| {})));
        },
    );
    let seed_trace = seed.run(&mut |_| {});
    group.bench_function("seed-0.25, every metric of the run", |b| {
        b.iter(|| black_box(seed.metrics(&seed_trace)));
    });
    let default_trace = default.run(&mut |_| {});
    group.bench_function("default preset, every metric of the run", |b| {
        b.iter(|| black_box(default.metrics(&default_trace)));
    });
    group.finish();
}

fn planning_the_hall(c: &mut Criterion) {
    let preset = Preset::default();
    let map = match OccupancyGrid::load(&preset.map_path()) {
        Ok(map) => map,
        Err(e) => panic!("{e}"),
    };
    let cfg = preset.settings.planner.clone();
    c.bench_function("plan the hall (spiral, 1 m tiles)", |b| {
        b.iter(|| black_box(plan(black_box(&map), &cfg)));
    });
    c.bench_function("load the hall map", |b| {
        b.iter(|| black_box(OccupancyGrid::load(&preset.map_path())));
    });
}

fn one_controller_tick(c: &mut Criterion) {
    let mut pid = TrackingPid::new(PidConfig::default());
    let mut input = ControlInput {
        world_from_robot: Pose2::new(1.0, 2.0, 0.3),
        world_from_goal: Pose2::new(1.6, 2.1, 0.25),
        goal_velocity_in_world: Vector2::new(0.5, 0.0),
        goal_w: 0.0,
        dt: 0.05,
        loop_period: 0.05,
    };
    c.bench_function("one tracking_pid update", |b| {
        b.iter(|| {
            // Move the robot a little so the filters see a changing error.
            input.world_from_robot.x += 1e-6;
            black_box(pid.update(black_box(&input)))
        });
    });
}

/// A hall-like room (20 x 10 m at 0.05 m, walls round it), a lane along y = 2 from x = 1 to
/// 15, a U-turn of radius 0.5 and the lane back along y = 3; the robot at 0.4 m/s on the
/// first lane 1 m before the turn, so the local path holds the turn.
fn mppi_control_cycle(c: &mut Criterion) {
    let (w, h) = (400, 200);
    let data = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            if x < 2 || y < 2 || x >= w - 2 || y >= h - 2 {
                100
            } else {
                0
            }
        })
        .collect();
    let grid = OccupancyGrid {
        width: w,
        height: h,
        resolution: 0.05,
        origin_x: 0.0,
        origin_y: 0.0,
        data,
    };
    let costmap = Arc::new(Costmap::from_grid(
        &grid,
        &InflationConfig {
            robot_radius: 0.2,
            ..InflationConfig::default()
        },
    ));
    let mut path = vec![Pose2::new(1.0, 2.0, 0.0)];
    for i in 0..=16 {
        let a = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * f64::from(i) / 16.0;
        path.push(Pose2::new(
            15.0 + 0.5 * a.cos(),
            2.5 + 0.5 * a.sin(),
            a + std::f64::consts::FRAC_PI_2,
        ));
    }
    path.push(Pose2::new(1.0, 3.0, std::f64::consts::PI));
    let input = TrackerInput {
        world_from_robot: Pose2::new(14.0, 2.0, 0.0),
        v: 0.4,
        w: 0.0,
        dt: 0.05,
    };
    let mut group = c.benchmark_group("mppi");
    group
        .sample_size(30)
        .measurement_time(Duration::from_secs(8));
    for batch_size in [2000, 1000, 500] {
        let cfg = MppiConfig {
            batch_size,
            ..MppiConfig::default()
        };
        let mut mppi = Mppi::new(&path, cfg, costmap.clone());
        group.bench_function(
            format!("one control cycle, {batch_size} x 56 trajectories"),
            |b| b.iter(|| black_box(mppi.update(black_box(&input)))),
        );
    }
    group.finish();
}

criterion_group!(
    benches,
    mppi_control_cycle,
    whole_default_run,
    metrics_against_the_run,
    planning_the_hall,
    one_controller_tick
);
criterion_main!(benches);
