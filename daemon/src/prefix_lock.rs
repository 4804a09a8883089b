//! One process of a role per service prefix: a second selector on the same prefix would
//! answer every pen sample twice and store one commit in two libraries. The first takes an
//! exclusive `flock` on `TMPDIR/pinpoint-locks-UID/ROLE-PREFIX.lock` and writes its process
//! id into it; the lock goes with the process, however it ends (SIGKILL included), so a
//! restart after a crash is never refused.

use anyhow::{bail, Context, Result};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// Held while the process runs.
#[derive(Debug)]
pub(crate) struct PrefixLock {
    _file: nix::fcntl::Flock<std::fs::File>,
}

/// The user's lock folder: created 0700; refused when it is a link or another user's.
fn lock_folder() -> Result<PathBuf> {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt};
    let uid = nix::unistd::getuid().as_raw();
    let folder = std::env::temp_dir().join(format!("pinpoint-locks-{uid}"));
    match std::fs::DirBuilder::new().mode(0o700).create(&folder) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(e).with_context(|| format!("cannot create {}", folder.display())),
    }
    let meta = std::fs::symlink_metadata(&folder)
        .with_context(|| format!("cannot read {}", folder.display()))?;
    if !meta.is_dir() || meta.uid() != uid || meta.mode() & 0o077 != 0 {
        bail!(
            "{} is not a private folder of this user (a link, another owner or open permissions): remove it",
            folder.display()
        );
    }
    Ok(folder)
}

/// Opens (creating, mode 0600, never through a link) the lock file at `path` for `flock`;
/// its content is left as it is. Shared by the prefix lock and the grasp library's lock.
pub(crate) fn open_lock_file(path: &Path) -> Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .mode(0o600)
        .custom_flags(nix::libc::O_NOFOLLOW)
        .open(path)
        .with_context(|| format!("cannot open the lock file {}", path.display()))
}

impl PrefixLock {
    /// Takes the lock of `role` on `prefix`, or says which process holds it.
    pub(crate) fn acquire(role: &str, prefix: &str) -> Result<Self> {
        let path = lock_folder()?.join(format!("{role}-{prefix}.lock"));
        let file = open_lock_file(&path)?;
        match nix::fcntl::Flock::lock(file, nix::fcntl::FlockArg::LockExclusiveNonblock) {
            Ok(mut file) => {
                file.set_len(0)?;
                file.rewind()?;
                write!(file, "{}", std::process::id())?;
                Ok(Self { _file: file })
            }
            Err((mut file, nix::errno::Errno::EWOULDBLOCK)) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                bail!(
                    "another {role} (process {}) already runs on prefix `{prefix}`; stop it or give this one another --prefix",
                    holder.trim()
                )
            }
            Err((_, errno)) => bail!("cannot lock {}: {errno}", path.display()),
        }
    }
}
