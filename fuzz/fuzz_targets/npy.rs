//! Any bytes as a `.npy` array: an error naming the byte, or an array whose size matches
//! its shape; sizes never cause huge allocations.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(array) = grasp::parse_npy(data, "fuzz.npy") {
        assert_eq!(array.data.len(), array.shape.iter().product::<usize>());
    }
});
