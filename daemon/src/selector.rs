//! The selector's state: turns each `PenSample` into a `GraspPreview`, follows the object
//! pose, and produces the grasp a commit stores. Pure (time passed in), allocation-free per
//! sample; the process around it is `selector_service`.

use crate::cell::Cell;
use base::frames::{pose_from_parts, pose_to_parts, Pose};
use grasp::CandidateStore;
use grasp::{ranks_above, ApproachCheck, CandidateIndex, CollisionCache, TipQuery, TopK};
use nalgebra::{Point3, Vector3};
use shm_types::{
    Grasp, GraspPreview, ObjectPose, PenSample, PenStatus, PreviewFlags, TaughtGrasp,
    MAX_ALTERNATIVES, MESSAGE_VERSION,
};

/// Best grasp plus alternatives.
const TOP: usize = 1 + MAX_ALTERNATIVES;

/// Collision checks of candidates not in the verdict cache yet that one pen sample may
/// run (about 4 µs each with a suction tool): the re-score's time stays bounded near the
/// bin's walls, where every candidate near the tip may be refused; the rest are checked
/// by the next samples.
pub const MAX_NEW_CHECKS_PER_SAMPLE: u32 = 64;

/// The oldest a pen sample may be when it arrives (ms from its light time) to be answered,
/// unless the selector is told otherwise (`select --max-age-ms`).
pub const DEFAULT_MAX_AGE_MS: u64 = 50;

/// Re-scoring state of one part in one cell.
pub struct Selector {
    store: std::sync::Arc<CandidateStore>,
    index: CandidateIndex,
    cell: Cell,
    camera_from_object: Pose,
    object_from_tracker: Pose,
    robot_from_object: Pose,
    has_object_pose: bool,
    top: TopK<TOP>,
    preview_seq: u64,
    last: GraspPreview,
    has_good: bool,
    selected_alternative: usize,
    taught_seq: u64,
    max_age_ns: u64,
    samples_too_old: u64,
    collisions: Option<CollisionCache>,
}

impl Selector {
    /// A selector for the candidates of `store` in `cell`.
    pub fn new(store: CandidateStore, cell: Cell) -> Self {
        let cell_m = CandidateIndex::cell_size_for(&store.candidates, cell.epsilon_m);
        let index = CandidateIndex::build(&store.candidates, cell_m);
        let camera_from_object = cell.default_camera_from_object;
        let mut selector = Self {
            store: std::sync::Arc::new(store),
            index,
            cell,
            camera_from_object,
            object_from_tracker: Pose::identity(),
            robot_from_object: Pose::identity(),
            has_object_pose: false,
            top: TopK::default(),
            preview_seq: 0,
            last: GraspPreview::default(),
            has_good: false,
            selected_alternative: 0,
            taught_seq: 0,
            max_age_ns: DEFAULT_MAX_AGE_MS * 1_000_000,
            samples_too_old: 0,
            collisions: None,
        };
        selector.update_frames();
        selector
    }

    /// The same selector answering only pen samples at most `max_age_ms` old on arrival.
    pub fn with_max_age_ms(mut self, max_age_ms: u64) -> Self {
        self.max_age_ns = max_age_ms.saturating_mul(1_000_000);
        self
    }

    /// The same selector refusing every candidate whose gripper `check` finds colliding
    /// on its approach with the part or the cell's obstacles (placed for the current part
    /// pose, and again whenever it changes).
    pub fn with_collisions(mut self, check: ApproachCheck) -> Self {
        self.collisions = Some(CollisionCache::new(check, self.index.len()));
        self.update_frames();
        self
    }

    /// [`Selector::with_collisions`], with a background thread checking every candidate's
    /// approach ahead of the pen (and again whenever the part moves): near a wall, where
    /// every candidate close to the tip may be refused, the search then reads verdicts
    /// instead of running out of checks.
    pub fn with_collisions_swept(mut self, check: ApproachCheck) -> std::io::Result<Self> {
        let candidate_of_entry: std::sync::Arc<[u32]> = self.index.candidate_of_entry().into();
        let cache = CollisionCache::new(check, self.index.len()).with_sweep(
            &self.cell.obstacles,
            &self.robot_from_object,
            std::sync::Arc::clone(&self.store),
            candidate_of_entry,
        )?;
        self.collisions = Some(cache);
        Ok(self)
    }

    /// Pen samples dropped so far for being older than the maximum age on arrival.
    pub fn samples_too_old(&self) -> u64 {
        self.samples_too_old
    }

