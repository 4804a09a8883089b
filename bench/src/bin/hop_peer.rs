//! Peer process of the `hop` benchmark: echoes every `PenSample` received on
//! `<prefix>/ping` to `<prefix>/pong`, stamping its receive time into `t_receive_ns`
//! ([`pinpoint_ipc::hop::echo`]).

use anyhow::{Context, Result};
use drivers::monotonic_ns;
use pinpoint_ipc as ipc;

fn main() -> Result<()> {
    let prefix = std::env::args().nth(1).context("usage: hop-peer PREFIX")?;
    let node = ipc::node("hop-peer")?;
    ipc::hop::echo(&node, &prefix, monotonic_ns)?;
    Ok(())
}
