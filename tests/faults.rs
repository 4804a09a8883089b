//! Faults with real processes: the pen's serial device unplugged and plugged back, a viewer
//! killed and restarted, a stalled subscriber, and commits that cannot be written or are
//! cut short by SIGKILL. Nothing taught may be lost. Every wait is for an event (a status,
//! a count of messages, a log line, a file), so a loaded machine only makes these slower.

mod common;

use common::{
    bundled_store, collect_until, drain, exe, temp_dir, unique_prefix, wait_for, Player, Proc,
    EVENT_TIMEOUT,
};
use drivers::Pty;
use pinpoint::children::wait_until_connected;
use pinpoint::ipc::{self, Inbox};
use pinpoint::library::GraspLibrary;
use pinpoint_ipc::ServiceNames;
use shm_types::{GraspPreview, PenSample, PenStatus};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Good samples counted as "tracking" (about 0.7 s at 120 Hz).
const TRACKING: usize = 80;

fn ok_samples<'a>(samples: impl IntoIterator<Item = &'a PenSample>) -> usize {
    samples
        .into_iter()
        .filter(|s| s.status == PenStatus::Ok as u32)
        .count()
}

#[test]
fn driver_reconnects_when_the_serial_device_comes_back() {
    let prefix = unique_prefix("unplug");
    let dir = temp_dir("unplug");
    let store = bundled_store(&dir);
    let names = ServiceNames::new(&prefix);
    let node = ipc::node("unplug-test").unwrap();
    let pens = Inbox::<PenSample>::open(&node, &names.pen).unwrap();
    let link = dir.join("pen-serial");
    let plug = |pty: &Pty| {
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(pty.slave_path(), &link).unwrap();
    };
    let first = Arc::new(Pty::open().unwrap());
    plug(&first);
    let _selector = Proc::start(
        &prefix,
        &["select", "--candidates", store.to_str().unwrap()],
    );
    let mut driver = Proc::start(&prefix, &["driver", "--serial", link.to_str().unwrap()]);
    wait_until_connected(&prefix, 2, 0).unwrap();
    let player = Player::start(first.clone());
    let before = collect_until(&pens, "tracking before the unplug", |s| {
        ok_samples(s) >= TRACKING
    });
    player.stop();

    // Unplug: the pty disappears; the driver says so and keeps trying.
    drop(Arc::into_inner(first).expect("the player let go of the pty"));
    let during = collect_until(&pens, "a Disconnected status", |s| {
        s.last().unwrap().status == PenStatus::Disconnected as u32
    });
    assert!(driver.is_running());

    // Plug a new device in at the same path: tracking resumes without restarting the driver
    // (its reconnect backoff decides when; the pen plays until then).
    let second = Arc::new(Pty::open().unwrap());
    plug(&second);
    let player = Player::start(second.clone());
    let after = collect_until(&pens, "tracking resumed", |s| ok_samples(s) >= TRACKING);
    player.stop();
    assert!(driver.is_running());
    let last_before = before.last().unwrap().seq;
    assert!(
        during.iter().chain(&after).all(|s| s.seq > last_before),
        "same driver, numbering continues"
    );
}

/// Samples the driver publishes while a viewer stays stopped (2 s at 120 Hz; the viewer's
/// 64-deep queues are full after about 0.5 s).
const WHILE_STALLED: usize = 240;

