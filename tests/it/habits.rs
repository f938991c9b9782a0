//! Habits the code keeps, checked over its sources: no error read as a plausible value.
//!
//! A poisoned lock (a thread panicked while holding it) is never read as a default (the app
//! once showed a default status for a dead simulation thread); a lookup that finds nothing is
//! never replaced by the first entry (the seed study once quoted the 0.25 m/s row for a speed
//! it did not have). Each lock says what it does with a poisoned guard: takes its data
//! (`unwrap_or_else(PoisonError::into_inner)`, for plain snapshots), reports it (`match`,
//! `map_err`).

use std::path::{Path, PathBuf};

/// The non-test lines of every Rust source of the packages (the `#[cfg(test)]` modules at the
/// ends of files left out), with their file and line number.
fn source_lines() -> Vec<(PathBuf, usize, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    let mut dirs = vec![root.join("src")];
    for krate in std::fs::read_dir(root.join("crates")).unwrap() {
        dirs.push(krate.unwrap().path().join("src"));
    }
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                files.push(path);
            }
        }
    }
    files.sort();
    let mut out = Vec::new();
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        for (i, line) in text.lines().enumerate() {
            if line.trim_start().starts_with("#[cfg(test)]") {
                break;
            }
            out.push((file.clone(), i + 1, line.to_owned()));
        }
    }
    out
}

/// The lines from `i` on, joined up to the end of the statement (a `;` or `{`), for chains
/// split over lines.
fn statement(lines: &[(PathBuf, usize, String)], i: usize) -> String {
    let mut text = String::new();
    for (file, _, line) in &lines[i..] {
        if *file != lines[i].0 {
            break;
        }
        text.push_str(line.trim());
        if line.trim_end().ends_with(';') || line.trim_end().ends_with('{') {
            break;
        }
    }
    text
}

#[test]
fn a_poisoned_lock_is_never_read_as_a_default() {
    let lines = source_lines();
    let mut found = Vec::new();
    for (i, (file, n, line)) in lines.iter().enumerate() {
        if !line.contains(".lock()") || line.trim_start().starts_with("//") {
            continue;
        }
        let statement = statement(&lines, i);
        let handled = statement.contains("unwrap_or_else(PoisonError::into_inner)")
            || statement.contains(".map_err(")
            || statement.starts_with("match ");
        if !handled {
            found.push(format!("{}:{n}: {}", file.display(), line.trim()));
        }
    }
    assert!(
        found.is_empty(),
        "locks whose poisoned guard is not handled:\n{}",
        found.join("\n")
    );
}

#[test]
fn a_lookup_that_finds_nothing_is_not_replaced_by_the_first_entry() {
    let lines = source_lines();
    let found: Vec<String> = lines
        .iter()
        .enumerate()
        .filter(|(i, _)| {
            let s = statement(&lines, *i);
            s.contains(".position(") && s.contains(".unwrap_or(")
        })
        .map(|(_, (file, n, line))| format!("{}:{n}: {}", file.display(), line.trim()))
        .collect();
    assert!(found.is_empty(), "{}", found.join("\n"));
}
