//! Any bit sequence into the OOTX decoder: no panic; an accepted frame's CRC matches and a
//! re-encoded frame decodes to the same payload.
#![no_main]

use drivers::{encode_frame, BaseStationInfo, OotxDecoder};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut decoder = OotxDecoder::new();
    for byte in data {
        for i in 0..8 {
            if let Some(Ok(payload)) = decoder.push_bit(byte >> i & 1 == 1) {
                let _ = BaseStationInfo::parse(payload.as_slice());
                let mut again = OotxDecoder::new();
                let back = encode_frame(payload.as_slice()).into_iter().find_map(|b| again.push_bit(b));
                assert_eq!(back.and_then(Result::ok).map(|p| p.as_slice().to_vec()), Some(payload.as_slice().to_vec()));
            }
        }
    }
});
