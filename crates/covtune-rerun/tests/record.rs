//! Writes a recording of a synthetic straight-line run with `write_rrd`, decodes the file with
//! Rerun's own decoder and checks what is in it.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::path::Path;

use covtune_core::geom::{Point2, Pose2};
use covtune_core::map::{FREE, OCCUPIED, OccupancyGrid, UNKNOWN};
use covtune_core::metrics::Metrics;
use covtune_core::trace::{PlantSample, SectionRecord, TickRecord, Trace};
use covtune_core::track::mppi::critics::CRITICS;
use covtune_rerun::{
    ComparedRun, PinnedRun, PlotScales, PlotWindow, RecordError, Recorder, SceneInfo, entity_name,
    run_colour, tick_series_paths, write_compare_rrd, write_rrd,
};
use re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};

/// The settings the synthetic recordings carry.
const PRESET_TOML: &str = "[controller]\nKp_long = 2.0\n";

/// Controller period of the synthetic run \[s\].
const DT: f64 = 0.05;
/// Number of controller ticks of the synthetic run.
const TICKS: usize = 400;
/// Plant samples per controller tick.
const PLANT_PER_TICK: usize = 5;
/// Speed of the synthetic run [m/s].
const SPEED: f64 = 0.4;

/// A 4 m x 2 m map at 0.05 m/cell: free inside, an occupied border, an unknown corner.
fn map() -> OccupancyGrid {
    let (width, height) = (80, 40);
    let mut data = vec![FREE; width * height];
    for iy in 0..height {
        for ix in 0..width {
            if ix == 0 || iy == 0 || ix == width - 1 || iy == height - 1 {
                data[iy * width + ix] = OCCUPIED;
            } else if ix > 70 && iy > 30 {
                data[iy * width + ix] = UNKNOWN;
            }
        }
    }
    OccupancyGrid {
        width,
        height,
        resolution: 0.05,
        origin_x: -0.5,
        origin_y: -1.0,
        data,
    }
}

/// A robot driving the x axis at constant speed, 0.01 m to the left of the line.
fn trace() -> Trace {
    let ticks = (0..TICKS)
        .map(|i| {
            let t_s = i as f64 * DT;
            let x = SPEED * t_s;
            let pose = Pose2::new(x, 0.01, 0.0);
            TickRecord {
                t_s,
                dt_s: DT,
                world_from_robot_feedback: pose,
                world_from_robot_true: pose,
                world_from_goal: Pose2::new(x + 0.02, 0.0, 0.0),
                goal_v: SPEED,
                v_cmd: SPEED + 0.01,
                v: SPEED,
                e_long: 0.02,
                e_lat: -0.01,
                p_long: 0.02,
                p_lat: -0.01,
                scale_long: 1.0,
                control_point_in_world: Point2::new(x + 0.1, 0.01),
                goal_point_in_world: Point2::new(x + 0.12, 0.0),
                // A tracking_pid run: the path trackers' values and MPPI's critic costs do
                // not apply (NaN, as the simulation records them on a PID tick).
                curvature: f64::NAN,
                regulated_v: f64::NAN,
                critics: [f64::NAN; CRITICS],
                ..TickRecord::default()
            }
        })
        .collect();
    let plant = (0..TICKS * PLANT_PER_TICK)
        .map(|i| {
            let t_s = i as f64 * DT / PLANT_PER_TICK as f64;
            PlantSample {
                t_s,
                world_from_robot: Pose2::new(SPEED * t_s, 0.01, 0.0),
                v: SPEED,
                ..PlantSample::default()
            }
        })
        .collect();
    let sections = (0..4)
        .map(|i| SectionRecord {
            index: i,
            start_s: i as f64 * 5.0,
            world_from_start: Pose2::new(i as f64 * 2.0, 0.0, 0.0),
            world_from_end: Pose2::new((i + 1) as f64 * 2.0, 0.0, 0.0),
            length_m: 2.0,
            yaw_change_rad: 0.0,
            duration_s: 5.0,
        })
        .collect();
    Trace {
        ticks,
        plant,
        carrot: Vec::new(),
        sections,
        mppi: Vec::new(),
        end_s: TICKS as f64 * DT,
        completed: true,
        diverged: None,
        ..Trace::default()
    }
}

fn plan() -> Vec<Pose2> {
    (0..=4)
        .map(|i| Pose2::new(i as f64 * 2.0, 0.0, 0.0))
        .collect()
}

fn scene<'a>(map: &'a OccupancyGrid, plan: &'a [Pose2]) -> SceneInfo<'a> {
    SceneInfo {
        map,
        plan,
        robot_radius: 0.3,
        tool_radius: 0.2,
        l: 0.1,
        preset_toml: Some(PRESET_TOML.to_owned()),
        controller: covtune_core::track::ControllerKind::TrackingPid,
        scales: PlotScales {
            linear_mps: SPEED,
            angular_radps: 0.5,
            curvature_per_m: 4.0,
            lateral_in_command: false,
        },
        window: PlotWindow::default(),
    }
}

fn metrics() -> Metrics {
    Metrics {
        path_deviation_rms_m: 0.01,
        path_deviation_max_m: 0.0125,
        sections: 4,
        completed: true,
        preset: "synthetic".into(),
        version: "test".into(),
        ..Metrics::default()
    }
}

