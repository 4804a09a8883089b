//! Station registration, as cfclient does it: with the pen resting at a known pose (by
//! default the tracker origin, which defines the tracker frame), the angles each station
//! sees are averaged over many sweeps and each station's pose is solved from them alone —
//! a DLT for a pen with six or more non-coplanar sensors, the sensor plane's homography for
//! a flat one such as the deck — then refined by Levenberg–Marquardt.
//!
//! A flat pen seen by one station has two poses that fit (mirrored about the line of sight:
//! for a pen lying flat, the station at the same height on the opposite side), and for a
//! pen as small as the deck at 2–3 m the residuals rarely tell them apart. So each station
//! keeps both candidates, and [`resolve_with_motion`] picks the combination under which
//! the pen, moved about the volume afterwards, is tracked with the smallest residuals:
//! a wrong station disagrees with the others as soon as the pen leaves the origin.

use crate::lighthouse::lh2::CHANNELS;
use crate::pose::pen::PenProfile;
use crate::pose::pen::MAX_PEN_SENSORS;
use crate::pose::pose_refine::{refine, AngleMeasurement, RefineConfig};
use crate::pose::single_view::{mirrored, plane_of, station_from_pen_dlt, station_from_pen_planar};
use crate::pose::solver::{rms_residual, Observation, PenSolver, SolverConfig};
use crate::pose::stations::StationSet;
use base::frames::Pose;
use shm_types::PenStatus;

/// Residual ratio above which the better-fitting of two mirrored poses is taken without
/// motion data.
pub const CLEAR_RATIO: f64 = 3.0;

/// Most stations whose candidate combinations [`resolve_with_motion`] tries (2⁶ = 64).
pub(crate) const MAX_RESOLVED_STATIONS: usize = 6;

/// Sums of the angles seen per station and sensor.
#[derive(Debug, Clone, Default)]
pub struct StationSurvey {
    sums: [[[f64; 2]; MAX_PEN_SENSORS]; CHANNELS],
    counts: [[u32; MAX_PEN_SENSORS]; CHANNELS],
}

/// One candidate pose of a station.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationCandidate {
    /// The candidate pose.
    pub tracker_from_station: Pose,
    /// RMS residual of the averaged angles under it (rad).
    pub rms_rad: f64,
}

/// What the averaged angles say about one station.
#[derive(Debug, Clone, PartialEq)]
pub struct StationEstimate {
    /// Station id.
    pub id: u8,
    /// One pose (non-coplanar pen, or the mirror is impossible) or two (a flat pen), best
    /// residual first.
    pub candidates: Vec<StationCandidate>,
    /// Sweeps averaged (of the least-seen sensor used).
    pub sweeps: u32,
    /// Sensors used.
    pub sensors: u32,
}

impl StationEstimate {
    /// Residual of the second candidate over the first; infinite with one candidate.
    pub fn ambiguity_ratio(&self) -> f64 {
        match self.candidates.as_slice() {
            [best, other, ..] => other.rms_rad / best.rms_rad.max(1e-12),
            _ => f64::INFINITY,
        }
    }
}

/// Why a station could not be estimated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SurveyError {
    /// Too few sensors were seen often enough.
    #[error("station {id}: {sensors} sensors seen in at least {min_sweeps} sweeps; need 4 (coplanar) or 6")]
    TooFewSensors {
        /// Station id.
        id: u8,
        /// Sensors seen often enough.
        sensors: u32,
        /// The sweep count required.
        min_sweeps: u32,
    },
    /// No closed-form pose or refinement succeeded.
    #[error("station {id}: no pose fits its angles")]
    NoFit {
        /// Station id.
        id: u8,
    },
}

impl StationSurvey {
    /// An empty survey.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one station's sweep.
    pub fn add(&mut self, observation: &Observation) {
        let k = observation.station as usize;
        if k >= CHANNELS {
            return;
        }
        for (i, angles) in observation.sensors.iter().enumerate() {
            if let Some([az, el]) = angles {
                self.sums[k][i][0] += az;
                self.sums[k][i][1] += el;
                self.counts[k][i] += 1;
            }
        }
    }

