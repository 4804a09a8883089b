//! Accuracy of the whole pen path against ground truth: random poses across the working
//! volume are held still for a few rotor turns each, emitted as deck bytes by the
//! simulator (calibration model, angle noise, quantisation), decoded and solved by the
//! real tracker, and compared with the truth.
//!
//! A pose is only scored once every station has swept it (its first turns mix in the
//! previous pose), so the figures are those of the solver, not of motion between sweeps.

use crate::lighthouse::calibration::Generation;
use crate::pose::pen::PenProfile;
use crate::pose::solver::SolverConfig;
use crate::pose::stations::StationSet;
use crate::pose::tracker::PenTracker;
use crate::sim::pen_sim::{PenSimulator, SimConfig};
use base::frames::Pose;
use base::rng::Rng;
use nalgebra::{Point3, UnitQuaternion, Vector3};
use shm_types::PenStatus;

/// Interval between simulator calls (ns): 120 Hz.
const CALL_INTERVAL_NS: u64 = 8_333_333;

/// What to simulate.
#[derive(Debug, Clone)]
pub struct AccuracyStudy {
    /// Stations and their calibration (also the generation, LH1 or LH2).
    pub stations: StationSet,
    /// The pen.
    pub profile: PenProfile,
    /// Standard deviation of the angle noise (rad).
    pub noise_rad: f64,
    /// Probability that a sensor is occluded for one turn or cycle.
    pub occlusion: f64,
    /// Number of random poses.
    pub poses: usize,
    /// Centre of the working volume (m, tracker frame).
    pub centre_in_tracker: Point3<f64>,
    /// Half extents of the working volume (m, tracker axes).
    pub half_extent_m: [f64; 3],
    /// Largest tilt of the pen from vertical (rad).
    pub max_tilt_rad: f64,
    /// Solver settings.
    pub solver: SolverConfig,
    /// Seed of the pose and noise generators.
    pub seed: u64,
}

impl AccuracyStudy {
    /// The demo cell's two LH2 stations (2.5–2.7 m away) and the lighthouse deck over a
    /// 0.5 × 0.5 × 0.2 m volume at the table, tilts up to 30°, at `noise_rad`.
    pub fn demo(noise_rad: f64) -> Self {
        Self {
            stations: StationSet::demo(),
            profile: PenProfile::lighthouse_deck(),
            noise_rad,
            occlusion: 0.0,
            poses: 200,
            centre_in_tracker: Point3::new(0.0, 0.0, 0.1),
            half_extent_m: [0.25, 0.25, 0.1],
            max_tilt_rad: 30f64.to_radians(),
            solver: SolverConfig::default(),
            seed: 11,
        }
    }
}

/// Error percentiles of a study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccuracyReport {
    /// Samples scored (every station had swept the held pose).
    pub scored: usize,
    /// Of those, samples the solver returned as ok.
    pub solved: usize,
    /// Pen origin position error: median, 95th percentile, maximum (m).
    pub position_m: [f64; 3],
    /// Orientation error (angle of `truth⁻¹ · estimate`): median, 95th percentile, maximum (rad).
    pub orientation_rad: [f64; 3],
    /// Tip position error: median, 95th percentile, maximum (m).
    pub tip_m: [f64; 3],
    /// The solver's own position standard deviation: median, 95th percentile, maximum (m).
    pub position_sigma_m: [f64; 3],
    /// The solver's own orientation standard deviation: median, 95th percentile, maximum (rad).
    pub orientation_sigma_rad: [f64; 3],
}

fn percentiles(values: &mut [f64]) -> [f64; 3] {
    if values.is_empty() {
        return [f64::NAN; 3];
    }
    values.sort_by(f64::total_cmp);
    let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
    [at(0.5), at(0.95), at(1.0)]
}

/// A random pose: position uniform in the volume, tilt uniform up to the limit about a
/// random horizontal axis, heading uniform.
fn random_pose(study: &AccuracyStudy, rng: &mut Rng) -> Pose {
    let mut offset = [0.0; 3];
    for (o, h) in offset.iter_mut().zip(study.half_extent_m) {
        *o = (2.0 * rng.unit() - 1.0) * h;
    }
    let heading = core::f64::consts::TAU * rng.unit();
    let tilt_axis = core::f64::consts::TAU * rng.unit();
    let tilt = study.max_tilt_rad * rng.unit();
    let axis = Vector3::new(tilt_axis.cos(), tilt_axis.sin(), 0.0);
    let rotation = UnitQuaternion::from_scaled_axis(axis * tilt)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), heading);
    Pose::from_parts(
        (study.centre_in_tracker.coords + Vector3::from(offset)).into(),
        rotation,
    )
}

/// Runs a study.
pub fn run_accuracy_study(study: &AccuracyStudy) -> AccuracyReport {
    let (settle, hold) = match study.stations.generation {
        // Every station sweeps once per `stations` turns; LH1 needs both axes of both.
        Generation::Lh2 => (study.stations.stations.len() as u64, 6u64),
        Generation::Lh1 => (6, 12),
    };
    let mut sim = PenSimulator::new(SimConfig {
        angle_noise_rad: study.noise_rad,
        occlusion: study.occlusion,
        seed: study.seed,
        ..SimConfig::clean(study.stations.clone(), study.profile.clone())
    });
    let mut tracker = PenTracker::new(study.profile.clone(), &study.stations, study.solver);
    let mut rng = Rng::new(study.seed ^ 0x5eed);
    let (mut position, mut orientation, mut tip) = (Vec::new(), Vec::new(), Vec::new());
    let (mut position_sigma, mut orientation_sigma) = (Vec::new(), Vec::new());
    let (mut scored, mut bytes) = (0usize, Vec::new());
    let mut t_ns = 100_000_000u64;
    for _ in 0..study.poses {
        let truth = random_pose(study, &mut rng);
        let start_ns = t_ns;
        for _ in 0..hold {
            bytes.clear();
            sim.emit(t_ns, &truth, &mut bytes);
            tracker.feed(&bytes, t_ns, |sample| {
                let t_sample_ns = sample.solution.t_ticks * 125 / 3;
                if t_sample_ns < start_ns + settle * CALL_INTERVAL_NS {
                    return;
                }
                scored += 1;
                if sample.solution.status != PenStatus::Ok {
                    return;
                }
                let s = &sample.solution;
                position.push(
                    (s.tracker_from_pen.translation.vector - truth.translation.vector).norm(),
                );
                orientation.push(s.tracker_from_pen.rotation.angle_to(&truth.rotation));
                tip.push((s.tip_in_tracker - truth * study.profile.tip_in_pen).norm());
                position_sigma.push(s.position_sigma_m);
                orientation_sigma.push(s.orientation_sigma_rad);
            });
            t_ns += CALL_INTERVAL_NS;
        }
    }
    AccuracyReport {
        scored,
        solved: position.len(),
        position_m: percentiles(&mut position),
        orientation_rad: percentiles(&mut orientation),
        tip_m: percentiles(&mut tip),
        position_sigma_m: percentiles(&mut position_sigma),
        orientation_sigma_rad: percentiles(&mut orientation_sigma),
    }
}
