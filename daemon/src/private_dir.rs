//! A fresh private working folder under the system's temporary folder, for the commands
//! that write files of their own (`demo`, `soak`): created exclusively (never an existing
//! folder, never through a link another user planted), mode 0700, and removed with
//! everything in it when dropped unless kept.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// A private folder, removed when dropped unless [`PrivateDir::keep`] was called.
#[derive(Debug)]
pub(crate) struct PrivateDir {
    path: PathBuf,
    keep: bool,
}

impl PrivateDir {
    /// Creates `TMPDIR/STEM-PID-N` with the first N that does not exist yet.
    pub(crate) fn create(stem: &str) -> Result<Self> {
        use std::os::unix::fs::DirBuilderExt;
        let parent = std::env::temp_dir();
        for n in 0..1000 {
            let path = parent.join(format!("{stem}-{}-{n}", std::process::id()));
            match std::fs::DirBuilder::new().mode(0o700).create(&path) {
                Ok(()) => return Ok(Self { path, keep: false }),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => {
                    return Err(e).with_context(|| format!("cannot create {}", path.display()))
                }
            }
        }
        bail!(
            "cannot create a private folder {stem}-{}-N in {}: 1000 names taken",
            std::process::id(),
            parent.display()
        )
    }

    /// The folder.
    pub(crate) fn path(&self) -> &Path {
        &self.path
    }

    /// Keeps the folder and its files when this is dropped.
    pub(crate) fn keep(&mut self) {
        self.keep = true;
    }
}

impl Drop for PrivateDir {
    fn drop(&mut self) {
        if !self.keep {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn is_fresh_private_and_removed_unless_kept() {
        let a = PrivateDir::create("pinpoint-private-test").unwrap();
        let b = PrivateDir::create("pinpoint-private-test").unwrap();
        assert_ne!(a.path(), b.path(), "never an existing folder");
        let mode = std::fs::metadata(a.path()).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o700);
        std::fs::write(a.path().join("f"), b"x").unwrap();
        let (pa, pb) = (a.path().to_path_buf(), b.path().to_path_buf());
        drop(a);
        assert!(!pa.exists());
        let mut b = b;
        b.keep();
        drop(b);
        assert!(pb.is_dir());
        std::fs::remove_dir_all(pb).unwrap();
    }
}
