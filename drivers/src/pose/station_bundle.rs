//! Station geometry refined from the pen resting at several places (a bundle adjustment,
//! as cfclient's geometry estimation does it): the poses of the stations and of the pen at
//! every place are fitted together to the averaged angles, one station held fixed so the
//! tracker frame stays the file's.
//!
//! A stations file registered from one resting pose is only as good as that pose's angles:
//! the rays of two stations to one sensor then miss each other by millimetres elsewhere in
//! the volume (up to 16 mm on the real deck recordings). With the pen laid at a few places
//! spread over the volume, the stations' relative poses are over-determined and the fit
//! removes that inconsistency. Scale comes from the pen's own sensor geometry.
//!
//! Residuals are the LH1-style azimuth/elevation differences (rad), with analytic
//! Jacobians: for a place, a translation step in the tracker frame and a rotation step on
//! the left about the pen origin (as [`crate::pose::pose_refine`]); for a station, the same about
//! the station's origin. Plain least squares: averaged angles have no outliers to fear.

use crate::pose::pen::PenProfile;
use crate::pose::pen::MAX_PEN_SENSORS;
use crate::pose::solver::{Observation, PenSolver, SolverConfig};
use crate::pose::station_survey::StationSurvey;
use crate::pose::stations::StationSet;
use base::frames::Pose;
use nalgebra::{DMatrix, DVector, Point3, UnitQuaternion, Vector3};
use shm_types::PenStatus;

/// Fewest places a station must be seen at (with at least four sensors) for its pose to be
/// refined; a station seen at fewer keeps the file's pose.
pub const MIN_PLACES_PER_STATION: usize = 2;

/// Settings of the refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BundleConfig {
    /// Fewest sweeps of a sensor at a place to use its averaged angles.
    pub min_sweeps: u32,
    /// The station whose pose is kept (it fixes the tracker frame); `None`: the lowest id
    /// among those seen at the most places.
    pub fixed_station: Option<u8>,
    /// Most Levenberg–Marquardt iterations.
    pub max_iterations: u32,
}

impl Default for BundleConfig {
    fn default() -> Self {
        Self {
            min_sweeps: 50,
            fixed_station: None,
            max_iterations: 200,
        }
    }
}

/// How far refinement moved one station, and how well its new pose is known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationShift {
    /// Station id.
    pub id: u8,
    /// Distance between the given and the refined station origin (m, tracker frame).
    pub moved_m: f64,
    /// Angle between the given and the refined orientation (rad).
    pub turned_rad: f64,
    /// Standard deviation of the refined origin (m): `sqrt(trace)` of its covariance.
    pub position_sigma_m: f64,
    /// Standard deviation of the refined orientation (rad).
    pub orientation_sigma_rad: f64,
}

/// The outcome of a refinement.
#[derive(Debug, Clone, PartialEq)]
pub struct RefinedGeometry {
    /// The given set with the refined poses (calibrations unchanged).
    pub stations: StationSet,
    /// The pen's pose at each place under the refined stations (tracker frame).
    pub tracker_from_pen: Vec<Pose>,
    /// The station kept as given.
    pub fixed_station: u8,
    /// Stations refined, with how far they moved.
    pub shifts: Vec<StationShift>,
    /// Stations seen at fewer than [`MIN_PLACES_PER_STATION`] places, kept as given.
    pub kept: Vec<u8>,
    /// RMS angle residual with the given stations, each place's pose fitted (rad).
    pub rms_before_rad: f64,
    /// RMS angle residual after the joint fit (rad).
    pub rms_after_rad: f64,
    /// Angles fitted (azimuth and elevation count one each).
    pub angles: usize,
    /// Parameters fitted (six per place and per refined station).
    pub parameters: usize,
    /// Iterations of the joint fit.
    pub iterations: u32,
}

