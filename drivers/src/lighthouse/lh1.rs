//! Lighthouse 1: sync flashes classified by width, two stations told apart by timing, and
//! laser hit times turned into sweep angles (Crazyflie convention).
//!
//! Timing, in ticks of the deck's 24 MHz clock: a cycle lasts 200 000 ticks (8.33 ms). The
//! master station (id 0) flashes at the cycle start, the slave (id 1) about 10 000 ticks
//! later. A flash lasts `1500 + 250·k` ticks where `k = skip·4 + data·2 + axis`: `axis`
//! says which rotor sweeps next, `data` is the station's OOTX bit, and `skip` says the
//! station does not sweep this cycle. The sweeping rotor turns once per 400 000 ticks and
//! crosses angle 0 a quarter turn after its station's flash, so
//! `angle = (t_hit − t_flash − T/4)·2π/T` with T the measured rotor period.

use crate::lighthouse::lh2::MAX_SENSORS;
use crate::lighthouse::uart::PulseFrame;
use core::f64::consts::TAU;

/// Length of one LH1 cycle (24 MHz ticks).
pub(crate) const CYCLE_TICKS: u64 = 200_000;

/// Nominal rotor period (24 MHz ticks, 60 Hz).
pub(crate) const ROTOR_TICKS: u64 = 400_000;

/// Pulses narrower than this are laser sweeps (24 MHz ticks, 21 µs).
pub(crate) const SWEEP_MAX_WIDTH: u16 = 512;

/// Nominal width of the sync flash of class `k` (24 MHz ticks).
pub(crate) fn sync_width(k: u8) -> u16 {
    1500 + 250 * u16::from(k)
}

/// The class `k` (0..=7) of a sync flash of `width` ticks, `None` if it is not one.
pub(crate) fn sync_class(width: u16) -> Option<u8> {
    // Bins of 250 ticks centred on the nominal widths; below class 0's bin down to 1125.
    (1125..3375)
        .contains(&width)
        .then(|| ((width - 1125) / 250).saturating_sub(1) as u8)
}

/// Nominal delay of the slave station's flash after the master's (24 MHz ticks).
pub(crate) const SLAVE_DELAY_TICKS: u64 = 10_000;

/// Sync flashes of one flash seen by several sensors lie within this many ticks.
const SAME_FLASH_TICKS: u64 = 100;

/// One rotor sweep of one station as seen by the pen's sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lh1Sweep {
    /// Station id (0 master, 1 slave).
    pub station: u8,
    /// Rotor: 0 horizontal (first sweep), 1 vertical (second sweep).
    pub axis: u8,
    /// Unwrapped timestamp of the last hit (24 MHz ticks).
    pub t_last_ticks: u64,
    /// Measured sweep angle per sensor (rad).
    pub angles: [Option<f64>; MAX_SENSORS],
}

/// What one frame produced.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Lh1Output {
    /// A sweep that ended with this frame (the previous cycle's).
    pub sweep: Option<Lh1Sweep>,
    /// An OOTX bit of a station: (station, bit).
    pub ootx_bit: Option<(u8, bool)>,
}

/// Counters of the LH1 decoder.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Lh1Counters {
    /// Sync flashes (one per flash, whatever the number of sensors that saw it).
    pub syncs: u64,
    /// Sweeps delivered.
    pub sweeps: u64,
    /// Pulses neither sweep nor sync.
    pub bad_widths: u64,
    /// Hits outside the sweep window or repeated in a cycle.
    pub stray_hits: u64,
}

/// Streaming LH1 decoder.
#[derive(Debug, Clone, Default)]
pub(crate) struct Lh1Decoder {
    last_flash: Option<(u64, u8)>,
    cycle_start: Option<u64>,
    /// (station, axis, flash time) of the station sweeping this cycle.
    active: Option<(u8, u8, u64)>,
    hits: [Option<u64>; MAX_SENSORS],
    repeated: u32,
    last_axis_flash: [[Option<u64>; 2]; 2],
    period: [[u64; 2]; 2],
    counters: Lh1Counters,
}

impl Lh1Decoder {
    /// A decoder that locks onto the next master flash.
    pub(crate) fn new() -> Self {
        Self {
            period: [[ROTOR_TICKS; 2]; 2],
            ..Self::default()
        }
    }

    /// Counters so far.
    pub(crate) fn counters(&self) -> Lh1Counters {
        self.counters
    }

