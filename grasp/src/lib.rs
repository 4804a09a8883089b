//! Grasp geometry: from a part's mesh to candidate grasps, and the User Grasp Metric.
//!
//! Offline: [`mesh`] loads and checks a part, [`part`] generates the bundled parts,
//! [`views`] places Dex-Net-like virtual cameras, [`candidates`] ray-casts each view with
//! parry3d and rates every surface point ([`weight`]: how well a grasp holds the part's
//! weight), [`store`] writes and validates the `.ppc` file.
//! Live: [`ugm`] is the metric and [`index`] the spatial index that re-scores the candidates
//! near the pen tip (with [`index::brute_force_top_k`] as the reference). [`gqcnn`] runs a
//! fully convolutional GQ-CNN with tract on [`depth_image`]s; [`npy`] reads and writes
//! NumPy arrays. Training data: [`procedural`] and [`assemblies`] generate parts,
//! [`dataset`] labels their rendered patches; [`evaluation`] runs the paper's experiment
//! (with a reliability table of Q) and [`agreement`] compares the analytic quality with a
//! network's. No IPC here.

#![deny(missing_docs)]

pub mod agreement;
pub mod assemblies;
pub mod candidates;
pub mod dataset;
pub mod depth_image;
pub mod depth_mesh;
pub mod evaluation;
pub mod figures;
pub mod gqcnn;
pub mod guess_figure;
pub mod index;
pub mod mesh;
pub mod mesh_formats;
pub mod npy;
pub mod parallel_jaw;
pub mod part;
mod ply;
pub mod procedural;
pub mod render;
pub mod stats;
pub mod store;
pub mod surface_sampler;
pub mod ugm;
pub mod views;
pub mod weight;
pub mod xorshift;
