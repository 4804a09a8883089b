//! Offline candidate maps, per view: rendering a 516 × 386 depth image of the bundled test
//! block by ray casting, the analytic suction and parallel-jaw candidates of that view, and
//! running an FC-GQ-CNN on it with tract, on the whole view and on the window that holds the
//! part's cells and their receptive field (what precompute runs). The shipped model is
//! always measured; set `PINPOINT_GQCNN_MODEL` to another ONNX file (for example the Dex-Net
//! 4.0 suction model converted by `tools/dexnet_to_onnx.py`) to measure it too. Also the
//! mesh's check of one network candidate and the seal coverage of the teaching views.

use criterion::{criterion_group, criterion_main, Criterion};
use grasp::render;
use grasp::Gqcnn;
use grasp::TestBlock;
use grasp::ViewSphere;
use grasp::{CandidateConfig, Scene};
use shm_types::Grippers;
use std::hint::black_box;
use std::path::Path;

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
    // One contact on the block's top face: the compliant cup's seal, and the robust seal
    // of the analytic quality (8 perturbed seals).
    let config = CandidateConfig::default();
    let (p, up) = (
        nalgebra::Point3::new(-0.012, 0.0, 0.04),
        nalgebra::Vector3::z(),
    );
    group.bench_function("compliant_cup_seal", |b| {
        b.iter(|| black_box(scene.cup_seal(&p, &up, &config.cup)))
    });
    group.bench_function("robust_suction_quality_8", |b| {
        b.iter(|| black_box(scene.robust_suction_quality(&p, &up, &config)))
    });
    // The mesh's check of one network candidate (grasp::AnalyticCheck, 16 draws): one that
    // seals (every draw made) and one in the air beside the block (it stops after 4).
    let check = grasp::AnalyticCheck::default();
    for (name, at) in [
        ("sealing", [-0.012, 0.0, 0.04]),
        ("failing", [0.3, 0.0, 0.04]),
    ] {
        let candidate = grasp::Candidate::straight_down(shm_types::Gripper::Suction, at, 0.9);
        group.bench_function(format!("analytic_check/{name}"), |b| {
            b.iter(|| {
                let mut one = [candidate];
                black_box(scene.check_suction_candidates(&mut one, &check, &config, &[]));
                one
            })
        });
    }
    // The seal coverage of the teaching views (2 000 surface points, 2 threads).
    let mesh = TestBlock::default().mesh();
    let teaching = ViewSphere::teaching_default().views();
    group.bench_function("seal_coverage_2000", |b| {
        b.iter(|| {
            black_box(grasp::seal_coverage(
                &scene,
                &mesh,
                &teaching,
                &config,
                &grasp::CoverageConfig::default(),
            ))
        })
    });
    let rendered = render(&scene, &view, 0.0, 1);
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/fcgqcnn_suction.onnx");
    let mut models = vec![("shipped", shipped)];
    match std::env::var_os("PINPOINT_GQCNN_MODEL") {
        Some(path) => models.push(("given", path.into())),
        None => eprintln!(
            "view/fc_gqcnn_*/given skipped: set PINPOINT_GQCNN_MODEL to an ONNX FC-GQ-CNN"
        ),
    }
    for (name, path) in models {
        let model = Gqcnn::load(&path, 516, 386).unwrap();
        group.bench_function(format!("fc_gqcnn_516x386/{name}"), |b| {
            b.iter(|| black_box(model.run(&rendered.depth, 0.0).unwrap()))
        });
        let span = model.part_cells(&rendered.part_mask, 516, 386).unwrap();
        let size = model.window_size(&span);
        let window = model.window_for(&span, size, 516, 386);
        let windowed = model.resized(size.0, size.1).unwrap();
        let (rows, cols) = model.output_cells().unwrap();
        eprintln!("{name}: part window {} × {} px", size.0, size.1);
        group.bench_function(format!("fc_gqcnn_part_window/{name}"), |b| {
            b.iter(|| {
                black_box(
                    windowed
                        .run_window(&rendered.depth, 0.0, window, rows, cols)
                        .unwrap(),
                )
            })
        });
    }
    group.finish();
}

criterion_group!(benches, views);
criterion_main!(benches);
