//! The part's mesh beside its candidate store: loaded and checked to be the mesh the store
//! was computed from (the selector's approach check, the view's picture of the part).

use anyhow::{bail, Context, Result};
use grasp::{CandidateStore, Mesh};
use std::path::Path;

/// Loads the mesh at `path` (OBJ, STL or PLY, m) and checks it is `store`'s part.
pub(crate) fn load_part_mesh(path: &Path, store: &CandidateStore) -> Result<Mesh> {
    let mesh = Mesh::load(path, 1.0).with_context(|| format!("{}", path.display()))?;
    if mesh.content_hash() != store.meta.mesh_hash {
        bail!(
            "{}: mesh {:016x} is not the mesh the candidates were computed from ({:016x}); give the part's own mesh",
            path.display(),
            mesh.content_hash(),
            store.meta.mesh_hash
        );
    }
    Ok(mesh)
}
