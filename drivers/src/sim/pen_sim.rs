//! A simulated lighthouse pen that emits the deck's exact UART byte stream.
//!
//! Given the pen pose, it computes through each station's calibration model the measured
//! angles of every sensor that faces the station, adds optional Gaussian angle noise,
//! drops occluded sensors, and encodes the frames as the deck FPGA does, with an all-0xFF
//! frame every 0.5 s and the stations' calibration broadcast bit by bit on OOTX.
//!
//! - LH2: one call emits one rotor turn of the next station (round robin), so the pen
//!   sample rate is the call rate. The turn's two blocks (one per light plane) are timed as
//!   the light hits them: each frame's timestamp is the turn's rotor start plus four times
//!   its offset, the turn ending at the call's time. By default the frames look like a real
//!   deck's ([`DeckEffects`]): channel-less first frames, frames without offset, rare
//!   timestamp disorder. Offsets become LFSR beam words; the slow bit selects the
//!   polynomial.
//! - LH1: one call emits one 8.33 ms cycle (flashes of both stations, then the sweeping
//!   rotor's hits), timed on the device clock from a cycle counter.
//!
//! Faults can be injected into the bytes: dropped bytes and flipped bits.

use crate::lighthouse::calibration::{Generation, StationCalibration};
use crate::lighthouse::lfsr::{polynomial, LfsrTable};
use crate::lighthouse::lh1::{
    hit_delay_ticks, sync_width, CYCLE_TICKS, ROTOR_TICKS, SLAVE_DELAY_TICKS,
};
use crate::lighthouse::lh2::{offset_of_plane_angle, period_6mhz, MAX_SENSORS};
use crate::lighthouse::ootx::{encode_frame, BaseStationInfo};
use crate::lighthouse::uart::{PulseFrame, SYNC_FRAME};
use crate::pose::pen::PenProfile;
use crate::pose::stations::{Station, StationSet};
use base::frames::Pose;
use base::rng::Rng;
use nalgebra::{Point3, UnitQuaternion, Vector3};

/// Interval between all-0xFF frames (ns); the deck sends two per second.
const SYNC_INTERVAL_NS: u64 = 500_000_000;

/// 24 MHz timestamp ticks per 6 MHz offset tick.
const TICKS_PER_OFFSET_TICK: u64 = 4;

/// Neighbouring frames of a block are swapped by [`DeckEffects::disorder`] only when their
/// timestamps are at most this far apart (24 MHz ticks; the real recordings step back by at
/// most 188).
const MAX_DISORDER_TICKS: u64 = 200;

/// nPoly of an LH2 frame whose polynomial the FPGA did not identify (bit 5 only, as real
/// decks send it).
const NO_CHANNEL_NPOLY: u8 = 0x20;

/// Pulse width written into simulated LH2 frames and LH1 sweep hits (24 MHz ticks).
const PULSE_WIDTH: u16 = 0x120;

/// nPoly of LH1 frames (bit 0x20 set: no LH2 polynomial).
const LH1_NPOLY: u8 = 0x3F;

/// Byte-level faults to inject.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Faults {
    /// Probability that a byte is dropped.
    pub drop_byte: f64,
    /// Probability that a byte has one random bit flipped.
    pub flip_byte: f64,
}

