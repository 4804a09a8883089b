//! Kill and restart the selector while the driver runs, and the reverse: previews resume
//! without restarting the peer. Real processes, SIGKILL, stale iceoryx2 resources.

mod common;

use common::{bundled_store, collect, temp_dir, unique_prefix, Proc};
use drivers::serial::Pty;
use pinpoint::cell::Cell;
use pinpoint::cmd::demo::{demo_path, play_pen, wait_until_connected};
use pinpoint::ipc::{self, Inbox};
use shm_types::{GraspPreview, ServiceNames};
use std::sync::Arc;
use std::time::Duration;

#[test]
fn previews_resume_after_selector_and_driver_restarts() {
    let prefix = unique_prefix("restart");
    let dir = temp_dir("restart");
    let store = bundled_store(&dir);
    let store_arg = store.to_str().unwrap().to_string();
    let names = ServiceNames::new(&prefix);
    let node = ipc::node("restart-test").unwrap();
    let previews = Inbox::<GraspPreview>::open(&node, &names.preview).unwrap();
    let pty = Arc::new(Pty::open().unwrap());
    let serial = pty.slave_path().to_string_lossy().into_owned();

    let mut selector = Proc::start(&prefix, &["select", "--candidates", &store_arg]);
    let mut driver = Proc::start(&prefix, &["driver", "--serial", &serial]);
    wait_until_connected(&prefix, 1, 1).unwrap();
    let player = {
        let pty = pty.clone();
        let path = demo_path(&Cell::demo(), false);
        std::thread::spawn(move || play_pen(&pty, &path, 120.0, 14.0, 1e-4).unwrap())
    };

    let before = collect(&previews, Duration::from_millis(1500));
    assert!(
        before.len() > 100,
        "previews flow at first: {}",
        before.len()
    );

    // Selector crash: previews stop, the driver keeps running, a new selector takes over.
    let driver_pid = driver.pid();
    selector.kill_hard();
    let _ = collect(&previews, Duration::from_millis(300));
    let during = collect(&previews, Duration::from_millis(500));
    assert!(during.is_empty(), "no selector, no previews");
    let mut selector = Proc::start(&prefix, &["select", "--candidates", &store_arg]);
    let after_selector = collect(&previews, Duration::from_millis(2500));
    assert!(
        after_selector.len() > 100,
        "previews resume after the selector restart: {}",
        after_selector.len()
    );
    assert!(
        driver.is_running() && driver.pid() == driver_pid,
        "the driver was not restarted"
    );
    let last_pen_seq = before.last().unwrap().pen_seq;
    assert!(
        after_selector.iter().all(|p| p.pen_seq > last_pen_seq),
        "the running driver's numbering continues"
    );

    // Driver crash: the selector keeps running, a new driver on the same device takes over.
    let selector_pid = selector.pid();
    driver.kill_hard();
    let _ = collect(&previews, Duration::from_millis(300));
    let during = collect(&previews, Duration::from_millis(500));
    assert!(during.is_empty(), "no driver, no pen samples, no previews");
    let _driver = Proc::start(&prefix, &["driver", "--serial", &serial]);
    let after_driver = collect(&previews, Duration::from_millis(2500));
    assert!(
        after_driver.len() > 100,
        "previews resume after the driver restart: {}",
        after_driver.len()
    );
    assert!(
        selector.is_running() && selector.pid() == selector_pid,
        "the selector was not restarted"
    );
    assert!(after_driver.iter().any(|p| p.best.ugm > 0.5));
    player.join().unwrap();
}
