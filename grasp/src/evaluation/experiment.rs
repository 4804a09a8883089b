//! The paper's virtual experiment on one part: simulated initial guesses drawn uniformly by
//! area over the part's visible surface, and for each the grasp "raw" FC-GQ-CNN would pick
//! (the best Q anywhere, ignoring the guess) against the one the UGM picks (the selector's
//! choice near the guess). Each chosen grasp is judged on the true mesh under pose noise:
//! suction by the analytic robust seal times the cup's resistance to the part's weight,
//! parallel jaw by the robust antipodal closing times the grip's resistance to it
//! ([`crate::quality::weight`]).

use crate::collision::approach_check::{ApproachCheck, GraspPlacement, DEFAULT_APPROACH_M};
use crate::evaluation::stats::{mann_whitney_u, MannWhitney};
use crate::meshes::mesh::Mesh;
use crate::meshes::surface_sampler::SurfaceSampler;
use crate::quality::candidates::{CandidateConfig, SuctionShortfall};
use crate::quality::gripper_file::GripperModel;
use crate::quality::parallel_jaw::{JawFailure, JawGrasp, JawShortfall};
use crate::quality::scene::{Perturbation, Scene};
use crate::quality::suction_cup::SealFailure;
use crate::quality::weight::CupLimit;
use crate::rendering::views::View;
use crate::selection::index::{CandidateIndex, TipQuery, TopK};
use crate::selection::ugm::ugm;
use crate::storage::store::Candidates;
use nalgebra::{Point3, Vector3};
use shm_types::{Gripper, Obstacle};

/// Settings of the experiment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvaluationConfig {
    /// Guesses per part.
    pub guesses: usize,
    /// Seed of the guesses.
    pub seed: u64,
    /// ε (m).
    pub epsilon_m: f64,
    /// Pose noise of the success check: tangent shift (m) and tilt (rad).
    pub perturbation: (f64, f64),
    /// Perturbations per success check.
    pub success_samples: usize,
    /// Density of the parts (kg/m³), for the weight a grasp must hold.
    pub density_kg_m3: f64,
    /// The gripper whose success is checked; its `[tool]` is the shape whose approach is
    /// checked.
    pub gripper: GripperModel,
    /// Distance (m) from the pre-grasp to the grasp over which the tool's approach is
    /// checked ([`Choice::blocked_by`]); 0.10, a cell's default approach.
    pub approach_m: f64,
    /// Choose only among the candidates the tool reaches, as the selector does when its
    /// cell names the part's mesh; off by default, when the choices are every candidate's
    /// and [`Choice::blocked_by`] names those the tool cannot reach.
    pub tool_check: bool,
}

impl Default for EvaluationConfig {
    fn default() -> Self {
        Self {
            guesses: 100,
            seed: 1,
            epsilon_m: crate::selection::ugm::DEFAULT_EPSILON_M,
            perturbation: (0.002, 2f64.to_radians()),
            success_samples: 16,
            density_kg_m3: crate::quality::weight::DEFAULT_DENSITY_KG_M3,
            gripper: GripperModel::default(),
            approach_m: DEFAULT_APPROACH_M,
            tool_check: false,
        }
    }
}

/// Success below which a chosen grasp counts as failing, and its [`Shortfall`] is named.
pub const FAILURE_THRESHOLD: f64 = 0.5;

/// Why a chosen grasp's success is below [`FAILURE_THRESHOLD`]: the first check of the
/// success model it fails.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shortfall {
    /// A suction grasp's ([`crate::Scene::suction_shortfall`]).
    Suction(SuctionShortfall),
    /// A parallel-jaw grasp's ([`crate::Scene::jaw_shortfall`]).
    Jaw(JawShortfall),
}