/// Why the geometry could not be refined.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BundleError {
    /// The pen's pose at a place could not be solved from the given stations.
    #[error("place {place}: the pen's pose is not solved from the given stations ({status})")]
    PlaceUnsolved {
        /// Index of the place.
        place: usize,
        /// The solver's status name.
        status: &'static str,
    },
    /// The fixed station is not seen at any place.
    #[error("station {id} (to be kept fixed) is not seen with four sensors at any place")]
    FixedStationUnseen {
        /// Station id.
        id: u8,
    },
    /// No station other than the fixed one is seen at enough places.
    #[error("no station besides the fixed one ({fixed}) is seen at {MIN_PLACES_PER_STATION} or more places: nothing to refine")]
    NothingToRefine {
        /// The fixed station.
        fixed: u8,
    },
    /// Fewer angles than parameters: the fit is not determined.
    #[error("{angles} angles for {parameters} parameters: lay the pen at more places")]
    NoRedundancy {
        /// Angles available.
        angles: usize,
        /// Parameters to fit.
        parameters: usize,
    },
    /// The normal equations are singular or a sensor fell behind its station.
    #[error("the joint fit failed: {0}")]
    Diverged(&'static str),
}

/// One averaged azimuth/elevation pair: which place, station (index into the set) and
/// sensor, and the angles (rad).
#[derive(Debug, Clone, Copy)]
struct Angles {
    place: usize,
    station: usize,
    sensor_in_pen: Vector3<f64>,
    angles: [f64; 2],
}

/// The unknowns: every place's pen pose and the free stations' poses.
#[derive(Debug, Clone)]
struct State {
    tracker_from_pen: Vec<Pose>,
    tracker_from_station: Vec<Pose>,
}

/// Which stations move, and where their six parameters start in the step vector.
#[derive(Debug, Clone)]
struct Layout {
    places: usize,
    /// Per station: offset of its parameters, `None` when it is held.
    station_offset: Vec<Option<usize>>,
    len: usize,
}

impl Layout {
    fn new(places: usize, free: &[bool]) -> Self {
        let mut len = 6 * places;
        let station_offset = free
            .iter()
            .map(|&f| {
                f.then(|| {
                    len += 6;
                    len - 6
                })
            })
            .collect();
        Self {
            places,
            station_offset,
            len,
        }
    }
}

/// Refines the stations of `base` from `places` (one survey of averaged angles per place
/// the pen rested at, see [`StationSurvey`]), the pen described by `profile`.
pub fn refine_geometry(
    base: &StationSet,
    profile: &PenProfile,
    places: &[StationSurvey],
    config: &BundleConfig,
) -> Result<RefinedGeometry, BundleError> {
    let sensors = profile.sensors_in_pen.len().min(MAX_PEN_SENSORS);
    let mut angles = Vec::new();
    let mut places_seen = vec![0usize; base.stations.len()];
    for (place, survey) in places.iter().enumerate() {
        for (index, station) in base.stations.iter().enumerate() {
            let seen: Vec<(usize, [f64; 2])> = (0..sensors)
                .filter_map(|i| Some((i, survey.mean(station.id, i, config.min_sweeps)?)))
                .collect();
            if seen.len() >= 4 {
                places_seen[index] += 1;
            }
            angles.extend(seen.into_iter().map(|(i, a)| Angles {
                place,
                station: index,
                sensor_in_pen: profile.sensors_in_pen[i].coords,
                angles: a,
            }));
        }
    }
    let fixed_index = match config.fixed_station {
        Some(id) => base
            .stations
            .iter()
            .position(|s| s.id == id)
            .filter(|&k| places_seen[k] > 0)
            .ok_or(BundleError::FixedStationUnseen { id })?,
        None => (0..base.stations.len())
            .max_by_key(|&k| (places_seen[k], std::cmp::Reverse(k)))
            .filter(|&k| places_seen[k] > 0)
            .ok_or(BundleError::FixedStationUnseen {
                id: base.stations.first().map_or(0, |s| s.id),
            })?,
    };
    let fixed_station = base.stations[fixed_index].id;
    let free: Vec<bool> = (0..base.stations.len())
        .map(|k| k != fixed_index && places_seen[k] >= MIN_PLACES_PER_STATION)
        .collect();
    let kept = (0..base.stations.len())
        .filter(|&k| k != fixed_index && !free[k])
        .map(|k| base.stations[k].id)
        .collect();
    if !free.contains(&true) {
        return Err(BundleError::NothingToRefine {
            fixed: fixed_station,
        });
    }
    let layout = Layout::new(places.len(), &free);
    let observed = 2 * angles.len();
    if observed <= layout.len {
        return Err(BundleError::NoRedundancy {
            angles: observed,
            parameters: layout.len,
        });
    }
    let start = State {
        tracker_from_pen: initial_places(base, profile, places, config.min_sweeps)?,
        tracker_from_station: base
            .stations
            .iter()
            .map(|s| s.tracker_from_station)
            .collect(),
    };
    // The given stations' residual, each place fitted alone (stations held).
    let held = Layout::new(places.len(), &vec![false; base.stations.len()]);
    let before = fit(&angles, &held, start, config.max_iterations)?;
    let after = fit(
        &angles,
        &layout,
        before.state.clone(),
        config.max_iterations,
    )?;
    let covariance = after
        .information
        .clone()
        .try_inverse()
        .ok_or(BundleError::Diverged("singular normal equations"))?
        * (after.sum_sq / (observed - layout.len) as f64);
    let shifts = base
        .stations
        .iter()
        .enumerate()
        .filter_map(|(k, s)| {
            let offset = layout.station_offset[k]?;
            let refined = after.state.tracker_from_station[k];
            let block = |at: usize| {
                covariance
                    .view((offset + at, offset + at), (3, 3))
                    .trace()
                    .max(0.0)
                    .sqrt()
            };
            Some(StationShift {
                id: s.id,
                moved_m: (refined.translation.vector - s.tracker_from_station.translation.vector)
                    .norm(),
                turned_rad: refined.rotation.angle_to(&s.tracker_from_station.rotation),
                position_sigma_m: block(0),
                orientation_sigma_rad: block(3),
            })
        })
        .collect();
    let mut stations = base.clone();
    for (station, pose) in stations
        .stations
        .iter_mut()
        .zip(&after.state.tracker_from_station)
    {
        station.tracker_from_station = *pose;
    }
    let rms_after_rad = after.rms_rad(observed);
    Ok(RefinedGeometry {
        stations,
        tracker_from_pen: after.state.tracker_from_pen,
        fixed_station,
        shifts,
        kept,
        rms_before_rad: before.rms_rad(observed),
        rms_after_rad,
        angles: observed,
        parameters: layout.len,
        iterations: after.iterations,
    })
}

