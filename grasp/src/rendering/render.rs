//! Synthetic depth images of a view by ray casting the part and its table plane with
//! parry3d, with the part's mask, optional Gaussian depth noise, and candidates read off an
//! FC-GQ-CNN quality map of the rendered image.

use crate::quality::candidates::Candidate;
use crate::quality::gqcnn::QualityMap;
use crate::quality::jaw_gripper::JawConfig;
use crate::quality::parallel_jaw::{jaw_angle_rad, jaw_candidate, JawGrasp};
use crate::quality::scene::Scene;
use crate::rendering::depth_image::DepthImage;
use crate::rendering::views::View;
use nalgebra::{Point3, Vector3};
use shm_types::Gripper;

/// A rendered view: depth (m, camera z) and which pixels see the part (not the table).
#[derive(Debug, Clone, PartialEq)]
pub struct RenderedView {
    /// Depth image; 0 where a ray hits nothing.
    pub depth: DepthImage,
    /// Whether each pixel sees the part, row-major.
    pub part_mask: Vec<bool>,
}

impl RenderedView {
    /// Whether pixel `(u, v)` sees the part; false outside the image.
    pub fn sees_part(&self, u: usize, v: usize) -> bool {
        let (width, height) = (self.depth.width, self.depth.height);
        u < width && v < height && self.part_mask[v * width + u]
    }
}

/// Renders `view` of `scene`; `noise_m` is the standard deviation of Gaussian depth noise
/// (m; 0 for none), drawn from `seed`.
pub fn render(scene: &Scene, view: &View, noise_m: f64, seed: u64) -> RenderedView {
    let k = view.intrinsics;
    let (width, height) = (k.width as usize, k.height as usize);
    let origin = Point3::from(view.object_from_view.translation.vector);
    let mut depth = DepthImage::filled(width, height, 0.0);
    let mut part_mask = vec![false; width * height];
    let mut noise = base::rng::Lcg64::new(seed);
    let mut gaussian = move || noise.gaussian();
    for v in 0..height {
        for u in 0..width {
            let ray_in_view = k.ray(u as f64, v as f64);
            let dir = view.object_from_view.rotation * ray_in_view;
            let part = scene.cast_part(&origin, &dir, 10.0).map(|(t, _)| t);
            let table = scene.cast_table(&origin, &dir);
            let (t, on_part) = match (part, table) {
                (Some(p), Some(t)) if p <= t => (p, true),
                (Some(p), None) => (p, true),
                (_, Some(t)) => (t, false),
                (None, None) => (0.0, false),
            };
            let mut d = t * ray_in_view.z;
            if d > 0.0 && noise_m > 0.0 {
                d += noise_m * gaussian();
            }
            depth.depth_m[v * width + u] = d as f32;
            part_mask[v * width + u] = on_part;
        }
    }
    RenderedView { depth, part_mask }
}

/// Largest angle between a suction network candidate's approach and its view's optical
/// axis (rad): 30°, gqcnn's `max_suction_dir_optical_axis_angle` for its Dex-Net suction
/// policies. A depth image cannot show a face seen more obliquely (at the part's
/// silhouette it is a few pixels wide), so a network cannot rate a cup placed on it: the
/// patch there is mostly the surface behind, often the flat table.
pub(crate) const MAX_SUCTION_APPROACH_TO_OPTICAL_AXIS_RAD: f64 =
    30.0 * core::f64::consts::PI / 180.0;

/// Whether a cup approaching a surface of unit outward `normal` (facing the camera) along
/// −normal lies within [`MAX_SUCTION_APPROACH_TO_OPTICAL_AXIS_RAD`] of `view`'s optical
/// axis: the cells a suction network may rate, for candidates and training patches alike.
pub(crate) fn suction_approach_in_view(view: &View, normal: &Vector3<f64>) -> bool {
    (-normal).dot(&view.optical_axis()) >= MAX_SUCTION_APPROACH_TO_OPTICAL_AXIS_RAD.cos()
}

/// The suction map a network candidate takes its quality from: each cell's P(seal)
/// averaged over the cell and its eight neighbours, a neighbour whose pixel does not see
/// the part (or lies outside the map) counting as 0.
///
/// That is the expected seal when the cup lands up to one cell (4 px, 4–6 mm at the
/// views' distances) from where it was aimed, in the spirit of Dex-Net's robust quality
/// (the expectation over pose error). A small network's errors are isolated cells: the
/// raw map's single best cell, over 36 views, was where it erred most (EVALUATION.md,
/// "One cell's error: the mean of its neighbours"). Only bin 0 is averaged; a map of several bins
/// (parallel jaw) comes back unchanged.
pub fn robust_suction_map(rendered: &RenderedView, map: &QualityMap) -> QualityMap {
    if map.bins != 1 {
        return map.clone();
    }
    let sees_part = |h: usize, w: usize| {
        let (u, v) = map.pixel(h, w);
        rendered.sees_part(u, v)
    };
    let mut out = map.clone();
    for h in 0..map.rows {
        for w in 0..map.cols {
            let mut sum = 0.0f32;
            for nh in h.saturating_sub(1)..(h + 2).min(map.rows) {
                for nw in w.saturating_sub(1)..(w + 2).min(map.cols) {
                    if sees_part(nh, nw) {
                        sum += map.at(0, nh, nw).clamp(0.0, 1.0);
                    }
                }
            }
            out.q[h * map.cols + w] = sum / 9.0;
        }
    }
    out
}

