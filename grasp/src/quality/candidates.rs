//! Grasp candidates of one view: ray-cast the part on its table with parry3d at the
//! FC-GQ-CNN output grid (pixel (4w + 48, 4h + 48)) and rate every surface point.
//!
//! Quality at this stage is an analytic suction score on the mesh itself: a 16-point seal
//! ring of the cup radius is cast along the approach axis and must touch the surface
//! within a deformation limit (seal), and the sealed cup must hold the part's weight and
//! its moment about the contact ([`crate::quality::weight`]). The learned FC-GQ-CNN quality
//! replaces this score without changing the candidate layout.

use crate::quality::gripper_file::GripperModel;
use crate::quality::jaw_gripper::JawConfig;
use crate::quality::scene::{tangent_basis, Perturbation, Scene};
use crate::quality::suction_cup::{SealFailure, SuctionCup};
use crate::quality::weight::{cup_load, cup_load_ratio, safety_score, CupLimit};
use crate::rendering::views::View;
use nalgebra::{Point3, Vector3};
use shm_types::{Gripper, Grippers};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Seed of the analytic quality's perturbations, apart from the evaluation's success
/// checks (seeds 0, 1, …) so that a candidate's Q and its judged success never share
/// samples.
const QUALITY_SEED: u64 = 0x5155_414c_4954_5900;

/// Settings of candidate generation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CandidateConfig {
    /// Grid stride (px) of the FC-GQ-CNN output.
    pub stride_px: u32,
    /// Pixel of the first output cell (px), half the 96 px receptive field.
    pub first_px: u32,
    /// The suction cup.
    pub cup: SuctionCup,
    /// Safety factor on the cup's holding force: a grasp scores full weight resistance
    /// only when it holds this many times the part's weight (`quality::weight::safety_score`).
    pub safety_factor: f64,
    /// Grippers to generate candidates for.
    pub grippers: Grippers,
    /// The parallel-jaw gripper.
    pub jaw: JawConfig,
    /// Pose error the analytic qualities (suction and parallel jaw) are robust to: shift
    /// (m) and tilt (rad), as the evaluation's success check and the training labels.
    pub seal_perturbation: (f64, f64),
    /// Perturbations of the analytic qualities (0: each quality at the exact pose only).
    pub seal_samples: usize,
}

impl Default for CandidateConfig {
    fn default() -> Self {
        Self {
            stride_px: 4,
            first_px: 48,
            cup: SuctionCup::default(),
            safety_factor: 2.0,
            grippers: Grippers::Suction,
            jaw: JawConfig::default(),
            seal_perturbation: (0.002, 2f64.to_radians()),
            seal_samples: 8,
        }
    }
}

impl CandidateConfig {
    /// The default settings with the cup and the jaw of `gripper`.
    pub fn for_gripper(gripper: &GripperModel) -> Self {
        Self {
            cup: gripper.cup,
            jaw: gripper.jaw,
            ..Self::default()
        }
    }
}

/// One candidate grasp in the object frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// Contact point (m, object frame).
    pub position: [f32; 3],
    /// Unit approach direction (the gripper moves along it), object frame.
    pub approach: [f32; 3],
    /// Unit jaw closing axis, perpendicular to `approach` (parallel jaw); zero for suction.
    pub axis: [f32; 3],
    /// Quality Q, 0..1.
    pub quality: f32,
    /// Jaw opening (m), 0 for suction.
    pub width: f32,
    /// View index.
    pub view: u32,
    /// Pixel (u, v) in that view.
    pub pixel: [f32; 2],
    /// The gripper the candidate is for.
    pub gripper: Gripper,
}

impl Candidate {
    /// A candidate of `gripper` at `position` (m, object frame) approached straight down
    /// (−z) with quality `quality`: no jaw axis or opening, view 0, pixel (0, 0). What tests
    /// and benchmarks build candidate sets from.
    pub fn straight_down(gripper: Gripper, position: [f32; 3], quality: f32) -> Self {
        Self {
            position,
            approach: [0.0, 0.0, -1.0],
            axis: [0.0; 3],
            quality,
            width: 0.0,
            view: 0,
            pixel: [0.0; 2],
            gripper,
        }
    }
}

