//! `pinpoint select`: the selector process: loads the store, the cell and the library, checks
//! they belong together and serves ([`crate::selector_service`]).

use crate::cell::Cell;
use crate::library::LibraryFile;
use crate::output_paths::{self, PathArg};
use crate::selector::Selector;
use anyhow::{anyhow, Context, Result};
use grasp::{ApproachCheck, CandidateStore};
use std::path::PathBuf;

/// Arguments of `pinpoint select`.
#[derive(Debug, clap::Args)]
pub struct SelectArgs {
    /// The part's candidate store.
    #[arg(long, value_parser = crate::options::existing_file)]
    pub candidates: PathBuf,
    /// Work-cell file (TOML, see `daemon/src/cell.rs`); the built-in demo cell without it.
    #[arg(long, value_parser = crate::options::existing_file)]
    pub cell: Option<PathBuf>,
    /// Grasp library file taught grasps are appended to (default: beside the store, `.grasps.json`).
    #[arg(long)]
    pub library: Option<PathBuf>,
    /// Pen samples older than this on arrival (ms from their light time) are dropped and
    /// counted (`GraspPreview::pen_samples_too_old`), not previewed: after an outage the
    /// backlog is skipped instead of shown late.
    #[arg(long, default_value_t = crate::selector::DEFAULT_MAX_AGE_MS, value_parser = crate::options::count(1, 3_600_000))]
    pub max_age_ms: u64,
    /// The part's mesh (OBJ, STL or PLY, m) for the approach check, instead of the cell's
    /// `part_mesh`; it must be the mesh the store was computed from.
    #[arg(long, value_parser = crate::options::existing_file)]
    pub mesh: Option<PathBuf>,
}

/// The approach check the cell asks for: against the part's mesh when the cell or `--mesh`
/// names one, and the cell's bin and table; `None` when there is nothing to check.
fn approach_check(
    args: &SelectArgs,
    cell: &Cell,
    store: &CandidateStore,
) -> Result<Option<ApproachCheck>> {
    let mesh_path = args.mesh.clone().or_else(|| {
        args.cell
            .as_deref()
            .and_then(|path| cell.part_mesh_path(path))
    });
    let sweep_m = cell
        .approach_retreat
        .approach_m
        .max(cell.approach_retreat.retreat_m);
    let gripper = &cell.gripper;
    let check = match &mesh_path {
        Some(path) => {
            let mesh = crate::part_mesh::load_part_mesh(path, store)?;
            ApproachCheck::new(&mesh, gripper, &gripper.tool, sweep_m)
                .with_context(|| format!("{}", path.display()))?
        }
        None if cell.obstacles.bin.is_some() || cell.obstacles.table.is_some() => {
            ApproachCheck::without_part(gripper, &gripper.tool, sweep_m)
        }
        None => return Ok(None),
    };
    tracing::info!(
        "approach check over {:.0} mm: part mesh {}, bin {}, table {}",
        sweep_m * 1e3,
        mesh_path
            .as_ref()
            .map_or("none".into(), |p| p.display().to_string()),
        if cell.obstacles.bin.is_some() {
            "yes"
        } else {
            "no"
        },
        if cell.obstacles.table.is_some() {
            "yes"
        } else {
            "no"
        },
    );
    Ok(Some(check))
}

/// Runs the selector until SIGINT/SIGTERM.
pub(crate) fn run(prefix: &str, args: SelectArgs) -> Result<()> {
    let _only_selector = crate::prefix_lock::PrefixLock::acquire("selector", prefix)?;
    let store = CandidateStore::read(&args.candidates)?;
    let cell = match &args.cell {
        Some(path) => Cell::load(path)?,
        None => Cell::demo(),
    };
    cell.check_store(store.meta.object_id, store.meta.mesh_hash)
        .and_then(|()| cell.check_grippers(&store.candidates.gripper))
        .and_then(|()| cell.check_gripper(&store.meta.gripper))
        .map_err(|e| anyhow!("{}: {e}", args.candidates.display()))?;
    let library_path = args
        .library
        .clone()
        .unwrap_or_else(|| args.candidates.with_extension("grasps.json"));
    let mut inputs = vec![PathArg::new("--candidates", &args.candidates)];
    inputs.extend(args.cell.as_deref().map(|p| PathArg::new("--cell", p)));
    inputs.extend(args.mesh.as_deref().map(|p| PathArg::new("--mesh", p)));
    output_paths::check(&inputs, &[PathArg::new("--library", &library_path)], &[])?;
    let (library, held) =
        LibraryFile::open(library_path, store.meta.object_id, store.meta.mesh_hash)?;
    tracing::info!(
        "{} candidates of part {}; library {} holds {} grasps",
        store.candidates.len(),
        store.meta.object_id,
        library.path.display(),
        held
    );
    let check = approach_check(&args, &cell, &store)?;
    let mut selector = Selector::new(store, cell).with_max_age_ms(args.max_age_ms);
    if let Some(check) = check {
        selector = selector.with_collisions_swept(check)?;
    }
    crate::selector_service::serve(prefix, selector, &library)
}
