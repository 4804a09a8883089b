//! `pinpoint driver`: the driver process. A reader thread takes bytes from the serial port
//! (or a file) and hands them over a bounded channel; this thread decodes, solves and
//! publishes one `PenSample` per completed sweep. Neither waits for a consumer.

use crate::ipc::{self, Outbox};
use anyhow::{Context, Result};
use crossbeam_channel::RecvTimeoutError;
use drivers::clock::monotonic_ns;
use drivers::geometry::pose_to_parts;
use drivers::pen::PenProfile;
use drivers::serial::{
    spawn_reader, ByteSource, SerialSettings, SourceCounters, SourceEvent, DECK_BAUD,
};
use drivers::solver::{SolveStatus, SolverConfig};
use drivers::stations::StationSet;
use drivers::tracker::{PenTracker, TrackedSample};
use shm_types::{PenSample, PenStatus, ServiceNames, MESSAGE_VERSION};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Arguments of `pinpoint driver`.
#[derive(Debug, clap::Args)]
pub struct DriverArgs {
    /// Serial device of the pen (a pty path works too).
    #[arg(long, conflicts_with = "input", required_unless_present = "input")]
    pub serial: Option<PathBuf>,
    /// Raw byte file recorded from the deck, replayed as fast as possible.
    #[arg(long, value_parser = crate::cli::existing_file)]
    pub input: Option<PathBuf>,
    /// Replay --input at the pace of its deck timestamps instead of as fast as possible.
    #[arg(long, requires = "input")]
    pub pace: bool,
    /// Baud rate (8N1).
    #[arg(long, default_value_t = DECK_BAUD)]
    pub baud: u32,
    /// Pen profile: `lighthouse-deck` or a TOML profile file.
    #[arg(long, default_value = "lighthouse-deck")]
    pub pen: String,
    /// Base stations: a cfclient system configuration YAML, or `demo` (the demo cell's two
    /// LH2 stations).
    #[arg(long, default_value = "demo")]
    pub stations: String,
}

/// Chunks the reader may queue ahead of the decoder (~0.1 s of a 1 kHz pen).
const CHANNEL_CHUNKS: usize = 256;

/// Converts a tracked sample into the shared-memory message (without publish time).
pub fn pen_sample(seq: u64, tracked: &TrackedSample) -> PenSample {
    let s = &tracked.solution;
    let (position, quaternion) = pose_to_parts(&s.tracker_from_pen);
    let status = match s.status {
        SolveStatus::Ok => PenStatus::Ok,
        SolveStatus::Occluded => PenStatus::Occluded,
        SolveStatus::TooFewSensors => PenStatus::TooFewSensors,
        SolveStatus::Diverged => PenStatus::Diverged,
        SolveStatus::Degenerate => PenStatus::Degenerate,
    };
    PenSample {
        version: MESSAGE_VERSION,
        status: status as u32,
        seq,
        t_sample_ns: tracked.t_sample_ns,
        t_receive_ns: tracked.t_receive_ns,
        t_publish_ns: 0,
        position_in_tracker: position,
        quaternion_tracker_from_pen: quaternion,
        tip_in_tracker: [s.tip_in_tracker.x, s.tip_in_tracker.y, s.tip_in_tracker.z],
        rms_residual_rad: s.rms_residual_rad,
        sensor_mask: s.sensor_mask,
        station_mask: s.station_mask,
        sweeps_used: s.sweeps_used,
        buttons: 0,
    }
}

/// The stations of `--stations`: `demo` or a cfclient YAML file.
pub fn load_stations(arg: &str) -> Result<StationSet> {
    if arg == "demo" {
        return Ok(StationSet::demo());
    }
    Ok(StationSet::load(std::path::Path::new(arg))?)
}

/// Runs the driver until SIGINT/SIGTERM (or the end of an input file).
pub fn run(prefix: &str, args: DriverArgs) -> Result<()> {
    let profile = PenProfile::builtin_or_file(&args.pen).with_context(|| {
        format!(
            "--pen {}: not a built-in profile (lighthouse-deck) nor a readable profile file",
            args.pen
        )
    })?;
    let stations = load_stations(&args.stations)?;
    let names = ServiceNames::new(prefix);
    let node = ipc::node("pinpoint-driver")?;
    let outbox = Outbox::<PenSample>::open(&node, &names.pen)?;

    let (tx, rx) = crossbeam_channel::bounded::<SourceEvent>(CHANNEL_CHUNKS);
    let stop = Arc::new(AtomicBool::new(false));
    let counters = Arc::new(SourceCounters::default());
    let reader = {
        let (stop, counters) = (stop.clone(), counters.clone());
        let source = match (&args.serial, &args.input) {
            (Some(path), _) => ByteSource::Serial(SerialSettings {
                path: path.clone(),
                baud: args.baud,
            }),
            (None, Some(path)) => ByteSource::File {
                path: path.clone(),
                pace: args.pace,
            },
            (None, None) => anyhow::bail!("give --serial or --input"),
        };
        spawn_reader(source, tx, stop, counters)?
    };

    let mut tracker = PenTracker::new(profile, &stations, SolverConfig::default());
    let mut seq = 0u64;
    let mut publish_error = None;
    let mut last_cleanup = monotonic_ns();
    loop {
        match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(SourceEvent::Bytes(chunk)) => {
                tracker.feed(chunk.as_slice(), chunk.t_receive_ns, |tracked| {
                    let mut sample = pen_sample(seq, tracked);
                    seq += 1;
                    sample.t_publish_ns = monotonic_ns();
                    if let Err(e) = outbox.send(&sample) {
                        publish_error = Some(e);
                    }
                });
                if let Some(e) = publish_error.take() {
                    tracing::warn!("publish failed: {e:#}");
                }
            }
            Ok(SourceEvent::Disconnected) => {
                let now = monotonic_ns();
                let sample = PenSample {
                    status: PenStatus::Disconnected as u32,
                    seq,
                    t_sample_ns: now,
                    t_receive_ns: now,
                    t_publish_ns: now,
                    ..PenSample::default()
                };
                seq += 1;
                outbox.send(&sample)?;
            }
            Ok(SourceEvent::Connected) => tracing::info!("pen source connected"),
            Ok(SourceEvent::Ended) | Err(RecvTimeoutError::Disconnected) => break,
            Err(RecvTimeoutError::Timeout) => {}
        }
        if ipc::termination_requested(&node) {
            break;
        }
        let now = monotonic_ns();
        if now.saturating_sub(last_cleanup) > 1_000_000_000 {
            node.try_cleanup_dead_nodes();
            last_cleanup = now;
        }
    }
    stop.store(true, Ordering::Relaxed);
    let _ = reader.join();
    let decoded = tracker.counters();
    let (uart, sweeps) = (decoded.uart, decoded.lh2);
    tracing::info!(
        "driver done: {seq} samples, {} frames, {} sync frames, {} bytes dropped, {} resyncs, {} sweeps, {} chunks dropped",
        uart.frames,
        uart.sync_frames,
        uart.bytes_dropped,
        uart.resyncs,
        sweeps.sweeps + decoded.lh1.sweeps,
        counters.chunks_dropped.load(Ordering::Relaxed)
    );
    Ok(())
}
