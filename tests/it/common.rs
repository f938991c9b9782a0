//! What the command-line tests share: running covtune as a user would, from the project's
//! folder, and reading what it did.
// Each test file uses only some of these.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// Runs covtune with `args` from the project's folder, with `env` set and the batch engines'
/// shard and CPU variables removed (so a test never inherits a CI system's).
pub fn covtune_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_covtune"));
    cmd.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    for var in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_MIN",
        "SLURM_ARRAY_TASK_COUNT",
        "JOB_COMPLETION_INDEX",
        "JOB_COMPLETIONS",
        "SLURM_CPUS_PER_TASK",
    ] {
        cmd.env_remove(var);
    }
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("covtune runs")
}

/// Runs covtune with `args` from the project's folder.
pub fn covtune(args: &[&str]) -> Output {
    covtune_env(args, &[])
}

/// A temporary path as an argument.
pub fn p(path: &Path) -> &str {
    path.to_str().expect("utf-8 temp path")
}

/// The standard output of a command that must have succeeded.
pub fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "stdout {}\nstderr {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The value of `key = VALUE  # ...` in a written section.
pub fn value(section: &str, key: &str) -> f64 {
    section
        .lines()
        .find_map(|l| l.strip_prefix(&format!("{key} = ")))
        .and_then(|rest| rest.split_whitespace().next())
        .unwrap_or_else(|| panic!("no {key} in\n{section}"))
        .parse()
        .unwrap()
}
