//! A file in the temporary directory for the tests of the STL walls, removed when dropped.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A temporary file holding given bytes, removed when dropped. Its name is unique within the
/// test run (the process id and a counter: the tests run in parallel in one process) and ends
/// with a name that tells a failing test's reader which file it is.
pub struct TempFile(PathBuf);

impl TempFile {
    pub fn new(name: &str, bytes: impl AsRef<[u8]>) -> Self {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("cmps-stl-{}-{n}-{name}", std::process::id()));
        std::fs::write(&path, bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        Self(path)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }

    /// The path as the `file` key of `[[wall]] stl` takes it.
    pub fn name(&self) -> String {
        self.0.display().to_string()
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}
