//! Any text as a stations file: an error or a valid set, never a panic; NaN is refused.
#![no_main]

use drivers::StationSet;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(set) = StationSet::parse(text, "fuzz.yaml") {
            for s in &set.stations {
                assert!(s.tracker_from_station.translation.vector.iter().all(|v| v.is_finite()));
            }
        }
    }
});