/// What the recording store of a file holds, per entity path.
#[derive(Debug, Default)]
struct Entity {
    /// Rows in temporal chunks.
    temporal_rows: usize,
    /// Rows in static chunks.
    static_rows: usize,
    /// Names of the timelines the temporal rows are on.
    timelines: Vec<String>,
    /// Every chunk, for value checks.
    chunks: Vec<Chunk>,
}

/// Decodes an `.rrd` file into the recording store's chunks, by entity path.
/// Also returns whether a blueprint store was in the file.
fn decode(path: &Path) -> (BTreeMap<String, Entity>, bool) {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    collect(DecoderApp::decode_lazy(file).map(Result::unwrap))
}

/// Sorts log messages into the recording store's chunks, by entity path.
fn collect(msgs: impl IntoIterator<Item = LogMsg>) -> (BTreeMap<String, Entity>, bool) {
    let mut entities: BTreeMap<String, Entity> = BTreeMap::new();
    let mut blueprint = false;
    for msg in msgs {
        let LogMsg::ArrowMsg(store_id, arrow_msg) = msg else {
            continue;
        };
        if !store_id.is_recording() {
            blueprint = true;
            continue;
        }
        let chunk = Chunk::from_arrow_msg(&arrow_msg).unwrap();
        let entity = entities.entry(chunk.entity_path().to_string()).or_default();
        if chunk.is_static() {
            entity.static_rows += chunk.num_rows();
        } else {
            entity.temporal_rows += chunk.num_rows();
            for name in chunk.timelines().keys() {
                if !entity.timelines.contains(&name.to_string()) {
                    entity.timelines.push(name.to_string());
                }
            }
        }
        entity.chunks.push(chunk);
    }
    (entities, blueprint)
}

/// All scalar values logged on an entity, in row order.
fn scalars(entity: &Entity) -> Vec<f64> {
    let component = rerun::Scalars::descriptor_scalars().component;
    entity
        .chunks
        .iter()
        .flat_map(|c| c.iter_slices::<f64>(component).flatten().copied())
        .collect()
}

/// The series only a path tracker's ticks have values for.
fn is_tracker_series(path: &str) -> bool {
    path.ends_with("/regulated") || path.starts_with("plots/tracker/") || is_critic_series(path)
}

/// MPPI's critic costs (NaN, so not logged, on another controller's run).
fn is_critic_series(path: &str) -> bool {
    path.starts_with("plots/mppi/")
}

fn written() -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.rrd");
    let map = map();
    let plan = plan();
    let scene = scene(&map, &plan);
    write_rrd(&path, &scene, &trace(), &metrics()).unwrap();
    (dir, path)
}

#[test]
fn recording_has_the_documented_entities() {
    let (dir, path) = written();
    let (entities, blueprint) = decode(&path);
    // Root paths print with a leading slash.
    for expected in [
        "/world",
        "/world/map",
        "/world/plan/path",
        "/world/plan/poses",
        "/world/robot",
        "/world/robot/footprint",
        "/world/robot/tool",
        "/world/robot/heading",
        "/world/carrot",
        "/world/control_point",
        "/world/goal_point",
        "/world/pose_feedback",
        "/world/trail/0000",
        "/world/sections/starts",
        "/world/sections/current",
        "/log/sections",
        "/metrics/table",
        "/metrics/path_deviation_rms_m",
        "/metrics/completed",
    ] {
        assert!(
            entities.contains_key(expected),
            "{expected} missing; have {:?}",
            entities.keys().collect::<Vec<_>>()
        );
    }
    assert!(blueprint, "the default blueprint was not written");
    // Only the finished file is left behind: no temporary file.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["run.rrd"]);
}

#[test]
fn a_path_trackers_curvature_and_regulated_speed_are_plotted_and_its_pid_terms_are_not() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tracker.rrd");
    let map = map();
    let plan = plan();
    let mut trace = trace();
    for (i, t) in trace.ticks.iter_mut().enumerate() {
        *t = TickRecord {
            v_cmd: SPEED,
            v: SPEED,
            curvature: 0.001 * i as f64,
            regulated_v: SPEED,
            mode: Some(covtune_core::track::Mode::Track),
            ..TickRecord::path_tracker(
                t.t_s,
                DT,
                t.world_from_robot_true,
                t.world_from_robot_true,
                t.world_from_goal,
            )
        };
    }
    write_rrd(&path, &scene(&map, &plan), &trace, &metrics()).unwrap();
    let (entities, _) = decode(&path);
    let curvature = scalars(&entities["/plots/tracker/curvature"]);
    assert_eq!(curvature.len(), TICKS);
    assert_eq!(curvature[10], 0.001 * 10.0);
    assert_eq!(
        scalars(&entities["/plots/linear_velocity/regulated"]),
        vec![SPEED; TICKS]
    );
    for pid in [
        "/plots/errors/long",
        "/plots/pid/ang/p",
        "/plots/coupling_scale",
    ] {
        assert_eq!(
            entities[pid].temporal_rows, 0,
            "{pid} logged on a path tracker's run"
        );
    }
    // The look-ahead point is drawn where the carrot is.
    assert_eq!(entities["/world/carrot"].temporal_rows, TICKS);
}