impl Shortfall {
    /// A short name, as the evaluation's tables and JSON give it: `seal: gap`,
    /// `pose error`, `weight: twist`, `closing: palm`, `friction cone`, …
    pub fn name(&self) -> &'static str {
        match self {
            Self::Suction(SuctionShortfall::Seal(failure)) => match failure {
                SealFailure::Gap => "seal: gap",
                SealFailure::Leak => "seal: leak",
                SealFailure::Hole => "seal: hole",
                SealFailure::ConeCollision => "seal: cone collision",
                SealFailure::Deformation => "seal: deformation",
            },
            Self::Suction(SuctionShortfall::PoseError) | Self::Jaw(JawShortfall::PoseError) => {
                "pose error"
            }
            Self::Suction(SuctionShortfall::Weight(limit)) => match limit {
                CupLimit::Pull => "weight: pull",
                CupLimit::Slip => "weight: slip",
                CupLimit::Twist => "weight: twist",
                CupLimit::Peel => "weight: peel",
            },
            Self::Jaw(JawShortfall::Closing(failure)) => match failure {
                JawFailure::FingerCollision => "closing: finger",
                JawFailure::PalmCollision => "closing: palm",
                JawFailure::Table => "closing: table",
                JawFailure::NoContact => "closing: nothing between the jaws",
                JawFailure::TooNarrow => "closing: too narrow",
            },
            Self::Jaw(JawShortfall::Friction) => "friction cone",
            Self::Jaw(JawShortfall::Weight) => "weight",
        }
    }

    /// Whether the grasp closes or seals but cannot hold the part's weight.
    pub fn is_weight(&self) -> bool {
        matches!(
            self,
            Self::Suction(SuctionShortfall::Weight(_)) | Self::Jaw(JawShortfall::Weight)
        )
    }
}

/// A chosen grasp and how it scores against the guess.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice {
    /// Index of the candidate (`None`: no candidate within ε for the UGM choice).
    pub candidate: Option<usize>,
    /// UGM of the candidate with respect to the guess (0 beyond ε).
    pub ugm: f64,
    /// Distance from the guess (m).
    pub distance_m: f64,
    /// Quality Q.
    pub quality: f64,
    /// Analytic robust success on the true mesh, 0..1.
    pub success: f64,
    /// Why the success is below [`FAILURE_THRESHOLD`]; `None` when it is not, or without a
    /// candidate.
    pub shortfall: Option<Shortfall>,
    /// What the tool meets on its way to the grasp: the selector's approach check
    /// ([`ApproachCheck`], the gripper's `[tool]` from [`EvaluationConfig::approach_m`]
    /// before the grasp) against the part and the table it lies on. The selector refuses
    /// such a grasp when its cell names the part's mesh. `None` when the tool reaches it,
    /// or without a candidate. The success does not include it.
    pub blocked_by: Option<Obstacle>,
}

/// One guess and both choices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuessOutcome {
    /// The simulated guess (m, object frame).
    pub guess: Point3<f64>,
    /// Best Q anywhere ("raw Dex-Net").
    pub raw: Choice,
    /// Best UGM near the guess.
    pub ugm: Choice,
}

/// Mean and standard deviation (sample, n − 1).
pub(crate) fn mean_sd(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n;
    let var = if values.len() > 1 {
        values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var.sqrt())
}

/// Whether `p` (on the part) is seen directly by at least one view.
fn visible(scene: &Scene, views: &[View], p: &Point3<f64>) -> bool {
    views.iter().any(|v| scene.seen_from(v, p).is_some())
}

