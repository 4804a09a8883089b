//! The analytic check of a network's suction candidates at precompute time: a candidate
//! the network rates at least [`AnalyticCheck::min_quality`] gets, instead of the
//! network's Q, the robust analytic seal of the compliant cup on the part's mesh
//! ([`Scene::robust_seal`], [`AnalyticCheck::samples`] pose perturbations) times the
//! resistance to the part's weight. The network ranks every cell of every view; the mesh
//! decides the Q of the cells that can be chosen. The best of thousands of network cells is
//! the one the network overrates most, and on parts unlike its training data it overrates
//! a great deal (EVALUATION.md, "Parts no model has seen").

use crate::quality::candidates::{Candidate, CandidateConfig};
use crate::quality::scene::{Perturbation, Scene};
use nalgebra::{Point3, Vector3};

/// Seed of the check's perturbations: apart from the analytic quality's and from the
/// evaluation's success checks (seeds 0, 1, …), so that a checked Q and the success it is
/// judged by never share samples.
const CHECK_SEED: u64 = 0x4348_4543_4b45_4400;

/// Which network candidates are checked on the mesh, and how hard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalyticCheck {
    /// Candidates the network rates at least this (0..1, after the weight factor) are
    /// checked; the others keep the network's Q. Above 1: nothing is checked.
    pub min_quality: f32,
    /// Pose perturbations of the check (2 mm, 2°, as the evaluation's success check).
    pub samples: usize,
    /// Candidates within this distance (m) of a point where the cup is known to seal are
    /// checked whatever the network rates them: a small sealing face the network
    /// underrates is still found.
    pub near_seal_m: f64,
    /// Weight of the network's Q in a checked Q, as that many perturbations' worth of
    /// evidence beside the check's own ([`AnalyticCheck::posterior`]).
    pub network_draws: f64,
    /// The check stops after this many perturbations when none of them seals, and counts
    /// the candidate as sealing under none: most candidates a network overrates fail every
    /// draw, and four draws tell so.
    pub first_draws: usize,
}

impl Default for AnalyticCheck {
    /// What precompute does unless told otherwise.
    fn default() -> Self {
        Self {
            min_quality: 0.05,
            samples: 16,
            near_seal_m: 0.004,
            network_draws: 2.0,
            first_draws: 4,
        }
    }
}

impl AnalyticCheck {
    /// No check: every candidate keeps the network's Q.
    pub const OFF: Self = Self {
        min_quality: f32::INFINITY,
        samples: 0,
        near_seal_m: 0.0,
        network_draws: 0.0,
        first_draws: 0,
    };

    /// The checked Q of a candidate the network rates `network` and the mesh's check
    /// `mesh` (the robust seal's fraction over `samples` perturbations times the weight
    /// factor, 0..1): the posterior mean of a seal probability whose prior is the
    /// network's Q worth `network_draws` perturbations,
    /// (samples · mesh + network_draws · network) / (samples + network_draws).
    ///
    /// With the check's fraction alone, the best of a thousand candidates that each sealed
    /// under all 16 draws is overrated: some of them seal under 85 % of all pose errors.
    /// The prior shrinks each towards what the network believes and orders such ties by
    /// it (EVALUATION.md, "Parts no model has seen").
    pub fn posterior(&self, network: f64, mesh: f64) -> f64 {
        let n = self.samples as f64;
        let k = self.network_draws.max(0.0);
        if n + k <= 0.0 {
            return network;
        }
        (n * mesh + k * network) / (n + k)
    }

    /// Whether this check looks at any candidate.
    pub fn is_on(&self) -> bool {
        self.min_quality <= 1.0 && self.samples > 0
    }
}

/// How many candidates a check looked at, and how their Q moved.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CheckCounts {
    /// Candidates checked.
    pub checked: usize,
    /// Sum of the network's Q over the checked candidates.
    pub network_quality_sum: f64,
    /// Sum of the mesh's robust quality over the same candidates.
    pub mesh_quality_sum: f64,
    /// Sum of the checked Q ([`AnalyticCheck::posterior`]) over the same candidates.
    pub checked_quality_sum: f64,
}

impl CheckCounts {
    /// Adds another view's counts.
    pub fn add(&mut self, other: &CheckCounts) {
        self.checked += other.checked;
        self.network_quality_sum += other.network_quality_sum;
        self.mesh_quality_sum += other.mesh_quality_sum;
        self.checked_quality_sum += other.checked_quality_sum;
    }
}

