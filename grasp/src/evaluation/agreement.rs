//! Agreement of the analytic suction quality with a network's: on rendered views of a
//! part, every network candidate ([`crate::rendering::render::suction_candidates`]) gets the
//! analytic robust seal of a cup at its point and approach ([`Scene::robust_seal`]), and
//! the area under the ROC curve says how well the analytic score ranks the cells the
//! network rates positive. With the Dex-Net 4.0 network, validated on a physical robot,
//! as the reference, this checks the success model on parts no model has seen. On a real
//! camera image the image's own surface ([`crate::rendering::depth_mesh`]) stands in for the
//! mesh, and each cell's approach is the normal of the image's points around it
//! ([`crate::rendering::image_normals`]), not of the noisy triangle it hits.

use crate::evaluation::stats::quantile;
use crate::meshes::mesh::Mesh;
use crate::quality::candidates::CandidateConfig;
use crate::quality::dataset::roc_auc;
use crate::quality::gqcnn::{Gqcnn, GqcnnError, QualityMap};
use crate::quality::jaw_gripper::JawConfig;
use crate::quality::parallel_jaw::JawGrasp;
use crate::quality::scene::{Perturbation, Scene, SceneError};
use crate::quality::suction_cup::SuctionCup;
use crate::rendering::depth_image::{DepthImage, Mask};
use crate::rendering::depth_mesh::{depth_surface, MAX_DEPTH_STEP_M};
use crate::rendering::image_normals::{PlacedImage, IMAGE_NORMAL_RADIUS_M};
use crate::rendering::render::{
    gripper_depths, jaw_candidates, render, robust_suction_map, suction_candidates, RenderedView,
};
use crate::rendering::views::{Intrinsics, View, ViewSphere};
use base::rng::Rng;
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

/// The shared industrial meshes the agreement is measured on: `meshes/NAME.obj` in
/// `../shared/data`.
pub const SHARED_MESHES: [&str; 4] = ["bar_clamp", "gearbox", "mount1", "part1"];

/// Every `step`-th view of the default Dex-Net-like view sphere (36 views), the views the
/// agreement is measured on: step 3 (12 views) for suction, 9 (4) for the parallel jaw.
pub fn sphere_views(step: usize) -> Vec<View> {
    ViewSphere::dexnet_default()
        .views()
        .into_iter()
        .step_by(step.max(1))
        .collect()
}

/// Side (px) of the image tiles a real image's cells are drawn by in the AUC's interval
/// ([`CellScores::numbered_by_image_tile`]): 48 px is 67 mm at the PhoXi image's 0.77 m,
/// about one object of its clutter.
pub const IMAGE_TILE_PX: f64 = 48.0;

/// Why cells could not be scored.
#[derive(Debug, thiserror::Error)]
pub enum AgreementError {
    /// The network failed.
    #[error(transparent)]
    Model(#[from] GqcnnError),
    /// The image's surface could not be ray cast.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The mask and the depth image differ in size.
    #[error("the mask is {mask:?} px but the depth image {depth:?} px")]
    MaskSize {
        /// Mask width and height (px).
        mask: (usize, usize),
        /// Depth image width and height (px).
        depth: (usize, usize),
    },
}

/// How the analytic robust seal is sampled: the cup and the perturbations of every cell.
struct SealSampling<'a> {
    cup: &'a SuctionCup,
    perturbation: Perturbation,
}

/// The analytic robust seal and the network's Q of every suction cell of one view, numbered
/// `view_number`; the cup approaches along the reverse of `outward_at(point, hit normal)`.
fn score_view(
    scene: &Scene,
    (view, view_number): (&View, u32),
    rendered: &RenderedView,
    map: &QualityMap,
    seal: &SealSampling,
    outward_at: impl Fn(&Point3<f64>, Vector3<f64>) -> Vector3<f64>,
    out: &mut CellScores,
) {
    for c in suction_candidates(scene, view, 0, rendered, map) {
        let p = Point3::from(c.position.map(f64::from));
        let outward = outward_at(&p, -Vector3::from(c.approach.map(f64::from)));
        out.analytic
            .push(scene.robust_seal(&p, &outward, seal.cup, &seal.perturbation));
        out.network.push(f64::from(c.quality));
        out.cells.push((p, outward));
        out.views.push(view_number);
    }
}

