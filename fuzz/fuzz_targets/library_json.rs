//! Any text as a grasp library: an error or a library whose every entry passes its checks
//! and which survives its own JSON bit for bit; never a panic, whatever the nesting depth.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pinpoint::library::GraspLibrary;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(library) = GraspLibrary::parse(text, "fuzz.json") {
            assert!(library.grasps.iter().all(|g| g.check().is_ok()));
            let again = serde_json::to_string(&library).unwrap();
            assert_eq!(GraspLibrary::parse(&again, "again.json").unwrap(), library);
        }
    }
});
