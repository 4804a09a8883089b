//! Deck stream decoding: UART throughput, and the whole per-frame path (frames → LH2 turns →
//! calibration-corrected angles) on a simulated stream of two calibrated LH2 stations.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use drivers::Generation;
use drivers::PenProfile;
use drivers::StationSet;
use drivers::UartDecoder;
use drivers::{DecodedEvent, LighthouseDecoder};
use drivers::{HoverPath, PenSimulator, SimConfig};
use nalgebra::Point3;
use std::hint::black_box;

fn stream() -> Vec<u8> {
    let profile = PenProfile::lighthouse_deck();
    let mut sim = PenSimulator::new(SimConfig {
        angle_noise_rad: 1e-4,
        ..SimConfig::clean(StationSet::demo(), profile.clone())
    });
    let path = HoverPath {
        centre_in_tracker: Point3::new(0.0, 0.0, 0.05),
        half_extent_m: [0.02, 0.01],
        frequency_hz: [0.3, 0.2],
        tilt_rad: 0.2,
        turn_rate_rad_s: 0.3,
    };
    let mut bytes = Vec::new();
    for i in 0..10_000u64 {
        let t_ns = i * 8_333_333;
        sim.emit(
            t_ns,
            &path.tracker_from_pen(t_ns as f64 * 1e-9, &profile.tip_in_pen),
            &mut bytes,
        );
    }
    bytes
}

fn decode(c: &mut Criterion) {
    let bytes = stream();
    let frames = UartDecoder::new().feed(&bytes).count() as u64;
    let mut group = c.benchmark_group("uart_decode");
    group.throughput(Throughput::Bytes(bytes.len() as u64));
    group.bench_function("simulated_stream", |b| {
        b.iter(|| {
            let mut decoder = UartDecoder::new();
            black_box(decoder.feed(&bytes).count())
        })
    });
    group.finish();

    let stations = StationSet::demo();
    let calibrations: Vec<_> = stations
        .stations
        .iter()
        .map(|s| s.calibration.unwrap())
        .collect();
    let mut group = c.benchmark_group("angles");
    group.throughput(Throughput::Elements(frames));
    let template = LighthouseDecoder::new(0b1111, Some(Generation::Lh2), &[1, 2]);
    group.bench_function("frames_to_corrected_angles", |b| {
        b.iter_batched(
            || template.clone(),
            |mut decoder| {
                let mut sum = 0.0;
                decoder.feed(&bytes, |event| {
                    if let DecodedEvent::Lh2(turn) = event {
                        let calibration = &calibrations[(turn.channel - 1) as usize];
                        for a in turn.sensors.iter().filter(|a| a.is_complete()) {
                            sum += calibration.measured_to_ideal(Generation::Lh2, a.theta)[0];
                        }
                    }
                });
                black_box(sum)
            },
            criterion::BatchSize::LargeInput,
        )
    });
    group.finish();
}

/// `bytes` with three bytes inserted after every `every`-th frame (a shift that keeps the
/// padding of real-deck frames zero: the search has to tell it by the fields' consistency).
fn damaged(bytes: &[u8], every: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(bytes.len() + bytes.len() / every);
    for (k, frame) in bytes.chunks(drivers::FRAME_LEN).enumerate() {
        out.extend_from_slice(frame);
        if k % every == every - 1 {
            out.extend_from_slice(&[0x01, 0x20, 0x01]);
        }
    }
    out
}

/// Realignment after damage: the stream with a 3-byte insertion every 50 frames (each one a
/// loss, a search and a realignment from the frames themselves), and bytes that never hold a
/// frame (the search on every byte).
fn resync(c: &mut Criterion) {
    let bytes = damaged(&stream(), 50);
    let mut decoder = UartDecoder::new();
    let frames = decoder.feed(&bytes).count();
    let counters = decoder.counters();
    assert!(counters.realignments > 1000, "{counters:?}");
    eprintln!("damaged stream: {frames} frames, {counters:?}");
    let mut group = c.benchmark_group("uart_resync");
    group.throughput(Throughput::Bytes(bytes.len() as u64));
    group.bench_function("insertion_every_50_frames", |b| {
        b.iter(|| {
            let mut decoder = UartDecoder::new();
            black_box(decoder.feed(&bytes).count())
        })
    });
    let mut rng = base::rng::Rng::new(7);
    let noise: Vec<u8> = (0..1 << 20).map(|_| rng.next_u64() as u8).collect();
    group.throughput(Throughput::Bytes(noise.len() as u64));
    group.bench_function("random_bytes", |b| {
        b.iter(|| {
            let mut decoder = UartDecoder::new();
            black_box(decoder.feed(&noise).count())
        })
    });
    group.finish();
}

criterion_group!(benches, decode, resync);
criterion_main!(benches);