    /// The candidate store in use.
    pub fn store(&self) -> &CandidateStore {
        &self.store
    }

    fn update_frames(&mut self) {
        self.robot_from_object = self.cell.robot_from_camera * self.camera_from_object;
        self.object_from_tracker = self.robot_from_object.inverse() * self.cell.robot_from_tracker;
        if let Some(collisions) = &mut self.collisions {
            collisions.place_obstacles(&self.cell.obstacles, &self.robot_from_object);
        }
    }

    /// Takes a new object pose from the pose detector (ignored for other parts).
    pub fn on_object_pose(&mut self, pose: &ObjectPose) {
        if pose.object_id != self.store.meta.object_id {
            return;
        }
        self.camera_from_object =
            pose_from_parts(pose.position_in_camera, pose.quaternion_camera_from_object);
        self.has_object_pose = true;
        self.update_frames();
    }

    /// Writes the preview answering `sample` into `out` and returns true, or, when the
    /// sample's light time is older than the maximum age at `t_receive_ns` (ns, host
    /// monotonic: when the selector took it), counts it, leaves `out` alone and returns
    /// false: samples buffered during an outage are not previewed as if they were now.
    /// The caller stamps `t_publish_ns`.
    pub fn on_pen_sample(
        &mut self,
        sample: &PenSample,
        t_receive_ns: u64,
        out: &mut GraspPreview,
    ) -> bool {
        if t_receive_ns.saturating_sub(sample.t_sample_ns) > self.max_age_ns {
            self.samples_too_old += 1;
            return false;
        }
        let ok = sample.pen_status() == Some(PenStatus::Ok);
        if ok {
            let tip_in_tracker = Point3::from(sample.tip_in_tracker);
            let tip_in_object = self.object_from_tracker * tip_in_tracker;
            let tip = [tip_in_object.x, tip_in_object.y, tip_in_object.z];
            let query = TipQuery {
                tip_in_object: tip,
                epsilon_m: self.cell.epsilon_m,
                gripper_mask: self.cell.grippers.mask(),
            };
            let (stats, refused, pending, best_refused) = match &mut self.collisions {
                None => (self.index.top_k(&query, &mut self.top), 0, 0, None),
                Some(collisions) => {
                    let mut filter =
                        collisions.filter(&self.store.candidates, MAX_NEW_CHECKS_PER_SAMPLE);
                    let stats = self
                        .index
                        .top_k_admitted(&query, &mut self.top, &mut filter);
                    (stats, filter.refused, filter.pending, filter.best_refused)
                }
            };
            let mut preview = GraspPreview {
                version: MESSAGE_VERSION,
                object_id: self.store.meta.object_id,
                epsilon_m: self.cell.epsilon_m as f32,
                tip_in_object: tip,
                candidates_examined: stats.examined,
                nearest_distance_m: stats.nearest_distance_m,
                candidates_refused: refused,
                ..GraspPreview::default()
            };
            let hits = self.top.hits();
            if let Some(best) = hits.first() {
                preview.best = self.grasp(best);
                preview.nearest_distance_m = best.distance_m.min(stats.nearest_distance_m);
            } else if refused > 0 || pending > 0 {
                preview.flags |= PreviewFlags::NO_COLLISION_FREE;
            } else {
                preview.flags |= PreviewFlags::NONE_WITHIN_EPSILON;
            }
            if pending > 0 {
                preview.flags |= PreviewFlags::CHECKS_PENDING;
            }
            // Why the grasp the operator would have seen was refused.
            if let Some((hit, obstacle)) = best_refused {
                if hits.first().is_none_or(|best| ranks_above(&hit, best)) {
                    preview.refusal = obstacle.code();
                    preview.refused_candidate_index = hit.index;
                    preview.refused_ugm = hit.ugm as f32;
                }
            }
            let alternatives = hits.len().saturating_sub(1).min(self.cell.alternatives);
            for (slot, hit) in preview
                .alternatives
                .iter_mut()
                .zip(hits.iter().skip(1))
                .take(alternatives)
            {
                *slot = self.grasp(hit);
            }
            preview.alternatives_count = alternatives as u32;
            // The operator's choice of alternative holds while the preview still has it.
            if self.selected_alternative > alternatives {
                self.selected_alternative = 0;
            }
            self.last = preview;
            self.has_good = true;
        } else {
            self.last.flags |= PreviewFlags::STALE;
        }
        if !self.has_object_pose {
            self.last.flags |= PreviewFlags::DEFAULT_OBJECT_POSE;
        }
        self.last.seq = self.preview_seq;
        self.preview_seq += 1;
        self.last.pen_seq = sample.seq;
        self.last.t_sample_ns = sample.t_sample_ns;
        self.last.t_pen_publish_ns = sample.t_publish_ns;
        self.last.t_receive_ns = t_receive_ns;
        self.last.pen_samples_too_old = self.samples_too_old;
        self.last.selected_alternative = self.selected_alternative as u32;
        *out = self.last;
        if !ok {
            // The stale marker belongs to this answer only; the next good sample clears it.
            self.last.flags &= !PreviewFlags::STALE;
        }
        true
    }

