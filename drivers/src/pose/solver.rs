//! Pen pose from station observations.
//!
//! Each solve gathers, for the newest sweep and the recent sweeps of the other stations,
//! every sensor's ideal azimuth/elevation, and minimises their residuals over the 6-DoF
//! pose by Levenberg–Marquardt with a robust loss ([`crate::pose::pose_refine`]). The start is
//! the previous pose when it is recent (warm start), else a closed form that needs no prior:
//! crossing beams between two stations with a rigid fit ([`crate::pose::rigid_fit`]), or for one
//! station a DLT of six or more non-coplanar sensors ([`crate::pose::single_view`]).
//!
//! It flags what it cannot solve rather than returning a wrong pose: too few sensors,
//! coplanar sensors seen by one station (two mirrored poses fit equally well), a
//! near-singular fit, or a residual beyond the limit. The Crazyflie's position-only
//! crossing-beam solution is available as [`SolveMethod::CrossingBeams`] for comparison.
//! Nothing here allocates.

use crate::lighthouse::lh2::{ray_in_station, CHANNELS};
use crate::pose::pen::{PenProfile, MAX_PEN_SENSORS};
use crate::pose::pose_refine::{refine, AngleMeasurement, RefineConfig, Refined};
use crate::pose::rigid_fit::fit_rigid;
use crate::pose::single_view::{coplanar, station_from_pen_dlt, station_from_pen_planar};
use crate::pose::stations::StationSet;
use base::frames::Pose;
use nalgebra::{Matrix3, Point3, Vector3};
use shm_types::PenStatus;

/// Most (station, sensor) angle pairs one solve uses.
const MAX_MEASUREMENTS: usize = 32;

/// Sensors closer than this to a common plane count as coplanar (m, RMS).
const COPLANAR_TOLERANCE_M: f64 = 1e-3;

/// What one station saw of the pen: per sensor the ideal (calibration-corrected) LH1-style
/// azimuth and elevation (rad), `atan2(y, x)` and `atan2(z, x)` in the station frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Station id.
    pub station: u8,
    /// Unwrapped 24 MHz timestamp of the newest hit.
    pub t_ticks: u64,
    /// `[azimuth, elevation]` per sensor (rad).
    pub sensors: [Option<[f64; 2]>; MAX_PEN_SENSORS],
}

impl Observation {
    /// An observation of station `station` at `t_ticks` with no sensor seen yet.
    pub fn empty(station: u8, t_ticks: u64) -> Self {
        Self {
            station,
            t_ticks,
            sensors: [None; MAX_PEN_SENSORS],
        }
    }
}

/// Which solution the solver computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SolveMethod {
    /// Full 6-DoF least squares on the angle residuals (the default).
    #[default]
    Full,
    /// Crossing beams per sensor and a rigid fit of the placed sensors, as the Crazyflie
    /// does for position; kept for comparison.
    CrossingBeams,
}

/// A solved (or flagged) pen pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PenSolution {
    /// Whether the pose can be used.
    pub status: PenStatus,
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
    /// Standard deviation of the pen origin's position from the fit's covariance (m).
    pub position_sigma_m: f64,
    /// Standard deviation of the orientation from the fit's covariance (rad).
    pub orientation_sigma_rad: f64,
    /// Standard deviation of the tip's position from the fit's covariance (m): the
    /// position's and the orientation's through the tip's lever arm.
    pub tip_sigma_m: f64,
    /// Levenberg–Marquardt iterations (0 for crossing beams).
    pub iterations: u32,
    /// Whether the solve started from the previous pose.
    pub warm_start: bool,
    /// Angles beyond the robust loss's threshold.
    pub outliers: u32,
}

impl PenSolution {
    /// A solution that saw nothing at `t_ticks` (status occluded, identity pose): the base
    /// of a solution built field by field.
    pub fn empty(t_ticks: u64) -> Self {
        Self {
            status: PenStatus::Occluded,
            t_ticks,
            tracker_from_pen: Pose::identity(),
            tip_in_tracker: Point3::origin(),
            rms_residual_rad: 0.0,
            sensor_mask: 0,
            station_mask: 0,
            sweeps_used: 0,
            position_sigma_m: 0.0,
            orientation_sigma_rad: 0.0,
            tip_sigma_m: 0.0,
            iterations: 0,
            warm_start: false,
            outliers: 0,
        }
    }
}

