//! `pinpoint precompute`: mesh → virtual views → candidates → `.ppc`.

use anyhow::{Context, Result};
use grasp::candidates::{CandidateConfig, Scene};
use grasp::mesh::Mesh;
use grasp::store::{CandidateStore, Candidates, StoreMeta};
use grasp::views::ViewSphere;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `pinpoint precompute`.
#[derive(Debug, clap::Args)]
pub struct PrecomputeArgs {
    /// The part's mesh (OBJ, metres unless --scale).
    #[arg(long, value_parser = crate::cli::existing_file)]
    pub mesh: PathBuf,
    /// Factor applied to the mesh coordinates (0.001 for millimetre files).
    #[arg(long, default_value_t = 1.0)]
    pub scale: f64,
    /// Output candidate store.
    #[arg(long)]
    pub out: PathBuf,
    /// Part identifier written into the store (the cell must name the same).
    #[arg(long, default_value_t = 1)]
    pub object_id: u32,
    /// Worker threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
}

/// Computes the candidate store of a mesh with the default views; prints progress to stderr
/// when `progress` is set.
pub fn compute_store(
    mesh: &Mesh,
    object_id: u32,
    threads: usize,
    progress: bool,
) -> Result<CandidateStore> {
    let scene = Scene::new(mesh)?;
    let views = ViewSphere::dexnet_default().views();
    let show = |done: usize, total: usize| {
        if progress {
            eprint!("\rprecompute: view {done}/{total}");
            let _ = std::io::stderr().flush();
        }
    };
    let list = scene.all_candidates(&views, &CandidateConfig::default(), threads, &show);
    if progress {
        eprintln!();
    }
    let mut candidates = Candidates::default();
    for c in &list {
        candidates.push(c);
    }
    let meta = StoreMeta {
        object_id,
        mesh_hash: mesh.content_hash(),
        model_hash: 0,
        model_name: "analytic-suction-seal".to_string(),
        intrinsics: views
            .first()
            .map(|v| v.intrinsics)
            .unwrap_or(grasp::views::Intrinsics::PHOXI),
        object_from_view: views.iter().map(|v| v.object_from_view).collect(),
    };
    Ok(CandidateStore { meta, candidates })
}

/// Loads a mesh and prints what its checks found.
pub fn load_and_check(path: &Path, scale: f64) -> Result<Mesh> {
    let mesh = Mesh::load_obj(path, scale)?;
    let report = mesh.check();
    let [x, y, z] = report.extent_m.map(|v| v * 1000.0);
    eprintln!(
        "{}: {} triangles, {x:.1} × {y:.1} × {z:.1} mm, {}, {} degenerate triangles",
        path.display(),
        mesh.triangles.len(),
        if report.watertight {
            "watertight"
        } else {
            "NOT watertight"
        },
        report.degenerate_triangles
    );
    if report.implausible_size {
        eprintln!("warning: {}: a part {x:.1} mm long is implausible; is the unit right (try --scale 0.001 for millimetres)?", path.display());
    }
    Ok(mesh)
}

/// Runs the subcommand.
pub fn run(args: PrecomputeArgs) -> Result<()> {
    let mesh = load_and_check(&args.mesh, args.scale)?;
    let start = std::time::Instant::now();
    let store = compute_store(&mesh, args.object_id, args.threads, true)?;
    store
        .write(&args.out)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    eprintln!(
        "wrote {}: {} candidates from {} views in {:.2} s",
        args.out.display(),
        store.candidates.len(),
        store.meta.object_from_view.len(),
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