#[test]
fn an_mppi_runs_critic_costs_and_trajectories_are_recorded() {
    use covtune_core::trace::MppiCycle;
    use covtune_rerun::{MPPI_OPTIMAL, MPPI_ROLLOUTS};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mppi.rrd");
    let map = map();
    let plan = plan();
    let mut trace = trace();
    let mut cycles = Vec::new();
    for (i, t) in trace.ticks.iter_mut().enumerate() {
        let mut critics = [1.0 + i as f64; CRITICS];
        // ObstaclesCritic off (NaN), as in nav2_params.yaml.
        critics[2] = f64::NAN;
        *t = TickRecord {
            critics,
            ..TickRecord::path_tracker(
                t.t_s,
                DT,
                t.world_from_robot_true,
                t.world_from_robot_true,
                t.world_from_goal,
            )
        };
        let x = t.world_from_robot_true.x as f32;
        cycles.push(MppiCycle {
            t_s: t.t_s,
            optimal: vec![[x, 0.0], [x + 0.5, 0.0]],
            // Every tenth cycle keeps two rollouts.
            rollouts: if i % 10 == 0 {
                vec![vec![[x, 0.0], [x + 0.4, 0.1]]; 2]
            } else {
                Vec::new()
            },
        });
    }
    trace.mppi = cycles;
    write_rrd(&path, &scene(&map, &plan), &trace, &metrics()).unwrap();
    let (entities, _) = decode(&path);
    let follow = scalars(&entities["/plots/mppi/path_follow"]);
    assert_eq!(follow.len(), TICKS);
    assert_eq!(follow[7], 8.0);
    assert_eq!(entities["/plots/mppi/obstacles"].temporal_rows, 0);
    assert_eq!(entities[&format!("/{MPPI_OPTIMAL}")].temporal_rows, TICKS);
    assert_eq!(
        entities[&format!("/{MPPI_ROLLOUTS}")].temporal_rows,
        TICKS / 10
    );
}

#[test]
fn every_tick_series_has_one_row_per_tick_on_sim_time() {
    let (_dir, path) = written();
    let (entities, _) = decode(&path);
    let mut count = 0;
    for series in tick_series_paths() {
        // The path trackers' series have no rows on a PID run (their values are NaN).
        if is_tracker_series(series) {
            assert_eq!(entities[&format!("/{series}")].temporal_rows, 0, "{series}");
            continue;
        }
        let entity = &entities[&format!("/{series}")];
        assert_eq!(entity.temporal_rows, TICKS, "{series}");
        assert_eq!(entity.timelines, ["sim_time"], "{series}");
        assert!(entity.static_rows >= 1, "{series} has no style");
        count += 1;
    }
    assert_eq!(count, 19);
    assert_eq!(entities["/world/robot"].temporal_rows, TICKS);
    assert_eq!(entities["/world/carrot"].temporal_rows, TICKS);

    let commanded = scalars(&entities["/plots/linear_velocity/commanded"]);
    assert_eq!(commanded.len(), TICKS);
    assert!(
        commanded
            .iter()
            .all(|&v| (v - (SPEED + 0.01)).abs() < 1e-12)
    );
    let lat = scalars(&entities["/plots/errors/lat"]);
    assert!(lat.iter().all(|&v| (v + 0.01).abs() < 1e-12));
}

#[test]
fn metrics_are_logged_once_with_their_values() {
    let (_dir, path) = written();
    let (entities, _) = decode(&path);
    assert_eq!(scalars(&entities["/metrics/path_deviation_rms_m"]), [0.01]);
    assert_eq!(scalars(&entities["/metrics/sections"]), [4.0]);
    assert_eq!(scalars(&entities["/metrics/completed"]), [1.0]);
    // Strings are in the table only.
    assert!(!entities.contains_key("/metrics/preset"));
    assert_eq!(entities["/metrics/table"].temporal_rows, 1);
}

#[test]
fn sections_are_logged_at_their_start_times() {
    let (_dir, path) = written();
    let (entities, _) = decode(&path);
    assert_eq!(entities["/log/sections"].temporal_rows, 4);
    assert_eq!(entities["/world/sections/current"].temporal_rows, 4);
    assert_eq!(entities["/world/sections/starts"].temporal_rows, 0);
}

#[test]
fn trail_covers_the_driven_distance_in_pieces() {
    let (_dir, path) = written();
    let (entities, _) = decode(&path);
    let pieces: Vec<_> = entities
        .keys()
        .filter(|k| k.starts_with("/world/trail/"))
        .collect();
    // 0.4 m/s for 20 s = 8 m at one vertex per 0.02 m: 400 vertices, 100 per piece.
    assert!(
        (4..=5).contains(&pieces.len()),
        "{} trail pieces",
        pieces.len()
    );
}

#[test]
fn unwritable_path_fails_naming_it_and_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    // Root may write anywhere, so make the parent a regular file rather than read-only.
    let blocker = dir.path().join("not_a_dir");
    std::fs::write(&blocker, b"x").unwrap();
    let path = blocker.join("run.rrd");
    let map = map();
    let plan = plan();
    let scene = scene(&map, &plan);
    let err = write_rrd(&path, &scene, &trace(), &metrics()).unwrap_err();
    assert!(matches!(err, RecordError::Create { .. }), "{err:?}");
    assert!(
        err.to_string().contains(&path.display().to_string()),
        "{err}"
    );
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["not_a_dir"]);
}

#[test]
fn failed_rename_names_the_path_and_removes_the_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    // A non-empty directory cannot be replaced by a file.
    let path = dir.path().join("run.rrd");
    std::fs::create_dir(&path).unwrap();
    std::fs::write(path.join("keep"), b"x").unwrap();
    let map = map();
    let plan = plan();
    let scene = scene(&map, &plan);
    let err = write_rrd(&path, &scene, &trace(), &metrics()).unwrap_err();
    assert!(
        matches!(
            err,
            RecordError::File(covtune_core::atomic::AtomicError::Rename { .. })
        ),
        "{err:?}"
    );
    assert!(
        err.to_string().contains(&path.display().to_string()),
        "{err}"
    );
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["run.rrd"]);
}

