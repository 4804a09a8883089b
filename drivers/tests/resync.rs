//! Realignment after damage without waiting for the sync frame, on the simulated deck stream
//! and on the five real deck recordings: after a burst of flipped, dropped and inserted bytes
//! the decoder is back within three clean frames in at least 99 % of the bursts, and it never
//! delivers a frame that is not in the clean stream (checked against it).
//!
//! A frame whose own bytes were hit can come out changed: the wire has no checksum, so
//! nothing can tell a flipped timestamp bit. Such a frame is allowed in place of a frame the
//! burst touched (no more of them than it touched, before the first clean frame after it)
//! when it holds a damaged byte or straddles a dropped one; any other frame that is not the
//! next clean one counts as wrong, and so does every frame of clean bytes framed at the
//! wrong place.

#[path = "../../tests/common/skip.rs"]
mod skip;

use base::rng::Rng;
use drivers::{HoverPath, PenProfile, PenSimulator, SimConfig, StationSet};
use drivers::{PulseFrame, UartDecoder, FRAME_LEN, REALIGN_FRAMES};
use nalgebra::Point3;
use proptest::prelude::*;
use std::path::Path;

/// Clean frames after the burst that each case decodes.
const AFTER_FRAMES: usize = 12;

/// Frames before the burst that each case decodes (from a sync frame on).
const BEFORE_FRAMES: usize = 4;

/// One change to the damaged span: at a byte of it (index within the span).
#[derive(Debug, Clone, Copy)]
enum Change {
    /// XOR the byte with a non-zero mask.
    Flip(u8),
    /// Insert a byte before it.
    Insert(u8),
    /// Drop it.
    Drop,
}

/// A burst: the span of the clean stream it damages and its changes.
#[derive(Debug, Clone)]
struct Burst {
    /// First byte of the span (index in the clean stream).
    start: usize,
    /// Length of the span (bytes).
    len: usize,
    /// Changes, by index within the span.
    changes: Vec<(usize, Change)>,
}

/// What the decoder made of one burst.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Outcome {
    /// Frames delivered that are neither the next clean frame nor the damaged frame they
    /// stand for.
    wrong: usize,
    /// Clean frames after the span that were not delivered.
    lost: usize,
    /// Index, among the clean frames after the span, of the first one delivered.
    first_delivered: Option<usize>,
    /// Bytes between the end of that frame in the damaged stream and its delivery.
    delivery_delay_bytes: Option<usize>,
}

impl Outcome {
    /// Back within three clean frames: at most the first three are lost, none after.
    fn back_within_three(&self) -> bool {
        self.first_delivered
            .is_some_and(|first| first <= 3 && self.lost == first)
    }
}

fn is_sync(block: &[u8]) -> bool {
    block.iter().all(|&b| b == 0xFF)
}

/// The damaged stream of `clean[begin..end]`, where the span's end lands in it, and each
/// byte's origin: its index in the clean stream when it is that byte unchanged, `None` when
/// it was inserted or flipped.
fn damage(
    clean: &[u8],
    begin: usize,
    end: usize,
    burst: &Burst,
) -> (Vec<u8>, usize, Vec<Option<usize>>) {
    let mut bytes = clean[begin..burst.start].to_vec();
    let mut origins: Vec<Option<usize>> = (begin..burst.start).map(Some).collect();
    for i in 0..burst.len {
        let byte = clean[burst.start + i];
        let mut dropped = false;
        let mut flip = 0u8;
        for &(_, change) in burst.changes.iter().filter(|(at, _)| *at == i) {
            match change {
                Change::Flip(mask) => flip ^= mask,
                Change::Insert(value) => {
                    bytes.push(value);
                    origins.push(None);
                }
                Change::Drop => dropped = true,
            }
        }
        if !dropped {
            bytes.push(byte ^ flip);
            origins.push((flip == 0).then_some(burst.start + i));
        }
    }
    let span_end = bytes.len();
    bytes.extend_from_slice(&clean[burst.start + burst.len..end]);
    origins.extend((burst.start + burst.len..end).map(Some));
    (bytes, span_end, origins)
}