/// Why a suction grasp's robust success ([`Scene::robust_suction`]) falls below a
/// threshold: the first of these, in the order the check meets them, that applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SuctionShortfall {
    /// At its exact pose the cup does not seal.
    Seal(SealFailure),
    /// It seals at its exact pose, but under too few of the pose perturbations.
    PoseError,
    /// It seals under enough perturbations, but holds the part's weight too weakly; the
    /// limit its hold comes nearest to.
    Weight(CupLimit),
}

impl Scene {
    /// Why the robust suction success at `p` with outward normal `n` under `perturbation`
    /// is below `threshold` (0..1), or `None` when it is not: the seal at the exact pose,
    /// [`Scene::robust_seal`] below the threshold, and last the weight factor that
    /// multiplies it.
    pub fn suction_shortfall(
        &self,
        p: &Point3<f64>,
        n: &Vector3<f64>,
        config: &CandidateConfig,
        perturbation: &Perturbation,
        threshold: f64,
    ) -> Option<SuctionShortfall> {
        if let Some(failure) = self.cup_seal(p, n, &config.cup).failure {
            return Some(SuctionShortfall::Seal(failure));
        }
        let robust = self.robust_seal(p, n, &config.cup, perturbation);
        if robust < threshold {
            return Some(SuctionShortfall::PoseError);
        }
        let (ratio, limit) = cup_load(&self.weight_at(p), n, &config.cup);
        (robust * safety_score(ratio, config.safety_factor) < threshold)
            .then_some(SuctionShortfall::Weight(limit))
    }

    /// Suction quality of a contact at `p` with outward normal `n` (both object frame): the
    /// seal ([`Scene::seal_quality`]) times the resistance to the part's weight
    /// ([`Scene::wrench_factor`]).
    pub fn suction_quality(
        &self,
        p: &Point3<f64>,
        n: &Vector3<f64>,
        config: &CandidateConfig,
    ) -> f64 {
        self.seal_quality(p, n, config) * self.wrench_factor(p, n, config)
    }

    /// Analytic suction quality of a candidate at `p` with outward normal `n`, 0..1: the
    /// probability that the cup seals under `config.seal_perturbation`
    /// ([`Scene::robust_seal`], `config.seal_samples` perturbations) times the resistance
    /// to the part's weight; with no samples, [`Scene::suction_quality`].
    pub fn robust_suction_quality(
        &self,
        p: &Point3<f64>,
        n: &Vector3<f64>,
        config: &CandidateConfig,
    ) -> f64 {
        if config.seal_samples == 0 {
            return self.suction_quality(p, n, config);
        }
        let perturbation =
            Perturbation::new(config.seal_perturbation, config.seal_samples, QUALITY_SEED);
        self.robust_suction(p, n, config, &perturbation)
    }

    /// Robust suction success at `p` with outward normal `n`, 0..1: [`Scene::robust_seal`]
    /// under `perturbation` times [`Scene::wrench_factor`]. What the evaluation judges a
    /// suction grasp by.
    pub fn robust_suction(
        &self,
        p: &Point3<f64>,
        n: &Vector3<f64>,
        config: &CandidateConfig,
        perturbation: &Perturbation,
    ) -> f64 {
        self.robust_seal(p, n, &config.cup, perturbation) * self.wrench_factor(p, n, config)
    }

    /// How well the cup at `p` with outward normal `n` seals, 0..1: the compliant cup of
    /// Dex-Net 3.0 ([`Scene::cup_seal`]), 1 − √(energy ratio), and 0 without a seal.
    pub fn seal_quality(&self, p: &Point3<f64>, n: &Vector3<f64>, config: &CandidateConfig) -> f64 {
        self.cup_seal(p, n, &config.cup).quality()
    }

    /// Resistance of a sealed cup at `p` with outward normal `n` to the part's weight and
    /// its moment about `p`, 0..1: `quality::weight::safety_score` of the cup's load ratio
    /// (`quality::weight::cup_load_ratio`).
    pub fn wrench_factor(
        &self,
        p: &Point3<f64>,
        n: &Vector3<f64>,
        config: &CandidateConfig,
    ) -> f64 {
        safety_score(
            cup_load_ratio(&self.weight_at(p), n, &config.cup),
            config.safety_factor,
        )
    }

