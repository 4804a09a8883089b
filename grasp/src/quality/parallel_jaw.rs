//! Analytic parallel-jaw grasp quality on the mesh itself (DESIGN §5).
//!
//! A grasp is a centre, a jaw closing axis and an approach direction in the object frame,
//! the way Dex-Net 4.0 deprojects a 2-D grasp (centre pixel, angle, gripper depth) from a
//! view: the gripper comes down the view's optical axis with its jaws open at the largest
//! width, closes along the axis, and must
//! - reach its depth without a finger or the palm touching the part, and without a
//!   fingertip going through the table;
//! - find a contact on each side within the gripper's opening, and
//! - push along its closing axis inside the friction cone of both contacts (antipodal).
//!
//! The score is the antipodal margin times the resistance to the part's weight
//! ([`crate::quality::weight::jaw_load_ratio`]: the grip's friction against the weight and its
//! moment about the contacts, the twist about the contact line above all); the robust score is the fraction of small pose perturbations that still
//! give an antipodal, collision-free grasp.

use crate::quality::candidates::Candidate;
use crate::quality::jaw_gripper::JawConfig;
use crate::quality::scene::{GridHit, Perturbation, Scene};
use crate::quality::weight::{jaw_load_ratio, safety_score, JawLimits};
use crate::rendering::views::View;
use nalgebra::{Point3, Vector3};
use shm_types::Gripper;

/// Angle bins over half a turn of the jaw axis about the approach, as the Dex-Net 4.0
/// parallel-jaw FC-GQ-CNN ([`jaw_angle_rad`]).
pub(crate) const ANGLE_BINS: usize = 16;

/// A parallel-jaw grasp in the object frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JawGrasp {
    /// Centre between the jaws on the closing plane (m, object frame).
    pub centre: Point3<f64>,
    /// Unit jaw closing axis, perpendicular to `approach`.
    pub axis: Vector3<f64>,
    /// Unit approach direction (the gripper moves along it towards the part).
    pub approach: Vector3<f64>,
}

/// Where the jaws touch the part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JawContacts {
    /// Contact points on the +axis and the −axis side (m, object frame).
    pub points: [Point3<f64>; 2],
    /// Outward surface normals at the contacts.
    pub normals: [Vector3<f64>; 2],
    /// Closing width: distance between the contacts along the axis (m).
    pub width_m: f64,
    /// Angle between each contact's outward normal and the closing axis pointing out of
    /// the grasp (rad); antipodal when both are within atan(friction).
    pub cone_angles_rad: [f64; 2],
}

/// Why a jaw grasp fails.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JawFailure {
    /// A finger meets the part on its way down.
    FingerCollision,
    /// The part reaches above the palm between the fingers.
    PalmCollision,
    /// A fingertip would go through the table.
    Table,
    /// Nothing between the jaws.
    NoContact,
    /// The jaws close to less than the smallest width.
    TooNarrow,
}

/// Why a parallel-jaw grasp's robust success ([`Scene::robust_jaw_success`]) falls below a
/// threshold: the first of these, in the order the check meets them, that applies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JawShortfall {
    /// At its exact pose the jaws do not close on the part.
    Closing(JawFailure),
    /// The jaws close at the exact pose, but a contact's normal lies outside the friction
    /// cone.
    Friction,
    /// It holds at its exact pose, but under too few of the pose perturbations.
    PoseError,
    /// It closes under enough perturbations, but the grip holds the part's weight too
    /// weakly.
    Weight,
}

impl JawContacts {
    /// Whether both contacts lie inside their friction cones, of half-angle atan(`friction`):
    /// the closing is antipodal.
    pub fn antipodal(&self, friction: f64) -> bool {
        let cone = friction.atan();
        self.cone_angles_rad.iter().all(|angle| *angle <= cone)
    }
}

impl JawGrasp {
    /// Unit vector across the pads: approach × axis.
    fn binormal(&self) -> Vector3<f64> {
        self.approach.cross(&self.axis)
    }
}

