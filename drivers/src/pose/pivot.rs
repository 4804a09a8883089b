//! Pivot calibration: the pen's tip offset from poses taken while the tip rests in a fixed
//! divot and the pen is swung about it. Every pose satisfies
//! `R_i · tip_in_pen + t_i = pivot_in_tracker`.
//!
//! - [`PivotMethod::Linear`] solves `[R_i  −I] · [tip_in_pen; pivot_in_tracker] = −t_i` by
//!   least squares (DESIGN §4). Noise in the measured `R_i` biases it (errors in variables):
//!   the bias grows with the square of the orientation noise, and a small pen's orientation
//!   is its noisiest part.
//! - [`PivotMethod::Sphere`] (the default) uses orientation only where it is unbiased: the
//!   pen origins lie on a sphere about the pivot whose radius is the tip distance (a
//!   least-squares sphere fit of positions alone), and the tip's direction in the pen frame
//!   is the mean of `R_iᵀ · (pivot − t_i)`, whose direction noise averages out.
//!
//! Poses far off the fit (a slipped tip) are dropped once and the fit repeated.

use base::frames::Pose;
use nalgebra::{Matrix3, Matrix6, Point3, Vector6};

/// Fewest poses a pivot calibration accepts.
pub(crate) const MIN_POSES: usize = 20;

/// Smallest swing of the pen about the tip a pivot calibration accepts (rad).
pub(crate) const MIN_SWING_RAD: f64 = 0.25;

/// Why a pivot calibration failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PivotError {
    /// Too few poses were collected.
    #[error("only {got} poses; a pivot calibration needs at least {needed}")]
    TooFewPoses {
        /// Poses given.
        got: usize,
        /// Poses needed.
        needed: usize,
    },
    /// The pen was not swung far enough about the tip to separate tip from pivot.
    #[error("the pen turned only {swing_deg:.1}° about the tip; swing it at least {needed_deg:.0}° in two directions")]
    TooLittleSwing {
        /// Largest angle between two poses seen (degrees).
        swing_deg: f64,
        /// Required (degrees).
        needed_deg: f64,
    },
    /// The rotations span one axis only: the tip's position along it is undetermined.
    #[error("the pen turned about one axis only; swing it in two directions (like stirring)")]
    OneAxis,
}

/// How the tip is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PivotMethod {
    /// Sphere fit of positions, tip direction from the mean rotated offset.
    #[default]
    Sphere,
    /// The linear least squares of DESIGN §4.
    Linear,
}

/// A pivot calibration's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PivotFit {
    /// Tip offset in the pen frame (m).
    pub tip_in_pen: Point3<f64>,
    /// The divot in the tracker frame (m).
    pub pivot_in_tracker: Point3<f64>,
    /// RMS distance of the poses' tips from the pivot (m).
    pub rms_m: f64,
    /// Largest such distance among the poses kept (m).
    pub max_m: f64,
    /// Poses used in the final fit.
    pub poses_used: usize,
    /// Poses dropped as outliers (tip more than four RMS from the pivot).
    pub poses_dropped: usize,
    /// Largest angle between two of the poses (rad).
    pub swing_rad: f64,
    /// The method that produced the fit: [`PivotMethod::Sphere`] falls back to
    /// [`PivotMethod::Linear`] when the pen origins lie on one circle (the pen leaned by the
    /// same angle throughout), which fixes no sphere.
    pub method: PivotMethod,
}

/// Fit over the poses whose `keep` flag is set by `method`.
fn solve(poses: &[Pose], keep: &[bool], method: PivotMethod) -> Option<(Point3<f64>, Point3<f64>)> {
    match method {
        PivotMethod::Linear => solve_linear(poses, keep),
        PivotMethod::Sphere => solve_sphere(poses, keep),
    }
}