/// Each place's pen pose solved from its averaged angles under the given stations.
fn initial_places(
    base: &StationSet,
    profile: &PenProfile,
    places: &[StationSurvey],
    min_sweeps: u32,
) -> Result<Vec<Pose>, BundleError> {
    let sensors = profile.sensors_in_pen.len().min(MAX_PEN_SENSORS);
    places
        .iter()
        .enumerate()
        .map(|(place, survey)| {
            let mut solver = PenSolver::new(profile.clone(), base, SolverConfig::default());
            let mut last = None;
            for station in &base.stations {
                let mut observation = Observation::empty(station.id, 0);
                for (i, slot) in observation.sensors.iter_mut().enumerate().take(sensors) {
                    *slot = survey.mean(station.id, i, min_sweeps);
                }
                if observation.sensors.iter().any(Option::is_some) {
                    last = Some(solver.solve(&observation));
                }
            }
            match last {
                Some(s) if s.status == PenStatus::Ok => Ok(s.tracker_from_pen),
                Some(s) => Err(BundleError::PlaceUnsolved {
                    place,
                    status: s.status.name(),
                }),
                None => Err(BundleError::PlaceUnsolved {
                    place,
                    status: PenStatus::Occluded.name(),
                }),
            }
        })
        .collect()
}

/// A converged fit: its state, JᵀJ (for the covariance), Σr² (rad²) and iterations.
struct Fit {
    state: State,
    information: DMatrix<f64>,
    sum_sq: f64,
    iterations: u32,
}

impl Fit {
    fn rms_rad(&self, observed: usize) -> f64 {
        (self.sum_sq / observed.max(1) as f64).sqrt()
    }
}

/// The sensor of `a` in the frame of its station; `None` behind the station.
fn in_station(a: &Angles, state: &State) -> Option<(Vector3<f64>, Vector3<f64>, Vector3<f64>)> {
    let pen = &state.tracker_from_pen[a.place];
    let station = &state.tracker_from_station[a.station];
    let lever = pen.rotation * a.sensor_in_pen;
    let sensor = pen.translation.vector + lever;
    let p = station
        .inverse_transform_point(&Point3::from(sensor))
        .coords;
    (p.x > 1e-6).then_some((p, lever, sensor))
}

