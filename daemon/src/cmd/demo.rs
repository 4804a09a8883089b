//! `pinpoint demo`: the main job on the bundled default. Precomputes the candidates of the
//! bundled test block, starts a driver, a selector and a watcher as separate processes,
//! and plays a simulated pen hovering over the part into a pseudo-terminal that the driver
//! reads as its serial port. Ends with the watcher's JSON summary line.

use crate::atomic_file::write_atomically;
use crate::cell::Cell;
use crate::cmd::part::BUNDLED_TEST_BLOCK_OBJ;
use crate::cmd::precompute::compute_store;
use crate::ipc;
use crate::private_dir::PrivateDir;
use anyhow::{bail, Context, Result};
use drivers::clock::monotonic_ns;
use drivers::decoder::{DecodedEvent, LighthouseDecoder};
use drivers::pen::PenProfile;
use drivers::serial::Pty;
use drivers::sim::{HoverPath, PenSimulator, SimConfig};
use drivers::stations::StationSet;
use grasp::mesh::Mesh;
use nalgebra::Point3;
use pinpoint_ipc::ServiceNames;
use shm_types::{GraspPreview, PenSample};
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::Duration;

/// Arguments of `pinpoint demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// How long the simulated pen moves (s).
    #[arg(long, default_value_t = 10.0, value_parser = crate::options::positive(86_400.0))]
    pub seconds: f64,
    /// Pen sample rate (Hz): one base-station sweep per sample, stations in turn.
    #[arg(long, default_value_t = 120.0, value_parser = crate::options::positive(10_000.0))]
    pub rate: f64,
    /// Standard deviation of the simulated sweep-angle noise (rad).
    #[arg(long, default_value_t = 1e-4, value_parser = crate::options::between(0.0, 0.1))]
    pub noise: f64,
    /// Hold the pen still (for measuring the idle load of the processes).
    #[arg(long)]
    pub still: bool,
    /// Print every preview as JSON instead of readable lines.
    #[arg(long)]
    pub json: bool,
    /// Keep the demo's working folder (candidate store, grasp library, stations file) when
    /// it ends; without it the folder is removed.
    #[arg(long)]
    pub keep: bool,
}

/// The demo pen path: the tip hovers 3 mm above the tall part of the test block, tilted 15°,
/// sweeping ±25 mm along the block and ±12 mm across it.
pub fn demo_path(cell: &Cell, still: bool) -> HoverPath {
    let tracker_from_object = cell.tracker_from_object(&cell.default_camera_from_object);
    HoverPath {
        centre_in_tracker: tracker_from_object * Point3::new(-0.010, 0.0, 0.043),
        half_extent_m: if still { [0.0, 0.0] } else { [0.025, 0.012] },
        frequency_hz: [0.11, 0.29],
        tilt_rad: 15f64.to_radians(),
        turn_rate_rad_s: if still { 0.0 } else { 0.4 },
    }
}

/// What [`play_pen`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlayedPen {
    /// Rotor turns simulated (one per call at the rate).
    pub sweeps: u64,
    /// Turns a decoder assembles from the bytes written: a real deck's frames lose the
    /// few blocks in which no frame carries a channel, so this is what a driver can answer.
    pub decodable: u64,
}

/// Plays the simulated pen into `pty` at `rate` Hz for `seconds`; returns what it wrote.
pub fn play_pen(
    pty: &Pty,
    path: &HoverPath,
    rate: f64,
    seconds: f64,
    noise: f64,
) -> Result<PlayedPen> {
    // One turn per period of the schedule, however late the machine runs.
    let turns = (seconds * rate).ceil() as u64;
    play_pen_while(pty, path, rate, noise, |played| played.sweeps < turns)
}

