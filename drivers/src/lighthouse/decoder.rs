//! Everything a deck stream carries, decoded: pulse frames, LH2 rotor turns, LH1 sweeps and
//! the stations' OOTX calibration broadcasts. Pure (no I/O, no clock), allocation-free once
//! the LFSR tables of the expected stations are built.

use crate::lighthouse::calibration::Generation;
use crate::lighthouse::clock::TimestampUnwrapper;
use crate::lighthouse::lh1::{Lh1Counters, Lh1Decoder, Lh1Sweep};
use crate::lighthouse::lh2::{StationSweep, CHANNELS};
use crate::lighthouse::lh2_assembler::{AssemblerOutput, SweepAssembler, SweepCounters};
use crate::lighthouse::ootx::{BaseStationInfo, OotxDecoder, OotxError};
use crate::lighthouse::uart::{PulseFrame, UartCounters, UartDecoder};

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
    /// No frame was decoded for longer than [`FRAME_GAP_NS`] of receipt time (an unplug, a
    /// burst of damage), so the 24-bit deck clock could not be unwrapped across the gap: the
    /// frames after this event count their ticks from a new origin, and times before and
    /// after it are not comparable.
    TimeReset,
}

/// A gap in the receipt of decoded frames (ns) beyond which the deck clock is unwrapped
/// afresh: less than half a wrap of the 24-bit, 24 MHz timestamp (0.35 s).
pub const FRAME_GAP_NS: u64 = 300_000_000;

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
    ootx: OotxBank,
    /// The stations' generation: given, or (`None`) told by the first frame with an LH2
    /// channel.
    generation: Option<Generation>,
    /// Whether `generation` was given (the stream never changes it then).
    generation_fixed: bool,
    /// Receipt time (ns, host) of the bytes of the last decoded frame, when known.
    last_frame_receive_ns: Option<u64>,
}

impl LighthouseDecoder {
    /// A decoder for a pen whose sensors are the bits of `expected_sensors`, for stations
    /// of `generation` (`None`: LH2 from the first frame with a channel on, LH1 until
    /// then); builds the LFSR tables of `lh2_channels` now, and never allocates afterwards
    /// (frames of other channels are used without beam-word checks). With no channels it
    /// builds tables on first use, as a bring-up tool may.
    ///
    /// A frame without a channel is, in an LH2 system, an LH2 frame whose polynomial the
    /// FPGA did not identify (see `lighthouse::lh2_assembler`), and an LH1 pulse otherwise.
    pub fn new(expected_sensors: u32, generation: Option<Generation>, lh2_channels: &[u8]) -> Self {
        let mut lh2 = SweepAssembler::new(expected_sensors);
        for &channel in lh2_channels {
            lh2.prepare_channel(channel);
        }
        Self {
            uart: UartDecoder::new(),
            unwrapper: TimestampUnwrapper::new(),
            lh2,
            lh1: Lh1Decoder::new(),
            ootx: OotxBank::default(),
            generation,
            generation_fixed: generation.is_some(),
            last_frame_receive_ns: None,
        }
    }

    /// Ends the stream: calls `on_event` for what the open LH2 workspace completes.
    pub fn finish(&mut self, mut on_event: impl FnMut(DecodedEvent)) {
        let mut outputs = AssemblerOutputs::default();
        self.lh2.flush(&mut |output| outputs.push(output));
        self.ootx.report(&mut outputs, &mut on_event);
    }

    /// Counters so far.
    pub fn counters(&self) -> DecoderCounters {
        DecoderCounters {
            uart: self.uart.counters(),
            lh2: self.lh2.counters(),
            lh1: self.lh1.counters(),
            ootx_frames: self.ootx.frames,
            ootx_errors: self.ootx.errors,
        }
    }

    /// Feeds bytes of unknown receipt time (a file listed offline); calls `on_event` for
    /// everything they complete, in order.
    pub fn feed(&mut self, bytes: &[u8], on_event: impl FnMut(DecodedEvent)) {
        self.feed_bytes(bytes, None, on_event);
    }

