//! Command-line interface of the `pinpoint` binary.

use crate::cmd;
use clap::{Parser, Subcommand};

/// Teach a robot where to grasp a part by pointing at it with a lighthouse-tracked pen.
#[derive(Debug, Parser)]
#[command(name = "pinpoint", version, about)]
pub struct Cli {
    /// Prefix of the shared-memory service names (two instances with different prefixes never meet).
    #[arg(long, global = true, env = "PINPOINT_PREFIX", default_value = pinpoint_ipc::DEFAULT_PREFIX, value_parser = service_prefix)]
    pub prefix: String,
    /// What to run.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the whole pipeline on the bundled test block with a simulated pen.
    Demo(cmd::demo::DemoArgs),
    /// Driver daemon: read the pen's serial stream, solve poses, publish `PenSample`s.
    Driver(cmd::track::DriverArgs),
    /// Solve the pen's poses from its byte stream; print them (--json) or publish them.
    Track(cmd::track::TrackArgs),
    /// Calibrate the pen tip (pivot), the base stations, or the tracker-to-robot transform.
    Calibrate(cmd::calibrate::CalibrateArgs),
    /// Selector daemon: re-score candidates with the UGM per pen sample, publish previews, store commits.
    Select(cmd::select::SelectArgs),
    /// Bring-up tool: print decoded deck frames and sweep angles (raw and corrected).
    Decode(cmd::decode::DecodeArgs),
    /// Write the byte stream of a simulated pen (LH1 or LH2, with optional faults).
    Simulate(cmd::simulate::SimulateArgs),
    /// Soak test: the full pipeline for minutes with random faults; prints a JSON report.
    Soak(cmd::soak::SoakArgs),
    /// Print the previews of a running selector.
    Watch(cmd::watch::WatchArgs),
    /// Serve the live 3-D view (pen, part, grasps, tracking health, commit) to a browser.
    View(cmd::view::ViewArgs),
    /// Publish the services on zenoh as ROS 2 messages (CDR), for ROS 2 and other machines.
    Bridge(cmd::bridge::BridgeArgs),
    /// Ask the running selector to store the current grasp; prints the taught grasp.
    Commit(cmd::commit::CommitArgs),
    /// List or export a part's taught grasps.
    Grasps(cmd::grasps::GraspsArgs),
    /// Compute a part's candidate store (.ppc) from its mesh.
    Precompute(cmd::precompute::PrecomputeArgs),
    /// Validate a candidate store (.ppc) and print its summary.
    Inspect(cmd::inspect::InspectArgs),
    /// Write training patches of generated parts, labelled by the analytic robust seal.
    Dataset(cmd::dataset::DatasetArgs),
    /// The paper's virtual experiment: raw best-Q against the UGM's choice per guess.
    Evaluate(cmd::evaluate::EvaluateArgs),
    /// Draw the view panel (depth, guess, search region, Q map, grasps) for a part and guess.
    Figure(cmd::evaluate::FigureArgs),
    /// Write a bundled, procedurally generated part as OBJ.
    Part(cmd::part::PartArgs),
    /// Echo pings to pongs (the demo's hop measurement peer).
    #[command(hide = true)]
    HopEcho,
}

impl Command {
    /// Whether the command runs a service (a process that serves peers until stopped)
    /// rather than writing a result: the services handle a peer that goes away themselves,
    /// every other command ends quietly when its output's reader goes
    /// ([`crate::closed_output`]).
    fn runs_a_service(&self) -> bool {
        matches!(
            self,
            Command::Demo(_)
                | Command::Driver(_)
                | Command::Select(_)
                | Command::Soak(_)
                | Command::View(_)
                | Command::Bridge(_)
                | Command::HopEcho
        )
    }
}

/// Parses the command line and runs it; errors are printed with their context chain.
pub fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    if !cli.command.runs_a_service() {
        crate::closed_output::end_quietly_when_the_reader_goes();
    }
    let result = match cli.command {
        Command::Demo(args) => cmd::demo::run(&cli.prefix, args),
        Command::Driver(args) => cmd::track::run_driver(&cli.prefix, args),
        Command::Track(args) => cmd::track::run(&cli.prefix, args),
        Command::Calibrate(args) => cmd::calibrate::run(args),
        Command::Select(args) => cmd::select::run(&cli.prefix, args),
        Command::Watch(args) => cmd::watch::run(&cli.prefix, args),
        Command::Decode(args) => cmd::decode::run(args),
        Command::Simulate(args) => cmd::simulate::run(args),
        Command::Soak(args) => cmd::soak::run(&cli.prefix, args),
        Command::Commit(args) => cmd::commit::run(&cli.prefix, args),
        Command::View(args) => cmd::view::run(&cli.prefix, args),
        Command::Bridge(args) => cmd::bridge::run(&cli.prefix, args),
        Command::Precompute(args) => cmd::precompute::run(args),
        Command::Inspect(args) => cmd::inspect::run(args),
        Command::Dataset(args) => cmd::dataset::run(args),
        Command::Evaluate(args) => cmd::evaluate::run(args),
        Command::Figure(args) => cmd::evaluate::run_figure(args),
        Command::Grasps(args) => cmd::grasps::run(args),
        Command::Part(args) => cmd::part::run(args),
        Command::HopEcho => cmd::hop_echo::run(&cli.prefix),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("pinpoint: error: {}", error_chain(&error));
            std::process::ExitCode::FAILURE
        }
    }
}

/// An error and its causes as one line, `outer: inner: ...`, leaving out a cause whose text
/// the line already holds (library errors quote their OS error, which is also their source:
/// printed once, not twice).
pub fn error_chain(error: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

/// Longest `--prefix` (characters): service names add up to ~20 more, and iceoryx2 limits
/// a name's file to 255 bytes.
pub const MAX_PREFIX_LEN: usize = 64;

/// Parses a service-name prefix: 1–64 ASCII letters, digits, `-` and `_`, starting with a
/// letter or digit. Nothing else reaches a file name (no `/`, `..`, spaces or controls).
pub fn service_prefix(value: &str) -> Result<String, String> {
    let allowed = |c: char| c.is_ascii_alphanumeric() || c == '-' || c == '_';
    let starts_well = value
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphanumeric());
    if starts_well && value.len() <= MAX_PREFIX_LEN && value.chars().all(allowed) {
        Ok(value.to_string())
    } else {
        Err(format!(
            "`{}` is not a service prefix: 1–{MAX_PREFIX_LEN} ASCII letters, digits, `-` and `_`, starting with a letter or digit",
            value.escape_default()
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_os_error_quoted_by_its_wrapper_is_printed_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory");
        let e = anyhow::Error::new(drivers::StationsError::Io {
            path: "/x.yaml".into(),
            source: io,
        })
        .context("--stations /x.yaml");
        assert_eq!(
            error_chain(&e),
            "--stations /x.yaml: /x.yaml: No such file or directory"
        );
    }

    #[test]
    fn prefixes_are_service_names() {
        assert!(service_prefix("pinpoint-test_1").is_ok());
        for bad in ["", "../x", "/abs", "a/b", "-a", "a b", "é", &"x".repeat(65)] {
            assert!(service_prefix(bad).is_err(), "{bad:?}");
        }
    }
}
