//! covtune's integration tests, in one binary (each test binary links the whole app, so one
//! link instead of fifteen): the command line as a user runs it, the app's panel and window,
//! recordings, presets and the shipped runs. `cargo test --test it <module>::` runs one part.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

mod cli;
mod controllers;
mod fit;
mod gui;
mod habits;
mod maps;
mod metrics_snapshots;
mod replay;
mod robot_logs;
mod ros;
mod smoke;
mod study;
mod sweep;
mod tune;
mod tuned_presets;
mod upstream;
