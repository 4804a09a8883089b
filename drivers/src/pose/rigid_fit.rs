//! The least-squares rigid transform between two sets of corresponding points (Kabsch's
//! method, Umeyama's form without scale). Used to place the pen on crossing-beam sensor
//! positions and to register the tracker to the robot from measured point pairs.

use base::frames::Pose;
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

/// A rigid fit that ignores outlying pairs: [`fit_rigid_robust`].
#[derive(Debug, Clone, PartialEq)]
pub struct RobustRigidFit {
    /// The least-squares fit over the inliers.
    pub fit: RigidFit,
    /// Whether each pair (in input order) is an inlier of that fit.
    pub inlier: Vec<bool>,
    /// Distance of each pair under the fit (m), inliers and outliers alike.
    pub residual_m: Vec<f64>,
}

impl RobustRigidFit {
    /// Indices of the outlying pairs.
    pub fn outliers(&self) -> impl Iterator<Item = usize> + '_ {
        self.inlier
            .iter()
            .enumerate()
            .filter_map(|(i, inlier)| (!inlier).then_some(i))
    }
}

/// Triples tried at most; with fewer pairs than [`EXHAUSTIVE_PAIRS`] every triple is tried.
const SAMPLED_TRIPLES: usize = 4000;

/// Pairs up to which every triple is tried (C(40, 3) = 9 880 small fits).
const EXHAUSTIVE_PAIRS: usize = 40;

/// Fits `a_from_b` like [`fit_rigid`], but robust to pairs that were measured wrong: every
/// triple of pairs (or `SAMPLED_TRIPLES` of them, drawn deterministically, for many pairs)
/// proposes a transform; the one under which most pairs lie within `inlier_m` (ties: the
/// smallest squared residual) wins, and the least-squares fit over its inliers is refined
/// until the inlier set no longer changes.
///
/// Returns `None` when no three non-collinear pairs agree.
pub fn fit_rigid_robust(
    pairs: &[(Point3<f64>, Point3<f64>)],
    inlier_m: f64,
) -> Option<RobustRigidFit> {
    let n = pairs.len();
    if n < 3 {
        return None;
    }
    let residuals = |a_from_b: &Pose| -> Vec<f64> {
        pairs
            .iter()
            .map(|(a, b)| (a - a_from_b * b).norm())
            .collect()
    };
    let score = |r: &[f64]| -> (usize, f64) {
        let inliers = r.iter().filter(|&&e| e <= inlier_m);
        (inliers.clone().count(), inliers.map(|e| e * e).sum())
    };
    let mut best: Option<(usize, f64, Pose)> = None;
    let mut consider = |i: usize, j: usize, k: usize| {
        let Some(fit) = fit_rigid([pairs[i], pairs[j], pairs[k]].into_iter()) else {
            return;
        };
        let (count, sum) = score(&residuals(&fit.a_from_b));
        let better = best
            .as_ref()
            .is_none_or(|&(c, s, _)| count > c || (count == c && sum < s));
        if better {
            best = Some((count, sum, fit.a_from_b));
        }
    };
    if n <= EXHAUSTIVE_PAIRS {
        for i in 0..n {
            for j in i + 1..n {
                for k in j + 1..n {
                    consider(i, j, k);
                }
            }
        }
    } else {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n as u64) as usize
        };
        for _ in 0..SAMPLED_TRIPLES {
            let (i, j, k) = (next(), next(), next());
            if i != j && j != k && i != k {
                consider(i, j, k);
            }
        }
    }
    let (_, _, mut a_from_b) = best?;
    let mut inlier: Vec<bool> = residuals(&a_from_b)
        .iter()
        .map(|&e| e <= inlier_m)
        .collect();
    let mut fit = None;
    for _ in 0..10 {
        let refined = fit_rigid(
            pairs
                .iter()
                .zip(&inlier)
                .filter(|(_, &keep)| keep)
                .map(|(p, _)| *p),
        )?;
        a_from_b = refined.a_from_b;
        fit = Some(refined);
        let next: Vec<bool> = residuals(&a_from_b)
            .iter()
            .map(|&e| e <= inlier_m)
            .collect();
        if next == inlier {
            break;
        }
        inlier = next;
    }
    Some(RobustRigidFit {
        fit: fit?,
        residual_m: residuals(&a_from_b),
        inlier,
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

    #[test]
    fn the_robust_fit_names_a_pair_measured_wrong_and_ignores_it() {
        let a_from_b = Pose::new(
            Vector3::new(0.55, -0.02, 0.01),
            Vector3::new(0.0, 0.0, 0.035),
        );
        let b: Vec<Point3<f64>> = [
            [0.0, 0.0, 0.0],
            [0.2, 0.0, 0.0],
            [0.0, 0.15, 0.0],
            [0.1, 0.1, 0.12],
            [-0.1, 0.05, 0.02],
            [0.05, -0.12, 0.08],
        ]
        .iter()
        .map(|p| Point3::from(*p))
        .collect();
        let noise = [0.0004, -0.0003, 0.0002, -0.0005, 0.0001, 0.0003];
        let mut pairs: Vec<_> = b
            .iter()
            .zip(noise)
            .map(|(p, e)| (a_from_b * p + Vector3::new(e, -e, e), *p))
            .collect();
        // Clean pairs: every one an inlier, the same fit as least squares.
        let clean = fit_rigid_robust(&pairs, 0.01).unwrap();
        assert!(clean.inlier.iter().all(|&i| i));
        let plain = fit_rigid(pairs.iter().copied()).unwrap();
        assert!((clean.fit.rms_m - plain.rms_m).abs() < 1e-12);
        // One robot point 5 m off: least squares is metres off, the robust fit names the
        // pair and recovers the transform to the noise.
        pairs[3].0.x += 5.0;
        let plain = fit_rigid(pairs.iter().copied()).unwrap();
        assert!(plain.rms_m > 1.0, "least squares rms {}", plain.rms_m);
        let robust = fit_rigid_robust(&pairs, 0.01).unwrap();
        assert_eq!(robust.outliers().collect::<Vec<_>>(), vec![3]);
        assert!(robust.residual_m[3] > 4.9);
        assert!(robust.fit.rms_m < 1e-3, "inlier rms {}", robust.fit.rms_m);
        let error = robust.fit.a_from_b.translation.vector - a_from_b.translation.vector;
        assert!(error.norm() < 1e-3, "{error:?}");
        assert!(robust.fit.a_from_b.rotation.angle_to(&a_from_b.rotation) < 0.2f64.to_radians());
        // Many pairs (sampled triples): three outliers of 60 found.
        let many: Vec<_> = (0..60)
            .map(|i| {
                let t = f64::from(i);
                let p = Point3::new(
                    (t * 0.37).sin() * 0.2,
                    (t * 0.91).cos() * 0.2,
                    (t * 0.13).sin() * 0.1,
                );
                let mut a = a_from_b * p;
                if i == 7 || i == 21 || i == 45 {
                    a.z -= 0.5;
                }
                (a, p)
            })
            .collect();
        let robust = fit_rigid_robust(&many, 0.01).unwrap();
        assert_eq!(robust.outliers().collect::<Vec<_>>(), vec![7, 21, 45]);
        assert!(robust.fit.rms_m < 1e-9);
    }
}