/// Paired scores of the cells of some views: the analytic robust seal and the network's Q.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CellScores {
    /// Analytic robust seal probability of each cell, 0..1.
    pub analytic: Vec<f64>,
    /// The network's Q of each cell, 0..1.
    pub network: Vec<f64>,
    /// Contact point (m) and outward unit normal of each cell, in its scene's frame.
    pub cells: Vec<(Point3<f64>, Vector3<f64>)>,
    /// The rendered view (or camera image) each cell came from: the cells of one view share
    /// a number, and [`CellScores::extend`] numbers the appended views after these.
    pub views: Vec<u32>,
}

impl CellScores {
    /// Appends the cells of `other`.
    pub fn extend(&mut self, other: &CellScores) {
        self.analytic.extend(&other.analytic);
        self.network.extend(&other.network);
        self.cells.extend(&other.cells);
        let first = self.views.iter().max().map_or(0, |last| last + 1);
        self.views
            .extend(other.views.iter().map(|view| view + first));
    }

    /// Scores the same cells of `scene` again with the cup of `config`: the analytic robust
    /// seal under `perturbation` (tangent shift m, tilt rad), `samples` perturbations each;
    /// the network's Q stays.
    pub fn rescore(
        &mut self,
        scene: &Scene,
        config: &CandidateConfig,
        perturbation: (f64, f64),
        samples: usize,
    ) {
        let perturbation = Perturbation::new(perturbation, samples, 0);
        self.analytic = self
            .cells
            .iter()
            .map(|(p, outward)| scene.robust_seal(p, outward, &config.cup, &perturbation))
            .collect();
    }

    /// Cells the network rates at least `threshold`.
    pub fn network_positives(&self, threshold: f64) -> usize {
        self.network.iter().filter(|q| **q >= threshold).count()
    }

    /// AUC of the analytic score against the network's verdict (Q ≥ `threshold` is
    /// positive); `None` when a class is empty.
    pub fn analytic_auc(&self, threshold: f64) -> Option<f64> {
        roc_auc(&self.analytic, &self.network_verdicts(threshold))
    }

    /// AUC of the network's Q against the analytic verdict (robust seal ≥ `threshold` is
    /// positive); `None` when a class is empty.
    pub fn network_auc(&self, threshold: f64) -> Option<f64> {
        roc_auc(&self.network, &self.analytic_verdicts(threshold))
    }

    /// Whether the network rates each cell at least `threshold`: the positives the
    /// analytic score is ranked against.
    fn network_verdicts(&self, threshold: f64) -> Vec<bool> {
        self.network.iter().map(|q| *q >= threshold).collect()
    }

    /// Whether the analytic score of each cell is at least `threshold`: the positives the
    /// network's Q is ranked against.
    fn analytic_verdicts(&self, threshold: f64) -> Vec<bool> {
        self.analytic.iter().map(|s| *s >= threshold).collect()
    }

    /// The 95 % interval (2.5th and 97.5th percentiles) of [`CellScores::analytic_auc`]
    /// over `resamples` draws of whole views with replacement, from `seed`: the cells of one
    /// view share the part's pose and the camera, so the view, not the cell, is the
    /// independent draw. `None` with fewer than two views, or when no draw holds both
    /// classes.
    pub fn analytic_auc_interval(
        &self,
        threshold: f64,
        resamples: usize,
        seed: u64,
    ) -> Option<(f64, f64)> {
        let positives = self.network_verdicts(threshold);
        view_bootstrap(&self.analytic, &positives, &self.views, resamples, seed)
    }

