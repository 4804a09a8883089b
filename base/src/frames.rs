//! Rigid transforms with the project's naming (`a_from_b`), in f64 and metres, and the one
//! set of builders of a frame from axes: every camera, station and grasp frame is made by
//! [`rotation_with_z_and_x`] or [`rotation_with_x_and_z`].

use nalgebra::{Isometry3, Point3, Quaternion, Rotation3, Translation3, UnitQuaternion, Vector3};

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

/// A rotation whose z axis is `z` and whose x axis is `x_hint` made perpendicular to it:
/// an OpenCV camera (z forward) or a parallel-jaw grasp (approach along z, jaws closing
/// along x). Neither vector needs to be unit; they must not be parallel.
pub fn rotation_with_z_and_x(z: &Vector3<f64>, x_hint: &Vector3<f64>) -> UnitQuaternion<f64> {
    let z = z.normalize();
    let x = (x_hint - z * z.dot(x_hint)).normalize();
    let y = z.cross(&x);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, y, z]))
}

/// A rotation whose z axis is `z` and whose x axis is the reference x axis projected onto
/// the plane normal to it (the reference y when `z` lies along x): a suction grasp frame.
pub fn rotation_with_z(z: &Vector3<f64>) -> UnitQuaternion<f64> {
    let reference = if z.normalize().x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    rotation_with_z_and_x(z, &reference)
}

/// A rotation whose x axis is `x` and whose z axis is as close to `z_hint` as possible
/// (the Crazyflie base-station frame: x forward, y left, z up).
pub fn rotation_with_x_and_z(x: &Vector3<f64>, z_hint: &Vector3<f64>) -> UnitQuaternion<f64> {
    let x = x.normalize();
    let y = z_hint.cross(&x).normalize();
    let z = x.cross(&y);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, y, z]))
}

/// A pose at `eye` looking towards `target` with its x axis forward and its z axis as close
/// to `up` as possible ([`rotation_with_x_and_z`]).
pub fn look_at_x_forward(eye: Point3<f64>, target: Point3<f64>, up: Vector3<f64>) -> Pose {
    Isometry3::from_parts(
        Translation3::from(eye.coords),
        rotation_with_x_and_z(&(target - eye), &up),
    )
}

/// A pose at `eye` looking towards `target` with its z axis forward and its x axis as close
/// to `x_hint` as possible ([`rotation_with_z_and_x`]): an OpenCV camera.
pub fn look_at_z_forward(eye: Point3<f64>, target: Point3<f64>, x_hint: Vector3<f64>) -> Pose {
    Isometry3::from_parts(
        Translation3::from(eye.coords),
        rotation_with_z_and_x(&(target - eye), &x_hint),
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

    #[test]
    fn look_at_points_z_at_target_with_x_along_the_hint() {
        let eye = Point3::new(0.0, -0.5, 0.5);
        let pose = look_at_z_forward(eye, Point3::origin(), Vector3::x());
        let expected = (Point3::<f64>::origin() - eye).normalize();
        assert!((pose.rotation * Vector3::z() - expected).norm() < 1e-12);
        assert!((pose.rotation * Vector3::x() - Vector3::x()).norm() < 1e-12);
    }

    #[test]
    fn grasp_frames_keep_their_axes() {
        for z in [
            Vector3::new(0.0, -0.6, -0.8),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.3, 0.4, 0.5),
        ] {
            let q = rotation_with_z(&z);
            assert!((q * Vector3::z() - z.normalize()).norm() < 1e-12, "{z}");
            let x = q * Vector3::x();
            assert!(x.dot(&z).abs() < 1e-12, "{z}");
        }
        let q = rotation_with_z_and_x(&Vector3::z(), &Vector3::new(1.0, 1.0, 5.0));
        let x = q * Vector3::x();
        assert!((x - Vector3::new(1.0, 1.0, 0.0).normalize()).norm() < 1e-12);
    }
}
