//! Rigid transforms with the project's naming (`a_from_b`), in f64 and metres.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

/// A rigid transform; a value named `a_from_b` maps coordinates in frame b to frame a.
pub type Pose = Isometry3<f64>;

/// Builds a pose from a translation (m) and a unit quaternion `[x, y, z, w]`.
pub fn pose_from_parts(translation: [f64; 3], quaternion_xyzw: [f64; 4]) -> Pose {
    let [x, y, z, w] = quaternion_xyzw;
    Isometry3::from_parts(
        Translation3::new(translation[0], translation[1], translation[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

/// Splits a pose into translation (m) and quaternion `[x, y, z, w]` with w ≥ 0.
pub fn pose_to_parts(pose: &Pose) -> ([f64; 3], [f64; 4]) {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    let sign = if q.w < 0.0 { -1.0 } else { 1.0 };
    (
        [t.x, t.y, t.z],
        [sign * q.i, sign * q.j, sign * q.k, sign * q.w],
    )
}

/// A pose that looks from `eye` towards `target` with its x axis forward and z axis as close
/// to `up` as possible (the Crazyflie base-station frame: x forward, y left, z up).
pub fn look_at_x_forward(eye: Point3<f64>, target: Point3<f64>, up: Vector3<f64>) -> Pose {
    let x = (target - eye).normalize();
    let y = up.cross(&x).normalize();
    let z = x.cross(&y);
    let rotation = nalgebra::Rotation3::from_basis_unchecked(&[x, y, z]);
    Isometry3::from_parts(
        Translation3::from(eye.coords),
        UnitQuaternion::from_rotation_matrix(&rotation),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_round_trip() {
        let pose = Pose::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.3, 0.2, -0.1));
        let (t, q) = pose_to_parts(&pose);
        let back = pose_from_parts(t, q);
        assert!((back.translation.vector - pose.translation.vector).norm() < 1e-12);
        assert!(back.rotation.angle_to(&pose.rotation) < 1e-12);
    }

    #[test]
    fn look_at_points_x_at_target() {
        let pose = look_at_x_forward(Point3::new(1.0, 2.0, 3.0), Point3::origin(), Vector3::z());
        let forward_in_world = pose.rotation * Vector3::x();
        let expected = (Point3::<f64>::origin() - Point3::new(1.0, 2.0, 3.0)).normalize();
        assert!((forward_in_world - expected).norm() < 1e-12);
        assert!((pose.rotation * Vector3::z()).z > 0.0);
    }
}
