//! Peer process of the `hop` benchmark: echoes every `PenSample` received on
//! `<prefix>/ping` to `<prefix>/pong`, stamping its receive time into `t_receive_ns`.

use anyhow::{Context, Result};
use drivers::monotonic_ns;
use pinpoint_ipc::{self as ipc, Inbox, Outbox};
use shm_types::PenSample;
use std::time::Duration;

fn main() -> Result<()> {
    let prefix = std::env::args().nth(1).context("usage: hop-peer PREFIX")?;
    let node = ipc::node("hop-peer")?;
    let ping = Inbox::<PenSample>::open(&node, &format!("{prefix}/ping"))?;
    let pong = Outbox::<PenSample>::open(&node, &format!("{prefix}/pong"))?;
    while !ipc::termination_requested(&node) {
        let _ = ping.listener.timed_wait(|_| {}, Duration::from_millis(100));
        while let Some(mut sample) = ping.receive()? {
            sample.t_receive_ns = monotonic_ns();
            pong.send(&sample)?;
        }
    }
    Ok(())
}
