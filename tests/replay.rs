//! Recordings carry their settings: `covtune run --rrd` then `covtune preset --from` gives back
//! the preset the run was made with, and the error cases name the file.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
use common::{covtune, ok, p};

use covtune_core::preset::{Preset, SCHEMA};

#[test]
fn run_then_preset_from_the_recording_gives_back_every_setting() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("run.rrd");
    let overrides = [
        "--set",
        "sim.max_time=20",
        "--set",
        "controller.Kp_long=1.5",
        "--set",
        "robot.tau_v=0.25",
    ];
    let mut args = vec![
        "run",
        "--preset",
        "presets/seed-0.85.toml",
        "--rrd",
        p(&rrd),
    ];
    args.extend(overrides);
    ok(&covtune(&args));
    let out = dir.path().join("back.toml");
    let run = covtune(&["preset", "--from", p(&rrd), "--out", p(&out)]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let mut original = Preset::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/presets/seed-0.85.toml"
    )))
    .unwrap();
    for o in overrides.iter().skip(1).step_by(2) {
        original.set_from_str(o).unwrap();
    }
    let back = Preset::load(&out).unwrap();
    for param in SCHEMA {
        assert_eq!(back.value(param), original.value(param), "{}", param.name());
    }
    // And the preset written runs the same run: the same metrics.
    let (m1, m2) = (dir.path().join("1.json"), dir.path().join("2.json"));
    let mut first = vec![
        "run",
        "--preset",
        "presets/seed-0.85.toml",
        "--metrics",
        p(&m1),
    ];
    first.extend(overrides);
    ok(&covtune(&first));
    ok(&covtune(&["run", "--preset", p(&out), "--metrics", p(&m2)]));
    let strip = |path: &std::path::Path| {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        v.as_object_mut().unwrap().remove("preset");
        v
    };
    assert_eq!(strip(&m1), strip(&m2));
}

#[test]
fn preset_from_bad_recordings_names_the_file_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.toml");
    let junk = dir.path().join("junk.rrd");
    std::fs::write(&junk, "not a recording").unwrap();
    for (from, needle) in [
        (junk.clone(), "not a Rerun recording"),
        (dir.path().join("missing.rrd"), "cannot read"),
    ] {
        let run = covtune(&["preset", "--from", p(&from), "--out", p(&out)]);
        assert!(!run.status.success());
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(
            err.contains(from.file_name().unwrap().to_str().unwrap()),
            "{err}"
        );
        assert!(err.contains(needle), "{err}");
        assert!(!out.exists());
    }
    // A comparison holds several runs: one must be named.
    let rrd = dir.path().join("compare.rrd");
    ok(&covtune(&[
        "compare",
        "presets/seed-0.25.toml",
        "presets/seed-0.85.toml",
        "--set",
        "sim.max_time=10",
        "--rrd",
        p(&rrd),
    ]));
    let run = covtune(&["preset", "--from", p(&rrd), "--out", p(&out)]);
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("--run") && err.contains("seed-0.85"), "{err}");
    let run = covtune(&[
        "preset",
        "--from",
        p(&rrd),
        "--run",
        "seed-0.85",
        "--out",
        p(&out),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let back = Preset::load(&out).unwrap();
    assert_eq!(back.settings.interp.target_x_vel, 0.85);
}