impl Scene {
    /// Replaces the Q of every suction candidate in `candidates` that `check` selects (rated
    /// at least `check.min_quality`, or within `check.near_seal_m` of one of `sealing`, m,
    /// object frame) by its robust analytic suction quality on this scene's mesh
    /// (`config`'s cup, weight and perturbation size, `check.samples` draws). Jaw
    /// candidates are left as they are.
    pub fn check_suction_candidates(
        &self,
        candidates: &mut [Candidate],
        check: &AnalyticCheck,
        config: &CandidateConfig,
        sealing: &[Point3<f64>],
    ) -> CheckCounts {
        let mut counts = CheckCounts::default();
        if !check.is_on() {
            return counts;
        }
        let perturbation = Perturbation::new(config.seal_perturbation, check.samples, CHECK_SEED);
        let near_seal = |p: &Point3<f64>| {
            sealing
                .iter()
                .any(|s| (s - p).norm_squared() <= check.near_seal_m * check.near_seal_m)
        };
        for c in candidates
            .iter_mut()
            .filter(|c| c.gripper == shm_types::Gripper::Suction)
        {
            let p = Point3::from(c.position.map(f64::from));
            if c.quality < check.min_quality && !near_seal(&p) {
                continue;
            }
            let outward = -Vector3::from(c.approach.map(f64::from));
            // When none of the first draws seals, the check stops there and counts none.
            let seal = self.robust_seal_unless_first_fail(
                &p,
                &outward,
                &config.cup,
                &perturbation,
                check.first_draws,
            );
            let mesh = seal * self.wrench_factor(&p, &outward, config);
            let checked = check.posterior(f64::from(c.quality), mesh) as f32;
            counts.checked += 1;
            counts.network_quality_sum += f64::from(c.quality);
            counts.mesh_quality_sum += mesh;
            counts.checked_quality_sum += f64::from(checked);
            c.quality = checked;
        }
        counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meshes::part::TestBlock;
    use shm_types::Gripper;

    fn block_scene() -> Scene {
        Scene::new(&TestBlock::default().mesh()).expect("scene")
    }

    #[test]
    fn a_checked_candidate_takes_the_mesh_s_quality_and_an_unchecked_one_keeps_its_own() {
        let scene = block_scene();
        // The middle of the top face (z = 40 mm, x from −32.5 to 12.5 mm) seals under
        // every perturbation; an overrated cell in the air beside the block seals under none.
        let centre = Candidate::straight_down(Gripper::Suction, [-0.01, 0.0, 0.04], 0.2);
        let off_part = Candidate::straight_down(Gripper::Suction, [0.3, 0.0, 0.04], 0.9);
        let low = Candidate::straight_down(Gripper::Suction, [-0.01, 0.0, 0.04], 0.01);
        let mut candidates = [centre, off_part, low];
        let config = CandidateConfig::default();
        let check = AnalyticCheck::default();
        let counts = scene.check_suction_candidates(&mut candidates, &check, &config, &[]);
        assert_eq!(counts.checked, 2);
        // 16 of 16 draws seal, the weight factor is 1: (16 · 1 + 2 · 0.2) / 18.
        assert!(
            (candidates[0].quality - 16.4 / 18.0).abs() < 1e-5,
            "{}",
            candidates[0].quality
        );
        // None of the first 4 draws seals, so the check stops and counts none of the 16:
        // (16 · 0 + 2 · 0.9) / 18 = 0.1.
        assert!(
            (candidates[1].quality - 0.1).abs() < 1e-5,
            "{}",
            candidates[1].quality
        );
        assert_eq!(candidates[2].quality, 0.01, "below the floor: unchecked");
        assert!((counts.network_quality_sum - 1.1).abs() < 1e-6);
        // The same underrated cell is checked when the cup is known to seal 3 mm away.
        let mut underrated = [low];
        let sealing = [Point3::new(-0.01, 0.003, 0.04)];
        let counts = scene.check_suction_candidates(&mut underrated, &check, &config, &sealing);
        assert_eq!(counts.checked, 1);
        assert!(underrated[0].quality > 0.85, "{}", underrated[0].quality);
    }

    #[test]
    fn the_posterior_weighs_the_network_as_two_draws() {
        let check = AnalyticCheck::default();
        assert_eq!(check.posterior(0.5, 0.5), 0.5);
        assert!((check.posterior(1.0, 0.0) - 2.0 / 18.0).abs() < 1e-12);
        assert!((check.posterior(0.0, 1.0) - 16.0 / 18.0).abs() < 1e-12);
        assert_eq!(AnalyticCheck::OFF.posterior(0.3, 0.9), 0.3);
    }

    #[test]
    fn off_checks_nothing() {
        let scene = block_scene();
        let mut candidates = [Candidate::straight_down(
            Gripper::Suction,
            [0.3, 0.0, 0.04],
            0.9,
        )];
        let counts = scene.check_suction_candidates(
            &mut candidates,
            &AnalyticCheck::OFF,
            &CandidateConfig::default(),
            &[Point3::new(0.3, 0.0, 0.04)],
        );
        assert_eq!(counts, CheckCounts::default());
        assert_eq!(candidates[0].quality, 0.9);
    }
}
