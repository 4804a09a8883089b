//! Pen pose from station observations: crossing beams per sensor, then a rigid fit.
//!
//! Each sensor seen by two or more stations is placed at the least-squares intersection of
//! its rays (the Crazyflie's crossing-beam method), and `tracker_from_pen` is the rigid
//! transform that best maps the profile's sensor positions onto them (Kabsch). The solve
//! reports the RMS of the azimuth/elevation residuals of that pose and flags what it cannot solve
//! instead of returning a wrong pose. Nothing here allocates.

use crate::geometry::Pose;
use crate::lh2::{ray_in_station, CHANNELS, MAX_SENSORS};
use crate::pen::PenProfile;
use crate::stations::StationSet;
use nalgebra::{Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// What one station saw of the pen: per sensor the ideal (calibration-corrected) LH1-style
/// azimuth and elevation (rad), `atan2(y, x)` and `atan2(z, x)` in the station frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Station id.
    pub station: u8,
    /// Unwrapped 24 MHz timestamp of the newest hit.
    pub t_ticks: u64,
    /// `[azimuth, elevation]` per sensor.
    pub sensors: [Option<[f64; 2]>; MAX_SENSORS],
}

/// Outcome of one solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveStatus {
    /// Pose and tip are valid.
    Ok,
    /// No sensor was seen by enough stations.
    Occluded,
    /// Fewer than three sensors could be placed (or only one station is in view).
    TooFewSensors,
    /// The fit's residual exceeds the configured limit.
    Diverged,
}

/// A solved (or flagged) pen pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PenSolution {
    /// Whether the pose can be used.
    pub status: SolveStatus,
    /// Unwrapped 24 MHz timestamp of the sweep that triggered the solve.
    pub t_ticks: u64,
    /// Pose of the pen in the tracker frame.
    pub tracker_from_pen: Pose,
    /// Tip in the tracker frame (m).
    pub tip_in_tracker: Point3<f64>,
    /// RMS azimuth/elevation residual (rad).
    pub rms_residual_rad: f64,
    /// Sensors used (bit per sensor id).
    pub sensor_mask: u32,
    /// Stations used (bit per station id = channel − 1).
    pub station_mask: u32,
    /// Number of (station, sensor) angle pairs used.
    pub sweeps_used: u32,
}

impl PenSolution {
    /// A solution that saw nothing, at `t_ticks`.
    fn occluded(t_ticks: u64) -> Self {
        Self {
            status: SolveStatus::Occluded,
            t_ticks,
            tracker_from_pen: Pose::identity(),
            tip_in_tracker: Point3::origin(),
            rms_residual_rad: 0.0,
            sensor_mask: 0,
            station_mask: 0,
            sweeps_used: 0,
        }
    }
}

/// Limits of the solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverConfig {
    /// Oldest sweep of another station still combined with a new one (24 MHz ticks).
    pub max_partner_age_ticks: u64,
    /// Largest RMS plane-angle residual of a valid pose (rad).
    pub max_rms_rad: f64,
}

impl Default for SolverConfig {
    fn default() -> Self {
        // One LH2 rotor turn (~20 ms) and 10 mrad (~2 cm at 2 m).
        Self {
            max_partner_age_ticks: 480_000,
            max_rms_rad: 0.01,
        }
    }
}

/// Solves pen poses from station sweeps as they arrive.
#[derive(Debug, Clone)]
pub struct PenSolver {
    profile: PenProfile,
    config: SolverConfig,
    tracker_from_station: [Option<Pose>; CHANNELS],
    latest: [Option<Observation>; CHANNELS],
}

impl PenSolver {
    /// A solver for `profile` tracked by `stations`.
    pub fn new(profile: PenProfile, stations: &StationSet, config: SolverConfig) -> Self {
        let mut tracker_from_station = [None; CHANNELS];
        for station in &stations.stations {
            if let Some(slot) = tracker_from_station.get_mut(station.id as usize) {
                *slot = Some(station.tracker_from_station);
            }
        }
        Self {
            profile,
            config,
            tracker_from_station,
            latest: [None; CHANNELS],
        }
    }

    /// The pen profile in use.
    pub fn profile(&self) -> &PenProfile {
        &self.profile
    }