#[test]
fn a_1500_s_run_is_logged_in_full() {
    // 30 000 controller ticks at 20 Hz and the plant at 100 Hz, as a 1500 s run has.
    let ticks: Vec<TickRecord> = (0..30_000)
        .map(|i| {
            let t_s = i as f64 * DT;
            let pose = Pose2::new((t_s * 0.2).sin() * 5.0, (t_s * 0.3).cos() * 3.0, t_s);
            TickRecord {
                t_s,
                world_from_robot_feedback: pose,
                world_from_robot_true: pose,
                world_from_goal: pose,
                ..TickRecord::default()
            }
        })
        .collect();
    let plant = (0..150_000)
        .map(|i| {
            let t_s = i as f64 * 0.01;
            PlantSample {
                t_s,
                world_from_robot: Pose2::new((t_s * 0.2).sin() * 5.0, (t_s * 0.3).cos() * 3.0, t_s),
                ..PlantSample::default()
            }
        })
        .collect();
    let trace = Trace {
        ticks,
        plant,
        end_s: 1500.0,
        ..trace()
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("long.rrd");
    let map = map();
    let plan = plan();
    let scene = scene(&map, &plan);
    // Only completeness is asserted: speed is not tested on shared, noisy machines.
    write_rrd(&path, &scene, &trace, &metrics()).unwrap();
    let (entities, _) = decode(&path);
    assert_eq!(entities["/plots/errors/lat"].temporal_rows, 30_000);
}

#[test]
fn consecutive_batches_log_the_same_rows_as_one() {
    let map = map();
    let plan = plan();
    let scene = scene(&map, &plan);
    let trace = trace();
    let (stream, storage) = rerun::RecordingStreamBuilder::new("covtune-test")
        .enabled(true)
        .memory()
        .unwrap();
    let recorder = Recorder::new(stream);
    recorder.log_scene(&scene).unwrap();
    // A live run: ticks, plant samples and sections arrive in batches of one second.
    let per_tick = PLANT_PER_TICK;
    for (i, ticks) in trace.ticks.chunks(20).enumerate() {
        let plant = &trace.plant[i * 20 * per_tick..(i * 20 + ticks.len()) * per_tick];
        recorder.log_ticks(ticks, plant).unwrap();
        let t_end = ticks.last().unwrap().t_s;
        let sections: Vec<_> = trace
            .sections
            .iter()
            .filter(|s| s.start_s <= t_end && s.start_s > t_end - 1.0)
            .copied()
            .collect();
        recorder.log_sections(&sections).unwrap();
    }
    recorder.stream().flush_blocking().unwrap();
    let (entities, _) = collect(storage.take());
    for series in tick_series_paths().filter(|s| !is_tracker_series(s)) {
        assert_eq!(
            entities[&format!("/{series}")].temporal_rows,
            TICKS,
            "{series}"
        );
    }
    assert_eq!(entities["/log/sections"].temporal_rows, 4);
    // The trail continues across batches: the same pieces as one batch gives.
    let pieces = entities
        .keys()
        .filter(|k| k.starts_with("/world/trail/"))
        .count();
    let (one_batch, _) = decode(&written().1);
    let one_batch_pieces = one_batch
        .keys()
        .filter(|k| k.starts_with("/world/trail/"))
        .count();
    assert_eq!(pieces, one_batch_pieces);
    // Each piece's style is logged once, however many batches it spans.
    for (path, entity) in entities
        .iter()
        .filter(|(k, _)| k.starts_with("/world/trail/"))
    {
        assert_eq!(entity.static_rows, 1, "{path}");
    }
}

#[test]
fn a_comparison_holds_every_run_under_its_name_and_one_table() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("compare.rrd");
    let (map, plan) = (map(), plan());
    let (trace, metrics) = (trace(), metrics());
    // The second run drives 1 cm/s slower: its samples differ from the first's.
    let mut slower = trace.clone();
    for t in &mut slower.ticks {
        t.v -= 0.01;
    }
    let runs = [("a", &trace), ("b-2", &slower)].map(|(name, trace)| ComparedRun {
        name: name.to_owned(),
        scene: scene(&map, &plan),
        trace,
        metrics: &metrics,
    });
    write_compare_rrd(&path, &runs, "| run | v |\n|---|---|\n").unwrap();
    let (entities, blueprint) = decode(&path);
    assert!(blueprint, "the comparison layout was not written");
    assert_eq!(entities["/compare/table"].static_rows, 1);
    for name in ["a", "b-2"] {
        for series in tick_series_paths().filter(|s| !is_tracker_series(s)) {
            let entity = &entities[&format!("/runs/{name}/{series}")];
            assert_eq!(entity.temporal_rows, TICKS, "{name}: {series}");
        }
        for part in ["world", "world/map", "world/trail/0000", "metrics/table"] {
            let key = format!("/runs/{name}/{part}");
            assert!(entities.contains_key(&key), "{key} missing");
        }
    }
    // Nothing outside runs/ but the table (and Rerun's own `__` entities): each run's scene is
    // its own.
    assert!(
        entities
            .keys()
            .all(|k| k.starts_with("/runs/") || k == "/compare/table" || k.starts_with("/__")),
        "{:?}",
        entities.keys().collect::<Vec<_>>()
    );
    let v =
        |name: &str| scalars(&entities[&format!("/runs/{name}/plots/linear_velocity/measured")]);
    let (a, b) = (v("a"), v("b-2"));
    assert!(a.iter().zip(&b).all(|(a, b)| (a - b - 0.01).abs() < 1e-12));
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["compare.rrd"]);
}

