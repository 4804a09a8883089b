//! Faults with real processes: the pen's serial device unplugged and plugged back, a viewer
//! killed and restarted, a stalled subscriber, and commits that cannot be written or are
//! cut short by SIGKILL. Nothing taught may be lost.

mod common;

use common::{bundled_store, collect, exe, temp_dir, unique_prefix, Proc};
use drivers::serial::Pty;
use pinpoint::cell::Cell;
use pinpoint::cmd::demo::{demo_path, play_pen, wait_until_connected};
use pinpoint::ipc::{self, Inbox};
use pinpoint::library::GraspLibrary;
use shm_types::{GraspPreview, PenSample, PenStatus, ServiceNames};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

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
    let first = Pty::open().unwrap();
    plug(&first);
    let _selector = Proc::start(
        &prefix,
        &["select", "--candidates", store.to_str().unwrap()],
    );
    let mut driver = Proc::start(&prefix, &["driver", "--serial", link.to_str().unwrap()]);
    wait_until_connected(&prefix, 2, 0).unwrap();
    let path = demo_path(&Cell::demo(), false);
    let play = |pty: Pty| {
        std::thread::spawn(move || {
            play_pen(&pty, &path, 120.0, 1.0, 1e-4).unwrap();
            pty
        })
    };
    let player = play(first);
    let before = collect(&pens, Duration::from_millis(1200));
    let first = player.join().unwrap();
    assert!(
        before
            .iter()
            .filter(|s| s.status == PenStatus::Ok as u32)
            .count()
            > 80,
        "tracking before the unplug"
    );

    // Unplug: the pty disappears; the driver says so and keeps trying.
    drop(first);
    let during = collect(&pens, Duration::from_millis(800));
    assert!(
        during
            .iter()
            .any(|s| s.status == PenStatus::Disconnected as u32),
        "a Disconnected status was published"
    );
    assert!(driver.is_running());

    // Plug a new device in at the same path: tracking resumes without restarting the driver.
    let second = Pty::open().unwrap();
    plug(&second);
    std::thread::sleep(Duration::from_millis(2500)); // the reconnect backoff is at most 2 s
    let player = play(second);
    let after = collect(&pens, Duration::from_millis(1200));
    drop(player.join().unwrap());
    let ok = after
        .iter()
        .filter(|s| s.status == PenStatus::Ok as u32)
        .count();
    assert!(ok > 80, "tracking resumed: {ok} good samples");
    assert!(driver.is_running());
    let last_before = before.last().unwrap().seq;
    assert!(
        after.iter().all(|s| s.seq > last_before),
        "same driver, numbering continues"
    );
}

#[test]
fn killed_viewer_and_stalled_subscriber_do_not_disturb_the_flow() {
    let prefix = unique_prefix("viewer");
    let dir = temp_dir("viewer");
    let store = bundled_store(&dir);
    let names = ServiceNames::new(&prefix);
    let node = ipc::node("viewer-test").unwrap();
    let previews = Inbox::<GraspPreview>::open(&node, &names.preview).unwrap();
    let pens = Inbox::<PenSample>::open(&node, &names.pen).unwrap();
    let pty = std::sync::Arc::new(Pty::open().unwrap());
    let serial = pty.slave_path().to_string_lossy().into_owned();
    let _selector = Proc::start(
        &prefix,
        &["select", "--candidates", store.to_str().unwrap()],
    );
    let _driver = Proc::start(&prefix, &["driver", "--serial", &serial]);
    let spawn_watcher = || {
        Command::new(exe())
            .args(["--prefix", &prefix, "watch", "--json"])
            .env("RUST_LOG", "warn")
            .stdout(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let mut watcher = spawn_watcher();
    wait_until_connected(&prefix, 3, 2).unwrap();
    let player = {
        let pty = pty.clone();
        let path = demo_path(&Cell::demo(), false);
        std::thread::spawn(move || play_pen(&pty, &path, 120.0, 9.0, 1e-4).unwrap())
    };
    std::thread::sleep(Duration::from_millis(500));

    // A stalled viewer (SIGSTOP) holds its queues full; the rest of the flow does not notice.
    let pid = nix::unistd::Pid::from_raw(watcher.id() as i32);
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGSTOP).unwrap();
    let _ = collect(&previews, Duration::from_millis(100));
    let _ = collect(&pens, Duration::from_millis(10));
    let start = Instant::now();
    let (mut got_pens, mut got_previews) = (Vec::new(), Vec::new());
    while start.elapsed() < Duration::from_secs(2) {
        let _ = previews
            .listener
            .timed_wait(|_| {}, Duration::from_millis(10));
        while let Some(p) = pens.receive().unwrap() {
            got_pens.push(p.seq);
        }
        while let Some(p) = previews.receive().unwrap() {
            got_previews.push(p.pen_seq);
        }
    }
    while let Some(p) = pens.receive().unwrap() {
        got_pens.push(p.seq);
    }
    assert!(
        got_pens.len() > 200,
        "the driver kept its rate: {} samples in 2 s",
        got_pens.len()
    );
    let answered: std::collections::BTreeSet<u64> = got_previews.iter().copied().collect();
    let missing = got_pens.iter().filter(|s| !answered.contains(s)).count();
    assert!(
        missing <= 2,
        "the selector answered every sample while a viewer stalled ({missing} missing)"
    );

    // Kill the stalled viewer outright, start a new one: it prints previews.
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGKILL).unwrap();
    watcher.wait().unwrap();
    let mut watcher = spawn_watcher();
    let mut lines = BufReader::new(watcher.stdout.take().unwrap()).lines();
    let first: serde_json::Value = serde_json::from_str(&lines.next().unwrap().unwrap()).unwrap();
    assert!(first["pen_seq"].as_u64().unwrap() > *got_pens.last().unwrap());
    let _ = watcher.kill();
    let _ = watcher.wait();
    player.join().unwrap();
}

