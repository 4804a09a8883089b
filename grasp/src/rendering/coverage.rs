//! Which of a part's sealing surface the views' network candidates can reach, and views
//! added where they cannot.
//!
//! A suction network rates a cell only where the cup's approach lies within 30° of the
//! view's optical axis (`render::MAX_SUCTION_APPROACH_TO_OPTICAL_AXIS_RAD`). A face that
//! seals but that no view sees that squarely is out of every network candidate's reach:
//! mount1 of the Dex-Net meshes seals only on such a face. [`seal_coverage`] measures the
//! share of the sealing surface some view reaches; [`views_for_uncovered_seals`] adds views
//! looking straight at the faces no view reaches.

use crate::meshes::mesh::Mesh;
use crate::meshes::surface_sampler::SurfaceSampler;
use crate::quality::candidates::CandidateConfig;
use crate::quality::scene::{Perturbation, Scene};
use crate::rendering::render::suction_approach_in_view;
use crate::rendering::views::View;
use nalgebra::{Point3, Vector3};

/// Seed of the surface points and of their seal's perturbations.
const COVERAGE_SEED: u64 = 0x434f_5645_5241_4745;

/// How coverage is measured and views are added.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoverageConfig {
    /// Points drawn uniformly by area over the part's surface.
    pub points: usize,
    /// Pose perturbations of each point's robust seal.
    pub seal_samples: usize,
    /// A point "seals" when its robust seal is at least this (0..1).
    pub min_seal: f64,
    /// Most views [`views_for_uncovered_seals`] adds.
    pub max_added_views: usize,
    /// An added view must reach at least this many of the points no view reached.
    pub min_points_per_view: usize,
    /// Distance of an added camera from the point it looks at (m).
    pub camera_distance_m: f64,
    /// Height above the table (m) below which no camera is placed: a robot's tool cannot
    /// come from under the table either.
    pub min_camera_height_m: f64,
    /// Threads that test the points.
    pub threads: usize,
}

impl Default for CoverageConfig {
    fn default() -> Self {
        Self {
            points: 2000,
            seal_samples: 2,
            min_seal: 0.5,
            max_added_views: 6,
            min_points_per_view: 3,
            camera_distance_m: 0.65,
            min_camera_height_m: 0.05,
            threads: 2,
        }
    }
}

/// A point of the part's surface where the cup seals, with its outward normal (object
/// frame) and whether some view's network candidates reach it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SealingPoint {
    /// The point (m, object frame).
    pub point: Point3<f64>,
    /// Unit outward normal, object frame.
    pub normal: Vector3<f64>,
    /// Whether some view sees the point within 30° of its optical axis.
    pub covered: bool,
}

/// The sealing surface of a part and how much of it the views reach.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SealCoverage {
    /// Surface points drawn that some view sees.
    pub visible_points: usize,
    /// Of those, where the cup seals.
    pub sealing: Vec<SealingPoint>,
}

impl SealCoverage {
    /// Sealing points some view's network candidates reach.
    pub fn covered(&self) -> usize {
        self.sealing.iter().filter(|s| s.covered).count()
    }

    /// The share of the sealing surface some view reaches, 0..1; `None` when nothing seals.
    pub fn fraction(&self) -> Option<f64> {
        (!self.sealing.is_empty()).then(|| self.covered() as f64 / self.sealing.len() as f64)
    }

    /// The sealing surface's share of the visible surface, 0..1; `None` when nothing is
    /// visible.
    pub fn sealing_share(&self) -> Option<f64> {
        (self.visible_points > 0).then(|| self.sealing.len() as f64 / self.visible_points as f64)
    }
}

/// Whether `view`'s network candidates reach `p` with outward normal `n`: the cup's
/// approach −n lies within 30° of its optical axis and it sees `p`.
fn reaches(scene: &Scene, view: &View, p: &Point3<f64>, n: &Vector3<f64>) -> bool {
    suction_approach_in_view(view, n) && scene.seen_from(view, p).is_some()
}