#[test]
fn entity_names_keep_letters_digits_and_marks_only() {
    assert_eq!(entity_name("seed-0.25_tuned"), "seed-0.25_tuned");
    assert_eq!(entity_name("presets/a b.toml"), "presets_a_b.toml");
    assert_eq!(entity_name("ä"), "_");
    assert_ne!(run_colour(0), run_colour(1));
    assert_eq!(run_colour(0), run_colour(8));
}

#[test]
fn a_pinned_run_is_overlaid_in_its_colour_and_hidden_when_unpinned() {
    let trace = trace();
    let (stream, storage) = rerun::RecordingStreamBuilder::new("covtune-test")
        .enabled(true)
        .memory()
        .unwrap();
    let recorder = Recorder::new(stream);
    recorder
        .log_pin(
            3,
            "pin 3",
            run_colour(2),
            &PinnedRun::of(&trace.ticks, &trace.plant),
        )
        .unwrap();
    recorder.hide_pin(3).unwrap();
    recorder.stream().flush_blocking().unwrap();
    let (entities, _) = collect(storage.take());
    for path in [
        "/plots/linear_velocity/pin3",
        "/plots/angular_velocity/pin3",
        "/plots/errors/pin3_long",
        "/plots/errors/pin3_lat",
        "/plots/errors/pin3_ang",
    ] {
        let entity = &entities[path];
        assert_eq!(entity.temporal_rows, TICKS, "{path}");
        // The style, then the hiding.
        assert_eq!(entity.static_rows, 2, "{path}");
    }
    let v = scalars(&entities["/plots/linear_velocity/pin3"]);
    assert!(v.iter().zip(&trace.ticks).all(|(v, t)| *v == t.v));
    // The driven path, then the emptied one.
    assert_eq!(entities["/world/pins/3"].static_rows, 2);
}

#[test]
fn a_recording_carries_its_settings_and_live_changes_at_their_times() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("live.rrd");
    let stream = rerun::RecordingStreamBuilder::new("covtune-test")
        .save(&path)
        .unwrap();
    let recorder = Recorder::new(stream.clone());
    let map = map();
    let plan = plan();
    recorder.log_scene(&scene(&map, &plan)).unwrap();
    recorder
        .log_settings_change(
            9.0,
            "[controller]\nKp_long = 4.0\n",
            "controller.Kp_long 3 -> 4",
        )
        .unwrap();
    recorder
        .log_settings_change(
            5.0,
            "[controller]\nKp_long = 3.0\n",
            "controller.Kp_long 2 -> 3",
        )
        .unwrap();
    stream.flush_blocking().unwrap();
    drop(recorder);
    drop(stream);
    let runs = covtune_rerun::read_settings(&path).unwrap();
    assert_eq!(runs.len(), 1);
    let run = &runs[0];
    assert_eq!(run.run, "");
    assert_eq!(run.version.as_deref(), Some(covtune_rerun::VERSION));
    assert_eq!(run.initial, PRESET_TOML);
    assert_eq!(run.at(Some(4.9)), PRESET_TOML);
    assert_eq!(run.at(Some(5.0)), "[controller]\nKp_long = 3.0\n");
    assert_eq!(run.at(None), "[controller]\nKp_long = 4.0\n");
    let (entities, _) = decode(&path);
    assert_eq!(entities["/settings/preset"].static_rows, 1);
    assert_eq!(entities["/settings/changes"].temporal_rows, 2);
}

#[test]
fn reading_settings_from_what_is_not_a_recording_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("notes.rrd");
    std::fs::write(&path, "these are not the recordings you are looking for").unwrap();
    let e = covtune_rerun::read_settings(&path).unwrap_err().to_string();
    assert!(
        e.contains("notes.rrd") && e.contains("not a Rerun recording"),
        "{e}"
    );
    let (_dir, written) = {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bare.rrd");
        let map = map();
        let plan = plan();
        let mut bare = scene(&map, &plan);
        bare.preset_toml = None;
        write_rrd(&p, &bare, &trace(), &metrics()).unwrap();
        (dir, p)
    };
    let e = covtune_rerun::read_settings(&written)
        .unwrap_err()
        .to_string();
    assert!(e.contains("without covtune's settings"), "{e}");
}