/// Sphere through the kept pen origins (algebraic fit, then Gauss–Newton on the distances),
/// then the tip direction from the mean of `R_iᵀ · (pivot − t_i)`.
fn solve_sphere(poses: &[Pose], keep: &[bool]) -> Option<(Point3<f64>, Point3<f64>)> {
    let kept = || poses.iter().zip(keep).filter(|(_, k)| **k).map(|(p, _)| p);
    let n = kept().count() as f64;
    let mean = kept()
        .map(|p| p.translation.vector)
        .sum::<nalgebra::Vector3<f64>>()
        / n;
    // |t − c|² = r²  ⇔  2 c·t + (r² − |c|²) = |t|², in coordinates centred on the mean.
    let (mut normal, mut rhs) = (nalgebra::Matrix4::zeros(), nalgebra::Vector4::zeros());
    for p in kept() {
        let t = p.translation.vector - mean;
        let row = nalgebra::Vector4::new(2.0 * t.x, 2.0 * t.y, 2.0 * t.z, 1.0);
        normal += row * row.transpose();
        rhs += row * t.norm_squared();
    }
    let x = normal.cholesky()?.solve(&rhs);
    let mut centre = nalgebra::Vector3::new(x[0], x[1], x[2]);
    let mut radius = (x[3] + centre.norm_squared()).max(0.0).sqrt();
    for _ in 0..10 {
        let (mut jtj, mut jtr) = (nalgebra::Matrix4::zeros(), nalgebra::Vector4::zeros());
        for p in kept() {
            let d = p.translation.vector - mean - centre;
            let distance = d.norm().max(1e-12);
            let row =
                nalgebra::Vector4::new(-d.x / distance, -d.y / distance, -d.z / distance, -1.0);
            jtj += row * row.transpose();
            jtr += row * (distance - radius);
        }
        let step = jtj.cholesky()?.solve(&(-jtr));
        centre += step.fixed_rows::<3>(0);
        radius += step[3];
        if step.norm() < 1e-12 {
            break;
        }
    }
    let pivot = Point3::from(centre + mean);
    let direction = kept()
        .map(|p| p.rotation.inverse() * (pivot.coords - p.translation.vector))
        .sum::<nalgebra::Vector3<f64>>();
    let tip = direction.try_normalize(1e-12)? * radius;
    Some((Point3::from(tip), pivot))
}

/// Linear least squares `[R_i  −I] · [tip; pivot] = −t_i` over the kept poses.
fn solve_linear(poses: &[Pose], keep: &[bool]) -> Option<(Point3<f64>, Point3<f64>)> {
    let (mut normal, mut rhs) = (Matrix6::zeros(), Vector6::zeros());
    for (pose, _) in poses.iter().zip(keep).filter(|(_, k)| **k) {
        let r: Matrix3<f64> = pose.rotation.to_rotation_matrix().into_inner();
        let mut a = nalgebra::Matrix3x6::zeros();
        a.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        a.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-Matrix3::identity()));
        normal += a.transpose() * a;
        rhs += a.transpose() * (-pose.translation.vector);
    }
    let x = normal.cholesky()?.solve(&rhs);
    Some((Point3::new(x[0], x[1], x[2]), Point3::new(x[3], x[4], x[5])))
}

fn tip_distance(pose: &Pose, tip_in_pen: &Point3<f64>, pivot: &Point3<f64>) -> f64 {
    (pose * tip_in_pen - pivot).norm()
}

/// Fits the tip offset and pivot point to poses of a pen swung about its resting tip.
pub fn fit_pivot(poses: &[Pose], method: PivotMethod) -> Result<PivotFit, PivotError> {
    let method = if method == PivotMethod::Sphere && on_one_circle(poses) {
        PivotMethod::Linear
    } else {
        method
    };
    if poses.len() < MIN_POSES {
        return Err(PivotError::TooFewPoses {
            got: poses.len(),
            needed: MIN_POSES,
        });
    }
    // Swing: the largest angle from the first pose, then from the pose farthest from it.
    let farthest = |from: &Pose| {
        poses
            .iter()
            .map(|p| (p.rotation.angle_to(&from.rotation), *p))
            .fold((0.0, *from), |a, b| if b.0 > a.0 { b } else { a })
    };
    let (_, far) = farthest(&poses[0]);
    let (swing_rad, _) = farthest(&far);
    if swing_rad < MIN_SWING_RAD {
        return Err(PivotError::TooLittleSwing {
            swing_deg: swing_rad.to_degrees(),
            needed_deg: MIN_SWING_RAD.to_degrees(),
        });
    }
    // Rotations about one axis only leave the tip free along that axis: the spread of the
    // relative rotation axes must cover two directions.
    let mut axes = Matrix3::zeros();
    for p in poses {
        let relative = (p.rotation * poses[0].rotation.inverse()).scaled_axis();
        axes += relative * relative.transpose();
    }
    let mut spread = axes.symmetric_eigenvalues();
    spread
        .as_mut_slice()
        .sort_by(|a, b| b.partial_cmp(a).unwrap_or(core::cmp::Ordering::Equal));
    let two_axes = spread[1] > 0.01 * spread[0];
    if !two_axes {
        return Err(PivotError::OneAxis);
    }
    let mut keep = vec![true; poses.len()];
    let (mut tip, mut pivot) = solve(poses, &keep, method).ok_or(PivotError::OneAxis)?;
    let rms = |tip: &Point3<f64>, pivot: &Point3<f64>, keep: &[bool]| {
        let (sum, n) = poses
            .iter()
            .zip(keep)
            .filter(|(_, k)| **k)
            .fold((0.0, 0usize), |(s, n), (p, _)| {
                (s + tip_distance(p, tip, pivot).powi(2), n + 1)
            });
        (sum / n.max(1) as f64).sqrt()
    };
    let first_rms = rms(&tip, &pivot, &keep);
    for (k, p) in keep.iter_mut().zip(poses) {
        *k = tip_distance(p, &tip, &pivot) <= 4.0 * first_rms;
    }
    let poses_used = keep.iter().filter(|k| **k).count();
    if poses_used < poses.len() && poses_used >= MIN_POSES {
        (tip, pivot) = solve(poses, &keep, method).ok_or(PivotError::OneAxis)?;
    } else {
        keep.fill(true);
    }
    let poses_used = keep.iter().filter(|k| **k).count();
    let max_m = poses
        .iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(p, _)| tip_distance(p, &tip, &pivot))
        .fold(0.0, f64::max);
    Ok(PivotFit {
        tip_in_pen: tip,
        pivot_in_tracker: pivot,
        rms_m: rms(&tip, &pivot, &keep),
        max_m,
        poses_used,
        poses_dropped: poses.len() - poses_used,
        swing_rad,
        method,
    })
}

