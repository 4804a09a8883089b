//! Simulate → decode round trips through the real decoder, assembler, OOTX decoder,
//! calibration model and solver, for LH2 and LH1; and corruption of the byte stream.

#[path = "../../tests/common/skip.rs"]
mod skip;

use drivers::period_6mhz;
use drivers::BaseStationInfo;
use drivers::PenProfile;
use drivers::PenTracker;
use drivers::PulseFrame;
use drivers::SolverConfig;
use drivers::StationSet;
use drivers::StationSweep;
use drivers::{DeckEffects, Faults, HoverPath, PenSimulator, SimConfig};
use drivers::{DecodedEvent, LighthouseDecoder};
use drivers::{Generation, StationCalibration};
use drivers::{UartDecoder, FRAME_LEN};
use nalgebra::Point3;
use proptest::prelude::*;
use shm_types::PenStatus;

fn lh1_stations() -> StationSet {
    let mut set = StationSet::demo();
    set.generation = Generation::Lh1;
    set
}

fn path() -> HoverPath {
    HoverPath {
        centre_in_tracker: Point3::new(0.0, 0.0, 0.05),
        half_extent_m: [0.03, 0.02],
        frequency_hz: [0.2, 0.3],
        tilt_rad: 0.3,
        turn_rate_rad_s: 0.5,
    }
}

/// Emits `n` turns/cycles at 120 Hz; returns the bytes and the poses used.
fn simulate(config: SimConfig, n: u64) -> (Vec<u8>, Vec<(u64, base::frames::Pose)>) {
    let tip = config.profile.tip_in_pen;
    let mut sim = PenSimulator::new(config);
    let mut bytes = Vec::new();
    let mut poses = Vec::new();
    for i in 0..n {
        let t_ns = 100_000_000 + i * 8_333_333; // device ticks start below 2^24: unwrapped = absolute
        let pose = path().tracker_from_pen(t_ns as f64 * 1e-9, &tip);
        sim.emit(t_ns, &pose, &mut bytes);
        poses.push((t_ns, pose));
    }
    (bytes, poses)
}

/// Decodes `bytes`, returning every (station, measured angles per sensor) and OOTX block.
fn measured_angles_match_model(generation: Generation) {
    let stations = if generation == Generation::Lh2 {
        StationSet::demo()
    } else {
        lh1_stations()
    };
    let profile = PenProfile::lighthouse_deck();
    // Two OOTX frames per station (one LH2 slow bit per station per revolution).
    let (bytes, poses) = simulate(SimConfig::clean(stations.clone(), profile.clone()), 2400);
    let mut decoder = LighthouseDecoder::new(profile.sensor_mask(), Some(generation), &[1, 2]);
    let mut checked = 0;
    let mut blocks = Vec::new();
    let pose_at = |t_ticks: u64| {
        // The pose emitted closest before this device time.
        let t_ns = t_ticks * 125 / 3;
        poses
            .iter()
            .rev()
            .find(|(t, _)| *t <= t_ns + 1_000)
            .map(|(_, p)| *p)
    };
    // LH2: a real deck's frame without offset gets one derived from its block's reference
    // frame (itself rounded to the 6 MHz tick) and the timestamps (±1 tick of 24 MHz):
    // within one offset tick. LH1: half a tick.
    let (quantum, tolerance) = match generation {
        Generation::Lh2 => (core::f64::consts::TAU / period_6mhz(1).unwrap(), 1.01),
        Generation::Lh1 => (core::f64::consts::TAU / 400_000.0, 0.51),
    };
    decoder.feed(&bytes, |event| match event {
        DecodedEvent::Lh2(turn) => {
            let station = stations.by_id(turn.channel - 1).unwrap();
            let pose = pose_at(turn.t_last_ticks).unwrap();
            for (sensor, angles) in turn
                .sensors
                .iter()
                .enumerate()
                .filter(|(_, a)| a.is_complete())
            {
                let p = station
                    .tracker_from_station
                    .inverse_transform_point(&(pose * profile.sensors_in_pen[sensor]));
                let model = station
                    .calibration
                    .unwrap()
                    .measured(Generation::Lh2, [p.x, p.y, p.z])
                    .unwrap();
                for (k, (got, want)) in angles.theta.iter().zip(model).enumerate() {
                    assert!(
                        (got - want).abs() <= tolerance * quantum,
                        "θ{k}: {got} vs {want}"
                    );
                }
                checked += 1;
            }
        }
        DecodedEvent::Lh1(sweep) => {
            let station = stations.by_id(sweep.station).unwrap();
            let pose = pose_at(sweep.t_last_ticks).unwrap();
            for (sensor, angle) in sweep.angles.iter().enumerate() {
                let Some(angle) = angle else { continue };
                let p = station
                    .tracker_from_station
                    .inverse_transform_point(&(pose * profile.sensors_in_pen[sensor]));
                let model = station
                    .calibration
                    .unwrap()
                    .measured(Generation::Lh1, [p.x, p.y, p.z])
                    .unwrap();
                assert!(
                    (angle - model[sweep.axis as usize]).abs() <= tolerance * quantum,
                    "{angle} vs {model:?}"
                );
                checked += 1;
            }
        }
        // A revolution whose two blocks both lost their channel loses its slow bit, and the
        // OOTX frame it fell in fails its checks: the next one is whole.
        DecodedEvent::Ootx {
            station,
            result: Ok(block),
        } => blocks.push((station, block)),
        DecodedEvent::Ootx { .. } => {}
        DecodedEvent::Frame(..) | DecodedEvent::TimeReset => {}
    });
    assert!(checked > 1000, "{checked} angle pairs checked");
    // Each station broadcast its calibration, received bit for bit (float16 as sent).
    for station in &stations.stations {
        let sent = BaseStationInfo::for_calibration(
            &station.calibration.unwrap(),
            generation == Generation::Lh2,
        );
        let got = blocks
            .iter()
            .find(|(s, _)| *s == station.id)
            .map(|(_, b)| *b)
            .unwrap_or_else(|| panic!("no OOTX from station {}", station.id));
        assert_eq!(got.to_bytes(), sent.to_bytes());
        assert_eq!(got.calibration, sent.calibration);
    }
    assert!(
        decoder.counters().ootx_errors <= 2,
        "{:?}",
        decoder.counters()
    );
}