/// The sealing surface of `mesh` (the part of `scene`) with `config`'s cup, sampled at
/// `coverage.points` points, and which of it `views` reach.
pub fn seal_coverage(
    scene: &Scene,
    mesh: &Mesh,
    views: &[View],
    config: &CandidateConfig,
    coverage: &CoverageConfig,
) -> SealCoverage {
    let Some(sampler) = SurfaceSampler::new(mesh) else {
        return SealCoverage::default();
    };
    let mut random = base::rng::XorShift64::new(COVERAGE_SEED);
    let points: Vec<(Point3<f64>, Vector3<f64>)> = (0..coverage.points)
        .map(|_| sampler.point(random.unit(), random.unit(), random.unit()))
        .collect();
    let perturbation = Perturbation::new(
        config.seal_perturbation,
        coverage.seal_samples,
        COVERAGE_SEED,
    );
    // Each point: whether some view sees it, and if the cup seals there, the sealing point.
    // The views facing a point's triangle are tried first: most points are seen by one
    // of them, so few rays are cast for each.
    let outward = if mesh.mass_properties().0 < 0.0 {
        -1.0
    } else {
        1.0
    };
    let test =
        |(p, triangle_normal): &(Point3<f64>, Vector3<f64>)| -> (bool, Option<SealingPoint>) {
            let facing = |v: &&View| (v.optical_axis().dot(triangle_normal) * outward) < 0.0;
            let Some(normal) = views
                .iter()
                .filter(facing)
                .chain(views.iter().filter(|v| !facing(v)))
                .find_map(|v| scene.seen_from(v, p))
            else {
                return (false, None);
            };
            let seals = scene.cup_seal(p, &normal, &config.cup).sealed()
                && scene.robust_seal(p, &normal, &config.cup, &perturbation) >= coverage.min_seal;
            let sealing = seals.then(|| SealingPoint {
                point: *p,
                normal,
                covered: views.iter().any(|v| reaches(scene, v, p, &normal)),
            });
            (true, sealing)
        };
    let chunk = points.len().div_ceil(coverage.threads.max(1)).max(1);
    let tested: Vec<(bool, Option<SealingPoint>)> = std::thread::scope(|s| {
        let handles: Vec<_> = points
            .chunks(chunk)
            .map(|part| s.spawn(move || part.iter().map(test).collect::<Vec<_>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    });
    SealCoverage {
        visible_points: tested.iter().filter(|(seen, _)| *seen).count(),
        sealing: tested.into_iter().filter_map(|(_, s)| s).collect(),
    }
}

/// Views, beside `views`, that reach the sealing points of `coverage` no view reaches:
/// greedily, the camera looking straight down the normal of one such point
/// (`coverage_config.camera_distance_m` away, above the table) that reaches the most of
/// them, until `max_added_views` are added or none reaches `min_points_per_view`. The new
/// views have the intrinsics of `views[0]`. `coverage` is updated to what the views
/// reach with the added ones.
pub fn views_for_uncovered_seals(
    scene: &Scene,
    views: &[View],
    coverage: &mut SealCoverage,
    coverage_config: &CoverageConfig,
) -> Vec<View> {
    let Some(intrinsics) = views.first().map(|v| v.intrinsics) else {
        return Vec::new();
    };
    let min_eye_z = scene.table_z() + coverage_config.min_camera_height_m;
    let mut added = Vec::new();
    while added.len() < coverage_config.max_added_views {
        let uncovered: Vec<usize> = (0..coverage.sealing.len())
            .filter(|&i| !coverage.sealing[i].covered)
            .collect();
        let best = uncovered
            .iter()
            .filter_map(|&i| {
                let s = coverage.sealing[i];
                let eye = raised_eye(&s, coverage_config.camera_distance_m, min_eye_z)?;
                let view = View {
                    object_from_view: look_at(eye, s.point),
                    intrinsics,
                };
                let reached: Vec<usize> = uncovered
                    .iter()
                    .copied()
                    .filter(|&j| {
                        let t = coverage.sealing[j];
                        reaches(scene, &view, &t.point, &t.normal)
                    })
                    .collect();
                Some((view, reached))
            })
            .max_by_key(|(_, reached)| reached.len());
        let Some((view, reached)) = best else { break };
        if reached.len() < coverage_config.min_points_per_view {
            break;
        }
        for j in reached {
            coverage.sealing[j].covered = true;
        }
        added.push(view);
    }
    added
}

/// Largest angle (rad) by which an added camera is raised above a point's normal to clear
/// the table: 25°, inside the 30° a network candidate may lie off the optical axis.
const MAX_RAISE_RAD: f64 = 25.0 * core::f64::consts::PI / 180.0;

/// Where a camera `distance_m` from the sealing point `s` looks straight at it: along its
/// normal, or raised towards vertical by up to [`MAX_RAISE_RAD`] until the camera is at
/// least `min_eye_z` high (m, object frame); `None` when no such place clears it.
fn raised_eye(s: &SealingPoint, distance_m: f64, min_eye_z: f64) -> Option<Point3<f64>> {
    let n = s.normal;
    let horizontal = Vector3::new(n.x, n.y, 0.0);
    // The plane through the normal and the vertical: raising turns n towards +z in it.
    let up = if horizontal.norm() > 1e-9 {
        let h = horizontal.normalize();
        // The unit vector in that plane perpendicular to n, on the side of +z.
        let towards_z = Vector3::z() - n.z * n;
        if towards_z.norm() < 1e-9 {
            h
        } else {
            towards_z.normalize()
        }
    } else {
        Vector3::x()
    };
    (0..=5)
        .map(|k| MAX_RAISE_RAD * k as f64 / 5.0)
        .map(|angle| s.point + distance_m * (angle.cos() * n + angle.sin() * up))
        .find(|eye| eye.z >= min_eye_z)
}

/// An OpenCV camera pose at `eye` looking at `target`, image x as horizontal as the view
/// direction allows.
fn look_at(eye: Point3<f64>, target: Point3<f64>) -> nalgebra::Isometry3<f64> {
    let forward = target - eye;
    let horizontal = Vector3::z().cross(&forward);
    let x_hint = if horizontal.norm() > 1e-6 * forward.norm() {
        horizontal
    } else {
        Vector3::x()
    };
    base::frames::look_at_z_forward(eye, target, x_hint)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meshes::part::TestBlock;
    use crate::rendering::views::ViewSphere;

    #[test]
    fn views_from_above_miss_the_side_faces_and_added_views_reach_them() {
        // The test block seen only from straight above (one ring at 5°): its top faces are
        // reached, its tall side faces (40 mm × 30 mm and 75 mm × 40 mm, where the cup
        // seals) are not.
        let mesh = TestBlock::default().mesh();
        let scene = Scene::new(&mesh).expect("scene");
        let from_above = ViewSphere {
            rings: vec![(0.55, 5f64.to_radians())],
            azimuths: 6,
            ..ViewSphere::teaching_default()
        }
        .views();
        let config = CandidateConfig::default();
        let coverage_config = CoverageConfig {
            points: 600,
            ..CoverageConfig::default()
        };
        let mut coverage = seal_coverage(&scene, &mesh, &from_above, &config, &coverage_config);
        let before = coverage.fraction().expect("the block seals");
        assert!(before < 0.6, "coverage from above {before}");
        let added = views_for_uncovered_seals(&scene, &from_above, &mut coverage, &coverage_config);
        assert!(!added.is_empty() && added.len() <= coverage_config.max_added_views);
        let after = coverage.fraction().expect("the block seals");
        assert!(
            after > 0.9,
            "coverage with {} added views {after}",
            added.len()
        );
        // What the update says is what a fresh measurement with the added views finds.
        let all: Vec<View> = from_above.iter().chain(&added).copied().collect();
        let measured = seal_coverage(&scene, &mesh, &all, &config, &coverage_config)
            .fraction()
            .expect("the block seals");
        assert!((measured - after).abs() < 1e-9, "{measured} {after}");
        // Every added camera is above the table, 0.65 m from the face it looks at.
        for v in &added {
            assert!(v.object_from_view.translation.vector.z > scene.table_z() + 0.05);
        }
    }

    #[test]
    fn the_teaching_views_reach_the_block_s_sealing_faces() {
        let mesh = TestBlock::default().mesh();
        let scene = Scene::new(&mesh).expect("scene");
        let views = ViewSphere::teaching_default().views();
        let coverage = seal_coverage(
            &scene,
            &mesh,
            &views,
            &CandidateConfig::default(),
            &CoverageConfig::default(),
        );
        let fraction = coverage.fraction().expect("the block seals");
        assert!(fraction > 0.95, "teaching views' coverage {fraction}");
        // A cup 20 mm across seals only 10 mm inside a face's edges: on the block that is
        // about a fifth of what the views see.
        let share = coverage.sealing_share().expect("visible");
        assert!((0.1..0.35).contains(&share), "sealing share {share}");
    }
}