    /// Probability that a seal at `p`, `n` holds under pose error: the fraction of the
    /// `perturbation`'s draws (contact moved up to its shift in the tangent plane, normal
    /// tilted up to its tilt) in which `cup` seals.
    pub fn robust_seal(
        &self,
        p: &Point3<f64>,
        n: &Vector3<f64>,
        cup: &SuctionCup,
        perturbation: &Perturbation,
    ) -> f64 {
        self.robust_seal_unless_first_fail(p, n, cup, perturbation, perturbation.samples)
    }

    /// [`Scene::robust_seal`], but 0 without the remaining draws when none of the first
    /// `first` seals ([`Perturbation::fraction_held_unless_first_fail`]).
    pub fn robust_seal_unless_first_fail(
        &self,
        p: &Point3<f64>,
        n: &Vector3<f64>,
        cup: &SuctionCup,
        perturbation: &Perturbation,
        first: usize,
    ) -> f64 {
        let (shift_m, tilt_rad) = (perturbation.shift_m, perturbation.tilt_rad);
        let (u, v) = tangent_basis(n);
        perturbation.fraction_held_unless_first_fail(first, |random| {
            let mut uniform = || random.symmetric();
            let moved = p + shift_m * (uniform() * u + uniform() * v);
            let tilted = (n + tilt_rad * (uniform() * u + uniform() * v)).normalize();
            // Put the moved contact back on the surface along the original approach.
            let Some((t, surface_normal)) = self.cast_part(&(moved + 0.02 * n), &(-n), 0.04) else {
                return false;
            };
            let contact = moved + 0.02 * n - t * n;
            let approach = if surface_normal.dot(&tilted) > 0.0 {
                tilted
            } else {
                *n
            };
            self.cup_seal(&contact, &approach, cup).sealed()
        })
    }

    /// The candidates of one view: suction at every output-grid pixel that sees the part,
    /// then parallel jaw ([`Scene::jaw_view_candidates`]), as `config.grippers` asks.
    pub fn view_candidates(
        &self,
        view: &View,
        view_index: u32,
        config: &CandidateConfig,
    ) -> Vec<Candidate> {
        let hits = self.grid_hits(view, config.stride_px, config.first_px);
        let mut out = Vec::new();
        if config.grippers.suction() {
            for hit in &hits {
                let (p, normal) = (hit.point, hit.normal);
                let quality = self.robust_suction_quality(&p, &normal, config);
                out.push(Candidate {
                    position: [p.x as f32, p.y as f32, p.z as f32],
                    approach: [-normal.x as f32, -normal.y as f32, -normal.z as f32],
                    axis: [0.0; 3],
                    quality: quality as f32,
                    width: 0.0,
                    view: view_index,
                    pixel: hit.pixel,
                    gripper: Gripper::Suction,
                });
            }
        }
        if config.grippers.parallel_jaw() {
            let perturbation = (config.seal_samples > 0).then(|| {
                Perturbation::new(config.seal_perturbation, config.seal_samples, QUALITY_SEED)
            });
            out.extend(self.jaw_view_candidates(
                view,
                view_index,
                &hits,
                &config.jaw,
                perturbation.as_ref(),
            ));
        }
        out
    }

    /// Candidates of all views, computed on `threads` threads; `progress(done, total)` is
    /// called after each view. Output is ordered by view whatever the thread count.
    pub fn all_candidates(
        &self,
        views: &[View],
        config: &CandidateConfig,
        threads: usize,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Vec<Candidate> {
        let next = AtomicUsize::new(0);
        let done = AtomicUsize::new(0);
        let mut per_view: Vec<Vec<Candidate>> = vec![Vec::new(); views.len()];
        let slots: Vec<std::sync::Mutex<&mut Vec<Candidate>>> =
            per_view.iter_mut().map(std::sync::Mutex::new).collect();
        std::thread::scope(|scope| {
            for _ in 0..threads.max(1) {
                scope.spawn(|| loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(view) = views.get(i) else { break };
                    let candidates = self.view_candidates(view, i as u32, config);
                    if let Ok(mut slot) = slots[i].lock() {
                        **slot = candidates;
                    }
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1, views.len());
                });
            }
        });
        drop(slots);
        per_view.into_iter().flatten().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meshes::part::TestBlock;
    use crate::rendering::views::ViewSphere;

