//! Text snapshots of the metrics of every shipped preset: any change in behaviour shows up in
//! review. Update with `INSTA_UPDATE=always cargo test --test it metrics_snapshots::` (or
//! `cargo insta review`) after checking that the change is intended.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use covtune_core::preset::Preset;
use covtune_core::setup::Setup;

#[test]
fn metrics_of_every_shipped_preset() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("presets");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .filter(|p| !covtune_core::check::is_expectation_file(p))
        .collect();
    names.sort();
    assert!(names.len() >= 4, "{names:?}");
    for path in names {
        let preset = Preset::load(&path).unwrap();
        let name = preset.name();
        let setup = Setup::build(preset, None).unwrap();
        let trace = setup.run(&mut |_| {});
        let metrics = setup.metrics(&trace);
        insta::assert_snapshot!(format!("metrics_{name}"), metrics.table());
    }
}