impl Scene {
    /// Closes the gripper on the part: checks the fingers' and the palm's path and the
    /// table, then returns where the pads touch.
    pub fn jaw_contacts(
        &self,
        grasp: &JawGrasp,
        config: &JawConfig,
    ) -> Result<JawContacts, JawFailure> {
        let a = grasp.approach;
        let b = grasp.binormal();
        let half_open = config.max_width_m / 2.0;
        let tip = grasp.centre + config.tip_below_centre_m * a;
        let reach = config.finger_length_m;
        const ABOVE_M: f64 = 0.2;
        let pad_offsets = [
            -0.4 * config.finger_width_m,
            0.0,
            0.4 * config.finger_width_m,
        ];
        // Fingers: columns from far above down to the fingertip must be free.
        for side in [1.0, -1.0] {
            for across in [half_open + 1e-4, half_open + config.finger_thickness_m] {
                for &along in &pad_offsets {
                    let bottom = tip + side * across * grasp.axis + along * b;
                    if bottom.z < self.table_z() {
                        return Err(JawFailure::Table);
                    }
                    let top = bottom - ABOVE_M * a;
                    if self.cast_part(&top, &a, ABOVE_M).is_some() {
                        return Err(JawFailure::FingerCollision);
                    }
                }
            }
        }
        // Palm: nothing of the part above it between the fingers.
        let palm = tip - reach * a;
        let palm_half = half_open.min(0.5 * config.palm_width_m);
        for across in [-0.8 * palm_half, 0.0, 0.8 * palm_half] {
            let bottom = palm + across * grasp.axis;
            if self
                .cast_part(&(bottom - ABOVE_M * a), &a, ABOVE_M)
                .is_some()
            {
                return Err(JawFailure::PalmCollision);
            }
        }
        // Close: each pad moves along ∓axis until it touches; the contact is where the
        // closing line through the centre meets the surface (Dex-Net's line contact), or
        // an off-centre pad point when that touches first.
        let mut points = [grasp.centre; 2];
        let mut normals = [Vector3::zeros(); 2];
        for (k, side) in [1.0, -1.0].into_iter().enumerate() {
            let dir = -side * grasp.axis;
            let mut first: Option<(f64, Point3<f64>, Vector3<f64>)> = None;
            for along in [0.0, pad_offsets[0], pad_offsets[2]] {
                let start = grasp.centre + side * half_open * grasp.axis + along * b;
                if let Some((t, n)) = self.cast_part(&start, &dir, config.max_width_m) {
                    if first.is_none_or(|f| t < f.0 - 1e-4) {
                        first = Some((t, start + t * dir, n));
                    }
                }
            }
            let (_, p, n) = first.ok_or(JawFailure::NoContact)?;
            points[k] = p;
            normals[k] = n;
        }
        let width_m = (points[0] - points[1]).dot(&grasp.axis);
        if width_m < config.min_width_m {
            return Err(JawFailure::TooNarrow);
        }
        // The pads push along ∓axis; each force must lie in its contact's friction cone.
        let cone_angles_rad = [
            normals[0].dot(&grasp.axis).clamp(-1.0, 1.0).acos(),
            normals[1].dot(&(-grasp.axis)).clamp(-1.0, 1.0).acos(),
        ];
        Ok(JawContacts {
            points,
            normals,
            width_m,
            cone_angles_rad,
        })
    }

    /// Resistance of a jaw grasp to the part's weight and its moment about the midpoint of
    /// the contacts, 0..1: `quality::weight::safety_score` of the grip's load ratio
    /// (`quality::weight::jaw_load_ratio` about the contact line). The pads hold a twist
    /// about that line only by torsional friction, so a centre of mass far beside the line
    /// makes the part swing out.
    pub fn jaw_wrench_factor(&self, contacts: &JawContacts, config: &JawConfig) -> f64 {
        let mid = Point3::from((contacts.points[0].coords + contacts.points[1].coords) / 2.0);
        let line = (contacts.points[0] - contacts.points[1]).normalize();
        let limits = JawLimits {
            grip_force_n: config.grip_force_n,
            friction: config.friction,
            torsion_radius_m: config.pad_torsion_radius_m,
        };
        safety_score(
            jaw_load_ratio(&self.weight_at(&mid), &line, contacts.width_m, &limits),
            config.safety_factor,
        )
    }