/// What a real deck's FPGA does to the frames of one LH2 block (one light plane's pass over
/// the pen), beyond the ideal. [`DeckEffects::real`] holds the rates measured on the five
/// recordings of the positioning dataset (`../shared/data/lighthouse`, 58 320 frames),
/// per recording `00…04`:
///
/// | effect | measured | default |
/// | --- | --- | --- |
/// | first frame of a block without channel | 1.00 on all five | 1.00 |
/// | later frame without channel | 0.06 / 0.26 / 0.07 / 0.26 / 0.30 | 0.19 |
/// | later frame with channel that carries its offset (the first frame with a channel always does) | 0.03 / 0.03 / 0.18 / 0.03 / 0.03 | 0.06 |
/// | frames whose timestamp steps back (3–188 ticks) | 0.034 / 0.025 / 0.036 / 0.123 / 0.025 % | ≈ 0.05 % |
///
/// Overall 29–46 % of the real frames have no channel (38.8 % of all 58 320) and 31–46 % a
/// channel but no offset (36.2 %); the default deck gives 39.3 % and 33.8 %. A frame with a
/// channel but without offset still carries its beam word.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeckEffects {
    /// Probability that the first frame of a block has no channel.
    pub first_without_channel: f64,
    /// Probability that a later frame of a block has no channel.
    pub later_without_channel: f64,
    /// Probability that a later frame with a channel carries its offset.
    pub later_with_offset: f64,
    /// Probability that a frame is sent after its successor in the block (when their
    /// timestamps are at most 200 ticks apart).
    pub disorder: f64,
}

impl DeckEffects {
    /// The rates of real decks (the table above).
    pub fn real() -> Self {
        Self {
            first_without_channel: 1.0,
            later_without_channel: 0.19,
            later_with_offset: 0.06,
            disorder: 0.001,
        }
    }

    /// An ideal deck: every frame with channel and offset, in timestamp order.
    pub fn ideal() -> Self {
        Self {
            first_without_channel: 0.0,
            later_without_channel: 0.0,
            later_with_offset: 1.0,
            disorder: 0.0,
        }
    }
}

impl Default for DeckEffects {
    fn default() -> Self {
        Self::real()
    }
}

/// Settings of the simulated pen.
#[derive(Debug, Clone)]
pub struct SimConfig {
    /// Stations sweeping the volume (their calibration, when present, distorts the angles).
    pub stations: StationSet,
    /// The pen.
    pub profile: PenProfile,
    /// Standard deviation of the angle noise (rad).
    pub angle_noise_rad: f64,
    /// Probability that a sensor is occluded for one turn or cycle.
    pub occlusion: f64,
    /// Byte faults.
    pub faults: Faults,
    /// What the deck's FPGA does to LH2 frames (real rates by default).
    pub deck: DeckEffects,
    /// Seed of the noise generator.
    pub seed: u64,
}

impl SimConfig {
    /// A clean configuration: no noise, occlusion or faults, a real deck's frames.
    pub fn clean(stations: StationSet, profile: PenProfile) -> Self {
        Self {
            stations,
            profile,
            angle_noise_rad: 0.0,
            occlusion: 0.0,
            faults: Faults::default(),
            deck: DeckEffects::real(),
            seed: 1,
        }
    }
}

/// What the simulator has emitted so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SimCounters {
    /// Bytes written (after faults).
    pub bytes: u64,
    /// Pulse frames encoded (before faults).
    pub frames: u64,
    /// Bytes dropped by fault injection.
    pub dropped_bytes: u64,
    /// Bytes with a flipped bit.
    pub flipped_bytes: u64,
}

/// Per-station state of the simulation.
#[derive(Debug, Clone)]
struct SimStation {
    station: Station,
    /// LFSR tables for slow bit 0 and 1 (LH2).
    tables: [Option<LfsrTable>; 2],
    ootx_bits: Vec<bool>,
    next_bit: usize,
    /// Out of the pen's sight ([`PenSimulator::set_station_hidden`]).
    hidden: bool,
}

impl SimStation {
    fn next_ootx_bit(&mut self) -> bool {
        if self.ootx_bits.is_empty() {
            return false;
        }
        let bit = self.ootx_bits[self.next_bit];
        self.next_bit = (self.next_bit + 1) % self.ootx_bits.len();
        bit
    }

    fn measured(&self, generation: Generation, p_in_station: [f64; 3]) -> Option<[f64; 2]> {
        self.station
            .calibration
            .unwrap_or_default()
            .measured(generation, p_in_station)
    }
}

