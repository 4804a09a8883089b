//! Training and test data for the project's own suction FC-GQ-CNN: rendered views of
//! procedurally generated parts ([`crate::meshes::procedural`]), depth patches centred on pixels
//! that see the part, each labelled with the analytic robust seal probability of a cup
//! placed there ([`Scene::robust_seal`]). The same metric judges grasps in evaluation.

use crate::collision::approach_check::{ApproachCheck, GraspPlacement, DEFAULT_APPROACH_M};
use crate::meshes::procedural::{all_families, training_part, HELD_OUT_FAMILIES};
use crate::quality::candidates::CandidateConfig;
use crate::quality::gripper_file::GripperModel;
use crate::quality::scene::{Perturbation, Scene};
use crate::rendering::render::{render, suction_approach_in_view};
use crate::rendering::views::{Intrinsics, ViewSphere};
use base::rng::{splitmix64 as mix, unit_from_bits as unit};
use nalgebra::{Point3, Vector3};

/// Side of a patch (px): the receptive field of the project's network.
pub const PATCH_PX: usize = 32;

/// Largest tilt of a dataset camera from vertical (rad): 80°, a little beyond the lowest
/// ring of [`ViewSphere::teaching_default`] (75°), so the network sees the part from every
/// height precompute will render it from.
pub(crate) const MAX_CAMERA_TILT_RAD: f64 = 80.0 * core::f64::consts::PI / 180.0;

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetConfig {
    /// First part seed; parts are `first_seed .. first_seed + parts`, families in turn.
    pub first_seed: u64,
    /// Number of parts.
    pub parts: usize,
    /// Random views per part.
    pub views_per_part: usize,
    /// Pixels drawn on the part per view; those whose approach no network may rate
    /// (`render::suction_approach_in_view`) give no patch.
    pub patches_per_view: usize,
    /// Standard deviation of the depth noise (m).
    pub depth_noise_m: f64,
    /// Perturbation of the robust label: tangent shift (m) and tilt (rad).
    pub perturbation: (f64, f64),
    /// Perturbations per label.
    pub label_samples: usize,
    /// Part families, taken in turn ([`all_families`] names).
    pub families: Vec<String>,
    /// The gripper whose cup labels the patches.
    pub gripper: GripperModel,
}

/// The training families: every [`all_families`] member but the
/// [`HELD_OUT_FAMILIES`].
pub(crate) fn training_families() -> Vec<String> {
    all_families()
        .filter(|f| !HELD_OUT_FAMILIES.contains(f))
        .map(|f| f.to_string())
        .collect()
}

impl Default for DatasetConfig {
    fn default() -> Self {
        Self {
            first_seed: 0,
            parts: 70,
            views_per_part: 3,
            patches_per_view: 100,
            depth_noise_m: 0.0005,
            perturbation: (0.002, 2f64.to_radians()),
            label_samples: 8,
            families: training_families(),
            gripper: GripperModel::default(),
        }
    }
}

/// Patches (row-major `PATCH_PX²` depths in m each), labels and the part each came from.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Dataset {
    /// Depth patches, `PATCH_PX × PATCH_PX` each, concatenated (m).
    pub patches: Vec<f32>,
    /// Robust seal probability of each patch's centre, 0..1.
    pub labels: Vec<f32>,
    /// Index of the part (0..parts) of each patch.
    pub part_index: Vec<u32>,
    /// Whether the gripper's whole tool (its `[tool]`) reaches each patch's grasp over
    /// [`DEFAULT_APPROACH_M`] without meeting the part or the table under it
    /// ([`ApproachCheck::on_table`]): the grasps the selector and `evaluate --tool-check`
    /// may choose.
    pub reachable: Vec<bool>,
}

impl Dataset {
    /// Number of patches.
    pub fn len(&self) -> usize {
        self.labels.len()
    }

    /// Whether it holds no patch.
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }
}

