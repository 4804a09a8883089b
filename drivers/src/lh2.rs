//! Lighthouse 2: sync offsets → plane angles → azimuth/elevation, and the grouping of deck
//! frames into one sweep (rotor turn) per station.
//!
//! Angles follow the Crazyflie convention (DESIGN §4). In the station frame (x forward out
//! of the station, y left, z up) a point `(x, y, z)` has azimuth `atan2(y, x)` and LH1-style
//! elevation `atan2(z, x)`; the two slanted light planes (tilt ∓30°, 120° apart on the
//! rotor) cross it at plane angles θ1, θ2 with
//! `θ = 2π·offset/T − π ± π/3` and `offset` in 6 MHz ticks.

use crate::lfsr::{polynomial, LfsrTable};
use crate::uart::PulseFrame;
use core::f64::consts::{FRAC_PI_3, FRAC_PI_6, PI, TAU};

/// Rotor periods of LH2 channels 1..=16 in 48 MHz ticks (base-station spec, DESIGN §4).
pub const ROTOR_PERIODS_48MHZ: [u32; 16] = [
    959_000, 957_000, 953_000, 949_000, 947_000, 943_000, 941_000, 939_000, 937_000, 929_000,
    919_000, 911_000, 907_000, 901_000, 893_000, 887_000,
];

/// Number of LH2 channels.
pub const CHANNELS: usize = 16;

/// Number of photodiodes a deck frame can address (2-bit sensor id).
pub const MAX_SENSORS: usize = 4;

/// Rotor period of `channel` (1..=16) in 6 MHz ticks, the unit of the sync offset.
pub fn period_6mhz(channel: u8) -> Option<f64> {
    let index = (channel as usize).checked_sub(1)?;
    ROTOR_PERIODS_48MHZ.get(index).map(|&p| f64::from(p) / 8.0)
}

/// Which of the two light planes produced a hit: the first plane's offsets lie in the first
/// half of the rotor period.
pub fn plane_of_offset(offset: u32, period_6mhz: f64) -> usize {
    usize::from(f64::from(offset) >= period_6mhz / 2.0)
}

/// Plane angle (rad) of an offset on plane 0 or 1 (DESIGN §4).
pub fn plane_angle(offset: f64, period_6mhz: f64, plane: usize) -> f64 {
    let base = TAU * offset / period_6mhz - PI;
    if plane == 0 {
        base + FRAC_PI_3
    } else {
        base - FRAC_PI_3
    }
}

/// Offset (6 MHz ticks, fractional) at which plane 0 or 1 sweeps plane angle `theta_rad`.
pub fn offset_of_plane_angle(theta_rad: f64, period_6mhz: f64, plane: usize) -> f64 {
    let base = if plane == 0 {
        theta_rad - FRAC_PI_3
    } else {
        theta_rad + FRAC_PI_3
    };
    (base + PI) * period_6mhz / TAU
}

/// LH1-style (azimuth, elevation) in rad from the two plane angles.
pub fn azimuth_elevation(theta1: f64, theta2: f64) -> (f64, f64) {
    let azimuth = 0.5 * (theta1 + theta2);
    let elevation = (theta2 - theta1)
        .sin()
        .atan2(FRAC_PI_6.tan() * (theta1.cos() + theta2.cos()));
    (azimuth, elevation)
}

/// Ideal plane angles (θ1, θ2) in rad of a point in the station frame (m), no calibration.
/// `None` when the point is behind the station.
pub fn ideal_plane_angles(p_in_station: [f64; 3]) -> Option<(f64, f64)> {
    let [x, y, z] = p_in_station;
    if x <= 0.0 {
        return None;
    }
    let azimuth = y.atan2(x);
    let r = x.hypot(y);
    let s = (z * FRAC_PI_6.tan() / r).clamp(-1.0, 1.0).asin();
    Some((azimuth - s, azimuth + s))
}

/// Unit direction, in the station frame, of the ray through azimuth and elevation.
pub fn ray_in_station(azimuth: f64, elevation: f64) -> [f64; 3] {
    let (x, y, z) = (1.0, azimuth.tan(), elevation.tan());
    let n = (x * x + y * y + z * z).sqrt();
    [x / n, y / n, z / n]
}