/// The simulated pen's deck.
#[derive(Debug, Clone)]
pub struct PenSimulator {
    config: SimConfig,
    stations: Vec<SimStation>,
    next_station: usize,
    lh1_cycle: u64,
    lh1_start_ticks: Option<u64>,
    last_sync_ns: Option<u64>,
    rng: Rng,
    counters: SimCounters,
    scratch: Vec<u8>,
}

impl PenSimulator {
    /// A simulator; builds the stations' LFSR tables and OOTX bit streams.
    pub fn new(config: SimConfig) -> Self {
        let generation = config.stations.generation;
        let stations = config
            .stations
            .stations
            .iter()
            .map(|station| {
                let tables = core::array::from_fn(|slow| {
                    let poly = polynomial(station.channel(), slow as u8)?;
                    let len = period_6mhz(station.channel())?.ceil() as u32;
                    (generation == Generation::Lh2).then(|| LfsrTable::new(poly, len))
                });
                let calibration = station.calibration.unwrap_or(StationCalibration {
                    uid: 0x5100_0000 + u32::from(station.id),
                    ..Default::default()
                });
                let info =
                    BaseStationInfo::for_calibration(&calibration, generation == Generation::Lh2);
                let mut ootx_bits = encode_frame(&info.to_bytes());
                // A few idle zeros between frames, as stations send padding.
                ootx_bits.splice(0..0, [false; 4]);
                SimStation {
                    station: station.clone(),
                    tables,
                    ootx_bits,
                    next_bit: 0,
                    hidden: false,
                }
            })
            .collect();
        let rng = Rng::new(config.seed);
        Self {
            config,
            stations,
            next_station: 0,
            lh1_cycle: 0,
            lh1_start_ticks: None,
            last_sync_ns: None,
            rng,
            counters: SimCounters::default(),
            scratch: Vec::with_capacity(4096),
        }
    }

    /// Counters so far.
    pub fn counters(&self) -> SimCounters {
        self.counters
    }

    /// Changes the byte faults from the next call on (for fault bursts in soak tests).
    pub fn set_faults(&mut self, faults: Faults) {
        self.config.faults = faults;
    }

    /// Appends `count` sweeps at `rate_hz` with the pen at `tracker_from_pen_at(t_s)`, `t_s`
    /// seconds after the first, which is at device time 0.1 s ([`PenSimulator::emit_moving`]:
    /// each LH2 hit sees the pen where it is at that hit's light time).
    pub fn emit_path(
        &mut self,
        rate_hz: f64,
        count: u64,
        tracker_from_pen_at: impl Fn(f64) -> Pose,
        out: &mut Vec<u8>,
    ) {
        const START_NS: u64 = 100_000_000;
        let period_ns = 1e9 / rate_hz;
        let pose_at = |t_ns: u64| tracker_from_pen_at((t_ns as f64 - START_NS as f64) / 1e9);
        for i in 0..count {
            let t_ns = START_NS + (i as f64 * period_ns) as u64;
            self.emit_moving(t_ns, &pose_at, out);
        }
    }

    /// Appends one LH2 rotor turn or one LH1 cycle, whichever the stations are, with the pen
    /// held at `tracker_from_pen`.
    pub fn emit(&mut self, t_ns: u64, tracker_from_pen: &Pose, out: &mut Vec<u8>) -> usize {
        match self.config.stations.generation {
            Generation::Lh2 => self.emit_turn(t_ns, tracker_from_pen, out),
            Generation::Lh1 => self.emit_lh1_cycle(t_ns, tracker_from_pen, out),
        }
    }

    /// Appends one LH2 rotor turn or one LH1 cycle ending at `t_ns`, with the pen at
    /// `tracker_from_pen_at(t)` for device time `t` (ns). LH2: every hit of the turn is
    /// timed and angled where the pen is when that plane's light reaches that sensor (the
    /// two planes ~7 ms apart), as a real moving pen is seen; which sensors face the
    /// station is decided at `t_ns`. LH1: the whole cycle sees the pen at `t_ns`.
    pub fn emit_moving(
        &mut self,
        t_ns: u64,
        tracker_from_pen_at: &impl Fn(u64) -> Pose,
        out: &mut Vec<u8>,
    ) -> usize {
        match self.config.stations.generation {
            Generation::Lh2 => {
                let at_end = tracker_from_pen_at(t_ns);
                self.emit_turn_at(t_ns, &at_end, Some(tracker_from_pen_at), out)
            }
            Generation::Lh1 => self.emit_lh1_cycle(t_ns, &tracker_from_pen_at(t_ns), out),
        }
    }

