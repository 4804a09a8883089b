//! Grasp geometry: from a part's mesh to candidate grasps, and the User Grasp Metric. No
//! pen hardware and no IPC here.
//!
//! One folder per stage, the types a user needs re-exported here:
//! - `meshes/`: loading and checking a part (OBJ, STL, PLY), the bundled and generated parts;
//! - `rendering/`: virtual cameras on rings around the part, depth images rendered by ray casting;
//! - `quality/`: the analytic suction seal and parallel-jaw metric, the resistance to the
//!   part's weight, the FC-GQ-CNN run by tract and its training data;
//! - `storage/`: the `.ppc` candidate store and NumPy arrays;
//! - `selection/`: the UGM and the spatial index that re-scores candidates near the tip;
//! - `collision/`: the gripper's pieces along its approach against the part, the bin and the
//!   table;
//! - `evaluation/`: the paper's experiment, its statistics and figures, and the agreement of
//!   the analytic quality with a reference network.

#![deny(missing_docs)]
#![warn(unreachable_pub)]

mod collision;
mod evaluation;
mod meshes;
mod quality;
mod rendering;
mod selection;
mod storage;

pub use collision::approach_check::{ApproachCheck, GraspPlacement, DEFAULT_APPROACH_M};
pub use collision::obstacles::{BinBox, CellObstacles, TablePlane};
pub use collision::tool_shape::ToolGeometry;
pub use evaluation::agreement::{
    image_camera_pose, image_scene, image_surface, jaw_cells, network_cell_scores,
    network_cell_scores_on_image, score_jaw_cells, sphere_views, suction_cell_scores,
    suction_cell_scores_on_image, CellScores, JawCell, IMAGE_TILE_PX, SHARED_MESHES,
};
pub use evaluation::experiment::{
    evaluate_part, judge_candidate, shortfall_counts, summarise, Choice, EvaluationConfig,
    Evaluator, GuessOutcome, PartOutcomes, Reach, ReliabilityBin, Shortfall, Summary,
    FAILURE_THRESHOLD,
};
pub use evaluation::figures::Canvas;
pub use evaluation::guess_figure::{
    describe_choice, guess_panel, outcome_boxes, reliability_figure,
};
pub use evaluation::stats::MannWhitney;
pub use meshes::mesh::{Mesh, MeshError};
pub use meshes::part::TestBlock;
pub use meshes::procedural::{all_families, family_part, FAMILIES, HELD_OUT_FAMILIES};
pub use meshes::symmetry::{
    detect as detect_symmetry, given as given_symmetry, GivenSymmetry, Symmetry, SymmetryElement,
    SymmetryGroup, SymmetrySpec, MAX_GROUP, MAX_ORDER,
};
pub use quality::analytic_check::{AnalyticCheck, CheckCounts};
pub use quality::candidates::{Candidate, CandidateConfig, SuctionShortfall};
pub use quality::dataset::{generate_dataset, roc_auc, DatasetConfig, PATCH_PX};
pub use quality::gqcnn::{CellSpan, Gqcnn, GqcnnError, QualityMap, Window};
pub use quality::gripper_file::{GripperFileError, GripperModel, GRIPPER_VALUES};
pub use quality::parallel_jaw::{JawFailure, JawGrasp, JawShortfall};
pub use quality::scene::{Perturbation, Scene};
pub use quality::suction_cup::{CupSeal, SealFailure, SuctionCup, PERIMETER_VERTICES};
pub use quality::weight::{CupLimit, DEFAULT_DENSITY_KG_M3};
pub use rendering::coverage::{
    seal_coverage, views_for_uncovered_seals, CoverageConfig, SealCoverage, SealingPoint,
};
pub use rendering::depth_image::{DepthImage, Mask};
pub use rendering::render::{
    gripper_depths, jaw_candidates, render, robust_suction_map, suction_candidates, RenderedView,
};
pub use rendering::views::{Intrinsics, View, ViewSphere};
pub use selection::index::{
    brute_force_top_k, brute_force_top_k_admitted, ranks_above, Admit, AdmitAll, CandidateIndex,
    Hit, RefusedEntries, TipQuery, TopK, DENSE_CELL_CANDIDATES,
};
pub use selection::refusals::{CollisionCache, RefusalFilter};
pub use selection::ugm::DEFAULT_EPSILON_M;
pub use selection::verdicts::VerdictSweep;
pub use storage::npy::{encode_f32, parse_npy, read_npy, NpyArray};
pub use storage::store::{CandidateStore, Candidates, StoreMeta};
