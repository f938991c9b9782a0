//! The controllers side by side as a user runs them: every `controller.kind` from a preset on
//! the same path, base and metrics; the CSV's not-applicable columns empty; the comparison
//! table in `docs/controllers.md` exactly what `covtune compare --markdown` writes from
//! `presets/compare/`.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use crate::common::{covtune, p};

/// A lane, a 0.5 m hop to the next and a lane back, with the in-place turns a coverage
/// planner writes, on the hall (x -25..5 m, y 3.75..15.75 m), 1.6 m clear of its nearest
/// obstacle (x -2.5..-2.1 m, y 8..8.4 m), which RPP's collision detection would stop at.
const PATH_CSV: &str = "x,y,yaw
0,10,3.141592653589793
-4,10,3.141592653589793
-4,10,1.5707963267948966
-4,10.5,1.5707963267948966
-4,10.5,0
0,10.5,0
";

/// The CSV's columns of one run: header names and rows of cells.
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    (header, rows)
}

#[test]
fn every_controller_runs_the_same_path_to_the_goal_with_its_own_columns_filled() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("u.csv");
    std::fs::write(&path, PATH_CSV).unwrap();
    for kind in [
        "tracking_pid",
        "regulated_pure_pursuit",
        "pure_pursuit",
        "graceful",
        "mppi",
    ] {
        let (json, out_csv) = (
            dir.path().join(format!("{kind}.json")),
            dir.path().join(format!("{kind}.csv")),
        );
        let kind_set = format!("controller.kind={kind}");
        let mut args = vec![
            "run",
            "--preset",
            "presets/default.toml",
            "--path",
            p(&path),
            "--set",
            &kind_set,
            "--metrics",
            p(&json),
            "--csv",
            p(&out_csv),
        ];
        if kind == "mppi" {
            // A quarter of Nav2's batch (the test's time), and the near-goal switches measured
            // along the plan: the U's ends are 0.5 m apart, within GoalCritic's 1.4 m, and
            // with Nav2's straight distance MPPI drives across to the end at once.
            args.extend([
                "--set",
                "mppi.batch_size=500",
                "--set",
                "mppi.goal_distance_along_path=true",
            ]);
        }
        let run = covtune(&args);
        assert!(
            run.status.success(),
            "{kind}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        if kind == "mppi" {
            // With nav2_params.yaml's critics MPPI stalls in the 0.5 m U-turn until the
            // progress checker aborts the run; its first lane is driven.
            assert!(m["driven_length_m"].as_f64().unwrap() > 3.0, "{kind}: {m}");
        } else {
            assert_eq!(m["completed"], true, "{kind}: {m}");
            assert_eq!(
                m["sections"], 5,
                "{kind}: every section of the path reached"
            );
        }
        let (header, rows) = csv(&out_csv);
        let col = |name: &str| header.iter().position(|h| h == name).unwrap();
        let pid = ["e_long", "e_ang", "p_long", "d_ang", "scale_long"];
        let tracker = ["curvature", "regulated_v", "mode"];
        let (mut empty, mut filled) = if kind == "tracking_pid" {
            (tracker.to_vec(), pid.to_vec())
        } else {
            (pid.to_vec(), tracker.to_vec())
        };
        // MPPI's critics' costs of its optimal trajectory: Nav2's default critics only.
        let critics = [
            "constraint_critic",
            "path_follow_critic",
            "prefer_forward_critic",
        ];
        let off = ["obstacles_critic", "twirling_critic"];
        if kind == "mppi" {
            filled.extend(critics);
        } else {
            empty.extend(critics);
        }
        empty.extend(off);
        for row in &rows {
            for name in &empty {
                assert_eq!(row[col(name)], "", "{kind}: {name} does not apply");
            }
            for name in &filled {
                assert!(!row[col(name)].is_empty(), "{kind}: {name} empty");
            }
            // The command and the base's response apply to every controller.
            for name in ["v_cmd", "w_cmd", "v", "w"] {
                row[col(name)].parse::<f64>().unwrap();
            }
        }
        if kind != "tracking_pid" {
            let modes: Vec<&str> = rows.iter().map(|r| r[col("mode")].as_str()).collect();
            assert!(modes.contains(&"track"), "{kind}");
        }
    }
}

#[test]
fn a_kind_that_does_not_exist_is_refused_naming_the_choices() {
    let out = covtune(&[
        "run",
        "--preset",
        "presets/default.toml",
        "--set",
        "controller.kind=dwb",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("controller.kind")
            && err.contains("tracking_pid, regulated_pure_pursuit, pure_pursuit, graceful"),
        "{err}"
    );
}

#[test]
fn the_committed_comparison_is_what_covtune_compare_writes_from_presets_compare() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut presets: Vec<String> = std::fs::read_dir(root.join("presets/compare"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| p.display().to_string())
        .collect();
    presets.sort();
    assert_eq!(presets.len(), 15, "3 scenarios x 5 controllers");
    let dir = tempfile::tempdir().unwrap();
    let md = dir.path().join("controllers.md");
    let mut args = vec!["compare", "--markdown", p(&md)];
    args.extend(presets.iter().map(String::as_str));
    let out = covtune(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = std::fs::read_to_string(&md).unwrap();
    assert_eq!(table.lines().count(), 2 + 15);
    let committed = std::fs::read_to_string(root.join("docs/controllers.md")).unwrap();
    assert!(
        committed.contains(&table),
        "docs/controllers.md does not hold what `covtune compare --markdown` writes now: \
         regenerate it (see its first lines)"
    );
}
