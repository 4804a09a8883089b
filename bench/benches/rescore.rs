//! UGM re-scoring of one pen sample: the grid index against the brute-force reference,
//! 10 k, 100 k and 1 M candidates over the test block's volume, ε = 5 cm, top 5; and the
//! index with the approach check (the test block's mesh and a bin wall 5 mm from its end,
//! as `pinpoint demo`'s cell) over 1 M candidates on the block's upward faces.

use criterion::BatchSize;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use grasp::{brute_force_top_k, CandidateIndex, TipQuery, TopK};
use grasp::{ApproachCheck, BinBox, CellObstacles, CollisionCache, GripperModel, TestBlock};
use pinpoint_bench::{synthetic_candidates, synthetic_surface_candidates};
use std::hint::black_box;

/// Suction candidates within 5 cm of `tip_in_object` (m).
fn query(tip_in_object: [f64; 3]) -> TipQuery {
    TipQuery {
        tip_in_object,
        epsilon_m: 0.05,
        gripper_mask: 0b10,
    }
}

fn rescore(c: &mut Criterion) {
    let mut group = c.benchmark_group("ugm_rescore");
    for n in [10_000usize, 100_000, 1_000_000] {
        let candidates = synthetic_candidates(n, 42);
        let cell_m: f64 = std::env::var("CELL_M")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(0.01);
        let index = CandidateIndex::build(&candidates, cell_m);
        // Tips on a path over the top face, as the pen moves.
        let tips: Vec<[f64; 3]> = (0..64)
            .map(|i| [-0.03 + 0.001 * i as f64, 0.005, 0.043])
            .collect();
        let mut top = TopK::<5>::default();
        let mut k = 0;
        group.bench_with_input(BenchmarkId::new("indexed", n), &n, |b, _| {
            b.iter(|| {
                k = (k + 1) % tips.len();
                black_box(index.top_k(&query(tips[k]), &mut top))
            })
        });
        group.bench_with_input(BenchmarkId::new("brute_force", n), &n, |b, _| {
            b.iter(|| {
                k = (k + 1) % tips.len();
                black_box(brute_force_top_k(&candidates, &query(tips[k]), &mut top))
            })
        });
    }
    group.finish();
}

/// The demo cell's obstacles in the object frame (robot frame = object frame here): a bin
/// 200 × 100 × 125 mm whose −x wall stands 5 mm beyond the block's end.
fn demo_bin() -> CellObstacles {
    CellObstacles {
        table: Some(grasp::TablePlane {
            point_in_robot: nalgebra::Point3::origin(),
            normal_in_robot: nalgebra::Vector3::z(),
        }),
        bin: Some(BinBox {
            robot_from_bin: nalgebra::Isometry3::translation(0.0575, 0.0, 0.0),
            inner_size_m: [0.2, 0.1, 0.125],
            wall_thickness_m: 0.005,
        }),
    }
}

/// Runs `iterations` searches at the next tips of `tips` (from `*k` on), each timed on
/// its own into `per_sample_ns`; returns their total time.
fn timed_path(
    iterations: u64,
    k: &mut usize,
    tips: &[[f64; 3]],
    per_sample_ns: &mut Vec<u64>,
    mut search: impl FnMut([f64; 3]),
) -> std::time::Duration {
    let mut total = std::time::Duration::ZERO;
    for _ in 0..iterations {
        *k = (*k + 1) % tips.len();
        let start = std::time::Instant::now();
        search(tips[*k]);
        let took = start.elapsed();
        total += took;
        per_sample_ns.push(took.as_nanos() as u64);
    }
    total
}

/// Prints the median, p90 and maximum of the per-sample times after the first `skip`.
fn print_per_sample(label: &str, per_sample_ns: &mut [u64], skip: usize) {
    let from = skip.min(per_sample_ns.len());
    let times = &mut per_sample_ns[from..];
    times.sort_unstable();
    if times.is_empty() {
        return;
    }
    let at = |p: f64| times[((times.len() - 1) as f64 * p) as usize] as f64 / 1e3;
    println!(
        "ugm_rescore_collisions/{label} per pen sample over the path ({} searches): median {:.1} µs, p90 {:.1} µs, max {:.1} µs",
        times.len(),
        at(0.5),
        at(0.9),
        at(1.0)
    );
}