/// Candidate `i` of `candidates` judged on `scene` with `gripper` under `perturbation`:
/// its analytic robust success, 0..1, and below [`FAILURE_THRESHOLD`] why. For suction the
/// robust seal times the cup's resistance to the part's weight
/// ([`Scene::suction_shortfall`]); for a parallel jaw the robust antipodal closing times
/// the grip's resistance to the weight ([`Scene::jaw_shortfall`]). Both come from the same
/// perturbations.
pub fn judge_candidate(
    scene: &Scene,
    candidates: &Candidates,
    i: usize,
    gripper: &GripperModel,
    perturbation: &Perturbation,
) -> (f64, Option<Shortfall>) {
    let p = Point3::from(candidates.position[i].map(f64::from));
    let approach = Vector3::from(candidates.approach[i].map(f64::from));
    let c = CandidateConfig::for_gripper(gripper);
    let fails = |success: f64| success < FAILURE_THRESHOLD;
    if candidates.gripper[i] == Gripper::ParallelJaw {
        let grasp = JawGrasp {
            centre: p,
            axis: Vector3::from(candidates.axis[i].map(f64::from)),
            approach,
        };
        let success = scene.robust_jaw_success(&grasp, &c.jaw, perturbation);
        let why = fails(success)
            .then(|| scene.jaw_shortfall(&grasp, &c.jaw, perturbation, FAILURE_THRESHOLD))
            .flatten()
            .map(Shortfall::Jaw);
        return (success, why);
    }
    let normal = -approach;
    let success = scene.robust_suction(&p, &normal, &c, perturbation);
    let why = fails(success)
        .then(|| scene.suction_shortfall(&p, &normal, &c, perturbation, FAILURE_THRESHOLD))
        .flatten()
        .map(Shortfall::Suction);
    (success, why)
}

/// [`judge_candidate`] with the evaluation's gripper and success check, `seed` drawing its
/// perturbations.
fn judged(
    scene: &Scene,
    candidates: &Candidates,
    i: usize,
    config: &EvaluationConfig,
    seed: u64,
) -> (f64, Option<Shortfall>) {
    let perturbation = Perturbation::new(config.perturbation, config.success_samples, seed);
    judge_candidate(scene, candidates, i, &config.gripper, &perturbation)
}

/// The selector's approach check of `config`'s gripper and tool on `mesh`, on a table at
/// the part's lowest point (`scene`'s table; object frame as the robot's).
fn approach_check(mesh: &Mesh, scene: &Scene, config: &EvaluationConfig) -> Option<ApproachCheck> {
    ApproachCheck::on_table(mesh, &config.gripper, config.approach_m, scene.table_z()).ok()
}

/// How many of a part's candidates the tool reaches ([`Choice::blocked_by`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Reach {
    /// Candidates the tool reaches.
    pub reachable: usize,
    /// All candidates.
    pub candidates: usize,
}

/// The choices for guesses on one part.
pub struct Evaluator<'a> {
    scene: Scene,
    candidates: &'a Candidates,
    /// The candidates the choices are made among (all, or with the tool check those the
    /// tool reaches), as indices into `candidates`; `index` numbers them in this order.
    choosable: Vec<usize>,
    index: CandidateIndex,
    /// What the tool meets on its way to each candidate ([`Choice::blocked_by`]).
    blocked_by: Vec<Option<Obstacle>>,
    reach: Reach,
    raw_index: usize,
    raw_success: (f64, Option<Shortfall>),
    config: EvaluationConfig,
}

impl<'a> Evaluator<'a> {
    /// Prepares the part; `None` without candidates or for a mesh that cannot be ray cast.
    pub fn new(mesh: &Mesh, candidates: &'a Candidates, config: &EvaluationConfig) -> Option<Self> {
        if candidates.is_empty() {
            return None;
        }
        let scene = Scene::with_density(mesh, config.density_kg_m3).ok()?;
        let approach = approach_check(mesh, &scene, config)?;
        let blocked_by: Vec<Option<Obstacle>> = (0..candidates.len())
            .map(|i| approach.check(&GraspPlacement::of_candidate(candidates, i)))
            .collect();
        let reach = Reach {
            reachable: blocked_by.iter().filter(|b| b.is_none()).count(),
            candidates: candidates.len(),
        };
        let choosable: Vec<usize> = (0..candidates.len())
            .filter(|i| !config.tool_check || blocked_by[*i].is_none())
            .collect();
        let raw_index = choosable.iter().copied().max_by(|&a, &b| {
            candidates.quality[a]
                .total_cmp(&candidates.quality[b])
                .then(b.cmp(&a))
        })?;
        let mut kept = Candidates::default();
        for &i in &choosable {
            kept.push(&candidates.get(i));
        }
        let index = CandidateIndex::build(&kept, config.epsilon_m / 5.0);
        let raw_success = judged(&scene, candidates, raw_index, config, 0);
        Some(Self {
            scene,
            candidates,
            choosable,
            index,
            blocked_by,
            reach,
            raw_index,
            raw_success,
            config: *config,
        })
    }

