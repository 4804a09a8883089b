//! Kill and restart the selector while the driver runs, and the reverse: previews resume
//! without restarting the peer. Real processes, SIGKILL, stale iceoryx2 resources. Every
//! wait is for an event (previews arriving), so a loaded machine only makes it slower.

mod common;

use common::{bundled_store, collect, collect_until, drain, temp_dir, unique_prefix, Player, Proc};
use drivers::monotonic_ns;
use drivers::Pty;
use pinpoint::children::wait_until_connected;
use pinpoint::ipc::{self, Inbox};
use pinpoint_ipc::ServiceNames;
use shm_types::GraspPreview;
use std::sync::Arc;
use std::time::Duration;

/// Previews a healthy pair answers before the test moves on (about 1 s at 120 Hz).
const FLOWING: usize = 100;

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
    let player = Player::start(pty.clone());

    let before = collect_until(&previews, "previews flow at first", |p| p.len() >= FLOWING);

    // Selector crash: previews stop, the driver keeps running, a new selector takes over.
    // The dead selector's last previews are already in the queue: after draining them,
    // nothing more can come.
    let driver_pid = driver.pid();
    selector.kill_hard();
    let _ = drain(&previews);
    let during = collect(&previews, Duration::from_millis(500));
    assert!(
        during.is_empty(),
        "no selector, no previews: {}",
        during.len()
    );
    let mut selector = Proc::start(&prefix, &["select", "--candidates", &store_arg]);
    let after_selector = collect_until(
        &previews,
        "previews resume after the selector restart",
        |p| p.len() >= FLOWING,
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
    // The selector may still answer samples the dead driver published, never a later one.
    let selector_pid = selector.pid();
    driver.kill_hard();
    let killed_ns = monotonic_ns();
    let during = collect(&previews, Duration::from_millis(500));
    assert!(
        during.iter().all(|p| p.t_pen_publish_ns < killed_ns),
        "no driver, no pen samples, no previews of them"
    );
    let _driver = Proc::start(&prefix, &["driver", "--serial", &serial]);
    let after_driver = collect_until(&previews, "previews resume after the driver restart", |p| {
        p.iter().filter(|p| p.t_pen_publish_ns > killed_ns).count() >= FLOWING
    });
    assert!(
        selector.is_running() && selector.pid() == selector_pid,
        "the selector was not restarted"
    );
    assert!(after_driver
        .iter()
        .any(|p| p.t_pen_publish_ns > killed_ns && p.best.ugm > 0.5));
    player.stop();
}