    /// Takes station `index` (in the stations file's order) out of sight, or back: its
    /// turns still come, with no sensor hit, as when a hand shades it.
    pub fn set_station_hidden(&mut self, index: usize, hidden: bool) {
        if let Some(station) = self.stations.get_mut(index) {
            station.hidden = hidden;
        }
    }

    fn sync_if_due(&mut self, t_ns: u64) {
        if self
            .last_sync_ns
            .is_none_or(|last| t_ns >= last + SYNC_INTERVAL_NS)
        {
            self.scratch.extend_from_slice(&SYNC_FRAME);
            self.last_sync_ns = Some(t_ns);
        }
    }

    /// Whether a sensor faces the station and is not occluded this time.
    fn visible(
        &mut self,
        index: usize,
        sensor: usize,
        tracker_from_pen: &Pose,
    ) -> Option<[f64; 3]> {
        let station = &self.stations[index].station;
        let p_in_tracker = tracker_from_pen * self.config.profile.sensors_in_pen[sensor];
        let normal_in_tracker =
            tracker_from_pen.rotation * self.config.profile.normals_in_pen[sensor];
        let station_in_tracker = Point3::from(station.tracker_from_station.translation.vector);
        if normal_in_tracker.dot(&(station_in_tracker - p_in_tracker)) <= 0.0 {
            return None;
        }
        if self.config.occlusion > 0.0 && self.rng.unit() < self.config.occlusion {
            return None;
        }
        let p = station
            .tracker_from_station
            .inverse_transform_point(&p_in_tracker);
        Some([p.x, p.y, p.z])
    }

    fn noise(&mut self) -> f64 {
        if self.config.angle_noise_rad == 0.0 {
            0.0
        } else {
            self.config.angle_noise_rad * self.rng.gaussian()
        }
    }

    /// Appends to `out` the bytes of one rotor turn of the next LH2 station at time `t_ns`
    /// (ns; the deck clock is `t_ns` at 24 MHz) with the pen at `tracker_from_pen`.
    /// Returns the number of pulse frames encoded.
    pub fn emit_turn(&mut self, t_ns: u64, tracker_from_pen: &Pose, out: &mut Vec<u8>) -> usize {
        self.emit_turn_at::<fn(u64) -> Pose>(t_ns, tracker_from_pen, None, out)
    }