/// The plane angles one sensor saw in one rotor turn of one station.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SensorAngles {
    /// θ1, θ2 (rad); valid where `has` is true.
    pub theta: [f64; 2],
    /// Which of the two planes were seen.
    pub has: [bool; 2],
}

impl SensorAngles {
    /// Whether both planes were seen.
    pub fn is_complete(&self) -> bool {
        self.has[0] && self.has[1]
    }
}

/// One rotor turn of one station as seen by the pen's sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationSweep {
    /// LH2 channel 1..=16; the station id is `channel − 1`.
    pub channel: u8,
    /// Unwrapped 24 MHz timestamp of the newest frame of the turn.
    pub t_last_ticks: u64,
    /// The OOTX slow bit the turn carried (nPoly & 1).
    pub slow_bit: u8,
    /// Per sensor.
    pub sensors: [SensorAngles; MAX_SENSORS],
}

impl StationSweep {
    fn empty(channel: u8) -> Self {
        Self {
            channel,
            t_last_ticks: 0,
            slow_bit: 0,
            sensors: [SensorAngles::default(); MAX_SENSORS],
        }
    }

    /// Bit mask of the sensors with both planes.
    pub fn complete_mask(&self) -> u32 {
        self.sensors
            .iter()
            .enumerate()
            .filter(|(_, s)| s.is_complete())
            .fold(0, |mask, (i, _)| mask | (1 << i))
    }
}

/// Counters of the sweep assembler.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SweepCounters {
    /// Sweeps delivered.
    pub sweeps: u64,
    /// Frames whose nPoly is not a valid LH2 polynomial.
    pub frames_invalid_poly: u64,
    /// Frames without a sync offset and no frame of the same turn to derive it from.
    pub frames_without_offset: u64,
    /// Frames whose offset was recovered from the beam word (LFSR inverse lookup).
    pub offsets_from_beam: u64,
    /// Frames whose beam word does not match their offset (corrupted; dropped).
    pub frames_bad_beam: u64,
    /// Frames that repeated a sensor/plane already seen in the current turn before it was
    /// complete (the turn was closed early).
    pub early_closed_turns: u64,
}

/// Groups frames into rotor turns per station.
///
/// A turn is delivered as soon as every sensor in `expected_sensors` has both planes (no
/// waiting for the next turn), or when a frame of the next turn arrives (a sensor/plane slot
/// already filled), or when it is older than one rotor period. This works both for real
/// streams, where a turn's hits are spread over the rotor period, and for simulated streams
/// that emit a turn as one burst.
#[derive(Debug, Clone)]
pub struct SweepAssembler {
    expected_sensors: u32,
    lfsr: LfsrBank,
    current: [StationSweep; CHANNELS],
    /// Unwrapped timestamp and offset of a frame of the current turn that had an offset.
    reference: [Option<(u64, u32)>; CHANNELS],
    first_ticks: [u64; CHANNELS],
    counters: SweepCounters,
}

impl SweepAssembler {
    /// An assembler for a pen whose sensors are the bits of `expected_sensors`.
    pub fn new(expected_sensors: u32) -> Self {
        Self {
            expected_sensors,
            lfsr: LfsrBank::default(),
            current: core::array::from_fn(|i| StationSweep::empty(i as u8 + 1)),
            reference: [None; CHANNELS],
            first_ticks: [0; CHANNELS],
            counters: SweepCounters::default(),
        }
    }

    /// Counters so far.
    pub fn counters(&self) -> SweepCounters {
        self.counters
    }

    /// Builds the LFSR tables of `channel` now (1 MB per slow bit) and stops building
    /// tables on demand: frames of channels never prepared are then used without beam-word
    /// checks or recovery, and nothing allocates on the hot path.
    pub fn prepare_channel(&mut self, channel: u8) {
        for slow_bit in 0..2 {
            self.lfsr.build(channel, slow_bit);
        }
        self.lfsr.fixed = true;
    }

