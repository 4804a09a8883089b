//! Everything a deck stream carries, decoded: pulse frames, LH2 rotor turns, LH1 sweeps and
//! the stations' OOTX calibration broadcasts. Pure (no I/O, no clock), allocation-free once
//! the LFSR tables of the expected stations are built.

use crate::calibration::Generation;
use crate::clock::TimestampUnwrapper;
use crate::lh1::{Lh1Counters, Lh1Decoder, Lh1Sweep};
use crate::lh2::{StationSweep, SweepAssembler, SweepCounters, CHANNELS};
use crate::ootx::{BaseStationInfo, OotxDecoder, OotxError};
use crate::uart::{PulseFrame, UartCounters, UartDecoder};

/// One decoded item, in stream order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DecodedEvent {
    /// A pulse frame and its unwrapped timestamp (24 MHz ticks).
    Frame(PulseFrame, u64),
    /// A complete LH2 rotor turn (measured plane angles).
    Lh2(StationSweep),
    /// A complete LH1 sweep (measured sweep angles).
    Lh1(Lh1Sweep),
    /// A station's OOTX frame ended: the info block, or why it was rejected.
    Ootx {
        /// Station id.
        station: u8,
        /// The block or the error.
        result: Result<BaseStationInfo, OotxError>,
    },
}

/// Counters of every stage.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecoderCounters {
    /// Byte level.
    pub uart: UartCounters,
    /// LH2 turns.
    pub lh2: SweepCounters,
    /// LH1 sweeps.
    pub lh1: Lh1Counters,
    /// OOTX frames accepted.
    pub ootx_frames: u64,
    /// OOTX frames rejected (stuffing, length, CRC, block too short).
    pub ootx_errors: u64,
}

/// Decoder of a whole deck stream.
#[derive(Debug, Clone)]
pub struct LighthouseDecoder {
    uart: UartDecoder,
    unwrapper: TimestampUnwrapper,
    lh2: SweepAssembler,
    lh1: Lh1Decoder,
    ootx: [OotxDecoder; CHANNELS],
    ootx_frames: u64,
    ootx_errors: u64,
}

impl LighthouseDecoder {
    /// A decoder for a pen whose sensors are the bits of `expected_sensors`; builds the
    /// LFSR tables of `lh2_channels` now, and never allocates afterwards (frames of other
    /// channels are used without beam-word checks). With no channels it builds tables on
    /// first use, as a bring-up tool may.
    pub fn new(expected_sensors: u32, lh2_channels: &[u8]) -> Self {
        let mut lh2 = SweepAssembler::new(expected_sensors);
        for &channel in lh2_channels {
            lh2.prepare_channel(channel);
        }
        Self {
            uart: UartDecoder::new(),
            unwrapper: TimestampUnwrapper::new(),
            lh2,
            lh1: Lh1Decoder::new(),
            ootx: core::array::from_fn(|_| OotxDecoder::new()),
            ootx_frames: 0,
            ootx_errors: 0,
        }
    }

    /// Forgets the timestamp history after a gap in the stream longer than half a
    /// timestamp wrap (0.35 s), where the 24-bit deck clock can no longer be unwrapped.
    pub fn reset_time(&mut self) {
        self.unwrapper = TimestampUnwrapper::new();
    }

    /// Counters so far.
    pub fn counters(&self) -> DecoderCounters {
        DecoderCounters {
            uart: self.uart.counters(),
            lh2: self.lh2.counters(),
            lh1: self.lh1.counters(),
            ootx_frames: self.ootx_frames,
            ootx_errors: self.ootx_errors,
        }
    }

    /// Feeds bytes; calls `on_event` for everything they complete, in order.
    pub fn feed(&mut self, bytes: &[u8], mut on_event: impl FnMut(DecodedEvent)) {
        let Self {
            uart,
            unwrapper,
            lh2,
            lh1,
            ootx,
            ootx_frames,
            ootx_errors,
        } = self;
        let mut ootx_bit = |station: u8, bit: bool, on_event: &mut dyn FnMut(DecodedEvent)| {
            let Some(decoder) = ootx.get_mut(station as usize) else {
                return;
            };
            let Some(result) = decoder.push_bit(bit) else {
                return;
            };
            let result = result.and_then(|payload| {
                BaseStationInfo::parse(payload.as_slice())
                    .ok_or(OotxError::Length(payload.as_slice().len() as u16))
            });
            match result {
                Ok(_) => *ootx_frames += 1,
                Err(_) => *ootx_errors += 1,
            }
            on_event(DecodedEvent::Ootx { station, result });
        };
        for frame in uart.feed(bytes) {
            let t_ticks = unwrapper.unwrap(frame.timestamp);
            on_event(DecodedEvent::Frame(frame, t_ticks));
            match frame.channel() {
                Some(_) => {
                    if let Some(turn) = lh2.push(&frame, t_ticks) {
                        on_event(DecodedEvent::Lh2(turn));
                        ootx_bit(turn.channel - 1, turn.slow_bit == 1, &mut on_event);
                    }
                }
                None => {
                    let out = lh1.push(&frame, t_ticks);
                    if let Some(sweep) = out.sweep {
                        on_event(DecodedEvent::Lh1(sweep));
                    }
                    if let Some((station, bit)) = out.ootx_bit {
                        ootx_bit(station, bit, &mut on_event);
                    }
                }
            }
        }
    }
}

/// The generation a frame belongs to.
pub fn frame_generation(frame: &PulseFrame) -> Generation {
    if frame.has_valid_poly() {
        Generation::Lh2
    } else {
        Generation::Lh1
    }
}
