//! The floor of the demo's latency: the bare one-way iceoryx2 hop between the demo and a
//! `pinpoint hop-echo` child, measured before the pen starts on the same machine in the
//! same run ([`pinpoint_ipc::hop`]).

use crate::children::Daemon;
use crate::preview_watch::percentile;
use anyhow::Result;
use std::time::Duration;

/// One-way pings the demo sends to measure the bare hop before the pen starts.
const HOP_PINGS: usize = 2_000;

/// The bare one-way iceoryx2 hop between the demo and a `hop-echo` child: the floor of
/// every process hop of the pipeline, measured on the same machine in the same run.
pub(crate) fn measure_hop(prefix: &str) -> Result<HopSummary> {
    let echo = Daemon::spawn_quiet("hop-echo", prefix, &["hop-echo"])?;
    let node = crate::ipc::node("pinpoint-demo-hop")?;
    let times = crate::ipc::hop::measure(
        &node,
        prefix,
        HOP_PINGS,
        Duration::from_secs(5),
        drivers::monotonic_ns,
    )?;
    echo.stop()?;
    anyhow::ensure!(
        times.one_way_ns.len() * 2 >= HOP_PINGS,
        "hop measurement: {} of {HOP_PINGS} pings answered",
        times.one_way_ns.len()
    );
    let mut one_way_us: Vec<f64> = times.one_way_ns.iter().map(|&ns| ns as f64 / 1e3).collect();
    one_way_us.sort_by(f64::total_cmp);
    let summary = HopSummary {
        p50_us: percentile(&one_way_us, 50.0),
        p99_us: percentile(&one_way_us, 99.0),
        samples: one_way_us.len(),
    };
    eprintln!(
        "demo: bare iceoryx2 hop one way p50 {:.1} µs, p99 {:.1} µs over {} pings",
        summary.p50_us, summary.p99_us, summary.samples
    );
    Ok(summary)
}

/// The hop measurement as the watcher's summary reports it.
pub(crate) struct HopSummary {
    /// Median one-way time (µs).
    pub p50_us: f64,
    /// 99th percentile one-way time (µs).
    pub p99_us: f64,
    /// Pings answered.
    pub samples: usize,
}
