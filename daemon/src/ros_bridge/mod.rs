//! `pinpoint bridge`: the services on zenoh as standard ROS 2 messages in CDR, for a ROS 2
//! system behind `zenoh-bridge-ros2dds` or `rmw_zenoh`, on this machine or another. One
//! more subscriber on the services: it wakes on each preview (and every 20 ms), publishes
//! with zenoh's drop-on-congestion default, so neither the selector nor the driver ever
//! waits for it or for the network.
//!
//! Keys under `--key-prefix` (default `pinpoint`): `tf`, `tf_static` (`tf2_msgs/TFMessage`),
//! `pen`, `grasp`, `taught` (`geometry_msgs/PoseStamped`), `alternatives`
//! (`geometry_msgs/PoseArray`), `taught_info`, `health` (`std_msgs/String`, JSON) out;
//! `command` (`std_msgs/String`: `commit`, `clear`, `next`) in, acted on only with
//! `--allow-commands`.

mod frames;
mod messages;

pub(crate) use frames::FrameNames;

use crate::cell::Cell;
use crate::command_client::CommandClient;
use crate::ipc::{self, Inbox, PolledInbox};
use anyhow::{anyhow, Context, Result};
use bridge::session::SessionOptions;
use bridge::zenoh::Wait;
use bridge::{ros2, CdrReader, CdrWriter};
use drivers::{monotonic_ns, StationSet};
use iceoryx2::prelude::*;
use messages::{Clock, Counters};
use pinpoint_ipc::ServiceNames;
use shm_types::{
    CommandKind, CommitStatus, GraspPreview, ObjectPose, PenSample, PenStatus, TaughtGrasp,
};
use std::time::Duration;

/// What the bridge publishes and where.
pub(crate) struct BridgeSetup {
    /// The zenoh session's endpoints and configuration.
    pub session: SessionOptions,
    /// Prefix of the zenoh keys (`pinpoint` → `pinpoint/grasp`).
    pub key_prefix: String,
    /// Act on `command` messages (else refuse and count them).
    pub allow_commands: bool,
    /// The frame names.
    pub frames: FrameNames,
    /// The cell: `robot_from_tracker`, `robot_from_camera`, the default object pose.
    pub cell: Cell,
    /// The base stations (for `tf_static`).
    pub stations: StationSet,
    /// Most pen poses per second on `pen` and `tf` (0: every sample).
    pub pen_hz: f64,
}

/// Period of the bridge's tick: commands are read and the pen decimated at this rate.
const TICK: Duration = Duration::from_millis(20);

type Publisher = bridge::zenoh::pubsub::Publisher<'static>;

struct Keys {
    tf: Publisher,
    tf_static: Publisher,
    pen: Publisher,
    grasp: Publisher,
    alternatives: Publisher,
    taught: Publisher,
    taught_info: Publisher,
    health: Publisher,
}

/// The zenoh key of topic `name` under `prefix` (the topic itself when the prefix is empty).
fn key(prefix: &str, name: &str) -> String {
    if prefix.is_empty() {
        name.to_string()
    } else {
        format!("{prefix}/{name}")
    }
}

fn declare(session: &bridge::zenoh::Session, prefix: &str, name: &str) -> Result<Publisher> {
    let key = key(prefix, name);
    session
        .declare_publisher(key.clone())
        .wait()
        .map_err(|e| anyhow!("cannot declare the zenoh publisher {key}: {e}"))
}

/// Puts `payload` on `publisher`; a failure is logged, never waited on.
fn put(publisher: &Publisher, payload: &[u8], counters: &mut Counters) {
    match publisher.put(payload.to_vec()).wait() {
        Ok(()) => counters.messages_out += 1,
        Err(e) => {
            counters.put_errors += 1;
            tracing::debug!("zenoh put on {}: {e}", publisher.key_expr());
        }
    }
}

