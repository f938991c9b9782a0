//! `covtune compare`, `sweep` and `merge` as a user runs them: a 2-D sweep and its plot,
//! shards that merge into the unsharded sweep byte for byte, shards from a batch engine's
//! environment, and bad input.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Output;

use crate::common::{covtune, covtune_env, ok, p};

/// A sweep of the first 40 s of the default preset over `vary`, with `extra` arguments.
fn sweep(out: &Path, vary: &[&str], extra: &[&str], env: &[(&str, &str)]) -> Output {
    let mut args = vec![
        "sweep",
        "--preset",
        "presets/default.toml",
        "--set",
        "sim.max_time=40",
        "--out",
        p(out),
    ];
    for v in vary {
        args.extend_from_slice(&["--vary", v]);
    }
    args.extend_from_slice(extra);
    covtune_env(&args, env)
}

const KP_LONG: &str = "controller.Kp_long=0.5:2:3";
const KP_ANG: &str = "controller.Kp_ang=0.5:4:2:log";

#[test]
fn a_two_dimensional_sweep_writes_a_row_per_point_the_best_point_and_a_heatmap() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, png) = (dir.path().join("s.csv"), dir.path().join("s.png"));
    let stdout = ok(&sweep(
        &csv,
        &[KP_LONG, KP_ANG],
        &["--objective", "tracking_lag_mean_m", "--plot", p(&png)],
        &[],
    ));
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1 + 6, "{text}");
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(
        &header[..4],
        &["point", "points", "controller.Kp_long", "controller.Kp_ang"]
    );
    let lag = header
        .iter()
        .position(|k| *k == "tracking_lag_mean_m")
        .unwrap();
    // Rows in point order: Kp_long 0.5, 1.25, 2 (slow), Kp_ang 0.5, 4 (fast).
    let rows: Vec<Vec<&str>> = lines[1..].iter().map(|l| l.split(',').collect()).collect();
    let values: Vec<(&str, &str)> = rows.iter().map(|r| (r[2], r[3])).collect();
    assert_eq!(
        values,
        vec![
            ("0.5", "0.5"),
            ("0.5", "4"),
            ("1.25", "0.5"),
            ("1.25", "4"),
            ("2", "0.5"),
            ("2", "4")
        ]
    );
    // The best point printed is the row with the smallest lag.
    let best = rows
        .iter()
        .min_by(|a, b| {
            a[lag]
                .parse::<f64>()
                .unwrap()
                .total_cmp(&b[lag].parse::<f64>().unwrap())
        })
        .unwrap();
    assert!(
        stdout.contains(&format!(
            "point {}: controller.Kp_long={}, controller.Kp_ang={}",
            best[0], best[2], best[3]
        )),
        "{stdout}"
    );
    let image = image::open(&png).unwrap();
    assert_eq!((image.width(), image.height()), (1000, 700));
}

#[test]
fn merged_shards_are_the_unsharded_sweep_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole.csv");
    ok(&sweep(&whole, &[KP_LONG, KP_ANG], &[], &[]));
    let mut shards = Vec::new();
    for k in 0..4 {
        let file = dir.path().join(format!("shard{k}.csv"));
        ok(&sweep(
            &file,
            &[KP_LONG, KP_ANG],
            &["--shard", &format!("{k}/4")],
            &[],
        ));
        shards.push(file);
    }
    let merged = dir.path().join("merged.csv");
    // Any order of the shards.
    let mut args = vec!["merge", "--out", p(&merged)];
    args.extend(shards.iter().rev().map(|f| p(f)));
    ok(&covtune(&args));
    assert_eq!(
        std::fs::read(&merged).unwrap(),
        std::fs::read(&whole).unwrap()
    );
    // Without one shard the merge fails and writes nothing.
    let partial = dir.path().join("partial.csv");
    let out = covtune(&["merge", "--out", p(&partial), p(&shards[0]), p(&shards[1])]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("points missing") && err.contains("point 2"),
        "{err}"
    );
    assert!(!partial.exists());
}