    #[test]
    fn depth_of_the_top_face_is_exact() {
        let scene = Scene::new(&TestBlock::default().mesh()).unwrap();
        let sphere = ViewSphere {
            rings: vec![(0.5, 0.0)],
            azimuths: 1,
            ..ViewSphere::dexnet_default()
        };
        let view = sphere.views()[0];
        // The camera is 0.5 m above the target at z = 0.02; the tall part's top is at 0.04.
        let depth = scene.depth(&view, 255.5, 191.75);
        assert!((depth - 0.48).abs() < 1e-5, "depth {depth}");
        // Far off to the side the ray hits the table at z = 0: 0.52 m along the axis.
        let corner = scene.depth(&view, 5.0, 5.0);
        assert!(corner > 0.52 - 1e-6, "corner depth {corner}");
    }

    #[test]
    fn flat_top_seals_and_edges_do_not() {
        let scene = Scene::new(&TestBlock::default().mesh()).unwrap();
        let config = CandidateConfig::default();
        let up = Vector3::z();
        let centre = scene.suction_quality(&Point3::new(-0.01, 0.0, 0.04), &up, &config);
        assert!(centre > 0.8, "centre {centre}");
        let edge = scene.suction_quality(&Point3::new(-0.01, 0.012, 0.04), &up, &config);
        assert_eq!(edge, 0.0, "a ring hanging over the edge cannot seal");
    }

    #[test]
    fn heavier_parts_need_the_cup_nearer_their_centre_of_mass() {
        let mesh = TestBlock::default().mesh();
        let aluminium = Scene::new(&mesh).unwrap();
        let steel = Scene::with_density(&mesh, 7850.0).unwrap();
        // Profile area × depth (see part.rs): 78.4 cm³, 0.212 kg of aluminium.
        let volume = (0.075 * 0.040 - 0.025 * 0.015 - 0.5 * 0.005 * 0.005) * 0.030;
        assert!((aluminium.mass_kg() - 2700.0 * volume).abs() < 1e-9);
        let config = CandidateConfig::default();
        let com = aluminium.centre_of_mass();
        let up = Vector3::z();
        let on_top = |dx: f64| Point3::new(com.x + dx, 0.0, 0.04);
        // The cup pulls with V = 60 kPa · π (10 mm)² = 18.85 N and resists a bending torque
        // of V·r/2 (the default material limit); the score is full up to half of either.
        let vacuum = 60_000.0 * core::f64::consts::PI * 0.01 * 0.01;
        let score = |weight: f64, lever: f64| {
            let ratio = (weight / vacuum).max(weight * lever / (vacuum * 0.01 / 2.0));
            (2.0 * (1.0 - ratio)).clamp(0.0, 1.0)
        };
        for (scene, density) in [(&aluminium, 2700.0), (&steel, 7850.0)] {
            let weight = density * volume * 9.81;
            for dx in [0.0, -0.006, -0.011, -0.016] {
                let got = scene.wrench_factor(&on_top(dx), &up, &config);
                let want = score(weight, dx.abs());
                assert!(
                    (got - want).abs() < 1e-6,
                    "{density} kg/m³, {dx} m: {got} vs {want}"
                );
            }
        }
        // Aluminium holds 16 mm off the centre of mass with margin; steel tears off there.
        assert_eq!(aluminium.wrench_factor(&on_top(-0.016), &up, &config), 1.0);
        assert_eq!(steel.wrench_factor(&on_top(-0.016), &up, &config), 0.0);
        let partial = steel.wrench_factor(&on_top(-0.011), &up, &config);
        assert!((0.3..0.9).contains(&partial), "{partial}");
    }