/// Decodes the damaged stream around `burst` and judges it against the clean stream.
/// `begin` is the sync frame the decoding starts from; the stream must be free of sync
/// frames from the span to `AFTER_FRAMES` frames past it.
fn outcome(clean: &[u8], begin: usize, burst: &Burst) -> Outcome {
    let span = burst.start..burst.start + burst.len;
    let first_after = span.end.div_ceil(FRAME_LEN);
    let end = (first_after + AFTER_FRAMES) * FRAME_LEN;
    let block = |k: usize| -> [u8; FRAME_LEN] {
        clean[k * FRAME_LEN..(k + 1) * FRAME_LEN]
            .try_into()
            .unwrap()
    };
    let frame = |k: usize| PulseFrame::from_bytes(&block(k)).expect("a pulse frame");
    let before: Vec<PulseFrame> = (begin / FRAME_LEN..burst.start / FRAME_LEN)
        .filter(|&k| !is_sync(&block(k)))
        .map(frame)
        .collect();
    let touched: Vec<usize> = (burst.start / FRAME_LEN..first_after).collect();
    let after: Vec<PulseFrame> = (first_after..end / FRAME_LEN).map(frame).collect();
    let (bytes, span_end_in_damaged, origins) = damage(clean, begin, end, burst);
    // Where each clean frame after the span ends in the damaged stream.
    let after_end =
        |j: usize| span_end_in_damaged + (first_after * FRAME_LEN - span.end) + (j + 1) * FRAME_LEN;

    let mut decoder = UartDecoder::new();
    let mut delivered = Vec::new();
    for (at, byte) in bytes.iter().enumerate() {
        for f in decoder.feed(core::slice::from_ref(byte)) {
            delivered.push((at + 1, f));
        }
    }
    let c = decoder.counters();
    assert_eq!(
        c.bytes_in,
        FRAME_LEN as u64 * (c.frames + c.sync_frames)
            + c.bytes_dropped
            + decoder.pending_bytes() as u64,
        "bytes not accounted for: {c:?}"
    );

    let mut wrong = before.len().saturating_sub(delivered.len());
    for (got, want) in delivered.iter().zip(&before) {
        wrong += usize::from(got.1 != *want);
    }
    // A frame that the burst damaged: 12 bytes of the damaged stream that hold an inserted
    // or flipped byte, or straddle a dropped one. Clean bytes framed anywhere but at a frame
    // boundary of the clean stream are what a wrong alignment would deliver.
    let damaged_frame = |f: &PulseFrame| {
        let encoded = f.encode();
        (0..bytes.len().saturating_sub(FRAME_LEN - 1)).any(|q| {
            let window = &origins[q..q + FRAME_LEN];
            bytes[q..q + FRAME_LEN] == encoded
                && (window.iter().any(Option::is_none)
                    || window
                        .windows(2)
                        .any(|w| w[0].zip(w[1]).is_some_and(|(a, b)| b != a + 1)))
        })
    };
    let mut damaged_delivered = 0;
    let mut next = 0;
    let mut lost = 0;
    let mut first_delivered = None;
    let mut delivery_delay_bytes = None;
    for &(at, f) in delivered.iter().skip(before.len()) {
        if let Some(skipped) = after[next..].iter().position(|a| *a == f) {
            lost += skipped;
            next += skipped + 1;
            if first_delivered.is_none() {
                first_delivered = Some(next - 1);
                delivery_delay_bytes = Some(at - after_end(next - 1));
            }
        } else if next == 0
            && touched
                .iter()
                .any(|&k| PulseFrame::from_bytes(&block(k)) == Some(f))
        {
            // A frame the span covered but the changes missed.
        } else if next == 0 && damaged_delivered < touched.len() && damaged_frame(&f) {
            // In place of a touched frame: no check can tell every damaged frame without a
            // checksum on the wire.
            damaged_delivered += 1;
        } else {
            wrong += 1;
        }
    }
    lost += after.len() - next;
    Outcome {
        wrong,
        lost,
        first_delivered,
        delivery_delay_bytes,
    }
}

/// Byte offsets of the sync frames of a frame-aligned stream.
fn sync_frames_of(clean: &[u8]) -> Vec<usize> {
    clean
        .chunks_exact(FRAME_LEN)
        .enumerate()
        .filter(|(_, b)| is_sync(b))
        .map(|(k, _)| k * FRAME_LEN)
        .collect()
}