    /// Adds one frame with its unwrapped 24 MHz timestamp; returns a turn when one ends.
    pub fn push(&mut self, frame: &PulseFrame, t_ticks: u64) -> Option<StationSweep> {
        let Some(channel) = frame.channel() else {
            self.counters.frames_invalid_poly += 1;
            return None;
        };
        let index = channel as usize - 1;
        let period = period_6mhz(channel)?;
        let mut delivered = None;
        let period_24mhz = (period * 4.0) as u64;
        if self.reference[index].is_some() && t_ticks > self.first_ticks[index] + period_24mhz {
            delivered = self.close(index);
        }
        let table = self.lfsr.table(channel, frame.slow_bit());
        if frame.offset != 0
            && table.is_some_and(|t| t.state_after(frame.offset) != Some(frame.beam_word))
        {
            self.counters.frames_bad_beam += 1;
            return delivered;
        }
        let offset = if frame.offset != 0 {
            frame.offset
        } else if let Some(o) = table
            .and_then(|t| t.steps_to(frame.beam_word))
            .filter(|&o| o > 0 && f64::from(o) < period)
        {
            self.counters.offsets_from_beam += 1;
            o
        } else if let Some((t_ref, offset_ref)) = self.reference[index] {
            // Same turn: 4 ticks of 24 MHz per 6 MHz offset tick.
            let derived = i64::from(offset_ref) + (t_ticks as i64 - t_ref as i64) / 4;
            match u32::try_from(derived) {
                Ok(o) if f64::from(o) < period => o,
                _ => {
                    self.counters.frames_without_offset += 1;
                    return delivered;
                }
            }
        } else {
            self.counters.frames_without_offset += 1;
            return delivered;
        };
        let plane = plane_of_offset(offset, period);
        let sensor = frame.sensor as usize;
        if self.current[index].sensors[sensor].has[plane] {
            self.counters.early_closed_turns += 1;
            delivered = delivered.or(self.close(index));
        }
        if self.reference[index].is_none() {
            self.reference[index] = Some((t_ticks, offset));
            self.first_ticks[index] = t_ticks;
        }
        let turn = &mut self.current[index];
        turn.sensors[sensor].theta[plane] = plane_angle(f64::from(offset), period, plane);
        turn.sensors[sensor].has[plane] = true;
        turn.t_last_ticks = t_ticks;
        turn.slow_bit = frame.slow_bit();
        if turn.complete_mask() & self.expected_sensors == self.expected_sensors {
            return delivered.or(self.close(index));
        }
        delivered
    }

    /// Ends the current turn of a channel; returns it if any sensor saw both planes.
    fn close(&mut self, index: usize) -> Option<StationSweep> {
        let turn = self.current[index];
        self.current[index] = StationSweep::empty(index as u8 + 1);
        self.reference[index] = None;
        if turn.complete_mask() == 0 {
            return None;
        }
        self.counters.sweeps += 1;
        Some(turn)
    }
}

/// LFSR tables of the 32 polynomials, built on first use (or by `prepare_channel`).
#[derive(Debug, Clone, Default)]
struct LfsrBank {
    tables: Vec<Option<LfsrTable>>,
    /// Build missing tables on first use (bring-up tools); off on hot paths, where a
    /// corrupted stream naming random channels must not allocate.
    fixed: bool,
}

impl LfsrBank {
    fn build(&mut self, channel: u8, slow_bit: u8) {
        let (Some(poly), Some(period)) = (polynomial(channel, slow_bit), period_6mhz(channel))
        else {
            return;
        };
        if self.tables.is_empty() {
            self.tables = vec![None; 2 * CHANNELS];
        }
        let slot = &mut self.tables[2 * (channel as usize - 1) + slow_bit as usize];
        if slot.is_none() {
            *slot = Some(LfsrTable::new(poly, period.ceil() as u32));
        }
    }

