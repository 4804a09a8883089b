//! The work cell: fixed frames between tracker, robot and camera, and the selector's knobs.
//!
//! The chain (DESIGN §2): `object_from_tracker = object_from_camera · camera_from_robot ·
//! robot_from_tracker`; a grasp goes to the robot as `robot_from_camera · camera_from_object`.

use drivers::geometry::Pose;
use grasp::ugm::DEFAULT_EPSILON_M;
use nalgebra::{Rotation3, Translation3, UnitQuaternion, Vector3};

/// Gripper code bits for `gripper_mask`: bit 1 suction, bit 2 parallel jaw.
pub const GRIPPER_MASK_SUCTION: u32 = 1 << 1;

/// A work cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// Part identifier the candidate store must carry.
    pub object_id: u32,
    /// Tracker (lighthouse world) frame in the robot base frame.
    pub robot_from_tracker: Pose,
    /// Work-cell camera in the robot base frame.
    pub robot_from_camera: Pose,
    /// Part in the camera frame until an `ObjectPose` arrives.
    pub default_camera_from_object: Pose,
    /// ε (m): radius of the largest graspable size.
    pub epsilon_m: f64,
    /// Allowed grippers (bit g for gripper code g).
    pub gripper_mask: u32,
}

impl Cell {
    /// The demo cell: tracker origin at the table centre (z up); the part lies there turned
    /// 20° about z; the robot base stands 0.55 m away on the tracker's +x axis facing the
    /// table; the camera looks straight down from 0.75 m.
    pub fn demo() -> Self {
        let tracker_from_object = Pose::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 20f64.to_radians()),
        );
        let tracker_from_robot = Pose::from_parts(
            Translation3::new(0.55, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), core::f64::consts::PI),
        );
        let camera_axes =
            Rotation3::from_basis_unchecked(&[Vector3::x(), -Vector3::y(), -Vector3::z()]);
        let tracker_from_camera = Pose::from_parts(
            Translation3::new(0.0, 0.0, 0.75),
            UnitQuaternion::from_rotation_matrix(&camera_axes),
        );
        let robot_from_tracker = tracker_from_robot.inverse();
        Self {
            object_id: 1,
            robot_from_tracker,
            robot_from_camera: robot_from_tracker * tracker_from_camera,
            default_camera_from_object: tracker_from_camera.inverse() * tracker_from_object,
            epsilon_m: DEFAULT_EPSILON_M,
            gripper_mask: GRIPPER_MASK_SUCTION,
        }
    }

    /// `tracker_from_object` for a given `camera_from_object`.
    pub fn tracker_from_object(&self, camera_from_object: &Pose) -> Pose {
        self.robot_from_tracker.inverse() * self.robot_from_camera * camera_from_object
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn demo_chain_puts_the_part_at_the_tracker_origin() {
        let cell = Cell::demo();
        let tracker_from_object = cell.tracker_from_object(&cell.default_camera_from_object);
        assert!(tracker_from_object.translation.vector.norm() < 1e-12);
        assert!((tracker_from_object.rotation.angle() - 20f64.to_radians()).abs() < 1e-12);
        // The robot sees the part 0.55 m in front of it.
        let p = cell.robot_from_camera * cell.default_camera_from_object * Point3::origin();
        assert!((p - Point3::new(0.55, 0.0, 0.0)).norm() < 1e-12);
    }
}