    /// Makes alternative `n` (0 = best) the one a commit stores; false if it does not exist.
    pub fn select_alternative(&mut self, n: usize) -> bool {
        if n == 0 || n <= self.last.alternatives_count as usize {
            self.selected_alternative = n;
            return true;
        }
        false
    }

    /// Makes the next grasp of the last preview the one a commit stores (the best, then
    /// each alternative, then the best again); returns its number (0 = best).
    pub fn next_alternative(&mut self) -> usize {
        let grasps = 1 + self.last.alternatives_count as usize;
        self.selected_alternative = (self.selected_alternative + 1) % grasps;
        self.selected_alternative
    }

    /// Forgets the last preview.
    pub fn clear(&mut self) {
        self.has_good = false;
        self.selected_alternative = 0;
        self.last = GraspPreview::default();
    }

    /// The grasp a commit at `t_ns` stores, `None` without a good preview with a grasp.
    pub fn commit(&mut self, t_ns: u64) -> Option<TaughtGrasp> {
        if !self.has_good || self.last.best.gripper == 0 {
            return None;
        }
        let grasp = match self.selected_alternative {
            0 => self.last.best,
            n => self.last.alternatives[n - 1],
        };
        let taught = TaughtGrasp {
            version: MESSAGE_VERSION,
            object_id: self.store.meta.object_id,
            seq: self.taught_seq,
            t_commit_ns: t_ns,
            pen_seq: self.last.pen_seq,
            guess_in_object: self.last.tip_in_object,
            library_index: 0,
            status: shm_types::CommitStatus::Stored as u32,
            grasp,
        };
        self.taught_seq += 1;
        self.selected_alternative = 0;
        Some(taught)
    }

    /// Of the grasp at `p` (m) with `object_from_grasp` and its copies under the part's
    /// symmetries, the one whose tool orientation in the robot frame is closest to the
    /// cell's preferred one (the stored grasp without a preference, on a tie, or when the
    /// approach check refuses that copy): its copy number (0 the stored grasp), position and
    /// orientation, object frame.
    fn preferred_copy(
        &self,
        gripper: shm_types::Gripper,
        width_m: f64,
        p: [f64; 3],
        object_from_grasp: nalgebra::UnitQuaternion<f64>,
    ) -> (u32, [f64; 3], nalgebra::UnitQuaternion<f64>) {
        let Some(preferred) = self.cell.preferred_tool_orientation else {
            return (0, p, object_from_grasp);
        };
        // How well a copy's axes (approach z and closing x, robot frame) fit the preferred
        // tool's: the cosine of the approach's angle for a cup (it turns freely about the
        // approach), else the trace of preferred⁻¹ · robot_from_grasp, whose angle falls as
        // it rises, the better of the jaws and the jaws turned half about the approach.
        let robot_from_object = self.robot_from_object.rotation;
        let (px, py, pz) = (
            preferred * Vector3::x(),
            preferred * Vector3::y(),
            preferred * Vector3::z(),
        );
        let fit = |x: &Vector3<f64>, z: &Vector3<f64>| {
            let (x, z) = (robot_from_object * x, robot_from_object * z);
            match gripper {
                shm_types::Gripper::Suction => z.dot(&pz),
                shm_types::Gripper::ParallelJaw => {
                    let turned = px.dot(&x) + py.dot(&z.cross(&x));
                    turned.abs() + pz.dot(&z)
                }
            }
        };
        let (x, z) = (
            object_from_grasp * Vector3::x(),
            object_from_grasp * Vector3::z(),
        );
        let mut best = (0usize, fit(&x, &z));
        for (k, symmetry) in self.store.meta.symmetries.iter().enumerate() {
            let score = fit(&symmetry.vector(&x), &symmetry.vector(&z));
            if score > best.1 + 1e-9 {
                best = (k + 1, score);
            }
        }
        let (copy, _) = best;
        let Some(symmetry) = copy
            .checked_sub(1)
            .and_then(|k| self.store.meta.symmetries.get(k))
        else {
            return (0, p, object_from_grasp);
        };
        let object_from_copy =
            symmetry.grasp_pose(&Pose::from_parts(Point3::from(p).into(), object_from_grasp));
        // A copy stands elsewhere on the part: previewed only when its approach is clear too.
        if let Some(collisions) = &self.collisions {
            let placement = grasp::GraspPlacement {
                object_from_grasp: object_from_copy,
                gripper,
                width_m,
            };
            if collisions.check_placement(&placement).is_some() {
                return (0, p, object_from_grasp);
            }
        }
        let t = object_from_copy.translation.vector;
        (copy as u32, [t.x, t.y, t.z], object_from_copy.rotation)
    }

