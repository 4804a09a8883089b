//! Shared helpers of the end-to-end tests: real `pinpoint` processes, real iceoryx2
//! services under a unique prefix, a real pseudo-terminal.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};

/// The `pinpoint` binary cargo built for these tests.
pub fn exe() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_pinpoint"))
}

/// Runs the `pinpoint` binary to completion with `args` (logs at warn level) and returns
/// its exit status and output.
pub fn pinpoint(args: &[&str]) -> std::process::Output {
    Command::new(exe())
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .unwrap()
}

/// A service prefix no other test or instance uses.
pub fn unique_prefix(test: &str) -> String {
    format!("pinpoint-test-{test}-{}", std::process::id())
}

/// A temporary folder of one test, removed with everything in it when dropped (kept when
/// `PINPOINT_KEEP_TEST_DIRS` is set, to look at after a failure).
pub struct TestDir {
    path: PathBuf,
}

impl std::ops::Deref for TestDir {
    type Target = std::path::Path;

    fn deref(&self) -> &std::path::Path {
        &self.path
    }
}

impl AsRef<std::path::Path> for TestDir {
    fn as_ref(&self) -> &std::path::Path {
        &self.path
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        if std::env::var_os("PINPOINT_KEEP_TEST_DIRS").is_none() {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

/// A fresh temporary folder for one test.
pub fn temp_dir(test: &str) -> TestDir {
    let path = std::env::temp_dir().join(unique_prefix(test));
    let _ = std::fs::remove_dir_all(&path);
    std::fs::create_dir_all(&path).unwrap();
    TestDir { path }
}

/// Writes the bundled part `name` (`pinpoint part NAME`) as `dir/NAME.obj` and returns
/// its path.
pub fn part_obj(dir: &std::path::Path, name: &str) -> PathBuf {
    let obj = dir.join(format!("{name}.obj"));
    let out = pinpoint(&["part", name, "--out", obj.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    obj
}

/// Writes the bundled test block's candidate store into `dir`.
pub fn bundled_store(dir: &std::path::Path) -> PathBuf {
    let mesh =
        grasp::mesh::Mesh::parse_obj(&pinpoint::cmd::part::test_block_obj(), "test block", 1.0)
            .unwrap();
    let store = pinpoint::cmd::precompute::compute_store(&mesh, 1, "analytic", 2, false).unwrap();
    let path = dir.join("test_block.ppc");
    store.write(&path).unwrap();
    path
}

/// A `pinpoint` child process, killed when dropped.
pub struct Proc {
    pub child: Child,
}

impl Proc {
    /// Starts `pinpoint --prefix <prefix> <args>`; stderr is inherited so failures show.
    pub fn start(prefix: &str, args: &[&str]) -> Self {
        let child = Command::new(exe())
            .arg("--prefix")
            .arg(prefix)
            .args(args)
            .env("RUST_LOG", "warn")
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        Self { child }
    }

    pub fn pid(&self) -> i32 {
        self.child.id() as i32
    }

    /// SIGKILL, as a crash would.
    pub fn kill_hard(&mut self) {
        self.child.kill().unwrap();
        self.child.wait().unwrap();
    }

    /// SIGTERM and wait; returns whether it exited cleanly.
    pub fn terminate(&mut self) -> bool {
        let pid = nix::unistd::Pid::from_raw(self.pid());
        nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM).unwrap();
        self.child.wait().unwrap().success()
    }

    pub fn is_running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if self.is_running() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Receives everything `inbox` gets for `window`, woken by its listener.
pub fn collect<T: Copy + core::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    inbox: &pinpoint::ipc::Inbox<T>,
    window: std::time::Duration,
) -> Vec<T> {
    let start = std::time::Instant::now();
    let mut out = Vec::new();
    while start.elapsed() < window {
        let _ = inbox
            .listener
            .timed_wait(|_| {}, std::time::Duration::from_millis(20));
        while let Some(v) = inbox.receive().unwrap() {
            out.push(v);
        }
    }
    out
}
