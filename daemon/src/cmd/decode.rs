//! `pinpoint decode`: the hardware bring-up tool. Prints the decoded deck frames and, per
//! station, sensor and sweep, the measured and calibration-corrected angles; ends with the
//! counters.

use anyhow::Result;
use drivers::StationSet;
use drivers::{ByteSource, SerialSettings, DECK_BAUD};
use std::path::PathBuf;

/// Arguments of `pinpoint decode`.
#[derive(Debug, clap::Args)]
pub struct DecodeArgs {
    /// Serial device of the deck (read until Ctrl-C).
    #[arg(long, conflicts_with = "input", required_unless_present = "input")]
    pub serial: Option<PathBuf>,
    /// Raw byte file recorded from the deck (read to its end).
    #[arg(long, value_parser = crate::options::existing_file)]
    pub input: Option<PathBuf>,
    /// Baud rate (8N1).
    #[arg(long, default_value_t = DECK_BAUD, value_parser = crate::options::count32(1200, 12_000_000))]
    pub baud: u32,
    /// cfclient system configuration whose calibration corrects the angles (otherwise the
    /// stations' OOTX broadcast is used once received).
    #[arg(long, value_parser = crate::options::existing_file)]
    pub stations: Option<PathBuf>,
    /// One JSON object per sensor sweep.
    #[arg(long)]
    pub json: bool,
}

/// Runs the subcommand.
pub(crate) fn run(args: DecodeArgs) -> Result<()> {
    let stations = args.stations.as_deref().map(StationSet::load).transpose()?;
    let source = match (&args.serial, &args.input) {
        (Some(path), _) => ByteSource::Serial(SerialSettings {
            path: path.clone(),
            baud: args.baud,
        }),
        (None, Some(path)) => ByteSource::File {
            path: path.clone(),
            pace: false,
        },
        (None, None) => anyhow::bail!("give --serial or --input"),
    };
    crate::decode_listing::list_decoded(source, stations.as_ref(), args.json)
}