/// Generates a dataset; `progress(done, total)` is called after each part.
pub fn generate_dataset(config: &DatasetConfig, progress: &dyn Fn(usize, usize)) -> Dataset {
    let mut out = Dataset::default();
    let candidate = CandidateConfig::for_gripper(&config.gripper);
    let half = PATCH_PX / 2;
    for i in 0..config.parts {
        let seed = config.first_seed + i as u64;
        let Some(family) = config.families.get(i % config.families.len().max(1)) else {
            break;
        };
        let Some(mesh) = training_part(family, seed) else {
            continue;
        };
        let Ok(scene) = Scene::new(&mesh) else {
            continue;
        };
        let Ok(reach) =
            ApproachCheck::on_table(&mesh, &config.gripper, DEFAULT_APPROACH_M, scene.table_z())
        else {
            continue;
        };
        let (low, high) = mesh.bounds();
        let target = Point3::new(0.0, 0.0, 0.5 * (high[2] - low[2]));
        for v in 0..config.views_per_part {
            let z = mix(seed * 1000 + v as u64);
            let view = ViewSphere {
                rings: vec![(0.5 + 0.3 * unit(z), MAX_CAMERA_TILT_RAD * unit(mix(z)))],
                azimuths: 1,
                target_in_object: target,
                intrinsics: Intrinsics::PHOXI,
            }
            .views()[0];
            // Turn the camera about its axis by a random azimuth (the ring's single view
            // always sits at azimuth 0).
            let spin = nalgebra::UnitQuaternion::from_axis_angle(
                &Vector3::z_axis(),
                core::f64::consts::TAU * unit(mix(z ^ 7)),
            );
            let view = crate::rendering::views::View {
                object_from_view: nalgebra::Isometry3::from_parts(
                    (spin * view.object_from_view.translation.vector).into(),
                    spin * view.object_from_view.rotation,
                ),
                intrinsics: view.intrinsics,
            };
            let rendered = render(&scene, &view, config.depth_noise_m, z);
            let (w, h) = (rendered.depth.width, rendered.depth.height);
            let on_part: Vec<(usize, usize)> = (half..h - half)
                .flat_map(|y| (half..w - half).map(move |x| (x, y)))
                .filter(|&(x, y)| rendered.part_mask[y * w + x])
                .collect();
            if on_part.is_empty() {
                continue;
            }
            let origin = Point3::from(view.object_from_view.translation.vector);
            for k in 0..config.patches_per_view {
                let (x, y) = on_part[(mix(z ^ (k as u64) << 20) % on_part.len() as u64) as usize];
                let dir = view.object_from_view.rotation * view.intrinsics.ray(x as f64, y as f64);
                let Some((t, normal)) = scene.cast_part(&origin, &dir, 10.0) else {
                    continue;
                };
                // Only where a network candidate may be (render::suction_candidates).
                if !suction_approach_in_view(&view, &normal) {
                    continue;
                }
                let p = origin + t * dir;
                let perturbation =
                    Perturbation::new(config.perturbation, config.label_samples, z ^ k as u64);
                let label = scene.robust_seal(&p, &normal, &candidate.cup, &perturbation);
                for row in y - half..y + half {
                    let start = row * w + x - half;
                    out.patches
                        .extend_from_slice(&rendered.depth.depth_m[start..start + PATCH_PX]);
                }
                out.labels.push(label as f32);
                out.part_index.push(i as u32);
                let grasp = GraspPlacement::suction(&p, &normal);
                out.reachable.push(reach.check(&grasp).is_none());
            }
        }
        progress(i + 1, config.parts);
    }
    out
}

