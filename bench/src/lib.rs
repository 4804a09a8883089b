//! Helpers of the benchmarks: synthetic candidate sets of any size.

use grasp::Candidate;
use grasp::Candidates;

/// `n` suction candidates spread over a 75 × 30 × 40 mm box (the test block's size), with
/// qualities in 0..1, from a fixed seed.
pub fn synthetic_candidates(n: usize, seed: u64) -> Candidates {
    let mut state = seed;
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut c = Candidates::default();
    for _ in 0..n {
        let position = [
            0.075 * next() - 0.0375,
            0.030 * next() - 0.015,
            0.040 * next(),
        ];
        c.push(&Candidate {
            position,
            approach: [0.0, 0.0, -1.0],
            axis: [0.0; 3],
            quality: next(),
            width: 0.0,
            view: 0,
            pixel: [0.0; 2],
            gripper: shm_types::Gripper::Suction,
        });
    }
    c
}

/// `n` suction candidates on the test block's upward faces (`grasp::TestBlock::default()`):
/// the top face at 40 mm over x < 12.5 mm and the step at 25 mm beyond, each approached
/// straight down, with qualities in 0..1, from a fixed seed.
pub fn synthetic_surface_candidates(n: usize, seed: u64) -> Candidates {
    let mut state = seed;
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut c = Candidates::default();
    for _ in 0..n {
        let x = 0.075 * next() - 0.0375;
        let z = if x < 0.0125 { 0.04 } else { 0.025 };
        c.push(&Candidate {
            position: [x, 0.030 * next() - 0.015, z],
            approach: [0.0, 0.0, -1.0],
            axis: [0.0; 3],
            quality: next(),
            width: 0.0,
            view: 0,
            pixel: [0.0; 2],
            gripper: shm_types::Gripper::Suction,
        });
    }
    c
}