#[test]
fn killed_viewer_and_stalled_subscriber_do_not_disturb_the_flow() {
    let prefix = unique_prefix("viewer");
    let dir = temp_dir("viewer");
    let store = bundled_store(&dir);
    let names = ServiceNames::new(&prefix);
    let node = ipc::node("viewer-test").unwrap();
    let previews = Inbox::<GraspPreview>::open(&node, &names.preview).unwrap();
    let pens = Inbox::<PenSample>::open(&node, &names.pen).unwrap();
    let pty = Arc::new(Pty::open().unwrap());
    let serial = pty.slave_path().to_string_lossy().into_owned();
    let _selector = Proc::start(
        &prefix,
        &["select", "--candidates", store.to_str().unwrap()],
    );
    let _driver = Proc::start(&prefix, &["driver", "--serial", &serial]);
    let spawn_watcher = || Proc {
        child: Command::new(exe())
            .args(["--prefix", &prefix, "watch", "--json"])
            .env("RUST_LOG", "warn")
            .stdout(Stdio::piped())
            .spawn()
            .unwrap(),
    };
    let mut watcher = spawn_watcher();
    wait_until_connected(&prefix, 3, 2).unwrap();
    let player = Player::start(pty.clone());
    let _ = collect_until(&previews, "previews flow", |p| p.len() >= TRACKING);

    // A stalled viewer (SIGSTOP) holds its queues full; the rest of the flow does not notice:
    // the driver keeps publishing and the selector answers every sample.
    let pid = nix::unistd::Pid::from_raw(watcher.pid());
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGSTOP).unwrap();
    let _ = drain(&pens);
    let _ = drain(&previews);
    // Both queues are read together (each holds 64): samples until enough arrived while the
    // viewer stalls, then previews until the last of them is answered.
    let (mut got_pens, mut answered) = (Vec::new(), std::collections::BTreeSet::new());
    wait_for("the preview of every sample while a viewer stalls", || {
        got_pens.extend(drain(&pens).iter().map(|s| s.seq));
        answered.extend(drain(&previews).iter().map(|p| p.pen_seq));
        got_pens.len() >= WHILE_STALLED && answered.last() >= got_pens.get(WHILE_STALLED - 1)
    });
    got_pens.truncate(WHILE_STALLED);
    let last = *got_pens.last().unwrap();
    assert!(
        got_pens.windows(2).all(|w| w[1] == w[0] + 1),
        "the driver numbered every sample while a viewer stalled"
    );
    let missing = got_pens.iter().filter(|s| !answered.contains(s)).count();
    assert!(
        missing <= 2,
        "the selector answered every sample while a viewer stalled ({missing} missing)"
    );

    // Kill the stalled viewer outright, start a new one: it prints previews.
    watcher.kill_hard();
    let mut watcher = spawn_watcher();
    let mut lines = BufReader::new(watcher.child.stdout.take().unwrap()).lines();
    let (line_tx, line_rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = line_tx.send(lines.next());
    });
    let first = line_rx
        .recv_timeout(EVENT_TIMEOUT)
        .expect("the new viewer prints a preview")
        .unwrap()
        .unwrap();
    let first: serde_json::Value = serde_json::from_str(&first).unwrap();
    assert!(first["pen_seq"].as_u64().unwrap() > last);
    watcher.kill_hard();
    player.stop();
}

/// Runs `pinpoint commit`, waiting up to `timeout_ms` for the answer; returns the library
/// index it reports.
fn commit(prefix: &str, timeout_ms: u64) -> Option<u64> {
    commit_answer(prefix, timeout_ms).ok()
}

