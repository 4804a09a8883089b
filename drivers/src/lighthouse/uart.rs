//! The Bitcraze Lighthouse-deck FPGA UART stream: 12-byte little-endian frames (DESIGN §4).
//!
//! The decoder is a pure state machine: [`UartDecoder::feed`] takes any chunk of bytes and
//! yields the complete frames in it, keeping a partial frame across calls, so every chunking
//! of a stream gives the same frames. It starts unsynchronised. It loses the alignment on a
//! frame whose padding bits are not zero, whose fields contradict each other or whose
//! timestamp does not follow the last frame's (a pause that long is confirmed too), and finds
//! it again either on the all-0xFF frame the FPGA sends twice a second or, without waiting
//! for that, from the frames themselves: [`REALIGN_FRAMES`] candidate frames in a row at one
//! byte phase, each with zero padding, consistent fields ([`PulseFrame::is_consistent`]) and a
//! timestamp that follows the one before, while no other phase has two. The frames that
//! confirmed the alignment are delivered too. Everything not delivered is counted.

use crate::lighthouse::lfsr;

/// Length of one frame on the wire (bytes).
pub const FRAME_LEN: usize = 12;

/// Mask of the 17 significant bits of the offset and beam-word fields.
const FIELD17_MASK: u32 = 0x1_FFFF;

/// Mask of the 24-bit timestamp.
const TIMESTAMP_MASK: u32 = 0xFF_FFFF;

/// Candidate frames in a row, at one byte phase, that realign a decoder without a sync frame.
pub const REALIGN_FRAMES: u8 = 3;

/// A rival phase with this many candidate frames in a row holds a realignment back: two
/// phases look like frames (on real decks a 3-byte shift does, because the pulse width's top
/// byte is small), so the search waits until one of them fails.
const RIVAL_FRAMES: u8 = 2;

/// Candidate frames the search keeps, delivered when their alignment is confirmed.
const BACKLOG_FRAMES: usize = 8;

/// Bytes the search keeps.
const HISTORY_LEN: usize = BACKLOG_FRAMES * FRAME_LEN;

/// Largest forward timestamp step between consecutive candidate frames (24 MHz ticks,
/// 87 ms; the real recordings' longest gap is 54 ms).
const MAX_FORWARD_TICKS: u32 = 1 << 21;

/// Largest backward timestamp step between consecutive candidate frames (24 MHz ticks): the
/// frames of one sweep arrive slightly out of order (up to ~200 ticks in the real recordings).
const MAX_BACKWARD_TICKS: u32 = 1 << 10;

/// One decoded pulse frame: a photodiode hit by a base-station sweep.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PulseFrame {
    /// Photodiode index 0..=3.
    pub sensor: u8,
    /// Raw 6-bit nPoly field; see [`PulseFrame::channel`] and [`PulseFrame::slow_bit`].
    pub n_poly: u8,
    /// Pulse width in 24 MHz ticks.
    pub width: u16,
    /// Sync offset in 6 MHz ticks from the rotor's reference; 0 = not found by the FPGA.
    pub offset: u32,
    /// LFSR state decoded from the beam (17 bits).
    pub beam_word: u32,
    /// Shared 24-bit timestamp in 24 MHz ticks (wraps every 0.7 s).
    pub timestamp: u32,
}

impl PulseFrame {
    /// Whether nPoly identifies an LH2 polynomial (`nPoly & 0x20 == 0`).
    pub fn has_valid_poly(&self) -> bool {
        self.n_poly & 0x20 == 0
    }

    /// LH2 channel 1..=16 (`nPoly / 2 + 1`), `None` when nPoly is not valid.
    pub fn channel(&self) -> Option<u8> {
        self.has_valid_poly().then_some(self.n_poly / 2 + 1)
    }

    /// The slow OOTX data bit carried by this sweep (`nPoly & 1`).
    pub fn slow_bit(&self) -> u8 {
        self.n_poly & 1
    }

    /// Whether the fields agree with each other as the FPGA fills them (DESIGN §4): a frame
    /// without a channel carries no offset (the offset is the beam word's position in the
    /// channel's LFSR sequence); a frame with a channel carries a beam word that is not 0 (an
    /// LFSR never reaches state 0), and with an offset, the LFSR state after `offset` steps
    /// from state 1.
    pub fn is_consistent(&self) -> bool {
        if !self.has_valid_poly() {
            return self.offset == 0;
        }
        if self.beam_word == 0 {
            return false;
        }
        self.offset == 0 || lfsr::jump_from_one(self.n_poly, self.offset) == Some(self.beam_word)
    }

