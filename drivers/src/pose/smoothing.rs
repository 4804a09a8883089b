//! Optional smoothing of solved pen poses: a constant-velocity Kalman filter per axis for
//! the position, and the same on the rotation-vector error for the orientation (a
//! multiplicative filter: the error is folded into the estimate after every update).
//!
//! The measurement noise of each sample is the solver's own standard deviation, so precise
//! samples pull hard and loose ones little. The raw solution stays available to the
//! caller; the filter only returns a second pose. Nothing here allocates.

use base::frames::Pose;
use nalgebra::{UnitQuaternion, Vector3};

/// Settings of the filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmootherConfig {
    /// Standard deviation of the pen's linear acceleration (m/s²): larger follows faster.
    pub acceleration_m_s2: f64,
    /// Standard deviation of the pen's angular acceleration (rad/s²).
    pub angular_acceleration_rad_s2: f64,
    /// Smallest position measurement noise assumed per axis (m).
    pub min_position_noise_m: f64,
    /// Smallest orientation measurement noise assumed per axis (rad).
    pub min_orientation_noise_rad: f64,
    /// A gap between samples longer than this restarts the filter (s).
    pub max_gap_s: f64,
}

impl Default for SmootherConfig {
    fn default() -> Self {
        // A hand guiding a pen towards a point: about 1 m/s² and 10 rad/s²; the floor is
        // about the deck's quantisation limit.
        Self {
            acceleration_m_s2: 1.0,
            angular_acceleration_rad_s2: 10.0,
            min_position_noise_m: 2e-5,
            min_orientation_noise_rad: 1e-3,
            max_gap_s: 0.25,
        }
    }
}

/// One axis of a constant-velocity filter: value, rate and their covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Axis {
    value: f64,
    rate: f64,
    /// Covariance `[[p_vv, p_vr], [p_vr, p_rr]]`.
    p: [f64; 3],
}

impl Axis {
    fn start(value: f64, variance: f64) -> Self {
        Self {
            value,
            rate: 0.0,
            // An unknown rate: 1 m/s (or rad/s) of standard deviation.
            p: [variance, 0.0, 1.0],
        }
    }

    fn predict(&mut self, dt: f64, accel_sigma: f64) {
        let [pvv, pvr, prr] = self.p;
        let q = accel_sigma * accel_sigma;
        self.value += self.rate * dt;
        self.p = [
            pvv + 2.0 * dt * pvr + dt * dt * prr + q * dt.powi(4) / 4.0,
            pvr + dt * prr + q * dt.powi(3) / 2.0,
            prr + q * dt * dt,
        ];
    }

    /// Updates with a measurement of the value (its innovation and variance).
    fn update(&mut self, innovation: f64, variance: f64) {
        let [pvv, pvr, prr] = self.p;
        let s = pvv + variance;
        let (k_value, k_rate) = (pvv / s, pvr / s);
        self.value += k_value * innovation;
        self.rate += k_rate * innovation;
        self.p = [
            (1.0 - k_value) * pvv,
            (1.0 - k_value) * pvr,
            prr - k_rate * pvr,
        ];
    }
}

/// Constant-velocity smoother of `tracker_from_pen`.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseSmoother {
    config: SmootherConfig,
    state: Option<SmootherState>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct SmootherState {
    t_s: f64,
    position: [Axis; 3],
    rotation: UnitQuaternion<f64>,
    /// Rotation-vector error and angular rate per tracker axis (value folded in after each
    /// update, so only the rate and covariance carry over).
    orientation: [Axis; 3],
}

impl PoseSmoother {
    /// A filter that has seen nothing yet.
    pub fn new(config: SmootherConfig) -> Self {
        Self {
            config,
            state: None,
        }
    }

