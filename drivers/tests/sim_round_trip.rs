//! The simulator's bytes go through the real decoder, assembler and solver; the solved tip
//! must match the simulated ground truth.

use drivers::pen::PenProfile;
use drivers::sim::{HoverPath, PenSimulator, SimConfig};
use drivers::solver::{SolveStatus, SolverConfig};
use drivers::stations::StationSet;
use drivers::tracker::PenTracker;
use nalgebra::Point3;

fn run(noise_rad: f64, chunk: usize) -> Vec<f64> {
    let profile = PenProfile::lighthouse_deck();
    let stations = StationSet::demo();
    let mut sim = PenSimulator::new(SimConfig {
        stations: stations.clone(),
        profile: profile.clone(),
        angle_noise_rad: noise_rad,
        seed: 7,
    });
    let mut tracker = PenTracker::new(profile.clone(), &stations, SolverConfig::default());
    let path = HoverPath {
        centre_in_tracker: Point3::new(0.0, 0.0, 0.05),
        half_extent_m: [0.0, 0.0],
        frequency_hz: [0.0, 0.0],
        tilt_rad: 0.3,
        turn_rate_rad_s: 0.5,
    };
    let mut errors = Vec::new();
    let mut bytes = Vec::new();
    for i in 0..400u64 {
        let t_ns = 1_000_000_000 + i * 8_333_333;
        let pose = path.tracker_from_pen(t_ns as f64 * 1e-9, &profile.tip_in_pen);
        bytes.clear();
        sim.emit_turn(t_ns, &pose, &mut bytes);
        let truth = path.tip_in_tracker(t_ns as f64 * 1e-9);
        for part in bytes.chunks(chunk) {
            tracker.feed(part, t_ns + 50_000, |sample| {
                if sample.solution.status == SolveStatus::Ok {
                    errors.push((sample.solution.tip_in_tracker - truth).norm());
                }
            });
        }
    }
    assert_eq!(tracker.uart_counters().bytes_dropped, 0);
    errors
}

#[test]
fn noise_free_tip_is_exact() {
    let errors = run(0.0, 7);
    assert!(errors.len() >= 390, "solved {}", errors.len());
    let worst = errors.iter().cloned().fold(0.0, f64::max);
    // Offsets are quantised to 6 MHz ticks (52 µrad, 0.12 mm at 2.3 m); the 15–30 mm sensor
    // baseline levers that onto the tip 100 mm away, and the partner sweep is 8 ms old.
    assert!(worst < 2.0e-3, "worst tip error {worst} m");
}

#[test]
fn noisy_tip_error_is_bounded() {
    let mut errors = run(1e-4, 64);
    errors.sort_by(f64::total_cmp);
    let p95 = errors[errors.len() * 95 / 100];
    assert!(p95 < 5e-3, "p95 tip error {p95} m");
}
