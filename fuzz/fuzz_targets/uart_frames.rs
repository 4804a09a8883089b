//! Any bytes, any chunking: the deck decoder and the LH1/LH2/OOTX stages never panic, every
//! byte is accounted for, and no frame with bad padding is delivered.
#![no_main]

use drivers::{DecodedEvent, LighthouseDecoder};
use drivers::{UartDecoder, FRAME_LEN};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let split = data.first().map_or(1, |&b| usize::from(b).max(1));
    let mut uart = UartDecoder::new();
    for chunk in data.chunks(split) {
        for frame in uart.feed(chunk) {
            assert!(frame.offset < 1 << 17 && frame.beam_word < 1 << 17);
        }
    }
    let c = uart.counters();
    assert_eq!(c.bytes_in, FRAME_LEN as u64 * (c.frames + c.sync_frames) + c.bytes_dropped + uart.pending_bytes() as u64);
    // Building the LFSR tables once and cloning them keeps the run rate up.
    static TEMPLATE: std::sync::OnceLock<LighthouseDecoder> = std::sync::OnceLock::new();
    let mut decoder = TEMPLATE.get_or_init(|| LighthouseDecoder::new(0b1111, None, &[1])).clone();
    decoder.feed(data, |event| {
        if let DecodedEvent::Lh2(turn) = event {
            assert!((1..=16).contains(&turn.channel));
        }
    });
});