    /// Decodes one 12-byte block; `None` for the sync frame and for non-zero padding.
    pub fn from_bytes(bytes: &[u8; FRAME_LEN]) -> Option<Self> {
        match parse_block(bytes) {
            Block::Pulse(frame) => Some(frame),
            Block::Sync | Block::BadPadding => None,
        }
    }

    /// Encodes the frame as the FPGA would put it on the wire.
    pub fn encode(&self) -> [u8; FRAME_LEN] {
        let mut bytes = [0u8; FRAME_LEN];
        bytes[0] = (self.sensor & 0x03) | ((self.n_poly & 0x3F) << 2);
        bytes[1..3].copy_from_slice(&self.width.to_le_bytes());
        bytes[3..6].copy_from_slice(&(self.offset & FIELD17_MASK).to_le_bytes()[..3]);
        bytes[6..9].copy_from_slice(&(self.beam_word & FIELD17_MASK).to_le_bytes()[..3]);
        bytes[9..12].copy_from_slice(&(self.timestamp & 0xFF_FFFF).to_le_bytes()[..3]);
        bytes
    }
}

/// What one 12-byte block of a synchronised stream is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Block {
    /// The all-0xFF frame boundary marker.
    Sync,
    /// A pulse frame with valid padding.
    Pulse(PulseFrame),
    /// Non-zero padding bits: alignment is lost.
    BadPadding,
}

/// Classifies one 12-byte block.
pub(crate) fn parse_block(bytes: &[u8; FRAME_LEN]) -> Block {
    if bytes.iter().all(|&b| b == 0xFF) {
        return Block::Sync;
    }
    let u24 = |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], 0]);
    let offset = u24(3);
    let beam_word = u24(6);
    if offset & !FIELD17_MASK != 0 || beam_word & !FIELD17_MASK != 0 {
        return Block::BadPadding;
    }
    Block::Pulse(PulseFrame {
        sensor: bytes[0] & 0x03,
        n_poly: bytes[0] >> 2,
        width: u16::from_le_bytes([bytes[1], bytes[2]]),
        offset,
        beam_word,
        timestamp: u24(9),
    })
}

/// The all-0xFF frame-boundary marker.
pub(crate) const SYNC_FRAME: [u8; FRAME_LEN] = [0xFF; FRAME_LEN];

/// Counters of a decoder's life (all monotonically increasing).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct UartCounters {
    /// Bytes fed in.
    pub bytes_in: u64,
    /// Pulse frames delivered.
    pub frames: u64,
    /// All-0xFF sync frames seen (the one that synchronises the decoder included).
    pub sync_frames: u64,
    /// Bytes discarded while searching for the alignment (before the first sync and after
    /// each loss).
    pub bytes_dropped: u64,
    /// Times the alignment was lost or in doubt: bad padding, fields that contradict each
    /// other, or a timestamp that does not follow the last frame's.
    pub resyncs: u64,
    /// Times the alignment was found from the frames themselves, without a sync frame.
    pub realignments: u64,
}

/// Streaming decoder of the deck UART format.
#[derive(Debug, Clone, Default)]
pub struct UartDecoder {
    synced: bool,
    /// Bytes of the frame being assembled while synchronised.
    pending: [u8; FRAME_LEN],
    pending_len: usize,
    /// Length of the current run of 0xFF bytes.
    ff_run: usize,
    /// The search for the alignment while unsynchronised.
    search: Search,
    /// Frames a realignment confirmed, not yet handed out.
    ready: Ready,
    /// Timestamp of the last frame delivered, when one was.
    last_timestamp: Option<u32>,
    counters: UartCounters,
}

impl UartDecoder {
    /// A decoder that delivers nothing until it finds the alignment.
    pub fn new() -> Self {
        Self::default()
    }

    /// Counters so far.
    pub fn counters(&self) -> UartCounters {
        self.counters
    }

