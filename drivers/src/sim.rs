//! A simulated lighthouse pen that emits the deck's exact UART byte stream.
//!
//! Given the pen pose, it computes the ideal plane angles of every sensor that faces a
//! station, adds optional Gaussian angle noise, converts them to sync offsets and LFSR beam
//! words, and encodes the frames as the deck FPGA does, with an all-0xFF frame every 0.5 s.
//! One call emits one rotor turn of the next station (round robin) as a burst, so the pen
//! sample rate is the call rate; the decoder does not rely on the spacing of a turn's hits.

use crate::geometry::Pose;
use crate::lfsr::{polynomial, LfsrTable};
use crate::lh2::{ideal_plane_angles, offset_of_plane_angle, period_6mhz};
use crate::pen::PenProfile;
use crate::stations::StationSet;
use crate::uart::{PulseFrame, SYNC_FRAME};
use nalgebra::{Point3, UnitQuaternion, Vector3};

/// Interval between all-0xFF frames (ns); the deck sends two per second.
const SYNC_INTERVAL_NS: u64 = 500_000_000;

/// Spacing of the frames of one burst (24 MHz ticks, 0.5 µs).
const FRAME_SPACING_TICKS: u64 = 12;

/// Pulse width written into simulated frames (24 MHz ticks).
const PULSE_WIDTH: u16 = 0x120;

/// Settings of the simulated pen.
#[derive(Debug, Clone)]
pub struct SimConfig {
    /// Stations sweeping the volume.
    pub stations: StationSet,
    /// The pen.
    pub profile: PenProfile,
    /// Standard deviation of the plane-angle noise (rad).
    pub angle_noise_rad: f64,
    /// Seed of the noise generator.
    pub seed: u64,
}

/// The simulated pen's deck.
#[derive(Debug, Clone)]
pub struct PenSimulator {
    config: SimConfig,
    /// LFSR table per station (slow bit 0), in `config.stations` order.
    tables: Vec<LfsrTable>,
    next_station: usize,
    last_sync_ns: Option<u64>,
    rng: SplitMix64,
}

impl PenSimulator {
    /// A simulator; builds the LFSR tables of the stations' channels.
    pub fn new(config: SimConfig) -> Self {
        let tables = config
            .stations
            .stations
            .iter()
            .map(|s| {
                let poly = polynomial(s.channel, 0).unwrap_or(0);
                let len = period_6mhz(s.channel).map_or(0, |p| p.ceil() as u32);
                LfsrTable::new(poly, len)
            })
            .collect();
        let rng = SplitMix64(config.seed);
        Self {
            config,
            tables,
            next_station: 0,
            last_sync_ns: None,
            rng,
        }
    }

    /// Appends to `out` the bytes of one rotor turn of the next station at time `t_ns`
    /// (ns; the deck clock is `t_ns` at 24 MHz) with the pen at `tracker_from_pen`.
    /// Returns the number of pulse frames written.
    pub fn emit_turn(&mut self, t_ns: u64, tracker_from_pen: &Pose, out: &mut Vec<u8>) -> usize {
        if self
            .last_sync_ns
            .is_none_or(|last| t_ns >= last + SYNC_INTERVAL_NS)
        {
            out.extend_from_slice(&SYNC_FRAME);
            self.last_sync_ns = Some(t_ns);
        }
        let station_count = self.config.stations.stations.len();
        if station_count == 0 {
            return 0;
        }
        let index = self.next_station % station_count;
        self.next_station = (index + 1) % station_count;
        let station = &self.config.stations.stations[index];
        let Some(period) = period_6mhz(station.channel) else {
            return 0;
        };
        let n_poly = 2 * (station.channel - 1);
        let mut ticks = t_ns * 3 / 125;
        let mut offsets = [[None; 2]; crate::lh2::MAX_SENSORS];
        let station_in_tracker = Point3::from(station.tracker_from_station.translation.vector);
        for (sensor, slot) in offsets
            .iter_mut()
            .enumerate()
            .take(self.config.profile.sensors_in_pen.len())
        {
            let p_in_tracker = tracker_from_pen * self.config.profile.sensors_in_pen[sensor];
            let normal_in_tracker =
                tracker_from_pen.rotation * self.config.profile.normals_in_pen[sensor];
            if normal_in_tracker.dot(&(station_in_tracker - p_in_tracker)) <= 0.0 {
                continue;
            }
            let p = station
                .tracker_from_station
                .inverse_transform_point(&p_in_tracker);
            let Some((t1, t2)) = ideal_plane_angles([p.x, p.y, p.z]) else {
                continue;
            };
            for (plane, theta) in [(0, t1), (1, t2)] {
                let noisy = theta + self.config.angle_noise_rad * self.rng.gaussian();
                let offset = offset_of_plane_angle(noisy, period, plane).round();
                if offset >= 1.0 && offset < period {
                    slot[plane] = Some(offset as u32);
                }
            }
        }
        let mut frames = 0;
        for plane in 0..2 {
            for (sensor, slot) in offsets.iter().enumerate() {
                let Some(offset) = slot[plane] else { continue };
                let frame = PulseFrame {
                    sensor: sensor as u8,
                    n_poly,
                    width: PULSE_WIDTH,
                    offset,
                    beam_word: self.tables[index].state_after(offset).unwrap_or(0),
                    timestamp: (ticks & 0xFF_FFFF) as u32,
                };
                out.extend_from_slice(&frame.encode());
                ticks += FRAME_SPACING_TICKS;
                frames += 1;
            }
        }
        frames
    }
}

/// A pen moving its tip over a rectangle above a surface, tilted and slowly turning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverPath {
    /// Centre of the tip's path (m, tracker frame).
    pub centre_in_tracker: Point3<f64>,
    /// Half extents of the path along tracker x and y (m); zero holds the pen still.
    pub half_extent_m: [f64; 2],
    /// Frequencies of the x and y motion (Hz).
    pub frequency_hz: [f64; 2],
    /// Tilt of the pen from vertical (rad).
    pub tilt_rad: f64,
    /// Rate at which the tilt direction turns about the vertical (rad/s).
    pub turn_rate_rad_s: f64,
}

impl HoverPath {
    /// The tip position at `t_s` seconds (m, tracker frame).
    pub fn tip_in_tracker(&self, t_s: f64) -> Point3<f64> {
        let tau = core::f64::consts::TAU;
        self.centre_in_tracker
            + Vector3::new(
                self.half_extent_m[0] * (tau * self.frequency_hz[0] * t_s).sin(),
                self.half_extent_m[1] * (tau * self.frequency_hz[1] * t_s).sin(),
                0.0,
            )
    }

    /// The pen pose at `t_s` seconds for a pen whose tip is at `tip_in_pen`.
    pub fn tracker_from_pen(&self, t_s: f64, tip_in_pen: &Point3<f64>) -> Pose {
        let rotation =
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.turn_rate_rad_s * t_s)
                * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), self.tilt_rad);
        let tip = self.tip_in_tracker(t_s);
        Pose::from_parts((tip.coords - rotation * tip_in_pen.coords).into(), rotation)
    }
}

/// A small deterministic generator (SplitMix64) for reproducible noise.
#[derive(Debug, Clone)]
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal sample (Box–Muller).
    fn gaussian(&mut self) -> f64 {
        let u1 = self.uniform().max(f64::MIN_POSITIVE);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (core::f64::consts::TAU * u2).cos()
    }
}
