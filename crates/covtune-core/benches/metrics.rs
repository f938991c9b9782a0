//! Speed of the metrics alone, part by part, on the default preset's run (the hall, FCPP's
//! spiral, 1160 s simulated) and on the seed's 0.25 m/s run (realistic plant, 6266 s): every
//! metric of a run as `covtune run` computes them, the same with what a sweep's points share
//! (`metrics::Shared`, built once per sweep), and the passes they are made of: the tool's
//! passes over the map, the reachable floor and the plan's area, the progress along the path,
//! jerk.
//! `cargo bench -p covtune-core --bench metrics`; `docs/numbers.md` states the numbers.

use std::hint::black_box;
use std::time::Duration;

use covtune_core::metrics::coverage::{self, CoverageInput};
use covtune_core::metrics::path;
use covtune_core::metrics::{self, Shared};
use covtune_core::preset::Preset;
use covtune_core::setup::Setup;
use covtune_core::trace::Trace;
use criterion::{Criterion, criterion_group, criterion_main};

fn setup(preset: &str) -> Setup {
    let preset = Preset::load(std::path::Path::new(&format!(
        "{}/../../presets/{preset}.toml",
        env!("CARGO_MANIFEST_DIR")
    )))
    .unwrap_or_else(|e| panic!("{preset}: {e}"));
    Setup::build(preset, None).unwrap_or_else(|e| panic!("{e}"))
}

fn coverage_input<'a>(setup: &'a Setup, trace: &'a Trace) -> CoverageInput<'a> {
    let planner = &setup.preset.settings.planner;
    CoverageInput {
        map: &setup.map,
        grid: setup.plan.as_ref().map(|p| &p.grid),
        plant: &trace.plant,
        robot_radius: planner.robot_radius,
        tool_radius: planner.tool_radius,
        unknown_is_free: planner.unknown_is_free,
    }
}

fn metrics_of(c: &mut Criterion, name: &str) {
    let setup = setup(name);
    let trace = setup.run(&mut |_| {});
    let input = setup.metrics_input(&trace);
    let shared = Shared::new(&input);
    let mut group = c.benchmark_group(format!("metrics of {name}"));
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(8));
    group.bench_function("every metric", |b| {
        b.iter(|| black_box(metrics::compute(&input)));
    });
    group.bench_function("every metric, shared across a sweep", |b| {
        b.iter(|| black_box(metrics::compute_shared(&input, &shared)));
    });
    let cov = coverage_input(&setup, &trace);
    let start = trace
        .plant
        .first()
        .map_or((0.0, 0.0), |s| (s.world_from_robot.x, s.world_from_robot.y));
    group.bench_function("coverage: the tool's passes", |b| {
        b.iter(|| black_box(coverage::passes(&cov)));
    });
    group.bench_function("coverage: the reachable floor", |b| {
        b.iter(|| black_box(coverage::reachable_floor(&cov, start)));
    });
    if let Some(plan) = &setup.plan {
        group.bench_function("coverage: the plan's area", |b| {
            b.iter(|| black_box(coverage::plan_area(&cov, &plan.grid, start)));
        });
    }
    let line = path::PathLine::new(&setup.path, 4.0 * cov.tool_radius);
    group.bench_function("path: progress along the path", |b| {
        b.iter(|| black_box(path::follow(&line, &trace.plant, path::look_ahead(input.l))));
    });
    group.bench_function("motion: jerk", |b| {
        b.iter(|| black_box(metrics::motion::jerk(&trace.plant)));
    });
    group.finish();
}

fn default_preset(c: &mut Criterion) {
    metrics_of(c, "default");
}

fn seed_025(c: &mut Criterion) {
    metrics_of(c, "seed-0.25");
}

criterion_group!(benches, default_preset, seed_025);
criterion_main!(benches);
