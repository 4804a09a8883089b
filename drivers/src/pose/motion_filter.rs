//! The pen tracked angle by angle: every measured sweep angle updates one estimate of the
//! pen's pose and velocities at the instant its light hit the sensor.
//!
//! Why: the angles of one LH2 rotor turn are not simultaneous. The two light planes of a
//! rotor cross a sensor about a third of a period (~7 ms) apart, and the other station
//! sweeps in between; at 2 m/s, 7 ms is 14 mm. A solver that takes one turn's angles as one
//! instant ([`crate::pose::solver`]) mixes poses; this filter predicts each angle at its own
//! time, so a turn of one station, or one with a sensor or a plane missing, still updates
//! the estimate.
//!
//! How (the scheme of the Crazyflie's `kalman_core` sweep-angle update and of libsurvive's
//! per-light trackers, written anew here):
//! - each angle is an error-state Kalman update of two constant-velocity models, one of a
//!   pen held still and one of a pen waved by hand, mixed as an interacting multiple model
//!   ([`crate::pose::motion_mixture`], [`crate::pose::motion_model`]): at rest the poses
//!   average over many sweeps, moving they follow without lag;
//! - angles arrive out of order (a turn is delivered when its second plane ends, after the
//!   other station's newer angles), so the filter keeps the angles of the last
//!   `replay_window_s` and replays them in light-time order from a checkpoint on every
//!   update: each angle meets the estimate at its own time, exactly;
//! - an angle whose innovation is beyond `gate` standard deviations is rejected and
//!   counted; beyond `huber_threshold` its variance is inflated (a Huber weight), so a
//!   station whose geometry is a little off still counts, but less;
//! - the per-sweep solver starts the filter, and starts it again when the estimate is lost:
//!   it rejected most angles of several updates in a row, heard nothing for
//!   `max_silence_s`, is known worse than `lost_position_sigma_m`, or a two-station solve
//!   puts the pen far from it.
//!
//! The published pose is the estimate at the light time of the newest angle received: no
//! lag beyond the light's own. Fixed-size buffers: nothing here allocates.

use crate::lighthouse::calibration::StationCalibration;
use crate::lighthouse::lh2::CHANNELS;
use crate::pose::motion_mixture::{Mixture, MixtureConfig};
use crate::pose::motion_model::{AngleNoise, MotionState, Outcome, ProcessNoise, StationModel};
use crate::pose::pen::{PenProfile, MAX_PEN_SENSORS};
use crate::pose::solver::PenSolution;
use crate::pose::stations::StationSet;
use nalgebra::{Point3, Vector3};
use shm_types::PenStatus;

/// Angles kept for replay: 30 ms of two stations' turns (about 800 angles per second) with
/// room to spare; when full, the oldest are committed early.
const MAX_PENDING: usize = 96;

/// Most angles one rotor turn (or LH1 sweep) of one station gives: two planes per sensor.
pub const MAX_TURN_ANGLES: usize = 2 * MAX_PEN_SENSORS;

/// Device ticks per second (24 MHz).
const TICKS_PER_S: f64 = 24e6;

/// The first two-station solves whose median residual sets the angles' variance (about
/// half a second).
const WARM_UP_SOLVES: usize = 32;

/// One sweep angle of one sensor, as measured (no calibration applied), at its light time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlaneAngle {
    /// Station id (LH2: channel − 1).
    pub station: u8,
    /// Sensor id (index into the pen profile).
    pub sensor: u8,
    /// LH2: the light plane (0 the first of the turn); LH1: the rotor (0 horizontal).
    pub sweep: u8,
    /// When the light hit the sensor (unwrapped 24 MHz device ticks, fractional).
    pub t_ticks: f64,
    /// The measured angle (rad), as the station's calibration model predicts it.
    pub measured_rad: f64,
}

