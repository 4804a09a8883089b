//! `pinpoint track`: solves the pen's pose from its byte stream and prints it (one JSON
//! object per solved sample with `--json`) and/or publishes it as `PenSample` (`--publish`).
//! Runs a file from start to end and exits 0; runs a serial device until SIGINT/SIGTERM.
//!
//! `pinpoint driver` is the driver process: `track --publish` under its own name. The loop
//! is [`crate::driver_loop`].

use crate::driver_loop::TrackOptions;
use crate::pen_input::PenInputArgs;
use anyhow::Result;
use drivers::{SolveMethod, SolverConfig};

/// Arguments of `pinpoint track`.
#[derive(Debug, Clone, clap::Args)]
pub struct TrackArgs {
    /// The pen's byte source, profile and stations.
    #[command(flatten)]
    pub input: PenInputArgs,
    /// One JSON object per solved sample per line (position, tip: tracker frame, m).
    #[arg(long)]
    pub json: bool,
    /// Also print samples that did not solve (status and counts, no pose).
    #[arg(long)]
    pub all: bool,
    /// Publish every sample as `PenSample` on `<prefix>/pen` (the driver daemon).
    #[arg(long)]
    pub publish: bool,
    /// Smooth poses with a constant-velocity Kalman filter (the raw pose stays in the JSON
    /// as `raw`); off by default.
    #[arg(long)]
    pub smooth: bool,
    /// Solution: `full` (6-DoF least squares) or `crossing-beams` (the Crazyflie's, for
    /// comparison).
    #[arg(long, value_enum, default_value_t = MethodArg::Full)]
    pub method: MethodArg,
}

/// Arguments of `pinpoint driver`.
#[derive(Debug, clap::Args)]
pub struct DriverArgs {
    /// The pen's byte source, profile and stations.
    #[command(flatten)]
    pub input: PenInputArgs,
    /// Smooth poses with a constant-velocity Kalman filter before publishing.
    #[arg(long)]
    pub smooth: bool,
}

/// Runs the driver until SIGINT/SIGTERM (or the end of an input file).
pub(crate) fn run_driver(prefix: &str, args: DriverArgs) -> Result<()> {
    run(
        prefix,
        TrackArgs {
            input: args.input,
            json: false,
            all: false,
            publish: true,
            smooth: args.smooth,
            method: MethodArg::Full,
        },
    )
}

/// `--method`: how a pose is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// 6-DoF least squares over every angle.
    Full,
    /// The Crazyflie's crossing beams, for comparison.
    CrossingBeams,
}

/// Runs the subcommand.
pub(crate) fn run(prefix: &str, args: TrackArgs) -> Result<()> {
    let profile = args.input.profile()?;
    let stations = args.input.station_set()?;
    if profile.sensors_in_pen.len() > drivers::MAX_SENSORS {
        tracing::warn!(
            "pen {} has {} sensors; the deck reports the first {}",
            profile.name,
            profile.sensors_in_pen.len(),
            drivers::MAX_SENSORS
        );
    }
    let config = SolverConfig {
        method: match args.method {
            MethodArg::CrossingBeams => SolveMethod::CrossingBeams,
            MethodArg::Full => SolveMethod::Full,
        },
        ..SolverConfig::default()
    };
    let options = TrackOptions {
        json: args.json,
        all: args.all,
        publish: args.publish,
        smooth: args.smooth,
        solver: config,
    };
    crate::driver_loop::track(prefix, &args.input, profile, &stations, options)
}
