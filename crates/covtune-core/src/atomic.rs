//! Files that are whole or absent: everything covtune writes (metrics, CSV, recordings,
//! presets) goes to a temporary sibling first and is renamed into place only once it is
//! complete, so a failure never leaves a half-written file under the name the user gave.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Why a file could not be put in place.
#[derive(Debug, thiserror::Error)]
pub enum AtomicError {
    /// The path names no file (it ends in `..` or is a root).
    #[error("{}: not a file path", path.display())]
    NotAFile {
        /// The path as given.
        path: PathBuf,
    },
    /// Writing the temporary file failed.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file the user asked for.
        path: PathBuf,
        /// What the file system reported.
        source: std::io::Error,
    },
    /// The finished file could not be renamed into place.
    #[error("{}: cannot move the finished file into place: {source}", path.display())]
    Rename {
        /// The file the user asked for.
        path: PathBuf,
        /// What the file system reported.
        source: std::io::Error,
    },
}

/// A file being written: its temporary sibling until [`AtomicFile::commit`] renames it into
/// place. Dropped without a commit, it removes the temporary file.
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    committed: bool,
}

impl AtomicFile {
    /// Prepares to write `path`: names a temporary file `.NAME.PID-N.tmp` next to it (unique
    /// per process and write). Creates nothing yet.
    pub fn new(path: &Path) -> Result<Self, AtomicError> {
        let Some(name) = path.file_name() else {
            return Err(AtomicError::NotAFile {
                path: path.to_owned(),
            });
        };
        static WRITES: AtomicU64 = AtomicU64::new(0);
        let n = WRITES.fetch_add(1, Ordering::Relaxed);
        let mut tmp_name = OsString::from(".");
        tmp_name.push(name);
        tmp_name.push(format!(".{}-{n}.tmp", std::process::id()));
        Ok(Self {
            path: path.to_owned(),
            tmp: path.with_file_name(tmp_name),
            committed: false,
        })
    }

    /// The file the user asked for.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Where to write until the commit.
    pub fn tmp_path(&self) -> &Path {
        &self.tmp
    }

    /// Renames the finished temporary file into place.
    pub fn commit(mut self) -> Result<(), AtomicError> {
        std::fs::rename(&self.tmp, &self.path).map_err(|source| AtomicError::Rename {
            path: self.path.clone(),
            source,
        })?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if !self.committed {
            // The temporary file may never have been created; either way there is nothing left
            // to report: the error that stopped the write is the one that matters.
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `path` through a temporary sibling: `write` gets the temporary path; the file is
/// renamed into place only if `write` succeeds.
pub fn write_atomic<E: From<AtomicError>>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let file = AtomicFile::new(path)?;
    write(file.tmp_path())?;
    Ok(file.commit()?)
}

/// Writes `text` to `path` through a temporary sibling.
pub fn write_text(path: &Path, text: &str) -> Result<(), AtomicError> {
    write_atomic(path, |tmp| {
        std::fs::write(tmp, text).map_err(|source| AtomicError::Write {
            path: path.to_owned(),
            source,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_finished_write_leaves_only_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        write_text(&path, "whole\n").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "whole\n");
        assert_eq!(names(dir.path()), ["out.txt"]);
    }

    #[test]
    fn a_failed_write_leaves_nothing_and_keeps_an_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        std::fs::write(&path, "old").unwrap();
        let result: Result<(), AtomicError> = write_atomic(&path, |tmp| {
            std::fs::write(tmp, "half").unwrap();
            Err(AtomicError::Write {
                path: path.clone(),
                source: std::io::Error::other("disk full"),
            })
        });
        assert!(result.unwrap_err().to_string().contains("disk full"));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
        assert_eq!(names(dir.path()), ["out.txt"]);
    }

    #[test]
    fn a_failed_rename_names_the_file_and_removes_the_temporary() {
        let dir = tempfile::tempdir().unwrap();
        // A directory in the way: the rename of a file onto it fails.
        let path = dir.path().join("taken");
        std::fs::create_dir_all(path.join("inside")).unwrap();
        let err = write_text(&path, "x").unwrap_err();
        assert!(matches!(err, AtomicError::Rename { .. }), "{err}");
        assert!(err.to_string().starts_with(&path.display().to_string()));
        assert_eq!(names(dir.path()), ["taken"]);
    }

    #[test]
    fn a_path_without_a_file_name_is_refused() {
        let err = write_text(Path::new("/"), "x").unwrap_err();
        assert!(matches!(err, AtomicError::NotAFile { .. }), "{err}");
    }

    #[test]
    fn two_writes_of_one_path_never_share_a_temporary_file() {
        let path = Path::new("same.txt");
        let (a, b) = (
            AtomicFile::new(path).unwrap(),
            AtomicFile::new(path).unwrap(),
        );
        assert_ne!(a.tmp_path(), b.tmp_path());
        assert_eq!(a.tmp_path().parent(), Some(Path::new("")));
    }
}
