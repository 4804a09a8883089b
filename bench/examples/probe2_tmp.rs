use grasp::*;
use pinpoint_bench::{synthetic_candidates, synthetic_surface_candidates};
fn main() {
    for (name, f) in [
        (
            "volume",
            synthetic_candidates as fn(usize, u64) -> Candidates,
        ),
        ("surface", synthetic_surface_candidates),
    ] {
        for n in [3_600usize, 10_000, 100_000, 1_000_000] {
            let c = f(n, 42);
            for cell in [0.01, 0.005, 0.0033] {
                let index = CandidateIndex::build(&c, cell);
                let mut top = TopK::<5>::default();
                let mut times = Vec::new();
                for rep in 0..3 {
                    for i in 0..64 {
                        let x = -0.035 + 0.0011 * i as f64;
                        let z = if name == "surface" {
                            if x < 0.0125 {
                                0.043
                            } else {
                                0.028
                            }
                        } else {
                            0.043
                        };
                        let q = TipQuery {
                            tip_in_object: [x, 0.005, z],
                            epsilon_m: 0.05,
                            gripper_mask: 0b10,
                        };
                        let t = std::time::Instant::now();
                        std::hint::black_box(index.top_k(&q, &mut top));
                        if rep > 0 {
                            times.push(t.elapsed().as_secs_f64() * 1e6);
                        }
                    }
                }
                times.sort_by(f64::total_cmp);
                println!(
                    "{name} n {n} cell {cell}: median {:.1} µs p90 {:.1}",
                    times[times.len() / 2],
                    times[times.len() * 9 / 10]
                );
            }
        }
    }
}
