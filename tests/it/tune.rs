//! `covtune tune` as a user runs it: a search that lowers its cost, the same result for the
//! same seed (and, for the CMA-ES, on any number of threads), a tuned preset that runs, and bad
//! input.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Output;

use crate::common::{covtune, p};

/// `cost A -> B` from the last line of a tune's output.
fn costs(out: &Output) -> (f64, f64) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout.lines().find(|l| l.starts_with("cost ")).unwrap();
    let words: Vec<&str> = line.split_whitespace().collect();
    (
        words[1].parse().unwrap(),
        words[3].trim_end_matches(',').parse().unwrap(),
    )
}

fn tune(out: &Path, seed: &str) -> Output {
    covtune(&[
        "tune",
        "--preset",
        "presets/seed-0.85.toml",
        "--scenarios",
        "presets/seed-0.25.toml,presets/seed-0.85.toml",
        "--set",
        "sim.max_time=60",
        "--params",
        "controller.Kp_long,controller.Kp_ang",
        "--evals",
        "14",
        "--seed",
        seed,
        "--out",
        p(out),
    ])
}

#[test]
fn a_tune_over_two_speeds_lowers_its_cost_the_same_way_for_the_same_seed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tuned.toml");
    let first = tune(&out, "3");
    let (before, after) = costs(&first);
    // The untuned setting costs one per weighted metric (each relative to itself): 5.
    assert!((before - 5.0).abs() < 1e-9, "{before}");
    assert!(after < before, "{before} -> {after}");
    let text = std::fs::read_to_string(&out).unwrap();
    // One progress line per evaluation.
    let stderr = String::from_utf8_lossy(&first.stderr);
    assert_eq!(
        stderr.lines().filter(|l| l.starts_with("eval ")).count(),
        14,
        "{stderr}"
    );
    assert!(
        text.contains("# scenario seed-0.25: before -> after"),
        "{text}"
    );
    assert!(
        text.contains("# scenario seed-0.85: before -> after"),
        "{text}"
    );
    assert!(text.contains("# controller.Kp_long: 2 -> "), "{text}");
    // The same seed, the same search, the same file.
    let again = tune(&out, "3");
    assert_eq!(costs(&again), (before, after));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), text);
    // The tuned preset runs, with the cost's metrics as the comments say.
    let run = covtune(&["run", "--preset", p(&out)]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

/// A CMA-ES tune of the default preset on `threads` threads: its output.
fn cmaes_tune(out: &Path, threads: &str) -> Output {
    covtune(&[
        "tune",
        "--preset",
        "presets/default.toml",
        "--params",
        "controller.Kp_long,controller.Kp_ang",
        "--method",
        "cmaes",
        "--evals",
        "8",
        "--seed",
        "5",
        "--threads",
        threads,
        "--out",
        p(out),
    ])
}

#[test]
fn a_cmaes_tune_writes_the_same_preset_on_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let (one, two) = (dir.path().join("one.toml"), dir.path().join("two.toml"));
    let first = cmaes_tune(&one, "1");
    let (before, after) = costs(&first);
    assert!(after <= before, "{before} -> {after}");
    let stderr = String::from_utf8_lossy(&first.stderr);
    let line = stderr.lines().next().unwrap();
    assert!(
        line.starts_with("tuning controller.Kp_long, controller.Kp_ang of default over 1 scenario(s) by CMA-ES, at most 8 evaluations, seed 5, on 1 thread (--threads 1)"),
        "{line}"
    );
    let second = cmaes_tune(&two, "2");
    assert_eq!(costs(&second), (before, after));
    // The file names the command (and so its --threads and --out) on its first line; the rest
    // is the same, byte for byte.
    let body = |path: &Path| {
        let text = std::fs::read_to_string(path).unwrap();
        text.split_once('\n').unwrap().1.to_owned()
    };
    assert_eq!(body(&one), body(&two));
    // Every evaluation's progress line is the same too, in the same order.
    let evals = |o: &Output| {
        String::from_utf8_lossy(&o.stderr)
            .lines()
            .filter(|l| l.starts_with("eval "))
            .map(str::to_owned)
            .collect::<Vec<_>>()
    };
    assert_eq!(evals(&first).len(), 8);
    assert_eq!(evals(&first), evals(&second));
}

#[test]
fn bad_tunes_name_what_is_wrong_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never.toml");
    let cost = dir.path().join("cost.toml");
    std::fs::write(&cost, "[weights]\nnot_a_metric = 1\n").unwrap();
    for (extra, needle) in [
        (&["--params", "controller.nope"][..], "no such key"),
        (
            &["--params", "controller.track_base_link"],
            "only number keys",
        ),
        (
            &["--params", "controller.Kp_long", "--cost", p(&cost)],
            "weights.not_a_metric",
        ),
        (
            &["--params", "controller.Kp_long", "--scenarios", "nope.toml"],
            "nope.toml",
        ),
        // A key that acts in no scenario (the lateral loop on a differential drive).
        (
            &["--params", "controller.Kp_long,controller.Kp_lat"],
            "--params \"controller.Kp_lat\": controller.Kp_lat has no effect here",
        ),
        (
            &["--params", "controller.Kp_long", "--method", "simplex"],
            "invalid value 'simplex' for '--method <METHOD>'",
        ),
        (
            &["--params", "controller.Kp_long", "--threads", "0"],
            "'0' for '--threads <N>': expected a positive integer",
        ),
    ] {
        let mut args = vec!["tune", "--preset", "presets/default.toml", "--out", p(&out)];
        args.extend_from_slice(extra);
        let o = covtune(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains(needle),
            "{extra:?}: {err}"
        );
        assert!(!out.exists());
    }
}
