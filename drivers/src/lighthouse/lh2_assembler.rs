//! LH2: deck frames → sweep blocks → rotor turns, as a real Lighthouse deck sends them.
//!
//! One pass of one light plane over the pen is a *block*: at most one frame per sensor,
//! all within a few hundred ticks. What a real deck's FPGA sends for a block (measured on
//! the five recordings of the positioning dataset; the simulator's [`DeckEffects`] docs
//! give the rates):
//! - the first frame of nearly every block has **no channel** (nPoly bit 0x20): the FPGA
//!   needs a second sensor's bits to identify the polynomial; a few later frames have none
//!   either;
//! - only some frames carry the **sync offset**; the others carry a beam word, or nothing;
//! - the frames of a block are not always in timestamp order (rarely, up to ~200 ticks).
//!
//! The rules follow the Crazyflie firmware's LH2 pulse processor:
//! 1. *Workspace*: a frame whose timestamp is within [`WORKSPACE_GAP_TICKS`] of the previous
//!    frame's (absolute difference: frames arrive out of order) joins its workspace. A
//!    workspace ends at the first frame farther away, or as soon as it holds exactly one
//!    frame of every sensor of the pen (a plane hits each sensor once), so a complete block
//!    is delivered without waiting for the next one.
//! 2. *Channel*: a frame without channel takes the channel of the next frame of its
//!    workspace that has one; frames after the last such frame take the channel before
//!    them. A workspace with no channel at all is dropped and counted.
//! 3. *Blocks*: a workspace is cut into blocks where the channel changes or a sensor
//!    repeats.
//! 4. *Offsets*: a frame's own offset (checked against its beam word), else the offset its
//!    beam word encodes (LFSR inverse, when it agrees with the timestamps), else one derived
//!    from a frame of the same block that has one: `offset = offset_ref + (t − t_ref)/4`
//!    (24 MHz timestamps, 6 MHz offsets). `t − 4·offset` is the block's rotor-start time.
//! 5. *Planes*: two consecutive blocks of one channel whose rotor-start times agree within
//!    [`PAIR_START_TOLERANCE_TICKS`] are the two planes of one rotor turn. The earlier one
//!    (smaller offset) is the first plane. This holds where the offset's phase alone would
//!    not (beyond ±30° of azimuth a first-plane offset can pass half a period); the phase
//!    is checked for plausibility.
//!
//! Pure (no I/O, no clock) and allocation-free once the LFSR tables of the expected
//! channels are built ([`SweepAssembler::prepare_channel`]).

use crate::lighthouse::lfsr::{polynomial, LfsrTable};
use crate::lighthouse::lh2::{period_6mhz, plane_angle, StationSweep, CHANNELS, MAX_SENSORS};
use crate::lighthouse::uart::PulseFrame;

/// Frames closer than this to the previous frame belong to one workspace (24 MHz ticks,
/// 0.42 ms; the Crazyflie's `MAX_TICKS_SENSOR_TO_SENSOR`).
pub(crate) const WORKSPACE_GAP_TICKS: u64 = 10_000;

/// Two blocks of one channel whose rotor-start times agree within this are the two planes
/// of one rotor turn (24 MHz ticks; the Crazyflie's
/// `MAX_TICKS_BETWEEN_SWEEP_STARTS_TWO_BLOCKS`). On the real recordings they agree within
/// ±4 ticks.
pub(crate) const PAIR_START_TOLERANCE_TICKS: f64 = 100.0;

/// Frames one workspace holds: two stations' blocks of four sensors, twice over.
const WORKSPACE_CAPACITY: usize = 16;

/// 24 MHz timestamp ticks per 6 MHz offset tick.
const TICKS_PER_OFFSET_TICK: f64 = 4.0;

/// A beam word's offset is used when it lies within this of the offset the timestamps give
/// (6 MHz ticks); farther, the beam word is taken as garbled.
const BEAM_AGREEMENT_TICKS: f64 = 16.0;

/// The two planes of a turn are at least this fraction of a rotor period apart: they are
/// 120° apart on the rotor, which leaves ≥ 2.5 % of a turn within a ±55° field of view, so
/// closer blocks are one plane seen twice (a reflection).
const MIN_PLANE_SEPARATION: f64 = 0.01;

