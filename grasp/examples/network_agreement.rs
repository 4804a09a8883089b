//! How well a suction network (the shipped one) ranks cells like the converted Dex-Net 4.0
//! suction network: on the cells of Dex-Net's map (the 36 rendered views of each shared
//! mesh, ABS, and the four real PhoXi images' cells on the objects), the AUC of the network's q
//! against Dex-Net's verdict (q ≥ 0.5 positive), with the 95 % interval over views (the
//! image: over its 48 px tiles). The network is read at the cell whose pixel is nearest
//! Dex-Net's, as its own cell and as the 3 × 3 mean the selector rates candidates by
//! (`grasp::robust_suction_map`). The model card reports it (models/MODEL_CARD.md).
//!
//! `cargo run --release -p pinpoint-grasp --example network_agreement -- DEXNET.onnx MODEL.onnx ../shared/data`

use grasp::{CellScores, DepthImage, Gqcnn, Intrinsics, Mask, Scene};
use std::path::PathBuf;

/// Draws of whole views (or tiles) for the AUC's interval.
const RESAMPLES: usize = 1000;

/// The real PhoXi images of ../shared/data/depth.
const IMAGES: usize = 4;

fn report(what: &str, [own, mean]: &[CellScores; 2]) {
    let nan = (f64::NAN, f64::NAN);
    for (how, scores) in [("its own cell", own), ("3 × 3 mean", mean)] {
        let (low, high) = scores
            .analytic_auc_interval(0.5, RESAMPLES, 1)
            .unwrap_or(nan);
        println!(
            "{what}, {how}: {} cells, {} Dex-Net positive; AUC {:.3} [{low:.3}, {high:.3}]",
            scores.network.len(),
            scores.network_positives(0.5),
            scores.analytic_auc(0.5).unwrap_or(f64::NAN),
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(dexnet), Some(model), Some(data)) = (args.get(1), args.get(2), args.get(3)) else {
        eprintln!("usage: network_agreement DEXNET.onnx MODEL.onnx SHARED_DATA");
        std::process::exit(2);
    };
    let data = PathBuf::from(data);
    let views = grasp::sphere_views(1);
    let k = views[0].intrinsics;
    let load = |path: &str| {
        Gqcnn::load(path.as_ref(), k.width as usize, k.height as usize).expect("model")
    };
    let networks = (&load(dexnet), &load(model));
    let mut meshes: [CellScores; 2] = Default::default();
    for name in grasp::SHARED_MESHES {
        let mesh = grasp::Mesh::load(&data.join(format!("meshes/{name}.obj")), 1.0).expect("mesh");
        let scene = Scene::with_density(&mesh, 1050.0).expect("scene");
        let mut part: [CellScores; 2] = Default::default();
        for (index, view) in views.iter().enumerate() {
            let rendered = grasp::render(&scene, view, 0.0, index as u64);
            let reference = networks.0.run(&rendered.depth, 0.0).expect("Dex-Net");
            let own = networks.1.run(&rendered.depth, 0.0).expect("model");
            let scores = grasp::network_cell_scores(
                &scene,
                (view, index as u32),
                &rendered,
                &reference,
                &own,
            );
            for (all, one) in part.iter_mut().zip(&scores) {
                all.extend(one);
            }
        }
        report(name, &part);
        for (all, one) in meshes.iter_mut().zip(&part) {
            all.extend(one);
        }
    }
    report("the four meshes, 36 views each", &meshes);

    let intr = std::fs::read_to_string(data.join("depth/phoxi.intr")).expect("intr");
    let phoxi_k = Intrinsics::from_gqcnn_intr(&intr).expect("phoxi.intr");
    let (width, height) = (phoxi_k.width as usize, phoxi_k.height as usize);
    let resized = |network: &Gqcnn| network.resized(width, height).expect("resized");
    let networks = (&resized(networks.0), &resized(networks.1));
    let mut images: [CellScores; 2] = Default::default();
    for i in 0..IMAGES {
        let depth = DepthImage::read_npy(&data.join(format!("depth/phoxi_clutter_depth_{i}.npy")))
            .expect("npy");
        let mask = Mask::read_png(&data.join(format!("depth/phoxi_clutter_segmask_{i}.png")))
            .expect("mask");
        let image =
            grasp::network_cell_scores_on_image(&depth.inpainted(), &mask, phoxi_k, networks)
                .expect("image");
        report(
            &format!("real PhoXi image {i} (interval over 48 px tiles)"),
            &image,
        );
        for (all, one) in images.iter_mut().zip(&image) {
            all.extend(one);
        }
    }
    report(
        "the four real PhoXi images (interval over their 48 px tiles)",
        &images,
    );
}