/// Suction candidates of a view from the network's quality map: every output cell whose
/// pixel sees the part becomes a candidate at the ray's hit, approaching along −normal,
/// with the network's P(success) as its quality, unless its approach is more than
/// `MAX_SUCTION_APPROACH_TO_OPTICAL_AXIS_RAD` from the optical axis.
pub fn suction_candidates(
    scene: &Scene,
    view: &View,
    view_index: u32,
    rendered: &RenderedView,
    map: &QualityMap,
) -> Vec<Candidate> {
    let k = view.intrinsics;
    let origin = Point3::from(view.object_from_view.translation.vector);
    let mut out = Vec::new();
    for h in 0..map.rows {
        for w in 0..map.cols {
            let (u, v) = map.pixel(h, w);
            if !rendered.sees_part(u, v) {
                continue;
            }
            let dir = view.object_from_view.rotation * k.ray(u as f64, v as f64);
            let Some((t, normal)) = scene.cast_part(&origin, &dir, 10.0) else {
                continue;
            };
            if !suction_approach_in_view(view, &normal) {
                continue;
            }
            let p = origin + t * dir;
            out.push(Candidate {
                position: [p.x as f32, p.y as f32, p.z as f32],
                approach: [-normal.x as f32, -normal.y as f32, -normal.z as f32],
                axis: [0.0; 3],
                quality: map.at(0, h, w).clamp(0.0, 1.0),
                width: 0.0,
                view: view_index,
                pixel: [u as f32, v as f32],
                gripper: Gripper::Suction,
            });
        }
    }
    out
}

/// Gripper depths (m, camera z) at which a parallel-jaw FC-GQ-CNN is evaluated, as the
/// Dex-Net 4.0 reference does (data/dexnet4/reference/README.md): `bins` bin centres
/// between the part's nearest depth and the farthest depth of the image, here within the
/// part's pixel box. From above that is the table beside the part, as the reference's
/// whole image is; a view from the side sees the table to the horizon, tens of metres
/// away, where no grasp of the part can be.
pub fn gripper_depths(rendered: &RenderedView, bins: usize) -> Vec<f64> {
    let depth = &rendered.depth.depth_m;
    let width = rendered.depth.width;
    let mut near = f32::INFINITY;
    let (mut u0, mut v0, mut u1, mut v1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, (d, on)) in depth.iter().zip(&rendered.part_mask).enumerate() {
        if *on && *d > 0.0 {
            near = near.min(*d);
            let (u, v) = (i % width, i / width);
            (u0, v0, u1, v1) = (u0.min(u), v0.min(v), u1.max(u), v1.max(v));
        }
    }
    if !near.is_finite() {
        return Vec::new();
    }
    let far = (v0..=v1)
        .flat_map(|v| depth[v * width + u0..=v * width + u1].iter().copied())
        .fold(0.0f32, f32::max);
    if far <= near {
        return Vec::new();
    }
    let (near, far) = (f64::from(near), f64::from(far));
    let step = (far - near) / bins.max(1) as f64;
    (0..bins).map(|i| near + (i as f64 + 0.5) * step).collect()
}

