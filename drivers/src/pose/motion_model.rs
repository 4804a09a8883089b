//! One motion model of the pen: its pose and its linear and angular velocity at one instant,
//! with their covariance, predicted by constant velocity under white acceleration and
//! updated by one measured sweep angle (an error-state extended Kalman filter step).
//!
//! The measurement is the station's *measured* angle, predicted through the station's
//! calibration model ([`StationCalibration::measured_one`]), so a single plane of a single
//! sensor is a measurement of its own; its Jacobian is the ideal model's (the calibration
//! changes it by parts in a thousand). Nothing here allocates.

use crate::lighthouse::calibration::{Generation, StationCalibration};
use crate::pose::pose_refine;
use base::frames::Pose;
use core::f64::consts::{FRAC_PI_6, PI, TAU};
use nalgebra::{Matrix6, Point3, SMatrix, SVector, Translation3, UnitQuaternion, Vector3};

/// Dimension of the error state: position, orientation, velocity, angular velocity.
pub(crate) const STATE: usize = 12;
/// First index of each block of the error state.
pub(crate) const POSITION: usize = 0;
pub(crate) const ORIENTATION: usize = 3;
pub(crate) const VELOCITY: usize = 6;
pub(crate) const ANGULAR_VELOCITY: usize = 9;

/// Covariance of the error state.
pub(crate) type Covariance = SMatrix<f64, STATE, STATE>;
/// An error-state vector `[δp, δθ, δv, δω]`.
pub(crate) type StateVector = SVector<f64, STATE>;

/// A station as the filter sees it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StationModel {
    /// Pose of the tracker frame in the station's.
    pub station_from_tracker: Pose,
    /// The station's calibration (all zero: the ideal model).
    pub calibration: StationCalibration,
    /// Base-station generation (which angle model applies).
    pub generation: Generation,
}

/// Process noise of a model: white acceleration, as spectral densities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ProcessNoise {
    /// Linear acceleration ((m/s²)²/Hz).
    pub acceleration_psd: f64,
    /// Angular acceleration ((rad/s²)²/Hz).
    pub angular_acceleration_psd: f64,
}

/// How one angle is weighed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AngleNoise {
    /// Variance of the measured angle (rad²).
    pub variance_rad2: f64,
    /// Normalised innovation beyond which the angle's variance grows with it (Huber).
    pub huber_threshold: f64,
    /// Normalised innovation beyond which the angle is rejected.
    pub gate: f64,
}

/// How one angle fared against a model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Outcome {
    /// It updated the state: its innovation (rad) and log-likelihood under the model.
    Used {
        /// Measured − predicted angle (rad).
        innovation_rad: f64,
        /// The predicted angle's own variance `H·P·Hᵀ` (rad²), before the update.
        predicted_var: f64,
        /// Its log-likelihood under the model (Huber density of the normalised innovation).
        log_likelihood: f64,
        /// |innovation| / √(H·P·Hᵀ + σ²).
        normalised: f64,
    },
    /// Its normalised innovation was beyond the gate: its log-likelihood under the model.
    Rejected {
        /// Measured − predicted angle (rad).
        innovation_rad: f64,
        /// The predicted angle's own variance `H·P·Hᵀ` (rad²).
        predicted_var: f64,
        /// Its log-likelihood under the model: how unlikely the model found it.
        log_likelihood: f64,
        /// |innovation| / √(H·P·Hᵀ + σ²).
        normalised: f64,
    },
    /// It could not be predicted (behind its station).
    Unusable,
}

/// Pose, velocities and covariance at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MotionState {
    /// Device time of the state (s).
    pub t_s: f64,
    /// Pen origin in the tracker frame (m).
    pub position: Vector3<f64>,
    /// `tracker_from_pen` rotation.
    pub rotation: UnitQuaternion<f64>,
    /// Velocity of the pen origin (m/s, tracker frame).
    pub velocity: Vector3<f64>,
    /// Angular velocity (rad/s, tracker frame).
    pub angular_velocity: Vector3<f64>,
    /// Covariance of the error state `[δp, δθ, δv, δω]`, with `R = exp([δθ]×)·R̂`.
    pub covariance: Covariance,
}

