//! The headless command line as a user drives it: runs, outputs, determinism, bad input.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn covtune(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_covtune"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("covtune runs")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn p(path: &Path) -> &str {
    path.to_str().expect("utf-8 temp path")
}

fn metrics(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("metrics written"))
        .expect("metrics are JSON")
}

#[test]
fn run_writes_metrics_csv_and_recording() {
    let dir = tempfile::tempdir().unwrap();
    let (json, csv, rrd) = (
        dir.path().join("m.json"),
        dir.path().join("t.csv"),
        dir.path().join("r.rrd"),
    );
    let out = covtune(&[
        "run",
        "--preset",
        "presets/default.toml",
        "--metrics",
        p(&json),
        "--csv",
        p(&csv),
        "--rrd",
        p(&rrd),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("floor_coverage_pct") && table.contains('%'),
        "{table}"
    );

    let m = metrics(&json);
    let keys = covtune_core::metrics::METRICS.iter().map(|info| info.key);
    for key in keys.chain(["diverged_reason", "turn_list", "preset", "version"]) {
        assert!(m.get(key).is_some(), "missing {key}");
    }
    // The names the check examples of docs/check.md use.
    for key in [
        "tracking_cross_p95_m",
        "reversing_events",
        "floor_coverage_pct",
    ] {
        assert!(m.get(key).is_some(), "missing {key}");
    }
    assert_eq!(
        m["turn_list"].as_array().unwrap().len() as u64,
        m["turns"].as_u64().unwrap()
    );
    assert_eq!(m["completed"], true);
    assert_eq!(m["preset"], "default");
    assert!(m["plan_coverage_pct"].as_f64().unwrap() > 85.0, "{m}");

    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), covtune_core::trace::csv_header());
    let cells: Vec<&str> = lines.next().unwrap().split(',').collect();
    // 31 numbers, then the path trackers' curvature and regulated speed, MPPI's ten critics'
    // costs and the mode: empty on a tracking_pid run.
    assert_eq!(cells.len(), 44);
    assert!(cells[31..].iter().all(|c| c.is_empty()), "{cells:?}");
    let first: Vec<f64> = cells[..31].iter().map(|v| v.parse().unwrap()).collect();
    assert_eq!(first[0], 0.1, "first command at the third controller tick");
    assert!(std::fs::metadata(&rrd).unwrap().len() > 10_000);
    // Nothing but the three outputs: temporaries are renamed into place.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3);
}

