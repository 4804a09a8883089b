//! Deck UART decoding throughput on a simulated stream (two LH2 stations, four sensors).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use drivers::pen::PenProfile;
use drivers::sim::{HoverPath, PenSimulator, SimConfig};
use drivers::stations::StationSet;
use drivers::uart::UartDecoder;
use nalgebra::Point3;
use std::hint::black_box;

fn decode(c: &mut Criterion) {
    let profile = PenProfile::lighthouse_deck();
    let mut sim = PenSimulator::new(SimConfig {
        stations: StationSet::demo(),
        profile: profile.clone(),
        angle_noise_rad: 1e-4,
        seed: 3,
    });
    let path = HoverPath {
        centre_in_tracker: Point3::new(0.0, 0.0, 0.05),
        half_extent_m: [0.02, 0.01],
        frequency_hz: [0.3, 0.2],
        tilt_rad: 0.2,
        turn_rate_rad_s: 0.3,
    };
    let mut stream = Vec::new();
    for i in 0..10_000u64 {
        let t_ns = i * 8_333_333;
        sim.emit_turn(
            t_ns,
            &path.tracker_from_pen(t_ns as f64 * 1e-9, &profile.tip_in_pen),
            &mut stream,
        );
    }
    let mut group = c.benchmark_group("uart_decode");
    group.throughput(Throughput::Bytes(stream.len() as u64));
    group.bench_function("simulated_stream", |b| {
        b.iter(|| {
            let mut decoder = UartDecoder::new();
            black_box(decoder.feed(&stream).count())
        })
    });
    group.finish();
}

criterion_group!(benches, decode);
criterion_main!(benches);