/// Settings of the motion filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterConfig {
    /// Standard deviation of one measured angle (rad): the deck's timing and the stations'
    /// geometry together (stations refined by `calibrate geometry` leave 43 µrad at rest).
    /// A floor: the first two-station solves' median residual, where larger, is used.
    pub angle_sigma_rad: f64,
    /// Spectral density of the linear acceleration of a pen waved by hand ((m/s²)²/Hz):
    /// how fast a hand may change the pen's velocity. Larger follows faster, smooths less.
    pub acceleration_psd: f64,
    /// Spectral density of its angular acceleration ((rad/s²)²/Hz).
    pub angular_acceleration_psd: f64,
    /// Spectral density of the linear acceleration of a pen held still ((m/s²)²/Hz).
    pub still_acceleration_psd: f64,
    /// Spectral density of the angular acceleration of a pen held still ((rad/s²)²/Hz).
    pub still_angular_acceleration_psd: f64,
    /// Rate at which a still pen starts moving (1/s).
    pub start_rate_hz: f64,
    /// Rate at which a moving pen comes to rest (1/s).
    pub stop_rate_hz: f64,
    /// Normalised innovation beyond which an angle's variance grows with it (Huber weight).
    pub huber_threshold: f64,
    /// Normalised innovation beyond which an angle is rejected as an outlier.
    pub gate: f64,
    /// How long angles are kept to be replayed in light-time order (s): longer than the
    /// latest an angle arrives after a newer one (one rotor turn, ~20 ms).
    pub replay_window_s: f64,
    /// With no angle accepted for this long (s) the estimate is dropped and the solver
    /// starts it again.
    pub max_silence_s: f64,
    /// Updates in a row that reject at least half their angles before the estimate is
    /// taken as lost.
    pub restart_after_rejecting: u32,
    /// Largest standard deviation of the pen origin of an `ok` pose (m).
    pub max_position_sigma_m: f64,
    /// A new estimate's poses are `ok` only once its pen origin is known to this (m): the
    /// first sweeps after a start pull it by centimetres.
    pub converged_position_sigma_m: f64,
    /// Largest standard deviation of the tip of an `ok` pose (m).
    pub max_tip_sigma_m: f64,
    /// Beyond this standard deviation of the pen origin (m) the estimate is dropped: the
    /// linearisation no longer holds. Between the two the filter keeps tracking and reports
    /// its poses `degenerate`, as while one station sees a pen far away.
    pub lost_position_sigma_m: f64,
    /// A two-station solve farther than this from the estimate (m) starts the filter
    /// again: more than a solve's mixing of a turn's times puts it off a pen at 4 m/s
    /// (20 ms × 4 m/s is 8 cm).
    pub max_solve_disagreement_m: f64,
}

impl Default for FilterConfig {
    fn default() -> Self {
        Self {
            angle_sigma_rad: 2e-4,
            acceleration_psd: 10.0,
            angular_acceleration_psd: 30.0,
            still_acceleration_psd: 1e-3,
            still_angular_acceleration_psd: 1e-2,
            start_rate_hz: 1.0,
            stop_rate_hz: 1.0,
            huber_threshold: 3.0,
            gate: 10.0,
            replay_window_s: 0.03,
            max_silence_s: 0.1,
            restart_after_rejecting: 3,
            max_position_sigma_m: 0.05,
            converged_position_sigma_m: 0.01,
            max_tip_sigma_m: 0.05,
            lost_position_sigma_m: 0.2,
            max_solve_disagreement_m: 0.1,
        }
    }
}

impl FilterConfig {
    fn mixture(&self) -> MixtureConfig {
        MixtureConfig {
            still: ProcessNoise {
                acceleration_psd: self.still_acceleration_psd,
                angular_acceleration_psd: self.still_angular_acceleration_psd,
            },
            moving: ProcessNoise {
                acceleration_psd: self.acceleration_psd,
                angular_acceleration_psd: self.angular_acceleration_psd,
            },
            start_rate_hz: self.start_rate_hz,
            stop_rate_hz: self.stop_rate_hz,
        }
    }
}

/// What the filter has done so far (all monotonically increasing).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FilterCounters {
    /// Angles that updated the estimate (each counted once, when it first arrived).
    pub angles_used: u64,
    /// Angles rejected by the gate.
    pub angles_rejected: u64,
    /// Angles older than the replay window when they arrived (not used).
    pub angles_late: u64,
    /// Starts from the solver's pose, the first included.
    pub starts: u64,
    /// Estimates dropped as lost (each is followed by a start when the solver has a pose).
    pub losses: u64,
}

