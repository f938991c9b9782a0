//! The whole app in a real window under Xvfb: it opens on the default preset, runs a few
//! seconds of simulated time and exits cleanly.
// A panic is how a test reports failure (clippy allows unwrap only in #[test] functions).
#![allow(clippy::unwrap_used, clippy::expect_used)]
#![cfg(feature = "viewer")]

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Starts Xvfb on a free display; `None` if Xvfb is not installed. A display is free when
/// neither its socket nor its lock file exists (a killed server leaves both behind) and the
/// server started on it stays up.
fn start_xvfb() -> Option<(std::process::Child, String)> {
    for n in 90..400 {
        let socket = format!("/tmp/.X11-unix/X{n}");
        let lock = format!("/tmp/.X{n}-lock");
        if std::path::Path::new(&socket).exists() || std::path::Path::new(&lock).exists() {
            continue;
        }
        let display = format!(":{n}");
        let mut child = Command::new("Xvfb")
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
        let start = Instant::now();
        while !std::path::Path::new(&socket).exists() && start.elapsed() < Duration::from_secs(10) {
            if child.try_wait().ok().flatten().is_some() {
                break;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        if child.try_wait().ok().flatten().is_some() {
            // Taken after all (another server won the race): the next one.
            continue;
        }
        return Some((child, display));
    }
    panic!("Xvfb is installed but no display in :90..:399 is free (stale /tmp/.X11-unix sockets?)");
}

/// Stops Xvfb with SIGTERM, so that it removes its socket and lock file (a killed server leaves
/// them and its display looks taken); kills it if it has not gone within 5 s.
fn stop_xvfb(xvfb: &mut std::process::Child) {
    let terminated = Command::new("kill")
        .args(["-TERM", &xvfb.id().to_string()])
        .status()
        .is_ok_and(|s| s.success());
    let start = Instant::now();
    while terminated && start.elapsed() < Duration::from_secs(5) {
        if xvfb.try_wait().ok().flatten().is_some() {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    xvfb.kill().ok();
    xvfb.wait().ok();
}

/// One app at a time: each takes a display of its own, picked by looking for a free one.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The variable that lets the window tests skip where Xvfb is not installed.
const SKIP_VAR: &str = "COVTUNE_SKIP_WINDOW_TESTS";

/// Whether a missing Xvfb may skip a window test: only when the environment says so (`SKIP_VAR`
/// set to 1), so a skip is never silent.
fn may_skip(var: Option<std::ffi::OsString>) -> bool {
    var.is_some_and(|v| v == "1")
}

/// Runs `covtune ARGS` in a window under Xvfb until it exits (at most 240 s); its exit status
/// and standard error. Without Xvfb the test fails, unless `COVTUNE_SKIP_WINDOW_TESTS=1` says
/// to skip (`None`).
fn run_app(args: &[&std::ffi::OsStr]) -> Option<(std::process::ExitStatus, String)> {
    let _turn = ONE_AT_A_TIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let Some((mut xvfb, display)) = start_xvfb() else {
        assert!(
            may_skip(std::env::var_os(SKIP_VAR)),
            "the window tests need Xvfb (apt-get install xvfb, see scripts/setup.sh); \
             set {SKIP_VAR}=1 to skip them on a machine without it"
        );
        return None;
    };
    let mut child = Command::new(env!("CARGO_BIN_EXE_covtune"))
        .args(args)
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
    stop_xvfb(&mut xvfb);
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    let status = status.unwrap_or_else(|| panic!("the app did not exit within 240 s: {stderr}"));
    Some((status, stderr))
}

/// A headless `covtune run ARGS --rrd RRD`, which must succeed.
fn record(rrd: &std::path::Path, args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_covtune"))
        .arg("run")
        .args(args)
        .arg("--rrd")
        .arg(rrd)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn gui_args(rrd: &std::path::Path) -> Vec<&std::ffi::OsStr> {
    [
        "gui",
        "--play",
        "--speed",
        "10",
        "--exit-after",
        "5",
        "--rrd",
    ]
    .into_iter()
    .map(std::ffi::OsStr::new)
    .chain([rrd.as_os_str()])
    .collect()
}

#[test]
fn a_missing_xvfb_skips_only_when_the_environment_opts_out() {
    assert!(!may_skip(None));
    assert!(!may_skip(Some("0".into())));
    assert!(!may_skip(Some("".into())));
    assert!(may_skip(Some("1".into())));
}

#[test]
fn app_runs_under_xvfb_and_exits_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("shown.rrd");
    let Some((status, stderr)) = run_app(&gui_args(&rrd)) else {
        return;
    };
    assert!(status.success(), "exit {status}: {stderr}");
    // What was shown was also recorded, and only the finished file is left.
    assert!(
        std::fs::metadata(&rrd).map(|m| m.len()).unwrap_or(0) > 10_000,
        "{stderr}"
    );
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["shown.rrd"]);
}

#[test]
fn a_recording_that_cannot_be_put_in_place_is_an_error_and_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    // A non-empty directory where the recording should go: the final rename fails.
    let rrd = dir.path().join("taken.rrd");
    std::fs::create_dir(&rrd).unwrap();
    std::fs::write(rrd.join("keep"), b"x").unwrap();
    let Some((status, stderr)) = run_app(&gui_args(&rrd)) else {
        return;
    };
    assert!(!status.success(), "the app reported success: {stderr}");
    assert!(
        stderr.contains(&rrd.display().to_string()) && stderr.contains("into place"),
        "{stderr}"
    );
    // No temporary file is left next to it, and the directory is untouched.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["taken.rrd"]);
    assert!(rrd.join("keep").is_file());
}

#[test]
fn an_external_viewer_url_that_does_not_parse_stops_the_app_naming_it() {
    let args: Vec<&std::ffi::OsStr> = ["gui", "--connect", "not a url", "--exit-after", "1"]
        .into_iter()
        .map(std::ffi::OsStr::new)
        .collect();
    let Some((status, stderr)) = run_app(&args) else {
        return;
    };
    assert!(!status.success(), "the app reported success: {stderr}");
    assert!(stderr.contains("not a url"), "{stderr}");
}

#[test]
fn the_app_starts_from_the_settings_of_a_recording() {
    let dir = tempfile::tempdir().unwrap();
    let recorded = dir.path().join("colleague.rrd");
    record(
        &recorded,
        &[
            "--preset",
            "presets/seed-0.85.toml",
            "--set",
            "sim.max_time=5",
            "--set",
            "controller.Kp_ang=2.5",
        ],
    );
    let shown = dir.path().join("shown.rrd");
    let args: Vec<&std::ffi::OsStr> = [
        "gui",
        "--from",
        recorded.to_str().unwrap(),
        "--play",
        "--exit-after",
        "2",
        "--rrd",
        shown.to_str().unwrap(),
    ]
    .into_iter()
    .map(std::ffi::OsStr::new)
    .collect();
    let Some((status, stderr)) = run_app(&args) else {
        return;
    };
    assert!(status.success(), "exit {status}: {stderr}");
    // The app ran on the recording's settings: its own recording starts with them.
    let theirs = covtune_rerun::read_settings(&recorded).unwrap();
    let ours = covtune_rerun::read_settings(&shown).unwrap();
    assert_eq!(ours[0].initial, theirs[0].initial);
    assert!(
        ours[0].initial.contains("Kp_ang = 2.5"),
        "{}",
        ours[0].initial
    );
}

#[test]
fn covtune_view_opens_recordings_in_its_own_viewer_and_closes_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let recorded = dir.path().join("run.rrd");
    record(
        &recorded,
        &[
            "--preset",
            "presets/default.toml",
            "--set",
            "sim.max_time=10",
        ],
    );
    let args: Vec<&std::ffi::OsStr> = [
        "view",
        recorded.to_str().unwrap(),
        recorded.to_str().unwrap(),
        "--exit-after",
        "4",
    ]
    .into_iter()
    .map(std::ffi::OsStr::new)
    .collect();
    let Some((status, stderr)) = run_app(&args) else {
        return;
    };
    assert!(status.success(), "covtune view failed: {stderr}");
    assert!(!stderr.contains("note:"), "same version, no note: {stderr}");
}

/// The variable naming Rerun's own viewer binary ([`rerun_binary`]): `.ci/run` installs it with
/// `pip install rerun-sdk==0.36.3` into a virtual environment.
const RERUN_VAR: &str = "COVTUNE_RERUN";

/// Rerun's viewer: `COVTUNE_RERUN`, else the virtual environment of scripts/setup.sh
/// (`~/.cache/covtune-rerun`), else `rerun` on `PATH`.
fn rerun_binary() -> std::ffi::OsString {
    if let Some(named) = std::env::var_os(RERUN_VAR) {
        return named;
    }
    std::env::var_os("HOME")
        .map(|home| std::path::Path::new(&home).join(".cache/covtune-rerun/bin/rerun"))
        .filter(|p| p.is_file())
        .map_or_else(|| "rerun".into(), std::path::PathBuf::into_os_string)
}

/// `gui --connect URL`, playing at 50x until `exit_after` seconds are simulated.
fn connect_args<'a>(url: &'a str, exit_after: &'a str) -> Vec<&'a std::ffi::OsStr> {
    [
        "gui",
        "--connect",
        url,
        "--play",
        "--speed",
        "50",
        "--exit-after",
        exit_after,
    ]
    .into_iter()
    .map(std::ffi::OsStr::new)
    .collect()
}

/// A TCP port nothing listens on now.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn connect_streams_the_run_to_rerun_s_own_viewer() {
    let rerun = rerun_binary();
    let port = free_port();
    // `--test-receive`: take in what arrives and exit 0 once the stream has ended, non-zero
    // if nothing came; RERUN_PANIC_ON_WARN turns any warning of the viewer's ingestion (a
    // malformed layout entry, say) into a failure.
    let receiver = Command::new(&rerun)
        .args(["--port", &port.to_string(), "--test-receive"])
        .env("RERUN_PANIC_ON_WARN", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn();
    let mut receiver = match receiver {
        Ok(child) => child,
        Err(e) => {
            assert!(
                may_skip(std::env::var_os(SKIP_VAR)),
                "Rerun's viewer `{}` does not start ({e}): install it with `pip install \
                 rerun-sdk==0.36.3` (see .ci/run) and name it in {RERUN_VAR}, or set \
                 {SKIP_VAR}=1 to skip",
                rerun.to_string_lossy()
            );
            return;
        }
    };
    let start = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "rerun did not listen on port {port} within 60 s"
        );
        assert!(
            receiver.try_wait().unwrap().is_none(),
            "rerun exited before listening"
        );
        std::thread::sleep(Duration::from_millis(100));
    }

    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let args = connect_args(&url, "30");
    let Some((status, stderr)) = run_app(&args) else {
        receiver.kill().ok();
        return;
    };
    assert!(status.success(), "covtune gui --connect failed: {stderr}");

    // The receiver ends a dozen seconds after the last message.
    let start = Instant::now();
    let received = loop {
        if let Some(status) = receiver.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > Duration::from_secs(90) {
            receiver.kill().ok();
            panic!("rerun --test-receive did not end within 90 s of the app");
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let output = receiver.wait_with_output().unwrap();
    let log = String::from_utf8_lossy(&output.stderr).into_owned()
        + &String::from_utf8_lossy(&output.stdout);
    assert!(received.success(), "rerun --test-receive failed:\n{log}");
    // "... after successfully receiving N messages": the scene, layout and some ticks at least.
    let count: usize = log
        .split("successfully receiving ")
        .nth(1)
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no message count in rerun's log:\n{log}"));
    assert!(count >= 20, "only {count} messages arrived:\n{log}");
}

#[test]
fn connect_to_a_viewer_that_is_not_there_still_exits_and_says_so() {
    // Rerun's gRPC sink waits forever on drop for a viewer to take its messages; the app
    // waits a few seconds, then leaves the recording and exits.
    let url = format!("rerun+http://127.0.0.1:{}/proxy", free_port());
    let args = connect_args(&url, "10");
    let Some((status, stderr)) = run_app(&args) else {
        return;
    };
    assert!(status.success(), "{stderr}");
    assert!(
        stderr.contains("did not go out within 5 s"),
        "no word of the missing viewer: {stderr}"
    );
}

#[test]
fn runs_n_restarts_the_run_as_it_ends_reports_each_end_and_closes_after_the_nth() {
    // The default preset cut to 30 s of simulated time, so each run ends at once at max speed.
    let dir = tempfile::tempdir().unwrap();
    let preset = dir.path().join("short.toml");
    let default = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("presets/default.toml"),
    )
    .unwrap();
    std::fs::write(&preset, format!("{default}\n[sim]\nmax_time = 30.0\n")).unwrap();
    let args: Vec<&std::ffi::OsStr> = [
        "gui",
        "--play",
        "--speed",
        "1000",
        "--runs",
        "3",
        "--report-fps",
        "--preset",
    ]
    .into_iter()
    .map(std::ffi::OsStr::new)
    .chain([preset.as_os_str()])
    .collect();
    let Some((status, stderr)) = run_app(&args) else {
        return;
    };
    assert!(status.success(), "exit {status}: {stderr}");
    let ends: Vec<&str> = stderr
        .lines()
        .filter(|l| l.contains(" ended at "))
        .collect();
    assert_eq!(ends.len(), 3, "{stderr}");
    for (k, line) in ends.iter().enumerate() {
        assert!(
            line.starts_with(&format!(
                "covtune gui: run {} of 3 ended at 30.0 s simulated",
                k + 1
            )),
            "{line}"
        );
        assert!(
            line.contains(" MB, resident ") && line.ends_with(" MB"),
            "{line}"
        );
    }
}