/// Counters of the sweep assembler (all monotonically increasing).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SweepCounters {
    /// Rotor turns delivered (two paired blocks).
    pub sweeps: u64,
    /// Workspaces processed.
    pub workspaces: u64,
    /// Frames without channel that took the channel of a frame of their workspace.
    pub frames_channel_from_workspace: u64,
    /// Frames dropped because no frame of their workspace had a channel.
    pub frames_without_channel: u64,
    /// Frames whose offset was derived from another frame of their block and the
    /// timestamp difference.
    pub offsets_derived: u64,
    /// Frames whose offset was recovered from the beam word (LFSR inverse lookup).
    pub offsets_from_beam: u64,
    /// Frames whose beam word contradicts their offset or the block's timing (corrupted;
    /// their offset is not used).
    pub frames_bad_beam: u64,
    /// Frames whose timestamp is earlier than the previous frame's (accepted).
    pub frames_out_of_order: u64,
    /// Workspaces cut short because they filled up.
    pub workspace_overflows: u64,
    /// Blocks rejected: no frame had an offset or a usable beam word.
    pub blocks_without_offset: u64,
    /// Blocks rejected: no block of the same rotor turn came next (its other plane was not
    /// seen).
    pub blocks_unpaired: u64,
    /// Blocks rejected: the same plane again (offsets too close to the pending block's) or
    /// a pair whose offsets lie where neither plane can be.
    pub blocks_bad_pair: u64,
}

/// What the assembler delivers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum AssemblerOutput {
    /// A complete rotor turn (both planes).
    Turn(StationSweep),
    /// The OOTX slow bit of one rotor revolution of a station (station id = channel − 1),
    /// taken from the first block of the revolution that has a channel, so that a
    /// revolution whose other plane was lost still gives its bit.
    SlowBit {
        /// Station id.
        station: u8,
        /// The bit.
        bit: bool,
    },
}

/// One frame of the open workspace.
#[derive(Debug, Clone, Copy)]
struct WorkspaceFrame {
    frame: PulseFrame,
    /// Unwrapped timestamp (24 MHz ticks).
    t_ticks: u64,
    /// The frame's channel, or the one it took from its workspace.
    channel: Option<u8>,
}

impl Default for WorkspaceFrame {
    fn default() -> Self {
        Self {
            frame: PulseFrame {
                sensor: 0,
                n_poly: 0x20,
                width: 0,
                offset: 0,
                beam_word: 0,
                timestamp: 0,
            },
            t_ticks: 0,
            channel: None,
        }
    }
}

/// One plane's pass over the pen.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Block {
    channel: u8,
    slow_bit: u8,
    /// `t − 4·offset` of the reference frame: when the rotor turn began (24 MHz ticks).
    start_ticks: f64,
    /// Offset of the reference frame (6 MHz ticks).
    reference_offset: f64,
    /// Offset per sensor (6 MHz ticks, fractional where derived).
    offsets: [Option<f64>; MAX_SENSORS],
    /// Newest timestamp of the block (24 MHz ticks).
    t_last_ticks: u64,
}

/// Groups deck frames into workspaces, blocks and rotor turns per channel.
#[derive(Debug, Clone)]
pub(crate) struct SweepAssembler {
    expected_sensors: u32,
    lfsr: LfsrBank,
    workspace: [WorkspaceFrame; WORKSPACE_CAPACITY],
    workspace_len: usize,
    /// Sensors in the open workspace, and whether one came twice.
    workspace_sensors: u32,
    workspace_repeats: bool,
    latest_ticks: u64,
    /// The unpaired block of each channel, waiting for its turn's other plane.
    pending: [Option<Block>; CHANNELS],
    /// Rotor-start time (24 MHz ticks) of the revolution whose slow bit was last reported,
    /// per channel.
    last_bit_start: [Option<f64>; CHANNELS],
    counters: SweepCounters,
}

impl SweepAssembler {
    /// An assembler for a pen whose sensors are the bits of `expected_sensors` (0: no
    /// early end of a workspace).
    pub(crate) fn new(expected_sensors: u32) -> Self {
        Self {
            expected_sensors,
            lfsr: LfsrBank::default(),
            workspace: [WorkspaceFrame::default(); WORKSPACE_CAPACITY],
            workspace_len: 0,
            workspace_sensors: 0,
            workspace_repeats: false,
            latest_ticks: 0,
            pending: [None; CHANNELS],
            last_bit_start: [None; CHANNELS],
            counters: SweepCounters::default(),
        }
    }