/// Runs `pinpoint commit`; returns the library index it reports.
fn commit(prefix: &str) -> Option<u64> {
    let out = Command::new(exe())
        .args(["--prefix", prefix, "commit", "--timeout-ms", "1500"])
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    if !out.status.success() {
        return None;
    }
    serde_json::from_slice::<serde_json::Value>(&out.stdout).ok()?["library_index"].as_u64()
}

/// Starts a selector with a pen playing; returns them with the pty kept alive.
fn teaching(
    prefix: &str,
    store: &Path,
    library: &Path,
) -> (Proc, Proc, std::thread::JoinHandle<()>) {
    let pty = Pty::open().unwrap();
    let serial = pty.slave_path().to_string_lossy().into_owned();
    let mut selector = Command::new(exe());
    selector
        .args([
            "--prefix",
            prefix,
            "select",
            "--candidates",
            store.to_str().unwrap(),
            "--library",
            library.to_str().unwrap(),
        ])
        .env("RUST_LOG", "info")
        .stderr(Stdio::piped());
    let selector = Proc {
        child: selector.spawn().unwrap(),
    };
    let driver = Proc::start(prefix, &["driver", "--serial", &serial]);
    wait_until_connected(prefix, 1, 0).unwrap();
    let path = demo_path(&Cell::demo(), false);
    let player = std::thread::spawn(move || {
        play_pen(&pty, &path, 120.0, 8.0, 1e-4).unwrap();
    });
    std::thread::sleep(Duration::from_millis(400));
    (selector, driver, player)
}

#[test]
fn commit_on_a_full_or_read_only_disk_fails_clearly_and_keeps_earlier_grasps() {
    let prefix = unique_prefix("full");
    let dir = temp_dir("full");
    let store = bundled_store(&dir);
    let disk = dir.join("disk");
    std::fs::create_dir_all(&disk).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs"])
        .arg(&disk)
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("skipped: cannot mount a small tmpfs here (needs root); the full-disk case is not exercised");
        return;
    }
    let library = disk.join("part.grasps.json");
    let (mut selector, _driver, player) = teaching(&prefix, &store, &library);
    assert_eq!(commit(&prefix), Some(0));
    assert_eq!(commit(&prefix), Some(1));
    // Fill the disk to the last byte.
    let _ = Command::new("dd")
        .args(["if=/dev/zero", "bs=1k", "count=1000"])
        .arg(format!("of={}", disk.join("filler").display()))
        .stderr(Stdio::null())
        .status();
    assert_eq!(
        commit(&prefix),
        None,
        "a commit that cannot be written is not acknowledged"
    );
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
        .status()
        .is_ok_and(|s| s.success());
    if immutable {
        assert_eq!(commit(&prefix), None);
        let _ = Command::new("chattr").arg("-i").arg(&disk).status();
        assert_eq!(
            GraspLibrary::load(&library).unwrap().grasps.len(),
            2,
            "earlier grasps intact on a read-only disk"
        );
    } else {
        eprintln!("note: chattr unavailable; the read-only case is not exercised");
    }
    // Space again: the next commit lands as grasp 2.
    assert_eq!(commit(&prefix), Some(2));
    selector.terminate();
    let mut log = String::new();
    std::io::Read::read_to_string(selector.child.stderr.as_mut().unwrap(), &mut log).unwrap();
    assert!(
        log.contains("No space left on device"),
        "the selector says why: {log}"
    );
    player.join().unwrap();
    let _ = Command::new("umount").arg(&disk).status();
}

#[test]
fn selector_killed_during_commits_leaves_a_valid_library() {
    let prefix = unique_prefix("killcommit");
    let dir = temp_dir("killcommit");
    let store = bundled_store(&dir);
    let library = dir.join("part.grasps.json");
    let (mut selector, _driver, player) = teaching(&prefix, &store, &library);
    let acknowledged = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let committer = {
        let (prefix, acknowledged) = (prefix.clone(), acknowledged.clone());
        std::thread::spawn(move || {
            while let Some(i) = commit(&prefix) {
                acknowledged.store(i + 1, std::sync::atomic::Ordering::SeqCst);
            }
        })
    };
    std::thread::sleep(Duration::from_millis(1500));
    selector.kill_hard();
    committer.join().unwrap();
    let acked = acknowledged.load(std::sync::atomic::Ordering::SeqCst);
    assert!(
        acked >= 3,
        "several commits landed before the kill: {acked}"
    );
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
    let mut again = Command::new(exe());
    again
        .args([
            "--prefix",
            &prefix,
            "select",
            "--candidates",
            store.to_str().unwrap(),
            "--library",
            library.to_str().unwrap(),
        ])
        .env("RUST_LOG", "warn");
    let _again = Proc {
        child: again.spawn().unwrap(),
    };
    std::thread::sleep(Duration::from_millis(800));
    let next = commit(&prefix).expect("commit after restart");
    assert_eq!(next, stored.grasps.len() as u64);
    player.join().unwrap();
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
    wait_until_connected_selector(&prefix);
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

fn wait_until_connected_selector(prefix: &str) {
    let names = ServiceNames::new(prefix);
    let node = ipc::node("perm-wait").unwrap();
    let start = Instant::now();
    while ipc::publisher_count::<GraspPreview>(&node, &names.preview).unwrap() == 0 {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "selector did not start"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}