/// Parallel-jaw candidates of a view from a parallel-jaw network's maps, one per gripper
/// depth: every output cell whose pixel sees the part becomes the grasp of its best angle
/// bin and depth, centred on the pixel's ray at that depth, approaching along the view's
/// optical axis, its jaw axis at the bin's image angle (`jaw_angle_rad`). The width is
/// where the jaws close on the mesh, or the full opening when they find no contact.
pub fn jaw_candidates(
    scene: &Scene,
    view: &View,
    view_index: u32,
    rendered: &RenderedView,
    maps: &[(f64, QualityMap)],
    jaw: &JawConfig,
) -> Vec<Candidate> {
    let Some((_, first)) = maps.first() else {
        return Vec::new();
    };
    let k = view.intrinsics;
    let rotation = view.object_from_view.rotation;
    let origin = Point3::from(view.object_from_view.translation.vector);
    let approach = rotation * Vector3::z();
    let mut out = Vec::new();
    for h in 0..first.rows {
        for w in 0..first.cols {
            let (u, v) = first.pixel(h, w);
            if !rendered.sees_part(u, v) {
                continue;
            }
            let mut best: Option<(f32, usize, f64)> = None;
            for (depth, map) in maps {
                for bin in 0..map.bins {
                    let q = map.at(bin, h, w);
                    if best.is_none_or(|b| q > b.0) {
                        best = Some((q, bin, *depth));
                    }
                }
            }
            let Some((q, bin, depth)) = best else {
                continue;
            };
            let ray_in_view = k.ray(u as f64, v as f64);
            let centre = origin + rotation * ray_in_view * (depth / ray_in_view.z);
            let theta = jaw_angle_rad(bin, first.bins);
            let axis = rotation * Vector3::new(theta.cos(), theta.sin(), 0.0);
            let (grasp, contacts) = scene.centred_jaw_grasp(
                &JawGrasp {
                    centre,
                    axis,
                    approach,
                },
                jaw,
            );
            let width_m = contacts.map_or(jaw.max_width_m, |c| c.width_m);
            out.push(jaw_candidate(
                &grasp.centre,
                &axis,
                &approach,
                f64::from(q),
                width_m,
                view_index,
                [u as f32, v as f32],
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meshes::mesh::Mesh;
    use crate::rendering::views::ViewSphere;

    /// A 60 × 40 × 30 mm box resting on the table, its bottom at z = 0.
    fn box_mesh() -> Mesh {
        let (a, b, c) = (0.03, 0.02, 0.03);
        crate::meshes::part::extrude(&[[-a, 0.0], [a, 0.0], [a, c], [-a, c]], 2.0 * b)
    }

    /// The one view 0.6 m from the target, `tilt_deg` from vertical.
    fn view_tilted(tilt_deg: f64) -> View {
        ViewSphere {
            rings: vec![(0.6, tilt_deg.to_radians())],
            azimuths: 1,
            ..ViewSphere::dexnet_default()
        }
        .views()[0]
    }

    /// A suction network's map of `view` (stride 4, cell (h, w) at pixel (4w, 4h)) that
    /// rates every cell 1.
    fn map_rating_every_cell_1(view: &View) -> QualityMap {
        let k = view.intrinsics;
        let (rows, cols) = (k.height as usize / 4, k.width as usize / 4);
        QualityMap {
            rows,
            cols,
            bins: 1,
            q: vec![1.0; rows * cols],
            stride_px: 4,
            offset_px: 0,
        }
    }

    #[test]
    fn gripper_depths_stay_near_the_part_in_a_view_from_the_side() {
        let scene = Scene::new(&box_mesh()).unwrap();
        for tilt in [5.0, 75.0] {
            let rendered = render(&scene, &view_tilted(tilt), 0.0, 1);
            let image_far = rendered
                .depth
                .depth_m
                .iter()
                .copied()
                .fold(0.0f32, f32::max);
            let depths = gripper_depths(&rendered, 4);
            assert_eq!(depths.len(), 4);
            // The camera is 0.6 m from a 30 mm-high box: every depth within 0.4 m of it.
            assert!(
                depths.iter().all(|d| (0.5..1.0).contains(d)),
                "tilt {tilt}: {depths:?} (image reaches {image_far} m)"
            );
            if tilt > 45.0 {
                assert!(
                    image_far > 2.0,
                    "the view from the side sees far: {image_far}"
                );
            }
        }
    }

    #[test]
    fn the_robust_map_averages_a_cell_with_its_neighbours_on_the_part() {
        let scene = Scene::new(&box_mesh()).unwrap();
        let view = view_tilted(0.0);
        let rendered = render(&scene, &view, 0.0, 1);
        let mut map = map_rating_every_cell_1(&view);
        let (rows, cols) = (map.rows, map.cols);
        let on_part = |h: usize, w: usize| rendered.sees_part(4 * w, 4 * h);
        // A cell in the middle of the top face, all of whose neighbours see the part.
        let (h, w) = (rows / 2, cols / 2);
        assert!((h - 1..=h + 1).all(|a| (w - 1..=w + 1).all(|b| on_part(a, b))));
        // One bad neighbour: (8 · 1 + 0) / 9.
        map.q[(h - 1) * cols + w] = 0.0;
        let robust = robust_suction_map(&rendered, &map);
        assert!((robust.at(0, h, w) - 8.0 / 9.0).abs() < 1e-6);
        assert!((robust.at(0, h + 1, w) - 1.0).abs() < 1e-6);
        // A cell at the face's edge: its neighbours off the part count 0.
        let edge = (0..cols).find(|&b| on_part(h, b)).unwrap();
        let seen = (h - 1..=h + 1)
            .flat_map(|a| (edge - 1..=edge + 1).map(move |b| (a, b)))
            .filter(|&(a, b)| on_part(a, b))
            .count();
        assert!(seen < 9, "{seen}");
        let robust = robust_suction_map(&rendered, &map);
        assert!((robust.at(0, h, edge) - seen as f32 / 9.0).abs() < 1e-6);
        // A table cell far from the part: no neighbour sees the part.
        assert_eq!(robust.at(0, 2, 2), 0.0);
    }

    #[test]
    fn network_suction_candidates_keep_to_the_optical_axis_cone() {
        // A view 40° from vertical: the box's top (40° from the optical axis) and the side
        // facing the camera (50°) are both seen, the other side faces at grazing angles.
        let scene = Scene::new(&box_mesh()).unwrap();
        let view = view_tilted(40.0);
        let rendered = render(&scene, &view, 0.0, 1);
        let map = map_rating_every_cell_1(&view);
        let optical_axis = view.optical_axis();
        let tilt = |normal: &Vector3<f64>| (-normal).angle(&optical_axis);
        // The grid sees faces both inside and outside the cone, so the test can fail.
        let hits = scene.grid_hits(&view, 4, 0);
        let oblique = hits
            .iter()
            .filter(|h| tilt(&h.normal) > MAX_SUCTION_APPROACH_TO_OPTICAL_AXIS_RAD)
            .count();
        assert!(oblique > 20, "{oblique} oblique hits of {}", hits.len());
        let candidates = suction_candidates(&scene, &view, 0, &rendered, &map);
        assert_eq!(candidates.len(), 0, "no face of this view is within 30°");
        // Seen from 20° the top face is inside the cone and keeps its cells; the side
        // faces (70° and more) do not.
        let steep = view_tilted(20.0);
        let rendered = render(&scene, &steep, 0.0, 1);
        let candidates = suction_candidates(&scene, &steep, 0, &rendered, &map);
        let top_hits = scene
            .grid_hits(&steep, 4, 0)
            .iter()
            .filter(|h| h.normal.z > 0.999)
            .count();
        assert!(top_hits > 100, "{top_hits} top-face hits");
        assert_eq!(
            candidates.len(),
            top_hits,
            "every top-face cell, nothing else"
        );
        for c in &candidates {
            let approach = Vector3::from(c.approach.map(f64::from));
            assert!((approach.z + 1.0).abs() < 1e-3, "{:?}", c.approach);
            assert!((c.position[2] - 0.03).abs() < 1e-5);
        }
    }

    #[test]
    fn rendered_depth_of_a_box_matches_the_analytic_depth() {
        let scene = Scene::new(&box_mesh()).unwrap();
        // A tilted view, so that top face, side faces and table all appear.
        let view = view_tilted(12.0);
        let rendered = render(&scene, &view, 0.0, 1);
        let camera_from_object = view.object_from_view.inverse();
        let k = view.intrinsics;
        let (mut top, mut table, mut worst) = (0, 0, 0.0f64);
        for v in 0..k.height as usize {
            for u in 0..k.width as usize {
                // Analytic: intersect the pixel's ray with the top plane z = 0.03 and the
                // table z = 0, in the object frame.
                let dir = view.object_from_view.rotation * k.ray(u as f64, v as f64);
                let o = view.object_from_view.translation.vector;
                let hit = |z: f64| {
                    let t = (z - o.z) / dir.z;
                    let p = o + t * dir;
                    (t, p)
                };
                let (t_top, p_top) = hit(0.03);
                let on_top = p_top.x.abs() < 0.0299 && p_top.y.abs() < 0.0199;
                let (t_table, p_table) = hit(0.0);
                let beside = p_table.x.abs() > 0.0301 || p_table.y.abs() > 0.0201;
                let depth = f64::from(rendered.depth.at(u, v));
                let expected = if on_top {
                    top += 1;
                    Some(t_top)
                } else if beside && !rendered.part_mask[v * k.width as usize + u] {
                    table += 1;
                    Some(t_table)
                } else {
                    None
                };
                if let Some(t) = expected {
                    let analytic = (camera_from_object * Point3::from(o + t * dir)).z;
                    worst = worst.max((depth - analytic).abs());
                }
            }
        }
        assert!(
            top > 2000 && table > 100_000,
            "{top} top pixels, {table} table pixels"
        );
        assert!(worst < 1e-4, "worst depth error {worst} m");
        // Noise has the requested spread.
        let noisy = render(&scene, &view, 0.001, 7);
        let differences: Vec<f64> = noisy
            .depth
            .depth_m
            .iter()
            .zip(&rendered.depth.depth_m)
            .map(|(a, b)| f64::from(a - b))
            .collect();
        let rms =
            (differences.iter().map(|d| d * d).sum::<f64>() / differences.len() as f64).sqrt();
        assert!((rms - 0.001).abs() < 1e-4, "noise rms {rms}");
    }
}