    /// Feeds `bytes`; the returned iterator yields the pulse frames completed by them.
    /// Bytes not consumed when the iterator is dropped early are still consumed (the
    /// frames they complete are decoded and dropped from the output, counters stay exact).
    pub fn feed<'a>(&'a mut self, bytes: &'a [u8]) -> Frames<'a> {
        self.counters.bytes_in += bytes.len() as u64;
        Frames {
            decoder: self,
            bytes,
            pos: 0,
        }
    }

    /// Bytes held in the decoder, not yet accounted as frame, sync frame or dropped; with
    /// the counters, `bytes_in = 12·(frames + sync_frames) + bytes_dropped + pending`.
    pub fn pending_bytes(&self) -> usize {
        if self.synced {
            self.pending_len
        } else {
            self.search.held()
        }
    }

    /// Consumes one byte; returns a frame when it completes one (after a realignment, the
    /// first of the frames that confirmed it; the others wait in `ready`).
    #[inline]
    fn push(&mut self, byte: u8) -> Option<PulseFrame> {
        if !self.synced {
            self.search_byte(byte);
            return self.ready.pop();
        }
        if byte == 0xFF {
            self.ff_run += 1;
        } else {
            let misaligned = self.ff_run >= FRAME_LEN && self.pending_len != 0;
            self.ff_run = 0;
            if misaligned {
                // A sync frame just ended off our block boundary: realign on it.
                self.counters.resyncs += 1;
                self.counters.bytes_dropped += self.pending_len as u64;
                self.pending_len = 0;
            }
        }
        self.pending[self.pending_len] = byte;
        self.pending_len += 1;
        if self.pending_len < FRAME_LEN {
            return None;
        }
        self.pending_len = 0;
        self.complete_block()
    }

    /// Synchronised at a block boundary with no run of 0xFF open: `block` can be taken
    /// whole when it holds no 0xFF (byte by byte it would do the same).
    #[inline]
    fn take_block(&mut self, block: &[u8; FRAME_LEN]) -> Option<Option<PulseFrame>> {
        if !self.synced || self.pending_len != 0 || block.contains(&0xFF) {
            return None;
        }
        self.ff_run = 0;
        self.pending = *block;
        Some(self.complete_block())
    }

    /// Judges the block in `pending`, synchronised.
    #[inline]
    fn complete_block(&mut self) -> Option<PulseFrame> {
        match parse_block(&self.pending) {
            Block::Sync => {
                self.counters.sync_frames += 1;
                self.last_timestamp = None;
                None
            }
            Block::Pulse(frame)
                if frame.is_consistent()
                    && self
                        .last_timestamp
                        .is_none_or(|last| timestamp_follows(last, frame.timestamp)) =>
            {
                self.counters.frames += 1;
                self.last_timestamp = Some(frame.timestamp);
                Some(frame)
            }
            // A timestamp that does not follow is a damaged frame, a frame of a shifted
            // alignment or the first after a long pause: the search tells, and after a pause
            // it delivers this frame with the two that confirm it.
            Block::Pulse(_) | Block::BadPadding => {
                self.lose_alignment();
                None
            }
        }
    }

    /// The block just completed is not a frame: search again, from its bytes on (a frame
    /// or a sync frame may begin inside it).
    #[cold]
    #[inline(never)]
    fn lose_alignment(&mut self) {
        self.synced = false;
        self.counters.resyncs += 1;
        self.ff_run = 0;
        self.search.restart();
        let block = self.pending;
        for byte in block {
            // Twelve bytes can neither end a sync frame nor confirm a phase.
            self.search_byte(byte);
        }
    }