#[test]
fn the_shard_is_taken_from_slurm_or_kubernetes() {
    let dir = tempfile::tempdir().unwrap();
    let explicit = dir.path().join("explicit.csv");
    ok(&sweep(&explicit, &[KP_LONG], &["--shard", "1/2"], &[]));
    let slurm = dir.path().join("slurm.csv");
    ok(&sweep(
        &slurm,
        &[KP_LONG],
        &["--shard", "auto"],
        &[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
        ],
    ));
    let k8s = dir.path().join("k8s.csv");
    ok(&sweep(
        &k8s,
        &[KP_LONG],
        &["--shard", "auto"],
        &[("JOB_COMPLETION_INDEX", "1"), ("JOB_COMPLETIONS", "2")],
    ));
    let expected = std::fs::read(&explicit).unwrap();
    assert_eq!(std::fs::read(&slurm).unwrap(), expected);
    assert_eq!(std::fs::read(&k8s).unwrap(), expected);
    // Shard 1 of 2 of three points: point 1 only.
    let text = String::from_utf8(expected).unwrap();
    assert_eq!(text.lines().count(), 2, "{text}");
    assert!(
        text.lines().nth(1).unwrap().starts_with("1,3,1.25,"),
        "{text}"
    );
    let none = dir.path().join("none.csv");
    let out = sweep(&none, &[KP_LONG], &["--shard", "auto"], &[]);
    assert!(!out.status.success() && !none.exists());
    assert!(String::from_utf8_lossy(&out.stderr).contains("JOB_COMPLETION_INDEX"));
}

#[test]
fn bad_sweeps_name_what_is_wrong_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out_file = dir.path().join("never.csv");
    for (vary, extra, needle) in [
        ("controller.Kp_long=1:2", &[][..], "LO:HI:N"),
        ("controller.nope=1:2:3", &[], "no such key"),
        ("controller.Kp_long=0:20:3", &[], "HI 20 is out of range"),
        (
            KP_LONG,
            &["--objective", "nope"][..],
            "--objective nope: \"nope\" is not a metric (the metrics: path_deviation_rms_m, ",
        ),
        // On a differential drive the lateral loop never reaches the command.
        (
            "controller.Kp_lat=1:8:3",
            &[],
            "--vary controller.Kp_lat: controller.Kp_lat has no effect here: it acts only when \
             controller.kind = tracking_pid and controller.holonomic_robot = true",
        ),
        (KP_LONG, &["--shard", "2/2"], "0 <= K < N"),
    ] {
        let out = sweep(&out_file, &[vary], extra, &[]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{vary} {extra:?} succeeded");
        assert!(err.contains(needle), "{vary} {extra:?}: {err}");
        assert!(!out_file.exists());
    }
}

#[test]
fn compare_shows_each_run_against_the_first_with_better_and_worse() {
    let dir = tempfile::tempdir().unwrap();
    // The same preset with a 4x larger longitudinal gain: the lag behind the target shrinks.
    let fast = dir.path().join("fast.toml");
    let default =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("presets/default.toml"))
            .unwrap();
    assert!(!default.contains("[controller]"));
    std::fs::write(&fast, format!("{default}\n[controller]\nKp_long = 4.0\n")).unwrap();
    let stdout = ok(&covtune(&[
        "compare",
        "presets/default.toml",
        p(&fast),
        "--set",
        "sim.max_time=40",
    ]));
    let header = stdout.lines().next().unwrap();
    assert!(
        header.contains("default") && header.contains("fast"),
        "{stdout}"
    );
    let lag = stdout
        .lines()
        .find(|l| l.starts_with("tracking_lag_mean_m"))
        .unwrap();
    assert!(lag.ends_with(", better)"), "{stdout}");
    let out = covtune(&["compare", "presets/default.toml"]);
    assert!(!out.status.success());
}

#[test]
fn compare_rrd_writes_one_recording_of_every_run() {
    // What is in such a file is tested in covtune-rerun (decoded), how twins are named in
    // sweep_cmd's unit tests.
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("both.rrd");
    let out = covtune(&[
        "compare",
        "presets/default.toml",
        "presets/seed-0.85.toml",
        "--set",
        "sim.max_time=10",
        "--rrd",
        p(&rrd),
    ]);
    let stdout = ok(&out);
    assert!(stdout.starts_with("metric"), "{stdout}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("2 runs under runs/"), "{stderr}");
    let bytes = std::fs::read(&rrd).unwrap();
    assert!(bytes.len() > 10_000, "{} bytes", bytes.len());
    // A directory in place of the file: a clear error naming it, no half-written file.
    let bad = covtune(&[
        "compare",
        "presets/default.toml",
        "presets/default.toml",
        "--set",
        "sim.max_time=10",
        "--rrd",
        p(dir.path()),
    ]);
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains(&dir.path().display().to_string()), "{err}");
}