    /// The 95 % interval of [`CellScores::network_auc`] over `resamples` draws of whole
    /// views with replacement, from `seed`, as [`CellScores::analytic_auc_interval`].
    pub fn network_auc_interval(
        &self,
        threshold: f64,
        resamples: usize,
        seed: u64,
    ) -> Option<(f64, f64)> {
        let positives = self.analytic_verdicts(threshold);
        view_bootstrap(&self.network, &positives, &self.views, resamples, seed)
    }

    /// These cells, all from one camera image, numbered as [`CellScores::views`] by the
    /// square tile of `tile_px` pixels their point falls in, so that the intervals over
    /// "views" ([`CellScores::analytic_auc_interval`]) draw tiles of the image: neighbouring
    /// cells of one image share an object and its pose, so a single image's cells are no
    /// more independent than one rendered view's. `object_from_camera` is the camera's pose
    /// in the cells' frame and `intrinsics` its model; a point behind the camera joins the
    /// first tile. Tiles without cells are skipped in the numbering.
    pub fn numbered_by_image_tile(
        &self,
        intrinsics: &Intrinsics,
        object_from_camera: &Isometry3<f64>,
        tile_px: f64,
    ) -> CellScores {
        let camera_from_object = object_from_camera.inverse();
        let tile_of = |p: &Point3<f64>| {
            intrinsics
                .project(&(camera_from_object * p))
                .map_or((0, 0), |(u, v)| {
                    let tile = |x: f64| (x / tile_px).floor().max(0.0) as u32;
                    (tile(v), tile(u))
                })
        };
        let tiles: Vec<(u32, u32)> = self.cells.iter().map(|(p, _)| tile_of(p)).collect();
        let mut distinct = tiles.clone();
        distinct.sort_unstable();
        distinct.dedup();
        let views = tiles
            .iter()
            .map(|t| distinct.binary_search(t).map_or(0, |i| i as u32))
            .collect();
        CellScores {
            views,
            ..self.clone()
        }
    }
}

/// The 2.5th and 97.5th percentiles of the AUC of `scores` against `positives` when the
/// cells' `views` are drawn again with replacement, `resamples` times from `seed`; draws
/// with an empty class are left out. `None` with fewer than two views, slices of unequal
/// length, or no draw with both classes.
fn view_bootstrap(
    scores: &[f64],
    positives: &[bool],
    views: &[u32],
    resamples: usize,
    seed: u64,
) -> Option<(f64, f64)> {
    if scores.len() != positives.len() || scores.len() != views.len() {
        return None;
    }
    let count = views.iter().max().map_or(0, |last| *last as usize + 1);
    let mut cells_of_view: Vec<Vec<usize>> = vec![Vec::new(); count];
    for (cell, view) in views.iter().enumerate() {
        cells_of_view[*view as usize].push(cell);
    }
    cells_of_view.retain(|cells| !cells.is_empty());
    if cells_of_view.len() < 2 {
        return None;
    }
    let mut random = Rng::new(seed);
    let (mut drawn_scores, mut drawn_positives) = (Vec::new(), Vec::new());
    let mut aucs = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        drawn_scores.clear();
        drawn_positives.clear();
        for _ in 0..cells_of_view.len() {
            for &cell in &cells_of_view[random.pick(cells_of_view.len())] {
                drawn_scores.push(scores[cell]);
                drawn_positives.push(positives[cell]);
            }
        }
        aucs.extend(roc_auc(&drawn_scores, &drawn_positives));
    }
    if aucs.is_empty() {
        return None;
    }
    aucs.sort_by(f64::total_cmp);
    Some((quantile(&aucs, 0.025), quantile(&aucs, 0.975)))
}