/// Limits of the solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverConfig {
    /// Oldest sweep of another station still combined with a new one (24 MHz ticks).
    pub max_partner_age_ticks: u64,
    /// Largest RMS angle residual of a valid pose (rad).
    pub max_rms_rad: f64,
    /// Which solution to compute.
    pub method: SolveMethod,
    /// Levenberg–Marquardt settings.
    pub refine: RefineConfig,
    /// Oldest previous pose used as a warm start (24 MHz ticks).
    pub max_warm_age_ticks: u64,
    /// Largest position standard deviation of a valid pose (m).
    pub max_position_sigma_m: f64,
    /// Largest orientation standard deviation of a valid pose (rad); by default no limit:
    /// the orientation counts through the tip (`max_tip_sigma_m`).
    pub max_orientation_sigma_rad: f64,
    /// Largest standard deviation of the tip of a valid pose (m).
    pub max_tip_sigma_m: f64,
    /// A cold solve whose runner-up (a different pose, over 1 cm or 5° away) has a residual
    /// less than this many times the best one's is ambiguous and flagged degenerate.
    pub min_ambiguity_ratio: f64,
}

impl Default for SolverConfig {
    fn default() -> Self {
        // One LH2 rotor turn (~20 ms); 10 mrad (~2 cm at 2 m); warm start within 0.1 s;
        // a pen whose origin or tip is known worse than 5 cm is not a pen. The tip limit
        // holds the orientation to the former 30° (0.5 rad × 0.1 m) for the deck pen, and
        // leaves a profile tracked at its sensors' centre (a Crazyflie) free of it: far
        // from the stations (3–4.6 m in the positioning dataset) a 30 × 15 mm deck's
        // orientation is uncertain by more than 30° while its position is known to 6 mm.
        Self {
            max_partner_age_ticks: 480_000,
            max_rms_rad: 0.01,
            method: SolveMethod::Full,
            refine: RefineConfig::default(),
            max_warm_age_ticks: 2_400_000,
            max_position_sigma_m: 0.05,
            max_orientation_sigma_rad: f64::INFINITY,
            max_tip_sigma_m: 0.05,
            min_ambiguity_ratio: 2.0,
        }
    }
}

/// The angle pairs of one solve, in a fixed buffer.
struct Measurements {
    items: [AngleMeasurement; MAX_MEASUREMENTS],
    stations: [u8; MAX_MEASUREMENTS],
    sensors: [u8; MAX_MEASUREMENTS],
    len: usize,
}

impl Measurements {
    fn as_slice(&self) -> &[AngleMeasurement] {
        &self.items[..self.len]
    }
}