/// Runs `pinpoint commit`; the library index it reports, or its error message.
fn commit_answer(prefix: &str, timeout_ms: u64) -> Result<u64, String> {
    let out = Command::new(exe())
        .args(["--prefix", prefix, "commit", "--timeout-ms"])
        .arg(timeout_ms.to_string())
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).into_owned());
    }
    serde_json::from_slice::<serde_json::Value>(&out.stdout)
        .ok()
        .and_then(|v| v["library_index"].as_u64())
        .ok_or_else(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

/// How long a commit that must land may take (ms).
const COMMIT_LANDS_MS: u64 = 30_000;

/// A selector whose standard error (at info level) is collected line by line.
struct Selector {
    proc: Proc,
    log: Arc<Mutex<Vec<String>>>,
}

impl Selector {
    fn start(prefix: &str, store: &Path, library: &Path) -> Self {
        let mut command = Command::new(exe());
        command
            .args(["--prefix", prefix, "select", "--candidates"])
            .arg(store)
            .arg("--library")
            .arg(library)
            .env("RUST_LOG", "info")
            .stderr(Stdio::piped());
        let mut proc = Proc {
            child: command.spawn().unwrap(),
        };
        let log = Arc::new(Mutex::new(Vec::new()));
        let stderr = BufReader::new(proc.child.stderr.take().unwrap());
        {
            let log = log.clone();
            std::thread::spawn(move || {
                for line in stderr.lines().map_while(Result::ok) {
                    log.lock().unwrap().push(line);
                }
            });
        }
        Self { proc, log }
    }

    /// Lines of its log that contain `text`.
    fn lines_with(&self, text: &str) -> usize {
        self.log
            .lock()
            .unwrap()
            .iter()
            .filter(|l| l.contains(text))
            .count()
    }

    /// The whole log so far.
    fn log(&self) -> String {
        self.log.lock().unwrap().join("\n")
    }
}

/// Waits until the selector of `prefix` publishes a preview with a grasp, so that a commit
/// has something to store.
fn wait_for_a_grasp(prefix: &str) {
    let names = ServiceNames::new(prefix);
    let node = ipc::node("faults-grasp-wait").unwrap();
    let previews = Inbox::<GraspPreview>::open(&node, &names.preview).unwrap();
    let _ = collect_until(&previews, "a preview with a grasp", |p| {
        p.last().unwrap().best.ugm > 0.0
    });
}

/// Starts a selector and a driver with the pen playing; returns once a grasp is previewed.
fn teaching(prefix: &str, store: &Path, library: &Path) -> (Selector, Proc, Player) {
    let pty = Arc::new(Pty::open().unwrap());
    let serial = pty.slave_path().to_string_lossy().into_owned();
    let selector = Selector::start(prefix, store, library);
    let driver = Proc::start(prefix, &["driver", "--serial", &serial]);
    wait_until_connected(prefix, 1, 0).unwrap();
    let player = Player::start(pty);
    wait_for_a_grasp(prefix);
    (selector, driver, player)
}

#[test]
fn commit_on_a_full_or_read_only_disk_fails_clearly_and_keeps_earlier_grasps() {
    const TEST: &str =
        "faults::commit_on_a_full_or_read_only_disk_fails_clearly_and_keeps_earlier_grasps";
    let prefix = unique_prefix("full");
    let dir = temp_dir("full");
    let store = bundled_store(&dir);
    let disk = dir.join("disk");
    std::fs::create_dir_all(&disk).unwrap();
    if !common::mount_small_tmpfs(&disk) {
        common::skip::record(
            TEST,
            "cannot mount a small tmpfs here (needs root): the full-disk case is not exercised",
        );
        return;
    }
    let library = disk.join("part.grasps.json");
    let (mut selector, _driver, player) = teaching(&prefix, &store, &library);
    assert_eq!(commit(&prefix, COMMIT_LANDS_MS), Some(0));
    assert_eq!(commit(&prefix, COMMIT_LANDS_MS), Some(1));
    // Fill the disk to the last byte.
    let _ = Command::new("dd")
        .args(["if=/dev/zero", "bs=1k", "count=1000"])
        .arg(format!("of={}", disk.join("filler").display()))
        .stderr(Stdio::null())
        .status();
    // The selector's log line says why.
    let refusals = || selector.lines_with("commit to ");
    // The selector answers at once that it could not store it.
    let answer = commit_answer(&prefix, COMMIT_LANDS_MS).unwrap_err();
    assert!(
        answer.contains("the library could not be written"),
        "a commit that cannot be written is answered as failed: {answer}"
    );
    wait_for("the selector's refusal on a full disk", || refusals() >= 1);
    let stored = GraspLibrary::load(&library).unwrap();
    assert_eq!(
        stored.grasps.len(),
        2,
        "earlier grasps intact on a full disk"
    );
    // Free the disk, make the folder immutable (read-only even for root): still refused.
    std::fs::remove_file(disk.join("filler")).unwrap();
    let immutable = Command::new("chattr")
        .arg("+i")
        .arg(&disk)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if immutable {
        let answer = commit_answer(&prefix, COMMIT_LANDS_MS).unwrap_err();
        assert!(answer.contains("could not be written"), "{answer}");
        wait_for("the selector's refusal on a read-only folder", || {
            refusals() >= 2
        });
        let _ = Command::new("chattr").arg("-i").arg(&disk).status();
        assert_eq!(
            GraspLibrary::load(&library).unwrap().grasps.len(),
            2,
            "earlier grasps intact on a read-only disk"
        );
    } else {
        common::skip::record(TEST, "chattr +i is refused here (tmpfs without the immutable flag, or no privilege): the read-only case is not exercised");
    }
    // Space again: the next commit lands as grasp 2.
    assert_eq!(commit(&prefix, COMMIT_LANDS_MS), Some(2));
    let log = selector.log();
    assert!(
        log.contains("No space left on device"),
        "the selector says why: {log}"
    );
    selector.proc.terminate();
    player.stop();
    let _ = Command::new("umount").arg(&disk).status();
}

/// The temporary file the selector `pid` writes a commit into before renaming it over
/// `library` (`atomic_file`'s naming).
fn commit_temp_file(library: &Path, pid: i32) -> PathBuf {
    let mut name = library.file_name().unwrap().to_os_string();
    name.push(format!(".tmp-{pid}"));
    library.with_file_name(name)
}

/// Kills `selector` with SIGKILL while it is between writing a commit's temporary file and
/// renaming it: the process is stopped (SIGSTOP) as soon as the file appears, and killed
/// only if the file is still there once it has stopped. Returns how many stops that took,
/// `None` if it did not happen within [`EVENT_TIMEOUT`].
fn kill_in_the_middle_of_a_commit(selector: &mut Proc, temp: &Path) -> Option<usize> {
    use nix::sys::signal::{kill, Signal};
    use nix::sys::wait::{waitpid, WaitPidFlag, WaitStatus};
    let pid = nix::unistd::Pid::from_raw(selector.pid());
    let start = Instant::now();
    let mut stops = 0;
    while start.elapsed() < EVENT_TIMEOUT {
        if !temp.exists() {
            std::hint::spin_loop();
            continue;
        }
        kill(pid, Signal::SIGSTOP).unwrap();
        stops += 1;
        match waitpid(pid, Some(WaitPidFlag::WUNTRACED)) {
            Ok(WaitStatus::Stopped(..)) => {}
            other => panic!("the selector did not stop: {other:?}"),
        }
        if temp.exists() {
            selector.kill_hard();
            return Some(stops);
        }
        kill(pid, Signal::SIGCONT).unwrap();
    }
    None
}

#[test]
fn selector_killed_during_commits_leaves_a_valid_library() {
    let prefix = unique_prefix("killcommit");
    let dir = temp_dir("killcommit");
    let store = bundled_store(&dir);
    let library = dir.join("part.grasps.json");
    let (mut selector, _driver, player) = teaching(&prefix, &store, &library);
    let acknowledged = Arc::new(AtomicU64::new(0));
    let stop = Arc::new(AtomicBool::new(false));
    let committer = {
        let (prefix, acknowledged, stop) = (prefix.clone(), acknowledged.clone(), stop.clone());
        std::thread::spawn(move || {
            while !stop.load(Ordering::SeqCst) {
                if let Some(i) = commit(&prefix, 10_000) {
                    acknowledged.fetch_max(i + 1, Ordering::SeqCst);
                }
            }
        })
    };
    wait_for("three commits acknowledged", || {
        acknowledged.load(Ordering::SeqCst) >= 3
    });
    let temp = commit_temp_file(&library, selector.proc.pid());
    let stops = kill_in_the_middle_of_a_commit(&mut selector.proc, &temp)
        .expect("the selector was never caught between writing and renaming a commit");
    eprintln!("killed between write and rename after {stops} stop(s)");
    stop.store(true, Ordering::SeqCst);
    committer.join().unwrap();
    let acked = acknowledged.load(Ordering::SeqCst);
    let stored = GraspLibrary::load(&library).expect("the library parses after SIGKILL");
    assert!(
        stored.grasps.len() as u64 >= acked,
        "{} stored, {acked} acknowledged",
        stored.grasps.len()
    );
    // Every stored entry is whole.
    assert!(stored
        .grasps
        .iter()
        .all(|g| g.quality > 0.0 && g.position_in_object[2] > 0.03));
    // A restarted selector continues the same library.
    let _again = Selector::start(&prefix, &store, &library);
    wait_for_a_grasp(&prefix);
    let next = commit(&prefix, COMMIT_LANDS_MS).expect("commit after restart");
    assert_eq!(next, stored.grasps.len() as u64);
    player.stop();
}

#[test]
fn two_selectors_sharing_a_library_keep_every_grasp() {
    // Two teaching set-ups on different prefixes write one library: commits X, Y, X are
    // stored as grasps 0, 1, 2 (each append re-reads the library under its lock).
    let dir = temp_dir("twolib");
    let store = bundled_store(&dir);
    let library = dir.join("shared.grasps.json");
    let (x, y) = (unique_prefix("twolib-x"), unique_prefix("twolib-y"));
    let (_selector_x, _driver_x, player_x) = teaching(&x, &store, &library);
    let (_selector_y, _driver_y, player_y) = teaching(&y, &store, &library);
    assert_eq!(commit(&x, COMMIT_LANDS_MS), Some(0));
    assert_eq!(commit(&y, COMMIT_LANDS_MS), Some(1));
    assert_eq!(commit(&x, COMMIT_LANDS_MS), Some(2));
    let stored = GraspLibrary::load(&library).unwrap();
    assert_eq!(
        stored.grasps.len(),
        3,
        "every acknowledged grasp is in the library"
    );
    player_x.stop();
    player_y.stop();
}

#[test]
fn shared_memory_is_owner_only() {
    use std::os::unix::fs::PermissionsExt;
    let prefix = unique_prefix("perm");
    let dir = temp_dir("perm");
    let store = bundled_store(&dir);
    let _selector = Proc::start(
        &prefix,
        &["select", "--candidates", store.to_str().unwrap()],
    );
    common::wait_for_selector(&prefix);
    let mut checked = 0;
    for root in ["/dev/shm", "/tmp/iceoryx2/services", "/tmp/iceoryx2/nodes"] {
        let Ok(entries) = std::fs::read_dir(root) else {
            continue;
        };
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            // iceoryx2's 16-byte node-id counter is shared by all users by design.
            if !name.starts_with("iox2_") || name.ends_with(".global_mgmt") {
                continue;
            }
            let Ok(meta) = entry.metadata() else { continue };
            let mode = meta.permissions().mode() & 0o777;
            if meta.is_file() {
                assert_eq!(mode & 0o077, 0, "{root}/{name} has mode {mode:o}");
                checked += 1;
            }
        }
    }
    assert!(checked > 5, "only {checked} iceoryx2 files found");
}

