//! Prints the pose accuracy-versus-noise table of BENCHMARKS.md: random poses across the
//! demo cell's working volume, simulated as deck bytes, decoded and solved, against ground
//! truth (`drivers::accuracy`). Run with
//! `cargo run --release -p pinpoint-bench --bin pose-accuracy`.

use drivers::Generation;
use drivers::{run_accuracy_study, AccuracyStudy};
use drivers::{SolveMethod, SolverConfig};
use nalgebra::Point3;

fn row(label: &str, method: &str, study: &AccuracyStudy) {
    let r = run_accuracy_study(study);
    println!(
        "| {label} | {method} | {}/{} | {:.3} / {:.3} | {:.2} / {:.2} | {:.2} / {:.2} | {:.3} / {:.2} |",
        r.solved,
        r.scored,
        r.position_m[0] * 1e3,
        r.position_m[1] * 1e3,
        r.orientation_rad[0].to_degrees(),
        r.orientation_rad[1].to_degrees(),
        r.tip_m[0] * 1e3,
        r.tip_m[1] * 1e3,
        r.position_sigma_m[0] * 1e3,
        r.orientation_sigma_rad[0].to_degrees(),
    );
}

fn main() {
    println!("| stream | solver | solved | position p50 / p95 (mm) | orientation p50 / p95 (°) | tip p50 / p95 (mm) | own σ p50: position (mm) / orientation (°) |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for noise in [0.0, 1e-4, 3e-4, 1e-3] {
        for (method, name) in [
            (SolveMethod::Full, "full"),
            (SolveMethod::CrossingBeams, "crossing beams"),
        ] {
            let mut study = AccuracyStudy::demo(noise);
            study.solver = SolverConfig {
                method,
                ..SolverConfig::default()
            };
            row(&format!("LH2, {noise} rad"), name, &study);
        }
    }
    let mut lh1 = AccuracyStudy::demo(4e-4);
    lh1.stations.generation = Generation::Lh1;
    lh1.poses = 100;
    row("LH1, 0.0004 rad", "full", &lh1);
    let mut occluded = AccuracyStudy::demo(1e-4);
    occluded.occlusion = 0.25;
    row("LH2, 0.0001 rad, 25 % occlusion", "full", &occluded);
    occluded.solver = SolverConfig {
        method: SolveMethod::CrossingBeams,
        ..SolverConfig::default()
    };
    row(
        "LH2, 0.0001 rad, 25 % occlusion",
        "crossing beams",
        &occluded,
    );
    // Design study: the same four sensors spread 4× wider (120 × 60 mm).
    let mut wide = AccuracyStudy::demo(1e-3);
    for s in &mut wide.profile.sensors_in_pen {
        *s = Point3::from(s.coords * 4.0);
    }
    row(
        "LH2, 0.001 rad, sensors 4× wider (120 × 60 mm)",
        "full",
        &wide,
    );
}
