//! `Grasp`: one grasp candidate as published in previews and taught grasps.

#[cfg(doc)]
use crate::gripper::Gripper;
use crate::gripper::NO_GRIPPER;
use iceoryx2::prelude::ZeroCopySend;

/// A grasp re-scored for one pen tip, in the object and in the robot frame.
///
/// The grasp frame has its z axis along the approach direction (the direction the gripper
/// moves towards the part) and, for a parallel jaw, its x axis along the jaw closing axis.
/// The pre-grasp pose (where the approach starts) and the retreat pose (where the gripper
/// goes back to after the grasp) have the grasp's orientation and lie behind it on the
/// approach axis, at the cell's approach and retreat distances.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("pinpoint::Grasp")]
pub struct Grasp {
    /// [`Gripper`] code ([`NO_GRIPPER`] in an empty slot).
    pub gripper: u32,
    /// Index of the synthetic view (`view_k`) the candidate came from.
    pub view: u32,
    /// Pixel `(u, v)` of the candidate in that view (px, OpenCV convention).
    pub pixel_uv: [f32; 2],
    /// Index of the candidate in the candidate store.
    pub candidate_index: u32,
    /// Which symmetric copy of the candidate this grasp is: 0 the candidate as stored,
    /// k > 0 the candidate moved by the part's k-th symmetry (the store's symmetry group,
    /// in the order `pinpoint precompute` reported it).
    pub symmetry_copy: u32,
    /// Contact point in the object frame (m).
    pub position_in_object: [f64; 3],
    /// Rotation `object_from_grasp`, unit quaternion `[x, y, z, w]`.
    pub quaternion_object_from_grasp: [f64; 4],
    /// Contact point in the robot base frame (m).
    pub position_in_robot: [f64; 3],
    /// Rotation `robot_from_grasp`, unit quaternion `[x, y, z, w]`.
    pub quaternion_robot_from_grasp: [f64; 4],
    /// Jaw opening (m); 0 for suction.
    pub width_m: f64,
    /// Predicted grasp quality Q(u), 0..1.
    pub quality: f64,
    /// Distance d(u, P) from the pen tip to the contact point (m).
    pub distance_m: f64,
    /// User Grasp Metric sqrt(Q · (1 − d/ε)), 0..1.
    pub ugm: f64,
    /// Pre-grasp position in the object frame (m): the contact moved back along the approach.
    pub pre_grasp_in_object: [f64; 3],
    /// Retreat position in the object frame (m).
    pub retreat_in_object: [f64; 3],
    /// Pre-grasp position in the robot base frame (m).
    pub pre_grasp_in_robot: [f64; 3],
    /// Retreat position in the robot base frame (m).
    pub retreat_in_robot: [f64; 3],
}

impl Grasp {
    /// The approach direction (unit vector, object frame): z axis of `object_from_grasp`.
    pub fn approach_in_object(&self) -> [f64; 3] {
        let [x, y, z, w] = self.quaternion_object_from_grasp;
        [
            2.0 * (x * z + w * y),
            2.0 * (y * z - w * x),
            1.0 - 2.0 * (x * x + y * y),
        ]
    }
}

impl Default for Grasp {
    fn default() -> Self {
        Self {
            gripper: NO_GRIPPER,
            view: 0,
            pixel_uv: [0.0; 2],
            candidate_index: 0,
            symmetry_copy: 0,
            position_in_object: [0.0; 3],
            quaternion_object_from_grasp: [0.0, 0.0, 0.0, 1.0],
            position_in_robot: [0.0; 3],
            quaternion_robot_from_grasp: [0.0, 0.0, 0.0, 1.0],
            width_m: 0.0,
            quality: 0.0,
            distance_m: 0.0,
            ugm: 0.0,
            pre_grasp_in_object: [0.0; 3],
            retreat_in_object: [0.0; 3],
            pre_grasp_in_robot: [0.0; 3],
            retreat_in_robot: [0.0; 3],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    const _: () = assert!(size_of::<Grasp>() == 264);
    const _: () = assert!(align_of::<Grasp>() == 8);

    #[test]
    fn offsets() {
        assert_eq!(offset_of!(Grasp, position_in_object), 24);
        assert_eq!(offset_of!(Grasp, quaternion_object_from_grasp), 48);
        assert_eq!(offset_of!(Grasp, position_in_robot), 80);
        assert_eq!(offset_of!(Grasp, quaternion_robot_from_grasp), 104);
        assert_eq!(offset_of!(Grasp, ugm), 160);
        assert_eq!(offset_of!(Grasp, pre_grasp_in_object), 168);
        assert_eq!(offset_of!(Grasp, retreat_in_robot), 240);
    }

    #[test]
    fn approach_is_z_axis_of_rotation() {
        let mut grasp = Grasp::default();
        assert_eq!(grasp.approach_in_object(), [0.0, 0.0, 1.0]);
        // 180° about x: z axis flips to −z.
        grasp.quaternion_object_from_grasp = [1.0, 0.0, 0.0, 0.0];
        let a = grasp.approach_in_object();
        assert!((a[2] + 1.0).abs() < 1e-12 && a[0].abs() < 1e-12 && a[1].abs() < 1e-12);
    }
}