    /// [`PenSimulator::emit_turn`] with the pen at `tracker_from_pen` at `t_ns` (which
    /// sensors face the station) and, for a moving pen, at `tracker_from_pen_at(t)` at device
    /// time `t` (ns): each hit's angle and timestamp are then where the pen is at that hit's
    /// light time (two fixed-point steps: the time depends on the angle by microseconds per
    /// mrad).
    fn emit_turn_at<F: Fn(u64) -> Pose>(
        &mut self,
        t_ns: u64,
        tracker_from_pen: &Pose,
        tracker_from_pen_at: Option<&F>,
        out: &mut Vec<u8>,
    ) -> usize {
        self.scratch.clear();
        self.sync_if_due(t_ns);
        if self.stations.is_empty() {
            return self.flush(out, 0);
        }
        let index = self.next_station % self.stations.len();
        self.next_station = (index + 1) % self.stations.len();
        let channel = self.stations[index].station.channel();
        let Some(period) = period_6mhz(channel) else {
            return self.flush(out, 0);
        };
        let slow_bit = u8::from(self.stations[index].next_ootx_bit());
        // Per sensor and plane: the exact measured angle and the noise drawn for it.
        let mut angles = [[None; 2]; MAX_SENSORS];
        let sensors = self.config.profile.sensors_in_pen.len().min(MAX_SENSORS);
        let hidden = self.stations[index].hidden;
        for (sensor, slot) in angles.iter_mut().enumerate().take(sensors) {
            let Some(p) = self.visible(index, sensor, tracker_from_pen) else {
                continue;
            };
            let Some(measured) = self.stations[index].measured(Generation::Lh2, p) else {
                continue;
            };
            if hidden {
                continue;
            }
            for (plane, theta) in measured.into_iter().enumerate() {
                slot[plane] = Some((theta, self.noise()));
            }
        }
        // The turn ends at the call's time: its rotor started four ticks per offset tick
        // before its latest hit (plus the one tick of timestamp jitter added below).
        // The whole offset tick the deck reports for a noisy angle, if the plane can be at it.
        let reported = |plane: usize, angle: Option<(f64, f64)>| {
            let (theta, noise) = angle?;
            let offset = offset_of_plane_angle(theta + noise, period, plane).round();
            (offset >= 1.0 && offset < period).then_some(offset as u32)
        };
        let latest_offset = angles
            .iter()
            .flat_map(|slot| slot.iter().enumerate())
            .filter_map(|(plane, angle)| reported(plane, *angle))
            .max()
            .unwrap_or(0);
        let end_ticks = t_ns * 3 / 125;
        let start_ticks =
            end_ticks.saturating_sub(TICKS_PER_OFFSET_TICK * u64::from(latest_offset) + 1);
        // A moving pen: each hit where the pen is at its own light time.
        if let Some(pose_at) = tracker_from_pen_at {
            for _ in 0..2 {
                for (sensor, slot) in angles.iter_mut().enumerate().take(sensors) {
                    for (plane, angle) in slot.iter_mut().enumerate() {
                        let Some((theta, noise)) = *angle else {
                            continue;
                        };
                        let offset = offset_of_plane_angle(theta, period, plane);
                        let light_ticks =
                            start_ticks as f64 + TICKS_PER_OFFSET_TICK as f64 * offset;
                        let pose = pose_at((light_ticks * 125.0 / 3.0) as u64);
                        let p_in_tracker = pose * self.config.profile.sensors_in_pen[sensor];
                        let p = self.stations[index]
                            .station
                            .tracker_from_station
                            .inverse_transform_point(&p_in_tracker);
                        *angle = self.stations[index]
                            .measured(Generation::Lh2, [p.x, p.y, p.z])
                            .map(|m| (m[plane], noise));
                    }
                }
            }
        }
        let offsets = angles.map(|slot| [0, 1].map(|plane| reported(plane, slot[plane])));
        let mut frames = 0;
        for plane in 0..2 {
            let mut block = [None; MAX_SENSORS];
            for (slot, sensor_offsets) in block.iter_mut().zip(&offsets) {
                let Some(offset) = sensor_offsets[plane] else {
                    continue;
                };
                // The FPGA's timestamp and offset clocks are not the same edge: ±1 tick.
                let jitter = self.rng.next_u64() % 3;
                let t = start_ticks + TICKS_PER_OFFSET_TICK * u64::from(offset) + jitter;
                *slot = Some((t, offset));
            }
            frames += self.emit_block(channel, slow_bit, index, &block);
        }
        self.flush(out, frames)
    }

