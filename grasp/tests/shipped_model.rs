//! The suction FC-GQ-CNN the project ships (`models/fcgqcnn_suction.onnx`), run by tract:
//! it predicts the analytic robust seal of parts it never saw (generated from seeds outside
//! its training and test ranges) with AUC ≥ 0.85, and on a whole rendered view its best
//! grasp lies on the part's broad top.

use grasp::candidates::Scene;
use grasp::dataset::{generate, roc_auc, DatasetConfig, PATCH_PX};
use grasp::depth_image::DepthImage;
use grasp::gqcnn::{Gqcnn, GqcnnGripper};
use grasp::part::TestBlock;
use grasp::render::render;
use grasp::views::ViewSphere;
use std::path::{Path, PathBuf};

fn model_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/fcgqcnn_suction.onnx")
}

#[test]
fn shipped_model_predicts_the_robust_seal_of_unseen_parts() {
    let model = Gqcnn::load(&model_path(), PATCH_PX, PATCH_PX).unwrap();
    let c = model.contract();
    assert_eq!(c.gripper, GqcnnGripper::Suction);
    assert_eq!(
        (c.receptive_field_px, c.stride_px, c.offset_px),
        (32, 4, 16)
    );
    assert!(c.seal_only);
    // Parts 300 000.. : neither training (0..) nor the card's test set (100 000..).
    let held_out = generate(
        &DatasetConfig {
            first_seed: 300_000,
            parts: 21,
            views_per_part: 2,
            patches_per_view: 50,
            ..DatasetConfig::default()
        },
        &|_, _| {},
    );
    let mut scores = Vec::with_capacity(held_out.len());
    for i in 0..held_out.len() {
        let patch = DepthImage {
            width: PATCH_PX,
            height: PATCH_PX,
            depth_m: held_out.patches[i * PATCH_PX * PATCH_PX..(i + 1) * PATCH_PX * PATCH_PX]
                .to_vec(),
        };
        let map = model.run(&patch, 0.0).unwrap();
        assert_eq!((map.rows, map.cols), (1, 1));
        scores.push(f64::from(map.at(0, 0, 0)));
    }
    let positives: Vec<bool> = held_out.labels.iter().map(|l| *l >= 0.5).collect();
    let sealing = positives.iter().filter(|p| **p).count();
    let auc = roc_auc(&scores, &positives).unwrap();
    eprintln!(
        "held-out: {} patches of 21 unseen parts, {sealing} sealing; AUC {auc:.3}",
        held_out.len()
    );
    assert!(sealing >= 30, "{sealing} positives");
    assert!(auc >= 0.85, "AUC {auc}");
}

#[test]
fn shipped_model_rates_a_whole_view_and_likes_the_block_top() {
    let scene = Scene::new(&TestBlock::default().mesh()).unwrap();
    let view = ViewSphere::dexnet_default().views()[0];
    let rendered = render(&scene, &view, 0.0, 1);
    let model = Gqcnn::load(&model_path(), 516, 386).unwrap();
    let map = model.run(&rendered.depth, 0.0).unwrap();
    assert_eq!((map.rows, map.cols), (89, 122));
    let on_part = |u: usize, v: usize| rendered.part_mask[v * 516 + u];
    let (_, h, w, q) = map.best(on_part).unwrap();
    let (u, v) = map.pixel(h, w);
    // The best cell on the part lies on the tall top face: the ray through its pixel hits
    // the mesh at the top's height (0.040 m; the lower step's top is at 0.025 m), on an
    // upward face, between the chamfer and the step (x from −0.0325 to 0.0125 m).
    let block = TestBlock::default();
    let origin = nalgebra::Point3::from(view.object_from_view.translation.vector);
    let dir = view.object_from_view.rotation * view.intrinsics.ray(u as f64, v as f64);
    let (t, normal) = scene
        .cast_part(&origin, &dir, 10.0)
        .expect("the pixel sees the part");
    let hit = origin + dir * t;
    eprintln!(
        "best on-part cell ({h}, {w}) at ({u}, {v}), q {q:.3}, hits ({:.4}, {:.4}, {:.4}) m",
        hit.x, hit.y, hit.z
    );
    assert!(q > 0.5);
    assert!((hit.z - block.height).abs() < 1e-3, "hit at z {}", hit.z);
    assert!(normal.z > 0.99, "normal {normal:?}");
    let top_x = -block.length / 2.0 + block.chamfer..block.length / 2.0 - block.step_length;
    assert!(top_x.contains(&hit.x), "hit at x {}", hit.x);
    assert!(hit.y.abs() <= block.depth / 2.0, "hit at y {}", hit.y);
}
