//! The shipped tuned presets (`presets/seed-*-tuned.toml`) against their untuned twins: each
//! fixes the seed's problems without costing coverage or time, was written by `covtune tune`
//! from its twin, and says why each key it changed was changed.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use covtune_core::metrics::Metrics;
use covtune_core::preset::{Preset, SCHEMA, Section};
use covtune_core::setup::Setup;

const SPEEDS: [&str; 2] = ["0.25", "0.85"];

fn preset_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("presets")
        .join(format!("{name}.toml"))
}

fn metrics_of(preset: &Preset) -> Metrics {
    let setup = Setup::build(preset.clone(), None).unwrap();
    let trace = setup.run(&mut |_| {});
    setup.metrics(&trace)
}

fn within_5_pct(tuned: f64, twin: f64) -> bool {
    (tuned - twin).abs() <= 0.05 * twin.abs()
}

#[test]
fn each_tuned_preset_beats_its_twin_on_reversing_and_lane_overshoot_at_equal_coverage_and_time() {
    for speed in SPEEDS {
        let twin = metrics_of(&Preset::load(&preset_path(&format!("seed-{speed}"))).unwrap());
        let tuned =
            metrics_of(&Preset::load(&preset_path(&format!("seed-{speed}-tuned"))).unwrap());
        let case = format!("seed-{speed}: twin {twin:?}\ntuned {tuned:?}");
        assert!(tuned.completed && !tuned.diverged, "{case}");
        // The twin shows the problem, the tuned preset does not.
        assert!(twin.reversing_events > 0, "{case}");
        assert_eq!(tuned.reversing_events, 0, "{case}");
        assert_eq!(tuned.reversing_distance_m, 0.0, "{case}");
        assert!(tuned.lane_speed_over_set_pct < 2.0, "{case}");
        assert!(
            tuned.lane_speed_over_set_pct < twin.lane_speed_over_set_pct,
            "{case}"
        );
        // The turns are no less smooth.
        assert!(
            tuned.turn_rate_reversals_mean <= twin.turn_rate_reversals_mean,
            "{case}"
        );
        // At no cost in coverage or time.
        assert!(
            within_5_pct(tuned.floor_coverage_pct, twin.floor_coverage_pct),
            "{case}"
        );
        assert!(
            within_5_pct(tuned.completion_time_s, twin.completion_time_s),
            "{case}"
        );
    }
}

#[test]
fn each_tuned_preset_changes_only_controller_keys_each_with_its_reason_and_names_its_tune() {
    for speed in SPEEDS {
        let twin_file = format!("presets/seed-{speed}.toml");
        let twin = Preset::load(&preset_path(&format!("seed-{speed}"))).unwrap();
        let path = preset_path(&format!("seed-{speed}-tuned"));
        let tuned = Preset::load(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let changed: Vec<_> = SCHEMA
            .iter()
            .filter(|p| twin.value(p) != tuned.value(p))
            .collect();
        assert!(!changed.is_empty(), "seed-{speed}-tuned changes nothing");
        let command = text
            .lines()
            .find(|l| l.contains("covtune tune "))
            .unwrap_or_else(|| panic!("{}: no tune command line", path.display()));
        assert!(
            command.contains(&format!("--preset {twin_file} ")),
            "{command}"
        );
        for param in changed {
            assert_eq!(
                param.section,
                Section::Controller,
                "{} changed",
                param.name()
            );
            // The tune searched it, and a comment says why it changed.
            assert!(command.contains(&param.name()), "{command}");
            assert!(
                text.lines()
                    .any(|l| l.starts_with(&format!("# - {} ", param.key))),
                "{}: no reason given for {}",
                path.display(),
                param.key
            );
        }
    }
}

#[test]
fn each_ideal_tune_scenario_is_its_seed_preset_on_the_ideal_plant() {
    for speed in SPEEDS {
        let twin = Preset::load(&preset_path(&format!("seed-{speed}"))).unwrap();
        let ideal = Preset::load(&preset_path(&format!("tune/seed-{speed}-ideal"))).unwrap();
        for param in SCHEMA {
            if param.section != Section::Robot {
                assert_eq!(twin.value(param), ideal.value(param), "{}", param.name());
            }
        }
        let model = covtune_core::preset::find("robot", "model").unwrap();
        assert_eq!(ideal.value(model).to_string(), "\"ideal\"");
    }
}
