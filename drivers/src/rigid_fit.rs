//! The least-squares rigid transform between two sets of corresponding points (Kabsch's
//! method, Umeyama's form without scale). Used to place the pen on crossing-beam sensor
//! positions and to register the tracker to the robot from measured point pairs.

use crate::geometry::Pose;
use nalgebra::{Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// Result of a rigid fit `a_from_b` of points b onto points a.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidFit {
    /// The transform that maps the b points onto the a points.
    pub a_from_b: Pose,
    /// RMS distance between `a_from_b · b` and a over all pairs (m).
    pub rms_m: f64,
    /// Largest such distance (m).
    pub max_m: f64,
}

/// Fits `a_from_b` minimising `Σ |a_i − a_from_b · b_i|²` over the pairs `(a_i, b_i)`.
///
/// Returns `None` for fewer than three pairs or for b points that are (nearly) collinear —
/// rotation about their line would be undetermined. The iterator is walked three times
/// (centroids, covariance, residuals); nothing is allocated.
pub fn fit_rigid<I>(pairs: I) -> Option<RigidFit>
where
    I: Iterator<Item = (Point3<f64>, Point3<f64>)> + Clone,
{
    let (mut centroid_a, mut centroid_b, mut n) = (Vector3::zeros(), Vector3::zeros(), 0usize);
    for (a, b) in pairs.clone() {
        centroid_a += a.coords;
        centroid_b += b.coords;
        n += 1;
    }
    if n < 3 {
        return None;
    }
    centroid_a /= n as f64;
    centroid_b /= n as f64;
    let (mut covariance, mut scatter_b) = (Matrix3::zeros(), Matrix3::zeros());
    for (a, b) in pairs.clone() {
        let (da, db) = (a.coords - centroid_a, b.coords - centroid_b);
        covariance += da * db.transpose();
        scatter_b += db * db.transpose();
    }
    let mut spread = scatter_b.symmetric_eigenvalues();
    spread
        .as_mut_slice()
        .sort_by(|x, y| y.partial_cmp(x).unwrap_or(core::cmp::Ordering::Equal));
    // The b points must spread in two directions: the second principal extent ≥ 1e-6 of the first.
    let spreads_in_two_directions = spread[0] > 0.0 && spread[1] > 1e-12 * spread[0];
    if !spreads_in_two_directions {
        return None;
    }
    let svd = covariance.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let sign = (u * v_t).determinant().signum();
    let correction = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, sign));
    let rotation = Rotation3::from_matrix_unchecked(u * correction * v_t);
    let translation = centroid_a - rotation * centroid_b;
    let a_from_b = Pose::from_parts(
        Translation3::from(translation),
        UnitQuaternion::from_rotation_matrix(&rotation),
    );
    let (mut sum, mut max_m) = (0.0, 0.0f64);
    for (a, b) in pairs {
        let e = (a - a_from_b * b).norm();
        sum += e * e;
        max_m = max_m.max(e);
    }
    Some(RigidFit {
        a_from_b,
        rms_m: (sum / n as f64).sqrt(),
        max_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_transform_and_rejects_collinear_points() {
        let a_from_b = Pose::new(Vector3::new(0.4, -1.2, 0.7), Vector3::new(0.3, -0.5, 1.1));
        let b = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.5, 0.0, 0.1),
            Point3::new(0.0, 0.4, -0.2),
            Point3::new(0.3, 0.3, 0.6),
        ];
        let fit = fit_rigid(b.iter().map(|p| (a_from_b * p, *p))).unwrap();
        assert!((fit.a_from_b.translation.vector - a_from_b.translation.vector).norm() < 1e-12);
        assert!(fit.a_from_b.rotation.angle_to(&a_from_b.rotation) < 1e-12);
        assert!(fit.rms_m < 1e-12);
        let line = [0.0, 0.1, 0.2, 0.5].map(|s| Point3::new(s, 2.0 * s, -s));
        assert!(fit_rigid(line.iter().map(|p| (a_from_b * p, *p))).is_none());
        assert!(fit_rigid(b[..2].iter().map(|p| (*p, *p))).is_none());
    }
}