    #[test]
    fn robust_seal_ranks_flat_face_over_edge_over_corner() {
        let scene = Scene::new(&TestBlock::default().mesh()).unwrap();
        let config = CandidateConfig::default();
        let robust = |p: Point3<f64>, n: Vector3<f64>| {
            scene.robust_seal(
                &p,
                &n,
                &config.cup,
                &Perturbation::new((0.002, 2f64.to_radians()), 32, 5),
            )
        };
        // The tall top face spans x −37.5..12.5 mm (chamfer at −x), y ±15 mm, z = 40 mm.
        let flat = robust(Point3::new(-0.012, 0.0, 0.04), Vector3::z());
        // The cup's ring reaches the long edge at y = 15 mm: half the perturbations lose it.
        let edge = robust(Point3::new(-0.012, 0.0045, 0.04), Vector3::z());
        // At the corner of the top and the step (x = 12.5 mm, y = 15 mm), tilted 45°.
        let corner = robust(
            Point3::new(0.0125, 0.015, 0.04),
            Vector3::new(1.0, 1.0, 1.0).normalize(),
        );
        assert!(flat >= 0.95, "flat {flat}");
        assert!((0.1..0.9).contains(&edge), "edge {edge}");
        assert!(corner <= 0.05, "corner {corner}");
    }

    #[test]
    fn suction_shortfall_names_the_first_check_a_grasp_fails() {
        let mesh = TestBlock::default().mesh();
        let scene = Scene::new(&mesh).unwrap();
        let config = CandidateConfig::default();
        let perturbation = Perturbation::new((0.002, 2f64.to_radians()), 32, 5);
        let shortfall = |scene: &Scene, p: Point3<f64>, n: Vector3<f64>| {
            scene.suction_shortfall(&p, &n, &config, &perturbation, 0.5)
        };
        let up = Vector3::z();
        // The middle of the tall top face holds the aluminium block.
        assert_eq!(shortfall(&scene, Point3::new(-0.012, 0.0, 0.04), up), None);
        // A ring hanging over the long edge finds no surface under part of its lip.
        assert!(matches!(
            shortfall(&scene, Point3::new(-0.012, 0.012, 0.04), up),
            Some(SuctionShortfall::Seal(SealFailure::Gap | SealFailure::Leak))
        ));
        // Just inside the corner of the long edge and the step: it seals where it is, but
        // most perturbations push the ring over one edge or the other (about 0.3 seal).
        let near_edge = Point3::new(0.002, 0.0045, 0.04);
        assert!(scene.cup_seal(&near_edge, &up, &config.cup).sealed());
        assert_eq!(
            shortfall(&scene, near_edge, up),
            Some(SuctionShortfall::PoseError)
        );
        // On the side face (normal −y) 15 mm from the centre of mass along x, the weight
        // twists the cup about its axis: aluminium's 2.1 N to 0.57 of the torsional
        // friction, which holds; 1.5 kg of a dense metal to 4.1 times it (and slips at 2.7).
        let heavy = Scene::with_density(&mesh, 19_300.0).unwrap();
        let com = heavy.centre_of_mass();
        let side = Point3::new(com.x - 0.015, -0.015, com.z);
        assert_eq!(shortfall(&scene, side, -Vector3::y()), None);
        assert_eq!(
            shortfall(&heavy, side, -Vector3::y()),
            Some(SuctionShortfall::Weight(CupLimit::Twist))
        );
    }

    #[test]
    fn candidates_lie_on_the_part_and_face_the_camera() {
        let scene = Scene::new(&TestBlock::default().mesh()).unwrap();
        let views = ViewSphere::dexnet_default().views();
        let candidates =
            scene.all_candidates(&views[..4], &CandidateConfig::default(), 2, &|_, _| {});
        assert!(candidates.len() > 400, "{} candidates", candidates.len());
        for c in &candidates {
            let [x, y, z] = c.position;
            assert!(
                x.abs() <= 0.0376 && y.abs() <= 0.0151 && (-1e-4..=0.0401).contains(&z),
                "{:?}",
                c.position
            );
            let view = &views[c.view as usize];
            let to_camera = view.object_from_view.translation.vector
                - Vector3::new(f64::from(x), f64::from(y), f64::from(z));
            let a = Vector3::new(
                f64::from(c.approach[0]),
                f64::from(c.approach[1]),
                f64::from(c.approach[2]),
            );
            assert!(
                a.dot(&to_camera) < 0.0,
                "approach points away from the camera"
            );
            assert!((0.0..=1.0).contains(&c.quality));
        }
        assert!(candidates.windows(2).all(|w| w[0].view <= w[1].view));
    }
}