    /// Feeds bytes received at host time `t_receive_ns`; calls `on_event` for everything
    /// they complete, in order. When the first frame they hold comes more than
    /// [`FRAME_GAP_NS`] after the last decoded one, the open LH2 workspace is ended and
    /// [`DecodedEvent::TimeReset`] precedes the frame.
    pub fn feed_received(
        &mut self,
        bytes: &[u8],
        t_receive_ns: u64,
        on_event: impl FnMut(DecodedEvent),
    ) {
        self.feed_bytes(bytes, Some(t_receive_ns), on_event);
    }

    fn feed_bytes(
        &mut self,
        bytes: &[u8],
        t_receive_ns: Option<u64>,
        mut on_event: impl FnMut(DecodedEvent),
    ) {
        let Self {
            uart,
            unwrapper,
            lh2,
            lh1,
            ootx,
            generation,
            generation_fixed,
            last_frame_receive_ns,
        } = self;
        let mut outputs = AssemblerOutputs::default();
        for frame in uart.feed(bytes) {
            if let Some(t) = t_receive_ns {
                if last_frame_receive_ns.is_some_and(|last| t.saturating_sub(last) > FRAME_GAP_NS) {
                    lh2.restart(&mut |output| outputs.push(output));
                    ootx.report(&mut outputs, &mut on_event);
                    *unwrapper = TimestampUnwrapper::new();
                    on_event(DecodedEvent::TimeReset);
                }
                *last_frame_receive_ns = Some(t);
            }
            let t_ticks = unwrapper.unwrap(frame.timestamp);
            on_event(DecodedEvent::Frame(frame, t_ticks));
            let has_channel = frame.channel().is_some();
            if has_channel && !*generation_fixed {
                *generation = Some(Generation::Lh2);
            }
            if has_channel || *generation == Some(Generation::Lh2) {
                lh2.push(&frame, t_ticks, &mut |output| outputs.push(output));
                ootx.report(&mut outputs, &mut on_event);
            } else {
                let out = lh1.push(&frame, t_ticks);
                if let Some(sweep) = out.sweep {
                    on_event(DecodedEvent::Lh1(sweep));
                }
                if let Some((station, bit)) = out.ootx_bit {
                    ootx.push_bit(station, bit, &mut on_event);
                }
            }
        }
    }
}

/// The OOTX decoders of every station and their counters.
#[derive(Debug, Clone, Default)]
struct OotxBank {
    decoders: [OotxDecoder; CHANNELS],
    frames: u64,
    errors: u64,
}

impl OotxBank {
    /// Pushes one slow bit of `station`; reports the frame when one ends.
    fn push_bit(&mut self, station: u8, bit: bool, on_event: &mut impl FnMut(DecodedEvent)) {
        let Some(decoder) = self.decoders.get_mut(station as usize) else {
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
            Ok(_) => self.frames += 1,
            Err(_) => self.errors += 1,
        }
        on_event(DecodedEvent::Ootx { station, result });
    }

    /// Reports LH2 turns and pushes the revolutions' slow bits (reporting the OOTX frames
    /// they end), in the assembler's order; empties `outputs`.
    fn report(&mut self, outputs: &mut AssemblerOutputs, on_event: &mut impl FnMut(DecodedEvent)) {
        for output in outputs.drain() {
            match output {
                AssemblerOutput::Turn(turn) => on_event(DecodedEvent::Lh2(turn)),
                AssemblerOutput::SlowBit { station, bit } => self.push_bit(station, bit, on_event),
            }
        }
    }
}

/// What one frame completes (a workspace holds at most a few blocks: a turn and a slow
/// bit each), kept on the stack so that it is reported after the assembler's borrow ends.
#[derive(Debug, Default)]
struct AssemblerOutputs {
    outputs: [Option<AssemblerOutput>; 32],
    len: usize,
}

impl AssemblerOutputs {
    fn push(&mut self, output: AssemblerOutput) {
        if let Some(slot) = self.outputs.get_mut(self.len) {
            *slot = Some(output);
            self.len += 1;
        }
    }

    /// The outputs in order; the buffer is empty afterwards.
    fn drain(&mut self) -> impl Iterator<Item = AssemblerOutput> + '_ {
        let len = core::mem::take(&mut self.len);
        self.outputs[..len].iter_mut().filter_map(Option::take)
    }
}