#[test]
fn lh2_angles_and_ootx_round_trip() {
    measured_angles_match_model(Generation::Lh2);
}

#[test]
fn lh1_angles_and_ootx_round_trip() {
    measured_angles_match_model(Generation::Lh1);
}

/// Tip errors (m) of a tracked simulated stream.
fn tip_errors(stations: StationSet, noise_rad: f64, n: u64) -> Vec<f64> {
    let profile = PenProfile::lighthouse_deck();
    let config = SimConfig {
        angle_noise_rad: noise_rad,
        seed: 7,
        ..SimConfig::clean(stations.clone(), profile.clone())
    };
    let (bytes, poses) = simulate(config, n);
    let mut tracker = PenTracker::new(profile.clone(), &stations, SolverConfig::default());
    let mut errors = Vec::new();
    for chunk in bytes.chunks(97) {
        tracker.feed(chunk, 0, |sample| {
            if sample.solution.status != PenStatus::Ok {
                return;
            }
            let t_ns = sample.solution.t_ticks * 125 / 3;
            let (_, pose) = poses
                .iter()
                .rev()
                .find(|(t, _)| *t <= t_ns + 1_000)
                .unwrap();
            errors.push((sample.solution.tip_in_tracker - pose * profile.tip_in_pen).norm());
        });
    }
    errors.sort_by(f64::total_cmp);
    errors
}

#[test]
fn calibrated_lh2_stream_tracks_the_tip() {
    let errors = tip_errors(StationSet::demo(), 0.0, 600);
    assert!(errors.len() > 550, "{} solved", errors.len());
    // Quantisation (52 µrad) and the partner sweep being 8 ms old bound the error; without
    // the calibration correction it would be centimetres.
    let p95 = errors[errors.len() * 95 / 100];
    assert!(p95 < 2e-3, "p95 {p95}");
}

#[test]
fn calibrated_lh1_stream_tracks_the_tip() {
    let errors = tip_errors(lh1_stations(), 0.0, 1200);
    assert!(errors.len() > 200, "{} solved", errors.len());
    let p95 = errors[errors.len() * 95 / 100];
    assert!(p95 < 3e-3, "p95 {p95}");
}