    /// Adds an observation and solves with it and the recent ones of the other stations.
    pub fn solve(&mut self, sweep: &Observation) -> PenSolution {
        let Some(slot) = self.latest.get_mut(sweep.station as usize) else {
            return PenSolution::occluded(sweep.t_ticks);
        };
        *slot = Some(*sweep);
        let mut solution = PenSolution::occluded(sweep.t_ticks);
        let recent = |k: usize| {
            let s = self.latest[k].as_ref()?;
            let pose = self.tracker_from_station[k].as_ref()?;
            (sweep.t_ticks.saturating_sub(s.t_ticks) <= self.config.max_partner_age_ticks)
                .then_some((s, pose))
        };
        let mut placed_in_tracker = [Point3::origin(); MAX_SENSORS];
        let mut placed_mask = 0u32;
        let sensor_count = self.profile.sensors_in_pen.len().min(MAX_SENSORS);
        for (sensor, placed) in placed_in_tracker.iter_mut().enumerate().take(sensor_count) {
            let mut normal = Matrix3::zeros();
            let mut rhs = Vector3::zeros();
            let mut rays = 0u32;
            for k in 0..CHANNELS {
                let Some((s, tracker_from_station)) = recent(k) else {
                    continue;
                };
                let Some([az, el]) = s.sensors[sensor] else {
                    continue;
                };
                let d = tracker_from_station.rotation * Vector3::from(ray_in_station(az, el));
                let o = tracker_from_station.translation.vector;
                let projector = Matrix3::identity() - d * d.transpose();
                normal += projector;
                rhs += projector * o;
                rays += 1;
                solution.station_mask |= 1 << k;
            }
            if rays < 2 {
                continue;
            }
            if let Some(p) = normal.lu().solve(&rhs) {
                *placed = Point3::from(p);
                placed_mask |= 1 << sensor;
            }
        }
        if placed_mask.count_ones() < 3 {
            solution.status = if solution.station_mask == 0 {
                SolveStatus::Occluded
            } else {
                SolveStatus::TooFewSensors
            };
            return solution;
        }
        let Some(tracker_from_pen) = self.fit(&placed_in_tracker, placed_mask) else {
            solution.status = SolveStatus::Diverged;
            return solution;
        };
        solution.tracker_from_pen = tracker_from_pen;
        solution.tip_in_tracker = tracker_from_pen * self.profile.tip_in_pen;
        solution.sensor_mask = placed_mask;
        let (rms, used) = self.residual(sweep.t_ticks, &tracker_from_pen, placed_mask);
        solution.rms_residual_rad = rms;
        solution.sweeps_used = used;
        solution.status = if rms <= self.config.max_rms_rad {
            SolveStatus::Ok
        } else {
            SolveStatus::Diverged
        };
        solution
    }

    /// Kabsch fit of the profile's sensors (pen frame) onto the placed points (tracker).
    fn fit(&self, placed_in_tracker: &[Point3<f64>; MAX_SENSORS], mask: u32) -> Option<Pose> {
        let used = |i: &usize| mask & (1 << i) != 0;
        let n = f64::from(mask.count_ones());
        let (mut centroid_pen, mut centroid_tracker) = (Vector3::zeros(), Vector3::zeros());
        for i in (0..MAX_SENSORS).filter(used) {
            centroid_pen += self.profile.sensors_in_pen[i].coords;
            centroid_tracker += placed_in_tracker[i].coords;
        }
        centroid_pen /= n;
        centroid_tracker /= n;
        let mut covariance = Matrix3::zeros();
        for i in (0..MAX_SENSORS).filter(used) {
            let a = self.profile.sensors_in_pen[i].coords - centroid_pen;
            let b = placed_in_tracker[i].coords - centroid_tracker;
            covariance += b * a.transpose();
        }
        let svd = covariance.svd(true, true);
        let (u, v_t) = (svd.u?, svd.v_t?);
        let sign = (u * v_t).determinant().signum();
        let correction = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, sign));
        let rotation = Rotation3::from_matrix_unchecked(u * correction * v_t);
        let translation = centroid_tracker - rotation * centroid_pen;
        Some(Pose::from_parts(
            Translation3::from(translation),
            UnitQuaternion::from_rotation_matrix(&rotation),
        ))
    }

    /// RMS azimuth/elevation residual of a pose over the recent sweeps; also the pairs used.
    fn residual(&self, t_ticks: u64, tracker_from_pen: &Pose, mask: u32) -> (f64, u32) {
        let (mut sum, mut count, mut pairs) = (0.0, 0u32, 0u32);
        for k in 0..CHANNELS {
            let (Some(s), Some(tracker_from_station)) =
                (&self.latest[k], &self.tracker_from_station[k])
            else {
                continue;
            };
            if t_ticks.saturating_sub(s.t_ticks) > self.config.max_partner_age_ticks {
                continue;
            }
            for sensor in (0..MAX_SENSORS).filter(|i| mask & (1 << i) != 0) {
                let Some([az, el]) = s.sensors[sensor] else {
                    continue;
                };
                let p = tracker_from_station.inverse_transform_point(
                    &(tracker_from_pen * self.profile.sensors_in_pen[sensor]),
                );
                if p.x <= 0.0 {
                    continue;
                }
                sum += (p.y.atan2(p.x) - az).powi(2) + (p.z.atan2(p.x) - el).powi(2);
                count += 2;
                pairs += 1;
            }
        }
        ((sum / f64::from(count.max(1))).sqrt(), pairs)
    }
}
