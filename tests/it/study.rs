//! `covtune study` as a user runs it: the committed report and plots (`docs/seed-study.md`,
//! `docs/seed-study/`) are exactly what the command writes, and a missing preset is an error
//! that writes nothing.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use crate::common::{covtune, p};

/// The plots a report links to, in order: `![...](seed-study/NAME.png)`.
fn linked_plots(report: &str) -> Vec<String> {
    report
        .split("](seed-study/")
        .skip(1)
        .map(|rest| rest.split(')').next().unwrap().to_owned())
        .collect()
}

#[test]
fn the_committed_seed_study_and_its_plots_are_what_covtune_study_writes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("seed-study.md");
    let run = covtune(&["study", "--out", p(&out)]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let written = std::fs::read_to_string(&out).unwrap();
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    let committed = std::fs::read_to_string(docs.join("seed-study.md")).unwrap();
    assert!(
        written == committed,
        "docs/seed-study.md is not what `covtune study` writes now: run it and commit the result"
    );
    let plots = linked_plots(&written);
    assert_eq!(plots.len(), 18, "{plots:?}");
    for name in plots {
        let new = std::fs::read(dir.path().join("seed-study").join(&name)).unwrap();
        let old = std::fs::read(docs.join("seed-study").join(&name)).unwrap();
        let image = image::load_from_memory(&new).unwrap();
        assert!(image.width() >= 1000 && image.height() >= 300, "{name}");
        assert!(
            new == old,
            "docs/seed-study/{name} is not what `covtune study` draws now"
        );
    }
    // Each of the study's questions has its section and a plain answer.
    for needle in [
        "## 1. Speed over the set speed",
        "## 2. Reversing in the turns",
        "## 3. The turns at 0.25 m/s against 0.85 m/s",
        "## 4. What reproduces the seed, and what does not",
    ] {
        assert!(written.contains(needle), "{needle}");
    }
    assert!(written.matches("eproduced").count() >= 3);
    // Issue 28: every candidate mechanism of the overshoot has its plot and its sentence at both
    // speeds, and the search its plot and table.
    for slug in [
        "wheel-budget",
        "max-acc",
        "ki-long",
        "feedback-rate",
        "feedback-latency",
        "v-cmd",
        "wheel-slip",
        "odom-noise",
    ] {
        assert!(
            written.contains(&format!("](seed-study/mechanism-{slug}.png)")),
            "{slug}"
        );
    }
    assert_eq!(
        written.matches("At 0.25 m/s the lanes overshoot").count(),
        8,
        "a sentence per mechanism"
    );
    assert!(written.contains("### A search over the plants"));
    assert!(written.contains("](seed-study/search.png)"));
}

#[test]
fn a_study_without_its_presets_fails_naming_the_file_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report.md");
    let run = covtune(&[
        "study",
        "--presets",
        p(&dir.path().join("missing")),
        "--out",
        p(&out),
    ]);
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("seed-0.25.toml"), "{err}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn linked_plots_are_read_in_order() {
    let report = "a ![x](seed-study/one.png) b\n![y](seed-study/two.png)\n![z](other/three.png)";
    assert_eq!(linked_plots(report), ["one.png", "two.png"]);
}