    /// Both choices for `guess` (m, object frame); `seed` varies the success check.
    pub fn outcome(&self, guess: &Point3<f64>, seed: u64) -> GuessOutcome {
        let c = self.candidates;
        let raw_position = Point3::from(c.position[self.raw_index].map(f64::from));
        let d_raw = (raw_position - guess).norm();
        let q_raw = f64::from(c.quality[self.raw_index]);
        let raw = Choice {
            candidate: Some(self.raw_index),
            ugm: ugm(q_raw, d_raw, self.config.epsilon_m),
            distance_m: d_raw,
            quality: q_raw,
            success: self.raw_success.0,
            shortfall: self.raw_success.1,
            blocked_by: self.blocked_by[self.raw_index],
        };
        let mut top = TopK::<1>::default();
        let query = TipQuery {
            tip_in_object: [guess.x, guess.y, guess.z],
            epsilon_m: self.config.epsilon_m,
            gripper_mask: u32::MAX,
        };
        self.index.top_k(&query, &mut top);
        let chosen = match top.hits().first() {
            Some(hit) => {
                let i = self.choosable[hit.index as usize];
                let (success, shortfall) = judged(&self.scene, c, i, &self.config, seed);
                Choice {
                    candidate: Some(i),
                    ugm: hit.ugm,
                    distance_m: hit.distance_m,
                    quality: hit.quality,
                    success,
                    shortfall,
                    blocked_by: self.blocked_by[i],
                }
            }
            None => Choice {
                candidate: None,
                ugm: 0.0,
                distance_m: f64::NAN,
                quality: 0.0,
                success: 0.0,
                shortfall: None,
                blocked_by: None,
            },
        };
        GuessOutcome {
            guess: *guess,
            raw,
            ugm: chosen,
        }
    }
}

/// One part's experiment ([`evaluate_part`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PartOutcomes {
    /// Each guess's outcome.
    pub outcomes: Vec<GuessOutcome>,
    /// How many of the part's candidates the tool reaches.
    pub reach: Reach,
}

/// Runs the experiment on one part whose candidates were computed from `views`.
pub fn evaluate_part(
    mesh: &Mesh,
    views: &[View],
    candidates: &Candidates,
    config: &EvaluationConfig,
) -> Option<PartOutcomes> {
    let evaluator = Evaluator::new(mesh, candidates, config)?;
    let sampler = SurfaceSampler::new(mesh)?;
    let mut random = base::rng::XorShift64::new(config.seed);
    let mut uniform = move || random.unit();
    let mut out = Vec::with_capacity(config.guesses);
    let mut tries = 0;
    while out.len() < config.guesses && tries < 200 * config.guesses.max(1) {
        tries += 1;
        let (guess, _) = sampler.point(uniform(), uniform(), uniform());
        if !visible(&evaluator.scene, views, &guess) {
            continue;
        }
        out.push(evaluator.outcome(&guess, out.len() as u64 + 1));
    }
    Some(PartOutcomes {
        outcomes: out,
        reach: evaluator.reach,
    })
}

