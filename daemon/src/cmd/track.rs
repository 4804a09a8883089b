//! `pinpoint track`: solves the pen's pose from its byte stream and prints it (one JSON
//! object per solved sample with `--json`) and/or publishes it as `PenSample` (`--publish`).
//! Runs a file from start to end and exits 0; runs a serial device until SIGINT/SIGTERM.
//!
//! `pinpoint driver` is the driver process: `track --publish` under its own name. The loop
//! is [`crate::driver_loop`].

use crate::driver_loop::TrackOptions;
use crate::pen_input::PenInputArgs;
use anyhow::Result;
use drivers::{FilterConfig, SolveMethod, SolverConfig};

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
    /// Pose: `filter` (every angle fused at its own light time, the default), `full` (each
    /// sweep's 6-DoF least squares, its angles taken as simultaneous) or `crossing-beams`
    /// (the Crazyflie's, for comparison).
    #[arg(long, value_enum, default_value_t = MethodArg::Filter)]
    pub method: MethodArg,
}

/// Arguments of `pinpoint driver`.
#[derive(Debug, clap::Args)]
pub struct DriverArgs {
    /// The pen's byte source, profile and stations.
    #[command(flatten)]
    pub input: PenInputArgs,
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
            method: MethodArg::Filter,
        },
    )
}

/// `--method`: how a pose is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// The motion filter: every angle at its own light time.
    Filter,
    /// 6-DoF least squares over each sweep's angles.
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
            MethodArg::Full | MethodArg::Filter => SolveMethod::Full,
        },
        ..SolverConfig::default()
    };
    let filter = (args.method == MethodArg::Filter).then(FilterConfig::default);
    let options = TrackOptions {
        json: args.json,
        all: args.all,
        publish: args.publish,
        solver: config,
        filter,
    };
    crate::driver_loop::track(prefix, &args.input, profile, &stations, options)
}
