//! `pinpoint soak`: the full pipeline at pen rate for minutes with random faults injected,
//! and its report ([`crate::soak`]).

use crate::soak::{run_soak, SoakConfig};
use anyhow::Result;

/// Arguments of `pinpoint soak`.
#[derive(Debug, clap::Args)]
pub struct SoakArgs {
    /// Duration (minutes).
    #[arg(long, default_value_t = 10.0, value_parser = crate::options::positive(10_080.0))]
    pub minutes: f64,
    /// Pen sample rate (Hz).
    #[arg(long, default_value_t = 1000.0, value_parser = crate::options::positive(10_000.0))]
    pub rate: f64,
    /// Mean time between faults (s).
    #[arg(long, default_value_t = 8.0, value_parser = crate::options::positive(3600.0))]
    pub fault_interval: f64,
    /// Seed of the fault schedule.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Runs the soak test and prints its report (one JSON object).
pub(crate) fn run(prefix: &str, args: SoakArgs) -> Result<()> {
    let config = SoakConfig {
        minutes: args.minutes,
        rate: args.rate,
        fault_interval: args.fault_interval,
        seed: args.seed,
    };
    println!("{}", run_soak(prefix, &config)?);
    Ok(())
}
