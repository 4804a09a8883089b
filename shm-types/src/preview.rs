//! `GraspPreview`: the selector's answer to one pen sample.

use crate::grasp::Grasp;
use iceoryx2::prelude::ZeroCopySend;

/// Number of alternative grasps a preview carries besides the best one.
pub const MAX_ALTERNATIVES: usize = 4;

/// Bits of `GraspPreview::flags`.
pub struct PreviewFlags;

impl PreviewFlags {
    /// The pen sample was not ok; `best` is the last good grasp, `tip_in_object` the last good tip.
    pub const STALE: u32 = 1 << 0;
    /// No candidate lies within ε of the tip; `nearest_distance_m` says how far the nearest is.
    pub const NONE_WITHIN_EPSILON: u32 = 1 << 1;
    /// No object pose is known; the cell's default `camera_from_object` was used.
    pub const DEFAULT_OBJECT_POSE: u32 = 1 << 2;
    /// Candidates lie within ε, but the gripper would collide on the approach of every one
    /// ranked; `refusal` says what the best of them would hit.
    pub const NO_COLLISION_FREE: u32 = 1 << 3;
    /// The search ran out of collision checks for this sample: some candidates that would
    /// have ranked were left out unchecked; the next samples check them, and the preview
    /// may change as they do.
    pub const CHECKS_PENDING: u32 = 1 << 4;
}

/// The best grasp near the pen tip, re-scored with the User Grasp Metric.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("pinpoint::GraspPreview")]
pub struct GraspPreview {
    /// Layout version, [`crate::MESSAGE_VERSION`].
    pub version: u32,
    /// [`PreviewFlags`] bits.
    pub flags: u32,
    /// Preview counter of this selector run.
    pub seq: u64,
    /// `PenSample::seq` this preview answers.
    pub pen_seq: u64,
    /// `PenSample::t_sample_ns` of that sample (ns, host monotonic).
    pub t_sample_ns: u64,
    /// `PenSample::t_publish_ns` of that sample (ns).
    pub t_pen_publish_ns: u64,
    /// Host time (ns) at which the selector took the sample.
    pub t_receive_ns: u64,
    /// Host time (ns) just before this preview was published.
    pub t_publish_ns: u64,
    /// Part identifier of the candidate store.
    pub object_id: u32,
    /// Number of candidates whose UGM was evaluated for this sample.
    pub candidates_examined: u32,
    /// Number of valid entries in `alternatives`.
    pub alternatives_count: u32,
    /// ε used (m), the radius of the largest graspable size.
    pub epsilon_m: f32,
    /// The pen tip in the object frame (m).
    pub tip_in_object: [f64; 3],
    /// Distance (m) from the tip to the nearest candidate (meaningful with `NONE_WITHIN_EPSILON`).
    pub nearest_distance_m: f64,
    /// The best grasp (highest UGM); `gripper == 0` when there is none.
    pub best: Grasp,
    /// The next best grasps in decreasing UGM.
    pub alternatives: [Grasp; MAX_ALTERNATIVES],
    /// Pen samples this selector run dropped unanswered so far because their light time
    /// was older than its `--max-age-ms` when they arrived (buffered during an outage).
    pub pen_samples_too_old: u64,
    /// Refused candidates this search met, whose gripper would collide on its approach
    /// (candidates already known to be refused are skipped in runs, each run counted once).
    pub candidates_refused: u32,
    /// [`crate::Obstacle`] code of the best-ranked refused candidate the search met, when
    /// it ranks above `best` (a grasp the operator would otherwise have seen); 0 when none
    /// does.
    pub refusal: u32,
    /// Candidate index of that refused candidate; `u32::MAX` when `refusal` is 0.
    pub refused_candidate_index: u32,
    /// Its UGM, 0..1; 0 when `refusal` is 0.
    pub refused_ugm: f32,
    /// The grasp a commit now stores: 0 the best, `n` the alternative `alternatives[n - 1]`
    /// (chosen with a `SelectAlternative` or `NextAlternative` command; it holds across
    /// previews until a commit, a clear or a preview with fewer alternatives).
    pub selected_alternative: u32,
    /// Always 0.
    pub _reserved: u32,
}

impl Default for GraspPreview {
    fn default() -> Self {
        Self {
            version: crate::MESSAGE_VERSION,
            flags: 0,
            seq: 0,
            pen_seq: 0,
            t_sample_ns: 0,
            t_pen_publish_ns: 0,
            t_receive_ns: 0,
            t_publish_ns: 0,
            object_id: 0,
            candidates_examined: 0,
            alternatives_count: 0,
            epsilon_m: 0.0,
            tip_in_object: [0.0; 3],
            nearest_distance_m: 0.0,
            best: Grasp::default(),
            alternatives: [Grasp::default(); MAX_ALTERNATIVES],
            pen_samples_too_old: 0,
            candidates_refused: 0,
            refusal: 0,
            refused_candidate_index: u32::MAX,
            refused_ugm: 0.0,
            selected_alternative: 0,
            _reserved: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    const _: () = assert!(size_of::<GraspPreview>() == 104 + 264 * (1 + MAX_ALTERNATIVES) + 8 + 24);
    const _: () = assert!(align_of::<GraspPreview>() == 8);

    #[test]
    fn offsets() {
        assert_eq!(offset_of!(GraspPreview, object_id), 56);
        assert_eq!(offset_of!(GraspPreview, tip_in_object), 72);
        assert_eq!(offset_of!(GraspPreview, nearest_distance_m), 96);
        assert_eq!(offset_of!(GraspPreview, best), 104);
        assert_eq!(offset_of!(GraspPreview, alternatives), 368);
        assert_eq!(offset_of!(GraspPreview, pen_samples_too_old), 1424);
        assert_eq!(offset_of!(GraspPreview, candidates_refused), 1432);
        assert_eq!(offset_of!(GraspPreview, refused_ugm), 1444);
        assert_eq!(offset_of!(GraspPreview, selected_alternative), 1448);
    }
}