    /// Unsynchronised: takes one byte of the search. A run of at least 12 0xFF bytes
    /// followed by another byte is the sync frame, and that byte begins the next frame
    /// (waiting for the end of the run keeps a 0xFF that ends the previous frame from
    /// shifting the alignment by one byte). Otherwise the byte may complete a candidate
    /// frame that confirms its phase.
    #[cold]
    #[inline(never)]
    fn search_byte(&mut self, byte: u8) {
        if byte != 0xFF && self.ff_run >= FRAME_LEN {
            // The held bytes end with the sync frame; what comes before it is lost.
            self.counters.bytes_dropped += (self.search.held() - FRAME_LEN) as u64;
            self.counters.sync_frames += 1;
            self.enter_sync();
            self.last_timestamp = None;
            let first = self.push(byte);
            debug_assert!(first.is_none(), "one byte cannot complete a frame");
            return;
        }
        self.ff_run = if byte == 0xFF { self.ff_run + 1 } else { 0 };
        if self.search.held() == HISTORY_LEN {
            // The oldest held byte leaves the history: it can no longer join a frame.
            self.counters.bytes_dropped += 1;
        }
        let Some(run) = self.search.push(byte) else {
            return;
        };
        let frames = usize::from(run).min(BACKLOG_FRAMES);
        self.counters.bytes_dropped += (self.search.held() - frames * FRAME_LEN) as u64;
        self.counters.realignments += 1;
        for back in (0..frames).rev() {
            if let Block::Pulse(frame) = parse_block(&self.search.frame_back(back)) {
                self.counters.frames += 1;
                self.last_timestamp = Some(frame.timestamp);
                self.ready.push(frame);
            }
        }
        self.enter_sync();
    }

    /// Synchronised at a frame boundary.
    fn enter_sync(&mut self) {
        self.synced = true;
        self.pending_len = 0;
        self.ff_run = 0;
        self.search.restart();
    }
}

/// Whether timestamp `next` may follow `previous` in one stream (24-bit, wrapping).
fn timestamp_follows(previous: u32, next: u32) -> bool {
    let step = next.wrapping_sub(previous) & TIMESTAMP_MASK;
    step <= MAX_FORWARD_TICKS || step >= TIMESTAMP_MASK + 1 - MAX_BACKWARD_TICKS
}

/// The search for the frame alignment: the last bytes seen, and per byte phase (the count
/// of bytes seen, mod 12, at a candidate's last byte) how many candidate frames in a row
/// were plausible.
#[derive(Debug, Clone)]
struct Search {
    /// The last [`HISTORY_LEN`] bytes, a ring indexed by `seen` and written twice (at `i`
    /// and `i + HISTORY_LEN`), so that any frame of it is one contiguous slice.
    history: [u8; 2 * HISTORY_LEN],
    /// Bytes seen since the search began.
    seen: u64,
    /// `seen` mod [`HISTORY_LEN`]: where the next byte goes.
    ring_at: usize,
    /// `seen` mod 12: the phase of the candidate the last byte ended.
    phase: usize,
    /// Plausible candidate frames in a row, per phase.
    runs: [u8; FRAME_LEN],
    /// Timestamp of the last plausible candidate, per phase.
    last_timestamp: [u32; FRAME_LEN],
}

impl Default for Search {
    fn default() -> Self {
        Self {
            history: [0; 2 * HISTORY_LEN],
            seen: 0,
            ring_at: 0,
            phase: 0,
            runs: [0; FRAME_LEN],
            last_timestamp: [0; FRAME_LEN],
        }
    }
}

impl Search {
    /// Forgets everything seen.
    fn restart(&mut self) {
        self.seen = 0;
        self.ring_at = 0;
        self.phase = 0;
        self.runs = [0; FRAME_LEN];
    }

    /// Bytes held (seen and still in the history).
    fn held(&self) -> usize {
        self.seen.min(HISTORY_LEN as u64) as usize
    }

    /// The candidate frame that ended `back` frames before the newest byte (0: the one
    /// ending with it); `back` < [`BACKLOG_FRAMES`] and within what was seen.
    fn frame_back(&self, back: usize) -> [u8; FRAME_LEN] {
        let last = (self.ring_at + 2 * HISTORY_LEN - 1 - back * FRAME_LEN) % HISTORY_LEN;
        let first = last + HISTORY_LEN + 1 - FRAME_LEN;
        core::array::from_fn(|i| self.history[first + i])
    }