/// Predicted − observed azimuth and elevation (rad) of `a`, its sensor at `p` in the
/// station frame.
fn residuals(a: &Angles, p: &Vector3<f64>) -> [f64; 2] {
    [p.y.atan2(p.x) - a.angles[0], p.z.atan2(p.x) - a.angles[1]]
}

/// Σr² of a state (rad²); `None` when a sensor is behind its station.
fn sum_of_squares(angles: &[Angles], state: &State) -> Option<f64> {
    let mut total = 0.0;
    for a in angles {
        let (p, _, _) = in_station(a, state)?;
        total += residuals(a, &p).iter().map(|r| r * r).sum::<f64>();
    }
    Some(total)
}

/// JᵀJ and Jᵀr at a state.
fn normal_equations(
    angles: &[Angles],
    layout: &Layout,
    state: &State,
) -> Option<(DMatrix<f64>, DVector<f64>)> {
    let mut h = DMatrix::zeros(layout.len, layout.len);
    let mut g = DVector::zeros(layout.len);
    let mut row = DVector::zeros(layout.len);
    for a in angles {
        let (p, lever, sensor) = in_station(a, state)?;
        let station = &state.tracker_from_station[a.station];
        let to_tracker = station.rotation.to_rotation_matrix().into_inner();
        let (xy, xz) = (p.x * p.x + p.y * p.y, p.x * p.x + p.z * p.z);
        // Gradients of azimuth and elevation with respect to the sensor, in tracker axes.
        let grads = [
            to_tracker * Vector3::new(-p.y / xy, p.x / xy, 0.0),
            to_tracker * Vector3::new(-p.z / xz, 0.0, p.x / xz),
        ];
        let from_station = sensor - station.translation.vector;
        for (grad, r) in grads.iter().zip(residuals(a, &p)) {
            row.fill(0.0);
            let place = 6 * a.place;
            row.rows_mut(place, 3).copy_from(grad);
            row.rows_mut(place + 3, 3).copy_from(&lever.cross(grad));
            if let Some(offset) = layout.station_offset[a.station] {
                // Moving the station by δt moves the sensor by −δt in its frame; turning it
                // by δθ about its origin turns the sensor by −δθ.
                row.rows_mut(offset, 3).copy_from(&(-grad));
                row.rows_mut(offset + 3, 3)
                    .copy_from(&grad.cross(&from_station));
            }
            h.ger(1.0, &row, &row, 1.0);
            g.axpy(r, &row, 1.0);
        }
    }
    Some((h, g))
}

/// `state` moved by `step` (laid out as `layout`).
fn apply_step(state: &State, layout: &Layout, step: &DVector<f64>) -> State {
    let moved = |pose: &Pose, at: usize| {
        let v = |i: usize| Vector3::new(step[at + i], step[at + i + 1], step[at + i + 2]);
        let rotation = UnitQuaternion::from_scaled_axis(v(3)) * pose.rotation;
        Pose::from_parts((pose.translation.vector + v(0)).into(), rotation)
    };
    State {
        tracker_from_pen: (0..layout.places)
            .map(|k| moved(&state.tracker_from_pen[k], 6 * k))
            .collect(),
        tracker_from_station: state
            .tracker_from_station
            .iter()
            .zip(&layout.station_offset)
            .map(|(pose, offset)| offset.map_or(*pose, |at| moved(pose, at)))
            .collect(),
    }
}

