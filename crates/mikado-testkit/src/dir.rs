//! Scratch directories for tests that write files.

use std::path::{Path, PathBuf};

/// A fresh, empty directory under the system's temporary one, removed when dropped, so that the
/// tests leave nothing behind; when the thread is panicking (a failed test) it is kept, with its
/// files, for a look at what went wrong. Derefs to its [`Path`].
#[derive(Debug)]
pub struct TempDir {
    path: PathBuf,
}

impl TempDir {
    /// `<temp>/<prefix>-<tag>-<process id>`, emptied first if a killed run left it: the
    /// prefix names the test suite, the tag the test, and the process id keeps two runs apart.
    pub fn new(prefix: &str, tag: &str) -> TempDir {
        let path = std::env::temp_dir().join(format!("{prefix}-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path)
            .unwrap_or_else(|e| panic!("cannot create {}: {e}", path.display()));
        TempDir { path }
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl std::ops::Deref for TempDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for TempDir {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::TempDir;

    /// Created empty (even over a leftover of the same name), removed on drop, kept when the
    /// thread panics.
    #[test]
    fn a_temp_dir_is_fresh_and_removed_unless_its_test_fails() {
        let leftover = TempDir::new("mikado-testkit", "fresh");
        std::fs::write(leftover.join("old"), "x").unwrap();
        std::mem::forget(leftover);
        let dir = TempDir::new("mikado-testkit", "fresh");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        std::fs::write(dir.join("f"), "y").unwrap();
        let path = dir.to_path_buf();
        drop(dir);
        assert!(!path.exists());

        let kept = std::thread::spawn(|| {
            let dir = TempDir::new("mikado-testkit", "kept");
            let path = dir.to_path_buf();
            let _guard = dir;
            std::panic::panic_any(path);
        })
        .join()
        .unwrap_err();
        let path = kept.downcast::<std::path::PathBuf>().unwrap();
        assert!(path.exists(), "kept after a panic");
        std::fs::remove_dir_all(*path).unwrap();
    }
}