    /// Parallel-jaw quality, 0..1: the antipodal margin 1 − (larger cone angle)/atan(μ)
    /// times [`Scene::jaw_wrench_factor`]; 0 when the grasp fails or is not antipodal.
    pub fn jaw_quality(&self, grasp: &JawGrasp, config: &JawConfig) -> (f64, Option<JawContacts>) {
        match self.jaw_contacts(grasp, config) {
            Ok(contacts) => (self.jaw_quality_at(&contacts, config), Some(contacts)),
            Err(_) => (0.0, None),
        }
    }

    /// [`Scene::jaw_quality`] of a closing whose `contacts` are already known.
    pub fn jaw_quality_at(&self, contacts: &JawContacts, config: &JawConfig) -> f64 {
        let cone = config.friction.atan();
        let worst = contacts.cone_angles_rad[0].max(contacts.cone_angles_rad[1]);
        let margin = (1.0 - worst / cone).max(0.0);
        margin * self.jaw_wrench_factor(contacts, config)
    }

    /// `grasp` moved along its closing axis to the midpoint of its contacts: the jaws, open
    /// symmetrically about the centre, then reach both contacts together, and the tool
    /// opened to the grasp's width about it (the selector's approach check) no longer comes
    /// down with one finger inside the part, as it did about a grid point off that
    /// midpoint, where a robot would shove the part with one finger. `grasp` itself when
    /// its jaws do not close, or the moved grasp does not close on the same width (within
    /// 1 mm). With it, the contacts of the grasp returned; `None` when the jaws do not close.
    pub fn centred_jaw_grasp(
        &self,
        grasp: &JawGrasp,
        config: &JawConfig,
    ) -> (JawGrasp, Option<JawContacts>) {
        let Ok(contacts) = self.jaw_contacts(grasp, config) else {
            return (*grasp, None);
        };
        let (grasp, contacts) = self.centred_on_contacts(grasp, contacts, config);
        (grasp, Some(contacts))
    }

    /// [`Scene::centred_jaw_grasp`] of a grasp whose jaws close on `contacts`, and the
    /// contacts of the grasp returned.
    fn centred_on_contacts(
        &self,
        grasp: &JawGrasp,
        contacts: JawContacts,
        config: &JawConfig,
    ) -> (JawGrasp, JawContacts) {
        let mid = Point3::from((contacts.points[0].coords + contacts.points[1].coords) / 2.0);
        let centred = JawGrasp {
            centre: grasp.centre + (mid - grasp.centre).dot(&grasp.axis) * grasp.axis,
            ..*grasp
        };
        match self.jaw_contacts(&centred, config) {
            Ok(moved) if (moved.width_m - contacts.width_m).abs() <= 1e-3 => (centred, moved),
            _ => (*grasp, contacts),
        }
    }

    /// Robust parallel-jaw success, 0..1: [`Scene::robust_jaw`] under `perturbation`
    /// times [`Scene::jaw_wrench_factor`] at the
    /// grasp's contacts; 0 when the jaws do not close on the part. What the evaluation
    /// judges a jaw grasp by.
    pub fn robust_jaw_success(
        &self,
        grasp: &JawGrasp,
        config: &JawConfig,
        perturbation: &Perturbation,
    ) -> f64 {
        let Ok(contacts) = self.jaw_contacts(grasp, config) else {
            return 0.0;
        };
        self.robust_jaw(grasp, config, perturbation) * self.jaw_wrench_factor(&contacts, config)
    }

    /// Why `grasp`'s robust success under `perturbation` is below `threshold` (0..1), or
    /// `None` when it is not: the closing at the exact pose, its contacts' friction cones,
    /// [`Scene::robust_jaw`] below the threshold, and last the weight factor that
    /// multiplies it.
    pub fn jaw_shortfall(
        &self,
        grasp: &JawGrasp,
        config: &JawConfig,
        perturbation: &Perturbation,
        threshold: f64,
    ) -> Option<JawShortfall> {
        let contacts = match self.jaw_contacts(grasp, config) {
            Ok(contacts) => contacts,
            Err(failure) => return Some(JawShortfall::Closing(failure)),
        };
        if !contacts.antipodal(config.friction) {
            return Some(JawShortfall::Friction);
        }
        let robust = self.robust_jaw(grasp, config, perturbation);
        if robust < threshold {
            return Some(JawShortfall::PoseError);
        }
        (robust * self.jaw_wrench_factor(&contacts, config) < threshold)
            .then_some(JawShortfall::Weight)
    }