    /// Mean `[azimuth, elevation]` (rad) of `sensor` as station `id` saw it, when it was
    /// seen in at least `min_sweeps` sweeps (at least one).
    pub fn mean(&self, id: u8, sensor: usize, min_sweeps: u32) -> Option<[f64; 2]> {
        let k = id as usize;
        let count = *self.counts.get(k)?.get(sensor)?;
        (count >= min_sweeps.max(1)).then(|| {
            let c = f64::from(count);
            [self.sums[k][sensor][0] / c, self.sums[k][sensor][1] / c]
        })
    }

    /// Station ids seen at all.
    pub fn stations_seen(&self) -> impl Iterator<Item = u8> + '_ {
        (0..CHANNELS)
            .filter(|&k| self.counts[k].iter().any(|c| *c > 0))
            .map(|k| k as u8)
    }

    /// Candidate poses of station `id` from the sensors seen in at least `min_sweeps`
    /// sweeps, with the pen at `tracker_from_pen`.
    pub fn estimate(
        &self,
        id: u8,
        profile: &PenProfile,
        tracker_from_pen: &Pose,
        min_sweeps: u32,
    ) -> Result<StationEstimate, SurveyError> {
        let k = id as usize;
        let n = profile.sensors_in_pen.len().min(MAX_PEN_SENSORS);
        let used: Vec<usize> = (0..n)
            .filter(|&i| k < CHANNELS && self.counts[k][i] >= min_sweeps.max(1))
            .collect();
        if used.len() < 4 {
            return Err(SurveyError::TooFewSensors {
                id,
                sensors: used.len() as u32,
                min_sweeps,
            });
        }
        let mean = |i: usize| self.mean(id, i, 1).unwrap_or_default();
        let views = used
            .iter()
            .map(|&i| (profile.sensors_in_pen[i].coords, mean(i)));
        // Refine station_from_pen with the station as the "tracker" frame.
        let measurements: Vec<AngleMeasurement> = used
            .iter()
            .map(|&i| AngleMeasurement {
                station_from_tracker: Pose::identity(),
                sensor_in_pen: profile.sensors_in_pen[i].coords,
                angles: mean(i),
            })
            .collect();
        let config = RefineConfig {
            max_iterations: 100,
            // Averaged angles have no outliers to fear: plain least squares.
            robust_scale_rad: 1.0,
            ..RefineConfig::default()
        };
        let refined = |start: &Pose| {
            refine(&measurements, start, &config).map(|f| (f.tracker_from_pen, f.rms_rad))
        };
        let mut station_from_pen: Vec<(Pose, f64)> = Vec::new();
        if let Some(start) = station_from_pen_dlt(views.clone()) {
            station_from_pen.extend(refined(&start));
        } else if let Some(starts) = station_from_pen_planar(views) {
            station_from_pen.extend(starts.iter().filter_map(refined));
            // The mirror of the best fit, refined; if it slides back, as it is.
            let plane = plane_of(used.iter().map(|&i| profile.sensors_in_pen[i]));
            let best = station_from_pen
                .iter()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .copied();
            if let (Some((centre, normal)), Some((best, _))) = (plane, best) {
                let mirror = mirrored(&best, &centre, &normal);
                match refined(&mirror) {
                    Some(fit) if fit.0.rotation.angle_to(&best.rotation) > 1e-3 => {
                        station_from_pen.push(fit)
                    }
                    _ => station_from_pen.push((mirror, rms_residual(&measurements, &mirror))),
                }
            }
        }
        let mut fits: Vec<(Pose, f64)> = station_from_pen
            .into_iter()
            .map(|(pose, rms)| (tracker_from_pen * pose.inverse(), rms))
            .filter(|(tracker_from_station, _)| {
                // Every sensor used must face the station.
                let station = tracker_from_station.translation.vector;
                used.iter().all(|&i| {
                    let sensor = tracker_from_pen * profile.sensors_in_pen[i];
                    let normal = tracker_from_pen.rotation * profile.normals_in_pen[i];
                    normal.dot(&(station - sensor.coords)) > 0.0
                })
            })
            .collect();
        fits.sort_by(|a, b| a.1.total_cmp(&b.1));
        let mut candidates: Vec<StationCandidate> = Vec::new();
        for (pose, rms) in fits {
            let duplicate = candidates
                .iter()
                .any(|c| c.tracker_from_station.rotation.angle_to(&pose.rotation) < 1e-3);
            if !duplicate {
                candidates.push(StationCandidate {
                    tracker_from_station: pose,
                    rms_rad: rms,
                });
            }
        }
        if candidates.is_empty() {
            return Err(SurveyError::NoFit { id });
        }
        Ok(StationEstimate {
            id,
            candidates,
            sweeps: used.iter().map(|&i| self.counts[k][i]).min().unwrap_or(0),
            sensors: used.len() as u32,
        })
    }
}

