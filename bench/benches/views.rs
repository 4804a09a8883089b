//! Offline candidate maps, per view: rendering a 516 × 386 depth image of the bundled test
//! block by ray casting, the analytic suction and parallel-jaw candidates of that view, and
//! running an FC-GQ-CNN on it with tract. The network bench needs
//! a model: set `PINPOINT_GQCNN_MODEL` to an ONNX file (for example the Dex-Net 4.0 suction
//! model converted by `tools/dexnet_to_onnx.py`); without it only rendering is measured.

use criterion::{criterion_group, criterion_main, Criterion};
use grasp::render;
use grasp::Gqcnn;
use grasp::TestBlock;
use grasp::ViewSphere;
use grasp::{CandidateConfig, Scene};
use shm_types::Grippers;
use std::hint::black_box;

fn views(c: &mut Criterion) {
    let scene = Scene::new(&TestBlock::default().mesh()).unwrap();
    let view = ViewSphere::dexnet_default().views()[0];
    let mut group = c.benchmark_group("view");
    group.sample_size(20);
    group.bench_function("render_516x386", |b| {
        b.iter(|| black_box(render(&scene, &view, 0.0, 1)))
    });
    for grippers in [Grippers::Suction, Grippers::ParallelJaw] {
        let config = CandidateConfig {
            grippers,
            ..CandidateConfig::default()
        };
        group.bench_function(format!("analytic_{}", grippers.name()), |b| {
            b.iter(|| black_box(scene.view_candidates(&view, 0, &config)))
        });
    }
    match std::env::var_os("PINPOINT_GQCNN_MODEL") {
        Some(path) => {
            let model = Gqcnn::load(std::path::Path::new(&path), 516, 386).unwrap();
            let depth = render(&scene, &view, 0.0, 1).depth;
            group.bench_function("fc_gqcnn_516x386", |b| {
                b.iter(|| black_box(model.run(&depth, 0.0).unwrap()))
            });
        }
        None => eprintln!(
            "view/fc_gqcnn_516x386 skipped: set PINPOINT_GQCNN_MODEL to an ONNX FC-GQ-CNN"
        ),
    }
    group.finish();
}

criterion_group!(benches, views);
criterion_main!(benches);
