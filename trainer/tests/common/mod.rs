//! What the trainer's test files share.

use std::{
    ops::Deref,
    path::{Path, PathBuf},
};

/// A run's folder (or file) under the temp folder, named by the test
/// process and `name`, empty at the start and removed when dropped, unless
/// the test is failing: a run folder holds a checkpoint and its replay
/// buffer (up to 100 MB), and a failed test's is what to look at.
pub struct ScratchPath(PathBuf);

impl ScratchPath {
    pub fn new(prefix: &str, name: &str) -> ScratchPath {
        let path = std::env::temp_dir().join(format!("{prefix}-{}-{name}", std::process::id()));
        remove(&path);
        ScratchPath(path)
    }
}

fn remove(path: &Path) {
    let _ = std::fs::remove_dir_all(path).or_else(|_| std::fs::remove_file(path));
}

impl Drop for ScratchPath {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            remove(&self.0);
        }
    }
}

impl Deref for ScratchPath {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for ScratchPath {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for ScratchPath {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}