/// The outcome of choosing among the stations' candidates.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// `base` with every estimated station's pose replaced by its chosen candidate.
    pub stations: StationSet,
    /// Index of the chosen candidate per estimate.
    pub chosen: Vec<usize>,
    /// Motion sweeps solved as ok under the chosen combination, of those given.
    pub solved: usize,
    /// Median RMS residual of those solves (rad); NaN without motion data.
    pub median_rms_rad: f64,
    /// Median residual of the runner-up combination (rad; none with a single one). Its
    /// ratio to `median_rms_rad` says how clear the choice was.
    pub runner_up_median_rms_rad: Option<f64>,
}

/// Chooses one candidate per station: the combination under which the `motion` sweeps
/// (the pen moved about the volume) solve with the lowest median residual, among those that
/// solve at least half as many sweeps as the best. Without motion sweeps, each station's best-fitting candidate is taken.
/// Stations of `base` that were not estimated keep their pose.
pub fn resolve_with_motion(
    base: &StationSet,
    estimates: &[StationEstimate],
    profile: &PenProfile,
    motion: &[Observation],
    config: SolverConfig,
) -> Resolved {
    let with = |choice: &[usize]| {
        let mut stations = base.clone();
        for (estimate, &c) in estimates.iter().zip(choice) {
            let pose = estimate.candidates[c].tracker_from_station;
            match stations.stations.iter_mut().find(|s| s.id == estimate.id) {
                Some(station) => station.tracker_from_station = pose,
                None => stations.stations.push(crate::pose::stations::Station {
                    id: estimate.id,
                    tracker_from_station: pose,
                    calibration: None,
                }),
            }
        }
        stations
    };
    let score = |stations: &StationSet| {
        let mut solver = PenSolver::new(profile.clone(), stations, config);
        let mut rms: Vec<f64> = motion
            .iter()
            .map(|o| solver.solve(o))
            .filter(|s| s.status == PenStatus::Ok)
            .map(|s| s.rms_residual_rad)
            .collect();
        rms.sort_by(f64::total_cmp);
        let median = rms.get(rms.len() / 2).copied().unwrap_or(f64::NAN);
        (rms.len(), median)
    };
    let counts: Vec<usize> = estimates
        .iter()
        .enumerate()
        .map(|(i, e)| {
            if i < MAX_RESOLVED_STATIONS {
                e.candidates.len()
            } else {
                1
            }
        })
        .collect();
    let combinations: usize = if motion.is_empty() {
        1
    } else {
        counts.iter().product()
    };
    let mut ranked: Vec<(Vec<usize>, usize, f64)> = (0..combinations)
        .map(|mut index| {
            let choice: Vec<usize> = counts
                .iter()
                .map(|&n| {
                    let c = index % n;
                    index /= n;
                    c
                })
                .collect();
            let (solved, median) = score(&with(&choice));
            (choice, solved, median)
        })
        .collect();
    // A wrong station still lets many poses pass the solver's loose residual limit, so the
    // residual decides among the combinations that solve at least half as often as the best.
    let most = ranked.iter().map(|r| r.1).max().unwrap_or(0);
    ranked.retain(|r| 2 * r.1 >= most);
    ranked.sort_by(|a, b| a.2.total_cmp(&b.2).then(b.1.cmp(&a.1)));
    let (chosen, solved, median_rms_rad) = ranked[0].clone();
    Resolved {
        stations: with(&chosen),
        chosen,
        solved,
        median_rms_rad,
        runner_up_median_rms_rad: ranked.get(1).map(|r| r.2),
    }
}
