//! `pinpoint select`: the selector process. Sleeps on a WaitSet until a pen sample, object
//! pose or command arrives; answers every pen sample with a preview.

use crate::cell::Cell;
use crate::ipc::{self, Inbox, Outbox};
use crate::library::{LibraryFile, TaughtEntry};
use crate::output_paths::{self, PathArg};
use crate::selector::Selector;
use anyhow::{anyhow, Context, Result};
use drivers::clock::monotonic_ns;
use grasp::store::CandidateStore;
use iceoryx2::prelude::*;
use pinpoint_ipc::ServiceNames;
use shm_types::{
    Command, CommandKind, CommitStatus, GraspPreview, Gripper, ObjectPose, PenSample, TaughtGrasp,
};
use std::path::PathBuf;
use std::time::Duration;

/// Arguments of `pinpoint select`.
#[derive(Debug, clap::Args)]
pub struct SelectArgs {
    /// The part's candidate store.
    #[arg(long, value_parser = crate::cli::existing_file)]
    pub candidates: PathBuf,
    /// Work-cell file (TOML, see `daemon/src/cell.rs`); the built-in demo cell without it.
    #[arg(long, value_parser = crate::cli::existing_file)]
    pub cell: Option<PathBuf>,
    /// Grasp library file taught grasps are appended to (default: beside the store, `.grasps.json`).
    #[arg(long)]
    pub library: Option<PathBuf>,
}

struct Ports {
    pen: Inbox<PenSample>,
    pose: Inbox<ObjectPose>,
    command: Inbox<Command>,
    preview: Outbox<GraspPreview>,
    taught: Outbox<TaughtGrasp>,
}

/// Runs the selector until SIGINT/SIGTERM.
pub fn run(prefix: &str, args: SelectArgs) -> Result<()> {
    let _only_selector = crate::prefix_lock::PrefixLock::acquire("selector", prefix)?;
    let store = CandidateStore::read(&args.candidates)?;
    let cell = match &args.cell {
        Some(path) => Cell::load(path)?,
        None => Cell::demo(),
    };
    cell.check_store(store.meta.object_id, store.meta.mesh_hash)
        .and_then(|()| cell.check_grippers(&store.candidates.gripper))
        .map_err(|e| anyhow!("{}: {e}", args.candidates.display()))?;
    let library_path = args
        .library
        .clone()
        .unwrap_or_else(|| args.candidates.with_extension("grasps.json"));
    let mut inputs = vec![PathArg::new("--candidates", &args.candidates)];
    inputs.extend(args.cell.as_deref().map(|p| PathArg::new("--cell", p)));
    output_paths::check(&inputs, &[PathArg::new("--library", &library_path)], &[])?;
    let (library, held) =
        LibraryFile::open(library_path, store.meta.object_id, store.meta.mesh_hash)?;
    tracing::info!(
        "{} candidates of part {}; library {} holds {} grasps",
        store.candidates.len(),
        store.meta.object_id,
        library.path.display(),
        held
    );
    let mut selector = Selector::new(store, cell);

    let names = ServiceNames::new(prefix);
    let node = ipc::node("pinpoint-selector")?;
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
    let mut failure: Option<anyhow::Error> = None;
    let mut handle = |id: WaitSetAttachmentId<ipc::Ipc>| -> Result<()> {
        let tick = id.has_event_from(&tick_guard);
        if tick {
            node.try_cleanup_dead_nodes();
        }
        if tick || id.has_event_from(&pose_guard) {
            ports.pose.clear_events();
            while let Some(pose) = ports.pose.receive()? {
                selector.on_object_pose(&pose);
            }
        }
        if tick || id.has_event_from(&pen_guard) {
            ports.pen.clear_events();
            while let Some(sample) = ports.pen.receive()? {
                selector.on_pen_sample(&sample, monotonic_ns(), &mut preview);
                preview.t_publish_ns = monotonic_ns();
                ports.preview.send(&preview)?;
            }
        }
        if tick || id.has_event_from(&command_guard) {
            ports.command.clear_events();
            while let Some(command) = ports.command.receive()? {
                handle_command(&command, &mut selector, &library, &ports.taught);
            }
        }
        Ok(())
    };
    let result = waitset.wait_and_process(|id| match handle(id) {
        Ok(()) => CallbackProgression::Continue,
        Err(e) => {
            failure = Some(e);
            CallbackProgression::Stop
        }
    });
    if let Some(e) = failure {
        return Err(e);
    }
    result.map_err(|e| anyhow!("waitset: {e:?}"))?;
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
            let g = &taught.grasp;
            let entry = TaughtEntry {
                t_commit_ns: taught.t_commit_ns,
                unix_time_s: std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map(|d| d.as_secs_f64())
                    .unwrap_or(0.0),
                gripper: Gripper::from_code(g.gripper)
                    .map_or("unknown", Gripper::name)
                    .to_string(),
                position_in_object: g.position_in_object,
                quaternion_object_from_grasp: g.quaternion_object_from_grasp,
                position_in_robot: g.position_in_robot,
                quaternion_robot_from_grasp: g.quaternion_robot_from_grasp,
                width_m: g.width_m,
                guess_in_object: taught.guess_in_object,
                quality: g.quality,
                distance_m: g.distance_m,
                ugm: g.ugm,
                view: g.view,
                pixel_uv: g.pixel_uv,
            };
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
        None => tracing::warn!("unknown command kind {}", command.kind),
    }
}
