//! Properties over the whole input space: a run with every preset key drawn from its schema
//! range ends with finite metrics or a divergence (no panic, no hang, no NaN), and every reader
//! fed arbitrary or damaged bytes returns its value or a clear error, never a panic.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use covtune_core::map::{MapMetadata, OccupancyGrid};
use covtune_core::metrics::METRICS;
use covtune_core::pathfile::read_path;
use covtune_core::preset::{Kind, Preset, SCHEMA, Value};
use covtune_core::setup::Setup;
use covtune_core::track::ControllerKind;
use proptest::prelude::*;

/// A value of `kind` from a selector and a fraction: the range's ends, or a point inside it
/// (logarithmically spaced for log sliders).
fn value_of(kind: &Kind, pick: u8, u: f64) -> Option<Value> {
    Some(match *kind {
        Kind::Float { min, max, log } => Value::Float(match pick % 4 {
            0 => min,
            1 => max,
            _ if log && min > 0.0 => (min.ln() + u * (max.ln() - min.ln())).exp().clamp(min, max),
            _ => (min + u * (max - min)).clamp(min, max),
        }),
        Kind::Int { min, max } => Value::Int(match pick % 4 {
            0 => min,
            1 => max,
            _ => min + (u * (max - min) as f64) as i64,
        }),
        Kind::Bool => Value::Bool(pick.is_multiple_of(2)),
        Kind::Choice(words) => Value::Text(words[pick as usize % words.len()].to_owned()),
        Kind::File => return None,
        Kind::Cutoff { max } => Value::Float(match pick % 3 {
            0 => -1.0,
            1 => max,
            _ => (u * max).max(1e-3),
        }),
    })
}

/// Simulated time of each random run \[s\]: enough for the first sections and turns.
const MAX_TIME_S: f64 = 40.0;
/// Simulated time of a random MPPI run \[s\].
const MPPI_MAX_TIME_S: f64 = 8.0;

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn any_preset_in_range_ends_with_finite_metrics_or_a_divergence(
        picks in proptest::collection::vec(any::<u8>(), SCHEMA.len()),
        fractions in proptest::collection::vec(0.0f64..=1.0, SCHEMA.len()),
        share in 0.0f64..=1.0,
    ) {
        let mut preset = Preset::default();
        // Each key set with probability `share`, so that runs near the defaults are tried too.
        for ((param, &pick), &u) in SCHEMA.iter().zip(&picks).zip(&fractions) {
            // The start is a place on the map, not a tuning value: it stays where the map has room.
            // MPPI's batch and horizon set the run's cost, not what can go wrong: kept small
            // (below), so that the runs end in seconds.
            let fixed = [
                "sim.max_time",
                "planner.start_x",
                "planner.start_y",
                "mppi.batch_size",
                "mppi.time_steps",
            ];
            if fixed.contains(&param.name().as_str()) || f64::from(pick) / 255.0 > share {
                continue;
            }
            if let Some(value) = value_of(&param.kind, pick, u) {
                // A combination the preset refuses (a cutoff above the loop's Nyquist rate) is
                // refused with an error, and the key keeps its value.
                let _ = preset.set(param, value);
            }
        }
        preset.set_from_str(&format!("sim.max_time={MAX_TIME_S}")).unwrap();
        preset.set_from_str("mppi.batch_size=32").unwrap();
        preset.set_from_str("mppi.time_steps=20").unwrap();
        // An MPPI run's cycles cost up to iteration_count x the batch, at up to 1000 cycles a
        // second of loop_rate: its first seconds (the start, the first section and turn) are
        // what is tried.
        if preset.settings.run.controller.kind == ControllerKind::Mppi {
            preset.set_from_str(&format!("sim.max_time={MPPI_MAX_TIME_S}")).unwrap();
        }
        // Planning may refuse a start in a wall: a clear error, not a panic.
        let Ok(setup) = Setup::build(preset.clone(), None) else {
            return Ok(());
        };
        let trace = setup.run(&mut |_| {});
        let max_time = preset.settings.run.sim.max_time;
        prop_assert!(trace.end_s <= max_time + 1e-6, "ran to {} s", trace.end_s);
        let metrics = setup.metrics(&trace);
        for info in METRICS {
            let v = info.of(&metrics).as_f64();
            prop_assert!(v.is_finite(), "{} = {v} with\n{}", info.key, preset.to_toml());
        }
        if metrics.diverged {
            prop_assert!(!metrics.diverged_reason.is_empty());
        }
    }
}

