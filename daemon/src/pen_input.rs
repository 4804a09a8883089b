//! The pen's byte source and tracker, shared by every command that reads the pen
//! (`track`, `driver`, `calibrate pivot`, `calibrate stations`): the options that choose the
//! source, the pen profile and the stations, and the loop that hands each tracked sample
//! to the command, and the conversion of a tracked sample into its `PenSample` message. A
//! reader thread takes the bytes (serial port or file) and passes them over a bounded
//! channel; the caller's thread decodes and solves.

use crate::output_paths::{if_file, PathArg};
use anyhow::{Context, Result};
use base::frames::{pose_to_parts, Pose};
use crossbeam_channel::{Receiver, RecvTimeoutError};
use drivers::PenProfile;
use drivers::StationSet;
use drivers::{spawn_reader, ByteSource, SerialSettings, SourceCounters, SourceEvent, DECK_BAUD};
use drivers::{PenTracker, TrackedSample};
use shm_types::{PenSample, MESSAGE_VERSION};
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// Chunks the reader may queue ahead of the decoder (~0.1 s of a 1 kHz pen).
const CHANNEL_CHUNKS: usize = 256;

/// Where the pen's bytes come from, and what pen and stations they describe.
#[derive(Debug, Clone, clap::Args)]
pub struct PenInputArgs {
    /// Serial device of the pen (a pty path works too).
    #[arg(long, conflicts_with = "input", required_unless_present = "input")]
    pub serial: Option<PathBuf>,
    /// Raw byte file recorded from the deck, read to its end.
    #[arg(long, value_parser = crate::options::existing_file)]
    pub input: Option<PathBuf>,
    /// Replay --input at the pace of its deck timestamps instead of as fast as possible.
    #[arg(long, requires = "input")]
    pub pace: bool,
    /// Baud rate (8N1).
    #[arg(long, default_value_t = DECK_BAUD, value_parser = crate::options::count32(1200, 12_000_000))]
    pub baud: u32,
    /// Pen profile: `lighthouse-deck` (the deck as a pen, tip 100 mm below it),
    /// `crazyflie` (the deck on a Crazyflie: the deck's centre is tracked) or a TOML file.
    #[arg(long, default_value = "lighthouse-deck")]
    pub pen: String,
    /// Base stations: a cfclient system configuration YAML, or `demo` (the demo cell's two
    /// LH2 stations).
    #[arg(long, default_value = "demo")]
    pub stations: String,
}

impl PenInputArgs {
    /// The files these arguments read (for `output_paths::check`).
    pub fn input_paths(&self) -> Vec<PathArg<'_>> {
        let mut paths = Vec::new();
        if let Some(p) = &self.input {
            paths.push(PathArg::new("--input", p));
        }
        if let Some(p) = &self.serial {
            paths.push(PathArg::new("--serial", p));
        }
        if let Some(p) = if_file(&self.pen) {
            paths.push(PathArg::new("--pen", p));
        }
        if let Some(p) = if_file(&self.stations) {
            paths.push(PathArg::new("--stations", p));
        }
        paths
    }

    /// The pen profile of `--pen`.
    pub fn profile(&self) -> Result<PenProfile> {
        PenProfile::builtin_or_file(&self.pen).with_context(|| {
            format!(
                "--pen {}: not a built-in profile ({}) nor a readable profile file",
                self.pen,
                PenProfile::BUILTIN_NAMES.join(", ")
            )
        })
    }

    /// The stations of `--stations`.
    pub fn station_set(&self) -> Result<StationSet> {
        load_stations(&self.stations)
    }

    fn source(&self) -> Result<ByteSource> {
        Ok(match (&self.serial, &self.input) {
            (Some(path), _) => ByteSource::Serial(SerialSettings {
                path: path.clone(),
                baud: self.baud,
            }),
            (None, Some(path)) => ByteSource::File {
                path: path.clone(),
                pace: self.pace,
            },
            (None, None) => anyhow::bail!("give --serial or --input"),
        })
    }
}

/// The stations of a `--stations` argument: `demo` or a cfclient YAML file.
pub fn load_stations(arg: &str) -> Result<StationSet> {
    if arg == "demo" {
        return Ok(StationSet::demo());
    }
    Ok(StationSet::load(std::path::Path::new(arg))?)
}

