//! The suction FC-GQ-CNN the project ships (`models/fcgqcnn_suction.onnx`), run by tract:
//! it predicts the analytic robust seal of parts it never saw (generated from seeds outside
//! its training and test ranges), and of whole families it never saw, with AUC ≥ 0.85, and
//! on a whole rendered view its best grasp is on a top face, seals, and has a calibrated q.

use grasp::render;
use grasp::DepthImage;
use grasp::Gqcnn;
use grasp::Scene;
use grasp::TestBlock;
use grasp::ViewSphere;
use grasp::{generate_dataset, roc_auc, DatasetConfig, PATCH_PX};
use shm_types::Gripper;
use std::path::{Path, PathBuf};

#[path = "common/window.rs"]
mod window;

fn model_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/fcgqcnn_suction.onnx")
}

/// AUC of the shipped model's seal prediction on `config`'s patches, with the patch and
/// positive counts.
fn held_out_auc(model: &Gqcnn, config: &DatasetConfig) -> (f64, usize, usize) {
    let held_out = generate_dataset(config, &|_, _| {});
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
    (
        roc_auc(&scores, &positives).unwrap(),
        held_out.len(),
        sealing,
    )
}

#[test]
fn shipped_model_predicts_the_robust_seal_of_unseen_parts() {
    let model = Gqcnn::load(&model_path(), PATCH_PX, PATCH_PX).unwrap();
    let c = model.contract();
    assert_eq!(c.gripper, Gripper::Suction);
    assert_eq!(
        (c.receptive_field_px, c.stride_px, c.offset_px),
        (32, 4, 16)
    );
    assert!(c.seal_only);
    // Parts 300 000.. of the training families: neither training (0..) nor the card's
    // test set (100 000..).
    let (auc, patches, sealing) = held_out_auc(
        &model,
        &DatasetConfig {
            first_seed: 300_000,
            parts: 27,
            views_per_part: 2,
            patches_per_view: 50,
            ..DatasetConfig::default()
        },
    );
    eprintln!(
        "unseen parts of the training families: {patches} patches, {sealing} sealing; AUC {auc:.3}"
    );
    assert!(sealing >= 30, "{sealing} positives");
    assert!(auc >= 0.85, "AUC {auc}");
}

#[test]
fn shipped_model_generalises_to_families_it_never_saw() {
    let model = Gqcnn::load(&model_path(), PATCH_PX, PATCH_PX).unwrap();
    // The held-out families (hex bars, frames), from seeds the card's test set did not use.
    let (auc, patches, sealing) = held_out_auc(
        &model,
        &DatasetConfig {
            first_seed: 400_000,
            parts: 30,
            views_per_part: 2,
            patches_per_view: 60,
            families: grasp::HELD_OUT_FAMILIES
                .iter()
                .map(|f| f.to_string())
                .collect(),
            ..DatasetConfig::default()
        },
    );
    eprintln!("held-out families: {patches} patches, {sealing} sealing; AUC {auc:.3}");
    assert!(sealing >= 20, "{sealing} positives");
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
    // The best cell on the part is a grasp that holds: the ray through its pixel hits an
    // upward face at one of the block's two top heights (0.040 m, the lower step 0.025 m),
    // where the analytic robust seal (16 perturbations of 2 mm, 2°) is at least 0.5 and
    // within 0.2 of the network's q (the model is calibrated).
    let block = TestBlock::default();
    let origin = nalgebra::Point3::from(view.object_from_view.translation.vector);
    let dir = view.object_from_view.rotation * view.intrinsics.ray(u as f64, v as f64);
    let (t, normal) = scene
        .cast_part(&origin, &dir, 10.0)
        .expect("the pixel sees the part");
    let hit = origin + dir * t;
    let robust = scene.robust_seal(
        &hit,
        &normal,
        &grasp::CandidateConfig::default().cup,
        &grasp::Perturbation::new((0.002, 2f64.to_radians()), 16, 0),
    );
    eprintln!(
        "best on-part cell ({h}, {w}) at ({u}, {v}), q {q:.3}, hits ({:.4}, {:.4}, {:.4}) m, robust seal {robust:.2}",
        hit.x, hit.y, hit.z
    );
    assert!(normal.z > 0.99, "normal {normal:?}");
    assert!(
        [block.height, block.step_height]
            .iter()
            .any(|z| (hit.z - z).abs() < 1e-3),
        "hit at z {}",
        hit.z
    );
    assert!(hit.y.abs() <= block.depth / 2.0, "hit at y {}", hit.y);
    assert!(robust >= 0.5, "robust seal {robust}");
    assert!(
        (f64::from(q) - robust).abs() <= 0.2,
        "q {q} against {robust}"
    );
}

#[test]
fn a_window_around_the_part_gives_the_whole_views_cells() {
    let model = Gqcnn::load(&model_path(), 516, 386).unwrap();
    assert_eq!(model.output_cells().unwrap(), (89, 122));
    let share = window::check_part_windows(&model, 7);
    assert!(share < 0.35, "{share}");
}

#[test]
fn the_shipped_bytes_are_the_recorded_training_run_s_and_name_the_cup_they_rate() {
    // The training script records the sha256 of the model it writes in its report
    // (models/fcgqcnn_suction.json, beside the model, with the run's losses and AUCs);
    // models/MODEL_CARD.md gives the command. A model trained again, or edited, that is not
    // the recorded run fails here.
    use sha2::Digest;
    let bytes = std::fs::read(model_path()).unwrap();
    let digest: String = sha2::Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    let report_path = model_path().with_extension("json");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report_path).unwrap()).unwrap();
    assert_eq!(
        report["model_sha256"].as_str(),
        Some(digest.as_str()),
        "{} does not record these bytes",
        report_path.display()
    );
    assert!(report["history"].as_array().is_some_and(|h| !h.is_empty()));
    let card = std::fs::read_to_string(model_path().with_file_name("MODEL_CARD.md")).unwrap();
    assert!(card.contains(&digest), "MODEL_CARD.md names another sha256");
    // Its metadata says which cup it rates: the built-in 10 mm one.
    let model = Gqcnn::load(&model_path(), PATCH_PX, PATCH_PX).unwrap();
    assert!(model.contract().seal_only);
    let cup = model
        .contract()
        .cup_radius_m
        .expect("the model names its cup");
    assert_eq!(cup, grasp::SuctionCup::default().radius_m);
}