/// `pinpoint soak` end to end, briefly: it runs its processes, injects faults and reports
/// previews by phase, the latency outside the fault windows and the samples the selectors
/// dropped for age (it once stopped at start, its selector refused a library path).
#[test]
fn a_short_soak_reports_previews_latency_and_the_samples_dropped_for_age() {
    let prefix = unique_prefix("soak");
    let out = common::pinpoint(&[
        "soak",
        "--prefix",
        &prefix,
        "--minutes",
        "0.3",
        "--fault-interval",
        "3",
        "--rate",
        "120",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    let phases = &report["phases"];
    let normal = &phases["normal"];
    let (emitted, previews) = (
        normal["sweeps_emitted"].as_u64().unwrap(),
        normal["previews"].as_u64().unwrap(),
    );
    // 18 s at 120 Hz, most of it without a fault: over a thousand sweeps, most previewed
    // (the test binaries are unoptimised: at higher rates their selector falls behind,
    // and what it takes too late is dropped for age).
    assert!(emitted > 1200 && previews * 2 > emitted, "{report}");
    let total = |field: &str| -> u64 {
        phases
            .as_object()
            .unwrap()
            .values()
            .map(|p| p[field].as_u64().unwrap())
            .sum()
    };
    assert!(total("faults") >= 2, "{report}");
    let outside = &report["latency_us_outside_faults"];
    assert_eq!(outside["previews"].as_u64(), Some(previews), "{report}");
    assert!(outside["p50"].as_f64().unwrap() > 0.0);
    let dropped = report["pen_samples_too_old"].as_u64().unwrap();
    assert!(dropped <= total("pen_samples"), "{report}");
}
