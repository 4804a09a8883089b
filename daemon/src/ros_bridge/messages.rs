//! Pinpoint's messages as the bridge's ROS 2 messages: poses and transforms in the named
//! frames, stamps on the host's wall clock, and the JSON of `taught_info` and `health`.

use super::frames::FrameNames;
use crate::cell::Cell;
use crate::pen_window::StationWindows;
use base::frames::Pose as Isometry;
use bridge::{Pose, Time, TransformStamped};
use drivers::StationSet;
use serde_json::{json, Value};
use shm_types::{Grasp, GraspPreview, Gripper, ObjectPose, PenSample, PenStatus, MAX_ALTERNATIVES};

/// Maps `CLOCK_MONOTONIC` (the messages' times) to the wall clock, for ROS stamps.
#[derive(Debug, Clone, Copy)]
pub(super) struct Clock {
    unix_minus_monotonic_ns: i128,
}

impl Clock {
    /// The mapping now (refreshed once a second, so a wall-clock step shows within 1 s).
    pub(super) fn now() -> Self {
        let unix_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as i128);
        Self {
            unix_minus_monotonic_ns: unix_ns - i128::from(drivers::monotonic_ns()),
        }
    }

    /// The wall-clock stamp of monotonic time `t_ns`.
    pub(super) fn stamp(&self, t_ns: u64) -> Time {
        let unix_ns = (i128::from(t_ns) + self.unix_minus_monotonic_ns).max(0);
        Time::from_unix_ns(unix_ns as u64)
    }
}

fn pose_of(isometry: &Isometry) -> Pose {
    let t = isometry.translation.vector;
    let q = isometry.rotation.coords;
    Pose {
        position: [t.x, t.y, t.z],
        orientation: [q[0], q[1], q[2], q[3]],
    }
}

/// `tracker_from_pen` of a sample.
pub(super) fn pen_pose(sample: &PenSample) -> Pose {
    Pose {
        position: sample.position_in_tracker,
        orientation: sample.quaternion_tracker_from_pen,
    }
}

/// `tracker → pen` and `tracker → pen tip` (the pen's orientation at the tip) of a sample.
pub(super) fn pen_transforms<'a>(
    sample: &PenSample,
    stamp: Time,
    frames: &'a FrameNames,
) -> [TransformStamped<'a>; 2] {
    let header = bridge::Header {
        stamp,
        frame_id: &frames.tracker,
    };
    [
        TransformStamped {
            header,
            child_frame_id: &frames.pen,
            transform: pen_pose(sample),
        },
        TransformStamped {
            header,
            child_frame_id: &frames.tip,
            transform: Pose {
                position: sample.tip_in_tracker,
                orientation: sample.quaternion_tracker_from_pen,
            },
        },
    ]
}

/// `robot_from_grasp` of a grasp.
pub(super) fn robot_pose(grasp: &Grasp) -> Pose {
    Pose {
        position: grasp.position_in_robot,
        orientation: grasp.quaternion_robot_from_grasp,
    }
}

/// The alternatives of a preview in the robot frame (the first `alternatives_count` hold).
pub(super) fn alternatives(preview: &GraspPreview) -> [Pose; MAX_ALTERNATIVES] {
    preview.alternatives.map(|g| robot_pose(&g))
}

/// `camera_from_object` of an object pose message.
pub(super) fn camera_from_object(pose: &ObjectPose) -> Isometry {
    let [x, y, z, w] = pose.quaternion_camera_from_object;
    let rotation = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    let [tx, ty, tz] = pose.position_in_camera;
    Isometry::from_parts(nalgebra::Translation3::new(tx, ty, tz), rotation)
}

/// Transforms whose frame names the bridge owns.
pub(super) struct OwnedTransforms {
    items: Vec<(String, String, Pose, Time)>,
}

impl OwnedTransforms {
    /// The transforms, borrowing the names.
    pub(super) fn transforms(&self) -> Vec<TransformStamped<'_>> {
        self.items
            .iter()
            .map(|(parent, child, pose, stamp)| TransformStamped {
                header: bridge::Header {
                    stamp: *stamp,
                    frame_id: parent,
                },
                child_frame_id: child,
                transform: *pose,
            })
            .collect()
    }

    /// The first transform.
    pub(super) fn transform(&self) -> TransformStamped<'_> {
        self.transforms()[0]
    }
}