    /// Encodes one block, `(timestamp, offset)` per sensor, into the scratch bytes in
    /// timestamp order, with the deck effects; returns the frames encoded.
    fn emit_block(
        &mut self,
        channel: u8,
        slow_bit: u8,
        index: usize,
        block: &[Option<(u64, u32)>; MAX_SENSORS],
    ) -> usize {
        let mut order: [usize; MAX_SENSORS] = core::array::from_fn(|i| i);
        order.sort_unstable_by_key(|&i| block[i].map_or(u64::MAX, |(t, _)| t));
        let count = block.iter().flatten().count();
        let deck = self.config.deck;
        for i in 0..count.saturating_sub(1) {
            let (Some((t0, _)), Some((t1, _))) = (block[order[i]], block[order[i + 1]]) else {
                continue;
            };
            if t1 - t0 <= MAX_DISORDER_TICKS && self.rng.unit() < deck.disorder {
                order.swap(i, i + 1);
            }
        }
        let mut offset_sent = false;
        for (position, &sensor) in order.iter().take(count).enumerate() {
            let Some((t, offset)) = block[sensor] else {
                continue;
            };
            let without_channel = if position == 0 {
                deck.first_without_channel
            } else {
                deck.later_without_channel
            };
            let has_channel = self.rng.unit() >= without_channel;
            let sends_offset =
                has_channel && (!offset_sent || self.rng.unit() < deck.later_with_offset);
            let (n_poly, beam_word) = if has_channel {
                let table = self.stations[index].tables[slow_bit as usize].as_ref();
                let beam_word = table.and_then(|t| t.state_after(offset)).unwrap_or(0);
                (2 * (channel - 1) + slow_bit, beam_word)
            } else {
                (NO_CHANNEL_NPOLY, 0)
            };
            let frame = PulseFrame {
                sensor: sensor as u8,
                n_poly,
                width: PULSE_WIDTH,
                offset: if sends_offset { offset } else { 0 },
                beam_word,
                timestamp: (t & 0xFF_FFFF) as u32,
            };
            offset_sent |= sends_offset;
            self.scratch.extend_from_slice(&frame.encode());
        }
        count
    }

    /// Appends one LH1 cycle (8.33 ms of device time; the call rate should be 120 Hz).
    /// The device clock advances by exactly one cycle per call from the first call's `t_ns`.
    pub fn emit_lh1_cycle(
        &mut self,
        t_ns: u64,
        tracker_from_pen: &Pose,
        out: &mut Vec<u8>,
    ) -> usize {
        self.scratch.clear();
        self.sync_if_due(t_ns);
        let start = *self.lh1_start_ticks.get_or_insert(t_ns * 3 / 125);
        let cycle = self.lh1_cycle;
        self.lh1_cycle += 1;
        let station_count = self.stations.len().min(2);
        if station_count == 0 {
            return self.flush(out, 0);
        }
        let flash_ticks = start + cycle * CYCLE_TICKS;
        let axis = (cycle % 2) as u8;
        let active = ((cycle / 2) % station_count as u64) as usize;
        let sensors = self.config.profile.sensors_in_pen.len().min(MAX_SENSORS);
        let mut frames = 0;
        let mut visible = [None; MAX_SENSORS];
        for (sensor, slot) in visible.iter_mut().enumerate().take(sensors) {
            *slot = self.visible(active, sensor, tracker_from_pen);
        }
        for s in 0..station_count {
            let data = u8::from(self.stations[s].next_ootx_bit());
            let skip = u8::from(s != active);
            let width = sync_width(skip << 2 | data << 1 | axis);
            let t = flash_ticks + s as u64 * SLAVE_DELAY_TICKS;
            for sensor in 0..sensors {
                let frame = PulseFrame {
                    sensor: sensor as u8,
                    n_poly: LH1_NPOLY,
                    width,
                    offset: 0,
                    beam_word: 0,
                    timestamp: ((t + sensor as u64) & 0xFF_FFFF) as u32,
                };
                self.scratch.extend_from_slice(&frame.encode());
                frames += 1;
            }
        }
        let active_flash = flash_ticks + active as u64 * SLAVE_DELAY_TICKS;
        let mut hits = [None; MAX_SENSORS];
        for (sensor, p) in visible.iter().enumerate() {
            let Some(p) = p else { continue };
            let Some(measured) = self.stations[active].measured(Generation::Lh1, *p) else {
                continue;
            };
            let angle = measured[axis as usize] + self.noise();
            let delay = hit_delay_ticks(angle, ROTOR_TICKS as f64).round();
            if delay > (SLAVE_DELAY_TICKS * 5 / 4) as f64
                && delay < (CYCLE_TICKS - SLAVE_DELAY_TICKS) as f64
            {
                hits[sensor] = Some(active_flash + delay as u64);
            }
        }
        let mut order: [usize; MAX_SENSORS] = core::array::from_fn(|i| i);
        order.sort_by_key(|&i| hits[i].unwrap_or(u64::MAX));
        for sensor in order {
            let Some(t) = hits[sensor] else { continue };
            let frame = PulseFrame {
                sensor: sensor as u8,
                n_poly: LH1_NPOLY,
                width: PULSE_WIDTH,
                offset: 0,
                beam_word: 0,
                timestamp: (t & 0xFF_FFFF) as u32,
            };
            self.scratch.extend_from_slice(&frame.encode());
            frames += 1;
        }
        self.flush(out, frames)
    }