/// One angle waiting in the replay buffer.
#[derive(Debug, Clone, Copy, Default)]
struct Pending {
    angle: PlaneAngle,
    /// Light time (s).
    t_s: f64,
    /// Arrived with the current update (its outcome is this update's).
    fresh: bool,
}

/// What one update's own angles did.
#[derive(Debug, Clone, Copy, Default)]
struct Batch {
    used: u32,
    rejected: u32,
    innovation_sq_sum: f64,
    sensor_mask: u32,
    station_mask: u32,
}

/// The motion filter of one pen.
#[derive(Debug, Clone)]
pub struct MotionFilter {
    config: FilterConfig,
    mixture_config: MixtureConfig,
    sensors_in_pen: [Vector3<f64>; MAX_PEN_SENSORS],
    sensor_count: usize,
    tip_in_pen: Vector3<f64>,
    stations: [Option<StationModel>; CHANNELS],
    /// The estimate with every angle up to its time folded in for good.
    checkpoint: Option<Mixture>,
    /// The estimate after the last replay (at the newest angle's time).
    current: Option<Mixture>,
    pending: [Pending; MAX_PENDING],
    pending_len: usize,
    /// Device time of the last accepted angle (s).
    last_accepted_s: f64,
    rejecting_streak: u32,
    /// Whether the estimate has converged since its start.
    converged: bool,
    /// How the angles are weighed.
    angle_noise: AngleNoise,
    /// The RMS residuals (rad) of the first two-station `ok` solves, and how many.
    warm_up_residuals: [f64; WARM_UP_SOLVES],
    warm_up_count: usize,
    counters: FilterCounters,
}

impl MotionFilter {
    /// A filter for `profile` in the volume of `stations`; each station's angles are
    /// predicted through its calibration (none: the ideal model) until
    /// [`MotionFilter::set_calibration`] gives another.
    pub fn new(profile: &PenProfile, stations: &StationSet, config: FilterConfig) -> Self {
        let mut sensors_in_pen = [Vector3::zeros(); MAX_PEN_SENSORS];
        let sensor_count = profile.sensors_in_pen.len().min(MAX_PEN_SENSORS);
        for (slot, sensor) in sensors_in_pen.iter_mut().zip(&profile.sensors_in_pen) {
            *slot = sensor.coords;
        }
        let mut models = [None; CHANNELS];
        for station in &stations.stations {
            if let Some(slot) = models.get_mut(station.id as usize) {
                *slot = Some(StationModel {
                    station_from_tracker: station.tracker_from_station.inverse(),
                    calibration: station.calibration.unwrap_or_default(),
                    generation: stations.generation,
                });
            }
        }
        Self {
            mixture_config: config.mixture(),
            config,
            sensors_in_pen,
            sensor_count,
            tip_in_pen: profile.tip_in_pen.coords,
            stations: models,
            checkpoint: None,
            current: None,
            pending: [Pending::default(); MAX_PENDING],
            pending_len: 0,
            last_accepted_s: f64::NEG_INFINITY,
            rejecting_streak: 0,
            converged: false,
            warm_up_residuals: [0.0; WARM_UP_SOLVES],
            warm_up_count: 0,
            angle_noise: AngleNoise {
                variance_rad2: config.angle_sigma_rad * config.angle_sigma_rad,
                huber_threshold: config.huber_threshold,
                gate: config.gate,
            },
            counters: FilterCounters::default(),
        }
    }

    /// Counters so far.
    pub fn counters(&self) -> FilterCounters {
        self.counters
    }

    /// Probability that the pen is moving (its two models' mixture; `None` while no
    /// estimate is held).
    pub fn moving_probability(&self) -> Option<f64> {
        self.current.as_ref().map(Mixture::moving_probability)
    }

    /// Predicts station `station`'s angles through `calibration` from now on (a broadcast
    /// that arrived after the start).
    pub fn set_calibration(&mut self, station: u8, calibration: StationCalibration) {
        if let Some(Some(model)) = self.stations.get_mut(station as usize) {
            model.calibration = calibration;
        }
    }

    /// Forgets the estimate and the pending angles (the device's clock restarted): the
    /// solver starts it again.
    pub fn reset(&mut self) {
        self.drop_estimate();
        self.pending_len = 0;
    }

