//! Gains that go back to the robot: `covtune export --format ros`, `covtune import` and
//! `covtune plan --format path-yaml` as a user runs them.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::{covtune, ok, p};

/// The parameter lines of an export (its comment header left out).
fn body(export: &str) -> Vec<&str> {
    export.lines().filter(|l| !l.starts_with('#')).collect()
}

#[test]
fn an_exported_preset_imports_back_to_the_same_parameters() {
    let dir = tempfile::tempdir().unwrap();
    for preset in ["presets/seed-0.85.toml", "presets/default.toml"] {
        // A live-tuned preset: gains off their defaults.
        let yaml = dir.path().join("robot.yaml");
        ok(&covtune(&[
            "export",
            "--preset",
            preset,
            "--set",
            "controller.Kp_ang=2.5",
            "--set",
            "interpolator.target_yaw_vel=0.35",
            "--format",
            "ros",
            "--out",
            p(&yaml),
        ]));
        let exported = std::fs::read_to_string(&yaml).unwrap();
        assert!(exported.contains("\ncontroller:\n") && exported.contains("  Kp_ang: 2.5"));
        assert!(
            exported.contains("\ninterpolator:\n") && exported.contains("  target_yaw_vel: 0.35")
        );
        let imported = dir.path().join("imported.toml");
        let stdout = ok(&covtune(&["import", p(&yaml), "--out", p(&imported)]));
        assert!(stdout.contains("setting(s) differ"), "{stdout}");
        let again = ok(&covtune(&[
            "export",
            "--preset",
            p(&imported),
            "--format",
            "ros",
        ]));
        assert_eq!(body(&again), body(&exported), "{preset}");
    }
}

#[test]
fn import_lists_the_keys_it_does_not_know_and_refuses_bad_values() {
    let dir = tempfile::tempdir().unwrap();
    // A `rosparam dump` of a robot: the nodes under the robot's namespace, and a parameter
    // covtune does not simulate.
    let dump = dir.path().join("dump.yaml");
    std::fs::write(
        &dump,
        "robot:\n  controller:\n    Kp_long: 3.0\n    map_frame: map\n  interpolator:\n    target_x_vel: 0.4\n",
    )
    .unwrap();
    let preset = dir.path().join("robot.toml");
    let out = covtune(&["import", p(&dump), "--out", p(&preset)]);
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/robot/controller/map_frame"), "{err}");
    let text = std::fs::read_to_string(&preset).unwrap();
    assert!(
        text.contains("Kp_long = 3.0") && text.contains("target_x_vel = 0.4"),
        "{text}"
    );
    // Out of range: an error naming the file, the key and the range; no preset written.
    let bad = dir.path().join("bad.yaml");
    std::fs::write(&bad, "controller:\n  Kp_long: -4.0\n").unwrap();
    let never = dir.path().join("never.toml");
    let out = covtune(&["import", p(&bad), "--out", p(&never)]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.yaml") && err.contains("Kp_long") && err.contains("expected"),
        "{err}"
    );
    assert!(!never.exists());
}

#[test]
fn the_plan_as_path_yaml_runs_as_the_same_path() {
    let dir = tempfile::tempdir().unwrap();
    let yaml = dir.path().join("plan.yaml");
    let out = ok(&covtune(&[
        "plan",
        "--preset",
        "presets/seed-0.85.toml",
        "--format",
        "path-yaml",
    ]));
    assert!(out.starts_with("header:"), "{}", &out[..out.len().min(200)]);
    std::fs::write(&yaml, &out).unwrap();
    let poses = |extra: &[&str]| {
        let mut args = vec![
            "plan",
            "--preset",
            "presets/seed-0.85.toml",
            "--format",
            "csv",
        ];
        args.extend_from_slice(extra);
        ok(&covtune(&args))
    };
    // The section schedule (poses to 6 decimals, yaws to 9) is the same from the file as from
    // the planner.
    assert_eq!(poses(&["--path", p(&yaml)]), poses(&[]));
}