    fn table(&mut self, channel: u8, slow_bit: u8) -> Option<&LfsrTable> {
        polynomial(channel, slow_bit)?;
        if !self.fixed {
            self.build(channel, slow_bit);
        }
        self.tables
            .get(2 * (channel as usize - 1) + slow_bit as usize)?
            .as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn design_angle_vector() {
        let period = period_6mhz(1).unwrap();
        assert_eq!(period, 119_875.0);
        let t1 = plane_angle(28992.0, period, plane_of_offset(28992, period));
        let t2 = plane_angle(70714.0, period, plane_of_offset(70714, period));
        let (az, el) = azimuth_elevation(t1, t2);
        assert!(
            (az.to_degrees() - -30.285).abs() < 5e-4,
            "azimuth {}",
            az.to_degrees()
        );
        assert!(
            (el.to_degrees() - 5.295).abs() < 5e-4,
            "elevation {}",
            el.to_degrees()
        );
    }

    #[test]
    fn ideal_model_inverts_to_azimuth_elevation() {
        for p in [[2.0, 0.3, -0.4], [1.5, -0.9, 0.7], [3.0, 0.0, 0.0]] {
            let (t1, t2) = ideal_plane_angles(p).unwrap();
            let (az, el) = azimuth_elevation(t1, t2);
            assert!((az - p[1].atan2(p[0])).abs() < 1e-12);
            assert!((el - p[2].atan2(p[0])).abs() < 1e-12);
            for (plane, theta) in [(0, t1), (1, t2)] {
                let offset = offset_of_plane_angle(theta, 119_875.0, plane);
                assert_eq!(plane_of_offset(offset as u32, 119_875.0), plane);
                assert!((plane_angle(offset, 119_875.0, plane) - theta).abs() < 1e-12);
            }
        }
        assert_eq!(ideal_plane_angles([-1.0, 0.0, 0.0]), None);
    }

    fn frame(sensor: u8, offset: u32, timestamp: u32) -> PulseFrame {
        PulseFrame {
            sensor,
            n_poly: 2,
            width: 0x100,
            offset,
            beam_word: if offset == 0 {
                0
            } else {
                crate::lfsr::state_after(polynomial(2, 0).unwrap(), offset)
            },
            timestamp,
        }
    }

    #[test]
    fn offset_is_recovered_from_the_beam_word() {
        let mut assembler = SweepAssembler::new(0b1);
        let period = period_6mhz(2).unwrap();
        let (first, second) = (40_000u32, 80_000u32);
        assembler.push(&frame(0, first, 10), 10);
        let mut lost = frame(0, second, 20);
        lost.offset = 0; // the FPGA did not find it; only the beam word is there
        let turn = assembler.push(&lost, 20).unwrap();
        assert!(
            (turn.sensors[0].theta[1] - plane_angle(f64::from(second), period, 1)).abs() < 1e-12
        );
        assert_eq!(assembler.counters().offsets_from_beam, 1);
    }

    #[test]
    fn beam_word_mismatch_drops_the_frame() {
        let mut assembler = SweepAssembler::new(0b1);
        let mut bad = frame(0, 40_000, 10);
        bad.beam_word ^= 0x100;
        assert!(assembler.push(&bad, 10).is_none());
        assert_eq!(assembler.counters().frames_bad_beam, 1);
    }

    #[test]
    fn turn_is_delivered_when_all_sensors_have_both_planes() {
        let mut assembler = SweepAssembler::new(0b11);
        let period = period_6mhz(2).unwrap() as u32;
        assert!(assembler.push(&frame(0, period / 3, 100), 100).is_none());
        assert!(assembler
            .push(&frame(1, period / 3 + 5, 120), 120)
            .is_none());
        assert!(assembler
            .push(&frame(0, 2 * period / 3, 140), 140)
            .is_none());
        let turn = assembler
            .push(&frame(1, 2 * period / 3 + 5, 160), 160)
            .unwrap();
        assert_eq!(turn.channel, 2);
        assert_eq!(turn.complete_mask(), 0b11);
        assert_eq!(turn.t_last_ticks, 160);
    }

    #[test]
    fn missing_offset_is_derived_from_the_same_turn() {
        let mut assembler = SweepAssembler::new(0b1);
        let period = period_6mhz(2).unwrap() as u32;
        let first = period / 3;
        assembler.push(&frame(0, first, 1000), 1000);
        // Second plane 40000 offset ticks later = 160000 ticks of 24 MHz, offset not found.
        let turn = assembler.push(&frame(0, 0, 161_000), 161_000).unwrap();
        let expected = plane_angle(f64::from(first + 40_000), f64::from(period), 1);
        assert!((turn.sensors[0].theta[1] - expected).abs() < 1e-9);
    }

    #[test]
    fn repeated_slot_closes_the_turn_early() {
        let mut assembler = SweepAssembler::new(0b11);
        let period = period_6mhz(2).unwrap() as u32;
        assembler.push(&frame(0, period / 3, 0), 0);
        assembler.push(&frame(0, 2 * period / 3, 10), 10);
        let turn = assembler.push(&frame(0, period / 3, 20), 20).unwrap();
        assert_eq!(turn.complete_mask(), 0b1);
        assert_eq!(assembler.counters().early_closed_turns, 1);
    }
}
