//! Pose accuracy of the full pen path (simulator → deck bytes → decoder → calibration
//! correction → solver) against ground truth, and the solver's degenerate cases.

use base::frames::Pose;
use drivers::azimuth_elevation;
use drivers::Generation;
use drivers::PenProfile;
use drivers::StationSet;
use drivers::{run_accuracy_study, AccuracyReport, AccuracyStudy};
use drivers::{Observation, PenSolver, SolveMethod, SolverConfig};
use nalgebra::{Point3, Vector3};
use shm_types::PenStatus;

fn mm(v: [f64; 3]) -> [f64; 3] {
    v.map(|x| x * 1e3)
}

fn report(label: &str, r: &AccuracyReport) {
    eprintln!(
        "{label}: {}/{} solved; position {:.3?} mm, orientation {:.2?}°, tip {:.2?} mm; own σ position {:.3?} mm, orientation {:.2?}°",
        r.solved,
        r.scored,
        mm(r.position_m),
        r.orientation_rad.map(f64::to_degrees),
        mm(r.tip_m),
        mm(r.position_sigma_m),
        r.orientation_sigma_rad.map(f64::to_degrees),
    );
}

#[test]
fn noise_free_lh2_stream_is_solved_to_the_quantisation_limit() {
    let r = run_accuracy_study(&AccuracyStudy::demo(0.0));
    report("LH2 noise-free", &r);
    // Every settled sample solves but those a lost turn left without a partner station
    // (a real deck's frames lose ~1.4 % of the turns).
    assert!(
        r.solved as f64 >= 0.97 * r.scored as f64,
        "{} of {}",
        r.solved,
        r.scored
    );
    // A block seen by one sensor only never has a channel (its only frame is the first),
    // so tilted poses lose more turns than the 1.4 % of a level pen.
    assert!(r.scored >= 600, "{} scored", r.scored);
    // The only error left is the deck's 6 MHz quantisation of the sweep (15 µrad RMS), and
    // half a tick more where an offset is derived from its block's reference frame.
    assert!(r.position_m[0] <= 0.05e-3, "median {:?}", r.position_m);
    assert!(r.position_m[1] <= 0.08e-3, "p95 {:?}", r.position_m);
    assert!(r.orientation_rad[1] <= 0.5f64.to_radians());
}

#[test]
fn noisy_lh2_stream_reaches_the_information_limit() {
    for (noise, position_p95, orientation_p95) in [(1e-4, 0.5e-3, 3.0f64), (1e-3, 4.5e-3, 26.0)] {
        let r = run_accuracy_study(&AccuracyStudy::demo(noise));
        report(&format!("LH2 {noise} rad"), &r);
        assert!(r.solved as f64 >= 0.98 * r.scored as f64);
        assert!(r.position_m[1] <= position_p95, "{:?}", r.position_m);
        assert!(
            r.orientation_rad[1] <= orientation_p95.to_radians(),
            "{:?}",
            r.orientation_rad
        );
        // The errors are what the solver's own covariance predicts: it extracts what the
        // angles hold, and its uncertainty can be trusted.
        for (error, sigma) in [
            (r.position_m[0], r.position_sigma_m[0]),
            (r.orientation_rad[0], r.orientation_sigma_rad[0]),
        ] {
            let ratio = error / sigma;
            assert!((0.6..1.5).contains(&ratio), "error/σ = {ratio}");
        }
    }
}

#[test]
fn full_solver_beats_crossing_beams_under_occlusion() {
    // With sensors dropping out, crossing beams needs each sensor seen by two stations;
    // the full solver uses every angle.
    let mut full = AccuracyStudy::demo(1e-4);
    full.poses = 120;
    let mut crossing = full.clone();
    crossing.solver = SolverConfig {
        method: SolveMethod::CrossingBeams,
        ..SolverConfig::default()
    };
    let occluded = |mut s: AccuracyStudy| {
        s.occlusion = 0.25;
        run_accuracy_study(&s)
    };
    let (f, c) = (occluded(full), occluded(crossing));
    report("full, 25 % occlusion", &f);
    report("crossing beams, 25 % occlusion", &c);
    assert!(
        f.solved > c.solved + c.solved / 5,
        "{} vs {}",
        f.solved,
        c.solved
    );
    assert!(f.position_m[1] <= 1.2 * c.position_m[1]);
    // And never a wild pose: a partial view it cannot disambiguate is flagged instead.
    assert!(
        f.orientation_rad[2] < 10f64.to_radians(),
        "{:?}",
        f.orientation_rad
    );
}

#[test]
fn lh1_stream_is_solved() {
    let mut study = AccuracyStudy::demo(4e-4);
    study.stations.generation = Generation::Lh1;
    study.poses = 100;
    let r = run_accuracy_study(&study);
    report("LH1 0.0004 rad", &r);
    assert!(r.solved as f64 >= 0.95 * r.scored as f64);
    assert!(r.position_m[1] <= 2.5e-3, "{:?}", r.position_m);
}