/// Runs the bridge of `prefix`'s services until SIGINT/SIGTERM.
pub(crate) fn serve(prefix: &str, setup: &BridgeSetup) -> Result<()> {
    let session = bridge::session::open(&setup.session)?;
    let kp = setup.key_prefix.trim_end_matches('/');
    let keys = Keys {
        tf: declare(&session, kp, "tf")?,
        tf_static: declare(&session, kp, "tf_static")?,
        pen: declare(&session, kp, "pen")?,
        grasp: declare(&session, kp, "grasp")?,
        alternatives: declare(&session, kp, "alternatives")?,
        taught: declare(&session, kp, "taught")?,
        taught_info: declare(&session, kp, "taught_info")?,
        health: declare(&session, kp, "health")?,
    };
    let command_key = key(kp, "command");
    let commands_in = session
        .declare_subscriber(command_key.clone())
        .wait()
        .map_err(|e| anyhow!("cannot subscribe to {command_key} on zenoh: {e}"))?;

    let names = ServiceNames::new(prefix);
    let node = ipc::node("pinpoint-bridge")?;
    let previews = Inbox::<GraspPreview>::open(&node, &names.preview)?;
    let pens = PolledInbox::<PenSample>::open(&node, &names.pen)?;
    let taught = PolledInbox::<TaughtGrasp>::open(&node, &names.taught)?;
    let poses = PolledInbox::<ObjectPose>::open(&node, &names.object_pose)?;
    let mut commands_out = CommandClient::open(prefix, "pinpoint-bridge-commands")?;
    let waitset = WaitSetBuilder::new()
        .create::<ipc::Ipc>()
        .map_err(|e| anyhow!("waitset: {e:?}"))?;
    let preview_guard = waitset
        .attach_notification(&previews.listener)
        .map_err(|e| anyhow!("attach: {e:?}"))?;
    let _tick = waitset
        .attach_interval(TICK)
        .map_err(|e| anyhow!("attach: {e:?}"))?;
    tracing::info!(
        "bridge: services under `{prefix}/` on zenoh keys `{}`…, listening on {}; commands {}",
        key(kp, ""),
        if setup.session.listen.is_empty() {
            bridge::session::DEFAULT_LISTEN.to_string()
        } else {
            setup.session.listen.join(" ")
        },
        if setup.allow_commands {
            "allowed"
        } else {
            "refused (--allow-commands allows them)"
        }
    );

    let mut cdr = CdrWriter::with_capacity(4096);
    let mut clock = Clock::now();
    let mut counters = Counters::default();
    let mut camera_from_object = setup.cell.default_camera_from_object;
    let mut object_pose_seq: Option<u64> = None;
    let pen_period_ns = if setup.pen_hz > 0.0 {
        (1e9 / setup.pen_hz) as u64
    } else {
        0
    };
    let mut last_pen_ns = 0u64;
    let mut last_second_ns = 0u64;
    let frames = &setup.frames;
    let mut handle = |id: WaitSetAttachmentId<ipc::Ipc>| -> Result<bool> {
        let now = monotonic_ns();
        if id.has_event_from(&preview_guard) {
            previews.clear_events();
        }
        while let Some(sample) = pens.receive()? {
            counters.pen_samples += 1;
            counters.pen_status = sample.pen_status();
            counters.stations.add(&sample);
            let due = sample.t_sample_ns.saturating_sub(last_pen_ns) >= pen_period_ns;
            if sample.pen_status() == Some(PenStatus::Ok) && due {
                last_pen_ns = sample.t_sample_ns;
                let stamp = clock.stamp(sample.t_sample_ns);
                let pose = messages::pen_pose(&sample);
                let header = ros2::Header {
                    stamp,
                    frame_id: &frames.tracker,
                };
                put(
                    &keys.pen,
                    ros2::pose_stamped(&mut cdr, &header, &pose),
                    &mut counters,
                );
                let tf = messages::pen_transforms(&sample, stamp, frames);
                put(&keys.tf, ros2::tf_message(&mut cdr, &tf), &mut counters);
            }
        }
        while let Some(preview) = previews.receive()? {
            counters.previews += 1;
            if preview.best.gripper == 0 {
                continue;
            }
            let header = ros2::Header {
                stamp: clock.stamp(preview.t_sample_ns),
                frame_id: &frames.robot,
            };
            let best = messages::robot_pose(&preview.best);
            put(
                &keys.grasp,
                ros2::pose_stamped(&mut cdr, &header, &best),
                &mut counters,
            );
            let alternatives = messages::alternatives(&preview);
            let n = preview
                .alternatives_count
                .min(shm_types::MAX_ALTERNATIVES as u32) as usize;
            put(
                &keys.alternatives,
                ros2::pose_array(&mut cdr, &header, &alternatives[..n]),
                &mut counters,
            );
        }
        while let Some(grasp) = taught.receive()? {
            if grasp.status != CommitStatus::Stored as u32 {
                continue;
            }
            counters.taught += 1;
            let header = ros2::Header {
                stamp: clock.stamp(grasp.t_commit_ns),
                frame_id: &frames.robot,
            };
            let pose = messages::robot_pose(&grasp.grasp);
            put(
                &keys.taught,
                ros2::pose_stamped(&mut cdr, &header, &pose),
                &mut counters,
            );
            let info = messages::taught_info(&grasp).to_string();
            put(
                &keys.taught_info,
                ros2::string(&mut cdr, &info),
                &mut counters,
            );
        }
        while let Some(pose) = poses.receive()? {
            camera_from_object = messages::camera_from_object(&pose);
            object_pose_seq = Some(pose.seq);
        }
        while let Ok(Some(sample)) = commands_in.try_recv() {
            let payload = sample.payload().to_bytes();
            let text = CdrReader::new(&payload).and_then(|mut r| r.string().map(str::to_string));
            let kind = match text
                .as_deref()
                .map(|word| (word, CommandKind::from_word(word)))
            {
                Ok((_, Some(kind))) => Some(kind),
                Ok((other, None)) => {
                    counters.commands_invalid += 1;
                    tracing::warn!(
                        "{command_key}: unknown command `{}`",
                        other.escape_default()
                    );
                    None
                }
                Err(e) => {
                    counters.commands_invalid += 1;
                    tracing::warn!("{command_key}: not a std_msgs/String: {e}");
                    None
                }
            };
            let Some(kind) = kind else { continue };
            if !setup.allow_commands {
                counters.commands_refused += 1;
                tracing::warn!("{command_key}: {kind:?} refused (start the bridge with --allow-commands to act on commands)");
                continue;
            }
            match commands_out.send(kind, 0) {
                Ok(()) => counters.commands_sent += 1,
                Err(e) => tracing::warn!("{command_key}: cannot send {kind:?}: {e:#}"),
            }
        }
        if now.saturating_sub(last_second_ns) >= 1_000_000_000 {
            clock = Clock::now();
            let stamp = clock.stamp(now);
            let statics = messages::static_transforms(&setup.cell, &setup.stations, stamp, frames);
            put(
                &keys.tf_static,
                ros2::tf_message(&mut cdr, &statics.transforms()),
                &mut counters,
            );
            let object =
                messages::object_transform(&setup.cell, &camera_from_object, stamp, frames);
            put(
                &keys.tf,
                ros2::tf_message(&mut cdr, &[object.transform()]),
                &mut counters,
            );
            let health = counters.health_json(
                now.saturating_sub(last_second_ns) as f64 / 1e9,
                object_pose_seq,
                setup.allow_commands,
            );
            put(
                &keys.health,
                ros2::string(&mut cdr, &health.to_string()),
                &mut counters,
            );
            counters.start_window();
            last_second_ns = now;
        }
        Ok(false)
    };
    crate::wait_loop::serve_events(&waitset, &mut handle).context("bridge")
}