/// Plays the simulated pen into `pty` at `rate` Hz while `keep_playing` (asked before every
/// turn with what was written so far) says so; returns what it wrote. Tests stop it on an
/// event instead of after a fixed time, so a slow machine only makes them slower.
pub fn play_pen_while(
    pty: &Pty,
    path: &HoverPath,
    rate: f64,
    noise: f64,
    mut keep_playing: impl FnMut(&PlayedPen) -> bool,
) -> Result<PlayedPen> {
    let profile = PenProfile::lighthouse_deck();
    let stations = StationSet::demo();
    let channels: Vec<u8> = stations.stations.iter().map(|s| s.channel()).collect();
    let mut reference =
        LighthouseDecoder::new(profile.sensor_mask(), Some(stations.generation), &channels);
    let mut sim = PenSimulator::new(SimConfig {
        angle_noise_rad: noise,
        ..SimConfig::clean(stations, profile.clone())
    });
    let period_ns = (1e9 / rate) as u64;
    let start_ns = monotonic_ns();
    let mut bytes = Vec::with_capacity(4096);
    let mut played = PlayedPen {
        sweeps: 0,
        decodable: 0,
    };
    let mut next_ns = start_ns;
    while keep_playing(&played) {
        let now = monotonic_ns();
        if now < next_ns {
            std::thread::sleep(Duration::from_nanos(next_ns - now));
        }
        let t_ns = monotonic_ns();
        let t_s = (t_ns - start_ns) as f64 * 1e-9;
        bytes.clear();
        sim.emit(
            t_ns,
            &path.tracker_from_pen(t_s, &profile.tip_in_pen),
            &mut bytes,
        );
        let written = pty.write_nonblocking(&bytes)?;
        if written < bytes.len() {
            tracing::warn!("pty full: {} bytes dropped", bytes.len() - written);
        }
        reference.feed(&bytes[..written], |event| {
            played.decodable += u64::from(matches!(event, DecodedEvent::Lh2(_)));
        });
        played.sweeps += 1;
        next_ns += period_ns;
    }
    reference.finish(|event| played.decodable += u64::from(matches!(event, DecodedEvent::Lh2(_))));
    Ok(played)
}

/// A child process that gets SIGTERM when dropped.
pub struct Daemon {
    name: &'static str,
    child: Child,
}

impl Daemon {
    /// Spawns `pinpoint <args>` with `--prefix`.
    pub fn spawn(name: &'static str, prefix: &str, args: &[&str]) -> Result<Self> {
        let exe = std::env::current_exe().context("cannot find the pinpoint executable")?;
        let child = Command::new(exe)
            .arg("--prefix")
            .arg(prefix)
            .args(args)
            .spawn()
            .with_context(|| format!("cannot start {name}"))?;
        Ok(Self { name, child })
    }

    /// Spawns `pinpoint <args>` with `--prefix`, its standard output discarded.
    pub fn spawn_quiet(name: &'static str, prefix: &str, args: &[&str]) -> Result<Self> {
        let exe = std::env::current_exe().context("cannot find the pinpoint executable")?;
        let child = Command::new(exe)
            .arg("--prefix")
            .arg(prefix)
            .args(args)
            .stdout(std::process::Stdio::null())
            .spawn()
            .with_context(|| format!("cannot start {name}"))?;
        Ok(Self { name, child })
    }

    /// Process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// SIGKILL, as a crash would, and reap it.
    pub fn kill(mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// Sends SIGTERM and waits for the exit.
    pub fn stop(mut self) -> Result<()> {
        terminate(&mut self.child);
        let status = self.child.wait()?;
        if !status.success() {
            bail!("{} exited with {status}", self.name);
        }
        Ok(())
    }
}

fn terminate(child: &mut Child) {
    let pid = nix::unistd::Pid::from_raw(child.id() as i32);
    let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM);
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            terminate(&mut self.child);
            let _ = self.child.wait();
        }
    }
}