/// The cell's fixed frames: `robot → tracker`, `robot → camera` and every
/// `tracker → station_k`.
pub(super) fn static_transforms(
    cell: &Cell,
    stations: &StationSet,
    stamp: Time,
    frames: &FrameNames,
) -> OwnedTransforms {
    let mut items = vec![
        (
            frames.robot.clone(),
            frames.tracker.clone(),
            pose_of(&cell.robot_from_tracker),
            stamp,
        ),
        (
            frames.robot.clone(),
            frames.camera.clone(),
            pose_of(&cell.robot_from_camera),
            stamp,
        ),
    ];
    items.extend(stations.stations.iter().map(|s| {
        (
            frames.tracker.clone(),
            frames.station(s.id),
            pose_of(&s.tracker_from_station),
            stamp,
        )
    }));
    OwnedTransforms { items }
}

/// `robot → object` through the camera: `robot_from_camera · camera_from_object`.
pub(super) fn object_transform(
    cell: &Cell,
    camera_from_object: &Isometry,
    stamp: Time,
    frames: &FrameNames,
) -> OwnedTransforms {
    OwnedTransforms {
        items: vec![(
            frames.robot.clone(),
            frames.object.clone(),
            pose_of(&(cell.robot_from_camera * camera_from_object)),
            stamp,
        )],
    }
}

/// The `taught_info` JSON of a commit: the grasp's numbers, gripper and ids.
pub(super) fn taught_info(taught: &shm_types::TaughtGrasp) -> Value {
    let g = &taught.grasp;
    json!({
        "library_index": taught.library_index,
        "object_id": taught.object_id,
        "pen_seq": taught.pen_seq,
        "gripper": Gripper::from_code(g.gripper).map_or("unknown", Gripper::name),
        "quality": g.quality,
        "distance_m": g.distance_m,
        "ugm": g.ugm,
        "width_m": g.width_m,
        "candidate_index": g.candidate_index,
        "view": g.view,
        "position_in_object": g.position_in_object,
        "quaternion_object_from_grasp": g.quaternion_object_from_grasp,
        "guess_in_object": taught.guess_in_object,
    })
}

/// What the bridge counted, for `health`.
#[derive(Debug, Default)]
pub(super) struct Counters {
    /// Pen samples read in this window.
    pub pen_samples: u64,
    /// Previews read in this window.
    pub previews: u64,
    /// The last pen sample's status.
    pub pen_status: Option<PenStatus>,
    /// This window's pen samples per base station.
    pub stations: StationWindows,
    /// Commits published so far.
    pub taught: u64,
    /// zenoh messages put so far.
    pub messages_out: u64,
    /// Puts zenoh refused so far.
    pub put_errors: u64,
    /// Commands acted on so far.
    pub commands_sent: u64,
    /// Commands refused (no `--allow-commands`) so far.
    pub commands_refused: u64,
    /// Messages on `command` that were not a known command so far.
    pub commands_invalid: u64,
}

impl Counters {
    /// The `health` JSON of a window of `window_s` seconds.
    pub(super) fn health_json(
        &self,
        window_s: f64,
        object_pose_seq: Option<u64>,
        commands_allowed: bool,
    ) -> Value {
        let window_s = window_s.max(1e-3);
        json!({
            "pen": self.pen_status.map_or("no_samples", PenStatus::name),
            "pen_samples_per_s": self.pen_samples as f64 / window_s,
            "stations": self.stations.report(window_s),
            "previews_per_s": self.previews as f64 / window_s,
            "taught": self.taught,
            "messages_out": self.messages_out,
            "put_errors": self.put_errors,
            "commands_allowed": commands_allowed,
            "commands_sent": self.commands_sent,
            "commands_refused": self.commands_refused,
            "commands_invalid": self.commands_invalid,
            "object_pose_seq": object_pose_seq,
        })
    }

    /// Starts a new window of the per-second counts.
    pub(super) fn start_window(&mut self) {
        self.pen_samples = 0;
        self.previews = 0;
        self.stations.clear();
        // A window without samples reports no_samples.
        self.pen_status = None;
    }
}