    /// Fuses the angles of one sweep; `solve` is the per-sweep solver's pose of the same
    /// sweep, which starts (and restarts) the filter. Returns the filter's pose at the
    /// newest angle's light time: `ok` when some of these angles updated it and it is known
    /// well enough; otherwise why not (no angles: occluded; all rejected: diverged; no
    /// estimate: the solver's status, `too_few_sensors` where the solver had a pose; too
    /// uncertain, or not yet converged since its start: degenerate).
    pub fn update(&mut self, angles: &[PlaneAngle], solve: &PenSolution) -> PenSolution {
        self.hear_solve(solve);
        let arrived = self.receive(angles);
        if let (Some(_), Some(newest)) = (&self.current, self.newest_s()) {
            if newest - self.last_accepted_s > self.config.max_silence_s {
                self.lose();
            }
        }
        let mut started = self.checkpoint.is_none() && self.start_from(solve);
        let mut batch = self.replay();
        let rejecting = batch.rejected > 0 && 2 * batch.rejected >= batch.rejected + batch.used;
        self.rejecting_streak = if rejecting {
            self.rejecting_streak + 1
        } else if batch.used > 0 {
            0
        } else {
            self.rejecting_streak
        };
        if !started && self.is_lost(solve) {
            // The first replay's counts go with its estimate: the second counts the fresh
            // angles.
            self.lose();
            started = self.start_from(solve);
            batch = self.replay();
        }
        for p in &mut self.pending[..self.pending_len] {
            p.fresh = false;
        }
        let estimate = self.current.as_ref().map(Mixture::combined);
        if let Some(estimate) = &estimate {
            self.converged |= estimate.position_sigma_m() <= self.config.converged_position_sigma_m;
        }
        self.counters.angles_used += u64::from(batch.used);
        self.counters.angles_rejected += u64::from(batch.rejected);
        self.solution(estimate.as_ref(), arrived, &batch, started, solve)
    }

    /// Sets the angles' variance from the first two-station solves: stations whose
    /// geometry disagrees by millimetres leave every solve a residual of milliradians, even
    /// at rest, and weighing their angles as if exact would make the filter chase each
    /// station in turn (a resting pen would jitter by centimetres). The median residual of
    /// the first [`WARM_UP_SOLVES`] two-station `ok` solves is that floor; later solves do
    /// not change it, for a moving pen's solves mix times and have larger residuals.
    fn hear_solve(&mut self, solve: &PenSolution) {
        let n = self.warm_up_count;
        if n >= WARM_UP_SOLVES
            || solve.status != PenStatus::Ok
            || solve.station_mask.count_ones() < 2
        {
            return;
        }
        self.warm_up_residuals[n] = solve.rms_residual_rad;
        self.warm_up_count += 1;
        let mut kept = self.warm_up_residuals;
        let kept = &mut kept[..n + 1];
        kept.sort_by(f64::total_cmp);
        let median = kept[n / 2];
        let floor = self.config.angle_sigma_rad * self.config.angle_sigma_rad;
        self.angle_noise.variance_rad2 = floor.max(median * median);
    }

    /// Adds the usable angles to the replay buffer, sorted by light time; how many.
    fn receive(&mut self, angles: &[PlaneAngle]) -> u32 {
        let mut arrived = 0;
        for angle in angles {
            let known_station = matches!(self.stations.get(angle.station as usize), Some(Some(_)));
            if angle.sensor as usize >= self.sensor_count || !known_station {
                continue;
            }
            let t_s = angle.t_ticks / TICKS_PER_S;
            if self.checkpoint.is_some_and(|c| t_s < c.t_s()) {
                self.counters.angles_late += 1;
                continue;
            }
            if self.pending_len == MAX_PENDING {
                self.commit_oldest();
            }
            self.pending[self.pending_len] = Pending {
                angle: *angle,
                t_s,
                fresh: true,
            };
            self.pending_len += 1;
            arrived += 1;
        }
        // Insertion sort: the buffer is sorted but for the newest turn.
        let pending = &mut self.pending[..self.pending_len];
        for i in 1..pending.len() {
            let mut j = i;
            while j > 0 && pending[j - 1].t_s > pending[j].t_s {
                pending.swap(j - 1, j);
                j -= 1;
            }
        }
        arrived
    }

