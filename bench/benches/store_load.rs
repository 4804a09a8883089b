//! Loading a candidate store at selector start-up, 1 M candidates: reading the `.ppc` file
//! (from the page cache), parsing and validating it (checksum, every field), and building
//! the spatial index the selector re-scores from. The README weighs memory-mapping the file
//! against these figures.

use criterion::{criterion_group, criterion_main, Criterion};
use grasp::CandidateIndex;
use grasp::Intrinsics;
use grasp::{CandidateStore, StoreMeta};
use nalgebra::Isometry3;
use pinpoint_bench::synthetic_candidates;
use std::hint::black_box;

fn store_load(c: &mut Criterion) {
    let store = CandidateStore {
        meta: StoreMeta {
            object_id: 1,
            mesh_hash: 0x1234,
            model_hash: 0,
            model_name: "analytic".into(),
            density_kg_m3: 1050.0,
            intrinsics: Intrinsics::PHOXI,
            object_from_view: vec![Isometry3::identity(); 36],
            gripper: grasp::GripperModel::default(),
            symmetries: Vec::new(),
        },
        candidates: synthetic_candidates(1_000_000, 42),
    };
    let bytes = store.to_bytes();
    let dir = std::env::temp_dir().join(format!("pinpoint-bench-store-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp folder");
    let path = dir.join("million.ppc");
    std::fs::write(&path, &bytes).expect("write the store");
    let mut group = c.benchmark_group("store_load_1m");
    group.sample_size(20);
    group.bench_function("read_file", |b| {
        b.iter(|| black_box(std::fs::read(&path).expect("read").len()))
    });
    group.bench_function("parse_and_validate", |b| {
        b.iter(|| {
            black_box(
                CandidateStore::from_bytes(&bytes, "million.ppc")
                    .expect("valid")
                    .candidates
                    .len(),
            )
        })
    });
    group.bench_function("build_index", |b| {
        b.iter(|| black_box(CandidateIndex::build(&store.candidates, 0.01)))
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, store_load);
criterion_main!(benches);
