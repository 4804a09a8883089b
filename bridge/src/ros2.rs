//! The standard ROS 2 messages the bridge publishes, written as CDR in the field order of
//! their `.msg` definitions (`builtin_interfaces/Time`, `std_msgs/Header`,
//! `std_msgs/String`, `geometry_msgs/Pose`, `PoseStamped`, `PoseArray`,
//! `TransformStamped`, `tf2_msgs/TFMessage`).

use crate::cdr::CdrWriter;

/// `builtin_interfaces/Time`: seconds and nanoseconds since the Unix epoch (host clock).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, 0..1e9.
    pub nanosec: u32,
}

impl Time {
    /// The time `unix_ns` nanoseconds after the epoch (saturating at `i32::MAX` seconds).
    pub fn from_unix_ns(unix_ns: u64) -> Self {
        Self {
            sec: (unix_ns / 1_000_000_000).min(i32::MAX as u64) as i32,
            nanosec: (unix_ns % 1_000_000_000) as u32,
        }
    }
}

/// `std_msgs/Header`: stamp and frame.
#[derive(Debug, Clone, Copy)]
pub struct Header<'a> {
    /// When the data was measured.
    pub stamp: Time,
    /// The frame the data is given in.
    pub frame_id: &'a str,
}

/// `geometry_msgs/Pose`: a position (m) and a unit quaternion `[x, y, z, w]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// `position` (m).
    pub position: [f64; 3],
    /// `orientation`, `[x, y, z, w]`.
    pub orientation: [f64; 4],
}

/// `geometry_msgs/TransformStamped`: `child_frame_id` in `header.frame_id`.
#[derive(Debug, Clone, Copy)]
pub struct TransformStamped<'a> {
    /// Stamp and parent frame.
    pub header: Header<'a>,
    /// The child frame.
    pub child_frame_id: &'a str,
    /// `parent_from_child`: translation (m) and rotation `[x, y, z, w]`.
    pub transform: Pose,
}

fn header(w: &mut CdrWriter, h: &Header<'_>) {
    w.i32(h.stamp.sec).u32(h.stamp.nanosec).string(h.frame_id);
}

fn pose(w: &mut CdrWriter, p: &Pose) {
    w.f64s(&p.position).f64s(&p.orientation);
}

/// Writes a `geometry_msgs/PoseStamped`.
pub fn pose_stamped<'w>(w: &'w mut CdrWriter, h: &Header<'_>, p: &Pose) -> &'w [u8] {
    w.begin();
    header(w, h);
    pose(w, p);
    w.bytes()
}

/// Writes a `geometry_msgs/PoseArray`.
pub fn pose_array<'w>(w: &'w mut CdrWriter, h: &Header<'_>, poses: &[Pose]) -> &'w [u8] {
    w.begin();
    header(w, h);
    w.u32(poses.len() as u32);
    poses.iter().for_each(|p| pose(w, p));
    w.bytes()
}

/// Writes a `tf2_msgs/TFMessage`.
pub fn tf_message<'w>(w: &'w mut CdrWriter, transforms: &[TransformStamped<'_>]) -> &'w [u8] {
    w.begin();
    w.u32(transforms.len() as u32);
    for t in transforms {
        header(w, &t.header);
        w.string(t.child_frame_id);
        // Transform: Vector3 translation, Quaternion rotation.
        pose(w, &t.transform);
    }
    w.bytes()
}

/// Writes a `std_msgs/String`.
pub fn string<'w>(w: &'w mut CdrWriter, data: &str) -> &'w [u8] {
    w.begin().string(data);
    w.bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PoseStamped laid out by hand from the CDR rules: header, stamp, frame id, padding to
    /// 8, seven float64.
    #[test]
    fn a_pose_stamped_has_the_rmw_layout() {
        let mut w = CdrWriter::default();
        let h = Header {
            stamp: Time::from_unix_ns(1_700_000_000_123_456_789),
            frame_id: "robot",
        };
        let p = Pose {
            position: [0.5, -0.25, 1.0],
            orientation: [0.0, 0.0, 0.0, 1.0],
        };
        let bytes = pose_stamped(&mut w, &h, &p).to_vec();
        let mut expected = vec![0u8, 1, 0, 0];
        expected.extend(1_700_000_000i32.to_le_bytes());
        expected.extend(123_456_789u32.to_le_bytes());
        expected.extend(6u32.to_le_bytes());
        expected.extend(b"robot\0");
        expected.extend([0u8; 6]); // body 18 → 24
        for v in [0.5, -0.25, 1.0, 0.0, 0.0, 0.0, 1.0f64] {
            expected.extend(v.to_le_bytes());
        }
        assert_eq!(bytes, expected);
        assert_eq!(bytes.len(), 4 + 24 + 56);
    }

    #[test]
    fn times_split_at_the_second() {
        assert_eq!(
            Time::from_unix_ns(2_000_000_001),
            Time { sec: 2, nanosec: 1 }
        );
    }

    #[test]
    fn a_tf_message_counts_its_transforms() {
        let mut w = CdrWriter::default();
        let t = TransformStamped {
            header: Header {
                stamp: Time::default(),
                frame_id: "tracker",
            },
            child_frame_id: "station_0",
            transform: Pose {
                position: [1.0, 2.0, 3.0],
                orientation: [0.0, 0.0, 0.0, 1.0],
            },
        };
        let bytes = tf_message(&mut w, &[t, t]).to_vec();
        assert_eq!(&bytes[4..8], &2u32.to_le_bytes());
        // Per transform: 8 stamp + 4+8 "tracker" + 4+10 "station_0" (+ pad) + 56.
        assert!(bytes.len() > 2 * (8 + 12 + 14 + 56));
    }
}