    /// Adds one frame with its unwrapped timestamp.
    pub(crate) fn push(&mut self, frame: &PulseFrame, t_ticks: u64) -> Lh1Output {
        let mut out = Lh1Output::default();
        if frame.width < SWEEP_MAX_WIDTH {
            self.hit(frame.sensor as usize, t_ticks);
            return out;
        }
        let Some(k) = sync_class(frame.width) else {
            self.counters.bad_widths += 1;
            return out;
        };
        if self
            .last_flash
            .is_some_and(|(t, _)| t_ticks.saturating_sub(t) < SAME_FLASH_TICKS)
        {
            return out;
        }
        self.counters.syncs += 1;
        let after_master = self.last_flash.is_some_and(|(t, station)| {
            let d = t_ticks.saturating_sub(t);
            station == 0 && (SLAVE_DELAY_TICKS * 3 / 4..SLAVE_DELAY_TICKS * 5 / 4).contains(&d)
        });
        let station = u8::from(after_master);
        if station == 0 {
            out.sweep = self.close_cycle();
            self.cycle_start = Some(t_ticks);
        }
        self.last_flash = Some((t_ticks, station));
        let axis = k & 1;
        let s = station as usize;
        if let Some(previous) = self.last_axis_flash[s][axis as usize] {
            let period = t_ticks - previous;
            if (ROTOR_TICKS * 98 / 100..ROTOR_TICKS * 102 / 100).contains(&period) {
                self.period[s][axis as usize] = period;
            }
        }
        self.last_axis_flash[s][axis as usize] = Some(t_ticks);
        if k & 4 == 0 {
            self.active = Some((station, axis, t_ticks));
        }
        out.ootx_bit = Some((station, k & 2 != 0));
        out
    }

    fn hit(&mut self, sensor: usize, t_ticks: u64) {
        let Some((_, _, flash)) = self.active else {
            return;
        };
        let d = t_ticks.saturating_sub(flash);
        if sensor >= MAX_SENSORS || !(SLAVE_DELAY_TICKS * 5 / 4..CYCLE_TICKS).contains(&d) {
            self.counters.stray_hits += 1;
            return;
        }
        if self.hits[sensor].is_some() {
            self.repeated |= 1 << sensor;
            self.counters.stray_hits += 1;
        }
        self.hits[sensor] = Some(t_ticks);
    }

    fn close_cycle(&mut self) -> Option<Lh1Sweep> {
        let (station, axis, flash) = self.active.take()?;
        let period = self.period[station as usize][axis as usize] as f64;
        let mut sweep = Lh1Sweep {
            station,
            axis,
            t_last_ticks: flash,
            angles: [None; MAX_SENSORS],
        };
        let mut any = false;
        for (sensor, hit) in self.hits.iter().enumerate() {
            let Some(t) = hit else { continue };
            if self.repeated & (1 << sensor) != 0 {
                continue;
            }
            sweep.angles[sensor] = Some(((t - flash) as f64 - period / 4.0) * TAU / period);
            sweep.t_last_ticks = sweep.t_last_ticks.max(*t);
            any = true;
        }
        self.hits = [None; MAX_SENSORS];
        self.repeated = 0;
        if any {
            self.counters.sweeps += 1;
            Some(sweep)
        } else {
            None
        }
    }
}

/// Offset of a hit after its station's flash for a sweep angle (24 MHz ticks).
pub(crate) fn hit_delay_ticks(angle_rad: f64, period_ticks: f64) -> f64 {
    period_ticks / 4.0 + angle_rad * period_ticks / TAU
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pulse(sensor: u8, width: u16, t: u64) -> PulseFrame {
        PulseFrame {
            sensor,
            n_poly: 0x3F,
            width,
            offset: 0,
            beam_word: 0,
            timestamp: (t & 0xFF_FFFF) as u32,
        }
    }

    #[test]
    fn widths_classify() {
        for k in 0..8 {
            assert_eq!(sync_class(sync_width(k)), Some(k));
            assert_eq!(sync_class(sync_width(k) + 100), Some(k));
            assert_eq!(sync_class(sync_width(k) - 120), Some(k));
        }
        assert_eq!(sync_class(600), None);
        assert_eq!(sync_class(4000), None);
    }

    #[test]
    fn two_stations_sweeps_and_ootx_bits() {
        let mut d = Lh1Decoder::new();
        // Cycle 0: master sweeps axis 0 (k = 0 | data 1 → 2); slave skips (k = 4 | axis 0).
        let t0 = 1_000_000u64;
        let mut outs = Vec::new();
        for s in 0..2 {
            outs.push(d.push(
                &pulse(s, sync_width(2), t0 + u64::from(s)),
                t0 + u64::from(s),
            ));
        }
        outs.push(d.push(&pulse(0, sync_width(4), t0 + 10_000), t0 + 10_000));
        let angle = 0.3f64;
        let t_hit = t0 + hit_delay_ticks(angle, 400_000.0).round() as u64;
        outs.push(d.push(&pulse(1, 60, t_hit), t_hit));
        // Next master flash closes the cycle.
        let t1 = t0 + CYCLE_TICKS;
        let closing = d.push(&pulse(0, sync_width(1), t1), t1);
        let sweep = closing.sweep.unwrap();
        assert_eq!((sweep.station, sweep.axis), (0, 0));
        assert!((sweep.angles[1].unwrap() - angle).abs() < TAU / 400_000.0);
        assert_eq!(sweep.angles[0], None);
        let bits: Vec<_> = outs
            .iter()
            .chain([&closing])
            .filter_map(|o| o.ootx_bit)
            .collect();
        assert_eq!(bits, vec![(0, true), (1, false), (0, false)]);
        assert_eq!(d.counters().syncs, 3);
    }
}
