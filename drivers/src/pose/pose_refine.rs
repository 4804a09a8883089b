//! Levenberg–Marquardt refinement of `tracker_from_pen` from sweep angles.
//!
//! The residuals are the differences between the observed ideal (calibration-corrected)
//! azimuth/elevation of each sensor and those predicted by the pose, in rad, with analytic
//! Jacobians. A Huber loss (iteratively reweighted) keeps an outlier hit from pulling the
//! pose. The parameters are a translation step in the tracker frame and a rotation step
//! applied on the left in tracker axes about the pen origin. Nothing here allocates.

use base::frames::Pose;
use nalgebra::{Matrix3, Matrix6, Point3, UnitQuaternion, Vector3, Vector6};

/// One station's azimuth/elevation of one sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AngleMeasurement {
    /// Pose of the tracker in the station's frame (`station_from_tracker`).
    pub station_from_tracker: Pose,
    /// Sensor position in the pen frame (m).
    pub sensor_in_pen: Vector3<f64>,
    /// Observed ideal `[azimuth, elevation]` (rad): `atan2(y, x)`, `atan2(z, x)` in the
    /// station frame.
    pub angles: [f64; 2],
}

/// Settings of the refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineConfig {
    /// Most iterations.
    pub max_iterations: u32,
    /// Scale of the Cauchy loss (rad): residuals well beyond it barely pull the pose.
    pub robust_scale_rad: f64,
    /// Angle noise assumed when the fit has no redundancy to estimate it (rad).
    pub noise_floor_rad: f64,
}

impl Default for RefineConfig {
    fn default() -> Self {
        // 3 mrad ≈ three standard deviations of a noisy LH2 sweep.
        Self {
            max_iterations: 20,
            robust_scale_rad: 0.003,
            // The 6 MHz quantisation of an LH2 sweep: 2π/119875/√12.
            noise_floor_rad: 1.5e-5,
        }
    }
}

/// Outcome of a refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Refined {
    /// The refined pose of the pen in the tracker frame.
    pub tracker_from_pen: Pose,
    /// RMS angle residual over all angles (rad).
    pub rms_rad: f64,
    /// Iterations run.
    pub iterations: u32,
    /// Whether the step became negligible before `max_iterations`.
    pub converged: bool,
    /// Angles whose residual exceeds three times the loss scale (outlier candidates).
    pub outliers: u32,
    /// Covariance of `[translation (m); rotation (rad)]` in tracker axes, scaled by the
    /// estimated angle variance.
    pub covariance: Matrix6<f64>,
}

impl Refined {
    /// Standard deviation of the pen origin's position: `sqrt(trace)` of the translation
    /// block (m).
    pub(crate) fn position_sigma_m(&self) -> f64 {
        position_sigma_m(&self.covariance)
    }

    /// Standard deviation of a point rigidly attached to the pen, `lever_in_tracker` from
    /// its origin (m, tracker axes): `sqrt(trace(J·Σ·Jᵀ))` with `J = [I, −[lever]×]`,
    /// since a rotation δθ moves the point by `δθ × lever` (m).
    pub(crate) fn point_sigma_m(&self, lever_in_tracker: &Vector3<f64>) -> f64 {
        point_sigma_m(&self.covariance, lever_in_tracker)
    }

    /// Standard deviation of the orientation: `sqrt(trace)` of the rotation block (rad).
    pub(crate) fn orientation_sigma_rad(&self) -> f64 {
        orientation_sigma_rad(&self.covariance)
    }
}

/// Standard deviation (m) of the pen origin under `covariance` of `[translation (m);
/// rotation (rad)]`: `sqrt(trace)` of the translation block.
pub(crate) fn position_sigma_m(covariance: &Matrix6<f64>) -> f64 {
    covariance.fixed_view::<3, 3>(0, 0).trace().max(0.0).sqrt()
}

/// Standard deviation (rad) of the orientation under `covariance` of `[translation (m);
/// rotation (rad)]`: `sqrt(trace)` of the rotation block.
pub(crate) fn orientation_sigma_rad(covariance: &Matrix6<f64>) -> f64 {
    covariance.fixed_view::<3, 3>(3, 3).trace().max(0.0).sqrt()
}

/// Standard deviation (m) of a point `lever_in_tracker` from the pen origin (tracker axes)
/// under `covariance` of `[translation (m); rotation (rad)]`: `sqrt(trace(J·Σ·Jᵀ))` with
/// `J = [I, −[lever]×]`, since a rotation δθ moves the point by `δθ × lever`.
pub(crate) fn point_sigma_m(covariance: &Matrix6<f64>, lever_in_tracker: &Vector3<f64>) -> f64 {
    let mut jacobian = nalgebra::Matrix3x6::<f64>::zeros();
    jacobian
        .fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&nalgebra::Matrix3::identity());
    jacobian
        .fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(-lever_in_tracker.cross_matrix()));
    (jacobian * covariance * jacobian.transpose())
        .trace()
        .max(0.0)
        .sqrt()
}

