//! Pose solves per station sweep: warm (the previous pose as start), cold (closed-form start
//! every time) and the crossing-beam comparison, for the deck (4 coplanar sensors) with two
//! stations and an 8-sensor pen with one and two stations.

use criterion::{criterion_group, criterion_main, Criterion};
use drivers::HoverPath;
use drivers::PenProfile;
use drivers::StationSet;
use drivers::{Observation, PenSolver, SolveMethod, SolverConfig};
use nalgebra::{Point3, Vector3};
use shm_types::PenStatus;
use std::hint::black_box;

fn eight_sensor_pen() -> PenProfile {
    let mut pen = PenProfile::lighthouse_deck();
    pen.name = "eight".into();
    pen.sensors_in_pen = vec![
        Point3::new(0.03, 0.0, 0.0),
        Point3::new(-0.03, 0.01, 0.0),
        Point3::new(0.0, -0.03, 0.02),
        Point3::new(0.0, 0.03, 0.04),
        Point3::new(0.02, 0.02, -0.03),
        Point3::new(-0.02, -0.02, 0.05),
        Point3::new(0.025, -0.015, 0.03),
        Point3::new(-0.025, 0.02, -0.02),
    ];
    pen.normals_in_pen = vec![Vector3::z(); 8];
    pen
}

/// One observation per step of a 1 kHz pen path, stations taking turns.
fn observations(profile: &PenProfile, stations: &StationSet, n: u64) -> Vec<Observation> {
    let path = HoverPath {
        centre_in_tracker: Point3::new(0.0, 0.0, 0.05),
        half_extent_m: [0.03, 0.02],
        frequency_hz: [0.3, 0.2],
        tilt_rad: 0.2,
        turn_rate_rad_s: 0.3,
    };
    (0..n)
        .map(|i| {
            let station = &stations.stations[(i % stations.stations.len() as u64) as usize];
            let pose = path.tracker_from_pen(i as f64 * 1e-3, &profile.tip_in_pen);
            let mut observation = Observation::empty(station.id, i * 24_000);
            for (slot, s) in observation.sensors.iter_mut().zip(&profile.sensors_in_pen) {
                let p = station
                    .tracker_from_station
                    .inverse_transform_point(&(pose * s));
                *slot = Some([p.y.atan2(p.x), p.z.atan2(p.x)]);
            }
            observation
        })
        .collect()
}

fn bench_case(
    c: &mut Criterion,
    name: &str,
    profile: PenProfile,
    stations: StationSet,
    config: SolverConfig,
) {
    let observations = observations(&profile, &stations, 2000);
    let mut solver = PenSolver::new(profile, &stations, config);
    let ok = observations
        .iter()
        .filter(|o| solver.solve(o).status == PenStatus::Ok)
        .count();
    assert!(ok > 1900, "{name}: only {ok} of 2000 solved");
    let mut next = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            next = (next + 1) % observations.len();
            black_box(solver.solve(&observations[next]))
        })
    });
}

fn solve(c: &mut Criterion) {
    let two = StationSet::demo();
    let mut one = two.clone();
    one.stations.truncate(1);
    let deck = PenProfile::lighthouse_deck();
    let warm = SolverConfig::default();
    let cold = SolverConfig {
        max_warm_age_ticks: 0,
        ..SolverConfig::default()
    };
    let crossing = SolverConfig {
        method: SolveMethod::CrossingBeams,
        ..SolverConfig::default()
    };
    bench_case(
        c,
        "solve/deck_2_stations_warm",
        deck.clone(),
        two.clone(),
        warm,
    );
    bench_case(
        c,
        "solve/deck_2_stations_cold",
        deck.clone(),
        two.clone(),
        cold,
    );
    bench_case(
        c,
        "solve/deck_2_stations_crossing_beams",
        deck,
        two.clone(),
        crossing,
    );
    bench_case(
        c,
        "solve/8_sensors_1_station_warm",
        eight_sensor_pen(),
        one.clone(),
        warm,
    );
    bench_case(
        c,
        "solve/8_sensors_1_station_cold",
        eight_sensor_pen(),
        one,
        cold,
    );
    bench_case(
        c,
        "solve/8_sensors_2_stations_warm",
        eight_sensor_pen(),
        two,
        warm,
    );
}

criterion_group!(benches, solve);
criterion_main!(benches);
