//! `pinpoint driver`: the driver process — `pinpoint track --publish` under its own name.
//! A reader thread takes bytes from the serial port (or a file) and hands them over a
//! bounded channel; this thread decodes, solves and publishes one `PenSample` per completed
//! sweep. Neither waits for a consumer.

use crate::cmd::track::{self, TrackArgs};
use crate::pen_input::PenInputArgs;
use anyhow::Result;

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
pub fn run(prefix: &str, args: DriverArgs) -> Result<()> {
    track::run(
        prefix,
        TrackArgs {
            input: args.input,
            json: false,
            all: false,
            publish: true,
            smooth: args.smooth,
            method: track::MethodArg::Full,
        },
    )
}