impl MotionState {
    /// A state at `tracker_from_pen` at rest, as far as is known: the variances given for
    /// the pose (m², rad² per axis), and a pen that may already be moving at 1 m/s and
    /// 3 rad/s per axis.
    pub(crate) fn start(
        t_s: f64,
        tracker_from_pen: &Pose,
        position_var: f64,
        orientation_var: f64,
    ) -> Self {
        let mut covariance = Covariance::zeros();
        for i in 0..3 {
            covariance[(POSITION + i, POSITION + i)] = position_var;
            covariance[(ORIENTATION + i, ORIENTATION + i)] = orientation_var;
            covariance[(VELOCITY + i, VELOCITY + i)] = 1.0;
            covariance[(ANGULAR_VELOCITY + i, ANGULAR_VELOCITY + i)] = 9.0;
        }
        Self {
            t_s,
            position: tracker_from_pen.translation.vector,
            rotation: tracker_from_pen.rotation,
            velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
            covariance,
        }
    }

    /// `tracker_from_pen`.
    pub(crate) fn pose(&self) -> Pose {
        Pose::from_parts(Translation3::from(self.position), self.rotation)
    }

    /// The error state that takes `self` to `other`: `other ⊟ self`.
    pub(crate) fn difference(&self, other: &MotionState) -> StateVector {
        let mut d = StateVector::zeros();
        d.fixed_rows_mut::<3>(POSITION)
            .copy_from(&(other.position - self.position));
        d.fixed_rows_mut::<3>(ORIENTATION)
            .copy_from(&(other.rotation * self.rotation.inverse()).scaled_axis());
        d.fixed_rows_mut::<3>(VELOCITY)
            .copy_from(&(other.velocity - self.velocity));
        d.fixed_rows_mut::<3>(ANGULAR_VELOCITY)
            .copy_from(&(other.angular_velocity - self.angular_velocity));
        d
    }

    /// Moves the state by the error state `d`: `self ⊞ d`.
    pub(crate) fn apply(&mut self, d: &StateVector) {
        self.position += d.fixed_rows::<3>(POSITION);
        self.rotation =
            UnitQuaternion::from_scaled_axis(d.fixed_rows::<3>(ORIENTATION).into_owned())
                * self.rotation;
        self.velocity += d.fixed_rows::<3>(VELOCITY);
        self.angular_velocity += d.fixed_rows::<3>(ANGULAR_VELOCITY);
    }

    /// Moves the state to `t_s` (no-op for earlier times): constant velocity, with white
    /// acceleration noise of `noise`'s densities.
    pub(crate) fn predict_to(&mut self, t_s: f64, noise: &ProcessNoise) {
        let dt = t_s - self.t_s;
        if dt <= 0.0 {
            return;
        }
        self.position += self.velocity * dt;
        self.rotation =
            UnitQuaternion::from_scaled_axis(self.angular_velocity * dt) * self.rotation;
        // P ← F·P·Fᵀ with F = I + dt·(δp ← δv, δθ ← δω), rows then columns.
        let p = &mut self.covariance;
        for c in 0..STATE {
            for i in 0..3 {
                p[(POSITION + i, c)] += dt * p[(VELOCITY + i, c)];
                p[(ORIENTATION + i, c)] += dt * p[(ANGULAR_VELOCITY + i, c)];
            }
        }
        for r in 0..STATE {
            for i in 0..3 {
                p[(r, POSITION + i)] += dt * p[(r, VELOCITY + i)];
                p[(r, ORIENTATION + i)] += dt * p[(r, ANGULAR_VELOCITY + i)];
            }
        }
        let (dt2, dt3) = (dt * dt, dt * dt * dt);
        for (value, rate, q) in [
            (POSITION, VELOCITY, noise.acceleration_psd),
            (
                ORIENTATION,
                ANGULAR_VELOCITY,
                noise.angular_acceleration_psd,
            ),
        ] {
            for i in 0..3 {
                p[(value + i, value + i)] += q * dt3 / 3.0;
                p[(value + i, rate + i)] += q * dt2 / 2.0;
                p[(rate + i, value + i)] += q * dt2 / 2.0;
                p[(rate + i, rate + i)] += q * dt;
            }
        }
        self.t_s = t_s;
    }

