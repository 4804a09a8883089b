//! `pinpoint commit`: publishes a commit command and prints the taught grasp.

use crate::command_client::CommandClient;
use crate::message_json::grasp_json;
use anyhow::{bail, Result};
use serde_json::json;
use shm_types::CommitStatus;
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
    let mut client = CommandClient::open(prefix, "pinpoint-commit")?;
    if !client.selector_listening()? {
        bail!(
            "no selector is listening on `{}` (is `pinpoint select` running with --prefix {prefix}?)",
            client.service()
        );
    }
    let grasp = match client.commit(Duration::from_millis(args.timeout_ms))? {
        Some(grasp) => grasp,
        None => bail!(
            "the selector did not answer within {} ms (no grasp near the pen yet?)",
            args.timeout_ms
        ),
    };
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
    Ok(())
}
