//! `pinpoint hop-echo` (hidden): the peer of the demo's hop measurement; echoes pings to
//! pongs under the prefix until SIGINT/SIGTERM ([`pinpoint_ipc::hop::echo`]).

use anyhow::Result;

/// Runs the echo until SIGINT/SIGTERM.
pub(crate) fn run(prefix: &str) -> Result<()> {
    let node = crate::ipc::node("pinpoint-hop-echo")?;
    crate::ipc::hop::echo(&node, prefix, drivers::monotonic_ns)?;
    Ok(())
}