/// Residuals (predicted − observed, rad) of one measurement at a pose, and the sensor in the
/// tracker frame relative to the pen origin; `None` when the sensor is behind the station.
fn residual(m: &AngleMeasurement, pose: &Pose) -> Option<([f64; 2], Vector3<f64>, Vector3<f64>)> {
    let lever = pose.rotation * m.sensor_in_pen;
    let p = (m.station_from_tracker * Point3::from(pose.translation.vector + lever)).coords;
    if p.x <= 1e-6 {
        return None;
    }
    let az = p.y.atan2(p.x);
    let el = p.z.atan2(p.x);
    Some(([az - m.angles[0], el - m.angles[1]], lever, p))
}

/// IRLS weight of the Cauchy loss: `1 / (1 + (r/c)²)`.
fn robust_weight(r: f64, c: f64) -> f64 {
    1.0 / (1.0 + (r / c).powi(2))
}

/// Cauchy loss `c²/2 · ln(1 + (r/c)²)`: quadratic for small residuals, logarithmic for
/// outliers, so a wild hit has almost no pull.
fn robust_cost(r: f64, c: f64) -> f64 {
    0.5 * c * c * (r / c).powi(2).ln_1p()
}

/// Robust cost of a pose; `None` when any sensor is behind its station.
fn cost(measurements: &[AngleMeasurement], pose: &Pose, c: f64) -> Option<f64> {
    let mut total = 0.0;
    for m in measurements {
        let (r, _, _) = residual(m, pose)?;
        total += robust_cost(r[0], c) + robust_cost(r[1], c);
    }
    Some(total)
}

/// The linearised problem at a pose.
struct NormalEquations {
    /// JᵀWJ with the robust weights W.
    weighted: Matrix6<f64>,
    /// JᵀWr.
    gradient: Vector6<f64>,
    /// JᵀJ (for the covariance).
    plain: Matrix6<f64>,
    /// Σr² (rad²).
    sum_sq: f64,
    /// Angles beyond three loss scales.
    outliers: u32,
}

/// Normal equations at a pose; `None` when a sensor is behind its station.
fn normal_equations(
    measurements: &[AngleMeasurement],
    pose: &Pose,
    c: f64,
) -> Option<NormalEquations> {
    let (mut h, mut g, mut h_plain) = (Matrix6::zeros(), Vector6::zeros(), Matrix6::zeros());
    let (mut sum_sq, mut outliers) = (0.0, 0u32);
    for m in measurements {
        let (r, lever, p) = residual(m, pose)?;
        let rotation_t: Matrix3<f64> = m
            .station_from_tracker
            .rotation
            .to_rotation_matrix()
            .into_inner()
            .transpose();
        let xy = p.x * p.x + p.y * p.y;
        let xz = p.x * p.x + p.z * p.z;
        // Gradients of azimuth and elevation with respect to the point in the station frame,
        // carried into the tracker frame.
        let grads = [
            rotation_t * Vector3::new(-p.y / xy, p.x / xy, 0.0),
            rotation_t * Vector3::new(-p.z / xz, 0.0, p.x / xz),
        ];
        for (grad, r) in grads.iter().zip(r) {
            let rot = lever.cross(grad);
            let row = Vector6::new(grad.x, grad.y, grad.z, rot.x, rot.y, rot.z);
            let w = robust_weight(r, c);
            h += w * row * row.transpose();
            g += w * r * row;
            h_plain += row * row.transpose();
            sum_sq += r * r;
            outliers += u32::from(r.abs() > 3.0 * c);
        }
    }
    Some(NormalEquations {
        weighted: h,
        gradient: g,
        plain: h_plain,
        sum_sq,
        outliers,
    })
}

fn apply_step(pose: &Pose, step: &Vector6<f64>) -> Pose {
    let rotation =
        UnitQuaternion::from_scaled_axis(Vector3::new(step[3], step[4], step[5])) * pose.rotation;
    let translation = pose.translation.vector + Vector3::new(step[0], step[1], step[2]);
    Pose::from_parts(translation.into(), rotation)
}