/// Per-part (or pooled) summary of outcomes.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Guesses.
    pub guesses: usize,
    /// UGM choice: guesses with a candidate within ε.
    pub ugm_found: usize,
    /// Mean and SD of (raw, ugm) UGM.
    pub ugm: [(f64, f64); 2],
    /// Mean and SD of (raw, ugm) distance from the guess (m; the UGM choice over found ones).
    pub distance_m: [(f64, f64); 2],
    /// Mean and SD of (raw, ugm) Q.
    pub quality: [(f64, f64); 2],
    /// Mean and SD of (raw, ugm) analytic robust success.
    pub success: [(f64, f64); 2],
    /// Two-sided Mann–Whitney U tests raw vs UGM: UGM, distance, success.
    pub tests: [Option<MannWhitney>; 3],
    /// Reliability tables of (raw, ugm) choices: success by Q decile (`reliability`).
    pub reliability: [Vec<ReliabilityBin>; 2],
    /// Of the (raw, ugm) choices whose success is below [`FAILURE_THRESHOLD`], how many
    /// fail for each reason ([`Shortfall::name`]), most first.
    pub failures: [Vec<(&'static str, usize)>; 2],
    /// Of the (raw, ugm) choices, how many the tool cannot reach ([`Choice::blocked_by`]).
    pub blocked: [usize; 2],
}

impl Summary {
    /// |mean Q − mean success| of the (raw, ugm) choices: 0 for a calibrated Q.
    pub fn calibration_gap(&self) -> [f64; 2] {
        [0, 1].map(|i| (self.quality[i].0 - self.success[i].0).abs())
    }

    /// Expected calibration error of the (raw, ugm) choices: over the reliability table's
    /// Q deciles, |mean Q − mean success| weighted by the choices in each; 0 for a
    /// calibrated Q, and unlike [`Summary::calibration_gap`] no decile's error cancels
    /// another's. NaN without choices.
    pub fn expected_calibration_error(&self) -> [f64; 2] {
        [0, 1].map(|i| {
            let table = &self.reliability[i];
            let total: usize = table.iter().map(|b| b.count).sum();
            let weighted: f64 = table
                .iter()
                .filter(|b| b.count > 0)
                .map(|b| b.count as f64 * (b.mean_quality - b.mean_success).abs())
                .sum();
            weighted / total as f64
        })
    }
}

/// One row of a reliability table: the choices whose Q lies in `[q_from, q_to)` (the last
/// row includes 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReliabilityBin {
    /// Lower bound of Q.
    pub q_from: f64,
    /// Upper bound of Q.
    pub q_to: f64,
    /// Choices in the bin.
    pub count: usize,
    /// Their mean Q (NaN when empty).
    pub mean_quality: f64,
    /// Their mean analytic robust success (NaN when empty).
    pub mean_success: f64,
}

/// Reliability table of `(quality, success)` pairs: ten Q deciles with the mean Q and the
/// mean success of the pairs in each. A calibrated Q has mean success ≈ mean Q in every
/// row.
pub(crate) fn reliability(pairs: &[(f64, f64)]) -> Vec<ReliabilityBin> {
    const BINS: usize = 10;
    let mut sums = [(0usize, 0.0f64, 0.0f64); BINS];
    for &(q, s) in pairs {
        if !(q.is_finite() && s.is_finite()) {
            continue;
        }
        let bin = ((q.clamp(0.0, 1.0) * BINS as f64) as usize).min(BINS - 1);
        sums[bin].0 += 1;
        sums[bin].1 += q;
        sums[bin].2 += s;
    }
    sums.iter()
        .enumerate()
        .map(|(i, &(count, q, s))| ReliabilityBin {
            q_from: i as f64 / BINS as f64,
            q_to: (i + 1) as f64 / BINS as f64,
            count,
            mean_quality: q / count as f64,
            mean_success: s / count as f64,
        })
        .collect()
}

