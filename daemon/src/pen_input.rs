//! The pen's byte source and tracker, shared by every command that reads the pen
//! (`track`, `driver`, `calibrate pivot`, `calibrate stations`): the options that choose the
//! source, the pen profile and the stations, and the loop that hands each tracked sample
//! to the command, and the conversion of a tracked sample into its `PenSample` message. The
//! caller's thread reads the bytes (serial port or file), decodes, solves and hands each
//! sample on: no thread hand-off between the device and the publish.

use crate::output_paths::{if_file, PathArg};
use anyhow::{Context, Result};
use base::frames::pose_to_parts;
use drivers::PenProfile;
use drivers::StationSet;
use drivers::{read_source, ByteSource, SerialSettings, SourceEnd, SourceEvent, DECK_BAUD};
use drivers::{PenTracker, TrackedSample};
use shm_types::{PenSample, PenStatus, MESSAGE_VERSION};
use std::ops::ControlFlow;
use std::path::PathBuf;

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

/// The pen's byte source, read in the caller's thread.
#[derive(Debug)]
pub struct PenStream {
    source: ByteSource,
}

impl PenStream {
    /// The source of `args` (`--serial` or `--input`).
    pub fn open(args: &PenInputArgs) -> Result<Self> {
        Ok(Self {
            source: args.source()?,
        })
    }

    /// Reads the bytes, feeds them to `tracker` and reports every event, until the source
    /// ends, `should_stop` (polled at least every 100 ms) says so, or `on_event` breaks.
    /// At the end of a file the tracker's last workspace is solved too.
    pub fn run(
        &mut self,
        tracker: &mut PenTracker,
        should_stop: impl FnMut() -> bool,
        mut on_event: impl FnMut(PenEvent) -> ControlFlow<()>,
    ) -> Result<()> {
        let mut flow = ControlFlow::Continue(());
        let end = read_source(&self.source, should_stop, |event| {
            match event {
                SourceEvent::Bytes {
                    bytes,
                    t_receive_ns,
                } => tracker.feed(bytes, t_receive_ns, |sample| {
                    if flow.is_continue() {
                        flow = on_event(PenEvent::Sample(sample));
                    }
                }),
                SourceEvent::Connected => flow = on_event(PenEvent::Connected),
                SourceEvent::Disconnected => flow = on_event(PenEvent::Disconnected),
            }
            flow
        })
        .with_context(|| self.source_name())?;
        if end == SourceEnd::Ended && flow.is_continue() {
            // The file's last workspace has no successor to end it.
            tracker.finish(drivers::monotonic_ns(), |sample| {
                if flow.is_continue() {
                    flow = on_event(PenEvent::Sample(sample));
                }
            });
        }
        Ok(())
    }

    fn source_name(&self) -> String {
        match &self.source {
            ByteSource::Serial(settings) => format!("--serial {}", settings.path.display()),
            ByteSource::File { path, .. } => format!("--input {}", path.display()),
        }
    }
}

/// Converts a tracked sample's published pose into the shared-memory message (without
/// publish time).
pub fn pen_sample(seq: u64, tracked: &TrackedSample) -> PenSample {
    let s = &tracked.published;
    let (position, quaternion) = pose_to_parts(&s.tracker_from_pen);
    PenSample {
        version: MESSAGE_VERSION,
        status: s.status as u32,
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
        tip_sigma_m: if s.status == PenStatus::Ok {
            s.tip_sigma_m
        } else {
            0.0
        },
        sweep_station: u32::from(tracked.observation.station),
        angles_rejected: s.outliers,
    }
}