    /// The shared-memory grasp of a hit, in the object and the robot frame, with its
    /// pre-grasp and retreat positions behind it on the approach axis (the cell's
    /// distances).
    fn grasp(&self, hit: &grasp::Hit) -> Grasp {
        let c = &self.store.candidates;
        let i = hit.index as usize;
        let stored = grasp::GraspPlacement::of_candidate(c, i)
            .object_from_grasp
            .rotation;
        let (symmetry_copy, p, object_from_grasp) = self.preferred_copy(
            c.gripper[i],
            f64::from(c.width[i]),
            c.position[i].map(f64::from),
            stored,
        );
        let approach = object_from_grasp * Vector3::z();
        let p_in_robot = self.robot_from_object * Point3::from(p);
        let robot_from_grasp = self.robot_from_object.rotation * object_from_grasp;
        let motion = &self.cell.approach_retreat;
        let (pre_grasp_in_object, retreat_in_object) =
            motion.positions(&Point3::from(p), &approach);
        let (pre_grasp_in_robot, retreat_in_robot) =
            motion.positions(&p_in_robot, &(self.robot_from_object.rotation * approach));
        let (_, q_object) = pose_to_parts(&Pose::from_parts(Default::default(), object_from_grasp));
        let (_, q_robot) = pose_to_parts(&Pose::from_parts(Default::default(), robot_from_grasp));
        Grasp {
            gripper: c.gripper[i].wire(),
            view: c.view[i],
            pixel_uv: c.pixel[i],
            candidate_index: hit.index,
            symmetry_copy,
            position_in_object: p,
            quaternion_object_from_grasp: q_object,
            position_in_robot: [p_in_robot.x, p_in_robot.y, p_in_robot.z],
            quaternion_robot_from_grasp: q_robot,
            width_m: f64::from(c.width[i]),
            quality: hit.quality,
            distance_m: hit.distance_m,
            ugm: hit.ugm,
            pre_grasp_in_object,
            retreat_in_object,
            pre_grasp_in_robot,
            retreat_in_robot,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use grasp::Candidate;
    use grasp::Intrinsics;
    use grasp::{Candidates, StoreMeta};

    fn store() -> CandidateStore {
        let mut candidates = Candidates::default();
        // Two candidates on top of the part: a weak one under the tip, a strong one 2 cm away.
        for (x, q) in [(0.0f32, 0.3f32), (0.02, 0.95)] {
            candidates.push(&Candidate {
                position: [x, 0.0, 0.04],
                approach: [0.0, 0.0, -1.0],
                axis: [0.0; 3],
                quality: q,
                width: 0.0,
                view: 0,
                pixel: [100.0, 80.0],
                gripper: shm_types::Gripper::Suction,
            });
        }
        let meta = StoreMeta {
            object_id: 1,
            mesh_hash: 1,
            model_hash: 0,
            model_name: "test".into(),
            density_kg_m3: 2700.0,
            intrinsics: Intrinsics::PHOXI,
            object_from_view: vec![Pose::identity()],
            gripper: grasp::GripperModel::default(),
            symmetries: Vec::new(),
        };
        CandidateStore { meta, candidates }
    }

    /// A jaw grasp 30 mm up, from above, closing along the part's y over 30 mm.
    fn jaw_candidate() -> Candidate {
        Candidate {
            position: [0.0, 0.0, 0.03],
            approach: [0.0, 0.0, -1.0],
            axis: [0.0, 1.0, 0.0],
            quality: 1.0,
            width: 0.03,
            view: 0,
            pixel: [100.0, 80.0],
            gripper: shm_types::Gripper::ParallelJaw,
        }
    }

    fn sample_at(tip_in_tracker: [f64; 3], status: PenStatus) -> PenSample {
        PenSample {
            status: status as u32,
            tip_in_tracker,
            seq: 9,
            t_sample_ns: 100,
            ..PenSample::default()
        }
    }

    #[test]
    fn preview_picks_the_ugm_best_and_converts_frames() {
        let cell = Cell::demo();
        let tracker_from_object = cell.tracker_from_object(&cell.default_camera_from_object);
        let mut selector = Selector::new(store(), cell.clone());
        let tip = tracker_from_object * Point3::new(0.0, 0.0, 0.043);
        let mut preview = GraspPreview::default();
        selector.on_pen_sample(
            &sample_at([tip.x, tip.y, tip.z], PenStatus::Ok),
            200,
            &mut preview,
        );
        assert_eq!(preview.pen_seq, 9);
        assert!((preview.tip_in_object[2] - 0.043).abs() < 1e-12);
        // UGM: weak sqrt(0.3·(1 − 0.003/0.05)) = 0.531; strong sqrt(0.95·(1 − 0.0202/0.05)) = 0.752.
        assert_eq!(preview.best.candidate_index, 1);
        let d = (0.02f64.powi(2) + 0.003f64.powi(2)).sqrt();
        assert!((preview.best.ugm - (0.95f32 as f64 * (1.0 - d / 0.05)).sqrt()).abs() < 1e-6);
        assert_eq!(preview.alternatives_count, 1);
        assert_eq!(preview.alternatives[0].candidate_index, 0);
        // Robot frame: the grasp point through Eq. 4, approach −z of the object stays −z.
        let expected =
            cell.robot_from_camera * cell.default_camera_from_object * Point3::new(0.02, 0.0, 0.04);
        let got = Point3::from(preview.best.position_in_robot);
        assert!((got - expected).norm() < 1e-6);
        let approach = preview.best.approach_in_object();
        assert!((approach[2] + 1.0).abs() < 1e-6);
    }

    #[test]
    fn the_chosen_alternative_holds_across_previews_until_a_commit() {
        let cell = Cell::demo();
        let tracker_from_object = cell.tracker_from_object(&cell.default_camera_from_object);
        let mut selector = Selector::new(store(), cell);
        let tip = tracker_from_object * Point3::new(0.0, 0.0, 0.043);
        let sample = sample_at([tip.x, tip.y, tip.z], PenStatus::Ok);
        let mut preview = GraspPreview::default();
        selector.on_pen_sample(&sample, 1, &mut preview);
        assert_eq!(
            (preview.alternatives_count, preview.selected_alternative),
            (1, 0)
        );
        // Best (candidate 1), alternative 1 (candidate 0), best again.
        assert_eq!(selector.next_alternative(), 1);
        selector.on_pen_sample(&sample, 2, &mut preview);
        assert_eq!(preview.selected_alternative, 1);
        selector.on_pen_sample(&sample, 3, &mut preview);
        assert_eq!(
            preview.selected_alternative, 1,
            "the choice holds while the pen moves"
        );
        let taught = selector.commit(4).unwrap();
        assert_eq!(
            taught.grasp.candidate_index, 0,
            "the chosen alternative is stored"
        );
        selector.on_pen_sample(&sample, 5, &mut preview);
        assert_eq!(
            preview.selected_alternative, 0,
            "a commit returns to the best"
        );
        assert_eq!(selector.next_alternative(), 1);
        assert_eq!(selector.next_alternative(), 0);
        assert_eq!(selector.commit(6).unwrap().grasp.candidate_index, 1);
        // A preview without that alternative goes back to the best.
        assert_eq!(selector.next_alternative(), 1);
        let far = tracker_from_object * Point3::new(0.06, 0.0, 0.043);
        selector.on_pen_sample(
            &sample_at([far.x, far.y, far.z], PenStatus::Ok),
            7,
            &mut preview,
        );
        assert_eq!(
            (preview.alternatives_count, preview.selected_alternative),
            (0, 0)
        );
    }

    #[test]
    fn bad_samples_keep_the_last_grasp_and_mark_stale() {
        let cell = Cell::demo();
        let tracker_from_object = cell.tracker_from_object(&cell.default_camera_from_object);
        let mut selector = Selector::new(store(), cell);
        let tip = tracker_from_object * Point3::new(0.0, 0.0, 0.043);
        let mut good = GraspPreview::default();
        selector.on_pen_sample(
            &sample_at([tip.x, tip.y, tip.z], PenStatus::Ok),
            1,
            &mut good,
        );
        let mut stale = GraspPreview::default();
        selector.on_pen_sample(
            &sample_at([9.0, 9.0, 9.0], PenStatus::Occluded),
            2,
            &mut stale,
        );
        assert_ne!(stale.flags & PreviewFlags::STALE, 0);
        assert_eq!(stale.best, good.best);
        assert_eq!(stale.seq, good.seq + 1);
        let taught = selector.commit(5).unwrap();
        assert_eq!(taught.grasp, good.best);
    }

    #[test]
    fn samples_older_than_the_maximum_age_are_dropped_and_counted() {
        let cell = Cell::demo();
        let tracker_from_object = cell.tracker_from_object(&cell.default_camera_from_object);
        let tip = tracker_from_object * Point3::new(0.0, 0.0, 0.043);
        let mut selector = Selector::new(store(), cell).with_max_age_ms(50);
        let light_ns = 1_000_000_000;
        let mut sample = sample_at([tip.x, tip.y, tip.z], PenStatus::Ok);
        sample.t_sample_ns = light_ns;
        let mut preview = GraspPreview::default();
        // Taken 50 ms after its light: answered.
        assert!(selector.on_pen_sample(&sample, light_ns + 50_000_000, &mut preview));
        assert_eq!((preview.seq, preview.pen_samples_too_old), (0, 0));
        // Taken 50.001 ms after: dropped, counted, nothing written.
        let before = preview;
        for _ in 0..3 {
            assert!(!selector.on_pen_sample(&sample, light_ns + 50_001_000, &mut preview));
        }
        assert_eq!(preview, before);
        assert_eq!(selector.samples_too_old(), 3);
        // The next fresh sample's preview carries the count, and its seq follows on.
        sample.t_sample_ns += 5_000_000;
        assert!(selector.on_pen_sample(&sample, light_ns + 6_000_000, &mut preview));
        assert_eq!((preview.seq, preview.pen_samples_too_old), (1, 3));
        // A light time in the future of the receipt (clock mapping noise) is fresh.
        sample.t_sample_ns = light_ns + 10_000_000;
        assert!(selector.on_pen_sample(&sample, light_ns, &mut preview));
    }

    #[test]
    fn far_tip_says_how_far_the_nearest_candidate_is() {
        let mut selector = Selector::new(store(), Cell::demo());
        let mut preview = GraspPreview::default();
        let cell = Cell::demo();
        let tip = cell.tracker_from_object(&cell.default_camera_from_object)
            * Point3::new(0.3, 0.0, 0.04);
        selector.on_pen_sample(
            &sample_at([tip.x, tip.y, tip.z], PenStatus::Ok),
            1,
            &mut preview,
        );
        assert_ne!(preview.flags & PreviewFlags::NONE_WITHIN_EPSILON, 0);
        assert!((preview.nearest_distance_m - 0.28).abs() < 1e-6);
        assert_eq!(preview.best.gripper, 0);
        assert!(selector.commit(2).is_none());
    }

    #[test]
    fn a_parallel_jaw_grasp_carries_its_jaw_axis_in_both_frames() {
        let mut store = store();
        store.candidates.push(&jaw_candidate());
        let tip_at = |cell: &Cell| {
            let tip = cell.tracker_from_object(&cell.default_camera_from_object)
                * Point3::new(0.0, 0.0, 0.04);
            sample_at([tip.x, tip.y, tip.z], PenStatus::Ok)
        };
        // A suction-only cell never offers the jaw grasp.
        let suction_cell = Cell::demo();
        let mut preview = GraspPreview::default();
        Selector::new(store.clone(), suction_cell.clone()).on_pen_sample(
            &tip_at(&suction_cell),
            1,
            &mut preview,
        );
        assert_eq!(preview.best.gripper, 1);
        let cell = Cell {
            grippers: shm_types::Grippers::Both,
            approach_retreat: crate::library::ApproachRetreat {
                approach_m: 0.07,
                retreat_m: 0.12,
            },
            ..Cell::demo()
        };
        let mut selector = Selector::new(store, cell.clone());
        selector.on_pen_sample(&tip_at(&cell), 1, &mut preview);
        let best = preview.best;
        assert_eq!(best.gripper, 2);
        assert!((best.width_m - 0.03).abs() < 1e-7);
        let [x, y, z, w] = best.quaternion_object_from_grasp;
        let object_from_grasp =
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        assert!((object_from_grasp * Vector3::x() - Vector3::y()).norm() < 1e-9);
        assert!((object_from_grasp * Vector3::z() + Vector3::z()).norm() < 1e-9);
        // Pre-grasp and retreat: behind the grasp on its approach, at the cell's distances,
        // in both frames.
        let approach_in_object = object_from_grasp * Vector3::z();
        let robot_from_object = cell.robot_from_camera * cell.default_camera_from_object;
        for (grasp_at, approach, pre, retreat) in [
            (
                best.position_in_object,
                approach_in_object,
                best.pre_grasp_in_object,
                best.retreat_in_object,
            ),
            (
                best.position_in_robot,
                robot_from_object.rotation * approach_in_object,
                best.pre_grasp_in_robot,
                best.retreat_in_robot,
            ),
        ] {
            for (at, distance_m) in [
                (pre, cell.approach_retreat.approach_m),
                (retreat, cell.approach_retreat.retreat_m),
            ] {
                let offset = Vector3::from(at) - Vector3::from(grasp_at);
                assert!((offset + distance_m * approach).norm() < 1e-9, "{offset}");
            }
        }
        let [x, y, z, w] = best.quaternion_robot_from_grasp;
        let robot_from_grasp =
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let robot_from_object = cell.robot_from_camera * cell.default_camera_from_object;
        let jaw_in_robot = robot_from_object.rotation * Vector3::y();
        assert!((robot_from_grasp * Vector3::x() - jaw_in_robot).norm() < 1e-9);
    }

    /// The demo cell with a bin in the object frame whose +x wall's inner face stands at
    /// object x = `wall_x_m`, 100 mm deep, its floor under the part.
    fn cell_with_wall_at(wall_x_m: f64) -> Cell {
        let cell = Cell::demo();
        let robot_from_object = cell.robot_from_camera * cell.default_camera_from_object;
        let length = wall_x_m + 0.1;
        Cell {
            obstacles: grasp::CellObstacles {
                table: None,
                bin: Some(grasp::BinBox {
                    robot_from_bin: robot_from_object
                        * nalgebra::Translation3::new(wall_x_m - 0.5 * length, 0.0, 0.0),
                    inner_size_m: [length, 0.2, 0.1],
                    wall_thickness_m: 0.005,
                }),
            },
            ..cell
        }
    }

    fn collision_selector(cell: &Cell) -> Selector {
        let check = ApproachCheck::without_part(&cell.gripper, &cell.gripper.tool, 0.1);
        Selector::new(store(), cell.clone()).with_collisions(check)
    }

    fn tip_over(cell: &Cell, camera_from_object: &Pose, x: f64) -> PenSample {
        let tip = cell.tracker_from_object(camera_from_object) * Point3::new(x, 0.0, 0.043);
        sample_at([tip.x, tip.y, tip.z], PenStatus::Ok)
    }

    #[test]
    fn a_grasp_whose_cup_meets_the_bin_wall_is_refused_and_the_preview_says_so() {
        // The wall 5 mm beyond the strong candidate (x = 20 mm): its 10 mm cup meets it.
        let cell = cell_with_wall_at(0.025);
        let mut selector = collision_selector(&cell);
        let mut preview = GraspPreview::default();
        let at_rest = cell.default_camera_from_object;
        selector.on_pen_sample(&tip_over(&cell, &at_rest, 0.0), 1, &mut preview);
        assert_eq!(preview.best.candidate_index, 0, "the weak one is previewed");
        assert_eq!(preview.alternatives_count, 0);
        assert_eq!(preview.refusal, shm_types::Obstacle::Bin.code());
        assert_eq!(preview.refused_candidate_index, 1);
        let d = (0.02f64.powi(2) + 0.003f64.powi(2)).sqrt();
        let strong_ugm = (0.95f32 as f64 * (1.0 - d / 0.05)).sqrt();
        assert!((f64::from(preview.refused_ugm) - strong_ugm).abs() < 1e-6);
        assert_eq!(preview.candidates_refused, 1);
        assert_eq!(preview.flags & PreviewFlags::NO_COLLISION_FREE, 0);
        // The part slides 30 mm away from the wall: the cell's verdicts are checked again
        // and the strong candidate comes back.
        let moved = at_rest * nalgebra::Translation3::new(-0.03, 0.0, 0.0);
        let (position_in_camera, quaternion_camera_from_object) = pose_to_parts(&moved);
        selector.on_object_pose(&ObjectPose {
            version: MESSAGE_VERSION,
            object_id: 1,
            seq: 0,
            t_ns: 0,
            position_in_camera,
            quaternion_camera_from_object,
        });
        selector.on_pen_sample(&tip_over(&cell, &moved, 0.0), 2, &mut preview);
        assert_eq!(preview.best.candidate_index, 1);
        assert_eq!((preview.refusal, preview.candidates_refused), (0, 0));
        assert_eq!(preview.refused_candidate_index, u32::MAX);
    }

    #[test]
    fn when_every_candidate_is_refused_the_preview_has_no_grasp_and_says_why() {
        // The wall 5 mm beyond the weak candidate: both cups meet it.
        let cell = cell_with_wall_at(0.005);
        let mut selector = collision_selector(&cell);
        let mut preview = GraspPreview::default();
        let tip = tip_over(&cell, &cell.default_camera_from_object, 0.0);
        selector.on_pen_sample(&tip, 1, &mut preview);
        assert_eq!(preview.best.gripper, 0);
        assert_ne!(preview.flags & PreviewFlags::NO_COLLISION_FREE, 0);
        assert_eq!(preview.flags & PreviewFlags::NONE_WITHIN_EPSILON, 0);
        assert_eq!(preview.candidates_refused, 2);
        // The best-ranked of them is the one named.
        assert_eq!(preview.refused_candidate_index, 1);
        assert_eq!(preview.refusal, shm_types::Obstacle::Bin.code());
        assert!(selector.commit(2).is_none(), "nothing to commit");
    }

    #[test]
    fn the_symmetric_copy_nearest_the_preferred_tool_orientation_is_previewed() {
        // A jaw grasp closing along the part's y, on a part with a four-fold z axis.
        let mut store = store();
        store.candidates.push(&jaw_candidate());
        let centre = Point3::new(0.0, 0.0, 0.02);
        store.meta.symmetries =
            grasp::SymmetryGroup::from_symmetries(&[grasp::Symmetry::rotation(
                &Vector3::z_axis(),
                core::f64::consts::FRAC_PI_2,
                &centre,
            )])
            .symmetries;
        let base = Cell {
            grippers: shm_types::Grippers::ParallelJaw,
            ..Cell::demo()
        };
        let robot_from_object = base.robot_from_camera * base.default_camera_from_object;
        let tip = base.tracker_from_object(&base.default_camera_from_object)
            * Point3::new(0.0, 0.0, 0.035);
        let sample = sample_at([tip.x, tip.y, tip.z], PenStatus::Ok);
        let jaw_axis = |preview: &GraspPreview| {
            let [x, y, z, w] = preview.best.quaternion_object_from_grasp;
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
                * Vector3::x()
        };
        let mut preview = GraspPreview::default();
        // No preference: the stored grasp.
        Selector::new(store.clone(), base.clone()).on_pen_sample(&sample, 1, &mut preview);
        assert_eq!(preview.best.symmetry_copy, 0);
        assert!(jaw_axis(&preview).y.abs() > 1.0 - 1e-9);
        // The wrist prefers the jaws closing along the part's x (seen from the robot): the
        // copy a quarter turn away.
        let preferred = robot_from_object.rotation
            * base::frames::rotation_with_z_and_x(&-Vector3::z(), &Vector3::x());
        let cell = Cell {
            preferred_tool_orientation: Some(preferred),
            ..base
        };
        Selector::new(store, cell).on_pen_sample(&sample, 1, &mut preview);
        assert!(preview.best.symmetry_copy == 1 || preview.best.symmetry_copy == 3);
        assert!(
            jaw_axis(&preview).x.abs() > 1.0 - 1e-9,
            "{}",
            jaw_axis(&preview)
        );
        // On the axis, the copy stands where the grasp does; UGM and d stay the stored one's.
        assert!(
            (Vector3::from(preview.best.position_in_object) - Vector3::new(0.0, 0.0, 0.03)).norm()
                < 1e-9
        );
        assert!((preview.best.distance_m - 0.005).abs() < 1e-6);
        let [x, y, z, w] = preview.best.quaternion_robot_from_grasp;
        let in_robot =
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let flipped = in_robot
            * nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), core::f64::consts::PI);
        assert!(
            in_robot
                .angle_to(&preferred)
                .min(flipped.angle_to(&preferred))
                < 1e-6
        );
    }
}