#[test]
fn the_swath_is_the_trail_as_wide_as_the_tool_translucent_and_under_the_plan() {
    let (_dir, path) = written();
    let (entities, _) = decode(&path);
    let trail = &entities["/world/trail/0000"];
    let swath = &entities["/world/swath/0000"];
    // The same strips at the same times.
    assert_eq!(swath.temporal_rows, trail.temporal_rows);
    assert!(swath.temporal_rows > 0);
    let radii = rerun::LineStrips2D::descriptor_radii().component;
    let colors = rerun::LineStrips2D::descriptor_colors().component;
    let order = rerun::LineStrips2D::descriptor_draw_order().component;
    let r: Vec<f32> = swath
        .chunks
        .iter()
        .flat_map(|c| c.iter_slices::<f32>(radii).flatten().copied())
        .collect();
    // Positive radii are scene units: metres, the tool radius of the scene (0.2 m).
    assert_eq!(r, [0.2]);
    let c: Vec<u32> = swath
        .chunks
        .iter()
        .flat_map(|c| c.iter_slices::<u32>(colors).flatten().copied())
        .collect();
    assert_eq!(c.len(), 1);
    let alpha = c[0] & 0xff;
    assert!(alpha > 0 && alpha < 128, "translucent: alpha {alpha}");
    let d: Vec<f32> = swath
        .chunks
        .iter()
        .flat_map(|c| c.iter_slices::<f32>(order).flatten().copied())
        .collect();
    assert!(d[0] < 20.0, "under the plan's lines (draw order 20): {d:?}");
    // The centreline over it is a thin line in UI points (a negative radius), thinner than
    // the plan's 1-point line, so the swath shows around it.
    let t: Vec<f32> = trail
        .chunks
        .iter()
        .flat_map(|c| c.iter_slices::<f32>(radii).flatten().copied())
        .collect();
    assert_eq!(t, [covtune_rerun::TRAIL_RADIUS_POINTS]);
    assert!(t[0] < 0.0 && t[0] > -1.0);
}

/// The blueprint stores' entries in a file: entity path -> chunks.
fn blueprint_entries(path: &Path) -> BTreeMap<String, Vec<Chunk>> {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut entries: BTreeMap<String, Vec<Chunk>> = BTreeMap::new();
    for msg in DecoderApp::decode_lazy(file).map(Result::unwrap) {
        if let LogMsg::ArrowMsg(store_id, arrow_msg) = msg
            && !store_id.is_recording()
        {
            let chunk = Chunk::from_arrow_msg(&arrow_msg).unwrap();
            entries
                .entry(chunk.entity_path().to_string())
                .or_default()
                .push(chunk);
        }
    }
    entries
}

/// The last value of `component` in `chunks`, if any.
fn last<C: rerun::Component>(chunks: &[Chunk], component: rerun::ComponentIdentifier) -> Option<C> {
    chunks
        .iter()
        .flat_map(|c| {
            (0..c.num_rows()).filter_map(move |row| c.component_batch::<C>(component, row))
        })
        .filter_map(|batch| batch.unwrap().into_iter().next())
        .next_back()
}

/// The blueprint's views: display name -> (class, origin, entity path of the view).
fn views(entries: &BTreeMap<String, Vec<Chunk>>) -> BTreeMap<String, (String, String, String)> {
    use rerun::external::re_sdk_types::blueprint::archetypes::ViewBlueprint;
    use rerun::external::re_sdk_types::blueprint::components::ViewClass;
    entries
        .iter()
        .filter(|(path, _)| path.starts_with("/view/") && path.matches('/').count() == 2)
        .map(|(path, chunks)| {
            let name: rerun::components::Name =
                last(chunks, ViewBlueprint::descriptor_display_name().component).unwrap();
            let class: ViewClass = last(
                chunks,
                ViewBlueprint::descriptor_class_identifier().component,
            )
            .unwrap();
            let origin: rerun::external::re_sdk_types::blueprint::components::ViewOrigin =
                last(chunks, ViewBlueprint::descriptor_space_origin().component).unwrap();
            (
                name.to_string(),
                (class.0.to_string(), origin.0.to_string(), path.clone()),
            )
        })
        .collect()
}

/// A scalar axis' range in the blueprint, if set.
fn y_range(entries: &BTreeMap<String, Vec<Chunk>>, view: &str) -> Option<(f64, f64)> {
    use rerun::external::re_sdk_types::blueprint::archetypes::ScalarAxis;
    let chunks = entries.get(&format!("{view}/ScalarAxis"))?;
    let r: rerun::components::Range1D = last(chunks, ScalarAxis::descriptor_range().component)?;
    Some((r.start(), r.end()))
}