#[test]
fn bench_sweep_reports_the_throughput_of_that_many_runs() {
    let out = covtune(&[
        "bench",
        "--preset",
        "presets/default.toml",
        "--set",
        "sim.max_time=20",
        "--runs",
        "1",
        "--sweep",
        "6",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    // The runs' line gives the metrics' cost on one thread too, as a share of the simulation.
    let runs = stdout
        .lines()
        .find(|l| l.starts_with("default: "))
        .unwrap_or_else(|| panic!("no runs line in\n{stdout}"));
    let one_thread = runs
        .split("on one thread (a sweep's runs use every core) ")
        .nth(1)
        .and_then(|rest| rest.split(" s (").next())
        .and_then(|s| s.parse::<f64>().ok())
        .unwrap_or_else(|| panic!("no one-thread metrics in {runs}"));
    assert!(one_thread.is_finite() && one_thread > 0.0, "{runs}");
    let line = stdout
        .lines()
        .find(|l| l.starts_with("sweep of "))
        .unwrap_or_else(|| panic!("no sweep line in\n{stdout}"));
    assert!(line.starts_with("sweep of 6 runs of default"), "{line}");
    let rate: f64 = line
        .split(", ")
        .last()
        .and_then(|r| r.strip_suffix(" runs per second"))
        .unwrap()
        .parse()
        .unwrap();
    assert!(rate.is_finite() && rate > 0.0, "{line}");
}

/// The first line a command wrote on standard error.
fn first_stderr_line(out: &Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr);
    stderr.lines().next().unwrap_or_default().to_owned()
}

#[test]
fn the_first_line_says_how_many_threads_and_where_the_number_came_from() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("s.csv");
    let one_point = "controller.Kp_long=1:1:1";
    let slurm = sweep(&csv, &[one_point], &[], &[("SLURM_CPUS_PER_TASK", "1")]);
    ok(&slurm);
    assert_eq!(
        first_stderr_line(&slurm),
        "sweep of default (1 points) on 1 thread (SLURM_CPUS_PER_TASK=1)"
    );
    // The flag wins over the allocation.
    let flag = sweep(
        &csv,
        &[one_point],
        &["--threads", "1"],
        &[("SLURM_CPUS_PER_TASK", "4")],
    );
    ok(&flag);
    assert_eq!(
        first_stderr_line(&flag),
        "sweep of default (1 points) on 1 thread (--threads 1)"
    );
    // Neither: the CPUs the process may use.
    let detected = sweep(&csv, &[one_point], &[], &[]);
    ok(&detected);
    let line = first_stderr_line(&detected);
    assert!(
        line.starts_with("sweep of default (1 points) on ")
            && line.ends_with(" (the CPUs available to this process)"),
        "{line}"
    );
}

#[test]
fn a_thread_count_that_is_not_a_positive_integer_is_an_error_naming_where_it_came_from() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("never.csv");
    let one_point = "controller.Kp_long=1:1:1";
    for value in ["0", "four"] {
        let bad = sweep(&csv, &[one_point], &[], &[("SLURM_CPUS_PER_TASK", value)]);
        let err = String::from_utf8_lossy(&bad.stderr);
        assert!(
            !bad.status.success()
                && err.contains(&format!(
                    "SLURM_CPUS_PER_TASK={value:?}: expected a positive integer"
                )),
            "{value}: {err}"
        );
        let bad = sweep(&csv, &[one_point], &["--threads", value], &[]);
        let err = String::from_utf8_lossy(&bad.stderr);
        assert!(
            !bad.status.success()
                && err.contains(&format!("'{value}' for '--threads <N>'"))
                && err.contains("expected a positive integer (the number of threads)"),
            "{value}: {err}"
        );
    }
    assert!(!csv.exists());
}
