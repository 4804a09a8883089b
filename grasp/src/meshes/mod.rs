//! Meshes: loading and checking a part ([`mesh`], STL and PLY in [`mesh_formats`] and
//! [`ply`]), the bundled test block ([`part`]), the generated training parts
//! ([`procedural`], [`assemblies`]), sampling a surface by area ([`surface_sampler`]) and a
//! part's symmetries ([`symmetry`]).

pub(crate) mod assemblies;
pub(crate) mod mesh;
pub(crate) mod mesh_formats;
pub(crate) mod part;
pub(crate) mod ply;
pub(crate) mod procedural;
pub(crate) mod surface_sampler;
pub(crate) mod symmetry;