    /// Whether the estimate is lost: it rejected most angles of several updates in a row,
    /// its position is known worse than `lost_position_sigma_m`, or a solve of two stations
    /// puts the pen farther from it than the solve's mixing of times can explain.
    fn is_lost(&self, solve: &PenSolution) -> bool {
        let Some(current) = &self.current else {
            return false;
        };
        let estimate = current.combined();
        // Written so that NaN is lost.
        let known = estimate.position_sigma_m() <= self.config.lost_position_sigma_m;
        let solve_agrees = (solve.tracker_from_pen.translation.vector - estimate.position).norm()
            <= self.config.max_solve_disagreement_m;
        let two_station_solve =
            solve.status == PenStatus::Ok && solve.station_mask.count_ones() >= 2;
        self.rejecting_streak >= self.config.restart_after_rejecting
            || !known
            || two_station_solve && !solve_agrees
    }

    /// Light time of the newest pending angle (s).
    fn newest_s(&self) -> Option<f64> {
        self.pending[..self.pending_len].last().map(|p| p.t_s)
    }

    fn drop_estimate(&mut self) {
        self.checkpoint = None;
        self.current = None;
        self.rejecting_streak = 0;
    }

    fn lose(&mut self) {
        self.drop_estimate();
        self.counters.losses += 1;
    }

    /// Starts the estimate from the solver's pose at the oldest pending angle's time.
    fn start_from(&mut self, solve: &PenSolution) -> bool {
        if solve.status != PenStatus::Ok {
            return false;
        }
        let t_s = self.pending[..self.pending_len]
            .first()
            .map_or(solve.t_ticks as f64 / TICKS_PER_S, |p| p.t_s);
        // The solve mixes the poses of up to a rotor turn: a moving pen is within a
        // centimetre or so of it, and turned by a few degrees.
        let position_var = (solve.position_sigma_m * solve.position_sigma_m / 3.0).max(1e-4);
        let orientation_var =
            (solve.orientation_sigma_rad * solve.orientation_sigma_rad / 3.0).max(0.0025);
        self.checkpoint = Some(Mixture::start(MotionState::start(
            t_s,
            &solve.tracker_from_pen,
            position_var,
            orientation_var,
        )));
        self.last_accepted_s = t_s;
        self.rejecting_streak = 0;
        self.converged = false;
        self.counters.starts += 1;
        true
    }

    /// One angle against an estimate.
    fn step(&self, estimate: &mut Mixture, p: &Pending) -> Outcome {
        let Some(station) = self.stations[p.angle.station as usize] else {
            return Outcome::Unusable;
        };
        estimate.step(
            p.t_s,
            p.angle.measured_rad,
            p.angle.sweep as usize,
            &station,
            &self.sensors_in_pen[p.angle.sensor as usize],
            &self.angle_noise,
            &self.mixture_config,
        )
    }

    /// Replays the pending angles in light-time order from the checkpoint; commits those
    /// older than the replay window into it. Returns what the fresh angles did.
    fn replay(&mut self) -> Batch {
        let mut batch = Batch::default();
        let Some(newest) = self.newest_s() else {
            self.current = self.checkpoint;
            return batch;
        };
        let commit_before = newest - self.config.replay_window_s;
        let Some(mut estimate) = self.checkpoint else {
            // Nothing to fold them into: keep only what a start could still use.
            self.current = None;
            let old = self.pending[..self.pending_len]
                .iter()
                .take_while(|p| p.t_s < commit_before)
                .count();
            self.pending.copy_within(old..self.pending_len, 0);
            self.pending_len -= old;
            return batch;
        };
        let mut committed = 0;
        for i in 0..self.pending_len {
            let p = self.pending[i];
            let outcome = self.step(&mut estimate, &p);
            if let Outcome::Used { .. } = outcome {
                self.last_accepted_s = self.last_accepted_s.max(p.t_s);
            }
            if p.fresh {
                match outcome {
                    Outcome::Used { innovation_rad, .. } => {
                        batch.used += 1;
                        batch.innovation_sq_sum += innovation_rad * innovation_rad;
                        batch.sensor_mask |= 1 << p.angle.sensor;
                        batch.station_mask |= 1 << p.angle.station;
                    }
                    Outcome::Rejected { .. } => batch.rejected += 1,
                    Outcome::Unusable => {}
                }
            }
            if p.t_s < commit_before {
                self.checkpoint = Some(estimate);
                committed = i + 1;
            }
        }
        self.pending.copy_within(committed..self.pending_len, 0);
        self.pending_len -= committed;
        self.current = Some(estimate);
        batch
    }