/// How many of `shortfalls` there are of each [`Shortfall::name`], most first (then by
/// name).
pub fn shortfall_counts(shortfalls: impl Iterator<Item = Shortfall>) -> Vec<(&'static str, usize)> {
    let mut counts: Vec<(&'static str, usize)> = Vec::new();
    for why in shortfalls {
        let name = why.name();
        match counts.iter_mut().find(|(n, _)| *n == name) {
            Some((_, count)) => *count += 1,
            None => counts.push((name, 1)),
        }
    }
    counts.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
    counts
}

/// Summarises outcomes.
pub fn summarise(outcomes: &[GuessOutcome]) -> Summary {
    let pick = |f: &dyn Fn(&GuessOutcome) -> (f64, f64)| -> (Vec<f64>, Vec<f64>) {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for o in outcomes {
            let (x, y) = f(o);
            if x.is_finite() {
                a.push(x);
            }
            if y.is_finite() {
                b.push(y);
            }
        }
        (a, b)
    };
    let (u_raw, u_ugm) = pick(&|o| (o.raw.ugm, o.ugm.ugm));
    let (d_raw, d_ugm) = pick(&|o| (o.raw.distance_m, o.ugm.distance_m));
    let (q_raw, q_ugm) = pick(&|o| (o.raw.quality, o.ugm.quality));
    let (s_raw, s_ugm) = pick(&|o| (o.raw.success, o.ugm.success));
    let pairs = |choice: &dyn Fn(&GuessOutcome) -> Choice| -> Vec<(f64, f64)> {
        outcomes
            .iter()
            .map(choice)
            .filter(|c| c.candidate.is_some())
            .map(|c| (c.quality, c.success))
            .collect()
    };
    Summary {
        guesses: outcomes.len(),
        ugm_found: outcomes
            .iter()
            .filter(|o| o.ugm.candidate.is_some())
            .count(),
        ugm: [mean_sd(&u_raw), mean_sd(&u_ugm)],
        distance_m: [mean_sd(&d_raw), mean_sd(&d_ugm)],
        quality: [mean_sd(&q_raw), mean_sd(&q_ugm)],
        success: [mean_sd(&s_raw), mean_sd(&s_ugm)],
        tests: [
            mann_whitney_u(&u_raw, &u_ugm),
            mann_whitney_u(&d_raw, &d_ugm),
            mann_whitney_u(&s_raw, &s_ugm),
        ],
        reliability: [
            reliability(&pairs(&|o| o.raw)),
            reliability(&pairs(&|o| o.ugm)),
        ],
        failures: [
            shortfall_counts(outcomes.iter().filter_map(|o| o.raw.shortfall)),
            shortfall_counts(outcomes.iter().filter_map(|o| o.ugm.shortfall)),
        ],
        blocked: [
            outcomes
                .iter()
                .filter(|o| o.raw.blocked_by.is_some())
                .count(),
            outcomes
                .iter()
                .filter(|o| o.ugm.blocked_by.is_some())
                .count(),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meshes::part::TestBlock;
    use crate::quality::candidates::Candidate;
    use crate::rendering::views::ViewSphere;

    /// The test block, its scene (aluminium) and its candidates for `config` in the first
    /// `views` of the Dex-Net view sphere, and those views.
    fn block_candidates(
        views: usize,
        config: &CandidateConfig,
    ) -> (Mesh, Scene, Vec<View>, Candidates) {
        let mesh = TestBlock::default().mesh();
        let scene = Scene::new(&mesh).unwrap();
        let views: Vec<View> = ViewSphere::dexnet_default().views()[..views].to_vec();
        let mut candidates = Candidates::default();
        for c in &scene.all_candidates(&views, config, 2, &|_, _| {}) {
            candidates.push(c);
        }
        (mesh, scene, views, candidates)
    }

    #[test]
    fn the_tool_check_chooses_only_what_the_tool_reaches() {
        // Two suction candidates on the test block: the better one on its −x side face
        // 10 mm above the table, approached horizontally, where the tool's wrist (35 mm in
        // radius) would reach below the table; the other on the top face.
        let mesh = TestBlock::default().mesh();
        let views: Vec<View> = ViewSphere::dexnet_default().views()[..6].to_vec();
        let side = Candidate {
            approach: [1.0, 0.0, 0.0],
            ..Candidate::straight_down(Gripper::Suction, [-0.0375, 0.0, 0.010], 0.9)
        };
        let top = Candidate::straight_down(Gripper::Suction, [-0.010, 0.0, 0.040], 0.5);
        let mut candidates = Candidates::default();
        candidates.push(&side);
        candidates.push(&top);
        let every = EvaluationConfig {
            guesses: 10,
            ..EvaluationConfig::default()
        };
        let part = evaluate_part(&mesh, &views, &candidates, &every).unwrap();
        assert_eq!(
            part.reach,
            Reach {
                reachable: 1,
                candidates: 2
            }
        );
        let raw = part.outcomes[0].raw;
        assert_eq!(
            (raw.candidate, raw.blocked_by),
            (Some(0), Some(Obstacle::Table))
        );
        assert_eq!(summarise(&part.outcomes).blocked[0], 10);
        // With the check the side candidate is never chosen, and no choice is blocked.
        let checked = EvaluationConfig {
            tool_check: true,
            ..every
        };
        let part = evaluate_part(&mesh, &views, &candidates, &checked).unwrap();
        for o in &part.outcomes {
            assert_eq!((o.raw.candidate, o.raw.blocked_by), (Some(1), None));
            assert_eq!((o.ugm.candidate, o.ugm.blocked_by), (Some(1), None));
        }
        assert_eq!(summarise(&part.outcomes).blocked, [0, 0]);
    }

    #[test]
    fn the_ugm_choice_is_never_worse_in_ugm_and_is_closer_to_the_guess() {
        let (mesh, scene, views, candidates) = block_candidates(6, &CandidateConfig::default());
        let config = EvaluationConfig {
            guesses: 40,
            ..EvaluationConfig::default()
        };
        let outcomes = evaluate_part(&mesh, &views, &candidates, &config)
            .unwrap()
            .outcomes;
        assert_eq!(outcomes.len(), 40);
        for o in &outcomes {
            // The raw grasp is one of the candidates the UGM ranks, so the UGM's pick scores
            // at least as well by the UGM.
            assert!(o.ugm.ugm >= o.raw.ugm - 1e-12, "{o:?}");
            assert!((0.0..=1.0).contains(&o.ugm.success) && (0.0..=1.0).contains(&o.raw.success));
            // Every guess lies on the block's surface (to float precision) and is seen by
            // a view.
            let off_surface = scene.distance_to_surface(&o.guess);
            assert!(
                off_surface < 1e-5,
                "guess {} m off the surface",
                off_surface
            );
            assert!(visible(&scene, &views, &o.guess), "{:?} unseen", o.guess);
        }
        let s = summarise(&outcomes);
        assert!(s.distance_m[1].0 < s.distance_m[0].0);
        assert!(s.ugm[1].0 > s.ugm[0].0);
        // A choice is named a shortfall exactly when it fails, and the summary counts them.
        for o in &outcomes {
            for choice in [&o.raw, &o.ugm] {
                let fails = choice.candidate.is_some() && choice.success < FAILURE_THRESHOLD;
                assert_eq!(choice.shortfall.is_some(), fails, "{choice:?}");
            }
        }
        for (k, counts) in s.failures.iter().enumerate() {
            let failing = outcomes
                .iter()
                .map(|o| if k == 0 { &o.raw } else { &o.ugm })
                .filter(|c| c.shortfall.is_some())
                .count();
            assert_eq!(counts.iter().map(|(_, n)| n).sum::<usize>(), failing);
            assert!(counts.windows(2).all(|w| w[0].1 >= w[1].1));
        }
        let p = s.tests[1].unwrap().p_value;
        assert!(p < 0.05, "distance p {p}");
        assert_eq!(mean_sd(&[1.0, 2.0, 3.0]), (2.0, 1.0));
        // The reliability rows hold every found choice, and their weighted means are the
        // summary's means.
        for (k, table) in s.reliability.iter().enumerate() {
            let count: usize = table.iter().map(|b| b.count).sum();
            let expected = if k == 0 { s.guesses } else { s.ugm_found };
            assert_eq!(count, expected);
            let weighted = |f: &dyn Fn(&ReliabilityBin) -> f64| {
                table
                    .iter()
                    .filter(|b| b.count > 0)
                    .map(|b| f(b) * b.count as f64)
                    .sum::<f64>()
                    / count as f64
            };
            let quality = if k == 0 {
                s.quality[0].0
            } else {
                s.quality[1].0 * s.guesses as f64 / count as f64
            };
            assert!((weighted(&|b| b.mean_quality) - quality).abs() < 1e-9);
            let success = if k == 0 {
                s.success[0].0
            } else {
                s.success[1].0 * s.guesses as f64 / count as f64
            };
            assert!((weighted(&|b| b.mean_success) - success).abs() < 1e-9);
        }
    }

    #[test]
    fn a_part_too_heavy_for_the_cup_fails_by_its_weight() {
        // The block's best suction grasp lies on its top face, 18 mm from the centre of mass
        // along x. Made of a metal of 19 300 kg/m³ the block weighs 14.8 N, whose moment
        // about the lip is 2.8 times the bending the 10 mm cup's material resists: the raw
        // choice peels off. In aluminium the same moment is 0.4 of it.
        let (mesh, _, views, candidates) = block_candidates(2, &CandidateConfig::default());
        let heavy = EvaluationConfig {
            guesses: 10,
            density_kg_m3: 19_300.0,
            ..EvaluationConfig::default()
        };
        let outcomes = evaluate_part(&mesh, &views, &candidates, &heavy)
            .unwrap()
            .outcomes;
        let raw = outcomes[0].raw;
        assert!(raw.success < FAILURE_THRESHOLD, "{raw:?}");
        assert_eq!(
            raw.shortfall,
            Some(Shortfall::Suction(SuctionShortfall::Weight(CupLimit::Peel)))
        );
        assert_eq!(raw.shortfall.map(|s| s.name()), Some("weight: peel"));
        assert!(raw.shortfall.is_some_and(|s| s.is_weight()));
        assert!(!Shortfall::Suction(SuctionShortfall::PoseError).is_weight());
        assert!(Shortfall::Jaw(JawShortfall::Weight).is_weight());
        let s = summarise(&outcomes);
        assert_eq!(s.failures[0], vec![("weight: peel", 10)]);
        // In aluminium the same grasp holds, and nothing is named.
        let light = EvaluationConfig {
            guesses: 10,
            ..EvaluationConfig::default()
        };
        let outcomes = evaluate_part(&mesh, &views, &candidates, &light)
            .unwrap()
            .outcomes;
        assert!(outcomes[0].raw.success >= FAILURE_THRESHOLD);
        assert_eq!(outcomes[0].raw.shortfall, None);
        assert!(summarise(&outcomes).failures[0].is_empty());
    }

    #[test]
    fn reliability_bins_by_decile() {
        let table = reliability(&[
            (0.05, 0.0),
            (0.95, 1.0),
            (1.0, 0.5),
            (0.55, 1.0),
            (f64::NAN, 1.0),
        ]);
        assert_eq!(table.len(), 10);
        assert_eq!(table[0].count, 1);
        assert_eq!(table[5].count, 1);
        assert_eq!(
            (table[9].count, table[9].mean_quality, table[9].mean_success),
            (2, 0.975, 0.75)
        );
        assert!(table[3].mean_quality.is_nan() && table[3].count == 0);
        assert!((table[9].q_from - 0.9).abs() < 1e-12 && table[9].q_to == 1.0);
    }

    #[test]
    fn parallel_jaw_choices_are_judged_by_the_jaw_metric() {
        let config = CandidateConfig {
            grippers: shm_types::Grippers::ParallelJaw,
            ..CandidateConfig::default()
        };
        let (mesh, _, views, candidates) = block_candidates(3, &config);
        assert!(candidates
            .gripper
            .iter()
            .all(|g| *g == Gripper::ParallelJaw));
        let eval = EvaluationConfig {
            guesses: 20,
            ..EvaluationConfig::default()
        };
        let outcomes = evaluate_part(&mesh, &views, &candidates, &eval)
            .unwrap()
            .outcomes;
        assert_eq!(outcomes.len(), 20);
        let s = summarise(&outcomes);
        // The best analytic jaw grasp closes across the block's 30 mm depth, far from the
        // ends: the robust check keeps nearly all of it.
        assert!(s.success[0].0 > 0.8, "raw success {:?}", s.success[0]);
        assert!(s.distance_m[1].0 < s.distance_m[0].0);
        for o in &outcomes {
            assert!(o.ugm.ugm >= o.raw.ugm - 1e-12);
        }
    }
}