    /// Adds a solved pose at pen time `t_s` (s) with the solver's position and orientation
    /// standard deviations (m, rad; totals over three axes); returns the smoothed pose.
    pub fn update(
        &mut self,
        t_s: f64,
        measured: &Pose,
        position_sigma_m: f64,
        orientation_sigma_rad: f64,
    ) -> Pose {
        let c = self.config;
        let position_var = (position_sigma_m / 3f64.sqrt())
            .max(c.min_position_noise_m)
            .powi(2);
        let orientation_var = (orientation_sigma_rad / 3f64.sqrt())
            .max(c.min_orientation_noise_rad)
            .powi(2);
        let t = measured.translation.vector;
        let restart = self.state.as_ref().is_none_or(|s| {
            let continues = t_s > s.t_s && t_s - s.t_s <= c.max_gap_s;
            !continues
        });
        if restart {
            self.state = Some(SmootherState {
                t_s,
                position: [0, 1, 2].map(|i| Axis::start(t[i], position_var)),
                rotation: measured.rotation,
                orientation: [0, 1, 2].map(|_| Axis::start(0.0, orientation_var)),
            });
            return *measured;
        }
        let Some(s) = self.state.as_mut() else {
            return *measured;
        };
        let dt = t_s - s.t_s;
        s.t_s = t_s;
        for (i, axis) in s.position.iter_mut().enumerate() {
            axis.predict(dt, c.acceleration_m_s2);
            axis.update(t[i] - axis.value, position_var);
        }
        let mut spin = Vector3::zeros();
        for (i, axis) in s.orientation.iter_mut().enumerate() {
            axis.predict(dt, c.angular_acceleration_rad_s2);
            // The predicted turn goes into the estimate; the error state restarts at zero.
            spin[i] = axis.value;
            axis.value = 0.0;
        }
        let predicted = UnitQuaternion::from_scaled_axis(spin) * s.rotation;
        let innovation = (measured.rotation * predicted.inverse()).scaled_axis();
        let mut correction = Vector3::zeros();
        for (i, axis) in s.orientation.iter_mut().enumerate() {
            axis.update(innovation[i], orientation_var);
            correction[i] = axis.value;
            axis.value = 0.0;
        }
        s.rotation = UnitQuaternion::from_scaled_axis(correction) * predicted;
        let p = Vector3::new(
            s.position[0].value,
            s.position[1].value,
            s.position[2].value,
        );
        Pose::from_parts(p.into(), s.rotation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Variance ratios (raw / smoothed) of position and orientation for a still, noisy pen.
    fn still_pen_variance_ratios(config: SmootherConfig) -> (f64, f64) {
        let mut rng = base::rng::Rng::new(5);
        let mut smoother = PoseSmoother::new(config);
        let truth = Pose::new(Vector3::new(0.1, 0.2, 0.3), Vector3::new(0.1, 0.0, 0.2));
        let (sigma_p, sigma_r) = (2e-3, 0.1);
        let (mut raw, mut smooth) = (0.0, 0.0);
        let (mut raw_angle, mut smooth_angle) = (0.0, 0.0);
        for i in 0..1200 {
            let noise = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian());
            let spin = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian());
            let measured = Pose::from_parts(
                (truth.translation.vector + noise * sigma_p / 3f64.sqrt()).into(),
                UnitQuaternion::from_scaled_axis(spin * sigma_r / 3f64.sqrt()) * truth.rotation,
            );
            let out = smoother.update(i as f64 / 120.0, &measured, sigma_p, sigma_r);
            if i >= 200 {
                raw += (measured.translation.vector - truth.translation.vector).norm_squared();
                smooth += (out.translation.vector - truth.translation.vector).norm_squared();
                raw_angle += measured.rotation.angle_to(&truth.rotation).powi(2);
                smooth_angle += out.rotation.angle_to(&truth.rotation).powi(2);
            }
        }
        (raw / smooth, raw_angle / smooth_angle)
    }

    #[test]
    fn smoothing_cuts_the_noise_of_a_still_pen_and_follows_a_moving_one() {
        let (position, orientation) = still_pen_variance_ratios(SmootherConfig::default());
        assert!(
            position > 4.0 && orientation > 4.0,
            "{position} {orientation}"
        );
        let gentle = SmootherConfig {
            acceleration_m_s2: 0.1,
            angular_acceleration_rad_s2: 1.0,
            ..SmootherConfig::default()
        };
        let (position, orientation) = still_pen_variance_ratios(gentle);
        assert!(
            position > 10.0 && orientation > 10.0,
            "{position} {orientation}"
        );
        let mut smoother = PoseSmoother::new(SmootherConfig::default());

        // Moving at 0.2 m/s and turning at 1 rad/s, noise-free: no lag once it has locked on.
        for i in 0..600 {
            let t = i as f64 / 120.0;
            let pose = Pose::new(Vector3::new(0.2 * t, 0.0, 0.1), Vector3::new(0.0, 0.0, t));
            let out = smoother.update(t, &pose, 1e-4, 1e-3);
            if i > 240 {
                assert!((out.translation.vector - pose.translation.vector).norm() < 1e-4);
                assert!(out.rotation.angle_to(&pose.rotation) < 1e-3);
            }
        }
    }
}