#[test]
fn uncorrected_angles_would_be_far_off() {
    // The same stream, tracked with stations whose calibration is unknown: the error is
    // large, which shows the correction above is doing the work.
    let mut uncalibrated = StationSet::demo();
    let profile = PenProfile::lighthouse_deck();
    let (bytes, poses) = simulate(SimConfig::clean(StationSet::demo(), profile.clone()), 1200);
    for s in &mut uncalibrated.stations {
        s.calibration = Some(StationCalibration::default());
    }
    let mut tracker = PenTracker::new(
        profile.clone(),
        &uncalibrated,
        SolverConfig {
            max_rms_rad: 1.0,
            max_position_sigma_m: f64::INFINITY,
            max_orientation_sigma_rad: f64::INFINITY,
            max_tip_sigma_m: f64::INFINITY,
            ..SolverConfig::default()
        },
    );
    let mut errors = Vec::new();
    tracker.feed(&bytes, 0, |s| {
        if s.solution.status == PenStatus::Ok {
            let t_ns = s.solution.t_ticks * 125 / 3;
            let (_, pose) = poses
                .iter()
                .rev()
                .find(|(t, _)| *t <= t_ns + 1_000)
                .unwrap();
            errors.push((s.solution.tip_in_tracker - pose * profile.tip_in_pen).norm());
        }
    });
    errors.sort_by(f64::total_cmp);
    assert!(errors.len() > 1000, "{} solved", errors.len());
    // Most samples are off, not one: the median tip error, against < 1 mm corrected.
    let median = errors[errors.len() / 2];
    eprintln!("uncorrected: median tip error {:.1} mm", median * 1e3);
    assert!(median > 5e-3, "median {median}");
    // And the tracker reports that the broadcast calibration differs from the file's.
    assert!(tracker.station_reports().any(|r| r.differs_from_file));
}

fn clean_stream() -> Vec<u8> {
    simulate(
        SimConfig::clean(StationSet::demo(), PenProfile::lighthouse_deck()),
        240,
    )
    .0
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Bit flips, inserted and deleted bytes in the first part of the stream: every byte is
    /// accounted for, and from the first sync frame after the damage on, the decoder
    /// delivers exactly the frames of the clean stream.
    #[test]
    fn corruption_resyncs_within_one_sync_frame(
        damage in proptest::collection::vec((0usize..6000, 0u8..3, any::<u8>()), 1..40),
    ) {
        let clean = clean_stream();
        let mut corrupted = clean.clone();
        let mut last_damage = 0;
        let mut sorted = damage.clone();
        sorted.sort_by_key(|d| std::cmp::Reverse(d.0));
        for (at, kind, value) in sorted {
            match kind {
                0 => corrupted[at] ^= 1 << (value % 8),
                1 => corrupted.insert(at, value),
                _ => { corrupted.remove(at); }
            }
            last_damage = last_damage.max(at);
        }
        let shift = corrupted.len() as i64 - clean.len() as i64;
        let mut decoder = UartDecoder::new();
        let frames: Vec<(usize, _)> = {
            let mut out = Vec::new();
            let mut pos = 0;
            for chunk in corrupted.chunks(37) {
                let before = pos;
                pos += chunk.len();
                for f in decoder.feed(chunk) {
                    out.push((before, f));
                }
            }
            out
        };
        let c = decoder.counters();
        prop_assert_eq!(c.bytes_in, corrupted.len() as u64);
        prop_assert_eq!(c.bytes_in, FRAME_LEN as u64 * (c.frames + c.sync_frames) + c.bytes_dropped + decoder.pending_bytes() as u64);
        // The first sync frame of the clean stream that starts after the damage.
        let sync_positions: Vec<usize> = (0..clean.len() - FRAME_LEN).filter(|&i| clean[i..i + FRAME_LEN].iter().all(|&b| b == 0xFF) && (i == 0 || clean[i - 1] != 0xFF)).collect();
        let Some(&resync_at) = sync_positions.iter().find(|&&i| i > last_damage + 24) else { return Ok(()) };
        let mut reference = UartDecoder::new();
        let expected: Vec<_> = reference.feed(&clean[resync_at..]).collect();
        let tail_start = (resync_at as i64 + shift) as usize;
        let got: Vec<_> = frames.iter().filter(|(p, _)| *p + 37 > tail_start + FRAME_LEN).map(|(_, f)| *f).collect();
        prop_assert!(got.ends_with(&expected), "{} frames after resync, expected {}", got.len(), expected.len());
    }
}