/// `valid` with `flips` (position fraction, new byte) applied and cut to `len` fraction.
fn damaged(valid: &[u8], flips: &[(f64, u8)], keep: f64) -> Vec<u8> {
    let mut bytes = valid.to_vec();
    for &(at, b) in flips {
        if !bytes.is_empty() {
            let i = ((at * bytes.len() as f64) as usize).min(bytes.len() - 1);
            bytes[i] = b;
        }
    }
    let n = (keep * bytes.len() as f64).ceil() as usize;
    bytes.truncate(n.max(1).min(bytes.len()));
    bytes
}

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn input_bytes() -> impl Strategy<Value = (Vec<u8>, Vec<(f64, u8)>, f64, bool)> {
    (
        proptest::collection::vec(any::<u8>(), 0..600),
        proptest::collection::vec((0.0f64..1.0, any::<u8>()), 0..8),
        0.0f64..=1.0,
        any::<bool>(),
    )
}

/// Arbitrary bytes, or a valid file with a few bytes changed and its end cut off.
fn bytes_for(valid: &[u8], input: &(Vec<u8>, Vec<(f64, u8)>, f64, bool)) -> Vec<u8> {
    let (raw, flips, keep, use_raw) = input;
    if *use_raw {
        raw.clone()
    } else {
        damaged(valid, flips, *keep)
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn the_preset_reader_never_panics(input in input_bytes()) {
        let valid = std::fs::read(root().join("presets/seed-0.25.toml")).unwrap();
        let text = String::from_utf8_lossy(&bytes_for(&valid, &input)).into_owned();
        if let Err(e) = Preset::parse(&text, "fuzz.toml") {
            prop_assert!(e.to_string().contains("fuzz.toml"), "{e}");
        }
    }

    #[test]
    fn the_map_yaml_reader_never_panics(input in input_bytes()) {
        let valid = std::fs::read(root().join("assets/maps/room.yaml")).unwrap();
        let text = String::from_utf8_lossy(&bytes_for(&valid, &input)).into_owned();
        if let Err(e) = MapMetadata::parse(&text, Path::new("fuzz.yaml")) {
            prop_assert!(e.to_string().contains("fuzz.yaml"), "{e}");
        }
    }

    #[test]
    fn the_map_image_readers_never_panic(input in input_bytes(), png in any::<bool>()) {
        let dir = tempfile::tempdir().unwrap();
        let (name, valid) = if png {
            ("map.png", tiny_png())
        } else {
            ("map.pgm", b"P5\n4 3\n255\n\x00\xff\x80\x10\x00\xff\x80\x10\x00\xff\x80\x10".to_vec())
        };
        std::fs::write(dir.path().join(name), bytes_for(&valid, &input)).unwrap();
        let yaml = dir.path().join("map.yaml");
        std::fs::write(
            &yaml,
            format!("image: {name}\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"),
        )
        .unwrap();
        match OccupancyGrid::load(&yaml) {
            Ok(grid) => prop_assert_eq!(grid.data.len(), grid.width * grid.height),
            Err(e) => prop_assert!(e.to_string().contains(name), "{e}"),
        }
    }

    #[test]
    fn the_path_readers_never_panic(input in input_bytes(), yaml in any::<bool>()) {
        let dir = tempfile::tempdir().unwrap();
        let (name, valid): (&str, &[u8]) = if yaml {
            ("path.yaml", b"header:\n  frame_id: map\nposes:\n- pose:\n    position: {x: 1.0, y: 2.0, z: 0.0}\n    orientation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}\n- pose:\n    position: {x: 3.0, y: 2.0, z: 0.0}\n    orientation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}\n")
        } else {
            ("path.csv", b"x,y,yaw\n0,0,0\n1,0,0\n1,1,1.5707963\n")
        };
        let file = dir.path().join(name);
        std::fs::write(&file, bytes_for(valid, &input)).unwrap();
        match read_path(&file) {
            Ok(poses) => prop_assert!(poses.iter().all(|p| p.x.is_finite() && p.y.is_finite() && p.yaw.is_finite())),
            Err(e) => prop_assert!(e.to_string().contains(name), "{e}"),
        }
    }
}

/// A 4 x 3 greyscale PNG.
fn tiny_png() -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, 4, 3);
        encoder.set_color(png::ColorType::Grayscale);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().unwrap();
        writer
            .write_image_data(&[0, 255, 128, 16, 0, 255, 128, 16, 0, 255, 128, 16])
            .unwrap();
    }
    out
}
