//! Sending operator commands to the running selector (`pinpoint commit`, the view's
//! buttons): a publisher on the `command` service and a subscriber on `taught` for the
//! selector's answer to a commit.

use crate::ipc::{self, Inbox, Outbox};
use anyhow::Result;
use drivers::monotonic_ns;
use iceoryx2::prelude::*;
use pinpoint_ipc::ServiceNames;
use shm_types::{Command, CommandKind, TaughtGrasp, MESSAGE_VERSION};
use std::time::Duration;

/// A command sender of one thread.
pub(crate) struct CommandClient {
    node: Node<ipc::Ipc>,
    names: ServiceNames,
    commands: Outbox<Command>,
    taught: Inbox<TaughtGrasp>,
    seq: u64,
}

impl CommandClient {
    /// Opens the services of `prefix` on a node named `node_name`.
    pub(crate) fn open(prefix: &str, node_name: &str) -> Result<Self> {
        let names = ServiceNames::new(prefix);
        let node = ipc::node(node_name)?;
        let taught = Inbox::<TaughtGrasp>::open(&node, &names.taught)?;
        let commands = Outbox::<Command>::open(&node, &names.command)?;
        Ok(Self {
            node,
            names,
            commands,
            taught,
            seq: 0,
        })
    }

    /// Whether a selector subscribes to the commands.
    pub(crate) fn selector_listening(&self) -> Result<bool> {
        Ok(ipc::subscriber_count::<Command>(&self.node, &self.names.command)? > 0)
    }

    /// The `command` service's name (for messages).
    pub(crate) fn service(&self) -> &str {
        &self.names.command
    }

    /// Sends `kind` with `argument`.
    pub(crate) fn send(&mut self, kind: CommandKind, argument: u32) -> Result<()> {
        self.commands.send(&Command {
            version: MESSAGE_VERSION,
            kind: kind as u32,
            seq: self.seq,
            t_ns: monotonic_ns(),
            argument,
            _reserved: 0,
        })?;
        self.seq += 1;
        Ok(())
    }

    /// Sends a commit and waits up to `timeout` for the selector's answer (stored, or
    /// refused with its status); `None` when none came. Answers to earlier commits still
    /// queued are skipped.
    pub(crate) fn commit(&mut self, timeout: Duration) -> Result<Option<TaughtGrasp>> {
        let t_ns = monotonic_ns();
        self.send(CommandKind::Commit, 0)?;
        let deadline = t_ns + timeout.as_nanos() as u64;
        loop {
            if let Some(grasp) = self.taught.receive()? {
                if grasp.t_commit_ns >= t_ns {
                    return Ok(Some(grasp));
                }
                continue;
            }
            let now = monotonic_ns();
            if now >= deadline {
                return Ok(None);
            }
            let _ = self
                .taught
                .listener
                .timed_wait(|_| {}, Duration::from_nanos(deadline - now));
        }
    }
}
