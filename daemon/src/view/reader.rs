//! The view's reader of the services: every 20 ms (the display rate, 50 Hz) it takes what
//! arrived (pen samples, previews, taught grasps, object poses) without being woken by any
//! publisher, posts the newest preview, health once a second and each taught grasp on the
//! [`Board`]. The selector never waits for it: its subscriptions only overwrite their oldest
//! sample when it falls behind.

use super::board::Board;
use super::health::Health;
use crate::ipc::{self, PolledInbox};
use crate::library::TaughtEntry;
use crate::message_json::preview_json;
use anyhow::{anyhow, Result};
use drivers::monotonic_ns;
use iceoryx2::prelude::*;
use pinpoint_ipc::ServiceNames;
use serde_json::{json, Value};
use shm_types::{CommitStatus, GraspPreview, ObjectPose, PenSample, TaughtGrasp};
use std::time::Duration;

/// Period of the reader, and so the most previews a viewer gets per second (50).
pub(crate) const DISPLAY_PERIOD: Duration = Duration::from_millis(20);

/// The `taught` event of library entry `index`.
pub(crate) fn taught_event(index: usize, entry: &TaughtEntry) -> Value {
    let mut value = serde_json::to_value(entry).unwrap_or_else(|_| json!({}));
    value["type"] = json!("taught");
    value["library_index"] = json!(index);
    value
}

/// The object pose as the `object_pose` field of health: where the part is (camera frame).
fn object_pose_json(pose: &ObjectPose, t_now_ns: u64) -> Value {
    json!({
        "seq": pose.seq,
        "position_in_camera": pose.position_in_camera,
        "quaternion_camera_from_object": pose.quaternion_camera_from_object,
        "age_s": t_now_ns.saturating_sub(pose.t_ns) as f64 / 1e9,
    })
}

/// Reads the services of `prefix` into `board` until SIGINT/SIGTERM.
pub(crate) fn read_services(prefix: &str, board: &Board) -> Result<()> {
    let names = ServiceNames::new(prefix);
    let node = ipc::node("pinpoint-view")?;
    let previews = PolledInbox::<GraspPreview>::open(&node, &names.preview)?;
    let pens = PolledInbox::<PenSample>::open(&node, &names.pen)?;
    let taught = PolledInbox::<TaughtGrasp>::open(&node, &names.taught)?;
    let poses = PolledInbox::<ObjectPose>::open(&node, &names.object_pose)?;
    let waitset = WaitSetBuilder::new()
        .create::<ipc::Ipc>()
        .map_err(|e| anyhow!("waitset: {e:?}"))?;
    let _tick = waitset
        .attach_interval(DISPLAY_PERIOD)
        .map_err(|e| anyhow!("attach: {e:?}"))?;
    let mut health = Health::new(monotonic_ns());
    let mut received = 0u64;
    let mut object_pose: Option<ObjectPose> = None;
    let mut handle = |_id: WaitSetAttachmentId<ipc::Ipc>| -> Result<bool> {
        let now = monotonic_ns();
        while let Some(sample) = pens.receive()? {
            health.add_pen(&sample, now);
        }
        let mut newest = None;
        while let Some(preview) = previews.receive()? {
            health.add_preview(&preview);
            received += 1;
            newest = Some(preview);
        }
        if let Some(preview) = newest {
            let mut event = preview_json(&preview, now);
            event["type"] = json!("preview");
            event["previews_received"] = json!(received);
            board.post_preview(&event.to_string());
        }
        while let Some(grasp) = taught.receive()? {
            if grasp.status == CommitStatus::Stored as u32 {
                let entry = TaughtEntry::from_taught(&grasp, crate::library::unix_time_s());
                board.post_taught(&taught_event(grasp.library_index as usize, &entry).to_string());
            }
        }
        while let Some(pose) = poses.receive()? {
            object_pose = Some(pose);
        }
        if health.window_done(now) {
            let mut report = health.report(now);
            report["viewers"] = json!(board.viewers());
            report["object_pose"] = object_pose.map_or(Value::Null, |p| object_pose_json(&p, now));
            board.post_health(&report.to_string());
        }
        Ok(false)
    };
    crate::wait_loop::serve_events(&waitset, &mut handle)
}