/// New collision checks per search, as the selector's `MAX_NEW_CHECKS_PER_SAMPLE`.
const MAX_NEW_CHECKS: u32 = 64;

fn rescore_with_collisions(c: &mut Criterion) {
    let mut group = c.benchmark_group("ugm_rescore_collisions");
    let n = 1_000_000;
    let candidates = synthetic_surface_candidates(n, 42);
    let index = CandidateIndex::build(
        &candidates,
        CandidateIndex::cell_size_for(&candidates, 0.05),
    );
    let mesh = TestBlock::default().mesh();
    let gripper = GripperModel::default();
    let check = || {
        let mut check = ApproachCheck::new(&mesh, &gripper, &gripper.tool, 0.1).unwrap();
        check.place_obstacles(&demo_bin(), &nalgebra::Isometry3::identity());
        check
    };
    // Tips on a path along the whole block, 3 mm over its top and its step, as the pen
    // moves over the part: past the end by the bin's wall (x < −17.5 mm refused) and the
    // step by the riser (12.5–22.5 mm refused by the part).
    let tips: Vec<[f64; 3]> = (0..64)
        .map(|i| {
            let x = -0.035 + 0.0011 * i as f64;
            [x, 0.005, if x < 0.0125 { 0.043 } else { 0.028 }]
        })
        .collect();
    let mut top = TopK::<5>::default();
    // Each search is timed on its own, so that the median per pen sample along the path
    // can be printed beside criterion's mean (the path's searches differ by two orders).
    let mut k = 0;
    let mut plain_ns: Vec<u64> = Vec::new();
    group.bench_with_input(BenchmarkId::new("indexed_without_check", n), &n, |b, _| {
        b.iter_custom(|iterations| {
            timed_path(iterations, &mut k, &tips, &mut plain_ns, |tip| {
                black_box(index.top_k(&query(tip), &mut top));
            })
        })
    });
    print_per_sample("indexed_without_check", &mut plain_ns, 0);
    // Warm: every verdict known (the selector's background sweep has run, as it does
    // within seconds of the start), the cache kept from sample to sample.
    let candidate_of_entry: std::sync::Arc<[u32]> = index.candidate_of_entry().into();
    let store = std::sync::Arc::new(grasp::CandidateStore {
        meta: grasp::StoreMeta {
            object_id: 1,
            mesh_hash: 0,
            model_hash: 0,
            model_name: "synthetic".into(),
            density_kg_m3: 0.0,
            intrinsics: grasp::Intrinsics::PHOXI,
            object_from_view: vec![nalgebra::Isometry3::identity()],
            gripper,
            symmetries: Vec::new(),
        },
        candidates: candidates.clone(),
    });
    let sweep_start = std::time::Instant::now();
    let mut cache = CollisionCache::new(check(), index.len())
        .with_sweep(
            &demo_bin(),
            &nalgebra::Isometry3::identity(),
            store,
            candidate_of_entry,
        )
        .unwrap();
    while !cache.complete() {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    println!(
        "ugm_rescore_collisions: the background sweep checked {n} candidates in {:.1} s",
        sweep_start.elapsed().as_secs_f64()
    );
    let mut warm_ns: Vec<u64> = Vec::new();
    group.bench_with_input(BenchmarkId::new("indexed_warm", n), &n, |b, _| {
        b.iter_custom(|iterations| {
            timed_path(iterations, &mut k, &tips, &mut warm_ns, |tip| {
                let mut filter = cache.filter(&candidates, MAX_NEW_CHECKS);
                black_box(index.top_k_admitted(&query(tip), &mut top, &mut filter));
                black_box(filter.refused);
            })
        })
    });
    // Leave out the first passes along the path, while the cache fills.
    print_per_sample("indexed_warm", &mut warm_ns, 8 * tips.len());
    // Cold: every sample with an empty cache, the first sample at a new place.
    group.bench_with_input(BenchmarkId::new("indexed_cold", n), &n, |b, _| {
        b.iter_batched(
            || CollisionCache::new(check(), index.len()),
            |mut cache| {
                k = (k + 1) % tips.len();
                let mut filter = cache.filter(&candidates, MAX_NEW_CHECKS);
                black_box(index.top_k_admitted(&query(tips[k]), &mut top, &mut filter));
                black_box(filter.refused);
                cache
            },
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, rescore, rescore_with_collisions);
criterion_main!(benches);
