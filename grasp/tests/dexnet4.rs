//! The Dex-Net 4.0 FC-GQ-CNN converted by `tools/dexnet_to_onnx.py` (numpy, no TensorFlow)
//! and run by tract on the real PhoXi image: the maps TensorFlow computed are reproduced,
//! and after hole filling the best grasps lie on the objects.
//!
//! Needs ../shared/data (research-only weights, never committed) and Python with the
//! packages of tools/requirements.txt. Without the data the tests are skipped, and the skip
//! recorded for the run's summary; with the data, missing Python packages are a failure.

#[path = "../../tests/common/skip.rs"]
mod skip;

use grasp::{DepthImage, Mask};
use grasp::{Gqcnn, GqcnnError};
use shm_types::Gripper;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The shipped network's AUC against Dex-Net 4.0 on the four real PhoXi images, measured:
/// 3 214 cells, 169 Dex-Net positive, AUC 0.865 (95 % over 48 px tiles 0.800–0.915; image
/// by image 0.798, 0.947, 0.850, 0.908).
const PINNED_FOUR_IMAGE_AUC: f64 = 0.865;

#[path = "common/window.rs"]
mod window;

fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data")
}

fn tools() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tools")
}

/// Converts a model folder for `test`; `None`, with the skip recorded, when the data is
/// absent. Panics when the data is here but Python cannot convert it.
fn convert(test: &str, model: &str, out: &Path) -> Option<PathBuf> {
    let dir = shared().join("dexnet4").join(model);
    if !dir.is_dir() {
        skip::record(
            &format!("dexnet4::{test}"),
            &format!(
                "{} is absent (a fresh clone has no ../shared/data)",
                dir.display()
            ),
        );
        return None;
    }
    let python = Command::new("python3")
        .args(["-c", "import numpy, onnx"])
        .output();
    assert!(
        python.is_ok_and(|o| o.status.success()),
        "{} is here but python3 cannot import numpy and onnx: pip install -r tools/requirements.txt",
        dir.display()
    );
    let onnx = out.join(format!("{model}.onnx"));
    let status = Command::new("python3")
        .arg(tools().join("dexnet_to_onnx.py"))
        .arg(&dir)
        .arg(&onnx)
        .status()
        .unwrap();
    assert!(status.success(), "conversion failed");
    Some(onnx)
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pinpoint-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The candidate configuration with the cup of `assets/grippers/dexnet_suction.toml`, the
/// 15 mm cup Dex-Net's suction labels were computed for.
fn dexnet_cup_config() -> grasp::CandidateConfig {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/grippers/dexnet_suction.toml");
    let gripper = grasp::GripperModel::load(&file).unwrap();
    grasp::CandidateConfig {
        cup: gripper.cup,
        ..grasp::CandidateConfig::default()
    }
}

fn max_difference(map: &grasp::QualityMap, reference: &grasp::NpyArray, bins: usize) -> f64 {
    // Reference layout (H', W', K) or (H', W'); compare the full-patch rows.
    let mut worst = 0.0f64;
    for h in 0..map.rows {
        if 4 * h + 96 > 386 {
            continue;
        }
        for w in 0..map.cols {
            for k in 0..bins {
                let r = reference.data[(h * map.cols + w) * bins + k];
                worst = worst.max((f64::from(map.at(k, h, w)) - r).abs());
            }
        }
    }
    worst
}

#[test]
fn converted_suction_model_reproduces_tensorflow_and_finds_grasps_on_the_objects() {
    let dir = temp_dir("dexnet4-suction");
    let Some(onnx) = convert(
        "converted_suction_model_reproduces_tensorflow_and_finds_grasps_on_the_objects",
        "FC-GQCNN-4.0-SUCTION",
        &dir,
    ) else {
        return;
    };
    let data = shared();
    let depth = DepthImage::read_npy(&data.join("depth/phoxi_clutter_depth_0.npy")).unwrap();
    let mask = Mask::read_png(&data.join("depth/phoxi_clutter_segmask_0.png")).unwrap();
    assert_eq!((depth.width, depth.height), (516, 386));
    let model = Gqcnn::load(&onnx, depth.width, depth.height).unwrap();
    assert_eq!(model.contract().gripper, Gripper::Suction);
    assert_eq!(model.contract().stride_px, 4);

    // On the raw image: TensorFlow's map, to 1e-4.
    let map = model.run(&depth, 0.0).unwrap();
    assert_eq!((map.rows, map.cols, map.bins), (74, 106, 1));
    let reference = grasp::read_npy(&data.join("dexnet4/reference/suction_q_0.npy")).unwrap();
    let worst = max_difference(&map, &reference, 1);
    eprintln!("suction, raw image: largest difference from TensorFlow {worst:.2e}");
    assert!(worst < 1e-4, "{worst}");
    // Row 73 has no full patch: masked.
    assert!((0..map.cols).all(|w| map.at(0, 73, w) == 0.0));

    // Holes filled: the best cell lies on an object, and many on-object cells are good.
    assert!(depth.hole_fraction() > 0.25);
    let filled = depth.inpainted();
    let map = model.run(&filled, 0.0).unwrap();
    let (_, h, w, q) = map.best(|_, _| true).unwrap();
    let (u, v) = map.pixel(h, w);
    let good_on_objects = (0..map.rows)
        .flat_map(|h| (0..map.cols).map(move |w| (h, w)))
        .filter(|&(h, w)| {
            let (u, v) = map.pixel(h, w);
            mask.contains(u, v) && map.at(0, h, w) > 0.5
        })
        .count();
    eprintln!("suction, filled image: best cell ({h}, {w}) at pixel ({u}, {v}) q {q:.3}; {good_on_objects} on-object cells above 0.5");
    assert!(
        mask.contains(u, v),
        "best grasp at ({u}, {v}) is off the objects"
    );
    // The figures TESTING.md quotes, measured 2026-12-13 with tract 0.23.
    assert_eq!((h, w, u, v), (40, 28, 160, 208), "best cell");
    assert!((q - 0.950).abs() < 0.01, "best q {q}");
    assert!(
        (90..=100).contains(&good_on_objects),
        "{good_on_objects} good cells"
    );

    // gqcnn's own inpainting (autolab_core, TensorFlow's map on it): the same best cell,
    // q 0.939 and 90 good on-object cells. Its policy masks the last row and column.
    let gqcnn = grasp::read_npy(&data.join("dexnet4/reference/suction_q_inpainted_0.npy")).unwrap();
    assert_eq!(gqcnn.shape, vec![map.rows, map.cols]);
    let cells = (0..map.rows - 1).flat_map(|h| (0..map.cols - 1).map(move |w| (h, w)));
    let on_objects: Vec<(usize, usize, f64)> = cells
        .filter(|&(h, w)| {
            let (u, v) = map.pixel(h, w);
            mask.contains(u, v)
        })
        .map(|(h, w)| (h, w, gqcnn.data[h * map.cols + w]))
        .collect();
    let &(gh, gw, gq) = on_objects
        .iter()
        .max_by(|a, b| a.2.total_cmp(&b.2))
        .unwrap();
    let gqcnn_good = on_objects.iter().filter(|c| c.2 > 0.5).count();
    eprintln!("gqcnn's inpainting: best cell ({gh}, {gw}) q {gq:.3}; {gqcnn_good} on-object cells above 0.5");
    assert_eq!((gh, gw), (h, w), "gqcnn's best cell");
    assert!((gq - 0.939).abs() < 0.005, "gqcnn's best q {gq}");
    assert_eq!(gqcnn_good, 90);
    assert!(good_on_objects.abs_diff(gqcnn_good) <= 10);
}

#[test]
fn converted_parallel_jaw_model_reproduces_tensorflow() {
    let dir = temp_dir("dexnet4-pj");
    let Some(onnx) = convert(
        "converted_parallel_jaw_model_reproduces_tensorflow",
        "FC-GQCNN-4.0-PJ",
        &dir,
    ) else {
        return;
    };
    let data = shared();
    let depth = DepthImage::read_npy(&data.join("depth/phoxi_clutter_depth_0.npy")).unwrap();
    let model = Gqcnn::load(&onnx, depth.width, depth.height).unwrap();
    assert_eq!(model.contract().gripper, Gripper::ParallelJaw);
    assert_eq!(model.contract().angle_bins, 16);
    let depths = grasp::read_npy(&data.join("dexnet4/reference/pj_depths_0.npy")).unwrap();
    for bin in [0usize, 8, 15] {
        let map = model.run(&depth, depths.data[bin]).unwrap();
        assert_eq!((map.rows, map.cols, map.bins), (74, 106, 16));
        let reference =
            grasp::read_npy(&data.join(format!("dexnet4/reference/pj_q_0_bin{bin}.npy"))).unwrap();
        let worst = max_difference(&map, &reference, 16);
        eprintln!("parallel jaw, depth bin {bin}: largest difference from TensorFlow {worst:.2e}");
        assert!(worst < 1e-4, "bin {bin}: {worst}");
    }
}

#[test]
fn a_model_that_does_not_fit_is_refused_clearly() {
    let dir = temp_dir("dexnet4-contract");
    let Some(onnx) = convert(
        "a_model_that_does_not_fit_is_refused_clearly",
        "FC-GQCNN-4.0-SUCTION",
        &dir,
    ) else {
        return;
    };
    // Too small a view for the 96 px receptive field.
    let e = Gqcnn::load(&onnx, 80, 60).unwrap_err();
    assert!(matches!(e, GqcnnError::Mismatch { .. }), "{e}");
    assert!(e.to_string().contains("receptive field"), "{e}");
    // The same network without its contract metadata.
    let bare = dir.join("bare.onnx");
    let status = Command::new("python3")
        .args([
            "-c",
            "import onnx, sys; m = onnx.load(sys.argv[1]); del m.metadata_props[:]; onnx.save(m, sys.argv[2])",
        ])
        .arg(&onnx)
        .arg(&bare)
        .status()
        .unwrap();
    assert!(status.success());
    let e = Gqcnn::load(&bare, 516, 386).unwrap_err().to_string();
    assert!(
        e.contains("bare.onnx") && e.contains("pinpoint.contract"),
        "{e}"
    );
    // Not ONNX at all.
    let junk = dir.join("junk.onnx");
    std::fs::write(&junk, b"not a model").unwrap();
    let e = Gqcnn::load(&junk, 516, 386).unwrap_err().to_string();
    assert!(e.contains("junk.onnx"), "{e}");
}

#[test]
fn analytic_suction_quality_ranks_cells_like_dexnet_on_the_shared_meshes() {
    // The 36 rendered views of the default sphere of each of the four shared industrial
    // meshes, which neither network saw: does the analytic robust seal rank the cells
    // Dex-Net 4.0 rates q ≥ 0.5 above the others, and does Dex-Net rank the analytically
    // sealing ones first?
    let test = "analytic_suction_quality_ranks_cells_like_dexnet_on_the_shared_meshes";
    let meshes = shared().join("meshes");
    if !meshes.is_dir() {
        skip::record(
            &format!("dexnet4::{test}"),
            &format!("{} is absent", meshes.display()),
        );
        return;
    }
    let dir = temp_dir("agreement");
    let Some(onnx) = convert(test, "FC-GQCNN-4.0-SUCTION", &dir) else {
        return;
    };
    let views = grasp::sphere_views(1);
    let k = views[0].intrinsics;
    let model = Gqcnn::load(&onnx, k.width as usize, k.height as usize).unwrap();
    let config = grasp::CandidateConfig::default();
    let perturbation = (0.002, 2f64.to_radians());
    let mut all = grasp::CellScores::default();
    let mut scored = Vec::new();
    for name in grasp::SHARED_MESHES {
        let mesh = grasp::Mesh::load(&meshes.join(format!("{name}.obj")), 1.0).unwrap();
        let scene = grasp::Scene::with_density(&mesh, 1050.0).unwrap();
        let scores =
            grasp::suction_cell_scores(&scene, &views, &model, &config, perturbation, 16).unwrap();
        println!(
            "{name}: {} cells, {} Dex-Net positive, analytic AUC {:?}, Dex-Net AUC {:?}",
            scores.analytic.len(),
            scores.network_positives(0.5),
            scores.analytic_auc(0.5),
            scores.network_auc(0.5)
        );
        all.extend(&scores);
        scored.push((scene, scores));
    }
    let analytic = all.analytic_auc(0.5).unwrap();
    let network = all.network_auc(0.5).unwrap();
    let (low, high) = all.analytic_auc_interval(0.5, 200, 1).unwrap();
    println!(
        "all: {} Dex-Net positive, analytic AUC {analytic:.3} (95 % over views {low:.3}–{high:.3}), Dex-Net AUC {network:.3}",
        all.network_positives(0.5)
    );
    // A measurement, pinned (EVALUATION.md): 66 Dex-Net positives, analytic AUC 0.751
    // (95 % over views about 0.65–0.84), Dex-Net AUC 0.904. The goal, 0.85, is not met
    // with the 10 mm cup. Every third view alone gave 0.841, 0.714 or 0.704 by the view
    // it starts from: 21 positives are too few to tell 0.84 from 0.75.
    assert!((0.72..=0.78).contains(&analytic), "analytic AUC {analytic}");
    assert!(low < analytic && analytic < high, "{low} {high}");
    assert!(network >= 0.88, "Dex-Net AUC {network}");
    assert!(
        all.network_positives(0.5) >= 50,
        "too few positives to rank"
    );
    // Dex-Net's verdicts are for its own cup, 15 mm across (the Dex-Net 3.0 dataset's
    // README), which the shipped gripper file describes. Judged with it, the same cells
    // rank with AUC 0.854 (95 % over views about 0.78–0.92): the 0.85 is met.
    let dexnet_cup = dexnet_cup_config();
    assert_eq!(dexnet_cup.cup.radius_m, 0.0075);
    let mut all_dexnet_cup = grasp::CellScores::default();
    for (scene, scores) in &mut scored {
        scores.rescore(scene, &dexnet_cup, perturbation, 16);
        all_dexnet_cup.extend(scores);
    }
    let dexnet_cup_auc = all_dexnet_cup.analytic_auc(0.5).unwrap();
    let (low, high) = all_dexnet_cup.analytic_auc_interval(0.5, 200, 1).unwrap();
    println!(
        "all, Dex-Net's 7.5 mm cup: analytic AUC {dexnet_cup_auc:.3} (95 % over views {low:.3}–{high:.3})"
    );
    assert!(
        dexnet_cup_auc >= 0.85,
        "Dex-Net's cup: analytic AUC {dexnet_cup_auc}"
    );
    assert!(
        low < dexnet_cup_auc && dexnet_cup_auc < high,
        "{low} {high}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn analytic_suction_quality_ranks_cells_like_dexnet_on_the_real_phoxi_image() {
    // The real PhoXi image of a clutter of objects (holes filled): the analytic robust seal
    // is computed on the image's own surface, the cells are those on the objects' mask.
    let test = "analytic_suction_quality_ranks_cells_like_dexnet_on_the_real_phoxi_image";
    let dir = temp_dir("agreement-phoxi");
    let Some(onnx) = convert(test, "FC-GQCNN-4.0-SUCTION", &dir) else {
        return;
    };
    let data = shared().join("depth");
    let depth = DepthImage::read_npy(&data.join("phoxi_clutter_depth_0.npy")).unwrap();
    let mask = Mask::read_png(&data.join("phoxi_clutter_segmask_0.png")).unwrap();
    let intr = std::fs::read_to_string(data.join("phoxi.intr")).unwrap();
    let k = grasp::Intrinsics::from_gqcnn_intr(&intr).unwrap();
    assert_eq!((k.width, k.height), (516, 386));
    let model = Gqcnn::load(&onnx, depth.width, depth.height).unwrap();
    let filled = depth.inpainted();
    let with_radius = |cup_radius_m: f64| grasp::CandidateConfig {
        cup: grasp::SuctionCup {
            radius_m: cup_radius_m,
            ..grasp::SuctionCup::default()
        },
        ..grasp::CandidateConfig::default()
    };
    let score = |config: grasp::CandidateConfig| {
        let scores = grasp::suction_cell_scores_on_image(
            &filled,
            &mask,
            k,
            &model,
            &config,
            (0.002, 2f64.to_radians()),
            16,
        )
        .unwrap();
        let analytic = scores.analytic_auc(0.5).unwrap();
        let network = scores.network_auc(0.5).unwrap();
        println!(
            "PhoXi image, cup radius {:.1} mm: {} cells on the objects, {} Dex-Net positive, {} analytic positive; analytic AUC {analytic:.3}, Dex-Net AUC {network:.3}",
            config.cup.radius_m * 1e3,
            scores.analytic.len(),
            scores.network_positives(0.5),
            scores.analytic.iter().filter(|s| **s >= 0.5).count(),
        );
        (scores, analytic)
    };
    // A measurement, pinned (EVALUATION.md). With the compliant cup of Dex-Net 3.0, its
    // approach along the normal fitted to the image's points within 3 mm, the analytic seal
    // ranks the real clutter's cells like Dex-Net: 948 cells, 63 positives, AUC 0.846 with
    // the default 10 mm cup (along the hit triangle's noisy normal: 0.764; the rigid ring
    // before the compliant cup: 0.524), 0.826 with Dex-Net's own 7.5 mm cup, 0.772 with a
    // 5 mm cup; the goal, 0.85, is not quite met, but lies inside both intervals
    // below.
    let (scores, default_cup) = score(with_radius(0.010));
    assert!(
        (930..=966).contains(&scores.analytic.len()),
        "{} cells",
        scores.analytic.len()
    );
    assert!(
        (58..=68).contains(&scores.network_positives(0.5)),
        "too few positives to rank"
    );
    assert!((default_cup - 0.846).abs() < 0.02, "AUC {default_cup}");
    let (dexnet_scores, dexnet_cup) = score(dexnet_cup_config());
    assert!(
        (dexnet_cup - 0.826).abs() < 0.02,
        "Dex-Net's cup: AUC {dexnet_cup}"
    );
    // One image's cells are not independent draws: neighbouring cells share an object and
    // its pose. Drawn by 48 px tiles of the image (about one object each), the 95 %
    // intervals are 0.762–0.939 (default cup) and 0.756–0.905 (Dex-Net's): one image cannot
    // tell 0.826 or 0.846 from the 0.85.
    let camera = grasp::image_camera_pose();
    for (scores, low, high) in [(&scores, 0.762, 0.939), (&dexnet_scores, 0.756, 0.905)] {
        let tiled = scores.numbered_by_image_tile(&k, &camera, grasp::IMAGE_TILE_PX);
        let (l, h) = tiled.analytic_auc_interval(0.5, 1000, 1).unwrap();
        println!(
            "PhoXi image: 95 % interval over {} tiles of {} px: {l:.3}–{h:.3}",
            tiled.views.iter().max().unwrap() + 1,
            grasp::IMAGE_TILE_PX
        );
        assert!(
            (l - low).abs() < 0.02 && (h - high).abs() < 0.02,
            "interval {l:.3}–{h:.3}"
        );
    }
    let (_, small_cup) = score(with_radius(0.005));
    assert!(small_cup > 0.6, "AUC {small_cup}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_window_around_the_part_gives_the_whole_views_cells_with_dexnet() {
    let test = "a_window_around_the_part_gives_the_whole_views_cells_with_dexnet";
    let dir = temp_dir("window");
    let Some(onnx) = convert(test, "FC-GQCNN-4.0-SUCTION", &dir) else {
        return;
    };
    let model = Gqcnn::load(&onnx, 516, 386).unwrap();
    assert_eq!(model.output_cells().unwrap(), (74, 106));
    let share = window::check_part_windows(&model, 12);
    assert!(share < 0.25, "{share}");
}

#[test]
fn the_shipped_network_ranks_cells_like_dexnet_on_the_four_real_phoxi_images() {
    // The four real PhoXi images of clutter (holes filled), on Dex-Net 4.0's cells on the
    // objects: does the shipped network's 3 × 3 mean (what the selector rates by) rank the
    // cells Dex-Net rates q ≥ 0.5 above the others? The interval draws 48 px tiles of all
    // four images (cells of one tile share an object and its pose).
    let test = "the_shipped_network_ranks_cells_like_dexnet_on_the_four_real_phoxi_images";
    let dir = temp_dir("agreement-four-images");
    let Some(onnx) = convert(test, "FC-GQCNN-4.0-SUCTION", &dir) else {
        return;
    };
    let data = shared().join("depth");
    let intr = std::fs::read_to_string(data.join("phoxi.intr")).unwrap();
    let k = grasp::Intrinsics::from_gqcnn_intr(&intr).unwrap();
    let (width, height) = (k.width as usize, k.height as usize);
    let dexnet = Gqcnn::load(&onnx, width, height).unwrap();
    let shipped_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/fcgqcnn_suction.onnx");
    let shipped = Gqcnn::load(&shipped_path, width, height).unwrap();
    let mut all = grasp::CellScores::default();
    for i in 0..4 {
        let depth =
            DepthImage::read_npy(&data.join(format!("phoxi_clutter_depth_{i}.npy"))).unwrap();
        let mask = Mask::read_png(&data.join(format!("phoxi_clutter_segmask_{i}.png"))).unwrap();
        let [_, mean] =
            grasp::network_cell_scores_on_image(&depth.inpainted(), &mask, k, (&dexnet, &shipped))
                .unwrap();
        println!(
            "image {i}: {} cells, {} Dex-Net positive, AUC {:?}",
            mean.analytic.len(),
            mean.network_positives(0.5),
            mean.analytic_auc(0.5)
        );
        assert!(
            mean.network_positives(0.5) > 0,
            "image {i}: no Dex-Net positive"
        );
        all.extend(&mean);
    }
    let auc = all.analytic_auc(0.5).unwrap();
    let (low, high) = all.analytic_auc_interval(0.5, 1000, 1).unwrap();
    println!(
        "four images: {} cells, {} Dex-Net positive, AUC {auc:.3}, 95 % over tiles {low:.3}–{high:.3}",
        all.analytic.len(),
        all.network_positives(0.5)
    );
    // A measurement, pinned (models/MODEL_CARD.md).
    assert!((auc - PINNED_FOUR_IMAGE_AUC).abs() < 0.01, "AUC {auc}");
    assert!(
        (low - 0.800).abs() < 0.02 && (high - 0.915).abs() < 0.02,
        "interval {low:.3}–{high:.3}"
    );
    assert!(
        (3150..=3280).contains(&all.analytic.len()),
        "{} cells",
        all.analytic.len()
    );
    std::fs::remove_dir_all(&dir).ok();
}
