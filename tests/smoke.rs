//! The whole app in a real window under Xvfb: it opens on the default preset, runs a few
//! seconds of simulated time and exits cleanly.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]
#![cfg(feature = "viewer")]

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Starts Xvfb on a free display; `None` if Xvfb is not installed.
fn start_xvfb() -> Option<(std::process::Child, String)> {
    for n in 90..110 {
        if std::path::Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() {
            continue;
        }
        let display = format!(":{n}");
        let child = Command::new("Xvfb")
            .args([
                display.as_str(),
                "-screen",
                "0",
                "1600x1000x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .ok()?;
        let socket = format!("/tmp/.X11-unix/X{n}");
        let start = Instant::now();
        while !std::path::Path::new(&socket).exists() && start.elapsed() < Duration::from_secs(10) {
            std::thread::sleep(Duration::from_millis(50));
        }
        return Some((child, display));
    }
    None
}

#[test]
fn app_runs_under_xvfb_and_exits_cleanly() {
    let Some((mut xvfb, display)) = start_xvfb() else {
        assert!(
            std::env::var_os("COVTUNE_REQUIRE_XVFB").is_none(),
            "Xvfb is required (COVTUNE_REQUIRE_XVFB is set) but not installed"
        );
        eprintln!("SKIPPED: Xvfb is not installed (apt-get install xvfb); CI requires it");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("shown.rrd");
    let mut child = Command::new(env!("CARGO_BIN_EXE_covtune"))
        .args([
            "gui",
            "--play",
            "--speed",
            "10",
            "--exit-after",
            "5",
            "--rrd",
        ])
        .arg(&rrd)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("DISPLAY", &display)
        .env("WGPU_BACKEND", "vulkan")
        .env_remove("WAYLAND_DISPLAY")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("covtune starts");
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break Some(status);
        }
        if start.elapsed() > Duration::from_secs(240) {
            child.kill().ok();
            break None;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let output = child.wait_with_output().unwrap();
    xvfb.kill().ok();
    xvfb.wait().ok();
    let stderr = String::from_utf8_lossy(&output.stderr);
    let status = status.unwrap_or_else(|| panic!("the app did not exit within 240 s: {stderr}"));
    assert!(status.success(), "exit {status}: {stderr}");
    // What was shown was also recorded.
    assert!(
        std::fs::metadata(&rrd).map(|m| m.len()).unwrap_or(0) > 10_000,
        "{stderr}"
    );
}
