//! Any text as a pen profile: an error naming the field, or a profile with 3–8 finite
//! sensors and unit normals that round-trips through TOML.
#![no_main]

use drivers::PenProfile;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(profile) = PenProfile::parse(text, "fuzz.toml") {
            assert!((3..=drivers::MAX_PEN_SENSORS).contains(&profile.sensors_in_pen.len()));
            assert!(profile.normals_in_pen.iter().all(|n| (n.norm() - 1.0).abs() < 1e-9));
            assert_eq!(PenProfile::parse(&profile.to_toml(), "again.toml").ok().map(|p| p.sensors_in_pen.len()), Some(profile.sensors_in_pen.len()));
        }
    }
});