    /// Takes one byte; returns the length of the run of plausible candidates at its phase
    /// when that confirms the phase.
    fn push(&mut self, byte: u8) -> Option<u8> {
        self.history[self.ring_at] = byte;
        self.history[self.ring_at + HISTORY_LEN] = byte;
        self.seen += 1;
        self.ring_at = if self.ring_at + 1 == HISTORY_LEN {
            0
        } else {
            self.ring_at + 1
        };
        self.phase = if self.phase + 1 == FRAME_LEN {
            0
        } else {
            self.phase + 1
        };
        if self.seen < FRAME_LEN as u64 {
            return None;
        }
        let phase = self.phase;
        self.runs[phase] = match parse_block(&self.frame_back(0)) {
            Block::Pulse(frame) if frame.is_consistent() => {
                let follows = self.runs[phase] > 0
                    && timestamp_follows(self.last_timestamp[phase], frame.timestamp);
                self.last_timestamp[phase] = frame.timestamp;
                if follows {
                    self.runs[phase].saturating_add(1)
                } else {
                    1
                }
            }
            Block::Pulse(_) | Block::Sync | Block::BadPadding => 0,
        };
        let run = self.runs[phase];
        if run < REALIGN_FRAMES {
            return None;
        }
        let rivals = self
            .runs
            .iter()
            .enumerate()
            .any(|(other, &r)| other != phase && r >= RIVAL_FRAMES);
        (!rivals).then_some(run)
    }
}

/// Frames confirmed by a realignment, handed out in order.
#[derive(Debug, Clone, Copy, Default)]
struct Ready {
    frames: [PulseFrame; BACKLOG_FRAMES],
    len: usize,
    next: usize,
}

impl Ready {
    fn push(&mut self, frame: PulseFrame) {
        if self.next == self.len {
            self.next = 0;
            self.len = 0;
        }
        if self.len < BACKLOG_FRAMES {
            self.frames[self.len] = frame;
            self.len += 1;
        }
    }

    fn pop(&mut self) -> Option<PulseFrame> {
        (self.next < self.len).then(|| {
            self.next += 1;
            self.frames[self.next - 1]
        })
    }
}

/// Iterator over the frames completed by one [`UartDecoder::feed`] call.
pub struct Frames<'a> {
    decoder: &'a mut UartDecoder,
    bytes: &'a [u8],
    pos: usize,
}

impl Iterator for Frames<'_> {
    type Item = PulseFrame;

    fn next(&mut self) -> Option<PulseFrame> {
        if let Some(frame) = self.decoder.ready.pop() {
            return Some(frame);
        }
        loop {
            let rest = &self.bytes[self.pos..];
            if let Some(taken) = rest
                .first_chunk::<FRAME_LEN>()
                .and_then(|block| self.decoder.take_block(block))
            {
                self.pos += FRAME_LEN;
                if taken.is_some() {
                    return taken;
                }
                continue;
            }
            let &byte = rest.first()?;
            self.pos += 1;
            if let Some(frame) = self.decoder.push(byte) {
                return Some(frame);
            }
        }
    }
}

