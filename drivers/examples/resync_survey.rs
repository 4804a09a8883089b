//! How long the UART decoder takes to deliver clean frames again after a burst of damage,
//! on real deck recordings: for random bursts of flipped, inserted and dropped bytes, the
//! clean frames lost after the burst and the deck time from the first clean frame after it
//! to the first one delivered. Uses only the decoder's public feed, so the same file measures
//! any version of it (BENCHMARKS.md, "Realignment after damage").
//!
//! `cargo run --release -p pinpoint-drivers --example resync_survey -- [BURSTS] [STREAM.bin…]`

use base::rng::Rng;
use drivers::{UartDecoder, FRAME_LEN};

/// Deck time after the burst within which lost frames are counted (24 MHz ticks, 0.6 s:
/// more than the 0.5 s between sync frames, less than the 0.7 s wrap of the timestamp).
const HORIZON_TICKS: u32 = 14_400_000;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let bursts: usize = args.next().map_or(Ok(600), |a| a.parse())?;
    let paths: Vec<String> = args.collect();
    let mut lost_all = Vec::new();
    let mut delay_all = Vec::new();
    let mut wrong_bursts = 0;
    for path in &paths {
        let clean = std::fs::read(path)?;
        let frames: Vec<[u8; FRAME_LEN]> = clean
            .chunks_exact(FRAME_LEN)
            .map(|c| c.try_into().expect("12 bytes"))
            .collect();
        let mut rng = Rng::new(1);
        for _ in 0..bursts {
            let len = 1 + rng.pick(36);
            let start = FRAME_LEN * 50 + rng.pick(clean.len() - len - FRAME_LEN * 2_000);
            let mut damaged = clean[..start].to_vec();
            for i in 0..len {
                match rng.pick(4) {
                    0 => damaged.push(clean[start + i] ^ (1 + rng.pick(255) as u8)),
                    1 => {
                        damaged.push(rng.pick(256) as u8);
                        damaged.push(clean[start + i]);
                    }
                    2 => {}
                    _ => damaged.push(clean[start + i]),
                }
            }
            let first_after = (start + len).div_ceil(FRAME_LEN);
            let Some(t0) = frames[first_after..]
                .iter()
                .find(|f| !f.iter().all(|&b| b == 0xFF))
                .map(timestamp)
            else {
                continue;
            };
            let mut end = first_after;
            while end < frames.len() && ticks_since(t0, &frames[end]) < HORIZON_TICKS {
                end += 1;
            }
            damaged.extend_from_slice(&clean[start + len..end * FRAME_LEN]);
            let after: Vec<&[u8; FRAME_LEN]> = frames[first_after..end]
                .iter()
                .filter(|f| !f.iter().all(|&b| b == 0xFF))
                .collect();
            let mut decoder = UartDecoder::new();
            let delivered: Vec<[u8; FRAME_LEN]> =
                decoder.feed(&damaged).map(|f| f.encode()).collect();
            // The clean frames after the burst, matched in order from the end backwards.
            let mut matched = 0;
            let mut first_delivered = None;
            let mut tail = delivered.iter().rev();
            for (j, want) in after.iter().enumerate().rev() {
                if tail.clone().next() == Some(want) {
                    tail.next();
                    matched += 1;
                    first_delivered = Some(j);
                } else {
                    break;
                }
            }
            let before = frames[..start / FRAME_LEN]
                .iter()
                .filter(|f| !f.iter().all(|&b| b == 0xFF))
                .count();
            let extra = delivered.len() - matched - before.min(delivered.len() - matched);
            wrong_bursts += usize::from(extra > (len / FRAME_LEN + 2));
            if after.len() - matched > 8 {
                eprintln!(
                    "{path}: burst at byte {start}, {len} bytes: {} clean frames lost; {:?}",
                    after.len() - matched,
                    decoder.counters()
                );
            }
            lost_all.push(after.len() - matched);
            if let Some(j) = first_delivered {
                delay_all.push(f64::from(ticks_since(t0, after[j])) / 24e3);
            } else {
                delay_all.push(f64::from(HORIZON_TICKS) / 24e3);
            }
        }
    }
    lost_all.sort_unstable();
    delay_all.sort_by(f64::total_cmp);
    let n = lost_all.len();
    let mean_lost = lost_all.iter().sum::<usize>() as f64 / n as f64;
    let none_lost = lost_all.iter().filter(|&&l| l == 0).count();
    println!(
        "{n} bursts: none lost after {none_lost}; clean frames lost after a burst: mean {mean_lost:.2}, median {}, p99 {}, max {}; deck time to the first clean frame delivered: median {:.2} ms, p99 {:.2} ms, max {:.2} ms; bursts with frames beyond the damaged ones: {wrong_bursts}",
        lost_all[n / 2],
        lost_all[n * 99 / 100],
        lost_all[n - 1],
        delay_all[n / 2],
        delay_all[n * 99 / 100],
        delay_all[n - 1],
    );
    Ok(())
}

fn timestamp(frame: &[u8; FRAME_LEN]) -> u32 {
    u32::from_le_bytes([frame[9], frame[10], frame[11], 0])
}

/// Ticks from `t0` to the frame's timestamp (24-bit wrap; a sync frame, or a frame up to
/// 1024 ticks out of order, counts as `t0`).
fn ticks_since(t0: u32, frame: &[u8; FRAME_LEN]) -> u32 {
    if frame.iter().all(|&b| b == 0xFF) {
        return 0;
    }
    let ticks = timestamp(frame).wrapping_sub(t0) & 0xFF_FFFF;
    if ticks > 0xFF_FFFF - 1024 {
        0
    } else {
        ticks
    }
}