/// Scores every suction cell of `model` on each of `views` of `scene` (rendered without
/// noise), with the analytic robust seal under `perturbation` (tangent shift m, tilt rad),
/// `samples` perturbations each.
pub fn suction_cell_scores(
    scene: &Scene,
    views: &[View],
    model: &Gqcnn,
    config: &CandidateConfig,
    perturbation: (f64, f64),
    samples: usize,
) -> Result<CellScores, GqcnnError> {
    let seal = SealSampling {
        cup: &config.cup,
        perturbation: Perturbation::new(perturbation, samples, 0),
    };
    let mut out = CellScores::default();
    for (index, view) in views.iter().enumerate() {
        let rendered = render(scene, view, 0.0, index as u64);
        let map = model.run(&rendered.depth, 0.0)?;
        let numbered = (view, index as u32);
        score_view(scene, numbered, &rendered, &map, &seal, |_, n| n, &mut out);
    }
    Ok(out)
}

/// The camera's pose in the frame of a real image's surface ([`image_surface`]): at the
/// origin, turned half a turn about x, so the surface's z points towards the camera and its
/// table lies beneath.
pub fn image_camera_pose() -> Isometry3<f64> {
    Isometry3::from_parts(
        Default::default(),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    )
}

/// The surface of a real depth image (m, holes already filled) from a camera of
/// `intrinsics`, meshed with `MAX_DEPTH_STEP_M`, and the camera's pose in the mesh's frame
/// ([`image_camera_pose`]).
pub fn image_surface(depth: &DepthImage, intrinsics: Intrinsics) -> (Mesh, Isometry3<f64>) {
    let object_from_camera = image_camera_pose();
    let surface = depth_surface(depth, &intrinsics, &object_from_camera, MAX_DEPTH_STEP_M);
    (surface, object_from_camera)
}

/// [`image_surface`] as a scene, and the camera's pose in the scene's frame.
pub fn image_scene(
    depth: &DepthImage,
    intrinsics: Intrinsics,
) -> Result<(Scene, Isometry3<f64>), SceneError> {
    let (surface, object_from_camera) = image_surface(depth, intrinsics);
    Ok((Scene::new(&surface)?, object_from_camera))
}

/// A parallel-jaw cell of a rendered view: the network's best grasp there (in the scene's
/// frame), its Q, 0..1, and the number of the view it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JawCell {
    /// The cell's best grasp ([`jaw_candidates`]).
    pub grasp: JawGrasp,
    /// The network's Q of that grasp, 0..1.
    pub network: f64,
    /// Index of the view in the views the cells were found on.
    pub view: u32,
}

/// The parallel-jaw cells of the parallel-jaw `model` on each of `views` of `scene`
/// (rendered without noise, the network run at `depth_bins` gripper depths as
/// [`gripper_depths`]): each cell's best grasp ([`jaw_candidates`]) and its Q.
pub fn jaw_cells(
    scene: &Scene,
    views: &[View],
    model: &Gqcnn,
    jaw: &JawConfig,
    depth_bins: usize,
) -> Result<Vec<JawCell>, GqcnnError> {
    let mut out = Vec::new();
    for (index, view) in views.iter().enumerate() {
        let rendered = render(scene, view, 0.0, index as u64);
        let maps = gripper_depths(&rendered, depth_bins)
            .into_iter()
            .map(|depth| Ok((depth, model.run(&rendered.depth, depth)?)))
            .collect::<Result<Vec<_>, GqcnnError>>()?;
        for c in jaw_candidates(scene, view, index as u32, &rendered, &maps, jaw) {
            out.push(JawCell {
                grasp: JawGrasp {
                    centre: Point3::from(c.position.map(f64::from)),
                    axis: Vector3::from(c.axis.map(f64::from)),
                    approach: Vector3::from(c.approach.map(f64::from)),
                },
                network: f64::from(c.quality),
                view: index as u32,
            });
        }
    }
    Ok(out)
}

/// Each of `cells` of `scene` scored: the analytic robust antipodal closing under
/// `perturbation`, times the grip's resistance to the part's weight
/// ([`Scene::robust_jaw_success`]), against the network's Q. The normals in
/// [`CellScores::cells`] are the grasps' reversed approaches.
pub fn score_jaw_cells(
    scene: &Scene,
    cells: &[JawCell],
    jaw: &JawConfig,
    perturbation: &Perturbation,
) -> CellScores {
    let mut out = CellScores::default();
    for cell in cells {
        out.analytic
            .push(scene.robust_jaw_success(&cell.grasp, jaw, perturbation));
        out.network.push(cell.network);
        out.cells.push((cell.grasp.centre, -cell.grasp.approach));
        out.views.push(cell.view);
    }
    out
}