fn close(a: (f64, f64), b: (f64, f64)) -> bool {
    (a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9
}

#[test]
fn layout_frames_the_map_with_a_margin() {
    use rerun::external::re_sdk_types::blueprint::archetypes::VisualBounds2D;
    let (_dir, path) = written();
    let entries = blueprint_entries(&path);
    let views = views(&entries);
    let (class, origin, map_view) = &views["Map"];
    assert_eq!((class.as_str(), origin.as_str()), ("2D", "/"));
    let bounds: rerun::external::re_sdk_types::blueprint::components::VisualBounds2D = last(
        &entries[&format!("{map_view}/VisualBounds2D")],
        VisualBounds2D::descriptor_range().component,
    )
    .unwrap();
    // The map: 80 x 40 cells of 0.05 m from (-0.5, -1.0), so x in -0.5..3.5 and y in
    // -1.0..1.0 (in the view, y flipped: -1.0..1.0 as well); margin 5 % of 4 m = 0.2 m.
    let (x, y) = (bounds.0.x_range, bounds.0.y_range);
    assert!(close((x.0[0], x.0[1]), (-0.7, 3.7)), "{x:?}");
    assert!(close((y.0[0], y.0[1]), (-1.2, 1.2)), "{y:?}");
}

#[test]
fn layout_plots_end_at_the_cursor_over_the_chosen_window() {
    use rerun::datatypes::{TimeInt, TimeRangeBoundary};
    use rerun::external::re_sdk_types::blueprint::archetypes::TimeAxis;
    use rerun::external::re_sdk_types::blueprint::components::{LinkAxis, TimeRange};
    for (window, start) in [
        (
            PlotWindow::Last30s,
            TimeRangeBoundary::CursorRelative(TimeInt(-30_000_000_000)),
        ),
        (
            PlotWindow::Last2min,
            TimeRangeBoundary::CursorRelative(TimeInt(-120_000_000_000)),
        ),
        (PlotWindow::WholeRun, TimeRangeBoundary::Infinite),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.rrd");
        let (map, plan) = (map(), plan());
        let scene = scene(&map, &plan).with_window(window);
        write_rrd(&path, &scene, &trace(), &metrics()).unwrap();
        let entries = blueprint_entries(&path);
        let plots: Vec<_> = views(&entries)
            .into_values()
            .filter(|(class, _, _)| class == "TimeSeries")
            .collect();
        assert_eq!(plots.len(), 7, "{window}: {plots:?}");
        for (_, origin, view) in plots {
            let axis = &entries[&format!("{view}/TimeAxis")];
            let range: TimeRange = last(axis, TimeAxis::descriptor_view_range().component).unwrap();
            assert_eq!(range.0.start, start, "{window} {origin}");
            assert_eq!(
                range.0.end,
                TimeRangeBoundary::AT_CURSOR,
                "{window} {origin}"
            );
            let link: LinkAxis = last(axis, TimeAxis::descriptor_link().component).unwrap();
            assert_eq!(link, LinkAxis::Independent);
        }
    }
}

#[test]
fn layout_y_axes_have_the_quantity_span_and_hold_the_run() {
    let by_origin = |path: &Path| {
        let entries = blueprint_entries(path);
        views(&entries)
            .into_values()
            .filter_map(|(_, origin, view)| Some((origin, y_range(&entries, &view)?)))
            .collect::<BTreeMap<String, (f64, f64)>>()
    };
    let (_dir, path) = written();
    let ranges = by_origin(&path);
    // Set speed 0.4 m/s, turn rate 0.5 rad/s: spans +-1.25 times those, then 5 % margins.
    // The synthetic run (v 0.4, v_cmd 0.41, errors 0.02 and -0.01, scale 1) stays inside.
    let expected = [
        ("plots/linear_velocity", (-0.55, 0.55)),
        ("plots/angular_velocity", (-0.6875, 0.6875)),
        ("plots/errors", (-0.11, 0.11)),
        ("plots/coupling_scale", (-0.05, 1.05)),
        ("plots/pid/long", (-0.55, 0.55)),
        ("plots/pid/lat", (-0.55, 0.55)),
        ("plots/pid/ang", (-0.6875, 0.6875)),
    ];
    assert_eq!(ranges.len(), expected.len(), "{ranges:?}");
    for (origin, range) in expected {
        assert!(
            close(ranges[origin], range),
            "{origin}: {:?}",
            ranges[origin]
        );
    }

    // A run that leaves a span widens it to its values (written after the run, the file
    // knows them): a 1.0 m/s spike and a -0.3 m cross-track error.
    let mut spiky = trace();
    spiky.ticks[10].v = 1.0;
    spiky.ticks[20].e_lat = -0.3;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("spiky.rrd");
    let (map, plan) = (map(), plan());
    write_rrd(&path, &scene(&map, &plan), &spiky, &metrics()).unwrap();
    let ranges = by_origin(&path);
    // -0.5..1.0 with 0.075 margins; -0.3..0.1 with 0.02 margins.
    assert!(close(ranges["plots/linear_velocity"], (-0.575, 1.075)));
    assert!(close(ranges["plots/errors"], (-0.32, 0.12)));
    assert!(close(ranges["plots/angular_velocity"], (-0.6875, 0.6875)));
}

#[test]
fn each_trail_and_swath_piece_has_its_style_before_its_first_strip() {
    let (_dir, path) = written();
    let file = std::io::BufReader::new(std::fs::File::open(&path).unwrap());
    // Entity -> (position of its first static chunk, of its first temporal chunk).
    let mut first: BTreeMap<String, (Option<usize>, Option<usize>)> = BTreeMap::new();
    for (i, msg) in DecoderApp::decode_lazy(file)
        .map(Result::unwrap)
        .enumerate()
    {
        let LogMsg::ArrowMsg(store, arrow) = msg else {
            continue;
        };
        if !store.is_recording() {
            continue;
        }
        let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
        let entity = chunk.entity_path().to_string();
        if !entity.starts_with("/world/trail/") && !entity.starts_with("/world/swath/") {
            continue;
        }
        let slot = first.entry(entity).or_default();
        let which = if chunk.is_static() {
            &mut slot.0
        } else {
            &mut slot.1
        };
        which.get_or_insert(i);
    }
    assert!(first.len() >= 4, "{first:?}");
    for (entity, (style, strips)) in first {
        let (style, strips) = (style.unwrap(), strips.unwrap());
        assert!(
            style < strips,
            "{entity}: style at {style}, strips from {strips}"
        );
    }
}

/// The strips of the last row of `chunks` that has any.
fn last_strips(chunks: &[Chunk]) -> Vec<Vec<[f32; 2]>> {
    let component = rerun::LineStrips2D::descriptor_strips().component;
    chunks
        .iter()
        .flat_map(|c| {
            (0..c.num_rows()).filter_map(move |row| {
                c.component_batch::<rerun::components::LineStrip2D>(component, row)
            })
        })
        .map(|batch| {
            batch
                .unwrap()
                .into_iter()
                .map(|strip| strip.0.iter().map(|v| v.0).collect())
                .collect()
        })
        .next_back()
        .unwrap_or_default()
}

/// The synthetic run logged live, in one-second batches, into a recorder keeping `history`.
fn logged_live(history: covtune_rerun::MapHistory) -> BTreeMap<String, Entity> {
    let map = map();
    let plan = plan();
    let trace = trace();
    let (stream, storage) = rerun::RecordingStreamBuilder::new("covtune-test")
        .enabled(true)
        .memory()
        .unwrap();
    let recorder = Recorder::new(stream).with_history(history);
    recorder.log_scene(&scene(&map, &plan)).unwrap();
    for (i, ticks) in trace.ticks.chunks(20).enumerate() {
        let plant = &trace.plant[i * 20 * PLANT_PER_TICK..(i * 20 + ticks.len()) * PLANT_PER_TICK];
        recorder.log_ticks(ticks, plant).unwrap();
    }
    recorder.stream().flush_blocking().unwrap();
    collect(storage.take()).0
}

#[test]
fn a_live_map_holds_the_swath_as_one_static_image_of_the_passes() {
    use covtune_rerun::MapHistory;
    let entities = logged_live(MapHistory::Latest);
    assert!(
        !entities.keys().any(|k| k.starts_with("/world/swath/")),
        "no swath strips"
    );
    let swath = &entities["/world/swath"];
    assert_eq!(swath.temporal_rows, 0, "static only");
    // Placed like the map: its corner at the map's origin, one image cell per map cell.
    let translation = rerun::Transform3D::descriptor_translation().component;
    let scale = rerun::Transform3D::descriptor_scale().component;
    let t: rerun::components::Translation3D = last(&swath.chunks, translation).unwrap();
    let s: rerun::components::Scale3D = last(&swath.chunks, scale).unwrap();
    assert_eq!(t.0.0, [-0.5, -1.0, 0.0]);
    assert_eq!(s.0.0, [0.05, 0.05, 1.0]);
    // Re-sent each batch the tool covered new floor: while its front (x + 0.2 m) is inside
    // the map (x < 3.5 m), t < 8.25 s, the first 9 one-second batches of 20.
    let buffer = rerun::Image::descriptor_buffer().component;
    let images: Vec<Vec<u8>> = swath
        .chunks
        .iter()
        .flat_map(|c| {
            (0..c.num_rows()).filter_map(move |row| {
                c.component_batch::<rerun::components::ImageBuffer>(buffer, row)
            })
        })
        .map(|b| b.unwrap()[0].0.0.to_vec())
        .collect();
    assert_eq!(images.len(), 9);
    // The last: 80 x 40 RGBA cells. The robot drove y = 0.01 from x = 0 to past the map's
    // end (3.5 m), the tool's radius 0.2 m: the band y in [-0.19, 0.21] passed over once.
    let image = images.last().unwrap();
    assert_eq!(image.len(), 80 * 40 * 4);
    let alpha = |col: usize, row: usize| image[(row * 80 + col) * 4 + 3];
    let [r, g, b, one_pass] = [60, 140, 255, 70];
    assert_eq!(&image[(20 * 80 + 50) * 4..][..3], [r, g, b]);
    // Row 20 is y in [0, 0.05] (rows from the bottom at -1 m): inside the band, opaque to
    // one layer; row 24, y in [0.2, 0.25], has one of its four sample rows (0.206 m) inside.
    for col in 10..80 {
        assert_eq!(alpha(col, 20), one_pass, "col {col}");
        assert_eq!(alpha(col, 24), (f64::from(one_pass) / 4.0).round() as u8);
        // Rows 25 and up and 15 and down (y < -0.2) are never passed over.
        assert_eq!(alpha(col, 25), 0);
        assert_eq!(alpha(col, 15), 0);
    }
    // Behind the start (x < -0.2) nothing either.
    assert_eq!(alpha(2, 20), 0);
}

#[test]
fn a_live_map_holds_the_trail_as_static_groups_of_simplified_pieces() {
    use covtune_rerun::{MapHistory, TRAIL_GROUP_PIECES};
    let live = logged_live(MapHistory::Latest);
    let kept = logged_live(MapHistory::Kept);
    let pieces = |e: &BTreeMap<String, Entity>| -> Vec<String> {
        e.keys()
            .filter(|k| k.starts_with("/world/trail/"))
            .cloned()
            .collect()
    };
    // 4 or 5 pieces (8 m at 2 cm a vertex, 100 a piece, each starting at the last one's
    // end): one group.
    let kept_pieces = pieces(&kept);
    assert!((4..=5).contains(&kept_pieces.len()));
    assert!(kept_pieces.len() <= TRAIL_GROUP_PIECES);
    assert_eq!(pieces(&live), ["/world/trail/0000"]);
    let group = &live["/world/trail/0000"];
    assert_eq!(group.temporal_rows, 0, "static only");
    // Each piece of the straight run is drawn by its two ends: those of the kept piece.
    let strips = last_strips(&group.chunks);
    assert_eq!(strips.len(), kept_pieces.len());
    for (strip, path) in strips.iter().zip(&kept_pieces) {
        let full = last_strips(&kept[path].chunks);
        assert_eq!(full.len(), 1);
        let full = &full[0];
        assert!(full.len() > 2);
        assert_eq!(*strip, [full[0], *full.last().unwrap()], "{path}");
    }
}
