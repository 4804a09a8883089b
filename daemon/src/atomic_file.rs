//! Atomic file replacement, the one way the project writes a file: write a temporary file
//! beside the target, fsync it, rename it over the target and fsync the folder. A crash at
//! any point leaves either the old file or the new one, never a mix, and a failure (a full
//! disk, a read-only folder) leaves the old file as it was, removes the temporary file and
//! names the target in its error. Nothing a user taught or calibrated is lost.
//!
//! The temporary file is created exclusively and never through a link, so a link planted at
//! its name cannot redirect the write; a link at the target's name is replaced, not
//! followed.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Replaces `path` with `bytes` atomically. On error the file on disk is unchanged, the
/// temporary file is removed and the error names `path`.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temp_path(path);
    let result = write_then_rename(path, &tmp, bytes);
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.with_context(|| format!("cannot write {}", path.display()))
}

fn write_then_rename(path: &Path, tmp: &Path, bytes: &[u8]) -> Result<()> {
    use std::os::unix::fs::OpenOptionsExt;
    // A temporary file left by a killed process of the same id is ours to replace.
    let _ = std::fs::remove_file(tmp);
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .custom_flags(nix::libc::O_NOFOLLOW)
        .open(tmp)
        .with_context(|| format!("cannot create {}", tmp.display()))?;
    file.write_all(bytes)
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    file.sync_all()
        .with_context(|| format!("cannot fsync {}", tmp.display()))?;
    drop(file);
    std::fs::rename(tmp, path).with_context(|| format!("cannot rename {}", tmp.display()))?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::File::open(dir)
            .and_then(|d| d.sync_all())
            .with_context(|| format!("cannot fsync {}", dir.display()))?;
    }
    Ok(())
}

/// The temporary file of a write to `path`: `NAME.tmp-PID` in the same folder (the same
/// file system, so the rename is atomic).
pub fn temp_path(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(format!(".tmp-{}", std::process::id()));
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("pinpoint-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.txt");
        write_atomically(&path, b"one").unwrap();
        write_atomically(&path, b"two").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        // A target in a missing folder: an error that names it, nothing written.
        let e = write_atomically(&dir.join("missing/b.txt"), b"x").unwrap_err();
        assert!(format!("{e}").contains("missing/b.txt"), "{e:#}");
        // A link planted at the temporary file's name is not followed.
        let victim = dir.join("victim.txt");
        std::fs::write(&victim, b"keep").unwrap();
        let target = dir.join("c.txt");
        std::os::unix::fs::symlink(&victim, temp_path(&target)).unwrap();
        write_atomically(&target, b"new").unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        // A link at the target's name is replaced by the file, its target untouched.
        let linked = dir.join("d.txt");
        std::os::unix::fs::symlink(&victim, &linked).unwrap();
        write_atomically(&linked, b"mine").unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
        assert!(!std::fs::symlink_metadata(&linked).unwrap().is_symlink());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