/// A real depth image (m, holes filled) from a camera of `intrinsics` as a scene, the view
/// that sees it and the rendered view whose part is `objects`: the image's own surface
/// ([`image_scene`]), the camera where it took the image. A mask of another size is
/// refused.
fn image_as_view(
    depth: &DepthImage,
    objects: &Mask,
    intrinsics: Intrinsics,
) -> Result<(Scene, View, RenderedView), AgreementError> {
    if (objects.width, objects.height) != (depth.width, depth.height) {
        return Err(AgreementError::MaskSize {
            mask: (objects.width, objects.height),
            depth: (depth.width, depth.height),
        });
    }
    let (scene, object_from_camera) = image_scene(depth, intrinsics)?;
    let view = View {
        object_from_view: object_from_camera,
        intrinsics,
    };
    let rendered = RenderedView {
        depth: depth.clone(),
        part_mask: objects.inside.clone(),
    };
    Ok((scene, view, rendered))
}

/// Scores every suction cell of `model` that lies on `objects` in a real depth image (m,
/// holes already filled) from a camera of `intrinsics`: the image's surface, meshed with
/// `MAX_DEPTH_STEP_M` and seen from that camera, is the scene whose robust seal each
/// cell gets, the cup approaching along the normal of the plane fitted to the image's
/// points within `IMAGE_NORMAL_RADIUS_M` of the cell (the hit triangle's where too few
/// points are near). The scene's frame has z towards the camera, so its table lies
/// beneath.
pub fn suction_cell_scores_on_image(
    depth: &DepthImage,
    objects: &Mask,
    intrinsics: Intrinsics,
    model: &Gqcnn,
    config: &CandidateConfig,
    perturbation: (f64, f64),
    samples: usize,
) -> Result<CellScores, AgreementError> {
    let (scene, view, rendered) = image_as_view(depth, objects, intrinsics)?;
    let object_from_camera = view.object_from_view;
    let map = model.run(depth, 0.0)?;
    let seal = SealSampling {
        cup: &config.cup,
        perturbation: Perturbation::new(perturbation, samples, 0),
    };
    let image = PlacedImage {
        depth,
        intrinsics,
        object_from_camera,
    };
    let fitted = |p: &Point3<f64>, hit: Vector3<f64>| {
        image.normal_at(p, IMAGE_NORMAL_RADIUS_M).unwrap_or(hit)
    };
    let mut out = CellScores::default();
    score_view(&scene, (&view, 0), &rendered, &map, &seal, fitted, &mut out);
    Ok(out)
}

/// The value of `map` at the cell whose centre pixel is nearest `(u, v)` (px), clamped to
/// 0..1.
fn at_pixel(map: &QualityMap, u: f32, v: f32) -> f64 {
    let cell = |x: f32, cells: usize| {
        let i = ((x - map.offset_px as f32) / map.stride_px as f32).round();
        (i.max(0.0) as usize).min(cells.saturating_sub(1))
    };
    f64::from(
        map.at(0, cell(v, map.rows), cell(u, map.cols))
            .clamp(0.0, 1.0),
    )
}