    /// Updates the state with one angle (`sweep` of `station`, measured `measured_rad`)
    /// seen by the sensor at `sensor_in_pen`; the state must already be at the angle's time.
    pub(crate) fn update(
        &mut self,
        measured_rad: f64,
        sweep: usize,
        station: &StationModel,
        sensor_in_pen: &Vector3<f64>,
        noise: &AngleNoise,
    ) -> Outcome {
        let lever = self.rotation * sensor_in_pen;
        let q = station.station_from_tracker * Point3::from(self.position + lever);
        let (Some(predicted), Some(gradient)) = (
            station
                .calibration
                .measured_one(station.generation, [q.x, q.y, q.z], sweep),
            ideal_gradient(station.generation, &q.coords, sweep),
        ) else {
            return Outcome::Unusable;
        };
        // dθ/dx in the tracker frame; a rotation δθ moves the sensor by δθ × lever.
        let h_position = station
            .station_from_tracker
            .rotation
            .inverse_transform_vector(&gradient);
        let h_orientation = lever.cross(&h_position);
        let innovation = wrap(measured_rad - predicted);
        let p = &self.covariance;
        let mut ph = StateVector::zeros();
        for r in 0..STATE {
            let mut sum = 0.0;
            for i in 0..3 {
                sum += p[(r, POSITION + i)] * h_position[i]
                    + p[(r, ORIENTATION + i)] * h_orientation[i];
            }
            ph[r] = sum;
        }
        let mut hph = 0.0;
        for i in 0..3 {
            hph += h_position[i] * ph[POSITION + i] + h_orientation[i] * ph[ORIENTATION + i];
        }
        let noise_var = noise.variance_rad2;
        let normalised = innovation.abs() / (hph + noise_var).sqrt();
        // Written so that NaN is rejected.
        let within_gate = normalised <= noise.gate;
        if !within_gate {
            return Outcome::Rejected {
                innovation_rad: innovation,
                predicted_var: hph,
                log_likelihood: log_huber(normalised, hph + noise_var, noise.huber_threshold),
                normalised,
            };
        }
        let weight = if normalised > noise.huber_threshold {
            normalised / noise.huber_threshold
        } else {
            1.0
        };
        let s = hph + noise_var * weight;
        let correction = ph * (innovation / s);
        self.covariance -= ph * ph.transpose() / s;
        self.covariance = (self.covariance + self.covariance.transpose()) * 0.5;
        self.apply(&correction);
        Outcome::Used {
            innovation_rad: innovation,
            predicted_var: hph,
            log_likelihood: log_huber(normalised, hph + noise_var, noise.huber_threshold),
            normalised,
        }
    }

    /// Covariance of the pose alone, `[δp; δθ]` (m, rad), the block of the first six.
    fn pose_covariance(&self) -> Matrix6<f64> {
        self.covariance
            .fixed_view::<6, 6>(POSITION, POSITION)
            .into_owned()
    }

    /// Standard deviation of the pen origin (m): `sqrt(trace)` of the position block.
    pub(crate) fn position_sigma_m(&self) -> f64 {
        pose_refine::position_sigma_m(&self.pose_covariance())
    }

    /// Standard deviation of the orientation (rad): `sqrt(trace)` of its block.
    pub(crate) fn orientation_sigma_rad(&self) -> f64 {
        pose_refine::orientation_sigma_rad(&self.pose_covariance())
    }

    /// Standard deviation of a point `lever_in_tracker` from the pen origin (m).
    pub(crate) fn point_sigma_m(&self, lever_in_tracker: &Vector3<f64>) -> f64 {
        pose_refine::point_sigma_m(&self.pose_covariance(), lever_in_tracker)
    }
}

/// The log-likelihood of a normalised innovation `r` of variance `variance` under a
/// Huber density (Gaussian within `k`, exponential tails beyond): an outlier weighs
/// linearly, not quadratically, against a model.
fn log_huber(r: f64, variance: f64, k: f64) -> f64 {
    let r = r.abs();
    let rho = if r <= k {
        0.5 * r * r
    } else {
        k * r - 0.5 * k * k
    };
    -rho - 0.5 * (TAU * variance).ln()
}

/// The gradient (rad/m, station frame) of the ideal angle of sweep `k` at `q`: LH2 plane
/// `k` is `atan2(y, x) ∓ asin(z·tan(π/6)/r)` (r = √(x² + y²)), LH1 rotor 0 `atan2(y, x)` and
/// rotor 1 `atan2(z, x)`. `None` behind the station.
fn ideal_gradient(generation: Generation, q: &Vector3<f64>, k: usize) -> Option<Vector3<f64>> {
    let (x, y, z) = (q.x, q.y, q.z);
    let r2 = x * x + y * y;
    if x <= 0.0 || r2 <= 0.0 {
        return None;
    }
    Some(match generation {
        Generation::Lh1 if k == 1 => {
            let s2 = x * x + z * z;
            Vector3::new(-z / s2, 0.0, x / s2)
        }
        Generation::Lh1 => Vector3::new(-y / r2, x / r2, 0.0),
        Generation::Lh2 => {
            let r = r2.sqrt();
            let c = FRAC_PI_6.tan();
            let u = z * c / r;
            let root = (1.0 - u * u).max(1e-12).sqrt();
            let du = Vector3::new(-z * c * x / (r2 * r), -z * c * y / (r2 * r), c / r) / root;
            let azimuth = Vector3::new(-y / r2, x / r2, 0.0);
            if k == 0 {
                azimuth - du
            } else {
                azimuth + du
            }
        }
    })
}

