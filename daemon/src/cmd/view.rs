//! `pinpoint view`: the live 3-D view in a browser ([`crate::view`]).

use crate::cell::Cell;
use crate::library::GraspLibrary;
use crate::view::{serve, ViewSetup};
use anyhow::{anyhow, Result};
use grasp::CandidateStore;
use std::net::SocketAddr;
use std::path::PathBuf;

/// Default address of the view: loopback only.
pub(crate) const DEFAULT_LISTEN: &str = "127.0.0.1:8080";

/// Arguments of `pinpoint view`.
#[derive(Debug, clap::Args)]
pub struct ViewArgs {
    /// The part's candidate store (the selector's).
    #[arg(long, value_parser = crate::options::existing_file)]
    pub candidates: PathBuf,
    /// Work-cell file; its `part_mesh` is drawn.
    #[arg(long, value_parser = crate::options::existing_file)]
    pub cell: Option<PathBuf>,
    /// The part's mesh (OBJ, STL or PLY, m), instead of the cell's `part_mesh`.
    #[arg(long, value_parser = crate::options::existing_file)]
    pub mesh: Option<PathBuf>,
    /// Grasp library whose taught grasps are shown (default: beside the store, `.grasps.json`).
    #[arg(long)]
    pub library: Option<PathBuf>,
    /// Address to serve on. Loopback by default; any other address (a LAN interface,
    /// 0.0.0.0) must be named here and lets every host that reaches it see the view.
    #[arg(long, default_value = DEFAULT_LISTEN)]
    pub listen: SocketAddr,
}

/// Runs the view until SIGINT/SIGTERM.
pub(crate) fn run(prefix: &str, args: ViewArgs) -> Result<()> {
    let store = CandidateStore::read(&args.candidates)?;
    let cell = args.cell.as_deref().map(Cell::load).transpose()?;
    let mesh_path = args.mesh.clone().or_else(|| {
        args.cell
            .as_deref()
            .zip(cell.as_ref())
            .and_then(|(path, cell)| cell.part_mesh_path(path))
    });
    let mesh = mesh_path
        .as_deref()
        .map(|path| crate::part_mesh::load_part_mesh(path, &store))
        .transpose()?;
    let library_path = args
        .library
        .clone()
        .unwrap_or_else(|| args.candidates.with_extension("grasps.json"));
    let library =
        GraspLibrary::load_or_new(&library_path, store.meta.object_id, store.meta.mesh_hash)
            .map_err(|e| anyhow!("--library {}: {e:#}", library_path.display()))?;
    let setup = ViewSetup {
        store: &store,
        mesh: mesh.as_ref(),
        library: &library.grasps,
        listen: args.listen,
    };
    serve(prefix, &setup)
}
