//! The pen tracker per sweep, on a simulated deck waved at up to 2 m/s by two calibrated LH2
//! stations (each hit at its own light time): the whole path (bytes → frames → turns → the
//! per-sweep solve → the motion filter) against the same without the filter, and the
//! motion filter alone per sweep of eight angles (its replay of the last 30 ms included).
//! The cost per angle is the last over the angles per sweep (8), as BENCHMARKS.md gives it.

use base::frames::Pose;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use drivers::{FilterConfig, MotionFilter, PenSolution, PlaneAngle, SolverConfig};
use drivers::{PenProfile, PenSimulator, PenTracker, SimConfig, StationSet};
use nalgebra::{Point3, UnitQuaternion, Vector3};
use shm_types::PenStatus;
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Turns in the simulated stream: 60 s at 100 turns per second.
const TURNS: u64 = 6000;

/// A figure of eight 0.4 m × 0.2 m at 2 m/s peak, rocking by ±20°.
fn waving(t_s: f64) -> Pose {
    let omega = 2.0 / (0.2f64 * 0.2 + 0.2 * 0.2).sqrt();
    let tip = Point3::new(
        0.2 * (omega * t_s).sin(),
        0.1 * (2.0 * omega * t_s).sin(),
        0.05,
    );
    let rotation = UnitQuaternion::from_axis_angle(
        &Vector3::x_axis(),
        0.3 + 20f64.to_radians() * (8.0 * t_s).sin(),
    );
    let tip_in_pen = PenProfile::lighthouse_deck().tip_in_pen;
    Pose::from_parts((tip.coords - rotation * tip_in_pen.coords).into(), rotation)
}

/// The stream, one byte range per turn.
fn turns() -> (Vec<u8>, Vec<core::ops::Range<usize>>) {
    let mut sim = PenSimulator::new(SimConfig {
        angle_noise_rad: 1e-4,
        ..SimConfig::clean(StationSet::demo(), PenProfile::lighthouse_deck())
    });
    let (mut bytes, mut ranges) = (Vec::new(), Vec::new());
    for i in 0..TURNS {
        let t_ns = 100_000_000 + i * 10_000_000;
        let start = bytes.len();
        sim.emit_moving(t_ns, &|t: u64| waving(t as f64 * 1e-9), &mut bytes);
        ranges.push(start..bytes.len());
    }
    (bytes, ranges)
}

/// The time `step` takes over `iterations` calls on inputs `0..inputs` in turn, starting
/// from a fresh `start()` (not timed) whenever the inputs are used up.
fn timed_in_turn<T>(
    iterations: u64,
    inputs: usize,
    start: impl Fn() -> T,
    mut step: impl FnMut(&mut T, usize),
) -> Duration {
    let mut state = start();
    let (mut next, mut spent) = (0, Duration::ZERO);
    for _ in 0..iterations {
        if next == inputs {
            state = start();
            next = 0;
        }
        let started = Instant::now();
        step(&mut state, next);
        spent += started.elapsed();
        next += 1;
    }
    spent
}

/// Feeds one turn per iteration, a fresh tracker (not timed) when the stream is used up.
fn bench_tracker(c: &mut Criterion, name: &str, filter: Option<FilterConfig>) {
    let (bytes, ranges) = turns();
    let new_tracker = || {
        PenTracker::with_filter(
            PenProfile::lighthouse_deck(),
            &StationSet::demo(),
            SolverConfig::default(),
            filter,
        )
    };
    let mut group = c.benchmark_group("track");
    group.throughput(Throughput::Elements(1));
    group.bench_function(name, |b| {
        b.iter_custom(|iterations| {
            timed_in_turn(iterations, ranges.len(), new_tracker, |tracker, k| {
                tracker.feed(&bytes[ranges[k].clone()], 0, |s| {
                    black_box(s.published.status);
                });
            })
        })
    });
    group.finish();
}

/// Eight plane angles per turn, the two planes 7 ms apart, stations taking turns, exact.
fn filter_input() -> Vec<([PlaneAngle; 8], PenSolution)> {
    let stations = StationSet::demo();
    let profile = PenProfile::lighthouse_deck();
    (0..TURNS)
        .map(|i| {
            let station = &stations.stations[(i % 2) as usize];
            let calibration = station.calibration.unwrap_or_default();
            let t0 = 0.1 + i as f64 * 0.01;
            let mut angles = [PlaneAngle::default(); 8];
            for (sensor, s) in profile.sensors_in_pen.iter().enumerate() {
                for plane in 0..2 {
                    let t_s = t0 + 0.007 * plane as f64;
                    let p = station
                        .tracker_from_station
                        .inverse_transform_point(&(waving(t_s) * s));
                    angles[2 * sensor + plane] = PlaneAngle {
                        station: station.id,
                        sensor: sensor as u8,
                        sweep: plane as u8,
                        t_ticks: t_s * 24e6,
                        measured_rad: calibration
                            .measured_one(stations.generation, [p.x, p.y, p.z], plane)
                            .unwrap_or_default(),
                    };
                }
            }
            let solve = PenSolution {
                status: PenStatus::Ok,
                tracker_from_pen: waving(t0 + 0.007),
                station_mask: 0b11,
                ..PenSolution::empty(((t0 + 0.007) * 24e6) as u64)
            };
            (angles, solve)
        })
        .collect()
}

fn bench_filter(c: &mut Criterion) {
    let input = filter_input();
    let new_filter = || {
        MotionFilter::new(
            &PenProfile::lighthouse_deck(),
            &StationSet::demo(),
            FilterConfig::default(),
        )
    };
    let mut group = c.benchmark_group("motion_filter");
    group.throughput(Throughput::Elements(8));
    group.bench_function("sweep_of_8_angles", |b| {
        b.iter_custom(|iterations| {
            timed_in_turn(iterations, input.len(), new_filter, |filter, k| {
                let (angles, solve) = &input[k];
                black_box(filter.update(angles, solve));
            })
        })
    });
    group.finish();
}

fn track(c: &mut Criterion) {
    bench_tracker(c, "sweep_with_filter", Some(FilterConfig::default()));
    bench_tracker(c, "sweep_without_filter", None);
    bench_filter(c);
}

criterion_group!(benches, track);
criterion_main!(benches);