/// A burst at `start` and the sync frame to decode from, when the stream around it suits:
/// a sync frame at least `BEFORE_FRAMES` frames before, none from the span to the end of
/// the frames judged after it.
fn place(syncs: &[usize], start: usize, len: usize, stream_len: usize) -> Option<usize> {
    let first_after = (start + len).div_ceil(FRAME_LEN);
    let end = (first_after + AFTER_FRAMES) * FRAME_LEN;
    if end > stream_len {
        return None;
    }
    let begin = *syncs
        .iter()
        .rev()
        .find(|&&s| s + FRAME_LEN * (BEFORE_FRAMES + 1) <= start)?;
    (!syncs.iter().any(|&s| s > begin && s < end)).then_some(begin)
}

fn random_burst(rng: &mut Rng, stream_len: usize) -> Burst {
    let len = 1 + rng.pick(36);
    let start = rng.pick(stream_len - len);
    let changes = (0..1 + rng.pick(6))
        .map(|_| {
            let at = rng.pick(len);
            let change = match rng.pick(3) {
                0 => Change::Flip(1 + rng.pick(255) as u8),
                1 => Change::Insert(rng.pick(256) as u8),
                _ => Change::Drop,
            };
            (at, change)
        })
        .collect();
    Burst {
        start,
        len,
        changes,
    }
}

/// The figures of `cases` random bursts on `clean`; panics with the burst on a wrong frame.
fn survey(name: &str, clean: &[u8], cases: usize, seed: u64) -> f64 {
    let syncs = sync_frames_of(clean);
    let mut rng = Rng::new(seed);
    let mut outcomes = Vec::new();
    while outcomes.len() < cases {
        let burst = random_burst(&mut rng, clean.len());
        let Some(begin) = place(&syncs, burst.start, burst.len, clean.len()) else {
            continue;
        };
        let result = outcome(clean, begin, &burst);
        assert_eq!(
            result.wrong, 0,
            "{name}: a wrong frame after {burst:?}: {result:?}"
        );
        outcomes.push(result);
    }
    let back = outcomes.iter().filter(|o| o.back_within_three()).count();
    let none_lost = outcomes.iter().filter(|o| o.lost == 0).count();
    let mut delays: Vec<usize> = outcomes
        .iter()
        .filter_map(|o| o.delivery_delay_bytes)
        .collect();
    delays.sort_unstable();
    let share = back as f64 / cases as f64;
    eprintln!(
        "{name}: {cases} bursts: back within 3 clean frames {:.2} %, none lost {:.2} %, first frame delivered {} bytes (median), {} bytes (p99) after it ended",
        100.0 * share,
        100.0 * none_lost as f64 / cases as f64,
        delays[delays.len() / 2],
        delays[delays.len() * 99 / 100],
    );
    share
}

/// A simulated stream of two LH2 stations and the real-deck effects, 4 s at 120 Hz.
fn simulated_stream() -> Vec<u8> {
    let profile = PenProfile::lighthouse_deck();
    let mut sim = PenSimulator::new(SimConfig::clean(StationSet::demo(), profile.clone()));
    let path = HoverPath {
        centre_in_tracker: Point3::new(0.0, 0.0, 0.05),
        half_extent_m: [0.03, 0.02],
        frequency_hz: [0.2, 0.3],
        tilt_rad: 0.3,
        turn_rate_rad_s: 0.5,
    };
    let mut bytes = Vec::new();
    for i in 0..480u64 {
        let t_ns = 100_000_000 + i * 8_333_333;
        let pose = path.tracker_from_pen(t_ns as f64 * 1e-9, &profile.tip_in_pen);
        sim.emit(t_ns, &pose, &mut bytes);
    }
    bytes
}

#[test]
fn the_simulated_stream_is_back_within_three_frames_after_a_burst() {
    let clean = simulated_stream();
    assert!(clean.len().is_multiple_of(FRAME_LEN) && is_sync(&clean[..FRAME_LEN]));
    let share = survey("simulated", &clean, 2000, 17);
    assert!(share >= 0.99, "{share}");
}