    /// Probability that a jaw grasp holds under pose error: the fraction of the
    /// `perturbation`'s draws (centre moved up to its shift along each grasp axis, approach
    /// and axis turned up to its tilt about a random axis) that close collision-free with
    /// both contacts inside their friction cones.
    pub fn robust_jaw(
        &self,
        grasp: &JawGrasp,
        config: &JawConfig,
        perturbation: &Perturbation,
    ) -> f64 {
        let (shift_m, tilt_rad) = (perturbation.shift_m, perturbation.tilt_rad);
        let b = grasp.binormal();
        perturbation.fraction_held(|random| {
            let mut uniform = || random.symmetric();
            let centre = grasp.centre
                + shift_m * (uniform() * grasp.axis + uniform() * b + uniform() * grasp.approach);
            let turn = Vector3::new(uniform(), uniform(), uniform());
            let rotation = nalgebra::UnitQuaternion::from_scaled_axis(
                turn.try_normalize(1e-9).unwrap_or_else(Vector3::z) * tilt_rad * uniform().abs(),
            );
            let moved = JawGrasp {
                centre,
                axis: rotation * grasp.axis,
                approach: rotation * grasp.approach,
            };
            self.jaw_contacts(&moved, config)
                .is_ok_and(|c| c.antipodal(config.friction))
        })
    }

    /// Parallel-jaw candidates of one view at its output-grid `hits`
    /// ([`Scene::grid_hits`]): the gripper comes down the view's optical axis to each depth
    /// below the surface point and closes along each of the `ANGLE_BINS` image-plane
    /// angles; the best of these by [`Scene::jaw_quality`] becomes the cell's candidate
    /// (centre, axis, closing width). With a `perturbation` its quality is the robust one,
    /// [`Scene::robust_jaw_success`], as the evaluation judges a grasp: the exact-pose
    /// margin rates a closing at the fingertips' reach or on a narrow ledge as well as one
    /// in the middle of a face. Without, it is that exact-pose quality. Cells without a
    /// grasp of quality above 0 give none.
    pub fn jaw_view_candidates(
        &self,
        view: &View,
        view_index: u32,
        hits: &[GridHit],
        config: &JawConfig,
        perturbation: Option<&Perturbation>,
    ) -> Vec<Candidate> {
        let rotation = view.object_from_view.rotation;
        let origin = Point3::from(view.object_from_view.translation.vector);
        let approach = rotation * Vector3::z();
        let axes: Vec<Vector3<f64>> = (0..ANGLE_BINS)
            .map(|bin| {
                let theta = jaw_angle_rad(bin, ANGLE_BINS);
                rotation * Vector3::new(theta.cos(), theta.sin(), 0.0)
            })
            .collect();
        let mut out = Vec::new();
        for hit in hits {
            let mut best: Option<(f64, JawGrasp, JawContacts)> = None;
            for &below in &config.depths_below_surface_m {
                let depth = hit.depth_m + below;
                let centre = origin + rotation * hit.ray_in_view * (depth / hit.ray_in_view.z);
                for axis in &axes {
                    let grasp = JawGrasp {
                        centre,
                        axis: *axis,
                        approach,
                    };
                    if let (q, Some(c)) = self.jaw_quality(&grasp, config) {
                        if q > 0.0 && best.is_none_or(|b| q > b.0) {
                            best = Some((q, grasp, c));
                        }
                    }
                }
            }
            let Some((_, grasp, contacts)) = best else {
                continue;
            };
            let (grasp, contacts) = self.centred_on_contacts(&grasp, contacts, config);
            let exact_q = self.jaw_quality_at(&contacts, config);
            let q = perturbation.map_or(exact_q, |perturbation| {
                self.robust_jaw_success(&grasp, config, perturbation)
            });
            if q > 0.0 {
                out.push(jaw_candidate(
                    &grasp.centre,
                    &grasp.axis,
                    &approach,
                    q,
                    contacts.width_m,
                    view_index,
                    hit.pixel,
                ));
            }
        }
        out
    }
}