#[test]
fn same_preset_gives_identical_csv() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str| -> String {
        let csv = dir.path().join(name);
        let out = covtune(&[
            "run",
            "--preset",
            "presets/seed-0.85.toml",
            "--set",
            "sim.max_time=300",
            "--set",
            "robot.odom_noise_lin=0.01",
            "--set",
            "robot.seed=3",
            "--csv",
            p(&csv),
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        std::fs::read_to_string(csv).unwrap()
    };
    let a = run("a.csv");
    assert!(a.lines().count() > 5000);
    assert_eq!(a, run("b.csv"));
}

#[test]
fn set_overrides_change_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let run = |kp: &str, name: &str| {
        let json = dir.path().join(name);
        let out = covtune(&[
            "run",
            "--preset",
            "presets/fcpp-system-test.toml",
            "--set",
            &format!("controller.Kp_long={kp}"),
            "--metrics",
            p(&json),
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        metrics(&json)["tracking_lag_mean_m"].as_f64().unwrap()
    };
    assert!(run("4", "fast.json") < run("1", "slow.json"));
}

#[test]
fn plan_prints_the_seed_log_durations() {
    let out = covtune(&[
        "plan",
        "--preset",
        "presets/seed-0.25.toml",
        "--format",
        "csv",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    let durations: Vec<&str> = text
        .lines()
        .skip(1)
        .take(8)
        .map(|l| l.rsplit(',').next().unwrap())
        .collect();
    // The seed document's log: turn to the first tile, hop, turn to the lane, duplicate,
    // the 28.75 m lane, corner turn, lane change, corner turn.
    assert_eq!(
        durations,
        [
            "3.963327297",
            "1.880301546",
            "7.212389155",
            "0.000000000",
            "116.250000000",
            "5.641592741",
            "2.236067977",
            "5.641592741"
        ]
    );
    let json = covtune(&[
        "plan",
        "--preset",
        "presets/default.toml",
        "--format",
        "json",
    ]);
    let doc: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(
        doc["sections"].as_array().unwrap().len() + 1,
        doc["poses"].as_array().unwrap().len()
    );
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// A failing command: non-zero exit, a message containing each of `needles`, and no output.
fn assert_fails(args: &[&str], needles: &[&str], out_file: &Path) {
    let out = covtune(args);
    assert!(!out.status.success(), "{args:?} succeeded");
    let err = stderr(&out);
    for needle in needles {
        assert!(err.contains(needle), "{args:?}: {err:?} lacks {needle:?}");
    }
    assert!(!out_file.exists(), "{args:?} left {}", out_file.display());
}

#[test]
fn bad_presets_are_rejected_with_file_key_and_range() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("m.json");
    let cases: &[(&str, &[&str])] = &[
        (
            "[controller]\nKp_long = -1\n",
            &["controller.Kp_long", "[0, 5]"],
        ),
        (
            "[controller]\nKp_lng = 1\n",
            &["unknown key controller.Kp_lng", "Kp_long"],
        ),
        (
            "[controller]\ntrack_base_link = \"yes\"\n",
            &["track_base_link", "true or false"],
        ),
        ("[controller\n", &["not valid TOML"]),
        ("[plant]\n", &["unknown section [plant]"]),
    ];
    for (i, (text, needles)) in cases.iter().enumerate() {
        let preset = write(dir.path(), &format!("bad{i}.toml"), text);
        let mut all = needles.to_vec();
        let name = format!("bad{i}.toml");
        all.push(&name);
        assert_fails(
            &["run", "--preset", p(&preset), "--metrics", p(&json)],
            &all,
            &json,
        );
    }
    assert_fails(
        &[
            "run",
            "--preset",
            "presets/default.toml",
            "--set",
            "controller.Kp_long=9",
            "--metrics",
            p(&json),
        ],
        &["--set", "controller.Kp_long", "[0, 5]"],
        &json,
    );
    assert_fails(
        &[
            "run",
            "--preset",
            p(&dir.path().join("missing.toml")),
            "--metrics",
            p(&json),
        ],
        &["missing.toml", "cannot read"],
        &json,
    );
}

#[test]
fn bad_maps_are_rejected_naming_the_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("m.json");
    let map = write(
        dir.path(),
        "map.yaml",
        "image: map.pgm\nresolution: -0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    );
    let preset = write(
        dir.path(),
        "p.toml",
        &format!("[map]\nfile = {:?}\n", map.to_str().unwrap()),
    );
    assert_fails(
        &["run", "--preset", p(&preset), "--metrics", p(&json)],
        &["map.yaml", "resolution"],
        &json,
    );
    let preset = write(
        dir.path(),
        "q.toml",
        "[map]\nfile = \"nowhere/none.yaml\"\n",
    );
    assert_fails(
        &["run", "--preset", p(&preset), "--metrics", p(&json)],
        &["none.yaml"],
        &json,
    );
}

#[test]
fn bad_path_files_and_starts_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("m.json");
    let path = write(dir.path(), "path.csv", "x,y,yaw\n0,0,0\n1,zero,0\n");
    assert_fails(
        &[
            "run",
            "--preset",
            "presets/default.toml",
            "--path",
            p(&path),
            "--metrics",
            p(&json),
        ],
        &["path.csv:3", "1,zero,0"],
        &json,
    );
    let empty = write(
        dir.path(),
        "empty.yaml",
        "header:\n  frame_id: map\nposes: []\n",
    );
    assert_fails(
        &[
            "run",
            "--preset",
            "presets/default.toml",
            "--path",
            p(&empty),
            "--metrics",
            p(&json),
        ],
        &["empty.yaml", "no poses"],
        &json,
    );
    // A start inside a wall: the planner says where and what to change.
    assert_fails(
        &[
            "run",
            "--preset",
            "presets/default.toml",
            "--set",
            "planner.start_x=-24.9",
            "--metrics",
            p(&json),
        ],
        &["planner", "start"],
        &json,
    );
}

#[test]
fn help_lists_the_subcommands() {
    let out = covtune(&["--help"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("run") && text.contains("plan") && text.contains("gui"),
        "{text}"
    );
}

/// The metrics table of `docs/metrics.md`, as the code defines the metrics (regenerate from the
/// failure message after changing a definition).
fn metrics_table_markdown() -> String {
    use covtune_core::metrics::{Better, METRICS, MetricGroup};
    let mut md = String::from("| key | unit | better | definition |\n|---|---|---|---|\n");
    for group in MetricGroup::ALL {
        md.push_str(&format!("| **{}** | | | |\n", group.title()));
        for info in METRICS.iter().filter(|m| m.group == group) {
            let better = match info.better {
                Better::Lower => "lower",
                Better::Higher => "higher",
                Better::Neither => "–",
            };
            let unit = if info.unit.is_empty() {
                "–"
            } else {
                info.unit
            };
            md.push_str(&format!(
                "| `{}` | {unit} | {better} | {} |\n",
                info.key,
                info.definition()
            ));
        }
    }
    md
}

#[test]
fn docs_metrics_lists_every_metric_with_the_codes_unit_direction_and_definition() {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/metrics.md"))
            .unwrap();
    let table = metrics_table_markdown();
    assert!(
        doc.contains(&table),
        "docs/metrics.md's metrics table differs from the code; it should read:\n{table}"
    );
}

/// The key table of `docs/presets.md`, between its two marker comments, is what `covtune keys`
/// prints (paste that output there after changing the schema).
#[test]
fn docs_presets_key_table_is_what_covtune_keys_prints() {
    let out = covtune(&["keys"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let printed = String::from_utf8(out.stdout).unwrap();
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/presets.md"))
            .unwrap();
    let (begin, end) = (
        "<!-- covtune keys: begin -->\n",
        "<!-- covtune keys: end -->",
    );
    let start = doc.find(begin).expect("docs/presets.md: no begin marker") + begin.len();
    let stop = start
        + doc[start..]
            .find(end)
            .expect("docs/presets.md: no end marker");
    assert!(
        doc[start..stop] == printed,
        "docs/presets.md's key table differs from `covtune keys`; it should read:\n{printed}"
    );
}

#[test]
fn check_fails_without_a_file_then_updates_passes_fails_and_writes_junit() {
    let dir = tempfile::tempdir().unwrap();
    let expect = dir.path().join("short.expect.toml");
    let junit = dir.path().join("junit.xml");
    let check = |extra: &[&str]| {
        let mut args = vec![
            "check",
            "--preset",
            "presets/default.toml",
            "--set",
            "sim.max_time=40",
            "--expect",
            p(&expect),
        ];
        args.extend_from_slice(extra);
        covtune(&args)
    };
    // No file: a clear error that says how to make one.
    let out = check(&[]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("no expectation file") && stderr(&out).contains("--update"));

    // --update creates it from the run; checking the same run then passes.
    let out = check(&["--update"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&expect).unwrap();
    assert!(text.contains("completed = false"), "{text}");
    let out = check(&["--junit", p(&junit)]);
    assert!(out.status.success(), "{}", stderr(&out));
    let table = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        !table.contains("FAIL") && table.contains(" expectations met\n"),
        "{table}"
    );
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert!(xml.contains("failures=\"0\""), "{xml}");

    // A baseline the run beats by far (a deviation of 999 m): it passes, improved, with the
    // hint to take it; asked for two-sided, it fails.
    std::fs::write(
        &expect,
        "path_deviation_rms_m = { baseline = 999.0, tolerance = 0.01 }\n",
    )
    .unwrap();
    let out = check(&[]);
    assert!(out.status.success(), "{}", stderr(&out));
    let table = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        table.contains("pass (improved)") && table.contains("covtune check --update"),
        "{table}"
    );
    std::fs::write(
        &expect,
        "path_deviation_rms_m = { baseline = 999.0, tolerance = 0.01, two_sided = true }\n",
    )
    .unwrap();
    assert_eq!(check(&[]).status.code(), Some(1));

    // A bound the run misses and a baseline it is far worse than (a deviation of 1 mm):
    // exit 1, both marked, in the report too.
    std::fs::write(
        &expect,
        "reversing_events = \"== 12345\"\n\
         path_deviation_rms_m = { baseline = 0.001, tolerance = 0.01 }\n\
         diverged = false\n",
    )
    .unwrap();
    let out = check(&["--junit", p(&junit)]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let table = String::from_utf8_lossy(&out.stdout).to_string();
    assert_eq!(table.matches("FAIL").count(), 2, "{table}");
    assert!(
        table.contains("1 of 3 expectations met, 2 failed"),
        "{table}"
    );
    let xml = std::fs::read_to_string(&junit).unwrap();
    assert!(xml.contains("tests=\"3\" failures=\"2\""), "{xml}");
    assert_eq!(xml.matches("<failure ").count(), 2);

    // --update moves the baseline to the run's value and keeps the bound.
    let out = check(&["--update"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&expect).unwrap();
    assert!(text.contains("reversing_events = \"== 12345\""), "{text}");
    assert!(!text.contains("baseline = 0.001,"), "{text}");
    let out = check(&[]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).matches("FAIL").count(),
        1
    );
}

#[test]
fn check_refuses_a_bad_expectation_file_naming_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let expect = dir.path().join("bad.expect.toml");
    for (text, needle) in [
        (
            "cross_track_p95_m = \"<= 0.05\"\n",
            "\"cross_track_p95_m\" is not a metric (the metrics: path_deviation_rms_m, ",
        ),
        ("floor_coverage_pct = \"at least 97\"\n", "expected a bound"),
        ("floor_coverage_pct = \n", "line 1"),
    ] {
        std::fs::write(&expect, text).unwrap();
        let out = covtune(&[
            "check",
            "--preset",
            "presets/default.toml",
            "--expect",
            p(&expect),
        ]);
        assert!(!out.status.success());
        let err = stderr(&out);
        assert!(
            err.contains("bad.expect.toml") && err.contains(needle),
            "{err}"
        );
        assert!(out.stdout.is_empty(), "nothing is printed before the error");
    }
}

#[test]
fn every_shipped_preset_meets_its_expectation_file() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("presets");
    let mut presets: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .filter(|p| !covtune_core::check::is_expectation_file(p))
        .collect();
    presets.sort();
    assert!(presets.len() >= 4);
    for preset in presets {
        let expect = covtune_core::check::beside(&preset);
        assert!(
            expect.exists(),
            "{} has no expectation file",
            preset.display()
        );
        let out = covtune(&["check", "--preset", preset.to_str().unwrap()]);
        assert!(
            out.status.success(),
            "{}:\n{}{}",
            preset.display(),
            String::from_utf8_lossy(&out.stdout),
            stderr(&out)
        );
    }
}

#[test]
fn a_diff_drive_base_runs_the_seed_lanes_and_its_wheel_budget_caps_the_speed() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, wheel_speed: &str| {
        let json = dir.path().join(name);
        let out = covtune(&[
            "run",
            "--preset",
            "presets/seed-0.25.toml",
            "--set",
            "robot.model=diff_drive",
            "--set",
            &format!("robot.max_wheel_speed={wheel_speed}"),
            "--set",
            "sim.max_time=300",
            "--metrics",
            p(&json),
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        metrics(&json)
    };
    // Room to spare: the lanes at their set speed, no limit reached on them.
    let free = run("free.json", "0.7");
    assert_eq!(free["diverged"], false);
    assert!(free["path_progress_pct"].as_f64().unwrap() > 0.0);
    let top = free["speed_max_mps"].as_f64().unwrap();
    assert!(top > 0.25 && top < 0.35, "{top}");
    // A wheel budget below the set speed: the base never goes faster than it, and the plant
    // reports its limit.
    let capped = run("capped.json", "0.2");
    let top = capped["speed_max_mps"].as_f64().unwrap();
    assert!(top <= 0.2 + 1e-9, "{top}");
    assert!(capped["plant_limit_pct"].as_f64().unwrap() > 10.0);
}

/// The relative links of a markdown text: the targets of `](target)`, without a `#fragment`,
/// leaving out web addresses and links within the page.
fn relative_links(markdown: &str) -> Vec<String> {
    markdown
        .split("](")
        .skip(1)
        .filter_map(|rest| rest.split(')').next())
        .map(|target| target.split('#').next().unwrap_or("").trim().to_owned())
        .filter(|target| !target.is_empty() && !target.contains("://"))
        .collect()
}

#[test]
fn relative_links_are_the_link_targets_without_fragments_or_web_addresses() {
    let md = "see [a](docs/a.md#x), [web](https://rerun.io), [here](#top), ![img](../b.png)";
    assert_eq!(relative_links(md), ["docs/a.md", "../b.png"]);
}

#[test]
fn every_relative_link_of_the_readme_and_the_docs_names_a_file_that_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut pages = vec![root.join("README.md"), root.join("ARCHITECTURE.md")];
    for entry in std::fs::read_dir(root.join("docs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "md") {
            pages.push(path);
        }
    }
    let mut broken = Vec::new();
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        for target in relative_links(&text) {
            if !page.parent().unwrap().join(&target).exists() {
                broken.push(format!("{}: {target}", page.display()));
            }
        }
    }
    assert!(
        broken.is_empty(),
        "links to nothing:\n{}",
        broken.join("\n")
    );
    // The README is the front door: every page of the manual is reachable from it.
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    for page in pages
        .iter()
        .filter(|p| p.parent() == Some(&root.join("docs")))
    {
        let name = page.file_name().unwrap().to_str().unwrap();
        let index = std::fs::read_to_string(root.join("docs/README.md")).unwrap();
        assert!(
            readme.contains(&format!("docs/{name}")) || index.contains(&format!("({name}")),
            "docs/{name} is linked neither from the README nor from docs/README.md"
        );
    }
}
