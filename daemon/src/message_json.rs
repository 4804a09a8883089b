//! Shared-memory messages as JSON, for every command that prints them (`watch`, `commit`):
//! SI units and the object and robot frames as the messages carry them.

use serde_json::{json, Value};
use shm_types::{Grasp, GraspPreview, Gripper, Obstacle, PreviewFlags};

/// A grasp as JSON (mm and degrees are for people; JSON keeps SI units).
pub(crate) fn grasp_json(g: &Grasp) -> Value {
    json!({
        "gripper": Gripper::from_code(g.gripper).map_or("unknown", Gripper::name),
        "position_in_object": g.position_in_object,
        "quaternion_object_from_grasp": g.quaternion_object_from_grasp,
        "position_in_robot": g.position_in_robot,
        "quaternion_robot_from_grasp": g.quaternion_robot_from_grasp,
        "approach_in_object": g.approach_in_object(),
        "width_m": g.width_m,
        "pre_grasp_in_object": g.pre_grasp_in_object,
        "retreat_in_object": g.retreat_in_object,
        "pre_grasp_in_robot": g.pre_grasp_in_robot,
        "retreat_in_robot": g.retreat_in_robot,
        "quality": g.quality,
        "distance_m": g.distance_m,
        "ugm": g.ugm,
        "view": g.view,
        "pixel_uv": g.pixel_uv,
        "candidate_index": g.candidate_index,
        "symmetry_copy": g.symmetry_copy,
    })
}

/// A preview as JSON, with the watcher's receive time and the end-to-end latency.
pub(crate) fn preview_json(p: &GraspPreview, t_watch_ns: u64) -> Value {
    json!({
        "seq": p.seq,
        "pen_seq": p.pen_seq,
        "stale": p.flags & PreviewFlags::STALE != 0,
        "none_within_epsilon": p.flags & PreviewFlags::NONE_WITHIN_EPSILON != 0,
        "t_sample_ns": p.t_sample_ns,
        "t_pen_publish_ns": p.t_pen_publish_ns,
        "t_selector_receive_ns": p.t_receive_ns,
        "t_selector_publish_ns": p.t_publish_ns,
        "t_watch_ns": t_watch_ns,
        "latency_us": t_watch_ns.saturating_sub(p.t_sample_ns) as f64 / 1e3,
        "tip_in_object": p.tip_in_object,
        "nearest_distance_m": p.nearest_distance_m,
        "candidates_examined": p.candidates_examined,
        "pen_samples_too_old": p.pen_samples_too_old,
        "no_collision_free": p.flags & PreviewFlags::NO_COLLISION_FREE != 0,
        "collision_checks_pending": p.flags & PreviewFlags::CHECKS_PENDING != 0,
        "candidates_refused": p.candidates_refused,
        "refused": refusal_json(p),
        "best": if p.best.gripper == 0 { Value::Null } else { grasp_json(&p.best) },
        "alternatives": p.alternatives.iter().take(p.alternatives_count as usize).map(grasp_json).collect::<Vec<_>>(),
        "selected_alternative": p.selected_alternative,
    })
}

/// The best refused candidate of a preview and what it would hit, `null` when none ranks
/// above the preview's best.
fn refusal_json(p: &GraspPreview) -> Value {
    match Obstacle::from_code(p.refusal) {
        None => Value::Null,
        Some(obstacle) => json!({
            "obstacle": obstacle.name(),
            "candidate_index": p.refused_candidate_index,
            "ugm": p.refused_ugm,
        }),
    }
}