    /// Folds the oldest pending angle into the checkpoint (the buffer is full).
    fn commit_oldest(&mut self) {
        if self.pending_len == 0 {
            return;
        }
        let p = self.pending[0];
        if let Some(mut checkpoint) = self.checkpoint {
            let _ = self.step(&mut checkpoint, &p);
            self.checkpoint = Some(checkpoint);
        }
        self.pending.copy_within(1..self.pending_len, 0);
        self.pending_len -= 1;
    }

    /// The published sample of one update, from its `estimate` (the mixture's combined
    /// state; `None` while none is held).
    fn solution(
        &self,
        estimate: Option<&MotionState>,
        arrived: u32,
        batch: &Batch,
        started: bool,
        solve: &PenSolution,
    ) -> PenSolution {
        let Some(state) = estimate else {
            // No estimate: the solver's verdict, without its pose.
            let mut s = *solve;
            if s.status == PenStatus::Ok {
                s.status = PenStatus::TooFewSensors;
            }
            return s;
        };
        let pose = state.pose();
        let tip_lever = state.rotation * self.tip_in_pen;
        let position_sigma_m = state.position_sigma_m();
        let tip_sigma_m = state.point_sigma_m(&tip_lever);
        // Written so that NaN is not determined.
        let determined = self.converged
            && position_sigma_m <= self.config.max_position_sigma_m
            && tip_sigma_m <= self.config.max_tip_sigma_m;
        let status = if arrived == 0 || batch.used + batch.rejected == 0 {
            PenStatus::Occluded
        } else if batch.used == 0 {
            PenStatus::Diverged
        } else if !determined {
            PenStatus::Degenerate
        } else {
            PenStatus::Ok
        };
        PenSolution {
            status,
            t_ticks: (state.t_s * TICKS_PER_S).floor() as u64,
            tracker_from_pen: pose,
            tip_in_tracker: pose * Point3::from(self.tip_in_pen),
            rms_residual_rad: if batch.used > 0 {
                (batch.innovation_sq_sum / f64::from(batch.used)).sqrt()
            } else {
                0.0
            },
            sensor_mask: batch.sensor_mask,
            station_mask: batch.station_mask,
            sweeps_used: batch.used,
            position_sigma_m,
            orientation_sigma_rad: state.orientation_sigma_rad(),
            tip_sigma_m,
            iterations: 0,
            warm_start: !started,
            outliers: batch.rejected,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lighthouse::calibration::Generation;
    use base::frames::Pose;
    use nalgebra::{Translation3, UnitQuaternion};

    /// The exact measured angles of a pen at rest at `pose`, one turn of each station per
    /// 10 ms, both planes at one instant.
    fn angles_at(
        stations: &StationSet,
        profile: &PenProfile,
        pose: &Pose,
        t_ticks: f64,
    ) -> Vec<PlaneAngle> {
        let mut out = Vec::new();
        for station in &stations.stations {
            let c = station.calibration.unwrap_or_default();
            for (sensor, s) in profile.sensors_in_pen.iter().enumerate() {
                let p = station
                    .tracker_from_station
                    .inverse_transform_point(&(pose * s));
                let m = c.measured(Generation::Lh2, [p.x, p.y, p.z]).unwrap();
                for (k, angle) in m.into_iter().enumerate() {
                    out.push(PlaneAngle {
                        station: station.id,
                        sensor: sensor as u8,
                        sweep: k as u8,
                        t_ticks,
                        measured_rad: angle,
                    });
                }
            }
        }
        out
    }

    fn truth() -> Pose {
        Pose::from_parts(
            Translation3::new(0.05, -0.02, 0.1),
            UnitQuaternion::from_euler_angles(0.3, -0.2, 0.7),
        )
    }

    /// A filter fed exact angles of the resting `truth()` for `updates` turns (one turn of
    /// both stations per 10 ms), started from a solve 13 mm and 4° off; the last sample.
    fn rested(filter: &mut MotionFilter, updates: u32) -> (PenSolution, PenSolution) {
        let stations = StationSet::demo();
        let profile = PenProfile::lighthouse_deck();
        let mut start = truth();
        start.translation.vector += Vector3::new(0.01, -0.008, 0.005);
        start.rotation = UnitQuaternion::from_euler_angles(0.05, 0.03, -0.04) * start.rotation;
        let mut solve = PenSolution {
            status: PenStatus::Ok,
            tracker_from_pen: start,
            station_mask: 0b11,
            ..PenSolution::empty(0)
        };
        let mut last = solve;
        for i in 0..updates {
            let t = 1e6 + f64::from(i) * 240_000.0;
            solve.t_ticks = t as u64;
            let angles = angles_at(&stations, &profile, &truth(), t);
            last = filter.update(&angles, &solve);
        }
        (last, solve)
    }

    fn filter() -> MotionFilter {
        MotionFilter::new(
            &PenProfile::lighthouse_deck(),
            &StationSet::demo(),
            FilterConfig::default(),
        )
    }

    #[test]
    fn converges_to_a_resting_pose_from_a_wrong_start() {
        let mut filter = filter();
        let (last, _) = rested(&mut filter, 150);
        let error = (last.tracker_from_pen.translation.vector - truth().translation.vector).norm();
        let angle = last.tracker_from_pen.rotation.angle_to(&truth().rotation);
        assert_eq!(last.status, PenStatus::Ok);
        assert!(error < 1e-4, "position error {error}");
        assert!(angle < 1e-3, "orientation error {angle}");
        assert!(
            last.rms_residual_rad < 1e-5,
            "innovation {}",
            last.rms_residual_rad
        );
        // Both stations' eight angles per turn, one turn per update, none rejected.
        assert_eq!(last.sweeps_used, 16);
        assert_eq!(last.outliers, 0);
        assert!(filter.moving_probability().is_some_and(|p| p < 0.05));
        let c = filter.counters();
        assert_eq!((c.starts, c.losses, c.angles_rejected), (1, 0, 0));
        assert_eq!(c.angles_used, 150 * 16);
    }

    #[test]
    fn an_outlier_is_rejected_and_a_late_angle_counted() {
        let mut filter = filter();
        let (settled, solve) = rested(&mut filter, 100);
        let stations = StationSet::demo();
        let profile = PenProfile::lighthouse_deck();
        let t = solve.t_ticks as f64 + 240_000.0;
        let mut angles = angles_at(&stations, &profile, &truth(), t);
        angles[3].measured_rad += 0.02; // a reflection: 20 mrad off
        let late = PlaneAngle {
            t_ticks: 1e6,
            ..angles[0]
        };
        angles.push(late);
        let sample = filter.update(&angles, &solve);
        assert_eq!(sample.status, PenStatus::Ok);
        assert_eq!(sample.outliers, 1);
        assert_eq!(sample.sweeps_used, 15);
        let moved = (sample.tracker_from_pen.translation.vector
            - settled.tracker_from_pen.translation.vector)
            .norm();
        assert!(moved < 1e-4, "the outlier moved the pen by {moved} m");
        let c = filter.counters();
        assert_eq!((c.angles_rejected, c.angles_late), (1, 1));
    }

    #[test]
    fn silence_loses_the_estimate_and_the_next_solve_starts_it() {
        let mut filter = filter();
        let (_, mut solve) = rested(&mut filter, 30);
        let stations = StationSet::demo();
        let profile = PenProfile::lighthouse_deck();
        // 0.2 s without angles, then a turn: the estimate is dropped and started again.
        let t = solve.t_ticks as f64 + 0.2 * TICKS_PER_S;
        solve.t_ticks = t as u64;
        let angles = angles_at(&stations, &profile, &truth(), t);
        filter.update(&angles, &solve);
        let c = filter.counters();
        assert_eq!((c.starts, c.losses), (2, 1));
        // Without a solve no estimate is started: the solver's status, and no pose.
        filter.reset();
        let none = PenSolution {
            status: PenStatus::Degenerate,
            ..PenSolution::empty(solve.t_ticks)
        };
        let sample = filter.update(&angles, &none);
        assert_eq!(sample.status, PenStatus::Degenerate);
        assert!(filter.moving_probability().is_none());
    }
}