#[test]
fn faults_injected_by_the_simulator_are_counted_and_survived() {
    let stations = StationSet::demo();
    let profile = PenProfile::lighthouse_deck();
    let config = SimConfig {
        faults: Faults {
            drop_byte: 2e-5,
            flip_byte: 2e-5,
        },
        occlusion: 0.05,
        ..SimConfig::clean(stations.clone(), profile.clone())
    };
    let (bytes, _) = simulate(config, 1200);
    let mut tracker = PenTracker::new(profile, &stations, SolverConfig::default());
    let mut ok = 0;
    tracker.feed(&bytes, 0, |s| {
        ok += usize::from(s.solution.status == PenStatus::Ok)
    });
    let c = tracker.counters();
    assert!(c.uart.resyncs > 0 && c.uart.bytes_dropped > 0, "{c:?}");
    assert!(ok > 900, "{ok} of 1200 samples solved despite faults");
}

#[test]
fn a_long_pause_in_the_stream_does_not_corrupt_the_time_mapping() {
    // Bytes arrive at their host time; after a 3.1 s unplug (4.4 timestamp wraps, not a whole
    // number of them) the light times must again map to the receive times.
    let stations = StationSet::demo();
    let profile = PenProfile::lighthouse_deck();
    let mut sim = PenSimulator::new(SimConfig::clean(stations.clone(), profile.clone()));
    let mut tracker = PenTracker::new(profile.clone(), &stations, SolverConfig::default());
    let mut worst_after_gap = 0u64;
    let mut samples_after_gap = 0;
    for i in 0..600u64 {
        let gap = if i >= 300 { 3_100_000_000 } else { 0 };
        let t_ns = 100_000_000 + i * 8_333_333 + gap;
        let mut bytes = Vec::new();
        sim.emit(
            t_ns,
            &path().tracker_from_pen(t_ns as f64 * 1e-9, &profile.tip_in_pen),
            &mut bytes,
        );
        let t_receive = t_ns + 40_000;
        tracker.feed(&bytes, t_receive, |s| {
            if i > 310 {
                samples_after_gap += 1;
                worst_after_gap = worst_after_gap.max(t_receive.abs_diff(s.t_sample_ns));
            }
        });
    }
    assert!(samples_after_gap > 250);
    assert!(
        worst_after_gap < 1_000_000,
        "light time off by {worst_after_gap} ns after the gap"
    );
}

#[test]
fn damage_longer_than_half_a_wrap_does_not_corrupt_the_time_mapping() {
    // Bytes keep arriving on time, but for 0.8 s (1.1 timestamp wraps) every one of them is
    // damaged, so no frame decodes: the deck clock cannot be unwrapped across that, and the
    // light times after it must map to the receive times again, not 0.7 s into the past
    // (the soak's corrupted-bytes phase, where they did).
    let stations = StationSet::demo();
    let profile = PenProfile::lighthouse_deck();
    let mut sim = PenSimulator::new(SimConfig::clean(stations.clone(), profile.clone()));
    let mut tracker = PenTracker::new(profile.clone(), &stations, SolverConfig::default());
    let (mut worst_after, mut samples_after, mut resets) = (0u64, 0, 0);
    let damaged = 300..396u64;
    for i in 0..700u64 {
        let t_ns = 100_000_000 + i * 8_333_333;
        let mut bytes = Vec::new();
        sim.emit(
            t_ns,
            &path().tracker_from_pen(t_ns as f64 * 1e-9, &profile.tip_in_pen),
            &mut bytes,
        );
        if damaged.contains(&i) {
            for (k, byte) in bytes.iter_mut().enumerate() {
                *byte ^= 0x5a ^ (k as u8).wrapping_mul(37);
            }
        }
        let t_receive = t_ns + 40_000;
        tracker.feed(&bytes, t_receive, |s| {
            if i > damaged.end + 10 {
                samples_after += 1;
                worst_after = worst_after.max(t_receive.abs_diff(s.t_sample_ns));
            }
        });
        resets = tracker.counters().uart.resyncs;
    }
    assert!(resets > 0, "the damage was not seen");
    assert!(
        samples_after > 250,
        "{samples_after} samples after the damage"
    );
    assert!(
        worst_after < 1_000_000,
        "light time off by {worst_after} ns after the damage"
    );
}

