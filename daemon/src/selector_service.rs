//! The selector process's service loop: it sleeps on a WaitSet until a pen sample, object
//! pose or command arrives (or a one-second tick), answers every pen sample with a preview,
//! and turns a commit into a taught grasp stored in the library and published. The
//! re-scoring itself is [`crate::selector`].

use crate::ipc::{self, Inbox, Outbox};
use crate::library::{LibraryFile, TaughtEntry};
use crate::selector::Selector;
use anyhow::{anyhow, Context, Result};
use drivers::monotonic_ns;
use iceoryx2::prelude::*;
use pinpoint_ipc::ServiceNames;
use shm_types::{
    Command, CommandKind, CommitStatus, GraspPreview, ObjectPose, PenSample, TaughtGrasp,
};
use std::time::Duration;

struct Ports {
    pen: Inbox<PenSample>,
    pose: Inbox<ObjectPose>,
    command: Inbox<Command>,
    preview: Outbox<GraspPreview>,
    taught: Outbox<TaughtGrasp>,
}

/// Serves the services of `prefix` with `selector` until SIGINT/SIGTERM, appending
/// commits to `library`.
pub(crate) fn serve(prefix: &str, mut selector: Selector, library: &LibraryFile) -> Result<()> {
    let names = ServiceNames::new(prefix);
    let node = ipc::node("pinpoint-selector")?;
    // Dead peers' resources are swept on a thread of its own, never between two samples.
    let _janitor = ipc::Janitor::spawn("pinpoint-selector", Duration::from_secs(1))?;
    let ports = Ports {
        pen: Inbox::open(&node, &names.pen)?,
        pose: Inbox::open(&node, &names.object_pose)?,
        command: Inbox::open(&node, &names.command)?,
        preview: Outbox::open(&node, &names.preview)?,
        taught: Outbox::open(&node, &names.taught)?,
    };
    let waitset = WaitSetBuilder::new()
        .create::<ipc::Ipc>()
        .map_err(|e| anyhow!("waitset: {e:?}"))?;
    let pen_guard = waitset
        .attach_notification(&ports.pen.listener)
        .map_err(|e| anyhow!("attach: {e:?}"))?;
    let pose_guard = waitset
        .attach_notification(&ports.pose.listener)
        .map_err(|e| anyhow!("attach: {e:?}"))?;
    let command_guard = waitset
        .attach_notification(&ports.command.listener)
        .map_err(|e| anyhow!("attach: {e:?}"))?;
    let tick_guard = waitset
        .attach_interval(Duration::from_secs(1))
        .map_err(|e| anyhow!("attach: {e:?}"))?;

    let mut preview = GraspPreview::default();
    let mut handle = |id: WaitSetAttachmentId<ipc::Ipc>| -> Result<bool> {
        let tick = id.has_event_from(&tick_guard);
        if tick || id.has_event_from(&pose_guard) {
            ports.pose.clear_events();
            while let Some(pose) = ports.pose.receive()? {
                selector.on_object_pose(&pose);
            }
        }
        if tick || id.has_event_from(&pen_guard) {
            ports.pen.clear_events();
            while let Some(sample) = ports.pen.receive()? {
                if selector.on_pen_sample(&sample, monotonic_ns(), &mut preview) {
                    preview.t_publish_ns = monotonic_ns();
                    ports.preview.send(&preview)?;
                }
            }
        }
        if tick || id.has_event_from(&command_guard) {
            ports.command.clear_events();
            while let Some(command) = ports.command.receive()? {
                handle_command(&command, &mut selector, library, &ports.taught);
            }
        }
        Ok(false)
    };
    crate::wait_loop::serve_events(&waitset, &mut handle)?;
    tracing::info!("selector stopped");
    Ok(())
}

fn handle_command(
    command: &Command,
    selector: &mut Selector,
    library: &LibraryFile,
    taught_out: &Outbox<TaughtGrasp>,
) {
    match CommandKind::from_u32(command.kind) {
        Some(CommandKind::Commit) => {
            let Some(mut taught) = selector.commit(monotonic_ns()) else {
                tracing::warn!("commit refused: no grasp near the pen yet");
                let refusal = TaughtGrasp {
                    t_commit_ns: monotonic_ns(),
                    status: CommitStatus::NoGrasp as u32,
                    ..TaughtGrasp::default()
                };
                if let Err(e) = taught_out.send(&refusal) {
                    tracing::warn!("cannot publish the refusal: {e:#}");
                }
                return;
            };
            let entry = TaughtEntry::from_taught(&taught, crate::library::unix_time_s());
            match library
                .append(entry)
                .with_context(|| format!("commit to {}", library.path.display()))
            {
                Ok(index) => {
                    taught.library_index = index as u32;
                    tracing::info!(
                        "taught grasp {} stored in {}",
                        taught.library_index,
                        library.path.display()
                    );
                    if let Err(e) = taught_out.send(&taught) {
                        tracing::warn!("cannot publish taught grasp: {e:#}");
                    }
                }
                Err(e) => {
                    tracing::error!("{e:#}");
                    taught.status = CommitStatus::WriteFailed as u32;
                    if let Err(e) = taught_out.send(&taught) {
                        tracing::warn!("cannot publish the failed commit: {e:#}");
                    }
                }
            }
        }
        Some(CommandKind::Clear) => selector.clear(),
        Some(CommandKind::SelectAlternative) => {
            if !selector.select_alternative(command.argument as usize) {
                tracing::warn!("no alternative {}", command.argument);
            }
        }
        Some(CommandKind::NextAlternative) => {
            let n = selector.next_alternative();
            tracing::info!("a commit now stores grasp {n} of the preview (0 = best)");
        }
        None => tracing::warn!("unknown command kind {}", command.kind),
    }
}
