//! `covtune fit-plant` as a user runs it: a log that covtune itself wrote with known plant
//! parameters is fitted back to them, and the section it writes is a preset's `[robot]`.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::{covtune, ok, p, value};

#[test]
fn a_log_covtune_wrote_is_fitted_back_to_the_plant_that_made_it() {
    let dir = tempfile::tempdir().unwrap();
    // Known lags and latencies, each case its own, on the seed's lanes and turns.
    for (tau_v, tau_w, latency) in [(0.2, 0.12, 0.15), (0.45, 0.08, 0.05)] {
        let log = dir.path().join("log.csv");
        ok(&covtune(&[
            "run",
            "--preset",
            "presets/seed-0.85.toml",
            "--set",
            "sim.max_time=300",
            "--set",
            &format!("robot.tau_v={tau_v}"),
            "--set",
            &format!("robot.tau_w={tau_w}"),
            "--set",
            &format!("robot.cmd_latency={latency}"),
            "--csv",
            p(&log),
        ]));
        let out = dir.path().join("robot.toml");
        let run = covtune(&["fit-plant", "--log", p(&log), "--out", p(&out)]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let section = std::fs::read_to_string(&out).unwrap();
        assert!((value(&section, "tau_v") - tau_v).abs() < 1e-3, "{section}");
        assert!((value(&section, "tau_w") - tau_w).abs() < 1e-3, "{section}");
        assert!(
            (value(&section, "cmd_latency") - latency).abs() < 1e-3,
            "{section}"
        );
        // The limits were not reached in these runs (the plant's limit share is 0): they are
        // the largest values seen, said to be lower bounds, below the plant's limits.
        assert!(section.contains("not reached"), "{section}");
        assert!(value(&section, "max_vel") <= 1.2 && value(&section, "max_vel") > 0.8);
        // The section is a preset's [robot] and loads as one.
        let preset = dir.path().join("fitted.toml");
        std::fs::write(
            &preset,
            format!("[map]\nfile = \"assets/maps/hall.yaml\"\n{section}"),
        )
        .unwrap();
        let loaded = covtune_core::preset::Preset::load(&preset).unwrap();
        let tau = covtune_core::preset::find("robot", "tau_v").unwrap();
        let covtune_core::preset::Value::Float(loaded_tau) = loaded.value(tau) else {
            panic!("tau_v is not a number");
        };
        assert!((loaded_tau - tau_v).abs() < 1e-3);
    }
}

#[test]
fn a_log_without_a_named_column_fails_naming_the_file_and_the_option_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("log.csv");
    std::fs::write(&log, "time,cmd,vel\n0,1,0\n").unwrap();
    let out = dir.path().join("robot.toml");
    let run = covtune(&["fit-plant", "--log", p(&log), "--out", p(&out)]);
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("log.csv") && err.contains("--v-cmd"), "{err}");
    assert!(!out.exists());
}