#[test]
fn the_real_recordings_are_back_within_three_frames_after_a_burst() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/lighthouse");
    if !data.is_dir() {
        skip::record(
            "resync::the_real_recordings_are_back_within_three_frames_after_a_burst",
            &format!("{} is absent", data.display()),
        );
        return;
    }
    for k in 0..5 {
        let path = data.join(format!("lh2_kalman_jitter_0{k}/stream.bin"));
        let clean = std::fs::read(&path).unwrap();
        let mut decoder = UartDecoder::new();
        let frames = decoder.feed(&clean).count() as u64;
        let c = decoder.counters();
        assert_eq!(
            (c.resyncs, c.realignments, c.bytes_dropped),
            (0, 0, 0),
            "{}: {c:?}",
            path.display()
        );
        assert_eq!(12 * (frames + c.sync_frames), clean.len() as u64);
        let share = survey(&format!("recording {k}"), &clean, 600, 100 + k);
        assert!(share >= 0.99, "{}: {share}", path.display());
    }
}

#[test]
fn a_clean_stream_is_never_realigned() {
    let clean = simulated_stream();
    let mut decoder = UartDecoder::new();
    let frames = decoder.feed(&clean).count();
    let c = decoder.counters();
    assert_eq!(
        (c.resyncs, c.realignments, c.bytes_dropped),
        (0, 0, 0),
        "{c:?}"
    );
    assert_eq!(12 * (frames as u64 + c.sync_frames), clean.len() as u64);
    assert_eq!(REALIGN_FRAMES, 3);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    /// Any burst on the simulated stream: no wrong frame, every byte accounted for, and
    /// the clean frames after it delivered from at most a few frames on.
    #[test]
    fn no_burst_makes_a_wrong_frame(
        start in 0usize..40_000,
        len in 1usize..37,
        changes in proptest::collection::vec((0usize..36, 0u8..3, 1u8..=255), 1..7),
    ) {
        let clean = simulated_stream();
        let syncs = sync_frames_of(&clean);
        let Some(begin) = place(&syncs, start, len, clean.len()) else { return Ok(()) };
        let changes = changes
            .into_iter()
            .map(|(at, kind, value)| {
                let change = match kind {
                    0 => Change::Flip(value),
                    1 => Change::Insert(value),
                    _ => Change::Drop,
                };
                (at % len, change)
            })
            .collect();
        let burst = Burst { start, len, changes };
        let result = outcome(&clean, begin, &burst);
        prop_assert_eq!(result.wrong, 0, "{:?}", result);
        prop_assert!(result.first_delivered.is_some(), "{:?}", result);
    }
}

#[test]
fn chunking_and_receipt_times_do_not_change_what_is_decoded() {
    use drivers::{DecodedEvent, Generation, LighthouseDecoder};
    let clean = simulated_stream();
    let count = |chunks: &[usize], stamp: &dyn Fn(usize) -> Option<u64>| {
        let mut decoder = LighthouseDecoder::new(0b1111, Some(Generation::Lh2), &[1, 2]);
        let (mut frames, mut turns, mut resets) = (0, 0, 0);
        let mut at = 0;
        let mut on_event = |e: DecodedEvent| match e {
            DecodedEvent::Frame(..) => frames += 1,
            DecodedEvent::Lh2(_) => turns += 1,
            DecodedEvent::TimeReset => resets += 1,
            _ => {}
        };
        for &len in chunks.iter().cycle() {
            if at >= clean.len() {
                break;
            }
            let end = (at + len).min(clean.len());
            match stamp(end) {
                Some(t) => decoder.feed_received(&clean[at..end], t, &mut on_event),
                None => decoder.feed(&clean[at..end], &mut on_event),
            }
            at = end;
        }
        decoder.finish(&mut on_event);
        (frames, turns, resets)
    };
    let whole = count(&[clean.len()], &|_| None);
    // Bytes at 23 kB/s, read in chunks of 1 to 600 bytes.
    let paced = count(&[1, 7, 600, 13, 250, 12, 96], &|end| {
        Some(1_000_000 + end as u64 * 43_400)
    });
    assert_eq!(whole, paced);
}