impl Drop for Frames<'_> {
    fn drop(&mut self) {
        while self.decoder.ready.pop().is_some() {}
        for &byte in &self.bytes[self.pos..] {
            let _ = self.decoder.push(byte);
        }
        while self.decoder.ready.pop().is_some() {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The two frames of the lighthouse-fpga README test vector, as the DESIGN gives them.
    fn vector_frames() -> [PulseFrame; 2] {
        [
            PulseFrame {
                sensor: 0,
                n_poly: 0,
                width: 0x141,
                offset: 28992,
                beam_word: 0x1a639,
                timestamp: 0x543291,
            },
            PulseFrame {
                sensor: 1,
                n_poly: 0,
                width: 0x110,
                offset: 70714,
                beam_word: 0x175a5,
                timestamp: 0x56be78,
            },
        ]
    }

    fn stream(frames: &[PulseFrame]) -> Vec<u8> {
        let mut bytes = SYNC_FRAME.to_vec();
        for f in frames {
            bytes.extend_from_slice(&f.encode());
        }
        bytes
    }

    #[test]
    fn decodes_the_readme_vector() {
        let bytes = stream(&vector_frames());
        let mut decoder = UartDecoder::new();
        let frames: Vec<_> = decoder.feed(&bytes).collect();
        assert_eq!(frames, vector_frames());
        assert_eq!(frames[0].channel(), Some(1));
        assert_eq!(frames[0].slow_bit(), 0);
        assert_eq!(decoder.counters().sync_frames, 1);
        assert_eq!(decoder.counters().bytes_dropped, 0);
    }

    #[test]
    fn bytes_before_first_sync_are_dropped_and_counted() {
        let mut bytes = vec![0x12, 0xFF, 0x34];
        bytes.extend(stream(&vector_frames()));
        let mut decoder = UartDecoder::new();
        assert_eq!(decoder.feed(&bytes).count(), 2);
        assert_eq!(decoder.counters().bytes_dropped, 3);
    }

    #[test]
    fn bad_padding_drops_until_next_sync() {
        let frames = vector_frames();
        let mut bytes = stream(&frames);
        let mut bad = frames[0].encode();
        bad[5] = 0x80; // top bit of the offset field
        bytes.extend_from_slice(&bad);
        bytes.extend_from_slice(&frames[1].encode()); // lost: not yet resynced
        bytes.extend(stream(&frames));
        let mut decoder = UartDecoder::new();
        let out: Vec<_> = decoder.feed(&bytes).collect();
        assert_eq!(out.len(), 4);
        let c = decoder.counters();
        assert_eq!(c.resyncs, 1);
        assert_eq!(c.bytes_dropped, 24);
        assert_eq!(c.sync_frames, 2);
    }

    proptest! {
        #[test]
        fn any_chunking_gives_the_same_frames(cuts in proptest::collection::vec(0usize..60, 0..20)) {
            let frames = vector_frames();
            let bytes = stream(&[frames[0], frames[1], frames[0], frames[1]]);
            let mut whole = UartDecoder::new();
            let expected: Vec<_> = whole.feed(&bytes).collect();
            let mut chunked = UartDecoder::new();
            let mut got = Vec::new();
            let mut rest: &[u8] = &bytes;
            for cut in cuts {
                let (head, tail) = rest.split_at(cut.min(rest.len()));
                got.extend(chunked.feed(head));
                rest = tail;
            }
            got.extend(chunked.feed(rest));
            prop_assert_eq!(got, expected);
            prop_assert_eq!(chunked.counters(), whole.counters());
        }

        #[test]
        fn never_panics_and_never_passes_bad_padding(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
            let mut decoder = UartDecoder::new();
            for frame in decoder.feed(&bytes) {
                prop_assert!(frame.offset <= FIELD17_MASK && frame.beam_word <= FIELD17_MASK);
            }
            let c = decoder.counters();
            prop_assert!(c.bytes_dropped <= bytes.len() as u64);
        }

        /// Synchronised streams of consistent frames, timestamps rising, whose blocks
        /// sometimes carry bad padding: what comes out is the good frames in order, never a bad one, and at
        /// least every good frame that follows a sync frame with no bad block between.
        #[test]
        fn bad_padding_is_never_passed_once_synced(
            blocks in proptest::collection::vec(
                (0u8..0xFF, any::<u16>(), 0u32..=FIELD17_MASK, 0u32..100_000, 0u8..8, 0u8..20),
                1..80,
            )
        ) {
            let mut bytes = SYNC_FRAME.to_vec();
            let mut good = Vec::new();
            let mut after_sync = Vec::new();
            let mut synced = true;
            let mut timestamp = 0x12_3456u32;
            for &(b0, width, offset, step, padding_bit, kind) in &blocks {
                timestamp = (timestamp + step) & TIMESTAMP_MASK;
                let frame = consistent(b0, width, offset, timestamp);
                let mut encoded = frame.encode();
                match kind {
                    // A bad padding bit in the offset's or the beam word's top byte.
                    0 | 1 => encoded[if kind == 0 { 5 } else { 8 }] |= 2 << (padding_bit % 7),
                    2 => {
                        bytes.extend_from_slice(&SYNC_FRAME);
                        synced = true;
                    }
                    _ => {}
                }
                if kind < 2 {
                    synced = false;
                } else {
                    good.push(frame);
                    if synced {
                        after_sync.push(frame);
                    }
                }
                bytes.extend_from_slice(&encoded);
            }
            let mut decoder = UartDecoder::new();
            let got: Vec<_> = decoder.feed(&bytes).collect();
            prop_assert!(is_subsequence(&got, &good), "{:?} not within {:?}", got, good);
            prop_assert!(is_subsequence(&after_sync, &got));
            let c = decoder.counters();
            prop_assert_eq!(c.bytes_in, 12 * (c.frames + c.sync_frames) + c.bytes_dropped + decoder.pending_bytes() as u64);
        }
    }

    /// A frame with consistent fields: the channel's beam word at `offset`, or no offset
    /// without a channel.
    fn consistent(b0: u8, width: u16, offset: u32, timestamp: u32) -> PulseFrame {
        let n_poly = b0 >> 2;
        let offset = if n_poly & 0x20 == 0 { offset } else { 0 };
        PulseFrame {
            sensor: b0 & 3,
            n_poly,
            width,
            offset,
            beam_word: lfsr::jump_from_one(n_poly, offset).unwrap_or(0),
            timestamp,
        }
    }

    fn is_subsequence(part: &[PulseFrame], whole: &[PulseFrame]) -> bool {
        let mut rest = whole.iter();
        part.iter().all(|p| rest.any(|w| w == p))
    }

    /// Frames of one sweep after another, as a deck sends them: channel 1, timestamps
    /// rising by 5 000 ticks, every other frame with its offset.
    fn sweep_frames(n: usize) -> Vec<PulseFrame> {
        (0..n)
            .map(|i| {
                let b0 = if i % 4 == 0 {
                    0x80 | (i % 4) as u8
                } else {
                    (i % 4) as u8
                };
                let offset = if i % 2 == 1 {
                    20_000 + 37 * i as u32
                } else {
                    0
                };
                consistent(
                    b0,
                    0x120,
                    offset,
                    (0x12_3456 + 5_000 * i as u32) & TIMESTAMP_MASK,
                )
            })
            .collect()
    }

    #[test]
    fn a_lost_byte_is_realigned_without_a_sync_frame() {
        let frames = sweep_frames(12);
        let mut bytes = stream(&frames);
        bytes.remove(FRAME_LEN + 12 * 4 + 7); // inside frame 4
        let mut decoder = UartDecoder::new();
        let got: Vec<_> = decoder.feed(&bytes).collect();
        let mut expected = frames.clone();
        expected.remove(4);
        assert_eq!(got, expected);
        let c = decoder.counters();
        assert_eq!((c.resyncs, c.realignments, c.sync_frames), (1, 1, 1));
        assert_eq!(c.bytes_dropped, 11);
        assert_eq!(decoder.pending_bytes(), 0);
    }

    #[test]
    fn three_inserted_bytes_are_not_taken_for_frames() {
        // A shift by three bytes keeps the padding of these frames zero (the width's top
        // byte is 1); the fields' consistency is what tells.
        let frames = sweep_frames(16);
        let mut bytes = stream(&frames);
        let at = FRAME_LEN + 12 * 5;
        bytes.splice(at..at, [0x01, 0x20, 0x01]);
        let mut decoder = UartDecoder::new();
        let got: Vec<_> = decoder.feed(&bytes).collect();
        assert!(is_subsequence(&got, &frames), "{got:?}");
        assert_eq!(got.len(), frames.len(), "{got:?}");
        assert_eq!(decoder.counters().realignments, 1);
    }

    #[test]
    fn a_beam_word_that_contradicts_its_offset_loses_the_alignment() {
        let frames = sweep_frames(10);
        let mut bytes = stream(&frames);
        bytes[FRAME_LEN + 12 * 3 + 6] ^= 0x10; // frame 3's beam word (it has an offset)
        let mut decoder = UartDecoder::new();
        let got: Vec<_> = decoder.feed(&bytes).collect();
        let mut expected = frames.clone();
        expected.remove(3);
        assert_eq!(got, expected);
        assert_eq!(decoder.counters().resyncs, 1);
        let no_channel_with_offset = PulseFrame {
            n_poly: 0x20,
            offset: 5,
            ..frames[0]
        };
        assert!(!no_channel_with_offset.is_consistent());
        assert!(frames.iter().all(PulseFrame::is_consistent));
    }

    #[test]
    fn a_long_pause_is_confirmed_and_nothing_is_lost() {
        let mut frames = sweep_frames(10);
        for frame in &mut frames[5..] {
            frame.timestamp = (frame.timestamp + 4_800_000) & TIMESTAMP_MASK; // 0.2 s later
        }
        let bytes = stream(&frames);
        let mut decoder = UartDecoder::new();
        let got: Vec<_> = decoder.feed(&bytes).collect();
        assert_eq!(got, frames);
        let c = decoder.counters();
        assert_eq!((c.resyncs, c.realignments, c.bytes_dropped), (1, 1, 0));
    }
}