/// Image-plane angle (rad) of the jaw axis for angle bin `bin` of `bins` over half a turn,
/// measured from the image x axis towards y, with the jaw axis `(cos θ, sin θ)` in pixels
/// as gqcnn's `Grasp2D`: θ = π/2 − (bin + ½)·π/bins, the angle of Dex-Net 4.0's
/// parallel-jaw output channel `bin` (data/dexnet4/reference/README.md).
pub(crate) fn jaw_angle_rad(bin: usize, bins: usize) -> f64 {
    core::f64::consts::FRAC_PI_2 - (bin as f64 + 0.5) * core::f64::consts::PI / bins as f64
}

/// A parallel-jaw [`Candidate`] (object frame, f32).
pub(crate) fn jaw_candidate(
    centre: &Point3<f64>,
    axis: &Vector3<f64>,
    approach: &Vector3<f64>,
    quality: f64,
    width_m: f64,
    view: u32,
    pixel: [f32; 2],
) -> Candidate {
    Candidate {
        position: [centre.x as f32, centre.y as f32, centre.z as f32],
        approach: [approach.x as f32, approach.y as f32, approach.z as f32],
        axis: [axis.x as f32, axis.y as f32, axis.z as f32],
        quality: quality.clamp(0.0, 1.0) as f32,
        width: width_m as f32,
        view,
        pixel,
        gripper: Gripper::ParallelJaw,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meshes::part::TestBlock;
    use crate::rendering::views::ViewSphere;

    fn block() -> Scene {
        Scene::new(&TestBlock::default().mesh()).unwrap()
    }

    /// From straight above (approach −z) with the centre 10 mm below the tall top face.
    fn top_down(x: f64, y: f64, axis: Vector3<f64>) -> JawGrasp {
        JawGrasp {
            centre: Point3::new(x, y, 0.03),
            axis,
            approach: -Vector3::z(),
        }
    }

    #[test]
    fn across_the_block_is_antipodal_with_its_30_mm_width() {
        let scene = block();
        let config = JawConfig::default();
        let contacts = scene
            .jaw_contacts(&top_down(-0.012, 0.0, Vector3::y()), &config)
            .unwrap();
        assert!((contacts.width_m - 0.030).abs() < 1e-4, "{contacts:?}");
        assert!(contacts.cone_angles_rad.iter().all(|a| *a < 1e-3));
        assert!((contacts.points[0].y - 0.015).abs() < 1e-4);
        assert!((contacts.points[1].y + 0.015).abs() < 1e-4);
        let (q, _) = scene.jaw_quality(&top_down(-0.012, 0.0, Vector3::y()), &config);
        assert!(q > 0.9, "quality {q}");
    }

    #[test]
    fn too_wide_colliding_and_off_part_grasps_fail() {
        let scene = block();
        let config = JawConfig::default();
        // Along the 75 mm length the open fingers stand on the part.
        assert_eq!(
            scene.jaw_contacts(&top_down(-0.012, 0.0, Vector3::x()), &config),
            Err(JawFailure::FingerCollision)
        );
        // 45 mm below the top the fingertips would go 10 mm into the table.
        let deep = JawGrasp {
            centre: Point3::new(-0.012, 0.0, -0.005),
            ..top_down(-0.012, 0.0, Vector3::y())
        };
        assert_eq!(scene.jaw_contacts(&deep, &config), Err(JawFailure::Table));
        // Beside the part, nothing is between the jaws.
        assert_eq!(
            scene.jaw_contacts(&top_down(0.0, 0.06, Vector3::y()), &config),
            Err(JawFailure::NoContact)
        );
        // Short fingers grasping 30 mm below the top: the palm meets the top face.
        let short = JawConfig {
            finger_length_m: 0.02,
            ..config
        };
        let low = JawGrasp {
            centre: Point3::new(-0.012, 0.0, 0.01),
            ..top_down(-0.012, 0.0, Vector3::y())
        };
        assert_eq!(
            scene.jaw_contacts(&low, &short),
            Err(JawFailure::PalmCollision)
        );
    }

    /// Closing along x over the 25 mm-long tall section cannot work (the step is lower), so
    /// grasp the chamfered end across x from the side, the jaws opening to 60 mm: the +x
    /// pad meets the vertical face at x = 12.5 mm and the −x pad the 45° chamfer.
    fn across_the_chamfer() -> (JawGrasp, JawConfig) {
        let grasp = JawGrasp {
            centre: Point3::new(-0.0125, 0.0, 0.0375),
            axis: Vector3::x(),
            approach: -Vector3::z(),
        };
        let narrow = JawConfig {
            max_width_m: 0.06,
            ..JawConfig::default()
        };
        (grasp, narrow)
    }

    #[test]
    fn a_contact_on_the_chamfer_is_outside_the_friction_cone() {
        let scene = block();
        let (grasp, narrow) = across_the_chamfer();
        let contacts = scene.jaw_contacts(&grasp, &narrow).unwrap();
        // The −x contact is on the chamfer: 45° from the contact line, above atan 0.5.
        assert!(
            (contacts.cone_angles_rad[1] - core::f64::consts::FRAC_PI_4).abs() < 0.02,
            "{contacts:?}"
        );
        assert_eq!(scene.jaw_quality(&grasp, &narrow).0, 0.0);
    }

    #[test]
    fn robust_jaw_ranks_the_middle_of_a_face_over_its_top_edge() {
        let scene = block();
        let config = JawConfig::default();
        let perturbation = Perturbation::new((0.002, 2f64.to_radians()), 64, 3);
        let middle = scene.robust_jaw(&top_down(-0.012, 0.0, Vector3::y()), &config, &perturbation);
        // Closing 0.5 mm below the top face: a perturbation that lifts the jaws more than
        // that closes them on air.
        let edge = scene.robust_jaw(
            &JawGrasp {
                centre: Point3::new(-0.012, 0.0, 0.0395),
                axis: Vector3::y(),
                approach: -Vector3::z(),
            },
            &config,
            &perturbation,
        );
        assert!(middle >= 0.95, "middle {middle}");
        assert!((0.2..0.8).contains(&edge), "edge {edge}");
    }

    #[test]
    fn shortfall_names_the_first_check_a_grasp_fails() {
        let scene = block();
        let config = JawConfig::default();
        let perturbation = Perturbation::new((0.002, 2f64.to_radians()), 64, 3);
        let shortfall = |scene: &Scene, grasp: &JawGrasp, config: &JawConfig, threshold| {
            scene.jaw_shortfall(grasp, config, &perturbation, threshold)
        };
        let middle = top_down(-0.012, 0.0, Vector3::y());
        assert_eq!(shortfall(&scene, &middle, &config, 0.5), None);
        let along = top_down(-0.012, 0.0, Vector3::x());
        assert_eq!(
            shortfall(&scene, &along, &config, 0.5),
            Some(JawShortfall::Closing(JawFailure::FingerCollision))
        );
        let (chamfer, narrow) = across_the_chamfer();
        assert_eq!(
            shortfall(&scene, &chamfer, &narrow, 0.5),
            Some(JawShortfall::Friction)
        );
        // 0.5 mm below the top face it holds at its pose, under 20–80 % of the draws.
        let edge = JawGrasp {
            centre: Point3::new(-0.012, 0.0, 0.0395),
            ..middle
        };
        assert_eq!(
            shortfall(&scene, &edge, &config, 0.9),
            Some(JawShortfall::PoseError)
        );
        // A grip of 0.01 N cannot hold the 1050 kg/m³ block, however well it closes.
        let heavy = Scene::with_density(&TestBlock::default().mesh(), 1050.0).unwrap();
        let weak = JawConfig {
            grip_force_n: 0.01,
            ..config
        };
        assert_eq!(shortfall(&heavy, &middle, &config, 0.5), None);
        assert_eq!(
            shortfall(&heavy, &middle, &weak, 0.5),
            Some(JawShortfall::Weight)
        );
    }

    /// The block's parallel-jaw candidates of a camera 0.6 m straight above it, the robust
    /// quality under 8 perturbations of 2 mm and 2° (`Some`), or the exact-pose margin.
    fn top_view_candidates(robust: bool) -> Vec<Candidate> {
        let scene = block();
        let config = JawConfig::default();
        let sphere = ViewSphere {
            rings: vec![(0.6, 0.0)],
            azimuths: 1,
            ..ViewSphere::dexnet_default()
        };
        let view = sphere.views()[0];
        let hits = scene.grid_hits(&view, 4, 48);
        let perturbation = Perturbation::new((0.002, 2f64.to_radians()), 8, 11);
        let perturbation = robust.then_some(perturbation);
        scene.jaw_view_candidates(&view, 0, &hits, &config, perturbation.as_ref())
    }

    #[test]
    fn view_candidates_close_across_the_narrow_side_of_the_block() {
        let candidates = top_view_candidates(true);
        assert!(candidates.len() > 30, "{} candidates", candidates.len());
        for c in &candidates {
            assert_eq!(c.gripper, Gripper::ParallelJaw);
            assert!(c.width <= 0.05 && c.width >= 0.002);
            let axis = Vector3::from(c.axis.map(f64::from));
            let approach = Vector3::from(c.approach.map(f64::from));
            assert!((axis.norm() - 1.0).abs() < 1e-5 && axis.dot(&approach).abs() < 1e-5);
            assert!(c.quality > 0.0 && c.quality <= 1.0);
        }
        // On the tall section the only antipodal closing is across y, 30 mm wide.
        let tall = candidates
            .iter()
            .filter(|c| (-0.030..0.010).contains(&c.position[0]) && c.position[2] > 0.025)
            .collect::<Vec<_>>();
        assert!(!tall.is_empty());
        for c in tall {
            assert!((0.0295..0.033).contains(&c.width), "{c:?}");
            assert!(c.axis[1].abs() > 0.98, "{c:?}");
        }
    }

    #[test]
    fn view_candidates_rate_a_closing_by_its_robust_success_not_its_exact_margin() {
        let (robust, exact) = (top_view_candidates(true), top_view_candidates(false));
        let pixel_q = |candidates: &[Candidate]| -> std::collections::HashMap<[u32; 2], f32> {
            candidates
                .iter()
                .map(|c| ([c.pixel[0] as u32, c.pixel[1] as u32], c.quality))
                .collect()
        };
        let (robust_q, exact_q) = (pixel_q(&robust), pixel_q(&exact));
        assert_eq!(robust_q.len(), exact_q.len());
        // Across the tall section every closing has the same exact margin, 0.79: the jaw
        // axis of the nearest angle bin is 5.6° off the faces' normal. The robust quality
        // counts the perturbations that hold instead, in steps of one in 8; every closing
        // there is centred between the faces ([`Scene::centred_jaw_grasp`]), where a 2 mm
        // slip keeps both pads on, so all 8 hold.
        let tall_exact = exact_q.values().copied().fold(0.0f32, f32::max);
        assert!((tall_exact - 0.79).abs() < 0.01, "{tall_exact}");
        let tall: Vec<f32> = robust_q
            .iter()
            .filter(|(pixel, _)| (exact_q[*pixel] - tall_exact).abs() < 1e-4)
            .map(|(_, q)| *q)
            .collect();
        assert!(tall.len() > 20, "{} cells of the tall section", tall.len());
        for q in &tall {
            assert!(
                (q * 8.0 - (q * 8.0).round()).abs() < 1e-4,
                "{q} is not k / 8"
            );
        }
        assert!(tall.iter().all(|&q| q == 1.0), "{tall:?}");
    }

    #[test]
    fn a_closing_is_centred_between_its_contacts() {
        // Straight down onto the tall section, 8 mm off its mid-plane: the jaws close on the
        // faces at y = ±15 mm, so the grasp moves 8 mm along its axis to y = 0 and keeps
        // its 30 mm width, with the contacts of where it moved to. A grasp whose jaws meet
        // nothing stays where it is, with no contacts.
        let scene = block();
        let config = JawConfig::default();
        let off = JawGrasp {
            centre: Point3::new(-0.010, 0.008, 0.035),
            axis: Vector3::y(),
            approach: -Vector3::z(),
        };
        let (centred, contacts) = scene.centred_jaw_grasp(&off, &config);
        assert!((centred.centre - Point3::new(-0.010, 0.0, 0.035)).norm() < 1e-6);
        assert_eq!(contacts, scene.jaw_contacts(&centred, &config).ok());
        assert_eq!((centred.axis, centred.approach), (off.axis, off.approach));
        let width = |g: &JawGrasp| scene.jaw_contacts(g, &config).unwrap().width_m;
        assert!((width(&centred) - 0.030).abs() < 1e-6 && (width(&off) - 0.030).abs() < 1e-6);
        let beside = JawGrasp {
            centre: Point3::new(0.2, 0.0, 0.035),
            ..off
        };
        assert_eq!(scene.centred_jaw_grasp(&beside, &config), (beside, None));
    }
}