/// Solves pen poses from station sweeps as they arrive.
#[derive(Debug, Clone)]
pub struct PenSolver {
    profile: PenProfile,
    config: SolverConfig,
    tracker_from_station: [Option<Pose>; CHANNELS],
    station_from_tracker: [Option<Pose>; CHANNELS],
    latest: [Option<Observation>; CHANNELS],
    previous: Option<(u64, Pose)>,
    /// Per sensor mask: whether those sensors of the profile are coplanar.
    coplanar_by_mask: [bool; 1 << MAX_PEN_SENSORS],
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
        let sensors = profile.sensors_in_pen.len().min(MAX_PEN_SENSORS);
        let coplanar_by_mask = core::array::from_fn(|mask| {
            let used = (0..sensors).filter(move |i| mask & (1 << i) != 0);
            coplanar(
                used.map(|i| profile.sensors_in_pen[i]),
                COPLANAR_TOLERANCE_M,
            )
        });
        Self {
            station_from_tracker: tracker_from_station.map(|p| p.map(|p: Pose| p.inverse())),
            tracker_from_station,
            profile,
            config,
            latest: [None; CHANNELS],
            previous: None,
            coplanar_by_mask,
        }
    }

    /// The pen profile in use.
    pub fn profile(&self) -> &PenProfile {
        &self.profile
    }

    /// Gathers the angle pairs of the stations seen within the partner age of `t_ticks`.
    fn gather(&self, t_ticks: u64) -> Measurements {
        let filler = AngleMeasurement {
            station_from_tracker: Pose::identity(),
            sensor_in_pen: Vector3::zeros(),
            angles: [0.0; 2],
        };
        let mut m = Measurements {
            items: [filler; MAX_MEASUREMENTS],
            stations: [0; MAX_MEASUREMENTS],
            sensors: [0; MAX_MEASUREMENTS],
            len: 0,
        };
        let sensors = self.profile.sensors_in_pen.len().min(MAX_PEN_SENSORS);
        for k in 0..CHANNELS {
            let (Some(seen), Some(station_from_tracker)) =
                (&self.latest[k], self.station_from_tracker[k])
            else {
                continue;
            };
            if t_ticks.saturating_sub(seen.t_ticks) > self.config.max_partner_age_ticks {
                continue;
            }
            for (sensor, angles) in seen.sensors.iter().enumerate().take(sensors) {
                let Some(angles) = *angles else { continue };
                if m.len == MAX_MEASUREMENTS {
                    return m;
                }
                m.items[m.len] = AngleMeasurement {
                    station_from_tracker,
                    sensor_in_pen: self.profile.sensors_in_pen[sensor].coords,
                    angles,
                };
                m.stations[m.len] = k as u8;
                m.sensors[m.len] = sensor as u8;
                m.len += 1;
            }
        }
        m
    }

    /// Adds an observation and solves with it and the recent ones of the other stations.
    pub fn solve(&mut self, sweep: &Observation) -> PenSolution {
        let mut solution = PenSolution::empty(sweep.t_ticks);
        let Some(slot) = self.latest.get_mut(sweep.station as usize) else {
            return solution;
        };
        *slot = Some(*sweep);
        let m = self.gather(sweep.t_ticks);
        for i in 0..m.len {
            solution.station_mask |= 1 << m.stations[i];
            solution.sensor_mask |= 1 << m.sensors[i];
        }
        solution.sweeps_used = m.len as u32;
        if m.len == 0 {
            return solution;
        }
        if self.config.method == SolveMethod::CrossingBeams {
            return self.finish(solution, self.crossing_beams(&m), None, &m);
        }
        let stations = solution.station_mask.count_ones();
        if solution.sensor_mask.count_ones() < 3 || m.len < 4 {
            solution.status = PenStatus::TooFewSensors;
            return solution;
        }
        if stations == 1 && self.coplanar_by_mask[solution.sensor_mask as usize] {
            solution.status = PenStatus::Degenerate;
            return solution;
        }
        // The previous pose is a start only if it is recent and still roughly fits (the pen
        // has not jumped): otherwise it may lead into a wrong local minimum.
        let warm = self
            .previous
            .filter(|(t, _)| sweep.t_ticks.saturating_sub(*t) <= self.config.max_warm_age_ticks)
            .map(|(_, pose)| pose)
            .filter(|pose| rms_residual(m.as_slice(), pose) <= self.config.max_rms_rad);
        let mut refined = warm.and_then(|start| refine(m.as_slice(), &start, &self.config.refine));
        solution.warm_start = refined.is_some();
        if !refined.is_some_and(|r| r.rms_rad <= self.config.max_rms_rad) {
            let starts = self.cold_starts(&m);
            if starts.iter().all(Option::is_none) && refined.is_none() {
                solution.status = PenStatus::TooFewSensors;
                return solution;
            }
            // Every closed-form start; the lowest residual wins. (A far previous pose is no
            // start: with few angles it leads to wrong poses that fit.)
            let mut runner_up: Option<Refined> = None;
            for start in starts.iter().flatten() {
                let Some(candidate) = refine(m.as_slice(), start, &self.config.refine) else {
                    continue;
                };
                match refined {
                    Some(best) if candidate.rms_rad >= best.rms_rad => {
                        if runner_up.is_none_or(|r| candidate.rms_rad < r.rms_rad)
                            && distinct(&candidate, &best)
                        {
                            runner_up = Some(candidate);
                        }
                    }
                    _ => {
                        if let Some(best) = refined.filter(|best| distinct(&candidate, best)) {
                            runner_up = Some(best);
                        }
                        refined = Some(candidate);
                        solution.warm_start = false;
                    }
                }
            }
            // Two different poses that fit about equally well: the angles do not decide.
            if let (Some(best), Some(other)) = (refined, runner_up) {
                if other.rms_rad <= self.config.max_rms_rad
                    && other.rms_rad < self.config.min_ambiguity_ratio * best.rms_rad
                {
                    solution.status = PenStatus::Degenerate;
                    return solution;
                }
            }
        }
        let Some(refined) = refined else {
            solution.status = PenStatus::Diverged;
            return solution;
        };
        let solution = self.finish(solution, Some(refined.tracker_from_pen), Some(&refined), &m);
        if solution.status == PenStatus::Ok {
            self.previous = Some((sweep.t_ticks, solution.tracker_from_pen));
        }
        solution
    }

    /// Fills pose, tip, residual and status.
    fn finish(
        &self,
        mut solution: PenSolution,
        pose: Option<Pose>,
        refined: Option<&Refined>,
        m: &Measurements,
    ) -> PenSolution {
        let Some(pose) = pose else {
            solution.status = PenStatus::TooFewSensors;
            return solution;
        };
        solution.tracker_from_pen = pose;
        solution.tip_in_tracker = pose * self.profile.tip_in_pen;
        solution.rms_residual_rad = match refined {
            Some(r) => r.rms_rad,
            None => rms_residual(m.as_slice(), &pose),
        };
        if let Some(r) = refined {
            solution.position_sigma_m = r.position_sigma_m();
            solution.orientation_sigma_rad = r.orientation_sigma_rad();
            solution.tip_sigma_m =
                r.point_sigma_m(&(pose.rotation * self.profile.tip_in_pen.coords));
            solution.iterations = r.iterations;
            solution.outliers = r.outliers;
        }
        // Written so that NaN fails each test.
        let fits = solution.rms_residual_rad <= self.config.max_rms_rad;
        let determined = solution.position_sigma_m <= self.config.max_position_sigma_m
            && solution.tip_sigma_m <= self.config.max_tip_sigma_m
            && solution.orientation_sigma_rad <= self.config.max_orientation_sigma_rad;
        solution.status = if !fits {
            PenStatus::Diverged
        } else if !determined {
            PenStatus::Degenerate
        } else {
            PenStatus::Ok
        };
        solution
    }

    /// Poses with no prior: crossing beams when two stations see three sensors, else from the
    /// station that sees the most sensors a DLT (six or more non-coplanar) or the two
    /// homography poses of a coplanar set (the other stations' angles then tell them apart).
    fn cold_starts(&self, m: &Measurements) -> [Option<Pose>; 3] {
        let mut starts = [self.crossing_beams(m), None, None];
        if starts[0].is_some() {
            // Three or more sensors placed by two stations fix the pose: no mirror to fear.
            return starts;
        }
        let mut per_station = [0u32; CHANNELS];
        for i in 0..m.len {
            per_station[m.stations[i] as usize] += 1;
        }
        let Some((best, _)) = per_station.iter().enumerate().max_by_key(|(_, n)| **n) else {
            return starts;
        };
        let Some(tracker_from_station) = self.tracker_from_station[best] else {
            return starts;
        };
        let views = (0..m.len)
            .filter(move |&i| m.stations[i] as usize == best)
            .map(|i| (m.items[i].sensor_in_pen, m.items[i].angles));
        if let Some(station_from_pen) = station_from_pen_dlt(views.clone()) {
            starts[1] = Some(tracker_from_station * station_from_pen);
        } else if let Some(poses) = station_from_pen_planar(views) {
            starts[1] = Some(tracker_from_station * poses[0]);
            starts[2] = Some(tracker_from_station * poses[1]);
        }
        starts
    }

    /// Crossing beams: each sensor seen by two or more stations is placed at the least-squares
    /// intersection of its rays; the pose is the rigid fit of the profile onto them.
    fn crossing_beams(&self, m: &Measurements) -> Option<Pose> {
        let mut placed_in_tracker = [Point3::origin(); MAX_PEN_SENSORS];
        let mut placed_mask = 0u32;
        for (sensor, placed) in placed_in_tracker.iter_mut().enumerate() {
            let mut normal = Matrix3::zeros();
            let mut rhs = Vector3::zeros();
            let mut rays = 0u32;
            for i in (0..m.len).filter(|&i| m.sensors[i] as usize == sensor) {
                let tracker_from_station = self.tracker_from_station[m.stations[i] as usize]?;
                let [az, el] = m.items[i].angles;
                let d = tracker_from_station.rotation * Vector3::from(ray_in_station(az, el));
                let projector = Matrix3::identity() - d * d.transpose();
                normal += projector;
                rhs += projector * tracker_from_station.translation.vector;
                rays += 1;
            }
            if rays < 2 {
                continue;
            }
            if let Some(p) = normal.lu().solve(&rhs) {
                *placed = Point3::from(p);
                placed_mask |= 1 << sensor;
            }
        }
        let pairs = (0..MAX_PEN_SENSORS)
            .filter(move |i| placed_mask & (1 << i) != 0)
            .map(|i| (placed_in_tracker[i], self.profile.sensors_in_pen[i]));
        fit_rigid(pairs).map(|fit| fit.a_from_b)
    }
}

/// Whether two refined poses are different solutions (over 1 cm or 5° apart).
fn distinct(a: &Refined, b: &Refined) -> bool {
    let (pa, pb) = (&a.tracker_from_pen, &b.tracker_from_pen);
    (pa.translation.vector - pb.translation.vector).norm() > 0.01
        || pa.rotation.angle_to(&pb.rotation) > 5f64.to_radians()
}

/// RMS azimuth/elevation residual of a pose (rad); infinite when a sensor is behind its
/// station.
pub(crate) fn rms_residual(measurements: &[AngleMeasurement], tracker_from_pen: &Pose) -> f64 {
    let mut sum = 0.0;
    for m in measurements {
        let p = m.station_from_tracker * (tracker_from_pen * Point3::from(m.sensor_in_pen));
        if p.x <= 0.0 {
            return f64::INFINITY;
        }
        sum += (p.y.atan2(p.x) - m.angles[0]).powi(2) + (p.z.atan2(p.x) - m.angles[1]).powi(2);
    }
    (sum / (2 * measurements.len().max(1)) as f64).sqrt()
}
