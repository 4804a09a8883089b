//! Two motion models of the pen, mixed angle by angle: a pen held still (little process
//! noise: the poses of a resting pen average over many sweeps) and a pen waved by hand
//! (large process noise: it follows 3 m/s without lag). An interacting multiple model
//! (Blom and Bar-Shalom's IMM): before each angle the models exchange their estimates by
//! the probability that the pen started or stopped moving since the last one; each model
//! takes the angle; the model probabilities follow how well each predicted it. The
//! published estimate is their probability-weighted mixture. One angle moves the odds by
//! a bounded amount and the likelihoods have Huber tails, so that one reflection does not
//! set a resting pen moving while a turn of angles that all misfit does. Nothing here
//! allocates.

use crate::pose::motion_model::{
    AngleNoise, Covariance, MotionState, Outcome, ProcessNoise, StateVector, StationModel,
};
use nalgebra::Vector3;

/// Index of the resting model.
pub(crate) const STILL: usize = 0;
/// Index of the moving model.
pub(crate) const MOVING: usize = 1;

/// A model probability never falls below this, so that either can take over at once.
const MIN_PROBABILITY: f64 = 1e-6;

/// Most log-odds one angle moves between the models (nats).
const MAX_EVIDENCE: f64 = 3.0;

/// The models interact once this much time has passed since they last did (s): the angles
/// of one block are microseconds apart, where a pen switches mode with a chance of 10⁻⁶.
const MIX_INTERVAL_S: f64 = 5e-4;

/// Settings of the mixture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MixtureConfig {
    /// Process noise of the model of a pen held still.
    pub still: ProcessNoise,
    /// Process noise of the model of a pen waved by hand.
    pub moving: ProcessNoise,
    /// Rate at which a still pen starts moving (1/s).
    pub start_rate_hz: f64,
    /// Rate at which a moving pen comes to rest (1/s).
    pub stop_rate_hz: f64,
}

/// The two models and their probabilities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Mixture {
    models: [MotionState; 2],
    probability: [f64; 2],
    /// Device time the models last interacted (s).
    mixed_s: f64,
}

impl Mixture {
    /// Both models at `state`; a pen just found is taken as still, nine to one (a moving
    /// one misfits every angle of the next turn and tips the odds within it).
    pub(crate) fn start(state: MotionState) -> Self {
        Self {
            models: [state; 2],
            probability: [0.9, 0.1],
            mixed_s: state.t_s,
        }
    }

    /// Device time of the estimate (s).
    pub(crate) fn t_s(&self) -> f64 {
        self.models[STILL].t_s
    }

    /// Probability that the pen is moving.
    pub(crate) fn moving_probability(&self) -> f64 {
        self.probability[MOVING]
    }

    /// Takes one angle at its light time `t_s`: mixes and predicts both models to it,
    /// updates both, and weighs them by how well they predicted it. Returns the outcome of
    /// the more probable model (before this angle): `Rejected` only when both rejected it.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn step(
        &mut self,
        t_s: f64,
        measured_rad: f64,
        sweep: usize,
        station: &StationModel,
        sensor_in_pen: &Vector3<f64>,
        noise: &AngleNoise,
        config: &MixtureConfig,
    ) -> Outcome {
        if t_s - self.mixed_s >= MIX_INTERVAL_S {
            self.mix(t_s - self.mixed_s, config);
            self.mixed_s = t_s;
        }
        if t_s > self.t_s() {
            self.models[STILL].predict_to(t_s, &config.still);
            self.models[MOVING].predict_to(t_s, &config.moving);
        }
        let leading = self.leading();
        let outcomes = [STILL, MOVING]
            .map(|j| self.models[j].update(measured_rad, sweep, station, sensor_in_pen, noise));
        let scored = outcomes.map(|o| match o {
            Outcome::Used {
                log_likelihood,
                normalised,
                ..
            }
            | Outcome::Rejected {
                log_likelihood,
                normalised,
                ..
            } => Some((log_likelihood, normalised)),
            Outcome::Unusable => None,
        });
        // One angle moves the odds by at most e^±MAX_EVIDENCE: a pen that starts moving
        // misfits every angle of a turn, a reflection only one. An angle both models
        // reject is no evidence for either.
        if let [Some((still, r_still)), Some((moving, r_moving))] = scored {
            if r_still.min(r_moving) <= noise.gate {
                let evidence = (moving - still).clamp(-MAX_EVIDENCE, MAX_EVIDENCE);
                let odds = self.probability[MOVING] / self.probability[STILL] * evidence.exp();
                let moving = (odds / (1.0 + odds)).clamp(MIN_PROBABILITY, 1.0 - MIN_PROBABILITY);
                if moving.is_finite() {
                    self.probability = [1.0 - moving, moving];
                }
            }
        }
        self.outcome(outcomes, leading)
    }

    /// The outcome of the leading model, or the other's where only it used the angle.
    fn outcome(&self, outcomes: [Outcome; 2], leading: usize) -> Outcome {
        match (outcomes[leading], outcomes[1 - leading]) {
            (used @ Outcome::Used { .. }, _) => used,
            (_, used @ Outcome::Used { .. }) => used,
            (rejected @ Outcome::Rejected { .. }, _) => rejected,
            (_, other) => other,
        }
    }

    /// The IMM interaction over `dt` seconds: each model starts from the mixture of both,
    /// weighted by the chance that the pen was in the other mode and switched.
    fn mix(&mut self, dt: f64, config: &MixtureConfig) {
        let start = 1.0 - (-config.start_rate_hz * dt).exp();
        let stop = 1.0 - (-config.stop_rate_hz * dt).exp();
        // switch[i][j]: probability of going from model i to model j.
        let switch = [[1.0 - start, start], [stop, 1.0 - stop]];
        let predicted =
            [0, 1].map(|j| switch[0][j] * self.probability[0] + switch[1][j] * self.probability[1]);
        let previous = self.models;
        for j in 0..2 {
            if predicted[j] <= 0.0 {
                continue;
            }
            let weights = [0, 1].map(|i| switch[i][j] * self.probability[i] / predicted[j]);
            self.models[j] = blend(&previous, &weights, j);
        }
        self.probability = predicted;
    }

    /// The probability-weighted mixture of the two models.
    pub(crate) fn combined(&self) -> MotionState {
        blend(&self.models, &self.probability, self.leading())
    }

    /// The more probable model (still on a tie).
    fn leading(&self) -> usize {
        if self.probability[MOVING] > self.probability[STILL] {
            MOVING
        } else {
            STILL
        }
    }
}