/// Two suction networks' maps of one view compared on the reference network's cells that
/// see the part (`render::suction_candidates` of `reference`, view number `index`): in
/// [`CellScores::network`] the reference's Q, in [`CellScores::analytic`] the other
/// network's at the cell nearest, read from `own` (its map) and, second, from its 3 × 3
/// mean (`render::robust_suction_map`, what the selector rates candidates by).
pub fn network_cell_scores(
    scene: &Scene,
    (view, index): (&View, u32),
    rendered: &RenderedView,
    reference: &QualityMap,
    own: &QualityMap,
) -> [CellScores; 2] {
    let mean = robust_suction_map(rendered, own);
    let mut out: [CellScores; 2] = Default::default();
    for c in suction_candidates(scene, view, index, rendered, reference) {
        let [u, v] = c.pixel;
        let p = Point3::from(c.position.map(f64::from));
        let outward = -Vector3::from(c.approach.map(f64::from));
        for (scores, map) in out.iter_mut().zip([own, &mean]) {
            scores.analytic.push(at_pixel(map, u, v));
            scores.network.push(f64::from(c.quality));
            scores.cells.push((p, outward));
            scores.views.push(index);
        }
    }
    out
}

/// [`network_cell_scores`] of `reference` and `model` on one real camera image (`depth`,
/// holes already filled, from a camera of `intrinsics`), on its cells inside `objects`,
/// numbered by the image's tiles of [`IMAGE_TILE_PX`] ([`CellScores::numbered_by_image_tile`])
/// so that intervals draw tiles. Both networks must be planned for the image's size.
pub fn network_cell_scores_on_image(
    depth: &DepthImage,
    objects: &Mask,
    intrinsics: Intrinsics,
    (reference, model): (&Gqcnn, &Gqcnn),
) -> Result<[CellScores; 2], AgreementError> {
    let (scene, view, rendered) = image_as_view(depth, objects, intrinsics)?;
    let camera = view.object_from_view;
    let reference_map = reference.run(depth, 0.0)?;
    let own = model.run(depth, 0.0)?;
    let scores = network_cell_scores(&scene, (&view, 0), &rendered, &reference_map, &own);
    Ok(scores.map(|s| s.numbered_by_image_tile(&intrinsics, &camera, IMAGE_TILE_PX)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_of_an_image_are_numbered_by_the_tile_they_fall_in() {
        // A camera 0.5 m above the scene's origin looking down −z (the image surface's
        // pose); cells at pixels (5, 5), (15, 5), (5, 15), (17, 3) with 10 px tiles: the
        // first and last share a tile, and the numbering follows the tiles' order (row, then
        // column), skipping empty ones.
        let k = Intrinsics {
            fx: 500.0,
            fy: 500.0,
            cx: 0.0,
            cy: 0.0,
            width: 20,
            height: 20,
        };
        let camera = Isometry3::from_parts(
            Vector3::new(0.0, 0.0, 0.5).into(),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
        let at_pixel = |u: f64, v: f64| camera * k.point_at_depth(u, v, 0.5);
        let points = [(5.0, 5.0), (15.0, 5.0), (5.0, 15.0), (17.0, 3.0)];
        let scores = CellScores {
            analytic: vec![1.0, 0.0, 1.0, 0.0],
            network: vec![0.9, 0.1, 0.8, 0.2],
            cells: points
                .iter()
                .map(|(u, v)| (at_pixel(*u, *v), Vector3::z()))
                .collect(),
            views: vec![0; 4],
        };
        let tiled = scores.numbered_by_image_tile(&k, &camera, 10.0);
        assert_eq!(tiled.views, vec![0, 1, 2, 1]);
        assert_eq!(tiled.analytic, scores.analytic);
        assert_eq!(tiled.cells, scores.cells);
        // Drawn by three tiles the interval exists; drawn by one it does not.
        assert!(tiled.analytic_auc_interval(0.5, 100, 1).is_some());
        let one = scores.numbered_by_image_tile(&k, &camera, 1000.0);
        assert_eq!(one.views, vec![0; 4]);
        assert!(one.analytic_auc_interval(0.5, 100, 1).is_none());
    }

    #[test]
    fn an_image_surface_lies_beneath_its_camera() {
        // A flat image 0.5 m deep: its surface is the plane 0.5 m below the camera, which
        // looks down the scene's −z, and the scene built on it casts onto it there.
        let (width, height) = (20, 16);
        let depth = DepthImage {
            width,
            height,
            depth_m: vec![0.5; width * height],
        };
        let k = Intrinsics {
            fx: 500.0,
            fy: 500.0,
            cx: 9.5,
            cy: 7.5,
            width: width as u32,
            height: height as u32,
        };
        let (surface, object_from_camera) = image_surface(&depth, k);
        assert_eq!(surface.vertices.len(), width * height);
        assert!(surface.vertices.iter().all(|v| (v[2] + 0.5).abs() < 1e-6));
        let camera = object_from_camera * Point3::origin();
        let down = object_from_camera * Vector3::z();
        assert!((down + Vector3::z()).norm() < 1e-12);
        let (scene, _) = image_scene(&depth, k).unwrap();
        let (t, normal) = scene.cast_part(&camera, &down, 1.0).unwrap();
        assert!((t - 0.5).abs() < 1e-6 && normal.z > 0.999, "{t} {normal:?}");
    }

    #[test]
    fn auc_in_both_directions() {
        let scores = CellScores {
            analytic: vec![0.0, 0.2, 0.9, 1.0],
            network: vec![0.1, 0.6, 0.7, 0.9],
            cells: Vec::new(),
            views: vec![0; 4],
        };
        assert_eq!(scores.network_positives(0.5), 3);
        // Network positives 0.2, 0.9, 1.0 against the negative 0.0: all ranked above.
        assert_eq!(scores.analytic_auc(0.5), Some(1.0));
        // Analytic positives (0.9, 1.0) have network 0.7, 0.9 against 0.1, 0.6.
        assert_eq!(scores.network_auc(0.5), Some(1.0));
        let mut both = scores.clone();
        both.extend(&CellScores {
            analytic: vec![1.0],
            network: vec![0.0],
            cells: Vec::new(),
            views: vec![0],
        });
        // The appended set's view is numbered after the first set's.
        assert_eq!(both.views, vec![0, 0, 0, 0, 1]);
        assert!(both.network_auc(0.5).unwrap() < 1.0);
        assert_eq!(CellScores::default().analytic_auc(0.5), None);
    }

    /// One view of four cells: the network's positives get analytic scores `ranked`.
    fn one_view(ranked: [f64; 2]) -> CellScores {
        CellScores {
            analytic: vec![0.5, 0.5, ranked[0], ranked[1]],
            network: vec![0.1, 0.2, 0.8, 0.9],
            cells: Vec::new(),
            views: vec![0; 4],
        }
    }

    #[test]
    fn view_bootstrap_interval() {
        // Identical views: every draw is the same set of cells, so the interval is the
        // AUC itself.
        let mut same = one_view([0.9, 1.0]);
        same.extend(&one_view([0.9, 1.0]));
        same.extend(&one_view([0.9, 1.0]));
        assert_eq!(same.analytic_auc(0.5), Some(1.0));
        assert_eq!(same.analytic_auc_interval(0.5, 200, 1), Some((1.0, 1.0)));
        // Two views that rank perfectly and two that rank backwards: AUC 0.5 pooled, and
        // draws of the four views spread widely about it.
        let mut mixed = one_view([0.9, 1.0]);
        mixed.extend(&one_view([0.9, 1.0]));
        mixed.extend(&one_view([0.0, 0.1]));
        mixed.extend(&one_view([0.0, 0.1]));
        assert_eq!(mixed.analytic_auc(0.5), Some(0.5));
        let (low, high) = mixed.analytic_auc_interval(0.5, 400, 1).unwrap();
        assert!(low < 0.3 && high > 0.7, "{low} {high}");
        // The same seed gives the same interval.
        assert_eq!(mixed.analytic_auc_interval(0.5, 400, 1), Some((low, high)));
        // One view has nothing to draw from.
        assert_eq!(
            one_view([0.9, 1.0]).analytic_auc_interval(0.5, 200, 1),
            None
        );
        // Analytic positives (≥ 0.5) are 12 of the 16 cells; the interval exists both ways.
        assert!(mixed.network_auc_interval(0.5, 200, 1).is_some());
    }
}
