//! Any text as a cell file: an error naming the field, or a cell whose poses are finite
//! and whose ε is in range.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pinpoint::cell::Cell;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(cell) = Cell::parse(text, "fuzz.toml") {
            assert!(cell.epsilon_m > 0.0 && cell.epsilon_m <= 1.0);
            assert!(cell.robot_from_camera.translation.vector.iter().all(|v| v.is_finite()));
            assert!(cell.alternatives <= 4, "at most MAX_ALTERNATIVES");
        }
    }
});
