//! `pinpoint bridge`: the services on zenoh as ROS 2 messages ([`crate::ros_bridge`]).

use crate::cell::Cell;
use crate::ros_bridge::{serve, BridgeSetup, FrameNames};
use anyhow::{anyhow, Result};
use bridge::session::SessionOptions;
use std::path::PathBuf;

/// Arguments of `pinpoint bridge`.
#[derive(Debug, clap::Args)]
pub struct BridgeArgs {
    /// zenoh endpoints to listen on (default `tcp/127.0.0.1:7447`, loopback only).
    #[arg(long, num_args = 1..)]
    pub listen: Vec<String>,
    /// zenoh endpoints (routers, peers, `zenoh-bridge-ros2dds`) to connect to.
    #[arg(long, num_args = 1..)]
    pub connect: Vec<String>,
    /// A zenoh configuration file (JSON5): TLS, user/password and other settings pass
    /// through; --listen and --connect replace its endpoints.
    #[arg(long, value_parser = crate::options::existing_file)]
    pub zenoh_config: Option<PathBuf>,
    /// Scout for peers by UDP multicast (off by default: the bridge talks only to the
    /// endpoints it is given).
    #[arg(long)]
    pub multicast_scouting: bool,
    /// Prefix of the zenoh keys: `PREFIX/grasp`, … (a ROS 2 topic `/PREFIX/grasp` behind
    /// zenoh-bridge-ros2dds); empty (`--key-prefix ''`) publishes `tf`, `tf_static`,
    /// `grasp`… themselves, so `/tf` and `/tf_static` reach RViz without a relay.
    #[arg(long, default_value = "pinpoint")]
    pub key_prefix: String,
    /// Act on commands received on `PREFIX/command` (commit, clear, next); without it they
    /// are refused and counted in `health`.
    #[arg(long)]
    pub allow_commands: bool,
    /// Rename a frame: `NAME=VALUE`, NAME one of tracker, robot, pen, tip, object, camera,
    /// station (the stations' prefix, `station_` → `station_0`); repeatable.
    #[arg(long = "frame")]
    pub frames: Vec<String>,
    /// Work-cell file (robot_from_tracker, robot_from_camera, default object pose); the
    /// demo cell without it.
    #[arg(long, value_parser = crate::options::existing_file)]
    pub cell: Option<PathBuf>,
    /// Stations file (cfclient YAML) or `demo`, for `tf_static`.
    #[arg(long, default_value = "demo")]
    pub stations: String,
    /// Most pen poses per second on `pen` and `tf` (0: every sample).
    #[arg(long, default_value_t = 0.0, value_parser = crate::options::between(0.0, 100_000.0))]
    pub pen_hz: f64,
}

/// Runs the bridge until SIGINT/SIGTERM.
pub(crate) fn run(prefix: &str, args: BridgeArgs) -> Result<()> {
    let key_ok = args.key_prefix.is_empty()
        || args.key_prefix.split('/').all(|part| {
            !part.is_empty()
                && part
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        });
    if !key_ok {
        return Err(anyhow!(
            "--key-prefix {}: give words of letters, digits, `_` and `-` separated by `/`, or nothing",
            args.key_prefix.escape_default()
        ));
    }
    let setup = BridgeSetup {
        session: SessionOptions {
            listen: args.listen,
            connect: args.connect,
            config_file: args.zenoh_config,
            multicast_scouting: args.multicast_scouting,
        },
        key_prefix: args.key_prefix,
        allow_commands: args.allow_commands,
        frames: FrameNames::with(&args.frames).map_err(|e| anyhow!(e))?,
        cell: match &args.cell {
            Some(path) => Cell::load(path)?,
            None => Cell::demo(),
        },
        stations: crate::pen_input::load_stations(&args.stations)?,
        pen_hz: args.pen_hz,
    };
    serve(prefix, &setup)
}