/// The mixture of `models` with `weights` (summing to 1), its mean taken in the error
/// state about `models[reference]` and its covariance with the spread of the means.
fn blend(models: &[MotionState; 2], weights: &[f64; 2], reference: usize) -> MotionState {
    let base = models[reference];
    let deltas = [0, 1].map(|i| base.difference(&models[i]));
    let mean: StateVector = deltas[0] * weights[0] + deltas[1] * weights[1];
    let mut covariance = Covariance::zeros();
    for i in 0..2 {
        let spread = deltas[i] - mean;
        covariance += (models[i].covariance + spread * spread.transpose()) * weights[i];
    }
    let mut blended = base;
    blended.apply(&mean);
    blended.covariance = covariance;
    blended
}

#[cfg(test)]
mod tests {
    use super::*;
    use base::frames::Pose;
    use nalgebra::{Translation3, UnitQuaternion};

    fn config() -> MixtureConfig {
        MixtureConfig {
            still: ProcessNoise {
                acceleration_psd: 1e-3,
                angular_acceleration_psd: 1e-3,
            },
            moving: ProcessNoise {
                acceleration_psd: 10.0,
                angular_acceleration_psd: 30.0,
            },
            start_rate_hz: 1.0,
            stop_rate_hz: 1.0,
        }
    }

    #[test]
    fn blending_equal_models_changes_nothing() {
        let state = MotionState::start(
            0.0,
            &Pose::from_parts(
                Translation3::new(0.1, 0.2, 0.3),
                UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
            ),
            1e-4,
            1e-3,
        );
        let blended = blend(&[state; 2], &[0.3, 0.7], 0);
        assert!((blended.position - state.position).norm() < 1e-15);
        assert!(blended.rotation.angle_to(&state.rotation) < 1e-12);
        assert!((blended.covariance - state.covariance).norm() < 1e-12);
    }

    #[test]
    fn blending_adds_the_spread_of_the_means() {
        let a = MotionState::start(0.0, &Pose::identity(), 1e-6, 1e-6);
        let mut b = a;
        b.position.x = 0.02;
        let blended = blend(&[a, b], &[0.5, 0.5], 0);
        assert!((blended.position.x - 0.01).abs() < 1e-15);
        // 1e-6 of each model plus the spread: 0.5·0.01² twice.
        assert!((blended.covariance[(0, 0)] - (1e-6 + 1e-4)).abs() < 1e-15);
    }

    #[test]
    fn mixing_keeps_the_probabilities_a_distribution() {
        let mut mixture = Mixture::start(MotionState::start(0.0, &Pose::identity(), 1e-6, 1e-6));
        mixture.probability = [0.9, 0.1];
        mixture.mix(0.5, &config());
        let [still, moving] = mixture.probability;
        assert!((still + moving - 1.0).abs() < 1e-15);
        // Half a second at 1/s each way: e^-0.5 of each stays.
        let stay = (-0.5f64).exp();
        assert!((still - (0.9 * stay + 0.1 * (1.0 - stay))).abs() < 1e-12);
    }
}