    /// Counters so far.
    pub(crate) fn counters(&self) -> SweepCounters {
        self.counters
    }

    /// Builds the LFSR tables of `channel` now (1 MB per slow bit) and stops building
    /// tables on demand: frames of channels never prepared are then used without beam-word
    /// checks or recovery, and nothing allocates on the hot path.
    pub(crate) fn prepare_channel(&mut self, channel: u8) {
        for slow_bit in 0..2 {
            self.lfsr.build(channel, slow_bit);
        }
        self.lfsr.fixed = true;
    }

    /// Adds one frame with its unwrapped 24 MHz timestamp; calls `out` for every rotor turn
    /// and slow bit it completes.
    pub(crate) fn push(
        &mut self,
        frame: &PulseFrame,
        t_ticks: u64,
        out: &mut impl FnMut(AssemblerOutput),
    ) {
        if self.workspace_len > 0 {
            if t_ticks < self.latest_ticks {
                self.counters.frames_out_of_order += 1;
            }
            if t_ticks.abs_diff(self.latest_ticks) > WORKSPACE_GAP_TICKS {
                self.process_workspace(out);
            } else if self.workspace_len == WORKSPACE_CAPACITY {
                self.counters.workspace_overflows += 1;
                self.process_workspace(out);
            }
        }
        self.workspace[self.workspace_len] = WorkspaceFrame {
            frame: *frame,
            t_ticks,
            channel: frame.channel(),
        };
        self.workspace_len += 1;
        self.latest_ticks = t_ticks;
        let bit = 1u32 << (frame.sensor as usize % MAX_SENSORS);
        self.workspace_repeats |= self.workspace_sensors & bit != 0;
        self.workspace_sensors |= bit;
        if self.expected_sensors != 0
            && !self.workspace_repeats
            && self.workspace_sensors == self.expected_sensors
        {
            self.process_workspace(out);
        }
    }

    /// Ends the open workspace (end of the stream); calls `out` for what it completes.
    pub(crate) fn flush(&mut self, out: &mut impl FnMut(AssemblerOutput)) {
        if self.workspace_len > 0 {
            self.process_workspace(out);
        }
    }

    /// Ends the open workspace and forgets the unpaired blocks: their rotor-start times
    /// belong to a timeline that has been restarted (a gap in the stream).
    pub(crate) fn restart(&mut self, out: &mut impl FnMut(AssemblerOutput)) {
        self.flush(out);
        for slot in &mut self.pending {
            if slot.take().is_some() {
                self.counters.blocks_unpaired += 1;
            }
        }
    }

    fn process_workspace(&mut self, out: &mut impl FnMut(AssemblerOutput)) {
        let len = core::mem::take(&mut self.workspace_len);
        self.workspace_sensors = 0;
        self.workspace_repeats = false;
        self.counters.workspaces += 1;
        let frames = &mut self.workspace[..len];
        // Rule 2: the next frame's channel, then the previous one's for trailing frames.
        let mut next = None;
        for f in frames.iter_mut().rev() {
            match f.channel {
                Some(c) => next = Some(c),
                None if next.is_some() => {
                    f.channel = next;
                    self.counters.frames_channel_from_workspace += 1;
                }
                None => {}
            }
        }
        let mut previous = None;
        for f in frames.iter_mut() {
            match f.channel {
                Some(c) => previous = Some(c),
                None if previous.is_some() => {
                    f.channel = previous;
                    self.counters.frames_channel_from_workspace += 1;
                }
                None => self.counters.frames_without_channel += 1,
            }
        }
        // Rule 3: blocks end where the channel changes or a sensor repeats.
        let frames = self.workspace;
        let mut begin = 0;
        while begin < len {
            let Some(channel) = frames[begin].channel else {
                begin += 1;
                continue;
            };
            let mut end = begin;
            let mut sensors = 0u32;
            while end < len {
                let f = &frames[end];
                let bit = 1u32 << (f.frame.sensor as usize % MAX_SENSORS);
                if f.channel != Some(channel) || sensors & bit != 0 {
                    break;
                }
                sensors |= bit;
                end += 1;
            }
            if let Some(block) = self.block(channel, &frames[begin..end]) {
                self.report_slow_bit(&block, out);
                self.pair(block, out);
            }
            begin = end;
        }
    }