/// Ideal azimuth/elevation of `p_in_tracker` from a station, through its calibration and back.
fn observe(
    stations: &StationSet,
    id: u8,
    points_in_tracker: &[Point3<f64>],
    noise: &mut impl FnMut() -> f64,
) -> Observation {
    let station = stations.by_id(id).unwrap();
    let calibration = station.calibration.unwrap_or_default();
    let mut observation = Observation::empty(id, 1000);
    for (slot, p) in observation.sensors.iter_mut().zip(points_in_tracker) {
        let p = station.tracker_from_station.inverse_transform_point(p);
        let measured = calibration
            .measured(Generation::Lh2, [p.x, p.y, p.z])
            .unwrap()
            .map(|theta| theta + noise());
        let ideal = calibration.measured_to_ideal(Generation::Lh2, measured);
        let (az, el) = azimuth_elevation(ideal[0], ideal[1]);
        *slot = Some([az, el]);
    }
    observation
}

fn six_sensor_pen() -> PenProfile {
    let mut pen = PenProfile::lighthouse_deck();
    pen.name = "six".into();
    pen.sensors_in_pen = vec![
        Point3::new(0.03, 0.0, 0.0),
        Point3::new(-0.03, 0.01, 0.0),
        Point3::new(0.0, -0.03, 0.02),
        Point3::new(0.0, 0.03, 0.04),
        Point3::new(0.02, 0.02, -0.03),
        Point3::new(-0.02, -0.02, 0.05),
    ];
    pen.normals_in_pen = vec![Vector3::z(); 6];
    pen
}

#[test]
fn one_station_solves_a_non_coplanar_pen_cold_and_flags_the_deck() {
    let stations = StationSet::demo();
    let mut one = stations.clone();
    one.stations.truncate(1);
    let pen = six_sensor_pen();
    let truth = Pose::new(Vector3::new(0.05, 0.02, 0.1), Vector3::new(0.2, -0.1, 0.7));
    let points: Vec<_> = pen.sensors_in_pen.iter().map(|s| truth * s).collect();
    let mut state = 3u64;
    let mut noise = move || {
        // Uniform ±17 µrad: of the size of the deck's quantisation.
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 3.4e-5
    };
    let mut solver = PenSolver::new(pen.clone(), &one, SolverConfig::default());
    let solution = solver.solve(&observe(&stations, 0, &points, &mut noise));
    assert_eq!(solution.status, PenStatus::Ok, "{solution:?}");
    assert!(!solution.warm_start);
    let error = (solution.tracker_from_pen.translation.vector - truth.translation.vector).norm();
    assert!(error < 2e-3, "cold one-station error {error}");
    assert!(solution.tracker_from_pen.rotation.angle_to(&truth.rotation) < 1f64.to_radians());

    // The deck is coplanar: with one station it is flagged, never returned as a pose.
    let deck = PenProfile::lighthouse_deck();
    let points: Vec<_> = deck.sensors_in_pen.iter().map(|s| truth * s).collect();
    let mut solver = PenSolver::new(deck.clone(), &one, SolverConfig::default());
    let solution = solver.solve(&observe(&stations, 0, &points, &mut noise));
    assert_eq!(solution.status, PenStatus::Degenerate);
    // Two stations: solved.
    let mut solver = PenSolver::new(deck, &stations, SolverConfig::default());
    solver.solve(&observe(&stations, 0, &points, &mut noise));
    let solution = solver.solve(&observe(&stations, 1, &points, &mut noise));
    assert_eq!(solution.status, PenStatus::Ok);
    // Three sensors of one station, two of another: solved from all angles, no crossing.
    let mut partial = observe(&stations, 1, &points, &mut noise);
    partial.sensors[2] = None;
    partial.sensors[3] = None;
    let mut solver = PenSolver::new(
        PenProfile::lighthouse_deck(),
        &stations,
        SolverConfig::default(),
    );
    let warm = solver.solve(&observe(&stations, 0, &points, &mut noise));
    assert_eq!(warm.status, PenStatus::Degenerate);
    let solution = solver.solve(&partial);
    assert_eq!(solution.sweeps_used, 6);
    assert_eq!(solution.status, PenStatus::Ok, "{solution:?}");
}

#[test]
fn stations_that_disagree_give_no_pose() {
    // Station 0 swept the pen at one place, station 1 (within the partner age) 30 cm away:
    // no pose fits both, and none is returned (diverged, or degenerate when a twisted pose
    // fits loosely).
    let stations = StationSet::demo();
    let deck = PenProfile::lighthouse_deck();
    let here = Pose::new(Vector3::new(0.0, 0.0, 0.1), Vector3::zeros());
    let there = Pose::new(Vector3::new(0.3, 0.0, 0.1), Vector3::zeros());
    let at = |pose: &Pose| -> Vec<Point3<f64>> {
        deck.sensors_in_pen.iter().map(|s| pose * s).collect()
    };
    let mut noise = || 0.0;
    let mut solver = PenSolver::new(deck.clone(), &stations, SolverConfig::default());
    solver.solve(&observe(&stations, 0, &at(&here), &mut noise));
    let solution = solver.solve(&observe(&stations, 1, &at(&there), &mut noise));
    assert!(
        matches!(solution.status, PenStatus::Diverged | PenStatus::Degenerate),
        "{solution:?}"
    );
}