/// Levenberg–Marquardt over the parameters of `layout`, from `start`.
fn fit(
    angles: &[Angles],
    layout: &Layout,
    start: State,
    max_iterations: u32,
) -> Result<Fit, BundleError> {
    let behind = BundleError::Diverged("a sensor fell behind its station");
    let mut state = start;
    let mut current = sum_of_squares(angles, &state).ok_or(behind.clone())?;
    let mut lambda = 1e-3;
    let mut iterations = 0;
    while iterations < max_iterations {
        iterations += 1;
        let (h, g) = normal_equations(angles, layout, &state).ok_or(behind.clone())?;
        let mut accepted = None;
        for _ in 0..10 {
            let mut damped = h.clone();
            for i in 0..layout.len {
                damped[(i, i)] += lambda * h[(i, i)].max(1e-12);
            }
            let Some(step) = damped.cholesky().map(|ch| -ch.solve(&g)) else {
                lambda *= 10.0;
                continue;
            };
            let candidate = apply_step(&state, layout, &step);
            match sum_of_squares(angles, &candidate) {
                Some(next) if next <= current => {
                    accepted = Some((candidate, next, step.amax()));
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        // No step lowers the cost: at the minimum up to numerical precision.
        let Some((candidate, next, largest_step)) = accepted else {
            break;
        };
        let flat = current - next <= 1e-12 * current.max(1e-30);
        state = candidate;
        current = next;
        lambda = (lambda * 0.1).max(1e-12);
        if flat || largest_step < 1e-10 {
            break;
        }
    }
    let (information, _) = normal_equations(angles, layout, &state).ok_or(behind)?;
    Ok(Fit {
        state,
        information,
        sum_sq: current,
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The demo stations; the pen at five places over the volume, each turned differently.
    fn places() -> Vec<Pose> {
        [
            ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
            ([0.4, -0.3, 0.1], [0.1, 0.0, 0.6]),
            ([-0.5, 0.2, 0.3], [-0.1, 0.15, -0.8]),
            ([0.2, 0.5, 0.6], [0.0, -0.2, 1.9]),
            ([-0.3, -0.4, 0.5], [0.2, 0.1, 2.8]),
        ]
        .iter()
        .map(|&(t, w)| {
            Pose::from_parts(
                Point3::from(t).into(),
                UnitQuaternion::from_scaled_axis(Vector3::from(w)),
            )
        })
        .collect()
    }

    /// Surveys of the exact angles the stations of `truth` see at each place, `sweeps` times.
    fn surveys(truth: &StationSet, profile: &PenProfile, sweeps: u32) -> Vec<StationSurvey> {
        places()
            .iter()
            .map(|pen| {
                let mut survey = StationSurvey::new();
                for s in &truth.stations {
                    let mut o = Observation::empty(s.id, 0);
                    for (i, slot) in o.sensors.iter_mut().enumerate().take(4) {
                        let p = s
                            .tracker_from_station
                            .inverse_transform_point(&(pen * profile.sensors_in_pen[i]));
                        *slot = Some([p.y.atan2(p.x), p.z.atan2(p.x)]);
                    }
                    for _ in 0..sweeps {
                        survey.add(&o);
                    }
                }
                survey
            })
            .collect()
    }

    /// `truth` with station 1 moved by 39 mm and turned by 14 mrad.
    fn disturbed(truth: &StationSet) -> StationSet {
        let mut given = truth.clone();
        let pose = &mut given.stations[1].tracker_from_station;
        *pose = Pose::from_parts(
            (pose.translation.vector + Vector3::new(0.03, -0.02, 0.015)).into(),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.01, -0.008, 0.006)) * pose.rotation,
        );
        given
    }

    #[test]
    fn a_disturbed_station_is_recovered_from_five_resting_places() {
        let truth = StationSet::demo();
        let profile = PenProfile::lighthouse_deck();
        let given = disturbed(&truth);
        let moved = (given.stations[1].tracker_from_station.translation.vector
            - truth.stations[1].tracker_from_station.translation.vector)
            .norm();
        let turned = given.stations[1]
            .tracker_from_station
            .rotation
            .angle_to(&truth.stations[1].tracker_from_station.rotation);
        assert!(moved > 0.03 && turned > 0.01, "{moved} m, {turned} rad");
        let refined = refine_geometry(
            &given,
            &profile,
            &surveys(&truth, &profile, 60),
            &BundleConfig::default(),
        )
        .unwrap();
        assert_eq!(refined.fixed_station, 0);
        assert!(refined.kept.is_empty());
        let station = refined.stations.stations[1].tracker_from_station;
        let truth_pose = truth.stations[1].tracker_from_station;
        let error_m = (station.translation.vector - truth_pose.translation.vector).norm();
        let error_rad = station.rotation.angle_to(&truth_pose.rotation);
        assert!(error_m < 1e-6, "station 1 off by {error_m} m");
        assert!(error_rad < 1e-7, "station 1 off by {error_rad} rad");
        assert_eq!(
            refined.stations.stations[0].tracker_from_station,
            truth.stations[0].tracker_from_station
        );
        for (fitted, pen) in refined.tracker_from_pen.iter().zip(places()) {
            assert!((fitted.translation.vector - pen.translation.vector).norm() < 1e-6);
        }
        assert!(refined.rms_before_rad > 1e-3, "{}", refined.rms_before_rad);
        assert!(refined.rms_after_rad < 1e-9, "{}", refined.rms_after_rad);
        let shift = refined.shifts[0];
        assert_eq!(shift.id, 1);
        assert!((shift.moved_m - moved).abs() < 1e-6);
        assert!((shift.turned_rad - turned).abs() < 1e-6);
        assert_eq!(refined.angles, 5 * 2 * 4 * 2);
        assert_eq!(refined.parameters, 6 * 5 + 6);
    }

    #[test]
    fn the_jacobian_matches_finite_differences() {
        let truth = StationSet::demo();
        let profile = PenProfile::lighthouse_deck();
        let given = disturbed(&truth);
        let surveys = surveys(&truth, &profile, 60);
        let mut angles = Vec::new();
        for (place, survey) in surveys.iter().enumerate() {
            for (index, s) in given.stations.iter().enumerate() {
                for i in 0..4 {
                    angles.push(Angles {
                        place,
                        station: index,
                        sensor_in_pen: profile.sensors_in_pen[i].coords,
                        angles: survey.mean(s.id, i, 1).unwrap(),
                    });
                }
            }
        }
        let layout = Layout::new(5, &[false, true]);
        let state = State {
            tracker_from_pen: places(),
            tracker_from_station: given
                .stations
                .iter()
                .map(|s| s.tracker_from_station)
                .collect(),
        };
        let (_, g) = normal_equations(&angles, &layout, &state).unwrap();
        // Jᵀr is half the gradient of Σr².
        let h = 1e-7;
        for j in 0..layout.len {
            let mut step = DVector::zeros(layout.len);
            step[j] = h;
            let plus = sum_of_squares(&angles, &apply_step(&state, &layout, &step)).unwrap();
            step[j] = -h;
            let minus = sum_of_squares(&angles, &apply_step(&state, &layout, &step)).unwrap();
            let numeric = (plus - minus) / (4.0 * h);
            assert!(
                (numeric - g[j]).abs() <= 1e-4 * g[j].abs() + 1e-10,
                "parameter {j}: analytic {} numeric {numeric}",
                g[j]
            );
        }
    }

    #[test]
    fn too_few_places_or_angles_are_refused() {
        let truth = StationSet::demo();
        let profile = PenProfile::lighthouse_deck();
        let all = surveys(&truth, &profile, 60);
        let one = refine_geometry(&truth, &profile, &all[..1], &BundleConfig::default());
        assert_eq!(one, Err(BundleError::NothingToRefine { fixed: 0 }));
        let sparse = refine_geometry(
            &truth,
            &profile,
            &all,
            &BundleConfig {
                min_sweeps: 61,
                ..BundleConfig::default()
            },
        );
        assert_eq!(sparse, Err(BundleError::FixedStationUnseen { id: 0 }));
        let unknown = refine_geometry(
            &truth,
            &profile,
            &all,
            &BundleConfig {
                fixed_station: Some(7),
                ..BundleConfig::default()
            },
        );
        assert_eq!(unknown, Err(BundleError::FixedStationUnseen { id: 7 }));
        // A place where one sensor alone is seen: no pose.
        let mut away = StationSurvey::new();
        let mut o = Observation::empty(0, 0);
        o.sensors[0] = Some([3.0, 0.0]);
        for _ in 0..60 {
            away.add(&o);
        }
        let mut with_bad = all.clone();
        with_bad.push(away);
        let bad = refine_geometry(&truth, &profile, &with_bad, &BundleConfig::default());
        assert!(
            matches!(bad, Err(BundleError::PlaceUnsolved { place: 5, .. })),
            "{bad:?}"
        );
    }
}