    /// Rule 4: the offsets of one block's frames (all of `channel`).
    fn block(&mut self, channel: u8, frames: &[WorkspaceFrame]) -> Option<Block> {
        let period = period_6mhz(channel)?;
        let own_channel = frames.iter().find(|f| f.frame.channel().is_some());
        let slow_bit = own_channel.map_or(0, |f| f.frame.slow_bit());
        let table = self.lfsr.table(channel, slow_bit);
        let confirmed = |frame: &PulseFrame| {
            frame.offset != 0
                && frame.channel().is_some()
                && table.is_none_or(|t| t.state_after(frame.offset) == Some(frame.beam_word))
        };
        let beam_offset = |frame: &PulseFrame| {
            if frame.channel().is_none() || frame.beam_word == 0 {
                return None;
            }
            table
                .and_then(|t| t.steps_to(frame.beam_word))
                .filter(|&o| o > 0 && f64::from(o) < period)
                .map(f64::from)
        };
        // The reference: a frame whose own offset its beam word confirms, else a frame
        // whose beam word encodes an offset.
        let reference = frames
            .iter()
            .find(|f| confirmed(&f.frame))
            .map(|f| (f.t_ticks, f64::from(f.frame.offset)))
            .or_else(|| {
                frames
                    .iter()
                    .find_map(|f| beam_offset(&f.frame).map(|o| (f.t_ticks, o)))
            });
        let Some((t_ref, offset_ref)) = reference else {
            self.counters.blocks_without_offset += 1;
            return None;
        };
        let mut block = Block {
            channel,
            slow_bit,
            start_ticks: t_ref as f64 - TICKS_PER_OFFSET_TICK * offset_ref,
            reference_offset: offset_ref,
            offsets: [None; MAX_SENSORS],
            t_last_ticks: t_ref,
        };
        for f in frames {
            let frame = &f.frame;
            let derived = offset_ref + (f.t_ticks as f64 - t_ref as f64) / TICKS_PER_OFFSET_TICK;
            let offset = if confirmed(frame) {
                f64::from(frame.offset)
            } else {
                let from_beam = if frame.offset == 0 {
                    beam_offset(frame)
                } else {
                    None // an offset its beam word contradicts
                };
                match from_beam {
                    Some(o) if (o - derived).abs() <= BEAM_AGREEMENT_TICKS => {
                        self.counters.offsets_from_beam += 1;
                        o
                    }
                    garbled => {
                        if garbled.is_some() || frame.offset != 0 {
                            self.counters.frames_bad_beam += 1;
                        }
                        self.counters.offsets_derived += 1;
                        derived
                    }
                }
            };
            if offset.is_nan() || offset <= 0.0 || offset >= period {
                continue;
            }
            block.offsets[frame.sensor as usize % MAX_SENSORS] = Some(offset);
            block.t_last_ticks = block.t_last_ticks.max(f.t_ticks);
        }
        Some(block)
    }

    /// Reports the slow bit of a block's revolution, once per revolution.
    fn report_slow_bit(&mut self, block: &Block, out: &mut impl FnMut(AssemblerOutput)) {
        let slot = &mut self.last_bit_start[block.channel as usize - 1];
        if slot.is_some_and(|s| (s - block.start_ticks).abs() <= PAIR_START_TOLERANCE_TICKS) {
            return;
        }
        *slot = Some(block.start_ticks);
        out(AssemblerOutput::SlowBit {
            station: block.channel - 1,
            bit: block.slow_bit == 1,
        });
    }