/// Waits until driver, selector and watcher are connected to each other (max 20 s).
pub fn wait_until_connected(
    prefix: &str,
    pen_subscribers: usize,
    preview_subscribers: usize,
) -> Result<()> {
    let names = ServiceNames::new(prefix);
    let node = ipc::node("pinpoint-demo")?;
    let start = std::time::Instant::now();
    loop {
        let ready = ipc::publisher_count::<PenSample>(&node, &names.pen)? >= 1
            && ipc::subscriber_count::<PenSample>(&node, &names.pen)? >= pen_subscribers
            && ipc::publisher_count::<GraspPreview>(&node, &names.preview)? >= 1
            && ipc::subscriber_count::<GraspPreview>(&node, &names.preview)? >= preview_subscribers;
        if ready {
            return Ok(());
        }
        if start.elapsed() > Duration::from_secs(20) {
            bail!("driver, selector and watcher did not connect within 20 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn write_bundled_store(dir: &Path) -> Result<PathBuf> {
    let mesh = Mesh::parse_obj(BUNDLED_TEST_BLOCK_OBJ, "assets/test_block.obj", 1.0)?;
    let report = mesh.check();
    eprintln!(
        "demo: bundled test block, {} triangles, {:.0} × {:.0} × {:.0} mm, watertight: {}",
        mesh.triangles.len(),
        report.extent_m[0] * 1e3,
        report.extent_m[1] * 1e3,
        report.extent_m[2] * 1e3,
        report.watertight
    );
    let store = compute_store(&mesh, Cell::demo().object_id, "shipped", 2, true)?;
    let path = dir.join("test_block.ppc");
    write_atomically(&path, &store.to_bytes())?;
    eprintln!(
        "demo: {} candidates from {} views → {}",
        store.candidates.len(),
        store.meta.object_from_view.len(),
        path.display()
    );
    Ok(path)
}

/// Runs the demo.
pub fn run(prefix: &str, args: DemoArgs) -> Result<()> {
    let prefix = if prefix == pinpoint_ipc::DEFAULT_PREFIX {
        format!("pinpoint-demo-{}", std::process::id())
    } else {
        prefix.to_string()
    };
    // SIGINT or SIGTERM to the demo ends it early: the pen stops, the children are stopped
    // and reaped like at the end of a full run (or by `Daemon`'s drop on an error) and the
    // working folder is removed.
    crate::interrupt::install();
    let mut private = PrivateDir::create("pinpoint-demo")?;
    if args.keep {
        private.keep();
    }
    let dir = private.path();
    let store = write_bundled_store(dir)?;
    if crate::interrupt::requested() {
        eprintln!("demo: interrupted");
        return Ok(());
    }
    let pty = Pty::open()?;
    let serial = pty.slave_path().to_string_lossy().into_owned();
    eprintln!(
        "demo: simulated pen on {serial}, {:.0} Hz for {} s; services under `{prefix}/`",
        args.rate, args.seconds
    );

    let mut watch_args = vec!["watch", "--summary"];
    if args.json {
        watch_args.push("--json");
    }
    let watcher = Daemon::spawn("watcher", &prefix, &watch_args)?;
    let store_arg = store.to_string_lossy().into_owned();
    let library = dir
        .join("test_block.grasps.json")
        .to_string_lossy()
        .into_owned();
    let selector = Daemon::spawn(
        "selector",
        &prefix,
        &["select", "--candidates", &store_arg, "--library", &library],
    )?;
    let stations = dir.join("stations.yaml");
    write_atomically(&stations, StationSet::demo().to_yaml().as_bytes())?;
    let stations = stations.to_string_lossy().into_owned();
    let driver = Daemon::spawn(
        "driver",
        &prefix,
        &["driver", "--serial", &serial, "--stations", &stations],
    )?;
    wait_until_connected(&prefix, 2, 1)?;

    let path = demo_path(&Cell::demo(), args.still);
    let turns = (args.seconds * args.rate).ceil() as u64;
    let played = play_pen_while(&pty, &path, args.rate, args.noise, |played| {
        played.sweeps < turns && !crate::interrupt::requested()
    })?;
    // Let the last samples travel, then stop the watcher first so it prints its summary.
    std::thread::sleep(Duration::from_millis(300));
    watcher.stop()?;
    selector.stop()?;
    driver.stop()?;
    eprintln!(
        "demo: {} simulated sweeps written ({} decodable); files in {}{}",
        played.sweeps,
        played.decodable,
        dir.display(),
        if args.keep {
            ""
        } else {
            " (removed; --keep keeps them)"
        }
    );
    Ok(())
}
