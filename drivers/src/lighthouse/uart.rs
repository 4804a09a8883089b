//! The Bitcraze Lighthouse-deck FPGA UART stream: 12-byte little-endian frames (DESIGN §4).
//!
//! The decoder is a pure state machine: [`UartDecoder::feed`] takes any chunk of bytes and
//! yields the complete frames in it, keeping a partial frame across calls, so every chunking
//! of a stream gives the same frames. It starts unsynchronised and syncs on the all-0xFF
//! frame the FPGA sends twice a second; a frame whose padding bits are not zero means the
//! byte alignment was lost, so it and everything up to the next all-0xFF frame is dropped
//! and counted.

/// Length of one frame on the wire (bytes).
pub const FRAME_LEN: usize = 12;

/// Mask of the 17 significant bits of the offset and beam-word fields.
const FIELD17_MASK: u32 = 0x1_FFFF;

/// One decoded pulse frame: a photodiode hit by a base-station sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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
    /// Bytes discarded while searching for sync (before the first sync and after each loss).
    pub bytes_dropped: u64,
    /// Times synchronisation was lost because of bad padding.
    pub resyncs: u64,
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
    counters: UartCounters,
}

impl UartDecoder {
    /// A decoder that waits for the first all-0xFF frame before delivering anything.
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

    /// Consumes one byte; returns a frame when it completes one.
    fn push(&mut self, byte: u8) -> Option<PulseFrame> {
        if !self.synced {
            return self.search(byte);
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
        match parse_block(&self.pending) {
            Block::Sync => {
                self.counters.sync_frames += 1;
                None
            }
            Block::Pulse(frame) => {
                self.counters.frames += 1;
                Some(frame)
            }
            Block::BadPadding => {
                // Keep the block's trailing 0xFF bytes: they may begin the sync frame we
                // resynchronise on.
                let trailing = self
                    .pending
                    .iter()
                    .rev()
                    .take_while(|&&b| b == 0xFF)
                    .count();
                self.synced = false;
                self.counters.resyncs += 1;
                self.counters.bytes_dropped += (FRAME_LEN - trailing) as u64;
                self.ff_run = trailing;
                None
            }
        }
    }

    /// Bytes held in the decoder, not yet accounted as frame, sync frame or dropped; with
    /// the counters, `bytes_in = 12·(frames + sync_frames) + bytes_dropped + pending`.
    pub fn pending_bytes(&self) -> usize {
        if self.synced {
            self.pending_len
        } else {
            self.ff_run
        }
    }

    /// Unsynchronised: waits for a run of at least 12 0xFF bytes followed by another byte,
    /// which is the first byte of the next frame. Waiting for the end of the run keeps a
    /// 0xFF that ends the previous frame from shifting the alignment by one byte.
    fn search(&mut self, byte: u8) -> Option<PulseFrame> {
        if byte == 0xFF {
            self.ff_run += 1;
            return None;
        }
        if self.ff_run >= FRAME_LEN {
            self.counters.bytes_dropped += (self.ff_run - FRAME_LEN) as u64;
            self.counters.sync_frames += 1;
            self.ff_run = 0;
            self.synced = true;
            self.pending_len = 0;
            return self.push(byte);
        }
        // The short run of 0xFF and this byte are lost.
        self.counters.bytes_dropped += self.ff_run as u64 + 1;
        self.ff_run = 0;
        None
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
        while self.pos < self.bytes.len() {
            let byte = self.bytes[self.pos];
            self.pos += 1;
            if let Some(frame) = self.decoder.push(byte) {
                return Some(frame);
            }
        }
        None
    }
}

impl Drop for Frames<'_> {
    fn drop(&mut self) {
        for &byte in &self.bytes[self.pos..] {
            let _ = self.decoder.push(byte);
        }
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

        /// Synchronised streams whose blocks sometimes carry bad padding: exactly the blocks
        /// before the first bad one after each sync frame come out. (First bytes stop below
        /// 0xFF: while searching, a 0xFF right after a sync frame counts as part of its run.)
        #[test]
        fn bad_padding_is_never_passed_once_synced(
            blocks in proptest::collection::vec(
                (0u8..0xFF, any::<u16>(), 0u32..=FIELD17_MASK, 0u32..=FIELD17_MASK, 0u32..0x100_0000, 0u8..8, 0u8..20),
                1..80,
            )
        ) {
            let mut bytes = SYNC_FRAME.to_vec();
            let mut expected = Vec::new();
            let mut synced = true;
            for &(b0, width, offset, beam_word, timestamp, padding_bit, kind) in &blocks {
                let frame = PulseFrame { sensor: b0 & 3, n_poly: b0 >> 2, width, offset, beam_word, timestamp };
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
                let bad = kind < 2;
                if bad {
                    synced = false;
                } else if synced {
                    expected.push(frame);
                }
                bytes.extend_from_slice(&encoded);
            }
            let mut decoder = UartDecoder::new();
            let got: Vec<_> = decoder.feed(&bytes).collect();
            for frame in &got {
                prop_assert!(frame.offset <= FIELD17_MASK && frame.beam_word <= FIELD17_MASK);
            }
            prop_assert_eq!(got, expected);
            let bad_blocks = blocks.iter().filter(|b| b.6 < 2).count();
            prop_assert!(decoder.counters().resyncs as usize <= bad_blocks);
        }
    }
}