/// An angle difference wrapped into (−π, π].
fn wrap(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w == -PI {
        PI
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NOISE: ProcessNoise = ProcessNoise {
        acceleration_psd: 10.0,
        angular_acceleration_psd: 30.0,
    };

    #[test]
    fn wrap_keeps_differences_in_one_turn() {
        assert!((wrap(0.1) - 0.1).abs() < 1e-15);
        assert!((wrap(TAU + 0.1) - 0.1).abs() < 1e-12);
        assert!((wrap(-TAU - 0.1) + 0.1).abs() < 1e-12);
        assert_eq!(wrap(-PI), PI);
    }

    #[test]
    fn the_gradient_is_the_ideal_models_derivative() {
        let zero = StationCalibration::default();
        for generation in [Generation::Lh1, Generation::Lh2] {
            for q in [
                Vector3::new(2.0, 0.3, -0.4),
                Vector3::new(1.5, -0.9, 0.7),
                Vector3::new(3.0, 0.1, 1.2),
            ] {
                for k in 0..2 {
                    let g = ideal_gradient(generation, &q, k).unwrap();
                    let angle = |p: Vector3<f64>| {
                        zero.measured_one(generation, [p.x, p.y, p.z], k).unwrap()
                    };
                    for axis in 0..3 {
                        let mut step = Vector3::zeros();
                        step[axis] = 1e-6;
                        let numeric = (angle(q + step) - angle(q - step)) / 2e-6;
                        assert!(
                            (numeric - g[axis]).abs() < 1e-6,
                            "{generation:?} sweep {k} axis {axis}: {numeric} vs {}",
                            g[axis]
                        );
                    }
                }
            }
        }
        assert!(ideal_gradient(Generation::Lh2, &Vector3::new(-1.0, 0.0, 0.0), 0).is_none());
    }

    #[test]
    fn prediction_grows_the_position_by_the_velocity_and_its_noise() {
        let mut state = MotionState::start(0.0, &Pose::identity(), 1e-6, 1e-6);
        state.velocity = Vector3::new(1.0, 0.0, 0.0);
        let before = state.covariance;
        state.predict_to(0.01, &NOISE);
        assert!((state.position.x - 0.01).abs() < 1e-15);
        // var(p) = var(p0) + dt²·var(v0) + q·dt³/3, cov(p, v) = dt·var(v0) + q·dt²/2.
        let expected = before[(0, 0)] + 1e-4 * before[(6, 6)] + 10.0 * 1e-6 / 3.0;
        assert!((state.covariance[(0, 0)] - expected).abs() < 1e-15);
        let expected_cross = 0.01 * before[(6, 6)] + 10.0 * 1e-4 / 2.0;
        assert!((state.covariance[(0, 6)] - expected_cross).abs() < 1e-15);
        assert_eq!(state.covariance, state.covariance.transpose());
        // Earlier times do not move it back.
        let after = state;
        state.predict_to(0.005, &NOISE);
        assert_eq!(state, after);
    }

    #[test]
    fn difference_and_apply_are_inverse() {
        let a = MotionState::start(
            0.0,
            &Pose::from_parts(
                Translation3::new(0.1, 0.2, 0.3),
                UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
            ),
            1e-6,
            1e-6,
        );
        let mut b = a;
        b.position += Vector3::new(0.01, -0.02, 0.005);
        b.rotation = UnitQuaternion::from_euler_angles(0.02, -0.01, 0.03) * b.rotation;
        b.velocity = Vector3::new(0.5, 0.0, -0.1);
        let d = a.difference(&b);
        let mut c = a;
        c.apply(&d);
        assert!((c.position - b.position).norm() < 1e-15);
        assert!(c.rotation.angle_to(&b.rotation) < 1e-12);
        assert!((c.velocity - b.velocity).norm() < 1e-15);
    }
}