/// What the pen stream reports to a command.
#[derive(Debug)]
pub enum PenEvent<'a> {
    /// A station sweep was decoded and solved.
    Sample(&'a TrackedSample),
    /// The serial device is open.
    Connected,
    /// The serial device is gone; the reader retries with backoff.
    Disconnected,
}

/// A running byte source.
#[derive(Debug)]
pub struct PenStream {
    rx: Receiver<SourceEvent>,
    stop: Arc<AtomicBool>,
    counters: Arc<SourceCounters>,
    reader: Option<JoinHandle<()>>,
}

impl PenStream {
    /// Starts the reader thread of `args`' source.
    pub fn open(args: &PenInputArgs) -> Result<Self> {
        let (tx, rx) = crossbeam_channel::bounded::<SourceEvent>(CHANNEL_CHUNKS);
        let stop = Arc::new(AtomicBool::new(false));
        let counters = Arc::new(SourceCounters::default());
        let reader = spawn_reader(args.source()?, tx, stop.clone(), counters.clone())
            .context("cannot start the reader thread")?;
        Ok(Self {
            rx,
            stop,
            counters,
            reader: Some(reader),
        })
    }

    /// Chunks the reader dropped because the decoder lagged.
    pub fn chunks_dropped(&self) -> u64 {
        self.counters.chunks_dropped.load(Ordering::Relaxed)
    }

    /// Feeds the bytes to `tracker` and reports every event, until the source ends,
    /// `should_stop` (polled at least every 100 ms) says so, or `on_event` breaks.
    pub fn run(
        &mut self,
        tracker: &mut PenTracker,
        mut should_stop: impl FnMut() -> bool,
        mut on_event: impl FnMut(PenEvent) -> ControlFlow<()>,
    ) {
        let mut flow = ControlFlow::Continue(());
        while flow.is_continue() {
            match self.rx.recv_timeout(Duration::from_millis(100)) {
                Ok(SourceEvent::Bytes(chunk)) => {
                    tracker.feed(chunk.as_slice(), chunk.t_receive_ns, |sample| {
                        if flow.is_continue() {
                            flow = on_event(PenEvent::Sample(sample));
                        }
                    });
                }
                Ok(SourceEvent::Connected) => flow = on_event(PenEvent::Connected),
                Ok(SourceEvent::Disconnected) => flow = on_event(PenEvent::Disconnected),
                Ok(SourceEvent::Ended) | Err(RecvTimeoutError::Disconnected) => {
                    // The file's last workspace has no successor to end it.
                    tracker.finish(drivers::monotonic_ns(), |sample| {
                        if flow.is_continue() {
                            flow = on_event(PenEvent::Sample(sample));
                        }
                    });
                    break;
                }
                Err(RecvTimeoutError::Timeout) => {}
            }
            if should_stop() {
                break;
            }
        }
    }
}

impl Drop for PenStream {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(reader) = self.reader.take() {
            // A file reader may be blocked on a full channel: keep draining until it exits.
            while !reader.is_finished() {
                while self.rx.try_recv().is_ok() {}
                std::thread::sleep(Duration::from_millis(1));
            }
            let _ = reader.join();
        }
    }
}

/// Converts a tracked sample into the shared-memory message (without publish time), with
/// `pose` (raw or smoothed) as the pen pose.
pub fn pen_sample(seq: u64, tracked: &TrackedSample, pose: &Pose, tip: [f64; 3]) -> PenSample {
    let s = &tracked.solution;
    let (position, quaternion) = pose_to_parts(pose);
    PenSample {
        version: MESSAGE_VERSION,
        status: s.status as u32,
        seq,
        t_sample_ns: tracked.t_sample_ns,
        t_receive_ns: tracked.t_receive_ns,
        t_publish_ns: 0,
        position_in_tracker: position,
        quaternion_tracker_from_pen: quaternion,
        tip_in_tracker: tip,
        rms_residual_rad: s.rms_residual_rad,
        sensor_mask: s.sensor_mask,
        station_mask: s.station_mask,
        sweeps_used: s.sweeps_used,
        buttons: 0,
    }
}