/// Whether the pen origins lie (nearly) in one plane — on one circle about the pivot —
/// so that the sphere through them is undetermined: their RMS distance from their best
/// plane is under a tenth of their RMS spread within it.
fn on_one_circle(poses: &[Pose]) -> bool {
    let n = poses.len() as f64;
    let mean = poses
        .iter()
        .map(|p| p.translation.vector)
        .sum::<nalgebra::Vector3<f64>>()
        / n;
    let mut scatter = Matrix3::zeros();
    for p in poses {
        let d = p.translation.vector - mean;
        scatter += d * d.transpose();
    }
    let mut spread = scatter.symmetric_eigenvalues();
    spread
        .as_mut_slice()
        .sort_by(|a, b| b.partial_cmp(a).unwrap_or(core::cmp::Ordering::Equal));
    spread[2].max(0.0).sqrt() < 0.1 * spread[1].max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};

    fn swung(tip_in_pen: Point3<f64>, pivot: Point3<f64>, n: usize, one_axis: bool) -> Vec<Pose> {
        (0..n)
            .map(|i| {
                let a = i as f64 / n as f64 * core::f64::consts::TAU;
                let rotation = if one_axis {
                    UnitQuaternion::from_scaled_axis(Vector3::new(0.5 * a.sin(), 0.0, 0.0))
                } else {
                    UnitQuaternion::from_scaled_axis(Vector3::new(
                        0.4 * a.cos(),
                        0.4 * a.sin(),
                        0.3 * a,
                    ))
                };
                Pose::from_parts((pivot - rotation * tip_in_pen).into(), rotation)
            })
            .collect()
    }

    #[test]
    fn exact_poses_give_the_exact_tip_and_bad_sets_are_refused() {
        let tip = Point3::new(0.001, -0.002, -0.11);
        let pivot = Point3::new(0.2, 0.1, 0.0);
        for method in [PivotMethod::Sphere, PivotMethod::Linear] {
            let fit = fit_pivot(&swung(tip, pivot, 50, false), method).unwrap();
            assert!((fit.tip_in_pen - tip).norm() < 1e-9, "{method:?}");
            assert!((fit.pivot_in_tracker - pivot).norm() < 1e-9);
            assert!(fit.rms_m < 1e-9);
            assert_eq!(
                fit_pivot(&swung(tip, pivot, 50, true), method),
                Err(PivotError::OneAxis)
            );
            assert!(matches!(
                fit_pivot(&swung(tip, pivot, 5, false), method),
                Err(PivotError::TooFewPoses { got: 5, .. })
            ));
            let still = vec![Pose::identity(); 30];
            assert!(matches!(
                fit_pivot(&still, method),
                Err(PivotError::TooLittleSwing { .. })
            ));
        }
        // A constant lean with the tip on the pen's axis: the pen origins trace one circle,
        // which fixes no sphere; the fit falls back to the linear method and is still exact.
        let on_axis = Point3::new(0.0, 0.0, -0.1);
        let circle: Vec<Pose> = (0..60)
            .map(|i| {
                let a = i as f64 / 60.0 * core::f64::consts::TAU;
                let rotation =
                    UnitQuaternion::from_scaled_axis(Vector3::new(-a.sin(), a.cos(), 0.0) * 0.4)
                        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 2.0 * a);
                Pose::from_parts((pivot - rotation * on_axis).into(), rotation)
            })
            .collect();
        let fit = fit_pivot(&circle, PivotMethod::Sphere).unwrap();
        assert_eq!(fit.method, PivotMethod::Linear);
        assert!((fit.tip_in_pen - on_axis).norm() < 1e-9);
    }
}