/// Frames of a byte stream.
fn frames_of(bytes: &[u8]) -> Vec<PulseFrame> {
    UartDecoder::new().feed(bytes).collect()
}

/// Fractions of frames without channel, and with a channel but no offset.
fn deck_rates(frames: &[PulseFrame]) -> (f64, f64) {
    let n = frames.len() as f64;
    let without_channel = frames.iter().filter(|f| f.channel().is_none()).count() as f64;
    let without_offset = frames
        .iter()
        .filter(|f| f.channel().is_some() && f.offset == 0)
        .count() as f64;
    (without_channel / n, without_offset / n)
}

/// The LH2 turns of a stream, with the end of the stream flushed.
fn turns_of(bytes: &[u8]) -> Vec<StationSweep> {
    let mut decoder = LighthouseDecoder::new(0b1111, Some(Generation::Lh2), &[1, 2]);
    let mut turns = Vec::new();
    let mut on_event = |event| {
        if let DecodedEvent::Lh2(turn) = event {
            turns.push(turn);
        }
    };
    decoder.feed(bytes, &mut on_event);
    decoder.finish(&mut on_event);
    turns
}

#[test]
fn the_simulated_deck_sends_what_real_decks_send() {
    let profile = PenProfile::lighthouse_deck();
    let clean = SimConfig::clean(StationSet::demo(), profile.clone());
    assert_eq!(clean.deck, DeckEffects::real());
    let (real_like, _) = simulate(clean.clone(), 1200);
    let frames = frames_of(&real_like);
    let (without_channel, without_offset) = deck_rates(&frames);
    // The rates of the real recordings when they are here, else the measured means the
    // simulator documents (38.8 % and 36.2 % of the 58 320 frames).
    let data =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/lighthouse");
    let (real_channel, real_offset) = if data.is_dir() {
        let mut all = Vec::new();
        for k in 0..5 {
            let path = data.join(format!("lh2_kalman_jitter_0{k}/stream.bin"));
            all.extend(frames_of(&std::fs::read(path).unwrap()));
        }
        deck_rates(&all)
    } else {
        skip::record(
            "lighthouse::the_simulated_deck_sends_what_real_decks_send",
            &format!(
                "{} is absent: the real-rate half compares with the documented rates",
                data.display()
            ),
        );
        (0.388, 0.362)
    };
    eprintln!(
        "without channel: simulated {without_channel:.3}, real {real_channel:.3}; channel but no offset: simulated {without_offset:.3}, real {real_offset:.3}"
    );
    assert!((without_channel - real_channel).abs() < 0.05);
    assert!((without_offset - real_offset).abs() < 0.05);
    let steps_back = frames
        .windows(2)
        .filter(|w| {
            let back = w[0].timestamp.wrapping_sub(w[1].timestamp) & 0xFF_FFFF;
            back > 0 && back <= 200
        })
        .count();
    let rate = steps_back as f64 / frames.len() as f64;
    assert!(
        steps_back > 0 && rate < 0.005,
        "{steps_back} steps back, {rate}"
    );

    // Decoded, the same angles as an ideal deck's within half an offset tick.
    let (ideal, _) = simulate(
        SimConfig {
            deck: DeckEffects::ideal(),
            ..clean
        },
        1200,
    );
    assert!(deck_rates(&frames_of(&ideal)) == (0.0, 0.0));
    let (got, want) = (turns_of(&real_like), turns_of(&ideal));
    assert_eq!(want.len(), 1200);
    let mut matched = 0;
    for turn in &got {
        let Some(reference) = want
            .iter()
            .find(|w| w.channel == turn.channel && w.t_last_ticks.abs_diff(turn.t_last_ticks) <= 8)
        else {
            continue;
        };
        matched += 1;
        let quantum = core::f64::consts::TAU / period_6mhz(turn.channel).unwrap();
        for (a, b) in turn.sensors.iter().zip(&reference.sensors) {
            for plane in 0..2 {
                if a.has[plane] {
                    assert!(b.has[plane]);
                    assert!(
                        (a.theta[plane] - b.theta[plane]).abs() <= 0.5 * quantum + 1e-9,
                        "{} vs {}",
                        a.theta[plane],
                        b.theta[plane]
                    );
                }
            }
        }
    }
    assert!(matched >= 1200 * 97 / 100, "{matched} of 1200 turns");
}
