//! Shared helpers of the end-to-end tests: real `pinpoint` processes, real iceoryx2
//! services under a unique prefix, a real pseudo-terminal.

#![allow(dead_code)]

pub mod skip;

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

/// Runs the `pinpoint` binary with `args`, asserts that it succeeded (naming its stderr)
/// and returns its stdout.
pub fn pinpoint_stdout(args: &[&str]) -> String {
    let out = pinpoint(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The lighthouse recordings of `../shared/data` when `marker` (a file below that folder)
/// is there; `None`, with the skip recorded for `test`, when it is absent (a fresh clone
/// has no `../shared/data`).
pub fn lighthouse_data(marker: &str, test: &str) -> Option<PathBuf> {
    shared_data("lighthouse", marker, test)
}

/// The folder `folder` of `../shared/data` when `marker` (a file below it) is there;
/// `None`, with the skip recorded for `test`, when it is absent.
pub fn shared_data(folder: &str, marker: &str, test: &str) -> Option<PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data")
        .join(folder);
    if dir.join(marker).is_file() {
        return Some(dir);
    }
    skip::record(
        test,
        &format!(
            "{} is absent (a fresh clone has no ../shared/data)",
            dir.join(marker).display()
        ),
    );
    None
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
        grasp::Mesh::parse_obj(&pinpoint::parts::test_block_obj(), "test block", 1.0).unwrap();
    let store = pinpoint::offline::compute_store(&mesh, 1, "analytic", 2, false).unwrap();
    let path = dir.join("test_block.ppc");
    pinpoint::atomic_file::write_atomically(&path, &store.to_bytes()).unwrap();
    path
}

/// Taught grasps in the grasp library file at `path` (0 while it does not exist).
pub fn library_count(path: &std::path::Path) -> usize {
    std::fs::read_to_string(path).map_or(0, |text| {
        serde_json::from_str::<serde_json::Value>(&text).unwrap()["grasps"]
            .as_array()
            .unwrap()
            .len()
    })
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

/// How long a test waits for an event before it fails: generous, so that a loaded machine
/// only makes a test slower, never makes it fail.
pub const EVENT_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(60);

/// Receives everything `inbox` gets for `window`, woken by its listener. Only for checking
/// that nothing arrives: a test that needs messages waits for them with [`collect_until`].
pub fn collect<T: Copy + core::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    inbox: &pinpoint::ipc::Inbox<T>,
    window: std::time::Duration,
) -> Vec<T> {
    let mut out = Vec::new();
    let deadline = std::time::Instant::now() + window;
    receive_until(inbox, deadline, &mut out, |_| false);
    out
}

/// Everything `inbox` holds now, without waiting.
pub fn drain<T: Copy + core::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    inbox: &pinpoint::ipc::Inbox<T>,
) -> Vec<T> {
    let mut out = Vec::new();
    while let Some(v) = inbox.receive().unwrap() {
        out.push(v);
    }
    out
}

/// Receives from `inbox` until `done` says the messages so far are enough; panics naming
/// `what` after [`EVENT_TIMEOUT`].
pub fn collect_until<T: Copy + core::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    inbox: &pinpoint::ipc::Inbox<T>,
    what: &str,
    done: impl FnMut(&[T]) -> bool,
) -> Vec<T> {
    let mut out = Vec::new();
    let deadline = std::time::Instant::now() + EVENT_TIMEOUT;
    assert!(
        receive_until(inbox, deadline, &mut out, done),
        "{what}: not within {EVENT_TIMEOUT:?} ({} messages received)",
        out.len()
    );
    out
}

/// Receives into `out` until `done` or `deadline`; returns whether `done` said so.
fn receive_until<T: Copy + core::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    inbox: &pinpoint::ipc::Inbox<T>,
    deadline: std::time::Instant,
    out: &mut Vec<T>,
    mut done: impl FnMut(&[T]) -> bool,
) -> bool {
    loop {
        while let Some(v) = inbox.receive().unwrap() {
            out.push(v);
            if done(out) {
                return true;
            }
        }
        let now = std::time::Instant::now();
        if now >= deadline {
            return false;
        }
        let _ = inbox.listener.timed_wait(
            |_| {},
            (deadline - now).min(std::time::Duration::from_millis(20)),
        );
    }
}

/// Waits until `condition` holds, checking every 10 ms; panics naming `what` after
/// [`EVENT_TIMEOUT`].
pub fn wait_for(what: &str, condition: impl FnMut() -> bool) {
    wait_within(what, EVENT_TIMEOUT, condition);
}

/// Like [`wait_for`] with five times the limit, for a wait that includes a computation a
/// debug build runs slowly (the demo's candidate store).
pub fn wait_for_long(what: &str, condition: impl FnMut() -> bool) {
    wait_within(what, 5 * EVENT_TIMEOUT, condition);
}

fn wait_within(what: &str, limit: std::time::Duration, mut condition: impl FnMut() -> bool) {
    let start = std::time::Instant::now();
    while !condition() {
        assert!(start.elapsed() < limit, "{what}: not within {limit:?}");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

/// Waits until a selector on `prefix` publishes previews (its services are open).
pub fn wait_for_selector(prefix: &str) {
    let names = pinpoint_ipc::ServiceNames::new(prefix);
    let node = pinpoint::ipc::node("selector-wait").unwrap();
    wait_for("a selector runs", || {
        pinpoint::ipc::publisher_count::<shm_types::GraspPreview>(&node, &names.preview).unwrap()
            > 0
    });
}

/// Mounts a 64 kB tmpfs on the existing folder `at` (a disk that fills up); false where
/// mounting is refused (no root, or a sandbox).
pub fn mount_small_tmpfs(at: &std::path::Path) -> bool {
    Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs"])
        .arg(at)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// The demo pen played into a pty at 120 Hz from a thread until [`Player::stop`].
pub struct Player {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<pinpoint::pen_player::PlayedPen>>,
}

impl Player {
    /// Starts playing the demo path into `pty` (angle noise 0.1 mrad).
    pub fn start(pty: std::sync::Arc<drivers::Pty>) -> Self {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let thread = {
            let stop = stop.clone();
            let path = pinpoint::pen_player::demo_path(&pinpoint::cell::Cell::demo(), false);
            std::thread::spawn(move || {
                pinpoint::pen_player::play_pen_while(&pty, &path, 120.0, 1e-4, |_| {
                    !stop.load(std::sync::atomic::Ordering::Relaxed)
                })
                .unwrap()
            })
        };
        Self {
            stop,
            thread: Some(thread),
        }
    }

    /// Stops playing; returns what was written.
    pub fn stop(mut self) -> pinpoint::pen_player::PlayedPen {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        self.thread.take().unwrap().join().unwrap()
    }
}

impl Drop for Player {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}
