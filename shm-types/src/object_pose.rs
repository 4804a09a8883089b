//! `ObjectPose`: where a 6-D pose detector sees the part.

use iceoryx2::prelude::ZeroCopySend;

/// Pose of a part in the work-cell camera frame, from a 6-D pose detector.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("pinpoint::ObjectPose")]
pub struct ObjectPose {
    /// Layout version, [`crate::MESSAGE_VERSION`].
    pub version: u32,
    /// Part identifier (the candidate store's object id).
    pub object_id: u32,
    /// Detector's sample counter.
    pub seq: u64,
    /// Host time (ns) of the camera image the pose was detected in.
    pub t_ns: u64,
    /// Translation of `camera_from_object` (m, camera frame).
    pub position_in_camera: [f64; 3],
    /// Rotation of `camera_from_object`, unit quaternion `[x, y, z, w]`.
    pub quaternion_camera_from_object: [f64; 4],
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    const _: () = assert!(size_of::<ObjectPose>() == 80);
    const _: () = assert!(align_of::<ObjectPose>() == 8);

    #[test]
    fn offsets() {
        assert_eq!(offset_of!(ObjectPose, seq), 8);
        assert_eq!(offset_of!(ObjectPose, position_in_camera), 24);
        assert_eq!(offset_of!(ObjectPose, quaternion_camera_from_object), 48);
    }
}
