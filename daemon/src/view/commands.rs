//! The view's operator commands: a thread with its own node ([`CommandClient`]) takes
//! requests from the connections one at a time and answers each with an HTTP status and a
//! JSON body (a commit waits for the selector's answer).

use crate::command_client::CommandClient;
use crate::message_json::grasp_json;
use anyhow::Result;
use serde_json::{json, Value};
use shm_types::{CommandKind, CommitStatus};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::time::Duration;

/// How long a commit waits for the selector's answer.
const COMMIT_TIMEOUT: Duration = Duration::from_secs(2);
/// Requests queued for the command thread; more wait in their connection.
const QUEUE: usize = 8;

type Answer = (u16, Value);

/// The connections' handle on the command thread.
#[derive(Clone)]
pub(crate) struct CommandRequests {
    queue: SyncSender<(CommandKind, SyncSender<Answer>)>,
}

impl CommandRequests {
    /// Runs `kind` on the command thread; its HTTP status and JSON answer.
    pub(crate) fn run(&self, kind: CommandKind) -> Answer {
        let (reply, answer) = sync_channel(1);
        if self.queue.send((kind, reply)).is_err() {
            return (503, json!({"error": "the command thread has stopped"}));
        }
        answer
            .recv()
            .unwrap_or_else(|_| (503, json!({"error": "the command thread has stopped"})))
    }
}

/// Starts the command thread on `prefix`'s services.
pub(crate) fn start(prefix: &str) -> Result<CommandRequests> {
    let (queue, requests) = sync_channel(QUEUE);
    let prefix = prefix.to_string();
    let (ready_tx, ready) = sync_channel(1);
    std::thread::Builder::new()
        .name("view-commands".into())
        .spawn(
            move || match CommandClient::open(&prefix, "pinpoint-view-commands") {
                Ok(client) => {
                    let _ = ready_tx.send(Ok(()));
                    serve(client, requests);
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                }
            },
        )?;
    ready
        .recv()
        .map_err(|_| anyhow::anyhow!("the command thread stopped at its start"))??;
    Ok(CommandRequests { queue })
}

fn serve(mut client: CommandClient, requests: Receiver<(CommandKind, SyncSender<Answer>)>) {
    for (kind, reply) in requests {
        let answer = answer(&mut client, kind).unwrap_or_else(|e| {
            (
                500,
                json!({"command": kind.word(), "error": format!("{e:#}")}),
            )
        });
        let _ = reply.send(answer);
    }
}

fn answer(client: &mut CommandClient, kind: CommandKind) -> Result<Answer> {
    if !client.selector_listening()? {
        return Ok((
            503,
            json!({"command": kind.word(), "error": format!("no selector is listening on `{}`", client.service())}),
        ));
    }
    if kind == CommandKind::Commit {
        return commit(client);
    }
    client.send(kind, 0)?;
    Ok((200, json!({"command": kind.word(), "status": "sent"})))
}

fn commit(client: &mut CommandClient) -> Result<Answer> {
    let grasp = match client.commit(COMMIT_TIMEOUT)? {
        Some(grasp) => grasp,
        None => {
            return Ok((
                504,
                json!({"command": "commit", "error": "the selector did not answer within 2 s"}),
            ))
        }
    };
    Ok(match CommitStatus::from_u32(grasp.status) {
        Some(CommitStatus::Stored) => (
            200,
            json!({
                "command": "commit",
                "status": "stored",
                "library_index": grasp.library_index,
                "pen_seq": grasp.pen_seq,
                "guess_in_object": grasp.guess_in_object,
                "grasp": grasp_json(&grasp.grasp),
            }),
        ),
        Some(status) => (
            if status == CommitStatus::NoGrasp {
                409
            } else {
                500
            },
            json!({"command": "commit", "status": "refused", "error": status.describe()}),
        ),
        None => (
            500,
            json!({"command": "commit", "error": format!("unknown answer status {}", grasp.status)}),
        ),
    })
}
