//! Recordings carry their settings: `covtune run --rrd` then `covtune preset --from` gives back
//! the preset the run was made with, and the error cases name the file.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::{covtune, ok, p};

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
    assert_eq!(back.settings.run.interp.target_x_vel, 0.85);
}

#[test]
fn view_refuses_what_is_not_a_covtune_recording_before_any_window_opens() {
    let dir = tempfile::tempdir().unwrap();
    let text = dir.path().join("notes.rrd");
    std::fs::write(&text, "not a recording\n").unwrap();
    let missing = dir.path().join("missing.rrd");
    for (file, says) in [(&text, "not a Rerun recording"), (&missing, "cannot read")] {
        // No DISPLAY: had it tried to open a window, the error would be the window's.
        let out = crate::common::covtune_env(&["view", p(file)], &[("DISPLAY", "")]);
        assert!(!out.status.success(), "{}", file.display());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&file.display().to_string()) && err.contains(says),
            "{}: {err}",
            file.display()
        );
    }
}

#[test]
fn view_loads_each_run_with_its_settings_metrics_and_what_differs() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.rrd"), dir.path().join("b.rrd"));
    for (file, kp) in [(&a, "1.5"), (&b, "2.5")] {
        ok(&covtune(&[
            "run",
            "--preset",
            "presets/default.toml",
            "--set",
            "sim.max_time=20",
            "--set",
            &format!("controller.Kp_long={kp}"),
            "--rrd",
            p(file),
        ]));
    }
    let replays = covtune::replay::load_replays(&[a.clone(), b.clone()]).unwrap();
    assert_eq!(replays.len(), 2);
    assert!(replays.iter().all(|r| r.note.is_none() && r.run.is_empty()));
    assert!(
        replays[0]
            .metrics
            .as_deref()
            .is_some_and(|m| m.contains("completion_time_s")),
        "the metrics table comes with the recording"
    );
    let shown = covtune::replay::shown_settings(&replays);
    let row = |name: &str| shown.iter().find(|(p, _, _)| p.name() == name);
    let (_, values, differ) = row("controller.Kp_long").unwrap();
    assert!(*differ);
    assert_eq!(values.len(), 2);
    assert_ne!(values[0], values[1]);
    // Changed from its default in both, equal in both: shown, not marked.
    let (_, _, differ) = row("sim.max_time").unwrap();
    assert!(!differ);
    // At its default in both: not shown.
    assert!(row("controller.Ki_long").is_none());
    // "Tune from here" opens the app on the run's settings, at the time cursor if given.
    assert_eq!(
        replays[1].tune_args(Some(12.5)),
        ["gui", "--from", &b.display().to_string(), "--at", "12.5"]
    );
    assert_eq!(
        replays[0].tune_args(None),
        ["gui", "--from", &a.display().to_string()]
    );
}
