//! `pinpoint commit`: publishes a commit command and prints the taught grasp.

use crate::ipc::{self, Inbox, Outbox};
use crate::message_json::grasp_json;
use anyhow::{bail, Result};
use drivers::monotonic_ns;
use pinpoint_ipc::ServiceNames;
use serde_json::json;
use shm_types::{Command, CommandKind, CommitStatus, TaughtGrasp, MESSAGE_VERSION};
use std::time::Duration;

/// Arguments of `pinpoint commit`.
#[derive(Debug, clap::Args)]
pub struct CommitArgs {
    /// How long to wait for the selector's answer (ms).
    #[arg(long, default_value_t = 2000, value_parser = crate::options::count(1, 3_600_000))]
    pub timeout_ms: u64,
}

/// Runs the subcommand.
pub(crate) fn run(prefix: &str, args: CommitArgs) -> Result<()> {
    let names = ServiceNames::new(prefix);
    let node = ipc::node("pinpoint-commit")?;
    let taught = Inbox::<TaughtGrasp>::open(&node, &names.taught)?;
    let commands = Outbox::<Command>::open(&node, &names.command)?;
    if ipc::subscriber_count::<Command>(&node, &names.command)? == 0 {
        bail!("no selector is listening on `{}` (is `pinpoint select` running with --prefix {prefix}?)", names.command);
    }
    let t_ns = monotonic_ns();
    commands.send(&Command {
        version: MESSAGE_VERSION,
        kind: CommandKind::Commit as u32,
        seq: 0,
        t_ns,
        argument: 0,
        _reserved: 0,
    })?;
    let deadline = t_ns + args.timeout_ms * 1_000_000;
    loop {
        if let Some(grasp) = taught.receive()? {
            match CommitStatus::from_u32(grasp.status) {
                Some(CommitStatus::Stored) => {}
                Some(status) => bail!("the selector refused the commit: {}", status.describe()),
                None => bail!("the selector answered with unknown status {}", grasp.status),
            }
            let out = json!({
                "library_index": grasp.library_index,
                "pen_seq": grasp.pen_seq,
                "guess_in_object": grasp.guess_in_object,
                "grasp": grasp_json(&grasp.grasp),
            });
            println!("{out}");
            return Ok(());
        }
        let now = monotonic_ns();
        if now >= deadline {
            bail!(
                "the selector did not answer within {} ms (no grasp near the pen yet?)",
                args.timeout_ms
            );
        }
        let _ = taught
            .listener
            .timed_wait(|_| {}, Duration::from_nanos(deadline - now));
    }
}
