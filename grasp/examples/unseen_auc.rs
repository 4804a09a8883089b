//! How well a suction network ranks the cells of parts it never saw: on the 36 teaching
//! views of each mesh given (rendered without noise, ABS), the AUC of the network's own
//! cell's q against the analytic robust seal of the compliant cup (16 perturbations of
//! 2 mm and 2°; ≥ 0.5 positive), pooled over the meshes, with its 95 % interval over
//! whole views. EVALUATION.md and the model card report it on the KIT validation scans.
//!
//! `cargo run --release -p pinpoint-grasp --example unseen_auc -- MODEL.onnx MESH.obj…`

use grasp::{CandidateConfig, CellScores, Gqcnn, Mesh, Scene, ViewSphere};
use std::path::Path;

/// Draws of whole views for the AUC's interval.
const RESAMPLES: usize = 1000;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some((model, meshes)) = args.split_first().filter(|(_, m)| !m.is_empty()) else {
        eprintln!("usage: unseen_auc MODEL.onnx MESH.obj…");
        std::process::exit(2);
    };
    let views = ViewSphere::teaching_default().views();
    let k = views[0].intrinsics;
    let network = Gqcnn::load(Path::new(model), k.width as usize, k.height as usize)
        .unwrap_or_else(|e| panic!("{e}"));
    let config = CandidateConfig::default();
    let mut all = CellScores::default();
    for path in meshes {
        let mesh = Mesh::load(Path::new(path), 1.0).unwrap_or_else(|e| panic!("{e}"));
        let scene = Scene::with_density(&mesh, 1050.0).unwrap_or_else(|e| panic!("{e}"));
        let scores = grasp::suction_cell_scores(
            &scene,
            &views,
            &network,
            &config,
            config.seal_perturbation,
            16,
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let sealing = scores.analytic.iter().filter(|s| **s >= 0.5).count();
        println!(
            "{path}: {} cells, {sealing} seal, AUC {:?}",
            scores.analytic.len(),
            scores.network_auc(0.5)
        );
        all.extend(&scores);
    }
    let sealing = all.analytic.iter().filter(|s| **s >= 0.5).count();
    let auc = all.network_auc(0.5).unwrap_or(f64::NAN);
    let (low, high) = all
        .network_auc_interval(0.5, RESAMPLES, 1)
        .unwrap_or((f64::NAN, f64::NAN));
    println!(
        "all {} meshes: {} cells, {sealing} seal; AUC {auc:.3} [{low:.3}, {high:.3}] (95 % over views)",
        meshes.len(),
        all.analytic.len()
    );
}