/// Area under the ROC curve of `scores` for binary `positives` (the Mann–Whitney U
/// statistic over the product of the class sizes; ties count half). `None` when a class
/// is empty.
pub fn roc_auc(scores: &[f64], positives: &[bool]) -> Option<f64> {
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[a].total_cmp(&scores[b]));
    // Average ranks over ties.
    let mut ranks = vec![0.0; scores.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && scores[order[j + 1]] == scores[order[i]] {
            j += 1;
        }
        let rank = 0.5 * (i + j) as f64 + 1.0;
        for &k in &order[i..=j] {
            ranks[k] = rank;
        }
        i = j + 1;
    }
    let n_pos = positives.iter().filter(|p| **p).count() as f64;
    let n_neg = positives.len() as f64 - n_pos;
    if n_pos == 0.0 || n_neg == 0.0 {
        return None;
    }
    let rank_sum: f64 = ranks
        .iter()
        .zip(positives)
        .filter(|(_, p)| **p)
        .map(|(r, _)| r)
        .sum();
    Some((rank_sum - n_pos * (n_pos + 1.0) / 2.0) / (n_pos * n_neg))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::tool_shape::ToolGeometry;

    #[test]
    fn auc_matches_hand_counts() {
        // Perfect, inverted, and a case with one discordant pair and one tie out of 4 pairs.
        assert_eq!(
            roc_auc(&[0.1, 0.2, 0.8, 0.9], &[false, false, true, true]),
            Some(1.0)
        );
        assert_eq!(
            roc_auc(&[0.9, 0.8, 0.2, 0.1], &[false, false, true, true]),
            Some(0.0)
        );
        let auc = roc_auc(&[0.1, 0.5, 0.5, 0.9], &[false, true, false, true]).unwrap();
        assert!((auc - 0.875).abs() < 1e-12, "{auc}");
        assert_eq!(roc_auc(&[0.1, 0.2], &[true, true]), None);
    }

    /// A small dataset: 6 parts, 2 views each, 40 pixels drawn a view.
    fn six_parts() -> DatasetConfig {
        DatasetConfig {
            parts: 6,
            views_per_part: 2,
            patches_per_view: 40,
            ..DatasetConfig::default()
        }
    }

    #[test]
    fn patches_are_labelled_and_both_classes_occur() {
        let config = six_parts();
        let data = generate_dataset(&config, &|_, _| {});
        // 480 draws; a view from the side sees many of them edge-on (no patch).
        assert!(data.len() >= 80, "{}", data.len());
        assert_eq!(data.patches.len(), data.len() * PATCH_PX * PATCH_PX);
        let good = data.labels.iter().filter(|l| **l >= 0.5).count();
        assert!(
            good > 10 && good < data.len() - 10,
            "{good} of {} sealing",
            data.len()
        );
        assert!(data.patches.iter().all(|d| *d > 0.3 && *d < 1.0));
        assert_eq!(generate_dataset(&config, &|_, _| {}), data, "deterministic");
    }

    #[test]
    fn a_wider_wrist_reaches_fewer_patches_and_a_needle_more() {
        // The same patches with three tools: the built-in one, a wrist 0.3 m in radius
        // (only grasps approached from nearly straight above clear the table with it), and
        // a needle (every piece 1 mm in radius). Reach is the tool's, so it can only fall
        // with the wider wrist and rise with the needle; the patches and labels stay.
        let config = six_parts();
        let with_tool = |tool: ToolGeometry| {
            let gripper = GripperModel {
                tool,
                ..GripperModel::default()
            };
            generate_dataset(
                &DatasetConfig {
                    gripper,
                    ..config.clone()
                },
                &|_, _| {},
            )
        };
        let built_in = generate_dataset(&config, &|_, _| {});
        let wide = with_tool(ToolGeometry {
            tool_radius_m: 0.3,
            ..ToolGeometry::default()
        });
        let needle = with_tool(ToolGeometry {
            bellows_radius_m: 0.001,
            shaft_radius_m: 0.001,
            flange_radius_m: 0.001,
            tool_radius_m: 0.001,
            ..ToolGeometry::default()
        });
        assert_eq!(built_in.reachable.len(), built_in.len());
        for other in [&wide, &needle] {
            assert_eq!(
                (&other.labels, &other.patches),
                (&built_in.labels, &built_in.patches)
            );
        }
        let count = |d: &Dataset| d.reachable.iter().filter(|r| **r).count();
        let (wide_n, built_in_n, needle_n) = (count(&wide), count(&built_in), count(&needle));
        // A patch the wide wrist reaches, the built-in tool reaches too; and so on. Most
        // patches lie on upward faces, which every tool reaches from above (measured: 80,
        // 90 and 90 of 106).
        for (narrow, broad) in [(&wide, &built_in), (&built_in, &needle)] {
            assert!(narrow
                .reachable
                .iter()
                .zip(&broad.reachable)
                .all(|(n, b)| !n || *b));
        }
        assert!(
            wide_n > 0 && wide_n < built_in_n && built_in_n < built_in.len(),
            "wide {wide_n}, built-in {built_in_n}, needle {needle_n} of {}",
            built_in.len()
        );
        assert!(
            needle_n >= built_in_n,
            "needle {needle_n}, built-in {built_in_n}"
        );
    }
}