    /// Rule 5: pairs a block with the pending block of its channel.
    fn pair(&mut self, block: Block, out: &mut impl FnMut(AssemblerOutput)) {
        let index = block.channel as usize - 1;
        let Some(period) = period_6mhz(block.channel) else {
            return;
        };
        let Some(pending) = self.pending[index] else {
            self.pending[index] = Some(block);
            return;
        };
        if (block.start_ticks - pending.start_ticks).abs() > PAIR_START_TOLERANCE_TICKS {
            // Another rotor turn: the pending block's other plane was never seen.
            self.counters.blocks_unpaired += 1;
            self.pending[index] = Some(block);
            return;
        }
        let separation = (block.reference_offset - pending.reference_offset).abs();
        if separation < MIN_PLANE_SEPARATION * period {
            // The same plane again: keep the first.
            self.counters.blocks_bad_pair += 1;
            return;
        }
        self.pending[index] = None;
        let (first, second) = if pending.reference_offset < block.reference_offset {
            (pending, block)
        } else {
            (block, pending)
        };
        // Neither plane is seen below 1/12 or above 11/12 of the period (±90° off axis).
        let plausible = |o: f64| o > period / 12.0 && o < period * 11.0 / 12.0;
        if !plausible(first.reference_offset) || !plausible(second.reference_offset) {
            self.counters.blocks_bad_pair += 2;
            return;
        }
        let mut turn = StationSweep::empty(first.channel);
        turn.t_last_ticks = first.t_last_ticks.max(second.t_last_ticks);
        for (sensor, angles) in turn.sensors.iter_mut().enumerate() {
            for (plane, block) in [first, second].iter().enumerate() {
                if let Some(offset) = block.offsets[sensor] {
                    angles.theta[plane] = plane_angle(offset, period, plane);
                    angles.has[plane] = true;
                    angles.t_ticks[plane] = block.start_ticks + TICKS_PER_OFFSET_TICK * offset;
                }
            }
        }
        if turn.complete_mask() == 0 {
            self.counters.blocks_unpaired += 2;
            return;
        }
        self.counters.sweeps += 1;
        out(AssemblerOutput::Turn(turn));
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
    use crate::lighthouse::lfsr::state_after;

    const CHANNEL: u8 = 2;

    /// The frames of one block of `CHANNEL` whose rotor started at `start` (24 MHz ticks),
    /// one per sensor in `offsets` order; `pattern` per frame: `o` channel and offset, `c`
    /// channel and beam word only, `-` no channel.
    fn block(start: u64, offsets: &[(u8, u32)], pattern: &str) -> Vec<(PulseFrame, u64)> {
        let poly = polynomial(CHANNEL, 0).unwrap();
        offsets
            .iter()
            .zip(pattern.chars())
            .map(|(&(sensor, offset), kind)| {
                let t = start + 4 * u64::from(offset);
                let frame = PulseFrame {
                    sensor,
                    n_poly: if kind == '-' { 0x20 } else { 2 * (CHANNEL - 1) },
                    width: 0x120,
                    offset: if kind == 'o' { offset } else { 0 },
                    beam_word: if kind == '-' {
                        0
                    } else {
                        state_after(poly, offset)
                    },
                    timestamp: (t & 0xFF_FFFF) as u32,
                };
                (frame, t)
            })
            .collect()
    }

    fn run(assembler: &mut SweepAssembler, frames: &[(PulseFrame, u64)]) -> Vec<StationSweep> {
        let mut turns = Vec::new();
        for (frame, t) in frames {
            assembler.push(frame, *t, &mut |out| {
                if let AssemblerOutput::Turn(turn) = out {
                    turns.push(turn)
                }
            });
        }
        turns
    }

    fn assembler() -> SweepAssembler {
        let mut a = SweepAssembler::new(0b1111);
        a.prepare_channel(CHANNEL);
        a
    }

    const PLANE0: [(u8, u32); 4] = [(3, 38_000), (2, 38_030), (1, 38_061), (0, 38_095)];
    const PLANE1: [(u8, u32); 4] = [(1, 78_400), (3, 78_433), (0, 78_460), (2, 78_490)];

    fn expected(sensor: u8, plane: usize) -> f64 {
        let list = if plane == 0 { PLANE0 } else { PLANE1 };
        let offset = list.iter().find(|(s, _)| *s == sensor).unwrap().1;
        plane_angle(f64::from(offset), period_6mhz(CHANNEL).unwrap(), plane)
    }

    fn light_ticks(start: u64, sensor: u8, plane: usize) -> f64 {
        let list = if plane == 0 { PLANE0 } else { PLANE1 };
        let offset = list.iter().find(|(s, _)| *s == sensor).unwrap().1;
        (start + 4 * u64::from(offset)) as f64
    }

    fn assert_turn(turn: &StationSweep) {
        assert_turn_from(turn, None);
    }

    /// Checks the angles and, given the rotor start the test's frames were timed from, each
    /// hit's light time (every frame's own, derived or not).
    fn assert_turn_from(turn: &StationSweep, start: Option<u64>) {
        assert_eq!(turn.channel, CHANNEL);
        assert_eq!(turn.complete_mask(), 0b1111);
        for sensor in 0..4u8 {
            for plane in 0..2 {
                let got = turn.sensors[sensor as usize].theta[plane];
                assert!(
                    (got - expected(sensor, plane)).abs() < 1e-12,
                    "{sensor} {plane}"
                );
                if let Some(start) = start {
                    let t = turn.sensors[sensor as usize].t_ticks[plane];
                    assert!(
                        (t - light_ticks(start, sensor, plane)).abs() < 1e-6,
                        "sensor {sensor} plane {plane}: light at {t}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_real_deck_turn_with_channel_less_first_frames_is_complete() {
        let mut a = assembler();
        let start = 1_000_000;
        let mut frames = block(start, &PLANE0, "-occ");
        frames.extend(block(start, &PLANE1, "-oc-"));
        let turns = run(&mut a, &frames);
        assert_eq!(turns.len(), 1, "delivered at the block's last frame");
        assert_turn_from(&turns[0], Some(start));
        let c = a.counters();
        assert_eq!(c.frames_channel_from_workspace, 3);
        assert_eq!(c.offsets_from_beam, 3);
        assert_eq!(c.offsets_derived, 3);
        assert_eq!(c.sweeps, 1);
    }

    #[test]
    fn out_of_order_frames_within_a_block_are_accepted() {
        let mut a = assembler();
        let start = 5_000;
        let mut frames = block(start, &PLANE0, "-ooo");
        frames.swap(1, 2); // 124 ticks backwards
        frames.extend(block(start, &PLANE1, "-ooo"));
        frames.swap(5, 6);
        let turns = run(&mut a, &frames);
        assert_eq!(turns.len(), 1);
        assert_turn_from(&turns[0], Some(start));
        assert_eq!(a.counters().frames_out_of_order, 2);
    }

    #[test]
    fn two_stations_in_one_workspace_are_split_by_channel() {
        // Channel 1 ends a block, and channel 2 starts its first plane 2 000 ticks later
        // with a channel-less frame: that frame belongs to channel 2.
        let mut a = SweepAssembler::new(0);
        let poly1 = polynomial(1, 0).unwrap();
        let start = 10_000_000;
        let mut frames = Vec::new();
        let t_other = start + 4 * 38_000 - 2_000;
        for (i, sensor) in [0u8, 1, 2].into_iter().enumerate() {
            let offset = 50_000 + i as u32 * 20;
            frames.push((
                PulseFrame {
                    sensor,
                    n_poly: 0,
                    width: 0x120,
                    offset,
                    beam_word: state_after(poly1, offset),
                    timestamp: 0,
                },
                t_other + i as u64 * 80,
            ));
        }
        frames.extend(block(start, &PLANE0, "-occ"));
        frames.extend(block(start, &PLANE1, "-occ"));
        frames.push((frames[0].0, start + 4 * 100_000)); // ends the last workspace
        let turns = run(&mut a, &frames);
        assert_eq!(turns.len(), 1);
        assert_turn(&turns[0]);
    }

    #[test]
    fn trailing_channel_less_frames_take_the_block_channel() {
        let mut a = assembler();
        let frames: Vec<_> = [block(0, &PLANE0, "-o--"), block(0, &PLANE1, "--o-")].concat();
        let turns = run(&mut a, &frames);
        assert_eq!(turns.len(), 1);
        assert_turn(&turns[0]);
        assert_eq!(a.counters().frames_channel_from_workspace, 6);
    }

    #[test]
    fn planes_are_told_by_their_order_where_the_phase_would_fail() {
        // Far to the side the first plane's offset passes half a period (here 0.55 T).
        let mut a = SweepAssembler::new(0b1);
        let period = period_6mhz(CHANNEL).unwrap();
        let (o0, o1) = ((0.55 * period) as u32, (0.80 * period) as u32);
        let mut frames = block(0, &[(0, o0)], "o");
        frames.extend(block(0, &[(0, o1)], "o"));
        let turns = run(&mut a, &frames);
        assert_eq!(turns.len(), 1);
        let theta = turns[0].sensors[0].theta;
        assert!((theta[0] - plane_angle(f64::from(o0), period, 0)).abs() < 1e-12);
        assert!((theta[1] - plane_angle(f64::from(o1), period, 1)).abs() < 1e-12);
    }

    #[test]
    fn rejected_blocks_are_counted_by_cause() {
        let mut a = assembler();
        // No channel at all in a workspace.
        let mut frames = block(0, &PLANE0, "----");
        // A first plane whose second never comes: the next turn starts 479 500 ticks later.
        frames.extend(block(2_000_000, &PLANE0, "-occ"));
        frames.extend(block(2_479_500, &PLANE0, "-occ"));
        frames.extend(block(2_479_500, &PLANE1, "-occ"));
        // A block whose frames have channels but neither offset nor beam word.
        let mut no_offset = block(4_000_000, &PLANE0, "-ccc");
        for (f, _) in &mut no_offset {
            f.beam_word = 0;
        }
        frames.extend(no_offset);
        let turns = run(&mut a, &frames);
        assert_eq!(turns.len(), 1);
        let c = a.counters();
        assert_eq!(c.frames_without_channel, 4);
        assert_eq!(c.blocks_unpaired, 1);
        assert_eq!(c.blocks_without_offset, 1);
    }

    #[test]
    fn a_corrupted_beam_word_is_not_used() {
        let mut a = assembler();
        let mut frames = block(0, &PLANE0, "-ooo");
        frames[1].0.beam_word ^= 0x40;
        frames.extend(block(0, &PLANE1, "-ooo"));
        let turns = run(&mut a, &frames);
        assert_eq!(turns.len(), 1);
        assert_turn(&turns[0]);
        assert_eq!(a.counters().frames_bad_beam, 1);
    }

    #[test]
    fn one_slow_bit_per_revolution_even_when_a_plane_is_lost() {
        let mut a = assembler();
        let slow = |frames: &mut Vec<(PulseFrame, u64)>| {
            let poly = polynomial(CHANNEL, 1).unwrap();
            for (f, _) in frames.iter_mut() {
                if f.channel().is_some() {
                    f.n_poly |= 1;
                    let offset = if f.offset != 0 { f.offset } else { 0 };
                    if offset != 0 {
                        f.beam_word = state_after(poly, offset);
                    } else {
                        f.beam_word = 0;
                    }
                }
            }
        };
        // Revolution 1: both planes, bit 1; revolution 2: only its first plane, bit 0.
        let mut frames = block(0, &PLANE0, "-ooo");
        frames.extend(block(0, &PLANE1, "-ooo"));
        slow(&mut frames);
        frames.extend(block(479_500, &PLANE0, "-ooo"));
        frames.extend(block(959_000, &PLANE0, "----"));
        let mut bits = Vec::new();
        for (frame, t) in &frames {
            a.push(frame, *t, &mut |out| {
                if let AssemblerOutput::SlowBit { station, bit } = out {
                    bits.push((station, bit));
                }
            });
        }
        assert_eq!(bits, [(CHANNEL - 1, true), (CHANNEL - 1, false)]);
    }

    #[test]
    fn the_same_plane_twice_is_not_a_turn() {
        let mut a = assembler();
        let mut frames = block(0, &PLANE0, "-occ");
        frames.extend(block(0, &PLANE0, "-occ"));
        assert!(run(&mut a, &frames).is_empty());
        assert_eq!(a.counters().blocks_bad_pair, 1);
    }

    #[test]
    fn flush_ends_the_last_workspace() {
        let mut a = SweepAssembler::new(0b1111);
        a.prepare_channel(CHANNEL);
        // The last block lacks a sensor, so only the end of the stream closes it.
        let mut frames = block(0, &PLANE0, "-occ");
        frames.extend(block(0, &PLANE1[..3], "-oc"));
        assert!(run(&mut a, &frames).is_empty());
        let mut turns = Vec::new();
        a.flush(&mut |out| {
            if let AssemblerOutput::Turn(turn) = out {
                turns.push(turn)
            }
        });
        assert_eq!(turns.len(), 1);
        assert_eq!(turns[0].complete_mask(), 0b1011);
    }
}
