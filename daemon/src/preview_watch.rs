//! The viewer of `pinpoint watch`: it sleeps on a WaitSet until a preview or pen sample
//! arrives, prints previews (one JSON object each, or a readable line a few times a
//! second) and, on exit, a summary of the counts and the latency from light to receipt.

use crate::ipc::{self, Inbox};
use crate::message_json::{grasp_json, preview_json};
use anyhow::{anyhow, Result};
use drivers::monotonic_ns;
use iceoryx2::prelude::*;
use pinpoint_ipc::ServiceNames;
use serde_json::{json, Value};
use shm_types::{GraspPreview, Gripper, PenSample, PreviewFlags};
use std::io::Write;
use std::time::Duration;

/// What the watcher prints and for how long.
#[derive(Debug, Clone, Copy)]
pub struct WatchOptions {
    /// One JSON object per preview instead of a readable line.
    pub json: bool,
    /// On exit, print one JSON summary line.
    pub summary: bool,
    /// Readable lines per second (without `json`).
    pub print_hz: f64,
    /// Stop after this many seconds.
    pub seconds: Option<f64>,
}

fn readable(p: &GraspPreview, latency_us: f64) -> String {
    let t = p.tip_in_object.map(|v| v * 1e3);
    let mut line = format!(
        "pen {:>6} | tip in object [{:6.1} {:6.1} {:6.1}] mm | ",
        p.pen_seq, t[0], t[1], t[2]
    );
    if p.best.gripper == 0 {
        line.push_str(&format!(
            "no grasp within ε (nearest {:.1} mm)",
            p.nearest_distance_m * 1e3
        ));
    } else {
        let g = &p.best;
        let q = g.position_in_object.map(|v| v * 1e3);
        line.push_str(&format!(
            "best {} at [{:6.1} {:6.1} {:6.1}] mm Q {:.2} d {:4.1} mm UGM {:.3} (view {}, px {:.0},{:.0})",
            Gripper::from_code(g.gripper).map_or("?", Gripper::name),
            q[0], q[1], q[2], g.quality, g.distance_m * 1e3, g.ugm, g.view, g.pixel_uv[0], g.pixel_uv[1]
        ));
    }
    if p.flags & PreviewFlags::STALE != 0 {
        line.push_str(" [stale]");
    }
    line.push_str(&format!(" | latency {latency_us:.0} µs"));
    line
}

/// Percentile (nearest rank) of sorted values.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// Watches the previews of `prefix` until SIGINT/SIGTERM or the options' deadline.
pub fn watch(prefix: &str, args: &WatchOptions) -> Result<()> {
    let names = ServiceNames::new(prefix);
    let node = ipc::node("pinpoint-watch")?;
    let previews = Inbox::<GraspPreview>::open(&node, &names.preview)?;
    let pens = Inbox::<PenSample>::open(&node, &names.pen)?;
    let waitset = WaitSetBuilder::new()
        .create::<ipc::Ipc>()
        .map_err(|e| anyhow!("waitset: {e:?}"))?;
    let preview_guard = waitset
        .attach_notification(&previews.listener)
        .map_err(|e| anyhow!("attach: {e:?}"))?;
    let pen_guard = waitset
        .attach_notification(&pens.listener)
        .map_err(|e| anyhow!("attach: {e:?}"))?;
    let tick_guard = waitset
        .attach_interval(Duration::from_millis(100))
        .map_err(|e| anyhow!("attach: {e:?}"))?;

    let start_ns = monotonic_ns();
    let deadline_ns = args.seconds.map(|s| start_ns + (s * 1e9) as u64);
    let print_interval_ns = (1e9 / args.print_hz.max(0.1)) as u64;
    let mut last_print_ns = 0u64;
    let mut latencies_us: Vec<f64> = Vec::with_capacity(1 << 20);
    let (mut pen_samples, mut preview_count) = (0u64, 0u64);
    let mut last = GraspPreview::default();
    let stdout = std::io::stdout();
    let mut handle = |id: WaitSetAttachmentId<ipc::Ipc>| -> Result<bool> {
        let tick = id.has_event_from(&tick_guard);
        if tick || id.has_event_from(&pen_guard) {
            pens.clear_events();
            while pens.receive()?.is_some() {
                pen_samples += 1;
            }
        }
        if tick || id.has_event_from(&preview_guard) {
            previews.clear_events();
            while let Some(p) = previews.receive()? {
                let now = monotonic_ns();
                let latency_us = now.saturating_sub(p.t_sample_ns) as f64 / 1e3;
                latencies_us.push(latency_us);
                preview_count += 1;
                let mut out = stdout.lock();
                if args.json {
                    writeln!(out, "{}", preview_json(&p, now))?;
                } else if now.saturating_sub(last_print_ns) >= print_interval_ns {
                    writeln!(out, "{}", readable(&p, latency_us))?;
                    last_print_ns = now;
                }
                last = p;
            }
        }
        Ok(deadline_ns.is_some_and(|d| monotonic_ns() >= d))
    };
    crate::wait_loop::serve_events(&waitset, &mut handle)?;
    if args.summary {
        latencies_us.sort_by(f64::total_cmp);
        let summary = json!({
            "pen_samples": pen_samples,
            "previews": preview_count,
            "latency_us": {
                "p50": percentile(&latencies_us, 50.0),
                "p99": percentile(&latencies_us, 99.0),
                "max": latencies_us.last().copied().unwrap_or(0.0),
            },
            "best": if last.best.gripper == 0 { Value::Null } else { grasp_json(&last.best) },
        });
        println!("{summary}");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 50.0), 50.0);
        assert_eq!(percentile(&v, 99.0), 99.0);
        assert_eq!(percentile(&v, 100.0), 100.0);
        assert_eq!(percentile(&[], 50.0), 0.0);
    }
}
