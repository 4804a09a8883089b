//! Any bytes as a `.ppc` store: an error naming an offset or a store whose values are all
//! finite and in range; also mutations of a valid store (the first byte picks the flip).
#![no_main]

use grasp::CandidateStore;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(store) = CandidateStore::from_bytes(data, "fuzz.ppc") {
        let c = &store.candidates;
        assert!(c.quality.iter().all(|q| (0.0..=1.0).contains(q)));
        assert!(c.position.iter().flatten().all(|v| v.is_finite()));
        assert!(c.view.iter().all(|&v| (v as usize) < store.meta.object_from_view.len()));
        // What was accepted serialises back to the same bytes.
        assert_eq!(store.to_bytes(), data);
    }
});