/// Refines `initial` against `measurements`; `None` when there are fewer than three
/// measurements, a sensor is behind its station at the start, or the normal equations are
/// singular (the pose is not determined by these measurements).
pub(crate) fn refine(
    measurements: &[AngleMeasurement],
    initial: &Pose,
    config: &RefineConfig,
) -> Option<Refined> {
    if measurements.len() < 3 {
        return None;
    }
    let c = config.robust_scale_rad;
    let mut pose = *initial;
    let mut current = cost(measurements, &pose, c)?;
    let mut lambda = 1e-3;
    let (mut iterations, mut converged) = (0, false);
    while iterations < config.max_iterations {
        iterations += 1;
        let NormalEquations {
            weighted: h,
            gradient: g,
            ..
        } = normal_equations(measurements, &pose, c)?;
        let mut accepted = None;
        for _ in 0..8 {
            let mut damped = h;
            for i in 0..6 {
                damped[(i, i)] += lambda * h[(i, i)].max(1e-12);
            }
            let Some(step) = damped.cholesky().map(|ch| -ch.solve(&g)) else {
                lambda *= 10.0;
                continue;
            };
            let candidate = apply_step(&pose, &step);
            match cost(measurements, &candidate, c) {
                Some(next) if next <= current => {
                    accepted = Some((candidate, next, step));
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        let Some((candidate, next, step)) = accepted else {
            // No step lowers the cost: at a minimum up to numerical precision.
            converged = true;
            break;
        };
        let small = step.fixed_rows::<3>(0).norm() < 1e-8 && step.fixed_rows::<3>(3).norm() < 1e-8;
        let flat = current - next <= 1e-9 * current.max(1e-30);
        pose = candidate;
        current = next;
        lambda = (lambda * 0.1).max(1e-9);
        if small || flat {
            converged = true;
            break;
        }
    }
    let NormalEquations {
        plain: h_plain,
        sum_sq,
        outliers,
        ..
    } = normal_equations(measurements, &pose, c)?;
    let angles = 2 * measurements.len();
    let variance = if angles > 6 {
        (sum_sq / (angles - 6) as f64).max(config.noise_floor_rad.powi(2))
    } else {
        config.noise_floor_rad.powi(2)
    };
    let covariance = h_plain.try_inverse()? * variance;
    Some(Refined {
        tracker_from_pen: pose,
        rms_rad: (sum_sq / angles as f64).sqrt(),
        iterations,
        converged,
        outliers,
        covariance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use base::frames::look_at_x_forward;

    #[test]
    fn a_point_on_a_lever_inherits_the_rotation_uncertainty() {
        // 1 mm of position per axis, 0.1 rad of rotation about z only.
        let mut covariance = Matrix6::zeros();
        for i in 0..3 {
            covariance[(i, i)] = 1e-6;
        }
        covariance[(5, 5)] = 0.01;
        let refined = Refined {
            tracker_from_pen: Pose::identity(),
            rms_rad: 0.0,
            iterations: 0,
            converged: true,
            outliers: 0,
            covariance,
        };
        let origin = refined.point_sigma_m(&Vector3::zeros());
        assert!((origin - refined.position_sigma_m()).abs() < 1e-15);
        // A lever along z does not move under rotation about z.
        assert!((refined.point_sigma_m(&Vector3::new(0.0, 0.0, 0.1)) - origin).abs() < 1e-15);
        // Along x, 0.1 m × 0.1 rad = 10 mm more along y.
        let along_x = refined.point_sigma_m(&Vector3::new(0.1, 0.0, 0.0));
        assert!(
            (along_x - (3e-6f64 + 1e-4).sqrt()).abs() < 1e-12,
            "{along_x}"
        );
    }

    fn measurements(truth: &Pose, sensors: &[Vector3<f64>]) -> Vec<AngleMeasurement> {
        let stations = [
            look_at_x_forward(Point3::new(2.0, 1.0, 2.0), Point3::origin(), Vector3::z()),
            look_at_x_forward(Point3::new(-1.5, 2.0, 2.2), Point3::origin(), Vector3::z()),
        ];
        let mut out = Vec::new();
        for tracker_from_station in stations {
            let station_from_tracker = tracker_from_station.inverse();
            for s in sensors {
                let p = station_from_tracker * (truth * Point3::from(*s));
                out.push(AngleMeasurement {
                    station_from_tracker,
                    sensor_in_pen: *s,
                    angles: [p.y.atan2(p.x), p.z.atan2(p.x)],
                });
            }
        }
        out
    }

    #[test]
    fn converges_from_a_rough_start_and_shrugs_off_an_outlier() {
        let sensors = [
            Vector3::new(-0.015, 0.0075, 0.0),
            Vector3::new(-0.015, -0.0075, 0.0),
            Vector3::new(0.015, 0.0075, 0.0),
            Vector3::new(0.015, -0.0075, 0.0),
        ];
        let truth = Pose::new(Vector3::new(0.05, -0.1, 0.2), Vector3::new(0.2, -0.1, 0.4));
        let mut ms = measurements(&truth, &sensors);
        let start = Pose::new(
            Vector3::new(0.07, -0.08, 0.23),
            Vector3::new(0.25, -0.05, 0.3),
        );
        let refined = refine(&ms, &start, &RefineConfig::default()).unwrap();
        assert!(refined.converged);
        assert!(
            (refined.tracker_from_pen.translation.vector - truth.translation.vector).norm() < 1e-9
        );
        assert!(refined.tracker_from_pen.rotation.angle_to(&truth.rotation) < 1e-7);
        assert!(refined.rms_rad < 1e-9);
        // One sensor's azimuth 20 mrad off: the robust loss keeps the pose within 1 mm.
        ms[2].angles[0] += 0.02;
        let refined = refine(&ms, &truth, &RefineConfig::default()).unwrap();
        let error = (refined.tracker_from_pen.translation.vector - truth.translation.vector).norm();
        assert!(error < 1e-3, "{error}");
        assert!(refined.outliers >= 1);
    }
}