    /// Applies byte faults to the scratch bytes and appends them to `out`.
    fn flush(&mut self, out: &mut Vec<u8>, frames: usize) -> usize {
        self.counters.frames += frames as u64;
        let faults = self.config.faults;
        if faults.drop_byte == 0.0 && faults.flip_byte == 0.0 {
            out.extend_from_slice(&self.scratch);
            self.counters.bytes += self.scratch.len() as u64;
            return frames;
        }
        for i in 0..self.scratch.len() {
            let mut byte = self.scratch[i];
            if self.rng.unit() < faults.drop_byte {
                self.counters.dropped_bytes += 1;
                continue;
            }
            if self.rng.unit() < faults.flip_byte {
                byte ^= 1 << (self.rng.next_u64() % 8);
                self.counters.flipped_bytes += 1;
            }
            out.push(byte);
            self.counters.bytes += 1;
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

/// A pen swung about its resting tip, as for a pivot calibration: the pen leans by a cone
/// angle and the lean direction goes round while the pen also twists about its axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PivotPath {
    /// The divot the tip rests in (m, tracker frame).
    pub pivot_in_tracker: Point3<f64>,
    /// Mean lean of the pen from vertical (rad).
    pub lean_rad: f64,
    /// Amplitude of the lean's variation about its mean (rad): an operator does not hold
    /// one angle.
    pub lean_variation_rad: f64,
    /// Frequency of that variation (Hz).
    pub lean_variation_hz: f64,
    /// Turns of the lean direction per second (Hz).
    pub circle_hz: f64,
    /// Twist rate about the pen's own axis (rad/s).
    pub twist_rad_s: f64,
}

impl PivotPath {
    /// A pivot about `pivot_in_tracker` as an operator swings it: a 22° lean that varies by
    /// ±10° at 0.13 Hz, going round at 0.25 Hz while the pen twists at 0.7 rad/s.
    pub fn operator(pivot_in_tracker: Point3<f64>) -> Self {
        Self {
            pivot_in_tracker,
            lean_rad: 22f64.to_radians(),
            lean_variation_rad: 10f64.to_radians(),
            lean_variation_hz: 0.13,
            circle_hz: 0.25,
            twist_rad_s: 0.7,
        }
    }

    /// The pen pose at `t_s` seconds for a pen whose tip is at `tip_in_pen`: the tip stays at
    /// the pivot.
    pub fn tracker_from_pen(&self, t_s: f64, tip_in_pen: &Point3<f64>) -> Pose {
        let direction = core::f64::consts::TAU * self.circle_hz * t_s;
        let lean_axis = Vector3::new(-direction.sin(), direction.cos(), 0.0);
        let lean = self.lean_rad
            + self.lean_variation_rad
                * (core::f64::consts::TAU * self.lean_variation_hz * t_s).sin();
        let rotation = UnitQuaternion::from_scaled_axis(lean_axis * lean)
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.twist_rad_s * t_s);
        Pose::from_parts(
            (self.pivot_in_tracker.coords - rotation * tip_in_pen.coords).into(),
            rotation,
        )
    }
}
